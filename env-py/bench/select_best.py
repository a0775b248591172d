"""Model selection on the validation draw: each run's best checkpoint, as ``<run>/best``.

A training run's last policy is not its best: PPO's updates around a strong base controller
drift. This script scores every checkpoint of a run (``checkpoints/*_steps.zip`` with its
normaliser) and the final model deterministically on the validation draw that ``train
--validate-every`` uses (the task's nominal plant and 16 plants of seed 4242; the held-out
plants of ``evaluate`` are seed 777, the tuner's seed 0), and writes the best one of the
study's run ``<root>/<task>/<agent>/seed<k>`` as ``<out>/<task>/<agent>-s<k>/`` (``model.zip``,
``vecnormalize.pkl``, ``validation.csv`` and ``run.json`` with ``selected``: its step count,
validation cost and every candidate's). The held-out evaluation then scores these: the
selection never sees a held-out plant. A run already selected is skipped unless it has been
resumed to more steps since.

    .venv/bin/python env-py/bench/select_best.py --root runs/study33 --out env-py/results/study33/runs
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
from pathlib import Path


from clutch_env import evaluate
from clutch_env.train import VALIDATION_PLANTS, VALIDATION_SEED, algorithm_class


def candidates(run: Path) -> list[tuple[int, Path, Path | None]]:
    """(steps, model, normaliser) of every checkpoint and of the final model."""
    out = []
    for ckpt in (run / "checkpoints").glob("*_steps.zip"):
        if "vecnormalize" in ckpt.name:
            continue
        steps = int(re.search(r"_(\d+)_steps\.zip$", ckpt.name).group(1))
        norm = next(iter((run / "checkpoints").glob(f"*_vecnormalize_{steps}_steps.pkl")), None)
        out.append((steps, ckpt, norm))
    record = json.loads((run / "run.json").read_text())
    final_norm = run / "vecnormalize.pkl"
    out.append((int(record["total_timesteps"]), run / "model.zip", final_norm if final_norm.exists() else None))
    return sorted(out)


def select(run: Path, best: Path, plants: int, seed: int) -> dict:
    """Scores ``run``'s candidates, writes the best into ``best``; returns its ``selected``."""
    record = json.loads((run / "run.json").read_text())
    task = record["env_options"].get("task")
    scenarios = evaluate.task_scenarios(task, plants, seed)
    policy = evaluate.Policy(str(run), task)
    cls = algorithm_class(record["algo"], record.get("backend", "sb3"))
    scores = []
    for steps, model, norm in candidates(run):
        policy.model = cls.load(str(model), device="cpu")
        policy.vecnormalize_path = None if norm is None else str(norm)
        scores.append((evaluate.mean_cost(policy, scenarios, task)[0], steps, model, norm))
    cost, steps, model, norm = min(scores, key=lambda s: s[0])
    best.mkdir(parents=True, exist_ok=True)
    shutil.copy(model, best / "model.zip")
    if norm is not None:
        shutil.copy(norm, best / "vecnormalize.pkl")
    if (run / "validation.csv").exists():
        shutil.copy(run / "validation.csv", best / "validation.csv")
    record["selected"] = {"timesteps": steps, "validation_cost": cost, "validation": {"plants": plants, "seed": seed},
                          "candidates": [[s, c] for c, s, _, _ in scores]}
    (best / "run.json").write_text(json.dumps(record, indent=2))
    return record["selected"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", type=Path, required=True, help="the study's root: <root>/<task>/<agent>/seed<k>")
    p.add_argument("--out", type=Path, required=True, help="where the selected runs go: <out>/<task>/<agent>-s<k>")
    p.add_argument("--plants", type=int, default=VALIDATION_PLANTS)
    p.add_argument("--seed", type=int, default=VALIDATION_SEED)
    args = p.parse_args()
    for run in sorted(args.root.glob("*/*/seed*")):
        task, agent, seed = run.parts[-3], run.parts[-2], run.name.removeprefix("seed")
        best = args.out / task / f"{agent}-s{seed}"
        if not (run / "model.zip").exists():
            print(f"{run}: not finished, skipped")
            continue
        if (best / "run.json").exists():
            # A run resumed to more steps since its selection is selected again.
            trained = json.loads((run / "run.json").read_text())["total_timesteps"]
            if json.loads((best / "run.json").read_text())["total_timesteps"] >= trained:
                print(f"{run}: selected already ({best})")
                continue
        s = select(run, best, args.plants, args.seed)
        first = s["candidates"][0]
        print(f"{run}: best at {s['timesteps']} steps, validation J {s['validation_cost']:.4f} "
              f"(first checkpoint {first[1]:.4f} at {first[0]}, last {s['candidates'][-1][1]:.4f}) -> {best}", flush=True)


if __name__ == "__main__":
    main()
