"""Issue 15's acceptance: the noise front's quietest point against Ziegler-Nichols on the unseen mission.

    .venv/bin/python benchmarks/bench_noise_front.py logs/<noise_front run>     # the acceptance
    .venv/bin/python benchmarks/bench_noise_front.py --params FILE.params      # any gains against ZN
    .venv/bin/python benchmarks/bench_noise_front.py --bound [--space FILE] [--free NAME ...] [--evals N]
    .venv/bin/python benchmarks/bench_noise_front.py --power logs/<run> [--pool 3000-3039] [--n 10]

Vehicle: --vehicle NAME|FILE (default: the run's campaign ``vehicle:``, else paper_quad) and its
baseline --baseline FILE (default configs/baselines/zn_<preset>.params), e.g.
``--params knee.params --vehicle m300 --seeds 2000-2009`` flies an m300 set against zn_m300.params.

Acceptance (a run directory of `tuner run --config configs/campaigns/noise_front.yaml`):
ZN is flown on the run's training mission on the run's flight seeds (its mission time, the
cost's ``mission_time``, aggregated as the run aggregates); the chosen point is the front's (front.jsonl) lowest
``lamax_max_dBA`` among points whose ``mission_time`` is at most 1.15 x that (tuner.objectives.pareto.pick).
It and ZN then fly the unseen test mission in turbulence on ``--seeds`` (default 1000-1009,
checked disjoint from the run's flight seeds); per seed and mean: mission time, completion,
max receiver LAmax, energy-mean SEL, exposed area, energy, mean source SWL, and the
differences, and the paired differences with 95 % intervals (tuner.objectives.paired_stats:
paired t and Hodges-Lehmann, which one decides as the campaign's validation decides). Pass: the chosen point completes every flight, its mean mission time is within
+15 % of ZN's, max LAmax is >= 3 dB lower and energy-mean SEL >= 2 dB lower (means over seeds).

Bound (--bound): what any setting of a search space can give on the unseen mission itself (so an
optimistic bound, flown on --search-seeds, then re-flown on --seeds). One-at-a-time sweeps of
every free parameter over its range (the others at the warm start), then CMA-ES (the tuner's
ask/tell) minimising g = max(dLAmax / 3 dB, dSEL / 2 dB) against ZN with the mission time
within +15 % and completion as penalties: g <= -1 meets both targets; the best point (and the
lowest-LAmax one) re-flown on --seeds against ZN.

Power (--power RUN): can a claim on --n (10) held-out seeds show the front's effect? ZN and every
front point of RUN (verified ones first) fly the unseen mission in turbulence on --pool (default
3000-3039; refused if the run flew any of them). Per point: the mean paired difference of the max
receiver LAmax with its 95 % t interval on the pool, its paired sd, the half-width a 10-seed interval
has at that sd (t(0.975, 9) sd / sqrt 10), the probability that 10 seeds pass the acceptance (mean
<= -1 dB and the interval excluding 0; tuner.objectives.seed_power: normal law, and resampling the
measured differences) and the seeds 80 % needs. Then ZN's seed-to-seed sd, the effect 10 seeds need
at the front's paired sd, the largest reduction any point within +15 % time gives, the windless
flights and the line reference, and per seed what sets the max (when, how high, one event or not). The line reference: the same objectives for
the waypoint lines flown level at hover rpm without turbulence (line_reference). The mechanism lines say
what sets each figure: the receiver with the max LAmax, when the vehicle passes it, how high,
at what rotor speed; the share of the summed receiver exposure flown below 10 m, in climb
(> 1 m/s up) and in descent (> 1 m/s down).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
UNSEEN = REPO / "configs/missions/unseen_test.yaml"
BASELINES = REPO / "configs/baselines"
SPACES = REPO / "configs/search_spaces"
TIME_FACTOR = 1.15  # the issue's +15 % mission time
TARGET_DB = {"lamax_max_dBA": -3.0, "sel_energy_mean_dBA": -2.0}  # the acceptance
EVENT_GAP_S = 5.0  # mechanism(): receivers passed this far apart in time count as another moment of the flight
COLUMNS = ("mission_time_s", "completed", "lamax_max_dBA", "sel_energy_mean_dBA", "exposed_area_m2", "energy_J",
           "avg_swl_dB")


# --- flights ----------------------------------------------------------------------------------

def fly(params: dict, mission, seed: int, wind: bool = True, vehicle=None) -> dict:
    """The COLUMNS of one flight (sitl.simulate with receiver maps; mission time: the limit if not completed)."""
    import sitl
    from sitl.sim.api import summary

    rec = sitl.simulate(mission, params=params, seed=seed, wind=wind, vehicle=vehicle)
    s = summary(rec)
    row = {k: (math.nan if s.get(k) is None else s[k]) for k in COLUMNS if k in s}
    row["completed"] = bool(s["completed"])
    row["mission_time_s"] = s["flight_time_s"] if s["completed"] else float(rec.meta["time_limit_s"])
    return row


def _fly_job(job):
    return fly(*job)


def fly_all(jobs: list, workers: int) -> list[dict]:
    """fly(*job) for every job, ``workers`` processes (1: here)."""
    if workers <= 1:
        return [fly(*j) for j in jobs]
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(_fly_job, jobs))


def mean_row(rows: list[dict]) -> dict:
    out = {k: float(np.mean([r[k] for r in rows])) for k in COLUMNS if k != "completed"}
    out["completed"] = all(r["completed"] for r in rows)
    return out


def deltas(zn: dict, cand: dict) -> dict:
    """Candidate minus ZN: dB for the levels, relative for time and energy."""
    return {"mission_time": cand["mission_time_s"] / zn["mission_time_s"] - 1.0,
            "lamax_max_dBA": cand["lamax_max_dBA"] - zn["lamax_max_dBA"],
            "sel_energy_mean_dBA": cand["sel_energy_mean_dBA"] - zn["sel_energy_mean_dBA"],
            "exposed_area_m2": cand["exposed_area_m2"] - zn["exposed_area_m2"],
            "energy": cand["energy_J"] / zn["energy_J"] - 1.0,
            "avg_swl_dB": cand["avg_swl_dB"] - zn["avg_swl_dB"]}


def verdict(zn: dict, cand: dict) -> dict:
    """The acceptance checks on the mean rows: name -> bool."""
    d = deltas(zn, cand)
    return {"completed": bool(cand["completed"]), "mission time <= +15 %": d["mission_time"] <= TIME_FACTOR - 1.0 + 1e-12,
            "LAmax max <= -3 dB": d["lamax_max_dBA"] <= TARGET_DB["lamax_max_dBA"],
            "SEL energy mean <= -2 dB": d["sel_energy_mean_dBA"] <= TARGET_DB["sel_energy_mean_dBA"]}


def _table_line(seed, who: str, r: dict) -> str:
    return (f"{seed:>6} {who:>5} {r['mission_time_s']:7.2f} {str(r['completed']):>5} {r['lamax_max_dBA']:7.2f} "
            f"{r['sel_energy_mean_dBA']:7.2f} {r['exposed_area_m2']:8.0f} {r['energy_J']:9.0f} {r['avg_swl_dB']:7.2f}")


def paired_line(d) -> str:
    """Mean paired difference with its 95 % t interval (the acceptance's statistic), and Hodges-Lehmann beside it."""
    from tuner.objectives.paired_stats import hodges_lehmann, paired_t

    t, hl = paired_t(d), hodges_lehmann(d)
    return (f"{t['estimate']:+.2f} [{t['low']:+.2f}, {t['high']:+.2f}] (paired t, sd {t['sd']:.2f}, {len(d)} seeds); "
            f"Hodges-Lehmann {hl['estimate']:+.2f} [{hl['low']:+.2f}, {hl['high']:+.2f}]")


def print_comparison(seeds, zn_rows, cand_rows, label: str) -> bool:
    print(f"{'seed':>6} {'who':>5} {'time s':>7} {'done':>5} {'LAmax':>7} {'SEL':>7} {'area m2':>8} {'energy J':>9} "
          f"{'SWL':>7}")
    for s, z, c in zip(seeds, zn_rows, cand_rows):
        print(_table_line(s, "ZN", z))
        print(_table_line(s, label, c))
    zn, cand = mean_row(zn_rows), mean_row(cand_rows)
    print(_table_line("mean", "ZN", zn))
    print(_table_line("mean", label, cand))
    d = deltas(zn, cand)
    print(f"difference ({label} - ZN): mission time {100 * d['mission_time']:+.1f} %, LAmax max {d['lamax_max_dBA']:+.2f} dB, "
          f"SEL energy mean {d['sel_energy_mean_dBA']:+.2f} dB, exposed area {d['exposed_area_m2']:+.0f} m2, "
          f"energy {100 * d['energy']:+.1f} %, mean SWL {d['avg_swl_dB']:+.2f} dB")
    print_paired(zn_rows, cand_rows)
    checks = verdict(zn, cand)
    for name, ok in checks.items():
        print(f"  {'PASS' if ok else 'FAIL'}  {name}")
    return all(checks.values())


PAIRED = (("lamax_max_dBA", "lamax_max_dBA", "dB"), ("mission_time", "mission_time_s", "s"),
          ("energy", "energy_J", "J"), ("sel_energy_mean_dBA", "sel_energy_mean_dBA", "dB"))


def paired_rows(zn_rows: list[dict], cand_rows: list[dict]) -> dict:
    """objective -> tuner.objectives.paired_stats.compare of the per-seed rows (candidate - ZN)."""
    from tuner.objectives.paired_stats import compare as paired

    return {name: paired(name, [z[col] for z in zn_rows], [c[col] for c in cand_rows]) for name, col, _ in PAIRED}


def print_paired(zn_rows: list[dict], cand_rows: list[dict]) -> None:
    """Per objective: the deciding statistic's line, then both intervals."""
    from tuner.objectives.paired_stats import describe

    print("paired differences (candidate - ZN, 95 % intervals):")
    for (name, _, unit), row in zip(PAIRED, paired_rows(zn_rows, cand_rows).values()):
        print(f"  {describe(name, row, unit)}")
        if row.get("difference") is None:
            continue
        t, hl = row["paired_t"], row["hodges_lehmann"]
        print(f"      paired t {t['estimate']:+.4g} [{t['low']:+.4g}, {t['high']:+.4g}], "
              f"Hodges-Lehmann {hl['estimate']:+.4g} [{hl['low']:+.4g}, {hl['high']:+.4g}]")


# --- the front's point -----------------------------------------------------------------------

def quietest(rows, zn_time_s: float, factor: float = TIME_FACTOR):
    """The front row with the lowest lamax_max_dBA among those with mission_time <= factor x zn_time_s."""
    from tuner.objectives.pareto import pick

    # The bound itself counts as within (1.15 x 100 is 114.99999999999999 in floating point).
    return pick(rows, minimize="lamax_max_dBA", maxima={"mission_time": factor * zn_time_s * (1.0 + 1e-12)})


def run_flight_seeds(snapshot: dict) -> list[int]:
    seeds = snapshot.get("flight_seeds") or [snapshot.get("flight_seed", 0)]
    return [int(s) for s in seeds]


def zn_training_time(snapshot: dict, zn: dict) -> float:
    """ZN's mission time (the cost's mission_time) on the run's training mission, aggregated over
    the run's flight seeds as the run aggregates (tuner.objectives.robust)."""
    from dataclasses import replace

    from tuner.backends.base import EvalRequest
    from tuner.backends.evaluation import evaluate_in_process
    from tuner.campaign.config import CampaignConfig
    from tuner.objectives.robust import aggregate

    cfg = CampaignConfig.from_snapshot(snapshot, "campaign.json")
    run_setup = cfg.eval_setup()  # the run's mission, cost, wind, airframe and fixed parameters
    times = [evaluate_in_process(replace(run_setup, seed=seed), EvalRequest(0, zn)).raw["mission_time"]
             for seed in run_flight_seeds(snapshot)]
    return aggregate(times, cfg.aggregate)


# --- mechanism ---------------------------------------------------------------------------------

def mechanism(params: dict, mission, seed: int, vehicle=None) -> dict:
    """What sets the max LAmax and the SEL of one flight (see the module docstring)."""
    import sitl
    from sitl.acoustics import load_config
    from sitl.sim.api import add_acoustics

    cfg = dataclasses.replace(load_config(), keep_series=True)
    rec = sitl.simulate(mission, params=params, seed=seed, acoustics=None, vehicle=vehicle)
    res = add_acoustics(rec, config=cfg)
    g, pos, t = res.grid, rec.position_ned_m, rec.t_s
    north, east = np.meshgrid(g.north_m, g.east_m, indexing="ij")
    keep = np.isfinite(res.sel_dB)
    for p in (pos[0], pos[-1]):
        keep &= (north - p[0]) ** 2 + (east - p[1]) ** 2 > cfg.receivers.exclude_radius_m ** 2
    i, j = np.unravel_index(np.argmax(np.where(keep, res.lafmax_dB, -np.inf)), keep.shape)
    slant = np.sqrt((pos[:, 0] - g.north_m[i]) ** 2 + (pos[:, 1] - g.east_m[j]) ** 2 + pos[:, 2] ** 2)
    k = int(np.argmin(slant))
    # Summed exposure of the kept receivers, frame by frame, attributed to the vehicle's state then.
    energy = np.zeros(len(res.frame_t_s))
    kept = keep.ravel()
    for f in range(len(energy)):
        s = slice(res.series_ptr[f], res.series_ptr[f + 1])
        m = kept[res.series_cell[s]]
        energy[f] = np.sum(10.0 ** (0.1 * res.series_spla_dB[s][m].astype(float))) * res.frame_duration_s[f]
    row = np.clip(np.searchsorted(t, res.frame_t_s), 0, len(t) - 1)
    height, climb = -pos[row, 2], -rec.velocity_ned_m_s[row, 2]
    share = lambda m: float(energy[m].sum() / energy.sum())  # noqa: E731
    # Is the max one event? The loudest receiver passed (closest approach) at least EVENT_GAP_S apart from it.
    ki, kj = np.nonzero(keep)
    sub = slice(None, None, 10)
    pt, tt = pos[sub], t[sub]
    tca = np.empty(len(ki))
    for c0 in range(0, len(ki), 500):
        c = slice(c0, c0 + 500)
        d2 = ((pt[None, :, 0] - g.north_m[ki[c]][:, None]) ** 2 + (pt[None, :, 1] - g.east_m[kj[c]][:, None]) ** 2
              + pt[None, :, 2] ** 2)
        tca[c] = tt[np.argmin(d2, axis=1)]
    lv = res.lafmax_dB[ki, kj]
    apart = np.abs(tca - t[k]) >= EVENT_GAP_S
    nxt = int(np.argmax(np.where(apart, lv, -np.inf))) if apart.any() else None
    return {"lamax_dBA": float(res.lafmax_dB[i, j]), "receiver_ne_m": (float(g.north_m[i]), float(g.east_m[j])),
            "next_dBA": math.nan if nxt is None else float(lv[nxt]), "next_t_s": math.nan if nxt is None else float(tca[nxt]),
            "flight_time_s": float(t[-1]),
            "t_s": float(t[k]), "height_m": float(-pos[k, 2]), "slant_m": float(slant[k]),
            "speed_m_s": float(np.linalg.norm(rec.velocity_ned_m_s[k])), "rpm": float(rec.rotor_rpm[k].mean()),
            "swl_dBA": float(rec.arrays["source_swl_dBA"][k]), "hover_rpm_mean": float(rec.rotor_rpm.mean()),
            "below_10m": share(height < 10.0), "climb": share(climb > 1.0), "descent": share(climb < -1.0)}


def print_mechanism(label: str, m: dict) -> None:
    print(f"  {label}: max LAmax {m['lamax_dBA']:.1f} dBA at receiver N{m['receiver_ne_m'][0]:.0f} E{m['receiver_ne_m'][1]:.0f}, "
          f"passed at t = {m['t_s']:.1f} s, {m['height_m']:.1f} m up ({m['slant_m']:.1f} m slant), {m['speed_m_s']:.1f} m/s, "
          f"{m['rpm']:.0f} rpm, source {m['swl_dBA']:.1f} dBA (flight mean {m['hover_rpm_mean']:.0f} rpm); "
          f"exposure below 10 m {100 * m['below_10m']:.0f} %, in climb {100 * m['climb']:.0f} %, "
          f"in descent {100 * m['descent']:.0f} %; loudest other moment (>= {EVENT_GAP_S:g} s apart) "
          f"{m['next_dBA']:.1f} dBA at t = {m['next_t_s']:.1f} s")


# --- the line reference ----------------------------------------------------------------------------

def line_reference(mission, zn: dict, time_s: float, vehicle=None) -> dict:
    """Receiver objectives of an ideal flight: the straight lines between the mission's waypoints
    at constant speed (total time ``time_s``), level, every rotor at the windless hover's rpm,
    thrust and torque (ZN gains on configs/missions/hover.yaml). Perfect tracking at hover thrust,
    no turbulence: the reference a flight on the lines is measured against (steady level flight
    needs the weight's thrust; the lines fix each receiver's closest distance). Not a strict floor:
    a descent needs less than hover rpm, and the jerk-limited trajectory can stay above a
    descending line."""
    import sitl
    from sitl.acoustics.geometry import rotor_geometry
    from sitl.acoustics.receivers import receiver_objectives

    hover = sitl.simulate(REPO / "configs/missions/hover.yaml", params=zn, wind=False, acoustics=None, vehicle=vehicle)
    hold = (hover.t_s > 15.0) & (hover.t_s < 35.0)
    per_rotor = {k: np.median(getattr(hover, k)[hold], axis=0) for k in ("rotor_rpm", "rotor_thrust_N", "rotor_torque_Nm")}
    meta = sitl.simulate(mission, params=zn, duration=0.1, acoustics=None, vehicle=vehicle).meta
    wps = np.vstack([np.zeros(3), np.array(meta["waypoints_ned_m"], dtype=float)])
    seg = np.linalg.norm(np.diff(wps, axis=0), axis=1)
    along = np.r_[0.0, np.cumsum(seg)]
    dt = float(meta.get("dt_s", 0.008))
    t = np.arange(0.0, time_s + dt / 2, dt)
    s_m = t / time_s * along[-1]
    pos = np.column_stack([np.interp(s_m, along, wps[:, k]) for k in range(3)])
    n = len(t)
    rec = {"t_s": t, "position_ned_m": pos, "quaternion_wxyz": np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
           **{k: np.tile(v, (n, 1)) for k, v in per_rotor.items()}}
    out = receiver_objectives(rec, geometry=rotor_geometry(meta), loudness=False)
    out["hover_rpm"] = float(np.mean(per_rotor["rotor_rpm"]))
    return out


# --- the bound ---------------------------------------------------------------------------------

def bound_space(space_path: Path | None, free: list[str], zn: dict, vehicle=None):
    """The search space of the bound: a space file, plus ``free`` PX4 names over their table limits."""
    from sitl.params.table import PARAMS
    from tuner.campaign.config import load_space_data, load_yaml
    from tuner.space.search_space import SearchSpace

    data = {"parameters": {}}
    if space_path is not None:
        data = load_space_data(load_yaml(space_path, "search space file"), space_path, "search space")
    for spec in free:
        name, _, rng = spec.partition("=")
        if name not in PARAMS:
            raise SystemExit(f"bench_noise_front: error: --free {spec!r}: unknown PX4 parameter {name!r}")
        lo, hi = (float(v) for v in rng.split(":")) if rng else (PARAMS[name].min, PARAMS[name].max)
        data["parameters"][name] = {"lower": lo, "upper": hi}
    warm = dict(data.get("warm_start") or {})
    base = {**_vehicle_defaults(vehicle), **zn}
    for name, r in data["parameters"].items():
        warm.setdefault(name, min(max(base[name], r["lower"]), r["upper"]))
    data["warm_start"] = warm
    return SearchSpace.from_dict(data, source=str(space_path or "--free"))


def baseline_path(vehicle, baseline: str | None) -> Path:
    """--baseline, else the preset's shipped Ziegler-Nichols file configs/baselines/zn_<preset>.params."""
    if baseline:
        return Path(baseline)
    from sitl.vehicle.airframe import resolve_vehicle

    path = BASELINES / f"zn_{resolve_vehicle(vehicle).stem}.params"
    if not path.is_file():
        raise SystemExit(f"bench_noise_front: error: no baseline {path.relative_to(REPO)} for vehicle {vehicle!r}: "
                         "give --baseline FILE")
    return path


def _zn_params(path: Path) -> dict:
    from sitl.params.store import read_params_file

    return read_params_file(path)


def default_space(vehicle) -> Path | None:
    """The vehicle's noise-extended space: noise_extended_<preset>.yaml, paper_quad's noise_extended.yaml."""
    from sitl.vehicle.airframe import resolve_vehicle

    stem = resolve_vehicle(vehicle).stem
    path = SPACES / ("noise_extended.yaml" if stem == "paper_quad" else f"noise_extended_{stem}.yaml")
    return path if path.is_file() else None


def _vehicle_defaults(vehicle=None) -> dict:
    from sitl.params.table import PARAMS
    from sitl.vehicle.airframe import load_airframe

    return {**{k: p.default for k, p in PARAMS.items()}, **load_airframe(vehicle).params}


def target_ratio(zn: dict, cand: dict) -> float:
    """g = max(dLAmax / 3 dB, dSEL / 2 dB) (<= -1: both targets met), plus penalties for slow or failed flights."""
    d = deltas(zn, cand)
    g = max(d["lamax_max_dBA"] / -TARGET_DB["lamax_max_dBA"], d["sel_energy_mean_dBA"] / -TARGET_DB["sel_energy_mean_dBA"])
    over = max(0.0, d["mission_time"] - (TIME_FACTOR - 1.0))
    return g + 10.0 * over + (0.0 if cand["completed"] else 10.0)


def run_bound(args) -> None:
    from tuner.optimizers import make_optimizer

    vehicle = args.vehicle
    space_path = Path(args.space) if args.space else default_space(vehicle)
    zn = _zn_params(baseline_path(vehicle, args.baseline))
    space = bound_space(space_path, args.free, zn, vehicle)
    mission = str(UNSEEN)
    seeds = args.search_seeds
    zn_rows = fly_all([(zn, mission, s, True, vehicle) for s in seeds], args.workers)
    zn_mean = mean_row(zn_rows)
    print(f"bound on {UNSEEN.name} in turbulence, search seeds {seeds}, space {space_path or '(none)'} + {args.free}: "
          f"{space.dim} free parameters")
    print(f"ZN: mission time {zn_mean['mission_time_s']:.2f} s, LAmax max {zn_mean['lamax_max_dBA']:.2f} dBA, "
          f"SEL energy mean {zn_mean['sel_energy_mean_dBA']:.2f} dBA, energy {zn_mean['energy_J']:.0f} J")
    print_mechanism("ZN", mechanism(zn, mission, seeds[0], vehicle))
    floor = line_reference(mission, zn, zn_mean["mission_time_s"], vehicle)
    print(f"line reference (the waypoint lines in ZN's time, level, at the hover's {floor['hover_rpm']:.0f} rpm): "
          f"LAmax max {floor['lamax_max_dBA']:.2f} dBA ({floor['lamax_max_dBA'] - zn_mean['lamax_max_dBA']:+.2f} dB vs ZN), "
          f"SEL energy mean {floor['sel_energy_mean_dBA']:.2f} dBA "
          f"({floor['sel_energy_mean_dBA'] - zn_mean['sel_energy_mean_dBA']:+.2f} dB)")
    warm = space.warm_start

    def cand_params(u):
        return {**zn, **space.to_params(np.clip(u, 0.0, 1.0))}

    if args.sweep_points > 1:
        print(f"one-at-a-time sweeps (others at the warm start; seed {seeds[0]}): value -> time %, dLAmax, dSEL dB")
        jobs, labels = [], []
        for k, name in enumerate(space.names):
            for u in np.linspace(0.0, 1.0, args.sweep_points):
                x = warm.copy()
                x[k] = u
                p = cand_params(x)
                jobs.append((p, mission, seeds[0], True, vehicle))
                labels.append((name, p[name]))
        z0 = zn_rows[0]
        for (name, value), r in zip(labels, fly_all(jobs, args.workers)):
            d = deltas(z0, r)
            print(f"  {name:>18} {value:10.4g}: {100 * d['mission_time']:+6.1f} % {'' if r['completed'] else '(not completed) '}"
                  f"{d['lamax_max_dBA']:+6.2f} {d['sel_energy_mean_dBA']:+6.2f}")
    opt = make_optimizer("cmaes", space.dim, args.seed, warm_start=warm, budget=args.evals)
    best = {"g": (math.inf, None, None), "lamax_max_dBA": (math.inf, None, None), "sel_energy_mean_dBA": (math.inf, None, None)}
    while opt.n_told < args.evals:
        cands = opt.ask()[: args.evals - opt.n_told]
        jobs = [(cand_params(c.x), mission, s, True, vehicle) for c in cands for s in seeds]
        rows = fly_all(jobs, args.workers)
        scores = []
        for i, c in enumerate(cands):
            r = mean_row(rows[i * len(seeds):(i + 1) * len(seeds)])
            g = target_ratio(zn_mean, r)
            scores.append(g)
            d = deltas(zn_mean, r)
            feasible = r["completed"] and d["mission_time"] <= TIME_FACTOR - 1.0
            for key, v in (("g", g), ("lamax_max_dBA", d["lamax_max_dBA"]), ("sel_energy_mean_dBA", d["sel_energy_mean_dBA"])):
                if feasible and v < best[key][0]:
                    best[key] = (v, cand_params(c.x), d)
        opt.tell([c.id for c in cands], scores)
        print(f"  {opt.n_told:4d} evaluations: best g {best['g'][0]:+.3f}, best dLAmax {best['lamax_max_dBA'][0]:+.2f} dB, "
              f"best dSEL {best['sel_energy_mean_dBA'][0]:+.2f} dB", flush=True)
    opt.close()
    for key, label in (("lamax_max_dBA", "lowest LAmax"), ("sel_energy_mean_dBA", "lowest SEL")):
        v, _, d = best[key]
        if d is not None:
            print(f"{label} within +15 % time (search seeds): dLAmax {d['lamax_max_dBA']:+.2f} dB, "
                  f"dSEL {d['sel_energy_mean_dBA']:+.2f} dB, time {100 * d['mission_time']:+.1f} %")
    g, p, d = best["g"]
    if p is None:
        print("no evaluation completed within +15 % of ZN's mission time")
        return
    faster = line_reference(mission, zn, zn_mean["mission_time_s"] * (1.0 + d["mission_time"]), vehicle)
    print(f"line reference in the best point's time ({100 * d['mission_time']:+.1f} %): LAmax max "
          f"{faster['lamax_max_dBA'] - zn_mean['lamax_max_dBA']:+.2f} dB, SEL energy mean "
          f"{faster['sel_energy_mean_dBA'] - zn_mean['sel_energy_mean_dBA']:+.2f} dB vs ZN")
    print("best point for both targets (g = %.3f on the search seeds):" % g)
    print(json.dumps({k: round(float(p[k]), 6) for k in space.all_names}))
    print_mechanism("best", mechanism(p, mission, seeds[0], vehicle))
    print(f"re-flown on unseen seeds {args.seeds}:")
    compare(p, args.seeds, args.workers, "bound", zn, vehicle)
    quiet = best["lamax_max_dBA"][1]
    if quiet is not p:
        print(f"the lowest-LAmax point of the search, re-flown on unseen seeds {args.seeds}:")
        compare(quiet, args.seeds, args.workers, "quiet", zn, vehicle)


def compare(params: dict, seeds: list[int], workers: int, label: str, zn: dict, vehicle=None) -> bool:
    """``params`` and the baseline ``zn`` on the unseen mission in turbulence on ``seeds``, side by side."""
    mission = str(UNSEEN)
    rows = fly_all([(zn, mission, s, True, vehicle) for s in seeds] + [(params, mission, s, True, vehicle) for s in seeds],
                   workers)
    return print_comparison(seeds, rows[:len(seeds)], rows[len(seeds):], label)


# --- the power bound: can 10 seeds show it? ---------------------------------------------------------

def run_seeds(run: Path, snapshot: dict) -> set[int]:
    """Every seed the run flew: its flight seeds and its validation seeds (validation.json, else the config)."""
    used = set(run_flight_seeds(snapshot))
    vpath = run / "validation.json"
    if vpath.is_file():
        used |= {int(s) for s in json.loads(vpath.read_text(encoding="utf-8")).get("seeds", [])}
    v = snapshot.get("validation") or {}
    if isinstance(v, dict) and isinstance(v.get("seeds"), dict):
        first, count = int(v["seeds"].get("first", 1000)), int(v["seeds"].get("count", 10))
        used |= set(range(first, first + count))
    return used


def verified(run: Path) -> dict[int, bool]:
    """index -> passed, for the sets `tuner verify` checked after the search (summary.json)."""
    path = run / "summary.json"
    if not path.is_file():
        return {}
    res = (json.loads(path.read_text(encoding="utf-8")).get("readiness") or {}).get("results") or []
    return {int(r["index"]): bool(r.get("passed")) for r in res if "index" in r}


def run_power(args) -> None:
    """What a 10-seed claim on the unseen mission can show, from flights on a pool of seeds no search used."""
    from tuner.objectives.paired_stats import paired_t
    from tuner.objectives.pareto import read_front
    from tuner.objectives.seed_power import (bootstrap_pass_rate, effect_for_power, half_width, pass_probability,
                                             seeds_needed)
    from tuner.runs.run_dir import read_config_snapshot

    run = Path(args.power)
    snapshot = read_config_snapshot(run)
    pool, n = args.pool, args.n
    clash = run_seeds(run, snapshot) & set(pool)
    if clash:
        raise SystemExit(f"bench_noise_front: error: --pool seeds {sorted(clash)} were flown by the run {run}")
    vehicle = args.vehicle or snapshot.get("vehicle")
    zn = _zn_params(baseline_path(vehicle, args.baseline))
    rows = read_front(run / "front.jsonl")
    checked = verified(run)
    # verified sets first, then the rest by their training LAmax
    rows.sort(key=lambda r: (not checked.get(r.index, False), r.objectives.get("lamax_max_dBA", math.inf)))
    rows = rows[: args.max_points] if args.max_points else rows
    sets = [("ZN", zn)] + [(f"#{r.index}", {**zn, **snapshot.get("fixed_params", {}), **r.params}) for r in rows]
    mission = str(UNSEEN)
    flown = fly_all([(p, mission, s, True, vehicle) for _, p in sets for s in pool], args.workers)
    k = len(pool)
    per = {name: flown[i * k:(i + 1) * k] for i, (name, _) in enumerate(sets)}
    zl = np.array([r["lamax_max_dBA"] for r in per["ZN"]])
    zt = float(np.mean([r["mission_time_s"] for r in per["ZN"]]))
    print(f"{run}: {len(rows)} front points (verified by tuner verify: "
          f"{', '.join(f'#{i} ' + ('pass' if ok else 'FAIL') for i, ok in checked.items()) or 'none'}); "
          f"unseen mission in turbulence on {k} pool seeds {pool[0]}-{pool[-1]} (none flown by the run); "
          f"claims on n = {n} seeds")
    print(f"ZN: max LAmax {zl.mean():.2f} dBA, seed-to-seed sd {zl.std(ddof=1):.2f} dB "
          f"({zl.min():.1f}-{zl.max():.1f}), mission time {zt:.1f} s")
    print(f"{'set':>7} {'verify':>6} {'time':>7} {'dLAmax [95 % t, pool]':>26} {'sd':>5} {'hw' + str(n):>5} "
          f"{'P(pass)':>7} {'boot':>5} {'seeds80':>7}")
    table = []
    for name, _ in sets[1:]:
        r = per[name]
        d = np.array([c["lamax_max_dBA"] for c in r]) - zl
        dt = float(np.mean([c["mission_time_s"] for c in r])) / zt - 1.0
        done = all(c["completed"] for c in r)
        st = paired_t(d)
        idx = int(name[1:])
        row = {"name": name, "d": d, "dt": dt, "ok": done and dt <= TIME_FACTOR - 1.0 + 1e-12, "t": st,
               "hw": half_width(st["sd"], n), "p": pass_probability(st["estimate"], st["sd"], n),
               "boot": bootstrap_pass_rate(d, n), "need": seeds_needed(st["estimate"], st["sd"]),
               "verify": {True: "pass", False: "FAIL"}.get(checked.get(idx), "-")}
        table.append(row)
        print(f"{name:>7} {row['verify']:>6} {100 * dt:+6.1f}% {st['estimate']:+6.2f} [{st['low']:+5.2f}, {st['high']:+5.2f}]"
              f"{'' if row['ok'] else ' (slow/failed)':>10} {st['sd']:5.2f} {row['hw']:5.2f} {row['p']:7.2f} "
              f"{row['boot']:5.2f} {row['need'] if row['need'] else 'never':>7}")
    fast = [r for r in table if r["ok"]]
    if not fast:
        print("no front point completes the unseen mission within +15 % of ZN's time")
        return
    best = min(fast, key=lambda r: r["t"]["estimate"])
    sds = np.array([r["t"]["sd"] for r in fast])
    sd = float(np.median(sds))
    print(f"paired sd of the {len(fast)} points within +15 %: median {sd:.2f} dB ({sds.min():.2f}-{sds.max():.2f}); "
          f"a {n}-seed 95 % interval's half-width at that sd: t(0.975,{n - 1}) sd / sqrt({n}) = {half_width(sd, n):.2f} dB")
    e50, e80 = effect_for_power(sd, n, 0.5), effect_for_power(sd, n, 0.8)
    print(f"to pass (mean <= -1 dB, interval excluding 0) on {n} seeds at that sd a point needs a true mean of "
          f"{e50:+.2f} dB (half the draws pass) or {e80:+.2f} dB (80 % pass)")
    bt = best["t"]
    print(f"largest mean reduction within +15 %: {best['name']} ({best['verify']}) {bt['estimate']:+.2f} dB "
          f"[{bt['low']:+.2f}, {bt['high']:+.2f}] on the {k} pool seeds, sd {bt['sd']:.2f}, time {100 * best['dt']:+.1f} %")
    print(f"  on {n} seeds it passes with probability {best['p']:.2f} (normal), {best['boot']:.2f} (resampling its "
          f"{k} differences); 80 % needs {best['need'] or 'no number of'} seeds")
    # windless: what the gusts add, and the line reference (waypoint lines, level, hover rpm, no gusts)
    bp = dict(sets)[best["name"]]
    calm = fly_all([(zn, mission, 0, False, vehicle), (bp, mission, 0, False, vehicle)], args.workers)
    line = line_reference(mission, zn, zt, vehicle)
    slow = line_reference(mission, zn, TIME_FACTOR * zt, vehicle)
    print(f"windless (no turbulence): ZN {calm[0]['lamax_max_dBA']:.2f} dBA, {best['name']} {calm[1]['lamax_max_dBA']:.2f} dBA "
          f"({calm[1]['lamax_max_dBA'] - calm[0]['lamax_max_dBA']:+.2f} dB); line reference (the waypoint lines level "
          f"at hover rpm in ZN's time) {line['lamax_max_dBA']:.2f} dBA, {line['lamax_max_dBA'] - zl.mean():+.2f} dB under "
          f"ZN's turbulent mean ({slow['lamax_max_dBA'] - zl.mean():+.2f} dB in +15 % of its time)")
    # what sets the scatter: the moment of each seed's max, and whether it is one event
    m = min(args.mech_seeds, k)
    for name, params in (("ZN", zn), (best["name"], bp)):
        mech = [mechanism(params, mission, s, vehicle) for s in pool[:m]]
        lv = np.array([x["lamax_dBA"] for x in mech])
        gap = np.array([x["lamax_dBA"] - x["next_dBA"] for x in mech])
        late = np.mean([x["t_s"] > x["flight_time_s"] - 15.0 for x in mech])
        rpm = np.array([x["rpm"] for x in mech])
        print(f"  {name} on {m} pool seeds: the max in the last 15 s (final descent to the landing) on {100 * late:.0f} % "
              f"of seeds, at {np.median([x['height_m'] for x in mech]):.1f} m median height; above the loudest other "
              f"moment by {np.median(gap):.1f} dB median ({gap.min():.1f}-{gap.max():.1f}); corr(max LAmax, rotor rpm "
              f"there) {np.corrcoef(lv, rpm)[0, 1]:+.2f}")
    verdict_line = ("reachable" if best["p"] >= 0.5 else "not reliably reachable")
    print(f"verdict: '>= 1 dB with the 95 % interval excluding 0 on {n} seeds' is {verdict_line} with this front "
          f"(best point: P = {best['p']:.2f})")


# --- command line ------------------------------------------------------------------------------

def seed_list(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi) + 1) if hi else [int(lo)])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run", nargs="?", help="run directory of a noise_front campaign (front.jsonl, campaign.json)")
    ap.add_argument("--params", help="fly this .params file against ZN instead of a front's point")
    ap.add_argument("--bound", action="store_true", help="the physical bound on the unseen mission (see above)")
    ap.add_argument("--seeds", type=seed_list, default=seed_list("1000-1009"), help="unseen turbulence seeds (1000-1009)")
    ap.add_argument("--search-seeds", type=seed_list, default=seed_list("900,901"), help="--bound: seeds of the search")
    ap.add_argument("--space", help="--bound: search space file (default configs/search_spaces/noise_extended.yaml, "
                                    "noise_extended_<preset>.yaml for another preset)")
    ap.add_argument("--vehicle", help="preset name or vehicle YAML (default: the run's campaign vehicle, else paper_quad)")
    ap.add_argument("--baseline", help="baseline .params flown against (default configs/baselines/zn_<preset>.params)")
    ap.add_argument("--free", action="append", default=[], metavar="NAME[=LO:HI]",
                    help="--bound: also search this PX4 parameter (default range: its table limits)")
    ap.add_argument("--evals", type=int, default=240, help="--bound: CMA-ES evaluations (240)")
    ap.add_argument("--sweep-points", type=int, default=5, help="--bound: points per one-at-a-time sweep (0: none)")
    ap.add_argument("--seed", type=int, default=0, help="--bound: CMA-ES seed")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--power", metavar="RUN", help="can n held-out seeds show the front's effect? (see above)")
    ap.add_argument("--pool", type=seed_list, default=seed_list("3000-3039"),
                    help="--power: seeds to measure the scatter on (3000-3039; none the run flew)")
    ap.add_argument("--n", type=int, default=10, help="--power: seeds of the claim (10)")
    ap.add_argument("--max-points", type=int, default=0, help="--power: at most this many front points (0: all)")
    ap.add_argument("--mech-seeds", type=int, default=10, help="--power: pool seeds for the mechanism lines (10)")
    args = ap.parse_args(argv)
    from sitl.errors import ConfigError

    try:
        return _main(ap, args)
    except ConfigError as exc:  # a vehicle that does not exist, a bad vehicle file
        print(f"bench_noise_front: error: {exc}", file=sys.stderr)
        return 2


