"""The study's statistics, computed with SciPy: Wilson intervals, the paired Wilcoxon test on
per-participant success counts, Shapiro-Wilk on the paired differences, and Cohen's d_z with a
confidence interval from the noncentral t distribution.

Success counts are small integers with ties and zeros, where SciPy's choices matter (``zero_method``
decides what a participant with equal counts contributes; ``method`` whether the p-value is exact or
normal-approximated): every result records the options used and the SciPy version.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy
from scipy import optimize, stats

from console.errors import UserError


@dataclass(frozen=True)
class Rate:
    """``successes`` of ``trials`` with a Wilson score interval (proportions in [0, 1])."""

    successes: int
    trials: int
    rate: float  # nan when trials == 0
    ci_low: float
    ci_high: float
    confidence: float = 0.95

    def text(self) -> str:
        return f"{self.successes}/{self.trials}"


def wilson(successes: int, trials: int, confidence: float = 0.95) -> Rate:
    """Wilson interval via ``scipy.stats.binomtest(...).proportion_ci(method="wilson")``."""
    if trials < 0 or not 0 <= successes <= max(trials, 0):
        raise UserError(f"cannot rate {successes} successes in {trials} trials")
    if trials == 0:
        return Rate(0, 0, math.nan, math.nan, math.nan, confidence)
    ci = stats.binomtest(successes, trials).proportion_ci(confidence_level=confidence, method="wilson")
    return Rate(successes, trials, successes / trials, float(ci.low), float(ci.high), confidence)


@dataclass(frozen=True)
class EffectSize:
    """Cohen's d_z = mean(d) / sd(d, ddof=1) of paired differences, with its CI (None if sd = 0)."""

    dz: float | None
    ci_low: float | None
    ci_high: float | None
    confidence: float
    t: float | None  # the paired t statistic, d_z * sqrt(n)


def _solve_noncentrality(t: float, df: int, p: float) -> float:
    """The lambda with ``nct.cdf(t, df, lambda) == p`` (the cdf falls as lambda grows)."""

    def f(lam: float) -> float:
        cdf = float(stats.nct.cdf(t, df, lam))
        if math.isnan(cdf):  # scipy gives NaN far out in a tail (|lambda - t| > 6 seen), where the cdf is 0 or 1
            cdf = 0.0 if lam > t else 1.0
        return cdf - p

    width = 10.0 + abs(t)
    lo, hi = t - width, t + width
    while f(lo) < 0:
        lo -= width
    while f(hi) > 0:
        hi += width
    return float(optimize.brentq(f, lo, hi, xtol=1e-12, rtol=1e-12, maxiter=500))


def cohens_dz(differences: Sequence[float], confidence: float = 0.95) -> EffectSize:
    """d_z and its CI: lambda bounds from ``brentq`` on ``nct.cdf`` at (1 +- confidence)/2, divided by sqrt(n)."""
    d = np.asarray(differences, dtype=float)
    n = d.size
    if n < 2:
        raise UserError(f"an effect size needs at least 2 paired participants, got {n}")
    sd = float(d.std(ddof=1))
    if sd == 0.0:
        return EffectSize(None, None, None, confidence, None)
    dz = float(d.mean()) / sd
    t = dz * math.sqrt(n)
    alpha = 1.0 - confidence
    lam_low = _solve_noncentrality(t, n - 1, 1.0 - alpha / 2)
    lam_high = _solve_noncentrality(t, n - 1, alpha / 2)
    return EffectSize(dz, lam_low / math.sqrt(n), lam_high / math.sqrt(n), confidence, t)


@dataclass(frozen=True)
class PairedComparison:
    """Method A against method B on per-participant success counts (same participants, same order)."""

    method_a: str
    method_b: str
    participants: tuple[str, ...]
    counts_a: tuple[int, ...]
    counts_b: tuple[int, ...]
    differences: tuple[int, ...]  # a - b
    nonzero_pairs: int  # what zero_method="wilcox" keeps
    wilcoxon_statistic: float | None  # None when every difference is zero
    wilcoxon_pvalue: float | None
    zero_method: str
    method: str
    alternative: str
    shapiro_statistic: float | None  # None below 3 participants or with constant differences
    shapiro_pvalue: float | None
    effect: EffectSize
    scipy_version: str


def paired_comparison(
    method_a: str,
    method_b: str,
    participants: Sequence[str],
    counts_a: Sequence[int],
    counts_b: Sequence[int],
    *,
    zero_method: str = "wilcox",
    method: str = "auto",
    alternative: str = "two-sided",
    confidence: float = 0.95,
) -> PairedComparison:
    """``scipy.stats.wilcoxon(counts_a, counts_b, zero_method=..., method=...)``, Shapiro-Wilk on a - b,
    and d_z. ``zero_method`` is "wilcox" (drop zero differences, SciPy's default), "pratt" or "zsplit"."""
    a = np.asarray(counts_a, dtype=int)
    b = np.asarray(counts_b, dtype=int)
    if a.shape != b.shape or a.ndim != 1 or len(participants) != a.size:
        raise UserError("paired comparison needs one count per participant for both methods")
    if a.size < 2:
        raise UserError(
            f"{method_a} vs {method_b}: needs at least 2 participants with both methods, got {a.size}"
        )
    d = a - b
    if np.all(d == 0):
        w_stat = w_p = None
    else:
        try:
            res = stats.wilcoxon(a, b, zero_method=zero_method, method=method, alternative=alternative)
        except ValueError as err:
            raise UserError(f"Wilcoxon test of {method_a} vs {method_b}: {err}") from None
        w_stat, w_p = float(res.statistic), float(res.pvalue)
    sh_stat = sh_p = None
    if d.size >= 3 and np.ptp(d) > 0:
        sh = stats.shapiro(d)
        sh_stat, sh_p = float(sh.statistic), float(sh.pvalue)
    return PairedComparison(
        method_a,
        method_b,
        tuple(participants),
        tuple(int(x) for x in a),
        tuple(int(x) for x in b),
        tuple(int(x) for x in d),
        int(np.count_nonzero(d)),
        w_stat,
        w_p,
        zero_method,
        method,
        alternative,
        sh_stat,
        sh_p,
        cohens_dz(d, confidence),
        scipy.__version__,
    )
