"""Acoustic model: rotor emission, propagation to ground receivers, flight noise metrics.

Public API (imported lazily, so `import sitl.acoustics` stays light):

- analyse_flight(t_s, position_ned_m, quaternion_wxyz, rotor_rpm, rotor_thrust_N, rotor_torque_Nm, *,
  geometry, config=None, grid=None, maps=True) -> AcousticResult
- FlightAcoustics(model, grid, config, maps=True): .add(chunk arrays...), .result() (streaming)
- source_spectra(rotor_rpm, quaternion_wxyz, model, rotor_thrust_N=None, rotor_torque_Nm=None) -> (N, n_bands) dB
- summary_fields(result) -> {avg_swl_dB, max_swl_dB, avg_spl_receivers_dB, max_laeq_dB}
- record_arrays(result) -> {source_swl_bands_dB (N, B), source_swl_dB (N,), source_swl_dBA (N,)}
- noise_cost_term(swl_dB, step_s, frame_swl_dB, p=12) -> NoiseCost
- receiver_objectives(record, config=None, *, geometry=None, model=None, result=None) -> {lamax_max_dBA,
  sel_energy_mean_dBA, exposed_area_m2, loudness_n5_sone, sharpness_acum}
- emission_model_for(config, geometry) -> EmissionModel;  load_config(path=None) -> AcousticsConfig
- RotorGeometry, ReceiverGrid, AcousticResult, BandSet

Modules: bands (band sets, A-weighting), atmosphere (ISO 9613-1), dataset (measurement CSV),
directivity / dnn / poly (the three surrogates, numpy), train_dnn / training (the train command; torch only
there), tones (BPF harmonics), emission (per-rotor spectra), geometry (radiation angle),
propagation, grid, ground_map (receiver kernel), noise_cost, flight (entry points), receivers (receiver
noise objectives), config, cli.
"""
from __future__ import annotations

_EXPORTS = {
    "analyse_flight": "sitl.acoustics.flight",
    "FlightAcoustics": "sitl.acoustics.flight",
    "AcousticResult": "sitl.acoustics.flight",
    "summary_fields": "sitl.acoustics.flight",
    "record_arrays": "sitl.acoustics.flight",
    "emission_model_for": "sitl.acoustics.flight",
    "source_spectra": "sitl.acoustics.emission",
    "noise_cost_term": "sitl.acoustics.noise_cost",
    "receiver_objectives": "sitl.acoustics.receivers",
    "load_config": "sitl.acoustics.config",
    "AcousticsConfig": "sitl.acoustics.config",
    "RotorGeometry": "sitl.acoustics.geometry",
    "ReceiverGrid": "sitl.acoustics.grid",
    "BandSet": "sitl.acoustics.bands",
}

__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'sitl.acoustics' has no attribute {name!r}")
