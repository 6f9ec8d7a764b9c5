"""A certificate of optimality from the necessary conditions (Pontryagin's minimum principle).

The costates come from the NLP multipliers of a Legendre-Gauss-Radau
transcription (the costate mapping of Garg, Patterson, Hager, Rao et al.,
Automatica 46, 2010, and Comput. Optim. Appl. 49, 2011): the multiplier of
the collocation defect at a Radau point, divided by its quadrature weight,
estimates ``lambda`` there; bound and path multipliers, divided by the
weight times the interval length, estimate the multipliers per unit time.
With ``H = lambda^T f + L`` (minimum form) the certificate checks, node by
node:

- **control stationarity / switching sign**: ``dH/du = 0`` where the control
  is inside its box; on the lower bound ``dH/du >= 0``, on the upper bound
  ``dH/du <= 0`` (the sign that keeps it there); ``H`` augmented with the
  path multipliers ``mu^T g`` where a path constraint depends on ``u``;
- **pointwise minimum**: the control minimises ``H`` over its feasible set
  (sampled on a grid): the box, or where path functions depend on the
  control, the box within their limits, ``U(x)`` (:mod:`.feasible_set`;
  ``feasible_set`` in the result names the set), at the nodes where no path
  constraint the set does not describe is active.  This is the
  part of the minimum principle the NLP's own first-order conditions do not
  imply: a poor local solution that rides a bound where ``H`` is lower
  elsewhere fails it;
- **path multipliers**: the right sign, and complementarity ``mu (g - g_ub) = 0``;
- **singular arcs** (:mod:`.singular_arcs`): where a control that enters ``H``
  linearly stays inside its bounds with ``dH/du = 0``, the generalised
  Legendre-Clebsch condition (``singular_arc`` in the result: the arcs, the
  switching function and ``D(H_u)`` on them);
- **Hamiltonian**: constant along the trajectory (the problems here are
  autonomous) and, where ``tf`` is free and not on a bound, equal to
  ``-dphi/dtf`` (transversality).

Every violation is normalised by the scale of the Hamiltonian's terms,
``S = max_t sum_i |lambda_i f_i|`` (times the control range for a
derivative with respect to ``u``), so the figures are dimensionless and
comparable between problems; a node is named by its time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..numeric import median
from ..problem.functions import hamiltonian, shared_functions
from ..problem.ocp import OptimalControlProblem
from . import feasible_set, singular_arcs
from .options import CertificateOptions

#: Grid points per control dimension for the pointwise minimisation of H.
GRID_POINTS = 41

#: Largest grid (all control dimensions together) for the pointwise minimisation.
MAX_GRID = 4096

#: A control within this fraction of its range of a bound is "on the bound".
ON_BOUND = 1e-4


@dataclass(frozen=True)
class NodeData:
    """Everything the certificate needs at the collocation points, physical units.

    Parameters
    ----------
    t : ndarray
        Times of the collocation points, s (n).
    x, u : ndarray
        States (n_x by n) and controls (n_u by n).
    lam : ndarray
        Costates ``dJ/dx`` (n_x by n).
    nu_u : ndarray
        Control-bound multipliers per unit time (n_u by n): positive where
        the upper bound holds the control, negative at the lower bound.
    mu_path : ndarray
        Path-constraint multipliers per unit time (n_path by n), same sign
        convention (positive at an active upper bound).
    tf : float
        Final time, s.
    tf_free : bool
        True when ``tf`` is free and not on a bound (transversality applies).
    dphi_dtf : float
        ``dphi/dtf`` of the objective at the solution.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    nu_u: np.ndarray
    mu_path: np.ndarray
    tf: float
    tf_free: bool
    dphi_dtf: float = 0.0
    #: Evaluations of the certificate's functions at these nodes (:func:`_at_nodes`), so
    #: that the switching function of the refinement and the certificate share them; not
    #: an argument (a ``dataclasses.replace`` copy starts with none).
    evaluations: dict = field(default_factory=dict, init=False, compare=False, repr=False)


# The functions below are called on matrices of n columns, one point each: CasADi then
# evaluates them column by column, as ``f.map(n)`` would, without building a mapped
# function per call; the pointwise minimisation's grid evaluates H alone (half the
# operations of H with its derivative).


