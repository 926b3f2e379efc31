"""An evaluation: fly the mission in-process watching for early abort, or conclude a fetched record; score it.

The flight runs in chunks of ``AbortSpec.check_interval_s`` simulated seconds;
between chunks the new rows go to the :class:`~tuner.scoring.feasibility.AbortMonitor`.
When it fails a row, the flight stops and the record is cut at that row, so the
cost of an aborted flight does not depend on the chunk length either.

Backends that cannot watch the rows as they are flown (the MAVLink vehicle flies the
whole mission, then the tuner fetches the record) apply the same monitor to the
complete record afterwards (:func:`conclude_record`); both end in :func:`_conclude`, so
equal rows give equal records, verdicts and costs. Parameter values are flown as a PX4
vehicle holds them (REAL32 parameters are float32), on every backend: the vehicle validates
and rounds each value once as it stores it (in-process ``Simulation(float32_params=True)``,
over MAVLink its PARAM_SET), and the result's ``params`` are the values it flew, read back
from the flight record (what the history records), not the request.
"""
from __future__ import annotations

import copy
import json
import math
import time

import numpy as np

# The record arrays the abort rules and score_flight read (re-exported): a backend that fetches records may fetch
# only these; an evaluation that returns no record flies the vehicle's lean record (these and a few more).
from sitl.sim.record import SCORED_FIELDS  # noqa: F401
from tuner.backends.base import EvalRequest, EvalResult, EvalSetup
from tuner.scoring.cost import flight_cost
from tuner.scoring.feasibility import AbortMonitor, abort_reason_for_end
from tuner.scoring.waypoints import mission_targets_ned


def fly_mission(mission, params: dict, *, seed: int, wind: bool, vehicle=None, abort=None,
                full_record: bool = True, vehicle_params=None):
    """Fly ``mission`` with ``params``; return (record, abort_reason or None).

    ``abort``: an :class:`~tuner.scoring.feasibility.AbortSpec` (None or disabled: fly to the end).
    ``full_record`` False: the lean record (:data:`SCORED_FIELDS` and a few more; same flight, same cost).
    ``vehicle_params``: a whole PX4 file (:class:`~sitl.params.px4_file.Px4ParamsFile`) the vehicle boots
    with, under ``params``.
    The record's meta gains ``time_limit_s`` and, when aborted, ``abort_reason``; its
    ``end_reason`` says ``aborted: <criterion>`` or ``time_limit`` where the core says ``running``.
    """
    from sitl.sim.simulation import Simulation
    from sitl.control.nav_state import MODE_MISSION

    m = _mission(mission)
    # A vehicle: each value validated and rounded once, as it is stored.
    if vehicle_params is None:
        sim = Simulation(vehicle=vehicle, params=params, seed=seed, wind=wind, full_record=full_record,
                         float32_params=True)
    else:
        sim = Simulation(vehicle=vehicle, params=vehicle_params, seed=seed, wind=wind, full_record=full_record,
                         float32_params=True)
        if params:
            sim.set_params(params)
    sim.set_mission(m)
    sim.arm()
    sim.set_mode(MODE_MISSION)
    dt = sim.dt_s
    n_total = int(round(m.time_limit_s / dt))
    sim.reserve(n_total)  # flown in chunks, recorded in one allocation
    monitor = None
    chunk = n_total
    if abort is not None and abort.enabled:
        meta = sim.meta()
        start = sim.state.x[0:3].copy()
        monitor = AbortMonitor(abort, mission_targets_ned(meta["waypoints_ned_m"], meta["waypoint_commands"], start),
                               start)
        chunk = max(1, int(round(abort.check_interval_s / dt)))
    cut = None
    if monitor is not None:  # the chunks and their checks in one compiled call
        bad = monitor.fly(sim, n_total, chunk)
        cut = None if bad is None else bad + 1
    else:
        sim.step(n_total)
    return _conclude(sim.record(copy=False), monitor, cut, m.time_limit_s)  # this vehicle flies no more


