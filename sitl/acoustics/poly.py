"""Wunderli-style emission regression: L_w(f) = L_ref(f) + P_f(dzeta, dOmega) + g(f) C_proc.

Following Wunderli et al. (2023) as the paper uses it (Acoustic Model): the band levels
are the reference-condition spectrum L_ref (hover, zeta = 0) plus, per band, a polynomial
in the deviations of the radiation angle dzeta (rad) and of the rotor speed dOmega
(mean of delta_RPM1..4, in units of 100 rpm) from that reference, plus the manoeuvre
term C_proc (dB). Terms: dzeta^1..dzeta^d (d = degree, 2 in the paper), dOmega,
dOmega^2, dzeta*dOmega and C_proc; L_ref(f) is the fitted constant, the model's level at
the reference. C_proc enters with a fitted per-band coefficient g(f): its tabulated value
only labels the manoeuvre, so no information from held-out rows leaks through it.
Fitted by linear least squares (the paper used L-BFGS-B on the same MSE; the minimiser
is the same).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sitl.acoustics.dataset import MeasurementSet
from sitl.acoustics.model_file import meta_and_bias, read_model_file, write_model_file

KIND = "m300_poly"
RPM_UNIT = 100.0


def design(dzeta, domega_100rpm, c_proc, degree: int) -> np.ndarray:
    dz = np.asarray(dzeta, dtype=float)
    do = np.asarray(domega_100rpm, dtype=float)
    cols = [dz**p for p in range(1, degree + 1)] + [do, do**2, dz * do, np.asarray(c_proc, dtype=float)]
    return np.stack(cols, axis=1)


@dataclass(frozen=True)
class PolyModel:
    """Fitted coefficients (n_terms, 63), reference spectrum L_ref (63,) dB, reference
    rotor speeds (4,) rpm and reference angle zeta_ref (rad)."""

    coef: np.ndarray
    l_ref: np.ndarray
    degree: int
    reference_rpm: np.ndarray
    zeta_ref_rad: float
    zeta_range_rad: np.ndarray
    meta: dict = field(default_factory=dict)
    energy_bias_dB: np.ndarray = field(default_factory=lambda: np.zeros(63))

    kind = "poly"

    def levels(self, zeta_rad, rpm, c_proc=0.0) -> np.ndarray:
        z = np.asarray(zeta_rad, dtype=float)
        domega = (np.asarray(rpm, dtype=float).reshape(-1, 4) - self.reference_rpm).mean(axis=1) / RPM_UNIT
        x = design(z - self.zeta_ref_rad, domega, np.broadcast_to(c_proc, z.shape), self.degree)
        return self.l_ref + x @ self.coef

    def reference_levels(self, zeta_rad, energy_mean: bool = True) -> np.ndarray:
        """L_w (n, 63) at the reference condition, plus the energy-bias correction."""
        z = np.asarray(zeta_rad, dtype=float)
        lw = self.levels(z, np.broadcast_to(self.reference_rpm, (z.shape[0], 4)))
        return lw + self.energy_bias_dB if energy_mean else lw

    def save(self, path: str | Path) -> Path:
        return write_model_file(path, KIND, self, coef=self.coef, l_ref=self.l_ref, degree=np.array(self.degree),
                                zeta_ref_rad=np.array(self.zeta_ref_rad))

    @classmethod
    def load(cls, path: str | Path) -> "PolyModel":
        def build(z):
            return cls(z["coef"], z["l_ref"], int(z["degree"]), z["reference_rpm"], float(z["zeta_ref_rad"]),
                       z["zeta_range_rad"], *meta_and_bias(z))

        return read_model_file(path, KIND, "an acoustic polynomial", build)


def fit_poly(ms: MeasurementSet, degree: int = 2, meta: dict | None = None) -> PolyModel:
    """Least-squares fit on every row of ms; L_ref is the fitted level at the reference
    (hover, dzeta = dOmega = 0), i.e. the regression's constant term (an extrapolation when
    no row sits at the reference angle, as when that microphone is left out)."""
    zeta_ref = float(np.median(ms.zeta_rad - ms.delta_zeta))
    reference_rpm = np.mean(ms.rpm - ms.delta_rpm, axis=0)
    x = design(ms.delta_zeta, ms.delta_rpm.mean(axis=1) / RPM_UNIT, ms.c_proc, degree)
    x = np.concatenate([np.ones((x.shape[0], 1)), x], axis=1)
    coef = np.linalg.lstsq(x, ms.levels_dB, rcond=None)[0]
    zr = np.array([ms.zeta_rad.min(), ms.zeta_rad.max()])
    return PolyModel(coef[1:], coef[0], degree, reference_rpm, zeta_ref, zr, dict(meta or {}))
