"""The baseline controllers as SB3-compatible policies."""

import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy

import clutch_env
from clutch_env.baselines import Backstepping, Pi, Ramp
from clutch_env.sb3 import ClutchVecEnv


@pytest.mark.parametrize("policy", [Backstepping, Ramp, Pi])
def test_evaluate_policy(policy):
    env = ClutchVecEnv(2, seed=0)  # its episode records are Monitor's: no VecMonitor
    mean, std = evaluate_policy(policy(env), env, n_eval_episodes=4, deterministic=True)
    assert np.isfinite(mean) and np.isfinite(std)


def test_backstepping_engages_like_the_residual_baseline():
    direct = clutch_env.ClutchEnv()
    residual = clutch_env.ClutchEnv(action_mode="residual")
    policy = Backstepping(direct)
    obs, _ = direct.reset(seed=0)
    residual.reset(seed=0)
    done = False
    while not done:
        action, _ = policy.predict(obs)
        obs, _, term, trunc, info = direct.step(action)
        done = term or trunc
    done = False
    while not done:
        _, _, term, trunc, ref = residual.step([0.0])
        done = term or trunc
    assert info["success"] and ref["success"]
    # The same controller, fed float32 observations instead of the sensors themselves.
    assert info["engagement_time"] == pytest.approx(ref["engagement_time"], abs=0.02)
    assert info["episode_return"] == pytest.approx(ref["episode_return"], rel=0.1)


def test_residual_infos_carry_the_baseline_clamp_load_reference():
    env = clutch_env.ClutchEnv(action_mode="residual")
    env.reset(seed=0)
    refs, done = [], False
    while not done:
        _, _, term, trunc, info = env.step([0.0])
        refs.append(info.get("clamp_load_ref"))
        done = term or trunc
    # None during the approach to the kiss point, then n_cd rising to the full clamp load.
    assert refs[0] is None
    ramp = np.array([r for r in refs if r is not None])
    assert len(ramp) > 100 and np.all(np.diff(ramp) >= -1e-9)
    assert ramp[0] < 0.1 * ramp[-1] and 4e3 < ramp[-1] < 5e3
    direct = clutch_env.ClutchEnv()
    direct.reset(seed=0)
    assert "clamp_load_ref" not in direct.step([0.0])[4]


def test_policy_on_vector_env_and_full_observation():
    env = clutch_env.ClutchVectorEnv(3, observation="full")
    policy = Backstepping(env)
    obs, _ = env.reset(seed=1)
    actions, state = policy.predict(obs, episode_start=np.ones(3, bool))
    assert actions.shape == (3, 1) and actions.dtype == np.float32 and state is None
    assert np.all(np.abs(actions) <= 1)


def test_policy_needs_direct_actions():
    with pytest.raises(clutch_env.InvalidInputError, match="action_mode"):
        Backstepping(clutch_env.ClutchEnv(action_mode="residual"))
    with pytest.raises(ValueError, match="observation"):
        Backstepping().predict(np.zeros(5, np.float32))
    with pytest.raises(TypeError, match="env"):
        Backstepping(object())


def test_policy_acts_once_per_env_step_with_action_repeat():
    env = clutch_env.ClutchEnv(action_repeat=2)
    policy = Backstepping(env)
    obs, _ = env.reset(seed=0)
    for _ in range(2000):
        action, _ = policy.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    assert info["success"], info
