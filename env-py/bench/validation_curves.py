"""Learning curves of the deterministic policies: ``validation.csv`` of every run, per task.

``train --validate-every N`` scores the deterministic policy every ``N`` steps on a fixed
validation draw (the task's nominal plant and 16 plants of seed 4242). This script draws, per
task, each agent's curve (the seeds' mean, the seeds' range shaded) beside the base
controller's cost on the same draw (tuned slip control, computed here), and prints where each
curve ends and its lowest point.

    .venv/bin/python env-py/bench/validation_curves.py --root runs/study33 --out env-py/results/study33/validation_curves.png
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np


def read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return np.array([int(r["timesteps"]) for r in rows]), np.array([float(r["mean_cost"]) for r in rows])


def base_cost(task: str, plants: int = 16, seed: int = 4242, base: str = "slip_control:tuned") -> float:
    from clutch_env import evaluate

    episodes, _ = evaluate.run_policy(evaluate.Policy(base, task), evaluate.task_scenarios(task, plants, seed), task)
    return float(np.mean([e["cost"] for e in episodes]))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", type=Path, required=True, help="study root: <root>/<task>/<agent>/seed<k>/validation.csv")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = sorted(d.name for d in args.root.iterdir() if d.is_dir())
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 3.6), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        base = base_cost(task)
        ax.axhline(base, color="k", ls="--", lw=1, label="tuned slip control (base)")
        print(f"{task}: base {base:.4f} on the validation draw")
        for agent in sorted(d for d in (args.root / task).iterdir() if d.is_dir()):
            curves = [read(f) for f in sorted(agent.glob("seed*/validation.csv"))]
            curves = [c for c in curves if len(c[0])]
            if not curves:
                continue
            n = min(len(c[0]) for c in curves)
            steps = curves[0][0][:n]
            costs = np.array([c[1][:n] for c in curves])
            line, = ax.plot(steps / 1e6, costs.mean(axis=0), label=f"{agent.name} ({len(curves)} seeds)")
            ax.fill_between(steps / 1e6, costs.min(axis=0), costs.max(axis=0), color=line.get_color(), alpha=0.2)
            ends = ", ".join(f"{c[1][-1]:.4f}" for c in curves)
            print(f"  {agent.name}: {len(curves)} seeds, last point per seed {ends} (steps {[int(c[0][-1]) for c in curves]}),"
                  f" lowest mean {costs.mean(axis=0).min():.4f}")
        ax.set_title(task)
        ax.set_xlabel("agent steps [10⁶]")
        ax.set_ylabel("validation mean J")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
