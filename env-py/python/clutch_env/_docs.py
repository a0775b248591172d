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

#: The terms of the engagement cost ``J`` by weight (the ``reward`` option's fields): the
#: expression and what it measures, from the core's episode record
#: (``env_core::metrics::COST_TERMS``).
REWARD_TERMS = {
    name: (f"{name}·{formula}", label) for name, _unit, _scale, _weight, formula, label in _native.COST_TERMS
}

#: What each option sets; the defaults come from the core. tests/python/test_docs.py checks
#: that every option of ``default_options()`` is here.
OPTION_DOCS = {
    "params": "nominal plant and scenario: a dict with any subset of the fields, or a "
    "``.toml``/``.json`` file path (the baselines are built on it)",
    "randomization": "``[lo, hi]`` ranges each episode's plant and scenario are drawn from "
    "(oil temperature, friction, clamp spring, engine torque, slip speed, vehicle mass, gear, "
    "downshifts, shift speed, demand, grade, friction slope, kiss-point offset; a dict of any "
    "subset, ``None`` = not drawn), ``\"nominal\"`` for the documented ranges of the paper's "
    "engagement or ``\"task\"`` for those of the ``task`` (``clutch_env.task_randomization``)",
    "control_period": "control period ``T`` [s]",
    "time_limit": "episode time limit [s] (truncation; the env counts it)",
    "observation": "``\"sensors\"`` (what a production AMT measures) or ``\"full\"`` (the "
    "whole plant state, noise-free, for privileged training)",
    "observation_scale": "``\"engineering\"`` (s, mm, bar, 100 rad/s, A: entries up to tens) or "
    "``\"bounds\"`` (each entry over the largest magnitude of its bounds, so that it lies in "
    "[-1, 1]: a library without an observation normaliser trains on it; the sensors set only)",
    "sensors": "measurement noise (standard deviations), quantisation (``*_step``) and "
    "``delay`` [periods]",
    "action_mode": "``\"direct\"`` (the action sets the coil current), ``\"residual\"`` (it "
    "corrects ``residual_controller``'s current) or ``\"coordinated\"`` (two entries: the coil "
    "current as in direct mode and the engine torque request as a pedal position, replacing the "
    "TCU's; map engine only, i.e. a task other than ``engagement``)",
    "residual_scale": "current of a residual action of 1 [A]",
    "action_bound": "bound of the residual action: it lies in [-action_bound, action_bound] and is "
    "clipped there (1 in the other modes)",
    "residual_controller": "the baseline of the residual mode: "
    + ", ".join(f"``\"{b}\"``" for b in _native.BASELINES),
    "residual_settings": "settings of ``residual_controller`` (a dict of any subset of its "
    "settings struct's fields, e.g. ``{\"ramp_time\": 0.2}``), or ``None`` for its defaults",
    "carry_temperatures": "carry the lining temperatures of an env's episode into its next one "
    "(repeated launches heat the clutch); ``False``: every episode starts at the housing temperature",
    "reward": "the reward weights (see Rewards)",
    "credit": "when the reward charges the shuffle, known only at the end of the settle window "
    "(0.65 s after the lock-up): ``\"known\"`` then, or ``\"running\"``: the shuffle of the window "
    "so far, step by step, settled at the episode's end (the return stays exactly -J)",
    "lock": "lock-up detection: slip threshold [rad/s], hold and settle times [s]",
    "limits": "failure limits: engine idle speed [rad/s], chamber pressure [Pa]",
    "autoreset": "set by the front, not an option: ``autoreset_mode`` of the vector envs, "
    "the same step in SB3's, none in ``ClutchEnv``",
    "threads": "worker threads of a step (0 = one per core)",
    "action_repeat": "control periods per step, the action held over them",
    "task": "the scenario: ``\"engagement\"`` (the paper's last phase of a gearshift) or a vehicle "
    "task (" + ", ".join(f"``\"{t}\"``" for t in _native.VEHICLE_TASKS) + "); naming it alone gives "
    "that task's preset (parameters, time limit, stall limit)",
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


def metrics() -> str:
    """The engagement metrics of the final info with their SI units, in the summary's order
    (the core's episode record, ``env_core::metrics::METRICS``)."""
    return ", ".join(f"``{name}``" + (f" [{unit}]" if unit else "") for name, unit, _label, _kind in _native.METRICS)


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


# -- one page per registered id (``make docs``: clutch_env._docs.write_pages("docs/envs")) --------------

#: The randomisation ranges (``randomization`` fields): unit and what each draws.
#: tests/python/test_docs_ids.py checks that every field of the core is here.
RANDOMIZATION_DOCS = {
    "oil_temperature": ("°C", "oil temperature (Walther viscosity, bulk moduli)"),
    "friction_scale": ("–", "multiplier on the lining's friction coefficient"),
    "clamp_spring_scale": ("–", "multiplier on the cushion (clamp) spring"),
    "engine_torque": ("N m", "engine torque held during the engagement (held engine)"),
    "slip_speed": ("rad/s", "initial slip speed ω_e − ω_c2"),
    "vehicle_mass": ("kg", "vehicle mass"),
    "gears": ("–", "the engaged gear, drawn uniformly from the list"),
    "downshift_probability": ("–", "probability that the shift was a downshift (negative slip; engagement task)"),
    "shift_engine_speed": ("rad/s", "engine speed before the shift (sets the vehicle speed)"),
    "demand": ("–", "driver's pedal position"),
    "grade": ("–", "road grade, rise over run"),
    "coasting_probability": ("–", "probability that the driver is off the pedal (demand 0)"),
    "friction_slope": ("1/(m/s)", "slope dμ/dv of the lining (glazed linings)"),
    "kiss_point_offset": ("m", "kiss-point offset from wear (unknown to the baselines)"),
}

#: The scenario's starting values (``params.scenario``): unit and meaning.
SCENARIO_DOCS = {
    "task": ("", "the scenario"),
    "gear": ("", "engaged gear (1-based)"),
    "engine_torque": ("N m", "engine torque (held engine of the engagement task)"),
    "engine_speed": ("rad/s", "engine speed at the start (engagement task)"),
    "slip_speed": ("rad/s", "initial slip ω_e − ω_c2 (engagement task)"),
    "initial_actuator": ("", "actuator start: open, kiss_point (pre-filled) or closed"),
    "vehicle_speed": ("m/s", "vehicle speed at the start (upshift, downshift; 0 for a launch)"),
    "demand": ("", "driver's pedal position in [0, 1] (map engine)"),
    "demand_rise_time": ("s", "time over which the demand rises from 0 (0: held from the start)"),
}

_BANNER = ("<!-- Generated by `make docs` (clutch_env._docs.write_pages) from clutch_env.TASKS, "
           "the task preset, default_options() and the native spaces; the prose is clutch_env/_ids.py. "
           "Do not edit: tests/python/test_docs_ids.py compares this page with the code. -->")


def _md(value: Any) -> str:
    return f"`{_value(value)}`".replace("|", "\\|")


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:g} ms"


