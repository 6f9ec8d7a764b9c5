"""Shooting on the canonical (state-costate) system of an optimal-control problem.

This is the numerical core of the seed's indirect method (appendix A).  From
the problem's one definition of the dynamics ``f(x, u, p)`` it derives, with
CasADi's automatic differentiation,

* the Hamiltonian ``H = lambda^T f`` (no running cost: Mayer form),
* the adjoint equations ``d lambda/dt = -dH/dx``,
* the control equation ``dH/du = 0`` and its second derivative ``d2H/du2``,

and builds one compiled function that integrates states and costates from
``t0`` with a fixed-step fourth-order Runge-Kutta scheme, the control being
found at every stage by a safeguarded Newton iteration on ``dH/du = 0``
started from the previous value (from ``u_start``, 1 deg, at ``t0``).  The
Jacobian of the shooting residuals (the seed's state-transition matrix
product, eq. A.1.6) comes from CasADi's forward AD through that integrator.

Two parametrisations of the trajectory are supported:

* ``"time"``: ``t = L sigma`` with ``sigma`` in [0, 1] and the final time
  ``L = tf`` an unknown, closed by ``H(tf) + dphi/dtf = 0``.
* ``"stop"``: the seed's stopping condition (appendix A.2).  A state
  ``x_s`` that rises monotonically (the heat load ``Q`` of the ascent) is
  the independent variable, ``x_s = x_s(0) + (L - x_s(0)) sigma``, so the
  integration ends exactly when ``x_s`` reaches ``L = C_Q``; time becomes a
  state with ``dt/dsigma = (L - x_s(0)) / f_s``.  ``L`` is either given
  (``Q(tf) = C_Q`` imposed, as in the seed) or an unknown closed by the
  transversality condition of a free ``x_s``.

Unknowns and residuals are scaled: ``x_bar = x / S`` and ``lambda_bar =
lambda S`` with the scales ``S`` (the seed's non-dimensional variables for
the ascent), so ``lambda_bar_W(tf) = -1`` for ``J = -W(tf)/W0`` as in the
seed's (A.1.5).  Residuals are, at the end of the integration:
``x_bar_i - target_bar_i`` for each fixed final state (the stopping state
excepted), ``lambda_bar_i - dphi/dx_bar_i`` for each free one, and
``(H + dphi/dtf) T`` with ``T`` a time scale.  Multiple shooting splits the
integration into segments whose initial states and costates become
unknowns, with continuity residuals.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..problem.ocp import OptimalControlProblem

__all__ = ["Canonical", "NewtonResult", "ShootingLayout", "Shooter", "damped_newton",
           "shooter_for"]


# ----------------------------------------------------------------------
# The canonical system, derived by AD from problem.dynamics
# ----------------------------------------------------------------------
@dataclass
class Canonical:
    """Symbolic Hamiltonian system of an :class:`OptimalControlProblem`.

    Attributes
    ----------
    problem : OptimalControlProblem
        The problem (its ``dynamics`` and ``objective`` are the only model input).
    rhs : casadi.Function
        ``rhs(x, lam, u, p) -> (f, -dH/dx)``, physical units per second.
    control_eq : casadi.Function
        ``control_eq(x, lam, u, p) -> (dH/du, d2H/du2)``.
    hamiltonian : casadi.Function
        ``hamiltonian(x, lam, u, p) -> H`` (units of J per second).
    terminal : casadi.Function
        ``terminal(xf, tf) -> (phi, dphi/dx, dphi/dtf)``.
    diagnostics : casadi.Function
        ``diagnostics(x, lam, u, p) -> (H, dH/du, d2H/du2, dH/dp)`` (for checks and
        ``dJ*/dp = integral of dH/dp dt``).
    """

    problem: OptimalControlProblem
    rhs: ca.Function
    control_eq: ca.Function
    hamiltonian: ca.Function
    terminal: ca.Function
    diagnostics: ca.Function

    @classmethod
    def of(cls, problem: OptimalControlProblem) -> Canonical:
        """Derive the canonical system of ``problem`` (SX symbols, exact derivatives)."""
        nx, nu, npar = problem.n_x, problem.n_u, problem.n_p
        x = ca.SX.sym("x", nx)
        lam = ca.SX.sym("lam", nx)
        u = ca.SX.sym("u", nu)
        p = ca.SX.sym("p", npar)
        f = ca.vertcat(problem.dynamics(x, u, p))
        H = ca.dot(lam, f)
        Hx = ca.gradient(H, x)
        Hu = ca.gradient(H, u)
        Huu = ca.jacobian(Hu, u)
        xf = ca.SX.sym("xf", nx)
        tf = ca.SX.sym("tf")
        phi = problem.objective(xf, tf)
        phi = ca.SX(phi) if not isinstance(phi, ca.SX) else phi
        return cls(
            problem=problem,
            rhs=ca.Function("rhs", [x, lam, u, p], [f, -Hx]),
            control_eq=ca.Function("control_eq", [x, lam, u, p], [Hu, Huu]),
            hamiltonian=ca.Function("hamiltonian", [x, lam, u, p], [H]),
            terminal=ca.Function("terminal", [xf, tf],
                                 [phi, ca.gradient(phi, xf), ca.gradient(phi, tf)]),
            diagnostics=ca.Function("diagnostics", [x, lam, u, p],
                                    [H, Hu, Huu, ca.gradient(H, p)]),
        )


def newton_control(can: Canonical, x, lam, u, p, lo, hi, iterations: int, step_max: float):
    """``iterations`` safeguarded Newton steps on ``dH/du = 0`` from ``u`` (symbolic).

    Each step is ``-H_u / H_uu`` when ``H_uu > 0`` (a minimum of H), a step
    of ``step_max`` downhill otherwise; it is limited to ``step_max`` per
    component and the result is clamped to the bounds ``[lo, hi]`` (so a
    stationary point outside the bounds ends on the bound, the minimiser
    of a convex H there).  With several controls the Newton step solves
    ``H_uu d = -H_u`` without the curvature test.
    """
    nu = can.problem.n_u
    for _ in range(iterations):
        Hu, Huu = can.control_eq(x, lam, u, p)
        if nu == 1:
            step = ca.if_else(Huu > 0, -Hu / Huu, -ca.sign(Hu) * step_max)
        else:
            step = -ca.solve(Huu, Hu)
        step = ca.fmin(ca.fmax(step, -step_max), step_max)
        u = ca.fmin(ca.fmax(u + step, lo), hi)
    return u


# ----------------------------------------------------------------------
# Layout of the shooting problem
# ----------------------------------------------------------------------
@dataclass(frozen=True)
class ShootingLayout:
    """Structure of one shooting problem (what is known, free and unknown).

    Parameters
    ----------
    mode : {"time", "stop"}
        Independent variable: normalised time, or the stopping state.
    stop : int or None
        Index of the stopping state (mode "stop").
    fixed : tuple of int
        States with a prescribed final value (their target is a residual);
        in mode "stop" with a given ``L`` the stopping state is not listed.
    free : tuple of int
        States with a free final value (transversality is a residual).
    L_free : bool
        Whether ``L`` (tf, or the stopping value) is an unknown.
    steps : int
        Runge-Kutta steps over the whole trajectory.
    segments : int
        Shooting segments (1 = single shooting).
    newton_per_stage : int
        Newton iterations for the control at each Runge-Kutta stage.
    newton_start : int
        Newton iterations for the control at the start of each segment.
    control_step_max : float
        Largest Newton step of the control per iteration (control units).
    scales : tuple of float
        State scales ``S``: the unknowns and residuals use ``x / S`` and ``lambda S``.
    time_scale : float
        Scale of the Hamiltonian residual (s).
    L_scale : float
        Scale of the unknown ``L``.
    """

    mode: str
    stop: int | None
    fixed: tuple[int, ...]
    free: tuple[int, ...]
    L_free: bool
    steps: int
    segments: int
    newton_per_stage: int
    newton_start: int
    control_step_max: float
    scales: tuple[float, ...]
    time_scale: float
    L_scale: float

    def __post_init__(self):
        if self.steps % self.segments:
            raise ValueError(f"steps ({self.steps}) must be a multiple of segments "
                             f"({self.segments})")
        if self.mode not in ("time", "stop"):
            raise ValueError(f"unknown shooting mode {self.mode!r}")
        if self.mode == "time" and not self.L_free:
            raise ValueError("mode 'time' needs the final time as an unknown")

    @property
    def n_x(self) -> int:
        """Number of states."""
        return len(self.scales)

    @property
    def n_z(self) -> int:
        """Number of unknowns."""
        return self.n_x * (2 * self.segments - 1) + int(self.L_free)

    def unknown_names(self, state_names: Sequence[str]) -> list[str]:
        """Labels of the unknowns, in order."""
        names = [f"lambda_{s}(t0)" for s in state_names]
        for j in range(1, self.segments):
            names += [f"{s}[{j}]" for s in state_names]
            names += [f"lambda_{s}[{j}]" for s in state_names]
        if self.L_free:
            names.append("tf" if self.mode == "time" else f"{state_names[self.stop]}(tf)")
        return names

    def residual_names(self, state_names: Sequence[str]) -> list[str]:
        """Labels of the residuals, in order."""
        names = []
        for j in range(1, self.segments):
            names += [f"continuity {s}[{j}]" for s in state_names]
            names += [f"continuity lambda_{s}[{j}]" for s in state_names]
        names += [f"{state_names[i]}(tf) - target" for i in self.fixed]
        names += [f"lambda_{state_names[i]}(tf) - dphi/d{state_names[i]}" for i in self.free]
        names.append("H(tf) + dphi/dtf")
        return names


# ----------------------------------------------------------------------
# The compiled shooting function
# ----------------------------------------------------------------------
class Shooter:
    """Compiled residual, Jacobian and trajectory of one :class:`ShootingLayout`.

    Parameters
    ----------
    canonical : Canonical
        The problem's canonical system.
    layout : ShootingLayout
        What is fixed, free and unknown.
    jit : bool
        Compile the functions to machine code with the system C compiler
        (CasADi ``jit``); interpreted CasADi otherwise.

    Notes
    -----
    Numeric inputs of every call (the ``args`` of :meth:`arguments`): the
    parameter values ``p``, the initial state ``x0``, the targets (one
    value per state, used for the fixed ones), ``L`` when it is given, the
    control bounds, a control guess at the start of each segment, and the
    step sizes in ``sigma`` (``steps`` values summing to 1).  They are inputs
    rather than constants so one compiled shooter serves every vehicle,
    terminal condition and continuation step of the same structure.
    """

    def __init__(self, canonical: Canonical, layout: ShootingLayout, jit: bool = False):
        t0 = time.perf_counter()
        self.canonical = canonical
        self.layout = layout
        self._build(jit)
        self.build_s = time.perf_counter() - t0

    # ------------------------------------------------------------------
    def _step_function(self) -> ca.Function:
        can, lay = self.canonical, self.layout
        pr = can.problem
        nx, nu, npar = pr.n_x, pr.n_u, pr.n_p
        Y = ca.SX.sym("Y", 2 * nx + 1)
        a = ca.SX.sym("a", nu)
        ds = ca.SX.sym("ds")
        L = ca.SX.sym("L")
        p = ca.SX.sym("p", npar)
        lo = ca.SX.sym("lo", nu)
        hi = ca.SX.sym("hi", nu)
        x0s = ca.SX.sym("x0s")          # initial value of the stopping state
        n_it, smax = lay.newton_per_stage, lay.control_step_max

        def F(Yv, uv):
            f, mHx = can.rhs(Yv[:nx], Yv[nx:2 * nx], uv, p)
            if lay.mode == "time":
                kappa = L
            else:
                kappa = (L - x0s) / f[lay.stop]
            return kappa * ca.vertcat(f, mHx, 1.0)

        def ctrl(Yv, uv):
            return newton_control(can, Yv[:nx], Yv[nx:2 * nx], uv, p, lo, hi, n_it, smax)

        k1 = F(Y, a)
        Y2 = Y + 0.5 * ds * k1
        a2 = ctrl(Y2, a)
        k2 = F(Y2, a2)
        Y3 = Y + 0.5 * ds * k2
        a3 = ctrl(Y3, a2)
        k3 = F(Y3, a3)
        Y4 = Y + ds * k3
        a4 = ctrl(Y4, a3)
        k4 = F(Y4, a4)
        Yn = Y + ds / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        an = ctrl(Yn, a4)
        return ca.Function("rk4_step", [Y, a, ds, L, p, lo, hi, x0s], [Yn, an])

    def _build(self, jit: bool) -> None:
        can, lay = self.canonical, self.layout
        pr = can.problem
        nx, nu, npar = pr.n_x, pr.n_u, pr.n_p
        M = lay.segments
        n_seg = lay.steps // M
        S = ca.DM(np.asarray(lay.scales, float))
        step = self._step_function()
        acc = step.mapaccum("rk4_segment", n_seg, [0, 1], [0, 1])

        # One segment: start control by Newton from a guess, then n_seg steps.
        xs = ca.SX.sym("xs", nx)
        ls = ca.SX.sym("ls", nx)
        ag = ca.SX.sym("ag", nu)
        L = ca.SX.sym("L")
        p = ca.SX.sym("p", npar)
        lo = ca.SX.sym("lo", nu)
        hi = ca.SX.sym("hi", nu)
        x0s = ca.SX.sym("x0s")
        a_start = newton_control(can, xs, ls, ag, p, lo, hi, lay.newton_start,
                                 lay.control_step_max)
        a_start_fn = ca.Function("a_start", [xs, ls, ag, p, lo, hi], [a_start])

        xs_m = ca.MX.sym("xs", nx)
        ls_m = ca.MX.sym("ls", nx)
        ag_m = ca.MX.sym("ag", nu)
        ds_m = ca.MX.sym("ds", 1, n_seg)
        L_m = ca.MX.sym("L")
        p_m = ca.MX.sym("p", npar)
        lo_m = ca.MX.sym("lo", nu)
        hi_m = ca.MX.sym("hi", nu)
        x0s_m = ca.MX.sym("x0s")
        a0 = a_start_fn(xs_m, ls_m, ag_m, p_m, lo_m, hi_m)
        Ytr, Atr = acc(ca.vertcat(xs_m, ls_m, 0.0), a0, ds_m, L_m, p_m, lo_m, hi_m, x0s_m)
        segment = ca.Function("segment", [xs_m, ls_m, ag_m, ds_m, L_m, p_m, lo_m, hi_m, x0s_m],
                              [Ytr, Atr, a0])
        del xs, ls, ag, L, p, lo, hi, x0s

        # The whole shooting problem.
        z = ca.MX.sym("z", lay.n_z)
        pv = ca.MX.sym("p", npar)
        x0 = ca.MX.sym("x0", nx)
        target = ca.MX.sym("target", nx)
        L_given = ca.MX.sym("L_given")
        lov = ca.MX.sym("lo", nu)
        hiv = ca.MX.sym("hi", nu)
        a_guess = ca.MX.sym("a_guess", nu, M)
        ds_all = ca.MX.sym("ds", 1, lay.steps)
        Lv = z[lay.n_z - 1] * lay.L_scale if lay.L_free else L_given
        x0s_v = x0[lay.stop] if lay.mode == "stop" else ca.MX(0.0)

        starts_x = [x0]
        starts_l = [z[:nx] / S]
        off = nx
        for _ in range(1, M):
            starts_x.append(z[off:off + nx] * S)
            starts_l.append(z[off + nx:off + 2 * nx] / S)
            off += 2 * nx
        if M == 1:
            Ytr, Atr, a0 = segment(starts_x[0], starts_l[0], a_guess, ds_all, Lv, pv, lov, hiv,
                                   x0s_v)
        else:
            seg_map = segment.map(M)
            Ytr, Atr, a0 = seg_map(ca.horzcat(*starts_x), ca.horzcat(*starts_l), a_guess,
                                   ds_all, Lv, pv, lov, hiv, x0s_v)
        ends = [Ytr[:, (j + 1) * n_seg - 1] for j in range(M)]
        res = []
        for j in range(1, M):
            res.append((ends[j - 1][:nx] - starts_x[j]) / S)
            res.append((ends[j - 1][nx:2 * nx] - starts_l[j]) * S)
        Yf = ends[-1]
        xf, lf = Yf[:nx], Yf[nx:2 * nx]
        tf = sum(e[2 * nx] for e in ends)
        uf = Atr[:, lay.steps - 1]
        _phi, dphi_dx, dphi_dt = can.terminal(xf, tf)
        for i in lay.fixed:
            res.append((xf[i] - target[i]) / float(lay.scales[i]))
        for i in lay.free:
            res.append((lf[i] - dphi_dx[i]) * float(lay.scales[i]))
        Hf = can.hamiltonian(xf, lf, uf, pv)
        res.append((Hf + dphi_dt) * lay.time_scale)
        r = ca.vertcat(*res)
        self._inputs = [z, pv, x0, target, L_given, lov, hiv, a_guess, ds_all]
        self._names = ["z", "p", "x0", "target", "L", "lo", "hi", "a_guess", "ds"]
        self._exprs = {"r": r, "Y": Ytr, "A": Atr, "a0": a0, "L_used": Lv}
        self._opts: dict[str, Any] = {}
        if jit:
            self._opts = {"jit": True, "compiler": "shell", "jit_cleanup": True,
                          "jit_options": {"flags": ["-O1"], "verbose": False}}
        self._functions: dict[str, ca.Function] = {}

    def _function(self, name: str) -> ca.Function:
        fn = self._functions.get(name)
        if fn is None:
            t0 = time.perf_counter()
            e = self._exprs
            z, L_given = self._inputs[0], self._inputs[4]
            if name == "r":
                outs, onames = [e["r"]], ["r"]
            elif name == "rJ":
                outs = [e["r"], ca.jacobian(e["r"], z), ca.jacobian(e["r"], L_given)]
                onames = ["r", "J", "J_L"]
            else:
                outs, onames = [e["r"], e["Y"], e["A"], e["a0"], e["L_used"]], \
                    ["r", "Y", "A", "a0", "L_used"]
            fn = ca.Function(f"shoot_{name}", self._inputs, outs, self._names, onames,
                             self._opts)
            self._functions[name] = fn
            self.build_s += time.perf_counter() - t0
        return fn

    def residual(self, z: np.ndarray, args: Sequence[Any]) -> np.ndarray:
        """Scaled shooting residuals at the unknowns ``z`` (see :meth:`residual_names`)."""
        return np.asarray(self._function("r")(z, *args)).ravel()

    def residual_jacobian(self, z: np.ndarray, args: Sequence[Any]
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Residuals, their Jacobian ``dr/dz`` and their derivative ``dr/dL`` (given ``L``)."""
        r, J, JL = self._function("rJ")(z, *args)
        return np.asarray(r).ravel(), np.asarray(J), np.asarray(JL).ravel()

    # ------------------------------------------------------------------
    def unpack_trajectory(self, z: np.ndarray, args: Sequence[Any]) -> dict[str, np.ndarray]:
        """Integrate from ``z`` and return the histories in physical units.

        Returns a dict with ``t`` (s, n_t), ``x`` and ``lam`` (n_x by n_t),
        ``u`` (n_u by n_t), ``sigma`` (n_t), ``r`` (residuals), ``L``.
        """
        lay = self.layout
        nx = lay.n_x
        M, n_seg = lay.segments, lay.steps // lay.segments
        r, Y, A, a0, L = (np.asarray(v) for v in self._function("traj")(z, *args))
        S = np.asarray(lay.scales, float)
        x0 = np.asarray(args[1], float).ravel()
        ts, xs, ls, us = [], [], [], []
        t_off = 0.0
        for j in range(M):
            if j == 0:
                xj, lj = x0, z[:nx] / S
            else:
                off = nx + 2 * nx * (j - 1)
                xj, lj = z[off:off + nx] * S, z[off + nx:off + 2 * nx] / S
            blk = Y[:, j * n_seg:(j + 1) * n_seg]
            ts.append(np.concatenate([[t_off], t_off + blk[2 * nx]]))
            xs.append(np.column_stack([xj, blk[:nx]]))
            ls.append(np.column_stack([lj, blk[nx:2 * nx]]))
            us.append(np.column_stack([a0[:, j], A[:, j * n_seg:(j + 1) * n_seg]]))
            t_off = float(ts[-1][-1])
        # Segment j's first point duplicates segment j-1's last (up to the defect): drop it.
        t = np.concatenate([ts[0]] + [tj[1:] for tj in ts[1:]])
        x = np.hstack([xs[0]] + [v[:, 1:] for v in xs[1:]])
        lam = np.hstack([ls[0]] + [v[:, 1:] for v in ls[1:]])
        u = np.hstack([us[0]] + [v[:, 1:] for v in us[1:]])
        sigma = np.concatenate([[0.0], np.cumsum(np.asarray(args[-1], float).ravel())])
        return {"t": t, "x": x, "lam": lam, "u": u, "sigma": sigma, "r": r.ravel(),
                "L": float(L.ravel()[0])}


