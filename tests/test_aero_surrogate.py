"""Rotor surrogate: accuracy against fresh BEMT points, numba == numpy, batch == single call, zero at rest, no torch."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import sitl  # noqa: F401  (first: it points numba's cache at the source-hashed directory before numba loads)
from numba import njit  # noqa: E402
from sitl.aero.bemt import bemt_sweep, load_rotor
from sitl.aero.metrics import smape_pct
from sitl.aero.surrogate import (
    load_surrogate,
    surrogate_loads_batch_into,
    surrogate_thrust_torque_power,
    surrogate_thrust_torque_power_into,
    without_affine_table,
)
from sitl.aero.surrogate_network import (BATCH_BLOCK, DERIVED_FIELDS, LAYER_SIZES, OUTPUTS, WORK_SIZE,
                                         surrogate_batch_work, surrogate_predict)
from sitl.aero.surrogate_table import affine_table_coverage, cached_affine_table
from sitl.vector_math import expm1_fast, fast_sinh
from sitl.errors import ConfigError

PAPER_SMAPE_PCT = 5.75


@pytest.fixture(scope="module")
def s():
    return load_surrogate()


@njit(cache=True)
def _kernel_like_caller(s, rpm, v):
    """What the simulation loop does: call the surrogate from inside another jitted function."""
    out = np.empty((rpm.shape[0], 3))
    work = np.empty(WORK_SIZE)
    for i in range(rpm.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = surrogate_thrust_torque_power(s, rpm[i], v[i])
        t, q, p = surrogate_thrust_torque_power_into(s, rpm[i], v[i], work)
        if t != out[i, 0] or q != out[i, 1] or p != out[i, 2]:
            out[i, 0] = np.nan
    return out


def test_shape_is_the_papers_network(s):
    assert (s.w1t.shape, s.w2t.shape, s.w3t.shape, s.w4t.shape) == tuple(
        (LAYER_SIZES[k], LAYER_SIZES[k + 1]) for k in range(4))
    assert all(getattr(s, f).dtype == np.float64 for f in without_affine_table(s)._fields[:15])


def test_matches_bemt_on_fresh_random_points(s):
    # GIVEN points the training never saw (another generator, uniform over the domain)
    rng = np.random.default_rng(20240607)
    rpm = rng.uniform(0.0, 4000.0, 1500)
    v = rng.uniform(0.0, 20.0, 1500)
    truth = bemt_sweep(load_rotor(), rpm, v)
    pred = surrogate_predict(s, rpm, v)
    # THEN the mean of the six per-output SMAPEs beats the paper's 5.75 %, and each output too
    per = {k: smape_pct(pred[k], truth[k]) for k in OUTPUTS}
    assert np.mean(list(per.values())) < PAPER_SMAPE_PCT, per
    assert max(per.values()) < PAPER_SMAPE_PCT, per
    # AND in the flight envelope (hover to full climb) thrust, torque and power stay within 4 %
    # of their hover values at that rpm (relative errors blow up where thrust crosses zero)
    envelope = (rpm > 1200) & (rpm < 3500) & (v < 6)
    hover = bemt_sweep(load_rotor(), rpm[envelope], 0.0)
    for k in ("thrust_N", "torque_Nm", "power_W"):
        err = np.abs(pred[k][envelope] - truth[k][envelope]) / hover[k]
        assert np.max(err) < 0.04, (k, np.max(err))


def test_numba_single_call_equals_numpy_predict(s):
    rng = np.random.default_rng(1)
    rpm = np.concatenate([rng.uniform(-100, 4500, 300), [0.0, 0.5, 1.0, 4000.0, 9000.0]])
    v = np.concatenate([rng.uniform(-5, 25, 300), [3.0, 0.0, 20.0, 25.0, -3.0]])
    nb = _kernel_like_caller(s, rpm, v)
    npy = surrogate_predict(s, rpm, v)
    np.testing.assert_allclose(nb[:, 0], npy["thrust_N"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(nb[:, 1], npy["torque_Nm"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(nb[:, 2], npy["power_W"], rtol=1e-9, atol=1e-12)


def test_zero_at_rest_and_clamped_outside_the_domain(s):
    for v in (-5.0, 0.0, 10.0):
        assert surrogate_thrust_torque_power(s, 0.0, v) == (0.0, 0.0, 0.0)
        assert surrogate_thrust_torque_power(s, -100.0, v) == (0.0, 0.0, 0.0)
        assert surrogate_thrust_torque_power(s, float("nan"), v) == (0.0, 0.0, 0.0)
    out = surrogate_predict(s, np.array([0.0, -1.0]), np.array([5.0, 5.0]))
    assert all(np.all(out[k] == 0.0) for k in OUTPUTS)
    # Descent reads as hover, beyond 4000 rpm as 4000 rpm, beyond 20 m/s as 20 m/s.
    assert surrogate_thrust_torque_power(s, 2000.0, -4.0) == surrogate_thrust_torque_power(s, 2000.0, 0.0)
    assert surrogate_thrust_torque_power(s, 6000.0, 2.0) == surrogate_thrust_torque_power(s, 4000.0, 2.0)
    assert surrogate_thrust_torque_power(s, 3000.0, 50.0) == surrogate_thrust_torque_power(s, 3000.0, 20.0)
    t, q, p = surrogate_thrust_torque_power(s, 2000.0, float("nan"))
    assert np.isfinite([t, q, p]).all()


def test_outputs_are_consistent_with_their_coefficients(s):
    rpm, v = np.array([1500.0, 3000.0]), np.array([0.0, 4.0])
    out = surrogate_predict(s, rpm, v)
    n, d, rho = rpm / 60, s.rotor[0], s.rotor[1]
    # Heads are independent, so these agree to the network's accuracy, not exactly.
    np.testing.assert_allclose(out["CT"], out["thrust_N"] / (rho * n**2 * d**4), rtol=0.02)
    np.testing.assert_allclose(out["CP"], out["power_W"] / (rho * n**3 * d**5), rtol=0.02)


def test_runtime_never_imports_torch():
    code = ("import sys, numpy as np; from sitl.aero.surrogate import load_surrogate, surrogate_thrust_torque_power;"
            "s = load_surrogate(); surrogate_thrust_torque_power(s, 2000.0, 1.0);"
            "import sitl.aero.bemt; assert 'torch' not in sys.modules, 'torch imported'")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_bad_surrogate_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_surrogate(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, w1t=np.zeros((2, 16)))
    with pytest.raises(ConfigError, match="not a rotor surrogate"):
        load_surrogate(bad)


# --- batch evaluation, piecewise-affine table, vectorisable sinh -----------------------------
# Tolerance of every fast path against the reference numpy forward pass: 1e-12 of each
# output's scale (its largest magnitude over the domain); measured ~3e-15.
_SCALE_TOL = 1e-12


@njit(cache=True)
def _vec_expm1(a, out):
    for i in range(a.shape[0]):
        out[i] = expm1_fast(a[i])


@njit(cache=True)
def _vec_sinh(y, out):
    for i in range(y.shape[0]):
        out[i] = fast_sinh(y[i])


@njit(cache=True)
def _single_calls(s, rpm, v):
    out = np.empty((rpm.shape[0], 3))
    work = np.empty(WORK_SIZE)
    for i in range(rpm.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = surrogate_thrust_torque_power_into(s, rpm[i], v[i], work)
    return out


def _batch(s, rpm, v):
    t, q, p = np.empty(rpm.size), np.empty(rpm.size), np.empty(rpm.size)
    surrogate_loads_batch_into(s, rpm, v, t, q, p, surrogate_batch_work())
    return np.stack([t, q, p], axis=1)


def _points_with_edge_cases():
    rng = np.random.default_rng(11)
    # Several blocks and a partial one; inside the domain and around it.
    n = 3 * BATCH_BLOCK + 37
    rpm = rng.uniform(-200.0, 4500.0, n)
    v = rng.uniform(-5.0, 25.0, n)
    edge_rpm = [0.0, -0.0, -100.0, np.nan, np.inf, -np.inf, 1e-300, 0.5, 1.0, 4000.0, 4000.0 + 1e-9, 9000.0,
                2000.0, 2000.0, 2000.0, 2000.0, 2000.0, 3000.0]
    edge_v = [3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 0.0, 20.0, 20.0, 5.0, -3.0,
              np.nan, -np.inf, np.inf, 1e300, -1e-300, 20.0 - 1e-12]
    return np.concatenate([rpm, edge_rpm]), np.concatenate([v, edge_v])


def _scale(s):
    rpm, v = np.meshgrid(np.linspace(1.0, 4000.0, 80), np.linspace(0.0, 20.0, 40))
    ref = surrogate_predict(s, rpm.ravel(), v.ravel())
    return np.array([np.max(np.abs(ref[k])) for k in ("thrust_N", "torque_Nm", "power_W")])


def test_vectorisable_expm1_and_sinh_match_libm():
    a = np.concatenate([np.linspace(-709.0, 709.0, 20001), np.linspace(-1.0, 1.0, 20001),
                        np.geomspace(1e-300, 1.0, 2000), -np.geomspace(1e-300, 1.0, 2000), [0.0, -0.0]])
    got, ref = np.empty_like(a), np.array([math.expm1(x) for x in a])
    _vec_expm1(a, got)
    # a few ulp, relative, everywhere (expm1 of tiny arguments included: no cancellation)
    assert np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-300)) < 4e-16
    sh, ref_sh = np.empty_like(a), np.array([math.sinh(x) for x in a])
    _vec_sinh(a, sh)
    assert np.max(np.abs(sh - ref_sh) / np.maximum(np.abs(ref_sh), 1e-300)) < 6e-16
    _vec_sinh(-a, got)
    assert np.array_equal(got, -sh)  # odd by construction
    assert fast_sinh(0.0) == 0.0 and np.isfinite(fast_sinh(1e6))


def test_batch_equals_single_call_and_numpy_with_edge_cases(s):
    rpm, v = _points_with_edge_cases()
    batch, single = _batch(s, rpm, v), _single_calls(s, rpm, v)
    ref = surrogate_predict(s, rpm, v)
    ref = np.stack([ref["thrust_N"], ref["torque_Nm"], ref["power_W"]], axis=1)
    tol = _SCALE_TOL * _scale(s)
    assert np.all(np.abs(batch - ref) <= tol), np.max(np.abs(batch - ref) / tol)
    assert np.all(np.abs(single - ref) <= tol), np.max(np.abs(single - ref) / tol)
    # rpm <= 0 or NaN: exact zeros (no -0.0 surprises either way: == 0); everything else finite
    stopped = ~(rpm > 0.0)
    assert np.all(batch[stopped] == 0.0) and np.all(single[stopped] == 0.0)
    assert np.isfinite(batch).all()
    # Clamping as the single call: beyond the domain reads as its edge, NaN speed as V = 0.
    i = len(rpm) - 18
    assert np.array_equal(_batch(s, np.array([np.inf, 4000.0]), np.array([3.0, 3.0]))[0],
                          _batch(s, np.array([4000.0]), np.array([3.0]))[0])
    assert np.array_equal(batch[i + 12], batch[i + 13])  # NaN speed == -inf speed == V_min
    assert np.array_equal(batch[i + 14], batch[i + 15])  # +inf == 1e300 == V_max


def test_affine_table_is_the_network_everywhere(s):
    # GIVEN points dense enough to land in every kind of cell (clean, boundary of each form)
    rng = np.random.default_rng(5)
    rpm = rng.uniform(1.0, 4000.0, 60_000)
    v = rng.uniform(0.0, 20.0, 60_000)
    with_table = _batch(s, rpm, v)
    full = _batch(without_affine_table(s), rpm, v)  # every point through all four layers
    # THEN the table reproduces the network to rounding, boundary cells included
    assert np.all(np.abs(with_table - full) <= _SCALE_TOL * _scale(s))
    # AND most of the domain is proven affine (what makes the batch fast)
    cov = affine_table_coverage(s)
    assert cov["clean"] > 0.85 and cov["no_candidate"] < 1e-3, cov


def test_cached_affine_table_is_the_derived_one_and_a_broken_cache_is_derived_again(s, tmp_path, monkeypatch):
    from sitl.aero.surrogate import DEFAULT_SURROGATE

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    bare = without_affine_table(s)
    written = cached_affine_table(bare, DEFAULT_SURROGATE)  # derived, then kept
    (cache,) = (tmp_path / "sitl-numba" / "arrays").glob("surrogate_table-*")
    read = cached_affine_table(bare, DEFAULT_SURROGATE)  # mapped back
    (cache / "damaged").write_bytes(b"not an npy")  # replaced, as any writer must (read's arrays map the old file)
    (cache / "damaged").replace(cache / "grid.npy")
    rederived = cached_affine_table(bare, DEFAULT_SURROGATE)
    (cache / "bnd_tri.npy").unlink()
    rederived_again = cached_affine_table(bare, DEFAULT_SURROGATE)
    assert sorted(p.name for p in cache.iterdir()) == sorted(f"{f}.npy" for f in DERIVED_FIELDS)  # repaired
    for t in (written, read, rederived, rederived_again):  # s: load_surrogate's table (what the other tests check against the network)
        assert all(np.array_equal(getattr(t, f), getattr(s, f)) and getattr(t, f).dtype == getattr(s, f).dtype
                   for f in s._fields)


def test_batch_results_do_not_depend_on_how_points_are_split(s):
    rpm, v = _points_with_edge_cases()
    whole = _batch(s, rpm, v)
    parts = np.concatenate([_batch(s, rpm[i:i + 4], v[i:i + 4]) for i in range(0, rpm.size, 4)])
    assert np.array_equal(whole, parts)


def test_simulation_kernel_evaluates_rotors_with_the_batch_call():
    import sitl.sim.kernel as kernel

    # The kernel's rotor loop makes one batch call for the four rotors (local and MAVLink
    # paths share run_steps); its flights are checked in tests/test_sim_*.py.
    assert kernel.surrogate_loads_batch_into is surrogate_loads_batch_into
    assert not hasattr(kernel, "surrogate_thrust_torque_power_into")
