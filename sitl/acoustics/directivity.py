"""Directivity emission model: the microphones' mean spectra joined across angle, plus a
rotor-speed residual. numpy only; ships as .npz like the DNN and the polynomial.

Per manoeuvre g and band b the vehicle's level toward radiation angle zeta is

  L_g,b(zeta, RPM1..4) = D_g,b(zeta) + B_g,b . (RPM - RPM_mean_g) / 100 rpm

- D_g,b: a Gaussian-process (kriging) interpolant through the microphones' mean levels M_j,b
  (the per-(manoeuvre, microphone) mean spectrum): a constant (generalised least-squares)
  mean plus a smooth correlated part, correlation exp(-(dzeta/ell)^2 / 2), and a
  microphone-own part of variance share nu that is not correlated between angles (the
  repeatable scatter of one microphone position: its ground reflection, its installation).
  Each mean carries its own sampling variance (within-window variance / its row count), so
  a mean from few windows is trusted less. At a microphone's angle D returns (nearly) that
  microphone's mean, so at the measured angles the model is the mean-spectrum table; between
  microphones D follows the smooth part, and far from every microphone it relaxes to the
  constant mean rather than extrapolating a trend.
- Assumption, the symmetry the paper's public code exploits by training on rows mirrored to
  2 pi - zeta: the rotor system radiates axisymmetrically about the vehicle's vertical axis,
  L(-zeta) = L(zeta). It is built into the correlation (an even function of zeta: the mean of
  the correlations to zeta' and to -zeta', normalised), so the slope at the nadir is zero
  and the nadir is interpolated between mirrored microphones, not extrapolated.
- B_g,b: ridge regression of the residual on the four rotor speeds (within the campaign's
  ~1 % speed range it picks up thrust-distribution effects; the flight model runs at the
  reference speeds, where the term is zero, and scales with rpm by similarity, emission.py).
ell, nu and the ridge weight are chosen by inner cross-validation on the training rows only
(fit_directivity).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sitl.acoustics.dataset import REFERENCE_MANOEUVRE, MeasurementSet
from sitl.acoustics.model_file import meta_and_bias, read_model_file, write_model_file
from sitl.errors import ConfigError

KIND = "m300_directivity"
RPM_UNIT = 100.0
SAME_ANGLE_RAD = 1e-6
LENGTHS_RAD = tuple(float(v) for v in np.round(np.geomspace(0.05, 0.8, 13), 4))  # 0.05 .. 0.8 rad, x1.26
OWN_SHARES = (0.0, 0.025, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5)
RIDGE = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0)
INNER_FOLDS = 5


def even_correlation(a, b, length_rad: float) -> np.ndarray:
    """(len(a), len(b)) correlation of an axisymmetric field, L(-zeta) = L(zeta)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)

    def raw(x, y):
        return 0.5 * (np.exp(-0.5 * ((x[:, None] - y[None, :]) / length_rad) ** 2)
                      + np.exp(-0.5 * ((x[:, None] + y[None, :]) / length_rad) ** 2))

    return raw(a, b) / np.sqrt(np.diag(raw(a, a))[:, None] * np.diag(raw(b, b))[None, :])


@dataclass(frozen=True)
class Directivity:
    """One manoeuvre's fitted interpolant: angles (J,) rad, mean (63,) dB, smooth and
    own weights (J, 63) dB, ridge coefficients (4, 63) dB per 100 rpm about rpm_mean (4,)."""

    angles_rad: np.ndarray
    mean_dB: np.ndarray
    smooth_w: np.ndarray
    own_w: np.ndarray
    ridge_coef: np.ndarray
    rpm_mean: np.ndarray
    length_rad: float

    def levels(self, zeta_rad, rpm=None, at_microphones: bool = True) -> np.ndarray:
        z = np.atleast_1d(np.asarray(zeta_rad, dtype=float))
        out = self.mean_dB + even_correlation(z, self.angles_rad, self.length_rad) @ self.smooth_w
        if at_microphones:
            out = out + (np.abs(z[:, None] - self.angles_rad[None, :]) < SAME_ANGLE_RAD) @ self.own_w
        if rpm is not None:
            out = out + ((np.asarray(rpm, dtype=float).reshape(-1, 4) - self.rpm_mean) / RPM_UNIT) @ self.ridge_coef
        return out


