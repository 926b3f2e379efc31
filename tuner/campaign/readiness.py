"""The readiness rule: a campaign recommends only gain sets that pass ``tuner verify``.

The rule, and why: **during the search, a quick margin check of every candidate as a constraint;
after it, the full check on the best few.** The full ``tuner verify`` (six vehicles,
~0.5-1.5 s) on every candidate would multiply a campaign's time by ~20-50; the quick check
(:mod:`tuner.verify.quick`: the five loop breaks in one ~26-s hover and the rate steps, on the nominal
vehicle and on the two perturbed ones tuner verify failed the noise front on, extra_delay and motor_tau_x1.5;
~10-14 ms of CPU against a ~44-ms flight on test case 3, benchmarks/bench_check_vs_flight.py; a generational
optimizer's once its whole generation has flown, lowest plain cost first, on the backend's workers:
tuner.campaign.check_order) is the affordable one. Its deficit (how far the margins and the
rate-step overshoots are short of the limits, nominal and perturbed, a little inside them)
is told to single-objective optimizers as ``cost * (1 + penalty * deficit)`` (``verify.penalty``,
default 10; the history keeps ``cost``, ``readiness`` and ``penalised_cost`` apart), and is the
violation of a multi-objective campaign's ``flyable`` constraint. ``verify.search_constraint: false``
turns the penalty off. A candidate whose plain cost already puts it out of the optimizer's reach
(:data:`SKIP_IRRELEVANT`, ``Optimizer.irrelevant_above()``) is not checked during the search, and a check
stops once its deficit so far puts the candidate there: nothing the search does would change. Without the penalty the search has no reason to move towards margin, and nothing it
finds passes (measured: ZN's warm start, rate PM 22 deg; every campaign of the demo and test cases
2-3 ended NO FLYABLE SET). **After the search, verify the candidates in order of merit, best first,
until one passes, at most ``verify.candidates`` tries** (default 5): the other perturbed vehicles,
the attitude steps, the coherence and the hover the quick check does not fly.

* Single objective: the order is the value the search ranked on (the penalised cost; lowest first).
* Multi-objective: the knee and the quietest point are chosen on the held-out validation's
  values (:mod:`tuner.campaign.validation`, "what holds"), each in its own order: the knee of the
  validated front, then the knee of what is left when it fails, ...; the quietest by its
  validated loudness. ``tuner pick`` verifies the point it exports (:func:`tuner.campaign.pick.pick_verified`).

``best.params`` is only ever the best *passing* candidate. When none of the tries passes (or
the verifier can't run), no ``best.params`` is left in the run directory; the best-cost set is
written as ``best_unverified.params`` and the summary and the last lines of ``tuner run`` say
so. While the search runs, and when it is interrupted, the best so far is
``best_unverified.params`` too: a killed run never leaves an unchecked ``best.params``.
``verify: false`` turns the rule off: best.params is then the best-cost set, marked as not
verified in summary.json.

The verifier is one injectable callable, ``verifier(params, vehicle=..., criteria=..., robust=...)``
returning an object with ``passed`` and ``to_dict()`` (:func:`default_verifier`: ``tuner.verify``).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from tuner.errors import TunerError

DEFAULT_CANDIDATES = 5
VERIFY_KEYS = {"candidates", "criteria", "robust", "search_constraint", "penalty"}
# The search's readiness constraint (single objective): the optimizer is told
# cost * (1 + penalty * deficit), deficit from tuner.verify.quick (0 when the nominal vehicle meets the
# margins and the rate-step overshoot limit, and extra_delay / motor_tau_x1.5 the perturbed ones). 10: a set 5 % short of one limit (PM 43 of 45 deg) pays +50 %,
# more than any cost difference between flyable sets of these campaigns (ZN vs the tuned sets: ~-30 %),
# so a flyable set always leads one that is not by more than a few percent of a limit.
DEFAULT_PENALTY = 10.0
UNVERIFIED_FILE = "best_unverified.params"


def default_verify() -> dict:
    return {"enabled": True, "candidates": DEFAULT_CANDIDATES, "criteria": None, "criteria_file": None,
            "robust": True, "search_constraint": True, "penalty": DEFAULT_PENALTY}


def verify_fields(data: dict, path: Path) -> dict:
    """The campaign file's ``verify:`` (absent: on with the defaults; false: off; a mapping of VERIFY_KEYS)."""
    from tuner.campaign.config_files import _resolve, load_yaml

    v = data.get("verify", True)
    out = default_verify()
    if isinstance(v, bool):
        out["enabled"] = v
        return out
    if not isinstance(v, dict):
        raise TunerError(f"{path}: verify: must be true, false or a mapping ({', '.join(sorted(VERIFY_KEYS))}), "
                         f"got {v!r}")
    for k in v:
        if k not in VERIFY_KEYS:
            raise TunerError(f"{path}: verify.{k}: unknown field (known: {', '.join(sorted(VERIFY_KEYS))})")
    if "candidates" in v:
        out["candidates"] = v["candidates"]
    if "robust" in v:
        out["robust"] = v["robust"]
    for k in ("search_constraint", "penalty"):
        if k in v:
            out[k] = v[k]
    if v.get("criteria") is not None:
        cpath = _resolve(path, v["criteria"], "verify.criteria")
        crit = load_yaml(cpath, "verify criteria file")
        if not isinstance(crit, dict):
            raise TunerError(f"{cpath}: verify criteria must be a mapping of criterion -> limit")
        out["criteria"], out["criteria_file"] = crit, os.path.normpath(cpath)
    return out


