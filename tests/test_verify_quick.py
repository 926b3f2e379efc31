"""The quick margin check (tuner.verify.quick) against the full tuner verify, and its campaign key."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sitl.params.store import read_params_file
from tuner.errors import TunerError
from tuner.verify import check as K
from tuner.verify import criteria as C
from tuner.verify.quick import UNFLYABLE, quick_margins

REPO = Path(__file__).resolve().parents[1]
ZN = read_params_file(REPO / "configs/baselines/zn_paper_quad.params")


@pytest.fixture(scope="module")
def crit():
    return C.load_criteria(None)


def _full(params, crit):
    margins, _ = K.measure_loops(params, None, crit)
    return margins


@pytest.mark.parametrize("name,over", [
    ("zn", {}),
    # two random points of the tight space with the yaw gains (a 600-point sweep), margins from 6 to 50 deg
    ("random_a", {"MC_ROLLRATE_P": 0.120387, "MC_ROLLRATE_I": 1.452948, "MC_ROLLRATE_D": 0.00227, "MC_ROLL_P": 11.046867,
                  "MC_YAW_P": 1.966145, "MC_YAWRATE_P": 0.52619, "MC_YAWRATE_I": 1.046383, "MC_YAWRATE_D": 0.005056}),
    ("random_b", {"MC_ROLLRATE_P": 0.103774, "MC_ROLLRATE_I": 1.064765, "MC_ROLLRATE_D": 0.001253, "MC_ROLL_P": 10.013143,
                  "MC_YAW_P": 1.320735, "MC_YAWRATE_P": 0.488, "MC_YAWRATE_I": 0.860147, "MC_YAWRATE_D": 0.002445}),
])
def test_rate_loop_margins_agree_with_full_verify(name, over, crit):
    for k in list(over):
        if "ROLL" in k:
            over[k.replace("ROLL", "PITCH")] = over[k]
    params = {**ZN, **over}
    q = quick_margins(params, None, crit)
    full = _full(params, crit)
    for loop in ("roll_rate", "pitch_rate", "yaw_rate"):
        f, m = full[loop], q.margins[loop]
        assert abs(m["gain_margin_dB"] - f["gain_margin_dB"]) <= 1.0, (name, loop, m, f)
        assert abs(m["phase_margin_deg"] - f["phase_margin_deg"]) <= 5.0, (name, loop, m, f)


# Two sets a GWO-300 search of test case 3 found (history #296: passes tuner verify; #286: its margins
# look fine over one short period, but a 0.75-Hz attitude/position mode grows e-fold in ~9 s).
FLYABLE = {"MPC_XY_P": 1.755605, "MPC_Z_P": 1.016667, "MPC_XY_VEL_P_ACC": 3.973861, "MPC_XY_VEL_I_ACC": 18.465121,
           "MPC_XY_VEL_D_ACC": 0.578249, "MPC_Z_VEL_P_ACC": 6.18449, "MPC_Z_VEL_I_ACC": 2.193501,
           "MPC_Z_VEL_D_ACC": 1.365108, "MC_ROLL_P": 7.24806, "MC_ROLLRATE_P": 0.105375, "MC_ROLLRATE_I": 1.603406,
           "MC_ROLLRATE_D": 0.001905, "MC_YAW_P": 3.824216, "MC_YAWRATE_P": 0.215896, "MC_YAWRATE_I": 0.235559,
           "MC_YAWRATE_D": 0.009088}
SLOWLY_UNSTABLE = {"MPC_XY_P": 1.552859, "MPC_Z_P": 0.963478, "MPC_XY_VEL_P_ACC": 3.73627, "MPC_XY_VEL_I_ACC": 23.942419,
                   "MPC_XY_VEL_D_ACC": 0.439497, "MPC_Z_VEL_P_ACC": 7.940644, "MPC_Z_VEL_I_ACC": 1.651894,
                   "MPC_Z_VEL_D_ACC": 1.079554, "MC_ROLL_P": 7.478726, "MC_ROLLRATE_P": 0.08809,
                   "MC_ROLLRATE_I": 2.017045, "MC_ROLLRATE_D": 0.002333, "MC_YAW_P": 3.284884,
                   "MC_YAWRATE_P": 0.211597, "MC_YAWRATE_I": 0.226141, "MC_YAWRATE_D": 0.0099}


def _tied(over: dict) -> dict:
    out = dict(over)
    for k, v in over.items():
        if "ROLL" in k:
            out[k.replace("ROLL", "PITCH")] = v
    return {**ZN, **out}


def test_a_flyable_set_agrees_on_every_break(crit):
    params = _tied(FLYABLE)
    q = quick_margins(params, None, crit)
    full = _full(params, crit)
    assert q.error is None
    for loop, f in full.items():
        assert abs(q.margins[loop]["gain_margin_dB"] - f["gain_margin_dB"]) <= 1.0, (loop, q.margins[loop], f)
        assert abs(q.margins[loop]["phase_margin_deg"] - f["phase_margin_deg"]) <= 5.0, (loop, q.margins[loop], f)


def test_a_slowly_unstable_set_is_unflyable(crit):
    params = _tied(SLOWLY_UNSTABLE)
    q = quick_margins(params, None, crit)
    assert q.deficit == UNFLYABLE and "growing oscillation" in q.error
    # the full check sees it too: the attitude break's identification is incoherent (the mode grows under it)
    assert _full(params, crit)["roll_attitude"]["coherence"] < 0.8


def test_zn_attitude_margins_and_yaw_overshoot_agree(crit):
    q = quick_margins(ZN, None, crit)
    full = _full(ZN, crit)
    steps, _ = K.measure_steps(ZN, None, crit)
    for loop in ("roll_attitude", "pitch_attitude"):
        assert abs(q.margins[loop]["gain_margin_dB"] - full[loop]["gain_margin_dB"]) <= 1.0
        assert abs(q.margins[loop]["phase_margin_deg"] - full[loop]["phase_margin_deg"]) <= 5.0
    assert abs(q.steps["yaw_rate"]["overshoot_pct"] - steps["yaw_rate"]["overshoot_pct"]) <= 3.0
    assert q.deficit > 0  # ZN fails the nominal limits (PM 22 deg)


def test_limit_cycling_set_has_a_large_deficit(crit):
    old = {**ZN, **read_params_file(REPO / "tests/data/demo_old_best.params")}
    q = quick_margins(old, None, crit)
    zn = quick_margins(ZN, None, crit)
    assert q.deficit > 2 * zn.deficit or q.deficit == UNFLYABLE


def test_search_constraint_key_bad_input_is_one_line():
    from tuner.campaign.readiness import check_verify, default_verify

    v = default_verify() | {"search_constraint": "yes"}
    with pytest.raises(TunerError, match="verify.search_constraint: must be true or false"):
        check_verify(v, "x.yaml")
    v = default_verify() | {"penalty": -1}
    with pytest.raises(TunerError, match="verify.penalty"):
        check_verify(v, "x.yaml")


def test_a_penalised_candidate_never_leads_the_search(tmp_path, monkeypatch):
    """GIVEN a tiny GWO on the local backend whose quick check (faked: a deficit of 1 for every set with the
    ZN rate gain or more) penalises part of the candidates, THEN the history keeps the plain cost, the
    deficit and the penalised value apart, the optimizer's leaders are the lowest *penalised* values, and
    best.params is the best penalised candidate even where a penalised one has the lowest plain cost."""
    import json
    import math

    import tuner.backends.evaluation as ev
    from test_readiness import Result, campaign, run_campaign

    def fake(params, vehicle, criteria, deficit_above=None):
        d = 1.0 if params["MC_ROLLRATE_P"] >= 0.15 else 0.0
        out = {"deficit": d, "margins": {}, "steps": {}, "error": None, "wall_s": 0.0}
        if deficit_above is not None and d > deficit_above:  # stopped past the bound: a lower bound
            out.update(deficit=0.5 * (deficit_above + d), partial=True)
        return out

    monkeypatch.setattr(ev, "quick_readiness", fake)
    run = tmp_path / "run"
    summary = run_campaign(campaign(tmp_path, "validation: false\n", budget=12), run,
                           lambda p, **kw: Result(True))
    hist = [json.loads(x) for x in (run / "history.jsonl").read_text().splitlines()]
    for e in hist:
        if e["readiness"].get("skipped"):  # above GWO's bound on its plain cost alone (tests/test_readiness_skip.py)
            assert e["cost"] > e["readiness"]["bound"] and e["penalised_cost"] == e["cost"]
            continue
        if e["readiness"].get("partial"):  # stopped once past the bound: told a lower bound, above it
            assert e["readiness"]["bound"] < e["penalised_cost"] < e["cost"] * 11.0
            continue
        assert e["readiness"]["deficit"] == (1.0 if e["params"]["MC_ROLLRATE_P"] >= 0.15 else 0.0)
        assert e["penalised_cost"] == pytest.approx(e["cost"] * (1 + 10.0 * e["readiness"]["deficit"]))
    checked = [e for e in hist if not e["readiness"].get("skipped") and not e["readiness"].get("partial")]
    assert any(e["readiness"]["deficit"] for e in checked) and any(not e["readiness"]["deficit"] for e in checked)
    best = min(hist, key=lambda e: (e["penalised_cost"], e["index"]))
    assert summary["best"]["index"] == best["index"] and best["readiness"]["deficit"] == 0.0
    # the optimizer was told the penalised values: its leaders are the lowest of them
    state = json.loads((run / "checkpoint.json").read_text())["optimizer"]
    assert state["best_cost"] == pytest.approx(best["penalised_cost"])
    # and where a penalised set flew the lowest plain cost, it is not the one the search followed
    plain = min(checked, key=lambda e: (e["cost"], e["index"]))
    if plain["readiness"]["deficit"]:
        assert plain["index"] != summary["best"]["index"] and state["best_cost"] > plain["cost"]
    assert math.isfinite(best["penalised_cost"])


# A real front point (tests/data/noise_front_13180.params: the quietest within +15 % of the 13 337-evaluation
# noise front the nominal-only quick check constrained): nominal margins all met, tuner verify fails it on
# perturbed vehicles (extra_delay rate GM 2.83 dB; rate-step overshoot 31 % on motor_tau_x1.5, 26 % on inertia_+30)
# and, from the converged hover, by half a point on its nominal roll/pitch-rate steps (25.5 %).
FRONT_POINT = REPO / "tests/data/noise_front_13180.params"


@pytest.fixture(scope="module")
def front_point(crit):
    params = {**ZN, **read_params_file(FRONT_POINT)}
    return params, quick_margins(params, None, crit), K.verify_params(params, None, crit)


def test_a_set_failing_on_perturbed_vehicles_is_flagged(front_point, crit):
    """GIVEN a front point tuner verify fails on perturbed vehicles (its nominal margins pass),
    THEN the quick check flags it (deficit > 0), and the shortfall comes from the perturbed vehicles: the
    extra-delay rate gain margin below 3 dB and the motor-lag x1.5 rate-step overshoot above 25 %."""
    from tuner.verify.quick import deficit_of, overshoot_deficit, search_limits

    _, q, full = front_point
    failed = {(c["vehicle"], c["name"]) for c in full.failed}
    nominal = {n for v, n in failed if v == "nominal"}
    assert failed and nominal <= {"roll_rate.overshoot_pct", "pitch_rate.overshoot_pct"}, nominal
    assert all(full.steps["nominal"][lp]["overshoot_pct"] < 26.0 for lp in ("roll_rate", "pitch_rate"))
    assert ("extra_delay", "roll_rate.gain_margin_dB") in failed
    assert ("motor_tau_x1.5", "roll_rate.overshoot_pct") in failed
    assert q.error is None and q.deficit > 0
    # what the search saw before: the nominal margins alone meet even the search's inward-moved limits
    assert deficit_of(q.margins, search_limits(C.limits_for(crit, "nominal"))) == 0.0
    delay, lag = q.perturbed["extra_delay"], q.perturbed["motor_tau_x1.5"]
    p_lim = search_limits(C.limits_for(crit, "extra_delay"))
    for loop in ("roll_rate", "pitch_rate"):
        assert delay["margins"][loop]["gain_margin_dB"] < 3.0
        assert lag["steps"][loop]["overshoot_pct"] > 25.0
    assert deficit_of(delay["margins"], p_lim) > 0 and overshoot_deficit(lag["steps"], p_lim) > 0


def test_perturbed_figures_agree_with_full_verify(front_point):
    """The quick check's perturbed rate margins (nominal lines x the delay / motor-lag factor) and its steps
    (vehicle switched in flight) against tuner verify's flights of the perturbed vehicles themselves."""
    _, q, full = front_point
    for v in ("extra_delay", "motor_tau_x1.5"):
        for loop in ("roll_rate", "pitch_rate"):
            m, f = q.perturbed[v]["margins"][loop], full.margins[v][loop]
            assert abs(m["gain_margin_dB"] - f["gain_margin_dB"]) <= 0.5, (v, loop, m, f)
            assert abs(m["phase_margin_deg"] - f["phase_margin_deg"]) <= 3.0, (v, loop, m, f)
            os_q, os_f = q.perturbed[v]["steps"][loop]["overshoot_pct"], full.steps[v][loop]["overshoot_pct"]
            assert abs(os_q - os_f) <= 2.0, (v, loop, os_q, os_f)
    for loop in ("roll_rate", "pitch_rate", "yaw_rate"):
        assert abs(q.steps[loop]["overshoot_pct"] - full.steps["nominal"][loop]["overshoot_pct"]) <= 2.0