_SHOOTERS: dict[Any, Shooter] = {}
_CANONICAL: dict[Any, Canonical] = {}


def shooter_for(problem: OptimalControlProblem, layout: ShootingLayout,
                jit: bool = False) -> Shooter:
    """The (cached) :class:`Shooter` of ``problem`` with ``layout``.

    Problems with equal ``structure_key`` share compiled shooters (the
    parameter values, initial state and targets are call inputs); a problem
    without a key is cached by the identity of its ``dynamics`` callable.
    """
    skey = problem.structure_key if problem.structure_key is not None else id(problem.dynamics)
    key = (skey, problem.n_x, problem.n_u, problem.n_p, layout, jit)
    hit = _SHOOTERS.get(key)
    if hit is not None and (problem.structure_key is not None
                            or hit.canonical.problem.dynamics is problem.dynamics):
        return hit
    can = _CANONICAL.get(skey)
    if can is None or (problem.structure_key is None
                       and can.problem.dynamics is not problem.dynamics):
        can = Canonical.of(problem)
        _CANONICAL[skey] = can
    sh = Shooter(can, layout, jit=jit)
    _SHOOTERS[key] = sh
    return sh


def clear_cache() -> None:
    """Forget every compiled shooter."""
    _SHOOTERS.clear()
    _CANONICAL.clear()


