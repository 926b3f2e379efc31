"""Flight-level acoustics: propagation to the grid, culling, LAeq/LAmax/SEL, streaming,
sampling-rate independence, the summary fields and the config file."""
import math

import numpy as np
import pytest

from conftest import CONFIGS
from sitl.acoustics.atmosphere import absorption_dB_per_m
from sitl.acoustics.config import AcousticsConfig, config_from_dict, load_config
from sitl.acoustics.flight import FlightAcoustics, analyse_flight, emission_model_for, record_arrays, summary_fields
from sitl.acoustics.geometry import RotorGeometry
from sitl.acoustics.grid import ReceiverGrid
from sitl.acoustics.propagation import spreading_loss_dB
from sitl.errors import ConfigError

GEO = RotorGeometry.quad("plus", 0.32)
CFG = AcousticsConfig(keep_series=True)


def hover(duration=3.0, dt=0.008, alt=20.0, rpm=1700.0):
    n = int(round(duration / dt))
    t = dt * np.arange(1, n + 1)
    return dict(t_s=t, position_ned_m=np.tile([0.0, 0.0, -alt], (n, 1)), quaternion_wxyz=np.tile([1.0, 0, 0, 0], (n, 1)),
                rotor_rpm=np.full((n, 4), rpm), rotor_thrust_N=np.full((n, 4), 12.75),
                rotor_torque_Nm=np.full((n, 4), 0.47))


def transit(dt, duration=12.0):
    """A climbing, accelerating, tilting pass with rotor speeds that vary smoothly in time."""
    n = int(round(duration / dt))
    t = dt * np.arange(1, n + 1)
    x = 5.0 * t - 10.0
    pos = np.c_[x, 0.3 * x, -(8.0 + 0.8 * t)]
    a = 0.15 * np.sin(0.7 * t)  # pitch, rad
    q = np.c_[np.cos(a / 2), np.zeros(n), np.sin(a / 2), np.zeros(n)]
    rpm = 1750.0 + 250.0 * np.sin(np.outer(t, [1.3, 1.1, 0.9, 1.7]))
    return dict(t_s=t, position_ned_m=pos, quaternion_wxyz=q, rotor_rpm=rpm,
                rotor_thrust_N=12.75 * (rpm / 1694.0) ** 2, rotor_torque_Nm=0.47 * (rpm / 1694.0) ** 2)


def test_receiver_below_a_hover_matches_the_propagation_formula():
    # GIVEN a level hover at 20 m over cell (i, j) of a 1 m grid
    rec = hover()
    grid = ReceiverGrid(-30.0, -30.0, 1.0, 61)
    res = analyse_flight(**rec, geometry=GEO, config=CFG, grid=grid)
    model = emission_model_for(CFG, GEO)
    i, j = grid.cell_of(0.0, 0.0)
    # WHEN the level at that cell is computed by hand from each rotor (own zeta, own distance)
    alpha = absorption_dB_per_m(model.bands.centres_Hz, 15.0, 60.0)
    e = 0.0
    for hub in GEO.positions_body_m + [0.0, 0.0, -20.0]:
        v = np.array([0.0, 0.0, 0.0]) - hub
        d = np.linalg.norm(v)
        lw = model.rotor_spectrum_dB(np.array([math.acos(v[2] / d)]), 1700.0, 12.75, 0.47)[0]
        lp = lw - spreading_loss_dB(d) - alpha * 20.0
        e += np.sum(10 ** (lp / 10))
    # THEN the grid agrees to 0.02 dB, in every frame and in the LAeq-free Leq map
    assert res.receiver_series(i, j)[5] == pytest.approx(10 * np.log10(e), abs=0.02)
    assert res.leq_dB[i, j] == pytest.approx(10 * np.log10(e), abs=0.02)


def test_radius_culling_and_exposure_maps():
    rec = hover(duration=2.0)
    grid = ReceiverGrid(-30.0, -30.0, 1.0, 61)
    res = analyse_flight(**rec, geometry=GEO, config=CFG, grid=grid)
    x, y = np.meshgrid(grid.north_m, grid.east_m, indexing="ij")
    inside = x**2 + y**2 <= 14.0**2
    assert np.all(res.n_receivers == inside.sum()) and inside.sum() == 613  # the paper's 613 receivers
    m = res.spl_map(3)
    assert np.all(np.isfinite(m[inside])) and np.all(np.isnan(m[~inside]))
    assert np.all(np.isnan(res.laeq_dB[~inside]))
    # steady hover: LAeq = LAmax at every cell, SEL = LAeq + 10 log10(T / 1 s), louder below than at the edge
    assert np.allclose(res.laeq_dB[inside], res.lamax_dB[inside], atol=1e-6)
    assert np.allclose(res.sel_dB[inside] - res.laeq_dB[inside], 10 * np.log10(res.duration_s))
    i, j = grid.cell_of(0.0, 0.0)
    assert res.laeq_dB[i, j] > res.laeq_dB[i + 13, j] + 3.0
    assert res.duration_s == pytest.approx(2.0)