def test_perturbation_factors_are_the_delay_and_the_lag_ratio():
    from tuner.verify.quick import perturbation_factor

    f, dt, tau = np.array([0.01, 1.0, 10.0, 40.0]), 0.008, 0.05
    d = perturbation_factor("extra_delay", f, dt, tau)
    assert np.allclose(np.abs(d), 1.0) and np.allclose(np.angle(d), -2 * np.pi * f * dt)
    g = perturbation_factor("motor_tau_x1.5", f, dt, tau)
    # well below the Nyquist frequency the exact discrete lags are the continuous ones: (1 + s tau) / (1 + 1.5 s tau)
    s = 2j * np.pi * f[:2]
    assert np.allclose(g[:2], (1 + s * tau) / (1 + 1.5 * s * tau), rtol=0.01)
    assert np.all(np.abs(g[1:]) < 1.0) and np.all(np.angle(g[1:]) < 0)
    # inertia x k: the body 1/(I s) behind the break, the loop / k
    assert np.allclose(perturbation_factor("inertia_+30", f, dt, tau), 1 / 1.3)
    assert np.allclose(perturbation_factor("inertia_-30", f, dt, tau), 1 / 0.7)
    with pytest.raises(ValueError, match="no loop factor"):
        perturbation_factor("sensor_noise_x3", f, dt, tau)


