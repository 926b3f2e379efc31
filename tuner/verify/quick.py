"""The quick margin check: all five loop breaks identified in ONE short hover flight (the search's readiness constraint).

``tuner verify`` identifies each loop break in turn (5 loops x 5 periods of a 4.1-s multisine,
~13k control steps, plus steps and hover flights, on six vehicles: ~0.3 s a vehicle). A search
that must know, for every candidate, how far its margins are from the limits cannot afford that
against a ~30-ms evaluation. This check buys the same nominal-vehicle margins, the rate steps and the
roll/pitch rate loops of the perturbed vehicles for ~3.4k control steps (CPU a candidate, mean over 50 of a
GWO history: paper_quad ~14 ms, x500 ~45 ms with its 4 physics steps a control step):

* **Frequency interleaving.** One multisine period, its harmonic lines log-spaced over the band
  and dealt out round-robin to the five breaks (each break gets every fifth line), all five
  excitations injected at once. At a line of one break no other excitation has power, so -- the
  small-signal vehicle being linear -- the cross-spectra at that line see that break alone, as if
  it were the only one excited: L = -U_c/U there (:mod:`tuner.verify.frequency_response`), every
  other loop closed, exactly the break ``tuner verify`` judges.
* **One period measured after one period of warm-up**, in still air: the flight is deterministic,
  so averaging periods only fights the transient (the warm-up's job), not noise.
* **A low hover** (``HOVER_ALT_M``): the small-signal loops do not depend on the height (no ground
  effect in the model). It starts, as tuner verify's, from the converged hover
  (:func:`tuner.verify.flights.hover_equilibrium`, flown once per vehicle), settled with the set's own gains:
  no climb and no slow vertical loop's integrator still converging (the step figures read the converged
  hover's, within 0.05 points).
* **A 6-s unexcited tail**: margins measured over one period assume a stable closed loop; a slowly
  growing mode (seen: 0.75 Hz, e-fold in ~9 s) shows as roll/pitch motion growing across the tail.
* **Rate-setpoint steps in acro**, each flown from the same settled hover (a snapshot of the state
  and of the noise streams before the identification, restored for each), one axis at a time as
  ``tuner verify`` steps them: roll, pitch and yaw on the nominal vehicle, roll and pitch on each
  perturbed vehicle of :data:`PERTURBED` and, on a vehicle with IMU noise, on :data:`NOISE_VEHICLE`
  (the same airframe switched at the step: the hover equilibrium does not depend on the motor lag,
  the delay line or the noise level, so the small-signal response from there is the perturbed
  vehicle's). On a noisy vehicle each response is relative to a twin flight without the step, which
  replays the same noise, as tuner verify's. The bench holds the hover's collective
  (:func:`tuner.verify.flights.hold_collective`), as tuner verify's does. On paper_quad the two read the same
  overshoot within 0.05 points (``tests/test_verify_hover_start.py``); on the x500 within 3 points
  (``tests/test_verify_quick.py``: its IMU noise).
* **Perturbed rate margins without another identification**: one more control step to the motors
  multiplies every roll/pitch break's loop by z^-1, and a motor lag tau -> k tau by the ratio of the
  two exact first-order lags (the kernel's own discretisation), both downstream of the break and
  linear in the small signal; so the perturbed loops are the nominal lines times a known factor.
  ``tests/test_verify_quick.py`` holds them to the full check's perturbed flights. Except where the
  rate loop runs faster than the record (SIM_SUBSTEPS > 1): there inertia -30 % is identified in
  flight, its two rate breaks alone (:data:`FLOWN_PERTURBED`: the sampled loop does not scale by 1/k).

The price is line density: each break has ~1/5 of the lines of ``tuner verify``'s, interpolated
in log frequency between them (:mod:`tuner.verify.margins`). ``tests/test_verify_quick.py`` holds
it to the full check within 1 dB / 5 deg on ZN, the demo's old best and random points of the space.

:func:`quick_margins` returns the per-loop margins and the **deficit** (how far the worst margins are
below the nominal limits, in units of the limits, 0 when every loop meets them; a flight that
crashes or oscillates has the deficit :data:`UNFLYABLE`), with the same shortfalls of the perturbed
roll/pitch-rate margins against ``perturbed_limits`` and of every doublet's overshoot against
``max_overshoot_pct``: what ``tuner verify`` failed the quietest front points on (perturbed-vehicle
rate-step overshoot 25-63 %, extra-delay GM 2.8 dB). The limits are moved inward by
:data:`SEARCH_MARGIN`, so that a search converging onto the boundary lands inside tuner verify's.

A search needs the deficit only as far as it decides something (tuner.campaign.readiness):
``deficit_above``, where it is below UNFLYABLE, stops the check once the deficit summed so far exceeds it
(after each experiment), and a closed loop found growing in the tail ends the check there (it is unflyable
whatever the rest reads). Every experiment starts from the same snapshot (held setpoints included), so the
order moves no reading and a check flown to its end reads figure for figure what it reads in any order. Below
UNFLYABLE the rate steps go first, then the identification, its margins, the tail and the low band; at or above
it the check flies to its end, the identification and the tail first (why: :func:`quick_margins`). Last, a check flown to its end screens the takeoff
(:func:`tuner.verify.flights.takeoff_screen`: the steady hover reached from the set's own climb, which the
converged start does not test), ~4 ms of a full check's ~24 ms.
"""
from __future__ import annotations

import contextlib
import functools
import math
import threading
from dataclasses import dataclass

