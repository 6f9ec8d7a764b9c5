"""The answer of a shooter's last call, kept for a call at exactly the same point."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["LastCall", "point_key"]


def point_key(z: np.ndarray, args: Sequence[Any]) -> bytes:
    """The exact point of a shooter call: the bytes of ``z`` and of every numeric input."""
    parts = [np.ascontiguousarray(z, float).tobytes()]
    parts += [np.ascontiguousarray(a, float).tobytes() + bytes(str(np.shape(a)), "ascii")
              for a in args]
    return b"\0".join(parts)


class LastCall:
    """The arrays a function returned at its last point (:func:`point_key`: ``z`` and every
    input, exactly), handed out as copies.

    A search or a march that asks again at the point a Newton solve ended on (its
    sensitivity, the next march's start) gets the answer without another integration (a
    shooter's Jacobian costs about 18 residuals in CasADi's virtual machine).
    """

    def __init__(self) -> None:
        self._key: bytes | None = None
        self._value: tuple[np.ndarray, ...] = ()

    def get(self, z: np.ndarray, args: Sequence[Any]) -> tuple[np.ndarray, ...] | None:
        """Copies of the arrays kept for this exact point, or None."""
        if self._key is None or self._key != point_key(z, args):
            return None
        return tuple(a.copy() for a in self._value)

    def put(self, z: np.ndarray, args: Sequence[Any], value: tuple[np.ndarray, ...]
            ) -> tuple[np.ndarray, ...]:
        """Keep ``value`` as the answer at this point; return copies of it."""
        self._key, self._value = point_key(z, args), value
        return tuple(a.copy() for a in value)
