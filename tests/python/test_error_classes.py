"""Every bad option maps to one error class by one rule (env-py/src/error.rs): a wrong JSON
type is InvalidTypeError, a number the option cannot hold (whatever refuses it: its Rust type,
64 bits, finiteness, validation) is InvalidParamsError, an unknown name is ParseError. Each
message names the option and the value."""

from __future__ import annotations

import math
import re

import pytest

import clutch_env

E = clutch_env
#: (options, class, option named in the message, value (or allowed names) in the message).
CASES = [
    # Counts: negative, beyond 64 bits and beyond the bound are one class.
    ({"threads": -1}, E.InvalidParamsError, "threads", "-1"),
    ({"threads": 2**70}, E.InvalidParamsError, "threads", str(2**70)),
    ({"threads": 5000}, E.InvalidParamsError, "threads", "5000"),
    ({"action_repeat": -3}, E.InvalidParamsError, "action_repeat", "-3"),
    ({"action_repeat": 0}, E.InvalidParamsError, "action_repeat", "0"),
    ({"sensors": {"delay": 2**70}}, E.InvalidParamsError, "sensors.delay", str(2**70)),
    ({"sensors": {"delay": -1}}, E.InvalidParamsError, "sensors.delay", "-1"),
    ({"control_period": 0.0}, E.InvalidParamsError, "control_period", "0"),
    ({"residual_scale": math.nan}, E.InvalidParamsError, "residual_scale", "nan"),
    ({"params": {"valve": {"supply_pressure": 1e300}}}, E.InvalidParamsError, "params.valve.supply_pressure", "1e300"),
    ({"params": {"valve": {"spool_mass": 1e6}}}, E.InvalidParamsError, "params.valve.spool_mass", "1e6"),
    ({"params": {"line": {"modes": 9}}}, E.InvalidParamsError, "params.line.modes", "9"),
    # Wrong JSON types; where a name is expected, the names allowed.
    ({"threads": 1.5}, E.InvalidTypeError, "threads", "1.5"),
    ({"threads": "2"}, E.InvalidTypeError, "threads", '"2"'),
    ({"action_mode": 1}, E.InvalidTypeError, "action_mode", "`direct`, `residual`, `coordinated`"),
    ({"task": 3}, E.InvalidTypeError, "task", "`engagement`"),
    ({"params": {"engine": {"model": 2}}}, E.InvalidTypeError, "params.engine.model", "`held`"),
    ({"carry_temperatures": "yes"}, E.InvalidTypeError, "carry_temperatures", '"yes"'),
    ({"fixed_plants": 3}, E.InvalidTypeError, "fixed_plants", "3"),
    ({"params": {"valve": {"spool_mass": "heavy"}}}, E.InvalidTypeError, "params.valve.spool_mass", '"heavy"'),
    # Unknown names.
    ({"action_mode": "sideways"}, E.ParseError, "action_mode", "sideways"),
    ({"task": "wheelie"}, E.ParseError, "task", "wheelie"),
    ({"observation": "all"}, E.ParseError, "observation", "all"),
    ({"params": {"valve": {"spool_mas": 0.01}}}, E.ParseError, "params.valve.spool_mas", "spool_mas"),
    ({"randomization": "wide"}, E.ParseError, "randomization", "wide"),
]


@pytest.mark.parametrize("options, cls, field, value", CASES, ids=[repr(c[0])[:60] for c in CASES])
def test_bad_option_class_and_message(options, cls, field, value):
    with pytest.raises(E.ClutchEnvError) as info:
        clutch_env.ClutchEnv(**options)
    e = info.value
    assert type(e) is cls, f"{type(e).__name__}: {e}"
    message = str(e)
    assert re.search(rf"(?<![\w.]){re.escape(field)}\b", message), message
    assert value in message, message
    if cls is E.InvalidParamsError:
        assert any(f == field for f, _, _ in e.errors), e.errors


def test_the_same_rule_in_every_local_front():
    """The vector env and the open-loop simulator classify alike."""
    with pytest.raises(E.InvalidParamsError, match="threads"):
        clutch_env.ClutchVectorEnv(2, threads=2**70)
    with pytest.raises(E.InvalidTypeError, match="`held`"):
        clutch_env.simulate(params={"engine": {"model": 2}}, duration=0.01)
    with pytest.raises(E.InvalidParamsError, match="params.valve.supply_pressure"):
        clutch_env.simulate(params={"valve": {"supply_pressure": 1e300}}, duration=0.01)
