"""``python -m clutch_env train``: train an agent with a stable-baselines3 API library.

Algorithms (``--algo``): ``ppo`` and ``sac``, and ``recurrent_ppo`` (sb3-contrib's
``RecurrentPPO``, an LSTM policy). Backends (``--backend``): ``sb3`` (stable-baselines3 and
sb3-contrib on PyTorch, the reference) or ``sbx`` (sbx-rl, the JAX Stable Baselines, same
API, for PPO and SAC: the fast path for large batches). ``--history K`` gives the policy the
last K observations and actions (:mod:`clutch_env.history`), so that a feedforward policy can
identify the plant; ``--privileged`` trains an asymmetric actor-critic whose critic also sees
the drawn plant (:mod:`clutch_env.privileged`; SB3's PPO). ``--task`` trains on a vehicle
task's randomisation and ``--base NAME[:tuned]`` sets the residual action's base controller.

The hyperparameters come from a YAML file in the style of rl-baselines3-zoo (one entry per
action mode, shipped defaults in ``clutch_env/hyperparams/{ppo,sac,recurrent_ppo}.yml``); the
environment is the native :class:`clutch_env.sb3.ClutchVecEnv` or, with ``--remote``, the
Zenoh :class:`clutch_env.remote.RemoteVecEnv`. The run directory receives TensorBoard logs
(``tb/``), checkpoints (``checkpoints/``), the final model (``model.zip``), the observation
normaliser (``vecnormalize.pkl``) and ``run.json``: the exact environment options,
hyperparameters, seed, step count, wall time, machine, package versions and git commit of the
run. ``--resume`` continues a run from its directory. TensorBoard shows SB3's
``rollout/success_rate`` and, from :func:`EngagementMetrics`, every engagement metric.
Needs the ``train`` extra: ``pip install "./env-py[train]"``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from collections.abc import Callable
from typing import Any

from . import _native, _options
from .policy import ALGOS, BACKENDS, algorithm_class, load_hyperparams, parse_policy_kwargs, schedules, wrap_observations

#: The validation draw of ``--validate-every`` (and of the study's model selection): the task's
#: nominal plant and this many plants drawn with this seed (neither the tuner's 0 nor evaluate's
#: held-out 777).
VALIDATION_PLANTS = 16
VALIDATION_SEED = 4242

MODES = ("residual", "direct")


def one_xla_thread() -> None:
    """Keeps sbx's learner on one thread (XLA's CPU client otherwise uses every core); takes
    effect only before ``jax`` is imported."""
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")


def backend_policy_kwargs(algo: str, backend: str, policy_kwargs: dict[str, Any] | None) -> dict[str, Any] | None:
    """``policy_kwargs`` with the backend's defaults: sbx's PPO actor initialised as SB3's
    (orthogonal, gain 0.01), so that the mean starts at 0, i.e. at the base controller (sbx's
    own default starts it tenths of an action away); an explicit ``ortho_init`` wins."""
    if backend == "sbx" and algo == "ppo":
        return {"ortho_init": True, **(policy_kwargs or {})}
    return policy_kwargs


def update_sbx_actor(model: Any, update: Callable[[dict[str, Any]], Any]) -> None:
    """Applies ``update`` (which changes a dict of the actor's top-level parameters in place) to
    an sbx policy's actor: its train state is immutable, so the parameters are replaced."""
    state = model.policy.actor_state
    params = dict(state.params["params"])
    update(params)
    model.policy.actor_state = state.replace(params={**state.params, "params": params})


def start_at_base(model: Any, backend: str) -> None:
    """Zeroes the output layer of the policy's mean (weights and bias), so that a new policy's
    mean action is 0 for every observation: with the residual action, exactly the base
    controller. An orthogonal layer of gain 0.01 (``ortho_init``) starts the mean near 0
    only for O(1) inputs; on its first observations the normaliser has not seen the pressure
    entry (tens of bar) yet, and the mean starts a sizeable correction away (validation J at
    step 0 up to 38 % above the base's in the fast-MLP study). The gradient still reaches the
    layer (it is the outer product of the error and the hidden features), so it learns."""
    if backend == "sbx":
        def zero_head(params: dict[str, Any]) -> None:
            head = max((k for k in params if k.startswith("Dense_")), key=lambda k: int(k.split("_")[1]))
            params[head] = {k: v * 0 for k, v in params[head].items()}

        update_sbx_actor(model, zero_head)
        return
    import torch

    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()


def task_options(task: str | None, base: str | None) -> dict[str, Any]:
    """The environment options of ``--task`` (the task and its randomisation) and ``--base``
    (``NAME`` with its paper settings or ``NAME:tuned`` with the task's shipped tuned ones)."""
    options: dict[str, Any] = {}
    if task is not None:
        options.update(task=task, randomization="task")
    if base is not None:
        name, _, variant = base.partition(":")
        if variant not in ("", "tuned"):
            raise _options.invalid_input("base", f"{base!r}: NAME or NAME:tuned")
        options["residual_controller"] = name
        if variant == "tuned":
            if task is None:
                raise _options.invalid_input("base", f"{base}: tuned settings need --task")
            from .tune import over_tuned

            options.update(over_tuned(task, name))
    return options


def make_vec_env(num_envs: int, seed: int, options: dict[str, Any], remote: list[str] | None, history: int = 0,
                 privileged: bool = False):
    """The training vector env: native, or sharded over Zenoh servers; with ``history`` > 0
    its observations are the last ``history`` observations and actions; with ``privileged``
    they carry the drawn plant for the critic (:mod:`clutch_env.privileged`)."""
    if remote:
        from .remote import RemoteVecEnv

        venv = RemoteVecEnv(endpoints=remote, num_envs=num_envs, seed=seed, **options)
    else:
        from .sb3 import ClutchVecEnv

        venv = ClutchVecEnv(num_envs, seed=seed, **options)
    return wrap_observations(venv, history, privileged)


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
    backend = getattr(args, "backend", "sb3")
    history = int(getattr(args, "history", 0) or 0)
    if history:
        from .history import check_length

        check_length(history)
    privileged = bool(getattr(args, "privileged", False))
    if privileged and (backend, args.algo) != ("sb3", "ppo"):
        raise _options.invalid_input("privileged", f"the privileged critic is SB3's PPO (--backend sb3 --algo ppo), not {backend} {args.algo}")
    if backend == "sbx" and args.torch_threads == 1:
        one_xla_thread()
    algo_cls = algorithm_class(args.algo, backend)
    import torch
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    out = run_dir(args)
    hp = load_hyperparams(args.algo, args.mode, args.hyperparams)
    env_options = dict(hp.pop("env_options", {}))
    env_options.update(task_options(getattr(args, "task", None), getattr(args, "base", None)))
    env_options.update(json.loads(args.env_options) if args.env_options else {})
    n_envs = int(args.n_envs or hp.pop("n_envs", 8))
    hp.pop("n_envs", None)
    total = int(args.total_steps or hp.pop("n_timesteps"))
    hp.pop("n_timesteps", None)
    normalize = bool(hp.pop("normalize", True))
    zero_head = bool(hp.pop("start_at_base", False))
    if zero_head and (args.mode != "residual" or args.algo == "sac"):
        raise _options.invalid_input("start_at_base", f"a zero mean starts at the base of the residual mode's PPO, not {args.algo} {args.mode}")
    final_log_std = hp.pop("log_std_final", None)
    if final_log_std is not None:
        if args.algo == "sac":
            raise _options.invalid_input("log_std_final", "an exploration schedule of PPO's Gaussian, not of SAC's entropy-tuned noise")
        if isinstance(final_log_std, bool) or not (isinstance(final_log_std, (int, float)) and math.isfinite(final_log_std)):
            raise _options.invalid_input("log_std_final", f"{final_log_std!r}: a finite number")
    policy = hp.pop("policy", "MlpLstmPolicy" if args.algo == "recurrent_ppo" else "MlpPolicy")
    if privileged:
        from .privileged import AsymmetricActorCriticPolicy

        policy = AsymmetricActorCriticPolicy
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = parse_policy_kwargs(hp["policy_kwargs"])
    hp["policy_kwargs"] = backend_policy_kwargs(args.algo, backend, hp.get("policy_kwargs"))
    algo_hp = schedules(hp)  # checked before any env is built
    torch.set_num_threads(max(1, args.torch_threads))
    os.makedirs(out, exist_ok=True)
    # The batch writes Monitor's episode records itself (no VecMonitor).
    venv = make_vec_env(n_envs, args.seed, env_options, args.remote, history, privileged)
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
        model = algo_cls(policy, venv, seed=args.seed, verbose=0, tensorboard_log=tb, **algo_hp)
        if zero_head:
            start_at_base(model, backend)
    checkpoints = CheckpointCallback(
        save_freq=max(1, args.checkpoint_every // n_envs),
        save_path=os.path.join(out, "checkpoints"),
        name_prefix=f"{args.algo}_{args.mode}",
        save_vecnormalize=normalize,
    )
    start = time.time()
    callbacks = [checkpoints, EngagementMetrics()]
    if final_log_std is not None:
        initial_log_std = float((hp.get("policy_kwargs") or {}).get("log_std_init", 0.0))
        callbacks.append(ExplorationSchedule(initial_log_std, float(final_log_std), backend))
    if getattr(args, "validate_every", 0):
        callbacks.append(ValidationCurve(out, args.validate_every, args.validation_plants,
                                         args.validation_seed, env_options, history, privileged))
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
        "backend": backend,
        "history": history,
        "privileged": privileged,
        "mode": args.mode,
        "seed": args.seed,
        "total_timesteps": int(model.num_timesteps),
        "requested_timesteps": total,
        "n_envs": n_envs,
        "wall_time_s": round(wall, 1),
        "resumed_from": resumed_from,
        "validation": ({"every": args.validate_every, "plants": args.validation_plants, "seed": args.validation_seed}
                       if getattr(args, "validate_every", 0) else None),
        "env_options": env_options,
        "hyperparams": {**hp, "policy": policy if isinstance(policy, str) else policy.__name__, "normalize": normalize,
                        "start_at_base": zero_head, "policy_kwargs": str(hp.get("policy_kwargs")),
                        **({} if final_log_std is None else {"log_std_final": final_log_std})},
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


def set_log_std(model: Any, backend: str, value: float) -> None:
    """Sets every entry of the policy's state-independent log standard deviation to ``value``."""
    if backend == "sbx":
        update_sbx_actor(model, lambda params: params.update(log_std=params["log_std"] * 0 + value))
        return
    import torch

    with torch.no_grad():
        model.policy.log_std.fill_(value)


def ExplorationSchedule(start: float, end: float, backend: str):
    """A callback that sets the Gaussian's log standard deviation at every rollout's start to
    ``start + (end - start) * (fraction of the run done)`` (hyperparameter ``log_std_final``),
    overriding what the update learnt for it. Why: the policy's mean learns to soften the cost of
    its own exploration noise (BENCHMARKS.md, "Exploration noise masks the deterministic
    policy's cost"), so a noise that falls towards zero moves the objective towards the
    deterministic policy's J that is evaluated."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.utils import LinearSchedule

    line = LinearSchedule(start, end, end_fraction=1.0)

    class _Schedule(BaseCallback):
        def _on_rollout_start(self) -> None:
            set_log_std(self.model, backend, line(float(self.model._current_progress_remaining)))

        def _on_step(self) -> bool:
            return True

    return _Schedule()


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


def ValidationCurve(out: str, every: int, plants: int, seed: int, options: dict[str, Any], history: int,
                    privileged: bool = False):
    """A callback that scores the deterministic policy every ``every`` environment steps (and
    at the end) on a fixed validation draw: the task's nominal plant and ``plants`` plants
    drawn with ``seed`` (neither the tuner's seed 0 nor evaluate's held-out 777), and appends
    ``timesteps,mean_cost,success_rate`` to ``<out>/validation.csv``: the learning curve of
    the policy itself, not of its noisy training episodes."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from . import evaluate

    task = options.get("task", "engagement")
    path = os.path.join(out, "validation.csv")

    class _Curve(BaseCallback):
        def _on_training_start(self) -> None:
            if task == "engagement":
                self._scenarios = evaluate.load_scenarios(None, plants)
            else:
                self._scenarios = evaluate.task_scenarios(task, plants, seed)
            self._next = (self.model.num_timesteps // every + 1) * every
            if not os.path.exists(path):
                with open(path, "w") as f:
                    f.write("timesteps,mean_cost,success_rate\n")
                self._score()  # the untrained policy: where the curve starts

        def _on_step(self) -> bool:
            if self.model.num_timesteps >= self._next:
                self._score()
                self._next += every
            return True

        def _on_training_end(self) -> None:
            self._score()

        def _score(self) -> None:
            env = self.model.get_env()
            normalizer = env if isinstance(env, VecNormalize) else None
            policy = evaluate.Policy.of_model(self.model, "validation", options, history=history,
                                              privileged=privileged, normalizer=normalizer)
            cost, success = evaluate.mean_cost(policy, self._scenarios, task if task != "engagement" else None)
            self.logger.record("validation/mean_cost", cost)
            with open(path, "a") as f:
                f.write(f"{self.model.num_timesteps},{cost:.6f},{success:.4f}\n")

    return _Curve()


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


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command line of ``train``."""
    p.add_argument("--algo", choices=ALGOS, default="ppo", help="algorithm")
    p.add_argument("--backend", choices=BACKENDS, default="sb3",
                   help="sb3: stable-baselines3/sb3-contrib (PyTorch, the reference); sbx: sbx-rl (JAX, fast path)")
    p.add_argument("--history", type=int, default=0, metavar="K",
                   help="observation history: the last K observations and actions (0: the observation alone)")
    p.add_argument("--privileged", action="store_true",
                   help="asymmetric actor-critic: the critic also sees the drawn plant (SB3 PPO; clutch_env.privileged)")
    p.add_argument("--task", default=None, choices=_native.VEHICLE_TASKS,
                   help="train on this vehicle task with its randomisation (else the hyperparameters' env_options)")
    p.add_argument("--base", default=None, metavar="NAME[:tuned]",
                   help="the residual action's base controller (NAME:tuned: its shipped tuned settings on --task)")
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
    p.add_argument("--torch-threads", type=int, default=1, help="learner threads (PyTorch; with --backend sbx: 1 = one XLA thread)")
    p.add_argument("--validate-every", type=int, default=0, metavar="STEPS",
                   help="score the deterministic policy every STEPS steps on a fixed validation draw (validation.csv)")
    p.add_argument("--validation-plants", type=int, default=VALIDATION_PLANTS, help="randomised plants of the validation draw")
    p.add_argument("--validation-seed", type=int, default=VALIDATION_SEED, help="seed of the validation draw")
    p.add_argument("--max-minutes", type=float, default=None, help="stop training after this wall time")
    p.add_argument("--progress-bar", action=argparse.BooleanOptionalAction, default=True)
