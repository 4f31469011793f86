"""95% confidence intervals with Student's t.

The pipeline reports ``mean +- t_{0.975, n-1} * s / sqrt(n)`` (``s`` the sample
standard deviation): over test episodes in ``sb3-mqf evaluate`` and over seeds
in ``plot`` and ``report``. With few seeds (the paper has 3 to 10 runs) the
t quantile matters: 12.71 for 2 runs, 4.30 for 3, against the normal 1.96.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["mean_ci"]


def mean_ci(values: Sequence[float] | np.ndarray, confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean and half-width of the t confidence interval of ``values``.

    :return: ``(mean, half_width, n)``; the half-width is NaN for fewer than 2 values
    """
    from scipy import stats  # here, not at the top: importing it takes about a second

    x = np.asarray(values, dtype=np.float64).ravel()
    n = int(x.size)
    if n == 0:
        return math.nan, math.nan, 0
    mean = float(x.mean())
    if n < 2:
        return mean, math.nan, n
    quantile = float(stats.t.ppf(0.5 + confidence / 2, n - 1))
    return mean, quantile * float(x.std(ddof=1)) / math.sqrt(n), n
