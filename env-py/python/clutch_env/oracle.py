"""``python -m clutch_env oracle``: the achievable bound of a task's held-out plants.

For each plant of a task's held-out set (:func:`clutch_env.heldout.task_scenarios`: the
nominal plant and ``--plants`` plants drawn with ``--seed``), CMA-ES (the ``cma`` package)
optimises an open-loop action profile *knowing the plant*:

- ``--mode residual`` (default): a residual profile added to the base controller (``--base``,
  with its shipped tuned settings on the task; default tuned slip control), so that the
  optimum is at least as good as the base itself (the zero profile is the first candidate);
- ``--mode direct``: a coil-current profile with no controller at all.

A profile is ``--knots`` values in [-1, 1] at equally spaced times over the task's time limit,
interpolated linearly at every agent step (the environment's action). Each CMA-ES population
is stepped as one native batch (``--popsize`` envs per plant, ``--batch-plants`` plants at a
time). The bound ``J_oracle`` of a plant is the lowest cost found, never above ``J_base``
(the zero profile's); the file records every plant's ``J_base``, ``J_oracle`` and profile, the
budget and the command, and ``evaluate`` reads it to report the headroom each policy closes:
``(J_base − J_policy) / (J_base − J_oracle)``.

The shipped files (``clutch_env/oracle/<task>.json``) reproduce from the command they record.
Needs the ``fit`` extra (``cma``).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from importlib import resources
from typing import Any

import numpy as np

from . import _native, _options, _progress, tune
from .heldout import task_scenarios

MODES = ("residual", "direct")


def task_options(task: str, base: str, mode: str) -> dict[str, Any]:
    """The environment options the oracle optimises in: the task's registered agent step
    (``action_repeat`` 5) and, in residual mode, ``base`` with its shipped tuned settings."""
    if task not in tune.TASKS:
        raise _options.invalid_input("task", f"{task!r}: one of {', '.join(tune.TASKS)}")
    if mode not in MODES:
        raise _options.invalid_input("mode", f"{mode!r}: one of {', '.join(MODES)}")
    options: dict[str, Any] = {"task": task, "action_mode": mode, "action_repeat": 5}
    if mode == "residual":
        options.update(tune.over_tuned(task, base))
    return options


def interpolation(knots: int, steps: int, agent_dt: float, horizon: float) -> np.ndarray:
    """``(steps, knots)``: the weights of linear interpolation between the knots (equally
    spaced over ``[0, horizon]``) at the start of each agent step."""
    t = np.minimum(np.arange(steps) * agent_dt, horizon)
    pos = t / horizon * (knots - 1)
    lo = np.minimum(np.floor(pos).astype(int), knots - 2)
    frac = pos - lo
    w = np.zeros((steps, knots))
    w[np.arange(steps), lo] = 1.0 - frac
    w[np.arange(steps), lo + 1] = frac
    return w


class ProfileBatch:
    """Episodes of open-loop profiles on given plants, one native batch per call."""

    def __init__(self, options: dict[str, Any], knots: int, threads: int = 1):
        if not 2 <= knots <= 200:
            raise _options.invalid_input("knots", f"{knots}: must be within 2..200")
        self.options = dict(options, threads=threads)
        probe = _native.VecEnv(json.dumps(self.options), 1, 0)
        cfg = json.loads(probe.config_json)
        self.agent_dt = cfg["control_period"] * cfg["action_repeat"]
        self.horizon = cfg["time_limit"]
        self.steps = int(np.ceil(self.horizon / self.agent_dt)) + 1
        self.knots = knots
        self.weights = interpolation(knots, self.steps, self.agent_dt, self.horizon)

    def costs(self, plants: list[dict[str, Any]], profiles: np.ndarray) -> np.ndarray:
        """The cost ``J`` of the first episode of each ``(plant, profile)`` pair."""
        n = len(plants)
        if profiles.shape != (n, self.knots) or not np.isfinite(profiles).all():
            raise _options.invalid_input("profiles", f"shape {profiles.shape}: must be ({n}, {self.knots}), finite")
        env = _native.VecEnv(json.dumps(dict(self.options, fixed_plants=plants)), n, 0)
        env.reset(0)
        actions = np.clip(profiles @ self.weights.T, -1.0, 1.0).astype(np.float32)  # (n, steps)
        cost = np.full(n, np.nan)
        k = 0
        while np.isnan(cost).any():
            _, _, term, trunc, info = env.step(np.ascontiguousarray(actions[:, min(k, self.steps - 1)]))
            done = (term | trunc) & np.isnan(cost)
            if done.any():
                cost[done] = info["summary"]["cost"][done]
            k += 1
        return cost


def optimise(
    batch: ProfileBatch,
    plants: list[dict[str, Any]],
    *,
    popsize: int,
    iterations: int,
    sigma0: float,
    seed: int,
    progress: Any = None,
) -> list[dict[str, Any]]:
    """One CMA-ES per plant, all stepped together; per plant ``j_base`` (the zero profile),
    ``j_oracle`` (the best found, ≤ ``j_base``), the best ``profile`` and ``evaluations``."""
    import cma

    if not 4 <= popsize <= 512:
        raise _options.invalid_input("popsize", f"{popsize}: must be within 4..512")
    if not 1 <= iterations <= 10_000:
        raise _options.invalid_input("iterations", f"{iterations}: must be within 1..10000")
    if not 0.0 < sigma0 <= 2.0:
        raise _options.invalid_input("sigma0", f"{sigma0}: must be within (0, 2]")
    k = batch.knots
    zero = batch.costs(plants, np.zeros((len(plants), k)))
    best = [(float(j), np.zeros(k)) for j in zero]
    es = [
        cma.CMAEvolutionStrategy(np.zeros(k), sigma0, {"popsize": popsize, "bounds": [-1.0, 1.0],
                                                        "seed": seed + 1 + i, "verbose": -9})
        for i in range(len(plants))
    ]
    for _ in range(iterations):
        asked = [np.asarray(e.ask()) for e in es]
        costs = batch.costs([p for p in plants for _ in range(popsize)], np.concatenate(asked))
        for i, (e, xs) in enumerate(zip(es, asked)):
            mine = costs[i * popsize:(i + 1) * popsize]
            e.tell(list(xs), list(mine))
            j = int(np.argmin(mine))
            if mine[j] < best[i][0]:
                best[i] = (float(mine[j]), xs[j].copy())
        if progress is not None:
            progress(float(np.mean([b[0] for b in best])), len(plants) * popsize)
    return [
        {"j_base": float(zero[i]), "j_oracle": best[i][0], "profile": [round(float(v), 6) for v in best[i][1]],
         "evaluations": 1 + popsize * iterations}
        for i in range(len(plants))
    ]


def run(
    task: str,
    plants: int,
    seed: int,
    *,
    base: str = "slip_control",
    mode: str = "residual",
    knots: int = 24,
    popsize: int = 16,
    iterations: int = 100,
    sigma0: float = 0.1,
    batch_plants: int = 8,
    threads: int = 1,
    progress_bar: bool = False,
    command: str | None = None,
) -> dict[str, Any]:
    """The oracle record of ``task``'s held-out set (``plants`` drawn with ``seed`` beside its
    nominal plant): the file that ``python -m clutch_env oracle`` writes."""
    import cma


    if not 0 <= plants <= 1000:
        raise _options.invalid_input("plants", f"{plants}: must be within 0..1000")
    if not 1 <= batch_plants <= 256:
        raise _options.invalid_input("batch_plants", f"{batch_plants}: must be within 1..256")
    # The nominal plant alone when no plant is drawn (the draw needs at least one env).
    scenarios = task_scenarios(task, max(plants, 1), seed)[:plants + 1]
    batch = ProfileBatch(task_options(task, base, mode), knots, threads)
    results: list[dict[str, Any]] = []
    with _progress.bar(len(scenarios) * popsize * iterations, f"oracle {task}", progress_bar,
                       label="mean J_oracle") as bar:
        for start in range(0, len(scenarios), batch_plants):
            chunk = scenarios[start:start + batch_plants]
            done = [r["j_oracle"] for r in results]

            def progress(mean_best: float, episodes: int, done: list[float] = done, n: int = len(chunk)) -> None:
                # The mean bound over the plants so far (a falling value: the bar keeps the lowest).
                bar.update(episodes, value=(sum(done) + mean_best * n) / (len(done) + n))

            found = optimise(batch, [s["params"] for s in chunk], popsize=popsize, iterations=iterations,
                             sigma0=sigma0, seed=seed + start, progress=progress)
            results += [{"scenario": s["name"], "randomized": s["randomized"], **r} for s, r in zip(chunk, found)]
    return {
        "task": task,
        "mode": mode,
        "base": f"{base} (tuned)" if mode == "residual" else None,
        "heldout_seed": seed,
        "plants": plants,
        "budget": {"optimizer": f"CMA-ES (cma {cma.__version__})", "knots": knots, "popsize": popsize,
                   "iterations": iterations, "sigma0": sigma0, "episodes_per_plant": 1 + popsize * iterations},
        "command": command,
        "results": results,
    }


def shipped_path(task: str) -> str:
    """Where the shipped oracle file of ``task`` lives."""
    return str(resources.files("clutch_env").joinpath("oracle", f"{task}.json"))


def load(task: str, path: str | None = None) -> dict[str, Any] | None:
    """The oracle record of ``task`` (the shipped one by default), ``None`` if there is none."""
    try:
        with open(path or shipped_path(task)) as f:
            record = json.load(f)
    except FileNotFoundError:
        return None
    if record.get("task") != task:
        raise _options.invalid_input("oracle", f"{path or shipped_path(task)}: holds task {record.get('task')!r}, not {task!r}")
    return record


def summary(record: dict[str, Any]) -> dict[str, float]:
    """Mean ``J_base``, mean ``J_oracle`` and the mean headroom ``1 − J_oracle/J_base`` over the
    randomised plants of a record."""
    rows = [r for r in record["results"] if r["randomized"]] or record["results"]
    jb = float(np.mean([r["j_base"] for r in rows]))
    jo = float(np.mean([r["j_oracle"] for r in rows]))
    return {"plants": len(rows), "j_base": jb, "j_oracle": jo, "headroom": 1.0 - jo / jb}


def main(args: argparse.Namespace) -> None:
    command = "python -m clutch_env oracle " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if len(sys.argv) > 2 else None
    record = run(args.task, args.plants, args.seed, base=args.base, mode=args.mode, knots=args.knots,
                 popsize=args.popsize, iterations=args.iterations, sigma0=args.sigma0,
                 batch_plants=args.batch_plants, threads=args.threads, progress_bar=args.progress_bar,
                 command=command)
    with open(args.out or f"oracle_{args.task}.json", "w") as f:
        json.dump(record, f, indent=1)
        f.write("\n")
    s = summary(record)
    print(f"{args.task}: {s['plants']} plants, mean J_base {s['j_base']:.4f}, mean J_oracle {s['j_oracle']:.4f}, "
          f"headroom {100 * s['headroom']:.1f} % ({record['budget']['episodes_per_plant']} episodes per plant)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command line of ``oracle``."""
    p.add_argument("--task", required=True, choices=tune.TASKS)
    p.add_argument("--plants", type=int, default=100, help="randomised plants of the held-out set (beside the nominal one)")
    p.add_argument("--seed", type=int, default=777, help="seed of the held-out plants (evaluate's --heldout-seed)")
    p.add_argument("--base", default="slip_control", help="base controller of the residual mode (its shipped tuned settings)")
    p.add_argument("--mode", default="residual", choices=MODES)
    p.add_argument("--knots", type=int, default=24)
    p.add_argument("--popsize", type=int, default=16)
    p.add_argument("--iterations", type=int, default=100)
    p.add_argument("--sigma0", type=float, default=0.1, help="CMA-ES initial step size (action units)")
    p.add_argument("--batch-plants", type=int, default=8, help="plants optimised together in one native batch")
    p.add_argument("--threads", type=int, default=1, help="threads of the native batch")
    p.add_argument("--out", default=None, help="output file (default oracle_<task>.json)")
    _progress.add_argument(p)
