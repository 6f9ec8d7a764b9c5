"""The layout of one phase in the Radau NLP, and the symbolic block that fills it.

One phase of a trajectory on a :class:`~sstopt.solvers.radau.RadauMesh` is a
contiguous slice of the NLP's variables ``w`` and two contiguous groups of its
rows ``g``.  :class:`PhaseLayout` owns every index of that slice and those rows
(no other module computes a ``k * (d + 1) + j``); :func:`phase_block` builds the
phase's symbolic expressions inside a given ``w``.

The block API
-------------
Variables of a phase, in this order from the layout's offset ``w0``:

- ``duration / duration_scale`` (1 value; ``time = t0 + tau * duration``);
- the scaled states ``x / x_scale`` at every node, node by node (``n_x`` values per
  node).  Node ``k * (d + 1)`` is the start of interval ``k``, nodes
  ``k * (d + 1) + j`` (``j = 1 .. d``) its Radau points, the last at its end;
- the scaled controls ``u / u_scale`` at every collocation point, point by point;
- the free knots of the mesh (``tau``), if any.

Rows of a phase: from ``g0`` the *dynamics rows* (the collocation defects
``X C - h duration f``, point by point, ``n_x`` per point; then the continuity rows
``x(start of k+1) - x(end of k)``; then the scaled path rows, point by point), and
from ``gk`` the *knot rows* (:func:`_knot_rows`), if the mesh has free knots.

An NLP stacks blocks and its own rows: :func:`phase_block` takes the whole ``w``
(and the parameter vector ``p``) and returns the phase's rows, its Lagrange
integral and its endpoint expressions (``t0``, ``tf``, ``x0``, ``xf`` in physical
units), from which the NLP writes its Mayer cost, boundary functions and links.
The one-phase NLP of :func:`sstopt.solvers.collocation.transcribe` is
``w = [block]`` with ``t0 = 0`` and
``g = [dynamics rows, boundary rows, knot rows]`` (:meth:`PhaseLayout.single`).

The phase is any object with the fields of
:class:`~sstopt.problem.OptimalControlProblem` that a block reads:
``n_x``, ``n_u``, ``n_p``, ``n_path``, ``dynamics``, ``path``, ``lagrange``,
``x_scale``, ``u_scale``, ``path_scale`` and ``tf_guess`` (the duration's scale).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .kernels import kernel
from .radau import RadauMesh, _read_only, radau_matrices, radau_points


@dataclass(frozen=True)
class PhaseLayout:
    """Where one phase's variables and rows sit in the NLP, and how they are indexed.

    Parameters
    ----------
    n_x, n_u, n_path : int
        States, controls and path functions of the phase.
    intervals, degree : int
        The mesh's intervals and Radau points per interval.
    n_knots : int
        Free knots of the mesh (NLP variables after the controls).
    w0 : int
        Index in ``w`` of the phase's first variable (its duration).
    g0 : int
        Index in ``g`` of the phase's first dynamics row (its first defect).
    gk : int
        Index in ``g`` of the phase's first knot row.
    """

    n_x: int
    n_u: int
    n_path: int
    intervals: int
    degree: int
    n_knots: int = 0
    w0: int = 0
    g0: int = 0
    gk: int = 0

    @classmethod
    def single(cls, phase: Any, mesh: RadauMesh) -> PhaseLayout:
        """The layout of the one-phase NLP: the block first in ``w`` and in ``g``, the
        ``phase.n_boundary`` boundary rows after the dynamics rows, the knot rows last."""
        lay = cls(phase.n_x, phase.n_u, phase.n_path, mesh.intervals, mesh.degree,
                  len(mesh.free_knots))
        return dataclasses.replace(lay, gk=lay.n_rows + phase.n_boundary)

    # ---- sizes --------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        """State nodes: each interval's start and its ``degree`` Radau points."""
        return self.intervals * (self.degree + 1)

    @property
    def n_colloc(self) -> int:
        """Collocation (control) points."""
        return self.intervals * self.degree

    @property
    def n_w(self) -> int:
        """Variables of the phase."""
        return 1 + self.n_x * self.n_nodes + self.n_u * self.n_colloc + self.n_knots

    @property
    def n_rows(self) -> int:
        """Dynamics rows of the phase: defects, continuity, path."""
        return (self.n_x * self.n_colloc + self.n_x * (self.intervals - 1)
                + self.n_path * self.n_colloc)

    @property
    def n_knot_rows(self) -> int:
        """Knot rows: two per free knot and control."""
        return 2 * self.n_u * self.n_knots

    # ---- variables ----------------------------------------------------------
    @property
    def idx_duration(self) -> int:
        """Index into ``w`` of the scaled duration."""
        return self.w0

    @functools.cached_property
    def idx_x(self) -> np.ndarray:
        """(n_x, n_nodes) indices into ``w`` of the scaled states."""
        return _read_only(self.w0 + 1 + np.arange(self.n_x * self.n_nodes).reshape(
            self.n_nodes, self.n_x).T)

    @functools.cached_property
    def idx_u(self) -> np.ndarray:
        """(n_u, n_colloc) indices into ``w`` of the scaled controls."""
        start = self.w0 + 1 + self.n_x * self.n_nodes
        return _read_only(start + np.arange(self.n_u * self.n_colloc).reshape(
            self.n_colloc, self.n_u).T)

    @property
    def idx_knots(self) -> np.ndarray:
        """Indices into ``w`` of the free knots (tau), the phase's last variables."""
        return np.arange(self.w0 + self.n_w - self.n_knots, self.w0 + self.n_w)

    # ---- rows ---------------------------------------------------------------
    @functools.cached_property
    def g_defect(self) -> np.ndarray:
        """(n_x, n_colloc) indices into ``g`` of the collocation defects."""
        return _read_only(self.g0 + np.arange(self.n_x * self.n_colloc).reshape(
            self.n_colloc, self.n_x).T)

    @functools.cached_property
    def g_cont(self) -> np.ndarray:
        """(n_x, intervals - 1) indices into ``g`` of the continuity rows."""
        start = self.g0 + self.n_x * self.n_colloc
        return _read_only(start + np.arange(self.n_x * (self.intervals - 1)).reshape(
            self.intervals - 1, self.n_x).T)

    @functools.cached_property
    def g_path(self) -> np.ndarray:
        """(n_path, n_colloc) indices into ``g`` of the path rows."""
        start = self.g0 + self.n_x * self.n_colloc + self.n_x * (self.intervals - 1)
        return _read_only(start + np.arange(self.n_path * self.n_colloc).reshape(
            self.n_colloc, self.n_path).T)

    @property
    def g_knots(self) -> np.ndarray:
        """Indices into ``g`` of the knot rows: per free knot, the left interval's
        ``n_u`` rows then the right one's."""
        return np.arange(self.gk, self.gk + self.n_knot_rows)

    def defect_multipliers(self, lam_g: np.ndarray) -> np.ndarray:
        """Multipliers of the defect rows, (n_x, n_colloc), in the NLP's scaled units."""
        return lam_g[self.g_defect]

    # ---- node and collocation columns (read-only arrays, computed once) ----------
    def interval_nodes(self, k: int) -> slice:
        """Node columns of interval ``k``: its start then its ``degree`` Radau points."""
        return slice(k * (self.degree + 1), (k + 1) * (self.degree + 1))

    def colloc_columns(self) -> np.ndarray:
        """Node columns of the collocation points (node ``k (d + 1) + j``, ``j = 1 .. d``)."""
        return self._columns["colloc"]

    def interval_starts(self) -> np.ndarray:
        """Node column of each interval's start."""
        return self._columns["starts"]

    def interval_ends(self) -> np.ndarray:
        """Node column of each interval's end (its last Radau point)."""
        return self._columns["ends"]

    def unique_nodes(self) -> np.ndarray:
        """Node columns without the duplicated interval starts: ``t0`` then every
        collocation point."""
        return self._columns["unique"]

    @functools.cached_property
    def _columns(self) -> dict[str, np.ndarray]:
        d = self.degree
        starts = np.arange(self.intervals) * (d + 1)
        colloc = (starts[:, None] + np.arange(1, d + 1)[None, :]).ravel()
        return {"starts": _read_only(starts), "ends": _read_only(starts + d),
                "colloc": _read_only(colloc),
                "unique": _read_only(np.concatenate([[0], colloc]))}

    def by_interval(self, a: np.ndarray) -> np.ndarray:
        """Node values ``(..., n_nodes)`` as ``(..., intervals, degree + 1)``."""
        return a.reshape(*a.shape[:-1], self.intervals, self.degree + 1)

    def colloc_by_interval(self, a: np.ndarray) -> np.ndarray:
        """Collocation-point values ``(..., n_colloc)`` as ``(..., intervals, degree)``."""
        return a.reshape(*a.shape[:-1], self.intervals, self.degree)


