"""Emission: the -6 dB rule, rpm similarity, directivity vs the data, BPF tones."""
import math

import numpy as np
import pytest

from sitl.acoustics.bands import BandSet, fine_centres_Hz, MEASURED_K, power_sum_dB, to_energy
from sitl.acoustics.dataset import load_measurements
from sitl.acoustics.emission import ROTOR_SHARE, build_emission_model, load_spectrum_model, source_energy, source_spectra
from sitl.acoustics.geometry import RotorGeometry, nadir_zeta
from sitl.acoustics.tones import bessel_jn, tone_energy

GEO = RotorGeometry.quad("plus", 0.32)


@pytest.fixture(scope="module", params=["dnn", "poly"])
def spec(request):
    return load_spectrum_model(request.param)


@pytest.fixture(scope="module")
def measured_model(spec):
    return build_emission_model(spec, bands=BandSet.measured(), geometry=GEO)


@pytest.fixture(scope="module")
def third_model():
    return build_emission_model(load_spectrum_model("dnn"), bands=BandSet.third_octave(), geometry=GEO)


def test_one_rotor_is_the_vehicle_minus_6_dB(spec, measured_model):
    # GIVEN the vehicle's reference spectrum at three angles
    z = np.array([0.0, 0.6, 1.3])
    vehicle = spec.reference_levels(z)
    # WHEN one rotor is evaluated at the reference speed
    rotor = measured_model.rotor_spectrum_dB(z, measured_model.rpm_ref)
    # THEN it is the vehicle less 10 log10(4) = 6.02 dB in every band, and four such rotors
    # power-sum back to the vehicle
    assert ROTOR_SHARE == 0.25
    # (to the 0.5-deg angle tabulation: < 0.05 dB)
    assert np.allclose(rotor, vehicle - 10 * math.log10(4), atol=0.05)
    assert np.allclose(power_sum_dB(np.stack([rotor] * 4), axis=0), vehicle, atol=0.05)


def test_louder_at_higher_rpm(third_model):
    rpm = np.array([1000.0, 1400.0, 1700.0, 2000.0, 2400.0, 2800.0, 3000.0])
    for z in (0.0, 0.8, 1.5):
        lw = power_sum_dB(third_model.rotor_spectrum_dB(np.full(rpm.shape, z), rpm))
        assert np.all(np.diff(lw) > 0), lw
        # sound power follows rpm^(K/10), K = 50, up to the band edges
        slope = np.polyfit(np.log10(rpm), lw, 1)[0]
        assert slope == pytest.approx(third_model.rpm_exponent, abs=3.0)


def test_spectrum_moves_up_with_rpm(third_model):
    f = third_model.bands.centres_Hz
    centroid = []
    for rpm in (1200.0, 1800.0, 2700.0):
        e = to_energy(third_model.rotor_spectrum_dB(np.array([0.5]), rpm))[0]
        centroid.append(np.sum(e * np.log(f)) / e.sum())
    assert np.all(np.diff(centroid) > 0)
    # frequencies scale with the speed: 1.5x rpm moves the centroid by ~log(1.5)
    assert centroid[1] - centroid[0] == pytest.approx(math.log(1.5), abs=0.15)


def test_directivity_follows_the_data(spec, shared_data):
    # GIVEN the campaign's hover rows (broadband sound power per microphone angle)
    ms = load_measurements(shared_data / "acoustics" / "m300_noise_measurements.csv", "dnn")
    hover = ms.is_reference
    angles = np.unique(np.round(ms.zeta_rad[hover], 6))
    data_bb = np.array([10 * np.log10(np.mean(np.sum(to_energy(ms.levels_dB[hover & np.isclose(ms.zeta_rad, a)]),
                                                              axis=1))) for a in angles])
    model_bb = power_sum_dB(spec.reference_levels(angles))
    # THEN the model is louder below (zeta = 0) than beside (zeta = pi/2), as the data
    assert data_bb[0] - data_bb[-2] > 15.0
    assert model_bb[0] - model_bb[-2] > 15.0
    # and the DNN follows the measured directivity at every microphone angle, including the
    # side lobe at 72 deg that a quadratic in zeta (the paper's polynomial) cannot follow
    if spec.kind == "dnn":
        assert np.max(np.abs(model_bb - data_bb)) < 2.0, (model_bb.round(1), data_bb.round(1))


def test_source_spectra_use_each_rotor_speed_and_the_tilt(third_model):
    # GIVEN two steps: level with four different speeds, and tilted 20 deg about x
    rpm = np.array([[1600.0, 1700.0, 1800.0, 1900.0], [1700.0] * 4])
    a = math.radians(20.0)
    q = np.array([[1.0, 0, 0, 0], [math.cos(a / 2), math.sin(a / 2), 0, 0]])
    total, per_rotor = source_spectra(rpm, q, third_model, per_rotor=True)
    assert nadir_zeta(q) == pytest.approx([0.0, a])
    # THEN each rotor is evaluated at its own speed and the nadir angle, and power-summed
    for r in range(4):
        assert np.allclose(per_rotor[0, r], third_model.rotor_spectrum_dB(np.array([0.0]), rpm[0, r])[0])
        assert np.allclose(per_rotor[1, r], third_model.rotor_spectrum_dB(np.array([a]), 1700.0)[0])
    e_total, e_rotor = source_energy(rpm, q, third_model, per_rotor=True)
    assert np.allclose(e_total, e_rotor.sum(axis=1), rtol=1e-12)
    assert np.allclose(total, 10 * np.log10(np.maximum(e_total, 1.0)))  # empty bands read the 0 dB floor


