"""Piecewise-affine table of the rotor surrogate: where the ReLU network is one affine map.

A ReLU network of two inputs is exactly piecewise affine. With the on/off pattern P
of its 64 hidden units fixed, every pre-activation z_u^P and every head is an affine
function of (rpm, V); the network equals that map wherever its own pattern is P, i.e.
wherever each z_u^P has P's sign (induction over the layers: the first layer's
pre-activations do not depend on P, and a layer whose inputs follow P computes z^P).

Over a grid of the domain (GRID_CELLS), the pattern is evaluated at the cell corners.
A cell whose four corners share P is wholly in P (each z_u^P is affine, so its sign at
the corners holds inside) and stores P's region index. Any other cell is a boundary
cell: it stores its corners' patterns as candidates and, per candidate, the few units
whose z_u^P changes sign over the cell; at a point, the first candidate whose listed
units have the right sign there is the network's region (exact, the other units are
settled over the whole cell). Points where none holds run the full network.

Built by ``load_surrogate`` (~0.4 s of CPU in numba) once per weights file and version of
this code, then kept beside the compiled kernels (``cached_affine_table``): a vehicle
process starts without deriving it again.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
from sitl.array_cache import cached_arrays
from sitl.jit import njit

from sitl.aero.surrogate_network import (
    _N1,
    _N2,
    _N3,
    DENSE_BLOCK,
    DERIVED_FIELDS,
    GRID_CELLS,
    MAX_CANDIDATES,
    MAX_CHECKS,
    N_HIDDEN,
    RotorSurrogate,
    _dense_block,
    _dense_scratch,
    surrogate_batch_work,
)


@njit(cache=True)
def _vertex_coords(dom, n_r, n_v, i, j):
    """(rpm, V) of grid vertex (i, j); the same expression everywhere, so corners agree bit for bit."""
    return dom[0] + (dom[1] - dom[0]) * i / n_r, dom[2] + (dom[3] - dom[2]) * j / n_v


@njit(cache=True)
def _vertex_patterns(s, n_r, n_v, work):
    """On/off pattern of the 64 hidden units (bit u: unit u active, z > 0) at the (n_r+1) x (n_v+1) vertices."""
    x0, x1, a1, a2, a3, y = _dense_scratch(work[0])
    nb = DENSE_BLOCK
    n_vert = (n_r + 1) * (n_v + 1)
    pat = np.zeros(n_vert, dtype=np.uint64)
    for start in range(0, n_vert, nb):
        m = min(nb, n_vert - start)
        for p in range(m):
            r, v = _vertex_coords(s.domain, n_r, n_v, (start + p) // (n_v + 1), (start + p) % (n_v + 1))
            x0[p] = (r - s.in_mean[0]) / s.in_std[0]
            x1[p] = (v - s.in_mean[1]) / s.in_std[1]
        _dense_block(s, x0, x1, m, a1, a2, a3, y)
        for p in range(m):
            bits = np.uint64(0)
            for u in range(_N1):
                if a1[u, p] > 0.0:
                    bits |= np.uint64(1) << np.uint64(u)
            for u in range(_N2):
                if a2[u, p] > 0.0:
                    bits |= np.uint64(1) << np.uint64(_N1 + u)
            for u in range(_N3):
                if a3[u, p] > 0.0:
                    bits |= np.uint64(1) << np.uint64(_N1 + _N2 + u)
            pat[start + p] = bits
    return pat


@njit(cache=True)
def _index_patterns(pat, n_r, n_v):
    """Distinct vertex patterns (region index = position) and each cell's region or boundary index.

    Returns (patterns, cells, corner_regions): cells[k] = region of clean cell k, or
    -1 - b for boundary cell b, whose distinct corner regions are corner_regions[b].
    """
    index = {np.uint64(0): 0}
    del index[np.uint64(0)]
    patterns = np.empty(pat.shape[0], dtype=np.uint64)
    vreg = np.empty(pat.shape[0], dtype=np.int32)
    n_reg = 0
    for k in range(pat.shape[0]):
        q = index.get(pat[k], -1)
        if q < 0:
            q = n_reg
            index[pat[k]] = q
            patterns[q] = pat[k]
            n_reg += 1
        vreg[k] = q
    cells = np.empty(n_r * n_v, dtype=np.int32)
    corner_regions = np.full((n_r * n_v, MAX_CANDIDATES), -1, dtype=np.int32)
    n_bnd = 0
    w = n_v + 1
    for i in range(n_r):
        for j in range(n_v):
            corners = (vreg[i * w + j], vreg[(i + 1) * w + j], vreg[i * w + j + 1], vreg[(i + 1) * w + j + 1])
            if corners[0] == corners[1] and corners[0] == corners[2] and corners[0] == corners[3]:
                cells[i * n_v + j] = corners[0]
                continue
            n_c = 0
            for q in corners:
                seen = False
                for c in range(n_c):
                    if corner_regions[n_bnd, c] == q:
                        seen = True
                if not seen:
                    corner_regions[n_bnd, n_c] = q
                    n_c += 1
            cells[i * n_v + j] = -1 - n_bnd
            n_bnd += 1
    return patterns[:n_reg].copy(), cells, corner_regions[:n_bnd].copy()


@njit(cache=True)
def _region_forms(s, patterns):
    """Per pattern: the heads' pre-sinh arguments (R, 9) and the 64 pre-activations (R, 192), affine in (rpm, V).

    The network with that pattern fixed, composed layer by layer in float64; rows are
    [c, a_rpm, a_v] per form (standardisations folded in).
    """
    n_reg = patterns.shape[0]
    heads = np.empty((n_reg, 9))
    units = np.empty((n_reg, 3 * N_HIDDEN))
    act1 = np.empty((_N1, 3))  # activations as maps of the standardised inputs: [x0, x1, 1]
    act2 = np.empty((_N2, 3))
    act3 = np.empty((_N3, 3))
    for q in range(n_reg):
        bits = patterns[q]
        for i in range(_N1):
            f = 1.0 if (bits >> np.uint64(i)) & np.uint64(1) else 0.0
            z = (s.w1t[0, i], s.w1t[1, i], s.b1[i])
            _store_physical(s, units, q, i, z[0], z[1], z[2], 1.0, 0.0)
            act1[i, 0], act1[i, 1], act1[i, 2] = f * z[0], f * z[1], f * z[2]
        for j in range(_N2):
            f = 1.0 if (bits >> np.uint64(_N1 + j)) & np.uint64(1) else 0.0
            z0, z1, z2 = _affine_layer(act1, s.w2t[:, j], s.b2[j])
            _store_physical(s, units, q, _N1 + j, z0, z1, z2, 1.0, 0.0)
            act2[j, 0], act2[j, 1], act2[j, 2] = f * z0, f * z1, f * z2
        for k in range(_N3):
            f = 1.0 if (bits >> np.uint64(_N1 + _N2 + k)) & np.uint64(1) else 0.0
            z0, z1, z2 = _affine_layer(act2, s.w3t[:, k], s.b3[k])
            _store_physical(s, units, q, _N1 + _N2 + k, z0, z1, z2, 1.0, 0.0)
            act3[k, 0], act3[k, 1], act3[k, 2] = f * z0, f * z1, f * z2
        for h in range(3):
            g0, g1, g2 = _affine_layer(act3, s.w4t[:, h], s.b4[h])
            # y = g out_std + out_mean (the argument of sinh)
            _store_physical(s, heads, q, h, g0, g1, g2, s.out_std[h], s.out_mean[h])
    return heads, units


@njit(cache=True)
def _affine_layer(act, w, b):
    c0, c1, c2 = 0.0, 0.0, b
    for i in range(act.shape[0]):
        c0 += w[i] * act[i, 0]
        c1 += w[i] * act[i, 1]
        c2 += w[i] * act[i, 2]
    return c0, c1, c2


@njit(cache=True)
def _store_physical(s, out, q, form, c0, c1, c2, scale, shift):
    """out[q, 3 form:3 form+3] = [c, a_rpm, a_v] of scale (c0 x0 + c1 x1 + c2) + shift, x = standardised inputs."""
    a_r = scale * c0 / s.in_std[0]
    a_v = scale * c1 / s.in_std[1]
    out[q, 3 * form] = scale * c2 + shift - a_r * s.in_mean[0] - a_v * s.in_mean[1]
    out[q, 3 * form + 1] = a_r
    out[q, 3 * form + 2] = a_v


@njit(cache=True)
def _boundary_checks(s, cells, corner_regions, patterns, units, n_r, n_v):
    """Per boundary cell and candidate, the units whose pre-activation under it changes sign over the cell.

    Returns (cand, checks, pair, pair_check, tri, tri_check) as the RotorSurrogate
    fields bnd_*. A candidate with more than MAX_CHECKS such units is dropped (its
    points run the full network). Cells with at most two candidates of at most one
    such unit each also get the branch-free pair form, cells with at most three of at
    most two the three-candidate form: each check is the unit's pre-activation, negated
    where the candidate has it off, so that >= 0 means "holds" (at z = 0 on and off
    agree: relu(0) = 0). Padding: a missing check always holds, a missing candidate never.
    """
    n_bnd = corner_regions.shape[0]
    cand = np.full((n_bnd, MAX_CANDIDATES), -1, dtype=np.int32)
    checks = np.full((n_bnd, MAX_CANDIDATES * MAX_CHECKS), -1, dtype=np.int8)
    pair = np.full((max(n_bnd, 1), 2), -1, dtype=np.int32)  # row 0 is read (and ignored) for clean cells
    pair_check = np.zeros((max(n_bnd, 1), 6))
    pair_check[:, 0] = -1.0  # never holds
    pair_check[:, 3] = -1.0
    tri = np.full((max(n_bnd, 1), 3), -1, dtype=np.int32)
    tri_check = np.zeros((max(n_bnd, 1), 18))
    n_tri = 0
    cr = np.empty(4)
    cv = np.empty(4)
    n_checks = np.zeros(MAX_CANDIDATES, dtype=np.int64)
    for i in range(n_r):
        for j in range(n_v):
            b = -1 - cells[i * n_v + j]
            if b < 0:
                continue
            for k in range(4):
                cr[k], cv[k] = _vertex_coords(s.domain, n_r, n_v, i + k % 2, j + k // 2)
            n_ok = 0
            for c in range(MAX_CANDIDATES):
                q = corner_regions[b, c]
                if q < 0:
                    break
                n_chk = 0
                for u in range(N_HIDDEN):
                    active = (patterns[q] >> np.uint64(u)) & np.uint64(1) != 0
                    settled = True
                    for k in range(4):
                        z = units[q, 3 * u] + units[q, 3 * u + 1] * cr[k] + units[q, 3 * u + 2] * cv[k]
                        if (z > 0.0) != active:
                            settled = False
                    if not settled:
                        if n_chk < MAX_CHECKS:
                            checks[b, n_ok * MAX_CHECKS + n_chk] = u + (N_HIDDEN if active else 0)
                        n_chk += 1
                if n_chk <= MAX_CHECKS:
                    cand[b, n_ok] = q
                    n_checks[n_ok] = n_chk
                    n_ok += 1
                else:
                    for k in range(MAX_CHECKS):
                        checks[b, n_ok * MAX_CHECKS + k] = -1
            max_chk = 0
            for c in range(n_ok):
                max_chk = max(max_chk, n_checks[c])
            if n_ok == 0 or n_ok > 3 or max_chk > 2:
                continue
            if n_ok <= 2 and max_chk <= 1:
                for c in range(n_ok):
                    pair[b, c] = cand[b, c]
                    _signed_checks(pair_check, b, 3 * c, checks, b, c, 1, cand[b, c], units)
                continue
            pair[b, 0] = -2 - n_tri
            for c in range(3):
                if c < n_ok:
                    tri[n_tri, c] = cand[b, c]
                    _signed_checks(tri_check, n_tri, 6 * c, checks, b, c, 2, cand[b, c], units)
                else:
                    tri_check[n_tri, 6 * c] = -1.0  # never holds
            n_tri += 1
    return cand, checks, pair, pair_check, tri[:max(n_tri, 1)].copy(), tri_check[:max(n_tri, 1)].copy()


@njit(cache=True)
def _signed_checks(out, row, col, checks, b, c, n_slots, q, units):
    """out[row, col:col + 3 n_slots] = candidate c's checks in ">= 0 holds" form; unused slots hold always."""
    for k in range(n_slots):
        code = int(checks[b, c * MAX_CHECKS + k])
        if code < 0:
            out[row, col + 3 * k] = 1.0
            out[row, col + 3 * k + 1] = 0.0
            out[row, col + 3 * k + 2] = 0.0
            continue
        u = code % N_HIDDEN
        sign = 1.0 if code >= N_HIDDEN else -1.0
        for i in range(3):
            out[row, col + 3 * k + i] = sign * units[q, 3 * u + i]