def _functions(pr: OptimalControlProblem) -> dict[str, ca.Function]:
    """Compiled ``H``, ``dH/du`` and path functions of a problem (kept per structure).

    Problems of one ``structure_key`` share them (:mod:`sstopt.problem.functions`);
    without one, they are kept with the dynamics and used again only while the
    other functions that shape H and the transversality condition are the same objects.
    """
    store = shared_functions(pr)
    parts = (pr.objective, pr.path, pr.lagrange, pr.boundary)
    hit = store.get("certificate")
    if (hit is not None and hit["shape"] == (pr.n_x, pr.n_u, pr.n_p, pr.n_path)
            and (pr.structure_key is not None
                 or all(a is b for a, b in zip(hit["parts"], parts, strict=True)))):
        return hit
    x, u, p, lam, f, L, H = hamiltonian(pr)
    terms = ca.sum1(ca.fabs(lam * f)) + ca.fabs(L)
    out: dict[str, Any] = {
        "shape": (pr.n_x, pr.n_u, pr.n_p, pr.n_path),
        "parts": parts,
        "H": ca.Function("H", [x, u, lam, p], [H, ca.jacobian(H, u).T, terms]),
        # H alone, for the grid of the pointwise minimisation (half the operations)
        "H_value": ca.Function("H_value", [x, u, lam, p], [H]),
    }
    if pr.n_path:
        g = ca.vertcat(pr.path(x, u, p))
        out["g"] = ca.Function("g", [x, u, p], [g, ca.jacobian(g, u)])
    xf, x0, tf = ca.SX.sym("xf", pr.n_x), ca.SX.sym("x0", pr.n_x), ca.SX.sym("tf")
    out["dphi_dtf"] = ca.Function("dphi", [xf, tf], [ca.jacobian(pr.objective(xf, tf), tf)])
    if pr.n_boundary:
        b = ca.vertcat(pr.boundary(x0, xf, tf, p))
        out["db_dtf"] = ca.Function("db", [x0, xf, tf, p], [ca.jacobian(b, tf)])
    store["certificate"] = out
    return out


def _grid(pr: OptimalControlProblem) -> np.ndarray:
    """Sample points of the control box (n_u by m) for the pointwise minimisation."""
    lo = np.asarray(pr.u_lower, float)
    hi = np.asarray(pr.u_upper, float)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return np.zeros((pr.n_u, 0))
    per = max(2, min(GRID_POINTS, int(round(MAX_GRID ** (1.0 / pr.n_u)))))
    axes = [np.linspace(lo[i], hi[i], per) for i in range(pr.n_u)]
    return np.array([a.ravel() for a in np.meshgrid(*axes, indexing="ij")])


def _at_nodes(pr: OptimalControlProblem, nodes: NodeData, name: str) -> tuple[np.ndarray, ...]:
    """The outputs of ``_functions(pr)[name]`` ("H" or "g") at the nodes (read-only arrays).

    Evaluated once per node set, function and parameter values (kept in
    ``nodes.evaluations``): :func:`switching_function` and :func:`certify` read the same.
    """
    fn = _functions(pr)[name]
    pv = np.asarray(pr.parameter_values, float)
    key = (name, pv.tobytes())
    hit = nodes.evaluations.get(key)
    if hit is not None and hit[0] is fn:
        return hit[1]
    args = (nodes.x, nodes.u, nodes.lam, pv) if name == "H" else (nodes.x, nodes.u, pv)
    out = tuple(np.asarray(v) for v in fn(*args))
    for a in out:
        a.flags.writeable = False
    nodes.evaluations[key] = (fn, out)
    return out


def switching_function(pr: OptimalControlProblem, nodes: NodeData) -> np.ndarray:
    """``dH/du`` at every collocation point (n_u by n), with ``mu^T dg/du`` of the path rows."""
    n = nodes.t.size
    sigma = _at_nodes(pr, nodes, "H")[1].copy()
    if pr.n_path:
        gu = _at_nodes(pr, nodes, "g")[1].reshape(pr.n_path, n, pr.n_u)
        sigma = sigma + np.einsum("pn,pnu->un", nodes.mu_path, gu)
    return sigma


