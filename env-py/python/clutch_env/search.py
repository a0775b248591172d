"""``python -m clutch_env search``: CMA-ES on a trained policy's deterministic cost.

PPO improves the *stochastic* policy: around a tuned base its exploration noise costs more
than the whole achievable headroom, so its largest gradient is "make my noise cheaper", which
the deterministic policy then pays for (BENCHMARKS.md, "Exploration noise masks the
deterministic policy's cost"). This command optimises what is evaluated instead: the mean J
of the deterministic policy over the task's plants, with CMA-ES (the ``cma`` package) over the
parameters of a trained run's actor, starting from them.

Each generation draws ``--plants`` training plants (the nominal one and plants drawn from the
task's randomisation with seed ``--plant-seed`` + generation: neither the validation draw's
4242 nor the held-out 777), and steps every candidate on the same plants (common random
numbers: the ranking compares policies, not draws) as one native batch. Every
``--validate-every`` generations the distribution's mean is scored on ``train``'s validation
draw (``--validation-plants`` of seed 4242); the output run holds the best one found there,
never worse on that draw than the run it started from (its score is the first). The held-out
evaluation never sees a plant the search used.

``--layers head`` (default) searches the output layer of the actor's mean (full CMA-ES, the
hidden features fixed); ``--layers all`` every layer (separable CMA-ES: its diagonal
covariance keeps a generation's cost linear in the parameters).

The run directory (``--out``) is a trained run like ``train``'s (``model.zip``,
``vecnormalize.pkl``, ``run.json`` with a ``search`` record, ``search.csv`` of the
generations, ``validation.csv``), so ``evaluate`` and the study scripts read it unchanged.
The search's state is saved at every validation (``search_state.pkl``): the same command
resumes an interrupted search where that left it, and a larger ``--generations`` extends a
finished one, drawing exactly what an uninterrupted search would.
It supports sbx and SB3 PPO runs of MLP actors without observation history or privileged
critic (their observation wrappers are not re-implemented here). Needs the ``fit`` extra
(``cma``) and the ``train`` extra.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
import time
from typing import Any

import numpy as np

from . import _extras, _options, evaluate, train
from .policy import Policy

LAYERS = ("head", "all")
#: Seeds of the training plants: generation ``g`` draws with ``plant_seed + g``.
PLANT_SEED = 1_000_000


class Actor:
    """The mean of a trained MLP actor as float64 arrays: ``tanh`` hidden layers, a linear
    output, clipped to the action space [-1, 1] (what ``predict(deterministic=True)`` returns),
    evaluated for many parameter vectors at once."""

    def __init__(self, model: Any, backend: str):
        self.backend = backend
        if backend == "sbx":
            params = model.policy.actor_state.params["params"]
            names = sorted((k for k in params if k.startswith("Dense_")), key=lambda k: int(k.split("_")[1]))
            self.weights = [np.asarray(params[k]["kernel"], np.float64) for k in names]
            self.biases = [np.asarray(params[k]["bias"], np.float64) for k in names]
            self._names = names
        else:
            import torch

            if any(not isinstance(m, (torch.nn.Linear, torch.nn.Tanh)) for m in model.policy.mlp_extractor.policy_net):
                raise _options.invalid_input("run", "the actor is not a tanh MLP (activation_fn must be Tanh)")
            linears = _torch_linears(model)
            self.weights = [m.weight.detach().numpy().T.astype(np.float64) for m in linears]
            self.biases = [m.bias.detach().numpy().astype(np.float64) for m in linears]
        if self.weights[-1].shape[1] != 1:
            raise _options.invalid_input("run", f"action dimension {self.weights[-1].shape[1]}: search takes one action")

    def _chosen(self, layers: str) -> range:
        """The indices of the searched layers: the output layer, or every layer."""
        n = len(self.weights)
        return range(n) if layers == "all" else range(n - 1, n)

    def vector(self, layers: str) -> np.ndarray:
        """The searched parameters, flattened: the output layer's, or every layer's."""
        return np.concatenate([np.concatenate([self.weights[i].ravel(), self.biases[i]]) for i in self._chosen(layers)])

    def unflatten(self, x: np.ndarray, layers: str) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """``(P, n)`` vectors as per-layer ``(P, in, out)`` weights and ``(P, out)`` biases
        (the layers not searched broadcast from the run's)."""
        p = len(x)
        weights = [np.broadcast_to(w, (p, *w.shape)) for w in self.weights]
        biases = [np.broadcast_to(b, (p, *b.shape)) for b in self.biases]
        k = 0
        for i in self._chosen(layers):
            n_w, n_b = self.weights[i].size, self.biases[i].size
            weights[i] = x[:, k:k + n_w].reshape(p, *self.weights[i].shape)
            biases[i] = x[:, k + n_w:k + n_w + n_b]
            k += n_w + n_b
        if k != x.shape[1]:
            raise _options.invalid_input("parameters", f"{x.shape[1]} values: the actor's {layers} take {k}")
        return weights, biases

    def act(self, obs: np.ndarray, weights: list[np.ndarray], biases: list[np.ndarray]) -> np.ndarray:
        """Actions ``(P * M, 1)`` of ``P`` actors on ``obs`` ``(P * M, d)`` (block ``p`` of
        ``M`` envs acts with actor ``p``)."""
        p = len(weights[0])
        h = obs.reshape(p, -1, obs.shape[1]).astype(np.float64)
        for i, (w, b) in enumerate(zip(weights, biases)):
            h = np.matmul(h, w) + b[:, None, :]
            if i < len(weights) - 1:
                h = np.tanh(h)
        return np.clip(h.reshape(-1, 1), -1.0, 1.0).astype(np.float32)

    def write(self, model: Any, x: np.ndarray, layers: str) -> None:
        """Puts the parameters ``x`` into ``model``'s actor."""
        weights, biases = self.unflatten(x[None], layers)
        if self.backend == "sbx":
            import jax.numpy as jnp

            def put(params: dict[str, Any]) -> None:
                for name, w, b in zip(self._names, weights, biases):
                    params[name] = {**params[name], "kernel": jnp.asarray(w[0], jnp.float32),
                                    "bias": jnp.asarray(b[0], jnp.float32)}

            train.update_sbx_actor(model, put)
            return
        import torch

        with torch.no_grad():
            for m, w, b in zip(_torch_linears(model), weights, biases):
                m.weight.copy_(torch.as_tensor(w[0].T, dtype=m.weight.dtype))
                m.bias.copy_(torch.as_tensor(b[0], dtype=m.bias.dtype))


def _torch_linears(model: Any) -> list[Any]:
    """The linear layers of an SB3 actor's mean, input to output (``Actor`` reads and writes them)."""
    import torch

    linears = [m for m in model.policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    return [*linears, model.policy.action_net]


def costs(policy: Policy, actor: Actor, x: np.ndarray, layers: str, plants: list[dict[str, Any]],
          task: str) -> np.ndarray:
    """``(P, M)``: the cost J of the first episode of each of ``P`` candidates on each of the
    ``M`` plants, all stepped as one native batch (the run's frozen observation normaliser)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from .sb3 import native_batch

    weights, biases = actor.unflatten(x, layers)
    venv = policy.make_env([p for _ in range(len(x)) for p in plants], task)
    native = native_batch(venv)
    normalize = venv.normalize_obs if isinstance(venv, VecNormalize) else (lambda o: o)
    obs = venv.reset()
    cost = np.full(len(x) * len(plants), np.nan)
    while np.isnan(cost).any():
        raw, _, terminated, truncated, info = native.step(actor.act(obs, weights, biases), True)
        ended = (terminated | truncated) & np.isnan(cost)
        if ended.any():
            cost[ended] = info["summary"]["cost"][ended]
        obs = normalize(raw)
    venv.close()
    if not np.isfinite(cost).all():
        raise FloatingPointError("search: an episode's cost is not finite")
    return cost.reshape(len(x), len(plants))


def search(
    run: str,
    out: str,
    *,
    generations: int = 200,
    popsize: int = 16,
    plants: int = 32,
    sigma0: float = 0.02,
    layers: str = "head",
    validate_every: int = 10,
    validation_plants: int = 64,
    plant_seed: int = PLANT_SEED,
    seed: int = 0,
    command: str | None = None,
    log: Any = print,
) -> dict[str, Any]:
    """CMA-ES on the deterministic cost of ``run``'s actor; writes the best validated policy
    as the run ``out`` and returns its ``search`` record."""
    _extras.require("cma", "fit", "search")
    import cma

    if layers not in LAYERS:
        raise _options.invalid_input("layers", f"{layers!r}: one of {', '.join(LAYERS)}")
    for name, value, lo, hi in (("generations", generations, 1, 100_000), ("popsize", popsize, 4, 256),
                                ("plants", plants, 1, 1024), ("validate_every", validate_every, 1, 100_000),
                                ("validation_plants", validation_plants, 1, 1000)):
        _options.check_count(value, name, lo, hi)
    if popsize * plants > 16_384:
        raise _options.invalid_input("plants", f"{plants} with popsize {popsize}: at most 16384 envs per batch")
    if not (np.isfinite(sigma0) and 0.0 < sigma0 <= 1.0):
        raise _options.invalid_input("sigma0", f"{sigma0!r}: must be within (0, 1]")
    with open(os.path.join(run, "run.json")) as f:
        record = json.load(f)
    if record["algo"] != "ppo" or record.get("history") or record.get("privileged"):
        raise _options.invalid_input(
            "run", f"{run}: search takes PPO runs of MLP actors without history or privileged critic")
    task = record["env_options"].get("task")
    if task is None:
        raise _options.invalid_input("run", f"{run}: not a task's run (no env_options.task)")
    if os.path.abspath(out) == os.path.abspath(run):
        raise _options.invalid_input("out", f"{out}: must not be the run searched from")

    policy = Policy(run, task)
    actor = Actor(policy.model, record.get("backend", "sb3"))
    x0 = actor.vector(layers)
    options = {"popsize": popsize, "seed": seed + 1, "verbose": -9}
    if layers == "all":
        options["CMA_diagonal"] = True
    es = cma.CMAEvolutionStrategy(x0, sigma0, options)
    validation = evaluate.task_scenarios(task, validation_plants, train.VALIDATION_SEED)

    def validate(x: np.ndarray) -> float:
        return float(costs(policy, actor, x[None], layers, [s["params"] for s in validation], task).mean())

    settings = {"from": os.path.abspath(run), "layers": layers, "popsize": popsize, "plants": plants,
                "sigma0": sigma0, "plant_seed": plant_seed, "seed": seed, "validation_plants": validation_plants,
                "validate_every": validate_every}
    os.makedirs(out, exist_ok=True)
    state_path = os.path.join(out, "search_state.pkl")
    state = _resumed(state_path, settings)
    if state is None:
        start = validate(x0)
        state = {"settings": settings, "es": es, "generation": 0, "best": (start, x0.copy(), 0),
                 "curve": [(0, start)], "wall_time_s": 0.0}
        with open(os.path.join(out, "search.csv"), "w") as f:
            f.write("generation,mean_cost,best_cost,sigma\n")
        log(f"search {task}: {len(x0)} parameters, validation J at the start {start:.4f}")
    else:
        es = state["es"]
        np.random.set_state(state["numpy_random"])
        _truncate(os.path.join(out, "search.csv"), state["generation"])
        log(f"search {task}: resumed at generation {state['generation']}")
    started = time.time() - state["wall_time_s"]
    with open(os.path.join(out, "search.csv"), "a") as f:
        for g in range(state["generation"] + 1, generations + 1):
            # The nominal plant and plants - 1 drawn ones (the draw needs at least one env).
            drawn = evaluate.task_scenarios(task, max(plants - 1, 1), plant_seed + g)[:plants]
            xs = np.asarray(es.ask())
            j = costs(policy, actor, xs, layers, [s["params"] for s in drawn], task).mean(axis=1)
            es.tell(list(xs), list(j))
            f.write(f"{g},{j.mean():.6f},{j.min():.6f},{es.sigma:.6g}\n")
            f.flush()
            if g % validate_every == 0 or g == generations:
                v = validate(np.asarray(es.mean))
                state["curve"].append((g, v))
                if v < state["best"][0]:
                    state["best"] = (v, np.asarray(es.mean).copy(), g)
                # cma samples from NumPy's global generator: its state resumes with the search's.
                state.update(es=es, generation=g, wall_time_s=time.time() - started,
                             numpy_random=np.random.get_state())
                _save(state_path, state)
                log(f"generation {g}: candidates' mean J {j.mean():.4f}, validation J of the mean {v:.4f} "
                    f"(best {state['best'][0]:.4f} at {state['best'][2]}), sigma {es.sigma:.4g}")
    best_cost, best_x, best_gen = state["best"]
    curve = state["curve"]

    actor.write(policy.model, best_x, layers)
    policy.model.save(os.path.join(out, "model.zip"))
    if policy.vecnormalize_path is not None:
        shutil.copy(policy.vecnormalize_path, os.path.join(out, "vecnormalize.pkl"))
    with open(os.path.join(out, "validation.csv"), "w") as f:
        f.write("generation,mean_cost\n" + "".join(f"{g},{v:.6f}\n" for g, v in curve))
    found = {
        "from": shown(run), "optimizer": f"CMA-ES (cma {cma.__version__})", "layers": layers,
        "parameters": int(len(x0)), "generations": generations, "popsize": popsize, "plants": plants,
        "sigma0": sigma0, "plant_seed": plant_seed, "seed": seed,
        "episodes": generations * popsize * plants, "wall_time_s": round(state["wall_time_s"], 1),
        "validation": {"plants": validation_plants, "seed": train.VALIDATION_SEED, "every": validate_every,
                       "start_cost": curve[0][1], "best_cost": best_cost, "best_generation": best_gen},
        "command": command,
    }
    record = {**record, "search": found}
    record.pop("selected", None)
    with open(os.path.join(out, "run.json"), "w") as f:
        json.dump(record, f, indent=1)
        f.write("\n")
    return found


def shown(path: str) -> str:
    """``path`` relative to the working directory when it lies below it (a record that does not
    name the machine's directories), else absolute."""
    rel = os.path.relpath(path)
    return rel if not rel.startswith("..") else os.path.abspath(path)


def _resumed(path: str, settings: dict[str, Any]) -> dict[str, Any] | None:
    """The saved state of a search into the same directory with the same settings (``None``
    when there is none); another search's state is refused, not overwritten."""
    import pickle

    if not os.path.exists(path):
        return None
    with open(path, "rb") as f:
        state = pickle.load(f)
    if state["settings"] != settings:
        changed = sorted(k for k in settings if state["settings"].get(k) != settings[k])
        raise _options.invalid_input(
            "out", f"{os.path.dirname(path)}: holds a search with other {', '.join(changed)} (a new --out, or the same settings to resume)")
    return state


def _save(path: str, state: dict[str, Any]) -> None:
    """Writes the state atomically: an interrupted write never leaves a broken file."""
    import pickle

    with open(path + ".tmp", "wb") as f:
        pickle.dump(state, f)
    os.replace(path + ".tmp", path)


def _truncate(path: str, generation: int) -> None:
    """Drops the lines of ``search.csv`` after ``generation`` (written before an interruption)."""
    with open(path) as f:
        lines = f.read().splitlines()
    with open(path, "w") as f:
        f.write("\n".join(lines[:generation + 1]) + "\n")


def main(args: argparse.Namespace) -> None:
    command = "python -m clutch_env search " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    found = search(args.run, args.out, generations=args.generations, popsize=args.popsize, plants=args.plants,
                   sigma0=args.sigma0, layers=args.layers, validate_every=args.validate_every,
                   validation_plants=args.validation_plants, plant_seed=args.plant_seed, seed=args.seed,
                   command=command)
    v = found["validation"]
    print(f"validation J {v['start_cost']:.4f} -> {v['best_cost']:.4f} (generation {v['best_generation']}) -> {args.out}")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command line of ``search``."""
    p.add_argument("--run", required=True, help="trained run directory to start from (sbx or SB3 PPO, MLP)")
    p.add_argument("--out", required=True, help="output run directory")
    p.add_argument("--generations", type=int, default=200)
    p.add_argument("--popsize", type=int, default=16)
    p.add_argument("--plants", type=int, default=32, help="training plants per generation (the nominal one and drawn ones)")
    p.add_argument("--sigma0", type=float, default=0.02, help="CMA-ES initial step size (parameter units)")
    p.add_argument("--layers", default="head", choices=LAYERS)
    p.add_argument("--validate-every", type=int, default=10, help="generations between validations of the mean")
    p.add_argument("--validation-plants", type=int, default=64)
    p.add_argument("--plant-seed", type=int, default=PLANT_SEED, help="generation g draws its plants with this + g")
    p.add_argument("--seed", type=int, default=0, help="seed of CMA-ES")
