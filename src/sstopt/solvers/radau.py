"""The Radau IIA rule and the collocation mesh on normalised time ``tau`` in [0, 1].

Pure numbers, no problem: the mesh (:class:`RadauMesh`), the collocation points
(:func:`radau_points`) and the differentiation and quadrature matrices of the rule
(:func:`radau_matrices`).  The NLP's layout over a mesh is
:class:`sstopt.solvers.layout.PhaseLayout`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class RadauMesh:
    """A collocation mesh on ``tau`` in [0, 1].

    Parameters
    ----------
    fractions : tuple of float
        Interval lengths (sum 1).
    degree : int
        Collocation points per interval (Radau IIA, the last at the interval end).
    free_knots : tuple of int
        Indices (1 .. intervals-1) of breakpoints that are NLP variables:
        the solve moves them, within 40 % of each neighbouring interval, to
        where the solution switches (Agamawi, Hager & Rao, "Mesh refinement
        method for optimal control problems with discontinuous control
        profiles", AIAA JGCD, 2020).  The solved mesh is
        :meth:`~sstopt.solvers.collocation.Transcription.solved`.
    singular : tuple of (int, int, int)
        Singular arcs ``(control, first knot, last knot)``: between these two
        breakpoints the control is on a singular arc, and the NLP adds the smoothing
        penalty :func:`sstopt.solvers.singular_mesh.penalty_terms` of weight
        ``singular_weight`` to the objective (the control is undetermined there by the
        first-order conditions; the penalty picks its smooth extremal instead of a
        chattering one).
    singular_weight : float
        Weight of that penalty, objective units.
    """

    fractions: tuple[float, ...]
    degree: int = 3
    free_knots: tuple[int, ...] = ()
    singular: tuple[tuple[int, int, int], ...] = ()
    singular_weight: float = 0.0

    @classmethod
    def uniform(cls, intervals: int, degree: int = 3) -> RadauMesh:
        """``intervals`` equal intervals of ``degree`` Radau points each."""
        return cls(tuple([1.0 / intervals] * intervals), degree)

    @property
    def intervals(self) -> int:
        """Number of intervals."""
        return len(self.fractions)

    @functools.cached_property
    def breakpoints(self) -> np.ndarray:
        """Interval boundaries in tau (intervals + 1 values; read-only, computed once)."""
        return _read_only(np.concatenate([[0.0], np.cumsum(self.fractions)]))

    def __getstate__(self) -> dict:
        """Pickle the fields alone (not the arrays computed from them)."""
        return {k: self.__dict__[k] for k in ("fractions", "degree", "free_knots", "singular",
                                               "singular_weight")}

    def refined(self) -> RadauMesh:
        """Every interval split in two (knots fixed; singular arcs on the same knots)."""
        return RadauMesh(tuple(f / 2.0 for f in self.fractions for _ in range(2)), self.degree,
                         singular=tuple((i, 2 * a, 2 * b) for i, a, b in self.singular),
                         singular_weight=self.singular_weight)

    def knot_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds (tau) of the free knots: 40 % of the way to their neighbours.

        Two neighbouring free knots can therefore never meet.
        """
        b = self.breakpoints
        i = np.asarray(self.free_knots, int)
        return b[i] - 0.4 * (b[i] - b[i - 1]), b[i] + 0.4 * (b[i + 1] - b[i])

    def with_knots(self, tau: np.ndarray) -> RadauMesh:
        """The fixed mesh with the free knots moved to ``tau``."""
        b = self.breakpoints.copy()
        b[np.asarray(self.free_knots, int)] = tau
        return RadauMesh(tuple(float(v) for v in np.diff(b)), self.degree,
                         singular=self.singular, singular_weight=self.singular_weight)

    @functools.cached_property
    def nodes(self) -> np.ndarray:
        """tau at every state node: each interval's start then its collocation points.

        Read-only, computed once per mesh (the solve path reads it a dozen times).
        """
        c = np.concatenate([[0.0], radau_points(self.degree)])
        b = self.breakpoints
        return _read_only((b[:-1, None] + np.asarray(self.fractions)[:, None] * c).ravel())


@functools.lru_cache(maxsize=16)
def radau_points(d: int) -> np.ndarray:
    """The ``d`` Radau IIA points on (0, 1] (``casadi.collocation_points``; read-only)."""
    return _read_only(np.asarray(ca.collocation_points(d, "radau"), float))


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@functools.lru_cache(maxsize=16)
def radau_matrices(d: int) -> tuple[np.ndarray, np.ndarray]:
    """Differentiation matrix ``C[r, j]`` (d+1 by d) and quadrature weights ``B[j]`` (read-only).

    ``C[r, j]`` is the derivative at Radau point ``j`` (1..d) of the Lagrange basis
    polynomial of node ``r`` (0..d, node 0 the interval's start): on an interval,
    ``dX/dtau (c_j) = sum_r X_r C[r, j]``.  ``B[j]`` integrates over [0, 1] with the
    values at the ``d`` Radau points (exact to degree ``2 d - 2``).  They are the
    weights of the interpolatory rule on all ``d + 1`` nodes without node 0's, which is
    zero for ``d >= 2`` (that rule and Radau's are both exact to degree ``d``, so they
    are one rule); for ``d = 1`` (implicit Euler) Radau's single weight is 1.
    """
    tau = np.concatenate([[0.0], radau_points(d)])
    C = np.zeros((d + 1, d + 1))
    B = np.zeros(d + 1)
    # coefficient arrays through the functions numpy.poly1d delegates to (the same
    # numbers, without building hundreds of poly1d objects)
    for j in range(d + 1):
        p = np.array([1.0])
        for r in range(d + 1):
            if r != j:
                p = np.convolve(p, np.array([1.0, -tau[r]]) / (tau[j] - tau[r]))
        dp = np.polyder(p)
        for r in range(d + 1):
            C[j, r] = np.polyval(dp, tau[r])
        B[j] = np.polyval(np.polyint(p), 1.0)
    C, B = C[:, 1:].copy(), B[1:].copy()
    if d == 1:
        B[:] = 1.0
    C.flags.writeable = False
    B.flags.writeable = False
    return C, B


__all__ = ["RadauMesh", "radau_matrices", "radau_points"]
