"""sstopt.numeric.median against numpy.median (bitwise: the certificate's numbers must not move)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sstopt.numeric import median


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
