"""clutch_env: a fast, faithful RL environment for dry-clutch engagement.

- ``gymnasium.make("ClutchEngagement-v1", **options)``: one env, :class:`ClutchEnv`, with the
  registered training defaults (:data:`TASKS`);
- ``gymnasium.make_vec("ClutchEngagement-v1", num_envs=N, vectorization_mode="vector_entry_point")``:
  :class:`ClutchVectorEnv`, N envs stepped in one Rust call;
- :class:`clutch_env.sb3.ClutchVecEnv`: the same batch as a stable-baselines3 ``VecEnv``;
- :mod:`clutch_env.remote`: the same vector fronts over envs hosted by ``clutch-zenoh-server``;
- :mod:`clutch_env.baselines`: the baseline controllers as policies;
- :func:`simulate`: open-loop runs for notebooks.

The physics, rewards and episode rules are written once, in Rust (``env_core``).
"""

from __future__ import annotations

import json
from typing import Any

from gymnasium.envs.registration import register, registry

from ._native import (
    BASELINES,
    ClutchEnvError,
    ClutchIOError,
    InternalError,
    InvalidInputError,
    InvalidParamsError,
    InvalidTypeError,
    ParseError,
    __version__,
)
from ._native import VEHICLE_TASKS as _VEHICLE_TASKS
from ._infos import FAILURES
from ._options import DEFAULTS as _DEFAULTS
from .env import ClutchEnv
from .openloop import simulate
from .vector import ClutchVectorEnv

__all__ = [
    "BASELINES",
    "FAILURES",
    "ClutchEnv",
    "ClutchEnvError",
    "ClutchIOError",
    "ClutchVectorEnv",
    "ENV_ID",
    "PAPER_ENV_ID",
    "TASKS",
    "TaskId",
    "InternalError",
    "InvalidInputError",
    "InvalidParamsError",
    "InvalidTypeError",
    "ParseError",
    "__version__",
    "default_options",
    "nominal_randomization",
    "simulate",
    "task_randomization",
]


class TaskId(str):
    """A registered id (a ``str``) that registers the ids where it is unpickled: a worker
    process started with ``spawn`` (``SubprocVecEnv(start_method="spawn")``, the only method
    on Windows and macOS) from a notebook or another non-script parent imports no
    ``clutch_env`` of its own, so ``make_vec_env("ClutchEngagement-v1", ...)`` raises
    ``NameNotFound`` in the worker; ``make_vec_env(clutch_env.ENV_ID, ...)`` sends this id,
    whose unpickling imports the package first. (The plain string works in forkserver
    workers, preloaded below, and in spawned workers of a script that imports
    ``clutch_env``; ``"clutch_env:ClutchEngagement-v1"`` works everywhere.)"""

    __slots__ = ()

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        return (_task_id, (str(self),))


def _task_id(name: str) -> TaskId:
    """Unpickles a :class:`TaskId` (this module is imported, so the ids are registered)."""
    return TaskId(name)


def _yaml_as_str() -> None:
    """Lets ``yaml.safe_dump`` write a :class:`TaskId` as the plain string it is."""
    try:
        import yaml
    except ImportError:  # PyYAML comes with the [train] extra only
        return
    yaml.SafeDumper.add_representer(TaskId, lambda dumper, value: dumper.represent_str(str(value)))


#: The default task: what a first ``PPO("MlpPolicy", make_vec_env(ENV_ID))`` learns on.
ENV_ID = TaskId("ClutchEngagement-v1")
#: The paper-faithful task: the core's defaults (1 ms steps, direct current command, the
#: nominal plant only).
PAPER_ENV_ID = TaskId("ClutchEngagementPaper-v0")

