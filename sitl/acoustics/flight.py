"""Acoustics of a flight: a pure function of the flight record (or of its chunks, streamed).

analyse_flight() takes the record arrays (NED world, FRD body, quaternion [w, x, y, z]
body -> NED) and returns an AcousticResult: the source sound power per step (per band and
broadband, toward the ground point below), the receiver levels per acoustic frame on the
ground grid, LAeq / LAmax / SEL maps, the mean SPL over receivers and the noise cost term.
FlightAcoustics does the same incrementally (add() each chunk, then result()).

Conventions of the summary figures (paper, Results: "arithmetic means over time"):
- avg_swl_dB: time mean of the broadband source SWL (dB), steps weighted by duration;
- max_swl_dB: maximum of the frame (frame_dt_s) energy-mean broadband SWL;
- avg_spl_receivers_dB: per frame, the arithmetic mean in dB over the active (culled)
  receivers; then its time mean over frames with any active receiver;
- max_laeq_dB: the largest LAeq over the grid, LAeq over the whole flight duration.
LAmax / Lmax are the largest frame levels (a 0.1-s Leq); LAFmax the largest A-weighted level
with IEC 61672-1 time weighting F (125 ms) over the frames' levels; SEL is the A-weighted
exposure re 1 s, LAeq + 10 log10(T / 1 s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl.acoustics.bands import BandSet, to_dB
from sitl.acoustics.config import AcousticsConfig
from sitl.acoustics.emission import DB_FLOOR, EmissionModel, build_emission_model, load_spectrum_model, source_energy
from sitl.acoustics.geometry import RotorGeometry
from sitl.acoustics.grid import ReceiverGrid
from sitl.acoustics.ground_map import (BLOCK_FRAMES, NEAR_M, block_states, build_frames, frame_ids, map_kernel,
                                       max_cells_per_frame, plan_blocks)
from sitl.acoustics.noise_cost import NoiseCost, noise_cost_term
from sitl.acoustics.propagation import absorption_factor_table
from sitl.acoustics.atmosphere import absorption_dB_per_m
from sitl.errors import ConfigError

_MODEL_CACHE: dict = {}


def emission_model_for(config: AcousticsConfig, geometry: RotorGeometry) -> EmissionModel:
    """The tabulated emission model of a configuration (cached: building takes ~20 ms)."""
    e, a = config.emission, config.atmosphere
    key = (e, config.bands, a.temperature_C, a.pressure_kPa, geometry.positions_body_m.tobytes(),
           geometry.n_blades, geometry.diameter_m)
    if key not in _MODEL_CACHE:
        spec = load_spectrum_model(e.model, e.weights)
        geo = RotorGeometry(np.asarray(geometry.positions_body_m, dtype=float), geometry.n_blades,
                            geometry.diameter_m, e.blade_volume_m3, e.effective_radius_frac)
        _MODEL_CACHE[key] = build_emission_model(
            spec, bands=BandSet.named(config.bands), geometry=geo, rpm_exponent=e.rpm_exponent,
            tones_enabled=e.tones, temperature_C=a.temperature_C, pressure_kPa=a.pressure_kPa,
            source=f"{e.model}:{e.weights or 'shipped'}")
    return _MODEL_CACHE[key]


@dataclass(frozen=True)
class AcousticResult:
    """Acoustics of one flight. Shapes: N steps, F frames, B bands, grid n x n.

    Source (toward the nadir, dB re 1 pW): swl_bands_dB (N, B), swl_dB (N,), swl_dBA (N,),
    frame_swl_dB (F,). Receivers (dB re 20 uPa): spl_avg_dB / spla_avg_dB (F,) mean over the
    n_receivers (F,) active cells; maps (n, n), NaN where no frame reached the cell: leq_dB,
    laeq_dB (over duration_s), lmax_dB, lamax_dB (largest frame levels), lafmax_dB (the largest
    A-weighted level with time weighting F, 125 ms), sel_dB (A-weighted, re 1 s). Sparse
    per-frame levels: series_ptr (F + 1,) into series_cell (i * n + j), series_spl_dB,
    series_spla_dB.
    """

    t_s: np.ndarray
    bands: BandSet
    swl_bands_dB: np.ndarray
    swl_dB: np.ndarray
    swl_dBA: np.ndarray
    step_s: np.ndarray
    frame_t_s: np.ndarray
    frame_duration_s: np.ndarray
    frame_swl_dB: np.ndarray
    spl_avg_dB: np.ndarray
    spla_avg_dB: np.ndarray
    n_receivers: np.ndarray
    grid: ReceiverGrid
    radius_m: float
    duration_s: float
    leq_dB: np.ndarray
    laeq_dB: np.ndarray
    lmax_dB: np.ndarray
    lamax_dB: np.ndarray
    lafmax_dB: np.ndarray
    sel_dB: np.ndarray
    series_ptr: np.ndarray
    series_cell: np.ndarray
    series_spl_dB: np.ndarray
    series_spla_dB: np.ndarray
    noise_p: float

    @property
    def avg_swl_dB(self) -> float:
        return float(np.sum(self.swl_dB * self.step_s) / np.sum(self.step_s))

    @property
    def max_swl_dB(self) -> float:
        return float(np.max(self.frame_swl_dB))

    @property
    def avg_spl_receivers_dB(self) -> float:
        ok = self.n_receivers > 0
        if not ok.any():
            return float("nan")
        return float(np.sum(self.spl_avg_dB[ok] * self.frame_duration_s[ok]) / np.sum(self.frame_duration_s[ok]))

    @property
    def max_laeq_dB(self) -> float:
        return float(np.nanmax(self.laeq_dB)) if np.isfinite(self.laeq_dB).any() else float("nan")

    def noise_cost(self, p: float | None = None) -> NoiseCost:
        """The paper's noise term ||s||_p^p + max(s) in its sampling-rate independent form."""
        return noise_cost_term(self.swl_dB, self.step_s, self.frame_swl_dB, self.noise_p if p is None else p)

    def spl_map(self, frame: int, a_weighted: bool = False) -> np.ndarray:
        """(n, n) receiver level in one frame, dB; NaN outside the culling radius."""
        if self.series_ptr.shape[0] == 0:
            raise ValueError("per-frame levels were not kept (keep_series: false)")
        out = np.full(self.grid.n * self.grid.n, np.nan)
        s = slice(self.series_ptr[frame], self.series_ptr[frame + 1])
        out[self.series_cell[s]] = (self.series_spla_dB if a_weighted else self.series_spl_dB)[s]
        return out.reshape(self.grid.shape)

    def receiver_series(self, i: int, j: int, a_weighted: bool = False) -> np.ndarray:
        """(F,) level of cell (i, j) per frame, dB; NaN while the cell is outside the radius."""
        if self.series_ptr.shape[0] == 0:
            raise ValueError("per-frame levels were not kept (keep_series: false)")
        out = np.full(self.frame_t_s.shape[0], np.nan)
        hit = np.flatnonzero(self.series_cell == i * self.grid.n + j)
        frame = np.searchsorted(self.series_ptr, hit, side="right") - 1
        out[frame] = (self.series_spla_dB if a_weighted else self.series_spl_dB)[hit]
        return out


