"""The conventions of the ecosystem (issue #14): ``is_success``, Monitor records, baselines
that refuse normalised observations, option errors, pickling and worker processes."""

import copy
import pickle
import subprocess
import sys
import textwrap
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AsyncVectorEnv, AutoresetMode
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

import clutch_env
from clutch_env.baselines import Backstepping
from clutch_env.sb3 import ClutchVecEnv

FAST = {"time_limit": 0.8, "lock": {"hold_time": 0.01, "settle_time": 0.02}}


def _run_to_end(env, action=-1.0):
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, info = env.step(np.array([action], np.float32))
        if terminated or truncated:
            return info


# -- is_success --------------------------------------------------------------------------
def test_final_info_has_is_success_in_every_front():
    info = _run_to_end(gym.make(clutch_env.PAPER_ENV_ID, **FAST))
    assert info["is_success"] is info["success"] is True
    vec = clutch_env.ClutchVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP, **FAST)
    vec.reset(seed=0)
    while True:
        _, _, te, tr, infos = vec.step(np.full((2, 1), -1.0, np.float32))
        if (te | tr).any():
            final = infos["final_info"]
            assert np.array_equal(final["is_success"], final["success"])
            assert np.array_equal(final["_is_success"], te | tr)
            break
    sb3 = ClutchVecEnv(2, seed=0, **FAST)
    sb3.reset()
    while True:
        _, _, done, infos = sb3.step(np.full((2, 1), -1.0, np.float32))
        if done.any():
            assert all(infos[i]["is_success"] == infos[i]["success"] for i in np.flatnonzero(done))
            break


# -- SB3: Monitor records, evaluate_policy, baselines and normalisation ----------------
def test_evaluate_policy_on_a_bare_clutch_vec_env_does_not_warn():
    venv = ClutchVecEnv(4, seed=0)
    assert venv.env_is_wrapped(Monitor) == [True] * 4
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 4
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mean, _ = evaluate_policy(Backstepping(venv), venv, n_eval_episodes=4)
    # The return is −J: the nominal engagement's cost of the README's table (clutch-sim compare).
    assert mean == pytest.approx(-4.92, abs=0.01)


def test_baselines_refuse_normalised_observations():
    with pytest.raises(clutch_env.InvalidInputError, match="VecNormalize changes the observations"):
        Backstepping(VecNormalize(ClutchVecEnv(4)))
    with pytest.raises(clutch_env.InvalidInputError, match="NormalizeObservation"):
        Backstepping(gym.wrappers.NormalizeObservation(gym.make(clutch_env.PAPER_ENV_ID)))
    # Normalising rewards only leaves the observations alone.
    Backstepping(VecNormalize(ClutchVecEnv(2), norm_obs=False))


# -- option errors -------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["sync", "async"])
@pytest.mark.parametrize("name, value", [("autoreset_mode", AutoresetMode.SAME_STEP), ("seed", 3)])
def test_vector_options_in_every_vectorization_mode(mode, name, value):
    with pytest.raises(Exception) as e:
        gym.make_vec(clutch_env.ENV_ID, num_envs=2, vectorization_mode=mode, **{name: value})
    message = str(e.value)
    valid = message.split("(its options: ")[1].split(")")[0].split(", ")
    assert name not in valid and "action_mode" in valid
    assert ("vector_kwargs" in message) if name == "autoreset_mode" else ("reset(seed=" in message)
    if name == "autoreset_mode":  # the way it works in these modes
        vec = gym.make_vec(clutch_env.ENV_ID, 2, vectorization_mode=mode, vector_kwargs={name: value})
        assert vec.metadata["autoreset_mode"] == value
        vec.close()


