"""Privileged plant data for an asymmetric actor-critic: the critic knows the drawn plant.

Each episode draws its plant (oil temperature, lining friction and slope, kiss-point offset,
cushion spring, vehicle mass, gear, pedal, grade, engine torque). A policy acting on the
sensors must infer them; its critic need not, because the critic is only used in training:
knowing the plant, it predicts the cost-to-go with less variance, and the actor's advantage
estimates are sharper (asymmetric actor-critic, Pinto et al. 2018, "Asymmetric Actor Critic
for Image-Based Robot Learning", RSS).

- :data:`PRIVILEGED`: the privileged entries, each a parameter of the drawn plant with the
  centre and scale that make it O(1) over the randomised ranges;
- :class:`VecPrivileged`: a stable-baselines3 ``VecEnv`` wrapper whose observations become
  ``{"observation": obs, "privileged": p}`` (the terminal observation of an ended episode
  carries that episode's plant: a plant is constant within an episode);
- :class:`AsymmetricActorCriticPolicy`: SB3's ``MultiInputPolicy`` whose actor reads the
  observation only (its extractor zeroes the privileged entries, so they cannot reach the
  action) and whose critic reads both.

``python -m clutch_env train --privileged`` trains with them; ``evaluate`` applies the
wrapper to such a run. A trained actor needs only the sensors: any ``privileged`` input
gives the same action (tested). The module needs the ``[sb3]`` extra (stable-baselines3).
"""

from __future__ import annotations

import json
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from . import _extras, _options

_extras.require("stable_baselines3", "sb3", "the privileged critic")

import torch as th  # noqa: E402
from stable_baselines3.common.policies import MultiInputActorCriticPolicy  # noqa: E402
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor  # noqa: E402
from stable_baselines3.common.vec_env import VecEnvWrapper  # noqa: E402

from .sb3 import native_batch  # noqa: E402


class Entry(NamedTuple):
    """One privileged entry: ``(value - centre) / scale`` of the parameter at ``path``."""

    path: str
    centre: float
    scale: float
    unit: str


#: The privileged entries: the parameters the task's randomisation draws
#: (``_native.task_randomization_json``), centred and scaled by their nominal ranges.
PRIVILEGED: tuple[Entry, ...] = (
    Entry("fluid.temperature", 40.0, 60.0, "°C"),  # -20...100
    Entry("friction.scale", 1.0, 0.15, "-"),  # 0.85...1.15
    Entry("friction.slope", 0.0, 0.005, "1/(m/s)"),  # -0.002...0 (judder family -0.009)
    Entry("plate.kiss_point_offset", 0.0, 3e-4, "m"),  # ±0.3 mm
    Entry("plate.cushion.y.1", 5500.0, 440.0, "N"),  # cushion spring x 0.92...1.08
    Entry("driveline.vehicle_mass", 1400.0, 300.0, "kg"),  # 1100...1700
    Entry("driveline.grade", 0.0, 0.06, "rad"),  # 0...0.06
    Entry("scenario.gear", 3.0, 2.0, "-"),  # 1...5
    Entry("scenario.vehicle_speed", 15.0, 15.0, "m/s"),
    Entry("scenario.demand", 0.6, 0.4, "-"),  # 0...1
    Entry("scenario.engine_torque", 100.0, 50.0, "N m"),  # 50...150
    Entry("scenario.slip_speed", 0.0, 200.0, "rad/s"),
)


def _value(params: Any, path: str) -> float:
    node = params
    for key in path.split("."):
        node = node[int(key)] if isinstance(node, list) else node[key]
    return float(node)


def privileged(params_json: list[str]) -> np.ndarray:
    """The privileged rows ``(len(params_json), len(PRIVILEGED))`` of plants given as JSON
    (``_native.VecEnv.params_json``)."""
    rows = np.empty((len(params_json), len(PRIVILEGED)), np.float32)
    for i, text in enumerate(params_json):
        params = json.loads(text)
        rows[i] = [(_value(params, e.path) - e.centre) / e.scale for e in PRIVILEGED]
    return rows


def observation_space(observation: gym.spaces.Box) -> gym.spaces.Dict:
    """The single-env ``Dict`` space of ``observation`` with its privileged entries."""
    return gym.spaces.Dict({
        "observation": observation,
        "privileged": gym.spaces.Box(-np.inf, np.inf, (len(PRIVILEGED),), np.float32),
    })


class VecPrivileged(VecEnvWrapper):
    """A stable-baselines3 ``VecEnv`` whose observations carry the privileged entries."""

    def __init__(self, venv: Any):
        super().__init__(venv, observation_space=observation_space(venv.observation_space))
        self._native = native_batch(venv)
        if not hasattr(self._native, "params_json"):
            raise _options.invalid_type("venv", "privileged plant data needs a local batch (the remote one does not send its plants)")
        self._rows = np.zeros((venv.num_envs, len(PRIVILEGED)), np.float32)

    def _observe(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        return {"observation": obs, "privileged": self._rows.copy()}

    def reset(self) -> dict[str, np.ndarray]:
        obs = self.venv.reset()
        self._rows[:] = privileged(self._native.params_json())
        return self._observe(obs)

    def step_wait(self) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, dones, infos = self.venv.step_wait()
        ended = np.flatnonzero(dones)
        for i in ended:
            terminal = infos[i].get("terminal_observation")
            if terminal is not None:
                # The ended episode's plant, read before the autoreset drew the next one.
                infos[i] = dict(infos[i], terminal_observation={"observation": terminal,
                                                                "privileged": self._rows[i].copy()})
        if len(ended):
            self._rows[ended] = privileged(self._native.params_json([int(i) for i in ended]))
        return self._observe(obs), rewards, dones, infos


class PrivilegedView(BaseFeaturesExtractor):
    """``[observation, privileged]`` flattened; with ``hide_privileged`` the privileged entries
    are zeros (the actor's view: the same width, so SB3's ``MlpExtractor`` serves both
    networks, and no gradient reaches the actor's weights on them)."""

    def __init__(self, observation_space: gym.spaces.Dict, hide_privileged: bool = False):
        dims = [int(np.prod(observation_space[k].shape)) for k in ("observation", "privileged")]
        super().__init__(observation_space, features_dim=sum(dims))
        self.hide_privileged = hide_privileged

    def forward(self, obs: dict[str, th.Tensor]) -> th.Tensor:
        privileged = obs["privileged"].flatten(1)
        if self.hide_privileged:
            privileged = th.zeros_like(privileged)
        return th.cat([obs["observation"].flatten(1), privileged], dim=1)


class AsymmetricActorCriticPolicy(MultiInputActorCriticPolicy):
    """SB3's actor-critic with separate extractors: the actor's hides the privileged entries,
    the critic's reads them."""

    def __init__(self, *args: Any, **kwargs: Any):
        kwargs.update(share_features_extractor=False, features_extractor_class=PrivilegedView,
                      features_extractor_kwargs={})
        super().__init__(*args, **kwargs)
        # Parameter-free views: replacing the actor's after the optimiser was built changes
        # nothing the optimiser holds.
        self.pi_features_extractor = PrivilegedView(self.observation_space, hide_privileged=True)
        self.features_extractor = self.pi_features_extractor
