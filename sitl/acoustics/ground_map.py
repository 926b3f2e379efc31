"""Receiver levels on the ground grid, frame by frame (paper, Propagation Model).

The flight is cut into acoustic frames of fixed duration (frame_dt_s, 0.1 s by default,
aligned to the start of the flight) so that the result does not depend on the simulation
step. Within a frame each rotor's emission uses its energy-equivalent speed
(mean of rpm^(K/10), the power law of emission.py) and mean thrust and torque; the
geometry is the frame's middle step. Per frame, only cells whose centre lies within
radius_m of the vehicle's ground point are evaluated (radius culling). Absorption uses the
distance from the vehicle centre (hubs are <= 0.32 m apart, < 0.05 dB of absorption at 10 kHz).

Cost (issue 10: a 150-s mission on a 1-m grid in tens of ms, maps within 0.2 dB of the
per-rotor, per-frame sums; tests/test_acoustics_map_reference.py):
- Near receivers (within NEAR_M of the vehicle centre, or all while the vehicle is within
  GRAZING_M of the ground) are propagated from each rotor's hub with its own radiation angle
  and distance. Farther ones see the rotors from the centre (the hub offsets change a rotor's
  distance by <= 4 % and cancel to first order between opposite rotors; their spread about
  the axis is kept as a smear of the angle), so a receiver reads one vehicle spectrum
  instead of one per rotor.
- The emission is tabulated for the range of zeta the receivers span, on
  u = sqrt(1 - cos zeta) = sqrt(2) sin(zeta / 2) (uniform in zeta to within a factor 1.4, and
  needs no arccos per receiver; nodes every U_STEP, U_STEP_FAR), so a receiver costs two
  reads per node value; the BPF tones are evaluated every TONE_EVERY nodes. For far
  receivers the table is contracted with the band absorption at three distance nodes
  spanning the receivers' distances (quadratic in distance: the factor 10^(-alpha d / 10)
  varies by < 0.6 dB at 12.5 kHz across them) and with the A weights, so the bands are
  summed once per node, not once per receiver.
- Blocks: while the vehicle is higher than NEAR_M above the receivers and its rotor speeds
  stay within BLOCK_RPM_TOL, up to BLOCK_FRAMES consecutive frames share one table, built
  from the block's energy-mean rotor state. Each frame keeps its own geometry (culling,
  radiation angle, distance) and its own sound power relative to the block's (rpm^(K/10)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from sitl.jit import njit

from sitl.acoustics.emission import (_corner_weights, _speed_scaling, _table_value, _tones_into as tones_into,
                                     _zeta_node, rotor_energy_into)
from sitl.acoustics.geometry import rotation_matrices
from sitl.vector_math import expm1_fast, log_fast

U_STEP = 0.016  # node spacing in u = sqrt(1 - cos zeta), near cells (0.006 before: maps within 0.08 dB of it)
U_STEP_FAR = 0.016  # and far cells (the directivity's curvature: < 0.03 dB of interpolation error)
NEAR_M = 8.0  # receivers closer to the vehicle centre than this are propagated rotor by rotor,
GRAZING_M = 0.5  # and all of them while the vehicle is this low above them
BLOCK_FRAMES = 16  # frames per aligned group; a block never crosses a group (streaming gives the same blocks)
BLOCK_RPM_TOL = 0.02  # a block's rotor speeds stay within 2 % of its first frame's
TONE_EVERY = 4  # table nodes per evaluation of the BPF tones
TAU_FAST_S = 0.125  # IEC 61672-1 time weighting F
_DB_PER_LN = 10.0 / math.log(10.0)


@dataclass(frozen=True)
class Frames:
    """Acoustic frames: (F,) frame ids, start times and durations, s; (F, 3) position NED, m;
    (F, 3, 3) body->NED rotation; (F, n_rotors) equivalent rpm, mean thrust N and torque N m."""

    ids: np.ndarray
    t_start_s: np.ndarray
    duration_s: np.ndarray
    position_ned_m: np.ndarray
    rotation: np.ndarray
    rpm: np.ndarray
    thrust_N: np.ndarray
    torque_Nm: np.ndarray

    def __len__(self) -> int:
        return int(self.duration_s.shape[0])

    @property
    def t_mid_s(self) -> np.ndarray:
        return self.t_start_s + 0.5 * self.duration_s


def frame_ids(t_end_s: np.ndarray, step_s: np.ndarray, t_origin_s: float, frame_dt_s: float) -> np.ndarray:
    """Frame of each step (the step covering (t - dt, t] belongs to the frame of its midpoint)."""
    return np.floor((t_end_s - 0.5 * step_s - t_origin_s) / frame_dt_s).astype(np.int64)


def build_frames(ids, t_origin_s, frame_dt_s, step_s, position, quaternion_wxyz, rpm, thrust, torque,
                 rpm_exponent) -> Frames:
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    ends = np.r_[starts[1:], ids.shape[0]]
    dur, rpm_eq, thr, tor = _frame_means(starts, ends, *(np.ascontiguousarray(a, dtype=float)
                                                         for a in (step_s, rpm, thrust, torque)),
                                         0.1 * rpm_exponent)
    mid = (starts + ends - 1) // 2
    fid = ids[starts]
    # A frame starts at its nominal start, or at the flight's start for the first one.
    t0 = np.maximum(t_origin_s + fid * frame_dt_s, t_origin_s)
    return Frames(fid, t0, dur, np.ascontiguousarray(position[mid]), rotation_matrices(quaternion_wxyz[mid]),
                  np.ascontiguousarray(rpm_eq), np.ascontiguousarray(thr), np.ascontiguousarray(tor))


@njit(cache=True, error_model="numpy")
def _frame_means(starts, ends, step_s, rpm, thrust, torque, k):
    """Per frame [starts[f], ends[f]): duration (s), the energy-equivalent rpm (time mean of rpm^k,
    to the power 1/k; rpm <= 0 counts as silent, NaN stays NaN), mean thrust and torque.

    One pass, rpm^k as exp(k ln rpm) with the branch-free log and exp (to ~1e-16): numpy's
    power and reduceat were ~5 ms of a 150-s flight's ~70 ms of maps."""
    nf = starts.shape[0]
    nr = rpm.shape[1]
    dur = np.zeros(nf)
    rpm_eq = np.zeros((nf, nr))
    thr = np.zeros((nf, nr))
    tor = np.zeros((nf, nr))
    inv_k = 1.0 / k
    for f in range(nf):
        d = 0.0
        for i in range(starts[f], ends[f]):
            w = step_s[i]
            d += w
            for r in range(nr):
                x = rpm[i, r]
                on = x > 0.0
                p = expm1_fast(k * log_fast(x if on else 1.0)) + 1.0
                rpm_eq[f, r] += w * (p if on else (x if math.isnan(x) else 0.0))
                thr[f, r] += w * thrust[i, r]
                tor[f, r] += w * torque[i, r]
        dur[f] = d
        for r in range(nr):
            rpm_eq[f, r] = (rpm_eq[f, r] / d) ** inv_k
            thr[f, r] /= d
            tor[f, r] /= d
    return dur, rpm_eq, thr, tor


