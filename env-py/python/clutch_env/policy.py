"""A policy under evaluation or validation (:class:`Policy`: a native baseline, a Python
controller or a trained run) and what loading a trained run needs: its algorithm's class, the
shipped hyperparameters and the run's training configuration (:func:`run_group`).
"""

from __future__ import annotations

import ast
import json
import os
from importlib import resources
from typing import Any

import numpy as np

from . import _extras, _options, controller, tune
from ._native import BASELINES
from .heldout import overlaid

ALGOS = ("ppo", "sac", "recurrent_ppo")
BACKENDS = ("sb3", "sbx")


def algorithm_class(algo: str, backend: str = "sb3") -> Any:
    """The model class of ``algo`` on ``backend`` (``InvalidInputError`` naming the pair
    that does not exist; an install hint when the backend's package is missing)."""
    if algo not in ALGOS:
        raise _options.invalid_input("algo", f"{algo!r}: one of {', '.join(ALGOS)}")
    if backend not in BACKENDS:
        raise _options.invalid_input("backend", f"{backend!r}: one of {', '.join(BACKENDS)}")
    try:
        if backend == "sbx":
            if algo == "recurrent_ppo":
                raise _options.invalid_input("backend", "sbx has no recurrent PPO: use --backend sb3 (sb3-contrib)")
            import sbx

            return {"ppo": sbx.PPO, "sac": sbx.SAC}[algo]
        if algo == "recurrent_ppo":
            import sb3_contrib

            return sb3_contrib.RecurrentPPO
        import stable_baselines3 as sb3

        return {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]
    except ImportError as e:
        package = {"sbx": "sbx-rl"}.get(backend, "sb3-contrib" if algo == "recurrent_ppo" else "stable-baselines3")
        raise ImportError(f"--algo {algo} --backend {backend} needs {package}: pip install \"./env-py[train]\"") from e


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


#: Hyperparameters that take the RL Zoo's schedule strings.
SCHEDULED = ("learning_rate", "clip_range")


def schedules(hp: dict[str, Any]) -> dict[str, Any]:
    """``hp`` with the RL Zoo's ``"lin_<x>"`` strings of :data:`SCHEDULED` as linear schedules
    from ``x`` at the start to 0 at the end of the run (the algorithm passes the fraction of
    the run's total steps still to come; a run resumed to a larger total takes the schedule
    over that total from where its steps so far leave it); every other value as given."""
    out = dict(hp)
    for key in SCHEDULED:
        value = out.get(key)
        if isinstance(value, str):
            try:
                if not value.startswith("lin_"):
                    raise ValueError
                start = float(value[len("lin_"):])
            except ValueError:
                raise _options.invalid_input(key, f"{value!r}: a number or 'lin_<number>' (a linear schedule to 0)") from None
            if not (np.isfinite(start) and start > 0):
                raise _options.invalid_input(key, f"{value!r}: the schedule's start must be finite and positive")
            out[key] = _Linear(start)
    return out


class _Linear:
    """A linear schedule (picklable, so saved models load without this module's closures)."""

    def __init__(self, start: float):
        self.start = start

    def __call__(self, progress_remaining: float) -> float:
        return self.start * progress_remaining

    def __repr__(self) -> str:
        return f"lin_{self.start}"


def parse_policy_kwargs(text: str) -> dict[str, Any]:
    """``"dict(net_arch=[64, 64], log_std_init=-1)"`` (zoo style) as a dict, without eval."""
    tree = ast.parse(text.strip(), mode="eval").body
    if not (isinstance(tree, ast.Call) and getattr(tree.func, "id", None) == "dict" and not tree.args):
        raise ValueError(f"policy_kwargs `{text}`: expected dict(key=value, ...)")
    return {kw.arg: ast.literal_eval(kw.value) for kw in tree.keywords}


