"""Gymnasium vector fronts over a batch: :class:`ClutchVectorEnv` (the native one, N envs
stepped in one Rust call) and the base it shares with ``clutch_env.remote.RemoteVectorEnv``."""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _infos, _options
from ._options import AUTORESET_OPTIONS, parse_autoreset_mode
from ._pickle import NativeFront
from ._seeding import SEED_LISTS, Seeding, reset_mask
from ._spec import Batch, Spec
from .render import RENDER_FPS, RENDER_MODES, BatchRender, render_fps

__all__ = ["AUTORESET_OPTIONS", "BatchVectorEnv", "ClutchVectorEnv", "parse_autoreset_mode"]


class BatchVectorEnv(VectorEnv):
    """A ``gymnasium.vector.VectorEnv`` over a batch (see ``_spec.Batch``): the spaces,
    reset, step and infos of :class:`ClutchVectorEnv` and of the remote vector env, which
    differ only in the batch they open (and pass to :meth:`_start`)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    @classmethod
    def _front(cls, mode: AutoresetMode) -> dict[str, Any]:
        """The front arguments of ``_options.native_config`` for autoreset ``mode``."""
        return {"where": cls.__name__, "autoreset": AUTORESET_OPTIONS[mode],
                "why": "use autoreset_mode=AutoresetMode....",
                "arguments": _options.front_arguments(cls.__init__)}

    def _start(self, batch: Batch, mode: AutoresetMode) -> None:
        spec = Spec.of(batch)
        self._batch = batch
        self.num_envs = batch.num_envs
        #: The resolved options (every field, defaults included).
        self.config: dict[str, Any] = spec.config
        #: Names of the observation entries.
        self.observation_names = spec.observation_names
        self.single_observation_space = spec.observation_space
        self.single_action_space = spec.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self._mode = mode
        self._action_dim = spec.action_dim
        self._seeding = Seeding(self.num_envs)
        self._needs_reset = True

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets all envs, or those of ``options["reset_mask"]`` (a bool array)."""
        mask = reset_mask(options, self.num_envs)
        seeds = self._seeding.seeds(seed, lambda: self.np_random, full=mask is None)
        if not isinstance(seed, SEED_LISTS):
            super().reset(seed=seed)  # Gymnasium's own generator, as any vector env seeds it
        obs = self._batch.reset_each(seeds, mask)
        self._needs_reset = False
        self._restarted(mask, reset=True)
        return obs, {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env with its action (shape ``(num_envs, action_dim)``)."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = _options.actions_array(actions, self.num_envs, self._action_dim, single=False)
        obs, rewards, terminated, truncated, info = self._batch.step(a)
        done, episode_ended = _infos.step_ends(info, terminated, truncated)
        same_step = self._mode == AutoresetMode.SAME_STEP
        infos = _infos.vector_infos(info, done, episode_ended, same_step)
        self._restarted(done if same_step else info["reset_in_step"], reset=False)
        return obs, rewards, terminated, truncated, infos

    def _restarted(self, mask: np.ndarray | None, *, reset: bool) -> None:
        """Called after every reset (``mask`` ``None``: all envs) and step (``mask``: the
        envs whose new episode started in it)."""


class ClutchVectorEnv(NativeFront, BatchVectorEnv):
    """``num_envs`` engagement environments (see ``ClutchEnv``) stepped in one Rust call.

    ``gymnasium.make_vec("ClutchEngagement-v1", num_envs=N,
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

    Copies (``pickle``, ``copy.deepcopy``) are rebuilt from the resolved options (see
    ``clutch_env._pickle``).
    """

    metadata = {
        "render_modes": RENDER_MODES,
        "render_fps": RENDER_FPS,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    # Until __init__ opens one (Gymnasium's destructor closes envs whose __init__ failed).
    _render: BatchRender | None = None

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: Any = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **options: Any,
    ):
        num_envs = _options.check_count(num_envs, "num_envs")
        self.render_mode = _options.check_render_mode(render_mode, RENDER_MODES)
        mode = parse_autoreset_mode(autoreset_mode)
        native = _options.open_native(num_envs, options, **self._front(mode))
        self._start(native, mode)
        self.metadata["render_fps"] = render_fps(self.config["control_period"], self.config["action_repeat"])
        self._render = BatchRender(self.render_mode, native) if self.render_mode else None

    def _restarted(self, mask: np.ndarray | None, *, reset: bool) -> None:
        if self._render is not None:
            self._render.record(mask, restart_all=reset and mask is None)

    def render(self) -> tuple[np.ndarray | None, ...] | None:
        """One figure per env of its episode so far (``rgb_array``: images)."""
        if self._render is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        return tuple(self._render.draw(i, title=f"env {i}") for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        """Closes the render window, if any."""
        if self._render is not None:
            self._render.close()
