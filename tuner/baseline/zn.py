"""The paper's Ziegler-Nichols baseline, automated on the simulation (paper, section Test Cases).

Per loop, from the innermost out (rate, attitude, horizontal and vertical
velocity, horizontal position, altitude): set I = D = 0, raise the loop gain
until the response to a small step shows a sustained oscillation of nearly
constant amplitude, read the ultimate gain K_u and period T_u, and apply the
Ziegler-Nichols formulas. Each loop is tuned with the loops inside it already at
their Ziegler-Nichols gains and the loops outside at the vehicle's defaults.

Mapping onto PX4's cascade:

* PID loops (rate, horizontal and vertical velocity): K_p = 0.6 K_u,
  T_i = T_u / 2 (K_i = K_p / T_i), T_d = T_u / 8 (K_d = K_p T_d).
* P-only loops (PX4's attitude and position loops have no I or D): the
  Ziegler-Nichols rule for a P controller, K_p = 0.5 K_u.
* The rate loop is PX4's ideal form, K (P e + I integral(e) - D de/dt), and on this
  airframe ``MC_ROLLRATE_P``'s hard limit (0.5) keeps K P below the ultimate
  gain, so the gain raised is ``MC_ROLLRATE_K`` at the vehicle's P. The result is
  written in the same form: K = 0.6 K_u, P unchanged, I = P / T_i, D = P T_d.
* Where PX4 refuses I = 0 or D = 0 (``MPC_XY_VEL_D_ACC`` >= 0.1, ``MPC_Z_VEL_I_ACC``
  >= 0.2) the hard minimum is used during the test.
* On this vehicle most loops only oscillate far beyond PX4's hard limits (the
  attitude P near 70 where PX4 stops at 12). The search for K_u is a test-bench
  experiment on the plant, so the gain under test is written straight into the
  bound controller constants (``Simulation.fp``), up to ``BENCH_FACTOR`` times
  the hard limit; the *resulting* gains are clipped to the hard limits, since
  the vehicle refuses anything else (each clip is reported per loop).

Sustained oscillation: after the step, the local extrema of the de-meaned
signal give half-cycle amplitudes; the fitted growth of their logarithm over one
period is the decay ratio rho. A loop oscillates sustainedly when rho >= 0.98
with an amplitude above the detection floor; K_u is found by doubling the gain
until that happens and then bisecting in log-gain.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

RHO_SUSTAINED = 0.98  # decay ratio per period counted as "nearly constant amplitude"
BENCH_FACTOR = 64.0  # how far beyond the PX4 hard maximum the bench may raise a gain looking for K_u
BISECTIONS = 7  # log-gain bisection steps once K_u is bracketed (2^-7 of an octave)
SETTLE_S = 6.0  # hover before the step
OBSERVE_S = 14.0  # window after the step in which the oscillation is judged
STEP_ALT_M = 10.0  # hover altitude of the tests


@dataclass(frozen=True)
class Loop:
    name: str
    gain: str  # parameter raised to find K_u
    ties: tuple[str, ...]  # parameters that follow ``gain`` (pitch = roll)
    rule: str  # "pid", "p" or "ideal_pid" (module docstring)
    fp_field: str  # FlightParams field the gain lands in, "group.field" for a gain bundle (flight_params.bind)
    fp_axes: tuple[int, ...]  # its components set by this loop
    p: str = ""  # PID parameter names in PX4
    i: str = ""
    d: str = ""
    tie_pid: tuple[tuple[str, str, str], ...] = ()  # (P, I, D) names of the tied axis
    signal: str = ""  # record signal judged: "<array>:<column>"
    step_enu_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    amp_floor: float = 1e-3  # detection floor of the oscillation amplitude (signal units)


LOOPS: tuple[Loop, ...] = (
    Loop("rate", "MC_ROLLRATE_K", ("MC_PITCHRATE_K",), "ideal_pid", "rate.p", (0, 1), "MC_ROLLRATE_P", "MC_ROLLRATE_I", "MC_ROLLRATE_D",
         (("MC_PITCHRATE_P", "MC_PITCHRATE_I", "MC_PITCHRATE_D"),), "rates_body_rad_s:0", (2.0, 0.0, 0.0), 0.02),
    Loop("attitude", "MC_ROLL_P", ("MC_PITCH_P",), "p", "att.p", (0, 1), "MC_ROLL_P", signal="euler_rad:0", step_enu_m=(2.0, 0.0, 0.0),
         amp_floor=0.005),
    Loop("velocity_xy", "MPC_XY_VEL_P_ACC", (), "pid", "vel.p", (0, 1), "MPC_XY_VEL_P_ACC", "MPC_XY_VEL_I_ACC", "MPC_XY_VEL_D_ACC",
         signal="velocity_ned_m_s:0", step_enu_m=(0.0, 2.0, 0.0), amp_floor=0.01),
    Loop("velocity_z", "MPC_Z_VEL_P_ACC", (), "pid", "vel.p", (2,), "MPC_Z_VEL_P_ACC", "MPC_Z_VEL_I_ACC", "MPC_Z_VEL_D_ACC",
         signal="velocity_ned_m_s:2", step_enu_m=(0.0, 0.0, 2.0), amp_floor=0.01),
    Loop("position_xy", "MPC_XY_P", (), "p", "pos_p", (0, 1), "MPC_XY_P", signal="position_ned_m:0", step_enu_m=(0.0, 2.0, 0.0),
         amp_floor=0.01),
    Loop("position_z", "MPC_Z_P", (), "p", "pos_p", (2,), "MPC_Z_P", signal="position_ned_m:2", step_enu_m=(0.0, 0.0, 2.0),
         amp_floor=0.01),
)


@dataclass
class LoopResult:
    loop: str
    gain_param: str
    k_u: float | None  # ultimate value of ``gain_param`` (None: no sustained oscillation found)
    t_u_s: float | None
    gains: dict[str, float]  # what is written
    clipped: list[str] = field(default_factory=list)
    trials: list[tuple[float, float]] = field(default_factory=list)  # (gain, rho)

    def describe(self) -> str:
        ku = "not found" if self.k_u is None else f"{self.k_u:.4g}"
        tu = "-" if self.t_u_s is None else f"{self.t_u_s:.3f} s"
        gains = ", ".join(f"{k}={v:.4g}" for k, v in self.gains.items())
        clip = f"  (clipped to limits: {', '.join(self.clipped)})" if self.clipped else ""
        return f"{self.loop:>12}: K_u({self.gain_param}) {ku}, T_u {tu} -> {gains}{clip}"


@dataclass
class ZNResult:
    loops: list[LoopResult]
    params: dict[str, float]  # every value written, PX4 names

    def to_dict(self) -> dict:
        return {"loops": [asdict(r) for r in self.loops], "params": dict(self.params)}


def decay_ratio(t_s: np.ndarray, y: np.ndarray, amp_floor: float) -> tuple[float, float | None, float]:
    """(rho, period_s, amplitude) of the oscillation in y(t) (module docstring); rho 0 when none is seen."""
    from scipy.signal import find_peaks

    y = np.asarray(y, dtype=float)
    t = np.asarray(t_s, dtype=float)
    if len(y) < 8 or not np.all(np.isfinite(y)):
        return (math.inf, None, math.inf) if not np.all(np.isfinite(y)) else (0.0, None, 0.0)
    y = y - np.mean(y[len(y) // 2:])
    ext = np.sort(np.r_[find_peaks(y)[0], find_peaks(-y)[0]])
    if len(ext) < 6:
        return 0.0, None, 0.0
    amp = np.abs(np.diff(y[ext])) / 2.0
    t_amp = t[ext][1:]
    period = 2.0 * float(np.mean(np.diff(t[ext])))
    last = float(np.mean(amp[-4:]))
    if last < amp_floor:
        return 0.0, period, last
    keep = amp > 1e-9
    slope = np.polyfit(t_amp[keep], np.log(amp[keep]), 1)[0]
    return float(math.exp(slope * period)), period, last


def _test_mission(step_enu_m) -> dict:
    dx, dy, dz = step_enu_m
    return {"name": "zn_step", "frame": "local_enu", "acceptance_radius_m": 0.3, "cruise_speed_m_s": 5.0,
            "time_limit_s": SETTLE_S + OBSERVE_S + 4.0, "stall_timeout_s": 1000.0,
            "items": [{"type": "waypoint", "x": 0.0, "y": 0.0, "z": STEP_ALT_M, "hold_s": SETTLE_S},
                      {"type": "waypoint", "x": dx, "y": dy, "z": STEP_ALT_M + dz, "hold_s": 1000.0}]}


def _respond(loop: Loop, params: dict, gain: float, vehicle) -> tuple[float, float | None]:
    """Fly the loop's step test with ``params`` and the loop gain at ``gain``; (rho, T) after the step."""
    from sitl.sim.simulation import Simulation
    from sitl.control.nav_state import MODE_MISSION

    sim = Simulation(vehicle=vehicle, params=params, wind=False)
    sim.set_mission(_test_mission(loop.step_enu_m))
    # Bench: the gain goes straight into the bound constants (it may exceed the PX4 limit).
    # For the ideal-form rate loop the constant is K * P.
    scale = float(params[loop.p]) if loop.rule == "ideal_pid" else 1.0
    group, _, field = loop.fp_field.rpartition(".")
    bundle = getattr(sim.fp, group) if group else sim.fp
    values = getattr(bundle, field).copy()
    for axis in loop.fp_axes:
        values[axis] = gain * scale
    bundle = bundle._replace(**{field: values})
    sim.fp = sim.fp._replace(**{group: bundle}) if group else bundle
    sim.arm()
    sim.set_mode(MODE_MISSION)
    sim.run(SETTLE_S + OBSERVE_S + 4.0)
    rec = sim.record()
    if rec.meta.get("crashed"):
        return math.inf, None
    item = rec.mission_item
    after = np.flatnonzero(item >= 1)
    if after.size:
        t0 = rec.t_s[after[0]]
        w = (rec.t_s >= t0 + 0.5) & (rec.t_s <= t0 + OBSERVE_S)
    else:  # never reached the hover point: sluggish, or cycling too hard to climb there; the flight's end says which
        w = rec.t_s >= rec.t_s[-1] - OBSERVE_S
    name, col = loop.signal.split(":")
    y = getattr(rec, name)[:, int(col)]
    rho, period, _ = decay_ratio(rec.t_s[w], y[w], loop.amp_floor)
    return rho, period


