"""Intervals of `clutch_env.stats` against hand-computable cases."""

from __future__ import annotations

import numpy as np
import pytest

from clutch_env import stats


def test_mean_ci_is_students_t():
    ci = stats.mean_ci([1.0, 2.0, 3.0])
    # mean 2, s = 1, t(2) = 4.303: half-width 4.303 / sqrt(3).
    assert ci.estimate == 2.0
    assert ci.high - ci.estimate == pytest.approx(4.303 / np.sqrt(3), rel=1e-4)
    assert ci.n == 3
    assert stats.mean_ci([1.0, 1.1, 0.9]).excludes_zero()
    assert not stats.mean_ci([-1.0, 1.0, 0.5]).excludes_zero()


def test_t_quantiles():
    assert stats.t_quantile(1) == pytest.approx(12.706, abs=1e-3)
    assert stats.t_quantile(30) == pytest.approx(2.042, abs=1e-3)
    assert stats.t_quantile(1000) == pytest.approx(1.962, abs=1e-3)


def test_bootstrap_is_reproducible_and_covers_the_mean():
    rng = np.random.default_rng(1)
    x = rng.normal(5.0, 1.0, 400)
    a = stats.bootstrap_ci(x, seed=3)
    b = stats.bootstrap_ci(x, seed=3)
    assert a == b
    # The bootstrap interval of a mean is close to ±1.96 σ/√n.
    assert a.high - a.low == pytest.approx(2 * 1.96 / np.sqrt(400), rel=0.15)
    assert a.low < 5.0 < a.high
    median = stats.bootstrap_ci(x, np.median, resamples=500, seed=3)
    assert median.low < median.estimate < median.high


def test_paired_difference_sees_through_shared_spread():
    rng = np.random.default_rng(2)
    plants = rng.normal(0.0, 10.0, 100)  # plant-to-plant spread shared by both policies
    a = plants + 1.0 + rng.normal(0, 0.1, 100)
    b = plants + rng.normal(0, 0.1, 100)
    d = stats.paired_difference(a, b)
    assert d.excludes_zero() and d.low > 0.9 and d.high < 1.1
    # Unpaired, the spread hides it.
    assert stats.bootstrap_ci(a).low < stats.bootstrap_ci(b).high


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="values: has 1 values"):
        stats.mean_ci([1.0])
    with pytest.raises(ValueError, match="entry 1 is nan"):
        stats.mean_ci([1.0, float("nan")])
    with pytest.raises(ValueError, match="pairs are per plant"):
        stats.paired_difference([1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="resamples"):
        stats.bootstrap_ci([1.0, 2.0], resamples=5)


def test_headroom_closed_is_the_share_of_the_oracle_improvement_with_a_paired_interval():
    import clutch_env

    base = [2.0, 3.0, 2.5, 4.0, 3.5]
    oracle = [b - 1.0 for b in base]
    half = [b - 0.5 + d for b, d in zip(base, (0.05, -0.05, 0.02, -0.02, 0.0))]
    closed = stats.headroom_closed(base, half, oracle, seed=0)
    assert closed.estimate == pytest.approx(0.5)
    assert closed.low < 0.5 < closed.high and closed.high - closed.low < 0.2
    assert stats.headroom_closed(base, base, oracle).estimate == 0.0
    assert stats.headroom_closed(base, oracle, oracle).estimate == pytest.approx(1.0)
    worse = [b + 1.0 for b in base]
    assert stats.headroom_closed(base, worse, oracle).estimate == pytest.approx(-1.0)
    with pytest.raises(clutch_env.InvalidInputError) as e:
        stats.headroom_closed(base, half, base)
    assert e.value.field == "oracle"
    with pytest.raises(clutch_env.InvalidInputError):
        stats.headroom_closed(base, half[:3], oracle)
