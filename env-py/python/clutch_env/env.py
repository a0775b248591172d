"""``ClutchEnv``: one engagement environment as a ``gymnasium.Env`` (a batch of one in Rust)."""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _infos, _native, _options
from .render import RENDER_FPS, RENDER_MODES, SIGNALS, EpisodeRecorder, Renderer


def observation_space(signals: list[tuple[str, str, float, float, float]]) -> spaces.Box:
    """The observation ``Box`` of the native signal table (bounds from ``spec.rs``)."""
    low = np.array([s[3] for s in signals], dtype=np.float32)
    high = np.array([s[4] for s in signals], dtype=np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


def action_space() -> spaces.Box:
    """The action ``Box``: one normalised entry in ``[-1, 1]``."""
    return spaces.Box(low=-1.0, high=1.0, shape=(1,), dtype=np.float32)


def observation_table(observation: str = "sensors") -> str:
    """The observation entries as a table (name, unit, bounds), for docs."""
    rows = _native.observation_signals(observation)
    lines = ["| # | entry | unit | low | high |", "|---|---|---|---|---|"]
    lines += [f"| {k} | `{n}` | {u} | {lo:g} | {hi:g} |" for k, (n, u, _, lo, hi) in enumerate(rows)]
    return "\n".join("    " + line for line in lines)


class ClutchEnv(gym.Env[np.ndarray, np.ndarray]):
    __doc__ = f"""Closing a dry clutch after a gearshift, with an electrohydraulic actuator.

    ## Description
    The last phase of a gearshift (MODEL.md §3): the new gear is engaged, the clutch open (or
    pre-filled at the kiss point), engine and disc turn at different speeds. The agent drives
    the solenoid current of the valve that releases the oil, so that the clamp load rises and
    the speeds lock up quickly, with little friction energy and little vehicle jerk. The plant
    (solenoid, spool valve with dead zone and flow forces, 6-mode fluid line, chamber,
    Belleville hysteresis, plate, stick-slip friction, compliant driveline) is simulated in
    Rust (``env_core``) at 25 µs sub-steps (second order) per control period.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``. ``action_mode="direct"``: the coil current
    ``i_c = i_min + (a + 1)/2 · (i_max − i_min)`` (default 0 … 1.5 A). ``"residual"``:
    ``i_c = i_base + residual_scale · a``, ``i_base`` the current of the baseline controller
    ``residual_controller`` (reported as ``info["base_current"]``). Both clipped to the range.

    ## Observation Space
    ``Box(low, high, (6,), float32)`` with ``observation="sensors"`` (what a production AMT
    measures, with the configured noise and delay; entry = SI value / scale):

{observation_table("sensors")}

    ``observation="full"``: the whole plant state without noise ({len(_native.observation_signals("full"))}
    entries with the default 6 line modes), for privileged training; ``observation_names``
    lists the entries.

    ## Rewards
    Per control period ``T``: ``−(w_time·T·[not locked] + w_jerk·(j / 10 m/s³)²·T +
    w_energy·ΔE / 1 kJ)``, ``+lock_bonus`` on success, ``−failure_penalty`` on failure
    (``reward`` option; defaults 1, 1, 0.5, 1, 5).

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

    The final step's ``info`` holds ``success``, ``failure`` (``"none"``, ``"stall"``,
    ``"over_pressure"``, ``"non_finite"``), ``episode_return``, ``episode_length`` and the
    engagement metrics (``locked``, ``engagement_time``, ``dissipated_energy`` [J],
    ``peak_jerk``, ``rms_jerk`` [m/s³], ``shuffle`` [%], ``lurch`` [m/s²],
    ``min_engine_speed`` [rad/s], ``clamp_load_rms_error`` [N], ``duration`` [s]; those that do
    not apply are absent). Every step's ``info`` holds ``jerk`` [m/s³] and, in residual
    mode, ``base_current`` [A] and ``clamp_load_ref`` (the baseline's clamp-load reference
    ``n_cd`` [N], when it has one).

    ## Arguments
    ``gymnasium.make("ClutchEngagement-v0", render_mode=None, env_index=0, **options)``.
    ``env_index`` selects the random stream: env ``k`` of a ``ClutchVectorEnv`` reset with
    seed ``s`` equals a ``ClutchEnv(env_index=k)`` reset with seed ``s``. The options are the
    fields of ``env_core::EnvConfig`` (``clutch_env.default_options()`` lists them with their
    defaults); nested ones take dicts with any subset of their fields:
    ``params`` (dict, or a ``.toml``/``.json`` file path), ``randomization`` (dict of
    ``[lo, hi]`` ranges, or ``"nominal"``), ``control_period`` [s], ``time_limit`` [s],
    ``observation`` (``"sensors"``, ``"full"``), ``sensors`` (``position_noise``,
    ``pressure_noise``, ``speed_noise``, ``current_noise``, ``*_step`` quantisation,
    ``delay`` [periods]), ``action_mode`` (``"direct"``, ``"residual"``), ``residual_scale``
    [A], ``residual_controller`` (``"backstepping"``, ``"ramp"``, ``"pi"``), ``reward``,
    ``lock``, ``limits``, ``threads`` (default 1 here). Every option is checked; errors name
    it (``ValueError``/``TypeError`` subclasses of ``clutch_env.ClutchEnvError``).

    ## Version History
    - v0: initial version.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": RENDER_FPS}

    def __init__(self, render_mode: str | None = None, env_index: int = 0, **options: Any):
        self.render_mode = _options.check_render_mode(render_mode, RENDER_MODES)
        self.env_index = _options.check_count(env_index, "env_index", 0, 2**63 - 1)
        if "autoreset" in options:
            raise _options.invalid_input(
                "autoreset", "a single env does not reset itself (use ClutchVectorEnv)"
            )
        text, params_path = _options.build({"threads": 1, **options}, where="ClutchEnv")
        config = json.loads(text)
        config["autoreset"] = "disabled"
        self._native = _native.VecEnv(json.dumps(config), 1, 0, params_path)
        #: The resolved options (every field, defaults included).
        self.config: dict[str, Any] = json.loads(self._native.config_json)
        signals = self._native.signals()
        #: Names of the observation entries.
        self.observation_names = tuple(s[0] for s in signals)
        self.observation_space = observation_space(signals)
        self.action_space = action_space()
        self._seeded = False
        self._needs_reset = True
        self._recorder = EpisodeRecorder(1) if self.render_mode else None
        self._renderer = Renderer(self.render_mode) if self.render_mode else None
        period = self.config["control_period"]
        self._render_every = max(1, round(1.0 / (RENDER_FPS * period)))
        self._steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; ``seed`` restarts this env's stream ``(seed, env_index)``."""
        super().reset(seed=seed)
        if options:
            raise _options.invalid_input(
                "options", f"unknown reset options {sorted(options)} (ClutchEnv takes none)"
            )
        seed = _options.check_seed(seed)
        if seed is None and not self._seeded:
            # First reset without a seed: a random one, from the generator gymnasium seeds.
            seed = int(self.np_random.integers(2**63))
        if seed is None:
            obs = self._native.reset()
        else:
            obs = self._native.reset_each([seed], None, self.env_index)
            self._seeded = True
        self._needs_reset = False
        self._steps = 0
        if self._recorder is not None:
            self._record(reset=True)
            if self.render_mode == "human":
                self.render()
        return obs[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Advances one control period with ``action`` (shape ``(1,)``, in ``[-1, 1]``)."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step() (the episode has ended)")
        a = _options.actions_array(action, 1, single=True)
        obs, rewards, terminated, truncated, native_info = self._native.step(a)
        term, trunc = bool(terminated[0]), bool(truncated[0])
        info = _infos.step_row(native_info, 0)
        if term or trunc:
            info.update(_infos.summary_row(native_info["summary"], 0))
            self._needs_reset = True
        self._steps += 1
        if self._recorder is not None:
            self._record(reset=False)
            if self.render_mode == "human" and (term or trunc or self._steps % self._render_every == 0):
                self.render()
        return obs[0], float(rewards[0]), term, trunc, info

    def _record(self, reset: bool) -> None:
        assert self._recorder is not None
        columns = self._native.plant_columns(list(SIGNALS))
        flags = np.array([reset]) if reset else None
        self._recorder.record(columns, self._native.clamp_load_refs(), flags)

    def render(self) -> np.ndarray | None:
        """The episode so far (clamp load vs reference, travel, speeds, current)."""
        if self._renderer is None or self._recorder is None:
            gym.logger.warn(
                "render() called without a render_mode: pass render_mode='rgb_array' or 'human'"
            )
            return None
        return self._renderer.render(self._recorder.trajectory(0), title="ClutchEngagement-v0")

    def close(self) -> None:
        """Closes the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()