def summary_fields(result: AcousticResult) -> dict:
    """The acoustic fields of `sitl simulate --json`."""
    return {"avg_swl_dB": result.avg_swl_dB, "max_swl_dB": result.max_swl_dB,
            "avg_spl_receivers_dB": result.avg_spl_receivers_dB, "max_laeq_dB": result.max_laeq_dB}


def record_arrays(result: AcousticResult) -> dict:
    """Per-step arrays for the flight record: the source spectra toward the nadir (N, B) and
    the broadband and A-weighted source levels (N,), dB re 1 pW. The band centres, not per
    step, belong in the record's meta: result.bands.centres_Hz.tolist()."""
    return {"source_swl_bands_dB": result.swl_bands_dB, "source_swl_dB": result.swl_dB,
            "source_swl_dBA": result.swl_dBA}


def _check(name, arr, shape_tail):
    a = np.ascontiguousarray(arr, dtype=float)
    if a.ndim != 1 + len(shape_tail) or tuple(a.shape[1:]) != shape_tail:
        raise ConfigError(f"flight record: '{name}' has shape {a.shape}, expected (N, {', '.join(map(str, shape_tail))})"
                          if shape_tail else f"flight record: '{name}' has shape {a.shape}, expected (N,)")
    if not np.isfinite(a).all():
        row = int(np.flatnonzero((~np.isfinite(a.reshape(a.shape[0], -1))).any(axis=1))[0])
        raise ConfigError(f"flight record: '{name}' is not finite at row {row}")
    return a


