"""Stability margins of a loop from its open-loop frequency response L(j w) on a frequency grid.

Between grid lines, magnitude (dB) and unwrapped phase are interpolated linearly in log frequency.

* Gain crossover: |L| = 1. Phase margin 180 deg + angle L there, wrapped to (-180, 180]; the
  smallest over all crossovers (the crossover frequency reported is that one's).
* Phase crossovers: the unwrapped phase crosses an odd multiple of 180 deg (independent of which
  2 pi branch the phase is on). Gain margin -20 log10 |L| there, the smallest positive one: how much
  the loop gain may rise before the loop goes unstable. A crossover with |L| > 1 (a conditionally
  stable loop, e.g. an integrator ahead of an integrating plant and lags) is a *gain-reduction*
  margin, reported apart.
* Peak sensitivity: max |S| = max 1/|1 + L| (on the grid refined 8x by the same interpolation);
  1/Ms is the distance of the Nyquist curve to -1.
No crossover inside the grid: the margin is infinite (None in JSON). With |L| < 1 at the lowest line
and no gain crossover, the crossover lies below the band (``crossover_below_band``): the phase margin is
then not measured, which the judging counts as failed, never as an infinite margin.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass
class Margins:
    gain_margin_dB: float  # inf: no phase crossover with |L| < 1 in band
    phase_crossover_hz: float | None
    phase_margin_deg: float  # inf: no gain crossover in band
    crossover_hz: float | None
    peak_sensitivity: float  # Ms, linear
    peak_sensitivity_hz: float
    gain_reduction_margin_dB: float | None  # a phase crossover with |L| > 1: the loop gain may fall this much
    f_min_hz: float
    f_max_hz: float
    crossover_below_band: bool = False  # |L| < 1 at the lowest line and no gain crossover: PM not measured

    @property
    def peak_sensitivity_dB(self) -> float:
        return 20.0 * math.log10(self.peak_sensitivity)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["peak_sensitivity_dB"] = self.peak_sensitivity_dB
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _crossings(x: list, y: list, level: float) -> list[tuple[float, int, float]]:
    """(x where y crosses level, index i of the segment [i, i+1], fraction along it), linear in x.

    Plain floats in a Python loop: the quick check of a search calls this for every loop of every candidate,
    on ~30 lines, where numpy's per-call cost is most of the time (the same IEEE arithmetic either way)."""
    out = []
    n = len(y)
    for i in range(n - 1):
        s0 = y[i] - level
        if s0 == 0.0:
            out.append((x[i], i, 0.0))
            continue
        s1 = y[i + 1] - level
        if s0 * s1 < 0.0:
            frac = s0 / (s0 - s1)
            out.append((x[i] + frac * (x[i + 1] - x[i]), i, frac))
    if n and y[-1] - level == 0.0:
        out.append((x[-1], n - 2, 1.0))
    return out


_TWO_PI = 2.0 * math.pi
_DEG = 180.0 / math.pi  # numpy.degrees' own factor: x * (180 / pi), one rounding


def _unwrap(p: list) -> list:
    """numpy.unwrap(p) (period 2 pi, discont pi) in plain floats, its operations in its order: the step d, its
    remainder (d + pi) mod 2 pi - pi (Python's float % is numpy's: fmod, then the divisor's sign), +pi for
    -pi where d > 0, the correction where |d| >= pi, summed as numpy.cumsum sums (the first one as it is)."""
    out = [p[0]] if p else []
    total = None
    for i in range(1, len(p)):
        d = p[i] - p[i - 1]
        dmod = (d + math.pi) % _TWO_PI - math.pi
        if dmod == -math.pi and d > 0.0:
            dmod = math.pi
        c = 0.0 if abs(d) < math.pi else dmod - d
        total = c if total is None else total + c
        out.append(p[i] + total)
    return out


def _wrap180(deg: float) -> float:
    """deg wrapped to (-180, 180]."""
    r = (deg + 180.0) % 360.0 - 180.0
    return 180.0 if r == -180.0 else r


def loop_margins(f_hz, response, sensitivity: bool = True) -> Margins:
    """The margins of the loop response ``response`` at ``f_hz``; ``sensitivity=False`` leaves the peak
    sensitivity out (nan: the search's quick check reads the margins and crossovers only)."""
    f = np.asarray(f_hz, dtype=float)
    L = np.asarray(response, dtype=complex)
    absL = np.abs(L)
    # Every line kept (the usual case) where every f > 0 and 0 < |L| < inf (a finite |L| has finite parts), tested on
    # plain floats: the mask's four array operations were a sixth of the call.
    inf = math.inf
    if not (all(x > 0.0 for x in f.tolist()) and all(0.0 < x < inf for x in absL.tolist())):
        keep = np.isfinite(L) & (f > 0) & (absL > 0)  # |L| = 0: no dB value to interpolate
        if not keep.all():
            f, L, absL = f[keep], L[keep], absL[keep]
    if len(f) < 2:
        raise ValueError("margins: need at least two finite lines of the frequency response")
    lf = np.log(f)
    mag = 20.0 * np.log10(absL)
    lfl, magl = lf.tolist(), mag.tolist()
    phl = [x * _DEG for x in _unwrap(np.angle(L).tolist())]  # degrees of the unwrapped phase

    def at(i: int, frac: float, y: list) -> float:
        return y[i] + frac * (y[i + 1] - y[i])

    pm, wc = math.inf, None
    for x, i, frac in _crossings(lfl, magl, 0.0):
        m = _wrap180(180.0 + at(i, frac, phl))
        if m < pm:
            pm, wc = m, float(math.exp(x))

    gm, w180, gr = math.inf, None, None
    lo, hi = math.floor((min(phl) - 180.0) / 360.0), math.ceil((max(phl) - 180.0) / 360.0)
    for k in range(int(lo), int(hi) + 1):
        for x, i, frac in _crossings(lfl, phl, 180.0 + 360.0 * k):
            g = -at(i, frac, magl)
            if g > 0.0:
                if g < gm:
                    gm, w180 = g, float(math.exp(x))
            elif gr is None or -g < gr:
                gr = -g

    ms, ms_hz = math.nan, math.nan
    if sensitivity:  # |S| on a refined grid: the peak falls between lines where they are sparse
        fine = np.linspace(lf[0], lf[-1], 8 * len(lf))
        Lf = 10.0 ** (np.interp(fine, lf, mag) / 20.0) * np.exp(1j * np.radians(np.interp(fine, lf, np.array(phl))))
        s = 1.0 / np.abs(1.0 + Lf)
        j = int(np.argmax(s))
        ms, ms_hz = float(s[j]), float(math.exp(fine[j]))
    return Margins(gain_margin_dB=gm, phase_crossover_hz=w180, phase_margin_deg=pm, crossover_hz=wc,
                   peak_sensitivity=ms, peak_sensitivity_hz=ms_hz,
                   gain_reduction_margin_dB=gr, f_min_hz=float(f[0]), f_max_hz=float(f[-1]),
                   crossover_below_band=bool(wc is None and magl[0] < 0.0))
