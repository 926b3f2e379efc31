"""The readiness check's flights in the SITL: loop identification, step tests, still-air hover.

All three fly the one simulation kernel (:class:`sitl.sim.simulation.Simulation`), in still air. The
identification and the steps start from the converged hover at ``HOVER_ALT_M`` (:func:`hover_equilibrium`),
settled there with the set's own gains; the hover flight takes off from the ground.

* Identification: a multisine added at a loop break (``Simulation.set_excitation``): to the rate
  controller's torque output for the rate loops (roll, pitch, yaw), to the rate setpoint for the
  attitude loops (roll, pitch), one loop after the other, every other loop of the cascade closed as
  in a position-hold hover (PX4 runs its autotune in Position or Altitude mode). The whole schedule
  is one precomputed table the kernel reads, flown in one call. The same on the test bench below
  (``bench``) gives each loop alone: the rate loops in acro, the attitude loops with the outer loops held.
* Step tests, injected in the SITL (no deconvolution), each from a fresh hover: the outer loops
  (position, velocity) are held (their gains zeroed in the bound constants for the test, as a test
  bench would: the attitude setpoint stays where the hover left it, a pilot's centred sticks). A
  rate step is a step of the rate setpoint with the attitude gains zeroed too (Acro mode: the
  setpoint is the step itself). An attitude step of A rad is injected at the rate setpoint as
  MC_*_P x A, which is what the attitude controller adds for a setpoint step of A (small-angle:
  2 sin(A/2) = A within 0.01 % at 0.05 rad). The response is the difference to a twin flight
  without the step. ``hold_collective``: the bench also holds the velocity loop's last output (the
  collective thrust and tilt the hover was flying), not only its integrator's share of it.
* Hover: ``configs/missions/hover.yaml`` as the tuner flies it, in still air, for the limit-cycle check.
"""
from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass

import numpy as np

from sitl.config_dir import CONFIGS
from tuner.verify.excitation import Multisine

HOVER_MISSION = CONFIGS / "missions" / "hover.yaml"
HOVER_ALT_M = 10.0
GAP_S = 1.0  # between two experiments of a schedule
# Steady hover, judged on the state (not a fixed time): a fixed 3 s left the vehicle 14 cm low and climbing
# 3.4 cm/s, and a loop identified there read 5-7 deg more phase margin than settled (measured on a noise
# front point; the vertical integrator of slow sets takes 10-20 s). Held over a window, so that a
# velocity zero crossing of a swing through the setpoint does not count.
SETTLE_SPEED_M_S = 0.005  # |velocity| (climb rate and drift), m/s
SETTLE_POS_M = 0.02  # |position - hover point|, m
SETTLE_WINDOW_S = 0.5
SETTLE_MIN_S = 1.0  # after the waypoint is reached, at least
SETTLE_MAX_S = 30.0  # after the waypoint is reached, at most: a set that never settles is not flown on

# loop name -> (excitation column, axis, record field of the signal at the break)
LOOPS = {
    "roll_rate": (0, 0, "torque_sp_norm"),
    "pitch_rate": (1, 1, "torque_sp_norm"),
    "yaw_rate": (2, 2, "torque_sp_norm"),
    "roll_attitude": (3, 0, "rates_sp_body_rad_s"),
    "pitch_attitude": (4, 1, "rates_sp_body_rad_s"),
}


class FlightFailed(Exception):
    """The vehicle crashed or never reached the hover point: nothing can be measured."""


class NotSettled(FlightFailed):
    """The vehicle reached the hover point but did not come to a steady hover in SETTLE_MAX_S."""


def settle(sim, hover_ned_m, max_s: float | None = None) -> float:
    """Fly ``sim`` (full record, hovering at the point ``hover_ned_m``, local NED, m) on until it is in
    steady hover: over the last SETTLE_WINDOW_S, |mean velocity| < SETTLE_SPEED_M_S and |position error| <
    SETTLE_POS_M. Returns the seconds it took; raises NotSettled after ``max_s`` (None: SETTLE_MAX_S;
    FlightFailed on a crash)."""
    max_s = SETTLE_MAX_S if max_s is None else max_s
    target = np.asarray(hover_ned_m, dtype=float)
    window = max(1, int(round(SETTLE_WINDOW_S / sim.dt_s)))
    t0 = sim.time_s
    sim.run(SETTLE_MIN_S)
    while True:
        _check(sim, "settle")
        if sim.rows >= window:
            speed, err = _unsteadiness(sim, target, window)
            if speed < SETTLE_SPEED_M_S and err < SETTLE_POS_M:
                return sim.time_s - t0
        if sim.time_s - t0 >= max_s:
            raise NotSettled(f"no steady hover {max_s:g} s after reaching the hover point (drift "
                             f"{speed * 1000:.1f} mm/s, position error up to {err * 100:.1f} cm over the last "
                             f"{SETTLE_WINDOW_S:g} s; steady: < {SETTLE_SPEED_M_S * 1000:g} mm/s and "
                             f"< {SETTLE_POS_M * 100:g} cm)")
        sim.step(window)