def hamiltonian_scale(pr: OptimalControlProblem, nodes: NodeData) -> float:
    """``S = max_t sum_i |lambda_i f_i|`` (plus ``|L|``): the certificate's normalisation."""
    terms = _at_nodes(pr, nodes, "H")[2]
    S = float(np.max(terms)) if nodes.t.size else 0.0
    return S if S > 0.0 else 1.0


def linear_controls(pr: OptimalControlProblem) -> tuple[int, ...]:
    """The controls that enter ``H`` linearly (``d2H/du2 = 0``: they may be singular)."""
    store = _functions(pr)
    if "linear" not in store:
        x, u, p, lam, f, L, H = hamiltonian(pr)
        store["linear"] = tuple(i for i in range(pr.n_u)
                                if not ca.depends_on(ca.gradient(H, u[i]), u[i]))
    return store["linear"]


def certify(pr: OptimalControlProblem, nodes: NodeData,
            options: CertificateOptions | None = None) -> dict[str, Any]:
    """Check the minimum principle at every collocation point.

    Returns
    -------
    dict
        ``passed`` (bool), ``worst`` (largest normalised violation),
        ``where`` (the condition and time of the worst), ``reason`` (the
        condition that failed, when it did), and per condition
        (``stationarity``, ``bound_sign``, ``pointwise_min``, ``path_sign``,
        ``complementarity``, ``hamiltonian_constant``, ``transversality``)
        its worst value and time, plus ``H_scale`` and the fraction of
        points with the control on a bound (``control_on_bounds_fraction``).
    """
    o = options or CertificateOptions()
    n = nodes.t.size
    Hv, Hu, _terms = _at_nodes(pr, nodes, "H")
    Hv = Hv.ravel()
    S = hamiltonian_scale(pr, nodes)
    lo = np.asarray(pr.u_lower, float)[:, None]
    hi = np.asarray(pr.u_upper, float)[:, None]
    span = np.where(np.isfinite(hi - lo), hi - lo, np.asarray(pr.u_scale, float)[:, None])
    at_lo = np.isfinite(lo) & (nodes.u - lo <= ON_BOUND * span)
    at_hi = np.isfinite(hi) & (hi - nodes.u <= ON_BOUND * span)
    active = np.zeros((0, n), bool)         # per path row: within path_active of a bound
    sigma = Hu.copy()                       # dH/du, augmented with mu^T dg/du
    res: dict[str, tuple[float, int]] = {}
    if pr.n_path:
        path_res, active, sigma = _path_checks(pr, nodes, sigma, S, o)
        res.update(path_res)
    sn = sigma * span / S
    interior = ~(at_lo | at_hi)
    res["stationarity"] = _worst(np.where(interior, np.abs(sn), 0.0).max(axis=0))
    res["bound_sign"] = _worst(np.maximum(np.where(at_lo, -sn, 0.0),
                                          np.where(at_hi, sn, 0.0)).max(axis=0))
    rows = _control_rows(pr)
    used_set = feasible_set.BOX_AND_PATH if rows.size else feasible_set.BOX
    # skipped: nodes on an active limit that the feasible set does not describe
    gap = _pointwise_gap(pr, nodes, Hv, ~np.delete(active, rows, axis=0).any(axis=0))
    if gap is not None:
        res["pointwise_min"] = _worst(gap / S)
    arc = _singular_arc(pr, nodes, sigma, interior, S, span, o.tol)
    if arc is not None:
        res["legendre_clebsch"] = (max(0.0, -arc["legendre_clebsch"]),
                                   int(np.argmin(np.abs(nodes.t - arc["legendre_clebsch_t"]))))
    if n > 1:
        ref = -nodes.dphi_dtf if nodes.tf_free else median(Hv)
        dev = np.abs(Hv - ref) / S
        res["hamiltonian_constant"] = _worst(np.abs(Hv - median(Hv)) / S)
        if nodes.tf_free:
            res["transversality"] = (float(dev[-1]), n - 1)
    out: dict[str, Any] = {k: {"value": v, "t": float(nodes.t[i]) if n else math.nan}
                           for k, (v, i) in res.items()}
    name, (worst, iw) = max(res.items(), key=lambda kv: kv[1][0]) if res else ("", (0.0, 0))
    out.update(worst=worst, where=f"{name} at t = {nodes.t[iw]:.6g} s" if n else "",
               passed=bool(worst <= o.tol), tol=o.tol, H_scale=S,
               control_on_bounds_fraction=float((at_lo | at_hi).mean()) if n else 0.0,
               feasible_set=used_set)
    if arc is not None:
        out["singular_arc"] = arc
    if not out["passed"]:
        out["reason"] = _REASONS.get(name, name)
    return out


