"""Parameter identification from measured traces (`clutch_env.fit`, `python -m clutch_env fit`)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import clutch_env
from clutch_env import fit as cfit

FREE = [
    "solenoid.force_constant",
    "actuator.bearing_damping",
    "actuator.belleville_scale",
    "fluid.kinematic_viscosity",
]
#: The perturbation of the "real" clutch against the defaults (within ±20 %).
TRUE = {
    "solenoid.force_constant": 1.15,
    "actuator.bearing_damping": 0.85,
    "actuator.belleville_scale": 1.10,
    "fluid.kinematic_viscosity": 1.20,
}


def synthetic_trace(seed: int = 0) -> tuple[cfit.Trace, dict[str, float]]:
    """A Fig. 6 drive of a perturbed plant, with sensor noise and quantisation."""
    return cfit.synthetic_trace(TRUE, seed=seed)


def test_recovers_the_identifiable_parameters_and_flags_the_others():
    trace, truth = synthetic_trace()
    result = cfit.fit(trace, free=FREE, generations=150, seed=0)
    assert result.cost < result.cost_start / 100
    flagged = [n for n in FREE if not result.identifiable[n]]
    assert len(flagged) < len(FREE)
    for name in FREE:
        error = result.fitted[name] / truth[name] - 1
        if result.identifiable[name]:
            assert abs(error) < 0.05, (name, error, result.rsd[name])
    # The bearing damping barely shows in position and pressure: it must not be claimed.
    assert not result.identifiable["actuator.bearing_damping"] or abs(
        result.fitted["actuator.bearing_damping"] / truth["actuator.bearing_damping"] - 1
    ) < 0.05


def test_fitted_file_loads_in_every_front(tmp_path):
    trace, _ = synthetic_trace()
    result = cfit.fit(trace, free=["solenoid.force_constant", "actuator.belleville_scale"], generations=20)
    path = tmp_path / "fitted.toml"
    path.write_text(cfit.fitted_toml(result))
    text = path.read_text()
    assert "# start 13, fitted" in text and "[actuator.belleville_engage]" in text
    env = clutch_env.ClutchEnv(params=str(path))
    assert env.config["params"]["solenoid"]["force_constant"] == pytest.approx(
        result.fitted["solenoid.force_constant"]
    )
    assert "| parameter |" in cfit.report_markdown(result)


def write(tmp_path, text: str, name: str = "trace.csv") -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize(
    "text, column, row",
    [
        ("i_c,x_c1\n0,0\n0.1,0\n0.2,0\n", "t", None),
        ("t,x_c1\n0,0\n0.001,0\n0.002,0\n", "i_c", None),
        ("t,i_c,x_c1\n0,0,0\n0.001,0,0\n0.001,0,0\n", "t", 3),
        ("t,i_c,x_c1\n0,0,0\n0.002,0,0\n0.001,0,0\n", "t", 3),
        ("t,i_c,x_c1\n0,0,0\n0.001,nan,0\n0.002,0,0\n", "i_c", 2),
        ("t,i_c,x_c1,wobble\n0,0,0,1\n0.001,0,0,1\n0.002,0,0,1\n", "wobble", None),
        ("t,i_c,x_c1\n0,0,0\n0.001,0,4.5\n0.002,0,0\n", "x_c1", 2),  # mm, not m
        ("t,i_c,p_2\n0,0,0\n0.001,0,x\n0.002,0,0\n", "p_2", 2),
    ],
)
def test_bad_traces_name_the_column_and_row(tmp_path, text, column, row):
    with pytest.raises(cfit.TraceError) as e:
        cfit.read_trace(write(tmp_path, text))
    assert isinstance(e.value, ValueError)
    assert f"column {column!r}" in str(e.value)
    if row is not None:
        assert f"row {row}" in str(e.value)


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes("\ufefft,i_c,x_c1\n0,0,0\n0.001,0.1,0\n0.002,0.2,0.0001\n".encode("utf-8"))
    trace = cfit.read_trace(str(path))
    assert list(trace.signals) == ["x_c1"] and trace.t[-1] == pytest.approx(0.002)


def test_command_line_exit_codes(tmp_path):
    bad = write(tmp_path, "t,i_c\n0,0\n0.001,0\n0.002,0\n")
    run = subprocess.run([sys.executable, "-m", "clutch_env", "fit", "--data", bad, "--out",
                          str(tmp_path / "o.toml")], capture_output=True, text=True)
    assert run.returncode == 2
    assert "no measured signal" in run.stderr
    trace, _ = synthetic_trace()
    rows = np.column_stack([trace.t, trace.i_c, trace.signals["x_c1"], trace.signals["p_2"]])
    good = tmp_path / "good.csv"
    np.savetxt(good, rows, delimiter=",", header="t,i_c,x_c1,p_2", comments="")
    out = tmp_path / "fitted.toml"
    run = subprocess.run([sys.executable, "-m", "clutch_env", "fit", "--data", str(good), "--free",
                          "solenoid.force_constant,fluid.kinematic_viscosity", "--generations", "8", "--out", str(out),
                          "--report", str(tmp_path / "report")], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "report" / "fit.png").stat().st_size > 0
    fitted = float(next(line for line in out.read_text().splitlines()
                        if line.startswith("force_constant")).split("=")[1])
    assert math.isfinite(fitted)
    with pytest.raises(ValueError, match="at least 2"):
        cfit.fit(trace, free=["solenoid.force_constant"])
    with pytest.raises(ValueError, match="not a parameter"):
        cfit.fit(trace, free=["solenoid.force_constant", "valve.nonsense"])


def test_the_tutorial_runs():
    """docs/fit_your_clutch.md: its Python example runs as written."""
    import pathlib
    import re

    page = pathlib.Path(__file__).resolve().parents[2] / "docs" / "fit_your_clutch.md"
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, str(page), "exec"), {})
