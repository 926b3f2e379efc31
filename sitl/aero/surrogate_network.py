"""The rotor DNN itself (paper table "DNN surrogate architecture", 2-16-32-16-6, ReLU): its weights,
the full network in numba (one point, a block of points) and in numpy, and the map between the six
heads and the physical outputs. Fast evaluation (the piecewise-affine table) is in
``sitl.aero.surrogate_table`` and ``sitl.aero.surrogate``; both build on this module.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from sitl.jit import njit

OUTPUTS = ("thrust_N", "torque_Nm", "power_W", "CT", "CQ", "CP")
LAYER_SIZES = (2, 16, 32, 16, 6)
# Scratch floats needed by surrogate_thrust_torque_power_into (hidden layers 2 and 3).
WORK_SIZE = LAYER_SIZES[2] + LAYER_SIZES[3]
# Grid of the piecewise-affine table (rpm cells, V cells): ~9 % of the cells of the shipped
# network are crossed by a region boundary (sitl.aero.surrogate_table).
GRID_CELLS = (768, 768)
MAX_CANDIDATES = 4  # regions tried in a boundary cell (its corners' patterns)
MAX_CHECKS = 4  # unit signs checked at the point per candidate; more: the full network runs
BATCH_BLOCK = 1024  # points per pass of surrogate_loads_batch_into (its per-point scratch: 112 kB)
DENSE_BLOCK = 256  # points per pass of the full network (its scratch: 138 kB)
_N1, _N2, _N3 = LAYER_SIZES[1], LAYER_SIZES[2], LAYER_SIZES[3]
N_HIDDEN = _N1 + _N2 + _N3  # 64: one on/off pattern is one uint64
# Batch scratch (floats): 9 per point of a block, then the full network's inputs, activations, outputs.
_DENSE_OFF = 9 * BATCH_BLOCK
_F_SIZE = _DENSE_OFF + DENSE_BLOCK * (2 + _N1 + _N2 + _N3 + 3)


class RotorSurrogate(NamedTuple):
    """Weights and normalisation of the rotor DNN; every field a float64 array (numba-passable).

    ``wKt`` are the layer weights transposed (shape (n_in, n_out)), ``bK`` the biases;
    inputs are standardised with ``in_mean``/``in_std`` (rpm, m/s); a head's output
    g is de-standardised with ``out_mean``/``out_std`` and h = out_eps sinh(g)
    (module docstring); ``domain`` = [rpm_min, rpm_max,
    v_min, v_max]; ``rotor`` = [diameter_m, rho_kg_m3].

    Derived at load by sitl.aero.surrogate_table (not in the weights file; cached beside the
    compiled kernels; empty: every point runs the full network): ``cell_region`` (uint16 per grid cell, rpm-major: its region q,
    or n_regions + b for boundary cell b), ``region_affine`` (per region, heads T, Q, P: the
    pre-sinh argument y = c + a_rpm rpm + a_v V as [c, a_rpm, a_v] * 3),
    ``region_units`` (per region, the 64 hidden pre-activations z as [c, a_rpm, a_v] * 64),
    ``bnd_cand`` (per boundary cell, up to 4 candidate regions, -1 pad), ``bnd_units``
    (per candidate 4 entries: the units whose sign must be checked at the point, as
    u + 64 * active, -1 pad); ``bnd_pair``, ``bnd_pair_check``: the same for the common
    boundary cell (two candidates, one unit each), in branch-free form: candidate
    bnd_pair[b, c] holds where its signed pre-activation [c, a_rpm, a_v] at
    bnd_pair_check[b, 3c:3c+3] is >= 0 (-1: not such a cell; -2 - t: cell t of the
    three-candidate form ``bnd_tri``, ``bnd_tri_check``, two such checks per candidate);
    ``grid`` = [n_rpm, n_v, cells per rpm, cells per m/s].
    """

    w1t: np.ndarray
    b1: np.ndarray
    w2t: np.ndarray
    b2: np.ndarray
    w3t: np.ndarray
    b3: np.ndarray
    w4t: np.ndarray
    b4: np.ndarray
    in_mean: np.ndarray
    in_std: np.ndarray
    out_mean: np.ndarray
    out_std: np.ndarray
    out_eps: np.ndarray
    domain: np.ndarray
    rotor: np.ndarray
    cell_region: np.ndarray = np.zeros(0, dtype=np.uint16)
    region_affine: np.ndarray = np.zeros((0, 9))
    region_units: np.ndarray = np.zeros((0, 3 * N_HIDDEN))
    bnd_cand: np.ndarray = np.zeros((0, MAX_CANDIDATES), dtype=np.int32)
    bnd_units: np.ndarray = np.zeros((0, MAX_CANDIDATES * MAX_CHECKS), dtype=np.int8)
    bnd_pair: np.ndarray = np.zeros((0, 2), dtype=np.int32)
    bnd_pair_check: np.ndarray = np.zeros((0, 6))
    bnd_tri: np.ndarray = np.zeros((0, 3), dtype=np.int32)
    bnd_tri_check: np.ndarray = np.zeros((0, 18))
    grid: np.ndarray = np.zeros(4)


# The fields a weights file holds (trained weights and normalisation) and those derived at load.
TRAINED_FIELDS = RotorSurrogate._fields[:RotorSurrogate._fields.index("cell_region")]
DERIVED_FIELDS = RotorSurrogate._fields[len(TRAINED_FIELDS):]


# --- the network ----------------------------------------------------------------------------
@njit(cache=True, fastmath=True)
def _heads3(s, x0, x1, work):
    """Pre-sinh arguments y of heads 0..2 (T, Q, P) at standardised inputs; work[:32], work[32:48] hold layers 2, 3."""
    n1 = s.b1.shape[0]
    n2 = s.b2.shape[0]
    n3 = s.b3.shape[0]
    for j in range(n2):
        work[j] = s.b2[j]
    for i in range(n1):
        a = s.b1[i] + s.w1t[0, i] * x0 + s.w1t[1, i] * x1
        if a > 0.0:  # ReLU: an inactive unit adds nothing, skip its column
            for j in range(n2):
                work[j] += s.w2t[i, j] * a
    for k in range(n3):
        work[n2 + k] = s.b3[k]
    for j in range(n2):
        a = work[j]
        if a > 0.0:
            for k in range(n3):
                work[n2 + k] += s.w3t[j, k] * a
    o0 = s.b4[0]
    o1 = s.b4[1]
    o2 = s.b4[2]
    for k in range(n3):
        a = work[n2 + k]
        if a > 0.0:
            o0 += s.w4t[k, 0] * a
            o1 += s.w4t[k, 1] * a
            o2 += s.w4t[k, 2] * a
    return (o0 * s.out_std[0] + s.out_mean[0], o1 * s.out_std[1] + s.out_mean[1],
            o2 * s.out_std[2] + s.out_mean[2])


@njit(cache=True, fastmath={"contract"}, error_model="numpy", inline="always")
def _dense_layer(wt, b, a_in, n_in, a_out, n_out, m, relu):
    """a_out[:n_out, :m] = (relu of) b + wt^T a_in[:n_in, :m]; the inner loops run over points (vectorise)."""
    for j in range(n_out):
        bj = b[j]
        for p in range(m):
            a_out[j, p] = bj
        for i in range(n_in):
            w = wt[i, j]
            for p in range(m):
                a_out[j, p] += w * a_in[i, p]
        if relu:
            for p in range(m):
                z = a_out[j, p]
                a_out[j, p] = z if z > 0.0 else 0.0


@njit(cache=True, fastmath={"contract"}, error_model="numpy", _nrt=False)
def _dense_block(s, x0, x1, m, a1, a2, a3, y):
    """Full network on m points, structure of arrays (contiguous loops over points vectorise).

    x0, x1: standardised inputs; a1 (16, >=m), a2 (32, >=m), a3 (16, >=m) receive the
    hidden activations; y (3, >=m) the pre-sinh arguments of heads T, Q, P.
    """
    for i in range(_N1):
        w0 = s.w1t[0, i]
        w1 = s.w1t[1, i]
        b = s.b1[i]
        for p in range(m):
            z = b + w0 * x0[p] + w1 * x1[p]
            a1[i, p] = z if z > 0.0 else 0.0
    _dense_layer(s.w2t, s.b2, a1, _N1, a2, _N2, m, True)
    _dense_layer(s.w3t, s.b3, a2, _N2, a3, _N3, m, True)
    _dense_layer(s.w4t, s.b4, a3, _N3, y, 3, m, False)
    for h in range(3):
        sd = s.out_std[h]
        mu = s.out_mean[h]
        for p in range(m):
            y[h, p] = y[h, p] * sd + mu


# --- many points --------------------------------------------------------------------------
@njit(cache=True)
def surrogate_batch_work():
    """Scratch for surrogate_loads_batch_into (float64, int64); allocate once per thread, reuse."""
    return np.empty(_F_SIZE), np.empty(5 * BATCH_BLOCK, dtype=np.int64)


@njit(cache=True, inline="always")
def _dense_scratch(fw):
    """Views of the batch scratch for _dense_block: x0, x1 (DENSE_BLOCK), a1, a2, a3, y (rows of DENSE_BLOCK)."""
    nd = DENSE_BLOCK
    off = _DENSE_OFF
    x0 = fw[off:off + nd]
    x1 = fw[off + nd:off + 2 * nd]
    off += 2 * nd
    a1 = fw[off:off + _N1 * nd].reshape((_N1, nd))
    off += _N1 * nd
    a2 = fw[off:off + _N2 * nd].reshape((_N2, nd))
    off += _N2 * nd
    a3 = fw[off:off + _N3 * nd].reshape((_N3, nd))
    off += _N3 * nd
    y = fw[off:off + 3 * nd].reshape((3, nd))
    return x0, x1, a1, a2, a3, y



_CHUNK = 1024  # rows per matrix product: skinny products stay in cache and beat BLAS threading


def _forward(s: RotorSurrogate, x: np.ndarray) -> np.ndarray:
    """All six heads h (after de-standardisation and sinh) for standardised inputs x (shape (N, 2))."""
    out = np.empty((x.shape[0], s.b4.shape[0]))
    for i in range(0, x.shape[0], _CHUNK):
        h = np.maximum(x[i:i + _CHUNK] @ s.w1t + s.b1, 0.0)
        h = np.maximum(h @ s.w2t + s.b2, 0.0)
        h = np.maximum(h @ s.w3t + s.b3, 0.0)
        out[i:i + _CHUNK] = h @ s.w4t + s.b4
    return s.out_eps * np.sinh(out * s.out_std + s.out_mean)


def heads_to_outputs(heads: np.ndarray, rpm: np.ndarray, v: np.ndarray, diameter_m: float, rho: float) -> dict:
    """Physical outputs from the six heads (module docstring); rpm, v already inside the domain."""
    n = rpm / 60.0
    nd2 = (n * diameter_m) ** 2
    u2 = v * v + nd2
    dyn = rho * diameter_m**2 * u2
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(nd2 > 0, u2 / nd2, 0.0)
    return {
        "thrust_N": heads[:, 0] * dyn,
        "torque_Nm": heads[:, 1] * dyn * diameter_m,
        "power_W": heads[:, 2] * dyn * diameter_m * 2.0 * np.pi * n,
        "CT": heads[:, 3] * ratio,
        "CQ": heads[:, 4] * ratio,
        "CP": heads[:, 5] * ratio * 2.0 * np.pi,
    }


def outputs_to_heads(out: dict, rpm: np.ndarray, v: np.ndarray, diameter_m: float, rho: float) -> np.ndarray:
    """Inverse of heads_to_outputs (training targets); rpm must be > 0."""
    n = rpm / 60.0
    nd2 = (n * diameter_m) ** 2
    u2 = v * v + nd2
    dyn = rho * diameter_m**2 * u2
    return np.stack(
        [
            out["thrust_N"] / dyn,
            out["torque_Nm"] / (dyn * diameter_m),
            out["power_W"] / (dyn * diameter_m * 2.0 * np.pi * n),
            out["CT"] * nd2 / u2,
            out["CQ"] * nd2 / u2,
            out["CP"] * nd2 / (2.0 * np.pi * u2),
        ],
        axis=1,
    )


def surrogate_predict(s: RotorSurrogate, rpm_array, v_array) -> dict[str, np.ndarray]:
    """All six outputs for broadcast arrays of rpm and axial freestream (m/s); numpy, vectorised.

    Same clamping and rpm <= 0 rule as surrogate_thrust_torque_power.
    """
    rpm_b, v_b = np.broadcast_arrays(np.asarray(rpm_array, dtype=float), np.asarray(v_array, dtype=float))
    shape = rpm_b.shape
    rpm_f = rpm_b.ravel()
    v_f = np.nan_to_num(v_b.ravel(), nan=s.domain[2])
    spinning = rpm_f > 0.0
    r = np.clip(rpm_f, s.domain[0], s.domain[1])
    v = np.clip(v_f, s.domain[2], s.domain[3])
    x = np.stack([(r - s.in_mean[0]) / s.in_std[0], (v - s.in_mean[1]) / s.in_std[1]], axis=1)
    out = heads_to_outputs(_forward(s, x), r, v, float(s.rotor[0]), float(s.rotor[1]))
    return {k: np.where(spinning, val, 0.0).reshape(shape) for k, val in out.items()}
