"""The native layer: GIL released while Rust simulates, errors mapped to the exception tree."""

import json
import threading
import time

import numpy as np
import pytest

import clutch_env
from clutch_env import _native


def _progress_while(work) -> int:
    """Iterations the main thread makes while ``work`` runs in another thread."""
    done = threading.Event()

    def run():
        work()
        done.set()

    t = threading.Thread(target=run)
    t.start()
    time.sleep(0.005)
    count = 0
    while not done.is_set():
        count += 1
    t.join()
    return count


def test_gil_is_released_while_rust_steps():
    # One long native call: with the GIL held the main thread could not count at all.
    assert _progress_while(lambda: _native.bench_native("{}", 64, 300)) > 10_000
    env = _native.VecEnv(json.dumps({"threads": 1}), 512)
    actions = np.zeros(512, np.float32)
    assert _progress_while(lambda: [env.step(actions) for _ in range(3)]) > 10_000


def test_exception_tree():
    assert issubclass(clutch_env.InvalidParamsError, ValueError)
    assert issubclass(clutch_env.InvalidInputError, ValueError)
    assert issubclass(clutch_env.ParseError, ValueError)
    assert issubclass(clutch_env.InvalidTypeError, TypeError)
    assert issubclass(clutch_env.ClutchIOError, OSError)
    assert issubclass(clutch_env.InternalError, RuntimeError)
    for cls in (clutch_env.InvalidParamsError, clutch_env.ClutchIOError, clutch_env.InternalError):
        assert issubclass(cls, clutch_env.ClutchEnvError)
    with pytest.raises(clutch_env.InvalidInputError) as info:
        _native.VecEnv("{}", 2).step(np.zeros(3, np.float32))
    assert info.value.field == "actions"
    with pytest.raises(clutch_env.InvalidTypeError) as info:
        _native.VecEnv('{"lock": {"hold_time": true}}', 1)
    assert info.value.field == "lock.hold_time"


def test_native_batch_is_bit_identical_across_thread_counts():
    outs = []
    for threads in (1, 2):
        env = _native.VecEnv(json.dumps({"threads": threads, "randomization": json.loads(_native.nominal_randomization_json())}), 40, 3)
        env.reset(9)
        for _ in range(50):
            obs, *_ = env.step(np.full(40, -0.5, np.float32))
        outs.append(obs)
    assert np.array_equal(*outs)


def test_sync_vectorization_mode_works_too():
    import gymnasium as gym

    env = gym.make_vec("ClutchEngagementPaper-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, 6)
    env.step(np.zeros((2, 1), np.float32))
    env.close()