def check_verify(v, src: str) -> None:
    if not isinstance(v, dict) or not isinstance(v.get("enabled"), bool):
        raise TunerError(f"{src}: verify: not a readiness setting this tuner wrote, got {v!r}")
    n = v.get("candidates")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise TunerError(f"{src}: verify.candidates: must be a positive integer, got {n!r}")
    if v.get("criteria") is not None and not isinstance(v["criteria"], dict):
        raise TunerError(f"{src}: verify.criteria: must be a mapping of criterion -> limit, got {v['criteria']!r}")
    if not isinstance(v.get("robust"), bool):
        raise TunerError(f"{src}: verify.robust: must be true or false, got {v.get('robust')!r}")
    sc = v.get("search_constraint", True)
    if not isinstance(sc, bool):
        raise TunerError(f"{src}: verify.search_constraint: must be true or false, got {sc!r}")
    k = v.get("penalty", DEFAULT_PENALTY)
    if isinstance(k, bool) or not isinstance(k, (int, float)) or not math.isfinite(k) or k < 0:
        raise TunerError(f"{src}: verify.penalty: must be a finite number >= 0, got {k!r}")


def search_constraint_on(cfg) -> bool:
    """The penalised value is told: verify on, its search_constraint on, one objective."""
    v = cfg.verify
    return bool(v.get("enabled")) and bool(v.get("search_constraint", True)) and cfg.objective_spec() is None


def quick_check_needed(cfg) -> bool:
    """The quick margin check runs for every candidate: the single-objective penalty, or a multi-objective
    campaign that lists the ``flyable`` constraint."""
    from tuner.objectives.spec import FLYABLE

    spec = cfg.objective_spec()
    if spec is None:
        return search_constraint_on(cfg)
    return FLYABLE in spec.constraint_names()


def quick_readiness(cfg, params: dict, deficit_above: float | None = None) -> dict:
    """The quick check (tuner.verify.quick) of a candidate as flown (fixed parameters under its own);
    ``deficit_above``: stop once the deficit is known to be above it."""
    from tuner.backends.evaluation import quick_readiness as run

    return run(check_values(cfg, params), cfg.vehicle, cfg.verify.get("criteria"), deficit_above)


def check_values(cfg, params: dict) -> dict:
    """What the quick check of a candidate flies: the fixed parameters under its own, as the vehicle holds them."""
    from sitl.params.store import vehicle_values

    return vehicle_values(full_params(cfg, params))


