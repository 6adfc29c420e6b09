"""Statistics for the paper's tables: mean ± std and the one-sided Welch t-test."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class Summary:
    mean: float
    std: float
    n: int

    def fmt(self, digits: int = 1) -> str:
        if self.n == 0 or math.isnan(self.mean):
            return "–"
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f}"


def summarise(values) -> Summary:
    """Mean and sample standard deviation (ddof=1; 0 for a single value) of the finite values."""
    a = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if len(a) == 0:
        return Summary(math.nan, math.nan, 0)
    return Summary(float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else 0.0, len(a))


def welch_greater(a, b) -> float:
    """One-sided Welch t-test p-value for mean(a) > mean(b) (unequal variances).

    Returns NaN when either sample has fewer than two values or both have zero
    variance (the test is undefined).
    """
    a = np.asarray([v for v in a if v is not None and math.isfinite(v)], dtype=float)
    b = np.asarray([v for v in b if v is not None and math.isfinite(v)], dtype=float)
    if len(a) < 2 or len(b) < 2 or (a.var() == 0 and b.var() == 0):
        return math.nan
    return float(stats.ttest_ind(a, b, equal_var=False, alternative="greater").pvalue)


def fmt_p(p: float) -> str:
    if p is None or math.isnan(p):
        return "n/a"
    return f"{p:.3g}" if p >= 1e-3 else f"{p:.2e}"


def paired_greater(a, b) -> float:
    """One-sided paired t-test p-value for mean(a - b) > 0 (a[i] and b[i] measured in the same condition).

    NaN with fewer than two pairs or when every difference is the same.
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d = d[np.isfinite(d)]
    if len(d) < 2 or d.std() == 0:
        return math.nan
    return float(stats.ttest_1samp(d, 0.0, alternative="greater").pvalue)
