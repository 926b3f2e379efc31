"""Receiver noise objectives (issue 15): hand-computed pass of a constant omnidirectional
source, take-off/landing exclusion, telemetry-rate and grid independence, mosqito's
loudness reference."""
import dataclasses
import math

import numpy as np
import pytest

from sitl.acoustics.atmosphere import absorption_dB_per_m
from sitl.acoustics.config import AcousticsConfig, ReceiversConfig, config_from_dict
from sitl.acoustics.flight import emission_model_for
from sitl.acoustics.geometry import RotorGeometry
from sitl.acoustics.receivers import OBJECTIVES, receiver_objectives, zwicker_loudness
from sitl.errors import ConfigError

GEO = RotorGeometry.quad("plus", 0.32)
CFG = AcousticsConfig()
LW_DB, H_M, V_M_S, HALF_M = 100.0, 20.0, 5.0, 60.0  # source power, height, speed, half the track


def omni_model():
    """Every rotor radiates the same power in every direction, all of it in the 1 kHz band."""
    model = emission_model_for(CFG, GEO)
    table = np.zeros_like(model.table)
    table[:, :, int(np.argmin(np.abs(model.bands.centres_Hz - 1000.0)))] = 10 ** (LW_DB / 10)
    return dataclasses.replace(model, table=table, n_harmonics=0)


def level_pass(model, dt=0.008):
    """A level pass at H_M over the north axis from x = -HALF_M to +HALF_M at V_M_S, rotors at rpm_ref."""
    n = int(round(2 * HALF_M / V_M_S / dt))
    t = dt * np.arange(1, n + 1)
    pos = np.c_[-HALF_M + V_M_S * t, np.zeros(n), np.full(n, -H_M)]
    rpm = np.full((n, 4), model.rpm_ref)
    return dict(t_s=t, position_ned_m=pos, quaternion_wxyz=np.tile([1.0, 0, 0, 0], (n, 1)), rotor_rpm=rpm,
                rotor_thrust_N=np.full((n, 4), 12.0), rotor_torque_Nm=np.full((n, 4), 0.4))


def test_constant_source_pass_gives_the_hand_computed_levels():
    model = omni_model()
    alpha = absorption_dB_per_m(1000.0, CFG.atmosphere.temperature_C, CFG.atmosphere.humidity_pct)
    y_lim = 5.5  # the limit: the maximum level 5.5 m to the side of the track
    limit = LW_DB - 10 * math.log10(4 * math.pi * (H_M**2 + y_lim**2)) - alpha * math.hypot(H_M, y_lim)
    cfg = dataclasses.replace(CFG, receivers=ReceiversConfig(lamax_limit_dBA=limit, loudness=False))
    out = receiver_objectives(level_pass(model), cfg, model=model)
    # GIVEN L(d) = Lw - 10 log10(4 pi d^2) - alpha d (1 kHz: no A-weighting), the closest pass at H_M
    lamax = LW_DB - 10 * math.log10(4 * math.pi * H_M**2) - alpha * H_M
    assert out["lamax_max_dBA"] == pytest.approx(lamax, abs=0.05)
    # SEL of a receiver y to the side: int dt / (4 pi (d^2 + v^2 t^2)), d^2 = h^2 + y^2, over the
    # culling radius (14 m); the receivers kept (outside 20 m of both ends) all see a whole pass
    x = np.arange(-HALF_M, HALF_M + 1.0)
    y = np.arange(-13.0, 14.0)  # |y| = 14 m: on the culling circle, never reached
    kept = np.array([np.sum(((x + HALF_M) ** 2 + yy**2 > 400.0) & ((x - HALF_M) ** 2 + yy**2 > 400.0)) for yy in y])
    d = np.hypot(H_M, y)
    e_line = 2 * np.arctan(np.sqrt(196.0 - y**2) / d) / (d * V_M_S) * 10 ** (-alpha * d / 10)
    sel_mean = LW_DB - 10 * math.log10(4 * math.pi) + 10 * math.log10(np.sum(kept * e_line) / np.sum(kept))
    assert out["sel_energy_mean_dBA"] == pytest.approx(sel_mean, abs=0.1)
    # area above the limit: the 11 lines |y| <= 5 m, 1 m cells, outside 20 m of both ends of the track
    assert out["exposed_area_m2"] == pytest.approx(float(np.sum(kept[8:19])), rel=0.02)


def test_take_off_and_landing_receivers_are_left_out():
    model = omni_model()
    rec = level_pass(model)
    rec["position_ned_m"][:125, 2] = -1.5  # its first second 1.5 m above the ground, within 5 m of take-off
    cfg = dataclasses.replace(CFG, receivers=ReceiversConfig(loudness=False))
    excluded = receiver_objectives(rec, cfg, model=model)
    everything = receiver_objectives(rec, dataclasses.replace(cfg, receivers=ReceiversConfig(exclude_radius_m=0.0,
                                                                                             loudness=False)),
                                     model=model)
    assert everything["lamax_max_dBA"] > excluded["lamax_max_dBA"] + 10.0
    assert excluded["lamax_max_dBA"] == pytest.approx(receiver_objectives(level_pass(model), cfg,
                                                                          model=model)["lamax_max_dBA"], abs=0.05)


