"""``verify_params``: the flight-readiness check of one gain set, on the nominal and the perturbed vehicles.

Per vehicle (``nominal``, then each of the criteria's ``robustness`` perturbations, as parameter
overrides from :mod:`sitl.vehicle.perturbations`): the loop margins from a multisine identification
(:mod:`tuner.verify.flights`, :mod:`~tuner.verify.frequency_response`, :mod:`~tuner.verify.margins`),
the step responses, and the still-air hover's band figures against the reference set's on the same
vehicle. Every figure is judged against the criteria (:mod:`tuner.verify.criteria`); a vehicle that
crashes or never reaches the hover fails its ``flight`` criterion.
"""
from __future__ import annotations

import copy

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tuner.errors import TunerError
from tuner.verify import criteria as C

NOMINAL = "nominal"


@dataclass
class VerifyResult:
    """What ``verify_params`` found. ``passed``: every judged criterion holds (``not_applicable`` ones aside)."""

    passed: bool
    criteria: list[dict]  # each {"name", "value", "limit", "passed", "vehicle", "op", "unit"[, "note"]}
    margins: dict  # vehicle -> loop -> margins (gain/phase margin, crossovers, peak sensitivity, coherence)
    steps: dict  # vehicle -> loop -> step figures (rise time, overshoot, settling, ...)
    limit_cycle: dict  # vehicle -> hover band figures and the limits they were judged against
    not_applicable: list[dict] = field(default_factory=list)  # {"name", "vehicle", "reason"}
    # vehicle -> loop -> margins of each loop with the loops outside it held (reported, not judged)
    margins_loop_alone: dict = field(default_factory=dict)
    vehicles: dict = field(default_factory=dict)  # name -> description
    errors: dict = field(default_factory=dict)  # vehicle -> why nothing could be measured on it
    vehicle: str = "paper_quad"
    wall_s: float = 0.0
    responses: dict = field(default_factory=dict, repr=False)  # vehicle -> loop -> FrequencyResponse (plots)
    responses_loop_alone: dict = field(default_factory=dict, repr=False)
    step_signals: dict = field(default_factory=dict, repr=False)  # vehicle -> loop -> StepSignals (plots)
    settings: dict = field(default_factory=dict, repr=False)  # the criteria used

    @property
    def failed(self) -> list[dict]:
        return [c for c in self.criteria if not c["passed"]]

    def to_dict(self, detail: bool = False) -> dict:
        """JSON-safe; ``detail`` adds the frequency responses and step signals (what the plots show)."""
        from tuner.runs.history import json_safe

        out = {"passed": self.passed, "summary": self.summary_line(), "vehicle": self.vehicle,
               "criteria": self.criteria, "failed": [f"{c['vehicle']}: {c['name']}" for c in self.failed],
               "not_applicable": self.not_applicable, "margins": self.margins,
               "margins_loop_alone": self.margins_loop_alone, "steps": self.steps,
               "limit_cycle": self.limit_cycle, "vehicles": self.vehicles, "errors": self.errors,
               "wall_s": self.wall_s, "criteria_settings": self.settings}
        if detail:
            def bode(responses):
                return {v: {loop: {"f_hz": fr.f_hz, "magnitude_dB": fr.magnitude_dB, "phase_deg": fr.phase_deg,
                                   "coherence": fr.coherence} for loop, fr in loops.items()}
                        for v, loops in responses.items()}

            out["frequency_responses"] = bode(self.responses)
            out["frequency_responses_loop_alone"] = bode(self.responses_loop_alone)
            out["step_responses"] = {
                v: {loop: {"t_s": s.t_s, "response": s.y / s.amplitude, "amplitude": s.amplitude}
                    for loop, s in loops.items()} for v, loops in self.step_signals.items()}
        return json_safe(out)

    def summary_line(self) -> str:
        n = len(self.criteria)
        head = f"verify {'PASS' if self.passed else 'FAIL'}: {n - len(self.failed)}/{n} criteria hold on {len(self.vehicles)} vehicles"
        nominal = self.margins.get(NOMINAL, {})
        figs = []
        for loop in ("roll_rate", "pitch_rate", "yaw_rate", "roll_attitude", "pitch_attitude"):
            m = nominal.get(loop)
            if m:
                figs.append(f"{loop} GM {_fmt(m['gain_margin_dB'], '.1f')} dB PM {_fmt(m['phase_margin_deg'], '.0f')} deg")
        if self.failed:
            # what would hurt first in flight first: no flight, a limit cycle, then the nominal vehicle
            order = {"flight": 0, "hover": 1}
            worst = sorted(self.failed, key=lambda c: (order.get(c["name"].split(".")[0], 2),
                                                       c["vehicle"] != NOMINAL))[:3]
            more = f" (+{len(self.failed) - 3} more)" if len(self.failed) > 3 else ""
            head += "; failed: " + ", ".join(_describe(c) for c in worst) + more
        return head + ("; nominal " + ", ".join(figs) if figs else "")


