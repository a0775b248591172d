"""The residual action's bound (`action_bound`) and the `-v2` vehicle ids (issue 33, point 4).

A `-v2` id is its `-v1` id with the action rescaled: 5 mA per unit over ±10 units instead of
50 mA over ±1. So an action of 10·a on v2 runs the episode of the action a on v1 (the same
plants, base and cost), the box is the one the spaces declare, and actions past it are
clipped to it."""

import gymnasium as gym
import numpy as np
import pytest

import clutch_env

TASKS = [str(t) for t in clutch_env._native.VEHICLE_TASKS]


def _episode(env_id, actions, seed=3):
    """The observations and the final costs of one episode of ``env_id`` under ``actions(k)``
    at step ``k``."""
    env = gym.make(env_id)
    observations = [env.reset(seed=seed)[0]]
    k = 0
    while True:
        obs, _, terminated, truncated, info = env.step(np.array([actions(k)], np.float32))
        observations.append(obs)
        k += 1
        if terminated or truncated:
            env.close()
            costs = {key: value for key, value in info.items() if key == "cost" or key.startswith("cost_")}
            return np.array(observations), costs


@pytest.mark.parametrize("task", TASKS)
def test_v2_declares_its_box_and_scale(task):
    v1, v2 = (gym.make(f"Clutch{task.capitalize()}-{v}") for v in ("v1", "v2"))
    assert (v1.action_space.low[0], v1.action_space.high[0]) == (-1.0, 1.0)
    assert (v2.action_space.low[0], v2.action_space.high[0]) == (-10.0, 10.0)
    c1, c2 = v1.unwrapped.config, v2.unwrapped.config
    assert c2["residual_scale"] * c2["action_bound"] == pytest.approx(c1["residual_scale"] * c1["action_bound"])
    # Everything else is the v1 id's: the same task, base and plants.
    for key in set(c1) - {"residual_scale", "action_bound"}:
        assert c1[key] == c2[key], key
    v1.close(), v2.close()


@pytest.mark.parametrize("task", TASKS)
def test_ten_units_on_v2_are_one_on_v1(task):
    # A residual that moves the current both ways during the slip.
    profile = lambda k: 0.6 * np.sin(0.07 * k)  # noqa: E731
    obs_v1, on_v1 = _episode(f"Clutch{task.capitalize()}-v1", profile)
    obs_v2, on_v2 = _episode(f"Clutch{task.capitalize()}-v2", lambda k: 10.0 * profile(k))
    # 0.005·(10a) and 0.05·a differ in the last bit. Before the lock-up's discrete events the
    # two runs agree to float32's last bits; the events (the lock-up, the stick-slip switches, over
    # 3.5 s on the launch) can carry it to a few 1e-3 of a term, far less than the residual
    # itself changes.
    np.testing.assert_allclose(obs_v2[:40], obs_v1[:40], rtol=1e-6, atol=1e-7)  # float32 observations
    assert obs_v1.shape == obs_v2.shape and on_v1.keys() == on_v2.keys()
    for key in on_v1:
        assert on_v2[key] == pytest.approx(on_v1[key], rel=2e-2, abs=1e-3), key
    _, zero = _episode(f"Clutch{task.capitalize()}-v1", lambda k: 0.0)
    assert abs(on_v1["cost"] - zero["cost"]) > 0.05 * zero["cost"]


def test_actions_past_the_bound_are_clipped_to_it():
    obs_at, at_bound = _episode("ClutchUpshift-v2", lambda k: 10.0 if k % 7 < 3 else -10.0)
    obs_beyond, beyond = _episode("ClutchUpshift-v2", lambda k: 40.0 if k % 7 < 3 else -1e6)
    assert beyond == at_bound
    np.testing.assert_array_equal(obs_beyond, obs_at)


def test_every_local_front_declares_the_v2_box():
    from clutch_env.sb3 import ClutchVecEnv

    options = clutch_env.TASKS["ClutchUpshift-v2"]
    single = gym.make("ClutchUpshift-v2").action_space
    vector = gym.make_vec("ClutchUpshift-v2", num_envs=2, vectorization_mode="vector_entry_point")
    sb3 = ClutchVecEnv(2, **options)
    for space in (single, vector.single_action_space, sb3.action_space):
        assert (float(space.low[0]), float(space.high[0])) == (-10.0, 10.0)
    vector.close(), sb3.close()