def _path_checks(pr, nodes: NodeData, sigma, S: float, o: CertificateOptions):
    """Sign and complementarity of the path multipliers; active points; augmented dH/du."""
    n = nodes.t.size
    g, gu = _at_nodes(pr, nodes, "g")
    gu = gu.reshape(pr.n_path, n, pr.n_u)
    sigma = sigma + np.einsum("pn,pnu->un", nodes.mu_path, gu)
    ps = np.asarray(pr.path_scale, float)[:, None]
    ub = np.asarray(pr.path_upper, float)[:, None]
    lb = np.asarray(pr.path_lower, float)[:, None]
    slack_hi = (ub - g) / ps
    slack_lo = (g - lb) / ps
    active = (slack_hi <= o.path_active) | (slack_lo <= o.path_active)
    # mu scaled to a Hamiltonian-sized term: mu * g_scale / S; positive at an upper bound
    mu_n = nodes.mu_path * ps / S
    wrong = np.maximum(np.where(np.isfinite(lb), 0.0, -mu_n), 0.0)
    wrong = np.maximum(wrong, np.where(np.isfinite(ub), 0.0, mu_n))
    comp = np.maximum(np.maximum(mu_n, 0.0) * np.minimum(slack_hi, 1.0),
                      np.maximum(-mu_n, 0.0) * np.minimum(slack_lo, 1.0))
    return ({"path_sign": _worst(wrong.max(axis=0)),
             "complementarity": _worst(comp.max(axis=0))}, active, sigma)


def _singular_arc(pr, nodes: NodeData, sigma, interior, S: float, span, tol: float):
    """:func:`~.singular_arcs.singular_arc_check` where a control may be singular, else None.

    Its functions are built (once per structure) only when some control is inside its
    bounds with a vanishing switching function on enough consecutive points.
    """
    flat = interior & (np.abs(sigma * span / S) <= tol)
    if not any(len(r) and max(b - a for a, b in r) >= singular_arcs.MIN_ARC_POINTS
               for r in (singular_arcs.runs(row) for row in flat)):
        return None
    store = _functions(pr)
    if "glc" not in store:
        store["glc"] = singular_arcs.glc_functions(pr)
    return singular_arcs.singular_arc_check(pr, nodes.t, nodes.x, nodes.u, nodes.lam, sigma,
                                            interior, S, span, tol, store["glc"])


def _control_rows(pr: OptimalControlProblem) -> np.ndarray:
    """The path rows that depend on the control (they shape the feasible set ``U(x)``)."""
    if not pr.n_path:
        return np.zeros(0, int)
    return feasible_set.control_rows(_functions(pr)["g"])


def _pointwise_gap(pr, nodes: NodeData, Hv: np.ndarray, where: np.ndarray):
    """``H(u) - min_v H(v)`` over the feasible controls (sampled) at the points ``where``.

    The feasible set is the box, or with path functions of the control ``U(x)``,
    the box within their limits (:mod:`.feasible_set`).  The gap is 0 elsewhere,
    and None when the box is unbounded (no grid) or no point qualifies.
    """
    grid = _grid(pr)
    if not grid.shape[1] or not np.any(where):
        return None
    fun = _functions(pr)
    rows = _control_rows(pr)
    m = grid.shape[1]
    idx = np.flatnonzero(where)
    pv = np.asarray(pr.parameter_values, float)
    Hg = _outer_hamiltonian(pr, nodes.x[:, idx], nodes.lam[:, idx], grid, pv)
    if Hg is None:
        X = np.repeat(nodes.x[:, idx], m, axis=1)
        Lm = np.repeat(nodes.lam[:, idx], m, axis=1)
        Ug = np.tile(grid, (1, idx.size))
        Hg = grid_hamiltonian(pr, X, Ug, Lm, pv).reshape(idx.size, m)
    best = Hg.min(axis=1)
    if rows.size:
        lb = np.asarray(getattr(pr, "path_lower", None) or [-math.inf] * pr.n_path, float)
        ub = np.asarray(pr.path_upper, float)
        best = np.minimum(Hv[idx], feasible_set.restricted_minimum(   # u itself is in U(x)
            fun["g"], rows, lb[rows], ub[rows], nodes.x[:, idx], grid, Hg, pv,
            lambda k, U: fun["H_value"](nodes.x[:, idx[k]], U, nodes.lam[:, idx[k]], pv)))
    gap = np.zeros(nodes.t.size)
    gap[idx] = np.maximum(Hv[idx] - best, 0.0)
    return gap