class FlightAcoustics:
    """Incremental analysis of a flight delivered in chunks (the MAVLink SITL streams).

    The grid must be known up front (e.g. ReceiverGrid.covering the mission's waypoints).
    With maps=False only the source side is computed (receiver fields are NaN).
    """

    def __init__(self, model: EmissionModel, grid: ReceiverGrid | None, config: AcousticsConfig, maps: bool = True):
        if maps and grid is None:
            raise ValueError("a receiver grid is needed for maps")
        grid = grid or ReceiverGrid(0.0, 0.0, config.grid.spacing_m, 1, config.grid.height_m)
        self.model, self.grid, self.config, self.maps = model, grid, config, maps
        self._alpha = absorption_dB_per_m(model.bands.centres_Hz, config.atmosphere.temperature_C,
                                          config.atmosphere.humidity_pct, config.atmosphere.pressure_kPa)
        self._aw = 10.0 ** (model.bands.a_weights_dB / 10.0)
        shape = grid.shape
        self._e_a, self._e_z = np.zeros(shape), np.zeros(shape)
        self._la_max, self._lz_max, self._laf_max = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self._laf_y, self._laf_t = np.zeros(shape), np.full(shape, -np.inf)  # F-weighting state
        self._t_origin = None
        self._t_last = None
        self._pending = None
        self._src = {k: [] for k in ("t", "step", "e", "ea", "ids", "bands")}
        self._frames = {k: [] for k in ("t", "dur", "lp", "la", "n", "ptr", "cell", "slp", "sla")}
        self._nnz = 0
        self._abs_tab, self._abs_max = None, 0.0
        self._with_tones = None  # tones only if every chunk brings thrust and torque

    def add(self, t_s, position_ned_m, quaternion_wxyz, rotor_rpm, rotor_thrust_N=None, rotor_torque_Nm=None) -> None:
        """Append a chunk of record rows (t_s (n,) s, increasing across chunks)."""
        t = _check("t_s", t_s, ())
        nr = self.model.geometry.n_rotors
        pos = _check("position_ned_m", position_ned_m, (3,))
        quat = _check("quaternion_wxyz", quaternion_wxyz, (4,))
        rpm = _check("rotor_rpm", rotor_rpm, (nr,))
        with_tones = rotor_thrust_N is not None and rotor_torque_Nm is not None
        thr = _check("rotor_thrust_N", rotor_thrust_N, (nr,)) if with_tones else np.zeros_like(rpm)
        tor = _check("rotor_torque_Nm", rotor_torque_Nm, (nr,)) if with_tones else np.zeros_like(rpm)
        n = t.shape[0]
        if n == 0:
            return
        if not all(a.shape[0] == n for a in (pos, quat, rpm, thr, tor)):
            raise ConfigError("flight record: arrays have different numbers of rows")
        if np.any(np.diff(t) <= 0) or (self._t_last is not None and t[0] <= self._t_last):
            raise ConfigError("flight record: 't_s' must increase strictly")
        prev = self._t_last if self._t_last is not None else t[0] - (t[1] - t[0] if n > 1 else self.config.frame_dt_s)
        step = np.diff(np.r_[prev, t])
        if self._t_origin is None:
            self._t_origin = float(t[0] - step[0])
        self._t_last = float(t[-1])
        self._with_tones = with_tones if self._with_tones is None else (self._with_tones and with_tones)

        e, _ = source_energy(rpm, quat, self.model, thr if with_tones else None, tor if with_tones else None)
        ids = frame_ids(t, step, self._t_origin, self.config.frame_dt_s)
        for k, v in (("t", t), ("step", step), ("e", e.sum(axis=1)), ("ea", e @ self._aw), ("ids", ids), ("bands", e)):
            self._src[k].append(v)

        if not self.maps:
            return
        chunk = (ids, step, pos, quat, rpm, thr, tor)
        if self._pending is not None:
            chunk = tuple(np.concatenate([p, c]) for p, c in zip(self._pending, chunk))
        # The last group of frames may still grow (blocks never cross a group, so chunks do not change them).
        cut = int(np.searchsorted(chunk[0], (chunk[0][-1] // BLOCK_FRAMES) * BLOCK_FRAMES))
        self._run_frames(tuple(a[:cut] for a in chunk))
        self._pending = tuple(a[cut:] for a in chunk)

    def _run_frames(self, chunk) -> None:
        ids, step, pos, quat, rpm, thr, tor = chunk
        if ids.shape[0] == 0 or not self.maps:
            return
        cfg, g = self.config, self.grid
        fr = build_frames(ids, self._t_origin, cfg.frame_dt_s, step, pos, quat, rpm, thr, tor, self.model.rpm_exponent)
        bounds = plan_blocks(fr.ids, fr.position_ned_m, fr.rpm, g.height_m, NEAR_M)
        b_rpm, b_thr, b_tor, s_f = block_states(fr, bounds, self.model.rpm_exponent)
        dmax = float(np.max(np.abs(fr.position_ned_m[:, 2]) + g.height_m)) + cfg.grid.radius_m + 2.0
        dmax = math.hypot(dmax, cfg.grid.radius_m) + 1.0
        if self._abs_tab is None or dmax > self._abs_max:
            self._abs_max = max(dmax, 2.0 * self._abs_max, 200.0)
            self._abs_tab = absorption_factor_table(self._alpha, self._abs_max, 0.1)
        nf = len(fr)
        keep = cfg.keep_series
        cap = nf * max_cells_per_frame(cfg.grid.radius_m, g.spacing_m) if keep else 0
        ptr = np.zeros(nf + 1 if keep else 0, dtype=np.int64)
        cell, slp, sla = np.empty(cap, np.int64), np.empty(cap, np.float32), np.empty(cap, np.float32)
        lp, la, na = np.empty(nf), np.empty(nf), np.zeros(nf, dtype=np.int64)
        nnz = map_kernel(bounds, fr.position_ned_m, fr.rotation, b_rpm, b_thr, b_tor, fr.t_start_s, fr.duration_s,
                         s_f, self.model.geometry.positions_body_m, self._with_tones, *self.model.params(),
                         self._aw, self._abs_tab, 0.1, g.x0_m, g.y0_m, g.spacing_m, g.n, g.height_m,
                         cfg.grid.radius_m, self._e_a, self._e_z, self._la_max, self._lz_max, self._laf_max,
                         self._laf_y, self._laf_t, lp, la, na, keep, ptr, cell, slp, sla)
        with np.errstate(invalid="ignore", divide="ignore"):
            lp, la = np.where(na > 0, lp / na, np.nan), np.where(na > 0, la / na, np.nan)
        f = self._frames
        f["t"].append(fr.t_mid_s)
        f["dur"].append(fr.duration_s)
        f["lp"].append(lp)
        f["la"].append(la)
        f["n"].append(na)
        if keep:
            f["ptr"].append(ptr[1:] + self._nnz)
            f["cell"].append(cell[:nnz])
            f["slp"].append(slp[:nnz])
            f["sla"].append(sla[:nnz])
            self._nnz += nnz

    def result(self) -> AcousticResult:
        """Finish (the last, partial frame included) and return the analysis."""
        if self._pending is not None:
            self._run_frames(self._pending)
            self._pending = None
        if not self._src["t"]:
            raise ConfigError("flight record: no rows to analyse")
        cat = {k: np.concatenate(v) for k, v in self._src.items()}
        fr = {k: (np.concatenate(v) if v else np.zeros(0)) for k, v in self._frames.items()}
        step = cat["step"]
        duration = float(np.sum(step))
        # Frame energy-mean of the broadband source power (for max(s)).
        ids = cat["ids"]
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        frame_swl = to_dB(np.add.reduceat(cat["e"] * step, starts) / np.add.reduceat(step, starts), DB_FLOOR)
        reached = self._e_a > 0.0
        with np.errstate(divide="ignore"):
            laeq = np.where(reached, 10.0 * np.log10(self._e_a / duration), np.nan)
            leq = np.where(reached, 10.0 * np.log10(self._e_z / duration), np.nan)
            sel = np.where(reached, 10.0 * np.log10(self._e_a / 1.0), np.nan)
            lmax, lamax, lafmax = (np.where(reached, 10.0 * np.log10(np.maximum(e, 1.0)), np.nan)
                                   for e in (self._lz_max, self._la_max, self._laf_max))
        keep = self.config.keep_series and self.maps
        ptr = np.r_[0, fr["ptr"]].astype(np.int64) if keep else np.zeros(0, dtype=np.int64)
        return AcousticResult(
            t_s=cat["t"], bands=self.model.bands, swl_bands_dB=to_dB(cat["bands"], DB_FLOOR),
            swl_dB=to_dB(cat["e"], DB_FLOOR), swl_dBA=to_dB(cat["ea"], DB_FLOOR), step_s=step,
            frame_t_s=fr["t"], frame_duration_s=fr["dur"], frame_swl_dB=frame_swl, spl_avg_dB=fr["lp"],
            spla_avg_dB=fr["la"], n_receivers=fr["n"].astype(np.int64), grid=self.grid,
            radius_m=self.config.grid.radius_m, duration_s=duration, leq_dB=leq, laeq_dB=laeq,
            lmax_dB=lmax, lamax_dB=lamax, lafmax_dB=lafmax, sel_dB=sel, series_ptr=ptr, series_cell=fr["cell"].astype(np.int64),
            series_spl_dB=fr["slp"].astype(np.float32), series_spla_dB=fr["sla"].astype(np.float32),
            noise_p=self.config.noise_cost.p)


def analyse_flight(t_s, position_ned_m, quaternion_wxyz, rotor_rpm, rotor_thrust_N=None, rotor_torque_Nm=None, *,
                   geometry: RotorGeometry, config: AcousticsConfig | None = None,
                   grid: ReceiverGrid | None = None, maps: bool = True) -> AcousticResult:
    """Acoustics of a whole flight record (arrays as in sitl.sim.record; thrust and torque
    drive the BPF tones and may be omitted). The grid defaults to one covering the ground
    track plus the culling radius; maps=False skips the receivers (source side only)."""
    config = config or AcousticsConfig()
    model = emission_model_for(config, geometry)
    if grid is None and maps:
        pos = np.asarray(position_ned_m, dtype=float)
        grid = ReceiverGrid.covering(pos[:, 0], pos[:, 1], spacing_m=config.grid.spacing_m,
                                     radius_m=config.grid.radius_m, n=config.grid.n, height_m=config.grid.height_m)
    acc = FlightAcoustics(model, grid, config, maps=maps)
    acc.add(t_s, position_ned_m, quaternion_wxyz, rotor_rpm, rotor_thrust_N, rotor_torque_Nm)
    return acc.result()
