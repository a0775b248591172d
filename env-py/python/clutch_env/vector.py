"""``ClutchVectorEnv``: N engagement environments as a native ``gymnasium.vector.VectorEnv``."""

from __future__ import annotations

import json
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _infos, _native, _options
from .env import action_space, observation_space
from .render import RENDER_FPS, RENDER_MODES, SIGNALS, EpisodeRecorder, Renderer

#: The native ``autoreset`` option of each Gymnasium autoreset mode.
AUTORESET_OPTIONS = {
    AutoresetMode.NEXT_STEP: "next_step",
    AutoresetMode.SAME_STEP: "same_step",
    AutoresetMode.DISABLED: "disabled",
}


def parse_autoreset_mode(mode: Any) -> AutoresetMode:
    """An ``AutoresetMode`` from the enum, its value (``"NextStep"``) or a snake-case name."""
    if isinstance(mode, AutoresetMode):
        return mode
    if isinstance(mode, str):
        for m, snake in AUTORESET_OPTIONS.items():
            if mode in (m.value, snake, m.name):
                return m
        raise _options.invalid_input(
            "autoreset_mode", f"{mode!r} must be one of {[m.value for m in AUTORESET_OPTIONS]}"
        )
    raise _options.invalid_type(
        "autoreset_mode", f"expected an AutoresetMode, got {type(mode).__name__}"
    )


class ClutchVectorEnv(VectorEnv):
    """``num_envs`` engagement environments (see ``ClutchEnv``) stepped in one Rust call.

    ``gymnasium.make_vec("ClutchEngagement-v0", num_envs=N,
    vectorization_mode="vector_entry_point", **options)``; the options are ``ClutchEnv``'s,
    plus ``autoreset_mode`` (``AutoresetMode.NEXT_STEP`` by default, ``SAME_STEP``,
    ``DISABLED``), declared in ``metadata["autoreset_mode"]``. The step releases the GIL while
    Rust advances all envs, in parallel over ``threads`` workers (0 = one per core).

    Infos are a dict of arrays with ``_key`` masks, exactly as a ``SyncVectorEnv`` over N
    ``ClutchEnv`` builds them: in ``SAME_STEP`` mode the ended envs' true final observations
    are in ``info["final_obs"]`` and their final infos in ``info["final_info"]``; in
    ``NEXT_STEP`` mode the step after an episode ended returns the new first observation with
    reward 0 (its action is ignored); in ``DISABLED`` mode ended envs must be reset with
    ``reset(options={"reset_mask": mask})`` before the next step.

    Seeding: ``reset(seed=s)`` restarts env ``i`` from the random stream ``(s, i)`` (streams
    of different seeds never coincide, unlike ``s + i``); ``reset(seed=[s_0, ..., s_N-1])``
    restarts env ``i`` from ``(s_i, i)``. Env ``i`` thus equals ``ClutchEnv(env_index=i)``
    reset with the same seed.
    """

    metadata = {
        "render_modes": RENDER_MODES,
        "render_fps": RENDER_FPS,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: Any = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **options: Any,
    ):
        self.num_envs = _options.check_count(num_envs, "num_envs")
        self.render_mode = _options.check_render_mode(render_mode, RENDER_MODES)
        mode = parse_autoreset_mode(autoreset_mode)
        if "autoreset" in options:
            raise _options.invalid_input("autoreset", "use autoreset_mode=AutoresetMode....")
        text, params_path = _options.build(options, where="ClutchVectorEnv")
        config = json.loads(text)
        config["autoreset"] = AUTORESET_OPTIONS[mode]
        self._native = _native.VecEnv(json.dumps(config), self.num_envs, 0, params_path)
        #: The resolved options (every field, defaults included).
        self.config: dict[str, Any] = json.loads(self._native.config_json)
        signals = self._native.signals()
        #: Names of the observation entries.
        self.observation_names = tuple(s[0] for s in signals)
        self.single_observation_space = observation_space(signals)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self._mode = mode
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._needs_reset = True
        self._seeded = False
        self._recorder = EpisodeRecorder(self.num_envs) if self.render_mode else None
        self._renderer = Renderer(self.render_mode) if self.render_mode else None

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets all envs, or those of ``options["reset_mask"]`` (a bool array)."""
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise _options.invalid_input("options", f"unknown reset options {sorted(options)}")
        if mask is not None:
            if not isinstance(mask, np.ndarray):
                raise _options.invalid_type("reset_mask", f"must be a numpy array, got {type(mask).__name__}")
            if mask.dtype != np.bool_:
                raise _options.invalid_type("reset_mask", f"must have dtype bool, got {mask.dtype}")
            if mask.shape != (self.num_envs,):
                raise _options.invalid_input("reset_mask", f"shape {mask.shape}, expected ({self.num_envs},)")
            if not mask.any():
                raise _options.invalid_input("reset_mask", "selects no env")
            mask = np.ascontiguousarray(mask)
        if isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != self.num_envs:
                raise _options.invalid_input("seed", f"has {len(seed)} entries for {self.num_envs} envs")
            seeds = [_options.check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
            if not self._seeded:
                # Envs never seeded get random seeds, not the construction-time stream.
                seeds = _options.fill_seeds(seeds, self.np_random)
            obs = self._native.reset_each(seeds, mask)
            self._seeded = self._seeded or mask is None
        else:
            seed = _options.check_seed(seed)
            super().reset(seed=seed)
            if seed is None and not self._seeded:
                seed = int(self.np_random.integers(2**63))
            obs = self._native.reset(seed, mask)
            self._seeded = self._seeded or mask is None
        if mask is None:
            self._autoreset[:] = False
        else:
            self._autoreset[mask] = False
        self._needs_reset = False
        if self._recorder is not None:
            if mask is None:
                self._recorder.restart_all()
            self._record(np.ones(self.num_envs, dtype=np.bool_) if mask is None else mask)
        return obs, {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env with its action (shape ``(num_envs, 1)``) in one Rust call."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = _options.actions_array(actions, self.num_envs, single=False)
        obs, rewards, terminated, truncated, info = self._native.step(a)
        done = terminated | truncated
        next_step = self._mode == AutoresetMode.NEXT_STEP
        stepped, self._autoreset = _infos.stepped_envs(next_step, self._autoreset, done)
        same_step = self._mode == AutoresetMode.SAME_STEP
        infos = _infos.vector_infos(info, stepped, done, same_step)
        if self._recorder is not None:
            self._record(done if same_step else ~stepped)
        return obs, rewards, terminated, truncated, infos

    def _record(self, restarted: np.ndarray) -> None:
        assert self._recorder is not None
        columns = self._native.plant_columns(list(SIGNALS))
        self._recorder.record(columns, self._native.clamp_load_refs(), restarted)

    def render(self) -> tuple[np.ndarray | None, ...] | None:
        """One figure per env of its episode so far (``rgb_array``: images)."""
        if self._renderer is None or self._recorder is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        return tuple(
            self._renderer.render(self._recorder.trajectory(i), title=f"env {i}")
            for i in range(self.num_envs)
        )

    def close_extras(self, **kwargs: Any) -> None:
        """Closes the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()