#: Points on which :func:`grid_hamiltonian` compares its numpy values with CasADi's.
SPOT_CHECK_POINTS = 64


def grid_hamiltonian(pr: OptimalControlProblem, X: np.ndarray, U: np.ndarray, Lm: np.ndarray,
                     pv: np.ndarray) -> np.ndarray:
    """``H = lambda^T f(x, u)`` at every column of ``X``, ``U``, ``Lm`` (many points at once).

    Through the problem's ``numeric_dynamics`` on whole arrays when it has one that
    evaluates arrays (the ascent's models do: one definition of the physics for numpy
    and CasADi), no running cost, and its values agree with the CasADi Hamiltonian to
    1e-10 on the first :data:`SPOT_CHECK_POINTS` points; else the CasADi function on
    every point (the numpy path evaluates the whole grid in one vectorised call).
    """
    fun = _functions(pr)
    nd = pr.numeric_dynamics
    k = min(SPOT_CHECK_POINTS, X.shape[1])
    if nd is not None and pr.lagrange is None and X.shape[1] > 2 * k:
        try:
            with np.errstate(all="ignore"):
                f = np.asarray(nd(X, U), float)
        except Exception:  # noqa: BLE001 - a scalar-only numeric_dynamics: use CasADi
            f = None
        if f is not None and f.shape == X.shape:
            H = np.sum(Lm * f, axis=0)
            if _agrees(H[:k], fun["H_value"](X[:, :k], U[:, :k], Lm[:, :k], pv)):
                return H
    return np.asarray(fun["H_value"](X, U, Lm, pv)).ravel()


def _outer_hamiltonian(pr: OptimalControlProblem, x: np.ndarray, lam: np.ndarray,
                       grid: np.ndarray, pv: np.ndarray) -> np.ndarray | None:
    """``H`` at every node (columns of ``x``, ``lam``) and grid control (columns of ``grid``).

    The grid of :func:`grid_hamiltonian` (every node repeated for every control), with
    ``numeric_dynamics`` evaluated on broadcast arrays instead: states ``(n_x, n, 1)``
    against controls ``(n_u, 1, m)``, so that what depends on the state alone (atmosphere,
    speed, thrust) is computed once per node rather than once per grid point; each
    element is the same arithmetic as on the repeated columns.  Checked against the CasADi
    Hamiltonian on the first :data:`SPOT_CHECK_POINTS` points to 1e-10, as
    :func:`grid_hamiltonian` checks its own; None when the problem's ``numeric_dynamics``
    does not broadcast (or disagrees, or there is a running cost): use that function.
    """
    nd = pr.numeric_dynamics
    n, m = x.shape[1], grid.shape[1]
    if nd is None or pr.lagrange is not None or n * m <= 2 * SPOT_CHECK_POINTS:
        return None
    try:
        with np.errstate(all="ignore"):
            f = np.asarray(nd(x[:, :, None], grid[:, None, :]), float)
    except Exception:  # noqa: BLE001 - a numeric_dynamics that does not broadcast
        return None
    if f.shape != (pr.n_x, n, m):
        return None
    H = np.sum(lam[:, :, None] * f, axis=0)                       # (n, m)
    k = SPOT_CHECK_POINTS
    rows, cols = np.divmod(np.arange(k), m)                       # the first k grid points
    ref = _functions(pr)["H_value"](x[:, rows], grid[:, cols], lam[:, rows], pv)
    return H if _agrees(H[rows, cols], ref) else None


