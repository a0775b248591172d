"""Learning curves of a training study: the training episodes' mean cost against environment steps.

Reads the TensorBoard logs that ``python -m clutch_env train`` writes (``rollout/ep_rew_mean``:
with the default reward an episode's return is exactly ``−J``, so minus it is the mean
engagement cost of the training episodes of the last 100 episodes, on the training
randomisation) of every run ``<root>/<task>/<agent>/seed<k>``, one panel per task, one line per
seed, one colour per agent:

    python env-py/bench/learning_curves.py --root runs/study --out env-py/results/study/learning_curves.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402


TAG = "rollout/ep_rew_mean"


def curve(run: Path) -> tuple[list[int], list[float]]:
    """(steps, mean training cost) of one run, from all its event files.

    A resumed run writes a new event file (a new ``tb/<algo>_<k>`` directory) that continues the
    step count, so the files are read in the order of their first event's wall time and a step
    logged twice keeps its later value.
    """
    logs = []
    for f in run.glob("tb/**/events.out.tfevents.*"):
        acc = EventAccumulator(str(f))
        acc.Reload()
        if TAG in acc.Tags()["scalars"]:
            events = acc.Scalars(TAG)
            if events:
                logs.append((min(e.wall_time for e in events), str(f), events))
    points: dict[int, float] = {}
    for _, _, events in sorted(logs, key=lambda log: log[:2]):
        points.update((e.step, -e.value) for e in events)
    steps = sorted(points)
    return steps, [points[s] for s in steps]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", type=Path, default=Path("runs/study"))
    p.add_argument("--out", type=Path, default=Path("learning_curves.png"))
    args = p.parse_args()
    tasks = sorted(d.name for d in args.root.iterdir() if d.is_dir())
    if not tasks:
        raise SystemExit(f"--root: {args.root} holds no task directories")
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 3.6), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        agents = sorted(d.name for d in (args.root / task).iterdir() if d.is_dir())
        for k, agent in enumerate(agents):
            for j, run in enumerate(sorted((args.root / task / agent).glob("seed*"))):
                steps, cost = curve(run)
                ax.plot(steps, cost, color=f"C{k}", alpha=0.8, lw=1,
                        label=agent if j == 0 else None)
        ax.set_title(task)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("training episodes' mean cost J")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
