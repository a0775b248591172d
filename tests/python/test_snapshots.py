"""Native snapshots through Python: a pickled env continues bit for bit mid-episode."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import clutch_env
from clutch_env.sb3 import ClutchVecEnv


@pytest.mark.parametrize("mode", ["direct", "residual"])
def test_pickled_vector_env_continues_mid_episode(mode):
    env = clutch_env.ClutchVectorEnv(3, action_mode=mode, randomization="nominal")
    env.reset(seed=1)
    for _ in range(20):
        env.step(np.zeros((3, 1), np.float32))
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        a = np.full((3, 1), 0.3, np.float32)
        ref = copy.deepcopy(env)
        for _ in range(30):
            o1, r1, *_ = ref.step(a)
            o2, r2, *_ = clone.step(a)
            np.testing.assert_array_equal(o1, o2)
            np.testing.assert_array_equal(r1, r2)


def test_sb3_env_pickles_mid_episode():
    env = ClutchVecEnv(2, seed=3)
    env.reset()
    for _ in range(5):
        env.step(np.zeros((2, 1), np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = np.full((2, 1), -0.2, np.float32)
    for _ in range(10):
        np.testing.assert_array_equal(env.step(a)[0], clone.step(a)[0])


def test_restore_refuses_a_snapshot_of_other_options_and_changes_nothing():
    env = clutch_env.ClutchVectorEnv(2)
    env.reset(seed=0)
    env.step(np.zeros((2, 1), np.float32))
    snap = env._batch.snapshot_json()
    bad = snap.replace('"time_limit":1.5', '"time_limit":1.25')
    assert bad != snap
    with pytest.raises(ValueError, match="snapshot.config"):
        env._batch.restore_json(bad)
    assert env._batch.snapshot_json() == snap
    with pytest.raises(ValueError):
        env._batch.restore_json("{not json")


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda s: s["batch"]["states"][1].update(omega_e=1e308), "snapshot.states[1].omega_e"),
        (lambda s: s["batch"]["states"][0].update(x_v=0.05), "snapshot.states[0].x_v"),
        (lambda s: s["batch"]["states"][0].update(temp_surface=-500.0), "snapshot.states[0].temp_surface"),
        (lambda s: s["slots"][1]["state"].update(length=2**64 - 1), "snapshot.env[1].length"),
        (lambda s: s["slots"][0]["state"]["metrics"].update(period=0.0), "snapshot.env[0].metrics.period"),
    ],
)
def test_restore_refuses_an_absurd_state_naming_the_field(edit, field):
    import json

    env = clutch_env.ClutchVectorEnv(2)
    env.reset(seed=0)
    env.step(np.zeros((2, 1), np.float32))
    snap = env._batch.snapshot_json()
    bad = json.loads(snap)
    edit(bad)
    with pytest.raises(clutch_env.InvalidInputError, match=field.replace("[", r"\[").replace("]", r"\]")):
        env._batch.restore_json(json.dumps(bad))
    assert env._batch.snapshot_json() == snap