def run_group(run: dict[str, Any]) -> str:
    """The training configuration of a run (``run.json``), whose seeds form one group:
    ``algo-mode``, the backend when it is not SB3, the observation history, the privileged
    critic, the ``credit``, ``observation_scale``, ``residual_scale`` and ``action_bound``
    options when not the default, the base controller when it has other settings than the
    paper's (the tuned ones), and ``[key=value, ...]`` of every hyperparameter that differs
    from the shipped entry of the algorithm and mode (``clutch_env/hyperparams``), so that runs
    of other hyperparameters are never pooled with the shipped ones; then the policy search
    that followed the training, if any (``search``: :mod:`clutch_env.search`)."""
    group = f"{run['algo']}-{run['mode']}"
    if run.get("backend", "sb3") != "sb3":
        group += f" ({run['backend']})"
    if run.get("history"):
        group += f" history {run['history']}"
    if run.get("privileged"):
        group += " privileged critic"
    # What the agent is rewarded with, sees or acts through, when not the default: the same J,
    # other training.
    from . import default_options

    defaults = default_options()
    for option in ("credit", "observation_scale", "residual_scale", "action_bound"):
        if run["env_options"].get(option, defaults[option]) != defaults[option]:
            group += f" {option}={run['env_options'][option]}"
    if run["mode"] == "residual" and run["env_options"].get("residual_settings"):
        base = run["env_options"].get("residual_controller", "backstepping")
        group += f" over {base} (tuned)"
    changes = hyperparameter_changes(run)
    group = f"{group} [{', '.join(changes)}]" if changes else group
    if run.get("search"):  # the run's policy, then CMA-ES on its deterministic cost (clutch_env.search)
        group += f" + search ({run['search']['layers']}, {run['search']['generations']} generations)"
    return group


def hyperparameter_changes(run: dict[str, Any]) -> list[str]:
    """``key=value`` of each hyperparameter of ``run`` (``run.json``) that differs from the
    shipped entry of its algorithm and mode (``policy_kwargs`` compared key by key)."""
    shipped = load_hyperparams(run["algo"], run["mode"])
    for key in ("n_envs", "n_timesteps", "env_options"):
        shipped.pop(key, None)
    shipped.setdefault("policy", "MlpPolicy")
    shipped.setdefault("normalize", True)
    used = dict(run.get("hyperparams", {}))
    for defaults in (shipped, used):  # runs and files without the key did not zero the head
        defaults.setdefault("start_at_base", False)

    def kwargs_of(value: Any) -> dict[str, Any]:
        if isinstance(value, str):
            value = ast.literal_eval(value) if not value.startswith("dict(") else parse_policy_kwargs(value)
        value = dict(value or {})
        value.pop("use_sde", None)  # SB3's SAC copies its own use_sde into the policy's kwargs
        return value

    kw_shipped = kwargs_of(shipped.pop("policy_kwargs", None))
    kw_used = kwargs_of(used.pop("policy_kwargs", None))
    changes = [f"{k}={used.get(k)}" for k in sorted(set(shipped) | set(used)) if shipped.get(k) != used.get(k)]
    changes += [f"{k}={kw_used.get(k)}" for k in sorted(set(kw_shipped) | set(kw_used))
                if kw_shipped.get(k) != kw_used.get(k)]
    return changes


def wrap_observations(venv: Any, history: int = 0, privileged: bool = False) -> Any:
    """``venv`` (an SB3 ``VecEnv``) with a run's observation wrappers, in the one order that
    training and evaluation share: the last ``history`` observations and actions
    (:mod:`clutch_env.history`), then the drawn plant for a privileged critic
    (:mod:`clutch_env.privileged`)."""
    if history:
        from .history import VecHistory

        venv = VecHistory(venv, history)
    if privileged:
        from .privileged import VecPrivileged

        venv = VecPrivileged(venv)
    return venv


