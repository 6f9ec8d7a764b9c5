"""Direct collocation: Legendre-Gauss-Radau (Radau IIA) transcription solved by IPOPT.

The transcription works on any :class:`~sstopt.problem.OptimalControlProblem`
(with every scale known: see ``OptimalControlProblem.with_scales``): the
Mayer cost at the final node plus the Lagrange cost by the Radau quadrature,
boundary functions of ``(x0, xf, tf, p)``, two-sided path constraints at
every collocation point, free or bounded initial states, any number of
controls (docs/problems.md).  Variables are scaled
(``x / x_scale``, ``u / u_scale``, ``tf / tf_guess``), time is normalised
to ``tau`` in [0, 1], derivatives are exact and sparse (CasADi ``SX``,
exact Hessian of the Lagrangian).  The problem parameters stay symbolic, so
a compiled transcription is reused for every parameter value and every
bound (warm starts, sweeps), and ``dJ*/dp`` is read from
the NLP's parametric multipliers.

The NLP is one phase block (:mod:`sstopt.solvers.layout`: its variables, defects,
continuity and path rows, Lagrange integral and endpoints, at ``t0 = 0``) followed by
the problem's boundary rows; :attr:`Transcription.layout` owns every index into the
NLP's vectors, the mesh and the Radau rule are :mod:`sstopt.solvers.radau`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..problem.ocp import InitialGuess, OptimalControlProblem
from . import compiled, kernels, singular_mesh
from .layout import PhaseLayout, phase_block
from .radau import RadauMesh, radau_matrices

#: IPOPT return statuses that mean a local optimum was found.
IPOPT_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: IPOPT options added to :func:`_ipopt_options` by the start of a solve
#: (:meth:`Transcription.solve`).  From an optimum of the same NLP (at other
#: parameters or bounds) with its multipliers, "primal-dual" is IPOPT's
#: ``warm_start_init_point`` with the barrier starting near the converged one
#: and almost no push off the bounds: near the optimum, the multipliers make the first
#: steps Newton steps of the KKT system, so a neighbour converges in a few iterations
#: with the same optimum.  A monotone barrier needs more iterations; a small barrier and
#: bound push from a primal point alone can leave the basin (see
#: :meth:`sstopt.solvers.direct_levels.Levels.solve`).  A primal-dual start that needs
#: more than 150 iterations is no warm start: it stops there and the level is solved
#: again from the primal point, so that a failing case (an infeasible neighbour) costs at
#: most 150 more iterations.  MUMPS keeps IPOPT's defaults: without its scaling and
#: permutation each analysis is cheaper, but the hard solves (designs that cannot reach
#: their target) take far longer.  The measurements: benchmarks/README.md.
START_OPTIONS: dict[str, dict[str, Any]] = {
    "primal-dual": {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-9,
                    "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_bound_frac": 1e-9,
                    "ipopt.warm_start_mult_bound_push": 1e-9,
                    "ipopt.warm_start_slack_bound_push": 1e-9,
                    "ipopt.warm_start_slack_bound_frac": 1e-9,
                    # never more than the transcription's own max_iter (see _solver)
                    "ipopt.max_iter": 150},
}


@dataclass
class NLPResult:
    """Raw outcome of one NLP solve on one mesh."""

    success: bool
    return_status: str
    iterations: int
    objective: float
    w: np.ndarray
    lam_w: np.ndarray
    lam_g: np.ndarray
    lam_p: np.ndarray
    solve_s: float
    #: The singular-arc smoothing penalty at ``w`` (:mod:`.singular_mesh`), included in
    #: the NLP's objective but not in :attr:`objective`.
    penalty: float = 0.0


@dataclass
class Transcription:
    """The compiled NLP of one problem structure on one mesh.

    Build it with :func:`transcribe` (which caches); solve it with :meth:`solve`.
    """

    problem: OptimalControlProblem
    mesh: RadauMesh
    layout: PhaseLayout        # every index of the phase's variables and rows
    n_w: int
    n_g: int
    build_s: float
    stats: dict = field(default_factory=dict)
    g_boundary: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    key: Any = None            # the cache key (None: not cached); equal keys, equal NLPs

    # ---- layout helpers ---------------------------------------------------
    @property
    def tau_nodes(self) -> np.ndarray:
        """Normalised time of each state node."""
        return self.mesh.nodes

    @property
    def tau_colloc(self) -> np.ndarray:
        """Normalised time of each control (collocation) point."""
        return self.mesh.nodes[self.layout.colloc_columns()]

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``lbx, ubx, lbg, ubg`` from the problem's bounds and boundary values."""
        pr, lay = self.problem, self.layout
        xs = np.asarray(pr.x_scale, float)
        us = np.asarray(pr.u_scale, float)
        lbx = np.full(self.n_w, -np.inf)
        ubx = np.full(self.n_w, np.inf)
        for i in range(pr.n_x):
            lbx[lay.idx_x[i]] = pr.x_lower[i] / xs[i]
            ubx[lay.idx_x[i]] = pr.x_upper[i] / xs[i]
        for i in range(pr.n_u):
            lbx[lay.idx_u[i]] = pr.u_lower[i] / us[i]
            ubx[lay.idx_u[i]] = pr.u_upper[i] / us[i]
        lbx[lay.idx_duration] = pr.tf_lower / pr.tf_guess
        ubx[lay.idx_duration] = pr.tf_upper / pr.tf_guess
        if self.mesh.free_knots:
            lbx[lay.idx_knots], ubx[lay.idx_knots] = self.mesh.knot_bounds()
        for i in range(pr.n_x):
            first = lay.idx_x[i, 0]
            if pr.x0_lower[i] == pr.x0_upper[i]:
                lbx[first] = ubx[first] = pr.x0_lower[i] / xs[i]
            else:
                lbx[first] = max(lbx[first], pr.x0_lower[i] / xs[i])
                ubx[first] = min(ubx[first], pr.x0_upper[i] / xs[i])
        last = lay.idx_x[:, -1]
        for i, v in pr.final_equalities.items():
            lbx[last[i]] = ubx[last[i]] = v / xs[i]
        for i, v in pr.final_upper.items():
            ubx[last[i]] = min(ubx[last[i]], v / xs[i])
        for i, v in pr.final_lower.items():
            lbx[last[i]] = max(lbx[last[i]], v / xs[i])
        lbg = np.zeros(self.n_g)
        ubg = np.zeros(self.n_g)
        for rows, lo, hi, sc in ((lay.g_path, pr.path_lower, pr.path_upper, pr.path_scale),
                                 (self.g_boundary[:, None], pr.boundary_lower,
                                  pr.boundary_upper, pr.boundary_scale)):
            for i in range(rows.shape[0]):
                lbg[rows[i]] = lo[i] / sc[i]
                ubg[rows[i]] = hi[i] / sc[i]
        return lbx, ubx, lbg, ubg

    def pack(self, guess: InitialGuess) -> np.ndarray:
        """Interpolate a guess onto this mesh and return the scaled NLP vector."""
        pr, lay = self.problem, self.layout
        w = np.zeros(self.n_w)
        tg = np.asarray(guess.t, float)
        tau_g = (tg - tg[0]) / (tg[-1] - tg[0])
        xs = np.asarray(pr.x_scale, float)
        us = np.asarray(pr.u_scale, float)
        for i in range(pr.n_x):
            w[lay.idx_x[i]] = np.interp(self.tau_nodes, tau_g, guess.x[i]) / xs[i]
        for i in range(pr.n_u):
            w[lay.idx_u[i]] = np.interp(self.tau_colloc, tau_g, guess.u[i]) / us[i]
        w[lay.idx_duration] = guess.tf / pr.tf_guess
        if self.mesh.free_knots:
            w[lay.idx_knots] = self.mesh.breakpoints[list(self.mesh.free_knots)]
        return w

    def solved(self, w: np.ndarray) -> Transcription:
        """This transcription on the mesh with the free knots where the solve put them.

        The variables and constraints keep their layout, so ``w`` and the
        multipliers of the solve apply to it unchanged (without re-solving);
        it only serves to read the solution (times, costates, checks).
        """
        if not self.mesh.free_knots:
            return self
        return dataclasses.replace(self, mesh=self.mesh.with_knots(w[self.layout.idx_knots]))

    def unpack(self, w: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``(tf, x_nodes, u_colloc)`` in physical units from the scaled NLP vector."""
        pr, lay = self.problem, self.layout
        xs = np.asarray(pr.x_scale, float)[:, None]
        us = np.asarray(pr.u_scale, float)[:, None]
        return float(w[lay.idx_duration] * pr.tf_guess), w[lay.idx_x] * xs, w[lay.idx_u] * us

    def solve(self, w0: np.ndarray, parameters=None, *, start: str = "cold",
              lam_w0: np.ndarray | None = None, lam_g0: np.ndarray | None = None,
              tol: float | None = None, wall_time: float | None = None) -> NLPResult:
        """Solve the NLP from ``w0`` (clipped into the bounds) at ``parameters``.

        ``parameters`` defaults to the problem's own parameter values.
        ``start`` chooses IPOPT's initialisation (:data:`START_OPTIONS`):
        ``"cold"`` (IPOPT's default, from the point ``w0``) or ``"primal-dual"``
        (``w0``, ``lam_w0`` and ``lam_g0`` are an optimum of this same NLP at
        other parameters or bounds: IPOPT's warm-start initialisation).
        ``tol`` replaces the transcription's IPOPT tolerance for this solve;
        ``wall_time`` (s) is IPOPT's ``max_wall_time`` (None: none), which stops it with
        ``Maximum_WallTime_Exceeded`` (the iterates are those without it until then).
        """
        lbx, ubx, lbg, ubg = self.bounds()
        w0 = np.clip(w0, lbx, ubx)
        p = np.asarray(self.problem.parameter_values if parameters is None else parameters,
                       float)
        args = dict(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=p)
        if start == "primal-dual":
            args.update(lam_x0=lam_w0, lam_g0=lam_g0)
        solver = self._solver(start, tol, wall_time)
        t0, c0 = time.perf_counter(), time.process_time()
        out = solver(**args)
        elapsed = time.perf_counter() - t0
        cpu = time.process_time() - c0
        info = self.stats["compile"]
        compiled.note_use(info, cpu)                        # symbolic: does compiling pay?
        if not info.get("compiled") and not info.get("kernels"):
            kernels.note_symbolic(cpu)                      # do kernels?
        st = solver.stats()
        if st["return_status"] == "NonIpopt_Exception_Thrown":
            # CasADi caught a SIGINT/SIGTERM (KeyboardInterruptException) and stopped
            # IPOPT: an interrupt, not a solver outcome (sstopt.interrupt)
            raise KeyboardInterrupt("IPOPT was interrupted")
        w = np.asarray(out["x"]).ravel()
        pen = float(sum(singular_mesh.penalty(w, terms, weight)
                        for terms, weight in self.stats.get("singular_penalties", ())))
        return NLPResult(
            success=st["return_status"] in IPOPT_SUCCESS,
            return_status=st["return_status"],
            iterations=int(st.get("iter_count", 0)),
            objective=float(out["f"]) - pen,
            w=w,
            lam_w=np.asarray(out["lam_x"]).ravel(),
            lam_g=np.asarray(out["lam_g"]).ravel(),
            lam_p=np.asarray(out["lam_p"]).ravel(),
            solve_s=elapsed,
            penalty=pen,
        )

    @property
    def solver(self):
        """The IPOPT solver of this NLP with its own options (built on first use)."""
        return self._solver("cold")

    def _solver(self, start: str, tol: float | None = None, wall_time: float | None = None):
        """The IPOPT solver of this NLP with the options of ``start``, ``tol`` and ``wall_time``.

        Built on first use, once per NLP (the cached transcription and every rebinding
        share ``stats``) and variant: a cold start whose screens run at another
        tolerance never builds the default one.
        """
        base = self.stats["ipopt_options"]
        if tol == base["ipopt.tol"]:
            tol = None
        info = self.stats["compile"]
        variants = self.stats.setdefault("variants", {})
        key = (start, tol, bool(info.get("compiled")), wall_time)
        if key not in variants:
            opts = {**base, **START_OPTIONS.get(start, {})}
            opts["ipopt.max_iter"] = min(opts["ipopt.max_iter"], base["ipopt.max_iter"])
            if tol is not None:
                opts["ipopt.tol"] = tol
            if wall_time is not None:
                opts["ipopt.max_wall_time"] = float(wall_time)
            variants[key] = compiled.variant("colloc", self.stats["oracle"], info, opts,
                                             self.stats.setdefault("derivatives", {}),
                                             symbolic=self.stats.get("kernel_solver"))
        return variants[key]

    # ---- costates ---------------------------------------------------------
    def costates(self, res: NLPResult) -> np.ndarray:
        """Costate estimates at every state node, physical units of ``dJ/dx``.

        From the continuity multipliers at interior mesh points (``lambda =
        -mu``, the sensitivity of the optimum to a jump of the state), the
        initial-state bound and boundary-function multipliers at ``t0``
        (``lambda(0) = -(mu_x0 + nu^T db/dx0)``) and the transversality
        condition at ``tf`` (``lambda(tf) = dphi/dxf + nu^T db/dxf + mu_xf``);
        collocation points are interpolated linearly in tau between mesh points.
        """
        pr = self.problem
        xs = np.asarray(pr.x_scale, float)
        lam_mesh = self.mesh_costates(res)
        lam_s = np.vstack([np.interp(self.tau_nodes, self.mesh.breakpoints, lam_mesh[i])
                           for i in range(pr.n_x)])
        return lam_s / xs[:, None]

    def mesh_costates(self, res: NLPResult) -> np.ndarray:
        """Costates at the mesh points (n_x by intervals + 1), in the NLP's scaled units.

        The multipliers :meth:`costates` reads: ``t0`` from the initial-state bound and
        boundary-function multipliers, the interior mesh points from the continuity
        rows, ``tf`` from the transversality condition.
        """
        K = self.mesh.intervals
        lam_mesh = np.zeros((self.problem.n_x, K + 1))
        grad = np.asarray(self.stats["terminal_gradient"](
            res.w, self.problem.parameter_values, res.lam_g[self.g_boundary])).ravel()
        first, last = self.layout.idx_x[:, 0], self.layout.idx_x[:, -1]
        lam_mesh[:, 0] = -(res.lam_w[first] + grad[first])
        lam_mesh[:, 1:K] = -res.lam_g[self.layout.g_cont]
        lam_mesh[:, K] = grad[last] + res.lam_w[last]
        return lam_mesh

    def integral(self, res: NLPResult, rate) -> np.ndarray:
        """Running integral of ``rate(x, u)`` at every node by the collocation quadrature.

        On each interval the integral is the degree-``d`` polynomial whose
        derivative matches ``h tf rate`` at the Radau points (the same
        quadrature as the dynamics), so it is as accurate as the states.
        """
        tf, x, u = self.unpack(res.w)
        lay = self.layout
        d = lay.degree
        C, _ = radau_matrices(d)
        Ainv = np.linalg.inv(C[1:, :])
        # controls at the nodes: each interval's start takes the first collocation value
        u_nodes = np.repeat(lay.colloc_by_interval(u), [2] + [1] * (d - 1), axis=2)
        r_all = np.asarray(rate(x, u_nodes.reshape(u.shape[0], -1)), float)
        out = np.zeros(x.shape[1])
        start = 0.0
        for k in range(lay.intervals):
            cols = lay.interval_nodes(k)
            r = r_all[cols][1:] * self.mesh.fractions[k] * tf
            vals = (r - start * C[0, :]) @ Ainv
            out[cols] = np.concatenate([[start], vals])
            start = vals[-1]
        return out


_CACHE: dict[Any, Transcription] = {}


def clear_cache() -> None:
    """Forget every compiled transcription."""
    _CACHE.clear()


def _cache_key(pr: OptimalControlProblem, mesh: RadauMesh, *compiled) -> Any:
    """Everything compiled into the NLP: structure, scales, sizes, mesh and solver options.

    The problem's ``structure_key`` stands for its functions (dynamics, costs,
    path and boundary functions); the scales, sizes and options are added
    here, since they are compiled into the expressions too; bounds and
    parameter values are arguments of the solve and stay out.
    """
    def floats(v):
        return tuple(map(float, v))

    scales = (floats(pr.x_scale), floats(pr.u_scale), float(pr.tf_guess),
              floats(pr.path_scale), floats(pr.boundary_scale))
    sizes = (pr.n_x, pr.n_u, pr.n_p, pr.n_path, pr.n_boundary, pr.lagrange is not None)
    return (pr.structure_key, scales, sizes, mesh, *compiled)


def transcribe(problem: OptimalControlProblem, mesh: RadauMesh, *, tol: float = 1e-9,
               max_iter: int = 1000, print_level: int = 0, graph: str = "MX",
               compile_mode: str | None = None) -> Transcription:
    """Compile (or fetch from the cache) the Radau NLP of ``problem`` on ``mesh``.

    ``problem`` must have all its scales (``problem.scaled``; see
    :meth:`~sstopt.problem.ocp.OptimalControlProblem.with_scales`).
    ``graph="MX"`` (default) builds the NLP around one mapped ``SX`` function
    of the dynamics: compiling is fast (tens of ms) and derivatives stay
    exact; ``"SX"`` expands everything into one scalar graph, about 30 %
    faster per IPOPT iteration but ten times slower to compile.
    ``compile_mode`` (default ``$SSTOPT_COMPILE``, else "async") chooses
    whether the NLP's functions run compiled from the disk cache
    (:mod:`sstopt.solvers.compiled`); the optimum does not depend on it.
    """
    if not problem.scaled:
        raise ValueError(f"{problem.name}: transcribe needs every scale; call "
                         f"problem.with_scales(guess) first")
    key = None
    if problem.structure_key is not None:
        key = _cache_key(problem, mesh, tol, max_iter, print_level, graph,
                         (compile_mode or compiled.default_mode()) == "off")
        hit = _CACHE.get(key)
        if hit is not None:
            compiled.upgrade(hit.stats["compile"])     # the next solve then runs compiled
            return _rebind(hit, problem)
    t0 = time.perf_counter()
    tr = _build(problem, mesh, tol=tol, max_iter=max_iter, print_level=print_level, graph=graph,
                compile_mode=compile_mode)
    tr.build_s = time.perf_counter() - t0
    tr.key = key
    if key is not None:
        _CACHE[key] = tr
    return tr


def _rebind(tr: Transcription, problem: OptimalControlProblem) -> Transcription:
    """The cached transcription serving another problem of the same structure."""
    return Transcription(**{**tr.__dict__, "problem": problem, "build_s": 0.0})


def _build(pr: OptimalControlProblem, mesh: RadauMesh, *, tol: float, max_iter: int,
           print_level: int, graph: str = "SX", compile_mode: str | None = None
           ) -> Transcription:
    """The one-phase NLP: the phase block at the start of ``w`` (``t0 = 0``), then the
    boundary rows, then the knot rows (:meth:`PhaseLayout.single`)."""
    lay = PhaseLayout.single(pr, mesh)
    w, p, J, g, terminal_l, lam_b, g_boundary, smoothed = _graph(pr, mesh, lay, graph)
    opts = _ipopt_options(tol, max_iter, print_level)
    oracle = ca.Function("nlp", [w, p], [J, g], ["x", "p"], ["f", "g"])
    compile_info = compiled.prepare(oracle, mode=compile_mode)   # solvers built on first use
    # Gradient of the terminal part of the Lagrangian (Mayer term and boundary
    # functions) for the costates at t0 and tf.
    terminal = ca.Function("terminal", [w, p, lam_b], [ca.gradient(terminal_l, w)])

    def symbolic_oracle() -> ca.Function:
        """The same NLP around compiled kernels (:mod:`.kernels`), for the symbolic solvers."""
        w_k, p_k, J_k, g_k, *_ = _graph(pr, mesh, lay, graph, kernel_mode=compile_mode)
        return ca.Function("nlp", [w_k, p_k], [J_k, g_k], ["x", "p"], ["f", "g"])

    return Transcription(
        problem=pr, mesh=mesh, layout=lay, n_w=lay.n_w, n_g=int(g.shape[0]), build_s=0.0,
        stats={"terminal_gradient": terminal, "compile": compile_info, "ipopt_options": opts,
               "oracle": oracle, "kernel_solver": kernels.nlp_solver(symbolic_oracle, compile_mode),
               "singular_penalties": [] if smoothed is None else [smoothed]},
        g_boundary=g_boundary,
    )


def _graph(pr: OptimalControlProblem, mesh: RadauMesh, lay: PhaseLayout, graph: str,
           kernel_mode: str | None | bool = False) -> tuple:
    """The NLP's expressions: ``(w, p, J, g, terminal Lagrangian, lam_b, g_boundary,
    smoothed)``; ``kernel_mode`` (False, or the compile mode) as :func:`.layout.phase_block`."""
    sym = ca.MX if graph == "MX" else ca.SX
    w = sym.sym("w", lay.n_w)
    p = sym.sym("p", pr.n_p)
    blk = phase_block(pr, mesh, w, p, lay, kernel_mode=kernel_mode)
    g_list = list(blk.rows)
    mayer = pr.objective(blk.xf, blk.tf)
    J = mayer if blk.lagrange is None else mayer + blk.lagrange
    # the smoothing of the singular arcs (its value is taken off the reported objective)
    smoothing, smoothed = singular_mesh.nlp_smoothing(mesh, lay.idx_u, pr, w)
    if smoothed is not None:
        J = J + smoothing
    g_boundary = np.zeros(0, int)
    lam_b = sym.sym("lam_b", pr.n_boundary)
    b_term = 0.0
    if pr.n_boundary:
        bs = ca.DM(np.asarray(pr.boundary_scale, float))
        gb = ca.vertcat(pr.boundary(blk.x0, blk.xf, blk.tf, p)) / bs
        g_list.append(gb)
        g_boundary = lay.n_rows + np.arange(pr.n_boundary)
        b_term = ca.dot(lam_b, gb)
    g_list.extend(blk.knot_rows)
    return w, p, J, ca.vertcat(*g_list), mayer + b_term, lam_b, g_boundary, smoothed


def _ipopt_options(tol: float, max_iter: int, print_level: int) -> dict[str, Any]:
    return {
        "ipopt.tol": tol,
        "ipopt.max_iter": max_iter,
        "ipopt.print_level": print_level,
        "ipopt.sb": "yes",
        "ipopt.mu_strategy": "adaptive",
        "ipopt.linear_solver": "mumps",
        "print_time": False,
        "show_eval_warnings": False,
    }