#: The registered tasks: Gymnasium id -> the options it sets over ``default_options()``.
#: Every id's description and version history is in :mod:`clutch_env._ids`, its generated
#: page (spaces, reward, starting state, ranges, episode end, arguments) in
#: ``docs/envs/<id>.md`` (``make docs``).
#:
#: - ``ClutchEngagement-v1`` (default): an agent step of 5 ms (``action_repeat=5``, 300 steps
#:   in the 1.5 s limit), the residual action (action 0 is the backstepping controller's
#:   current, an action of 1 adds ``residual_scale`` = 0.375 A, so the Gaussian exploration of
#:   a fresh policy, std 1, engages), plants drawn from the nominal ranges. Each observation
#:   entry is its SI value over its scale (s, mm, bar, 100 rad/s, A: up to tens, the pressure
#:   in bar); an episode's return is exactly −J ≤ 0, the engagement cost (−3.7 on average
#:   for the backstepping base alone; −20 or less for a failed engagement).
#: - ``ClutchEngagementDirect-v1``: the same with the direct current command (harder: only
#:   actions below about -0.4 let the clutch close).
#: - ``ClutchEngagementPaper-v0``: the paper-faithful settings (the core's defaults).
#: - ``ClutchEngagement-v0``: the former default id, the same task as ``ClutchEngagementPaper-v0``
#:   (kept so that old code runs; Gymnasium notes that v1 exists).
#: - ``ClutchUpshift-v0``, ``ClutchDownshift-v0``, ``ClutchLaunch-v0``: the vehicle tasks of
#:   ``env_core`` (``task`` option: speeds from the vehicle speed and the gear ratios, the map
#:   engine with the TCU's torque management; a launch from standstill at idle), residual
#:   action, 5 ms agent step, each task's documented randomisation ranges.
#: - ``Clutch{Upshift,Downshift,Launch}-v1``: the same tasks over tuned slip control at 0.05 A
#:   per unit action (the study's ids); ``-v2``: at 5 mA per unit action over ±10 units.
#: The residual action's scale of the ``-v1`` vehicle ids [A per unit action]: a fresh
#: policy's Gaussian noise of std 1 (stable-baselines3's default) is then ±50 mA of coil
#: current around the base: small in current, not in cost (it doubles the gearshifts' J while
#: it lasts), and a mean past the box's bound clips it away, which stock PPO learns to use
#: (BENCHMARKS.md, "Why stock PPO loses on the upshift").
V1_RESIDUAL_SCALE = 0.05
#: The ``-v2`` vehicle ids' residual action: 5 mA per unit action over a box of ±10 units,
#: the ``-v1`` ids' ±50 mA of authority. A fresh policy's std-1 noise is then 5 mA and
#: seldom reaches the box, so SB3's clip of the sampled action cannot hide it and the
#: policy's mean has no reason to leave the base (BENCHMARKS.md, "Why stock PPO loses on the
#: upshift" and "Stock stable-baselines3 on the `-v2` vehicle ids").
V2_RESIDUAL_SCALE = 0.005
V2_ACTION_BOUND = 10.0


def _over_tuned_slip_control(task: str) -> dict[str, Any]:
    """The residual base of a ``-v1`` vehicle id: slip control with its shipped tuned
    settings on ``task`` (the best tuned classical controller of every vehicle task)."""
    from .tune import over_tuned

    return over_tuned(task, "slip_control")


#: The vehicle tasks (map engine, TCU torque management; issue #11), with their own ranges,
#: each declared once in env-core (`Task::preset`); every later version of a vehicle id is
#: derived from the one before, so a version states only what it changes.
_VEHICLE_V0 = {task: {"task": task, "action_mode": "residual", "action_repeat": 5, "randomization": "task"}
               for task in _VEHICLE_TASKS}
#: ... over their best tuned classical controller (issue #33) ...
_VEHICLE_V1 = {task: {**options, "residual_scale": V1_RESIDUAL_SCALE, **_over_tuned_slip_control(task)}
               for task, options in _VEHICLE_V0.items()}
#: ... and with the small-scale, wide-box residual action.
_VEHICLE_V2 = {task: {**options, "residual_scale": V2_RESIDUAL_SCALE, "action_bound": V2_ACTION_BOUND}
               for task, options in _VEHICLE_V1.items()}

TASKS: dict[str, dict[str, Any]] = {
    ENV_ID: {"action_mode": "residual", "action_repeat": 5, "randomization": "nominal"},
    "ClutchEngagementDirect-v1": {"action_mode": "direct", "action_repeat": 5, "randomization": "nominal"},
    PAPER_ENV_ID: {},
    "ClutchEngagement-v0": {},
    **{f"Clutch{task.capitalize()}-{version}": options
       for version, tasks in (("v0", _VEHICLE_V0), ("v1", _VEHICLE_V1), ("v2", _VEHICLE_V2))
       for task, options in tasks.items()},
}
TASKS = {TaskId(env_id): options for env_id, options in TASKS.items()}


def default_options() -> dict[str, Any]:
    """Every option of the environments with its default (the fields of ``EnvConfig``)."""
    return json.loads(json.dumps(_DEFAULTS))


def nominal_randomization() -> dict[str, Any]:
    """The documented randomisation ranges (``randomization="nominal"``)."""
    from . import _native

    return json.loads(_native.nominal_randomization_json())


def task_randomization(task: str) -> dict[str, Any]:
    """The documented randomisation ranges of a task (``randomization="task"``)."""
    from . import _native

    return json.loads(_native.task_randomization_json(task))


def _register() -> None:
    # The env counts its own time limit: no `max_episode_steps` (episodes would be cut twice).
    for env_id, kwargs in TASKS.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point="clutch_env.env:ClutchEnv",
                vector_entry_point="clutch_env.vector:ClutchVectorEnv",
                kwargs=json.loads(json.dumps(kwargs)),
            )


def _preload_in_forkserver() -> None:
    """Makes the ids known in forkserver workers (SB3's ``SubprocVecEnv`` default, and
    ``AsyncVectorEnv(context="forkserver")``): the server process imports this package
    before it forks them, as it imports ``__main__``. Spawned workers import ``__main__``
    only: a script that imports ``clutch_env`` registers the ids there too."""
    try:
        from multiprocessing import forkserver
    except ImportError:  # platforms without fork
        return
    server = getattr(forkserver, "_forkserver", None)
    modules = list(getattr(server, "_preload_modules", None) or ["__main__"])
    if __name__ not in modules:
        forkserver.set_forkserver_preload([*modules, __name__])


_register()
_preload_in_forkserver()
_yaml_as_str()