@njit(cache=True)
def plan_blocks(ids, pos, rpm, height, near_m):
    """(n_blocks + 1,) frame index bounds of the blocks (see the module docstring)."""
    n = ids.shape[0]
    out = np.empty(n + 1, dtype=np.int64)
    nb = 0
    f = 0
    while f < n:
        out[nb] = f
        nb += 1
        e = f + 1
        if -pos[f, 2] - height >= near_m:
            g = ids[f] // BLOCK_FRAMES
            while e < n and ids[e] // BLOCK_FRAMES == g and -pos[e, 2] - height >= near_m:
                same = True
                for r in range(rpm.shape[1]):
                    if abs(rpm[e, r] - rpm[f, r]) > BLOCK_RPM_TOL * rpm[f, r]:
                        same = False
                if not same:
                    break
                e += 1
        f = e
    out[nb] = n
    return out[:nb + 1]


def block_states(fr: Frames, bounds: np.ndarray, rpm_exponent: float):
    """Per block: energy-mean rpm, mean thrust and torque over its frames; and per frame its sound power relative to its block's, by the rpm^(K/10) law
    (direction-free: the nadir spectra would mix in their directivity as the vehicle tilts)."""
    starts = bounds[:-1]
    w = fr.duration_s
    dur = np.add.reduceat(w, starts)
    k = 0.1 * rpm_exponent
    rpm = (np.add.reduceat(w[:, None] * fr.rpm ** k, starts, axis=0) / dur[:, None]) ** (1.0 / k)
    thr = np.add.reduceat(w[:, None] * fr.thrust_N, starts, axis=0) / dur[:, None]
    tor = np.add.reduceat(w[:, None] * fr.torque_Nm, starts, axis=0) / dur[:, None]
    power = np.sum(fr.rpm ** k, axis=1)
    mean = np.repeat(np.sum(rpm ** k, axis=1), np.diff(bounds))
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(mean > 0.0, power / mean, 1.0)
    return np.ascontiguousarray(rpm), np.ascontiguousarray(thr), np.ascontiguousarray(tor), s


