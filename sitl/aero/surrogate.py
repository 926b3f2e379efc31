"""Rotor surrogate: the paper's DNN (2-16-32-16-6, ReLU) loaded and evaluated fast in numba, no torch.

The network itself (weights, full forward pass, heads <-> outputs) is ``sitl.aero.surrogate_network``.

Paper section "BEMT Surrogate" (table "DNN surrogate architecture"): inputs rotor
speed (rpm) and axial freestream (m/s, climb positive), outputs thrust T (N),
torque Q (N m), power P (W) and CT, CQ, CP (CT = T/(rho n^2 D^4),
CQ = Q/(rho n^2 D^5), CP = P/(rho n^3 D^5), n rev/s).

Output transform. Each of the six heads predicts, after de-standardisation, a
speed-normalised coefficient that stays bounded and smooth over the whole domain,
including a windmilling rotor at low rpm where CT, CQ, CP grow like 1/n^2:

    h_T  = T / (rho D^2 U^2),          h_CT = CT (nD)^2 / U^2        (both = h_T)
    h_Q  = Q / (rho D^3 U^2),          h_CQ = CQ (nD)^2 / U^2        (both = h_Q)
    h_P  = P / (2 pi n rho D^3 U^2),   h_CP = CP (nD)^2 / (2 pi U^2) (both = h_Q)

with U^2 = V^2 + (nD)^2. The physical outputs follow exactly from the heads;
each output comes from its own head (the heads are trained independently).

Domain: inputs are clamped to the trained box (``domain``: rpm_min, rpm_max,
v_min, v_max); rpm <= 0 gives exactly zero for every output. The air density is
the one the surrogate was trained at (``rotor[1]``).

Fast evaluation. A ReLU network of two inputs is exactly piecewise affine: where
the on/off pattern of its 64 hidden units is constant, each head's pre-sinh output
is an affine function of (rpm, V). ``load_surrogate`` lays a grid over the domain
and proves, per cell, that the pattern is constant (the pattern is the same at the
four corners: layer by layer each pre-activation is affine on the cell, so its
sign at the corners holds inside), and stores that region's affine map. A point
in such a cell costs a table look-up, three affine forms and three sinh; points in
cells a region boundary crosses run the full network. Same function, to rounding
(the affine map is the network's own composition, evaluated in float64).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from sitl.jit import njit

from sitl.aero.surrogate_network import (BATCH_BLOCK, DENSE_BLOCK, LAYER_SIZES, MAX_CANDIDATES, MAX_CHECKS, N_HIDDEN,
                                         TRAINED_FIELDS, WORK_SIZE, RotorSurrogate, _dense_block, _dense_scratch,
                                         _heads3)
from sitl.aero.surrogate_table import cached_affine_table
from sitl.errors import ConfigError
from sitl.file_version import file_version
from sitl.vector_math import fast_sinh

DEFAULT_SURROGATE = Path(__file__).resolve().parent / "data" / "rotor_surrogate.npz"

_FIELDS = TRAINED_FIELDS  # what a weights file holds; the rest is derived at load


def save_surrogate(path: str | Path, s: RotorSurrogate, meta: dict) -> None:
    """Write a surrogate (and its training metadata, as JSON) to ``path`` (.npz)."""
    arrays = {name: np.ascontiguousarray(getattr(s, name), dtype=np.float64) for name in _FIELDS}
    np.savez(path, **arrays, meta_json=np.array(json.dumps(meta)))


def load_surrogate(path: str | Path | None = None) -> RotorSurrogate:
    """Load the shipped surrogate (default) or one written by ``sitl surrogate train``.

    Loaded once per file version (path, mtime): every Simulation of a campaign shares the
    same weights (nothing writes them).
    """
    p = Path(path) if path is not None else DEFAULT_SURROGATE
    key = file_version(p)
    if key is not None and key in _LOADED:
        return _LOADED[key]
    try:
        with np.load(p, allow_pickle=False) as data:
            s = RotorSurrogate(*(np.ascontiguousarray(data[name], dtype=np.float64) for name in _FIELDS))
    except FileNotFoundError:
        raise ConfigError(f"{p}: surrogate file not found") from None
    except (KeyError, ValueError, OSError) as exc:
        raise ConfigError(f"{p}: not a rotor surrogate ({exc})") from None
    expected = [(LAYER_SIZES[k], LAYER_SIZES[k + 1]) for k in range(4)]
    if [s.w1t.shape, s.w2t.shape, s.w3t.shape, s.w4t.shape] != expected:
        raise ConfigError(f"{p}: layer shapes differ from {LAYER_SIZES}")
    s = cached_affine_table(s, p)
    if key is not None:
        _LOADED[key] = s
    return s


_LOADED: dict = {}


def without_affine_table(s: RotorSurrogate) -> RotorSurrogate:
    """The same network without its piecewise-affine table: every point runs the full network."""
    return RotorSurrogate(*(getattr(s, name) for name in _FIELDS))


def surrogate_meta(path: str | Path | None = None) -> dict:
    """Training metadata stored with a surrogate (metrics, seed, dataset, timings)."""
    p = Path(path) if path is not None else DEFAULT_SURROGATE
    with np.load(p, allow_pickle=False) as data:
        return json.loads(str(data["meta_json"])) if "meta_json" in data else {}


# --- region look-up -----------------------------------------------------------------------
@njit(cache=True, inline="always")
def _clamped(rpm, v_axial_m_s, r_lo, r_hi, v_lo, v_hi):
    """(rpm, V) held inside the trained domain [r_lo, r_hi] x [v_lo, v_hi]; NaN reads as the minimum."""
    r = rpm if rpm > r_lo else r_lo
    r = r if r < r_hi else r_hi
    v = v_axial_m_s if v_axial_m_s > v_lo else v_lo
    v = v if v < v_hi else v_hi
    return r, v


@njit(cache=True, inline="always")
def _grid_cell(n_r, n_v, r_lo, v_lo, cells_per_rpm, cells_per_v, r, v):
    """Flat index of the table cell holding (r, v), inputs already inside the domain.

    Scalars, not the grid array: a caller's loop then holds them in registers (stores to
    its output arrays could alias the grid array's, forcing a reload per point).
    """
    i = int((r - r_lo) * cells_per_rpm)
    j = int((v - v_lo) * cells_per_v)
    i = i if i < n_r - 1 else n_r - 1
    j = j if j < n_v - 1 else n_v - 1
    return i * n_v + j


@njit(cache=True, inline="always")
def _affine_heads(aff, q, r, v):
    """Pre-sinh arguments of heads T, Q, P in affine region q (the network there, exactly)."""
    return (aff[q, 0] + aff[q, 1] * r + aff[q, 2] * v, aff[q, 3] + aff[q, 4] * r + aff[q, 5] * v,
            aff[q, 6] + aff[q, 7] * r + aff[q, 8] * v)


@njit(cache=True, error_model="numpy", inline="always")
def _boundary_region(bnd_cand, bnd_units, region_units, b, r, v):
    """Region holding (r, v) in boundary cell b, or -1 (the full network must run).

    A candidate region P holds at the point when every hidden unit's pre-activation
    under P has P's sign there (then, layer by layer, the network's own pattern is P);
    units whose sign under P is constant over the whole cell were settled when the
    table was built, so only bnd_units are checked. Takes the table's arrays, not the
    surrogate: reading arrays out of the tuple in a loop costs reference counting.
    """
    for c in range(MAX_CANDIDATES):
        q = bnd_cand[b, c]
        if q < 0:
            break
        ok = True
        for k in range(MAX_CHECKS):
            code = int(bnd_units[b, c * MAX_CHECKS + k])
            if code < 0:
                break
            u = code % N_HIDDEN
            z = region_units[q, 3 * u] + region_units[q, 3 * u + 1] * r + region_units[q, 3 * u + 2] * v
            if (z > 0.0) != (code >= N_HIDDEN):
                ok = False
                break
        if ok:
            return q
    return -1


@njit(cache=True, error_model="numpy", inline="always")
def _pair_region(pair, pair_chk, b, r, v):
    """Region holding (r, v) in boundary cell b if it has the two-candidate form, else -1 (bnd_pair)."""
    z_a = pair_chk[b, 0] + pair_chk[b, 1] * r + pair_chk[b, 2] * v
    z_b = pair_chk[b, 3] + pair_chk[b, 4] * r + pair_chk[b, 5] * v
    return pair[b, 0] if z_a >= 0.0 else (pair[b, 1] if z_b >= 0.0 else -1)


@njit(cache=True, error_model="numpy", inline="always")
def _tri_region(tri, tri_chk, t, r, v):
    """Region holding (r, v) in boundary cell t of the three-candidate form (bnd_tri), else -1; branch-free."""
    ok0 = (tri_chk[t, 0] + tri_chk[t, 1] * r + tri_chk[t, 2] * v >= 0.0) & (
        tri_chk[t, 3] + tri_chk[t, 4] * r + tri_chk[t, 5] * v >= 0.0)
    ok1 = (tri_chk[t, 6] + tri_chk[t, 7] * r + tri_chk[t, 8] * v >= 0.0) & (
        tri_chk[t, 9] + tri_chk[t, 10] * r + tri_chk[t, 11] * v >= 0.0)
    ok2 = (tri_chk[t, 12] + tri_chk[t, 13] * r + tri_chk[t, 14] * v >= 0.0) & (
        tri_chk[t, 15] + tri_chk[t, 16] * r + tri_chk[t, 17] * v >= 0.0)
    return tri[t, 0] if ok0 else (tri[t, 1] if ok1 else (tri[t, 2] if ok2 else -1))


@njit(cache=True, error_model="numpy", inline="always")
def _region_at(s, r, v):
    """Affine region holding (r, v) (inside the domain), or -1: no table, or none proven there."""
    if s.cell_region.shape[0] == 0:
        return -1
    g = s.grid
    q = int(s.cell_region[_grid_cell(int(g[0]), int(g[1]), s.domain[0], s.domain[2], g[2], g[3], r, v)])
    n_reg = s.region_affine.shape[0]
    if q < n_reg:
        return q
    b = q - n_reg
    q = _pair_region(s.bnd_pair, s.bnd_pair_check, b, r, v)
    if q >= 0:
        return q
    t = -2 - s.bnd_pair[b, 0]
    if t >= 0:
        q = _tri_region(s.bnd_tri, s.bnd_tri_check, t, r, v)
        if q >= 0:
            return q
    return _boundary_region(s.bnd_cand, s.bnd_units, s.region_units, b, r, v)


@njit(cache=True, error_model="numpy", inline="always")
def _loads(rotor, out_eps, y_t, y_q, y_p, r, v):
    """(thrust_N, torque_Nm, power_W) from the heads' pre-sinh arguments at clamped (rpm, V) (module docstring).

    ``rotor``, ``out_eps``: the surrogate's fields, passed as arrays so that a loop over
    points does not read them out of the tuple each time.
    """
    diameter = rotor[0]
    nd = r * (diameter / 60.0)
    dyn = rotor[1] * diameter * diameter * (v * v + nd * nd)
    return (out_eps[0] * fast_sinh(y_t) * dyn, out_eps[1] * fast_sinh(y_q) * dyn * diameter,
            out_eps[2] * fast_sinh(y_p) * dyn * diameter * (2.0 * math.pi / 60.0) * r)


# --- single point -------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def surrogate_thrust_torque_power_into(s, rpm, v_axial_m_s, work):
    """(thrust_N, torque_Nm, power_W) like surrogate_thrust_torque_power, allocation-free.

    ``work``: float64 scratch of at least WORK_SIZE entries owned by the caller
    (one per thread).
    """
    if not rpm > 0.0:  # also catches NaN
        return 0.0, 0.0, 0.0
    dom = s.domain
    r, v = _clamped(rpm, v_axial_m_s, dom[0], dom[1], dom[2], dom[3])
    q = _region_at(s, r, v)
    if q >= 0:
        y_t, y_q, y_p = _affine_heads(s.region_affine, q, r, v)
    else:
        y_t, y_q, y_p = _heads3(s, (r - s.in_mean[0]) / s.in_std[0], (v - s.in_mean[1]) / s.in_std[1], work)
    return _loads(s.rotor, s.out_eps, y_t, y_q, y_p, r, v)


@njit(cache=True)
def surrogate_thrust_torque_power(s, rpm, v_axial_m_s):
    """(thrust_N, torque_Nm, power_W) of one rotor at ``rpm`` and axial freestream (m/s, climb +).

    Callable from other @njit code. Inputs are clamped to the trained domain;
    rpm <= 0 (or NaN) returns exactly (0, 0, 0).
    """
    work = np.empty(WORK_SIZE)
    return surrogate_thrust_torque_power_into(s, rpm, v_axial_m_s, work)


@njit(cache=True, fastmath={"contract"}, error_model="numpy", _nrt=False)
def _flush_full_network(s, rpm, thrust_N, torque_Nm, power_W, fw, iw, n_def):
    """The full network on the n_def deferred points (their clamped inputs in the scratch), loads written out."""
    nb = BATCH_BLOCK
    d_r = fw[2 * nb:4 * nb]
    d_v = fw[4 * nb:6 * nb]
    d_idx = iw[3 * nb:5 * nb]
    x0, x1, a1, a2, a3, yf = _dense_scratch(fw)
    for c in range(0, n_def, DENSE_BLOCK):
        m = min(DENSE_BLOCK, n_def - c)
        for k in range(m):
            x0[k] = (d_r[c + k] - s.in_mean[0]) / s.in_std[0]
            x1[k] = (d_v[c + k] - s.in_mean[1]) / s.in_std[1]
        _dense_block(s, x0, x1, m, a1, a2, a3, yf)
        for k in range(m):
            i = d_idx[c + k]
            t, q, p = _loads(s.rotor, s.out_eps, yf[0, k], yf[1, k], yf[2, k], d_r[c + k], d_v[c + k])
            spinning = rpm[i] > 0.0
            thrust_N[i] = t if spinning else 0.0
            torque_Nm[i] = q if spinning else 0.0
            power_W[i] = p if spinning else 0.0


@njit(cache=True, fastmath={"contract"}, error_model="numpy", _nrt=False)
def surrogate_loads_batch_into(s, rpm, v_axial_m_s, thrust_N, torque_Nm, power_W, work):
    """Thrust (N), torque (N m), power (W) of rotors at rpm[i], v_axial_m_s[i] (m/s, climb +), written to the outputs.

    Same clamping and rpm <= 0 / NaN rules as surrogate_thrust_torque_power, and the
    same values to rounding (tests: 1e-12 of each output's scale). ``work``:
    surrogate_batch_work(). Points go in blocks of BATCH_BLOCK: a pass finds each
    point's grid cell, boundary cells (listed by branch-free compaction) get the
    candidate region that holds at the point, and a last pass evaluates each point's
    region's affine map, sinh and the physical scaling. The passes over all points
    are contiguous loops without data-dependent branches (they vectorise, nothing
    mispredicts). The few points that need the full network are deferred and run in
    batches.
    """
    fw, iw = work
    nb = BATCH_BLOCK
    rb = fw[0:nb]  # clamped inputs of the block
    vb = fw[nb:2 * nb]
    d_r = fw[2 * nb:4 * nb]  # deferred to the full network: clamped inputs, global index
    d_v = fw[4 * nb:6 * nb]
    y0 = fw[6 * nb:7 * nb]  # the heads' sinh arguments
    y1 = fw[7 * nb:8 * nb]
    y2 = fw[8 * nb:9 * nb]
    cellb = iw[0:nb]
    bidx = iw[nb:2 * nb]
    gidx = iw[2 * nb:3 * nb]
    d_idx = iw[3 * nb:5 * nb]

    dom = s.domain
    g = s.grid
    n_r, n_v = int(g[0]), int(g[1])
    r_lo, r_hi, v_lo, v_hi = dom[0], dom[1], dom[2], dom[3]
    cells_per_rpm, cells_per_v = g[2], g[3]
    # Arrays read out of the tuple once: in loops each read would cost reference counting.
    cells = s.cell_region
    aff = s.region_affine
    pair, pair_chk = s.bnd_pair, s.bnd_pair_check
    tri, tri_chk = s.bnd_tri, s.bnd_tri_check
    bnd_cand, bnd_units, region_units = s.bnd_cand, s.bnd_units, s.region_units
    have_table = cells.shape[0] > 0
    n_reg = aff.shape[0]
    diameter = s.rotor[0]
    c_dyn = s.rotor[1] * diameter * diameter
    c_nd = diameter / 60.0
    c_pow = diameter * 2.0 * math.pi / 60.0
    eps_t, eps_q, eps_p = s.out_eps[0], s.out_eps[1], s.out_eps[2]
    n_total = rpm.shape[0]
    n_def = 0
    for start in range(0, n_total, nb):
        m = min(nb, n_total - start)
        # Block views indexed from 0: indices provably >= 0, no wrap-around checks, so loops vectorise.
        rpm_b = rpm[start:start + m]
        v_in = v_axial_m_s[start:start + m]
        t_out = thrust_N[start:start + m]
        q_out = torque_Nm[start:start + m]
        p_out = power_W[start:start + m]
        # Clamp to the domain with comparisons (NaN rpm reads as rpm_min and is zeroed at
        # the end; NaN speed reads as v_min), then each point's grid cell.
        for p in range(m):
            r, v = _clamped(rpm_b[p], v_in[p], r_lo, r_hi, v_lo, v_hi)
            rb[p] = r
            vb[p] = v
            cell = _grid_cell(n_r, n_v, r_lo, v_lo, cells_per_rpm, cells_per_v, r, v)
            cellb[p] = cells[cell] if have_table else n_reg  # no table: all to the full network
        if have_table:
            # Boundary cells, listed without branches: the two-candidate form, then the
            # three-candidate form, then every candidate (bnd_*), else the full network.
            # Each resolved point gets its region in cellb.
            n_bnd = 0
            for p in range(m):
                bidx[n_bnd] = p
                n_bnd += 1 if cellb[p] >= n_reg else 0
            n_gen = 0
            for k in range(n_bnd):
                p = bidx[k]
                c = cellb[p]
                q = _pair_region(pair, pair_chk, c - n_reg, rb[p], vb[p])
                cellb[p] = q if q >= 0 else c
                gidx[n_gen] = p
                n_gen += 1 if q < 0 else 0
            for k in range(n_gen):
                p = gidx[k]
                r = rb[p]
                v = vb[p]
                b = cellb[p] - n_reg
                t = -2 - pair[b, 0]
                q = _tri_region(tri, tri_chk, t, r, v) if t >= 0 else -1
                if q < 0:
                    q = _boundary_region(bnd_cand, bnd_units, region_units, b, r, v)
                if q < 0:
                    d_idx[n_def] = start + p
                    d_r[n_def] = r
                    d_v[n_def] = v
                    n_def += 1
                cellb[p] = q if q >= 0 else 0  # deferred points: overwritten by the flush
        else:
            for p in range(m):
                d_idx[n_def] = start + p
                d_r[n_def] = rb[p]
                d_v[n_def] = vb[p]
                n_def += 1
                cellb[p] = 0
        # The region's affine map gives the heads' sinh arguments (module docstring); then
        # the physical loads (as _loads); rpm <= 0 or NaN: exact zeros. Two loops: fused,
        # the gathers keep LLVM from vectorising the sinh.
        for p in range(m if have_table else 0):
            y0[p], y1[p], y2[p] = _affine_heads(aff, cellb[p], rb[p], vb[p])
        for p in range(m if have_table else 0):
            r = rb[p]
            v = vb[p]
            nd = r * c_nd
            dyn = c_dyn * (v * v + nd * nd)
            spinning = rpm_b[p] > 0.0
            # _loads, with its constants hoisted out of the loop (it then vectorises).
            t = eps_t * fast_sinh(y0[p]) * dyn
            qq = eps_q * fast_sinh(y1[p]) * dyn * diameter
            pw = eps_p * fast_sinh(y2[p]) * dyn * (c_pow * r)
            t_out[p] = t if spinning else 0.0
            q_out[p] = qq if spinning else 0.0
            p_out[p] = pw if spinning else 0.0
        if n_def >= nb:  # the deferred list holds up to 2 blocks' worth
            _flush_full_network(s, rpm, thrust_N, torque_Nm, power_W, fw, iw, n_def)
            n_def = 0
    if n_def > 0:
        _flush_full_network(s, rpm, thrust_N, torque_Nm, power_W, fw, iw, n_def)