def _unsteadiness(sim, target_ned_m: np.ndarray, window: int) -> tuple[float, float]:
    """Over the last ``window`` rows: the drift (|mean velocity|, m/s) and the largest position error (m)."""
    v = sim.view("velocity_ned_m_s", sim.rows - window, sim.rows)
    x = sim.view("position_ned_m", sim.rows - window, sim.rows)
    # the drift (the window's mean velocity), not the largest sample: on a noisy vehicle the velocity
    # jitters by more than the threshold in a hover that does not move (m300, noise x3). numpy.mean's and
    # numpy.linalg.norm's own operations without their per-call checks (a settle looks every half second):
    # the sum / n; sqrt(v . v); the rows' sqrt(sum of squares), the largest (sqrt is monotonic)
    mean = np.add.reduce(v, axis=0) / len(v)
    d = x - target_ned_m
    return math.sqrt(mean.dot(mean)), math.sqrt(np.max(np.add.reduce(d * d, axis=1)))


def hover_mission(alt_m: float) -> dict:
    """Take off to ``alt_m`` (m) and hold there: the mission every readiness hover flies."""
    return {"name": "readiness_hover", "frame": "local_enu", "acceptance_radius_m": 0.5, "time_limit_s": 1.0e5,
            "stall_timeout_s": 1.0e5,
            "items": [{"type": "takeoff", "alt": alt_m},
                      {"type": "waypoint", "x": 0.0, "y": 0.0, "z": alt_m, "hold_s": 1.0e5}]}


@functools.lru_cache(maxsize=8)
def _hover_mission(alt_m: float):
    """:func:`hover_mission` as a Mission, parsed once per height (a Mission is immutable; ~50 us a parse, twice
    a quick check)."""
    from sitl.mission.mission import load_mission

    return load_mission(hover_mission(alt_m))


def climb(sim, alt_m: float, max_climb_s: float, chunk_s: float = 0.5) -> None:
    """Fly ``sim`` (on :func:`hover_mission`) until it reaches the hover point; FlightFailed if it does not."""
    chunk = int(round(chunk_s / sim.dt_s))
    while sim.waypoints_reached < 1 and sim.time_s < max_climb_s and not sim.ended:
        sim.step(chunk)
    _check(sim, "climb to the hover point")
    if sim.waypoints_reached < 1:
        raise FlightFailed(f"did not reach the {alt_m:g} m hover point in {max_climb_s:g} s")


# Every experiment starts from the converged still-air hover, reached with the vehicle's own loop gains and
# handed to the set under test. Settled from its own climb instead (settle(): 5 mm/s, 2 cm), a slow vertical
# loop's velocity integrator holds 0.04-0.13 of the 0.16 m/s^2 it converges to, and a rate step read up to
# 8 points more overshoot than from the converged hover (median +3.5 over 56 sets and vehicles: the step then
# flies through a few mm/s of climb or sink, and the rotor's inflow damping differs between the two).
# The converged hover does not depend on the controller's tuning: at rest every loop's error is 0 and its output
# is its integrator, which holds what the vehicle needs (the rate loop's normalised torque, the velocity loop's
# acceleration, m/s^2), not a gain-scaled value; the gains, the integrator and trajectory limits and the gyro
# filters (which pass a constant unchanged; on a noisy vehicle their state forgets the start within the settle)
# only shape how the vehicle gets there. MPC_THR_HOVER is not among them: the integrator holds the rest of it.
START_AT_EQUILIBRIUM = True
TUNING = re.compile(r"MC_(ROLL|PITCH|YAW)RATE_(P|I|D|FF|K)|MC_(ROLL|PITCH|YAW)_P|MC_(RR|PR|YR)_INT_LIM"
                    r"|MPC_(XY|Z)_P|MPC_(XY|Z)_VEL_(P|I|D)_ACC|MPC_XY_CRUISE|MPC_XY_VEL_MAX|MPC_Z_V_AUTO_(UP|DN)"
                    r"|MPC_Z_VEL_MAX_(UP|DN)|MPC_ACC_(HOR|HOR_MAX|UP_MAX|DOWN_MAX)|MPC_JERK_(AUTO|MAX)"
                    r"|MPC_TILTMAX_AIR|MPC_XY_TRAJ_P|MPC_YAWRAUTO_MAX|IMU_GYRO_CUTOFF|IMU_DGYRO_CUTOFF"
                    r"|IMU_GYRO_NF[01]_(FRQ|BW)")
