"""The automated Ziegler-Nichols baseline: oscillation detection, the formulas, and a full run on the simulation."""
import math

import numpy as np
import pytest

from tuner.baseline.zn import LOOPS, decay_ratio, zn_gains

LOOP = {loop.name: loop for loop in LOOPS}


def test_decay_ratio_tells_a_sustained_oscillation_from_a_damped_one():
    t = np.arange(0.0, 12.0, 0.008)
    period = 0.8
    sustained = 0.3 * np.sin(2 * np.pi * t / period)
    rho, tu, _ = decay_ratio(t, sustained, 1e-3)
    assert rho == pytest.approx(1.0, abs=0.02) and tu == pytest.approx(period, rel=0.02)
    # GIVEN a decay to half amplitude every period THEN rho = 0.5
    damped = 0.3 * np.exp(-math.log(2.0) * t / period) * np.sin(2 * np.pi * t / period)
    rho, tu, _ = decay_ratio(t, damped, 1e-6)
    assert rho == pytest.approx(0.5, abs=0.03) and tu == pytest.approx(period, rel=0.02)
    # AND a response below the detection floor counts as no oscillation
    assert decay_ratio(t, 1e-5 * np.sin(2 * np.pi * t / period), 1e-3)[0] == 0.0


def test_zn_formulas_per_loop_kind():
    # PID loop: Kp = 0.6 Ku, Ki = Kp / (Tu / 2), Kd = Kp Tu / 8
    g, clipped = zn_gains(LOOP["velocity_xy"], 5.0, 0.4, {})
    assert g == pytest.approx({"MPC_XY_VEL_P_ACC": 3.0, "MPC_XY_VEL_I_ACC": 15.0, "MPC_XY_VEL_D_ACC": 0.15})
    assert clipped == []
    # P-only loop: Kp = 0.5 Ku, clipped to PX4's hard limit and reported
    g, clipped = zn_gains(LOOP["attitude"], 30.0, 0.1, {})
    assert g == {"MC_ROLL_P": 12.0, "MC_PITCH_P": 12.0} and clipped
    # ideal-form rate loop: K = 0.6 K_u, P kept, I = P / Ti, D = P Td, pitch tied to roll
    g, _ = zn_gains(LOOP["rate"], 0.3, 0.1, {"MC_ROLLRATE_P": 0.15})
    assert g["MC_ROLLRATE_K"] == pytest.approx(0.18) and g["MC_PITCHRATE_K"] == pytest.approx(0.18)
    assert g["MC_ROLLRATE_P"] == 0.15 and g["MC_ROLLRATE_I"] == pytest.approx(3.0)
    assert g["MC_ROLLRATE_D"] == pytest.approx(0.15 * 0.1 / 8) and g["MC_PITCHRATE_D"] == g["MC_ROLLRATE_D"]


def test_zn_on_the_simulation_gives_finite_gains_the_vehicle_accepts(tmp_path):
    from sitl.params.store import read_params_file, validate

    from tuner.baseline.zn import run_ziegler_nichols, write_zn_params

    res = run_ziegler_nichols()
    assert [r.loop for r in res.loops] == [loop.name for loop in LOOPS]
    rate = res.loops[0]
    assert rate.k_u is not None and rate.t_u_s is not None and 0.0 < rate.t_u_s < 1.0
    for name, v in res.params.items():
        assert math.isfinite(v)
        validate(name, v)  # inside PX4's hard limits
    out = tmp_path / "zn.params"
    write_zn_params(out, res)
    assert read_params_file(out) == pytest.approx(res.params)
    # the baseline flies the training mission to the end
    import sitl
    from sitl.sim.api import summary
    from conftest import MISSIONS

    s = summary(sitl.simulate(MISSIONS / "composite_train.yaml", params=res.params, wind=False))
    assert s["completed"] and not s["crashed"]


def test_a_loop_cycling_too_hard_to_reach_the_hover_point_reads_as_oscillating(monkeypatch):
    """GIVEN a step test whose vehicle never reaches the hover point WHEN it is judged THEN a sustained roll-rate
    cycle over the flight's end reads as oscillating (seen: the x500's rate loop at 2x its K_u, with the rotors'
    inflow damping on both sides of hover, cycles at the take-off and never climbs there), and a quiet,
    sluggish climb as not."""
    import sitl.sim.simulation as S
    from tuner.baseline import zn

    t = np.arange(0.0, zn.SETTLE_S + zn.OBSERVE_S + 4.0, 0.008)
    real = S.Simulation

    class Record:
        meta = {"crashed": False}
        t_s = t
        mission_item = np.zeros(len(t), dtype=int)  # still climbing to the first waypoint

        def __init__(self, amplitude):
            self.rates_body_rad_s = np.zeros((len(t), 3))
            self.rates_body_rad_s[:, 0] = amplitude * np.sin(2 * math.pi * 11.0 * t)

    class Sim:
        amplitude = 0.0

        def __init__(self, **kw):
            self.fp = real(vehicle=None, params=kw["params"], wind=False).fp  # the bench writes the gain here

        def set_mission(self, m):
            pass

        def arm(self):
            pass

        def set_mode(self, m):
            pass

        def run(self, s):
            pass

        def record(self):
            return Record(Sim.amplitude)

    from sitl.params.store import ParamStore
    from sitl.vehicle.airframe import load_airframe

    base = zn._zeroed(LOOPS[0], ParamStore(load_airframe(None).params).as_dict())
    monkeypatch.setattr(S, "Simulation", Sim)
    Sim.amplitude = 0.5
    rho, period = zn._respond(LOOPS[0], base, 1.0, None)
    assert rho >= zn.RHO_SUSTAINED and period == pytest.approx(1 / 11.0, rel=0.05)
    Sim.amplitude = 0.0
    assert zn._respond(LOOPS[0], base, 1.0, None)[0] < zn.RHO_SUSTAINED