# The x500's GWO best of configs/campaigns/tune_x500.yaml (seed 42, history #291, over the preset's ZN file): nominal
# rate GM 8.6 dB / PM 53 deg. Before the snapshot replayed the noise streams tuner verify read its rate steps on the
# perturbed vehicles at 27-36 % (noise peaks: the twin flight drew other noise) and the quick check at 18-22 %.
X500_ZN = read_params_file(REPO / "configs/baselines/zn_x500.params")
X500_GWO_BEST = {"MPC_XY_P": 0.062247362, "MPC_Z_P": 0.9225886, "MPC_XY_VEL_P_ACC": 3.1132274,
                 "MPC_XY_VEL_I_ACC": 15.311542, "MPC_XY_VEL_D_ACC": 1.000265, "MPC_Z_VEL_P_ACC": 8.153416,
                 "MPC_Z_VEL_I_ACC": 1.9177504, "MPC_Z_VEL_D_ACC": 0.562094, "MC_ROLL_P": 4.0107555,
                 "MC_ROLLRATE_P": 0.10135532, "MC_ROLLRATE_I": 0.7106354, "MC_ROLLRATE_D": 0.0018369453,
                 "IMU_GYRO_CUTOFF": 39.034954, "IMU_DGYRO_CUTOFF": 44.1248}