EQUILIBRIUM_HOLD_S = 20.0  # held after settle(): the vehicle's own gains converge well inside that
_EQUILIBRIA: dict = {}


def hover_equilibrium(params: dict, vehicle, alt_m: float, max_climb_s: float = 30.0):
    """The snapshot of the converged still-air hover at ``alt_m`` (m) of the vehicle with ``params`` but its own
    tuning (:data:`TUNING`; its other parameters, the perturbations among them, are the set's): climbed, settled, held
    EQUILIBRIUM_HOLD_S more and stopped where every loop runs at the next step (a multi-rate vehicle's held
    setpoints are all written afresh there). None where the vehicle's own tuning does not hover steadily to the
    end (settle()'s test, over its last window): the set then flies its own climb. Cached per vehicle and other
    parameters (deterministic: a resumed check, or another worker's, starts alike)."""
    from sitl.sim.simulation import Simulation

    other = {k: v for k, v in params.items() if not TUNING.fullmatch(k)}
    key = (repr(vehicle), float(alt_m), tuple(sorted(other.items())))
    if key in _EQUILIBRIA:
        return _EQUILIBRIA[key]
    out = None
    try:
        sim = Simulation(vehicle=vehicle, params=other, wind=False, full_record=True)
        sim.set_mission(_hover_mission(alt_m))
        _arm(sim)
        climb(sim, alt_m, max_climb_s)
        settle(sim, (0.0, 0.0, -alt_m))
        sim.run(EQUILIBRIUM_HOLD_S)
        fp = sim.fp
        every = math.lcm(int(fp.pos_div), int(fp.rate_div))
        while (sim.steps * int(fp.substeps)) % every:
            sim.step(1)
        _check(sim, "hover")
        speed, err = _unsteadiness(sim, np.array([0.0, 0.0, -alt_m]), int(round(SETTLE_WINDOW_S / sim.dt_s)))
        # a tuning that settles and then swings up again (m300 on motor_tau_x1.5: 0.2 m/s after the hold) is no
        # rest to start from
        if speed < SETTLE_SPEED_M_S and err < SETTLE_POS_M:
            out = sim.snapshot()
    except FlightFailed:
        pass
    if len(_EQUILIBRIA) >= 16:
        _EQUILIBRIA.pop(next(iter(_EQUILIBRIA)))
    _EQUILIBRIA[key] = out
    return out


def _arm(sim) -> None:
    from sitl.control.nav_state import MODE_MISSION

    sim.arm()
    sim.set_mode(MODE_MISSION)


