"""Gymnasium's and SB3's environment checkers accept ClutchEnv without a single warning."""

import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import clutch_env

CASES = {
    "default": {},
    "residual": {"action_mode": "residual"},
    "full_observation": {"observation": "full", "randomization": "nominal"},
}


@pytest.mark.parametrize("options", CASES.values(), ids=CASES.keys())
def test_gymnasium_check_env_passes_without_warnings(options):
    env = gym.make("ClutchEngagementPaper-v0", **options)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # Through the registered spec, so the render modes are checked too.
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    env.close()


@pytest.mark.parametrize("options", CASES.values(), ids=CASES.keys())
def test_sb3_check_env_passes_without_warnings(options):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(clutch_env.ClutchEnv(**options), warn=True)
    assert [str(w.message) for w in caught] == []


def test_registration():
    spec = gym.spec("ClutchEngagementPaper-v0")
    assert spec.entry_point == "clutch_env.env:ClutchEnv"
    assert spec.vector_entry_point == "clutch_env.vector:ClutchVectorEnv"
    # The env truncates at its own time limit: no second cut by a TimeLimit wrapper.
    assert spec.max_episode_steps is None
    vec = gym.make_vec("ClutchEngagementPaper-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, clutch_env.ClutchVectorEnv)
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    vec.close()


def test_episode_reaches_lockup_with_dumping_current():
    env = clutch_env.ClutchEnv()
    env.reset(seed=0)
    for _ in range(2000):
        obs, reward, terminated, truncated, info = env.step([-1.0])
        assert obs in env.observation_space
        if terminated or truncated:
            break
    assert terminated and info["success"] and info["failure"] == "none"
    assert 0.1 < info["engagement_time"] < 0.6
    assert info["episode_length"] == round(info["duration"] / 1e-3)
    with pytest.raises(gym.error.ResetNeeded):
        env.step([0.0])
