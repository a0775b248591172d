"""The baseline tuner (issue 12): reproducible CMA-ES on a training plant set, with the cost
of the evaluation; baseline settings reach the native controllers."""

import json

import numpy as np
import pytest

import clutch_env
from clutch_env import __main__ as cli
from clutch_env import baselines, tune


def test_same_seed_same_result_and_never_worse_than_the_paper(tmp_path):
    args = ["tune", "backstepping", "--task", "downshift", "--trials", "6", "--plants", "2", "--seed", "3"]
    cli.main(args + ["--out", str(tmp_path / "a")])
    cli.main(args + ["--out", str(tmp_path / "b")])
    a = (tmp_path / "a" / "downshift" / "backstepping.json").read_text()
    assert a == (tmp_path / "b" / "downshift" / "backstepping.json").read_text()
    record = json.loads(a)
    assert record["budget"]["trials"] == 6
    t = record["training"]
    assert t["mean_cost"] <= t["paper_mean_cost"]
    # The file's settings give the file's objective.
    got = tune.objective("backstepping", "downshift", record["settings"], 2, 3)
    assert got == pytest.approx(t["mean_cost"], rel=1e-12)
    # Re-evaluating keeps the settings, recomputes the costs (the same plant: the same costs)
    # and keeps the previous ones; without a file it names what is missing.
    cli.main(["tune", "backstepping", "--task", "downshift", "--reevaluate", "--out", str(tmp_path / "a")])
    again = json.loads((tmp_path / "a" / "downshift" / "backstepping.json").read_text())
    assert again["settings"] == record["settings"] and again["budget"] == record["budget"]
    assert again["training"] == pytest.approx(t, rel=1e-12)
    assert again["reevaluated"]["previous"] == {k: t[k] for k in ("mean_cost", "paper_mean_cost")}
    with pytest.raises(clutch_env.InvalidInputError, match="reevaluate: no tuned file"):
        cli.main(["tune", "pi", "--task", "launch", "--reevaluate", "--out", str(tmp_path / "none")])


def test_the_objective_is_the_evaluation_cost():
    # action_repeat while tuning does not change the cost (the baseline runs every period).
    opts = tune.training_options("upshift", "backstepping", None)
    fast = tune.episode_costs(opts, 2, 0)
    slow = tune.episode_costs({**opts, "action_repeat": 1}, 2, 0)
    np.testing.assert_allclose(fast, slow, rtol=1e-12)


def test_bad_settings_are_named():
    with pytest.raises(clutch_env.InvalidInputError, match="settings.k_q"):
        baselines.Backstepping(task="upshift", settings={"k_q": 1.0})
    with pytest.raises(ValueError, match="residual_settings.ramp_time"):
        clutch_env.ClutchEnv(task="upshift", action_mode="residual", residual_settings={"ramp_time": -1.0})
    with pytest.raises(ValueError, match="baseline"):
        tune.tune("bang_bang", "upshift", 4, 0, 1)


@pytest.mark.parametrize("task", tune.TASKS)
@pytest.mark.parametrize("baseline", ["backstepping", "slip_control"])
def test_shipped_tuned_files_are_current(task, baseline):
    # The recorded training cost is what the file's settings give on its training plants today:
    # a plant, cost or controller change that leaves the file stale fails here (rerun the
    # `tune` command the file's record names).
    record = tune.load_tuned(task, baseline)
    t = record["training"]
    got = tune.objective(baseline, task, record["settings"], t["plants"], t["seed"])
    assert got == pytest.approx(t["mean_cost"], rel=1e-9), f"stale: python -m clutch_env tune {baseline} --task {task}"
    assert t["mean_cost"] <= t["paper_mean_cost"]


def test_paper_settings_are_the_cores_defaults_for_the_task():
    # One home: the settings structs' defaults (BacksteppingConfig::for_task waits longer and
    # ramps slower on the launch), read from the core, never repeated in Python.
    assert tune.paper_settings("backstepping", "upshift") == {
        "approach_time": 0.12, "ramp_time": 0.3, "k_x": 40.0, "k_v": 120.0, "k_p": 300.0}
    launch = tune.paper_settings("backstepping", "launch")
    assert (launch["approach_time"], launch["ramp_time"]) == (0.35, 0.7)
    for baseline, space in tune.SPACES.items():
        assert set(tune.paper_settings(baseline, "downshift")) == set(space)
    with pytest.raises(ValueError, match="unknown baseline `bang_bang`"):
        tune.paper_settings("bang_bang", "upshift")
    with pytest.raises(ValueError, match="task"):
        tune.paper_settings("pi", "reverse")


def test_over_tuned_gives_the_shipped_settings_or_names_what_is_missing(monkeypatch):
    record = tune.load_tuned("upshift", "slip_control")
    assert tune.over_tuned("upshift", "slip_control") == {
        "residual_controller": "slip_control", "residual_settings": record["settings"]}
    monkeypatch.setattr(tune, "load_tuned", lambda task, baseline: None)
    with pytest.raises(ValueError, match="residual_controller: no tuned settings of pid for launch"):
        tune.over_tuned("launch", "pid")
    # The evaluation's policy spec asks through the same function and is named as the field.
    from clutch_env import evaluate
    with pytest.raises(clutch_env.InvalidInputError, match="policies: pi:tuned: no tuned settings of pi for launch"):
        evaluate.Policy("pi:tuned", "launch")
