"""The baseline controllers as policies: ``predict`` as SB3 models have it, so that
``stable_baselines3.common.evaluation.evaluate_policy`` scores a baseline like a learnt policy.

:class:`Backstepping` (the paper's controller), :class:`Ramp` (open-loop current ramp),
:class:`Pi` (PI loop on bearing position) and :class:`SlipControl` (TCU slip control: an
engine-torque observer, a smooth slip reference with feed-forward and P+I feedback, tracked
through the backstepping chain); ``settings=`` takes a tuned file's settings
(``clutch_env.tune.tuned_settings(task, name)``). Your own controller is scored the same way
through ``evaluate`` (:mod:`clutch_env.controller`).

The controllers run natively (the ``baselines`` crate), one per env, built on the env's nominal
parameters and reset at each episode start. They need an env with ``action_mode="direct"``
(the residual mode has its baseline built in: its zero action *is* the baseline). With
``observation="sensors"`` (default) a controller sees what the env measures, noise and delay
included, and estimates the bearing velocity; with ``"full"`` it also uses the true state, as
the residual mode's baseline does. Observations must be the env's own: a policy built on an
env wrapped in an observation normaliser (SB3's ``VecNormalize``, Gymnasium's
``NormalizeObservation``) or any other wrapper that changes observations raises
``InvalidInputError`` (a controller fed normalised signals returns nonsense, silently).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from . import _native, _options


def _changes_observations(wrapper: Any) -> bool:
    """Whether ``wrapper`` (one layer, Gymnasium or SB3) hands on other observations than
    those of the env it wraps."""
    import gymnasium as gym

    if isinstance(wrapper, (gym.ObservationWrapper, gym.vector.VectorObservationWrapper)):
        return True
    try:
        from stable_baselines3.common.vec_env import VecNormalize
    except ImportError:  # pragma: no cover - SB3 is optional
        return False
    if isinstance(wrapper, VecNormalize):
        return bool(wrapper.norm_obs)
    return False


def check_observations(env: Any) -> None:
    """Raises ``InvalidInputError`` if a wrapper of ``env`` normalises or otherwise changes
    the observations (walks Gymnasium ``.env`` and SB3 ``.venv`` chains)."""
    layer, seen = env, 0
    while layer is not None and seen < 100:
        if _changes_observations(layer):
            raise _options.invalid_input(
                "env",
                f"{type(layer).__name__} changes the observations the baseline controllers read "
                "(they need the env's own signals in SI-derived units): build the policy on the "
                "unnormalised env and evaluate it there (for a VecNormalize, its .venv, or "
                "VecNormalize(..., norm_obs=False))",
            )
        attrs = getattr(layer, "__dict__", {})
        layer, seen = attrs.get("venv") or attrs.get("env"), seen + 1


def _config_json(env: Any) -> str:
    """The resolved configuration of a clutch_env env, through wrappers."""
    check_observations(env)
    for candidate in (env, getattr(env, "unwrapped", None)):
        batch = getattr(candidate, "_batch", None)  # native or remote (``_spec.Batch``)
        if batch is not None and hasattr(batch, "config_json"):
            return batch.config_json
    envs = getattr(getattr(env, "unwrapped", env), "envs", None)
    if envs:  # SyncVectorEnv / DummyVecEnv over ClutchEnv
        return _config_json(envs[0])
    raise _options.invalid_type(
        "env", f"{type(env).__name__} is not a clutch_env environment (or a wrapper of one)"
    )


class BaselinePolicy:
    """A native baseline controller used as a policy (see the module docs).

    ``Policy(env)`` takes the configuration of ``env`` (a ``ClutchEnv``, ``ClutchVectorEnv``,
    ``ClutchVecEnv``, a remote vector env or a wrapper of one); ``Policy(**options)`` takes options directly.
    ``settings`` (a dict of any subset of the controller's settings, e.g. ``{"ramp_time": 0.2}``
    for backstepping) replaces its defaults; a bad setting raises ``InvalidInputError`` /
    ``InvalidParamsError`` naming ``settings.<name>``.
    """

    #: Name of the native controller.
    controller = ""

    def __init__(self, env: Any = None, settings: dict[str, Any] | None = None, **options: Any):
        if env is not None and options:
            raise _options.invalid_type("options", "give an env or options, not both")
        if env is not None:
            text, path = _config_json(env), None
        else:
            config, path = _options.build(options, where=type(self).__name__)
            text = json.dumps(config)
        if settings is not None and not isinstance(settings, dict):
            raise _options.invalid_type("settings", f"{type(settings).__name__}: expected a dict")
        self.settings = dict(settings or {})
        self._native = _native.Policy(self.controller, text, path, json.dumps(settings) if settings else None)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Actions for ``observation`` (one ``(obs_dim,)`` or a batch ``(n, obs_dim)``).

        A controller resets where ``episode_start`` is true (SB3 passes it), else when the
        observed time goes back. ``state`` is passed through; the policy is deterministic.
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = np.ascontiguousarray(obs.reshape(1, -1) if single else obs)
        if batch.ndim != 2:
            raise _options.invalid_input("observation", f"shape {obs.shape}: expected 1 or 2 axes")
        starts = None
        if episode_start is not None:
            starts = np.ascontiguousarray(np.asarray(episode_start, dtype=np.bool_).reshape(-1))
        actions = self._native.act(batch, starts)
        return (actions[0] if single else actions), state

    def reset(self) -> None:
        """Forgets the controllers' state: the next ``predict`` starts new episodes."""
        self._native.reset()


class Backstepping(BaselinePolicy):
    """The paper's backstepping controller (clamp-load tracking through the hydraulic chain)."""

    controller = "backstepping"


class Ramp(BaselinePolicy):
    """Open-loop current ramp from the dump edge of the valve's dead zone to zero current."""

    controller = "ramp"


class Pi(BaselinePolicy):
    """PI loop on the bearing position along the approach and closing trajectory."""

    controller = "pi"


class SlipControl(BaselinePolicy):
    """TCU slip control: engine-torque feed-forward plus slip feedback, tracked by the backstepping chain."""

    controller = "slip_control"


#: The baseline policies by controller name (one per name of the native ``BASELINES``).
POLICIES = {cls.controller: cls for cls in (Backstepping, Ramp, Pi, SlipControl)}