def env_facts(env_id: str) -> dict[str, Any]:
    """What the page of ``env_id`` shows, read from the registered env (``gymnasium.make``)."""
    import json as _json
    import warnings

    import gymnasium as gym

    from . import TASKS

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ClutchEngagement-v0's deprecation note
        env = gym.make(env_id)
    inner = env.unwrapped
    batch = inner._batch
    facts = {
        "id": str(env_id),
        "options": _json.loads(_json.dumps(TASKS[env_id])),
        "config": inner.config,
        "observation_space": env.observation_space,
        "action_space": env.action_space,
        "signals": batch.signals(),
        "action_signals": batch.action_signals(),
    }
    env.close()
    return facts


def env_page(env_id: str) -> str:
    """The Markdown page of a registered id (see :data:`clutch_env._ids.IDS`)."""
    from . import _ids

    prose = _ids.entry(env_id)
    f = env_facts(env_id)
    c = f["config"]
    agent_step = c["control_period"] * c["action_repeat"]
    lines = [_BANNER, "", f"# {env_id}", "", f"{prose['summary'][0].upper()}{prose['summary'][1:]}.", "",
             "| | |", "|---|---|",
             f"| make | `gymnasium.make(\"{env_id}\")` |",
             f"| task | `{c['task']}` |",
             f"| action space | `{f['action_space']!r}` |",
             f"| observation space | `Box(low, high, {f['observation_space'].shape}, {f['observation_space'].dtype})` |",
             f"| agent step | {_ms(agent_step)} (control period {_ms(c['control_period'])} × `action_repeat` "
             f"{c['action_repeat']}) |",
             f"| time limit | {c['time_limit']:g} s ({int(round(c['time_limit'] / agent_step))} agent steps) |",
             "", "## Description", "", str(prose["description"]), ""]

    # Action space.
    lines += ["## Action space", "", f"`{f['action_space']!r}`, clipped; NaN or infinity is refused. "
              f"Action mode `{c['action_mode']}`:", ""]
    solenoid = c["params"]["solenoid"]
    rng = f"{solenoid['current_min']:g}-{solenoid['current_max']:g} A"
    if c["action_mode"] == "residual":
        settings = c["residual_settings"]
        base = f"`{c['residual_controller']}`" + (" with its paper settings" if settings is None
                                                   else f" with the settings {_md(settings)}")
        bound = c["action_bound"]
        lines.append(f"`i_c = i_base + residual_scale · a` with `residual_scale` = {c['residual_scale']:g} A, "
                     f"`a` in [−{bound:g}, {bound:g}] (±{1e3 * bound * c['residual_scale']:g} mA of authority) and "
                     f"`i_base` the current of {base} (built on the nominal plant; `info[\"base_current\"]`); "
                     f"the action 0 is that baseline. The plant clips `i_c` to {rng}.")
    elif c["action_mode"] == "direct":
        lines.append(f"`i_c = i_min + (a + 1)/2 · (i_max − i_min)` over the coil's range {rng}: −1 releases "
                     "all the oil (the clutch closes), +1 holds it open.")
    else:
        lines.append(f"entry `i_c` as in direct mode over {rng}; entry `pedal` the engine torque request as a pedal "
                     "position `d = (a + 1)/2` replacing the TCU's.")
    lines += ["", "| # | entry | unit | per unit action | low | high |", "|---|---|---|---|---|---|"]
    lines += [f"| {k} | `{n}` | {u} | {s:g} | {lo:g} | {hi:g} |" for k, (n, u, s, lo, hi) in enumerate(f["action_signals"])]

    # Observation space.
    lines += ["", "## Observation space", "",
              f"`observation=\"{c['observation']}\"`: {len(f['signals'])} entries, each its SI value divided by "
              "its scale and clipped to its bounds (`info` and `env.unwrapped.observation_names` name them).", "",
              "| # | entry | unit of the entry | scale [SI per unit] | low | high |", "|---|---|---|---|---|---|"]
    lines += [f"| {k} | `{n}` | {u} | {s:g} | {lo:g} | {hi:g} |" for k, (n, u, s, lo, hi) in enumerate(f["signals"])]
    noisy = {k: v for k, v in c["sensors"].items() if v}
    lines += ["", "Sensor noise, quantisation and delay (`sensors`): "
              + (", ".join(f"`{k}` = {_value(v)}" for k, v in noisy.items()) if noisy else "none (all zero)") + "."]

    # Reward and cost.
    lines += ["", "## Reward and cost", "", rewards(c).replace("\n\n", "\n\n"), "",
              "A return is `−J ≤ 0`; a failed episode's is at most "
              f"`−{c['reward']['failure']:g}`. `info[\"cost\"]` and its terms `cost_<term>` are in every final info; "
              "the engagement metrics (time, energy, jerk, shuffle, lurch, ...) beside them."]

    # Starting state.
    scenario = c["params"]["scenario"]
    lines += ["", "## Starting state", "",
              "Each reset draws the plant and the scenario from the nominal parameters (`params`) and the ranges "
              "below with the env's generator (env `k` of a vector env reset with seed `s` draws from the stream "
              "`(s, k)`). Nominal scenario (`params.scenario`):", "",
              "| field | value | unit | meaning |", "|---|---|---|---|"]
    lines += [f"| `{k}` | {_md(v)} | {SCENARIO_DOCS.get(k, ('', ''))[0]} | {SCENARIO_DOCS.get(k, ('', ''))[1]} |"
              for k, v in scenario.items()]
    drawn = {k: v for k, v in c["randomization"].items() if v is not None}
    if drawn:
        lines += ["", f"Randomisation (`randomization={_md(f['options'].get('randomization', 'nominal'))[1:-1]}` "
                  "resolved), drawn uniformly per episode:", "",
                  "| range | low | high | unit | what |", "|---|---|---|---|---|"]
        for k, v in drawn.items():
            unit, what = RANDOMIZATION_DOCS.get(k, ("", ""))
            if isinstance(v, list) and k != "gears":
                lo, hi = v
                lines.append(f"| `{k}` | {lo:g} | {hi:g} | {unit} | {what} |")
            else:
                lines.append(f"| `{k}` | {_md(v)} | | {unit} | {what} |")
    else:
        lines += ["", "No randomisation: every episode runs the nominal plant."]

    # Episode end.
    lock, limits = c["lock"], c["limits"]
    lines += ["", "## Episode end", "",
              f"- **Terminated, success**: lock-up (`|ω_e − ω_c2|` < {lock['slip_threshold']:g} rad/s) held for "
              f"{lock['hold_time']:g} s, then the settle window of {lock['settle_time']:g} s seen (the shuffle is scored); "
              "`info[\"is_success\"]` is true.",
              f"- **Terminated, failure**: engine stall (`ω_e` below `limits.idle_speed` = {limits['idle_speed']:g} rad/s), "
              f"chamber over-pressure (above `limits.max_pressure` = {limits['max_pressure'] / 1e5:g} bar), or a non-finite "
              f"state; `info[\"failure\"]` names it ({failures()}) and the failure charge is paid.",
              f"- **Truncated**: at the time limit, {c['time_limit']:g} s (the env counts it: no `max_episode_steps`); an "
              "episode truncated before a held, settled lock-up is a failed engagement (`is_success` false, "
              "`failure` `\"none\"`) and pays the failure charge too.", ""]

    # Arguments.
    lines += ["## Arguments", "",
              f"`gymnasium.make(\"{env_id}\", render_mode=None, env_index=0, **options)` (and `gymnasium.make_vec(\"{env_id}\", "
              "num_envs=N, vectorization_mode=\"vector_entry_point\")`). The id sets:", ""]
    if f["options"]:
        lines += ["| option | value |", "|---|---|"] + [f"| `{k}` | {_md(v)} |" for k, v in f["options"].items()]
    else:
        lines.append("nothing: every option keeps the core's default.")
    lines += ["", "Every other option keeps its default (on the task's preset). Options given to `make` are laid over "
              "these; nested ones take dicts with any subset of their fields. The resolved values of this id:", ""]
    for name, value in c.items():
        shown = "see `env.unwrapped.config`" if name in ("params", "randomization", "fixed_plants") else _md(value)
        lines.append(f"- `{name}` ({shown}): {OPTION_DOCS.get(name, '').replace('``', '`')}")

    # Version history.
    lines += ["", "## Version history", ""]
    lines += [f"- **{v}**: {text}" for v, text in prose["history"]]
    return "\n".join(lines).replace("``", "`") + "\n"