def hover_sim(params: dict, vehicle, max_climb_s: float = 30.0, alt_m: float = HOVER_ALT_M,
              chunk_s: float = 0.5, from_climb: bool = False, full_record: bool = True, reuse=None):
    """A Simulation of ``params`` settled in still-air hover at the hover point ``alt_m`` (m) up: from the
    converged hover (:func:`hover_equilibrium`, :data:`START_AT_EQUILIBRIUM`), else (or ``from_climb``) from its
    own climb (``chunk_s`` a look). FlightFailed if it does not get there or does not settle. ``full_record``
    False: a lean record (sitl.sim.record.LEAN_FIELDS; the same flight).

    ``reuse``: a Simulation this function made before, for a caller done with it (its record and state are
    overwritten): where it is of the same vehicle and record and the start is the converged hover, it flies
    this one (Simulation.reload, then the snapshot restored: every value the flight reads is then the
    snapshot's or the parameters', as in a new one), its arrays and state tuple kept (~0.5 ms a quick check)."""
    from sitl.sim.simulation import Simulation

    if reuse is not None and reuse.airframe is _airframe(vehicle) and reuse.full_record == bool(full_record):
        sim = reuse
        sim.reload(params)  # validated as a new one's would be, before anything is flown
    else:
        sim = Simulation(vehicle=vehicle, params=params, wind=False, full_record=full_record)
    start = (hover_equilibrium(params, vehicle, alt_m, max_climb_s) if START_AT_EQUILIBRIUM and not from_climb
             else None)
    if sim is reuse:
        if start is None:
            sim.reset()  # landed at home, as a new one
        else:  # all the restore does not put back: no excitation, no record
            sim.set_excitation(None)
            sim.clear_record()
    sim.set_mission(_hover_mission(alt_m))
    _arm(sim)
    if start is not None:
        sim.restore(start)  # this set's gains from here on; settle() holds it to the same test
    else:
        climb(sim, alt_m, max_climb_s, chunk_s)
    settle(sim, (0.0, 0.0, -alt_m))
    return sim


def _airframe(vehicle):
    from sitl.vehicle.airframe import load_airframe

    return load_airframe(vehicle)


def takeoff_screen(params: dict, vehicle, alt_m: float = HOVER_ALT_M, max_climb_s: float = 30.0,
                   chunk_s: float = 0.5) -> None:
    """FlightFailed unless ``params`` reach a steady hover from their own takeoff (climb, then settle()'s test).
    The converged start measures the small signal only; a set can be stable there and still not recover from
    a large one: an m300 GWO candidate reads every quick-check margin (attitude PM 52 deg) from rest, and from
    its own climb swings at ~1 m/s and never settles (tuner verify, from rest: attitude PM 3 deg, coherence
    0.03). Without a steady hover from a takeoff it is not flight-ready, as before the converged start."""
    if not START_AT_EQUILIBRIUM:
        return  # the experiments themselves start from the climb
    try:
        hover_sim(params, vehicle, max_climb_s, alt_m, chunk_s, from_climb=True, full_record=False)
    except FlightFailed as exc:
        raise type(exc)(f"from its own takeoff: {exc}") from None


class SettledHover:
    """One settled hover (:func:`hover_sim`), flown once and handed out again for each experiment:
    calling it restores the settled state (Simulation.snapshot/restore), the vehicle's own bound
    constants and no excitation. The record keeps growing across experiments: index it by ``sim.rows``."""

    def __init__(self, params: dict, vehicle, settle_params: dict | None = None):
        """``settle_params``: fly the settle with these instead and switch to ``params``' bound constants once
        settled. For a sensor-noise perturbation: the steady-hover test is a threshold on drift and position
        error that 3x noise alone breaks (m300: 8-29 mm/s of noise-driven wander against 5), while the
        settled state itself does not depend on the noise; the experiments then fly with the 3x noise."""
        if settle_params is None:
            self.sim = hover_sim(params, vehicle)
            takeoff_screen(params, vehicle)
        else:  # set in flight, as over MAVLink: the gains rebound, the state kept (the takeoff screened on nominal)
            self.sim = hover_sim(settle_params, vehicle)
            self.sim.set_params({k: v for k, v in params.items() if settle_params.get(k) != v})
        self.fp = self.sim.fp
        self.snap = self.sim.snapshot()
        self.acc_sp = last_acc_sp(self.sim)  # the velocity loop's output at the snapshot, for hold_collective

    def __call__(self):
        sim = self.sim
        sim.set_excitation(None)
        sim.fp = self.fp
        sim.restore(self.snap)
        return sim


def _check(sim, what: str) -> None:
    if sim.crashed:
        raise FlightFailed(f"crashed during the {what} ({sim.crash_reason}) at t = {sim.time_s:.1f} s")


@dataclass
class LoopSignals:
    """The signals at one loop break over the measured periods (warm-up dropped)."""

    loop: str
    d: np.ndarray  # excitation
    u: np.ndarray  # at the break, excitation included (plant input / rate setpoint)
    u_c: np.ndarray  # the controller's output upstream of the break
    y: np.ndarray  # the loop's measured output: body rate (rate loops) or Euler angle (attitude loops), rad(/s)
    t_s: np.ndarray