class Policy:
    """A policy under evaluation: a native baseline, a Python controller (a class or factory,
    or ``module:Class``; :mod:`clutch_env.controller`) or a trained model."""

    def __init__(self, spec: Any, task: str | None = None):
        self._defaults(spec)
        if not isinstance(spec, (str, os.PathLike)) or controller.is_target(str(spec)):
            factory = controller.load(spec) if isinstance(spec, str) else spec
            self.controller = controller.ControllerPolicy(factory)
            self.name = self.controller.name
            self.options = self.controller.options()
            return
        spec = os.fspath(spec)
        base, _, variant = spec.partition(":")
        if base in BASELINES and variant in ("", "paper", "tuned"):
            self.classical = True
            self.options = {"action_mode": "residual", "residual_controller": base}
            self.name = base if task is None else f"{base} (paper)"
            self.tuned = variant == "tuned"
            if self.tuned:
                if task is None:
                    raise _options.invalid_input("policies", f"{spec}: tuned settings need --task")
                self.options["residual_settings"] = tune.tuned_settings(task, base, "policies", f"{spec}: ")
                self.name = f"{base} (tuned)"
            return
        directory = spec if os.path.isdir(spec) else os.path.dirname(spec)
        model_path = os.path.join(spec, "model.zip") if os.path.isdir(spec) else spec
        with open(os.path.join(directory, "run.json")) as f:
            run = json.load(f)
        _extras.require("stable_baselines3", "train", "evaluating a trained run")

        # The label is the run directory's name: two runs are never merged into one column.
        self.name = os.path.basename(os.path.normpath(directory)) or f"{run['algo']}-{run['mode']}"
        self.group = run_group(run)
        self.model = algorithm_class(run["algo"], run.get("backend", "sb3")).load(model_path, device="cpu")
        self.recurrent = run["algo"] == "recurrent_ppo"
        self.history = int(run.get("history", 0) or 0)
        self.privileged = bool(run.get("privileged", False))
        self.options = {k: v for k, v in run["env_options"].items() if k != "randomization"}
        vn = os.path.join(directory, "vecnormalize.pkl")
        self.vecnormalize_path = vn if os.path.exists(vn) else None

    def _defaults(self, spec: Any) -> None:
        """Every attribute at its default (a constructor then sets what its kind has)."""
        self.spec = spec
        self.name = str(spec)
        self.options: dict[str, Any] = {}
        self.model = None
        #: A trained run's observation history length (0: none) and LSTM state.
        self.history = 0
        #: A trained run's critic saw the drawn plant: its observations carry it (the actor
        #: ignores it, :mod:`clutch_env.privileged`).
        self.privileged = False
        self.recurrent = False
        self._lstm_state: Any = None
        self.controller: controller.ControllerPolicy | None = None
        self.vecnormalize_path = None
        #: A training ``VecNormalize`` whose observation statistics a model in training acts on.
        self._normalizer: Any = None
        self.classical = False
        #: Runs of one training configuration (algorithm-mode) form a group: seeds.
        self.group: str | None = None

    @classmethod
    def of_model(cls, model: Any, name: str, options: dict[str, Any], *, history: int = 0, privileged: bool = False,
                 normalizer: Any = None) -> "Policy":
        """A model in training (``train``'s validation curve): its environment ``options``,
        observation ``history`` and the training ``VecNormalize`` whose observation
        statistics it acts on (copied at each :meth:`make_env`)."""
        policy = cls.__new__(cls)
        policy._defaults(name)
        policy.model = model
        policy.options = {k: v for k, v in options.items() if k != "randomization"}
        policy.history = history
        policy.privileged = privileged
        policy.recurrent = type(model).__name__ == "RecurrentPPO"
        policy._normalizer = normalizer
        return policy

    def make_env(self, plants: list[dict[str, Any]], task: str | None = None, env: dict[str, Any] | None = None):
        """A vector env running one episode on each plant (of ``task`` if given), with the
        environment overlay ``env`` of a scenario family."""
        _extras.require("stable_baselines3", "train", "evaluate")
        from stable_baselines3.common.vec_env import VecNormalize

        from .sb3 import ClutchVecEnv, native_batch

        options = overlaid(dict(self.options), env or {})
        if task is not None:
            options["task"] = task
        venv = wrap_observations(ClutchVecEnv(len(plants), seed=0, fixed_plants=plants, **options),
                                 self.history, self.privileged)
        self._lstm_state = None
        if self.vecnormalize_path is not None:
            venv = VecNormalize.load(self.vecnormalize_path, venv)
            venv.training = False
            venv.norm_reward = False
        elif self._normalizer is not None:
            import copy

            source = self._normalizer
            venv = VecNormalize(venv, training=False, norm_obs=source.norm_obs, norm_reward=False,
                                clip_obs=source.clip_obs, epsilon=source.epsilon)
            venv.obs_rms = copy.deepcopy(source.obs_rms)
        if self.controller is not None:
            self.controller.start(native_batch(venv))
        return venv

    def act(self, obs: np.ndarray, starts: np.ndarray | None = None) -> np.ndarray:
        """Actions for the batch ``obs``; ``starts``: envs whose episode begins with this
        observation (all at the first step)."""
        if self.controller is not None:
            return self.controller.act(obs, np.ones(len(obs), bool) if starts is None else starts)
        if self.model is None:
            return np.zeros((len(obs), 1), dtype=np.float32)
        if self.recurrent:
            starts = np.ones(len(obs), bool) if starts is None else starts
            action, self._lstm_state = self.model.predict(obs, state=self._lstm_state, episode_start=starts,
                                                          deterministic=True)
            return action
        action, _ = self.model.predict(obs, deterministic=True)
        return action