def _fmt(v, spec: str) -> str:
    return "inf" if v is None or (isinstance(v, float) and math.isinf(v)) else format(v, spec)


def _describe(c: dict) -> str:
    if c["value"] is None:
        return f"{c['vehicle']} {c['name']} ({c.get('note') or 'not measured'})"
    return f"{c['vehicle']} {c['name']} {c['value']:.3g} {'<' if c['op'] == '>=' else '>'} {c['limit']:g}"


# --- inputs ----------------------------------------------------------------------------------------
def resolve_vehicle(vehicle: str | None):
    """None (the default paper_quad), a vehicle file, or a preset name (configs/vehicles/<name>.yaml)."""
    from sitl.errors import ConfigError
    from sitl.vehicle.airframe import resolve_vehicle as resolve

    if vehicle is None:
        return None
    try:
        return str(resolve(vehicle))
    except ConfigError as exc:
        raise TunerError(str(exc)) from None


def check_params(params: dict, where: str = "params") -> dict[str, float]:
    """Each name known, each value a finite number within PX4's hard limits (TunerError naming it)."""
    from sitl.errors import SitlError
    from sitl.params.store import validate

    if not isinstance(params, dict):
        raise TunerError(f"{where}: expected a mapping of PX4 parameter -> value, got {type(params).__name__}")
    out = {}
    for name, value in params.items():
        try:
            out[str(name)] = validate(str(name), value, source=where)
        except SitlError as exc:
            raise TunerError(str(exc)) from None
    return out


def _vehicle_name(vehicle) -> str:
    from sitl.vehicle.airframe import load_airframe

    return str(load_airframe(vehicle).name)


def _effective(params: dict, vehicle) -> dict[str, float]:
    """Every parameter of the vehicle as flown with ``params`` (table defaults, airframe, overrides)."""
    from sitl.params.physical import check_physical
    from sitl.vehicle.airframe import load_airframe
    from sitl.errors import SitlError

    af = load_airframe(vehicle)
    store = _airframe_store(af).copy()
    try:
        store.update(params)
        check_physical(store, af.source)
    except SitlError as exc:
        raise TunerError(str(exc)) from None
    return store.as_dict()


# id(airframe) -> (the airframe, a ParamStore of the table defaults and its values, validated): an Airframe is
# immutable, and load_airframe hands out one per vehicle file, so its ~50 values are validated once per
# process, not on every quick check (~70 us). The airframe is held, so its id names no other while it is here.
_AIRFRAME_STORES: dict = {}


def _airframe_store(af):
    """The validated ParamStore of airframe ``af`` (never written: callers copy it)."""
    from sitl.params.store import ParamStore

    held = _AIRFRAME_STORES.get(id(af))
    if held is None or held[0] is not af:
        held = (af, ParamStore(af.params, source=af.source))
        if len(_AIRFRAME_STORES) >= 8:  # airframes built from mappings are new objects each time
            _AIRFRAME_STORES.clear()
        _AIRFRAME_STORES[id(af)] = held
    return held[1]