def identify(sim, loops: tuple[str, ...], excitation: dict[str, Multisine], periods: int,
             warmup_periods: int = 1) -> dict[str, LoopSignals]:
    """Fly one excitation schedule on a hovering ``sim``: each loop in turn, ``warmup_periods`` + ``periods``
    periods of its multisine, GAP_S apart; the signals of the measured periods per loop."""
    from sitl.sim.state import EXCITATION_COLUMNS

    gap = int(round(GAP_S / sim.dt_s))
    start = sim.steps  # the excitation table's row index
    row0 = sim.rows  # the record's (ahead of the steps after a restore)
    plan, rows = [], 0
    for name in loops:
        ms = excitation[name]
        n = (warmup_periods + periods) * ms.period_steps
        plan.append((name, rows, n, ms))
        rows += n + gap
    table = np.zeros((rows, EXCITATION_COLUMNS))
    for name, r0, n, ms in plan:
        table[r0:r0 + n, LOOPS[name][0]] = ms.signal(warmup_periods + periods)
    sim.set_excitation(table, start)
    sim.step(rows)
    sim.set_excitation(None)
    _check(sim, "identification")
    rec = sim.record(copy=False)
    out = {}
    for name, r0, n, ms in plan:
        col, axis, field = LOOPS[name]
        a = row0 + r0 + warmup_periods * ms.period_steps
        b = row0 + r0 + n
        d = table[a - row0:b - row0, col]
        u = np.array(getattr(rec, field)[a:b, axis])
        y = rec.rates_body_rad_s[a:b, axis] if name.endswith("_rate") else rec.euler_rad[a:b, axis]
        out[name] = LoopSignals(name, d, u, u - d, np.array(y), np.array(rec.t_s[a:b]))
    return out


@dataclass
class StepSignals:
    loop: str
    amplitude: float  # rad/s (rate) or rad (attitude)
    t_s: np.ndarray  # from the step
    setpoint: np.ndarray  # the step as flown (relative to before it)
    y: np.ndarray  # response relative to its value at the step


def bench(fp, acro: bool, hold_altitude: bool = False):
    """The bound constants with the outer loops held (and, for acro, the attitude loop open).
    ``hold_altitude``: the vertical position and velocity loops stay closed (PX4's autotune flies in Altitude
    or Position mode); only the horizontal ones are held."""
    zero3 = np.zeros(3)

    def held(gains):
        return np.array([0.0, 0.0, gains[2]]) if hold_altitude else zero3.copy()

    fp = fp._replace(pos_p=held(fp.pos_p), vel=fp.vel._replace(p=held(fp.vel.p), i=held(fp.vel.i), d=held(fp.vel.d)))
    if acro:
        fp = fp._replace(att=fp.att._replace(p=zero3.copy()))
    return fp


def last_acc_sp(sim) -> np.ndarray:
    """The velocity loop's output (acceleration setpoint, NED m/s^2) on the last step ``sim`` flew (full record)."""
    return np.array(sim.view("acceleration_sp_ned_m_s2", sim.rows - 1, sim.rows)[0])


def hold_collective(sim, acc_sp_ned_m_s2) -> None:
    """Make the bench (:func:`bench`: velocity P, I, D zeroed) hold the velocity loop's output at
    ``acc_sp_ned_m_s2``, the hover's last one, instead of its integrator's share of it.

    With the gains zeroed the loop's output is its integrator (plus the trajectory's acceleration, 0 in a
    settled hover), so the whole output goes there: the collective thrust and the tilt stay what the hover
    was flying, as a pilot's throttle held at hover in Acro/Stabilized, however the loop had split it
    between its P, I and D terms (settled from its own climb, the vertical integrator of a slow set held 0.11
    of the 0.16 m/s^2 it converges to, and the bench left the vehicle accelerating up by the difference; from
    the converged hover the two agree to 1e-7). The integrator does not move on the bench (I = 0). State only:
    the same kernel flies it. Why it matters: a few mm/s of climb or sink through a step move its overshoot by
    ~0.9 points per mm/s on paper_quad, as the rotor surrogate has no descent (V < 0 reads as V = 0: a rotor's
    inflow damping is there in climb only)."""
    sim.state.vel_int[:] = acc_sp_ned_m_s2