X500_NOISE = ("SIM_GYRO_NOISE", "SIM_ACC_NOISE", "SIM_VIB_GYR_1P", "SIM_VIB_GYR_BP", "SIM_VIB_ACC_1P", "SIM_VIB_ACC_BP")


def _x500_steps(params, crit, vehicle: str) -> dict:
    """tuner verify's rate-step overshoots (roll, pitch) on the x500 perturbed as ``vehicle``, flown as that vehicle."""
    from sitl.vehicle.perturbations import perturbed_params

    flown = {**params, **perturbed_params(K._effective(params, "x500"), vehicle)}
    steps, _ = K.measure_steps(flown, "x500", crit)
    return {lp: steps[lp]["overshoot_pct"] for lp in ("roll_rate", "pitch_rate")}


@pytest.fixture(scope="module")
def x500_best(crit):
    tied = {**X500_GWO_BEST, **{k.replace("ROLL", "PITCH"): v for k, v in X500_GWO_BEST.items() if "ROLL" in k}}
    params = {**X500_ZN, **tied}
    return params, quick_margins(params, "x500", crit)


def test_x500_rate_steps_agree_with_full_verify(x500_best, crit):
    """GIVEN the x500's GWO best, THEN the quick check's rate-step overshoots (one axis at a time, each
    relative to a twin flight replaying the same noise, the vehicle switched at the step) are tuner verify's
    within 3 points on the nominal vehicle and on inertia -30 %, motor lag x1.5 and sensor noise x3 (each
    flown there as its own vehicle), and it sees sensor_noise_x3's steps at all."""
    _, q = x500_best
    assert q.error is None and "sensor_noise_x3" in q.perturbed
    for v in ("nominal", "inertia_-30", "motor_tau_x1.5", "sensor_noise_x3"):
        full = _x500_steps(x500_best[0], crit, v)
        quick = q.steps if v == "nominal" else q.perturbed[v]["steps"]
        for loop, f in full.items():
            assert abs(quick[loop]["overshoot_pct"] - f) <= 3.0, (v, loop, quick[loop], f)


