"""Your own controller, scored like the baselines.

A controller is any object with two methods (subclassing :class:`Controller` is optional)::

    class MyController:
        output = "current"        # act returns the coil current [A]; "action": an env action
        options = {}              # environment options it runs under (optional)

        def reset(self, spec: ObservationSpec) -> None:
            ...                   # a new episode: spec names the observation entries and units

        def act(self, obs: numpy.ndarray) -> float:
            ...                   # one control period: the observation -> coil current [A]

``python -m clutch_env evaluate --task upshift my_module:MyController slip_control:tuned``
scores it on the same held-out plants and families, with the same tables, intervals and
normalised score as the baselines (``evaluate`` imports ``my_module`` from the current
directory or a ``path/to/file.py``; from Python, ``clutch_env.evaluate.evaluate`` takes the
class, or any callable without arguments that returns a controller, in its ``policies``).
docs/controller.md walks through one.

- ``output = "current"`` (default): ``act`` returns the coil current in amperes; the env runs
  in ``action_mode="direct"`` and the current is mapped onto its action (clipped to the coil's
  range, as every baseline's current is).
- ``output = "action"``: ``act`` returns the env's action itself (an array of the action
  space's shape), for a controller that runs in another mode, e.g. ``options =
  {"action_mode": "residual", "residual_controller": "slip_control"}`` to correct a baseline.
- ``options``: environment options laid over the evaluated task (``action_repeat`` for a
  slower controller, ``observation="full"`` for privileged control, ...). The plant and
  the scenario family are the evaluation's: a controller cannot choose its plants.

One controller object is made per plant (env) and reset at each of its episodes' starts; like
the baselines it knows the *nominal* plant (``spec.params``), never the randomised one it drives.

The native path, for a controller written in Rust: implement ``env_core::Controller``
(``reset(&Sensors)``, ``current(&ControlInput) -> f64`` in amperes, optionally
``desired_clamp_load``, ``snapshot``/``restore``) and an ``env_core::ControllerFactory``
(``build(&nominal, control_period)``), put the module in ``baselines/src/`` and its name in
``baselines::BASELINES`` and ``baselines::factory_with`` (``baselines/src/lib.rs``): every
front then runs it by name (``evaluate NAME``, ``residual_controller=NAME``,
``clutch-sim engage --controller NAME``, ``clutch_env.baselines``) at native speed.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import os
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from . import _options

#: What ``act`` returns: the coil current [A] or the env's action.
OUTPUTS = ("current", "action")


@dataclass(frozen=True)
class ObservationSpec:
    """What a controller is told at each episode's start: the observation's layout and units,
    the step and the actuator's range, and the nominal plant (the baselines' knowledge).

    Entry ``k`` of an observation is ``value / scales[k]`` of signal ``names[k]`` in SI units
    (``units[k]`` is the unit of the entry itself: mm, bar, 100 rad/s, A); :meth:`si` undoes
    the scale."""

    names: tuple[str, ...]
    units: tuple[str, ...]
    scales: tuple[float, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]
    #: Time between two ``act`` calls [s] (control period × ``action_repeat``).
    period: float
    #: The coil current's range [A] (what ``output="current"`` is clipped to).
    current_min: float
    current_max: float
    #: The task (``engagement``, ``upshift``, ``downshift``, ``launch``).
    task: str
    #: The nominal plant's parameters (``params``, as ``default_options()`` shows them).
    params: dict[str, Any] = field(repr=False, compare=False, default_factory=dict)

    def index(self, name: str) -> int:
        """The entry of signal ``name`` (``InvalidInputError`` naming the known ones)."""
        try:
            return self.names.index(name)
        except ValueError:
            raise _options.invalid_input("name", f"{name!r}: the observation has {', '.join(self.names)}") from None

    def si(self, obs: np.ndarray, name: str) -> float:
        """Signal ``name`` of ``obs`` in SI units (e.g. ``omega_e`` in rad/s, ``p_2`` in Pa)."""
        k = self.index(name)
        return float(obs[k]) * self.scales[k]

    @classmethod
    def of(cls, batch: Any) -> "ObservationSpec":
        """The spec of a native (or remote) batch."""
        config = json.loads(batch.config_json)
        rows = batch.signals()
        solenoid = config["params"]["solenoid"]
        return cls(
            names=tuple(r[0] for r in rows), units=tuple(r[1] for r in rows), scales=tuple(r[2] for r in rows),
            low=tuple(r[3] for r in rows), high=tuple(r[4] for r in rows),
            period=config["control_period"] * config["action_repeat"],
            current_min=solenoid["current_min"], current_max=solenoid["current_max"],
            task=config["task"], params=config["params"],
        )


class Controller:
    """A base class of controllers (optional: any object with ``reset`` and ``act`` works)."""

    #: ``"current"``: ``act`` returns amperes; ``"action"``: the env's action.
    output = "current"
    #: Environment options laid over the evaluated task.
    options: dict[str, Any] = {}

    def reset(self, spec: ObservationSpec) -> None:
        """A new episode starts; ``spec`` describes the observations ``act`` will get."""
        self.spec = spec

    def act(self, obs: np.ndarray) -> float | np.ndarray:
        """The command for one step from the observation ``obs``."""
        raise NotImplementedError


def load(target: str) -> Callable[[], Any]:
    """The controller factory (a class) named by ``module:Class`` or ``path/to/file.py:Class``;
    ``InvalidInputError`` naming ``policies`` if it cannot be imported."""
    module_name, _, attr = target.rpartition(":")
    if not module_name or not attr:
        raise _options.invalid_input("policies", f"{target!r}: expected module:Class")
    try:
        if module_name.endswith(".py"):
            name = os.path.splitext(os.path.basename(module_name))[0]
            spec = importlib.util.spec_from_file_location(name, module_name)
            if spec is None or spec.loader is None or not os.path.exists(module_name):
                raise ImportError(f"no file {module_name}")
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        else:
            if "" not in sys.path and os.getcwd() not in sys.path:
                sys.path.insert(0, os.getcwd())  # a module beside the command, as `python -m` finds it
            module = importlib.import_module(module_name)
    except ImportError as e:
        raise _options.invalid_input("policies", f"{target}: cannot import {module_name} ({e})") from None
    try:
        return getattr(module, attr)
    except AttributeError:
        raise _options.invalid_input("policies", f"{target}: {module_name} has no {attr!r}") from None


def is_target(spec: str) -> bool:
    """Whether an ``evaluate`` argument names a Python controller (``module:Class``)."""
    from ._native import BASELINES

    head, sep, tail = spec.rpartition(":")
    return bool(sep and head and tail) and head not in BASELINES and not os.path.exists(spec) \
        and tail.isidentifier()


def name_of(factory: Any) -> str:
    """A controller's label in the tables: its ``name`` attribute, else its class or function name."""
    name = getattr(factory, "name", None)
    if isinstance(name, str) and name:
        return name
    return getattr(factory, "__name__", type(factory).__name__)


