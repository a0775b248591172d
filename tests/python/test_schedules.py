"""The RL Zoo's linear schedules in a hyperparameter file (``learning_rate: lin_1e-4``)."""

import json
import pickle

import numpy as np
import pytest

import clutch_env
from clutch_env import __main__ as cli
from clutch_env import policy


def test_a_lin_string_is_a_linear_schedule_to_zero_and_other_values_pass():
    hp = policy.schedules({"learning_rate": "lin_3e-4", "clip_range": 0.2, "n_steps": 128})
    lr = hp["learning_rate"]
    assert lr(1.0) == pytest.approx(3e-4) and lr(0.5) == pytest.approx(1.5e-4) and lr(0.0) == 0.0
    assert hp["clip_range"] == 0.2 and hp["n_steps"] == 128
    assert pickle.loads(pickle.dumps(lr))(0.25) == pytest.approx(7.5e-5)
    assert policy.schedules({"clip_range": "lin_0.2"})["clip_range"](0.5) == pytest.approx(0.1)


@pytest.mark.parametrize("value, why", [("exp_1e-4", "a number or 'lin_<number>'"),
                                        ("lin_x", "a number or 'lin_<number>'"),
                                        ("lin_-1e-4", "finite and positive"), ("lin_nan", "finite and positive")])
def test_a_bad_schedule_names_the_field_and_the_value(value, why):
    with pytest.raises(clutch_env.InvalidInputError, match="learning_rate") as e:
        policy.schedules({"learning_rate": value})
    assert e.value.field == "learning_rate" and value in str(e.value) and why in str(e.value)


def test_a_run_on_a_schedule_ends_at_a_lower_rate_resumes_on_it_and_records_the_string(tmp_path):
    hp = tmp_path / "hp.yml"
    hp.write_text("residual:\n  n_steps: 128\n  batch_size: 256\n  n_epochs: 1\n"
                  "  learning_rate: lin_1.0e-3\n  policy_kwargs: \"dict(net_arch=[8])\"\n")
    out = tmp_path / "run"
    base = ["train", "--algo", "ppo", "--mode", "residual", "--n-envs", "2", "--out", str(out),
            "--no-progress-bar", "--hyperparams", str(hp), "--checkpoint-every", "256",
            "--env-options", json.dumps({"time_limit": 0.3})]
    cli.main(base + ["--total-steps", "1024"])
    run = json.loads((out / "run.json").read_text())
    assert run["hyperparams"]["learning_rate"] == "lin_1.0e-3"
    # Four rollouts of 256 steps, each update at the fraction of the run still to come after it
    # (SB3 logs an update's rate with the next rollout: the last, at 0, is not logged).
    assert learning_rates(out) == pytest.approx([7.5e-4, 5e-4, 2.5e-4])
    cli.main(base + ["--total-steps", "2048", "--resume"])
    # Resumed to 2048 steps: the schedule now spans all 2048, from where 1024 of them leave it.
    assert learning_rates(out)[3:] == pytest.approx([3.75e-4, 2.5e-4, 1.25e-4])


def learning_rates(out):
    return scalars(out, "train/learning_rate")


def scalars(out, tag):
    """Every ``tag`` of the run's TensorBoard logs, in step order."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    values = []
    for events in sorted((out / "tb").rglob("events*")):
        acc = EventAccumulator(str(events))
        acc.Reload()
        values += [(e.step, e.value) for e in acc.Scalars(tag)]
    return [v for _, v in sorted(values)]


@pytest.mark.parametrize("backend", ["sb3", "sbx"])
def test_log_std_final_lowers_the_exploration_noise_on_a_line_over_the_run(tmp_path, backend):
    hp = tmp_path / "hp.yml"
    hp.write_text("residual:\n  n_steps: 128\n  batch_size: 256\n  n_epochs: 1\n  log_std_final: -3.0\n"
                  "  policy_kwargs: \"dict(net_arch=[8], log_std_init=-1.0)\"\n")
    out = tmp_path / "run"
    cli.main(["train", "--algo", "ppo", "--mode", "residual", "--n-envs", "2", "--out", str(out),
              "--backend", backend, "--no-progress-bar", "--hyperparams", str(hp), "--total-steps", "1024",
              "--env-options", json.dumps({"time_limit": 0.3})])
    run = json.loads((out / "run.json").read_text())
    assert run["hyperparams"]["log_std_final"] == -3.0
    # SB3 logs the std each update; the fourth rollout started 3/4 of the way: log std -2.5.
    stds = scalars(out, "train/std")
    assert len(stds) == 3
    assert np.log(stds) == pytest.approx([-1.0, -1.5, -2.0], abs=0.02)


def test_log_std_final_is_refused_where_it_has_no_meaning(tmp_path):
    hp = tmp_path / "hp.yml"
    hp.write_text("residual:\n  log_std_final: .nan\n")
    with pytest.raises(clutch_env.InvalidInputError, match="log_std_final: nan: a finite number"):
        cli.main(["train", "--algo", "ppo", "--mode", "residual", "--n-envs", "2", "--out", str(tmp_path / "r"),
                  "--no-progress-bar", "--hyperparams", str(hp), "--total-steps", "256"])
    hp.write_text("residual:\n  log_std_final: true\n")
    with pytest.raises(clutch_env.InvalidInputError, match="log_std_final: True: a finite number"):
        cli.main(["train", "--algo", "ppo", "--mode", "residual", "--n-envs", "2", "--out", str(tmp_path / "r"),
                  "--no-progress-bar", "--hyperparams", str(hp), "--total-steps", "256"])
    hp.write_text("residual:\n  log_std_final: -3\n")
    with pytest.raises(clutch_env.InvalidInputError, match="log_std_final: an exploration schedule of PPO"):
        cli.main(["train", "--algo", "sac", "--mode", "residual", "--n-envs", "2", "--out", str(tmp_path / "r"),
                  "--no-progress-bar", "--hyperparams", str(hp), "--total-steps", "256"])