# --- measuring one vehicle -------------------------------------------------------------------------
def _excitations(crit: dict, dt_s: float, params: dict, vehicle) -> dict:
    """loop -> its multisine, amplitudes scaled to the vehicle flown (tuner.verify.amplitudes)."""
    from tuner.verify.amplitudes import loop_rms
    from tuner.verify.excitation import multisine

    ident = crit["identification"]
    out = {}
    for loop, rms in loop_rms(crit, _effective(params, vehicle)).items():
        out[loop] = multisine(dt_s, ident["period_s"], ident["f_min_hz"], ident["f_max_hz"], ident["lines"], rms)
    return out


def _coherence_at(fr, hz) -> float | None:
    if hz is None:
        return None
    return float(np.interp(math.log(hz), np.log(fr.f_hz), fr.coherence))


def _margins_of(loop: str, s, ms, dt_s: float):
    from tuner.verify.flights import FlightFailed
    from tuner.verify.frequency_response import loop_response
    from tuner.verify.margins import loop_margins

    fr = loop_response(s.d, s.u, s.u_c, ms.period_steps, ms.lines, dt_s)
    try:
        m = loop_margins(fr.f_hz, fr.response)
    except ValueError as exc:  # nothing finite came back at the break
        raise FlightFailed(f"{loop} identification: {exc}") from None
    d = m.to_dict()
    d["gain_margin_dB"] = m.gain_margin_dB  # kept infinite here; criteria and JSON turn inf into null
    d["phase_margin_deg"] = m.phase_margin_deg
    cohs = [c for c in (_coherence_at(fr, m.crossover_hz), _coherence_at(fr, m.phase_crossover_hz)) if c is not None]
    d["coherence"] = min(cohs) if cohs else float(np.median(fr.coherence))
    return d, fr


def measure_loops(params: dict, vehicle, crit: dict, hover=None) -> tuple[dict, dict]:
    """(loop -> margins dict, loop -> FrequencyResponse) from one identification flight in position hold:
    each loop broken with every other loop closed, as the vehicle flies. ``hover``: a
    flights.SettledHover of the same params and vehicle to start from (None: one is flown)."""
    from tuner.verify.flights import SettledHover, identify

    hover = hover or SettledHover(params, vehicle)
    sim = hover()
    ex = _excitations(crit, sim.dt_s, params, vehicle)
    ident = crit["identification"]
    signals = identify(sim, tuple(crit["loops"]), ex, ident["periods"], ident["warmup_periods"])
    margins, responses = {}, {}
    for loop, s in signals.items():
        margins[loop], responses[loop] = _margins_of(loop, s, ex[loop], sim.dt_s)
    return _below_band_again(margins, responses, crit, hover, params, vehicle)


LOW_BAND_FACTOR = 4  # a crossover below the band: identified again with a period this much longer, f_min this much lower


def _low_band(crit: dict) -> dict:
    out = copy.deepcopy(crit)
    ident = out["identification"]
    ident["period_s"] *= LOW_BAND_FACTOR
    ident["f_min_hz"] /= LOW_BAND_FACTOR
    return out


def _below_band_again(margins: dict, responses: dict, crit: dict, make_sim, params: dict, vehicle):
    """Loops whose gain crossover lies below the band's lowest line (|L| < 1 from there up: an m300's or an
    x500's yaw loop at ~0.65 Hz, under the 0.73-Hz line) identified again in a fresh hover over a band
    LOW_BAND_FACTOR lower, so their phase margin is measured (never taken as infinite). On a vehicle whose
    crossovers all lie in the band (paper_quad) nothing is flown again."""
    from tuner.verify.flights import identify

    low = tuple(lp for lp, m in margins.items() if m.get("crossover_below_band"))
    if not low:
        return margins, responses
    crit = _low_band(crit)
    ident = crit["identification"]
    sim = make_sim()
    ex = {lp: ms for lp, ms in _excitations(crit, sim.dt_s, params, vehicle).items() if lp in low}
    for loop, s in identify(sim, low, ex, ident["periods"], ident["warmup_periods"]).items():
        margins[loop], responses[loop] = _margins_of(loop, s, ex[loop], sim.dt_s)
    return margins, responses


