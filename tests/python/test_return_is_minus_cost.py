"""Σr = −J on recorded episodes of every registered id: the reward spreads the engagement cost
over the episode without changing its total (issue 33: whatever the credit assignment, an
episode's return is exactly minus its cost)."""

import json

import numpy as np
import pytest

import clutch_env
from clutch_env import _options
from clutch_env._native import VecEnv


@pytest.mark.parametrize("env_id", list(clutch_env.TASKS))
def test_the_return_of_each_episode_is_minus_its_cost(env_id):
    n = 3
    config, _ = _options.build(clutch_env.TASKS[env_id], where="test")
    env = VecEnv(json.dumps(config), n, 3)
    env.reset(3)
    rng = np.random.default_rng(0)
    sums, done = np.zeros(n), np.zeros(n, bool)
    for _ in range(5000):
        actions = rng.uniform(-0.2, 0.2, n).astype(np.float32)
        _, rewards, term, trunc, info = env.step(actions)  # float64 rewards
        sums += np.where(done, 0.0, rewards)
        for i in np.flatnonzero((term | trunc) & ~done):
            cost = info["summary"]["cost"][i]
            # 1e-9 relative: the sum of a few hundred rounded increments.
            assert sums[i] == pytest.approx(-cost, rel=1e-9), (sums[i], cost)
            done[i] = True
        if done.all():
            break
    assert done.all()
