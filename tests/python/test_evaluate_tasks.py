"""evaluate on a task (issue 12): paper and tuned rows, normalised score, cost intervals,
unique labels, identical files from identical inputs."""

import pytest

from clutch_env import __main__ as cli
from clutch_env import evaluate


def test_task_evaluation_is_reproducible_and_scores_every_policy(tmp_path):
    # Small: two policies, the nominal plant and 3 drawn ones (bootstrap intervals need 3).
    args = ["evaluate", "ramp", "backstepping:tuned", "--task", "downshift", "--limit", "3"]
    cli.main(args + ["--out", str(tmp_path / "a")])
    cli.main(args + ["--out", str(tmp_path / "b")])
    for name in ("results.md", "results.csv", "episodes.csv"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text(), name
    md = (tmp_path / "a" / "results.md").read_text()
    assert "ramp (paper)" in md and "backstepping (tuned)" in md
    assert "| normalised score | 0.0 |" in md and "J mean [95 % CI]" in md
    randomised = md.split("### randomised plants")[1]
    score = randomised.split("| normalised score |")[1].split("\n")[0].split("|")
    assert float(score[0]) == 0.0 and float(score[1]) == 100.0


def test_two_policies_with_one_label_are_refused(tmp_path):
    with pytest.raises(ValueError, match="second policy labelled"):
        cli.main(["evaluate", "ramp", "ramp", "--task", "upshift", "--limit", "1", "--out", str(tmp_path)])


def test_scores_are_relative_to_the_ramp_and_the_best_tuned():
    rows = {"ramp (paper)": {"cost": (6.0,)}, "backstepping (tuned)": {"cost": (2.0,)},
            "backstepping (paper)": {"cost": (4.0,)}, "my-agent": {"cost": (1.0,)}}
    s = evaluate.normalised_scores(rows)
    assert s == {"ramp (paper)": 0.0, "backstepping (tuned)": 100.0, "backstepping (paper)": 50.0, "my-agent": 125.0}
    # A set on which the ramp is nearly as good as the best baseline has no score (the scale
    # would divide by noise), and one on which it is better has none either.
    for ramp in (2.1, 1.5):
        rows["ramp (paper)"] = {"cost": (ramp,)}
        assert evaluate.normalised_scores(rows) == {}


def test_seed_table_aggregates_runs_of_one_configuration():
    # Three seeds of one configuration over 4 plants, against a tuned baseline; the paper row
    # and the ramp are not the reference. Run costs = baseline − 1 ± seed offsets.
    eps = []
    base = [3.0, 4.0, 5.0, 6.0]
    for k, b in enumerate(base):
        eps.append({"policy": "backstepping (tuned)", "scenario": f"p{k}", "randomized": True, "cost": b})
        eps.append({"policy": "backstepping (paper)", "scenario": f"p{k}", "randomized": True, "cost": b + 2})
        eps.append({"policy": "ramp (paper)", "scenario": f"p{k}", "randomized": True, "cost": b - 5})
        for seed, offset in enumerate((-0.2, 0.0, 0.2)):
            eps.append({"policy": f"ppo_s{seed}", "scenario": f"p{k}", "randomized": True,
                        "cost": b - 1 + offset + 0.1 * k})
    table = evaluate.seed_table(eps, {f"ppo_s{s}": "ppo-residual" for s in range(3)})
    row = [r for r in table.splitlines() if r.startswith("| ppo-residual |")][0].split("|")
    assert row[2].strip() == "3"
    assert row[3].strip().startswith("3.65 [")  # mean over seeds of the per-seed means
    assert row[4].strip().startswith("-0.85 [")  # paired: −1 + 0.1·mean(k)
    assert "vs backstepping (tuned)" in table
    assert evaluate.seed_table(eps, {"ppo_s0": "ppo-residual"}) == ""
    # One held-out plant (`--limit 1`): no paired interval over plants, no table, no error.
    one = [e for e in eps if e["scenario"] == "p0"]
    assert evaluate.seed_table(one, {f"ppo_s{s}": "ppo-residual" for s in range(3)}) == ""


#: Every shipped family: each must build valid plants (its ranges within the parameters'
#: plausible ranges) and change the plants or the env.
AVAILABLE = ("cold_oil", "glazed_lining", "heavy_vehicle", "sensor_noise_delay", "kiss_point_start",
             "high_engine_torque", "worn_lining", "judder_prone_lining")


@pytest.mark.parametrize("family", AVAILABLE)
def test_each_family_changes_the_plants_or_the_env(family):
    plant, env = evaluate.family_options(family)
    nominal = evaluate.task_scenarios("upshift", 2, 777)
    drawn = evaluate.task_scenarios("upshift", 2, 777, plant)
    assert env or drawn != nominal, family


def test_families_are_reported_separately(tmp_path):
    out = tmp_path / "r"
    cli.main(["evaluate", "ramp", "--task", "upshift", "--limit", "1", "--families", "kiss_point_start",
              "heavy_vehicle", "--out", str(out)])
    md = (out / "results.md").read_text()
    assert "### family: kiss_point_start" in md and "### family: heavy_vehicle" in md
    assert set(evaluate.FAMILIES) == set(AVAILABLE)


def test_seed_table_compares_the_other_tuned_baselines_with_the_best():
    # slip control (tuned) beats backstepping (tuned) by 0.5 on every plant: it is the best, and
    # backstepping's paired difference to it is +0.5 exactly (every resample the same).
    eps = []
    for k, b in enumerate([3.0, 4.0, 5.0, 6.0]):
        eps.append({"policy": "backstepping (tuned)", "scenario": f"p{k}", "randomized": True, "cost": b})
        eps.append({"policy": "slip_control (tuned)", "scenario": f"p{k}", "randomized": True, "cost": b - 0.5})
        eps.append({"policy": "ramp (paper)", "scenario": f"p{k}", "randomized": True, "cost": b + 3})
    table = evaluate.seed_table(eps, {})
    assert "against slip_control (tuned)" in table
    row = [r for r in table.splitlines() if r.startswith("| backstepping (tuned) |")][0].split("|")
    assert row[2].strip() == "4.5"
    assert row[3].strip().startswith("0.5 [0.5, 0.5]")
    assert "configuration" not in table  # no seed groups


def _run(algo="ppo", mode="residual", **changes):
    from clutch_env.train import load_hyperparams

    hp = load_hyperparams(algo, mode)
    for key in ("n_envs", "n_timesteps", "env_options"):
        hp.pop(key)
    hp.update(policy="MlpPolicy", normalize=True)
    kwargs = {"net_arch": [64, 64], "log_std_init": -1.5 if mode == "residual" else -1.0}
    if algo == "sac":
        kwargs = {"net_arch": [64, 64], "log_std_init": -2.0, "use_sde": False}  # SAC adds use_sde
    kwargs.update(changes.pop("policy_kwargs", {}))
    hp.update(changes)
    hp["policy_kwargs"] = str(kwargs)
    return {"algo": algo, "mode": mode, "env_options": {}, "hyperparams": hp}


def test_runs_of_other_hyperparameters_are_their_own_configuration():
    assert evaluate.run_group(_run()) == "ppo-residual"
    assert evaluate.run_group(_run("sac")) == "sac-residual"
    assert evaluate.run_group(_run(mode="direct")) == "ppo-direct"
    quiet = _run(policy_kwargs={"log_std_init": -3.5})
    assert evaluate.run_group(quiet) == "ppo-residual [log_std_init=-3.5]"
    quiet["env_options"] = {"residual_controller": "slip_control", "residual_settings": {"k_slip": 1.0}}
    assert evaluate.run_group(quiet) == "ppo-residual over slip_control (tuned) [log_std_init=-3.5]"
    # Another credit or observation scaling is another training, though J is the same.
    running = _run()
    running["env_options"] = {"credit": "running", "observation_scale": "engineering"}
    assert evaluate.run_group(running) == "ppo-residual credit=running"
    # So is another action scale (the -v2 ids' action).
    fine = _run()
    fine["env_options"] = {"residual_scale": 0.005, "action_bound": 10.0}
    assert evaluate.run_group(fine) == "ppo-residual residual_scale=0.005 action_bound=10.0"
    assert evaluate.run_group(_run(learning_rate=1e-4, ent_coef=0.01)) == \
        "ppo-residual [ent_coef=0.01, learning_rate=0.0001]"