import numpy as np

LOOPS = ("roll_rate", "pitch_rate", "yaw_rate", "roll_attitude", "pitch_attitude")
HOVER_ALT_M = 2.0
CLIMB_S, CLIMB_LOOK_S = 20.0, 0.25  # s: the climb to it (at most), and how often it is looked at
PERIOD_STEPS = 512  # 4.1 s at SIM_DT = 8 ms: 0.24-Hz harmonics
F_MIN_HZ, F_MAX_HZ = 0.1, 55.0  # from the period's first harmonic (0.2-0.24 Hz at SIM_DT 8-10 ms): every break gets low lines
# The order the lines are dealt out in: the attitude loops first, so theirs are the lowest lines (an m300's
# attitude crossover is ~1 Hz, below the 5th harmonic its roll_attitude got when dealt last), then yaw.
DEAL_ORDER = ("roll_attitude", "pitch_attitude", "yaw_rate", "roll_rate", "pitch_rate")
N_LINES = 150  # all breaks together (30 each)
WARMUP_PERIODS, PERIODS = 2, 1  # two: one leaves the slower modes of a well-damped set ringing (measured: PM +5-8 deg off)
FADE_IN = False
STEP_GAP_S = 0.5
TAIL_S = 6.0  # unexcited, after the steps: long enough to see a slow closed-loop instability grow
GROWTH_RATIO, GROWTH_FLOOR_RAD = 1.0, 1e-4
# Windows flown on when the tail's last window rings louder than the one before: a growing mode still rings
# louder there, a stable one's post-identification transient has decayed (m300, a GWO best that passes all
# 154 criteria of tuner verify: 2-s windows 1.3e-3 -> 1.7e-3 rad, then 1.3e-3, 9.9e-4, ... 3e-4 rad).
CONFIRM_WINDOWS = 2
NOISE_JITTER_FACTOR = 3.0
JITTER_WINDOW_S = 2.0  # the settled hover's last seconds whose attitude jitter sets that floor
UNFLYABLE = 10.0  # the deficit of a set that can't even be identified (crash, no hover, oscillating)
# A still-air hover with small-signal excitation: body rates far beyond it are a limit cycle, not a response.
MAX_RATE_RAD_S = 3.0
# Perturbed vehicles judged here (sitl/vehicle/perturbations.py), those on which tuner verify failed the
# noise front's points (configs/verify.yaml's perturbed_limits): their roll/pitch rate margins and doublets.
# inertia +-30 %: what binds on a real-inertia vehicle (x500: a GWO best at nominal rate PM 41 deg had
# PM 14 deg, overshoot 38 % at inertia -30 %, which the quick check did not see).
PERTURBED = ("extra_delay", "motor_tau_x1.5", "inertia_+30", "inertia_-30")
# tuner verify's sensor_noise_x3, on a vehicle with IMU noise: its rate steps only (the small-signal loops, and
# so the margins, do not depend on the noise level).
NOISE_VEHICLE = "sensor_noise_x3"
PERTURBED_LOOPS = ("roll_rate", "pitch_rate")  # yaw: the rotors' reaction torque makes its motor-lag factor inexact
# Perturbed vehicles whose roll/pitch rate breaks are identified in flight (the airframe switched at the hover)
# where the rate loop runs faster than the record (SIM_SUBSTEPS > 1: x500, m300) instead of taken as the
# nominal lines x a loop factor. There the break is seen in the record's samples only, and the loop so
# sampled does not scale as the loop itself does: x500, inertia -30 %, the identified loop is the nominal
# one x 1.50-1.60 at -3..-5 deg over 4-20 Hz, not x 1/0.7 = 1.43 at 0 (with one physics step a record row:
# x 1.43-1.44 at +0.3..+0.9 deg), so the factor read that PM 6-9 deg high (16 quick-feasible sets of a GWO
# run: 33-41 deg where tuner verify read 25-33). The other factors held there (within 0.8 dB / 3 deg).
FLOWN_PERTURBED = ("inertia_-30",)
PERTURBED_WARMUP_PERIODS = 2  # one: within 1 deg on 6 of 7 sets, 3 deg and 3 dB high on the 7th


# Per thread, the last check's Simulation, which the next check on that thread flies again (flights.hover_sim
# ``reuse``; checks run on threads beside flights, each thread its own).
_LAST = threading.local()


@dataclass
class QuickResult:
    margins: dict  # loop -> {"gain_margin_dB", "phase_margin_deg", "crossover_hz", "phase_crossover_hz"}
    deficit: float  # 0: every loop meets the limits; > 0: sum over loops of the relative shortfalls
    error: str | None = None  # why nothing could be measured (then deficit = UNFLYABLE)
    steps: dict = None  # loop -> {"overshoot_pct", "rise_time_s"} of the rate doublets (nominal vehicle)
    perturbed: dict = None  # vehicle -> {"margins": {loop: ...}, "steps": {loop: ...}} (PERTURBED)
    partial: bool = False  # stopped once the deficit was above quick_margins' deficit_above: a lower bound

    def to_dict(self) -> dict:
        def num(v):
            if isinstance(v, bool):
                return v
            return None if v is None or not math.isfinite(v) else round(float(v), 4)

        def table(t):
            return {lp: {k: num(v) for k, v in m.items()} for lp, m in (t or {}).items()}

        out = {"deficit": round(float(self.deficit), 6), "error": self.error,
               "margins": table(self.margins), "steps": table(self.steps),
               "perturbed": {v: {"margins": table(p.get("margins")), "steps": table(p.get("steps"))}
                             for v, p in (self.perturbed or {}).items()}}
        if self.partial:
            out["partial"] = True
        return out