def _main(ap, args) -> int:
    if args.power:
        run_power(args)
        return 0
    if args.bound:
        run_bound(args)
        return 0
    if args.params:
        from sitl.params.store import read_params_file

        zn = _zn_params(baseline_path(args.vehicle, args.baseline))
        print(f"--params {args.params} over {baseline_path(args.vehicle, args.baseline).relative_to(REPO)} "
              f"(vehicle {args.vehicle or 'paper_quad'}) against it on {UNSEEN.name}, seeds {args.seeds}")
        return 0 if compare({**zn, **read_params_file(args.params)}, args.seeds, args.workers, "cand", zn,
                            args.vehicle) else 1
    if not args.run:
        ap.error("give a run directory, --params FILE or --bound")
    from tuner.objectives.pareto import read_front
    from tuner.runs.run_dir import read_config_snapshot

    run = Path(args.run)
    snapshot = read_config_snapshot(run)
    used = set(run_flight_seeds(snapshot))
    if used & set(args.seeds):
        ap.error(f"--seeds {sorted(used & set(args.seeds))} were used in the search (flight seeds {sorted(used)})")
    vehicle = args.vehicle or snapshot.get("vehicle")
    zn = _zn_params(baseline_path(vehicle, args.baseline))
    zn_time = zn_training_time(snapshot, zn)
    rows = read_front(run / "front.jsonl")
    row = quietest(rows, zn_time)
    print(f"{run}: {len(rows)} front points; ZN's training mission time {zn_time:.2f} s (flight seeds {sorted(used)}); "
          f"quietest within +15 %: #{row.index} {json.dumps({k: round(v, 4) for k, v in row.objectives.items()})}")
    params = {**zn, **snapshot.get("fixed_params", {}), **row.params}
    print_mechanism("ZN", mechanism(zn, str(UNSEEN), args.seeds[0], vehicle))
    print_mechanism(f"#{row.index}", mechanism(params, str(UNSEEN), args.seeds[0], vehicle))
    return 0 if compare(params, args.seeds, args.workers, f"#{row.index}", zn, vehicle) else 1


if __name__ == "__main__":
    sys.exit(main())
