"""Acoustics speed: emission for one 150-s flight (dt 0.008 s, 18 750 steps) and the 1 m-grid
ground map of the whole mission.

Targets (issue 3): emission adds at most 20 % to the simulation-core benchmark (one 150-s
flight, bench_simulation.py, measured in the same run); the ground map of a 150-s mission <= 1 s.
Issue 10: `sitl.simulate` of the composite mission with ground maps <= 2x the same call with
source spectra only, both next to the bare kernel (acoustics=None), all measured in this run
(CPU time of this process, median of --repeat, so that other load on the machine counts less).
Issue 15: the receiver objectives (sitl.acoustics.receivers, from the maps) add at most 25 % to
an evaluation; printed without and with the loudness (mosqito), against the same calls.

The flight is synthesised (the composite training mission flown at 5 m/s along straight
legs with 2-s smoothed corners, attitude from the acceleration, rotor speeds from the
thrust: ~1600-2200 rpm) unless --record gives a saved flight record (.npz).

    .venv/bin/python benchmarks/bench_acoustics.py [--record FILE] [--repeat 5]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
# The composite training mission (configs/missions/composite_train.yaml), local ENU, m.
WAYPOINTS_ENU = [(0, 0, 0), (10, 10, 70), (90, 10, 70), (90, 90, 90), (10, 90, 20), (50, 50, 40), (60, 60, 40),
                 (70, 70, 80), (80, 80, 40), (10, 10, 1)]
MASS_KG, G = 5.2, 9.81
RPM_HOVER, Q_HOVER = 1694.0, 0.47  # hover speed of the paper's rotor; torque from ~84 W shaft power


def synthetic_flight(duration_s=150.0, dt=0.008, speed=5.0, seed=0) -> dict:
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / dt))
    t = dt * np.arange(1, n + 1)
    wp = np.array([(y, x, -z) for x, y, z in WAYPOINTS_ENU], dtype=float)  # ENU -> NED
    seg = np.linalg.norm(np.diff(wp, axis=0), axis=1)
    s = np.minimum(speed * t, seg.sum())
    cum = np.r_[0.0, np.cumsum(seg)]
    pos = np.stack([np.interp(s, cum, wp[:, k]) for k in range(3)], axis=1)
    w = int(2.0 / dt)  # 2-s corner smoothing: accelerations up to ~2.5 m/s^2
    kern = np.ones(w) / w
    pos = np.stack([np.convolve(np.pad(pos[:, k], (w, w), mode="edge"), kern, mode="same")[w:-w]
                    for k in range(3)], axis=1)
    acc = np.gradient(np.gradient(pos, dt, axis=0), dt, axis=0)
    force = MASS_KG * (acc - np.array([0.0, 0.0, G]))  # thrust vector needed, NED
    f_mag = np.linalg.norm(force, axis=1)
    zb = -force / f_mag[:, None]  # body z axis (thrust along -z)
    # Quaternion taking NED z onto zb with zero yaw (shortest rotation).
    axis = np.cross(np.array([0.0, 0.0, 1.0]), zb)
    sin_a = np.linalg.norm(axis, axis=1)
    ang = np.arctan2(sin_a, zb[:, 2])
    axis = axis / np.maximum(sin_a, 1e-12)[:, None]
    q = np.c_[np.cos(ang / 2), axis * np.sin(ang / 2)[:, None]]
    t_hover = MASS_KG * G / 4.0
    f_rotor = np.clip(f_mag / 4.0, 0.85 * t_hover, 1.7 * t_hover)  # ~1560-2210 rpm
    thrust = f_rotor[:, None] * (1.0 + 0.03 * rng.standard_normal((n, 4)))
    rpm = RPM_HOVER * np.sqrt(np.maximum(thrust, 0.0) / t_hover)
    torque = Q_HOVER * (rpm / RPM_HOVER) ** 2
    return {"t_s": t, "position_ned_m": pos, "quaternion_wxyz": q, "rotor_rpm": rpm, "rotor_thrust_N": thrust,
            "rotor_torque_Nm": torque}


def load_record(path) -> dict:
    with np.load(path) as z:
        return {k: z[k] for k in ("t_s", "position_ned_m", "quaternion_wxyz", "rotor_rpm", "rotor_thrust_N",
                                  "rotor_torque_Nm")}


def best_of(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", help="flight record .npz instead of the synthetic flight")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    from sitl.acoustics.config import load_config
    from sitl.acoustics.emission import source_spectra
    from sitl.acoustics.flight import FlightAcoustics, analyse_flight, emission_model_for, summary_fields
    from sitl.acoustics.geometry import RotorGeometry
    from sitl.acoustics.grid import ReceiverGrid

    rec = load_record(args.record) if args.record else synthetic_flight()
    n = rec["t_s"].shape[0]
    cfg = load_config()
    geo = RotorGeometry.quad("plus", 0.32)
    t0 = time.perf_counter()
    model = emission_model_for(cfg, geo)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    source_spectra(rec["rotor_rpm"][:10], rec["quaternion_wxyz"][:10], model, rec["rotor_thrust_N"][:10],
                   rec["rotor_torque_Nm"][:10])
    analyse_flight(rec["t_s"][:200], rec["position_ned_m"][:200], rec["quaternion_wxyz"][:200],
                   rec["rotor_rpm"][:200], rec["rotor_thrust_N"][:200], rec["rotor_torque_Nm"][:200],
                   geometry=geo, config=cfg)
    t_jit = time.perf_counter() - t0

    t_emis, spectra = best_of(lambda: source_spectra(rec["rotor_rpm"], rec["quaternion_wxyz"], model,
                                                     rec["rotor_thrust_N"], rec["rotor_torque_Nm"]), args.repeat)
    pos = rec["position_ned_m"]
    grid = ReceiverGrid.covering(pos[:, 0], pos[:, 1], spacing_m=cfg.grid.spacing_m, radius_m=cfg.grid.radius_m)

    def ground_map():
        acc = FlightAcoustics(model, grid, cfg)
        acc.add(rec["t_s"], pos, rec["quaternion_wxyz"], rec["rotor_rpm"], rec["rotor_thrust_N"],
                rec["rotor_torque_Nm"])
        return acc.result()

    t_total, res = best_of(ground_map, args.repeat)
    n_frames = res.frame_t_s.shape[0]
    print(f"flight: {n} steps, {rec['t_s'][-1] - rec['t_s'][0] + rec['t_s'][1] - rec['t_s'][0]:.1f} s, "
          f"rpm {rec['rotor_rpm'].min():.0f}-{rec['rotor_rpm'].max():.0f}, {model.bands.n} bands "
          f"({model.bands.name}), model {cfg.emission.model}")
    print(f"emission model build (cached per config): {1e3 * t_build:.1f} ms; numba load/compile: {t_jit:.2f} s")
    # The baseline, in this run: bench_simulation's 150-s composite flight (median of 5).
    import statistics
    import sys

    sys.path.insert(0, str(REPO / "benchmarks"))
    from bench_simulation import fly

    fly(True)
    t_sim = statistics.median(fly(True)[0] for _ in range(5))
    print(f"emission, {n} steps x {rec['rotor_rpm'].shape[1]} rotors (source_spectra): {1e3 * t_emis:.1f} ms "
          f"= {100 * t_emis / t_sim:.0f} % of the simulation benchmark measured now ({1e3 * t_sim:.1f} ms for "
          f"150 s; target <= 20 %)")
    print(f"ground map, {grid.n} x {grid.n} cells at {grid.spacing_m:g} m, radius {cfg.grid.radius_m:g} m, "
          f"{n_frames} frames of {cfg.frame_dt_s:g} s (emission + propagation + maps): {t_total:.3f} s "
          f"(target <= 1 s); {res.n_receivers.mean():.0f} receivers per frame")
    print("summary:", {k: round(v, 2) for k, v in summary_fields(res).items()})
    assert spectra.shape == (n, model.bands.n)
    simulate_ratios(args.repeat)


def simulate_ratios(repeat: int) -> dict:
    """sitl.simulate of the composite mission: bare kernel, source spectra only, with maps (CPU ms)."""
    import dataclasses
    import statistics

    import sitl

    mission = REPO / "configs" / "missions" / "composite_train.yaml"
    out = {}
    for label in (None, "source", "maps"):
        sitl.simulate(mission, acoustics=label)
    for _ in range(repeat):  # interleaved, so that a change of load hits all three alike
        for label in (None, "source", "maps"):
            t0 = time.process_time()
            rec = sitl.simulate(mission, acoustics=label)
            out.setdefault(label, []).append(time.process_time() - t0)
    from sitl.acoustics.config import load_config
    from sitl.acoustics.receivers import receiver_objectives
    from sitl.sim.api import add_acoustics

    cfg = load_config()
    quiet = dataclasses.replace(cfg, receivers=dataclasses.replace(cfg.receivers, loudness=False))
    rec = sitl.simulate(mission, acoustics=None)
    res = add_acoustics(rec, maps=True, config=quiet)
    for name, c in (("objectives", quiet), ("objectives+loudness", cfg)):
        receiver_objectives(rec, c, result=res)
        for _ in range(repeat):
            t0 = time.process_time()
            objectives = receiver_objectives(rec, c, result=res)
            out.setdefault(name, []).append(time.process_time() - t0)
    ms = {k: 1e3 * statistics.median(v) for k, v in out.items()}
    print(f"sitl.simulate composite mission ({rec.t_s[-1]:.1f} s flown, CPU ms, median of {repeat}): "
          f"bare kernel {ms[None]:.1f}, source only {ms['source']:.1f}, with maps {ms['maps']:.1f} "
          f"-> maps / source = {ms['maps'] / ms['source']:.2f} (target <= 2); maps add "
          f"{ms['maps'] - ms['source']:.1f} ms")
    print(f"receiver objectives from the maps: {ms['objectives']:.2f} ms without loudness "
          f"(+{100 * ms['objectives'] / ms['maps']:.1f} % of simulate with maps), {ms['objectives+loudness']:.1f} ms "
          f"with N5 and sharpness (+{100 * ms['objectives+loudness'] / ms['maps']:.0f} %); target <= +25 %")
    print("objectives:", {k: round(v, 2) for k, v in objectives.items()})
    return ms


if __name__ == "__main__":
    main()
