"""clutch_env: a fast, faithful RL environment for dry-clutch engagement.

- ``gymnasium.make("ClutchEngagement-v0", **options)``: one env, :class:`ClutchEnv`;
- ``gymnasium.make_vec("ClutchEngagement-v0", num_envs=N, vectorization_mode="vector_entry_point")``:
  :class:`ClutchVectorEnv`, N envs stepped in one Rust call;
- :class:`clutch_env.sb3.ClutchVecEnv`: the same batch as a stable-baselines3 ``VecEnv``;
- :mod:`clutch_env.remote`: the same vector fronts over envs hosted by ``clutch-zenoh-server``;
- :mod:`clutch_env.baselines`: the baseline controllers as policies;
- :func:`simulate`: open-loop runs for notebooks.

The physics, rewards and episode rules are written once, in Rust (``env_core``).
"""

from __future__ import annotations

import json
from typing import Any

from gymnasium.envs.registration import register, registry

from ._native import (
    BASELINES,
    ClutchEnvError,
    ClutchIOError,
    InternalError,
    InvalidInputError,
    InvalidParamsError,
    InvalidTypeError,
    ParseError,
    __version__,
)
from ._infos import FAILURES
from ._options import DEFAULTS as _DEFAULTS
from .env import ClutchEnv
from .openloop import simulate
from .vector import ClutchVectorEnv

__all__ = [
    "BASELINES",
    "FAILURES",
    "ClutchEnv",
    "ClutchEnvError",
    "ClutchIOError",
    "ClutchVectorEnv",
    "InternalError",
    "InvalidInputError",
    "InvalidParamsError",
    "InvalidTypeError",
    "ParseError",
    "__version__",
    "default_options",
    "nominal_randomization",
    "simulate",
]

ENV_ID = "ClutchEngagement-v0"


def default_options() -> dict[str, Any]:
    """Every option of the environments with its default (the fields of ``EnvConfig``)."""
    return json.loads(json.dumps(_DEFAULTS))


def nominal_randomization() -> dict[str, Any]:
    """The documented randomisation ranges (``randomization="nominal"``)."""
    from . import _native

    return json.loads(_native.nominal_randomization_json())


# The env counts its own time limit: no `max_episode_steps` (episodes would be cut twice).
if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="clutch_env.env:ClutchEnv",
        vector_entry_point="clutch_env.vector:ClutchVectorEnv",
    )
