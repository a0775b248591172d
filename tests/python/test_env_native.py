"""The native layer: GIL released while Rust simulates, errors mapped to the exception tree."""

import json
import sys
import threading
import time

import numpy as np
import pytest

import clutch_env
from clutch_env import _native


def _progress_during(work, rounds: int = 200) -> tuple[int, int]:
    """(rounds of ``work`` during which the main thread ran Python, rounds run).

    A handshake that does not depend on speed: the worker reads the main thread's counter
    right before and right after each call of ``work``; the counter can change in between
    only if the worker gave up the GIL inside the call. The switch interval is raised for
    the test, so that the interpreter never takes the GIL from the worker between the two
    reads; the main thread hands the GIL over with ``time.sleep(0)``. The worker stops after
    the first round with progress (or after ``rounds``), however fast or slow the machine."""
    count = 0
    done = threading.Event()
    result = [0, 0]

    def run():
        for _ in range(rounds):
            before = count
            work()
            after = count
            result[1] += 1
            if after > before:
                result[0] += 1
                break
        done.set()

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    try:
        t = threading.Thread(target=run)
        t.start()
        while not done.is_set():
            count += 1
            time.sleep(0)  # releases the GIL: the worker, if it waits for it, runs
        t.join()
    finally:
        sys.setswitchinterval(interval)
    return result[0], result[1]


def _python_busy() -> None:
    """Pure-Python work: holds the GIL throughout (the control of the handshake)."""
    total = 0
    for k in range(20_000):
        total += k


def test_the_handshake_sees_a_call_that_holds_the_gil():
    # The control: a call that never releases the GIL shows no progress in any round.
    assert _progress_during(_python_busy, rounds=20) == (0, 20)


def test_gil_is_released_while_rust_steps():
    # One long native call, then one batch step: the main thread runs while each is in Rust.
    assert _progress_during(lambda: _native.bench_native("{}", 64, 30))[0] == 1
    env = _native.VecEnv(json.dumps({"threads": 1}), 512)
    actions = np.zeros(512, np.float32)
    assert _progress_during(lambda: env.step(actions))[0] == 1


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
