"""Array-backend dispatch: one model definition for numpy and CasADi.

Every physical equation in :mod:`sstopt.models` is written once, against the
small set of elementary functions exposed by :func:`ops`.  Called with plain
floats or numpy arrays the functions evaluate with numpy (plots,
re-simulation); called with CasADi ``SX``/``MX`` symbols they build symbolic
expressions (collocation, exact derivatives, adjoint equations).
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import casadi as ca
import numpy as np

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)


def is_symbolic(*args: Any) -> bool:
    """Return True if any argument is a CasADi ``SX``, ``MX`` or ``DM`` object."""
    return any(isinstance(a, _CASADI_TYPES) for a in args)


def ops(*args: Any) -> ModuleType:
    """Return the module (``casadi`` or ``numpy``) whose functions suit ``args``.

    Both modules provide ``exp``, ``sin``, ``cos``, ``sqrt``, ``fmax`` and
    ``fmin`` with the same meaning, which is all the models use.
    """
    return ca if is_symbolic(*args) else np
