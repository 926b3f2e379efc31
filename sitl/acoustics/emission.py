"""Per-rotor sound power spectra L_w(f, zeta, Omega) in flight, and the source time series.

Model (paper, Acoustic Model: "the contribution of a single rotor is isolated by
subtracting 6 dB from the reference hovering spectrum"):

  E_rotor(f, zeta, Omega) = (1/4) (Omega/Omega_ref)^(K/10) E_ref(f Omega_ref/Omega, zeta) + tones

- E_ref(f, zeta): the trained surrogate (directivity model, DNN or polynomial) of the whole vehicle at the
  campaign's reference condition (hover, mean rotor speed Omega_ref ~2720 rpm), in energy
  re 1 pW, with its energy-bias correction (training.energy_bias_dB: a fit to dB levels
  predicts their mean, ~2 dB per band below the energy mean that exposure adds up). The
  1/4 is the -6 dB rule (10 log10 4 = 6.02 dB, so four rotors at Omega_ref give back the
  vehicle).
- Rotor speed: the campaign's mean rotor speed spans only 2698-2729 rpm (1 %), which cannot
  identify an rpm law (a fit of broadband level on log rpm gives 490 +- 480 dB/decade), while
  the simulated vehicle flies at 1600-2200 rpm. The speed dependence is therefore the
  aeroacoustic similarity law: frequencies scale with Omega (BPF harmonics and Strouhal-scaled
  broadband alike) and sound power with Omega^(K/10), K = 50 by default (trailing-edge
  broadband noise ~ U^5). The shift is exact in energy on the fine 1/12-octave grid (energy
  spread uniformly in log-frequency within a band); energy shifted below the measured range
  is kept, the unmeasured range above 11.6 kHz holds the top band's level.
- Tones: BPF harmonics below the measured bands (tones.py), from each rotor's thrust and torque.

The surrogate is tabulated once per model: for integer band shifts n and radiation angles
zeta_j (0.5 deg steps, held beyond the data's 0..90.2 deg), G[n, j, b] is the reference
spectrum shifted by n fine bands and aggregated into the output bands. A rotor at
(zeta, Omega) is a bilinear read of G, so the per-step cost is independent of the fine grid.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from sitl.array_cache import cached_arrays
from sitl.jit import njit

from sitl.acoustics import tones
from sitl.acoustics.atmosphere import air_density_kg_m3, sound_speed_m_s
from sitl.acoustics.bands import (MEASURED_K, BandSet, aggregation_matrix, fine_edges_Hz, fine_grid_for,
                                  to_dB, to_energy)
from sitl.acoustics.geometry import RotorGeometry, nadir_zeta
from sitl.vector_math import energy_to_dB_inplace, expm1_fast, log_fast

DATA_DIR = Path(__file__).resolve().parent / "data"
ROTOR_SHARE = 0.25  # paper: one rotor = vehicle - 6 dB (exactly 10 log10 4)
ZETA_STEP_RAD = math.radians(0.5)
SHIFT_MIN, SHIFT_MAX = -12, 36  # fine bands of downward shift: Omega_ref*2 .. Omega_ref/8
DB_FLOOR = 0.0  # levels of empty bands (dB re 1 pW / 20 uPa)


@dataclass(frozen=True)
class EmissionModel:
    """Tabulated rotor emission; see the module docstring. Energies are re 1 pW."""

    bands: BandSet
    table: np.ndarray  # G (n_shift, n_zeta, n_bands), whole vehicle at Omega_ref
    rpm_ref: float
    rpm_exponent: float
    n_harmonics: int
    geometry: RotorGeometry
    c0_m_s: float
    rho0_kg_m3: float
    zeta_max_data_rad: float
    source: str

    def params(self) -> tuple:
        """Arguments of the numba kernels, in their order."""
        g = self.geometry
        return (self.table, ZETA_STEP_RAD, float(SHIFT_MIN), self.rpm_ref, self.rpm_exponent, ROTOR_SHARE,
                self.n_harmonics, g.n_blades, g.effective_radius_m, g.blade_volume_m3, self.c0_m_s,
                self.rho0_kg_m3, self.bands.lower_Hz, self.bands.upper_Hz)

    def rotor_spectrum_dB(self, zeta_rad, rpm, thrust_N=None, torque_Nm=None) -> np.ndarray:
        """(n, n_bands) L_w of single rotors at angles zeta (n,) rad and speeds rpm (n,)."""
        z = np.atleast_1d(np.asarray(zeta_rad, dtype=float))
        r = np.broadcast_to(np.asarray(rpm, dtype=float), z.shape).astype(float)
        t = np.zeros_like(r) if thrust_N is None else np.broadcast_to(thrust_N, z.shape).astype(float)
        q = np.zeros_like(r) if torque_Nm is None else np.broadcast_to(torque_Nm, z.shape).astype(float)
        out = np.zeros((z.shape[0], self.bands.n))
        _rotor_points(np.cos(z), r, t, q, thrust_N is not None, out, *self.params())
        return to_dB(out, DB_FLOOR)


def build_emission_model(spectrum_model, *, bands: BandSet, geometry: RotorGeometry, rpm_exponent: float = 50.0,
                         tones_enabled: bool = True, temperature_C: float = 15.0,
                         pressure_kPa: float = 101.325, source: str = "") -> EmissionModel:
    """Tabulate a trained surrogate (DirectivityModel, DnnModel or PolyModel) for flight use."""
    zeta = np.arange(0.0, math.pi + 0.5 * ZETA_STEP_RAD, ZETA_STEP_RAD)
    zmax = float(spectrum_model.zeta_range_rad[1])
    lw = spectrum_model.reference_levels(np.minimum(zeta, zmax))  # (nz, 63) dB
    fine_k = fine_grid_for(bands)
    e = np.zeros((zeta.shape[0], fine_k.shape[0]))
    i0 = int(np.searchsorted(fine_k, MEASURED_K[0]))
    e[:, i0:i0 + MEASURED_K.shape[0]] = to_energy(lw)
    e[:, i0 + MEASURED_K.shape[0]:] = to_energy(lw[:, -1:])  # hold the top band above 11.6 kHz
    agg = aggregation_matrix(fine_k, bands)

    def derive():
        nf = fine_k.shape[0]
        table = np.empty((SHIFT_MAX - SHIFT_MIN + 1, zeta.shape[0], bands.n))
        for row, n in enumerate(range(SHIFT_MIN, SHIFT_MAX + 1)):
            src = np.arange(nf) + n  # band k of the shifted spectrum reads band k + n of the reference
            shifted = np.where(src[None, :] < 0, 0.0, e[:, np.clip(src, 0, nf - 1)])
            table[row] = shifted @ agg.T
        return {"table": table}

    # ~45 ms per process to derive; keyed by its inputs and this code
    h = hashlib.sha1(repr((SHIFT_MIN, SHIFT_MAX, e.shape, agg.shape, np.__version__)).encode())
    for part in (e.tobytes(), agg.tobytes(), Path(__file__).read_bytes()):
        h.update(part)
    table = cached_arrays("emission_table", h.hexdigest(), ("table",), derive)["table"]
    rpm_ref = float(np.mean(spectrum_model.reference_rpm))
    f_lo = float(fine_edges_Hz(MEASURED_K[:1])[0][0])
    n_harm = tones.n_unmeasured_harmonics(geometry.n_blades, rpm_ref, f_lo) if tones_enabled else 0
    return EmissionModel(bands, table, rpm_ref, float(rpm_exponent), n_harm, geometry,
                         sound_speed_m_s(temperature_C), air_density_kg_m3(temperature_C, pressure_kPa), zmax,
                         source)


def load_spectrum_model(kind: str = "directivity", path: str | Path | None = None):
    """The shipped (or a given) trained surrogate: DirectivityModel, DnnModel or PolyModel."""
    from sitl.acoustics.directivity import DirectivityModel
    from sitl.acoustics.dnn import DnnModel
    from sitl.acoustics.poly import PolyModel

    cls = {"directivity": DirectivityModel, "dnn": DnnModel, "poly": PolyModel}[kind]
    return cls.load(path if path is not None else DATA_DIR / f"m300_{kind}.npz")


@njit(cache=True)
def _zeta_node(cos_zeta, zstep, nz):
    """Table row j and fraction u of a radiation angle."""
    u = math.acos(min(1.0, max(-1.0, cos_zeta))) / zstep
    j = min(int(u), nz - 2)
    return j, min(u - j, 1.0)


_SHIFT_PER_LN = -12.0 / math.log(2.0)  # fine bands (1/12 octave) of downward shift per unit ln(rpm/rpm_ref)


@njit(cache=True, inline="always", error_model="numpy")
def _speed_scaling(rpm, rpm_ref, sigma_max, shift_min, kexp, share):
    """(sigma, g) of one rotor: its spectrum's downward shift in fine bands (clamped to the
    table) and its power relative to the table's (rpm^(K/10) similarity x share); g = 0 for
    rpm <= 0 or NaN. Branch-free (sitl.vector_math), so loops over rotors vectorise."""
    on = rpm > 0.0
    log_ratio = log_fast(rpm / rpm_ref if on else 1.0)
    sigma = _SHIFT_PER_LN * log_ratio - shift_min
    sigma = sigma if sigma > 0.0 else 0.0
    g = share * (expm1_fast(0.1 * kexp * log_ratio) + 1.0)
    return (sigma if sigma < sigma_max else sigma_max), (g if on else 0.0)


@njit(cache=True, inline="always")
def _corner_weights(sigma, u, g):
    """(n, c00, c01, c10, c11): table shift row n and the bilinear weights (x g) of shift sigma, angle fraction u."""
    n = int(sigma)
    w = sigma - n
    return n, g * (1.0 - w) * (1.0 - u), g * (1.0 - w) * u, g * w * (1.0 - u), g * w * u


@njit(cache=True, inline="always")
def _table_value(table, n, j, b, c00, c01, c10, c11):
    """Band b of the interpolated table, indexed in place: row views per rotor would cost more than the sum."""
    return (c00 * table[n, j, b] + c01 * table[n, j + 1, b] + c10 * table[n + 1, j, b]
            + c11 * table[n + 1, j + 1, b])


@njit(cache=True)
def _broadband_into(out, j, u, rpm, table, shift_min, rpm_ref, kexp, share):
    """Add the surrogate part of one rotor (angle node j + u, speed rpm) to out (n_bands,)."""
    nsh, nz, nb = table.shape
    sigma, g = _speed_scaling(rpm, rpm_ref, nsh - 1.000001, shift_min, kexp, share)
    n, c00, c01, c10, c11 = _corner_weights(sigma, u, g)
    for b in range(nb):
        out[b] += _table_value(table, n, j, b, c00, c01, c10, c11)


@njit(cache=True)
def _tones_into(out, cos_zeta, rpm, thrust, torque, n_harm, n_blades, r_eff, blade_vol, c0, rho0, band_lo, band_hi):
    nb = out.shape[0]
    omega = rpm * (2.0 * math.pi / 60.0)
    for m in range(1, n_harm + 1):
        f = m * n_blades * rpm / 60.0
        if f < band_lo[0] or f >= band_hi[nb - 1]:
            continue
        b = np.searchsorted(band_hi, f, side="right")
        out[b] += tones.tone_energy(m, n_blades, omega, thrust, torque, cos_zeta, r_eff, blade_vol, c0, rho0)


@njit(cache=True)
def rotor_energy_into(out, cos_zeta, rpm, thrust, torque, with_tones, table, zstep, shift_min, rpm_ref, kexp,
                      share, n_harm, n_blades, r_eff, blade_vol, c0, rho0, band_lo, band_hi):
    """Add one rotor's band energies (re 1 pW) toward zeta to out (n_bands,)."""
    if rpm <= 0.0:
        return
    j, u = _zeta_node(cos_zeta, zstep, table.shape[1])
    _broadband_into(out, j, u, rpm, table, shift_min, rpm_ref, kexp, share)
    if with_tones and n_harm > 0:
        _tones_into(out, cos_zeta, rpm, thrust, torque, n_harm, n_blades, r_eff, blade_vol, c0, rho0, band_lo,
                    band_hi)


