"""``python -m clutch_env tune BASELINE --task T``: tune a classical baseline's free settings.

The objective is the mean engagement cost ``J`` (env-core's, the one ``evaluate`` reports:
failures charged) of the baseline alone (residual mode, zero action) over a *training* plant
set: ``--plants`` plants drawn from the task's randomisation ranges
(``task_randomization_json``) with the seed ``--seed`` — env ``i`` draws from the stream
``(seed, i)``, so every trial meets the same plants. The held-out evaluation draws with other
seeds. The optimiser is CMA-ES (the ``cma`` package) on the settings of :data:`SPACES`,
normalised to ``[0, 1]`` (log scale for gains), started from the paper's settings of the task,
seeded by ``--seed``: the same arguments give the same result. ``--trials`` evaluations in all.

Output: ``tuned/<task>/<baseline>.json`` (``--out`` directory; the package ships one per task
for ``backstepping`` and ``slip_control``), holding the settings, the objective of the paper
and the tuned settings on the training set, the budget and the seed; ``evaluate`` reads it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from importlib import resources
from typing import Any

import numpy as np

from . import _extras, _native, _options, _progress

#: The tuned settings of each baseline: ``name: (low, high, log)``.
SPACES: dict[str, dict[str, tuple[float, float, bool]]] = {
    # Backstepping's timings reach far enough that its tuned ramp is not cut short (a ramp
    # bound of 1 s held it on the upshift and the launch). Slip control's space is the one its
    # shipped files were tuned in: a wider one (gains down to 0.1, bands to 12 rad/s) found
    # worse settings in the same 200 trials (upshift training J 2.83 against 2.76).
    "backstepping": {
        "approach_time": (0.005, 0.8, False),
        "ramp_time": (0.08, 2.0, False),
        "k_x": (10.0, 160.0, True),
        "k_v": (30.0, 480.0, True),
        "k_p": (80.0, 3000.0, True),
    },
    "slip_control": {
        "approach_time": (0.02, 0.4, False),
        "sync_time": (0.1, 0.9, False),
        "k_slip": (1.0, 80.0, True),
        "k_int": (1.0, 500.0, True),
        "torque_observer_bandwidth": (5.0, 200.0, True),
        "load_filter_time": (0.003, 0.06, True),
        "close_time": (0.03, 0.4, False),
        # The slip at which closing starts: a wide band locks with a slip step (lurch).
        "slip_band": (0.3, 6.0, True),
    },
    "pi": {
        "approach_time": (0.005, 0.8, False),
        "ramp_time": (0.08, 2.0, False),
        "k_p": (20.0, 800.0, True),
        "k_i": (100.0, 8000.0, True),
    },
    "ramp": {"duration": (0.1, 2.0, False)},
}
#: The vehicle tasks (``env_core``'s ``Task::preset``), each tuned on its own training set.
TASKS = tuple(_native.VEHICLE_TASKS)
#: Control periods per step while tuning: the baseline, metrics and termination still run
#: every period (the residual action is 0), so the costs are those of ``action_repeat = 1``.
_REPEAT = 10


def paper_settings(baseline: str, task: str) -> dict[str, float]:
    """The paper's settings of ``baseline`` for ``task`` that the tuner changes (:data:`SPACES`):
    the core's defaults of the baseline on the task (``baselines::default_settings``)."""
    defaults = json.loads(_native.baseline_settings_json(baseline, task))
    return {name: defaults[name] for name in SPACES[baseline]}


def training_options(task: str, baseline: str, settings: dict[str, Any] | None) -> dict[str, Any]:
    """The environment options of the training set (the task's randomisation)."""
    return {
        "task": task,
        "randomization": json.loads(_native.task_randomization_json(task)),
        "action_mode": "residual",
        "residual_controller": baseline,
        "residual_settings": settings,
        "action_repeat": _REPEAT,
        "threads": 1,
    }


def episode_costs(options: dict[str, Any], num_envs: int, seed: int) -> np.ndarray:
    """The cost ``J`` of the first episode of each of ``num_envs`` envs (zero actions)."""
    env = _native.VecEnv(json.dumps(options), num_envs, seed)
    env.reset(seed)
    costs = np.full(num_envs, np.nan)
    zeros = np.zeros(num_envs, dtype=np.float32)
    while np.isnan(costs).any():
        _, _, term, trunc, info = env.step(zeros)
        done = (term | trunc) & np.isnan(costs)
        if done.any():
            costs[done] = info["summary"]["cost"][done]
    return costs


def objective(baseline: str, task: str, settings: dict[str, Any], plants: int, seed: int) -> float:
    """Mean ``J`` over the training plants."""
    return float(episode_costs(training_options(task, baseline, settings), plants, seed).mean())


def _encode(space: dict[str, tuple[float, float, bool]], settings: dict[str, float]) -> list[float]:
    out = []
    for name, (lo, hi, log) in space.items():
        x = settings[name]
        u = (math.log(x) - math.log(lo)) / (math.log(hi) - math.log(lo)) if log else (x - lo) / (hi - lo)
        out.append(min(max(u, 0.0), 1.0))
    return out


def _decode(space: dict[str, tuple[float, float, bool]], u: Any) -> dict[str, float]:
    out = {}
    for (name, (lo, hi, log)), x in zip(space.items(), u):
        x = min(max(float(x), 0.0), 1.0)
        value = math.exp(math.log(lo) + x * (math.log(hi) - math.log(lo))) if log else lo + x * (hi - lo)
        out[name] = float(f"{value:.6g}")  # a readable file; the objective is evaluated on it
    return out