class ControllerPolicy:
    """Runs one controller per env of a vector env: the adapter ``evaluate`` uses (also usable
    directly: :meth:`options` for the env, :meth:`start` with the env's batch, :meth:`act`)."""

    def __init__(self, factory: Callable[[], Any], name: str | None = None):
        if not callable(factory):
            raise _options.invalid_type("policies", f"{type(factory).__name__}: expected a controller class or factory")
        self.factory = factory
        self.name = name or name_of(factory)
        probe = factory()
        for method in ("reset", "act"):
            if not callable(getattr(probe, method, None)):
                raise _options.invalid_type("policies", f"{self.name}: a controller needs a {method}() method")
        self.output = getattr(probe, "output", "current")
        if self.output not in OUTPUTS:
            raise _options.invalid_input("policies", f"{self.name}: output {self.output!r}, expected one of {OUTPUTS}")
        self._options = dict(getattr(probe, "options", None) or {})
        if self.output == "current" and self._options.get("action_mode", "direct") != "direct":
            raise _options.invalid_input("policies", f"{self.name}: output 'current' runs in action_mode 'direct'; "
                                         "return an action (output = 'action') for another mode")
        self._controllers: list[Any] = []
        self.spec: ObservationSpec | None = None

    def options(self) -> dict[str, Any]:
        """The environment options the controller runs under."""
        return {"action_mode": "direct", **self._options}

    def start(self, batch: Any) -> None:
        """Binds the policy to ``batch`` (its observation spec and size): one controller per env."""
        self.spec = ObservationSpec.of(batch)
        self._controllers = [self.factory() for _ in range(batch.num_envs)]

    def act(self, obs: np.ndarray, starts: Sequence[bool]) -> np.ndarray:
        """Actions for the observations ``obs`` (one row per env); ``starts``: envs whose episode
        begins with this observation (their controller is reset first)."""
        assert self.spec is not None, "start() first"
        spec = self.spec
        out = []
        for k, (row, start) in enumerate(zip(obs, starts)):
            controller = self._controllers[k]
            if start:
                controller.reset(spec)
            command = controller.act(row)
            if self.output == "current":
                span = spec.current_max - spec.current_min
                a = 2.0 * (float(command) - spec.current_min) / span - 1.0
                out.append([min(max(a, -1.0), 1.0)])
            else:
                out.append(np.asarray(command, dtype=np.float32).reshape(-1))
        actions = np.asarray(out, dtype=np.float32)
        if not np.isfinite(actions).all():
            raise _options.invalid_input("policies", f"{self.name}: act() returned a non-finite command")
        return actions
