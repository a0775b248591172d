"""The oracle bound (``python -m clutch_env oracle``): it beats the base on a plant it knows,
never reports a bound above the base, and its shipped files reproduce."""

import json
import subprocess
import sys

import numpy as np
import pytest

import clutch_env
from clutch_env import oracle
from clutch_env.evaluate import task_scenarios

pytest.importorskip("cma")


def test_interpolation_weights_are_linear_between_the_knots():
    w = oracle.interpolation(knots=3, steps=5, agent_dt=0.25, horizon=1.0)
    assert np.allclose(w.sum(axis=1), 1.0)
    # t = 0, 0.25, 0.5, 0.75, 1.0 over knots at 0, 0.5, 1.0
    assert np.allclose(w @ np.array([0.0, 1.0, 0.0]), [0.0, 0.5, 1.0, 0.5, 0.0])


def test_it_finds_a_lower_cost_than_the_base_on_the_nominal_upshift():
    plant = task_scenarios("upshift", 1, 777)[0]["params"]
    batch = oracle.ProfileBatch(oracle.task_options("upshift", "slip_control", "residual"), knots=12)
    (found,) = oracle.optimise(batch, [plant], popsize=8, iterations=6, sigma0=0.1, seed=0)
    assert found["j_oracle"] < found["j_base"] - 1e-3, found
    # The profile it reports gives the cost it reports.
    again = batch.costs([plant], np.array([found["profile"]]))[0]
    assert again == pytest.approx(found["j_oracle"], abs=1e-5)  # the profile is rounded to 1e-6


def test_bad_budgets_are_refused_with_the_field_named():
    with pytest.raises(clutch_env.InvalidInputError) as e:
        oracle.ProfileBatch(oracle.task_options("upshift", "slip_control", "residual"), knots=1)
    assert e.value.field == "knots"
    with pytest.raises(clutch_env.InvalidInputError) as e:
        oracle.task_options("flight", "slip_control", "residual")
    assert e.value.field == "task"
    with pytest.raises(clutch_env.InvalidInputError) as e:
        oracle.run("upshift", plants=-1, seed=0)
    assert e.value.field == "plants"


@pytest.mark.parametrize("task", ["upshift", "downshift", "launch"])
def test_the_shipped_file_bounds_the_base_on_every_plant_and_reproduces(task):
    record = oracle.load(task)
    if record is None:
        pytest.fail(f"no shipped oracle file for {task}: {oracle.shipped_path(task)}")
    rows = record["results"]
    assert all(r["j_oracle"] <= r["j_base"] for r in rows)
    scenarios = task_scenarios(task, max(record["plants"], 1), record["heldout_seed"])[:record["plants"] + 1]
    assert [s["name"] for s in scenarios] == [r["scenario"] for r in rows]
    # J_base is the base's cost on the plant today, and two recorded profiles give their J_oracle.
    batch = oracle.ProfileBatch(oracle.task_options(task, "slip_control", record["mode"]), record["budget"]["knots"])
    picks = [0, len(rows) - 1]
    plants = [scenarios[k]["params"] for k in picks]
    zero = batch.costs(plants, np.zeros((2, batch.knots)))
    best = batch.costs(plants, np.array([rows[k]["profile"] for k in picks]))
    for k, z, b in zip(picks, zero, best):
        assert z == pytest.approx(rows[k]["j_base"], rel=1e-9)
        assert b == pytest.approx(rows[k]["j_oracle"], abs=1e-4)
    assert record["command"].startswith("python -m clutch_env oracle --task " + task)


def test_the_command_writes_a_file_with_its_summary(tmp_path):
    out = tmp_path / "o.json"
    run = subprocess.run([sys.executable, "-m", "clutch_env", "oracle", "--task", "downshift", "--plants", "1",
                          "--iterations", "2", "--popsize", "4", "--knots", "4", "--out", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    record = json.loads(out.read_text())
    assert [r["scenario"] for r in record["results"]] == ["nominal", "downshift-777-0"]
    assert "headroom" in run.stdout and record["budget"]["episodes_per_plant"] == 9