# The quick check is not flown, or not to its end, where its outcome cannot change what the search does: a
# candidate whose plain cost already lies above the optimizer's irrelevant_above() (GWO: the third-best value of
# its leaders and of the generation's values known so far; the generation checked lowest cost first,
# tuner.campaign.check_order, so that it is known early) is not checked, since the penalised value is
# cost * (1 + penalty * deficit) >= cost; one whose deficit so far already puts that value above the bound stops
# there where that bound is below the unflyable deficit (``partial``: its value known to be above the bound;
# tuner.verify.quick.quick_margins says why not above it). Either is told a lower bound of its value, above the bound:
# never a leader, never the best so far. After the search, recommendation_order() checks in full any such
# candidate that reaches the first verify.candidates places before the order is used, so the order tried is
# exactly the one with every check.
SKIP_IRRELEVANT = True


def readiness_bound(cfg, opt, told=None) -> float | None:
    """A quick check's bound: the optimizer's irrelevant_above(told) where the penalised value is told (``told``:
    id -> value of the candidates of the pending generation its place in the order reads, tuner.campaign.check_order)."""
    if not SKIP_IRRELEVANT or not search_constraint_on(cfg):
        return None
    return opt.irrelevant_above(told)


def skipped(entry: dict) -> bool:
    """The search did not need the candidate's whole quick check: not flown, or stopped once past the bound."""
    r = entry.get("readiness") or {}
    return bool(r.get("skipped") or r.get("partial"))


def recommendation_order(cfg, history: list[dict], depth: int, check=None) -> list[dict]:
    """single_objective_order, with the skipped (or stopped) quick checks of whatever reaches its first
    ``depth`` places flown in full now (``check(cfg, params)``: quick_readiness), until the first ``depth`` are
    all checked: then they are exactly those of a search that checked every candidate (the others only rank
    lower when checked)."""
    check = check or quick_readiness
    order = single_objective_order(history)
    while True:
        todo = [e for e in order[:depth] if skipped(e)]
        if not todo:
            return order
        for e in todo:
            r = check(cfg, e["params"])
            e["readiness"] = {**r, "checked_after_search": True}
            e["penalised_cost"] = penalised(e["cost"], e["readiness"], cfg.verify.get("penalty", DEFAULT_PENALTY))
        order = single_objective_order(history)


def penalised(cost: float, readiness: dict | None, penalty: float) -> float:
    """What the optimizer is told: the plain cost, raised by the readiness deficit (none, or a skipped check:
    the plain cost)."""
    if readiness is None or cost is None or not math.isfinite(cost) or readiness.get("deficit") is None:
        return cost
    return float(cost + abs(cost) * penalty * float(readiness["deficit"]))


def told_cost(entry: dict) -> float:
    """A history entry's value for the optimizer and the ranking: ``penalised_cost`` where the search had
    the constraint, else the cost (inf when it did not fly)."""
    c = entry.get("penalised_cost", entry.get("cost"))
    return math.inf if c is None else float(c)


def default_verifier(params: dict, vehicle=None, criteria=None, robust: bool = True):
    """``tuner.verify.verify_params``, imported when first needed (it pulls in the simulation)."""
    from tuner.verify import verify_params

    return verify_params(params, vehicle=vehicle, criteria=criteria, robust=robust)


def full_params(cfg, params: dict) -> dict:
    """What best.params holds: the fixed parameters under the candidate's."""
    return {**cfg.fixed_params, **params}