def test_verify_rate_steps_do_not_read_the_gyro_noise(x500_best, crit):
    """GIVEN the x500's GWO best on sensor_noise_x3, WHEN tuner verify's rate steps are flown at two SIM_SEEDs,
    THEN they agree within 1 point, and with the noise-free vehicle's within 1.5 (the twin flight replays the
    step flight's noise: before, one seed read 16 %, the other 52 %, the step's own being 15 %)."""
    params, _ = x500_best
    a = _x500_steps({**params, "SIM_SEED": 0}, crit, "sensor_noise_x3")
    b = _x500_steps({**params, "SIM_SEED": 1}, crit, "sensor_noise_x3")
    quiet = _x500_steps({**params, **{k: 0.0 for k in X500_NOISE}}, crit, "nominal")
    for loop in a:
        assert abs(a[loop] - b[loop]) <= 1.0, (loop, a, b)
        assert abs(a[loop] - quiet[loop]) <= 1.5, (loop, a, quiet)


def test_x500_inertia_minus_30_rate_margins_agree_with_full_verify(x500_best, crit):
    """GIVEN the x500's GWO best (rate loop at 400 Hz, record at 100 Hz), THEN the quick check's inertia -30 %
    roll/pitch rate margins -- identified in flight on the airframe switched at the hover -- are tuner verify's
    (the vehicle flown as itself) within 4 deg / 1 dB, where the nominal lines x 1/0.7 read the PM 6-9 deg high.
    The x500's IMU noise moves both with the instant they start from: tuner verify 27.6-29.6 deg, the quick check
    (one period) 26.4-31.2 deg on roll, over four starts (from its own climb or the converged hover, +40 s)."""
    from sitl.vehicle.perturbations import perturbed_params
    from tuner.verify.margins import loop_margins
    from tuner.verify.quick import FLOWN_PERTURBED

    params, q = x500_best
    assert "inertia_-30" in FLOWN_PERTURBED
    full, _ = K.measure_loops({**params, **perturbed_params(K._effective(params, "x500"), "inertia_-30")}, "x500", crit)
    _, nominal_responses = K.measure_loops(params, "x500", crit)
    for loop in ("roll_rate", "pitch_rate"):
        m, f = q.perturbed["inertia_-30"]["margins"][loop], full[loop]
        assert abs(m["phase_margin_deg"] - f["phase_margin_deg"]) <= 4.0, (loop, m, f)
        assert abs(m["gain_margin_dB"] - f["gain_margin_dB"]) <= 1.0, (loop, m, f)
        # the loop factor, even on tuner verify's own dense nominal lines, would not have been
        fr = nominal_responses[loop]
        assert loop_margins(fr.f_hz, fr.response / 0.7).phase_margin_deg > f["phase_margin_deg"] + 4.0


