"""Singular arcs on the mesh: found from the switching function, smoothed in the NLP.

On a singular arc a control enters the Hamiltonian linearly and its switching function
``dH/du`` vanishes over an interval of time: the first-order conditions leave the
control undetermined there, and a direct transcription's NLP is nearly singular in it.
Its solutions then *chatter*: the control jumps between its bounds and the inside from
one collocation point to the next while the states stay smooth, the control polynomial
between the points is far from any control the states came from, and the refinement's
error estimate (:func:`sstopt.solvers.mesh.interval_errors`) sees an error that no
refinement removes (the Goddard rocket of the catalogue climbed to 2,201 intervals).

The remedy here is the regularisation of the singular arc (D. H. Jacobson, S. B.
Gershwin and M. M. Lele, "Computation of optimal singular controls", IEEE Trans.
Automatic Control 15, 1970, add a penalty of the control on the arc and let it go to
zero), in a form that does not move the singular control itself: a penalty on its
*roughness*,

    ``P = W sum_j (u_{j+1} - u_j)^2 / (tau_{j+1} - tau_j)``   (``u`` in units of its range,
    ``tau`` the normalised time, ``j`` over the arc's consecutive collocation points),

about ``W int (du/dtau)^2 dtau``, which costs a chattering control ``W / dtau`` per
point and the smooth singular control ``W`` times a number of order one.  It is added
only on the intervals between the arc's junctions, which the refinement makes free
knots (so the jumps at the junctions are not penalised).

- :func:`detect` finds the arcs on a solved level: a control that enters ``H``
  linearly, a run of collocation points where the normalised switching function is
  within :data:`DETECT_SWITCHING` and at least :data:`MIN_INTERIOR_POINTS` points
  inside the bounds; the arc runs from its first interior point to its last.
- :func:`mark` puts the arcs on the next mesh (``RadauMesh.singular``) with the
  weight :func:`next_weight` chooses.
- :func:`penalty_terms` and :func:`penalty` define ``P``, once for the CasADi NLP and
  for the numbers: the NLP minimises ``J + P``, and the objective every level reports
  is ``J`` alone (:meth:`~sstopt.solvers.collocation.Transcription.solve` subtracts
  ``P``).

Since ``J(z_P) + P(z_P) <= J(z*) + P(z*)`` at the penalised optimum ``z_P`` and the
optimum ``z*``, the objective the penalty costs, ``J(z_P) - J(z*)``, is at most
``P(z*)``, which for a smooth singular control is ``P(z_P)`` to first order: the
refinement keeps ``P`` below :data:`PENALTY_SHARE` of ``refinement.objective_tol`` (the
weight is lowered, level by level, while it is not: the continuation to zero), and the
answer states it (``checks["singular_penalty"]``).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from .radau import RadauMesh, radau_points
from .singular_arcs import runs

#: A normalised switching function ``|dH/du| span / S`` (the certificate's scale) within
#: this is small enough for a singular arc.  A chattering solution keeps it within a few
#: 1e-3 on its arc (the Goddard rocket: 2.2e-3 on 40 intervals), a bang arc leaves it
#: within a few points of its switch.
DETECT_SWITCHING = 1e-2

#: A control within this fraction of its range of a bound is on it (as for the switches,
#: :func:`sstopt.solvers.mesh.switch_times`).
ON_BOUND = 1e-4

#: Fewest collocation points inside the control bounds that make a singular arc (a
#: bang-bang switch crosses the inside on one or two).
MIN_INTERIOR_POINTS = 5

#: The penalty's first weight, in units of ``refinement.objective_tol``.
FIRST_WEIGHT = 1e3

#: The penalty at an answer must stay below this share of ``refinement.objective_tol``.
PENALTY_SHARE = 0.1


def detect(t: np.ndarray, u: np.ndarray, sigma: np.ndarray, S: float, lower, upper,
           linear, knots, on_bound: float = 1e-2
           ) -> list[tuple[int, float, float, float, float]]:
    """The singular arcs of a solved level: ``(control, t_start, t_end, t_from, t_to)``, s.

    ``t_start`` and ``t_end`` are the junctions (from the first and the last point
    clearly inside the bounds); ``t_from`` and ``t_to`` are the last point on a bound
    before the arc and the first after it (:data:`ON_BOUND`): the switches found between
    them and the arc (the bang arc's end, a control hovering near its bound) are the
    same junction, which the arc's own replaces (:func:`without`).

    Parameters
    ----------
    t : ndarray
        Times of the collocation points, s (n).
    u : ndarray
        Controls there (n_u by n).
    sigma : ndarray
        Switching functions ``dH/du`` there (n_u by n).
    S : float
        The Hamiltonian's scale (:func:`sstopt.solvers.certificate.certify`).
    lower, upper : sequence of float
        Control bounds.
    linear : sequence of int
        The controls that enter ``H`` linearly (the only ones that can be singular).
    knots : ndarray
        The mesh's breakpoints, s: a junction between a bound point and an interior
        one with a knot between them is put on the knot, else mid-way.
    on_bound : float
        A control within this fraction of its range of a bound is not inside for the
        detection: a bang arc ends with its switching function small and its control a
        few 1e-4 off the bound (the catalyst mixing problem), and neither a chattering
        nor a smooth singular control stays that close to it.
    """
    out = []
    lo = np.asarray(lower, float)
    hi = np.asarray(upper, float)
    kn = np.asarray(knots, float)

    def junction(j: int) -> float:
        """Between points j and j + 1 (j = -1: the start)."""
        if j < 0:
            return float(kn[0])
        if j >= t.size - 1:
            return float(kn[-1])
        inside = kn[(kn >= t[j]) & (kn < t[j + 1])]
        return float(inside[-1]) if inside.size else float(0.5 * (t[j] + t[j + 1]))

    for i in linear:
        span = hi[i] - lo[i]
        if not math.isfinite(span) or span <= 0:
            continue
        small = np.abs(sigma[i]) * span / S <= DETECT_SWITCHING
        interior = (u[i] - lo[i] > on_bound * span) & (hi[i] - u[i] > on_bound * span)
        bound = (u[i] - lo[i] <= ON_BOUND * span) | (hi[i] - u[i] <= ON_BOUND * span)
        for a, b in runs(small):
            idx = a + np.flatnonzero(interior[a:b])
            if idx.size < MIN_INTERIOR_POINTS:
                continue
            j0, j1 = int(idx[0]), int(idx[-1])
            before = np.flatnonzero(bound[:j0])
            after = j1 + 1 + np.flatnonzero(bound[j1 + 1:])
            out.append((int(i), junction(j0 - 1), junction(j1),
                        float(t[before[-1]]) if before.size else float(kn[0]),
                        float(t[after[0]]) if after.size else float(kn[-1])))
    return out


def without(times, arcs) -> list[float]:
    """The switch ``times`` with the arcs' junctions for those between ``t_from`` and ``t_to``
    of an arc (:func:`detect`): the chatter inside it is no switch."""
    keep = [s for s in times if not any(f <= s <= z for _i, _a, _b, f, z in arcs)]
    return sorted(keep + [t for _i, a, b, _f, _z in arcs for t in (a, b)])


def next_weight(mesh: RadauMesh, penalty: float, objective_tol: float) -> float:
    """The weight of the next level's penalty: the first, or lowered while ``P`` is too large.

    ``mesh`` is the level just solved, ``penalty`` its ``P``.  A level without arcs starts
    at :data:`FIRST_WEIGHT` times ``objective_tol``; one whose ``P`` exceeds
    :data:`PENALTY_SHARE` of it lowers the weight in proportion (with a margin of 2).
    """
    if not mesh.singular or mesh.singular_weight <= 0.0:
        return FIRST_WEIGHT * objective_tol
    w = mesh.singular_weight
    cap = PENALTY_SHARE * objective_tol
    if penalty > cap:
        w *= 0.5 * cap / penalty
    return w


def mark(mesh: RadauMesh, arcs_tau, weight: float) -> RadauMesh:
    """``mesh`` with the arcs ``(control, tau_start, tau_end)`` on its nearest knots."""
    b = mesh.breakpoints
    marks = []
    for i, ta, tb, *_ in arcs_tau:
        ka, kb = int(np.argmin(np.abs(b - ta))), int(np.argmin(np.abs(b - tb)))
        if kb > ka:
            marks.append((int(i), ka, kb))
    if not marks:
        return mesh
    return RadauMesh(mesh.fractions, mesh.degree, mesh.free_knots, tuple(marks), float(weight))


#: Degree of the polynomial a control may follow inside one interval of an arc unpenalised.
SMOOTH_DEGREE = 2


@functools.lru_cache(maxsize=16)
def _rows(d: int) -> tuple[np.ndarray, np.ndarray]:
    """For degree ``d``: the residual ``R`` (d by d) of the least-squares fit of degree
    :data:`SMOOTH_DEGREE` (at most ``d - 2``) through the ``d`` Radau points, and the
    weights ``e`` (d) that extrapolate an interval's control polynomial to its start."""
    c = radau_points(d)
    q = max(0, min(SMOOTH_DEGREE, d - 2))
    V = np.vander(c, q + 1)
    R = np.eye(d) - V @ np.linalg.pinv(V)
    e = np.array([np.prod([(0.0 - c[r]) / (c[j] - c[r]) for r in range(d) if r != j])
                  for j in range(d)])
    return R, e


def penalty_terms(mesh: RadauMesh, idx_u: np.ndarray, u_scale, span
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The penalty as the rows of a sparse matrix ``M``: ``(rows, cols, values, n_rows)``.

    ``P = W |M w|^2``, ``w`` the NLP's variables (``u / u_scale`` for the controls,
    ``idx_u`` their indices, (n_u, n_colloc)), the control in units of its range
    ``span``: on each interval of an arc of ``mesh.singular``, the residual of its
    control values from their least-squares polynomial of degree :data:`SMOOTH_DEGREE`
    (what a smooth control does not have: a chattering one's whole amplitude, a smooth
    one's ``O(h^3)``), and at each knot inside an arc the jump between the left
    interval's last value (on the knot) and the right interval's polynomial there.
    """
    d = mesh.degree
    R, e = _rows(d)
    rows, cols, vals = [], [], []
    n = 0
    for i, ka, kb in mesh.singular:
        f = float(u_scale[i]) / float(span[i])
        for k in range(ka, kb):
            idx = idx_u[i, k * d:(k + 1) * d]
            for r in range(d):
                nz = np.flatnonzero(np.abs(R[r]) > 1e-14)
                rows.extend([n] * nz.size)
                cols.extend(idx[nz].tolist())
                vals.extend((f * R[r, nz]).tolist())
                n += 1
            if k > ka:       # the jump at the knot between intervals k - 1 and k
                rows.extend([n] * (d + 1))
                cols.extend([int(idx_u[i, k * d - 1]), *idx.tolist()])
                vals.extend([f, *(-f * e).tolist()])
                n += 1
    return np.asarray(rows, int), np.asarray(cols, int), np.asarray(vals, float), n


def penalty(w: Any, terms: tuple[np.ndarray, np.ndarray, np.ndarray, int], weight: float
            ) -> Any:
    """``P = W |M w|^2`` at the NLP point ``w`` (a numpy vector, or a CasADi symbol)."""
    rows, cols, vals, n = terms
    if not n:
        return 0.0
    if isinstance(w, np.ndarray):
        r = np.zeros(n)
        np.add.at(r, rows, vals * w[cols])
        return float(weight * np.dot(r, r))
    import casadi as ca

    M = ca.DM.triplet(rows.tolist(), cols.tolist(), vals.tolist(), n, int(w.shape[0]))
    return weight * ca.sumsqr(ca.mtimes(M, w))



def nlp_smoothing(mesh: RadauMesh, idx_u: np.ndarray, problem, w: Any
                  ) -> tuple[Any, tuple | None]:
    """The smoothing an NLP on ``mesh`` carries: ``(P at the symbols w, (terms, weight))``,
    or ``(0, None)`` for a mesh without singular arcs; ``problem`` gives the controls'
    bounds and scales (``u_lower``, ``u_upper``, ``u_scale``), ``idx_u`` their indices in
    ``w``.  The pair is what :meth:`Transcription.solve` takes off the objective."""
    if not mesh.singular:
        return 0.0, None
    span = np.asarray(problem.u_upper, float) - np.asarray(problem.u_lower, float)
    terms = penalty_terms(mesh, idx_u, problem.u_scale, span)
    return penalty(w, terms, mesh.singular_weight), (terms, mesh.singular_weight)

__all__ = ["DETECT_SWITCHING", "FIRST_WEIGHT", "MIN_INTERIOR_POINTS", "PENALTY_SHARE",
           "nlp_smoothing",
           "ON_BOUND", "detect", "mark", "next_weight", "SMOOTH_DEGREE", "penalty", "penalty_terms"]