def with_affine_table(s: RotorSurrogate, cells: tuple[int, int] = GRID_CELLS) -> RotorSurrogate:
    """``s`` with its piecewise-affine table (module docstring) over an n_rpm x n_v grid of the domain."""
    n_r, n_v = int(cells[0]), int(cells[1])
    pat = _vertex_patterns(s, n_r, n_v, surrogate_batch_work())
    patterns, cell_region, corner_regions = _index_patterns(pat, n_r, n_v)
    heads, units = _region_forms(s, patterns)
    bnd_cand, bnd_units, bnd_pair, bnd_pair_check, bnd_tri, bnd_tri_check = _boundary_checks(
        s, cell_region, corner_regions, patterns, units, n_r, n_v)
    n_reg = patterns.shape[0]
    if n_reg + corner_regions.shape[0] > np.iinfo(np.uint16).max:
        raise ValueError(f"surrogate table: {n_reg} regions + {corner_regions.shape[0]} boundary cells "
                         f"exceed uint16; use a coarser grid than {cells}")
    # uint16 cells (the table's largest array, read at random): region q, or n_reg + b for boundary cell b.
    cell_region = np.where(cell_region >= 0, cell_region, n_reg - 1 - cell_region).astype(np.uint16)
    dom = s.domain
    grid = np.array([n_r, n_v, n_r / (dom[1] - dom[0]), n_v / (dom[3] - dom[2])], dtype=np.float64)
    return s._replace(cell_region=cell_region, region_affine=heads, region_units=units, bnd_cand=bnd_cand,
                      bnd_units=bnd_units, bnd_pair=bnd_pair, bnd_pair_check=bnd_pair_check,
                      bnd_tri=bnd_tri, bnd_tri_check=bnd_tri_check, grid=grid)