class Checker:
    """Verifies candidates once each (cached by history index) and keeps every result for the summary."""

    def __init__(self, cfg, verifier=None) -> None:
        self.cfg = cfg
        self.verifier = verifier or default_verifier
        self.results: dict[int, dict] = {}  # index -> {"passed", "result" | "error", "roles"}
        self.unavailable: str | None = None

    def check(self, entry: dict, role: str) -> bool | None:
        """True/False: passes or not; None: the verifier can't run here (reason in ``unavailable``)."""
        i = int(entry["index"])
        if i in self.results:
            if role not in self.results[i]["roles"]:
                self.results[i]["roles"].append(role)
            return self.results[i]["passed"]
        if self.unavailable is not None:
            return None
        v = self.cfg.verify
        try:
            res = self.verifier(full_params(self.cfg, entry["params"]), vehicle=self.cfg.vehicle,
                                criteria=v.get("criteria"), robust=v.get("robust", True))
        except ModuleNotFoundError as exc:
            if exc.name and (exc.name == "tuner.verify" or exc.name.startswith("tuner.verify.")):
                self.unavailable = f"the readiness check is not installed ({exc})"
                return None
            raise
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # noqa: BLE001 - a set the check can't even fly fails it, with the reason
            self.results[i] = {"index": i, "passed": False, "error": f"{type(exc).__name__}: {exc}", "roles": [role]}
            return False
        d = res.to_dict() if hasattr(res, "to_dict") else dict(res)
        self.results[i] = {"index": i, "passed": bool(res.passed), "result": d, "roles": [role]}
        line = getattr(res, "summary_line", None)
        if callable(line):
            self.results[i]["summary_line"] = line()
        return bool(res.passed)

    def first_passing(self, ordered: list[dict], role: str) -> dict | None:
        """The first entry of ``ordered`` that passes, trying at most ``verify.candidates`` of them."""
        for e in ordered[: self.cfg.verify["candidates"]]:
            ok = self.check(e, role)
            if ok is None:
                return None
            if ok:
                return e
        return None

    def failed(self) -> list[int]:
        """The sets that failed, in the order they were tried."""
        return [i for i, r in self.results.items() if not r["passed"]]

    def failing_criteria(self, index: int) -> str:
        r = self.results.get(index) or {}
        if "error" in r:
            return r["error"]
        crit = (r.get("result") or {}).get("criteria") or []
        bad = [c for c in crit if not c.get("passed")]
        return ", ".join(f"{c.get('name')}{'' if not c.get('vehicle') else ' on ' + str(c.get('vehicle'))}"
                         for c in bad[:4]) or "failed"


def single_objective_order(history: list[dict]) -> list[dict]:
    """Lowest first, by the value the search ranked them on (the penalised cost under the search constraint:
    sets the quick check already finds short of margin are tried last)."""
    ok = [e for e in history if e.get("ok") and e.get("cost") is not None and math.isfinite(e["cost"])]
    return sorted(ok, key=lambda e: (told_cost(e), e["index"]))


def section(checker: Checker | None, cfg, *, status: str, chosen: dict | None, best_cost: dict | None,
            roles: dict | None = None) -> dict:
    """summary.json's ``readiness``: the rule, each verified set's result, and what was recommended."""
    if not cfg.verify.get("enabled"):
        return {"enabled": False, "verified": False,
                "message": "readiness check off (verify: false): best.params is the best-cost set, not verified"}
    base = {"enabled": True, "candidates": cfg.verify["candidates"], "criteria_file": cfg.verify.get("criteria_file"),
            "rule": "after the search, verify in order of merit (best first) until one passes"}
    if status != "finished" or checker is None:
        return base | {"verified": False, "best": None,
                       "message": f"not verified: the run is {status}; the best so far is {UNVERIFIED_FILE} "
                                  f"(resume to finish it)"}
    results = list(checker.results.values())  # in the order they were tried
    out = base | {"results": results, "failed": checker.failed(), "best": None if chosen is None else chosen["index"],
                  "roles": roles or {}}
    if checker.unavailable:
        out["verified"] = False
        out["message"] = (f"NOT VERIFIED: {checker.unavailable}; no best.params written, the best-cost set "
                          f"(#{best_cost['index']}) is {UNVERIFIED_FILE}" if best_cost else
                          f"NOT VERIFIED: {checker.unavailable}")
        return out
    if chosen is None:
        tried = ", ".join(f"#{i}" for i in checker.failed())
        out["verified"] = False
        out["message"] = (f"NO FLYABLE SET: none of the {len(checker.failed())} best candidates ({tried}) passes "
                          f"tuner verify; no best.params written, the best-cost set is {UNVERIFIED_FILE}"
                          if best_cost else "NO FLYABLE SET: no candidate flew")
        return out
    out["verified"] = True
    skipped = [i for i in checker.failed() if best_cost is None or i != chosen["index"]]
    out["message"] = (f"best.params is #{chosen['index']}, which passes tuner verify"
                      + (f"; failed: {', '.join(f'#{i} ({checker.failing_criteria(i)})' for i in skipped)}"
                         if skipped else ""))
    return out
