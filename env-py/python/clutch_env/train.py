"""``python -m clutch_env train``: train a stable-baselines3 agent on ClutchEngagement-v0.

The hyperparameters come from a YAML file in the style of rl-baselines3-zoo (one entry per
action mode, shipped defaults in ``clutch_env/hyperparams/{ppo,sac}.yml``); the environment
is the native :class:`clutch_env.sb3.ClutchVecEnv` or, with ``--remote``, the Zenoh
:class:`clutch_env.remote.RemoteVecEnv`. The run directory receives TensorBoard logs
(``tb/``), checkpoints (``checkpoints/``), the final model (``model.zip``), the observation
normaliser (``vecnormalize.pkl``) and ``run.json``: the exact environment options,
hyperparameters, seed, step count, wall time and machine of the run.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import platform
import time
from importlib import resources
from typing import Any

ALGOS = ("ppo", "sac")
MODES = ("residual", "direct")


def load_hyperparams(algo: str, mode: str, path: str | None = None) -> dict[str, Any]:
    """The hyperparameters of ``algo`` in ``mode`` from ``path`` or the shipped file."""
    import yaml

    if path is None:
        text = resources.files("clutch_env").joinpath(f"hyperparams/{algo}.yml").read_text()
        where = f"clutch_env/hyperparams/{algo}.yml"
    else:
        with open(path) as f:
            text = f.read()
        where = path
    table = yaml.safe_load(text)
    if not isinstance(table, dict) or mode not in table:
        raise ValueError(f"{where}: no entry `{mode}` (entries: {sorted(table or {})})")
    return dict(table[mode])


def make_vec_env(num_envs: int, seed: int, options: dict[str, Any], remote: list[str] | None):
    """The training vector env: native, or sharded over Zenoh servers."""
    if remote:
        from .remote import RemoteVecEnv

        return RemoteVecEnv(endpoints=remote, num_envs=num_envs, seed=seed, **options)
    from .sb3 import ClutchVecEnv

    return ClutchVecEnv(num_envs, seed=seed, **options)


def train(args: argparse.Namespace) -> dict[str, Any]:
    """Runs one training; returns the contents of ``run.json``."""
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    hp = load_hyperparams(args.algo, args.mode, args.hyperparams)
    env_options = dict(hp.pop("env_options", {}))
    env_options.update(json.loads(args.env_options) if args.env_options else {})
    n_envs = int(args.n_envs or hp.pop("n_envs", 8))
    hp.pop("n_envs", None)
    total = int(args.total_steps or hp.pop("n_timesteps"))
    hp.pop("n_timesteps", None)
    normalize = bool(hp.pop("normalize", True))
    policy = hp.pop("policy", "MlpPolicy")
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = _parse_policy_kwargs(hp["policy_kwargs"])
    torch.set_num_threads(max(1, args.torch_threads))
    os.makedirs(args.out, exist_ok=True)
    # The batch writes Monitor's episode records itself (no VecMonitor).
    venv = make_vec_env(n_envs, args.seed, env_options, args.remote)
    if normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=hp.get("gamma", 0.99))
    algo_cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[args.algo]
    model = algo_cls(policy, venv, seed=args.seed, verbose=0, tensorboard_log=os.path.join(args.out, "tb"), **hp)
    checkpoints = CheckpointCallback(
        save_freq=max(1, args.checkpoint_every // n_envs),
        save_path=os.path.join(args.out, "checkpoints"),
        name_prefix=f"{args.algo}_{args.mode}",
        save_vecnormalize=normalize,
    )
    start = time.time()
    callbacks = [checkpoints]
    if args.max_minutes is not None:
        callbacks.append(WallClockLimit(60.0 * args.max_minutes))
    model.learn(total_timesteps=total, callback=callbacks, progress_bar=args.progress_bar)
    wall = time.time() - start
    model.save(os.path.join(args.out, "model.zip"))
    if normalize:
        venv.save(os.path.join(args.out, "vecnormalize.pkl"))
    run = {
        "algo": args.algo,
        "mode": args.mode,
        "seed": args.seed,
        "total_timesteps": int(model.num_timesteps),
        "requested_timesteps": total,
        "n_envs": n_envs,
        "wall_time_s": round(wall, 1),
        "env_options": env_options,
        "hyperparams": {**hp, "policy": policy, "normalize": normalize, "policy_kwargs": str(hp.get("policy_kwargs"))},
        "remote": args.remote,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(), "torch_threads": args.torch_threads},
    }
    with open(os.path.join(args.out, "run.json"), "w") as f:
        json.dump(run, f, indent=2)
    venv.close()
    return run


def main(args: argparse.Namespace) -> None:
    run = train(args)
    print(f"trained {run['algo']} ({run['mode']}) for {run['total_timesteps']} steps in {run['wall_time_s']} s -> {args.out}")


def WallClockLimit(seconds: float):
    """A callback that ends training once ``seconds`` of wall time have passed."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _Limit(BaseCallback):
        def _on_training_start(self) -> None:
            self._deadline = time.time() + seconds

        def _on_step(self) -> bool:
            return time.time() < self._deadline

    return _Limit()


def _parse_policy_kwargs(text: str) -> dict[str, Any]:
    """``"dict(net_arch=[64, 64], log_std_init=-1)"`` (zoo style) as a dict, without eval."""
    tree = ast.parse(text.strip(), mode="eval").body
    if not (isinstance(tree, ast.Call) and getattr(tree.func, "id", None) == "dict" and not tree.args):
        raise ValueError(f"policy_kwargs `{text}`: expected dict(key=value, ...)")
    return {kw.arg: ast.literal_eval(kw.value) for kw in tree.keywords}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command line of ``train``."""
    p.add_argument("--algo", choices=ALGOS, default="ppo")
    p.add_argument("--mode", choices=MODES, default="residual", help="action mode")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--total-steps", type=int, default=None, help="default: n_timesteps of the hyperparameters")
    p.add_argument("--n-envs", type=int, default=None)
    p.add_argument("--hyperparams", default=None, help="YAML file (default: the shipped one)")
    p.add_argument("--env-options", default=None, help="JSON object of extra environment options")
    p.add_argument("--remote", nargs="+", default=None, metavar="ENDPOINT", help="train on Zenoh servers")
    p.add_argument("--out", default="runs/ppo_residual", help="run directory")
    p.add_argument("--checkpoint-every", type=int, default=250_000, help="environment steps")
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--max-minutes", type=float, default=None, help="stop training after this wall time")
    p.add_argument("--progress-bar", action=argparse.BooleanOptionalAction, default=True)
