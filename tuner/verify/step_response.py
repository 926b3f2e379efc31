"""Step-response figures as Flight Review's PID analysis shows them: rise time, overshoot, settling.

The response is taken relative to its value just before the step and normalised by the step's
amplitude, so 1 is the setpoint: rise time from 10 % to 90 % of it (interpolated between samples),
overshoot the peak above it in percent, settling time the last time the response is outside a
+-5 % band around it (None: still outside at the end of the window).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

SETTLE_BAND = 0.05


@dataclass
class StepMetrics:
    rise_time_s: float | None
    overshoot_pct: float
    settling_time_s: float | None
    peak_time_s: float
    peak: float  # normalised peak of the response (1 = setpoint)
    final: float  # normalised mean of the window's last 10 %

    def to_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


def _first_reach(t: list, r: list, level: float) -> float | None:
    for i, v in enumerate(r):
        if v >= level:
            if i == 0:
                return t[0]
            return t[i - 1] + (level - r[i - 1]) / (r[i] - r[i - 1]) * (t[i] - t[i - 1])
    return None


def step_metrics(t_s, y, amplitude: float, band: float = SETTLE_BAND) -> StepMetrics:
    """Figures of the response y(t) to a setpoint step of ``amplitude`` at t = 0 (t_s >= 0, y relative
    to its value before the step; same units as the amplitude).

    The searches in plain floats (the same IEEE arithmetic as numpy's): the quick check reads ~6 steps of
    ~60 samples a candidate, where numpy's per-call cost was most of the time."""
    t = np.asarray(t_s, dtype=float)
    r = np.asarray(y, dtype=float) / float(amplitude)
    rl = r.tolist()
    inf = math.inf
    if len(rl) < 2 or not all(-inf < v < inf for v in rl):  # NaN fails both comparisons
        return StepMetrics(None, math.inf, None, math.nan, math.nan, math.nan)
    tl = t.tolist()
    t10, t90 = _first_reach(tl, rl, 0.1), _first_reach(tl, rl, 0.9)
    rise = t90 - t10 if t10 is not None and t90 is not None else None
    k = rl.index(max(rl))  # the first of the largest, as numpy.argmax (all finite: max keeps the first of equals)
    last_out = next((i for i in range(len(rl) - 1, -1, -1) if abs(rl[i] - 1.0) > band), None)
    if last_out is None:
        settle = tl[0]
    elif last_out == len(rl) - 1:
        settle = None
    else:
        settle = tl[last_out + 1]
    tail = r[-max(1, len(r) // 10):]
    return StepMetrics(rise_time_s=rise, overshoot_pct=max(0.0, rl[k] - 1.0) * 100.0, settling_time_s=settle,
                       peak_time_s=tl[k], peak=rl[k], final=float(np.add.reduce(tail) / len(tail)))  # numpy.mean's sum
