"""``ClutchEnv``: one engagement environment as a ``gymnasium.Env`` (a batch of one in Rust)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from . import _docs, _infos, _native, _options
from ._pickle import NativeFront
from ._seeding import Seeding
from ._spec import Spec
from .render import HUMAN_FPS, RENDER_FPS, RENDER_MODES, BatchRender, render_fps


class ClutchEnv(NativeFront, gym.Env[np.ndarray, np.ndarray]):
    __doc__ = f"""Closing a dry clutch after a gearshift, with an electrohydraulic actuator.

    ## Description
    The last phase of a gearshift (docs/MODEL.md §3): the new gear is engaged, the clutch open (or
    pre-filled at the kiss point), engine and disc turn at different speeds. The agent drives
    the solenoid current of the valve that releases the oil, so that the clamp load rises and
    the speeds lock up quickly, with little friction energy and little vehicle jerk. The plant
    (solenoid, spool valve with dead zone and flow forces, 6-mode fluid line, chamber,
    Belleville hysteresis, plate, stick-slip friction, compliant driveline) is simulated in
    Rust (``env_core``) at 25 µs sub-steps (second order) per control period.

    ## Action Space
    ``{_docs.action_space()!r}`` (from the core's action table). ``action_mode="direct"``:
    the coil current ``i_c = i_min + (a + 1)/2 · (i_max − i_min)`` (default 0 … 1.5 A). ``"residual"``:
    ``i_c = i_base + residual_scale · a``, ``a`` in ``[-action_bound, action_bound]``, ``i_base``
    the current of the baseline controller ``residual_controller`` (reported as
    ``info["base_current"]``). Both clipped to the range.

    ## Observation Space
    ``Box(low, high, ({len(_native.observation_signals("sensors"))},), float32)`` with ``observation="sensors"`` (what a production AMT
    measures, with the configured noise and delay; entry = SI value / scale):

{_docs.section(_docs.observation_table("sensors"))}

    ``observation="full"``: the whole plant state without noise ({len(_native.observation_signals("full"))}
    entries with the default 6 line modes), for privileged training; ``observation_names``
    lists the entries.

    ## Rewards
{_docs.section(_docs.rewards())}

    ## Starting State
    Drawn at each reset from the nominal ``params`` and the ``randomization`` ranges (oil
    temperature, friction, clamp spring, engine torque, slip speed, vehicle mass, gear,
    downshifts), with this env's generator; ``params.scenario.initial_actuator`` sets the
    actuator start (``open`` by default, ``kiss_point`` pre-filled, ``closed``).

    ## Episode End
    - Termination (success): lock-up (``|ω_e − ω_c2| < lock.slip_threshold``) held for
      ``lock.hold_time``, then the settle window ``lock.settle_time`` seen (shuffle scored).
    - Termination (failure): engine stall below ``limits.idle_speed``, chamber pressure above
      ``limits.max_pressure``, or a non-finite state.
    - Truncation: at ``time_limit`` (the env counts it: register no ``max_episode_steps``).

    The final step's ``info`` holds ``success`` (and ``is_success``, the same flag under the
    name stable-baselines3 reads for ``rollout/success_rate`` and ``EvalCallback``), ``failure`` (one of {_docs.failures()}),
    ``episode_return``, ``episode_length`` and the engagement metrics ({_docs.metrics()}; those that do
    not apply are absent). Every step's ``info`` holds ``jerk`` [m/s³] and, in residual
    mode, ``base_current`` [A] and ``clamp_load_ref`` (the baseline's clamp-load reference
    ``n_cd`` [N], when it has one).

    ## Arguments
    ``gymnasium.make("ClutchEngagement-v1", render_mode=None, env_index=0, **options)``; the
    registered ids set some options (``clutch_env.TASKS``): ``ClutchEngagement-v1`` is the
    default task (5 ms agent steps, residual action over backstepping, randomised plants), the
    ``-v1`` vehicle ids start at the best tuned classical controller, ``ClutchEngagementPaper-v0``
    is the paper-faithful task (the defaults below).
    ``env_index`` selects the random stream: env ``k`` of a ``ClutchVectorEnv`` reset with
    seed ``s`` equals a ``ClutchEnv(env_index=k)`` reset with seed ``s``. The options are the
    fields of ``env_core::EnvConfig``, listed by ``clutch_env.default_options()``; nested ones
    take dicts with any subset of their fields. Every option is checked; errors name it
    (``ValueError``/``TypeError`` subclasses of ``clutch_env.ClutchEnvError``). Here
    ``threads`` defaults to 1.

