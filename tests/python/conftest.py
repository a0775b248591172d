"""Shared settings of the Python tests: headless matplotlib, small fast configurations."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

#: Short episodes that end both ways (success and truncation) within a few hundred steps, with
#: randomised plants and sensor noise so that every random stream is exercised.
SHORT = {
    "time_limit": 0.4,
    "lock": {"hold_time": 0.01, "settle_time": 0.02},
    "randomization": "nominal",
    "sensors": {"position_noise": 1e-5, "speed_noise": 0.5, "delay": 2},
}


@pytest.fixture
def short_options():
    return dict(SHORT)


def engaging_actions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Mostly dumping currents (the clutch closes), some noise: a mix of episode ends."""
    return np.clip(rng.normal(-0.7, 0.6, size=(n, 1)), -1, 1).astype(np.float32)


def assert_same(a, b, path="") -> None:
    """Exact, recursive equality of step outputs and infos (dtype and shape included)."""
    if isinstance(a, dict):
        assert isinstance(b, dict), path
        assert set(a) == set(b), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (tuple, list)):
        assert type(a) is type(b) and len(a) == len(b), f"{path}: {type(b)}"
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{k}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), f"{path}: {type(b)}"
        assert a.dtype == b.dtype and a.shape == b.shape, f"{path}: {a.dtype}{a.shape} != {b.dtype}{b.shape}"
        if a.dtype == object:
            for k, (x, y) in enumerate(zip(a, b)):
                assert_same(x, y, f"{path}[{k}]")
        else:
            assert np.array_equal(a, b), f"{path}: {a} != {b}"
    else:
        assert type(a) is type(b) and a == b, f"{path}: {a!r} != {b!r}"
