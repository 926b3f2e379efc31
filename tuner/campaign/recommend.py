"""What a finished campaign recommends: validated on held-out seeds, then verified (tuner.campaign.readiness, tuner.campaign.validation).

Single objective: the candidates in order of training cost are verified until one passes;
that one is ``best.params`` and is validated against the baseline.

Multi-objective: every front point is validated first; the knee and the quietest point are then
chosen on the validated values (the knee of the validated front among the points that stayed
feasible on the held-out seeds -- completed on every seed, the campaign's constraints met against
the baseline's validated values), each verified in its own order until one passes. The knee is
``best.params``.

Nothing here runs for an interrupted session: the best so far stays ``best_unverified.params``.
"""
from __future__ import annotations

import contextlib
import json
import math
import os

import numpy as np

from tuner.campaign.readiness import UNVERIFIED_FILE, Checker, recommendation_order, section, single_objective_order


def _acoustic_objective(names) -> str | None:
    from tuner.scoring.cost import RECEIVER_TERMS

    for k in ("lamax_max_dBA", *RECEIVER_TERMS, "noise"):
        if k in names:
            return k
    return None


def _knee_order(points: list[dict], value) -> list[dict]:
    """Knee of the (validated) front of ``points``, then the knee of what is left, ... (all of them)."""
    from tuner.objectives.pareto import first_front, knee_point

    left = list(points)
    out = []
    while left:
        F = np.array([value(e) for e in left], dtype=float)
        front = first_front(F)
        if not len(front):
            out += left
            break
        k = int(front[knee_point(F[front])])
        out.append(left.pop(k))
    return out


def _feasible_on_validation(tracker, validation: dict, e: dict, names) -> bool:
    from tuner.objectives.spec import CONSTRAINT_NAMES
    from tuner.objectives.pareto import Constraint, ParetoError

    s = validation["sets"].get(str(e["index"]))
    if s is None or not s["completed_all"]:
        return False
    vals = s["validated"]
    if any(vals.get(k) is None or not math.isfinite(vals[k]) for k in names):
        return False
    base = validation["baseline"]["mean"]
    try:
        cons = [Constraint.parse(t, CONSTRAINT_NAMES).resolve(base) for t in tracker.spec.constraints
                if Constraint.parse(t, CONSTRAINT_NAMES).name != "completed"]
        return all(c.violation(vals) == 0 for c in cons)
    except ParetoError:
        return True  # a constraint on a value validation does not fly: judged in training only


def _baseline_verdict(cfg, checker) -> dict:
    """When nothing passes: does the baseline? (If it fails too, the criteria may be out of the space's reach.)"""
    from tuner.campaign.validation import baseline_params

    params, source = baseline_params(cfg)
    probe = Checker(cfg, checker.verifier)
    ok = probe.check({"index": -1, "params": params}, "baseline")
    r = probe.results.get(-1, {})
    verdict = {"source": source, "passed": ok, **{k: r[k] for k in ("result", "error", "summary_line") if k in r}}
    what = "passes" if ok else "fails it too"
    return {"baseline": verdict, "message": checker_message_with_baseline(cfg, checker, source, what)}


def checker_message_with_baseline(cfg, checker, source: str, what: str) -> str:
    tried = ", ".join(f"#{i}" for i in checker.failed())
    return (f"NO FLYABLE SET: none of the {len(checker.failed())} best candidates ({tried}) passes tuner verify, "
            f"and the baseline ({source}) {what}; no best.params written, the best-cost set is {UNVERIFIED_FILE}")