def _zeroed(loop: Loop, base: dict) -> dict:
    """I = D = 0 (or the hard minimum where PX4 refuses 0) on the loop and its tied axis."""
    from sitl.params.table import PARAMS

    p = dict(base)
    names = [loop.i, loop.d] + [n for trio in loop.tie_pid for n in trio[1:]]
    for n in names:
        if n:
            p[n] = max(0.0, PARAMS[n].min)
    return p


def find_ultimate(loop: Loop, base: dict, vehicle=None) -> tuple[float | None, float | None, list]:
    """(K_u, T_u, trials) of ``loop.gain`` with ``base`` parameters (I = D = 0 already applied)."""
    from sitl.params.table import PARAMS

    d = PARAMS[loop.gain]
    g_max = BENCH_FACTOR * d.max
    g = max(float(base.get(loop.gain, d.default)), d.min, 1e-3 * d.max)
    trials = []

    def probe(v: float):
        rho, period = _respond(loop, base, v, vehicle)
        trials.append((v, rho))
        return rho >= RHO_SUSTAINED, period

    osc, period = probe(g)
    if osc:  # already oscillating: walk down to bracket
        hi, t_hi = g, period
        lo = g
        while lo > max(d.min, 1e-4 * d.max):
            lo = max(lo / 2.0, d.min)
            osc, period = probe(lo)
            if not osc:
                break
            hi, t_hi = lo, period
        else:
            return hi, t_hi, trials
    else:
        lo = g
        hi = None
        while lo < g_max:
            v = min(lo * 2.0, g_max)
            osc, period = probe(v)
            if osc:
                hi, t_hi = v, period
                break
            lo = v
        if hi is None:
            return None, None, trials
    for _ in range(BISECTIONS):
        mid = math.sqrt(lo * hi)
        osc, period = probe(mid)
        if osc:
            hi, t_hi = mid, period
        else:
            lo = mid
    return hi, t_hi, trials