@njit(cache=True)
def _rotor_points(cos_zeta, rpm, thrust, torque, with_tones, out, table, zstep, shift_min, rpm_ref, kexp, share,
                  n_harm, n_blades, r_eff, blade_vol, c0, rho0, band_lo, band_hi):
    for i in range(cos_zeta.shape[0]):
        rotor_energy_into(out[i], cos_zeta[i], rpm[i], thrust[i], torque[i], with_tones, table, zstep, shift_min,
                          rpm_ref, kexp, share, n_harm, n_blades, r_eff, blade_vol, c0, rho0, band_lo, band_hi)


_BLOCK_STEPS = 256  # steps per pass of _source_kernel (its scratch stays in cache)
_SUM_FIXED = 2.0 ** -60  # a term below this share of a sum leaves its float64 value unchanged


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _source_kernel(cos_zeta, rpm, thrust, torque, with_tones, out, per_rotor, keep_rotors, table, zstep, shift_min,
                   rpm_ref, kexp, share, n_harm, n_blades, r_eff, blade_vol, c0, rho0, band_lo, band_hi):
    """Every step's vehicle band energies toward the nadir (and per rotor when keep_rotors).

    The same sums as _broadband_into/_tones_into per rotor, arranged in passes over a block
    of steps: the speed scaling (a log and an exp per rotor and step) runs as one
    contiguous loop (vectorised), then the table rows are summed per step. Rotors at
    rpm <= 0 (or NaN) are silent.
    """
    n_steps, n_rot = rpm.shape
    nsh, nz, nb = table.shape
    tones_on = with_tones and n_harm > 0
    rpm_flat = rpm.reshape(-1)
    thrust_flat = thrust.reshape(-1)
    torque_flat = torque.reshape(-1)
    m_max = _BLOCK_STEPS * n_rot
    sig = np.empty(m_max)
    gain = np.empty(m_max)
    cz_p = np.empty(m_max)
    sz_p = np.empty(m_max)
    x_p = np.empty(m_max)
    term = np.empty(m_max)
    total = np.empty(m_max)
    tone_e = np.zeros((max(n_harm, 1), m_max))  # > 0: energy; 0: none; < 0: compute it the slow way
    band_at = np.zeros((max(n_harm, 1), n_rot), dtype=np.int64)
    f_lo = band_lo[0]
    f_hi = band_hi[nb - 1]
    sigma_max = nsh - 1.000001
    for start in range(0, n_steps, _BLOCK_STEPS):
        m = min(_BLOCK_STEPS, n_steps - start)
        rf = rpm_flat[start * n_rot:(start + m) * n_rot]
        for p in range(m * n_rot):
            sig[p], gain[p] = _speed_scaling(rf[p], rpm_ref, sigma_max, shift_min, kexp, share)
        if tones_on:
            for k in range(m):
                for r in range(n_rot):
                    cz_p[k * n_rot + r] = cos_zeta[start + k]
            tf = thrust_flat[start * n_rot:(start + m) * n_rot]
            qf = torque_flat[start * n_rot:(start + m) * n_rot]
            for h in range(n_harm):  # _tones_into's sums, one harmonic over the block at a time
                mb = (h + 1) * n_blades
                mp = m * n_rot
                for p in range(mp):
                    cz = cz_p[p]
                    sz_p[p] = math.sqrt(max(0.0, 1.0 - cz * cz))
                    x_p[p] = mb * (rf[p] * (2.0 * math.pi / 60.0)) * r_eff * sz_p[p] / c0
                    term[p] = 1.0
                # J_mB(x): bessel_jn's series with BESSEL_FIXED_TERMS terms, term by term over
                # the block (the loops over points vectorise; an early exit per point would not).
                # Beyond BESSEL_FIXED_X_MAX the sum is not used (marked for the general series).
                for k in range(1, mb + 1):
                    c = 0.5 * tones.INV[k]
                    for p in range(mp):
                        term[p] *= c * x_p[p]
                for p in range(mp):
                    total[p] = term[p]
                for k in range(1, tones.BESSEL_FIXED_TERMS + 1):
                    c = -0.25 * (tones.INV[k] * tones.INV[mb + k])
                    moving = 0  # points of the series whose sum this term may still change
                    for p in range(mp):
                        term[p] *= c * (x_p[p] * x_p[p])
                        total[p] += term[p]
                        moving += (abs(term[p]) > _SUM_FIXED * abs(total[p])) & (x_p[p] <= tones.BESSEL_FIXED_X_MAX)
                    # Past the series' peak (k (mB + k) > x^2 / 4 for every x used) each later term is
                    # smaller still: below 2^-60 of the sum it rounds away, so stopping gives the same bits.
                    if moving == 0 and k * (mb + k) > 0.25 * tones.BESSEL_FIXED_X_MAX ** 2:
                        break
                for p in range(mp):
                    r = rf[p]
                    cz = cz_p[p]
                    omega = r * (2.0 * math.pi / 60.0)
                    e = tones.tone_energy_from_bessel(total[p], mb, omega, tf[p], qf[p], cz, n_blades, r_eff,
                                                      blade_vol, c0, rho0)
                    f = mb * r / 60.0
                    audible = (r > 0.0) & (sz_p[p] > 0.0) & (f >= f_lo) & (f < f_hi)
                    tone_e[h, p] = (e if x_p[p] <= tones.BESSEL_FIXED_X_MAX else -1.0) if audible else 0.0
        for k in range(m):
            i = start + k
            j, u = _zeta_node(cos_zeta[i], zstep, nz)  # the nadir: one angle for every rotor
            for r in range(n_rot):
                p = k * n_rot + r
                if gain[p] == 0.0:
                    continue
                n, c00, c01, c10, c11 = _corner_weights(sig[p], u, gain[p])
                if keep_rotors:
                    for b in range(nb):
                        per_rotor[i, r, b] = _table_value(table, n, j, b, c00, c01, c10, c11)
                else:
                    for b in range(nb):
                        out[i, b] += _table_value(table, n, j, b, c00, c01, c10, c11)
                if tones_on:
                    for h in range(n_harm):
                        e = tone_e[h, p]
                        if e == 0.0:
                            continue
                        # searchsorted(band_hi, f, side="right"), walked from this tone's band at the
                        # last step: it rarely moves, and the binary search was ~8 % of this kernel
                        f = (h + 1) * n_blades * rpm[i, r] / 60.0
                        b = band_at[h, r]
                        while b > 0 and band_hi[b - 1] > f:
                            b -= 1
                        while b < nb and band_hi[b] <= f:
                            b += 1
                        band_at[h, r] = b
                        if e < 0.0:  # beyond the fixed series' range: the general one
                            e = tones.tone_energy(h + 1, n_blades, rpm[i, r] * (2.0 * math.pi / 60.0), thrust[i, r],
                                                  torque[i, r], cos_zeta[i], r_eff, blade_vol, c0, rho0)
                        if keep_rotors:
                            per_rotor[i, r, b] += e
                        else:
                            out[i, b] += e
                if keep_rotors:
                    for b in range(nb):
                        out[i, b] += per_rotor[i, r, b]