@dataclass(frozen=True)
class DirectivityModel:
    """Per-manoeuvre directivities; reference_rpm (4,) is the reference (hover) rows' mean speed."""

    # The last four fields are those every surrogate carries (as DnnModel and PolyModel do; deliberate
    # same-shape declarations, written and read by model_file).
    groups: dict
    length_rad: float
    own_share: float
    ridge: float
    reference_rpm: np.ndarray
    zeta_range_rad: np.ndarray
    meta: dict = field(default_factory=dict)
    energy_bias_dB: np.ndarray = field(default_factory=lambda: np.zeros(63))

    kind = "directivity"

    def _group(self, name: str) -> Directivity:
        if name not in self.groups:
            raise ConfigError(f"directivity model: manoeuvre {name!r} not in its training data "
                              f"(has {', '.join(self.groups)})")
        return self.groups[name]

    def levels(self, zeta_rad, rpm, manoeuvre=None) -> np.ndarray:
        """Vehicle L_w (n, 63) dB for angles (n,) rad, rotor speeds (n, 4) rpm and manoeuvre
        names (n,) (default: the reference manoeuvre)."""
        z = np.atleast_1d(np.asarray(zeta_rad, dtype=float))
        r = np.asarray(rpm, dtype=float).reshape(-1, 4)
        man = np.full(z.shape, REFERENCE_MANOEUVRE) if manoeuvre is None else np.asarray(manoeuvre)
        out = np.empty((z.shape[0], 63))
        for name in np.unique(man):
            sel = man == name
            out[sel] = self._group(str(name)).levels(z[sel], r[sel])
        return out

    def reference_levels(self, zeta_rad, energy_mean: bool = True) -> np.ndarray:
        """L_w (n, 63) of the smooth directivity at the reference condition (hover, reference
        rpm), plus the energy-bias correction. The microphones' own scatter belongs to their
        positions, not to the vehicle, so the flight table leaves it out."""
        lw = self._group(REFERENCE_MANOEUVRE).levels(zeta_rad, None, at_microphones=False)
        return lw + self.energy_bias_dB if energy_mean else lw

    def save(self, path: str | Path) -> Path:
        arrays = {}
        for i, (name, d) in enumerate(self.groups.items()):
            arrays.update({f"g{i}_name": np.array(name), f"g{i}_angles": d.angles_rad, f"g{i}_mean": d.mean_dB,
                           f"g{i}_smooth": d.smooth_w, f"g{i}_own": d.own_w, f"g{i}_ridge": d.ridge_coef,
                           f"g{i}_rpm_mean": d.rpm_mean})
        return write_model_file(path, KIND, self, n_groups=np.array(len(self.groups)),
                                length_rad=np.array(self.length_rad), own_share=np.array(self.own_share),
                                ridge=np.array(self.ridge), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> "DirectivityModel":
        def build(z):
            ell = float(z["length_rad"])
            groups = {str(z[f"g{i}_name"]): Directivity(z[f"g{i}_angles"], z[f"g{i}_mean"], z[f"g{i}_smooth"],
                                                        z[f"g{i}_own"], z[f"g{i}_ridge"], z[f"g{i}_rpm_mean"], ell)
                      for i in range(int(z["n_groups"]))}
            return cls(groups, ell, float(z["own_share"]), float(z["ridge"]), z["reference_rpm"],
                       z["zeta_range_rad"], *meta_and_bias(z))

        return read_model_file(path, KIND, "an acoustic directivity model", build)


def _mic_means(ms: MeasurementSet):
    """angles (J,), means (J, 63) dB, sampling variances of the means (J, 63) dB^2, and the
    across-microphone variance of the means (63,) dB^2 of one manoeuvre's rows."""
    keys = np.unique(ms.mic)
    angles = np.array([ms.zeta_rad[ms.mic == k].mean() for k in keys])
    means = np.stack([ms.levels_dB[ms.mic == k].mean(axis=0) for k in keys])
    counts = np.array([(ms.mic == k).sum() for k in keys], dtype=float)
    resid = ms.levels_dB - means[np.searchsorted(keys, ms.mic)]
    dof = len(ms) - len(keys)
    within = (resid**2).sum(axis=0) / dof if dof > 0 else np.zeros(63)
    signal = means.var(axis=0, ddof=1) if len(keys) > 1 else np.ones(63)
    return angles, means, within[None, :] / counts[:, None], np.maximum(signal, 1e-6)


def _covariances(angles, sampling, signal, length_rad, own_share):
    """Per band (63, J, J): signal x ((1 - nu) correlation + nu I) + the means' sampling variance."""
    corr = (1.0 - own_share) * even_correlation(angles, angles, length_rad) + own_share * np.eye(len(angles))
    k = signal[:, None, None] * (corr + 1e-9 * np.eye(len(angles)))
    return k + np.einsum("jb,jk->bjk", sampling, np.eye(len(angles)))


def _gls(k, means):
    """GLS constant mean (63,) and K^-1 (y - mean) (63, J) per band."""
    one = np.ones(means.shape[0])
    ki_y = np.linalg.solve(k, means.T[:, :, None])[:, :, 0]
    ki_1 = np.linalg.solve(k, np.broadcast_to(one, means.T.shape)[:, :, None])[:, :, 0]
    mean = ki_y.sum(axis=1) / ki_1.sum(axis=1)
    return mean, ki_y - mean[:, None] * ki_1, ki_1


def _interpolant(ms: MeasurementSet, length_rad: float, own_share: float) -> Directivity:
    """D of one manoeuvre's rows (ridge term zero)."""
    angles, means, sampling, signal = _mic_means(ms)
    mean, alpha, _ = _gls(_covariances(angles, sampling, signal, length_rad, own_share), means)
    smooth_w = (signal[:, None] * (1.0 - own_share) * alpha).T
    own_w = (signal[:, None] * own_share * alpha).T
    return Directivity(angles, mean, smooth_w, own_w, np.zeros((4, 63)), ms.rpm.mean(axis=0), length_rad)


def _with_ridge(d: Directivity, ms: MeasurementSet, ridge: float) -> Directivity:
    x = (ms.rpm - d.rpm_mean) / RPM_UNIT
    r = ms.levels_dB - d.levels(ms.zeta_rad)
    coef = np.linalg.solve(x.T @ x + ridge * len(ms) * np.eye(4), x.T @ r)
    return Directivity(d.angles_rad, d.mean_dB, d.smooth_w, d.own_w, coef, d.rpm_mean, d.length_rad)


def _by_manoeuvre(ms: MeasurementSet):
    for name in np.unique(ms.manoeuvre):
        yield str(name), ms.subset(np.flatnonzero(ms.manoeuvre == name))


def _choose_interpolation(ms: MeasurementSet) -> tuple[float, float]:
    """(ell, nu) of the largest restricted (REML) log marginal likelihood of the
    microphones' means, summed over bands and manoeuvres (type-II maximum likelihood)."""
    stats = [_mic_means(g) for _, g in _by_manoeuvre(ms)]
    best, best_ll = (LENGTHS_RAD[1], OWN_SHARES[0]), -np.inf
    for ell in LENGTHS_RAD:
        for nu in OWN_SHARES:
            ll = 0.0
            for angles, means, sampling, signal in stats:
                if len(angles) < 2:
                    continue
                k = _covariances(angles, sampling, signal, ell, nu)
                mean, alpha, ki_1 = _gls(k, means)
                ll += float(-0.5 * np.einsum("bj,bj->", alpha, means.T - mean[:, None]) - 0.5 * np.linalg.slogdet(k)[1].sum()
                            - 0.5 * np.log(ki_1.sum(axis=1)).sum())
            if ll > best_ll + 1e-9:
                best, best_ll = (ell, nu), ll
    return best


def _choose_ridge(ms: MeasurementSet, ell: float, nu: float, seed: int) -> float:
    """Ridge weight minimising the error on held-out flight windows (inner window-grouped folds)."""
    windows = np.unique(ms.window)
    k = min(INNER_FOLDS, len(windows))
    if k < 2:
        return RIDGE[-1]
    parts = np.array_split(np.random.default_rng(seed).permutation(windows), k)
    err = np.zeros(len(RIDGE))
    for part in parts:
        test = np.isin(ms.window, part)
        for name, g in _by_manoeuvre(ms.subset(np.flatnonzero(~test))):
            held = ms.subset(np.flatnonzero(test & (ms.manoeuvre == name)))
            if not len(held):
                continue
            d0 = _interpolant(g, ell, nu)
            for i, lam in enumerate(RIDGE):
                err[i] += np.sum((held.levels_dB - _with_ridge(d0, g, lam).levels(held.zeta_rad, held.rpm)) ** 2)
    return RIDGE[int(np.argmin(err))]


def fit_directivity(ms: MeasurementSet, seed: int = 0, meta: dict | None = None) -> DirectivityModel:
    """Fit on every row of ms, its hyperparameters chosen by inner cross-validation on them."""
    ell, nu = _choose_interpolation(ms)
    lam = _choose_ridge(ms, ell, nu, seed)
    groups = {name: _with_ridge(_interpolant(g, ell, nu), g, lam) for name, g in _by_manoeuvre(ms)}
    ref = ms.rpm[ms.is_reference].mean(axis=0)
    return DirectivityModel(groups, ell, nu, lam, ref, np.array([ms.zeta_rad.min(), ms.zeta_rad.max()]),
                            dict(meta or {}))