# Every flight starts on the ground at the NED origin (sitl.sim.state.new_state; the MAVLink
# vehicle's reset puts it back there), which is where the abort checks measure from.
START_NED_M = (0.0, 0.0, 0.0)


def conclude_record(rec, abort, time_limit_s: float):
    """A complete flight record (flown to its end), judged like :func:`fly_mission` judges a running one.

    The abort monitor reads all rows at once (its verdict does not depend on the
    chunking) and the record is cut at the first failing row; returns (record, abort
    reason or None) as :func:`fly_mission` does for the same rows.
    """
    monitor = cut = None
    if abort is not None and abort.enabled:
        meta = rec.meta
        monitor = AbortMonitor(abort, mission_targets_ned(meta.get("waypoints_ned_m") or [],
                                                          meta.get("waypoint_commands"), START_NED_M), START_NED_M)
        bad = monitor.update(rec.t_s, rec.position_ned_m, rec.mission_item)
        cut = None if bad is None else bad + 1
    return _conclude(rec, monitor, cut, time_limit_s)


def _conclude(rec, monitor, cut: int | None, time_limit_s: float):
    """Cut the record at the abort row and make its meta describe the flight as it ends there."""
    if cut is not None and cut < len(rec):
        rec = rec.slice(0, cut)
        # The meta was written at the end of what was flown (the rest of a check interval, or
        # the whole mission on a vehicle): state it as of the cut row, so the record and its
        # cost are the same however far the vehicle flew past the abort. Items are accepted in
        # order from 0, so the item being flown at a row is the count reached by then.
        item = float(rec.mission_item[-1]) if len(rec) else 0.0
        total = int(rec.meta.get("waypoints_total", 0))
        rec.meta["waypoints_reached"] = min(int(item), total) if math.isfinite(item) else 0
        rec.meta["crashed"] = False  # a crash ends the flight: it is after the cut
        rec.meta["crash_reason"] = ""
    rec.meta["time_limit_s"] = float(time_limit_s)
    if cut is not None:
        rec.meta["end_reason"] = f"aborted: {monitor.reason}"
    elif rec.meta.get("end_reason") == "running":
        rec.meta["end_reason"] = "time_limit"
    reason = monitor.reason if monitor is not None else None
    if reason is None:
        reason = abort_reason_for_end(rec.meta.get("end_reason", ""), bool(rec.meta.get("crashed", False)))
    if reason is not None:
        rec.meta["abort_reason"] = reason
        rec.meta["completed"] = False
    return rec, reason


# Parsed once per process: a campaign flies the same mission thousands of times (airframes are
# cached by sitl.vehicle.airframe.load_airframe itself).
_MISSIONS: dict = {}


def _mission(mission):
    from sitl.mission.mission import Mission, load_mission

    if isinstance(mission, Mission):
        return mission
    key = json.dumps(mission, sort_keys=True, default=str)
    if key not in _MISSIONS:
        _MISSIONS[key] = load_mission(copy.deepcopy(mission))
    return _MISSIONS[key]



def evaluate_in_process(setup: EvalSetup, req: EvalRequest) -> EvalResult:
    """Fly and score one request here (the local backend's worker body; also `tuner fly`)."""
    from sitl.errors import SitlError

    t0 = time.perf_counter()
    try:
        seed = setup.seed if req.seed is None else req.seed
        rec, reason = fly_mission(setup.mission, {**setup.fixed_params, **req.params}, seed=seed, wind=setup.wind,
                                  vehicle=setup.vehicle, abort=setup.cost.abort, full_record=req.want_record,
                                  vehicle_params=setup.vehicle_params)
    except SitlError as exc:
        # The vehicle refuses the values (NaN, PX4 hard limits): this candidate cannot be flown.
        return EvalResult.failure(req, str(exc), time.perf_counter() - t0)
    except ArithmeticError as exc:  # a numeric fault out of a flight kernel: this candidate, not the campaign
        return EvalResult.failure(req, f"the flight raised {type(exc).__name__} ({exc}): not flown to its end",
                                  time.perf_counter() - t0)
    res = score_flight(setup, req, rec, reason, t0)
    if setup.readiness is not None and res.ok and math.isfinite(res.cost):
        flown = rec.meta["params"]
        held = {k: flown[k] for k in {**setup.fixed_params, **req.params} if k in flown}
        res.readiness = quick_readiness(held, setup.vehicle, setup.readiness.get("criteria"))
    return res