def measure_loops_alone(params: dict, vehicle, crit: dict, hover=None) -> tuple[dict, dict]:
    """The same breaks with the loops outside each one held (the cascade as PX4's autotune designs it,
    loop by loop): the rate loops in acro (attitude and horizontal position gains zeroed on the bench), the
    attitude loops with the horizontal position and velocity loops held; the altitude stays held by its own
    loop in both, as PX4's autotune flies in Altitude or Position mode. With it open the excitation's
    rectified inflow (the rotor model has inflow damping in climb only) sinks the vehicle a few mm/s, and a
    rate loop alone read what that drift left it (ZN roll rate: PM 17.6 deg sinking, 56.0 climbing, 27.5 held).
    Two identification flights, each from the settled hover ``hover`` (None: one is flown)."""
    from tuner.verify.flights import SettledHover, bench, identify

    ident = crit["identification"]
    hover = hover or SettledHover(params, vehicle)
    margins, responses = {}, {}
    for acro in (True, False):
        loops = tuple(lp for lp in crit["loops"] if lp.endswith("_rate") == acro)
        if not loops:
            continue
        def benched(acro=acro):
            sim = hover()
            sim.fp = bench(sim.fp, acro=acro, hold_altitude=True)
            return sim

        sim = benched()
        ex = _excitations(crit, sim.dt_s, params, vehicle)
        m_part, r_part = {}, {}
        for loop, s in identify(sim, loops, ex, ident["periods"], ident["warmup_periods"]).items():
            m_part[loop], r_part[loop] = _margins_of(loop, s, ex[loop], sim.dt_s)
        m_part, r_part = _below_band_again(m_part, r_part, crit, benched, params, vehicle)
        margins.update(m_part)
        responses.update(r_part)
    return margins, responses


def measure_steps(params: dict, vehicle, crit: dict, hover=None) -> tuple[dict, dict]:
    """Step figures per loop, each step from the settled hover ``hover`` (None: one is flown)."""
    from tuner.verify.flights import SettledHover, step_tests
    from tuner.verify.step_response import step_metrics

    st = crit["steps"]
    signals = step_tests(hover or SettledHover(params, vehicle), tuple(crit["loops"]), st["rate_rad_s"],
                         st["attitude_rad"], st["rate_window_s"], st["attitude_window_s"])
    return {loop: step_metrics(s.t_s, s.y, s.amplitude).to_dict() for loop, s in signals.items()}, signals


def measure_hover(params: dict, vehicle, crit: dict) -> dict:
    from tuner.verify.flights import hover_flight
    from tuner.verify.limit_cycle import hover_oscillation

    rates, motors, dt = hover_flight(params, vehicle)
    return hover_oscillation(rates, motors, dt, crit["limit_cycle"]["band_hz"])


_REFERENCE_CACHE: dict = {}


def _reference_hover(ref_file: Path, vehicle, perturbation: str, crit: dict) -> dict | None:
    """The reference set's hover figures on the same (perturbed) vehicle; cached per process."""
    from sitl.params.store import read_params_file
    from sitl.vehicle.perturbations import perturbed_params
    from tuner.verify.flights import FlightFailed

    try:
        stamp = ref_file.stat().st_mtime_ns
    except OSError:
        raise TunerError(f"{ref_file}: limit_cycle.reference_params: file not found") from None
    key = (str(ref_file), stamp, str(vehicle), perturbation, crit["limit_cycle"]["band_hz"])
    if key not in _REFERENCE_CACHE:
        try:
            ref = check_params(read_params_file(ref_file), str(ref_file))
        except Exception as exc:  # noqa: BLE001 - SitlError or TunerError: one line either way
            raise TunerError(str(exc)) from None
        ref_params = {**ref, **perturbed_params(_effective(ref, vehicle), perturbation)}
        try:
            _REFERENCE_CACHE[key] = measure_hover(ref_params, vehicle, crit)
        except FlightFailed:
            _REFERENCE_CACHE[key] = None  # the reference does not hover there: the floors alone
    return _REFERENCE_CACHE[key]