@dataclass
class PhaseBlock:
    """The symbolic expressions of one phase (:func:`phase_block`).

    Attributes
    ----------
    layout : PhaseLayout
        Where the block sits.
    rows : list
        The dynamics rows (defects, continuity, path), to stack at ``layout.g0``.
    knot_rows : list
        The knot rows (empty without free knots), to stack at ``layout.gk``.
    lagrange : casadi expression or None
        The phase's Lagrange integral by the Radau quadrature (None without one).
    t0, duration, tf : casadi expression or float
        Start time, duration and end time ``t0 + duration``, s.
    x0, xf : casadi expression
        States at the phase's start and end, physical units.
    """

    layout: PhaseLayout
    rows: list
    knot_rows: list
    lagrange: Any
    t0: Any
    duration: Any
    tf: Any
    x0: Any
    xf: Any


def phase_block(phase: Any, mesh: RadauMesh, w, p, layout: PhaseLayout,
                t0: Any = None, kernel_mode: str | None | bool = False) -> PhaseBlock:
    """Build the collocation block of ``phase`` on ``mesh`` inside the NLP vector ``w``.

    Parameters
    ----------
    phase : OptimalControlProblem or alike
        The phase's functions and scales (see the module docstring).
    mesh : RadauMesh
        Its mesh (``layout.intervals``, ``layout.degree`` and ``layout.n_knots`` match it).
    w, p : casadi.MX or casadi.SX
        The whole NLP's variables and its parameter vector.
    layout : PhaseLayout
        Where the block sits in ``w`` and ``g``.
    t0 : casadi expression or float, optional
        The phase's start time, s; None (default) for 0, the single-phase clock (then
        ``tf`` is the duration itself, no addition in the graph).
    kernel_mode : False, None or str, optional
        False (default): the phase's functions as ``SX`` functions.  Otherwise the
        compile mode (None: ``$SSTOPT_COMPILE``) in which they are compiled kernels
        (:func:`sstopt.solvers.kernels.kernel`): the same numbers, faster in CasADi's
        virtual machine.

    Returns
    -------
    PhaseBlock
    """
    lay = layout
    d, K = mesh.degree, mesh.intervals
    nx, nu, n_colloc, n_nodes = phase.n_x, phase.n_u, lay.n_colloc, lay.n_nodes
    C, B = radau_matrices(d)
    xs = ca.DM(np.asarray(phase.x_scale, float))
    fun = _scaled_functions(phase)
    if kernel_mode is not False:
        fun = {k: kernel(f, mode=kernel_mode) for k, f in fun.items()}

    duration = w[lay.idx_duration] * phase.tf_guess
    tf = duration if t0 is None else t0 + duration
    x_at = lay.w0 + 1
    u_at = x_at + nx * n_nodes
    Xall = ca.reshape(w[x_at:u_at], nx, n_nodes)
    Uc = ca.reshape(w[u_at:u_at + nu * n_colloc], nu, n_colloc)
    Xc = Xall[:, lay.colloc_columns().tolist()]
    P = ca.repmat(p, 1, n_colloc)

    # the dynamics at all collocation points with one mapped call
    F = fun["f"].map(n_colloc)(Xc, Uc, P)

    # collocation: dX/dtau at the Radau points equals h_k duration f; the block-diagonal
    # differentiation matrix over all intervals, applied in one product
    Dbig = np.zeros((n_nodes, n_colloc))
    hvec = np.repeat(np.asarray(mesh.fractions), d)
    for k in range(K):
        Dbig[lay.interval_nodes(k), k * d:(k + 1) * d] = C
    hrow = ca.DM(hvec).T
    if lay.n_knots:
        # interval lengths from the breakpoints, some of them variables (free knots)
        bp = [ca.DM(v) for v in mesh.breakpoints]
        for j, i in enumerate(mesh.free_knots):
            bp[i] = w[int(lay.idx_knots[j])]
        hrow = ca.repmat(ca.vertcat(*[bp[k + 1] - bp[k] for k in range(K)]).T, d, 1)
        hrow = ca.reshape(hrow, 1, n_colloc)
    defect = Xall @ ca.sparsify(ca.DM(Dbig)) - duration * F * ca.repmat(hrow, nx, 1)
    rows = [ca.vec(defect)]
    if K > 1:
        rows.append(ca.vec(Xall[:, lay.interval_starts()[1:].tolist()]
                           - Xall[:, lay.interval_ends()[:-1].tolist()]))
    if phase.n_path:
        rows.append(ca.vec(fun["g"].map(n_colloc)(Xc, Uc, P)))

    lagrange = None
    if phase.lagrange is not None:
        # Radau quadrature: integral of L dt = duration sum_k h_k sum_j B_j L(x_kj, u_kj)
        weights = hrow * ca.DM(np.tile(B, K)).T
        lagrange = duration * ca.mtimes(weights, fun["L"].map(n_colloc)(Xc, Uc, P).T)
    knot_rows = [_knot_rows(Uc, mesh)] if lay.n_knots else []
    return PhaseBlock(layout=lay, rows=rows, knot_rows=knot_rows, lagrange=lagrange,
                      t0=0.0 if t0 is None else t0, duration=duration, tf=tf,
                      x0=Xall[:, 0] * xs, xf=Xall[:, -1] * xs)


