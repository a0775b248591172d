"""The observation history (:mod:`clutch_env.history`): one rule, the same windows in every
front, episodes never mixed, the terminal observation of an ended episode a window too."""

import gymnasium as gym
import numpy as np
import pytest

import clutch_env
from clutch_env.history import History, HistoryObservation, HistoryVectorObservation, VecHistory

OPTIONS = {"task": "upshift", "action_mode": "residual", "action_repeat": 5}


def test_the_window_rolls_and_restarts_per_env():
    h = History(num_envs=2, obs_dim=1, act_dim=1, length=3)
    h.start(np.array([[1.0], [2.0]]))
    assert h.observations().tolist() == [[1, 0, 1, 0, 1, 0], [2, 0, 2, 0, 2, 0]]
    h.push(np.array([[3.0], [4.0]]), np.array([[0.5], [-0.5]]), started=np.array([False, True]))
    # env 0 appended (obs 3 after action 0.5); env 1 began a new episode at obs 4.
    assert h.observations().tolist() == [[1, 0, 1, 0, 3, 0.5], [4, 0, 4, 0, 4, 0]]
    assert h.peek(0, np.array([5.0]), np.array([0.25])).tolist() == [1, 0, 3, 0.5, 5, 0.25]


def test_bad_lengths_are_named():
    with pytest.raises(clutch_env.InvalidInputError) as e:
        History(1, 1, 1, 0)
    assert e.value.field == "history"
    with pytest.raises(clutch_env.InvalidTypeError):
        History(1, 1, 1, 2.5)


class Reference:
    """The history rule written the plain way: a list per env."""

    def __init__(self, obs, k):
        self.k = k
        self.rows = [[list(o) + [0.0]] * k for o in obs]

    def push(self, obs, actions, started):
        for i, (o, a) in enumerate(zip(obs, actions)):
            self.rows[i] = [list(o) + [0.0]] * self.k if started[i] else self.rows[i][1:] + [list(o) + [float(a[0])]]

    def windows(self):
        return np.array([sum(r, []) for r in self.rows], np.float32)


def test_the_vector_fronts_windows_follow_the_rule_over_episode_ends():
    from clutch_env.sb3 import ClutchVecEnv

    k, n, steps = 4, 3, 400  # long enough that every env ends and restarts an episode
    options = clutch_env.TASKS["ClutchUpshift-v1"]
    sb3_raw, sb3 = ClutchVecEnv(n, seed=0, **options), VecHistory(ClutchVecEnv(n, seed=0, **options), k)
    same = gym.vector.AutoresetMode.SAME_STEP
    vec_raw = clutch_env.ClutchVectorEnv(n, autoreset_mode=same, **options)
    vec = HistoryVectorObservation(clutch_env.ClutchVectorEnv(n, autoreset_mode=same, **options), k)
    assert vec.single_observation_space == sb3.observation_space
    assert sb3.observation_space.shape == (k * 7,)
    ref_sb3, ref_vec = Reference(sb3_raw.reset(), k), Reference(vec_raw.reset(seed=0)[0], k)
    assert np.array_equal(sb3.reset(), ref_sb3.windows())
    assert np.array_equal(vec.reset(seed=0)[0], ref_vec.windows())
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(steps):
        a = rng.uniform(-0.3, 0.3, (n, 1)).astype(np.float32)
        raw, _, dones, raw_infos = sb3_raw.step(a)
        obs, _, dones_h, infos = sb3.step(a)
        assert np.array_equal(dones, dones_h)
        for i in np.flatnonzero(dones):
            ended += 1
            # The ended episode's window: the kept entries and its final observation.
            expected = sum(ref_sb3.rows[i][1:], []) + list(raw_infos[i]["terminal_observation"]) + [float(a[i, 0])]
            assert np.array_equal(infos[i]["terminal_observation"], np.array(expected, np.float32))
        ref_sb3.push(raw, a, dones)
        assert np.array_equal(obs, ref_sb3.windows())
        raw, _, term, trunc, _ = vec_raw.step(a)
        obs, *_ = vec.step(a)
        ref_vec.push(raw, a, term | trunc)
        assert np.array_equal(obs, ref_vec.windows())
    assert ended >= n
    for e in (sb3_raw, sb3, vec_raw, vec):
        e.close()


def test_the_single_env_wrapper_follows_the_rule():
    k = 3
    raw, env = gym.make("ClutchUpshift-v1"), HistoryObservation(gym.make("ClutchUpshift-v1"), k)
    assert env.observation_space.shape == (k * 7,)
    ref = Reference(raw.reset(seed=5)[0][None], k)
    assert np.array_equal(env.reset(seed=5)[0], ref.windows()[0])
    rng = np.random.default_rng(1)
    for _ in range(60):
        a = rng.uniform(-0.3, 0.3, 1).astype(np.float32)
        o, *_ = raw.step(a)
        obs, *_ = env.step(a)
        ref.push(o[None], a[None], [False])
        assert np.array_equal(obs, ref.windows()[0])
    raw.close()
    env.close()


def test_next_step_autoreset_starts_the_window_at_the_reset_observation():
    k, n = 2, 2
    vec = HistoryVectorObservation(clutch_env.ClutchVectorEnv(n, **clutch_env.TASKS["ClutchUpshift-v1"]), k)
    assert vec.env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    vec.reset(seed=1)
    ended_before = np.zeros(n, bool)
    for _ in range(400):
        obs, _, term, trunc, _ = vec.step(np.zeros((n, 1), np.float32))
        for i in np.flatnonzero(ended_before):
            w = obs[i].reshape(k, 7)
            assert (w == w[0]).all() and w[0, 0] == 0.0  # the new episode's t = 0
        ended_before = term | trunc
    vec.close()


def test_an_action_past_the_box_is_recorded_as_the_env_applies_it():
    k = 2
    env = HistoryObservation(gym.make("ClutchUpshift-v2"), k)
    vec = HistoryVectorObservation(clutch_env.ClutchVectorEnv(2, **clutch_env.TASKS["ClutchUpshift-v2"]), k)
    env.reset(seed=0)
    vec.reset(seed=0)
    obs, *_ = env.step(np.array([1e6], np.float32))
    vobs, *_ = vec.step(np.array([[-50.0], [3.0]], np.float32))
    assert obs.reshape(k, -1)[-1, -1] == 10.0
    assert list(vobs.reshape(2, k, -1)[:, -1, -1]) == [-10.0, 3.0]
    assert env.observation_space.contains(obs) and vec.observation_space.contains(vobs)
    env.close(), vec.close()