def tune(baseline: str, task: str, trials: int, seed: int, plants: int, progress: bool = False) -> dict[str, Any]:
    """Runs CMA-ES; returns the record written to the tuned file. ``progress``: a bar of the
    trials with the best training J so far (drawn when stdout is a terminal)."""
    cma = _extras.require("cma", "fit", "python -m clutch_env tune")

    if baseline not in SPACES:
        raise _options.invalid_input("baseline", f"{baseline!r}: tunable baselines are {', '.join(SPACES)}")
    if task not in TASKS:
        raise _options.invalid_input("task", f"{task!r}: one of {', '.join(TASKS)}")
    if trials < 2 or plants < 1:
        raise _options.invalid_input("trials", f"{trials} trials on {plants} plants: need >= 2 and >= 1")
    space = SPACES[baseline]
    paper = paper_settings(baseline, task)
    paper_cost = objective(baseline, task, paper, plants, seed)
    best = (paper_cost, paper)
    es = cma.CMAEvolutionStrategy(
        _encode(space, paper), 0.2,
        {"bounds": [0.0, 1.0], "seed": seed + 1, "maxfevals": trials, "verbose": -9},
    )
    used = 0
    with _progress.bar(trials, f"tune {baseline} on {task}", progress, label="best J") as bar:
        bar.update(0, value=paper_cost)
        while not es.stop() and used < trials:
            xs = es.ask()[: trials - used]
            values = []
            for x in xs:
                settings = _decode(space, x)
                value = objective(baseline, task, settings, plants, seed)
                values.append(value)
                if value < best[0]:
                    best = (value, settings)
                bar.update(value=value)
            used += len(xs)
            if len(xs) == es.popsize:
                es.tell(xs, values)
    return {
        "baseline": baseline,
        "task": task,
        "settings": best[1],
        "training": {"plants": plants, "seed": seed, "mean_cost": best[0], "paper_mean_cost": paper_cost},
        "budget": {"trials": used, "optimizer": f"CMA-ES (cma {cma.__version__}), sigma0 0.2 on [0, 1]"},
    }


def tuned_path(task: str, baseline: str, root: str | None = None) -> str:
    """Where the tuned settings of ``baseline`` for ``task`` live (the package's by default)."""
    if root is None:
        return str(resources.files("clutch_env").joinpath("tuned", task, f"{baseline}.json"))
    return os.path.join(root, task, f"{baseline}.json")


def load_tuned(task: str, baseline: str, root: str | None = None) -> dict[str, Any] | None:
    """The tuned record, or ``None`` if there is none."""
    path = tuned_path(task, baseline, root)
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def tuned_settings(task: str, baseline: str, field: str = "residual_controller", context: str = "") -> dict[str, Any]:
    """The shipped tuned settings of ``baseline`` on ``task``; ``InvalidInputError`` naming
    ``field`` (the caller's input that asked for them, after ``context``) if there are none."""
    record = load_tuned(task, baseline)
    if record is None:
        raise _options.invalid_input(
            field,
            f"{context}no tuned settings of {baseline} for {task} (run python -m clutch_env tune {baseline} --task {task})",
        )
    return record["settings"]


def over_tuned(task: str, baseline: str) -> dict[str, Any]:
    """The options of a residual action over ``baseline`` with its shipped tuned settings on
    ``task``; ``InvalidInputError`` if there are none."""
    return {"residual_controller": baseline, "residual_settings": tuned_settings(task, baseline)}


def reevaluate(record: dict[str, Any]) -> dict[str, Any]:
    """``record`` with its training costs recomputed for its settings on its plants, after a
    change to the plant that is below the tuning's resolution (e.g. the integrator): the
    settings stay those CMA-ES found, so that what was built on them (the study's residual
    policies) still fits; the record says so."""
    baseline, task, t = record["baseline"], record["task"], record["training"]
    costs = {
        "mean_cost": objective(baseline, task, record["settings"], t["plants"], t["seed"]),
        "paper_mean_cost": objective(baseline, task, paper_settings(baseline, task), t["plants"], t["seed"]),
    }
    return {
        **record,
        "training": {**t, **costs},
        "reevaluated": {
            "note": "training costs recomputed by `tune --reevaluate` after a plant change; "
                    "the settings are the CMA-ES result of the earlier plant",
            "previous": {k: t[k] for k in costs},
        },
    }


def main(args: argparse.Namespace) -> None:
    path = tuned_path(args.task, args.baseline, args.out)
    if args.reevaluate:
        old = load_tuned(args.task, args.baseline, args.out)
        if old is None:
            raise _options.invalid_input("reevaluate", f"no tuned file at {path} to re-evaluate")
        record = reevaluate(old)
    else:
        record = tune(args.baseline, args.task, args.trials, args.seed, args.plants, progress=args.progress_bar)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(record, f, indent=2, sort_keys=True)
        f.write("\n")
    t = record["training"]
    print(f"{args.baseline} on {args.task}: mean J {t['paper_mean_cost']:.4f} (paper) -> {t['mean_cost']:.4f} "
          f"(tuned, {record['budget']['trials']} trials on {t['plants']} plants); wrote {path}")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command line of ``tune``."""
    p.add_argument("baseline", choices=list(SPACES))
    p.add_argument("--task", required=True, choices=TASKS)
    p.add_argument("--trials", type=int, default=200, help="objective evaluations (CMA-ES budget; the shipped files')")
    p.add_argument("--seed", type=int, default=0, help="seed of the training plants and of CMA-ES")
    p.add_argument("--plants", type=int, default=64, help="training plants (the shipped files')")
    p.add_argument("--out", default=None, help="root of the tuned files (default: the package's tuned/)")
    p.add_argument("--reevaluate", action="store_true",
                   help="keep the file's settings and recompute its training costs (after a plant change)")
    _progress.add_argument(p)