@njit(cache=True, inline="always")
def _absorption(abs_tab, abs_step, d, b):
    xd = d / abs_step
    kd = min(int(xd), abs_tab.shape[0] - 2)
    wd = min(xd - kd, 1.0)
    return (1.0 - wd) * abs_tab[kd, b] + wd * abs_tab[kd + 1, b]


@njit(cache=True)
def _emission_rows(tab, tone_tmp, k_lo, k_hi, u_step, rotors, rpm, thrust, torque, with_tones, table, zstep,
                   shift_min, rpm_ref, kexp, share, n_harm, n_blades, r_eff, blade_vol, c0, rho0, band_lo, band_hi):
    """tab[k - k_lo] = the band energies of `rotors` (summed) toward u = k u_step. The BPF
    tones (smooth in zeta, and a Bessel series each) are evaluated every TONE_EVERY nodes and
    interpolated in between.

    The broadband part is emission.rotor_energy_into's sum, with what depends only on a rotor's
    speed (its shift and gain: a log and an exp) worked out once per rotor and what depends only
    on the node (its table row: an arccos) once per node, not once per node and rotor: the same
    values summed in the same order (-15 % of the map kernel)."""
    nsh, nz, nb = table.shape
    n_r = rotors.shape[0]
    sig = np.empty(n_r)
    gain = np.empty(n_r)
    for q in range(n_r):
        sig[q], gain[q] = _speed_scaling(rpm[rotors[q]], rpm_ref, nsh - 1.000001, shift_min, kexp, share)
    for k in range(k_lo, k_hi + 1):
        row = tab[k - k_lo]
        row[:] = 0.0
        uk = k * u_step
        ck = max(-1.0, 1.0 - uk * uk)
        j, u = _zeta_node(ck, zstep, nz)
        for q in range(n_r):
            if rpm[rotors[q]] <= 0.0:  # as rotor_energy_into: a stopped rotor is silent
                continue
            n, c00, c01, c10, c11 = _corner_weights(sig[q], u, gain[q])
            for b in range(nb):
                row[b] += _table_value(table, n, j, b, c00, c01, c10, c11)
    if not with_tones or n_harm == 0:
        return
    n_k = k_hi - k_lo + 1
    n_t = (n_k - 1 + TONE_EVERY - 1) // TONE_EVERY + 1  # tone nodes; the last one at or beyond k_hi
    for t in range(n_t):
        tone = tone_tmp[t]
        tone[:] = 0.0
        uk = (k_lo + t * TONE_EVERY) * u_step
        ck = max(-1.0, 1.0 - uk * uk)
        for r in rotors:
            if rpm[r] > 0.0:  # as rotor_energy_into: a stopped rotor is silent
                tones_into(tone, ck, rpm[r], thrust[r], torque[r], n_harm, n_blades, r_eff, blade_vol, c0, rho0,
                           band_lo, band_hi)
    for kk in range(n_k):
        t = kk // TONE_EVERY
        w = (kk - t * TONE_EVERY) / TONE_EVERY
        if w == 0.0:
            for bb in range(nb):
                tab[kk, bb] += tone_tmp[t, bb]
        else:
            for bb in range(nb):
                tab[kk, bb] += (1.0 - w) * tone_tmp[t, bb] + w * tone_tmp[t + 1, bb]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def map_kernel(bounds, pos, rot, rpm, thrust, torque, t_start, dur, s_f, rotors_body, with_tones,
               table, zstep, shift_min, rpm_ref, kexp, share, n_harm, n_blades, r_eff, blade_vol, c0, rho0,
               band_lo, band_hi,
               aw_lin, abs_tab, abs_step, x0, y0, spacing, n, height, radius,
               e_a, e_z, la_max, lz_max, laf_max, laf_y, laf_t, sum_lp, sum_la, n_active,
               keep_series, ser_ptr, ser_cell, ser_lp, ser_la):
    """Propagate every block of frames (bounds; frame geometry pos, rot; block rotor states rpm,
    thrust, torque; s_f each frame's power over its block's) to the active cells. Accumulates
    per cell the exposures e_z, e_a (energy x s), the frame maxima lz_max, la_max and the
    F-weighted maximum laf_max (energies; laf_y, laf_t: the filter's state and time); per
    frame the sum of the levels (dB) over active cells and their count; if keep_series, the
    sparse per-frame levels. Energies are re 1 pW at the source and re (20 uPa)^2 at
    receivers. Returns the series' length."""
    n_blk = bounds.shape[0] - 1
    n_rot = rotors_body.shape[0]
    nb = band_lo.shape[0]
    zr = -height
    r2 = radius * radius
    inv_4pi = 1.0 / (4.0 * math.pi)
    half_rho2 = 0.0  # half the mean square distance of the hubs from the rotor axis through the centre
    for r in range(n_rot):
        half_rho2 += 0.5 * (rotors_body[r, 0] ** 2 + rotors_body[r, 1] ** 2) / n_rot
    reach = 0.0  # largest horizontal spread of a block's positions, for the buffers
    for b in range(n_blk):
        for f in range(bounds[b], bounds[b + 1]):
            reach = max(reach, math.sqrt((pos[f, 0] - pos[bounds[b], 0]) ** 2 + (pos[f, 1] - pos[bounds[b], 1]) ** 2))
    half = int(math.ceil((radius + reach) / spacing)) + 1
    max_cells = (2 * half + 1) * (2 * half + 1)
    cells = np.empty(max_cells, dtype=np.int64)
    near = np.zeros(max_cells, dtype=np.bool_)
    dcen = np.empty(max_cells)
    cz = np.empty((max_cells, n_rot))  # near cells: u per rotor
    dist = np.empty((max_cells, n_rot))
    on = np.zeros((BLOCK_FRAMES, max_cells), dtype=np.bool_)
    # far cells, per frame: u in nodes of U_STEP_FAR split into node and fraction, distance from the centre
    kb = np.empty((BLOCK_FRAMES, max_cells))
    wb = np.empty((BLOCK_FRAMES, max_cells))
    db = np.empty((BLOCK_FRAMES, max_cells))
    gb = np.empty((BLOCK_FRAMES, max_cells))  # far cells: spherical spreading 1 / (4 pi d^2)
    cell_i = np.empty(max_cells, dtype=np.int64)
    cell_j = np.empty(max_cells, dtype=np.int64)
    box = np.empty(max_cells, dtype=np.int64)  # a reached cell's index in the block's bounding box
    n_nodes = int(math.sqrt(2.0) / U_STEP) + 4
    node_tab = np.zeros((n_rot, n_nodes, nb))  # near cells: per rotor
    veh_tab = np.zeros((n_nodes, nb))
    tone_tmp = np.zeros((n_nodes // TONE_EVERY + 2, nb))
    far_tab = np.zeros((n_nodes, 6))  # far cells: (broadband, A) x 3 distance nodes
    node_lo = np.empty(n_rot, dtype=np.int64)
    hub = np.empty((n_rot, 3))
    band = np.empty(nb)
    absd = np.empty((3, nb))
    prod = np.ones((BLOCK_FRAMES, 2))  # running products of the levels' energies (one log per ~20 cells)
    a_f = np.empty(BLOCK_FRAMES)
    a_gap = np.empty(BLOCK_FRAMES)  # the F filter's decay from the previous frame's end to this frame's start
    t_prev = np.empty(BLOCK_FRAMES)
    ser_lp_tmp = np.empty((BLOCK_FRAMES, max_cells if keep_series else 1), dtype=np.float32)
    ser_la_tmp = np.empty((BLOCK_FRAMES, max_cells if keep_series else 1), dtype=np.float32)
    one_rotor = np.empty(1, dtype=np.int64)
    all_rotors = np.arange(n_rot)
    nnz = 0
    if keep_series:
        ser_ptr[0] = 0
    for blk in range(n_blk):
        f0, f1 = bounds[blk], bounds[blk + 1]
        nf = f1 - f0
        xlo, xhi, ylo, yhi = pos[f0, 0], pos[f0, 0], pos[f0, 1], pos[f0, 1]
        for f in range(f0, f1):
            xlo, xhi = min(xlo, pos[f, 0]), max(xhi, pos[f, 0])
            ylo, yhi = min(ylo, pos[f, 1]), max(yhi, pos[f, 1])
        i_lo = max(0, int(math.ceil((xlo - radius - x0) / spacing)))
        i_hi = min(n - 1, int(math.floor((xhi + radius - x0) / spacing)))
        j_lo = max(0, int(math.ceil((ylo - radius - y0) / spacing)))
        j_hi = min(n - 1, int(math.floor((yhi + radius - y0) / spacing)))
        if nf == 1:
            for r in range(n_rot):
                for i in range(3):
                    hub[r, i] = pos[f0, i] + rot[f0, i, 0] * rotors_body[r, 0] + rot[f0, i, 1] * rotors_body[r, 1] \
                        + rot[f0, i, 2] * rotors_body[r, 2]
        # The frames' geometry over the block's bounding box, row by row (cells of a row are
        # contiguous, so these loops vectorise: the square roots and the division are most of the
        # cost), indexed by box cell; then the cells some frame reaches, in order.
        nj = j_hi - j_lo + 1
        for fi in range(nf):
            f = f0 + fi
            px, py, vz = pos[f, 0], pos[f, 1], zr - pos[f, 2]
            ax, ay, az = rot[f, 0, 2], rot[f, 1, 2], rot[f, 2, 2]
            vz2 = vz * vz
            for i in range(i_lo, i_hi + 1):
                vx = x0 + i * spacing - px
                row = (i - i_lo) * nj
                for jj in range(nj):
                    vy = y0 + (j_lo + jj) * spacing - py
                    h2 = vx * vx + vy * vy
                    inv_d2 = 1.0 / (h2 + vz2)
                    inv_d = math.sqrt(inv_d2)
                    on[fi, row + jj] = h2 <= r2
                    db[fi, row + jj] = (h2 + vz2) * inv_d
                    gb[fi, row + jj] = inv_4pi * inv_d2
                    # The hubs' spread about the axis smears the angle: on the axis every rotor is
                    # seen at ~rho / d, where the centre's direction would give 0 (the emission has a
                    # slope at zeta = 0); far from it the smear is of second order.
                    us = math.sqrt(max(0.0, 1.0 - (vx * ax + vy * ay + vz * az) * inv_d)
                                   + half_rho2 * inv_d2) / U_STEP_FAR
                    # u in far-table nodes, split here (vectorised) into node and fraction: the far
                    # table starts at an integer node, so x - far_lo splits into the same k and w
                    fl = np.floor(us)
                    kb[fi, row + jj] = fl
                    wb[fi, row + jj] = us - fl
        m = 0
        n_near = 0
        klo, khi, dmin, dmax = 1e300, 0.0, 1e300, 0.0  # far cells' nodes (floor u, ceil u) and distances
        for i in range(i_lo, i_hi + 1):
            cx = x0 + i * spacing
            for j in range(j_lo, j_hi + 1):
                bq = (i - i_lo) * nj + (j - j_lo)
                hit = False
                for fi in range(nf):
                    if on[fi, bq]:
                        hit = True
                        break
                if not hit:
                    continue
                cy = y0 + j * spacing
                cells[m] = i * n + j
                cell_i[m] = i
                cell_j[m] = j
                box[m] = bq
                # Multi-frame blocks have no near cells; near the ground every receiver is grazing.
                near[m] = nf == 1 and (db[0, bq] < NEAR_M or zr - pos[f0, 2] < GRAZING_M)
                if near[m]:
                    n_near += 1
                    dcen[m] = db[0, bq]
                    ax, ay, az = rot[f0, 0, 2], rot[f0, 1, 2], rot[f0, 2, 2]
                    for r in range(n_rot):
                        wx, wy, wz = cx - hub[r, 0], cy - hub[r, 1], zr - hub[r, 2]
                        dr = max(math.sqrt(wx * wx + wy * wy + wz * wz), 1e-9)
                        cz[m, r] = math.sqrt(max(0.0, 1.0 - (wx * ax + wy * ay + wz * az) / dr))
                        dist[m, r] = max(dr, 1.0)  # near-field floor (propagation.MIN_DISTANCE_M)
                else:
                    for fi in range(nf):
                        if on[fi, bq]:
                            klo = min(klo, kb[fi, bq])
                            khi = max(khi, kb[fi, bq] + (1.0 if wb[fi, bq] > 0.0 else 0.0))
                            dmin, dmax = min(dmin, db[fi, bq]), max(dmax, db[fi, bq])
                m += 1
        far_lo = 0
        inv_span = 0.0
        if m > n_near:  # the vehicle's table for the far cells, contracted with absorption and A weights
            far_lo = int(klo)
            k_hi = int(khi) + 1
            _emission_rows(veh_tab, tone_tmp, far_lo, k_hi, U_STEP_FAR, all_rotors, rpm[blk], thrust[blk], torque[blk], with_tones, table,
                           zstep, shift_min, rpm_ref, kexp, share, n_harm, n_blades, r_eff, blade_vol, c0, rho0,
                           band_lo, band_hi)
            dspan = dmax - dmin
            for l in range(3):
                for bb in range(nb):
                    absd[l, bb] = _absorption(abs_tab, abs_step, dmin + 0.5 * l * dspan, bb)
            for k in range(k_hi - far_lo + 1):
                for l in range(3):
                    sz = 0.0
                    sa = 0.0
                    for bb in range(nb):
                        e = veh_tab[k, bb] * absd[l, bb]
                        sz += e
                        sa += e * aw_lin[bb]
                    far_tab[k, l] = sz
                    far_tab[k, 3 + l] = sa
            inv_span = 1.0 / dspan if dspan > 1e-9 else 0.0
        if n_near > 0:  # per-rotor tables for the near cells
            for r in range(n_rot):
                ulo, uhi = 2.0, 0.0
                for q in range(m):
                    if near[q]:
                        ulo, uhi = min(ulo, cz[q, r]), max(uhi, cz[q, r])
                k_lo = int(math.floor(ulo / U_STEP))
                node_lo[r] = k_lo
                one_rotor[0] = r
                _emission_rows(node_tab[r], tone_tmp, k_lo, int(math.ceil(uhi / U_STEP)) + 1, U_STEP, one_rotor, rpm[blk], thrust[blk],
                               torque[blk], with_tones, table, zstep, shift_min, rpm_ref, kexp, share, n_harm,
                               n_blades, r_eff, blade_vol, c0, rho0, band_lo, band_hi)
        for fi in range(nf):
            sum_lp[f0 + fi] = 0.0
            sum_la[f0 + fi] = 0.0
            n_active[f0 + fi] = 0
            prod[fi, 0] = 1.0
            prod[fi, 1] = 1.0
            a_f[fi] = math.exp(-dur[f0 + fi] / TAU_FAST_S)
            # A cell active in the frame before ends there (laf_t holds the same sum): one exp per frame, not per cell.
            fp = f0 + fi - 1
            t_prev[fi] = t_start[fp] + dur[fp] if fp >= 0 else -1.0
            a_gap[fi] = math.exp(-max(t_start[f0 + fi] - t_prev[fi], 0.0) / TAU_FAST_S)
        for q in range(m):
            ci = cell_i[q]
            cj = cell_j[q]
            if near[q]:  # every rotor from its hub; absorption at the centre distance
                band[:] = 0.0
                for r in range(n_rot):
                    x = cz[q, r] / U_STEP - node_lo[r]
                    k = int(math.floor(x))
                    w = x - k
                    g = inv_4pi / (dist[q, r] * dist[q, r])
                    a0 = g * (1.0 - w)
                    a1 = g * w
                    for bb in range(nb):
                        band[bb] += a0 * node_tab[r, k, bb] + a1 * node_tab[r, k + 1, bb]
                ez_near = 0.0
                ea_near = 0.0
                for bb in range(nb):
                    e = band[bb] * _absorption(abs_tab, abs_step, dcen[q], bb)
                    ez_near += e
                    ea_near += e * aw_lin[bb]
            # The cell's accumulators stay in registers over the block's frames.
            acc_z, acc_a, mz, ma = e_z[ci, cj], e_a[ci, cj], lz_max[ci, cj], la_max[ci, cj]
            y, yt, ymax = laf_y[ci, cj], laf_t[ci, cj], laf_max[ci, cj]
            bq = box[q]
            for fi in range(nf):
                if not on[fi, bq]:
                    continue
                f = f0 + fi
                if near[q]:
                    ez, ea = ez_near, ea_near
                else:  # the vehicle's spectrum toward the cell in this frame, its spreading and power
                    k = int(kb[fi, bq]) - far_lo
                    w = wb[fi, bq]
                    xd = (db[fi, bq] - dmin) * inv_span
                    l0 = 2.0 * (xd - 0.5) * (xd - 1.0)
                    l1 = -4.0 * xd * (xd - 1.0)
                    l2 = 2.0 * xd * (xd - 0.5)
                    g = gb[fi, bq] * s_f[f]
                    ez = g * ((1.0 - w) * (l0 * far_tab[k, 0] + l1 * far_tab[k, 1] + l2 * far_tab[k, 2])
                              + w * (l0 * far_tab[k + 1, 0] + l1 * far_tab[k + 1, 1] + l2 * far_tab[k + 1, 2]))
                    ea = g * ((1.0 - w) * (l0 * far_tab[k, 3] + l1 * far_tab[k, 4] + l2 * far_tab[k, 5])
                              + w * (l0 * far_tab[k + 1, 3] + l1 * far_tab[k + 1, 4] + l2 * far_tab[k + 1, 5]))
                acc_z += ez * dur[f]
                acc_a += ea * dur[f]
                mz = max(mz, ez)
                ma = max(ma, ea)
                # F time weighting of the frame's constant level (exact at the frame's end,
                # where the maximum of a rising response lies); decay over frames out of range.
                if yt == t_prev[fi]:
                    y *= a_gap[fi]
                else:
                    gap = t_start[f] - yt
                    if gap > 1e-9:
                        y *= math.exp(-gap / TAU_FAST_S)
                a = a_f[fi]
                y = y * a + ea * (1.0 - a)
                yt = t_start[f] + dur[f]
                ymax = max(ymax, y)
                ezc, eac = max(ez, 1.0), max(ea, 1.0)
                n_active[f] += 1
                if keep_series:
                    ser_lp_tmp[fi, q] = _DB_PER_LN * log_fast(ezc)
                    ser_la_tmp[fi, q] = _DB_PER_LN * log_fast(eac)
                pz, pa = prod[fi, 0] * ezc, prod[fi, 1] * eac
                if pz > 1e200 or pa > 1e200:
                    sum_lp[f] += _DB_PER_LN * log_fast(pz)
                    sum_la[f] += _DB_PER_LN * log_fast(pa)
                    pz, pa = 1.0, 1.0
                prod[fi, 0], prod[fi, 1] = pz, pa
            e_z[ci, cj], e_a[ci, cj], lz_max[ci, cj], la_max[ci, cj] = acc_z, acc_a, mz, ma
            laf_y[ci, cj], laf_t[ci, cj], laf_max[ci, cj] = y, yt, ymax
        for fi in range(nf):
            sum_lp[f0 + fi] += _DB_PER_LN * log_fast(prod[fi, 0])
            sum_la[f0 + fi] += _DB_PER_LN * log_fast(prod[fi, 1])
        if keep_series:
            for fi in range(nf):
                for q in range(m):
                    if on[fi, box[q]]:
                        ser_cell[nnz] = cells[q]
                        ser_lp[nnz] = ser_lp_tmp[fi, q]
                        ser_la[nnz] = ser_la_tmp[fi, q]
                        nnz += 1
                ser_ptr[f0 + fi + 1] = nnz
    return nnz


@njit(cache=True)
def receiver_bands(pos, rot, rpm, thrust, torque, rotors_body, with_tones, table, zstep, shift_min, rpm_ref, kexp,
                   share, n_harm, n_blades, r_eff, blade_vol, c0, rho0, band_lo, band_hi, alpha_dB_per_m,
                   cx, cy, height, radius, out, active):
    """Band energies (re (20 uPa)^2) at one receiver in every frame (out (F, n_bands)), summed
    over the rotors exactly (each from its hub, its own angle and distance, no tables); active
    (F,): the receiver is within the culling radius (else out is 0)."""
    n_rot = rotors_body.shape[0]
    nb = band_lo.shape[0]
    zr = -height
    row = np.empty(nb)
    inv_4pi = 1.0 / (4.0 * math.pi)
    for f in range(pos.shape[0]):
        out[f, :] = 0.0
        vx, vy, vz = cx - pos[f, 0], cy - pos[f, 1], zr - pos[f, 2]
        active[f] = vx * vx + vy * vy <= radius * radius
        if not active[f]:
            continue
        for r in range(n_rot):
            wx, wy, wz = vx, vy, vz
            for i in range(3):
                off = rot[f, i, 0] * rotors_body[r, 0] + rot[f, i, 1] * rotors_body[r, 1] + rot[f, i, 2] * rotors_body[r, 2]
                if i == 0:
                    wx -= off
                elif i == 1:
                    wy -= off
                else:
                    wz -= off
            d = max(math.sqrt(wx * wx + wy * wy + wz * wz), 1e-9)
            row[:] = 0.0
            rotor_energy_into(row, (wx * rot[f, 0, 2] + wy * rot[f, 1, 2] + wz * rot[f, 2, 2]) / d, rpm[f, r],
                              thrust[f, r], torque[f, r], with_tones, table, zstep, shift_min, rpm_ref, kexp, share,
                              n_harm, n_blades, r_eff, blade_vol, c0, rho0, band_lo, band_hi)
            g = inv_4pi / max(d, 1.0) ** 2
            for b in range(nb):
                out[f, b] += g * row[b]
        dc = math.sqrt(vx * vx + vy * vy + vz * vz)
        for b in range(nb):
            out[f, b] *= 10.0 ** (-0.1 * alpha_dB_per_m[b] * dc)


def max_cells_per_frame(radius_m: float, spacing_m: float) -> int:
    half = int(math.ceil(radius_m / spacing_m)) + 1
    return (2 * half + 1) ** 2
