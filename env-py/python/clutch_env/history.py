"""Observation history: the last ``k`` observations, each with the action that led to it.

A memoryless policy cannot tell a late kiss point from a weak lining or a heavy vehicle from a
strong engine; how the plant answered the last actions can. :class:`History` is the one rule
(a batch of rolling windows); the wrappers only apply it to a front:

- :class:`HistoryObservation`: a Gymnasium ``Env`` (``gym.make(id)``);
- :class:`HistoryVectorObservation`: a Gymnasium ``VectorEnv`` (``gym.make_vec(id, ...)``,
  :class:`clutch_env.ClutchVectorEnv`, the remote vector env), every autoreset mode;
- :class:`VecHistory`: a stable-baselines3 ``VecEnv`` (:class:`clutch_env.sb3.ClutchVecEnv`,
  the remote one), with the terminal observation of an ended episode as a history too.

The observation becomes ``k`` entries, oldest first, each ``[obs_t, a_{t-1}]`` (the
observation and the action applied in the step that ended at it; 0 before an episode's first
step). A new episode's window holds its first observation ``k`` times with zero actions, so
the history never mixes two episodes. ``python -m clutch_env train --history K`` trains with
it and ``evaluate`` applies the run's ``K``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from . import _options

#: Largest history length accepted (a bound before any allocation).
MAX_LENGTH = 256


def check_length(length: Any) -> int:
    """``length`` as an int in 1..MAX_LENGTH, else ``InvalidInputError``/``InvalidTypeError``."""
    if isinstance(length, bool) or not isinstance(length, (int, np.integer)):
        raise _options.invalid_type("history", f"{length!r}: an integer")
    if not 1 <= int(length) <= MAX_LENGTH:
        raise _options.invalid_input("history", f"{length}: must be within 1..{MAX_LENGTH}")
    return int(length)


def history_space(observation: gym.spaces.Box, action: gym.spaces.Box, length: int) -> gym.spaces.Box:
    """The flat Box of ``length`` entries ``[obs, action]`` (single-env spaces)."""
    low = np.concatenate([observation.low.ravel(), action.low.ravel()]).astype(np.float32)
    high = np.concatenate([observation.high.ravel(), action.high.ravel()]).astype(np.float32)
    return gym.spaces.Box(np.tile(low, length), np.tile(high, length), dtype=np.float32)


class History:
    """Rolling windows of ``length`` entries ``[obs, action]`` for ``num_envs`` envs. With
    ``action_space`` an action is recorded clipped to its box, as the env applies it (so the
    window stays within :func:`history_space`)."""

    def __init__(self, num_envs: int, obs_dim: int, act_dim: int, length: int,
                 action_space: gym.spaces.Box | None = None):
        self.length = check_length(length)
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.window = np.zeros((num_envs, self.length, obs_dim + act_dim), np.float32)
        self._bounds = (None if action_space is None else
                        (action_space.low.ravel().astype(np.float32), action_space.high.ravel().astype(np.float32)))

    def _applied(self, actions: np.ndarray, rows: int) -> np.ndarray:
        """``actions`` as ``(rows, act_dim)``, clipped to the action box when there is one."""
        a = np.asarray(actions, np.float32).reshape(rows, -1)
        return a if self._bounds is None else np.clip(a, *self._bounds)

    def start(self, obs: np.ndarray, mask: np.ndarray | None = None) -> None:
        """New episodes (all envs, or those of ``mask``) at their first observation."""
        rows = slice(None) if mask is None else np.asarray(mask, bool)
        first = np.zeros((len(self.window), self.obs_dim + self.act_dim), np.float32)
        first[:, :self.obs_dim] = np.asarray(obs, np.float32).reshape(len(self.window), -1)
        self.window[rows] = first[rows, None, :]

    def push(self, obs: np.ndarray, actions: np.ndarray, started: np.ndarray | None = None) -> None:
        """One step: ``obs`` after ``actions``; the envs of ``started`` begin a new episode
        at ``obs`` instead (an autoreset)."""
        n = len(self.window)
        entry = np.empty((n, self.obs_dim + self.act_dim), np.float32)
        entry[:, :self.obs_dim] = np.asarray(obs, np.float32).reshape(n, -1)
        entry[:, self.obs_dim:] = self._applied(actions, n)
        self.window[:, :-1] = self.window[:, 1:]
        self.window[:, -1] = entry
        if started is not None and np.any(started):
            self.start(obs, started)

    def peek(self, index: int, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Env ``index``'s flat window had it stepped to ``obs`` after ``action`` (the
        terminal observation of an episode that was reset in the same step)."""
        w = self.window[index].copy()
        w[:-1] = w[1:]
        w[-1, :self.obs_dim] = np.asarray(obs, np.float32).ravel()
        w[-1, self.obs_dim:] = self._applied(action, 1)[0]
        return w.ravel()

    def observations(self) -> np.ndarray:
        """``(num_envs, length·(obs_dim + act_dim))``."""
        return self.window.reshape(len(self.window), -1).copy()