# --- the check -------------------------------------------------------------------------------------
def verify_params(params: dict[str, float], vehicle: str | None = None, criteria: dict | None = None,
                  robust: bool = True) -> VerifyResult:
    """Check the gain set ``params`` (PX4 overrides over the vehicle, e.g. a baseline merged with a
    candidate) for flight readiness on ``vehicle`` (a preset name, a vehicle file, None: paper_quad).

    ``criteria``: overrides of configs/verify.yaml (a mapping, or a file path); ``robust`` False: the
    nominal vehicle only. Raises TunerError on bad input (unknown parameter, non-finite value,
    missing vehicle, bad criteria).
    """
    from sitl.vehicle.perturbations import SENSOR_ONLY, applies, describe, perturbed_params
    from tuner.verify.flights import FlightFailed, SettledHover
    from tuner.verify.limit_cycle import thresholds

    t0 = time.perf_counter()
    crit = C.load_criteria(criteria)
    vehicle_path = resolve_vehicle(vehicle)
    params = check_params(params)
    effective = _effective(params, vehicle_path)
    ref_file = C.reference_path(crit, _vehicle_name(vehicle_path))
    lc = crit["limit_cycle"]

    names = [NOMINAL]
    not_applicable = []
    if robust:
        for p in crit["robustness"]:
            if not applies(effective, p):
                not_applicable.append({"name": p, "vehicle": p,
                                       "reason": "not applicable (no sensor noise model)"})
            else:
                names.append(p)

    result = VerifyResult(passed=False, criteria=[], margins={}, steps={}, limit_cycle={},
                          not_applicable=not_applicable,
                          vehicle=_vehicle_name(vehicle_path), settings=crit)
    for name in names:
        result.vehicles[name] = describe(name)
        flown = {**params, **perturbed_params(effective, name)}
        limits = C.limits_for(crit, name)
        try:
            # settled once, every experiment starts from there; a noise perturbation switched in once settled
            settled = SettledHover(flown, vehicle_path, settle_params=params if name in SENSOR_ONLY else None)
            margins, responses = measure_loops(flown, vehicle_path, crit, settled)
            steps, step_signals = measure_steps(flown, vehicle_path, crit, settled)
            hover = measure_hover(flown, vehicle_path, crit)
        except FlightFailed as exc:
            result.errors[name] = str(exc)
            result.criteria.append(C.criterion("flight", None, None, "==", name,
                                               note=f"no crash, hover reached: {exc}"))
            continue
        ref = _reference_hover(ref_file, vehicle_path, name, crit) if ref_file is not None else None
        rate_lim, motor_lim = thresholds(ref, lc["rate_floor_rad_s"], lc["motor_floor"], lc["reference_factor"])
        hover = {**hover, "rate_limit_rad_s": rate_lim, "motor_limit": motor_lim,
                 "reference": None if ref is None else {"rate_rms_rad_s": ref["rate_rms_rad_s"],
                                                        "motor_std": ref["motor_std"], "params": str(ref_file)}}
        # the nominal vehicle's only: reported, not judged, and on the six perturbed vehicles it was ~35 % of a check
        if crit["identification"]["loop_alone"] and name == NOMINAL:
            try:
                result.margins_loop_alone[name], result.responses_loop_alone[name] = \
                    measure_loops_alone(flown, vehicle_path, crit, settled)
            except FlightFailed as exc:  # reported only: the judged margins are the ones in flight
                result.margins_loop_alone[name] = {"error": str(exc)}
        result.margins[name] = margins
        result.responses[name] = responses
        result.steps[name] = steps
        result.step_signals[name] = step_signals
        result.limit_cycle[name] = hover
        result.criteria += C.judge_loops(name, crit["loops"], margins, steps, limits)
        result.criteria += C.judge_hover(name, hover, rate_lim, motor_lim)
    result.passed = bool(result.criteria) and all(c["passed"] for c in result.criteria)
    result.wall_s = time.perf_counter() - t0
    return result
