"""The fast ground-map kernel against a slow exact evaluation (test only): every acoustic
frame, every receiver within the culling radius, every rotor from its own hub with its own
radiation angle (the emission model's public rotor_spectrum_dB), spherical spreading and
ISO 9613-1 absorption at the centre distance. Maps agree within 0.2 dB (issue 10)."""
import numpy as np
import pytest

from sitl.acoustics.atmosphere import absorption_dB_per_m
from sitl.acoustics.config import AcousticsConfig
from sitl.acoustics.flight import analyse_flight, emission_model_for
from sitl.acoustics.geometry import RotorGeometry
from sitl.acoustics.grid import ReceiverGrid
from sitl.acoustics.ground_map import build_frames, frame_ids
from sitl.acoustics.propagation import spreading_loss_dB

GEO = RotorGeometry.quad("x", 0.32)
CFG = AcousticsConfig()


def climbing_pass(dt=0.008, duration=16.0):
    """Lift-off at 1 m over the grid, a tilted climbing transit to 25 m, rotor speeds varying
    at 3 Hz (frame-to-frame changes) and slowly between rotors."""
    n = int(round(duration / dt))
    t = dt * np.arange(1, n + 1)
    x = 4.0 * t - 30.0
    pos = np.c_[x, 0.5 * x + 3.0, -(1.0 + 1.5 * t)]
    a = 0.12 * np.sin(0.9 * t) + 0.05  # pitch, rad
    q = np.c_[np.cos(a / 2), 0.2 * np.sin(a / 2), np.sin(a / 2), np.zeros(n)]
    q /= np.linalg.norm(q, axis=1)[:, None]
    rpm = 1750.0 + 30.0 * np.sin(np.outer(t, [1.3, 1.1, 0.9, 1.7])) + 40.0 * np.sin(2 * np.pi * 3.0 * t)[:, None]
    return dict(t_s=t, position_ned_m=pos, quaternion_wxyz=q, rotor_rpm=rpm,
                rotor_thrust_N=12.75 * (rpm / 1694.0) ** 2, rotor_torque_Nm=0.47 * (rpm / 1694.0) ** 2)


def exact_maps(rec, grid, cfg=CFG, every=3):
    """(e_z, e_a) exposures (energy s) and (lz_max, la_max) frame maxima (energy) on every
    `every`-th cell in each direction (the exact sums are slow), NaN on the others."""
    model = emission_model_for(cfg, GEO)
    t = rec["t_s"]
    step = np.diff(np.r_[t[0] - (t[1] - t[0]), t])
    origin = t[0] - step[0]
    ids = frame_ids(t, step, origin, cfg.frame_dt_s)
    fr = build_frames(ids, origin, cfg.frame_dt_s, step, rec["position_ned_m"], rec["quaternion_wxyz"],
                      rec["rotor_rpm"], rec["rotor_thrust_N"], rec["rotor_torque_Nm"], model.rpm_exponent)
    alpha = absorption_dB_per_m(model.bands.centres_Hz, cfg.atmosphere.temperature_C, cfg.atmosphere.humidity_pct)
    aw = 10 ** (model.bands.a_weights_dB / 10)
    x, y = np.meshgrid(grid.north_m[::every], grid.east_m[::every], indexing="ij")
    cells = np.c_[x.ravel(), y.ravel(), np.full(x.size, -grid.height_m)]
    out = {k: np.zeros(x.size) for k in ("e_z", "e_a", "lz_max", "la_max")}
    for f in range(len(fr)):
        p, rot = fr.position_ned_m[f], fr.rotation[f]
        act = np.flatnonzero(np.hypot(cells[:, 0] - p[0], cells[:, 1] - p[1]) <= cfg.grid.radius_m)
        band = np.zeros((act.size, model.bands.n))
        for r, hub_body in enumerate(GEO.positions_body_m):
            v = cells[act] - (p + rot @ hub_body)
            d = np.linalg.norm(v, axis=1)
            zeta = np.arccos(np.clip(v @ rot[:, 2] / d, -1.0, 1.0))
            lw = model.rotor_spectrum_dB(zeta, fr.rpm[f, r], fr.thrust_N[f, r], fr.torque_Nm[f, r])
            band += 10 ** ((lw - spreading_loss_dB(d)[:, None]) / 10)
        band *= 10 ** (-alpha * np.linalg.norm(cells[act] - p, axis=1)[:, None] / 10)
        ez, ea = band.sum(axis=1), band @ aw
        out["e_z"][act] += ez * fr.duration_s[f]
        out["e_a"][act] += ea * fr.duration_s[f]
        out["lz_max"][act] = np.maximum(out["lz_max"][act], ez)
        out["la_max"][act] = np.maximum(out["la_max"][act], ea)
    full = {k: np.full(grid.shape, np.nan) for k in out}
    for k, v in out.items():
        full[k][::every, ::every] = v.reshape(x.shape)
    return full


@pytest.fixture(scope="module")
def reference():
    rec = climbing_pass()
    grid = ReceiverGrid.covering(rec["position_ned_m"][:, 0], rec["position_ned_m"][:, 1])
    return rec, grid, exact_maps(rec, grid)


def test_maps_match_the_exact_evaluation(reference):
    rec, grid, ref = reference
    res = analyse_flight(**rec, geometry=GEO, config=CFG, grid=grid)
    sub = np.isfinite(ref["e_a"])
    reached = sub & (ref["e_a"] > 0)
    assert np.array_equal(np.isfinite(res.laeq_dB[sub]), reached[sub]) and reached.sum() > 250
    with np.errstate(divide="ignore"):
        want = {"leq_dB": 10 * np.log10(ref["e_z"] / res.duration_s), "laeq_dB": 10 * np.log10(ref["e_a"] / res.duration_s),
                "sel_dB": 10 * np.log10(ref["e_a"]), "lmax_dB": 10 * np.log10(ref["lz_max"]),
                "lamax_dB": 10 * np.log10(ref["la_max"])}
    for name, w in want.items():
        err = np.abs(getattr(res, name)[reached] - w[reached])
        assert err.max() < 0.2, (name, err.max())