class HistoryObservation(gym.Wrapper):
    """A Gymnasium env whose observation is its :class:`History` of ``length``."""

    def __init__(self, env: gym.Env, length: int):
        super().__init__(env)
        self._history = History(1, int(np.prod(env.observation_space.shape)),
                                int(np.prod(env.action_space.shape)), length, env.action_space)
        self.observation_space = history_space(env.observation_space, env.action_space, length)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._history.start(obs[None])
        return self._history.observations()[0], info

    def step(self, action: Any) -> tuple[np.ndarray, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._history.push(obs[None], np.asarray(action, np.float32)[None])
        return self._history.observations()[0], reward, terminated, truncated, info


class HistoryVectorObservation(gym.vector.VectorWrapper):
    """A Gymnasium vector env whose observations are :class:`History` windows; honours the
    env's ``metadata["autoreset_mode"]`` (next-step, same-step, disabled)."""

    def __init__(self, env: gym.vector.VectorEnv, length: int):
        super().__init__(env)
        single = history_space(env.single_observation_space, env.single_action_space, length)
        self.single_observation_space = single
        self.observation_space = gym.vector.utils.batch_space(single, env.num_envs)
        self._history = History(env.num_envs, int(np.prod(env.single_observation_space.shape)),
                                int(np.prod(env.single_action_space.shape)), length, env.single_action_space)
        self._mode = env.metadata.get("autoreset_mode", gym.vector.AutoresetMode.NEXT_STEP)
        self._ended = np.zeros(env.num_envs, bool)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        mask = (kwargs.get("options") or {}).get("reset_mask")
        self._history.start(obs, mask)
        self._ended[slice(None) if mask is None else np.asarray(mask, bool)] = False
        return self._history.observations(), info

    def step(self, actions: Any) -> tuple[np.ndarray, Any, Any, Any, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(actions)
        ended = np.asarray(terminated) | np.asarray(truncated)
        if self._mode == gym.vector.AutoresetMode.NEXT_STEP:
            started, self._ended = self._ended, ended
        elif self._mode == gym.vector.AutoresetMode.SAME_STEP:
            started = ended
        else:
            started = None
        self._history.push(obs, np.asarray(actions, np.float32), started)
        return self._history.observations(), reward, terminated, truncated, info


def VecHistory(venv: Any, length: int) -> Any:
    """A stable-baselines3 ``VecEnv`` whose observations are :class:`History` windows (the
    class is built on first use: stable-baselines3 is an optional dependency)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class _VecHistory(VecEnvWrapper):
        def __init__(self, venv: Any, length: int):
            self._history = History(venv.num_envs, int(np.prod(venv.observation_space.shape)),
                                    int(np.prod(venv.action_space.shape)), length, venv.action_space)
            super().__init__(venv, observation_space=history_space(venv.observation_space, venv.action_space, length))
            self._actions = np.zeros((venv.num_envs, self._history.act_dim), np.float32)

        def reset(self) -> np.ndarray:
            obs = self.venv.reset()
            self._history.start(obs)
            return self._history.observations()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.asarray(actions, np.float32).reshape(self.num_envs, -1)
            self.venv.step_async(actions)

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
            obs, rewards, dones, infos = self.venv.step_wait()
            for i in np.flatnonzero(dones):
                terminal = infos[i].get("terminal_observation")
                if terminal is not None:
                    infos[i] = dict(infos[i], terminal_observation=self._history.peek(i, terminal, self._actions[i]))
            self._history.push(obs, self._actions, dones)
            return self._history.observations(), rewards, dones, infos

    return _VecHistory(venv, length)
