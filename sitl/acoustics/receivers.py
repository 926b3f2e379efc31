"""Receiver noise objectives of a flight (issue 15): what people on the ground hear.

Per receiver of the ground grid (the maps of flight.py): LAFmax (A-weighted, time weighting
F, 125 ms), LAeq and SEL. Over the receivers, leaving out those within exclude_radius_m
(horizontally) of the take-off point (the record's first position) and of the landing point
(its last), since a vehicle a metre above a receiver there is loud whatever the gains:

- lamax_max_dBA: the largest LAFmax;
- sel_energy_mean_dBA: 10 log10 of the mean of 10^(SEL / 10) over the receivers reached;
- exposed_area_m2: the ground area (cells x spacing^2) whose LAFmax exceeds lamax_limit_dBA;
- loudness_n5_sone: ISO 532-1 Zwicker loudness, stationary per acoustic frame from the
  third-octave levels, at the most exposed receiver (largest SEL), exceeded 5 % of the time
  the vehicle is within the culling radius of it (mosqito);
- sharpness_acum: DIN 45692 sharpness (mosqito) at that receiver, the duration-weighted mean
  over the frames whose loudness is at least N5 (the loud part that N5 describes).

All come from fixed acoustic frames (frame_dt_s), so they do not depend on the telemetry rate.
"""
from __future__ import annotations

import math

import numpy as np

from sitl.acoustics.atmosphere import absorption_dB_per_m
from sitl.acoustics.config import AcousticsConfig, load_config
from sitl.acoustics.flight import AcousticResult, FlightAcoustics, emission_model_for
from sitl.acoustics.grid import ReceiverGrid
from sitl.acoustics.ground_map import build_frames, frame_ids, receiver_bands

OBJECTIVES = ("lamax_max_dBA", "sel_energy_mean_dBA", "exposed_area_m2", "loudness_n5_sone", "sharpness_acum")
ISO532_CENTRES_HZ = 1000.0 * 10.0 ** (np.arange(-16, 12) / 10.0)  # the 28 third-octave bands 25 Hz - 12.5 kHz
_ARRAYS = ("t_s", "position_ned_m", "quaternion_wxyz", "rotor_rpm", "rotor_thrust_N", "rotor_torque_Nm")


def zwicker_loudness(levels_dB: np.ndarray, centres_Hz: np.ndarray, field_type: str = "free"):
    """(N sone, S acum), each (n,), of n stationary spectra levels_dB (n_bands, n) in third-octave
    bands centred at centres_Hz (bands outside 25 Hz - 12.5 kHz are dropped, missing ones silent).

    mosqito's ISO 532-1 core from third-octave levels (_main_loudness, _calc_slopes): its public
    entry points take a time signal or a uniform fine spectrum and filter it into bands again."""
    from mosqito.sq_metrics import sharpness_din_from_loudness
    from mosqito.sq_metrics.loudness.loudness_zwst._calc_slopes import _calc_slopes
    from mosqito.sq_metrics.loudness.loudness_zwst._main_loudness import _main_loudness

    levels = np.asarray(levels_dB, dtype=float).reshape(len(centres_Hz), -1)
    spec = np.full((ISO532_CENTRES_HZ.shape[0], levels.shape[1]), -60.0)
    idx = np.rint(10.0 * np.log10(np.asarray(centres_Hz, dtype=float) / 1000.0)).astype(int) + 16
    ok = (idx >= 0) & (idx < ISO532_CENTRES_HZ.shape[0])
    spec[idx[ok]] = levels[ok]
    pad = spec.shape[1] == 1  # mosqito's 1-D path returns scalars; keep the 2-D one
    nm = _main_loudness(np.repeat(spec, 2, axis=1) if pad else spec, field_type)
    n, n_spec = _calc_slopes(nm)
    s = sharpness_din_from_loudness(n, n_spec)
    n, s = np.atleast_1d(n), np.atleast_1d(s)
    return (n[:1], s[:1]) if pad else (n, s)


def _record_arrays(record) -> dict:
    get = (lambda k: record[k]) if isinstance(record, dict) else (lambda k: getattr(record, k))
    return {k: np.ascontiguousarray(get(k), dtype=float) for k in _ARRAYS}


def receiver_objectives(record, config: AcousticsConfig | None = None, *, geometry=None, model=None,
                        result: AcousticResult | None = None, loudness: bool | None = None) -> dict:
    """The receiver objectives (OBJECTIVES, floats; NaN where no receiver counts) of a flight.

    record: a FlightRecord, or a mapping with its arrays t_s, position_ned_m, quaternion_wxyz,
    rotor_rpm, rotor_thrust_N, rotor_torque_Nm (NED, body FRD). geometry: the rotors
    (default: from the record's meta); model: the emission model (default: the config's);
    result: the flight's maps if already computed (else they are computed here). loudness:
    whether to compute N5 and sharpness (~50 ms of mosqito; default: receivers.loudness)."""
    cfg = config or load_config()
    arr = _record_arrays(record)
    if model is None:
        if geometry is None:
            from sitl.acoustics.geometry import rotor_geometry

            geometry = rotor_geometry(record.meta)
        model = emission_model_for(cfg, geometry)
    if result is None:
        pos = arr["position_ned_m"]
        grid = ReceiverGrid.covering(pos[:, 0], pos[:, 1], spacing_m=cfg.grid.spacing_m, radius_m=cfg.grid.radius_m,
                                     n=cfg.grid.n, height_m=cfg.grid.height_m)
        acc = FlightAcoustics(model, grid, cfg)
        acc.add(*(arr[k] for k in _ARRAYS))
        result = acc.result()
    return objectives_of(result, arr, model, cfg, cfg.receivers.loudness if loudness is None else loudness)


