"""Hook to the acoustic model (``sitl.acoustics``): broadband source SWL per record row, ground SPL map.

The cost takes the SWL as an array, so it works with or without an acoustic
model; this module is the one place that knows the model's API. Without
``sitl.acoustics`` (or its shipped emission weights) both functions return None
and the noise term is reported as unavailable (``metrics['noise_model']``).

The source SWL is the acoustic model's broadband sound power toward the ground
point below the vehicle, every rotor at its own speed, with the BPF tones from
the rotor thrust and torque (``configs/acoustics.yaml``); the rotor positions come
from the record's airframe geometry (``meta['rotor_positions_m']``).
"""
from __future__ import annotations

import numpy as np

_STATE: dict = {}


def _model(rec):
    """(config, emission model) for the record's rotor layout, or None without an acoustic model."""
    try:
        from sitl.acoustics.config import load_config
        from sitl.acoustics.flight import emission_model_for
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith("sitl.acoustics"):
            return None
        raise
    from sitl.acoustics.geometry import rotor_geometry

    geometry = rotor_geometry(rec.meta)
    key = np.asarray(geometry.positions_body_m).tobytes()
    if key not in _STATE:
        cfg = _STATE.setdefault("config", load_config())
        try:
            model = emission_model_for(cfg, geometry)
        except FileNotFoundError:
            return None
        _STATE[key] = (cfg, geometry, model)
    return _STATE[key]


def available(rec) -> bool:
    return _model(rec) is not None


def source_swl_dB(rec) -> np.ndarray | None:
    """Broadband source sound power level, dB re 1 pW, shape (n_rows,), or None without an acoustic model."""
    m = _model(rec)
    if m is None or len(rec.t_s) == 0:
        return None
    from sitl.acoustics.bands import to_dB
    from sitl.acoustics.emission import DB_FLOOR, source_energy

    _, _, model = m
    e, _ = source_energy(rec.rotor_rpm, rec.quaternion_wxyz, model, rec.rotor_thrust_N, rec.rotor_torque_Nm)
    return to_dB(e.sum(axis=1), DB_FLOOR)


def ground_spl_map(rec) -> dict | None:
    """Equivalent continuous ground SPL over the flight on the receiver grid, or None.

    Returns ``{"x_m": east (nx,), "y_m": north (ny,), "spl_dB": (nx, ny), "avg_spl_receivers_dB": float}``
    in the paper's local ENU frame (NaN where the vehicle never came within the culling radius).
    """
    m = _model(rec)
    if m is None or len(rec.t_s) < 2:
        return None
    from sitl.acoustics.flight import analyse_flight

    cfg, geometry, _ = m
    res = analyse_flight(rec.t_s, rec.position_ned_m, rec.quaternion_wxyz, rec.rotor_rpm, rec.rotor_thrust_N,
                         rec.rotor_torque_Nm, geometry=geometry, config=cfg)
    # Grid cell (i, j) = (north_i, east_j): transpose to (east, north) for x-east / y-north plots.
    return {"x_m": res.grid.east_m, "y_m": res.grid.north_m, "spl_dB": np.asarray(res.leq_dB).T,
            "avg_spl_receivers_dB": res.avg_spl_receivers_dB}


def receiver_levels(rec, terms) -> dict | None:
    """The receiver objectives of ``terms`` (names of :data:`tuner.scoring.cost.RECEIVER_TERMS`) for a flight, or None.

    None without an acoustic model or when ``terms`` is empty. Through
    :func:`sitl.acoustics.receivers.receiver_objectives` (the receiver grid); loudness and
    sharpness (mosqito) only when one of them is asked for.
    """
    from tuner.scoring.cost import LOUDNESS_TERMS

    m = _model(rec) if terms else None
    if m is None or len(rec.t_s) < 2:
        return None
    from sitl.acoustics.receivers import receiver_objectives

    cfg, _, model = m
    rec = _finite_rows(rec)
    if rec is None:
        return None
    out = receiver_objectives(rec, cfg, model=model, loudness=any(k in LOUDNESS_TERMS for k in terms))
    return {k: out[k] for k in terms}


_RECEIVER_ARRAYS = ("t_s", "position_ned_m", "quaternion_wxyz", "rotor_rpm", "rotor_thrust_N", "rotor_torque_Nm")


# Beyond this distance from the origin the state has diverged numerically (the missions span < 1 km): an
# x500 ZN flight in turbulence reached 1e127 m before its crash row, and a receiver grid sized on that
# exceeded numpy's largest array.
DIVERGED_POSITION_M = 1.0e4


def _finite_rows(rec):
    """``rec`` itself, or -- a flight that diverged (its crash row holds NaN: CRASH_NAN, or its position ran
    off beyond DIVERGED_POSITION_M first) -- the receiver arrays up to its last sound row (None if fewer than
    two), so the receiver grid is not sized on NaN or on a runaway state."""
    import numpy as np

    arrays = {k: np.asarray(getattr(rec, k)) for k in _RECEIVER_ARRAYS}
    ok = np.ones(len(arrays["t_s"]), dtype=bool)
    for a in arrays.values():
        ok &= np.isfinite(a.reshape(len(a), -1)).all(axis=1)
    with np.errstate(invalid="ignore"):
        ok &= ~(np.abs(arrays["position_ned_m"]) > DIVERGED_POSITION_M).any(axis=1)
    if ok.all():
        return rec
    n = int(np.argmin(ok))  # the first non-finite row: the flight ended there
    return {k: a[:n] for k, a in arrays.items()} if n >= 2 else None