_TABLE_FIELDS = DERIVED_FIELDS  # what with_affine_table derives


def cached_affine_table(s: RotorSurrogate, weights: Path, cells: tuple[int, int] = GRID_CELLS) -> RotorSurrogate:
    """:func:`with_affine_table` of the surrogate loaded from ``weights``, mapped from the cache when
    derived before (sitl.array_cache; keyed by the weights, this code and the library versions)."""
    from sitl.aot import numba_stamp

    h = hashlib.sha1(repr((tuple(cells), np.__version__, numba_stamp())).encode())
    for p in (weights, Path(__file__), Path(__file__).with_name("surrogate_network.py")):
        h.update(p.read_bytes())

    def derive():
        t = with_affine_table(s, cells)
        return {name: getattr(t, name) for name in _TABLE_FIELDS}

    return s._replace(**cached_arrays("surrogate_table", h.hexdigest(), _TABLE_FIELDS, derive))


def affine_table_coverage(s: RotorSurrogate) -> dict:
    """Fractions of the grid cells: proven affine (clean), boundary, boundary with no usable candidate."""
    if not s.cell_region.size:
        return {"clean": 0.0, "boundary": 1.0, "pair_form": 0.0, "tri_form": 0.0, "no_candidate": 1.0, "regions": 0}
    n = s.cell_region.size
    clean = float(np.mean(s.cell_region < s.region_affine.shape[0]))
    return {"clean": clean, "boundary": 1.0 - clean,
            "pair_form": float(np.sum(s.bnd_pair[:, 0] >= 0)) / n,
            "tri_form": float(np.sum(s.bnd_pair[:, 0] <= -2)) / n,
            "no_candidate": float(np.sum(s.bnd_cand[:, 0] < 0)) / n, "regions": int(s.region_affine.shape[0])}