def mission_like(dt):
    """Take-off, climb to 25 m while moving off, a tilted transit with varying rotor speeds, descent, landing."""
    n = int(round(40.0 / dt))
    t = dt * np.arange(1, n + 1)
    s = np.clip((t - 2.0) / 36.0, 0.0, 1.0)
    x = -60.0 + 120.0 * (3 * s**2 - 2 * s**3)
    alt = np.minimum(25.0, np.minimum(2.0 * np.maximum(t - 1.0, 0.0), 2.0 * np.maximum(39.5 - t, 0.0)))
    pos = np.c_[x, 0.2 * x, -alt]
    a = 0.08 * np.sin(0.5 * t)
    q = np.c_[np.cos(a / 2), np.zeros(n), np.sin(a / 2), np.zeros(n)]
    rpm = 1700.0 + 60.0 * np.sin(np.outer(t, [1.3, 1.1, 0.9, 1.7])) + 30.0 * np.sin(2 * np.pi * 2.0 * t)[:, None]
    return dict(t_s=t, position_ned_m=pos, quaternion_wxyz=q, rotor_rpm=rpm,
                rotor_thrust_N=12.75 * (rpm / 1694.0) ** 2, rotor_torque_Nm=0.47 * (rpm / 1694.0) ** 2)


@pytest.fixture(scope="module")
def mission_objectives():
    cfg = dataclasses.replace(CFG, receivers=ReceiversConfig(lamax_limit_dBA=50.0))  # ~53 dBA at most here
    base = receiver_objectives(mission_like(0.008), cfg, geometry=GEO)
    rate = receiver_objectives(mission_like(0.004), cfg, geometry=GEO)
    coarse = receiver_objectives(mission_like(0.008), dataclasses.replace(
        cfg, grid=dataclasses.replace(cfg.grid, spacing_m=2.0)), geometry=GEO)
    return base, rate, coarse


def test_objectives_do_not_depend_on_rate_or_grid(mission_objectives):
    base, rate, coarse = mission_objectives
    assert set(base) == set(OBJECTIVES) and all(math.isfinite(v) for v in base.values())
    assert base["exposed_area_m2"] > 50.0 and base["loudness_n5_sone"] > 1.0
    for other in (rate, coarse):
        for k in ("lamax_max_dBA", "sel_energy_mean_dBA"):
            assert other[k] == pytest.approx(base[k], abs=0.3), k
        assert abs(10 * math.log10(other["exposed_area_m2"] / base["exposed_area_m2"])) < 0.3
        # loudness in sone: 0.3 dB of sound level is ~2 % of loudness (10 phon doubles it)
        assert other["loudness_n5_sone"] == pytest.approx(base["loudness_n5_sone"], rel=0.03)
        assert other["sharpness_acum"] == pytest.approx(base["sharpness_acum"], rel=0.03)


def test_windowed_loudness_is_exactly_that_of_every_frame(monkeypatch):
    # N5 and sharpness from the frames near the loudest plus the envelope of the others (one
    # mosqito call) equal those of every frame within reach: with the default window, with a
    # window so narrow that the envelope check fails and it widens, and with all frames
    import sitl.acoustics.receivers as receivers

    arrays = {k: np.ascontiguousarray(v, dtype=float) for k, v in mission_like(0.008).items()}
    model = emission_model_for(CFG, GEO)
    calls = []
    mosqito = receivers.zwicker_loudness
    monkeypatch.setattr(receivers, "zwicker_loudness", lambda lv, *a: calls.append(lv.shape[1]) or mosqito(lv, *a))
    got = {}
    for window in (receivers.LOUDNESS_WINDOW_DB, 0.05, 1e9):
        monkeypatch.setattr(receivers, "LOUDNESS_WINDOW_DB", window)
        got[window] = receivers._loudness_at(-50.0, -10.0, arrays, model, CFG)  # under the climb
    assert got[0.05] == got[1e9] and got[receivers.LOUDNESS_WINDOW_DB] == got[1e9] and got[1e9][0] > 1.0
    n_all = calls[-1]
    assert calls[0] < n_all - 1 and len(calls) > 3  # the default window leaves frames out; 0.05 dB widened
    # the bound it rests on: no frame is louder than the band-wise maximum of the frames
    levels = 40.0 + 25.0 * np.random.default_rng(1).random((26, 40))
    n, _ = zwicker_loudness(np.c_[levels, levels.max(axis=1)], model.bands.centres_Hz)
    assert n[:-1].max() <= n[-1]


def test_loudness_matches_mosqito_reference_case():
    # ISO 532-1's reference: a 1 kHz tone at 60 dB SPL, about 4 sone; mosqito from the signal,
    # ours from the third-octave levels of the same signal (mosqito's filter bank)
    from mosqito.sound_level_meter import noct_spectrum
    from mosqito.sq_metrics import loudness_zwst, sharpness_din_st

    fs = 48000
    t = np.arange(0, 1.0, 1 / fs)
    sig = 0.02 * math.sqrt(2) * np.sin(2 * np.pi * 1000 * t)
    n_ref, _, _ = loudness_zwst(sig, fs, field_type="free")
    spec, freqs = noct_spectrum(sig, fs, fmin=24, fmax=12600)
    n, s = zwicker_loudness(20 * np.log10(np.asarray(spec).reshape(-1, 1) / 2e-5), np.asarray(freqs))
    assert n_ref == pytest.approx(4.0, rel=0.05)
    assert n[0] == pytest.approx(n_ref, rel=1e-6)
    assert s[0] == pytest.approx(sharpness_din_st(sig, fs, field_type="free"), rel=1e-6)


def test_receiver_config_errors_name_the_field():
    with pytest.raises(ConfigError, match="'receivers.field_type' must be one of free, diffuse"):
        config_from_dict({"receivers": {"field_type": "open"}}, "acoustics.yaml")
    with pytest.raises(ConfigError, match="'receivers.exclude_radius_m' must be within"):
        config_from_dict({"receivers": {"exclude_radius_m": -1}}, "acoustics.yaml")
