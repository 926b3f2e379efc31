"""One reader for the emission surrogates' .npz files (directivity, DNN, polynomial)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sitl.errors import ConfigError


def read_model_file(path: str | Path, kind: str, what: str, build):
    """build(z) from the open archive z, whose 'kind' must be kind; every problem is one
    ConfigError naming the file and what it should hold (what: e.g. "acoustic DNN weights")."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["kind"]) != kind:
                raise ConfigError(f"{path}: holds {z['kind']!s}, not {what}")
            return build(z)
    except (OSError, KeyError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot load {what} ({exc})") from None


def meta_and_bias(z) -> tuple[dict, np.ndarray]:
    """The metadata dict and the energy-bias correction (63,) dB (zero in files older than it)."""
    return json.loads(str(z["meta"])), (z["energy_bias_dB"] if "energy_bias_dB" in z.files else np.zeros(63))


def write_model_file(path: str | Path, kind: str, model, **arrays) -> Path:
    """Save arrays with the fields every surrogate carries (kind, reference_rpm, zeta_range_rad,
    energy_bias_dB, meta as JSON)."""
    path = Path(path)
    np.savez_compressed(path, kind=np.array(kind), reference_rpm=model.reference_rpm,
                        zeta_range_rad=model.zeta_range_rad, energy_bias_dB=model.energy_bias_dB,
                        meta=np.array(json.dumps(model.meta)), **arrays)
    return path