def test_a_margin_that_could_not_be_read_is_a_shortfall_not_a_pass():
    from tuner.verify.quick import deficit_of

    lim = {"min_gain_margin_dB": 6.0, "min_phase_margin_deg": 45.0}
    ok = {"gain_margin_dB": 8.0, "phase_margin_deg": 50.0, "crossover_below_band": False}
    assert deficit_of({"roll_rate": ok}, lim) == 0.0
    assert deficit_of({"roll_rate": {**ok, "phase_margin_deg": float("nan")}}, lim) == 1.0
    assert deficit_of({"roll_rate": {**ok, "gain_margin_dB": float("inf")}}, lim) == 0.0


# An m300 GWO best (tune_m300.yaml, an earlier run) that passes all 154 criteria of tuner verify: after the
# identification its attitude rings at a slow, decaying mode whose 2-s windows read 1.3e-3 -> 1.7e-3 rad,
# then 1.3e-3, 9.9e-4 ... back to the hover's 3e-4 rad jitter. The tail's last two windows alone called it
# a growing oscillation.
M300_DECAYING = {"MC_ROLLRATE_K": 0.5622502902330899, "MPC_XY_P": 0.38507038, "MPC_Z_P": 0.87619674,
                 "MPC_XY_VEL_P_ACC": 2.5245774, "MPC_XY_VEL_I_ACC": 3.5969718, "MPC_XY_VEL_D_ACC": 1.68556,
                 "MPC_Z_VEL_P_ACC": 5.5658035, "MPC_Z_VEL_I_ACC": 2.3356411, "MPC_Z_VEL_D_ACC": 0.7062331,
                 "MC_ROLL_P": 1.3722798, "MC_ROLLRATE_P": 0.23743044, "MC_ROLLRATE_I": 0.25859216,
                 "MC_ROLLRATE_D": 0.01}


def test_a_decaying_transient_in_the_tail_is_not_growth(crit):
    zn = read_params_file(REPO / "configs/baselines/zn_m300.params")
    params = {**zn, **M300_DECAYING}
    for k in list(M300_DECAYING):
        if "ROLL" in k:
            params[k.replace("ROLL", "PITCH")] = M300_DECAYING[k]
    q = quick_margins(params, "m300", crit)
    assert q.error is None, q.error
    assert q.deficit < 1.0  # measured: rate PM 45-47 deg against the search's 48 (tuner verify: 48, a pass)


