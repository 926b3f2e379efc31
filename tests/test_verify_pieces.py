"""The readiness check's pure pieces: margin estimation on a linear plant, step figures, band RMS, criteria."""
import json
import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from tuner.errors import TunerError
from tuner.verify.criteria import load_criteria
from tuner.verify.excitation import multisine
from tuner.verify.frequency_response import loop_response
from tuner.verify.limit_cycle import band_rms, hover_oscillation, thresholds
from tuner.verify.margins import loop_margins
from tuner.verify.step_response import step_metrics

DT = 0.008  # the SITL's control step


class LinearRateLoop:
    """Rigid body 1/(J s) behind a first-order motor lag (ZOH-discretised exactly), one step of extra
    delay, and the rate loop's discrete PID as the kernel runs it (integral of the previous steps,
    derivative of the measurement)."""

    def __init__(self, p, i, d, inertia=0.0038, tau=0.05, dt=DT):
        self.p, self.i, self.d, self.dt = p, i, d, dt
        a = np.array([[0.0, 1.0 / inertia, 0.0], [0.0, -1.0 / tau, 1.0 / tau], [0.0, 0.0, 0.0]])
        m = expm(a * dt)  # [omega, motor] driven by a held command
        self.ad, self.bd = m[:2, :2], m[:2, 2]

    def loop(self, w_rad_s):
        """L(e^{j w T}) = C(z) G(z), G with the one-step delay."""
        z = np.exp(1j * w_rad_s * self.dt)
        g = np.linalg.solve(z * np.eye(2) - self.ad, self.bd)[0] / z
        c = self.p + self.i * self.dt / (z - 1.0) + self.d * (1.0 - 1.0 / z) / self.dt
        return c * g

    def fly(self, d, noise=None):
        """(u, u_c) with excitation d added at the plant input; noise: added to the measured rate."""
        x = np.zeros(2)
        integ = y_prev = u_prev = 0.0
        u, uc = np.empty(len(d)), np.empty(len(d))
        for k in range(len(d)):
            y = x[0] + (0.0 if noise is None else noise[k])
            uc[k] = -(self.p * y + integ + self.d * (y - y_prev) / self.dt)
            integ += self.i * self.dt * y
            y_prev = y
            u[k] = uc[k] + d[k]
            x = self.ad @ x + self.bd * u_prev  # the command of the previous step reaches the motor
            u_prev = u[k]
        return u, uc

    def analytic_margins(self):
        """Gain and phase margin, crossover and peak |S| from L(e^{jwT}) by root finding."""
        w = np.geomspace(2 * np.pi * 0.5, 0.999 * np.pi / self.dt, 20000)
        L = np.array([self.loop(v) for v in w])
        ph = np.unwrap(np.angle(L))
        mag = np.abs(L)
        ic = int(np.flatnonzero(np.diff(np.sign(mag - 1.0)))[0])
        wc = brentq(lambda v: abs(self.loop(v)) - 1.0, w[ic], w[ic + 1])
        pm = 180.0 + math.degrees(np.interp(wc, w, ph))
        s = ph + np.pi  # crossings of -180 deg on the branch the unwrap follows
        ip = [j for j in np.flatnonzero(np.diff(np.sign(s))) if mag[j] < 1.0][0]

        def phase(v):
            return np.interp(v, w, ph) + np.pi

        w180 = brentq(phase, w[ip], w[ip + 1])
        gm = -20.0 * math.log10(abs(self.loop(w180)))
        ms = float(np.max(1.0 / np.abs(1.0 + L)))
        return gm, pm, wc / (2 * np.pi), 20 * math.log10(ms)


def _estimate(plant, rms=0.02, periods=4, noise=None):
    ms = multisine(DT, 4.096, 0.7, 55.0, 100, rms)
    d = ms.signal(periods + 1)
    u, uc = plant.fly(d, noise)
    n = ms.period_steps
    fr = loop_response(d[n:], u[n:], uc[n:], n, ms.lines, DT)
    return fr, loop_margins(fr.f_hz, fr.response)


@pytest.mark.parametrize("gains", [(0.15, 1.0, 0.004), (0.22, 0.7, 0.005), (0.3, 1.5, 0.006)])
def test_margins_of_a_linear_plant_match_the_analytic_ones(gains):
    plant = LinearRateLoop(*gains)
    gm, pm, fc, ms_db = plant.analytic_margins()
    assert 3.0 < gm < 15.0 and 20.0 < pm < 60.0  # a loop with both margins inside the band
    fr, m = _estimate(plant)
    assert np.allclose(fr.response, [plant.loop(2 * np.pi * f) for f in fr.f_hz], rtol=1e-9)
    assert fr.coherence.min() > 0.999
    assert abs(m.gain_margin_dB - gm) < 1.0
    assert abs(m.phase_margin_deg - pm) < 5.0
    assert m.crossover_hz == pytest.approx(fc, rel=0.03)
    assert abs(m.peak_sensitivity_dB - ms_db) < 1.0