def objectives_of(result: AcousticResult, arrays: dict, model, cfg: AcousticsConfig, loudness: bool) -> dict:
    rc = cfg.receivers
    g = result.grid
    pos = arrays["position_ned_m"]
    north, east = np.meshgrid(g.north_m, g.east_m, indexing="ij")
    keep = np.isfinite(result.sel_dB)
    for p in (pos[0], pos[-1]):
        keep &= (north - p[0]) ** 2 + (east - p[1]) ** 2 > rc.exclude_radius_m ** 2
    out = dict.fromkeys(OBJECTIVES, math.nan)
    if not keep.any():
        out["exposed_area_m2"] = 0.0
        return out
    lafmax, sel = result.lafmax_dB[keep], result.sel_dB[keep]
    out["lamax_max_dBA"] = float(np.max(lafmax))
    out["sel_energy_mean_dBA"] = float(10.0 * np.log10(np.mean(10.0 ** (0.1 * sel))))
    out["exposed_area_m2"] = float(np.count_nonzero(lafmax > rc.lamax_limit_dBA) * g.spacing_m ** 2)
    if loudness and cfg.bands == "third_octave":
        i, j = np.argwhere(keep)[np.argmax(sel)]
        out["loudness_n5_sone"], out["sharpness_acum"] = _loudness_at(float(g.north_m[i]), float(g.east_m[j]),
                                                                      arrays, model, cfg)
    return out


LOUDNESS_WINDOW_DB = 10.0  # loudness first for the frames within this of the loudest (A-weighted) frame


def _loudness_at(north_m: float, east_m: float, arr: dict, model, cfg: AcousticsConfig) -> tuple[float, float]:
    """(N5 sone, sharpness acum) at one receiver over the frames the vehicle is within reach.

    Exactly the N5 and sharpness of every such frame's loudness, computed for fewer frames:
    ISO 532-1 loudness does not decrease when a band level rises, so no frame is louder than
    the band-wise maximum (envelope) of the frames. Loudness is computed for the frames
    within LOUDNESS_WINDOW_DB of the loudest A-weighted level, together with the envelope of
    the others (one mosqito call); when the envelope is quieter than the N5 of the computed
    frames, the others cannot reach N5 (nor the frames above it that set the sharpness), so
    both are exact. Otherwise the window widens (at most to all frames)."""
    t = arr["t_s"]
    step = np.diff(np.r_[t[0] - (t[1] - t[0] if t.shape[0] > 1 else cfg.frame_dt_s), t])
    origin = float(t[0] - step[0])
    ids = frame_ids(t, step, origin, cfg.frame_dt_s)
    pos = arr["position_ned_m"]
    # Only the frames whose middle step is within reach (their geometry), built from their own steps.
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    mid = (starts + np.r_[starts[1:], ids.shape[0]] - 1) // 2
    reach = (pos[mid, 0] - north_m) ** 2 + (pos[mid, 1] - east_m) ** 2 <= cfg.grid.radius_m ** 2
    if not reach.any():
        return math.nan, math.nan
    rows = np.isin(ids, ids[starts[reach]])
    fr = build_frames(ids[rows], origin, cfg.frame_dt_s, step[rows], pos[rows], arr["quaternion_wxyz"][rows],
                      arr["rotor_rpm"][rows], arr["rotor_thrust_N"][rows], arr["rotor_torque_Nm"][rows],
                      model.rpm_exponent)
    a = cfg.atmosphere
    alpha = absorption_dB_per_m(model.bands.centres_Hz, a.temperature_C, a.humidity_pct, a.pressure_kPa)
    bands = np.zeros((len(fr), model.bands.n))
    active = np.zeros(len(fr), dtype=np.bool_)
    receiver_bands(fr.position_ned_m, fr.rotation, fr.rpm, fr.thrust_N, fr.torque_Nm, model.geometry.positions_body_m,
                   True, *model.params(), alpha, north_m, east_m, cfg.grid.height_m, cfg.grid.radius_m, bands, active)
    if not active.any():
        return math.nan, math.nan
    levels = 10.0 * np.log10(np.maximum(bands[active], 1e-12))  # (frames, bands)
    dur = fr.duration_s[active]
    la = 10.0 * np.log10(np.maximum(bands[active] @ (10.0 ** (0.1 * model.bands.a_weights_dB)), 1e-12))
    window = LOUDNESS_WINDOW_DB
    while True:
        near = la >= la.max() - window
        rest = ~near
        spectra = levels[near] if not rest.any() else np.vstack([levels[near], levels[rest].max(axis=0)])
        n, s = zwicker_loudness(spectra.T, model.bands.centres_Hz, cfg.receivers.field_type)
        n5, sharp = n5_and_sharpness(n[:near.sum()], s[:near.sum()], dur[near], math.fsum(dur))
        if not rest.any() or (math.isfinite(n5) and n[-1] < n5):
            return n5, sharp
        window = max(2.0 * window, LOUDNESS_WINDOW_DB)


def n5_and_sharpness(n: np.ndarray, s: np.ndarray, dur: np.ndarray, total_s: float) -> tuple[float, float]:
    """N5: the loudness exceeded during 5 % of total_s by the frames (loudness n, duration dur, in
    time order; frames not given are quieter than N5); sharpness: the duration-weighted mean of
    s over the frames at least as loud as N5. Both NaN when the frames given last less than
    5 % of total_s (N5 is then among the others)."""
    order = np.argsort(-n, kind="stable")
    cum = np.cumsum(dur[order])
    k = int(np.searchsorted(cum, 0.05 * total_s))
    if k >= n.shape[0]:
        return math.nan, math.nan
    n5 = float(n[order][k])
    loud = n >= n5
    return n5, float(np.sum(s[loud] * dur[loud]) / np.sum(dur[loud]))
