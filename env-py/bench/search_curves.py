"""Curves of the study's policy searches: the validation J of the search distribution's mean
against the generation, as the difference to the base (tuned slip control) on the run's own
validation draw in per cent (``search.validation`` of each ``run.json``), one panel per task,
one line per run ``<runs>/<task>/<agent>-s<k>``:

    .venv/bin/python env-py/bench/search_curves.py --out env-py/results/study33/search_curves.png
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from learning_curves import base_cost, save  # noqa: E402  (this directory: the scripts' own)

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=Path, default=ROOT / "env-py/results/study33/runs")
    p.add_argument("--tasks", nargs="+", default=["upshift", "downshift", "launch"])
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args()
    fig, axes = plt.subplots(1, len(args.tasks), figsize=(4.5 * len(args.tasks), 3.6), squeeze=False)
    for ax, task in zip(axes[0], args.tasks):
        runs = sorted(r for r in (args.runs / task).glob("search_*-s*") if (r / "run.json").exists())  # finished
        agents = sorted({run.name.rsplit("-s", 1)[0] for run in runs})
        for run in runs:
            found = json.loads((run / "run.json").read_text())["search"]["validation"]
            base = base_cost(task, "slip_control:tuned", found["plants"], found["seed"])
            with open(run / "validation.csv") as f:
                rows = list(csv.DictReader(f))
            agent = run.name.rsplit("-s", 1)[0]
            ax.plot([int(r["generation"]) for r in rows], [100 * (float(r["mean_cost"]) / base - 1) for r in rows],
                    color=f"C{agents.index(agent)}", lw=1.2,
                    label=f"{agent} ({found['plants']} plants)" if run.name.endswith("-s0") else None)
        ax.axhline(0, color="k", lw=0.8)
        ax.set(title=task, xlabel="generation", ylabel="validation J vs tuned slip control [%]")
        ax.legend(fontsize=7)
    save(fig, args.out)


if __name__ == "__main__":
    main()