def test_every_front_lists_only_its_own_arguments():
    with pytest.raises(TypeError) as e:
        clutch_env.ClutchVectorEnv(2, seed=1)
    assert "seed" not in e.value.args[0].split("(its options: ")[1]
    assert "autoreset_mode" in e.value.args[0].split("(its options: ")[1]
    with pytest.raises(TypeError) as e:
        ClutchVecEnv(2, autoreset_mode="same_step")
    listed = e.value.args[0].split("(its options: ")[1]
    assert "autoreset_mode" not in listed and "seed" in listed


# -- pickling, copies and worker processes -----------------------------------------------
@pytest.mark.parametrize("copier", [copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))],
                         ids=["deepcopy", "pickle"])
def test_envs_copy(copier):
    env = gym.make(clutch_env.ENV_ID, **FAST)
    env.reset(seed=1)
    env.step(np.zeros(1, np.float32))
    twin = copier(env)
    assert twin.unwrapped.config == env.unwrapped.config
    assert np.array_equal(twin.reset(seed=5)[0], env.reset(seed=5)[0])
    a = np.array([0.3], np.float32)
    assert np.array_equal(twin.step(a)[0], env.step(a)[0])
    for vec in (clutch_env.ClutchVectorEnv(3, **FAST), ClutchVecEnv(3, seed=2, **FAST)):
        twin = copier(vec)
        assert twin.num_envs == 3 and twin.config == vec.config


def test_unpickled_env_mid_episode_steps_or_asks_for_a_reset():
    env = clutch_env.ClutchEnv(**FAST)
    env.reset(seed=3)
    for _ in range(5):
        env.step(np.zeros(1, np.float32))
    twin = pickle.loads(pickle.dumps(env))
    from clutch_env import _pickle

    if _pickle.SNAPSHOTS:  # the episode carries over exactly
        a = np.array([0.1], np.float32)
        assert np.array_equal(twin.step(a)[0], env.step(a)[0])
    else:
        with pytest.raises(gym.error.ResetNeeded):
            twin.step(np.zeros(1, np.float32))


@pytest.mark.parametrize("context", ["spawn", "forkserver"])
def test_async_vector_env_in_worker_processes(context):
    vec = gym.make_vec(clutch_env.ENV_ID, num_envs=2, vectorization_mode="async",
                       vector_kwargs={"context": context})
    local = gym.make_vec(clutch_env.ENV_ID, num_envs=2, vectorization_mode="sync")
    try:
        assert isinstance(vec, AsyncVectorEnv)
        assert np.array_equal(vec.reset(seed=0)[0], local.reset(seed=0)[0])
        a = np.zeros((2, 1), np.float32)
        for _ in range(3):
            assert np.array_equal(vec.step(a)[0], local.step(a)[0])
    finally:
        vec.close()
        local.close()


@pytest.mark.parametrize("start_method", ["forkserver", "spawn"])
def test_subproc_vec_env_steps(start_method):
    venv = SubprocVecEnv([lambda i=i: clutch_env.ClutchEnv(env_index=i, **FAST) for i in range(2)],
                         start_method=start_method)
    try:
        venv.seed(0)
        obs = venv.reset()
        assert obs.shape == (2, 6)
        for _ in range(5):
            obs, _, _, _ = venv.step(np.zeros((2, 1), np.float32))
        assert np.isfinite(obs).all()
    finally:
        venv.close()


def test_make_vec_env_by_id_in_forkserver_workers():
    # The id reaches the workers: the forkserver imports clutch_env before it forks them.
    venv = make_vec_env(clutch_env.ENV_ID, n_envs=2, vec_env_cls=SubprocVecEnv,
                        vec_env_kwargs={"start_method": "forkserver"})
    try:
        venv.reset()
        venv.step(np.zeros((2, 1), np.float32))
    finally:
        venv.close()


