"""Load and validate a noise-measurement table (the M300 campaign format).

One row per (manoeuvre, microphone, time window): 63 sound power levels Lws[dB] in the
1/12-octave bands freqs[Hz] (quoted lists), the radiation angle zeta[rad], the four rotor
speeds RPM1..RPM4 and the Wunderli-regression columns delta_zeta, delta_RPM1..4, C_proc.

Radiation angle (worked out from the data): zeta is the polar angle between the downward
vertical through the hovering vehicle and the direction to the microphone, in rad -
0 directly below, pi/2 in the rotor plane. The campaign's seven microphones sit at
zeta = 0, 0.321, 0.590, 0.785, 1.250, 1.571 and 1.574 rad (tan zeta ~ 0, 1/3, 2/3, 1, 3,
inf: ground microphones at 0, h/3, 2h/3, h and 3h from the point below a hover at height
h, plus two in the rotor plane); delta_zeta = zeta (reference angle 0). Every microphone
sees the same 15 flight windows per manoeuvre (X_e/Y_e/Z_e, velocities and RPMs repeat
across microphones), so those columns describe the vehicle, not the microphone.

Every problem is one ConfigError naming the file, the column and, for a bad value, the
data row (1-based) and its line in the file.

Two groupings define the held-out protocols of `sitl acoustics train`: a microphone is a
distinct radiation angle (labelled with its mic_num when the file has that column), and a
flight window is the set of rows sharing the vehicle columns (manoeuvre, RPM1..4), i.e.
one time window of the vehicle as every microphone heard it.
"""
from __future__ import annotations

import csv
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sitl.acoustics.bands import MEASURED_K, fine_centres_Hz
from sitl.errors import ConfigError, finite_float

RPM_COLS = ("RPM1", "RPM2", "RPM3", "RPM4")
DELTA_RPM_COLS = ("delta_RPM1", "delta_RPM2", "delta_RPM3", "delta_RPM4")
LIST_COLS = ("freqs[Hz]", "Lws[dB]")
REQUIRED = {
    "dnn": ("manoeuvre_name", "zeta[rad]", *RPM_COLS, *LIST_COLS),
    "directivity": ("manoeuvre_name", "zeta[rad]", *RPM_COLS, *LIST_COLS),
    "poly": ("manoeuvre_name", "zeta[rad]", *RPM_COLS, "delta_zeta", *DELTA_RPM_COLS, "C_proc", *LIST_COLS),
}
N_BANDS = MEASURED_K.shape[0]
REFERENCE_MANOEUVRE = "Hover"


@dataclass(frozen=True)
class MeasurementSet:
    """Validated rows of a measurement CSV (n rows, 63 bands).

    zeta_rad (n,), rpm (n, 4) rpm, levels_dB (n, 63) sound power dB re 1 pW,
    freqs_Hz (63,), manoeuvre (n,) str. delta_zeta (n,), delta_rpm (n, 4) and
    c_proc (n,) dB are NaN when the file lacks them (allowed for the DNN only).
    mic (n,) int and window (n,) int index the microphones (distinct angles, named in
    mic_names) and the flight windows (rows sharing manoeuvre and RPM1..4).
    """

    path: str
    zeta_rad: np.ndarray
    rpm: np.ndarray
    levels_dB: np.ndarray
    freqs_Hz: np.ndarray
    manoeuvre: np.ndarray
    delta_zeta: np.ndarray
    delta_rpm: np.ndarray
    c_proc: np.ndarray
    sha256: str
    mic: np.ndarray
    window: np.ndarray
    mic_names: tuple

    def __len__(self) -> int:
        return int(self.zeta_rad.shape[0])

    @property
    def is_reference(self) -> np.ndarray:
        """Rows flown in the reference procedure (hover)."""
        return self.manoeuvre == REFERENCE_MANOEUVRE

    def subset(self, idx) -> "MeasurementSet":
        idx = np.asarray(idx)
        return MeasurementSet(self.path, self.zeta_rad[idx], self.rpm[idx], self.levels_dB[idx],
                              self.freqs_Hz, self.manoeuvre[idx], self.delta_zeta[idx],
                              self.delta_rpm[idx], self.c_proc[idx], self.sha256, self.mic[idx],
                              self.window[idx], self.mic_names)


def _float(path, row, line, col, text) -> float:
    return finite_float(text, f"{path}: row {row} (line {line}): column '{col}'")


