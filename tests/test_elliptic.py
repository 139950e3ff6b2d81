"""The Jacobi functions for m = 1/2 against scipy, mpmath and their identities, on floats and arrays alike."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import special

from envs.models.elliptic import PARAMETER, QUARTER_PERIOD, ellipj_half

K = QUARTER_PERIOD


def _arguments() -> np.ndarray:
    rng = np.random.default_rng(12)
    multiples = np.arange(-200, 201) * (K / 2)  # the reduction's boundaries and the quarter periods
    return np.concatenate(
        [
            rng.uniform(-10.0, 10.0, 20000),
            rng.uniform(-1000.0, 1000.0, 5000),
            multiples,
            multiples + 1e-9,
            multiples - 1e-9,
            np.nextafter(multiples, np.inf),
            [0.0, -0.0, 1e-300, -1e-300, 1e-8, -1e-8, K, -K, 2 * K, 3 * K, 4 * K],
        ]
    )


def test_quarter_period_is_scipys():
    assert QUARTER_PERIOD == pytest.approx(float(special.ellipk(PARAMETER)), rel=1e-15)


def test_agrees_with_scipy_to_1e_12_over_a_wide_range():
    u = _arguments()
    sn, cn, dn = ellipj_half(u)
    ref_sn, ref_cn, ref_dn, _ = special.ellipj(u, 0.5)
    np.testing.assert_allclose(sn, ref_sn, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cn, ref_cn, rtol=0, atol=1e-12)
    np.testing.assert_allclose(dn, ref_dn, rtol=0, atol=1e-12)


def test_agrees_with_mpmath_to_rounding():
    """Independent of scipy (whose own error grows to 1e-12 at |u| = 2e4, where this one is exact): 30-digit values."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 30
    u = np.concatenate(
        [
            np.random.default_rng(3).uniform(-20.0, 20.0, 200),
            [K / 2, K, 1.5 * K, -2.5 * K, 1e4 * K + 0.3, -12345.678, 875.26818762],
        ]
    )
    sn, cn, dn = ellipj_half(u)
    for i, x in enumerate(u):
        for value, name in ((sn[i], "sn"), (cn[i], "cn"), (dn[i], "dn")):
            exact = float(mpmath.ellipfun(name, mpmath.mpf(float(x)), m=mpmath.mpf(0.5)))
            assert abs(value - exact) <= 1e-15 * max(1.0, abs(x) / 10.0), (x, name)


def test_identities_and_special_values():
    u = _arguments()
    sn, cn, dn = ellipj_half(u)
    np.testing.assert_allclose(sn * sn + cn * cn, 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(dn * dn + PARAMETER * sn * sn, 1.0, rtol=0, atol=1e-15)
    # sn(K) = 1, cn(K) = 0, dn(K) = sqrt(1 - m); sn(K/2) = 1/sqrt(1 + k') (DLMF 22.5.i)
    sn_k, cn_k, dn_k = ellipj_half(K)
    assert sn_k == pytest.approx(1.0, abs=1e-16) and abs(cn_k) < 1e-16 and dn_k == pytest.approx(math.sqrt(0.5), rel=1e-15)
    assert ellipj_half(K / 2)[0] == pytest.approx(1.0 / math.sqrt(1.0 + math.sqrt(0.5)), rel=1e-15)
    # Odd sn, even cn and dn; period 4K.
    np.testing.assert_array_equal(ellipj_half(-u[:1000])[0], -sn[:1000])
    np.testing.assert_array_equal(ellipj_half(-u[:1000])[1], cn[:1000])
    np.testing.assert_allclose(ellipj_half(u[:1000] + 4 * K)[0], sn[:1000], atol=1e-14)
    assert ellipj_half(0.0) == (0.0, 1.0, 1.0)


def test_floats_give_the_bits_of_arrays():
    """The single environment calls it on floats, the vector one on arrays: same bits."""
    u = _arguments()[::7]
    sn, cn, dn = ellipj_half(u)
    for i, x in enumerate(u):
        assert ellipj_half(float(x)) == (sn[i], cn[i], dn[i])


def test_shapes_and_non_finite_arguments():
    sn, cn, dn = ellipj_half(np.zeros((2, 3)))
    assert sn.shape == cn.shape == dn.shape == (2, 3)
    with np.errstate(all="raise"):
        values = ellipj_half(np.array([np.nan, np.inf, -np.inf, 0.5]))
    assert all(np.isnan(v[:3]).all() and np.isfinite(v[3]) for v in values)
    assert all(math.isnan(v) for v in ellipj_half(math.inf))


def test_short_arguments_take_the_same_path_as_long_ones():
    """A batch of already-reduced arguments skips the reduction; mixed into a long batch, the same bits."""
    u = np.linspace(-0.95, 0.95, 2001)
    short = ellipj_half(u)
    mixed = ellipj_half(np.concatenate([u, [5.0]]))
    for a, b in zip(short, mixed, strict=True):
        np.testing.assert_array_equal(a, b[:-1])