def test_task_ids_register_where_they_are_unpickled():
    # A fresh interpreter that never imported clutch_env: unpickling the id registers the tasks.
    assert isinstance(clutch_env.ENV_ID, clutch_env.TaskId) and clutch_env.ENV_ID == "ClutchEngagement-v1"
    assert all(isinstance(t, clutch_env.TaskId) for t in clutch_env.TASKS)
    code = ("import pickle, sys, gymnasium as gym; env_id = pickle.loads(sys.stdin.buffer.read()); "
            "print(type(env_id).__name__, gym.spec(env_id).entry_point)")
    out = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(clutch_env.ENV_ID),
                         capture_output=True, timeout=120)
    assert out.returncode == 0, out.stderr.decode()
    assert out.stdout.decode().split() == ["TaskId", "clutch_env.env:ClutchEnv"]


def test_make_vec_env_by_task_id_in_spawned_workers():
    # A parent that is not a script importing clutch_env (pytest here, a notebook for a user):
    # spawned workers learn the id from clutch_env.ENV_ID itself.
    venv = make_vec_env(clutch_env.ENV_ID, n_envs=2, vec_env_cls=SubprocVecEnv,
                        vec_env_kwargs={"start_method": "spawn"})
    try:
        venv.reset()
        obs = venv.step(np.zeros((2, 1), np.float32))[0]
        assert obs.shape == (2, 6) and np.isfinite(obs).all()
    finally:
        venv.close()


@pytest.mark.parametrize("start_method", ["forkserver", "spawn"])
def test_make_vec_env_by_id_from_a_script(tmp_path, start_method):
    script = tmp_path / "train.py"
    script.write_text(textwrap.dedent(f"""
        import numpy as np
        import clutch_env
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import SubprocVecEnv

        if __name__ == "__main__":
            venv = make_vec_env("{clutch_env.ENV_ID}", n_envs=2, vec_env_cls=SubprocVecEnv,
                                vec_env_kwargs={{"start_method": "{start_method}"}})
            venv.reset()
            print(venv.step(np.zeros((2, 1), np.float32))[0].shape)
            venv.close()
        """))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(2, 6)"


# -- registered tasks ------------------------------------------------------------------------
def test_registered_tasks_and_their_options():
    assert clutch_env.ENV_ID == "ClutchEngagement-v1"
    for env_id, options in clutch_env.TASKS.items():
        env = gym.make(env_id)
        for name, value in options.items():
            expected = {"nominal": clutch_env.nominal_randomization(),
                        "task": clutch_env.task_randomization(options.get("task", "engagement"))}.get(value, value) \
                if isinstance(value, str) else value
            assert env.unwrapped.config[name] == expected, (env_id, name)
        env.close()
    paper = gym.make(clutch_env.PAPER_ENV_ID).unwrapped.config
    defaults = clutch_env.default_options()
    assert paper["control_period"] == defaults["control_period"] == 1e-3
    assert paper["action_repeat"] == 1 and paper["action_mode"] == "direct"
    # The vehicle tasks carry their presets: a launch starts at rest, at idle.
    launch = gym.make("ClutchLaunch-v0").unwrapped.config
    assert launch["task"] == "launch" and launch["time_limit"] == 3.5
    assert launch["randomization"] != clutch_env.nominal_randomization()
    # The former default id still runs, as the paper-faithful task.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert gym.make("ClutchEngagement-v0").unwrapped.config == paper


def test_default_task_engages_under_gaussian_exploration():
    """The issue's first attempt: a fresh policy's exploration (std 1) on the default id
    must engage, not time out every episode (it did, 0 %). 24 episodes on the nominal
    randomisation (oil at −20…100 °C, worn and glazed linings): most engage."""
    vec = gym.make_vec(clutch_env.ENV_ID, num_envs=8, vectorization_mode="vector_entry_point",
                       autoreset_mode=AutoresetMode.SAME_STEP)
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    outcomes = []
    while len(outcomes) < 24:
        a = np.clip(rng.normal(0.0, 1.0, (8, 1)), -1, 1).astype(np.float32)
        _, _, _, _, info = vec.step(a)
        if "final_info" in info:
            outcomes += list(info["final_info"]["is_success"][info["_final_info"]])
    assert np.mean(outcomes) >= 0.8