def step_tests(make_hover, loops: tuple[str, ...], rate_step_rad_s: float, attitude_step_rad: float,
               rate_window_s: float, attitude_window_s: float, held_collective: bool = True
               ) -> dict[str, StepSignals]:
    """One step per loop, each measured over its window from a settled hover (``make_hover()``: e.g. a
    :class:`SettledHover`, the same settled state each time).

    The response is the difference to a twin flight on the same bench without the step (one per bench:
    acro for the rate steps, held outer loops for the attitude steps): the step's own effect, without
    whatever slow motion the hover still has. A rate step is a doublet (up for the window, down as
    long: a pilot's roll-and-back); an attitude step is up for the window, then back to 0.
    ``held_collective``: the bench holds the hover's last velocity-loop output (:func:`hold_collective`;
    ``make_hover.acc_sp`` where it has one, as a :class:`SettledHover` does, else the fresh hover's last row).
    """
    from sitl.sim.state import EXCITATION_COLUMNS

    def fly(name: str, amp: float, rate: bool, window_s: float, scale: float):
        sim = make_hover()
        if held_collective:
            acc = getattr(make_hover, "acc_sp", None)
            hold_collective(sim, last_acc_sp(sim) if acc is None else acc)
        nominal = sim.fp
        axis = LOOPS[name][1]
        n = int(round(window_s / sim.dt_s))
        # the rate setpoint the step adds: the step itself (acro), or the attitude controller's share of it
        d_amp = scale * (amp if rate else float(nominal.att.p[axis]) * amp)
        table = np.zeros((2 * n, EXCITATION_COLUMNS))
        table[:n, 3 + axis] = d_amp
        if rate:
            table[n:, 3 + axis] = -d_amp
        sim.fp = bench(nominal, acro=rate)
        k0 = sim.rows  # the record row of the step (the excitation is indexed by sim.steps)
        sim.set_excitation(table, sim.steps)
        sim.step(2 * n)
        _check(sim, f"{name} step")
        rec = sim.record(copy=False)
        # the record's t is the end of each step; the step acts from the start of step k0
        t = np.array(rec.t_s[k0:k0 + n]) - (rec.t_s[k0] - sim.dt_s)
        return t, np.array(rec.rates_body_rad_s[k0:k0 + n]), np.array(rec.euler_rad[k0:k0 + n])

    twins: dict = {}  # (rate?, window) -> the flight without a step (all zeros: the same for every axis)
    out = {}
    for name in loops:
        axis = LOOPS[name][1]
        rate = name.endswith("_rate")
        amp = rate_step_rad_s if rate else attitude_step_rad
        window = rate_window_s if rate else attitude_window_s
        if (rate, window) not in twins:
            twins[rate, window] = fly(name, amp, rate, window, 0.0)
        t, rates, euler = fly(name, amp, rate, window, 1.0)
        _, rates0, euler0 = twins[rate, window]
        y = (rates - rates0 if rate else euler - euler0)[:, axis]
        out[name] = StepSignals(name, amp, np.r_[0.0, t], np.full(len(t) + 1, amp), np.r_[0.0, y])
    return out


def hover_flight(params: dict, vehicle, skip_s: float = 3.0, wind: bool = False, seed: int = 0):
    """``configs/missions/hover.yaml`` in still air (``wind``: in turbulence, seed ``seed``): (rates_body_rad_s,
    motor_cmd_norm, dt_s) of its hold, less the first ``skip_s`` after arriving."""
    from sitl.control.nav_state import MODE_MISSION
    from sitl.sim.simulation import Simulation

    sim = Simulation(vehicle=vehicle, params=params, wind=wind, seed=seed, full_record=True)
    sim.set_mission(HOVER_MISSION)
    sim.arm()
    sim.set_mode(MODE_MISSION)
    sim.set_stop_on_end(True)
    sim.run(sim.mission.time_limit_s)
    rec = sim.record(copy=False)
    if rec.meta.get("crashed"):
        raise FlightFailed(f"hover.yaml: crashed ({rec.meta.get('crash_reason')})")
    hold = np.flatnonzero(rec.mission_item == 1)
    if not hold.size:
        raise FlightFailed("hover.yaml: the hover point was never reached")
    t = rec.t_s
    w = hold[t[hold] >= t[hold[0]] + skip_s]
    if len(w) < 64:
        raise FlightFailed("hover.yaml: the hold is too short to judge")
    return np.array(rec.rates_body_rad_s[w]), np.array(rec.motor_cmd_norm[w]), sim.dt_s