def test_flight_kernel_equals_the_per_rotor_path_tones_stopped_rotors_and_all(third_model):
    # GIVEN 700 steps (several of the kernel's blocks): random speeds, some rotors stopped or NaN,
    # random tilts, thrust and torque (tones on), and a few supersonic-tip steps whose Bessel
    # argument is beyond the fixed series (the general one takes over)
    rng = np.random.default_rng(3)
    n = 700
    rpm = rng.uniform(800.0, 3200.0, (n, 4))
    rpm[rng.random((n, 4)) < 0.05] = 0.0
    rpm[17, 2] = np.nan
    rpm[400:405] = 40000.0
    thrust = rng.uniform(5.0, 25.0, (n, 4))
    torque = rng.uniform(0.1, 0.8, (n, 4))
    tilt = rng.uniform(0.0, math.radians(60.0), n)
    q = np.stack([np.cos(tilt / 2), np.sin(tilt / 2), np.zeros(n), np.zeros(n)], axis=1)
    e_total, e_rotor = source_energy(rpm, q, third_model, thrust, torque, per_rotor=True)
    # THEN each rotor's energies are the single-rotor path's at the nadir angle, to rounding
    zeta = nadir_zeta(q)
    for r in range(4):
        speed = np.nan_to_num(rpm[:, r], nan=0.0)
        ref = to_energy(third_model.rotor_spectrum_dB(zeta, speed, thrust[:, r], torque[:, r]))
        ref[speed <= 0.0] = 0.0  # a stopped rotor is silent (the dB path reads the floor)
        got = e_rotor[:, r]
        assert np.allclose(got, np.where(ref <= 1.0, got, ref), rtol=1e-9), r  # bands above the 0 dB floor
        assert np.all(got[speed <= 0.0] == 0.0)
    assert np.allclose(e_total, e_rotor.sum(axis=1), rtol=1e-12)
    assert np.all(np.isfinite(e_total))


def test_bessel_series_matches_scipy():
    from scipy.special import jv

    for n in (0, 2, 4, 6, 8):
        for x in (0.0, 0.1, 0.7, 1.5, 3.0, 6.0):
            assert bessel_jn(n, x) == pytest.approx(jv(n, x), rel=1e-10, abs=1e-300)


def test_gutin_tone_by_hand():
    # Hover rotor of the paper's vehicle: T 12.75 N, Q 0.47 N m, 1694 rpm, Re = 0.24 m,
    # no thickness; first harmonic toward zeta = 60 deg from the SI Gutin formula.
    from scipy.special import jv

    om, c0, re = 1694 * 2 * math.pi / 60, 340.3, 0.24
    z = math.radians(60)
    p_r = 2 * om / (2 * math.sqrt(2) * math.pi * c0) * (12.75 * math.cos(z) + 0.47 * c0 / (om * re**2)) \
        * jv(2, 2 * om * re * math.sin(z) / c0)
    expected = (p_r / 2e-5) ** 2 * 4 * math.pi
    got = tone_energy(1, 2, om, 12.75, 0.47, math.cos(z), re, 0.0, c0, 1.225)
    assert got == pytest.approx(expected, rel=1e-12)
    # on the axis the steady tones vanish; above the rotor plane they are weaker than below
    assert tone_energy(1, 2, om, 12.75, 0.47, 1.0, re, 4.75e-5, c0, 1.225) == 0.0
    assert tone_energy(1, 2, om, 12.75, 0.47, -0.5, re, 0.0, c0, 1.225) < got


def test_tones_sit_at_the_bpf_harmonics(third_model):
    assert third_model.n_harmonics == 3  # 91, 181, 272 Hz at the campaign's 2720 rpm are unmeasured
    rpm = 1700.0
    with_t = third_model.rotor_spectrum_dB(np.array([1.0]), rpm, 12.75, 0.47)[0]
    without = third_model.rotor_spectrum_dB(np.array([1.0]), rpm)[0]
    bands = third_model.bands
    bpf = 2 * rpm / 60.0
    changed = np.flatnonzero(with_t - without > 1e-6)
    expect = [int(np.searchsorted(bands.upper_Hz, m * bpf, side="right")) for m in (1, 2, 3)]
    assert set(changed) <= set(expect) and expect[0] in changed
    assert 50.0 < with_t[expect[0]] < 90.0  # ~70 dB: weak next to the ~90 dB broadband
    assert np.allclose(third_model.rotor_spectrum_dB(np.array([0.0]), rpm, 12.75, 0.47),
                       third_model.rotor_spectrum_dB(np.array([0.0]), rpm))


def test_steady_theory_cannot_be_calibrated_on_the_first_measured_harmonic(shared_data):
    # The M300 at its campaign condition (D 0.533 m, ~6.3 kg: T ~15.5 N, Q ~0.45 N m per rotor,
    # 2720 rpm): Gutin's 4th harmonic (first one in the data) is far below the measured band.
    ms = load_measurements(shared_data / "acoustics" / "m300_noise_measurements.csv", "dnn")
    rows = ms.is_reference & np.isclose(ms.zeta_rad, math.pi / 4)
    rpm = ms.rpm[rows].mean()
    f4 = 4 * 2 * rpm / 60.0
    k = int(np.argmin(np.abs(fine_centres_Hz(MEASURED_K) - f4)))
    measured = 10 * np.log10(np.mean(to_energy(ms.levels_dB[rows, k])))
    om = rpm * 2 * math.pi / 60
    gutin = 10 * np.log10(4 * tone_energy(4, 2, om, 15.5, 0.45, math.cos(math.pi / 4), 0.8 * 0.2667, 3e-5,
                                          343.0, 1.2))
    assert measured - gutin > 60.0