def _band_list(path, row, line, col, text, freqs) -> np.ndarray:
    try:
        vals = json.loads(text.replace("nan", "NaN").replace("NAN", "NaN"))
        arr = np.asarray(vals, dtype=float)
    except (ValueError, TypeError):
        raise ConfigError(f"{path}: row {row} (line {line}): column '{col}' is not a list of numbers") from None
    if arr.ndim != 1 or arr.shape[0] != N_BANDS:
        got = arr.shape[0] if arr.ndim == 1 else "a non-flat list of"
        raise ConfigError(f"{path}: row {row} (line {line}): column '{col}' has {got} bands, expected {N_BANDS} "
                          f"(1/12-octave, 315 Hz - 11.3 kHz)")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        b = int(bad[0])
        where = f" ({freqs[b]:.0f} Hz)" if freqs is not None else ""
        raise ConfigError(f"{path}: row {row} (line {line}): column '{col}' band {b + 1}{where} is "
                          f"{arr[b]!r} (must be finite)")
    return arr


def load_measurements(path: str | Path, model: str = "dnn") -> MeasurementSet:
    """Read and check a measurement CSV for training the given model ("dnn" or "poly")."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read measurement file ({exc.strerror or exc})") from None
    text = raw.decode("utf-8-sig", errors="replace")
    reader = csv.DictReader(text.splitlines())
    header = reader.fieldnames or []
    for col in REQUIRED[model]:
        if col not in header:
            raise ConfigError(f"{path}: missing column '{col}' (needed by the {model} model)")
    has_poly = all(c in header for c in REQUIRED["poly"])
    expected_f = fine_centres_Hz(MEASURED_K)

    zeta, rpm, lev, man, dz, drpm, cp, mic_num = [], [], [], [], [], [], [], []
    for i, rec in enumerate(reader, start=1):
        line = reader.line_num
        if None in rec or any(rec.get(c) is None for c in REQUIRED[model]):
            raise ConfigError(f"{path}: row {i} (line {line}): wrong number of fields")
        f = _band_list(path, i, line, "freqs[Hz]", rec["freqs[Hz]"], None)
        if np.max(np.abs(f / expected_f - 1.0)) > 1e-3:
            b = int(np.argmax(np.abs(f / expected_f - 1.0)))
            raise ConfigError(f"{path}: row {i} (line {line}): column 'freqs[Hz]' band {b + 1} is {f[b]:.1f} Hz, "
                              f"expected {expected_f[b]:.1f} Hz (500*2^(k/12) grid)")
        lev.append(_band_list(path, i, line, "Lws[dB]", rec["Lws[dB]"], expected_f))
        zeta.append(_float(path, i, line, "zeta[rad]", rec["zeta[rad]"]))
        rpm.append([_float(path, i, line, c, rec[c]) for c in RPM_COLS])
        name = (rec["manoeuvre_name"] or "").strip()
        if not name:
            raise ConfigError(f"{path}: row {i} (line {line}): column 'manoeuvre_name' is empty")
        man.append(name)
        mic_num.append((rec.get("mic_num") or "").strip())
        if has_poly:
            dz.append(_float(path, i, line, "delta_zeta", rec["delta_zeta"]))
            drpm.append([_float(path, i, line, c, rec[c]) for c in DELTA_RPM_COLS])
            cp.append(_float(path, i, line, "C_proc", rec["C_proc"]))
        else:
            dz.append(np.nan)
            drpm.append([np.nan] * 4)
            cp.append(np.nan)
        if not 0.0 <= zeta[-1] <= math.pi:
            raise ConfigError(f"{path}: row {i} (line {line}): column 'zeta[rad]' = {zeta[-1]} outside [0, pi]")
        if min(rpm[-1]) <= 0.0:
            raise ConfigError(f"{path}: row {i} (line {line}): rotor speeds must be positive rpm")
    if not lev:
        raise ConfigError(f"{path}: no data rows")
    zeta, rpm, man = np.array(zeta), np.array(rpm), np.array(man)
    angles, mic = np.unique(np.round(zeta, 6), return_inverse=True)
    names = tuple(f"{mic_num[int(np.flatnonzero(mic == k)[0])] or 'mic'} (zeta {a:.3f} rad)"
                  for k, a in enumerate(angles))
    _, window = np.unique(np.c_[np.unique(man, return_inverse=True)[1], rpm], axis=0, return_inverse=True)
    ms = MeasurementSet(str(path), zeta, rpm, np.array(lev), expected_f, man, np.array(dz), np.array(drpm),
                        np.array(cp), hashlib.sha256(raw).hexdigest(), mic.reshape(-1), window.reshape(-1),
                        names)
    if not ms.is_reference.any():
        raise ConfigError(f"{path}: column 'manoeuvre_name' has no '{REFERENCE_MANOEUVRE}' rows "
                          f"(the reference condition of both models)")
    return ms
