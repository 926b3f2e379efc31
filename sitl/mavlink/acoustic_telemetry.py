"""The source sound power telemetry: the acoustic model applied to the last second of flight.

``make_acoustic_fn(sim)`` returns ``fn(rows) -> (swl_dB, centres_Hz, band_levels_dB)`` for
:class:`~sitl.mavlink.telemetry.TelemetryService`: the per-step source spectra of
:func:`sitl.acoustics.source_spectra` (toward the ground point below, dB re 1 pW, with the
rotors' BPF tones), energy-averaged over the rows given, and their power sum. The same model
and configuration as ``sitl.simulate``'s acoustics (``configs/acoustics.yaml``), so the
telemetry agrees with the record's ``source_swl_*`` arrays of an in-process flight.
"""
from __future__ import annotations

import numpy as np


def make_acoustic_fn(sim):
    """The SWL function for ``sim``'s rotors, or None when the acoustic model is not available."""
    try:
        from sitl.acoustics import emission_model_for, load_config, source_spectra
        from sitl.acoustics.geometry import rotor_geometry

        config = load_config()
    except Exception:  # noqa: BLE001 - no acoustics: the SWL messages are simply not sent
        return None

    def fn(rows: dict):
        model = emission_model_for(config, rotor_geometry(sim.meta()))
        levels = source_spectra(rows["rotor_rpm"], rows["quaternion_wxyz"], model, rows["rotor_thrust_N"],
                                rows["rotor_torque_Nm"])
        ok = np.isfinite(levels).all(axis=1)
        if not ok.any():
            return None
        band = 10.0 * np.log10(np.mean(10.0 ** (levels[ok] / 10.0), axis=0))
        swl = 10.0 * np.log10(np.sum(10.0 ** (band / 10.0)))
        return float(swl), np.asarray(model.bands.centres_Hz, dtype=float), band

    return fn
