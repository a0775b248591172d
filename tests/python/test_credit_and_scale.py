"""The `credit` and `observation_scale` options (issue 33, points 5 and 6).

`credit="running"` charges the shuffle as the settle window fills instead of at its end: the
same episodes cost the same, the return is still exactly −J, no step carries a spike, and a
good part of the charge arrives in the first half of the window. `observation_scale="bounds"` puts every entry
of the sensors observation in [−1, 1], the engineering entries divided by their bounds."""

import json

import numpy as np
import pytest

import clutch_env
from clutch_env import InvalidParamsError, _options
from clutch_env._native import VecEnv

N = 8


def _episodes(options, seed=5):
    """Per env: the rewards of its first episode (zero action) and its summary row."""
    config, _ = _options.build(options, where="test")
    env = VecEnv(json.dumps(config), N, 1)
    env.reset(seed)
    rewards = [[] for _ in range(N)]
    summary = {}
    done = np.zeros(N, bool)
    for _ in range(2000):
        _, r, term, trunc, info = env.step(np.zeros(N, np.float32))
        for i in np.flatnonzero(~done):
            rewards[i].append(float(r[i]))
        for i in np.flatnonzero((term | trunc) & ~done):
            summary[i] = {k: v[i] for k, v in info["summary"].items()}
            done[i] = True
        if done.all():
            break
    assert done.all()
    return [np.array(x) for x in rewards], summary


def _upshift(credit):
    return {**clutch_env.TASKS["ClutchUpshift-v1"], "credit": credit}


def test_the_running_credit_charges_the_shuffle_early_and_keeps_the_return_minus_j():
    known, s_known = _episodes(_upshift("known"))
    running, s_running = _episodes(_upshift("running"))
    early_share = []
    for i in range(N):
        cost = s_known[i]["cost"]
        # The same episodes: the credit changes when a cost is charged, never what it is.
        assert s_running[i]["cost"] == cost
        assert len(running[i]) == len(known[i])
        for r in (known[i], running[i]):
            assert r.sum() == pytest.approx(-cost, rel=1e-9)
        shuffle = s_known[i]["cost_shuffle"]
        if not s_known[i]["success"] or shuffle < 0.05:
            continue
        # Before the episode's last step the known credit has charged none of the shuffle,
        # so the difference of the rewards is the running credit's shuffle charge of each step.
        charge = known[i][:-1] - running[i][:-1]
        # No spike: the known credit charges the whole shuffle in the last step, the running
        # one spreads it over the window (no step more than 5 % of it) and settles little.
        assert -known[i][-1] > 0.9 * shuffle
        assert charge.max() < 0.05 * shuffle, charge.max() / shuffle
        assert -running[i][-1] < 0.05 * -known[i][-1]
        # By the middle of the 0.65 s window (65 agent steps of 5 ms after the lock-up) a
        # good part of it has been charged.
        lock = int(round(s_known[i]["engagement_time"] / 0.005))
        early_share.append(charge[: lock + 65].sum() / shuffle)
    assert len(early_share) >= N // 2, "too few engagements with a shuffle to test"
    assert np.median(early_share) > 0.2, early_share


def test_a_running_estimate_is_settled_on_an_episode_cut_by_the_time_limit():
    # A time limit inside the settle window: no shuffle in J, so its running charge is refunded.
    options = {**_upshift("running"), "time_limit": 0.45}
    known, s_known = _episodes({**options, "credit": "known"})
    running, s_running = _episodes(options)
    for i in range(N):
        assert s_running[i]["cost"] == s_known[i]["cost"]
        assert running[i].sum() == pytest.approx(-s_running[i]["cost"], rel=1e-9)


def _observations(scale, steps=200):
    options = {**clutch_env.TASKS["ClutchUpshift-v1"], "observation_scale": scale}
    config, _ = _options.build(options, where="test")
    env = VecEnv(json.dumps(config), 4, 1)
    obs = [env.reset(9)]
    for _ in range(steps):
        obs.append(env.step(np.zeros(4, np.float32))[0])
    return env, np.array(obs)


def test_bounds_scaled_observations_lie_in_unit_range_and_are_the_engineering_ones_rescaled():
    env_b, obs_b = _observations("bounds")
    env_e, obs_e = _observations("engineering")
    # (name, unit, scale, low, high)
    for b, e in zip(env_b.signals(), env_e.signals()):
        assert -1.0 <= b[3] < b[4] <= 1.0
        assert max(abs(b[3]), abs(b[4])) == 1.0
        assert b[2] == pytest.approx(e[2] * max(abs(e[3]), abs(e[4])))
        assert b[1] == f"{max(abs(e[3]), abs(e[4])):g} × {e[1]}"
    k = np.array([max(abs(e[3]), abs(e[4])) for e in env_e.signals()], np.float32)
    assert np.abs(obs_b).max() <= 1.0
    np.testing.assert_allclose(obs_b * k, obs_e, rtol=1e-5, atol=1e-5)
    # O(1): the pressure entry (up to 45 in bar) is below 1 now.
    assert np.abs(obs_e).max() > 10.0 and np.abs(obs_b).max() < 1.0


def test_bounds_scaling_of_the_full_state_is_a_named_error():
    config, _ = _options.build({"observation": "full", "observation_scale": "bounds"}, where="test")
    with pytest.raises(InvalidParamsError, match="observation_scale = bounds"):
        VecEnv(json.dumps(config), 1, 1)
