"""The readiness check's flights in the SITL: loop identification, step tests, still-air hover.

All three fly the one simulation kernel (:class:`sitl.sim.simulation.Simulation`), in still air,
from the ground: take off to ``HOVER_ALT_M`` and hold there.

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
  without the step.
* Hover: ``configs/missions/hover.yaml`` as the tuner flies it, in still air, for the limit-cycle check.
"""
from __future__ import annotations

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
            v = sim.view("velocity_ned_m_s", sim.rows - window, sim.rows)
            x = sim.view("position_ned_m", sim.rows - window, sim.rows)
            # the drift (the window's mean velocity), not the largest sample: on a noisy vehicle the
            # velocity jitters by more than the threshold in a hover that does not move (m300, noise x3)
            speed = float(np.linalg.norm(np.mean(v, axis=0)))
            err = float(np.max(np.linalg.norm(x - target, axis=1)))
            if speed < SETTLE_SPEED_M_S and err < SETTLE_POS_M:
                return sim.time_s - t0
        if sim.time_s - t0 >= max_s:
            raise NotSettled(f"no steady hover {max_s:g} s after reaching the hover point (drift "
                             f"{speed * 1000:.1f} mm/s, position error up to {err * 100:.1f} cm over the last "
                             f"{SETTLE_WINDOW_S:g} s; steady: < {SETTLE_SPEED_M_S * 1000:g} mm/s and "
                             f"< {SETTLE_POS_M * 100:g} cm)")
        sim.step(window)


def _hover_mission() -> dict:
    return {"name": "verify_hover", "frame": "local_enu", "acceptance_radius_m": 0.5, "time_limit_s": 1.0e5,
            "stall_timeout_s": 1.0e5,
            "items": [{"type": "takeoff", "alt": HOVER_ALT_M},
                      {"type": "waypoint", "x": 0.0, "y": 0.0, "z": HOVER_ALT_M, "hold_s": 1.0e5}]}


def hover_sim(params: dict, vehicle, max_climb_s: float = 30.0):
    """A Simulation settled in still-air hover at the hover point (FlightFailed if it does not get there)."""
    from sitl.control.nav_state import MODE_MISSION
    from sitl.sim.simulation import Simulation

    sim = Simulation(vehicle=vehicle, params=params, wind=False, full_record=True)
    sim.set_mission(_hover_mission())
    sim.arm()
    sim.set_mode(MODE_MISSION)
    chunk = int(round(0.5 / sim.dt_s))
    while sim.waypoints_reached < 1 and sim.time_s < max_climb_s and not sim.ended:
        sim.step(chunk)
    _check(sim, "climb to the hover point")
    if sim.waypoints_reached < 1:
        raise FlightFailed(f"did not reach the {HOVER_ALT_M:g} m hover point in {max_climb_s:g} s")
    settle(sim, (0.0, 0.0, -HOVER_ALT_M))
    return sim


class SettledHover:
    """One settled hover (:func:`hover_sim`), flown once and handed out again for each experiment:
    calling it restores the settled state (Simulation.snapshot/restore), the vehicle's own bound
    constants and no excitation. The record keeps growing across experiments: index it by ``sim.rows``."""

    def __init__(self, params: dict, vehicle, settle_params: dict | None = None):
        """``settle_params``: fly the settle with these instead and switch to ``params``' bound constants once
        settled. For a sensor-noise perturbation: the steady-hover test is a threshold on drift and position
        error that 3x noise alone breaks (m300: 8-29 mm/s of noise-driven wander against 5), while the
        settled state itself does not depend on the noise; the experiments then fly with the 3x noise."""
        self.sim = hover_sim(settle_params if settle_params is not None else params, vehicle)
        if settle_params is not None:  # set in flight, as over MAVLink: the gains rebound, the state kept
            self.sim.set_params({k: v for k, v in params.items() if settle_params.get(k) != v})
        self.fp = self.sim.fp
        self.snap = self.sim.snapshot()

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


def bench(fp, acro: bool):
    """The bound constants with the outer loops held (and, for acro, the attitude loop open)."""
    zero3 = np.zeros(3)
    fp = fp._replace(pos_p=zero3.copy(), vel=fp.vel._replace(p=zero3.copy(), i=zero3.copy(), d=zero3.copy()))
    if acro:
        fp = fp._replace(att=fp.att._replace(p=zero3.copy()))
    return fp


def step_tests(make_hover, loops: tuple[str, ...], rate_step_rad_s: float, attitude_step_rad: float,
               rate_window_s: float, attitude_window_s: float) -> dict[str, StepSignals]:
    """One step per loop, each measured over its window from a settled hover (``make_hover()``: e.g. a
    :class:`SettledHover`, the same settled state each time).

    The response is the difference to a twin flight on the same bench without the step (one per bench:
    acro for the rate steps, held outer loops for the attitude steps): the step's own effect, without
    whatever slow motion the hover still has. A rate step is a doublet (up for the window, down as
    long: a pilot's roll-and-back); an attitude step is up for the window, then back to 0.
    """
    from sitl.sim.state import EXCITATION_COLUMNS

    def fly(name: str, amp: float, rate: bool, window_s: float, scale: float):
        sim = make_hover()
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


def hover_flight(params: dict, vehicle, skip_s: float = 3.0):
    """``configs/missions/hover.yaml`` in still air: (rates_body_rad_s, motor_cmd_norm, dt_s) of its hold,
    less the first ``skip_s`` after arriving."""
    from sitl.control.nav_state import MODE_MISSION
    from sitl.sim.simulation import Simulation

    sim = Simulation(vehicle=vehicle, params=params, wind=False, full_record=True)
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
