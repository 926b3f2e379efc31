"""The paper's acoustic DNN, evaluated in numpy from its shipped .npz (no torch).

Architecture (paper, Acoustic Model and its Table "Wunderli vs DNN"): inputs
(zeta, RPM1..RPM4 / 2500) -> 13 -> 40 -> 63, LeakyReLU between layers, outputs the 63
band sound power levels L_w (dB) of the whole vehicle in the direction zeta. Inputs and
outputs are standardised with the training rows' mean and standard deviation, which the
.npz carries with the weights.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sitl.acoustics.model_file import meta_and_bias, read_model_file, write_model_file

RPM_NORM = 2500.0  # paper appendix: "rotor speed normalized to a reference of 2500 RPM"
KIND = "m300_dnn"


@dataclass(frozen=True)
class DnnModel:
    """Weights and normalisation of a trained network.

    weights[i] has shape (n_in, n_out) and biases[i] (n_out,). reference_rpm (4,) is the
    mean rotor speed of the training data's hover rows: the condition at which the flight
    model evaluates the network (see emission.py). zeta_range_rad is the span of zeta seen
    in training.
    """

    weights: tuple
    biases: tuple
    x_mean: np.ndarray
    x_std: np.ndarray
    y_mean: np.ndarray
    y_std: np.ndarray
    negative_slope: float
    reference_rpm: np.ndarray
    zeta_range_rad: np.ndarray
    meta: dict = field(default_factory=dict)
    energy_bias_dB: np.ndarray = field(default_factory=lambda: np.zeros(63))

    kind = "dnn"

    def predict_features(self, x: np.ndarray) -> np.ndarray:
        h = (np.asarray(x, dtype=float) - self.x_mean) / self.x_std
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = h @ w + b
            if i < last:
                h = np.where(h > 0.0, h, self.negative_slope * h)
        return h * self.y_std + self.y_mean

    def levels(self, zeta_rad, rpm) -> np.ndarray:
        """Vehicle L_w (n, 63) dB for radiation angles zeta (n,) rad and rotor speeds (n, 4) rpm."""
        return self.predict_features(features(zeta_rad, rpm))

    def reference_levels(self, zeta_rad, energy_mean: bool = True) -> np.ndarray:
        """L_w (n, 63) at the reference (hover) rotor speeds; with energy_mean, plus the
        energy-bias correction (see training.energy_bias_dB)."""
        z = np.asarray(zeta_rad, dtype=float)
        lw = self.levels(z, np.broadcast_to(self.reference_rpm, (z.shape[0], 4)))
        return lw + self.energy_bias_dB if energy_mean else lw

    def save(self, path: str | Path) -> Path:
        arrays = {f"W{i}": w for i, w in enumerate(self.weights)}
        arrays.update({f"b{i}": b for i, b in enumerate(self.biases)})
        return write_model_file(path, KIND, self, n_layers=np.array(len(self.weights)), x_mean=self.x_mean,
                                x_std=self.x_std, y_mean=self.y_mean, y_std=self.y_std,
                                negative_slope=np.array(self.negative_slope), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> "DnnModel":
        def build(z):
            n = int(z["n_layers"])
            return cls(tuple(z[f"W{i}"] for i in range(n)), tuple(z[f"b{i}"] for i in range(n)),
                       z["x_mean"], z["x_std"], z["y_mean"], z["y_std"], float(z["negative_slope"]),
                       z["reference_rpm"], z["zeta_range_rad"], *meta_and_bias(z))

        return read_model_file(path, KIND, "the acoustic DNN's weights", build)


def features(zeta_rad, rpm) -> np.ndarray:
    """Network inputs (n, 5): zeta in rad and the four rotor speeds over 2500 rpm."""
    z = np.asarray(zeta_rad, dtype=float).reshape(-1, 1)
    r = np.asarray(rpm, dtype=float).reshape(-1, 4) / RPM_NORM
    return np.concatenate([z, r], axis=1)