def test_streamed_chunks_give_the_same_result():
    rec = transit(0.008)
    whole = analyse_flight(**rec, geometry=GEO, config=CFG)
    acc = FlightAcoustics(emission_model_for(CFG, GEO), whole.grid, CFG)
    for sl in (slice(0, 333), slice(333, 334), slice(334, 1001), slice(1001, None)):
        acc.add(**{k: v[sl] for k, v in rec.items()})
    part = acc.result()
    for name in ("swl_bands_dB", "frame_swl_dB", "spl_avg_dB", "laeq_dB", "lamax_dB", "sel_dB", "series_spl_dB"):
        assert np.allclose(getattr(part, name), getattr(whole, name), equal_nan=True), name
    assert np.array_equal(part.series_ptr, whole.series_ptr)


def test_results_do_not_depend_on_the_simulation_step():
    a = analyse_flight(**transit(0.008), geometry=GEO, config=CFG)
    b = analyse_flight(**transit(0.002), geometry=GEO, config=CFG)
    ca, cb = a.noise_cost(), b.noise_cost()
    assert cb.norm_term == pytest.approx(ca.norm_term, rel=0.005)
    assert cb.max_term == pytest.approx(ca.max_term, abs=0.05)
    for k in ("avg_swl_dB", "max_swl_dB", "avg_spl_receivers_dB", "max_laeq_dB"):
        assert getattr(b, k) == pytest.approx(getattr(a, k), abs=0.05), k
    # while the paper's per-sample sum would grow 4x
    assert np.sum(b.swl_dB**12) / np.sum(a.swl_dB**12) == pytest.approx(4.0, rel=0.01)


def test_summary_fields_and_louder_flight():
    quiet = analyse_flight(**hover(rpm=1600.0), geometry=GEO, config=CFG)
    loud = analyse_flight(**hover(rpm=2000.0), geometry=GEO, config=CFG)
    s = summary_fields(quiet)
    assert set(s) == {"avg_swl_dB", "max_swl_dB", "avg_spl_receivers_dB", "max_laeq_dB"}
    assert all(isinstance(v, float) and math.isfinite(v) for v in s.values())
    for k, v in summary_fields(loud).items():
        assert v > s[k] + 3.0, k
    assert quiet.swl_bands_dB.shape == (len(quiet.t_s), quiet.bands.n)


def test_source_only_analysis_matches_the_full_one():
    rec = transit(0.008)
    full = analyse_flight(**rec, geometry=GEO, config=CFG)
    src = analyse_flight(**rec, geometry=GEO, config=CFG, maps=False)
    assert np.array_equal(src.swl_bands_dB, full.swl_bands_dB) and src.max_swl_dB == full.max_swl_dB
    assert math.isnan(summary_fields(src)["max_laeq_dB"])
    arrays = record_arrays(full)
    assert arrays["source_swl_bands_dB"].shape == (len(rec["t_s"]), full.bands.n)
    assert set(arrays) == {"source_swl_bands_dB", "source_swl_dB", "source_swl_dBA"}
    assert all(a.shape[0] == len(rec["t_s"]) for a in arrays.values())
    assert full.bands.centres_Hz[0] == pytest.approx(39.81, abs=0.01)


def test_record_errors_are_one_line():
    rec = hover(duration=0.5)
    rec["rotor_rpm"] = rec["rotor_rpm"][:, :3]
    with pytest.raises(ConfigError, match="'rotor_rpm' has shape"):
        analyse_flight(**rec, geometry=GEO, config=CFG)
    rec = hover(duration=0.5)
    rec["rotor_thrust_N"][17, 2] = np.nan
    with pytest.raises(ConfigError, match="'rotor_thrust_N' is not finite at row 17"):
        analyse_flight(**rec, geometry=GEO, config=CFG)


def test_shipped_yaml_is_the_default_config():
    assert load_config(CONFIGS / "acoustics.yaml") == AcousticsConfig()


@pytest.mark.parametrize("data, words", [
    ({"grid": {"radius": 14}}, "unknown field 'grid.radius'"),
    ({"emission": {"model": "cnn"}}, "'emission.model' must be one of directivity, dnn, poly"),
    ({"atmosphere": {"humidity_pct": 140}}, "'atmosphere.humidity_pct' must be in (0, 100]"),
    ({"frame_dt_s": "fast"}, "'frame_dt_s' must be a finite number"),
    ({"emission": {"tones": 1}}, "'emission.tones' must be true or false"),
])
def test_config_errors_name_the_field(data, words):
    with pytest.raises(ConfigError) as exc:
        config_from_dict(data, "acoustics.yaml")
    assert words in str(exc.value) and "acoustics.yaml" in str(exc.value)


def test_malformed_yaml(tmp_path):
    p = tmp_path / "a.yaml"
    p.write_text("grid: [1, 2\n")
    with pytest.raises(ConfigError, match="malformed YAML"):
        load_config(p)


def test_a_config_is_parsed_once_and_again_when_its_file_changes(tmp_path):
    import os

    p = tmp_path / "a.yaml"
    p.write_text("grid:\n  radius_m: 12.0\n")
    first = load_config(p)
    assert load_config(p) is first and first.grid.radius_m == 12.0
    p.write_text("grid:\n  radius_m: 13.0\n")
    os.utime(p, ns=(p.stat().st_atime_ns, p.stat().st_mtime_ns + 10_000_000))  # a new version, even within one tick
    assert load_config(p).grid.radius_m == 13.0
    p.unlink()
    with pytest.raises(ConfigError, match="a.yaml: cannot read acoustics config"):
        load_config(p)
