"""Training and evaluation commands (issue: training and benchmark), on a tiny budget."""

import argparse
import csv
import json
import os

import numpy as np
import pytest

import clutch_env
from clutch_env import __main__ as cli
from clutch_env import evaluate, policy, train


def test_hyperparams_ship_for_every_algo_and_mode():
    for algo in train.ALGOS:
        for mode in train.MODES:
            hp = train.load_hyperparams(algo, mode)
            assert hp["env_options"]["action_mode"] == mode
            assert isinstance(policy.parse_policy_kwargs(hp["policy_kwargs"]), dict)
    with pytest.raises(ValueError, match="no entry `sideways`"):
        train.load_hyperparams("ppo", "sideways")


def test_train_saves_a_model_that_reloads_with_the_same_actions(tmp_path):
    out = tmp_path / "run"
    cli.main(["train", "--algo", "ppo", "--mode", "residual", "--total-steps", "1024",
              "--n-envs", "4", "--out", str(out), "--no-progress-bar",
              "--env-options", json.dumps({"time_limit": 0.3})])
    run = json.loads((out / "run.json").read_text())
    assert run["env_options"]["action_mode"] == "residual" and run["env_options"]["time_limit"] == 0.3
    assert run["total_timesteps"] >= 1024 and (out / "model.zip").exists()
    assert (out / "vecnormalize.pkl").exists() and (out / "tb").is_dir()
    # Reloaded twice through the evaluation's loader: same deterministic actions.
    a, b = evaluate.Policy(str(out)), evaluate.Policy(str(out / "model.zip"))
    plants = [s["params"] for s in evaluate.load_scenarios(None, 2)]
    env = a.make_env(plants)
    obs = env.reset()
    for _ in range(5):
        act_a, act_b = a.act(obs), b.act(obs)
        np.testing.assert_array_equal(act_a, act_b)
        obs, *_ = env.step(act_a)
    env.close()


def test_evaluate_writes_tables_and_plots(tmp_path):
    out = tmp_path / "results"
    cli.main(["evaluate", "backstepping", "ramp", "--limit", "3", "--out", str(out)])
    for name in ("results.md", "results.csv", "episodes.csv", "nominal_trajectories.png", "distributions.png"):
        assert (out / name).stat().st_size > 0, name
    md = (out / "results.md").read_text()
    assert "### nominal plant" in md and "### randomised plants" in md and "engagement cost J" in md
    rows = list(csv.DictReader(open(out / "results.csv")))
    policies = {r["policy"] for r in rows}
    assert policies == {"backstepping", "ramp"}
    sets = {r["set"] for r in rows}
    assert sets == {"nominal plant", "randomised plants"}
    # One success-rate row and one row per metric, per policy and set; besides them (issue 12)
    # the normalised score of every policy and set, and the cost's 95 % interval where the set
    # has at least 3 plants (the randomised one).
    extra = {"normalised_score", "cost_ci95"}
    assert len([r for r in rows if r["metric"] not in extra]) == 2 * 2 * (1 + len(evaluate.METRICS))
    # A score for both policies of every set on which the ramp is not within
    # SCORE_MIN_GAP of backstepping (here the nominal plant; on the randomised set of this
    # small draw the two anchors are too close for a scale).
    scored = [r for r in rows if r["metric"] == "normalised_score"]
    assert len(scored) in (2, 2 * 2) and {r["policy"] for r in scored} == {"backstepping", "ramp"}
    assert {(r["set"], r["policy"]) for r in rows if r["metric"] == "cost_ci95"} == {
        ("randomised plants", "backstepping"), ("randomised plants", "ramp")}
    episodes = list(csv.DictReader(open(out / "episodes.csv")))
    assert len(episodes) == 2 * (1 + 3)
    assert all(e["success"] in ("True", "False") for e in episodes)