def test_the_estimate_against_the_excitation_is_not_biased_by_measurement_noise():
    plant = LinearRateLoop(0.15, 1.0, 0.004)
    gm, pm, _, _ = plant.analytic_margins()
    rng = np.random.default_rng(3)
    noise = 0.003 * rng.standard_normal(9 * 512)  # rad/s on the gyro
    fr, m = _estimate(plant, rms=0.02, periods=8, noise=noise)
    assert fr.coherence.min() < 0.95  # the noise is there
    assert abs(m.gain_margin_dB - gm) < 1.0
    assert abs(m.phase_margin_deg - pm) < 5.0


def test_a_loop_without_a_phase_crossover_in_band_has_an_infinite_gain_margin():
    f = np.geomspace(0.5, 50.0, 60)
    L = 10.0 / (1j * f)  # an integrator: phase -90 deg everywhere
    m = loop_margins(f, L)
    assert math.isinf(m.gain_margin_dB) and m.phase_crossover_hz is None
    assert m.phase_margin_deg == pytest.approx(90.0)
    assert m.crossover_hz == pytest.approx(10.0, rel=1e-3)
    assert m.to_dict()["gain_margin_dB"] is None


def test_multisine_lines_are_whole_harmonics_with_the_asked_rms():
    ms = multisine(DT, 4.096, 0.7, 55.0, 100, 0.3)
    x = ms.one_period()
    assert len(x) == 512 and ms.f_hz[0] >= 0.7 and ms.f_hz[-1] <= 55.0
    assert np.std(x) == pytest.approx(0.3, rel=1e-9)
    spec = np.abs(np.fft.rfft(x))
    assert set(np.flatnonzero(spec > 1e-9 * spec.max())) == set(ms.lines)


# --- step responses ----------------------------------------------------------------------------------
def _second_order(t, zeta, wn):
    wd = wn * math.sqrt(1 - zeta ** 2)
    phi = math.acos(zeta)
    return 1.0 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta ** 2) * np.sin(wd * t + phi)


@pytest.mark.parametrize("zeta, wn", [(0.3, 60.0), (0.5, 30.0), (0.7, 20.0)])
def test_step_figures_of_a_second_order_response(zeta, wn):
    dt = 1e-4
    t = np.arange(0.0, 1.5, dt)
    amp = 0.2
    m = step_metrics(t, amp * _second_order(t, zeta, wn), amp)
    os_exact = 100.0 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    assert m.overshoot_pct == pytest.approx(os_exact, abs=0.01)
    assert m.peak_time_s == pytest.approx(math.pi / (wn * math.sqrt(1 - zeta ** 2)), abs=dt)
    t10 = brentq(lambda v: _second_order(np.array([v]), zeta, wn)[0] - 0.1, 1e-6, m.peak_time_s)
    t90 = brentq(lambda v: _second_order(np.array([v]), zeta, wn)[0] - 0.9, 1e-6, m.peak_time_s)
    assert m.rise_time_s == pytest.approx(t90 - t10, abs=1e-6)
    out = np.flatnonzero(np.abs(_second_order(t, zeta, wn) - 1.0) > 0.05)
    last = brentq(lambda v: abs(_second_order(np.array([v]), zeta, wn)[0] - 1.0) - 0.05, t[out[-1]], t[out[-1] + 1])
    assert m.settling_time_s == pytest.approx(last, abs=dt)
    assert m.settling_time_s <= -math.log(0.05 * math.sqrt(1 - zeta ** 2)) / (zeta * wn)  # inside the envelope's


def test_a_response_still_outside_the_band_at_the_end_has_no_settling_time():
    t = np.linspace(0.0, 1.0, 200)
    m = step_metrics(t, 1.0 - np.exp(-t / 0.8), 1.0)
    assert m.settling_time_s is None and m.overshoot_pct == 0.0


# --- limit cycles ------------------------------------------------------------------------------------
@pytest.mark.parametrize("rate_hz", [125.0, 250.0])
def test_band_rms_of_an_18_hz_oscillation_is_its_rms_whatever_lies_below_the_band(rate_hz):
    dt = 1.0 / rate_hz
    t = np.arange(0.0, 20.0, dt)
    amp = 0.8
    x = amp * np.sin(2 * np.pi * 18.0 * t + 0.3) + 2.0 * np.sin(2 * np.pi * 1.5 * t) + 0.05 * t + 1.0
    assert band_rms(x, dt, 8.0) == pytest.approx(amp / math.sqrt(2.0), rel=0.01)
    assert band_rms(x - amp * np.sin(2 * np.pi * 18.0 * t + 0.3), dt, 8.0) < 0.01