def _agrees(H: np.ndarray, ref) -> bool:
    """True when the numpy Hamiltonian ``H`` matches CasADi's ``ref`` on the spot-check
    points: all finite, within 1e-10 of the largest ``|ref|``."""
    ref = np.asarray(ref).ravel()
    size = float(np.max(np.abs(ref))) if np.all(np.isfinite(ref)) else math.nan
    return bool(np.all(np.isfinite(H)) and math.isfinite(size)
                and np.max(np.abs(H - ref)) <= 1e-10 * max(size, 1e-300))


def node_data(tr, res) -> NodeData:
    """The certificate's inputs from a Radau transcription and its NLP solution.

    ``tr`` is a :class:`~sstopt.solvers.collocation.Transcription`, ``res``
    its :class:`~sstopt.solvers.collocation.NLPResult`.  The defect rows of
    the NLP are ``X C - h tf f`` in scaled states, so their multiplier is
    ``-B_j lambda_j`` (``B_j`` the Radau weight on [0, 1]); bound and path
    rows act once per point, so their multipliers divided by ``h tf B_j``
    are per unit time.
    """
    from .radau import radau_matrices

    pr, lay = tr.problem, tr.layout
    d, K = lay.degree, lay.intervals
    _C, B = radau_matrices(d)
    tf, x_nodes, u = tr.unpack(res.w)
    Bj = np.tile(B, K)
    h = np.repeat(np.asarray(tr.mesh.fractions, float), d)
    xs = np.asarray(pr.x_scale, float)[:, None]
    us = np.asarray(pr.u_scale, float)[:, None]
    lam = -lay.defect_multipliers(res.lam_g) / Bj[None, :] / xs
    w = h * tf * Bj
    nu = res.lam_w[lay.idx_u] / us / w[None, :]
    if pr.n_path:
        mu = res.lam_g[lay.g_path] / np.asarray(pr.path_scale, float)[:, None] / w[None, :]
    else:
        mu = np.zeros((0, K * d))
    fun = _functions(pr)
    pv = np.asarray(pr.parameter_values, float)
    dphi_dtf = float(fun["dphi_dtf"](x_nodes[:, -1], tf))
    if "db_dtf" in fun:
        # boundary functions b(x0, xf, tf, p) enter the transversality condition too
        nu_b = res.lam_g[tr.g_boundary] / np.asarray(pr.boundary_scale, float)
        dphi_dtf += float(nu_b @ np.asarray(fun["db_dtf"](x_nodes[:, 0], x_nodes[:, -1], tf,
                                                          pv)).ravel())
    free = (tf > pr.tf_lower * (1 + 1e-6) + 1e-12) and (tf < pr.tf_upper * (1 - 1e-6))
    return NodeData(t=tr.tau_colloc * tf, x=x_nodes[:, lay.colloc_columns()], u=u, lam=lam, nu_u=nu,
                    mu_path=mu, tf=tf, tf_free=bool(free), dphi_dtf=dphi_dtf)


_REASONS = {
    "stationarity": "dH/du is not zero where the control is inside its bounds",
    "bound_sign": "the control sits on a bound where the switching function dH/du pushes it "
                  "inside",
    "pointwise_min": "the control does not minimise the Hamiltonian over its feasible set",
    "path_sign": "a path-constraint multiplier has the wrong sign",
    "complementarity": "a path-constraint multiplier is not zero where the constraint is "
                       "inactive",
    "hamiltonian_constant": "the Hamiltonian is not constant along the trajectory",
    "transversality": "H(tf) + dphi/dtf is not zero (free final time)",
    "legendre_clebsch": "the generalised Legendre-Clebsch condition fails on a singular arc",
}


def _worst(v: np.ndarray) -> tuple[float, int]:
    """Largest value and its index (0, 0 for an empty array)."""
    if v.size == 0:
        return 0.0, 0
    i = int(np.argmax(v))
    return float(v[i]), i


__all__ = ["NodeData", "certify", "grid_hamiltonian", "hamiltonian_scale", "linear_controls",
           "node_data", "switching_function"]
