"""The noise-front acceptance benchmark's choice of point (benchmarks/bench_noise_front.py) on synthetic fronts."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from tuner.objectives.pareto import FrontRow, ParetoError

ROOT = Path(__file__).resolve().parents[1]


def _bench():
    spec = importlib.util.spec_from_file_location("bench_noise_front", ROOT / "benchmarks" / "bench_noise_front.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _row(index, time_s, lamax):
    return FrontRow(index, {"MPC_XY_CRUISE": 5.0 + index}, {"mission_time": time_s, "energy": 3e4, "lamax_max_dBA": lamax},
                    {})


def test_quietest_point_within_the_time_bound():
    # GIVEN a front whose quietest point is 20 % slower than ZN, one exactly at +15 %, and faster, louder ones
    front = [_row(0, 100.0, 80.0), _row(1, 120.0, 70.0), _row(2, 115.0, 74.0), _row(3, 110.0, 76.0)]
    # WHEN the benchmark picks with ZN's training mission time 100 s
    row = _bench().quietest(front, 100.0)
    # THEN it is the quietest point at most 15 % slower (the bound itself included)
    assert row.index == 2


def test_no_point_within_the_time_bound_is_an_error():
    with pytest.raises(ParetoError, match="mission_time <= 57.5"):
        _bench().quietest([_row(0, 100.0, 80.0)], 50.0)


def test_verdict_needs_every_target():
    bench = _bench()
    zn = {"mission_time_s": 100.0, "completed": True, "lamax_max_dBA": 80.0, "sel_energy_mean_dBA": 62.0,
          "exposed_area_m2": 500.0, "energy_J": 3e4, "avg_swl_dB": 97.0}
    good = dict(zn, mission_time_s=115.0, lamax_max_dBA=77.0, sel_energy_mean_dBA=60.0)
    assert all(bench.verdict(zn, good).values())
    assert bench.target_ratio(zn, good) == pytest.approx(-1.0)
    for change in ({"mission_time_s": 115.5}, {"lamax_max_dBA": 77.1}, {"sel_energy_mean_dBA": 60.1}, {"completed": False}):
        assert not all(bench.verdict(zn, dict(good, **change)).values()), change


def test_noise_front_campaign_loads():
    from sitl.params.store import read_params_file
    from tuner.campaign.config import load_campaign

    cfg = load_campaign(ROOT / "configs" / "campaigns" / "noise_front.yaml")
    assert cfg.objectives == ["mission_time", "energy", "lamax_max_dBA"]
    assert cfg.optimizer == "nsga2" and cfg.budget_evaluations == 2000 and cfg.wind
    assert "mission_time <= 1.15 * baseline" in cfg.constraints and "completed" in cfg.constraints
    space = cfg.space()
    assert {"MPC_XY_CRUISE", "MPC_JERK_AUTO", "MPC_ACC_HOR", "MPC_Z_V_AUTO_UP"} <= set(space.names)
    # The warm start (the baseline of the time constraint) is the Ziegler-Nichols point.
    warm = space.to_params(space.warm_start)
    zn = read_params_file(ROOT / "configs" / "baselines" / "zn_paper_quad.params")
    assert all(warm[k] == pytest.approx(v, rel=1e-5) for k, v in zn.items() if k in warm)
    # The acceptance flies seeds the search never saw.
    assert not set(cfg.flight_seeds) & set(_bench().seed_list("1000-1009"))


def test_m300_front_is_warm_started_flyable_and_bound_to_zn_time():
    from dataclasses import replace

    from sitl.params.store import read_params_file
    from tuner.backends.base import EvalRequest
    from tuner.backends.evaluation import evaluate_in_process, quick_readiness
    from tuner.campaign.config import load_campaign
    from tuner.verify.check import verify_params

    cfg = load_campaign(ROOT / "configs" / "campaigns" / "noise_front_m300.yaml")
    assert cfg.objectives == ["mission_time", "energy", "lamax_max_dBA"] and "flyable" in cfg.constraints
    space = cfg.space()
    warm = {**cfg.fixed_params, **space.to_params(space.warm_start)}
    # the warm start passes tuner verify, and the search's readiness constraint but for its margin (limits
    # 3 deg inside verify's: deficit 0.04; the ZN gains, 15.5: from them a 2 007-evaluation run found no point)
    assert quick_readiness(warm, "m300", None)["deficit"] < 0.1
    assert verify_params(warm, "m300").passed
    # the time bound is +15 % of the Ziegler-Nichols gains' training time on the campaign's seeds
    bound = [c for c in cfg.constraints if c.startswith("mission_time <=")]
    assert len(bound) == 1
    zn = read_params_file(ROOT / "configs" / "baselines" / "zn_m300.params")
    setup = cfg.eval_setup()
    times = [evaluate_in_process(replace(setup, seed=s), EvalRequest(0, zn)).raw["mission_time"] for s in cfg.flight_seeds]
    assert float(bound[0].split("<=")[1]) == pytest.approx(1.15 * float(np.mean(times)), abs=0.01)


def test_the_bench_flies_each_vehicle_against_its_own_baseline(capsys):
    bench = _bench()
    assert bench.baseline_path("m300", None) == ROOT / "configs/baselines/zn_m300.params"
    assert bench.baseline_path(None, None) == ROOT / "configs/baselines/zn_paper_quad.params"
    assert bench.baseline_path("m300", "x.params") == Path("x.params")
    assert bench.default_space("m300") == ROOT / "configs/search_spaces/noise_extended_m300.yaml"
    assert bench.default_space(None) == ROOT / "configs/search_spaces/noise_extended.yaml"
    assert bench.default_space("x500") is None
    # a vehicle that does not exist: one line, exit 2
    assert bench.main(["--params", "x.params", "--vehicle", "no_such_vehicle"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_vehicle" in err[0]


def test_paired_rows_are_candidate_minus_baseline():
    bench = _bench()
    zn = [{"lamax_max_dBA": 80.0 + s, "mission_time_s": 100.0, "energy_J": 3e4, "sel_energy_mean_dBA": 62.0}
          for s in range(10)]
    cand = [dict(r, lamax_max_dBA=r["lamax_max_dBA"] - 1.0 - 0.1 * (s % 3), mission_time_s=90.0 + 0.1 * s)
            for s, r in enumerate(zn)]
    rows = bench.paired_rows(zn, cand)
    assert rows["lamax_max_dBA"]["statistic"] == "hodges_lehmann" and rows["lamax_max_dBA"]["significant"]
    assert rows["lamax_max_dBA"]["high"] < -0.9
    assert rows["mission_time"]["paired_t"]["estimate"] == pytest.approx(-9.55)
    assert rows["energy"]["verdict"] == "no difference"