def source_energy(rotor_rpm, quaternion_wxyz, model: EmissionModel, rotor_thrust_N=None, rotor_torque_Nm=None,
                  per_rotor: bool = False):
    """Band energies (re 1 pW) of the vehicle toward the nadir: (N, n_bands), and (N, n_rotors,
    n_bands) per rotor when asked (else None)."""
    rpm = np.ascontiguousarray(rotor_rpm, dtype=float)
    n, nr = rpm.shape
    with_tones = rotor_thrust_N is not None and rotor_torque_Nm is not None
    thrust = np.ascontiguousarray(rotor_thrust_N, dtype=float) if with_tones else np.zeros_like(rpm)
    torque = np.ascontiguousarray(rotor_torque_Nm, dtype=float) if with_tones else np.zeros_like(rpm)
    cz = np.cos(nadir_zeta(quaternion_wxyz))
    out = np.zeros((n, model.bands.n))
    rot = np.zeros((n, nr, model.bands.n)) if per_rotor else np.zeros((1, 1, 1))
    _source_kernel(cz, rpm, thrust, torque, with_tones, out, rot, per_rotor, *model.params())
    return out, (rot if per_rotor else None)


def source_spectra(rotor_rpm, quaternion_wxyz, model: EmissionModel, rotor_thrust_N=None, rotor_torque_Nm=None,
                   per_rotor: bool = False):
    """Per-step sound power spectra of the vehicle toward the ground point below, dB re 1 pW.

    rotor_rpm (N, n_rotors) rpm; quaternion_wxyz (N, 4) body FRD -> NED; rotor_thrust_N,
    rotor_torque_Nm (N, n_rotors) drive the BPF tones (omitted: no tones). Returns (N, n_bands),
    or ((N, n_bands), (N, n_rotors, n_bands)) with per_rotor=True. Every rotor is evaluated
    at its own speed; the rotors are power-summed.
    """
    total, rot = source_energy(rotor_rpm, quaternion_wxyz, model, rotor_thrust_N, rotor_torque_Nm, per_rotor)
    if per_rotor:
        return _dB(total), _dB(rot)
    return _dB(total)


def _dB(energy: np.ndarray) -> np.ndarray:
    """bands.to_dB(energy, DB_FLOOR), in place (the energies are ours), in a vectorised numba loop
    (numpy's log10 is ~10x slower, and a second flight-sized array costs its page faults)."""
    flat = energy.reshape(-1)
    energy_to_dB_inplace(flat, 10.0 ** (DB_FLOOR / 10.0))
    return energy
