"""Docstring sections generated from the core's own tables, so that they cannot drift from it:
the defaults of ``clutch_env.default_options()``, the observation signals, the failure names.

Only the prose is written here; every number and name a section shows is read from the
native layer when the package is imported.
"""

from __future__ import annotations

import textwrap
from typing import Any, Mapping

from gymnasium import spaces

from . import _native
from ._infos import FAILURES
from ._options import DEFAULTS
from ._spec import Spec

#: The reward terms of ``env_core::env::reward`` by weight (the ``reward`` option's fields):
#: the expression and when it applies. tests/python/test_docs.py checks that every weight of
#: the core is here.
REWARD_TERMS = {
    "time": ("time·T·[slipping]", "``[slipping]`` = 1 until lock-up"),
    "jerk": ("jerk·T·(j / 10 m/s³)²", "``j`` the vehicle jerk"),
    "energy": ("energy·ΔE / 1 kJ", "``ΔE`` the friction energy dissipated in the period"),
    "lock_bonus": ("+lock_bonus", "on success (a held, settled lock-up)"),
    "failure_penalty": ("−failure_penalty", "on a failure (also charged for a non-finite cost)"),
    "timeout_penalty": ("−timeout_penalty", "when the time limit ends the episode before a held lock-up"),
}
#: The terms charged every control period (the others, on the step that ends an episode).
_PERIOD_TERMS = ("time", "jerk", "energy")

#: What each option sets; the defaults come from the core. tests/python/test_docs.py checks
#: that every option of ``default_options()`` is here.
OPTION_DOCS = {
    "params": "nominal plant and scenario: a dict with any subset of the fields, or a "
    "``.toml``/``.json`` file path (the baselines are built on it)",
    "randomization": "``[lo, hi]`` ranges each episode's plant and scenario are drawn from "
    "(oil temperature, friction, clamp spring, engine torque, slip speed, vehicle mass, gear, "
    "downshifts), or ``\"nominal\"`` for the documented ranges",
    "control_period": "control period ``T`` [s]",
    "time_limit": "episode time limit [s] (truncation; the env counts it)",
    "observation": "``\"sensors\"`` (what a production AMT measures) or ``\"full\"`` (the "
    "whole plant state, noise-free, for privileged training)",
    "sensors": "measurement noise (standard deviations), quantisation (``*_step``) and "
    "``delay`` [periods]",
    "action_mode": "``\"direct\"`` (the action sets the coil current) or ``\"residual\"`` (it "
    "corrects ``residual_controller``'s current)",
    "residual_scale": "current of a residual action of 1 [A]",
    "residual_controller": "the baseline of the residual mode: "
    + ", ".join(f"``\"{b}\"``" for b in _native.BASELINES),
    "reward": "the reward weights (see Rewards)",
    "lock": "lock-up detection: slip threshold [rad/s], hold and settle times [s]",
    "limits": "failure limits: engine idle speed [rad/s], chamber pressure [Pa]",
    "autoreset": "set by the front, not an option: ``autoreset_mode`` of the vector envs, "
    "the same step in SB3's, none in ``ClutchEnv``",
    "threads": "worker threads of a step (0 = one per core)",
    "action_repeat": "control periods per step, the action held over them",
    "task": "the scenario: ``\"engagement\"`` (the paper's last phase of a gearshift), "
    "``\"upshift\"``, ``\"downshift\"`` or ``\"launch\"``; naming it alone gives that "
    "task's preset (parameters, time limit, stall limit)",
    "fixed_plants": "complete plants (``params`` dicts): env ``i`` always runs plant "
    "``i % len`` instead of a random draw (evaluation on a fixed set)",
}
#: Options whose default is too large to print (a pointer to ``default_options()`` instead).
_LARGE = ("params", "randomization")


def _value(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return repr(v)
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{k}: {_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def section(text: str, width: int = 92) -> str:
    """``text`` as a docstring section: paragraphs and ``- `` items wrapped to ``width``,
    tables kept as they are, every line indented by 4."""
    blocks = []
    for block in text.split("\n\n"):
        if block.startswith("|"):
            blocks.append(block)
        elif block.startswith("- "):
            items = ["- " + item for item in block[2:].split("\n- ")]
            blocks.append("\n".join(textwrap.fill(i, width - 4, subsequent_indent="  ") for i in items))
        else:
            blocks.append(textwrap.fill(block, width - 4))
    return textwrap.indent("\n\n".join(blocks), "    ")


def rewards(defaults: Mapping[str, Any] = DEFAULTS) -> str:
    """The reward formula with the default weights."""
    weights = defaults["reward"]
    cost = " + ".join(REWARD_TERMS[k][0] for k in _PERIOD_TERMS)
    where = ", ".join(REWARD_TERMS[k][1] for k in _PERIOD_TERMS)
    ends = ", ".join(f"``{REWARD_TERMS[k][0]}`` {REWARD_TERMS[k][1]}" for k in weights if k not in _PERIOD_TERMS)
    shown = ", ".join(f"``{k}={_value(v)}``" for k, v in weights.items())
    return (
        f"Each control period ``T`` costs ``{cost}`` ({where}). A step's reward is minus the "
        f"cost of its ``action_repeat`` periods, plus, on the step that ends the episode: {ends}."
        f"\n\nThe weights are the ``reward`` option; defaults {shown}."
    )


def options(defaults: Mapping[str, Any] = DEFAULTS) -> str:
    """Every option with its default and what it sets."""
    lines = []
    for name, value in defaults.items():
        shown = "see ``default_options()``" if name in _LARGE else f"default ``{_value(value)}``"
        text = OPTION_DOCS.get(name, "see ``env_core::EnvConfig`` (not described here yet)")
        lines.append(f"- ``{name}`` ({shown}): {text}")
    return "\n".join(lines)


def observation_table(observation: str = "sensors") -> str:
    """The observation entries as a table (name, unit, bounds)."""
    rows = _native.observation_signals(observation)
    lines = ["| # | entry | unit | low | high |", "|---|---|---|---|---|"]
    lines += [f"| {k} | `{n}` | {u} | {lo:g} | {hi:g} |" for k, (n, u, _, lo, hi) in enumerate(rows)]
    return "\n".join(lines)


def action_space() -> spaces.Box:
    """The action space of the default options."""
    return Spec.of(_native.VecEnv('{"threads": 1}', 1)).action_space


def failures() -> str:
    """The failure names of ``info["failure"]``."""
    return ", ".join(f'``"{f}"``' for f in FAILURES)
