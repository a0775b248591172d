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

#: The terms of the engagement cost ``J`` (``env_core::metrics``) by weight (the ``reward``
#: option's fields): the expression and what it measures. tests/python/test_docs.py checks
#: that every weight of the core is here.
REWARD_TERMS = {
    "time": ("time·t_slip / 0.5 s", "``t_slip`` the slip time (the whole episode if it never locks)"),
    "rms_jerk": ("rms_jerk·(j_rms / 10 m/s³ − 1)⁺", "RMS jerk above the 10 m/s³ comfort bound"),
    "peak_jerk": ("peak_jerk·(j_peak / 10 m/s³ − 1)⁺", "peak jerk above the bound"),
    "lurch": ("lurch·|lurch| / 1 m/s²", "the acceleration jump at lock-up"),
    "shuffle": ("shuffle·shuffle / 2 %", "the wheel-speed oscillation after lock-up"),
    "current_variation": ("current_variation·Σ|Δi_c| / 1 A", "the coil-current total variation"),
    "clamp_load_travel": (
        "clamp_load_travel·travel(n_c) / 10 kN",
        "the non-monotone clamp-load travel ``Σ|Δn_c| − (max − min)``",
    ),
    "limiter": ("limiter·t_limiter / 0.1 s", "time above the rev limiter"),
    "failure": ("failure·[failed]", "a stall, over-pressure, non-finite state or no settled lock-up"),
}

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
    "residual_settings": "settings of ``residual_controller`` (a dict of any subset of its "
    "settings struct's fields, e.g. ``{\"ramp_time\": 0.2}``), or ``None`` for its defaults",
    "carry_temperatures": "carry the lining temperatures of an env's episode into its next one "
    "(repeated launches heat the clutch); ``False``: every episode starts at the housing temperature",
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
    """The reward: the engagement cost spread over the episode, with the default weights."""
    weights = defaults["reward"]
    cost = " + ".join(REWARD_TERMS[k][0] for k in weights)
    where = "; ".join(f"``{k}``: {REWARD_TERMS[k][1]}" for k in weights)
    shown = ", ".join(f"``{k}={_value(v)}``" for k, v in weights.items())
    return (
        f"The engagement cost of an episode is ``J = {cost}`` ({where}); every summary reports "
        "it as ``info[\"cost\"]`` (and its terms as ``cost_<term>``) with the default weights. "
        "Each step is rewarded with minus the increment of the running cost, the step that ends "
        "a failed episode with minus the failure charge as well, so that with the default "
        "weights the episode return is ``−J`` (to rounding)."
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
