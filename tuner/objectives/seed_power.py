"""How many held-out seeds a paired claim needs: the interval's half-width, the chance to pass, the seed count.

The claim (issue 24's acceptance): on n turbulence seeds, the paired differences d_i (candidate -
baseline, dB) have a mean at most ``-min_effect`` and a 95 % paired t interval that excludes 0,
mean + t(0.975, n-1) * s / sqrt(n) < 0 (s: the sample sd). For normal differences of true mean
``effect`` and sd ``sd`` the sample mean and sd are independent (mean ~ N(effect, sd^2 / n),
(n-1) s^2 / sd^2 ~ chi^2(n-1)), so the chance to pass is one integral over the chi^2 law
(:func:`pass_probability`); :func:`bootstrap_pass_rate` is the same chance with the normal law
replaced by the measured differences themselves, resampled.
"""
from __future__ import annotations

import math

import numpy as np

LEVEL = 0.95
QUANTILES = 4000  # chi^2 quantiles of the integral (midpoint rule in probability)


def t_quantile(n: int, level: float = LEVEL) -> float:
    """t(0.5 + level / 2, n - 1), the two-sided factor of a paired t interval on n seeds."""
    from scipy.stats import t as student_t

    return float(student_t.ppf(0.5 + level / 2.0, n - 1))


def half_width(sd: float, n: int, level: float = LEVEL) -> float:
    """Half-width of the paired t interval of n differences with sample sd ``sd``: t(0.975, n-1) sd / sqrt(n)."""
    return t_quantile(n, level) * sd / math.sqrt(n)


def pass_probability(effect: float, sd: float, n: int, min_effect: float = 1.0, level: float = LEVEL) -> float:
    """P(mean <= -min_effect and the interval's upper end < 0) for n normal differences N(effect, sd^2)."""
    from scipy.stats import chi2, norm

    if n < 2 or not sd > 0:
        raise ValueError(f"pass_probability: need n >= 2 and sd > 0 (n={n}, sd={sd})")
    p = (np.arange(QUANTILES) + 0.5) / QUANTILES
    s = sd * np.sqrt(chi2.ppf(p, n - 1) / (n - 1))  # the sample sd, quantile by quantile
    se = sd / math.sqrt(n)
    cut = np.minimum(-min_effect, -t_quantile(n, level) * s / math.sqrt(n))  # the largest mean that passes
    return float(np.mean(norm.cdf((cut - effect) / se)))


def bootstrap_pass_rate(d, n: int, min_effect: float = 1.0, draws: int = 20000, seed: int = 0,
                        level: float = LEVEL) -> float:
    """The share of ``draws`` resamples of n of the measured differences ``d`` (with replacement) that pass."""
    d = np.asarray(d, dtype=float)
    if len(d) < 2:
        raise ValueError("bootstrap_pass_rate: need at least 2 differences")
    x = np.random.default_rng(seed).choice(d, size=(draws, n), replace=True)
    mean, s = x.mean(axis=1), x.std(axis=1, ddof=1)
    ok = (mean <= -min_effect) & (mean + t_quantile(n, level) * s / math.sqrt(n) < 0.0)
    return float(ok.mean())


def seeds_needed(effect: float, sd: float, power: float = 0.8, min_effect: float = 1.0, n_max: int = 2000,
                 level: float = LEVEL) -> int | None:
    """The fewest seeds (>= 2) whose :func:`pass_probability` is at least ``power``; None if none up to n_max.

    A true effect that does not beat ``-min_effect`` never gets there (the chance to pass tends to 0, or
    to 1/2 at exactly -min_effect)."""
    if effect >= -min_effect:
        return None
    if pass_probability(effect, sd, n_max, min_effect, level) < power:
        return None
    lo, hi = 2, n_max  # pass_probability rises with n once effect < -min_effect
    if pass_probability(effect, sd, lo, min_effect, level) >= power:
        return lo
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if pass_probability(effect, sd, mid, min_effect, level) >= power:
            hi = mid
        else:
            lo = mid
    return hi


def effect_for_power(sd: float, n: int, power: float = 0.8, min_effect: float = 1.0, level: float = LEVEL) -> float:
    """The true mean difference (negative, dB) at which n seeds pass with probability ``power`` (bisection)."""
    lo, hi = -min_effect, -(min_effect + 20.0 * sd)  # pass_probability falls from lo's (<= 1/2) to hi's (~1)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if pass_probability(mid, sd, n, min_effect, level) >= power:
            hi = mid
        else:
            lo = mid
    return hi
