"""Statistics for comparing controllers: intervals a controls engineer can check.

- :func:`mean_ci`: mean with a Student-t 95 % confidence interval, for a handful of training
  seeds (each seed one independent run);
- :func:`bootstrap_ci`: percentile bootstrap interval of a statistic over plants;
- :func:`paired_difference`: the mean difference of two policies evaluated on the *same*
  plants, with a paired bootstrap interval (resampling plants, both policies together), so
  that plant-to-plant spread, which both share, does not hide a real difference.

Every resampling draws from ``numpy.random.default_rng(seed)``: the same inputs and seed give
the same interval, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from . import _options

#: Two-sided 97.5 % quantiles of Student's t for 1..30 degrees of freedom (then the normal).
_T975 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)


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
    if dof < 1:
        raise _options.invalid_input("dof", f"{dof} must be at least 1")
    return _T975[dof - 1] if dof <= len(_T975) else 1.959964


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
    """Percentile bootstrap 95 % interval of ``statistic`` over ``values`` (e.g. plants)."""
    x = _values(values, "values", 2)
    resamples = _options.check_count(resamples, "resamples", 100, 1_000_000)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(resamples, x.size))
    stats = np.array([statistic(x[row]) for row in idx]) if statistic is not np.mean else x[idx].mean(axis=1)
    low, high = np.quantile(stats, [0.025, 0.975])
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