def _clip(name: str, v: float, clipped: list) -> float:
    from sitl.params.table import PARAMS

    d = PARAMS[name]
    c = min(max(v, d.min), d.max)
    if c != v:
        clipped.append(f"{name} {v:.4g}->{c:.4g}")
    return float(c)


def zn_gains(loop: Loop, k_u: float, t_u: float, base: dict) -> tuple[dict, list]:
    """The Ziegler-Nichols gains of one loop (PX4 names), clipped to the hard limits."""
    clipped: list[str] = []
    out: dict[str, float] = {}
    if loop.rule == "p":
        out[loop.p] = _clip(loop.p, 0.5 * k_u, clipped)
        for t in loop.ties:
            out[t] = out[loop.p]
        return out, clipped
    t_i, t_d = t_u / 2.0, t_u / 8.0
    if loop.rule == "pid":
        kp = 0.6 * k_u
        out[loop.p] = _clip(loop.p, kp, clipped)
        out[loop.i] = _clip(loop.i, kp / t_i, clipped)
        out[loop.d] = _clip(loop.d, kp * t_d, clipped)
        return out, clipped
    # ideal form: K scales P, I, D; P stays, I = P / T_i, D = P T_d
    p = float(base[loop.p])
    k = _clip(loop.gain, 0.6 * k_u, clipped)
    for name in (loop.gain, *loop.ties):
        out[name] = k
    for pn, iname, dn in ((loop.p, loop.i, loop.d), *loop.tie_pid):
        out[pn] = _clip(pn, p, clipped)
        out[iname] = _clip(iname, p / t_i, clipped)
        out[dn] = _clip(dn, p * t_d, clipped)
    return out, clipped


