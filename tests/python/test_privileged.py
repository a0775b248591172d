"""The privileged critic (:mod:`clutch_env.privileged`): the entries are the drawn plant's, an
ended episode's terminal observation carries that episode's plant, the actor cannot read them
and the critic does."""

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import clutch_env  # noqa: E402
from clutch_env.privileged import (  # noqa: E402
    PRIVILEGED,
    AsymmetricActorCriticPolicy,
    VecPrivileged,
    privileged,
)
from clutch_env.sb3 import ClutchVecEnv  # noqa: E402

OPTIONS = {"task": "upshift", "randomization": "task", "action_mode": "residual", "action_repeat": 5}


def test_the_entries_are_the_drawn_plants_parameters():
    venv = ClutchVecEnv(8, seed=11, **OPTIONS)
    venv.reset()
    plants = [json.loads(t) for t in venv._batch.params_json()]
    rows = privileged(venv._batch.params_json())
    k = [e.path for e in PRIVILEGED].index("fluid.temperature")
    temperatures = np.array([p["fluid"]["temperature"] for p in plants])
    np.testing.assert_allclose(rows[:, k], (temperatures - 40.0) / 60.0, rtol=1e-6)
    # Drawn per env, and O(1) over the randomised ranges.
    assert len(set(temperatures)) == 8
    assert np.all(np.abs(rows) <= 2.0)
    assert venv._batch.params_json([3]) == [venv._batch.params_json()[3]]


def test_bad_env_indices_are_named():
    venv = ClutchVecEnv(2, seed=0, **OPTIONS)
    with pytest.raises(clutch_env.InvalidInputError, match="envs"):
        venv._batch.params_json([2])
    with pytest.raises(clutch_env.InvalidInputError, match="envs"):
        venv._batch.params_json([-1])
    with pytest.raises(clutch_env.InvalidInputError, match="at most num_envs"):
        venv._batch.params_json([0, 0, 0])


def test_a_terminal_observation_carries_its_episodes_plant():
    venv = VecPrivileged(ClutchVecEnv(4, seed=5, **OPTIONS))
    obs = venv.reset()
    assert set(obs) == {"observation", "privileged"}
    before = obs["privileged"].copy()
    ended = 0
    for _ in range(400):
        obs, _, dones, infos = venv.step(np.zeros((4, 1), np.float32))
        for i in np.flatnonzero(dones):
            terminal = infos[i]["terminal_observation"]
            np.testing.assert_array_equal(terminal["privileged"], before[i])
            # The next episode drew another plant, and the observation says so.
            assert not np.array_equal(obs["privileged"][i], before[i])
            np.testing.assert_array_equal(obs["privileged"][i], privileged(venv._native.params_json([int(i)]))[0])
            ended += 1
        before = obs["privileged"].copy()
    assert ended >= 4


def test_the_actor_ignores_the_privileged_entries_and_the_critic_reads_them():
    from stable_baselines3 import PPO

    venv = VecPrivileged(ClutchVecEnv(4, seed=2, **OPTIONS))
    model = PPO(AsymmetricActorCriticPolicy, venv, n_steps=8, batch_size=32, seed=0, device="cpu")
    model.learn(64)
    obs = venv.reset()
    other = dict(obs, privileged=np.random.default_rng(0).normal(size=obs["privileged"].shape).astype(np.float32))
    a, _ = model.predict(obs, deterministic=True)
    b, _ = model.predict(other, deterministic=True)
    np.testing.assert_array_equal(a, b)
    values = [model.policy.predict_values(model.policy.obs_to_tensor(o)[0]).detach().numpy() for o in (obs, other)]
    assert not np.allclose(*values)


def test_train_privileged_saves_a_run_that_evaluate_scores(tmp_path):
    from clutch_env import __main__ as cli
    from clutch_env import evaluate, heldout

    out = tmp_path / "run"
    cli.main(["train", "--algo", "ppo", "--privileged", "--task", "upshift", "--base", "slip_control:tuned",
              "--total-steps", "512", "--n-envs", "4", "--validate-every", "256", "--validation-plants", "1",
              "--out", str(out), "--no-progress-bar"])
    run = json.loads((out / "run.json").read_text())
    assert run["privileged"] is True and run["hyperparams"]["policy"] == "AsymmetricActorCriticPolicy"
    # The validation curve scored the model in training through the same wrapper.
    assert len((out / "validation.csv").read_text().splitlines()) >= 3
    assert run["validation"] == {"every": 256, "plants": 1, "seed": 4242}  # the draw the curve used
    policy = evaluate.Policy(str(out))
    assert policy.privileged and "privileged critic" in policy.group
    cost, success = evaluate.mean_cost(policy, heldout.task_scenarios("upshift", 2, 777), "upshift")
    assert np.isfinite(cost) and success == 1.0


def test_privileged_is_refused_where_no_asymmetric_policy_exists():
    from clutch_env import __main__ as cli

    for extra in (["--backend", "sbx"], ["--algo", "sac"]):
        with pytest.raises(clutch_env.InvalidInputError, match="privileged"):
            cli.main(["train", *extra, "--privileged", "--total-steps", "64", "--out", "/nonexistent/x",
                      "--no-progress-bar"])