@functools.lru_cache(maxsize=32)
def _lines(n: int, dt_s: float, order: tuple = DEAL_ORDER) -> dict[str, np.ndarray]:
    """Harmonics of an n-step period log-spaced over the band, dealt out round-robin to the loops of ``order``
    (read-only: computed once per period and order in a process)."""
    from tuner.verify.excitation import max_line_hz

    k_min = max(1, int(math.ceil(F_MIN_HZ * n * dt_s)))
    k_max = min(n // 2 - 1, int(math.floor(max_line_hz(F_MAX_HZ, dt_s) * n * dt_s)))
    k = np.unique(np.round(np.geomspace(k_min, k_max, N_LINES)).astype(int))
    dealt = {lp: k[j::len(order)].copy() for j, lp in enumerate(order)}
    for lines in dealt.values():
        lines.flags.writeable = False
    return {lp: dealt[lp] for lp in LOOPS if lp in dealt}


def design(dt_s: float, crit: dict, effective: dict, period_steps: int = PERIOD_STEPS, order: tuple = DEAL_ORDER):
    """loop -> Multisine of its own lines (the breaks of ``order``), amplitudes of configs/verify.yaml's
    identification scaled to the vehicle of effective parameters ``effective`` (tuner.verify.amplitudes, as
    tuner verify's)."""
    from tuner.verify.amplitudes import loop_rms
    from tuner.verify.excitation import Multisine

    amplitude = loop_rms(crit, effective, tuple(order), noise_gain=False)
    out = {}
    for lp, lines in _lines(period_steps, dt_s, tuple(order)).items():
        rms = amplitude[lp]
        out[lp] = Multisine(dt_s=float(dt_s), period_steps=int(period_steps), lines=lines, rms=float(rms))
    return out


# The search aims a little inside tuner verify's limits: this check agrees with it to ~1 dB / ~2 deg on
# the rate loops (tests/test_verify_quick.py), and a search converges onto its constraint's boundary
# (measured: a 120-evaluation demo ended with its five best at nominal PM 42-45 deg in the full check).
SEARCH_MARGIN = {"min_gain_margin_dB": 0.5, "min_phase_margin_deg": 3.0, "max_overshoot_pct": -3.0}


# On the perturbed vehicles' roll/pitch rate loops the quick check's loop factors read the phase margin a
# few degrees high where the gain rise (inertia -30 %: x1.43) moves the crossover up among sparse lines
# (x500 GWO bests: quick 26-27 deg, tuner verify 22-24 deg): the phase limit moves in further there.
PERTURBED_SEARCH_MARGIN = {**SEARCH_MARGIN, "min_phase_margin_deg": 6.0}


def search_limits(limits: dict, margin: dict | None = None) -> dict:
    """The limits moved inward by ``margin`` (default SEARCH_MARGIN; unset limits stay unset)."""
    margin = SEARCH_MARGIN if margin is None else margin
    return {k: (v if v is None or k not in margin else v + margin[k]) for k, v in limits.items()}


def deficit_of(margins: dict, limits: dict) -> float:
    """Sum over loops of max(0, 1 - GM/GM_min) + max(0, 1 - PM/PM_min) (an infinite margin meets any minimum)."""
    gm_min, pm_min = limits.get("min_gain_margin_dB"), limits.get("min_phase_margin_deg")
    total = 0.0
    for m in margins.values():
        if pm_min and m.get("crossover_below_band"):
            total += 1.0  # PM not measured (the crossover sits below the lowest line): as if none, never as inf
            continue
        for v, lim in ((m["gain_margin_dB"], gm_min), (m["phase_margin_deg"], pm_min)):
            if lim is None or lim <= 0 or math.isinf(v):
                continue
            total += 1.0 if math.isnan(v) else max(0.0, 1.0 - v / lim)  # max(0, nan) would be 0: a pass
    return total


def quick_margins(params: dict, vehicle=None, criteria: dict | None = None,
                  deficit_above: float | None = None) -> QuickResult:
    """Margins of the five loop breaks of ``params`` (PX4 overrides over the vehicle) on the nominal vehicle.

    ``deficit_above``: stop flying once the deficit is known to be above this (the search then needs no more:
    tuner.campaign.readiness); the result is ``partial``, its deficit a lower bound."""
    from tuner.verify import criteria as C
    from tuner.verify.flights import FlightFailed, hover_sim, last_acc_sp, takeoff_screen

    crit = criteria if criteria is not None and "identification" in criteria else C.load_criteria(criteria)
    limits = search_limits(C.limits_for(crit, "nominal"))

    def fail(why: str) -> QuickResult:
        return QuickResult(margins={}, deficit=UNFLYABLE, error=why)

    try:  # from the converged hover (flights.hover_equilibrium), as tuner verify's experiments start
        sim = hover_sim(params, vehicle, max_climb_s=CLIMB_S, alt_m=HOVER_ALT_M, chunk_s=CLIMB_LOOK_S,
                        full_record=False,  # what it reads is in the lean record: the same flight, ~20 % faster
                        reuse=getattr(_LAST, "sim", None))
    except FlightFailed as exc:
        return fail(str(exc))
    _LAST.sim = sim  # nothing of it outlives this check: the next one on this thread may fly it again
    # The steps are flown from here, the settled hover before any excitation: after the identification and
    # the tail the roll/pitch steps overshoot 2-30 points more than tuner verify's from a fresh hover
    # (measured; the yaw step does not change), from here they agree with it.
    hover = sim.snapshot()
    hover_acc_sp = last_acc_sp(sim)
    window = min(sim.rows, int(round(JITTER_WINDOW_S / sim.dt_s)))
    # the settled hover's roll/pitch attitude jitter (0 on a vehicle without sensor noise: no floor change)
    jitter = (_detrended_rms(sim.view("euler_rad", sim.rows - window, sim.rows)[:, :2])
              if _noisy(sim) else 0.0)
    from tuner.errors import TunerError
    from tuner.verify.check import _effective

    try:
        effective = _effective(params, vehicle)
    except TunerError as exc:  # outside PX4's range: the vehicle flies it, a readiness check does not pass it
        return fail(str(exc))
    flown_names = FLOWN_PERTURBED if sim.fp.substeps > 1 else ()
    # a flown break is measured as closely as the nominal ones (1-3 deg low on the x500): the nominal margin
    p_limits = {v: search_limits(C.limits_for(crit, v), SEARCH_MARGIN if v in flown_names else PERTURBED_SEARCH_MARGIN)
                for v in PERTURBED}
    noise_limits = search_limits(C.limits_for(crit, NOISE_VEHICLE), PERTURBED_SEARCH_MARGIN)
    # Each experiment starts from the snapshot ``hover`` (its held setpoints and noise streams included), so
    # the order they are flown in moves no reading: a check flown to its end reads figure for figure what it
    # read in any order. The deficit so far is summed as the readings come in, and once it is above
    # ``deficit_above`` the rest is not flown -- where ``deficit_above`` is below UNFLYABLE only. A set found
    # unflyable (a crash, a growing tail, no steady hover from its own takeoff, the last experiment) has the
    # deficit UNFLYABLE whatever else it reads, so above it no sum so far bounds the check's value from below:
    # tc1 candidate #16 summed 44.6 on its margins and steps against a room of 20.6, and its whole check tells 10
    # (the takeoff screen; tests/data/tc1_takeoff_unsettled.params). There the check flies to its end, the
    # identification and the tail first. Below it, any unflyable verdict is itself past the bound, and
    # the cheap experiments go first, each where it most often decides a stopped check (the rate steps, ~600
    # control steps: a third of test case 3's checks then fly no identification; the margins before the tail):
    # ~4100 control steps a check of test case 3's 234 against ~4600, and the search is the same, candidate for
    # candidate (tests/test_readiness_skip.py).
    cheap_first = deficit_above is not None and deficit_above < UNFLYABLE
    known = 0.0
    steps: dict = {}
    factored: dict = {}
    margins: dict = {}
    covered = False

    def stop() -> bool:
        return cheap_first and known > deficit_above

    def partial() -> QuickResult:  # the margins only where they are the check's (not a first pass flown again)
        return QuickResult(margins=margins if covered else {}, deficit=known, steps=steps.get("nominal", {}),
                           perturbed={v: {"margins": factored.get(v, {}), "steps": steps.get(v, {})}
                                      for v in PERTURBED + (NOISE_VEHICLE,) if v in steps or v in factored},
                           partial=True)

    def take_margins() -> QuickResult | None:
        """The margins are the check's: the perturbed loops' from them, and their deficit added; the result
        where that ends the check (a loop factor that reads nothing, or past ``deficit_above``), else None."""
        nonlocal factored, known
        factored = _factored_margins(responses, sim, flown_names)
        if isinstance(factored, str):
            return fail(factored)
        known += deficit_of(margins, limits) + sum(deficit_of(factored[v], p_limits[v]) for v in factored)
        return partial() if stop() else None

    def rate_steps() -> QuickResult | None:
        """The rate steps, their overshoot deficits added; the result where they end the check, else None."""
        nonlocal known
        with contextlib.closing(_rate_steps(sim, crit, hover, _noisy(sim), hover_acc_sp)) as flights:
            for v, loop, figures in flights:
                if figures is None:
                    return fail(f"crashed during the rate steps ({sim.crash_reason})")
                steps.setdefault(v, {})[loop] = figures
                lim = limits if v == "nominal" else noise_limits if v == NOISE_VEHICLE else p_limits[v]
                known += overshoot_deficit({loop: figures}, lim)
                if stop():
                    return partial()
        return None

    if cheap_first:
        if (done := rate_steps()) is not None:
            return done
        sim.restore(hover)
    out = _identify(sim, crit, effective, PERIOD_STEPS)
    if isinstance(out, str):
        return fail(out)
    margins, responses, lowest = out
    sim.set_excitation(None)
    # Every loop's crossovers above its second line: else the lines are too coarse there (or the gain
    # crossover is below them all) and the identification is flown again from the hover, lines
    # LOW_BAND_FACTOR x denser (after the tail: 30 s of 0.05-Hz excitation leaves the vehicle drifting
    # back to its hover point, which the tail's growth test would read as a sustained oscillation).
    covered = all(_covered(margins[lp], lowest[lp]) for lp in margins)
    if cheap_first and covered and (done := take_margins()) is not None:
        return done
    # The unexcited tail, flown on from the identification's end: a growing closed loop is not flyable
    # whatever its margins say (nothing more is flown).
    sim.run(STEP_GAP_S)
    growth = _free_growth(sim, jitter)
    if sim.crashed:
        return fail(growth)
    if growth is not None:
        return QuickResult(margins=margins, deficit=UNFLYABLE, error=growth)
    if not cheap_first:
        if covered and (done := take_margins()) is not None:
            return done
        # the steps before the second identification: a tenth of its cost, and a search's stopped checks are
        # often decided by them alone
        if (done := rate_steps()) is not None:
            return done
    if not covered:
        sim.restore(hover)
        out = _identify(sim, crit, effective, PERIOD_STEPS * LOW_BAND_FACTOR, warmup_steps=LOW_BAND_WARMUP_STEPS)
        sim.set_excitation(None)
        if isinstance(out, str):
            return fail(out)
        margins, responses, lowest = out
        covered = True  # these are the check's margins
        if (done := take_margins()) is not None:
            return done
    flown = {}
    for v in flown_names:
        out = _identify_perturbed(sim, crit, effective, hover, v)
        if isinstance(out, str):
            return fail(f"{v}: {out}")
        flown[v] = out
    # the whole deficit, summed vehicle by vehicle (the running sum above adds in another order)
    perturbed, total = {}, deficit_of(margins, limits) + overshoot_deficit(steps.get("nominal", {}), limits)
    for v in PERTURBED:
        p_m = flown[v] if v in flown else factored[v]
        perturbed[v] = {"margins": p_m, "steps": steps.get(v, {})}
        total += deficit_of(p_m, p_limits[v]) + overshoot_deficit(steps.get(v, {}), p_limits[v])
    if NOISE_VEHICLE in steps:  # its steps alone (NOISE_VEHICLE)
        perturbed[NOISE_VEHICLE] = {"margins": {}, "steps": steps[NOISE_VEHICLE]}
        total += overshoot_deficit(steps[NOISE_VEHICLE], noise_limits)
    # Last, where the search still needs the deficit (a stopped check is already past its bound): the steady
    # hover from its own takeoff, as tuner verify requires it (flights.takeoff_screen).
    try:
        takeoff_screen(params, vehicle, HOVER_ALT_M, CLIMB_S, CLIMB_LOOK_S)
    except FlightFailed as exc:
        return fail(str(exc))
    return QuickResult(margins=margins, deficit=total, steps=steps.get("nominal", {}), perturbed=perturbed)


def _factored_margins(responses: dict, sim, flown_names: tuple):
    """vehicle -> {loop -> margins} of the perturbed vehicles of PERTURBED not flown (``flown_names``): the
    nominal roll/pitch-rate lines times the perturbation's loop factor; or why they could not be read."""
    from tuner.verify.margins import loop_margins

    out = {}
    for v in PERTURBED:
        if v in flown_names:
            continue
        out[v] = {}
        for lp in PERTURBED_LOOPS:
            f_hz, resp = responses[lp]
            try:
                m = loop_margins(f_hz, resp * perturbation_factor(v, f_hz, sim.fp.dt_phys_s, _motor_tau_s(sim.fp)),
                                 sensitivity=False)
            except ValueError as exc:
                return f"{v} {lp}: {exc}"
            out[v][lp] = _margin_dict(m)
    return out

def _identify_perturbed(sim, crit: dict, effective: dict, snap, name: str):
    """The roll/pitch rate breaks identified on perturbed vehicle ``name`` (the airframe switched at the hover
    ``snap``, as the steps are): loop -> margins, or why it failed. The lines are dealt to those two breaks
    alone, over PERTURBED_WARMUP_PERIODS + PERIODS periods."""
    from sitl.vehicle.perturbations import perturbed_params

    nominal_bp, nominal_fp = sim.bp, sim.fp
    try:
        sim.restore(snap)
        _fly_as(sim, _perturbed_fp(nominal_fp, name), _perturbed_bp(nominal_bp, name), nominal_fp)
        out = _identify(sim, crit, {**effective, **perturbed_params(effective, name)}, PERIOD_STEPS,
                        PERTURBED_LOOPS, PERTURBED_WARMUP_PERIODS * PERIOD_STEPS)
    finally:
        sim.set_excitation(None)
        sim.fp, sim.bp = nominal_fp, nominal_bp
    return out if isinstance(out, str) else out[0]


LOW_BAND_FACTOR = 4  # the second identification's period, in first periods (m300: 20.5 s, 0.05-Hz harmonics)
# Its warm-up: as long as the first identification's (8.2 s at SIM_DT 8 ms), half a period of its own. The
# warm-up lets the slow modes' transient decay, a matter of seconds, not of periods: on the 136 sets of a test
# case 3 GWO-300 run that fly this pass with a deficit under 5, the margins read against tuner verify's as with
# two whole periods (|error| p90 within 0.03 dB / 0.1 deg of theirs on every break), the deficits move by a
# median 0.000 (p90 0.005; the most, 7.1, on a set near its stability limit), and the run's checks fly 511
# thousand control steps instead of 652.
LOW_BAND_WARMUP_STEPS = WARMUP_PERIODS * PERIOD_STEPS


def _covered(m: dict, second_line_hz: float) -> bool:
    """The loop's gain and phase crossovers (where measured) lie above its second line, the gain crossover in band."""
    if m.get("crossover_below_band"):
        return False
    return all(not (f < second_line_hz) for f in (m["crossover_hz"], m["phase_crossover_hz"]))


def _identify(sim, crit: dict, effective: dict, period_steps: int, order: tuple = DEAL_ORDER,
              warmup_steps: int = WARMUP_PERIODS * PERIOD_STEPS):
    """Fly the interleaved multisine (``warmup_steps`` control steps, then PERIODS measured periods of
    ``period_steps``, the breaks of ``order``) from the hover ``sim`` is in: (loop -> margins, loop -> (f_hz, L),
    loop -> its second line's frequency), or why it failed."""
    from tuner.verify.flights import LOOPS as BREAKS
    from tuner.verify.margins import loop_margins

    ex = design(sim.dt_s, crit, effective, period_steps, order)
    w = int(warmup_steps)
    table = excitation_table(ex, w, period_steps)
    n = len(table)
    # Faded in over the warm-up (half a Hann window): switched on at once, the excitation starts the
    # loops' free responses, which ring for seconds on a lightly damped loop; faded in, they hardly start.
    if FADE_IN and w:
        table[:w] *= (0.5 - 0.5 * np.cos(np.pi * np.arange(w) / w))[:, None]
    start, row0 = sim.steps, sim.rows  # the excitation counts steps since the reset, the record its rows (a restore rewinds the one)
    sim.set_excitation(table, start)
    sim.step(n)
    if sim.crashed:
        return f"crashed during the identification ({sim.crash_reason})"
    a, b = row0 + w, row0 + n
    rates = sim.view("rates_body_rad_s", a, b)  # the record's rows, read in place (no FlightRecord and its meta)
    if not np.all(np.isfinite(rates)) or np.max(np.abs(rates)) > MAX_RATE_RAD_S:
        return f"body rates beyond {MAX_RATE_RAD_S:g} rad/s under small-signal excitation (a limit cycle)"
    margins, responses, second = {}, {}, {}
    # All breaks' spectra in one FFT per signal. Over PERIODS whole periods the H1 estimate of
    # tuner.verify.frequency_response.loop_response, -S_d,uc / S_d,u, is that of the period means: with
    # one period, -U_c/U at each line (the excitation's own DFT cancels).
    cols = [BREAKS[lp] for lp in ex]
    d = table[a - row0:b - row0][:, [c for c, _, _ in cols]]
    u = np.stack([sim.view(field, a, b)[:, axis] for _, axis, field in cols], axis=1)
    per = lambda x: x.reshape(PERIODS, period_steps, x.shape[1]).mean(axis=0)  # noqa: E731
    D, U = np.fft.rfft(per(d), axis=0), np.fft.rfft(per(u), axis=0)
    lines = [np.asarray(ms.lines, dtype=int) for ms in ex.values()]
    with np.errstate(divide="ignore", invalid="ignore"):  # entered once for all breaks
        loop_responses = [-(U[k, j] - D[k, j]) / U[k, j] for j, k in enumerate(lines)]
    for lp, k, response in zip(ex, lines, loop_responses):
        f_hz = k / (period_steps * sim.dt_s)
        try:
            m = loop_margins(f_hz, response, sensitivity=False)  # the search reads GM, PM and crossovers
        except ValueError as exc:
            return f"{lp}: {exc}"
        margins[lp], responses[lp] = _margin_dict(m), (f_hz, response)
        second[lp] = float(f_hz[min(1, len(f_hz) - 1)])
    return margins, responses, second


def excitation_table(ex: dict, warmup_steps: int, period_steps: int) -> np.ndarray:
    """The identification's excitation, one row a control step (sitl.sim.state.EXCITATION_COLUMNS): each break's
    multisine (``ex``: loop -> Multisine) in its column, ``warmup_steps`` of warm-up then PERIODS measured periods.
    The rows are the last of whole periods, so the measured ones are whole periods and the warm-up may be part of
    one (the multisine is periodic: the same signal from any phase on)."""
    from sitl.sim.state import EXCITATION_COLUMNS
    from tuner.verify.flights import LOOPS as BREAKS

    n = int(warmup_steps) + PERIODS * period_steps
    k = -(-n // period_steps)
    table = np.zeros((n, EXCITATION_COLUMNS))
    for lp, ms in ex.items():
        table[:, BREAKS[lp][0]] = ms.signal(k)[k * period_steps - n:]
    return table


def _margin_dict(m) -> dict:
    return {"gain_margin_dB": m.gain_margin_dB, "phase_margin_deg": m.phase_margin_deg,
            "crossover_hz": m.crossover_hz if m.crossover_hz is not None else math.nan,
            "phase_crossover_hz": m.phase_crossover_hz if m.phase_crossover_hz is not None else math.nan,
            "crossover_below_band": bool(m.crossover_below_band)}


def _motor_tau_s(fp) -> float:
    """One time constant for the small-signal lag: the mean of the up and down ones (equal on SIH's motor)."""
    return 0.5 * (fp.motor.tau_up_s + fp.motor.tau_down_s)


def perturbation_factor(name: str, f_hz, dt_s: float, motor_tau_s: float) -> np.ndarray:
    """What perturbation ``name`` multiplies a roll/pitch-rate break's loop response by at f_hz.

    dt_s: the physics step (SIM_LOOP_DELAY counts those). extra_delay: z^-1 (one more step between the
    allocation and the motors). motor_tau_xK:
    the kernel's exact first-order lag, (1 - a) / (z - a) with a = exp(-dt/tau), at tau = K tau over
    the one at tau (sitl.vehicle.motors.motor_lag; both lags sit between the break and the rotors)."""
    z = np.exp(2j * np.pi * np.asarray(f_hz, dtype=float) * dt_s)
    if name == "extra_delay":
        return 1.0 / z
    if name.startswith("inertia_"):
        # the roll/pitch body behind the break is 1/(I s) (the linear and quadratic rotational damping are
        # small beside I s at a rate crossover): I -> k I scales the loop by 1/k
        k = 1.0 + float(name[len("inertia_"):]) / 100.0
        return np.full(np.shape(z), 1.0 / k, dtype=complex)
    if name.startswith("motor_tau_x"):
        k = float(name[len("motor_tau_x"):])

        def lag(tau):
            a = math.exp(-dt_s / tau) if tau > 0 else 0.0
            return (1.0 - a) / (z - a)

        return lag(k * motor_tau_s) / lag(motor_tau_s)
    raise ValueError(f"quick check: no loop factor for the perturbed vehicle {name!r}")


def _noisy(sim) -> bool:
    """Whether the vehicle's IMU has noise or vibration (the effective SIM_GYRO_NOISE / SIM_VIB_GYR_*)."""
    p = sim.params
    return any(float(p[k]) > 0.0 for k in ("SIM_GYRO_NOISE", "SIM_VIB_GYR_1P", "SIM_VIB_GYR_BP"))


def _detrended_rms(a: np.ndarray) -> float:
    """Largest per-column RMS about a straight line (the slow drift back to the hover point is not an oscillation).
    The means as numpy.mean takes them (its sum, then / n), without its per-call checks."""
    n = len(a)
    k, kk = _centred_steps(n)
    a = a - np.add.reduce(a, axis=0) / n
    slope = (k @ a) / kk if n > 1 else np.zeros(a.shape[1])
    a = a - k[:, None] * slope  # numpy.outer(k, slope)'s products
    return float(np.sqrt(np.add.reduce(a ** 2, axis=0) / n).max())


@functools.lru_cache(maxsize=16)
def _centred_steps(n: int) -> tuple[np.ndarray, float]:
    """0..n-1 centred (the least-squares line in closed form) and its square sum (read-only: once per window length)."""
    k = np.arange(n, dtype=float) - 0.5 * (n - 1)
    k.flags.writeable = False
    return k, k @ k


def _free_growth(sim, jitter_rad: float = 0.0) -> str | None:
    """Fly TAIL_S unexcited and compare the roll/pitch attitude motion of its last two windows: a set whose
    closed loop is unstable (measured: a 0.75-Hz position/attitude mode growing e-fold in ~9 s, which the
    margins measured over one short period do not show, since they assume a stable closed loop) rings
    louder in the later window; a stable one decays. None: not growing."""
    n = int(round(TAIL_S / sim.dt_s))
    w = n // 3
    k0 = sim.rows
    sim.step(n)
    if sim.crashed:
        return f"crashed after the identification ({sim.crash_reason})"

    def window(j: int) -> float:  # about a straight line: the slow drift back to the hover point is not an oscillation
        return _detrended_rms(sim.view("euler_rad", k0 + j * w, k0 + (j + 1) * w)[:, :2])

    # floor: above GROWTH_FLOOR_RAD and above NOISE_JITTER_FACTOR x the settled hover's own attitude jitter
    # (gyro noise and vibration keep a noisy vehicle's attitude moving ~1e-3 rad; windows of that
    # stationary jitter come out either way round: half the x500's stable candidates read as growing)
    floor = max(GROWTH_FLOOR_RAD, NOISE_JITTER_FACTOR * jitter_rad)
    early, late = window(1), window(2)
    if not (late > floor and late > GROWTH_RATIO * early):
        return None
    sim.step(CONFIRM_WINDOWS * w)
    if sim.crashed:
        return f"crashed after the identification ({sim.crash_reason})"
    last = window(2 + CONFIRM_WINDOWS)
    if not is_growing(early, late, last, floor):
        return None
    return (f"a growing oscillation after the identification (roll/pitch attitude RMS {early:.2g} -> {late:.2g} -> "
            f"{last:.2g} rad over {(1 + CONFIRM_WINDOWS) * TAIL_S / 3:g} s): the closed loop is unstable")


def is_growing(early: float, late: float, last: float, floor: float) -> bool:
    """Attitude RMS of tail windows (rad): louder in the second than in the first, and still louder than the
    first CONFIRM_WINDOWS windows on (a decaying transient is back below it), above the noise ``floor``."""
    return late > floor and late > GROWTH_RATIO * early and last > floor and last > GROWTH_RATIO * early


def overshoot_deficit(steps: dict, limits: dict) -> float:
    lim = limits.get("max_overshoot_pct")
    if not lim:
        return 0.0
    return sum(max(0.0, s["overshoot_pct"] / lim - 1.0) for s in steps.values())


def _rate_steps(sim, crit: dict, snap, noisy: bool, held_acc_sp):
    """Rate-setpoint steps in acro (outer loops held), as ``tuner verify``'s: each from the hover state
    ``snap`` (Simulation.snapshot/restore, its noise streams included), one axis at a time: roll, pitch and
    yaw on the nominal vehicle, roll and pitch on each of PERTURBED and, on a vehicle with IMU noise, on
    :data:`NOISE_VEHICLE` (each switched in flight: the hover equilibrium does not depend on the motor lag,
    the delay line or the noise level). Over the step's window only: the overshoot and rise are the
    up-step's. The bench holds the hover's collective, the velocity loop's output ``held_acc_sp`` (NED m/s^2).
    Yields (vehicle, loop, figures) as each is flown; figures None: the vehicle crashed (the last).
    Close it (contextlib.closing) to put the vehicle's own constants back when stopping early."""
    from sitl.sim.state import EXCITATION_COLUMNS
    from tuner.verify.flights import bench, hold_collective
    from tuner.verify.step_response import step_metrics

    st = crit["steps"]
    amp = float(st["rate_rad_s"])
    n = int(round(st["rate_window_s"] / sim.dt_s))
    nominal = sim.fp
    acro = bench(nominal, acro=True)
    t = np.concatenate(([0.0], np.arange(1, n + 1) * sim.dt_s))
    nominal_bp = sim.bp

    constants: dict = {}  # vehicle -> its (fp, bp), built once: a rebuilt tuple is keyed afresh by the dispatch

    def fly(v: str, axis: int | None) -> np.ndarray | None:
        sim.restore(snap)
        hold_collective(sim, held_acc_sp)
        if v not in constants:
            constants[v] = (_perturbed_fp(acro, v), _perturbed_bp(nominal_bp, v))
        _fly_as(sim, *constants[v], acro)
        table = np.zeros((n, EXCITATION_COLUMNS))
        if axis is not None:
            table[:, 3 + axis] = amp
        sim.set_excitation(table, sim.steps)
        sim.step(n)
        return None if sim.crashed else np.array(sim.view("rates_body_rad_s", sim.rows - n, sim.rows))

    vehicles = (("nominal", (0, 1, 2)),) + tuple((p, (0, 1)) for p in PERTURBED)
    if noisy:
        vehicles += ((NOISE_VEHICLE, (0, 1)),)
    try:
        # One axis at a time, as tuner verify steps them: roll and pitch in one flight read 1 point more
        # overshoot on the x500 (its motors' up/down lags differ, so the diagonal pair a combined step drives
        # couples through yaw), 3 points on its motor_tau_x1.5 (measured).
        # The response is relative to a twin flight without the step from the same snapshot, which draws
        # the same IMU noise (the difference is the step's own effect, as tuner verify's): a single noisy
        # flight reads the noise's peaks as overshoot (x500 #291: 13-27 % over four SIM_SEEDs where the
        # step's own is 15 %, 16-52 % at noise x3). On a vehicle without noise the hover's rates stand in
        # for the twin (from the settled hover it moves no figure by 0.1 point: ZN and 2 front points).
        rates0 = np.array(snap.state.rate)
        for v, axes in vehicles:
            twin = fly(v, None) if noisy else rates0[None, :]
            if twin is None:
                yield v, None, None
                return
            for axis in axes:
                loop = ("roll_rate", "pitch_rate", "yaw_rate")[axis]
                rates = fly(v, axis)
                if rates is None:
                    yield v, loop, None
                    return
                m = step_metrics(t, np.concatenate(([0.0], rates[:, axis] - twin[:, axis])), amp)
                yield v, loop, {"overshoot_pct": m.overshoot_pct, "rise_time_s": m.rise_time_s}
    finally:
        sim.set_excitation(None)
        sim.fp = nominal
        sim.bp = nominal_bp


def _perturbed_bp(bp, name: str):
    """The body constants of perturbed vehicle ``name``: the inertia tensor scaled (inertia_+-30), else ``bp``."""
    if not name.startswith("inertia_"):
        return bp
    k = 1.0 + float(name[len("inertia_"):]) / 100.0
    return bp._replace(inertia_kg_m2=bp.inertia_kg_m2 * k, inertia_inv=bp.inertia_inv / k)


def _fly_as(sim, fp, bp, base_fp) -> None:
    """Switch ``sim`` in flight to the constants ``fp``, ``bp`` (a perturbed vehicle's, from ``base_fp``'s). A
    longer delay line holds what the motors would have got: the steady hover's commands, not zeros."""
    if fp.loop_delay_steps != base_fp.loop_delay_steps:
        sim.state.u_delay[:] = sim.state.u
    sim.fp, sim.bp = fp, bp


def _perturbed_fp(fp, name: str):
    """The bound constants ``fp`` of perturbed vehicle ``name`` (PERTURBED), to switch to in flight (_fly_as)."""
    from sitl.vehicle.perturbations import perturbed_params

    if name == "nominal" or name.startswith("inertia_"):  # the inertia: _perturbed_bp
        return fp
    if name == NOISE_VEHICLE:  # IMU white noise and vibration x 3 (sitl.vehicle.perturbations)
        from sitl.vehicle.perturbations import SENSOR_NOISE_FACTOR as k

        imu = fp.imu
        return fp._replace(imu=imu._replace(gyro_noise_rad_s=k * imu.gyro_noise_rad_s,
                                            acc_noise_m_s2=k * imu.acc_noise_m_s2, vib=k * imu.vib))
    mot = fp.motor
    over = perturbed_params({"SIM_MOT_TAU_UP": mot.tau_up_s, "SIM_MOT_TAU_DN": mot.tau_down_s,
                             "SIM_LOOP_DELAY": fp.loop_delay_steps}, name)
    if "SIM_LOOP_DELAY" in over:
        fp = fp._replace(loop_delay_steps=int(over["SIM_LOOP_DELAY"]))
    if "SIM_MOT_TAU_UP" in over:
        fp = fp._replace(motor=mot._replace(tau_up_s=float(over["SIM_MOT_TAU_UP"]),
                                            tau_down_s=float(over["SIM_MOT_TAU_DN"])))
    return fp
