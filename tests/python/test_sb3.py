"""ClutchVecEnv: SB3's VecEnv over the native batch."""

import warnings

import numpy as np
import pytest
from conftest import engaging_actions
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

import clutch_env
from clutch_env.sb3 import ClutchVecEnv

N = 3


def test_equals_dummy_vec_env_over_single_envs(short_options):
    native = ClutchVecEnv(N, **short_options)
    dummy = DummyVecEnv([lambda i=i: clutch_env.ClutchEnv(env_index=i, **short_options) for i in range(N)])
    native.seed(21)
    dummy.seed(21)
    assert np.array_equal(native.reset(), dummy.reset())
    rng = np.random.default_rng(3)
    ended = 0
    for _ in range(900):
        actions = engaging_actions(rng, N)
        o1, r1, d1, i1 = native.step(actions)
        o2, r2, d2, i2 = dummy.step(actions)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        assert r1.dtype == np.float32 and d1.dtype == np.bool_
        for k in np.flatnonzero(d1):
            ended += 1
            assert np.array_equal(i1[k]["terminal_observation"], i2[k]["terminal_observation"])
            assert i1[k]["TimeLimit.truncated"] == i2[k]["TimeLimit.truncated"]
            assert i1[k]["success"] == i2[k]["success"]
            ep = i1[k]["episode"]
            assert ep["l"] == i2[k]["episode_length"] and ep["r"] == pytest.approx(i2[k]["episode_return"])
    assert ended > N


def test_vec_monitor_statistics(short_options):
    env = VecMonitor(ClutchVecEnv(2, seed=0, **short_options))
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(500):
        _, _, dones, infos = env.step(engaging_actions(rng, 2))
        for d, info in zip(dones, infos):
            if d:
                assert set(info["episode"]) == {"r", "l", "t"}
                assert info["episode"]["l"] == info["episode_length"]
                assert info["episode"]["r"] == pytest.approx(info["episode_return"], rel=1e-6)
                return
    pytest.fail("no episode ended")


def test_infos_are_new_dicts_every_step(short_options):
    """Each step's infos are new dicts, one per env: what a wrapper writes into them never
    shows in a later step or another env (the native ``empty_infos`` and the remote one)."""
    env = ClutchVecEnv(N, seed=0, **short_options)
    env.reset()
    seen: list[int] = []
    kept = []  # every step's infos stay alive, so that no id is reused
    for _ in range(3):
        _, _, dones, infos = env.step(np.zeros((N, 1), np.float32))
        assert len(infos) == N and not dones.any() and all(i == {} for i in infos)
        seen += [id(i) for i in infos]
        for info in infos:
            info["written by a wrapper"] = True
        kept.append(infos)
    assert len(set(seen)) == 3 * N
    assert env._batch.empty_infos() == [{}] * N


def test_ppo_learns_a_few_steps():
    env = ClutchVecEnv(4, seed=0, time_limit=0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, device="cpu", seed=0)
        model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    action, _ = model.predict(env.reset(), deterministic=True)
    assert action.shape == (4, 1)


def test_attributes_and_methods():
    env = ClutchVecEnv(3, render_mode=None)
    assert env.get_attr("render_mode") == [None] * 3
    assert env.get_attr("observation_space", indices=[1]) == [env.observation_space]
    assert env.has_attr("config") and not env.has_attr("nothing")
    env.set_attr("difficulty", 2, indices=[0, 2])
    assert env.get_attr("difficulty", indices=[0]) == [2]
    with pytest.raises(AttributeError):
        env.get_attr("difficulty", indices=[1])
    with pytest.raises(AttributeError, match="fixed"):
        env.set_attr("observation_space", None)
    assert env.env_is_wrapped(VecMonitor) == [False] * 3
    env.reset()
    out = env.env_method("reset", seed=4, indices=[1])
    assert len(out) == 1 and out[0][0].shape == env.observation_space.shape
    again = env.env_method("reset", seed=4, indices=[1])
    assert np.array_equal(out[0][0], again[0][0])
    assert env.env_method("get_wrapper_attr", "render_mode") == [None] * 3
    with pytest.raises(AttributeError):
        env.env_method("teleport")
    assert env.seed(7) == [7, 8, 9]


def test_bad_actions_are_rejected():
    env = ClutchVecEnv(2)
    env.reset()
    with pytest.raises(ValueError, match="actions"):
        env.step(np.zeros((3, 1), np.float32))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full((2, 1), np.nan, np.float32))