def run_ziegler_nichols(vehicle=None, loops: tuple[Loop, ...] = LOOPS) -> ZNResult:
    """Tune every loop, innermost first; the vehicle's defaults for everything else."""
    import sitl  # noqa: F401  (numba cache configuration)
    from sitl.params.store import ParamStore
    from sitl.vehicle.airframe import load_airframe

    af = load_airframe(vehicle)
    store = ParamStore(af.params)
    base = store.as_dict()
    tuned: dict[str, float] = {}
    results = []
    for loop in loops:
        test_base = _zeroed(loop, {**base, **tuned})
        k_u, t_u, trials = find_ultimate(loop, test_base, vehicle)
        if k_u is None:
            # No sustained oscillation even far beyond the hard limit: no ZN value can be
            # computed, and the loop keeps the vehicle's gains.
            gains = {n: base[n] for n in (loop.p, loop.i, loop.d, *loop.ties) if n}
            clipped = []
        else:
            gains, clipped = zn_gains(loop, k_u, t_u, {**base, **tuned})
        tuned.update(gains)
        results.append(LoopResult(loop.name, loop.gain, k_u, t_u, gains, clipped, trials))
    return ZNResult(results, tuned)


def write_zn_params(path: str | Path, result: ZNResult) -> None:
    from sitl.params.store import write_params_file

    write_params_file(path, result.params, names=list(result.params))