def test_hover_oscillation_names_the_axis_and_frequency_and_the_threshold_rule():
    dt = 0.008
    t = np.arange(0.0, 20.0, dt)
    rates = np.zeros((len(t), 3))
    rates[:, 0] = 0.5 * np.sin(2 * np.pi * 18.0 * t)
    motors = 0.42 + np.outer(0.1 * np.sin(2 * np.pi * 18.0 * t), [1, -1, 1, -1])
    h = hover_oscillation(rates, motors, dt)
    assert h["worst_axis"] == "roll" and h["dominant_hz"] == pytest.approx(18.0, abs=0.1)
    assert h["rate_rms_rad_s"] == pytest.approx(0.5 / math.sqrt(2), rel=0.01)
    assert h["motor_std"] == pytest.approx(0.1 / math.sqrt(2), rel=0.01)
    assert thresholds(None, 0.05, 0.02, 3.0) == (0.05, 0.02)
    assert thresholds({"rate_rms_rad_s": 1e-4, "motor_std": 1e-5}, 0.05, 0.02, 3.0) == (0.05, 0.02)
    assert thresholds({"rate_rms_rad_s": 0.1, "motor_std": 0.01}, 0.05, 0.02, 3.0) == pytest.approx((0.3, 0.03))


# --- criteria ----------------------------------------------------------------------------------------
def test_criteria_defaults_are_px4_like_and_overrides_merge():
    c = load_criteria()
    assert c["limits"]["min_gain_margin_dB"] == 6.0 and c["limits"]["min_phase_margin_deg"] == 45.0
    assert c["limits"]["max_overshoot_pct"] == 25.0
    o = load_criteria({"limits": {"min_phase_margin_deg": 30}, "robustness": ["extra_delay"]})
    assert o["limits"]["min_phase_margin_deg"] == 30.0 and o["limits"]["min_gain_margin_dB"] == 6.0
    assert o["robustness"] == ["extra_delay"]
    json.dumps(o)


@pytest.mark.parametrize("bad, fragment", [
    ({"limitz": {}}, "unknown key 'limitz'"),
    ({"limits": {"min_gain_margin": 6}}, "unknown limit 'min_gain_margin'"),
    ({"limits": {"min_gain_margin_dB": float("nan")}}, "finite number"),
    ({"robustness": ["inertia_+50"]}, "inertia_+50"),
    ({"loops": ["roll"]}, "loops"),
    ({"identification": {"periods": 0}}, "periods"),
])
def test_bad_criteria_name_the_key(bad, fragment):
    with pytest.raises(TunerError, match=None) as exc:
        load_criteria(bad)
    assert fragment in str(exc.value)


def test_the_margins_unwrap_is_numpys_bit_for_bit():
    """margins._unwrap (numpy.unwrap's operations in plain floats, on the quick check's hot path) gives
    numpy.unwrap's values exactly, steps of exactly +-pi included, and numpy.degrees' factor its degrees."""
    from tuner.verify.margins import _DEG, _unwrap

    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 30, 200):
        for _ in range(50):
            p = rng.uniform(-np.pi, np.pi, n) * rng.choice([1.0, 3.0])
            if n > 2:
                p[n // 2] = p[n // 2 - 1] + np.pi  # a step of exactly pi
                p[1] = p[0] - np.pi  # and of exactly -pi
            assert np.array(_unwrap(p.tolist())).tobytes() == np.unwrap(p).tobytes()
            assert np.array([x * _DEG for x in p.tolist()]).tobytes() == np.degrees(p).tobytes()


def test_the_detrended_rms_is_the_least_squares_lines_residual():
    """tuner.verify.quick._detrended_rms (a closed-form line) against numpy.polyfit's line."""
    from tuner.verify.quick import _detrended_rms

    rng = np.random.default_rng(4)
    for n in (2, 5, 250, 751):
        a = rng.normal(size=(n, 2)) * [1e-3, 2e-2] + np.outer(np.arange(n), [1e-4, -3e-5]) + [0.3, -0.1]
        k = np.arange(n, dtype=float)
        slope, offset = np.polyfit(k, a, 1)
        ref = float(np.sqrt(np.mean((a - (np.outer(k, slope) + offset)) ** 2, axis=0)).max())
        assert _detrended_rms(a) == pytest.approx(ref, rel=1e-9, abs=1e-15)
