"""tuner.objectives.seed_power: the 10-seed claim's half-width, chance to pass and seed count, against simulation."""
import math

import numpy as np
import pytest

from tuner.objectives.seed_power import (bootstrap_pass_rate, effect_for_power, half_width, pass_probability,
                                         seeds_needed)


def _simulated_pass_rate(effect, sd, n, draws=200_000, seed=3):
    from scipy.stats import t as student_t

    x = np.random.default_rng(seed).normal(effect, sd, size=(draws, n))
    m, s = x.mean(axis=1), x.std(axis=1, ddof=1)
    return float(np.mean((m <= -1.0) & (m + student_t.ppf(0.975, n - 1) * s / math.sqrt(n) < 0.0)))


def test_half_width_is_the_t_interval():
    # t(0.975, 9) = 2.2622: 10 seeds at a 2.5-dB paired sd give +-1.79 dB
    assert half_width(2.5, 10) == pytest.approx(2.2622 * 2.5 / math.sqrt(10), rel=1e-4)


@pytest.mark.parametrize("effect, sd, n", [(-2.0, 2.5, 10), (-1.5, 2.2, 10), (-1.2, 1.0, 6), (-3.0, 2.9, 20)])
def test_pass_probability_matches_simulated_normal_draws(effect, sd, n):
    assert pass_probability(effect, sd, n) == pytest.approx(_simulated_pass_rate(effect, sd, n), abs=0.005)


def test_bootstrap_of_normal_differences_agrees_with_the_normal_law():
    # resampling a large normal sample is drawing from its normal law (the sample's own mean and sd)
    d = np.random.default_rng(7).normal(-2.0, 2.5, size=4000)
    expected = pass_probability(float(d.mean()), float(d.std(ddof=1)), 10)
    assert bootstrap_pass_rate(d, 10, draws=100_000) == pytest.approx(expected, abs=0.01)


def test_seeds_needed_is_the_first_n_that_reaches_the_power():
    n = seeds_needed(-1.5, 2.2, power=0.8)
    assert pass_probability(-1.5, 2.2, n) >= 0.8 > pass_probability(-1.5, 2.2, n - 1)
    assert seeds_needed(-2.5, 2.2) < n  # a larger effect needs fewer seeds
    assert seeds_needed(-0.8, 2.2) is None  # under 1 dB never passes the ">= 1 dB" part
    assert seeds_needed(-5.0, 0.1) == 2


def test_effect_for_power_inverts_pass_probability():
    e = effect_for_power(2.2, 10, 0.8)
    assert pass_probability(e, 2.2, 10) == pytest.approx(0.8, abs=1e-6)
    assert effect_for_power(2.2, 10, 0.5) > e  # a coin flip needs less


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="n >= 2"):
        pass_probability(-2.0, 2.0, 1)
    with pytest.raises(ValueError, match="sd > 0"):
        pass_probability(-2.0, 0.0, 10)