def test_growth_needs_the_later_window_still_louder():
    from tuner.verify.quick import is_growing

    floor = 3e-4
    assert is_growing(1.0e-3, 1.25e-3, 1.9e-3, floor)  # e-fold in ~9 s: still growing two windows on
    assert is_growing(1.0e-3, 1.05e-3, 1.02e-3, floor)  # sustained ringing well above the noise: not decaying
    assert not is_growing(1.3e-3, 1.7e-3, 9.9e-4, floor)  # the m300 transient above: decayed below the first window
    assert not is_growing(2e-4, 2.8e-4, 2.9e-4, floor)  # the hover's own noise jitter
    assert not is_growing(1.7e-3, 1.3e-3, 1.9e-3, floor)  # quieter in the second window: not even a candidate


@pytest.mark.parametrize("vehicle", [None, "x500"])
def test_a_check_flown_on_the_last_checks_simulation_reads_as_on_a_new_one(vehicle, crit):
    """GIVEN three sets (checked to the end, its takeoff screened; stopped early; on the x500 a crash and a limit
    cycle), WHEN they are
    checked one after the other on a thread (each check flies the last one's Simulation again:
    flights.hover_sim reuse) in either order, and each alone on a new Simulation THEN every result is the same,
    figure for figure, and the checks did share one Simulation."""
    from tuner.verify import quick as Q

    slow = {**ZN, "MC_ROLLRATE_P": 0.3, "MC_PITCHRATE_P": 0.3, "MC_ROLLRATE_D": 0.0, "MC_PITCHRATE_D": 0.0}
    sets = [(ZN, None), ({**ZN, "MC_ROLL_P": 9.0, "MC_PITCH_P": 9.0}, 0.01), (slow, None)]

    def alone(params, above):
        Q._LAST.sim = None
        return quick_margins(params, vehicle, crit, above).to_dict()

    fresh = [alone(p, a) for p, a in sets]
    for order in ((0, 1, 2), (2, 1, 0)):
        Q._LAST.sim = None
        got, sims = {}, set()
        for i in order:
            got[i] = quick_margins(sets[i][0], vehicle, crit, sets[i][1]).to_dict()
            sims.add(id(Q._LAST.sim))
        assert [got[i] for i in range(3)] == fresh
        assert len(sims) == 1


def test_the_excitation_is_periodic_from_any_warm_up():
    """GIVEN a multisine design WHEN its table is built with a warm-up of whole periods or of part of one THEN the
    measured rows are whole periods of the signal (the same rows either way) and the warm-up continues it: the
    low band's warm-up is half its own period (the first identification's 8.2 s), and its margins are read on
    the same periodic excitation as with whole periods."""
    from tuner.verify.flights import LOOPS as BREAKS
    from tuner.verify.check import _effective
    from tuner.verify.quick import PERIOD_STEPS, PERIODS, WARMUP_PERIODS, design, excitation_table

    p = 4 * PERIOD_STEPS
    ex = design(0.008, C.load_criteria(None), _effective(ZN, None), p)
    whole = excitation_table(ex, 2 * p, p)
    part = excitation_table(ex, WARMUP_PERIODS * PERIOD_STEPS, p)
    assert len(whole) == (2 + PERIODS) * p and len(part) == WARMUP_PERIODS * PERIOD_STEPS + PERIODS * p
    assert np.array_equal(whole[-PERIODS * p:], part[-PERIODS * p:])
    assert np.array_equal(part, whole[len(whole) - len(part):])  # the warm-up is the signal's own last steps
    for lp, ms in ex.items():
        assert np.array_equal(part[-p:, BREAKS[lp][0]], ms.signal(1))
