"""95% confidence intervals with Student's t, without SciPy.

The pipeline reports ``mean +- t_{0.975, n-1} * s / sqrt(n)`` (``s`` the sample
standard deviation): over test episodes in ``sb3-mqf evaluate`` and over seeds
in ``plot`` and ``report``. With few seeds (the paper has 3 to 10 runs) the
t quantile matters: 12.71 for 2 runs, 4.30 for 3, against the normal 1.96.
SciPy is not a dependency, so the quantile is computed here from the t
density by numerical integration and bisection (accurate to about 1e-6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

__all__ = ["mean_ci", "t_quantile"]


def _t_pdf(x: np.ndarray, df: int) -> np.ndarray:
    log_norm = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(df * math.pi)
    return np.exp(log_norm - (df + 1) / 2 * np.log1p(x * x / df))


def _t_cdf_above_zero(x: float, df: int) -> float:
    """``P(0 < T < x)`` by composite Simpson's rule."""
    n = 4000
    grid = np.linspace(0.0, x, n + 1)
    weights = np.ones(n + 1)
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    return float((x / n) / 3.0 * np.dot(weights, _t_pdf(grid, df)))


@lru_cache(maxsize=256)
def t_quantile(p: float, df: int) -> float:
    """The ``p`` quantile of Student's t with ``df`` degrees of freedom, for ``0.5 <= p < 1``.

    :raises ValueError: for ``df < 1`` or ``p`` outside ``[0.5, 1)``
    """
    if df < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {df}")
    if not 0.5 <= p < 1.0:
        raise ValueError(f"p must be in [0.5, 1), got {p}")
    target = p - 0.5
    lo, hi = 0.0, 1.0
    while _t_cdf_above_zero(hi, df) < target:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _t_cdf_above_zero(mid, df) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def mean_ci(values: Sequence[float] | np.ndarray, confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean and half-width of the t confidence interval of ``values``.

    :return: ``(mean, half_width, n)``; the half-width is NaN for fewer than 2 values
    """
    x = np.asarray(values, dtype=np.float64).ravel()
    n = int(x.size)
    if n == 0:
        return math.nan, math.nan, 0
    mean = float(x.mean())
    if n < 2:
        return mean, math.nan, n
    half = t_quantile(0.5 + confidence / 2, n - 1) * float(x.std(ddof=1)) / math.sqrt(n)
    return mean, half, n
