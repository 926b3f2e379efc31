"""`tuner verify` on the SITL: the Ziegler-Nichols baseline, what the margins predict, a limit cycle, bad input."""
import json
import math
import subprocess
import sys

import pytest

from conftest import CONFIGS, REPO, in_process, one_line_error
from tuner.cli import main
from tuner.verify import VerifyResult, verify_params

ZN = CONFIGS / "baselines" / "zn_paper_quad.params"
LOOPS = ("roll_rate", "pitch_rate", "yaw_rate", "roll_attitude", "pitch_attitude")

DEMO_BEST = REPO / "tests" / "data" / "demo_best_limit_cycle.params"  # its header says where it comes from


def _zn():
    from sitl.params.store import read_params_file

    return read_params_file(ZN)


def test_tuner_verify_of_the_zn_baseline_prints_finite_margins_as_json():
    r = subprocess.run([sys.executable, "-m", "tuner", "verify", "--params", str(ZN), "--json"], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    # ZN's rate loops have ~5 dB / ~22 deg at the plant input: below PX4's 6 dB / 45 deg, so it fails (exit 1)
    assert r.returncode == 1, r.stderr
    out = json.loads(r.stdout)
    assert out["passed"] is False and out["summary"].startswith("verify FAIL")
    assert set(out["vehicles"]) == {"nominal", "inertia_+30", "inertia_-30", "motor_tau_x0.7", "motor_tau_x1.5",
                                    "extra_delay"}
    for loop in LOOPS:
        m = out["margins"]["nominal"][loop]
        for k in ("gain_margin_dB", "phase_margin_deg", "crossover_hz", "phase_crossover_hz", "peak_sensitivity_dB"):
            assert isinstance(m[k], float) and math.isfinite(m[k]), (loop, k, m[k])
        assert m["coherence"] > 0.9
        s = out["steps"]["nominal"][loop]
        assert s["rise_time_s"] > 0 and s["overshoot_pct"] >= 0
    # each loop alone (outer loops held, as PX4's autotune designs them) is reported beside: the outer loops
    # closed around a loop take phase from it, so alone it has more
    alone = out["margins_loop_alone"]["nominal"]
    assert set(alone) == set(LOOPS)
    for loop in ("roll_rate", "roll_attitude"):
        assert alone[loop]["phase_margin_deg"] > out["margins"]["nominal"][loop]["phase_margin_deg"]
    for c in out["criteria"]:
        assert {"name", "value", "limit", "passed", "vehicle"} <= set(c)
        assert isinstance(c["passed"], bool)
    names = {c["name"] for c in out["criteria"] if c["vehicle"] == "nominal"}
    assert {f"{loop}.{k}" for loop in LOOPS for k in ("gain_margin_dB", "phase_margin_deg", "overshoot_pct")} <= names
    assert {"hover.rate_band_rms_rad_s", "hover.motor_band_std"} <= names
    assert out["not_applicable"] == [{"name": "sensor_noise_x3", "vehicle": "sensor_noise_x3",
                                      "reason": "not applicable (no sensor noise model)"}]
    # the hover is quiet: ZN has no limit cycle
    assert out["limit_cycle"]["nominal"]["rate_rms_rad_s"] < 0.01
    assert out["failed"] and all(":" in f for f in out["failed"])


def test_the_measured_gain_margin_predicts_where_the_roll_rate_loop_starts_to_oscillate():
    from tuner.verify.check import measure_hover
    from tuner.verify.criteria import load_criteria

    zn = _zn()
    res = verify_params(zn, robust=False, criteria={"loops": ["roll_rate"]})
    gm = res.margins["nominal"]["roll_rate"]["gain_margin_dB"]
    f180 = res.margins["nominal"]["roll_rate"]["phase_crossover_hz"]
    assert 3.0 < gm < 8.0
    crit = load_criteria()
    rms = {}
    for delta_db in (-0.6, +0.6):  # roll and pitch rate gains raised to just below / above the margin
        k = 10 ** ((gm + delta_db) / 20.0)
        p = {**zn, "MC_ROLLRATE_K": zn["MC_ROLLRATE_K"] * k, "MC_PITCHRATE_K": zn["MC_PITCHRATE_K"] * k}
        rms[delta_db] = measure_hover(p, None, crit)
    assert rms[-0.6]["rate_rms_rad_s"] < 0.005
    assert rms[+0.6]["rate_rms_rad_s"] > 0.05  # a limit cycle ...
    assert rms[+0.6]["dominant_hz"] == pytest.approx(f180, rel=0.1)  # ... at the phase crossover


def test_a_set_with_a_limit_cycle_fails_and_says_where():
    from sitl.params.store import read_params_file

    res = verify_params(read_params_file(DEMO_BEST), robust=False)
    assert isinstance(res, VerifyResult) and res.passed is False
    hover = {c["name"]: c for c in res.criteria if c["name"].startswith("hover.")}
    assert hover["hover.rate_band_rms_rad_s"]["passed"] is False
    assert hover["hover.rate_band_rms_rad_s"]["value"] > 0.3
    assert res.limit_cycle["nominal"]["dominant_hz"] == pytest.approx(15.6, abs=1.5)
    assert "failed: nominal hover.rate_band_rms_rad_s" in res.summary_line()
    assert "\n" not in res.summary_line()
    json.dumps(res.to_dict(), allow_nan=False)


def test_a_vehicle_that_cannot_hover_fails_its_flight_criterion():
    res = verify_params({**_zn(), "SIH_T_TAU": 0.5}, robust=False)  # motors 10x slower than the tuning's
    assert res.passed is False and "crashed" in res.errors["nominal"]
    assert [c["name"] for c in res.criteria] == ["flight"] and res.criteria[0]["passed"] is False
    assert "nominal flight" in res.summary_line()
    json.dumps(res.to_dict(), allow_nan=False)


def test_out_writes_json_plots_and_rrd(tmp_path):
    crit = tmp_path / "crit.yaml"
    crit.write_text("loops: [roll_rate, roll_attitude]\n")
    out = tmp_path / "v"
    r = subprocess.run([sys.executable, "-m", "tuner", "verify", "--params", str(ZN), "--no-robust", "--criteria",
                        str(crit), "--out", str(out)], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert r.returncode in (0, 1), r.stderr
    assert "roll_attitude" in r.stdout and "verify " in r.stdout.splitlines()[-1]
    data = json.loads((out / "verify.json").read_text())
    assert set(data["frequency_responses"]["nominal"]) == {"roll_rate", "roll_attitude"}
    assert len(data["frequency_responses"]["nominal"]["roll_rate"]["f_hz"]) > 50
    for name in ("bode.png", "steps.png", "run.rrd"):
        assert (out / name).stat().st_size > 1000
    assert (out / "bode.png").read_bytes()[:4] == b"\x89PNG"


def test_a_vehicle_preset_by_name_is_the_same_as_its_file():
    a = verify_params(_zn(), vehicle="paper_quad", robust=False, criteria={"loops": ["yaw_rate"]})
    b = verify_params(_zn(), vehicle=str(CONFIGS / "vehicles" / "paper_quad.yaml"), robust=False,
                      criteria={"loops": ["yaw_rate"]})
    assert a.margins == b.margins and a.vehicle == b.vehicle == "paper_quad"


def test_verify_runs_on_the_prebuilt_kernels_without_numba():
    from sitl import aot

    if aot.load() is None:
        pytest.skip("the AOT kernels are not built for these sources (python -m sitl.aot build)")
    script = ("import json, sys, sitl.jit\n"
              "from sitl.params.store import read_params_file\n"
              "from tuner.verify import verify_params\n"
              f"verify_params(read_params_file({str(ZN)!r}))\n"
              "print(json.dumps({'numba': 'numba' in sys.modules, 'aot': sitl.jit.aot_active()}))\n")
    r = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert json.loads(r.stdout.strip().splitlines()[-1]) == {"numba": False, "aot": True}, r.stderr


# --- bad input: one line, exit 2 ------------------------------------------------------------------
def _params_file(tmp_path, line: str):
    p = tmp_path / "bad.params"
    p.write_text(ZN.read_text() + line + "\n")
    return p


def test_missing_params_file(tmp_path, capsys):
    one_line_error(in_process(main, ["verify", "--params", tmp_path / "nope.params"], capsys), "nope.params",
                   "not found")


def test_unknown_parameter_is_named_once_and_skipped_as_in_a_whole_px4_file(tmp_path, capsys):
    # issue 25: a QGroundControl export holds hundreds of names this vehicle lacks; each is named, none verified
    p = _params_file(tmp_path, "1\t1\tMC_ROLLRATE_Q\t0.1\t9\n1\t1\tASPD_BETA_GATE\t1\t6")
    r = in_process(main, ["verify", "--params", p, "--no-robust"], capsys)
    assert r.returncode in (0, 1), r.stderr
    warnings = [ln for ln in r.stderr.splitlines() if ln.startswith("tuner: warning: ")]
    assert warnings == [f"tuner: warning: {p}: 2 parameters this vehicle does not have, skipped: "
                        "MC_ROLLRATE_Q, ASPD_BETA_GATE"]


def test_a_value_outside_px4s_range_is_refused_by_the_readiness_check(tmp_path, capsys):
    p = _params_file(tmp_path, "1\t1\tMPC_XY_P\t9.0\t9")
    one_line_error(in_process(main, ["verify", "--params", p], capsys), "bad.params", "MPC_XY_P=9 [0, 2]")


def test_nan_value(tmp_path, capsys):
    p = _params_file(tmp_path, "1\t1\tMC_ROLL_P\tnan\t9")
    one_line_error(in_process(main, ["verify", "--params", p], capsys), "MC_ROLL_P", "finite")


def test_vehicle_that_does_not_exist(capsys):
    one_line_error(in_process(main, ["verify", "--params", ZN, "--vehicle", "hexa_9000"], capsys), "hexa_9000",
                   "paper_quad")


def test_criteria_with_an_unknown_key(tmp_path, capsys):
    c = tmp_path / "c.yaml"
    c.write_text("limits: {min_gain_margin: 3}\n")
    one_line_error(in_process(main, ["verify", "--params", ZN, "--criteria", c], capsys), "min_gain_margin")


def test_the_api_refuses_bad_values_with_one_line():
    from tuner.errors import TunerError

    with pytest.raises(TunerError, match="MC_ROLL_P"):
        verify_params({"MC_ROLL_P": float("nan")})
    with pytest.raises(TunerError, match="NOT_A_PARAM"):
        verify_params({"NOT_A_PARAM": 1.0})


def test_the_effective_parameters_are_a_fresh_stores_and_no_call_leaks_into_the_next():
    """tuner.verify.check._effective validates the airframe's values once per process (a cached store it
    copies): what it returns is what a store built afresh holds, whatever was asked before, and an override
    that fails validation leaves nothing behind."""
    from sitl.params.store import ParamStore
    from sitl.vehicle.airframe import load_airframe
    from tuner.errors import TunerError
    from tuner.verify.check import _effective

    ref = ParamStore(load_airframe("x500").params).as_dict()
    assert _effective({"MC_ROLLRATE_P": 0.2}, "x500") == {**ref, "MC_ROLLRATE_P": 0.2}
    with pytest.raises(TunerError):
        _effective({"MC_ROLLRATE_P": 0.3, "MC_PITCHRATE_P": math.nan}, "x500")
    assert _effective({}, "x500") == ref
    assert _effective({"MC_ROLLRATE_P": 0.25}, "x500") == {**ref, "MC_ROLLRATE_P": 0.25}
