"""Robust scoring: every candidate flown on the same few turbulence realisations, each value aggregated.

A campaign with ``flight_seeds: [s1, ..., sk]`` flies each candidate once per seed (the same
seeds for every candidate, so candidates compare on common random numbers) and scores it by
``aggregate`` over the k flights, value by value: the cost, every term (weighted and raw), every
numeric metric and hence every objective. ``completed`` holds only if every flight completed;
a candidate with a failed flight fails. The per-seed results stay in the history (``per_seed``).

With ``robust_vehicles: [inertia_+30, motor_tau_x1.5, ...]`` (:mod:`tuner.objectives.perturbed`) every
candidate flies each of those perturbed vehicles on each seed (vehicles x seeds flights, the
nominal vehicle only where it is listed, as ``nominal``) and the same aggregate runs over all of
them; each ``per_seed`` entry then names its ``vehicle`` too.
"""
from __future__ import annotations

import math
import threading
from concurrent.futures import Future

import numpy as np

from tuner.backends.base import Backend, EvalRequest, EvalResult

AGGREGATES = ("mean", "cvar_0.8", "max")
CVAR_LEVEL = 0.8


def cvar(values, level: float = CVAR_LEVEL) -> float:
    """Conditional value at risk of the worst (largest) outcomes: the mean of the worst 1 - ``level`` of them.

    For k equally likely values sorted worst first, v(1) >= ... >= v(k), it is the mean over
    the upper tail of probability mass tau = 1 - level (Rockafellar & Uryasev 2002): each value
    weighs 1/k, taken whole while the tail has room and the boundary value in part,
    CVaR = (1/tau) * sum_i v(i) * min(1/k, max(0, tau - (i-1)/k)). With k = 3 seeds and
    level 0.8 that is the maximum; with k = 10, the mean of the worst 2; with k = 7,
    (v(1) + 0.4 v(2)) / 1.4. Any NaN gives NaN.
    """
    v = np.sort(np.asarray(values, dtype=float).reshape(-1))[::-1]
    if not len(v) or np.isnan(v).any():
        return math.nan
    tau, k = 1.0 - level, len(v)
    w = np.minimum(1.0 / k, np.maximum(0.0, tau - np.arange(k) / k))
    return float(np.sum(w * v) / tau)


def aggregate(values, how: str) -> float:
    """``mean``, ``cvar_0.8`` (:func:`cvar`) or ``max`` of one value over the seeds (NaN if any is NaN)."""
    v = np.asarray(values, dtype=float).reshape(-1)
    if how == "mean":
        return float(np.mean(v))
    if how == "max":
        return float(np.max(v))
    if how == "cvar_0.8":
        return cvar(v)
    raise ValueError(f"unknown aggregate {how!r} (expected one of {', '.join(AGGREGATES)})")


def _number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _merge(parts: list[dict], how: str) -> dict:
    """Each key of the first mapping aggregated over all (NaN where one lacks it); non-numbers from the first."""
    out = {}
    for k, v in parts[0].items():
        vals = [p.get(k) for p in parts]
        if all(_number(x) or x is None for x in vals) and _number(v):
            out[k] = aggregate([math.nan if x is None else float(x) for x in vals], how)
        else:
            out[k] = v
    return out


def combine(req: EvalRequest, seeds, results: list[EvalResult], how: str, vehicles=None) -> EvalResult:
    """One result of a candidate from its flights on ``seeds`` (see the module docstring).

    ``vehicles``: the perturbed vehicle of each flight (None: all nominal, no ``vehicle`` key).
    """
    per_seed = [{"seed": None if s is None else int(s), "ok": r.ok, "cost": r.cost if r.ok else None,
                 "terms": r.terms, "raw": r.raw, "metrics": r.metrics, "error": r.error}
                for s, r in zip(seeds, results)]
    if vehicles is not None:
        for p, v in zip(per_seed, vehicles):
            p["vehicle"] = v
    ok = all(r.ok for r in results)
    first = results[0]
    # The candidate's values as the first flight flew them (every flight holds the same candidate).
    flown = {k: first.params.get(k, v) for k, v in req.params.items()} if first.ok else dict(req.params)
    res = EvalResult(req.index, flown, ok, math.inf, wall_s=sum(r.wall_s for r in results),
                     cpu_s=sum(r.cpu_s for r in results), attempts=max(r.attempts for r in results),
                     record=first.record, swl_dB=first.swl_dB, per_seed=per_seed)
    if not ok:
        bad = next(r for r in results if not r.ok)
        k = results.index(bad)
        where = f"seed {seeds[k]}" if vehicles is None else f"vehicle {vehicles[k]}, seed {seeds[k]}"
        res.error = f"{where}: {bad.error}"
        return res
    res.cost = aggregate([r.cost for r in results], how)
    res.terms = _merge([r.terms for r in results], how)
    res.raw = _merge([r.raw for r in results], how)
    res.metrics = _merge([r.metrics for r in results], how)
    res.metrics["completed"] = all(bool(r.metrics.get("completed")) for r in results)
    return res


class RobustBackend(Backend):
    """A backend flying each request once per seed on ``inner`` (one request per seed) and combining them.

    The inner backend must honour :attr:`EvalRequest.seed` (the in-process backends do).
    A replay asking for the record gets the first seed's.
    """

    def __init__(self, inner: Backend, seeds, how: str, vehicles=None) -> None:
        super().__init__(inner.setup, workers=inner.workers)
        self.inner = inner
        self.name = inner.name
        seeds = [int(s) for s in seeds] or [None]  # None: the setup's seed (robust_vehicles alone)
        self.vehicles = list(vehicles) if vehicles else None
        # one flight per (vehicle, seed), vehicles outermost
        self.flights = [(v, s) for v in (self.vehicles or [None]) for s in seeds]
        self.seeds = [s for _, s in self.flights]
        self.how = how
        if hasattr(inner, "submit_check"):  # the quick checks on the inner backend's workers
            self.submit_check = inner.submit_check

    def _params(self, params: dict, vehicle) -> dict:
        if vehicle is None:
            return params
        from tuner.objectives.perturbed import request_params

        return request_params(self.setup.vehicle, self.setup.fixed_params, params, vehicle)

    def preflight(self) -> None:
        self.inner.preflight()

    def start(self) -> None:
        self.inner.start()

    def close(self) -> None:
        self.inner.close()

    def submit(self, req: EvalRequest) -> Future:
        out: Future = Future()
        futures = [self.inner.submit(EvalRequest(req.index, self._params(req.params, v),
                                                 want_record=req.want_record and k == 0, seed=s))
                   for k, (v, s) in enumerate(self.flights)]
        left = [len(futures)]
        lock = threading.Lock()

        def done(_):
            with lock:
                left[0] -= 1
                if left[0]:
                    return
            try:
                res = combine(req, self.seeds, [f.result() for f in futures], self.how, self.vehicles and
                              [v for v, _ in self.flights])
                res.params = {k: res.params.get(k, v) for k, v in req.params.items()}  # the candidate's only
                out.set_result(res)
            except BaseException as exc:  # noqa: BLE001 - a backend's failure reaches the campaign as its own
                out.set_exception(exc)

        for f in futures:
            f.add_done_callback(done)
        return out