def index_page() -> str:
    """The table of every registered id with its one-line summary."""
    from . import TASKS, _ids

    lines = [_BANNER, "", "# Environments", "",
             "One page per registered Gymnasium id (`clutch_env.TASKS`); `import clutch_env` registers them.", "",
             "| id | task | what |", "|---|---|---|"]
    for env_id, options in TASKS.items():
        lines.append(f"| [{env_id}]({env_id}.md) | `{options.get('task', 'engagement')}` | {_ids.entry(env_id)['summary']} |")
    return "\n".join(lines) + "\n"


def pages() -> dict[str, str]:
    """File name -> content of every generated page."""
    from . import TASKS

    out = {"index.md": index_page()}
    for env_id in TASKS:
        out[f"{env_id}.md"] = env_page(env_id)
    return out


def write_pages(out: str) -> list[str]:
    """Writes :func:`pages` into ``out`` and removes pages of ids no longer registered."""
    import os

    os.makedirs(out, exist_ok=True)
    written = pages()
    for name in os.listdir(out):
        if name.endswith(".md") and name not in written:
            os.remove(os.path.join(out, name))
    for name, text in written.items():
        with open(os.path.join(out, name), "w", encoding="utf-8") as fh:
            fh.write(text)
    return sorted(written)



def id_histories() -> str:
    """Every id of ``clutch_env._ids`` with its newest version note, as docstring items (the
    ids' own table: this runs while the package is imported, before ``TASKS`` exists;
    tests/python/test_docs_ids.py checks that the two name the same ids)."""
    from . import _ids

    items = []
    for env_id, entry in _ids.IDS.items():
        version, text = entry["history"][0]
        items.append(f"- ``{env_id}``: {entry['summary']} ({version}: {text.split('. ')[0].rstrip('.')}).")
    return "\n".join(items)