def _knot_rows(Uc, mesh: RadauMesh):
    """At a free knot, the controls at the two Radau points next to it continue their
    intervals' other points: a switch happens at the knot, not one point off it.

    Without these rows, the point at the end of the left interval (which sits
    on the knot) or the first point of the right interval, where the switching
    function is nearly zero, can take the other arc's value and bend the state
    polynomial of its whole interval, a discretisation artefact that seems to
    beat the optimum.
    """
    d = mesh.degree
    c = radau_points(d)

    def basis(nodes, at):
        out = np.ones(nodes.size)
        for j in range(nodes.size):
            for r in range(nodes.size):
                if r != j:
                    out[j] *= (at - nodes[r]) / (nodes[j] - nodes[r])
        return ca.DM(out)

    last = basis(c[:d - 1], c[d - 1])              # the end point from the others
    first = basis(c[1:], c[0])                     # the first point from the others
    rows = []
    for i in mesh.free_knots:
        left = Uc[:, (i - 1) * d:i * d]
        right = Uc[:, i * d:(i + 1) * d]
        rows.append(left[:, d - 1] - left[:, :d - 1] @ last)
        rows.append(right[:, 0] - right[:, 1:] @ first)
    return ca.vec(ca.horzcat(*rows))


def _scaled_functions(phase: Any) -> dict[str, ca.Function]:
    """Dynamics, path and running cost in scaled variables, one ``SX`` function each."""
    xs = ca.DM(np.asarray(phase.x_scale, float))
    us = ca.DM(np.asarray(phase.u_scale, float))
    xsym = ca.SX.sym("x", phase.n_x)
    usym = ca.SX.sym("u", phase.n_u)
    psym = ca.SX.sym("p", phase.n_p)
    x, u = xsym * xs, usym * us
    out = {"f": ca.Function("f", [xsym, usym, psym], [phase.dynamics(x, u, psym) / xs])}
    if phase.n_path:
        ps = ca.DM(np.asarray(phase.path_scale, float))
        out["g"] = ca.Function("g", [xsym, usym, psym], [phase.path(x, u, psym) / ps])
    if phase.lagrange is not None:
        out["L"] = ca.Function("L", [xsym, usym, psym], [phase.lagrange(x, u, psym)])
    return out


__all__ = ["PhaseBlock", "PhaseLayout", "phase_block"]
