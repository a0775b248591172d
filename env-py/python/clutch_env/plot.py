"""Plots of clutch trajectories in the style of the paper's figures.

Usable as a module (``clutch_env.plot``) and as a script on a trajectory CSV written by
``clutch-sim``::

    python plot.py trajectory.csv figure.png
"""

from __future__ import annotations

import csv
import sys
from typing import Mapping, Sequence


def read_csv(path: str) -> dict[str, list[float]]:
    """Reads a ``clutch-sim`` CSV into a dict of columns."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no rows")
    # Empty cells (e.g. n_cd while the controller has no clamp-load reference) become NaN,
    # which matplotlib leaves out of the line.
    return {k: [float(r[k]) if r[k] != "" else float("nan") for r in rows] for k in rows[0]}


def plot_trajectory(traj: Mapping[str, Sequence[float]], path: str, title: str = "") -> None:
    """Writes a four-panel figure: current, bearing/plate travel, clamp load, speeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = traj["t"]
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    ax[0].plot(t, traj["i_c"], label="$i_c$")
    ax[0].set_ylabel("current [A]")
    ax[1].plot(t, [x * 1e3 for x in traj["x_c1"]], label="$x_{c1}$ bearing")
    ax[1].plot(t, [x * 1e3 for x in traj["x_c2"]], label="$x_{c2}$ plate")
    ax[1].set_ylabel("travel [mm]")
    ax[2].plot(t, [n / 1e3 for n in traj["n_c"]], label="$n_c$")
    if "n_cd" in traj:
        ax[2].plot(t, [n / 1e3 for n in traj["n_cd"]], "--", label="$n_{cd}$ desired")
    ax[2].set_ylabel("clamp load [kN]")
    ax[3].plot(t, traj["omega_e"], label=r"$\omega_e$ engine")
    ax[3].plot(t, traj["omega_c2"], label=r"$\omega_{c2}$ disc")
    ax[3].set_ylabel("speed [rad/s]")
    ax[3].set_xlabel("t [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="best", fontsize=8)
    if title:
        ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str]) -> int:
    if len(argv) != 3:
        print("usage: plot.py TRAJECTORY.csv FIGURE.png", file=sys.stderr)
        return 2
    plot_trajectory(read_csv(argv[1]), argv[2], title=argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
