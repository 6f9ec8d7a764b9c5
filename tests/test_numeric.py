"""sstopt.numeric against numpy (bitwise: the certificate's numbers and optima must not move)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sstopt.numeric import median, polyfit_rows


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 10, 601])
def test_median_is_numpys_bitwise(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-8, 8)
        assert median(a) == np.median(a)
    b = rng.normal(size=(2, n))
    assert median(b) == np.median(b)


def test_median_of_nan_and_empty():
    assert math.isnan(median([1.0, math.nan, 2.0]))
    assert math.isnan(median([]))


@pytest.mark.parametrize("d", [1, 2, 3, 4, 5])
def test_polyfit_rows_is_polyfit_bitwise(d):
    """Every fit equals numpy.polyfit's exactly, over scales from 1e-6 to 1e6 (the direct
    solver's control polynomials: a 1e-16 change moves the optima by 1e-12)."""
    rng = np.random.default_rng(d)
    for _ in range(30):
        K = int(rng.integers(1, 30))
        x = np.sort(rng.random((K, d)), axis=1) * 10.0 ** rng.uniform(-2, 2) + rng.random((K, 1))
        y = rng.standard_normal((2, K, d)) * 10.0 ** rng.uniform(-6, 6)
        got = polyfit_rows(x[None], y, d - 1)
        assert got.shape == (2, K, d)
        ref = np.array([[np.polyfit(x[k], y[i, k], d - 1) for k in range(K)] for i in range(2)])
        assert np.array_equal(got, ref)


def test_polyfit_rows_least_squares_and_exact_polynomial():
    """More points than coefficients is a least-squares fit (as polyfit); a cubic is recovered."""
    x = np.linspace(0.0, 2.0, 7)
    y = 0.5 * x**3 - x + 2.0
    assert np.array_equal(polyfit_rows(x, y, 2), np.polyfit(x, y, 2))
    assert np.allclose(polyfit_rows(x, y, 3), [0.5, 0.0, -1.0, 2.0], atol=1e-12)