{_docs.section(_docs.options())}

    ## Version History
    Each id's full history and page: ``clutch_env._ids``, ``docs/envs/<id>.md``.

{_docs.section(_docs.id_histories())}
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": RENDER_FPS}
    _render: BatchRender | None = None  # until __init__ opens one

    def __init__(self, render_mode: str | None = None, env_index: int = 0, **options: Any):
        self.render_mode = _options.check_render_mode(render_mode, RENDER_MODES)
        self.env_index = _options.check_count(env_index, "env_index", 0, 2**63 - 1)
        self._batch = _options.open_native(
            1,
            options,
            where="ClutchEnv",
            autoreset=_options.AUTORESET_OPTIONS[AutoresetMode.DISABLED],
            why="a single env does not reset itself (use ClutchVectorEnv)",
            defaults={"threads": 1},
            arguments=_options.front_arguments(type(self).__init__),
        )
        spec = Spec.of(self._batch)
        #: The resolved options (every field, defaults included).
        self.config: dict[str, Any] = spec.config
        #: Names of the observation entries.
        self.observation_names = spec.observation_names
        self.observation_space = spec.observation_space
        self.action_space = spec.action_space
        self._action_dim = spec.action_dim
        self._seeding = Seeding(1)
        self._needs_reset = True
        self._render = BatchRender(self.render_mode, self._batch) if self.render_mode else None
        self.metadata = {**type(self).metadata, "render_fps": render_fps(
            self.config["control_period"], self.config["action_repeat"])}
        self._render_every = max(1, round(self.metadata["render_fps"] / HUMAN_FPS))
        self._steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; ``seed`` restarts this env's stream ``(seed, env_index)``."""
        if options:
            raise _options.invalid_input(
                "options", f"unknown reset options {sorted(options)} (ClutchEnv takes none)"
            )
        seeds = self._seeding.seeds(seed, lambda: self.np_random)
        super().reset(seed=seed)
        obs = self._batch.reset_each(seeds, None, self.env_index)
        self._needs_reset = False
        self._steps = 0
        if self._render is not None:
            self._render.record(restart_all=True)
            if self.render_mode == "human":
                self.render()
        return obs[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Advances one control period with ``action`` (in the action space)."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step() (the episode has ended)")
        a = _options.actions_array(action, 1, self._action_dim, single=True)
        obs, rewards, terminated, truncated, native_info = self._batch.step(a)
        term, trunc = bool(terminated[0]), bool(truncated[0])
        info = _infos.step_row(native_info, 0)
        if term or trunc:
            info.update(_infos.summary_row(native_info["summary"], 0))
            self._needs_reset = True
        self._steps += 1
        if self._render is not None:
            self._render.record()
            if self.render_mode == "human" and (term or trunc or self._steps % self._render_every == 0):
                self.render()
        return obs[0], float(rewards[0]), term, trunc, info

    def render(self) -> np.ndarray | None:
        """The episode so far (clamp load vs reference, travel, speeds, current)."""
        if self._render is None:
            gym.logger.warn(
                "render() called without a render_mode: pass render_mode='rgb_array' or 'human'"
            )
            return None
        return self._render.draw(0, title=self.spec.id if self.spec is not None else "ClutchEngagement")

    def close(self) -> None:
        """Closes the render window, if any."""
        if self._render is not None:
            self._render.close()
