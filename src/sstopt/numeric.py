"""Small numpy helpers for the solve path.

``numpy.median`` and ``numpy.unique`` import ``numpy.ma`` on first use (numpy
2.x checks for masked arrays), 8 ms of every ``sstopt solve``; these give the
same numbers without it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["median"]


def median(a) -> float:
    """The median of the values of ``a`` (all axes), as ``numpy.median`` computes it.

    The middle value of the sorted values, or the mean of the two middle ones
    (``(a + b) / 2``, as numpy's mean of two); NaN when any value is NaN.
    """
    s = np.sort(np.asarray(a, float).ravel())
    n = s.size
    if n == 0:
        return math.nan
    if math.isnan(s[-1]):
        return math.nan
    if n % 2:
        return float(s[n // 2])
    return float((s[n // 2 - 1] + s[n // 2]) / 2.0)
