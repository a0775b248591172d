# Type stubs of the extension module `clutch_env._native` (docs: the Rust `///` comments,
# shown by `help()`). tests/python/test_env_stubs.py checks them against the module.
from os import PathLike
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

__version__: str
BASELINES: list[str]
#: The vehicle tasks, in declaration order (``env_core::params::Task::preset``): each one has
#: its Gymnasium ids.
VEHICLE_TASKS: list[str]
#: The names of the failure codes of the step summary (code ``k`` is ``FAILURE_NAMES[k]``).
FAILURE_NAMES: list[str]
#: The metrics of the episode summary, in its order: ``(name, SI unit, label, kind)``, kind
#: ``flag`` (bool column), ``value``, ``optional`` (NaN where absent) or ``count``
#: (``env_core::metrics::METRICS``).
METRICS: list[tuple[str, str, str, str]]
#: The engagement cost's terms, in the summary's order (columns ``cost_<name>``):
#: ``(name, unit of the scale, scale, default weight, docs formula, label)``; term =
#: ``weight * measure / scale`` (``env_core::metrics::COST_TERMS``).
COST_TERMS: list[tuple[str, str, float, float, str, str]]

SignalRow = tuple[str, str, float, float, float]

class ClutchEnvError(Exception): ...
class InvalidParamsError(ClutchEnvError, ValueError):
    errors: list[tuple[str, str, str]]

class InvalidInputError(ClutchEnvError, ValueError):
    field: str

class ParseError(ClutchEnvError, ValueError):
    field: str

class InvalidTypeError(ClutchEnvError, TypeError):
    field: str

class ClutchIOError(ClutchEnvError, OSError): ...
class InternalError(ClutchEnvError, RuntimeError): ...

class VecEnv:
    def __init__(
        self,
        config_json: str,
        num_envs: int,
        seed: int = 0,
        params_path: str | PathLike[str] | None = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def config_json(self) -> str: ...
    @property
    def autoreset(self) -> str: ...
    @property
    def residual(self) -> bool: ...
    @property
    def control_period(self) -> float: ...
    def signals(self) -> list[SignalRow]: ...
    def action_signals(self) -> list[SignalRow]: ...
    def reset(
        self, seed: int | None = None, mask: npt.NDArray[np.bool_] | None = None
    ) -> npt.NDArray[np.float32]: ...
    def reset_each(
        self,
        seeds: Sequence[int | None],
        mask: npt.NDArray[np.bool_] | None = None,
        stream_offset: int = 0,
    ) -> npt.NDArray[np.float32]: ...
    def step(
        self, actions: npt.NDArray[np.float32], float32_rewards: bool = False
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64] | npt.NDArray[np.float32],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]: ...
    def plant_columns(self, names: Sequence[str]) -> npt.NDArray[np.float64]: ...
    def params_json(self, envs: Sequence[int] | None = None) -> list[str]: ...
    def snapshot_json(self) -> str: ...
    def restore_json(self, snapshot: str) -> npt.NDArray[np.float32]: ...
    def clamp_load_refs(self) -> npt.NDArray[np.float64]: ...
    def empty_infos(self) -> list[dict[str, Any]]: ...

class Policy:
    def __init__(
        self,
        name: str,
        config_json: str = "{}",
        params_path: str | PathLike[str] | None = None,
        settings_json: str | None = None,
    ) -> None: ...
    @property
    def name(self) -> str: ...
    def act(
        self,
        obs: npt.NDArray[np.float32],
        episode_start: npt.NDArray[np.bool_] | None = None,
    ) -> npt.NDArray[np.float32]: ...
    def reset(self) -> None: ...

def simulate(
    profile: Sequence[tuple[float, float]] | None = None,
    profile_name: str | None = None,
    profile_csv: str | None = None,
    params_json: str | None = None,
    params_path: str | PathLike[str] | None = None,
    initial: str | None = None,
    control_period: float = 1e-3,
    duration: float | None = None,
) -> dict[str, npt.NDArray[np.float64]]: ...
def bench_native(
    config_json: str, num_envs: int, steps: int, action: float = 0.0, seed: int = 0
) -> float: ...
def default_config_json() -> str: ...
def distribution(values: Sequence[float]) -> tuple[int, float, float, float] | None:
    """``(count, mean, median, p95)``, the 95th percentile by nearest rank (clutch-sim's report)."""

#: The report's rows (``baselines::evaluation::rows``): ``(key, label, summary column, scale)``;
#: a row's value is the summary column's divided by the scale (the cost, then every metric the
#: episode record shows).
REPORT_ROWS: list[tuple[str, str, str, float]]

class Report:
    """The report of a set of episodes (``baselines::evaluation::Report``, clutch-sim's)."""
    def __init__(
        self, success: Sequence[bool], failed: Sequence[bool], values: Sequence[Sequence[float]]
    ) -> None: ...
    @property
    def episodes(self) -> int: ...
    @property
    def success_rate(self) -> float: ...
    @property
    def failure_rate(self) -> float: ...
    @property
    def metrics(self) -> list[tuple[str, tuple[int, float, float, float] | None]]: ...

def report_table(reports: Sequence[tuple[str, Report]]) -> str:
    """The Markdown table of ``(name, report)`` pairs side by side, as ``clutch-sim compare`` prints it."""
def nominal_randomization_json() -> str: ...
def task_randomization_json(task: str) -> str: ...
def baseline_settings_json(name: str, task: str) -> str: ...
def observation_signals(
    observation: str = "sensors", time_limit: float = 1.5, modes: int = 6
) -> list[SignalRow]: ...

def remote_codes() -> tuple[int, list[tuple[str, int]], list[tuple[int, str]]]: ...
def remote_default_endpoint() -> str: ...

class RemoteShards:
    def __init__(
        self,
        endpoints: list[str],
        num_envs: int,
        config_json: str,
        servers: list[str] | None,
        prefix: str,
        timeout: float,
        config_file: str | None = None,
        config_keys_json: str | None = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def shards(self) -> list[tuple[str, str, int, int, str]]: ...
    def spec_jsons(self) -> list[str]: ...
    def lost(self, k: int) -> bool: ...
    def reset_each(
        self, seeds: Sequence[int | None], mask: Sequence[bool] | None, stream_offset: int
    ) -> npt.NDArray[np.float32]: ...
    def step(self, actions: npt.NDArray[np.float32]) -> dict[str, Any]: ...
    def snapshot(self) -> list[str]: ...
    def restore(self, snapshots: Sequence[str]) -> npt.NDArray[np.float32]: ...
    def close(self) -> None: ...