def recommend(cfg, paths, history: list[dict], *, status: str, tracker=None, training_choice: dict | None,
              verifier=None, backend_factory=None) -> dict:
    """{"best", "unverified", "readiness", "validation", "chosen_on", "quietest"}; writes validation.json."""
    from tuner.campaign.validation import FILE, compact, held_value, validate_sets

    finished = status == "finished"
    verify_on = bool(cfg.verify.get("enabled"))
    validate_on = bool(cfg.validation.get("enabled")) and finished
    checker = Checker(cfg, verifier) if verify_on and finished else None
    roles: dict[int, list[str]] = {}
    validation = None
    out = {"chosen_on": "training", "quietest": None}

    if tracker is None:
        # The baseline's held-out flights do not depend on which set is chosen: they fly (on the validation
        # backend's thread, kernels without the GIL) while this thread checks the candidates.
        from tuner.campaign.validation import Flights

        ranked = single_objective_order(history)
        under_way = validate_on and bool(ranked)
        with Flights(cfg, 1, backend_factory=backend_factory) if under_way else contextlib.nullcontext() as flights:
            # The first in order of merit is known now (the full re-checks below only raise values of sets the
            # search stopped above its bound) and mostly passes: its flights go next, while it is verified; if it
            # fails they are not used (each flight reads the same wherever it is flown).
            ahead = ranked[0] if under_way and verify_on else None
            if ahead is not None:
                flights.submit(f"#{ahead['index']}", ahead["params"])
            order = recommendation_order(cfg, history, int(cfg.verify["candidates"])) if verify_on else ranked
            best_cost = order[0] if order else None
            if checker is not None:
                chosen = checker.first_passing(order, "best")
            else:
                chosen = best_cost if not verify_on else None
            if ahead is not None and (chosen is None or chosen["index"] != ahead["index"]):
                flights.drop(f"#{ahead['index']}")
            if chosen is not None:
                roles[chosen["index"]] = ["best"]
            elif best_cost is not None:
                roles[best_cost["index"]] = ["best (unverified)"]
            if validate_on and roles:
                by_index = {e["index"]: e for e in order}
                validation = validate_sets(cfg, {i: by_index[i] for i in roles}, roles, flights=flights)
        unverified = best_cost
    else:
        from tuner.objectives.spec import front_of

        names = list(tracker.spec.objectives)
        front = front_of(history, names)
        if validate_on and front:
            validation = validate_sets(cfg, {e["index"]: e for e in front}, {}, backend_factory=backend_factory)
            eligible = [e for e in front if _feasible_on_validation(tracker, validation, e, names)] or front

            def value(e):
                return [held_value(validation, e["index"], k) for k in names]

            out["chosen_on"] = "validated"
        else:
            eligible = front

            def value(e):
                return [float(e["objectives"][k]) for k in names]
        knees = _knee_order(eligible, value)
        quiet_name = _acoustic_objective(names)
        quiet = sorted(eligible, key=lambda e: (value(e)[names.index(quiet_name)], e["index"])) if quiet_name else []
        if checker is not None:
            chosen = checker.first_passing(knees, "knee")
            q = checker.first_passing(quiet, "quietest") if quiet else None
        else:
            chosen = (knees[0] if knees else None) if not verify_on else None
            q = (quiet[0] if quiet else None) if not verify_on else None
        unverified = knees[0] if knees else training_choice
        for e in front:
            roles.setdefault(e["index"], [])
        if chosen is not None:
            roles.setdefault(chosen["index"], []).insert(0, "knee")
        elif unverified is not None:
            roles.setdefault(unverified["index"], []).insert(0, "knee (unverified)")
        if q is not None:
            roles.setdefault(q["index"], []).append(f"quietest ({quiet_name})")
            out["quietest"] = q["index"]
        elif quiet:
            roles.setdefault(quiet[0]["index"], []).append(f"quietest ({quiet_name}, unverified)")
        for i, r in roles.items():
            if not r:
                r.append("front point")
        if validation is not None:
            for i, r in roles.items():
                if str(i) in validation["sets"]:
                    validation["sets"][str(i)]["roles"] = r

    best_cost_entry = unverified
    out["best"] = chosen
    out["unverified"] = None if chosen is not None else best_cost_entry
    out["roles"] = {str(i): r for i, r in roles.items()}
    out["readiness"] = section(checker, cfg, status=status, chosen=chosen, best_cost=best_cost_entry,
                               roles=out["roles"])
    if checker is not None and chosen is None and checker.unavailable is None and checker.results:
        out["readiness"].update(_baseline_verdict(cfg, checker))
    if validation is not None:
        from tuner.runs.history import json_safe
        from tuner.runs.run_dir import atomic_write_text

        atomic_write_text(paths.root / FILE, json.dumps(json_safe(validation), indent=1))
        recommended = [i for i, r in roles.items() if r and r != ["front point"]]
        out["validation"] = compact(validation, recommended)
    else:
        out["validation"] = None if finished else {"skipped": f"the run is {status}"}
        if not cfg.validation.get("enabled"):
            out["validation"] = {"skipped": "validation: false"}
    return out


def write_files(cfg, space, paths, rec: dict) -> None:
    """best.params only for a passing (or, with verify: false, the best) set; best_unverified.params otherwise."""
    from tuner.campaign.best_params import write_best_params

    unverified = paths.root / UNVERIFIED_FILE
    if rec["best"] is not None:
        write_best_params(cfg, space, paths, rec["best"])
        if unverified.exists():
            os.remove(unverified)
        return
    if paths.best_params.exists():
        os.remove(paths.best_params)  # a stale one from an earlier session must not stand for this run's answer
    if rec["unverified"] is not None:
        write_best_params(cfg, space, paths, rec["unverified"], path=unverified)
