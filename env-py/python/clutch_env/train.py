"""``python -m clutch_env train``: train a stable-baselines3 agent on ClutchEngagement-v0.

The hyperparameters come from a YAML file in the style of rl-baselines3-zoo (one entry per
action mode, shipped defaults in ``clutch_env/hyperparams/{ppo,sac}.yml``); the environment
is the native :class:`clutch_env.sb3.ClutchVecEnv` or, with ``--remote``, the Zenoh
:class:`clutch_env.remote.RemoteVecEnv`. The run directory receives TensorBoard logs
(``tb/``), checkpoints (``checkpoints/``), the final model (``model.zip``), the observation
normaliser (``vecnormalize.pkl``) and ``run.json``: the exact environment options,
hyperparameters, seed, step count, wall time, machine, package versions and git commit of the
run. ``--resume`` continues a run from its directory. TensorBoard shows SB3's
``rollout/success_rate`` and, from :func:`EngagementMetrics`, every engagement metric.
Needs the ``train`` extra: ``pip install "./env-py[train]"``.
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


def run_dir(args: argparse.Namespace) -> str:
    """The run directory: ``--out``, else ``runs/<algo>_<mode>`` (one per algorithm and mode)."""
    return args.out or os.path.join("runs", f"{args.algo}_{args.mode}")


def versions() -> dict[str, str | None]:
    """The versions of the packages a run depends on (``None``: not installed)."""
    from importlib import metadata

    out: dict[str, str | None] = {}
    for name in ("clutch_env", "stable-baselines3", "torch", "gymnasium", "numpy", "eclipse-zenoh"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_commit(path: str | None = None) -> str | None:
    """The commit of the clone this package was built from or run in (``None`` outside one);
    ``+dirty`` when the work tree has changes."""
    import subprocess

    for where in (path, os.path.dirname(os.path.abspath(__file__)), os.getcwd()):
        if where is None:
            continue
        try:
            head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True,
                                  text=True, timeout=10)
            if head.returncode != 0:
                continue
            dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=where,
                                   capture_output=True, text=True, timeout=10).stdout.strip()
            return head.stdout.strip() + ("+dirty" if dirty else "")
        except (OSError, subprocess.SubprocessError):
            return None
    return None


def _resume_point(out: str, algo: str, mode: str) -> tuple[str, str | None]:
    """The model to resume from in ``out`` (the final ``model.zip``, else the newest
    checkpoint) and its normaliser (``None`` if the run had none)."""
    import glob
    import re

    final = os.path.join(out, "model.zip")
    if os.path.exists(final):
        norm = os.path.join(out, "vecnormalize.pkl")
        return final, norm if os.path.exists(norm) else None
    steps = lambda f: int(re.search(r"_(\d+)_steps", f).group(1))  # noqa: E731
    ckpts = sorted(glob.glob(os.path.join(out, "checkpoints", f"{algo}_{mode}_*_steps.zip")), key=steps)
    if not ckpts:
        raise FileNotFoundError(f"--resume: {out} has no model.zip and no checkpoint")
    n = steps(ckpts[-1])
    norm = os.path.join(out, "checkpoints", f"{algo}_{mode}_vecnormalize_{n}_steps.pkl")
    return ckpts[-1], norm if os.path.exists(norm) else None


def train(args: argparse.Namespace) -> dict[str, Any]:
    """Runs one training (or, with ``--resume``, continues one); returns ``run.json``."""
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    out = run_dir(args)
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
    os.makedirs(out, exist_ok=True)
    # The batch writes Monitor's episode records itself (no VecMonitor).
    venv = make_vec_env(n_envs, args.seed, env_options, args.remote)
    algo_cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[args.algo]
    tb = os.path.join(out, "tb")
    resumed_from = None
    if args.resume:
        model_path, norm_path = _resume_point(out, args.algo, args.mode)
        if norm_path is not None:
            venv = VecNormalize.load(norm_path, venv)
        model = algo_cls.load(model_path, env=venv, tensorboard_log=tb)
        resumed_from = {"model": model_path, "timesteps": int(model.num_timesteps)}
        normalize = norm_path is not None
    else:
        if normalize:
            venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=hp.get("gamma", 0.99))
        model = algo_cls(policy, venv, seed=args.seed, verbose=0, tensorboard_log=tb, **hp)
    checkpoints = CheckpointCallback(
        save_freq=max(1, args.checkpoint_every // n_envs),
        save_path=os.path.join(out, "checkpoints"),
        name_prefix=f"{args.algo}_{args.mode}",
        save_vecnormalize=normalize,
    )
    start = time.time()
    callbacks = [checkpoints, EngagementMetrics()]
    if args.max_minutes is not None:
        callbacks.append(WallClockLimit(60.0 * args.max_minutes))
    remaining = max(0, total - int(model.num_timesteps)) if args.resume else total
    model.learn(total_timesteps=remaining, callback=callbacks, progress_bar=args.progress_bar,
                reset_num_timesteps=not args.resume, tb_log_name=f"{args.algo}_{args.mode}")
    wall = time.time() - start
    model.save(os.path.join(out, "model.zip"))
    if normalize:
        venv.save(os.path.join(out, "vecnormalize.pkl"))
    run = {
        "algo": args.algo,
        "mode": args.mode,
        "seed": args.seed,
        "total_timesteps": int(model.num_timesteps),
        "requested_timesteps": total,
        "n_envs": n_envs,
        "wall_time_s": round(wall, 1),
        "resumed_from": resumed_from,
        "env_options": env_options,
        "hyperparams": {**hp, "policy": policy, "normalize": normalize, "policy_kwargs": str(hp.get("policy_kwargs"))},
        "remote": args.remote,
        "versions": versions(),
        "git_commit": git_commit(),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(), "torch_threads": args.torch_threads},
    }
    with open(os.path.join(out, "run.json"), "w") as f:
        json.dump(run, f, indent=2)
    venv.close()
    return run


#: Final-info entries logged to TensorBoard by :func:`EngagementMetrics` (``engagement/<key>``).
LOGGED_METRICS = (
    "engagement_time", "dissipated_energy", "peak_jerk", "rms_jerk", "shuffle", "lurch",
    "min_engine_speed", "time_above_limiter", "clamp_load_rms_error", "duration",
)


def EngagementMetrics():
    """A callback that logs, at each rollout's end (or every 1000 calls for off-policy
    algorithms), the mean of every engagement metric of the episodes that ended since
    (``engagement/<metric>``; SI units, energy in J), their success rate
    (``engagement/success_rate``) and failure rates (``engagement/failure_<name>``). SB3
    itself logs ``rollout/success_rate`` from ``is_success``."""
    from stable_baselines3.common.callbacks import BaseCallback

    from ._infos import FAILURES

    class _Metrics(BaseCallback):
        def _on_training_start(self) -> None:
            self._ended: list[dict[str, Any]] = []

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                if "is_success" in info:
                    self._ended.append(info)
            if self.n_calls % 1000 == 0 and not hasattr(self.model, "n_steps"):
                self._flush()
            return True

        def _on_rollout_end(self) -> None:
            if hasattr(self.model, "n_steps"):
                self._flush()

        def _flush(self) -> None:
            if not self._ended:
                return
            import numpy as np

            self.logger.record("engagement/success_rate", float(np.mean([i["is_success"] for i in self._ended])))
            for name in FAILURES[1:]:
                rate = float(np.mean([i["failure"] == name for i in self._ended]))
                self.logger.record(f"engagement/failure_{name}", rate)
            for key in LOGGED_METRICS:
                values = [i[key] for i in self._ended if key in i]
                if values:
                    self.logger.record(f"engagement/{key}", float(np.mean(values)))
            self._ended = []

    return _Metrics()


def main(args: argparse.Namespace) -> None:
    run = train(args)
    print(f"trained {run['algo']} ({run['mode']}) for {run['total_timesteps']} steps in {run['wall_time_s']} s -> {run_dir(args)}")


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
    p.add_argument("--algo", choices=ALGOS, default="ppo", help="algorithm")
    p.add_argument("--mode", choices=MODES, default="residual", help="action mode")
    p.add_argument("--seed", type=int, default=0, help="seed of the model and the envs")
    p.add_argument("--total-steps", type=int, default=None, help="None: n_timesteps of the hyperparameters")
    p.add_argument("--n-envs", type=int, default=None, help="None: n_envs of the hyperparameters")
    p.add_argument("--hyperparams", default=None, help="YAML file (default: the shipped one)")
    p.add_argument("--env-options", default=None, help="JSON object of extra environment options")
    p.add_argument("--remote", nargs="+", default=None, metavar="ENDPOINT", help="train on Zenoh servers")
    p.add_argument("--out", default=None, help="run directory (None: runs/<algo>_<mode>)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in the run directory (model.zip or its newest checkpoint) up to the total steps")
    p.add_argument("--checkpoint-every", type=int, default=250_000, help="environment steps")
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--max-minutes", type=float, default=None, help="stop training after this wall time")
    p.add_argument("--progress-bar", action=argparse.BooleanOptionalAction, default=True)
