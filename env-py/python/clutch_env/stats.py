"""Statistics for comparing controllers: intervals a controls engineer can check.

- :func:`mean_ci`: mean with a Student-t 95 % confidence interval, for a handful of training
  seeds (each seed one independent run);
- :func:`bootstrap_ci`: bootstrap (BCa) interval of a statistic over plants;
- :func:`paired_difference`: the mean difference of two policies evaluated on the *same*
  plants, with a paired bootstrap interval (resampling plants, both policies together), so
  that plant-to-plant spread, which both share, does not hide a real difference;
- :func:`headroom_closed`: the share of the achievable improvement over a base that a policy
  reaches, ``(J_base − J_policy) / (J_base − J_oracle)`` of the mean costs, with a paired
  bootstrap interval (the three costs of a plant resampled together).

The quantiles and the bootstrap are SciPy's (``scipy.stats.t``, ``scipy.stats.bootstrap``,
BCa intervals); every resampling draws from ``numpy.random.default_rng(seed)``, so the same
inputs and seed give the same interval, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from . import _options

@dataclass(frozen=True)
class Interval:
    """An estimate with its 95 % interval."""

    estimate: float
    low: float
    high: float
    n: int

    def __str__(self) -> str:
        return f"{self.estimate:.4g} [{self.low:.4g}, {self.high:.4g}]"

    def excludes_zero(self) -> bool:
        """Whether the interval lies entirely on one side of zero."""
        return self.low > 0 or self.high < 0


def _values(values: Sequence[float], name: str, minimum: int) -> np.ndarray:
    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size < minimum:
        raise _options.invalid_input(name, f"has {x.size} values: at least {minimum} are needed")
    if not np.isfinite(x).all():
        k = int(np.flatnonzero(~np.isfinite(x))[0])
        raise _options.invalid_input(name, f"entry {k} is {x[k]}: every value must be finite")
    return x


def t_quantile(dof: int) -> float:
    """The two-sided 95 % quantile of Student's t with ``dof`` degrees of freedom."""
    from scipy.stats import t

    if dof < 1:
        raise _options.invalid_input("dof", f"{dof} must be at least 1")
    return float(t.ppf(0.975, dof))


def mean_ci(values: Sequence[float]) -> Interval:
    """Mean with a Student-t 95 % interval (independent runs, e.g. training seeds)."""
    x = _values(values, "values", 2)
    half = t_quantile(x.size - 1) * float(np.std(x, ddof=1)) / math.sqrt(x.size)
    m = float(np.mean(x))
    return Interval(m, m - half, m + half, x.size)


def bootstrap_ci(
    values: Sequence[float],
    statistic: Callable[[np.ndarray], float] = np.mean,
    *,
    resamples: int = 10_000,
    seed: int = 0,
) -> Interval:
    """Bootstrap (BCa) 95 % interval of ``statistic`` over ``values`` (e.g. plants)."""
    from scipy.stats import bootstrap

    x = _values(values, "values", 2)
    resamples = _options.check_count(resamples, "resamples", 100, 1_000_000)
    if np.ptp(x) == 0.0:
        # Every resample is the same: the interval is the point.
        v = float(statistic(x))
        return Interval(v, v, v, x.size)
    vectorised = np.mean if statistic is np.mean else (
        lambda sample, axis=-1: np.apply_along_axis(statistic, axis, sample)
    )
    res = bootstrap((x,), vectorised, n_resamples=resamples, confidence_level=0.95,
                    method="BCa", random_state=np.random.default_rng(seed))
    low, high = res.confidence_interval
    return Interval(float(statistic(x)), float(low), float(high), x.size)


def paired_difference(
    a: Sequence[float], b: Sequence[float], *, resamples: int = 10_000, seed: int = 0
) -> Interval:
    """Mean of ``a − b`` over the same plants, with a paired bootstrap 95 % interval."""
    x = _values(a, "a", 2)
    y = _values(b, "b", 2)
    if x.size != y.size:
        raise _options.invalid_input("b", f"has {y.size} values, a has {x.size}: pairs are per plant")
    return bootstrap_ci(x - y, resamples=resamples, seed=seed)


def headroom_closed(
    base: Sequence[float], policy: Sequence[float], oracle: Sequence[float], *, resamples: int = 10_000, seed: int = 0
) -> Interval:
    """``(mean(base) − mean(policy)) / (mean(base) − mean(oracle))`` over the same plants, with a
    paired bootstrap (BCa) 95 % interval: 1 = the policy reaches the oracle's bound, 0 = the
    base's cost, negative = worse than the base. ``InvalidInputError`` when the oracle does not
    improve on the base (no headroom to close) or the lists differ in length."""
    from scipy.stats import bootstrap

    b, p, o = (_values(v, name, 2) for v, name in ((base, "base"), (policy, "policy"), (oracle, "oracle")))
    if not b.size == p.size == o.size:
        raise _options.invalid_input("policy", f"{b.size}, {p.size} and {o.size} values: pairs are per plant")
    if not np.mean(b) - np.mean(o) > 0.0:
        raise _options.invalid_input("oracle", f"mean {np.mean(o):.6g} is not below the base's {np.mean(b):.6g}: no headroom")
    resamples = _options.check_count(resamples, "resamples", 100, 1_000_000)

    def ratio(b: np.ndarray, p: np.ndarray, o: np.ndarray, axis: int = -1) -> np.ndarray:
        gap = np.mean(b, axis=axis) - np.mean(o, axis=axis)
        # A resample without headroom has no ratio; it counts as "no progress" (0).
        safe = np.where(gap > 0, gap, np.inf)
        return (np.mean(b, axis=axis) - np.mean(p, axis=axis)) / safe

    estimate = float(ratio(b, p, o))
    if np.array_equal(b, p):
        return Interval(0.0, 0.0, 0.0, b.size)  # the base itself
    if np.ptp(b - p) == 0.0 and np.ptp(b - o) == 0.0:
        return Interval(estimate, estimate, estimate, b.size)
    res = bootstrap((b, p, o), ratio, paired=True, vectorized=True, n_resamples=resamples,
                    confidence_level=0.95, method="BCa", random_state=np.random.default_rng(seed))
    low, high = res.confidence_interval
    return Interval(estimate, float(low), float(high), b.size)
