"""``ClutchVecEnv``: the native batch as a stable-baselines3 ``VecEnv`` (no ``DummyVecEnv``).

Needs ``stable-baselines3`` (``pip install clutch_env[sb3]``).
"""

from __future__ import annotations

import json
import time
from typing import Any, Sequence

import numpy as np
from gymnasium import Wrapper
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from . import _infos, _native, _options
from .env import action_space, observation_space
from .render import RENDER_FPS, RENDER_MODES, SIGNALS, EpisodeRecorder, Renderer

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


class ClutchVecEnv(VecEnv):
    """``num_envs`` engagement environments (see ``clutch_env.ClutchEnv``) for SB3 algorithms.

    ``ClutchVecEnv(num_envs, seed=None, render_mode=None, **options)`` with the options of
    ``ClutchEnv``. Episodes reset in the step that ends them (SB3's convention): the returned
    observation is the new episode's first; ``infos[i]`` of an ended env holds
    ``terminal_observation``, ``TimeLimit.truncated`` (truncated and not terminated),
    ``episode`` = ``{"r": return, "l": length, "t": seconds since construction}`` (as
    ``Monitor``/``VecMonitor`` write it) and the episode summary of ``ClutchEnv``; other infos
    are empty. ``seed(s)`` gives env ``i`` the seed ``s + i`` at the next reset (SB3's rule),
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
        if "autoreset" in options:
            raise _options.invalid_input("autoreset", "ClutchVecEnv resets in the same step (SB3)")
        text, params_path = _options.build(options, where="ClutchVecEnv")
        config = json.loads(text)
        config["autoreset"] = "same_step"
        self._native = _native.VecEnv(json.dumps(config), num_envs, 0, params_path)
        #: The resolved options (every field, defaults included).
        self.config: dict[str, Any] = json.loads(self._native.config_json)
        signals = self._native.signals()
        #: Names of the observation entries.
        self.observation_names = tuple(s[0] for s in signals)
        self.spec = None
        self._env_attrs: list[dict[str, Any]] = [{} for _ in range(num_envs)]
        self._actions: np.ndarray | None = None
        self._seeded = False
        self._t0 = time.time()
        self._recorder = EpisodeRecorder(num_envs) if self.render_mode else None
        self._renderer = Renderer(self.render_mode) if self.render_mode else None
        super().__init__(num_envs, observation_space(signals), action_space())
        self.metadata = {"render_modes": RENDER_MODES, "render_fps": RENDER_FPS}
        if seed is not None:
            self.seed(_options.check_seed(seed))

    # -- stepping -----------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        """Resets every env (with the seeds of ``seed()``, if any) and returns the observations."""
        for i, opts in enumerate(self._options):
            if opts:
                raise _options.invalid_input(
                    "options", f"env {i}: unknown reset options {sorted(opts)} (none are taken)"
                )
        seeds = [_options.check_seed(s, f"seed[{i}]") for i, s in enumerate(self._seeds)]
        if not self._seeded:
            # Envs never seeded get random seeds, not the construction-time stream.
            seeds = _options.fill_seeds(seeds, np.random.default_rng())
        obs = self._native.reset_each(seeds)
        self._seeded = True
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        if self._recorder is not None:
            self._recorder.restart_all()
            self._record(np.ones(self.num_envs, dtype=np.bool_))
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Stores the actions (shape ``(num_envs, 1)``) of the next ``step_wait``."""
        self._actions = _options.actions_array(actions, self.num_envs, single=False)

    def step_wait(self) -> VecEnvStepReturn:
        """Steps every env in one Rust call."""
        if self._actions is None:
            raise _options.invalid_input("actions", "step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, info = self._native.step(actions, True)
        done = terminated | truncated
        infos = _infos.sb3_infos(info, terminated, truncated, round(time.time() - self._t0, 6))
        for i in np.flatnonzero(done):
            self.reset_infos[i] = {}
        if self._recorder is not None:
            self._record(done)
        return obs, rewards, done, infos

    def close(self) -> None:
        """Closes the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()

    # -- rendering ----------------------------------------------------------------------
    def _record(self, restarted: np.ndarray) -> None:
        assert self._recorder is not None
        columns = self._native.plant_columns(list(SIGNALS))
        self._recorder.record(columns, self._native.clamp_load_refs(), restarted)

    def _render_env(self, i: int) -> np.ndarray | None:
        if self._renderer is None or self._recorder is None:
            raise _options.invalid_input("render_mode", "None: pass render_mode='rgb_array'")
        return self._renderer.render(self._recorder.trajectory(i), title=f"env {i}")

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One image per env of its episode so far (``render_mode="rgb_array"``)."""
        return [self._render_env(i) for i in range(self.num_envs)]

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
                raise AttributeError(f"ClutchVecEnv envs have no attribute {attr_name!r}")
        return out

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sets a custom per-env attribute (the shared, fixed ones cannot change)."""
        if attr_name in _FIXED:
            raise AttributeError(
                f"{attr_name!r} is fixed at construction: build a new ClutchVecEnv to change it"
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
            f"ClutchVecEnv envs have no method {method_name!r} (reset, render, get_wrapper_attr)"
        )

    def _reset_some(
        self, idx: list[int], *, seed: int | None = None, options: dict | None = None
    ) -> list[tuple[np.ndarray, dict[str, Any]]]:
        if options:
            raise _options.invalid_input("options", f"unknown reset options {sorted(options)}")
        seed = _options.check_seed(seed)
        mask = np.zeros(self.num_envs, dtype=np.bool_)
        mask[idx] = True
        seeds: list[int | None] = [None] * self.num_envs
        if seed is not None:
            for k, i in enumerate(idx):
                seeds[i] = seed + k
        obs = self._native.reset_each(seeds, mask)
        if self._recorder is not None:
            self._record(mask)
        return [(obs[i], {}) for i in idx]

    def env_is_wrapped(self, wrapper_class: type[Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """No env is wrapped: the batch is native."""
        return [False for _ in self._get_indices(indices)]