# ----------------------------------------------------------------------
# Damped Newton (the seed's eq. A.1.9 with step size sigma)
# ----------------------------------------------------------------------
@dataclass
class NewtonResult:
    """Outcome of :func:`damped_newton`.

    Attributes
    ----------
    z : ndarray
        Last accepted unknowns.
    r : ndarray
        Residuals there.
    converged : bool
        Whether ``max|r| <= tol``.
    iterations : int
        Newton iterations (Jacobian evaluations).
    nfev : int
        Residual evaluations (integrations), including the line search.
    message : str
        Why it stopped.
    log : list of dict
        One entry per iteration: residual norm, step size sigma, step norm.
    jacobian : ndarray or None
        Exact Jacobian at the last accepted point (None when it was a Broyden update).
    njev : int
        Jacobian evaluations.
    last_jacobian : ndarray or None
        The last Jacobian used, exact or Broyden-updated.
    """

    z: np.ndarray
    r: np.ndarray
    converged: bool
    iterations: int
    nfev: int
    message: str
    log: list[dict[str, float]] = field(default_factory=list)
    jacobian: np.ndarray | None = None
    njev: int = 0
    last_jacobian: np.ndarray | None = None

    @property
    def residual_norm(self) -> float:
        """``max |r|`` at the last accepted point."""
        return float(np.max(np.abs(self.r))) if self.r.size else 0.0


