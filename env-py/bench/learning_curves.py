"""Learning curves of a training study: the mean cost against environment steps.

By default the curve of the training episodes; with ``--validation`` that of the deterministic
policy on the fixed validation draw (the ``validation.csv`` that ``train --validate-every``
writes: the task's nominal plant and 16 plants of seed 4242, or the run's ``--validation-plants``),
as the difference to the base controller's cost on the same draw in per cent (tuned slip
control, computed here; ``--base`` another), so that runs on draws of other sizes compare:

    python env-py/bench/learning_curves.py --validation --root runs/study33 --out env-py/results/study33/validation_curves.png

The training curve reads the TensorBoard logs that ``python -m clutch_env train`` writes (``rollout/ep_rew_mean``:
with the default reward an episode's return is exactly ``−J``, so minus it is the mean
engagement cost of the training episodes of the last 100 episodes, on the training
randomisation) of every run ``<root>/<task>/<agent>/seed<k>`` of each ``--root``, one panel per
task, one line per seed, one colour per root and agent (labelled ``root: agent`` when there are
several roots):

    python env-py/bench/learning_curves.py --root runs/study --out env-py/results/study/learning_curves.png
"""

from __future__ import annotations

import argparse
import functools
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


def validation_curve(run: Path) -> tuple[list[int], list[float]]:
    """(steps, the deterministic policy's mean cost on the validation draw) of one run."""
    import csv

    path = run / "validation.csv"
    if not path.exists():
        return [], []
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return [int(r["timesteps"]) for r in rows], [float(r["mean_cost"]) for r in rows]


def validation_draw(run: Path) -> tuple[int, int]:
    """(plants, seed) of a run's validation draw: its ``run.json``'s, or train's defaults for
    runs recorded before the draw was."""
    import json

    from clutch_env.train import VALIDATION_PLANTS, VALIDATION_SEED

    record = json.loads((run / "run.json").read_text()) if (run / "run.json").exists() else {}
    draw = record.get("validation") or {}
    return int(draw.get("plants", VALIDATION_PLANTS)), int(draw.get("seed", VALIDATION_SEED))


@functools.cache
def base_cost(task: str, base: str, plants: int, seed: int) -> float:
    """The mean cost of ``base`` on the validation draw (``plants``, ``seed``) of ``task``."""
    from clutch_env import evaluate

    scenarios = evaluate.task_scenarios(task, plants, seed)
    return evaluate.mean_cost(evaluate.Policy(base, task), scenarios, task)[0]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", type=Path, nargs="+", default=[Path("runs/study")])
    p.add_argument("--out", type=Path, default=Path("learning_curves.png"))
    p.add_argument("--validation", action="store_true", help="the validation draw's curves (validation.csv)")
    p.add_argument("--base", default="slip_control:tuned", help="with --validation: the base drawn beside them")
    args = p.parse_args()
    read = validation_curve if args.validation else curve
    # (label, directory of the seeds) per root and agent, by task.
    series: dict[str, list[tuple[str, Path]]] = {}
    for root in args.root:
        if not root.is_dir():
            raise SystemExit(f"--root: {root} is not a directory")
        for task_dir in sorted(d for d in root.iterdir() if d.is_dir()):
            for agent in sorted(d for d in task_dir.iterdir() if d.is_dir()):
                label = f"{root.name}: {agent.name}" if len(args.root) > 1 else agent.name
                series.setdefault(task_dir.name, []).append((label, agent))
    if not series:
        raise SystemExit(f"--root: {' '.join(map(str, args.root))} hold no task directories")
    labels = sorted({label for runs in series.values() for label, _ in runs})
    fig, axes = plt.subplots(1, len(series), figsize=(5 * len(series), 3.6), squeeze=False)
    for ax, task in zip(axes[0], sorted(series)):
        if args.validation:
            # Each run against the base on its own draw (runs may use draws of other sizes).
            ax.axhline(0.0, color="k", ls="--", lw=1, label=f"{args.base} (base)")
        for label, agent in series[task]:
            for j, run in enumerate(sorted(agent.glob("seed*"))):
                steps, cost = read(run)
                if args.validation and steps:
                    plants, seed = validation_draw(run)
                    base = base_cost(task, args.base, plants, seed)
                    print(f"  {label} {run.name}: first {cost[0]:.4f}, lowest {min(cost):.4f}, last {cost[-1]:.4f} "
                          f"at {steps[-1]}; base {base:.4f} ({plants} plants of seed {seed})")
                    cost = [100.0 * (c / base - 1.0) for c in cost]
                ax.plot(steps, cost, color=f"C{labels.index(label)}", alpha=0.8, lw=1,
                        label=label if j == 0 else None)
        ax.set_title(task)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("validation J against the base [%]" if args.validation else "training episodes' mean cost J")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    save(fig, args.out)


def save(fig, out: Path) -> None:
    """Writes the figure (and the directory it goes in)."""
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