def test_evaluate_reads_the_cost_of_the_core(tmp_path):
    # The cost is env-core's (failures charged), the same as the episode return's negative.
    policy = evaluate.Policy("ramp")
    eps, _ = evaluate.run_policy(policy, evaluate.load_scenarios(None, 2))
    for e in eps:
        assert e["cost"] == pytest.approx(-e["episode_return"], rel=1e-9)
        assert e["cost"] == pytest.approx(sum(e[k] for k in evaluate.COST_TERMS), rel=1e-12)
    assert os.path.basename(evaluate.__file__) == "evaluate.py"


def test_help_shows_the_defaults(capsys):
    with pytest.raises(SystemExit):
        cli.main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: ppo)" in text and "(default: residual)" in text and "(default: 250000)" in text
    assert "runs/<algo>_<mode>" in text and "--resume" in text


def test_default_run_directory_per_algorithm_and_mode():
    args = argparse.Namespace(out=None, algo="sac", mode="direct")
    assert train.run_dir(args) == os.path.join("runs", "sac_direct")
    args.out = "elsewhere"
    assert train.run_dir(args) == "elsewhere"


def test_run_json_versions_resume_and_tensorboard_metrics(tmp_path):
    out = tmp_path / "run"
    base = ["train", "--algo", "ppo", "--mode", "residual", "--n-envs", "4", "--out", str(out),
            "--no-progress-bar", "--checkpoint-every", "512",
            "--env-options", json.dumps({"time_limit": 0.8, "lock": {"hold_time": 0.01, "settle_time": 0.02}})]
    cli.main(base + ["--total-steps", "1024"])
    run = json.loads((out / "run.json").read_text())
    assert run["versions"]["clutch_env"] == clutch_env.__version__
    assert run["versions"]["stable-baselines3"] and run["versions"]["torch"]
    assert run["git_commit"] is None or len(run["git_commit"].split("+")[0]) == 40
    assert run["resumed_from"] is None
    cli.main(base + ["--total-steps", "2048", "--resume"])
    resumed = json.loads((out / "run.json").read_text())
    assert resumed["resumed_from"]["timesteps"] == run["total_timesteps"]
    assert resumed["total_timesteps"] >= 2048
    # TensorBoard: SB3's success rate and every engagement metric of the ended episodes.
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for root, _, files in os.walk(out / "tb"):
        for f in files:
            if f.startswith("events"):
                acc = EventAccumulator(os.path.join(root, f))
                acc.Reload()
                tags |= set(acc.Tags()["scalars"])
    assert "rollout/success_rate" in tags and "engagement/success_rate" in tags
    for key in ("engagement_time", "dissipated_energy", "rms_jerk", "min_engine_speed"):
        assert f"engagement/{key}" in tags, key


def test_train_extra_brings_what_the_cli_imports():
    tomllib = pytest.importorskip("tomllib")
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with open(os.path.join(root, "env-py", "pyproject.toml"), "rb") as f:
        extra = tomllib.load(f)["project"]["optional-dependencies"]["train"]
    names = {e.split(">")[0].split("=")[0].split("[")[0].strip().lower() for e in extra}
    assert {"stable-baselines3", "pyyaml", "tensorboard", "tqdm", "rich"} <= names


def test_summarize_uses_clutch_sims_statistics():
    """One definition of mean / median / p95 (``baselines::evaluation::Distribution``): the p95
    is the nearest rank, an observed value, not NumPy's interpolation (9.55 here)."""
    episodes = [{"success": True, "failure": "none", **{key: float(k) for key, _ in evaluate.METRICS}}
                for k in range(10, 0, -1)]
    episodes[0]["shuffle"] = float("nan")  # an episode without the metric: left out
    s = evaluate.summarize(episodes)
    assert s["cost"] == (5.5, 5.5, 10.0)
    assert s["shuffle"] == (5.0, 5.0, 9.0)
    assert clutch_env._native.distribution([4.0, 1.0, 3.0, 2.0]) == (4, 2.5, 2.5, 4.0)
    assert clutch_env._native.distribution([]) is None
