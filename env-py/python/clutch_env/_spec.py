"""What a front shows of its batch: the resolved options, the spaces and the entry names, all
read from the batch's own tables (the native ``VecEnv`` or the remote spec), never restated.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Protocol, Sequence

import numpy as np
from gymnasium import spaces

#: One entry of an observation or action: ``(name, unit, scale, low, high)``.
SignalRow = tuple[str, str, float, float, float]


class Batch(Protocol):
    """The part of the native ``VecEnv`` the fronts use; the remote shards offer it too."""

    @property
    def num_envs(self) -> int: ...
    @property
    def config_json(self) -> str: ...
    def signals(self) -> list[SignalRow]: ...
    def action_signals(self) -> list[SignalRow]: ...
    def reset_each(
        self, seeds: Sequence[int | None], mask: np.ndarray | None = None, stream_offset: int = 0
    ) -> np.ndarray: ...
    def step(
        self, actions: np.ndarray, float32_rewards: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]: ...
    def empty_infos(self) -> list[dict[str, Any]]: ...


def box(rows: Sequence[SignalRow]) -> spaces.Box:
    """The float32 ``Box`` of a signal table (bounds from ``env_core::spec``)."""
    low = np.array([r[3] for r in rows], dtype=np.float32)
    high = np.array([r[4] for r in rows], dtype=np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


@dataclass(frozen=True)
class Spec:
    """The resolved options, spaces and entry names of one env of a batch."""

    #: Every option with its value (defaults included).
    config: dict[str, Any]
    observation_names: tuple[str, ...]
    observation_space: spaces.Box
    action_names: tuple[str, ...]
    action_space: spaces.Box

    @classmethod
    def of(cls, batch: Batch) -> Spec:
        observations, actions = batch.signals(), batch.action_signals()
        return cls(
            config=json.loads(batch.config_json),
            observation_names=tuple(r[0] for r in observations),
            observation_space=box(observations),
            action_names=tuple(r[0] for r in actions),
            action_space=box(actions),
        )

    @property
    def action_dim(self) -> int:
        return len(self.action_names)