def flown_params(req: EvalRequest, rec) -> dict:
    """The request's parameters as the vehicle flew them (its record's ``params``: REAL32 as float32);
    a name the record lacks keeps the requested value."""
    held = rec.meta.get("params") or {}
    return {k: (held[k] if k in held else v) for k, v in req.params.items()}


def skipped_readiness(cost: float, bound: float | None) -> dict | None:
    """The history's readiness of a candidate whose check is not needed (cost above ``bound``), else None."""
    if bound is None or cost is None or not math.isfinite(cost) or not cost > bound:
        return None
    return {"skipped": True, "deficit": None, "bound": float(bound), "wall_s": None}


# The history rounds a deficit to 6 decimals (QuickResult.to_dict): the room is widened by more than that, so a
# check stopped above it still tells a value above the bound once rounded.
ROOM_ROUNDING = 1e-6


def deficit_room(cost: float, bound: float | None, penalty: float | None) -> float | None:
    """The deficit above which the value told, cost + |cost| * penalty * deficit, lies above ``bound`` (the
    optimizer's irrelevant_above()): the quick check may stop once it knows that much. None: no bound (or a cost
    no deficit raises)."""
    if (bound is None or not math.isfinite(bound) or penalty is None or not penalty > 0 or cost is None
            or not math.isfinite(cost) or cost == 0):
        return None
    return (bound - cost) / (abs(cost) * penalty) + ROOM_ROUNDING


_CRITERIA: dict = {}


def quick_readiness(params: dict, vehicle, criteria, deficit_above: float | None = None) -> dict:
    """The quick margin check of ``params`` (as the vehicle holds them) with its wall time, criteria cached;
    ``deficit_above``: stop once the deficit is known to exceed it (tuner.verify.quick.quick_margins)."""
    from tuner.verify import criteria as C
    from tuner.verify.quick import quick_margins

    key = json.dumps(criteria, sort_keys=True, default=str)
    if key not in _CRITERIA:
        _CRITERIA[key] = C.load_criteria(criteria)
    t0 = time.perf_counter()
    out = quick_margins(params, vehicle, _CRITERIA[key], deficit_above).to_dict()
    out["wall_s"] = time.perf_counter() - t0
    return out


def score_flight(setup: EvalSetup, req: EvalRequest, rec, abort_reason: str | None, t0: float) -> EvalResult:
    """The EvalResult of a flown record: source SWL from the acoustic model, then the cost; its
    ``params`` the request's as flown (:func:`flown_params`).

    Every backend scores through here, so equal records give equal costs. ``rec`` is a
    FlightRecord (or the same arrays and meta: waypoints, completion, params, time limit);
    ``t0`` the ``time.perf_counter()`` at which the evaluation started.
    """
    from tuner.scoring import noise_source

    spec = setup.cost
    # A runaway flight (an x500 ZN flight in gusts reached 1e127 m before its crash row) overflows on the way to
    # its inf/penalty terms; that is the answer, not a warning for the user.
    with np.errstate(over="ignore", invalid="ignore"):
        swl = noise_source.source_swl_dB(rec) if spec.acoustics else None
        heard = noise_source.receiver_levels(rec, spec.receiver_terms())
        cb = flight_cost(rec, spec, swl_dB=swl, abort_reason=abort_reason, receivers=heard)
    res = EvalResult(req.index, flown_params(req, rec), True, cb.total, cb.terms, cb.raw, cb.metrics,
                     wall_s=time.perf_counter() - t0)
    if req.want_record:
        res.record = rec
        res.swl_dB = swl
    return res
