"""The native ClutchVectorEnv gives exactly what SyncVectorEnv over N ClutchEnv gives."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_same, engaging_actions
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import clutch_env

N = 4
STEPS = 700


def make_pair(mode, options):
    native = clutch_env.ClutchVectorEnv(N, autoreset_mode=mode, **options)
    sync = SyncVectorEnv(
        [lambda i=i: clutch_env.ClutchEnv(env_index=i, **options) for i in range(N)],
        autoreset_mode=mode,
    )
    return native, sync


def run_both(native, sync, native_seed, sync_seed, disabled=False):
    assert_same(native.reset(seed=native_seed), sync.reset(seed=sync_seed), "reset")
    rng = np.random.default_rng(7)
    ends = {"terminated": 0, "truncated": 0}
    for k in range(STEPS):
        actions = engaging_actions(rng, N)
        out_n = native.step(actions)
        out_s = sync.step(actions)
        assert_same(out_n, out_s, f"step {k}")
        terminated, truncated = out_n[2], out_n[3]
        ends["terminated"] += int(terminated.sum())
        ends["truncated"] += int(truncated.sum())
        done = terminated | truncated
        if disabled and done.any():
            opts = {"reset_mask": done.copy()}
            assert_same(native.reset(options=dict(opts)), sync.reset(options=dict(opts)), f"reset {k}")
    # The run must have exercised both ends and the autoreset.
    assert ends["terminated"] > 0 and ends["truncated"] > 0, ends
    return out_n


MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]


@pytest.mark.parametrize("mode", MODES, ids=[m.value for m in MODES])
@pytest.mark.parametrize("residual", [False, True], ids=["direct", "residual"])
def test_native_equals_sync_vector_env(mode, residual, short_options):
    options = dict(short_options, action_mode="residual" if residual else "direct")
    native, sync = make_pair(mode, options)
    # reset(seed=s) keys env i's stream by (s, i): SyncVectorEnv gets it as seed s for each.
    last = run_both(native, sync, 11, [11] * N, disabled=mode == AutoresetMode.DISABLED)
    if residual:
        assert "base_current" in last[4] or "base_current" in last[4].get("final_info", {})


def test_seed_lists_follow_sync_vector_env_rule(short_options):
    native, sync = make_pair(AutoresetMode.SAME_STEP, short_options)
    # SyncVectorEnv turns seed s into s + i; the native env takes the list explicitly.
    run_both(native, sync, [5 + i for i in range(N)], 5)


def test_same_seed_same_trajectory_other_seed_differs(short_options):
    a = clutch_env.ClutchVectorEnv(N, **short_options)
    b = clutch_env.ClutchVectorEnv(N, **short_options)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    assert_same(oa, ob)
    oc, _ = b.reset(seed=4)
    assert not np.array_equal(oa, oc)
    # Streams of (seed, index) pairs never coincide: seed 1's env 0 is not seed 0's env 1.
    o1, _ = a.reset(seed=1)
    o0, _ = b.reset(seed=0)
    assert not np.array_equal(o1[0], o0[1])


def test_final_observation_is_the_true_last_one(short_options):
    env = clutch_env.ClutchVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP, **short_options)
    env.reset(seed=0)
    prev = None
    for _ in range(1000):
        obs, _, term, trunc, info = env.step(np.full((2, 1), -1.0, np.float32))
        if (term | trunc).any():
            i = int(np.flatnonzero(term | trunc)[0])
            final = info["final_obs"][i]
            assert final[0] > prev[i][0]  # time went on to the end ...
            assert obs[i][0] == 0.0  # ... and the returned observation starts anew
            assert info["_final_info"][i] and info["final_info"]["_success"][i]
            return
        prev = obs
    pytest.fail("no episode ended")


def test_disabled_mode_refuses_to_step_a_finished_env(short_options):
    env = clutch_env.ClutchVectorEnv(2, autoreset_mode="disabled", **short_options)
    env.reset(seed=0)
    for _ in range(1000):
        _, _, term, trunc, _ = env.step(np.full((2, 1), -1.0, np.float32))
        if (term | trunc).any():
            break
    with pytest.raises(clutch_env.InvalidInputError, match="reset it"):
        env.step(np.zeros((2, 1), np.float32))
    env.reset(options={"reset_mask": term | trunc})
    env.step(np.zeros((2, 1), np.float32))


def test_spaces_and_metadata():
    env = gym.make_vec(
        "ClutchEngagementPaper-v0",
        num_envs=5,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        observation="full",
    )
    assert env.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert env.observation_space.shape == (5, env.unwrapped.single_observation_space.shape[0])
    assert env.action_space.shape == (5, 1)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs in env.observation_space and info == {}
    obs, rew, term, trunc, info = env.step(env.action_space.sample())
    assert rew.dtype == np.float64 and term.dtype == trunc.dtype == np.bool_
    assert info["jerk"].dtype == np.float64 and info["_jerk"].all()
    env.close()


def test_one_rust_call_returns_fresh_arrays(short_options):
    env = clutch_env.ClutchVectorEnv(3, **short_options)
    o1, _ = env.reset(seed=0)
    o2, *_ = env.step(np.zeros((3, 1), np.float32))
    o3, *_ = env.step(np.zeros((3, 1), np.float32))
    assert not np.shares_memory(o2, o3) and not np.shares_memory(o1, o2)
    assert o2.flags.c_contiguous and o2.flags.owndata