def damped_newton(fun_rj: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                  fun_r: Callable[[np.ndarray], np.ndarray], z0: np.ndarray, *,
                  tol: float = 1e-10, max_iter: int = 30, sigma_min: float = 1.0 / 1024,
                  project: Callable[[np.ndarray], np.ndarray] | None = None,
                  max_step: float | None = None, broyden: bool = True) -> NewtonResult:
    """Solve ``r(z) = 0`` by Newton's method damped by a step size ``sigma`` in (0, 1].

    This is the seed's update (A.1.9), ``z <- z - sigma J^-1 r``.  The full
    step is tried first; while the residual norm does not decrease
    sufficiently (or the integration fails: non-finite residuals) ``sigma``
    is halved, down to ``sigma_min``.  With ``broyden`` the Jacobian is
    updated by Broyden's rank-one formula after a full step that reduced the
    residual at least tenfold, and evaluated afresh otherwise (a full
    Jacobian costs about ten integrations).

    Parameters
    ----------
    fun_rj : callable
        ``z -> (r, J)``.
    fun_r : callable
        ``z -> r`` (cheaper, for the line search).
    z0 : ndarray
        Start.
    tol : float
        Convergence when ``max |r| <= tol``.
    max_iter : int
        Newton iterations.
    sigma_min : float
        Smallest step size before giving up.
    project : callable, optional
        Maps a trial point back into the admissible set (e.g. keeps tf > 0).
    max_step : float, optional
        Largest ``max |sigma dz|`` of one step (a trust region on the unknowns).
    broyden : bool
        Allow Broyden updates of the Jacobian.
    """
    z = np.asarray(z0, float).copy()
    r, J = fun_rj(z)
    nfev, njev = 1, 1
    exact = True
    log: list[dict[str, float]] = []

    def done(converged, it, message):
        return NewtonResult(z, r, converged, it, nfev, message, log, J if exact else None,
                            njev, J)

    if not np.all(np.isfinite(r)):
        return done(False, 0, "the integration from the start point failed (non-finite "
                    "residuals)")
    norm = float(np.linalg.norm(r))
    for it in range(1, max_iter + 1):
        if float(np.max(np.abs(r))) <= tol:
            return done(True, it - 1, f"converged: max|r| = {np.max(np.abs(r)):.2e} after "
                        f"{it - 1} iterations")
        if not np.all(np.isfinite(J)):
            return done(False, it - 1, "non-finite Jacobian")
        try:
            dz = -np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            dz = -np.linalg.lstsq(J, r, rcond=None)[0]
        if max_step is not None:
            big = float(np.max(np.abs(dz)))
            if big > max_step:
                dz *= max_step / big
        sigma = 1.0
        accepted = False
        while sigma >= sigma_min:
            zt = z + sigma * dz
            if project is not None:
                zt = project(zt)
            rt = fun_r(zt)
            nfev += 1
            if np.all(np.isfinite(rt)):
                nt = float(np.linalg.norm(rt))
                if nt < (1.0 - 1e-4 * sigma) * norm or float(np.max(np.abs(rt))) <= tol:
                    accepted = True
                    break
            sigma *= 0.5
        if not accepted:
            if not exact:           # a stale Jacobian: refresh it and try again
                r, J = fun_rj(z)
                nfev += 1
                njev += 1
                exact = True
                continue
            return done(False, it, f"the damped Newton step failed (no decrease of the "
                        f"residual down to sigma = {sigma_min:.1e}); max|r| = "
                        f"{np.max(np.abs(r)):.2e}")
        step = zt - z
        log.append({"iteration": it, "residual_norm": nt, "sigma": sigma,
                    "step_norm": float(np.max(np.abs(step)))})
        if broyden and sigma == 1.0 and nt < 0.1 * norm:
            # Broyden's rank-one update of J from the step just taken.
            J = J + np.outer(rt - r - J @ step, step) / float(step @ step)
            exact = False
            z, r, norm = zt, rt, nt
        else:
            z = zt
            r, J = fun_rj(z)
            nfev += 1
            njev += 1
            exact = True
            norm = float(np.linalg.norm(r))
        if not math.isfinite(norm):
            return done(False, it, "non-finite residual")
    converged = float(np.max(np.abs(r))) <= tol
    return done(converged, max_iter,
                f"converged: max|r| = {np.max(np.abs(r)):.2e} after {max_iter} iterations"
                if converged else f"no convergence in {max_iter} Newton iterations; max|r| = "
                f"{np.max(np.abs(r)):.2e}")
