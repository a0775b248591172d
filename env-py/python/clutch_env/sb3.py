"""stable-baselines3 ``VecEnv`` fronts over a batch: :class:`ClutchVecEnv` (the native batch,
no ``DummyVecEnv``) and the base it shares with ``clutch_env.remote.RemoteVecEnv``.

Needs ``stable-baselines3`` (``pip install clutch_env[sb3]``).
"""

from __future__ import annotations

import json
import time
from typing import Any, Sequence

import numpy as np
from gymnasium import Wrapper
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from . import _infos, _options
from ._pickle import NativeFront
from ._seeding import Seeding, check_seed
from ._spec import Batch, Spec
from .render import RENDER_MODES, BatchRender, render_fps

__all__ = ["BatchVecEnv", "ClutchVecEnv", "SB3_AUTORESET", "native_batch"]

#: SB3's autoreset rule: an env resets in the step that ends its episode.
SB3_AUTORESET = _options.AUTORESET_OPTIONS[AutoresetMode.SAME_STEP]


def native_batch(venv: Any) -> Batch:
    """The batch under a stack of SB3 ``VecEnvWrapper``s (``VecNormalize``, ``VecHistory``,
    ...) of a :class:`BatchVecEnv`."""
    while not hasattr(venv, "_batch"):
        if not hasattr(venv, "venv"):
            raise _options.invalid_type("venv", f"{type(venv).__name__}: not a clutch_env batch or a wrapper of one")
        venv = venv.venv
    return venv._batch


#: Attributes every env shares, fixed at construction (``get_attr`` returns them).
_FIXED = (
    "render_mode",
    "observation_space",
    "action_space",
    "metadata",
    "config",
    "observation_names",
    "spec",
)


class BatchVecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a batch (see ``_spec.Batch``): reset, step, infos, seeding
    and the per-env attribute methods of :class:`ClutchVecEnv` and of the remote one, which
    differ only in the batch they open (and pass to :meth:`_start`) and in rendering."""

    #: The episodes' figures, where the front renders (only the native one does).
    _render: BatchRender | None = None

    @classmethod
    def _front(cls) -> dict[str, Any]:
        """The front arguments of ``_options.native_config``."""
        return {"where": cls.__name__, "autoreset": SB3_AUTORESET,
                "why": f"{cls.__name__} resets in the same step (SB3)",
                "arguments": _options.front_arguments(cls.__init__)}

    def _start(self, batch: Batch, seed: Any, metadata: dict[str, Any]) -> None:
        """Called by ``__init__`` once ``render_mode`` is set."""
        spec = Spec.of(batch)
        self._batch = batch
        #: The resolved options (every field, defaults included).
        self.config: dict[str, Any] = spec.config
        #: Names of the observation entries.
        self.observation_names = spec.observation_names
        self.spec = None
        self._env_attrs: list[dict[str, Any]] = [{} for _ in range(batch.num_envs)]
        self._actions: np.ndarray | None = None
        self._action_dim = spec.action_dim
        self._seeding = Seeding(batch.num_envs)
        self._t0 = time.time()
        super().__init__(batch.num_envs, spec.observation_space, spec.action_space)
        self.metadata = metadata
        if seed is not None:
            self.seed(check_seed(seed))

    # -- stepping -----------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        """Resets every env (with the seeds of ``seed()``, if any) and returns the observations."""
        for i, opts in enumerate(self._options):
            if opts:
                raise _options.invalid_input(
                    "options", f"env {i}: unknown reset options {sorted(opts)} (none are taken)"
                )
        seeds = self._seeding.seeds(self._seeds, np.random.default_rng)
        obs = self._batch.reset_each(seeds)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._restarted(None)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Stores the actions (shape ``(num_envs, action_dim)``) of the next ``step_wait``."""
        self._actions = _options.actions_array(actions, self.num_envs, self._action_dim, single=False)

    def step_wait(self) -> VecEnvStepReturn:
        """Steps every env; ended envs reset in the same step (SB3's rule)."""
        if self._actions is None:
            raise _options.invalid_input("actions", "step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        return self._step(actions)

    def step(self, actions: np.ndarray) -> VecEnvStepReturn:
        """``step_async`` then ``step_wait``, without keeping the actions in between."""
        return self._step(actions, checked=False)

    def _step(self, actions: Any, *, checked: bool = True) -> VecEnvStepReturn:
        # Each Python call after the native step costs ≈ 0.3 % of a step at N = 64 (its
        # workers evict the caller's caches; BENCHMARKS.md): `step` checks its actions here,
        # and the render hook is called only where there is a recorder.
        if not checked:
            actions = _options.actions_array(actions, self.num_envs, self._action_dim, single=False)
        obs, rewards, terminated, truncated, info = self._batch.step(actions, True)
        done, episode_ended = _infos.step_ends(info, terminated, truncated)
        # New dicts per env (wrappers may write into them), built natively: half the time of
        # Python's fastest loop at N = 64 (BENCHMARKS.md).
        infos = self._batch.empty_infos()
        if episode_ended:
            _infos.add_sb3_ends(infos, info, done, terminated, truncated, self._t0)
            for i in np.flatnonzero(done):
                self.reset_infos[i] = {}
        if self._render is not None:
            self._restarted(done)
        return obs, rewards, done, infos

    def _restarted(self, mask: np.ndarray | None) -> None:
        """Called after every reset and step (where it renders) with the envs whose new episode
        started in it (``None``: all, by ``reset()``)."""
        if self._render is not None:
            self._render.record(mask, restart_all=mask is None)

    # -- rendering ----------------------------------------------------------------------
    def _render_env(self, i: int) -> np.ndarray | None:
        if self._render is None:
            raise _options.invalid_input(
                "render_mode", f"None: {type(self).__name__} was built without render_mode='rgb_array'"
            )
        return self._render.draw(i, title=f"env {i}")

    # -- attributes -----------------------------------------------------------------------
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Per-env values of a shared attribute or of one set with ``set_attr``."""
        out = []
        for i in self._get_indices(indices):
            if attr_name in self._env_attrs[i]:
                out.append(self._env_attrs[i][attr_name])
            elif attr_name in _FIXED:
                out.append(getattr(self, attr_name))
            else:
                raise AttributeError(f"{type(self).__name__} envs have no attribute {attr_name!r}")
        return out

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sets a custom per-env attribute (the shared, fixed ones cannot change)."""
        if attr_name in _FIXED:
            raise AttributeError(
                f"{attr_name!r} is fixed at construction: build a new {type(self).__name__} to change it"
            )
        for i in self._get_indices(indices):
            self._env_attrs[i][attr_name] = value

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Calls ``reset``, ``render`` or ``get_wrapper_attr`` on the selected envs."""
        idx = list(self._get_indices(indices))
        if method_name == "reset":
            return self._reset_some(idx, *method_args, **method_kwargs)
        if method_name == "render":
            return [self._render_env(i) for i in idx]
        if method_name == "get_wrapper_attr":
            return self.get_attr(*method_args, indices=idx, **method_kwargs)
        raise AttributeError(
            f"{type(self).__name__} envs have no method {method_name!r} (reset, render, get_wrapper_attr)"
        )

    def _reset_some(
        self, idx: list[int], *, seed: int | None = None, options: dict | None = None
    ) -> list[tuple[np.ndarray, dict[str, Any]]]:
        """``env_method("reset", seed=s)``: the selected envs, the ``k``-th with seed ``s + k``
        (as SB3 seeds a vector)."""
        if options:
            raise _options.invalid_input("options", f"unknown reset options {sorted(options)}")
        seed = check_seed(seed)
        mask = np.zeros(self.num_envs, dtype=np.bool_)
        mask[idx] = True
        seeds: list[int | None] = [None] * self.num_envs
        if seed is not None:
            for k, i in enumerate(idx):
                seeds[i] = seed + k
        obs = self._batch.reset_each(self._seeding.seeds(seeds, np.random.default_rng, full=False), mask)
        self._restarted(mask)
        return [(obs[i], {}) for i in idx]

    def env_is_wrapped(self, wrapper_class: type[Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """Whether the envs are wrapped in ``wrapper_class``: only ``Monitor`` (and its bases),
        whose ``episode`` records and ``is_success`` the batch writes itself, so that
        ``evaluate_policy`` and ``EvalCallback`` read them without a warning."""
        from stable_baselines3.common.monitor import Monitor

        return [wrapper_class is Monitor for _ in self._get_indices(indices)]


class ClutchVecEnv(NativeFront, BatchVecEnv):
    """``num_envs`` engagement environments (see ``clutch_env.ClutchEnv``) for SB3 algorithms.

    ``ClutchVecEnv(num_envs, seed=None, render_mode=None, **options)`` with the options of
    ``ClutchEnv``. Episodes reset in the step that ends them (SB3's convention): the returned
    observation is the new episode's first; ``infos[i]`` of an ended env holds
    ``terminal_observation``, ``TimeLimit.truncated`` (truncated and not terminated),
    ``episode`` = ``{"r": return, "l": length, "t": seconds since construction}`` (as
    ``Monitor``/``VecMonitor`` write it), ``is_success`` and the episode summary of ``ClutchEnv``;
    other infos are empty. ``env_is_wrapped(Monitor)`` is true (the records are Monitor's),
    so SB3's ``evaluate_policy`` uses them without warning. Copies (``pickle``,
    ``copy.deepcopy``) are rebuilt from the resolved options. ``seed(s)`` gives env ``i`` the seed ``s + i`` at the next reset (SB3's rule),
    applied to the stream ``(s + i, i)``, so ``ClutchVecEnv`` equals a ``DummyVecEnv`` over
    ``ClutchEnv(env_index=i)``.

    ``get_attr`` serves the shared attributes (``render_mode``, ``observation_space``,
    ``action_space``, ``metadata``, ``config``, ``observation_names``, ``spec``) and those set
    with ``set_attr``; the shared ones are read-only. ``env_method`` supports ``reset`` (of the
    selected envs; ``seed``, returns ``(obs, info)`` per env), ``render`` and
    ``get_wrapper_attr``.
    """

    def __init__(
        self,
        num_envs: int = 1,
        *,
        seed: int | None = None,
        render_mode: str | None = None,
        **options: Any,
    ):
        num_envs = _options.check_count(num_envs, "num_envs")
        self.render_mode = _options.check_render_mode(render_mode, RENDER_MODES)
        native = _options.open_native(num_envs, options, **self._front())
        self._render = BatchRender(self.render_mode, native) if self.render_mode else None
        config = json.loads(native.config_json)
        fps = render_fps(config["control_period"], config["action_repeat"])
        self._start(native, seed, {"render_modes": RENDER_MODES, "render_fps": fps})

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One image per env of its episode so far (``render_mode="rgb_array"``)."""
        return [self._render_env(i) for i in range(self.num_envs)]

    def close(self) -> None:
        """Closes the render window, if any."""
        if self._render is not None:
            self._render.close()
