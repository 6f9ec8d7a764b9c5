"""The one NLP of a multi-phase problem: a Radau block per phase, link rows, endpoint rows.

Variables ``w``: each phase's block (:func:`sstopt.solvers.layout.phase_block`: its
scaled duration, states, controls and free knots) in the problem's phase order, then
every phase's start time ``t0 / t_scale``.  Rows ``g``: each phase's dynamics rows
(defects, continuity, path), then the link rows (per link: ``(t0_b - tf_a) /
t_scale``, then ``(x_b,i(t0_b) - x_a,j(tf_a)) / x_scale_b,i`` for every state of
``b`` the link carries), then the problem's boundary rows, then each phase's knot
rows.  The cost is ``objective(ends, p)`` plus every phase's Lagrange integral.

Each phase is read through a :class:`~sstopt.solvers.collocation.Transcription` of its
own single-phase form whose layout sits at the phase's offsets in the whole NLP
(:attr:`MultiPhaseTranscription.views`): its bounds, packing, unpacking, costates,
error estimate and certificate inputs are the single-phase code's, applied to the
whole NLP's vectors.  The views' ``g_boundary`` are the endpoint rows (links and
boundary functions) and their ``terminal_gradient`` is the gradient of the endpoint
Lagrangian ``objective + nu^T (links, boundary)``, so that each phase's costates at
its ends carry the link multipliers (:meth:`Transcription.costates`).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ...problem.ocp import InitialGuess, OptimalControlProblem
from ...problem.phases import Ends, MultiPhaseProblem
from .. import compiled, kernels, singular_mesh
from ..collocation import Transcription, _ipopt_options
from ..interpolate import PrimalDualPoint, interpolate
from ..layout import PhaseLayout, phase_block
from ..radau import RadauMesh


@dataclass
class MultiPhaseTranscription:
    """The compiled NLP of a multi-phase problem on one mesh per phase (:func:`transcribe`).

    Attributes
    ----------
    problem : MultiPhaseProblem
    forms : dict of str to OptimalControlProblem
        Each phase's single-phase form with every scale (its duration's scale is its
        ``tf_guess``).
    views : dict of str to Transcription
        Each phase's view of the whole NLP (module docstring).
    order : tuple of str
        The phases, in the order of their blocks.
    idx_t0 : dict of str to int
        Index in ``w`` of each phase's scaled start time.
    t_scale : float
        Scale of the start times, s.
    g_links : list of ndarray
        Per link (``problem.links``), its rows: the time row, then one per carried state.
    g_end : ndarray
        Every endpoint row (links, then boundary functions).
    g_bnd : ndarray
        The boundary-function rows.
    """

    problem: MultiPhaseProblem
    forms: dict[str, OptimalControlProblem]
    views: dict[str, Transcription]
    order: tuple[str, ...]
    idx_t0: dict[str, int]
    t_scale: float
    g_links: list[np.ndarray]
    g_end: np.ndarray
    g_bnd: np.ndarray
    n_w: int
    n_g: int
    build_s: float = 0.0
    stats: dict = field(default_factory=dict)
    key: Any = None
    #: Names this NLP among the levels of a solve and its warm starts: the cache key,
    #: else the identities of the problem's functions with the scales and meshes.
    point_key: Any = None

    # the IPOPT call and its solver variants are the single-phase transcription's
    solve = Transcription.solve
    _solver = Transcription._solver

    @property
    def meshes(self) -> dict[str, RadauMesh]:
        """Each phase's mesh."""
        return {n: v.mesh for n, v in self.views.items()}

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``lbx, ubx, lbg, ubg``: each phase's from its view, the start times, the links."""
        lbx, ubx = np.full(self.n_w, -np.inf), np.full(self.n_w, np.inf)
        lbg, ubg = np.zeros(self.n_g), np.zeros(self.n_g)
        for name, view in self.views.items():
            lay = view.layout
            own_w = np.arange(lay.w0, lay.w0 + lay.n_w)
            own_g = np.concatenate([np.arange(lay.g0, lay.g0 + lay.n_rows), lay.g_knots])
            lo, hi, glo, ghi = dataclasses.replace(view, g_boundary=np.zeros(0, int)).bounds()
            lbx[own_w], ubx[own_w] = lo[own_w], hi[own_w]
            lbg[own_g], ubg[own_g] = glo[own_g], ghi[own_g]
            t_lo, t_hi = self.problem.phase(name).t0_bounds
            lbx[self.idx_t0[name]] = t_lo / self.t_scale
            ubx[self.idx_t0[name]] = t_hi / self.t_scale
        for lk, rows in zip(self.problem.links, self.g_links, strict=True):
            xs = np.asarray(self.forms[lk.b].x_scale, float)
            bnames = self.problem.phase(lk.b).state_names
            for r, i in zip(rows[1:], self.problem.state_map(lk), strict=True):
                lo, hi = lk.jump_bounds(bnames[i])
                lbg[r], ubg[r] = lo / xs[i], hi / xs[i]
        pr = self.problem
        for k, r in enumerate(self.g_bnd):
            lbg[r] = pr.boundary_lower[k] / pr.boundary_scale[k]
            ubg[r] = pr.boundary_upper[k] / pr.boundary_scale[k]
        return lbx, ubx, lbg, ubg

    def pack(self, guesses: dict[str, InitialGuess]) -> np.ndarray:
        """The scaled NLP vector of a guess per phase (on the problem's clock)."""
        w = np.zeros(self.n_w)
        for name, view in self.views.items():
            g = guesses[name]
            lay = view.layout
            own = np.arange(lay.w0, lay.w0 + lay.n_w)
            w[own] = view.pack(_local(g))[own]
            w[self.idx_t0[name]] = float(g.t[0]) / self.t_scale
        return w

    def solved(self, w: np.ndarray) -> MultiPhaseTranscription:
        """This NLP read on the meshes with the free knots where the solve put them."""
        views = {n: v.solved(w) for n, v in self.views.items()}
        return dataclasses.replace(self, views=views)

    def t0(self, w: np.ndarray) -> dict[str, float]:
        """Each phase's start time, s."""
        return {n: float(w[i] * self.t_scale) for n, i in self.idx_t0.items()}

    def ends(self, w: np.ndarray) -> dict[str, Ends]:
        """Each phase's endpoints (absolute times, physical units) at the NLP point ``w``."""
        out = {}
        t0 = self.t0(w)
        for name, view in self.views.items():
            dur, x, _u = view.unpack(w)
            out[name] = Ends(t0=t0[name], tf=t0[name] + dur, x0=x[:, 0].copy(),
                             xf=x[:, -1].copy())
        return out

    def endpoint_derivatives(self, w: np.ndarray, lam_e: np.ndarray
                             ) -> dict[str, dict[str, np.ndarray]]:
        """``dG/d(t0, x0, tf, xf)`` of every phase, physical units.

        ``G = objective(ends, p) + nu^T (link rows, boundary rows)`` with ``nu = lam_e``
        the multipliers of the endpoint rows (:attr:`g_end`), the endpoint Lagrangian
        whose derivatives the transversality conditions at every phase's ends state.
        """
        e = self.ends(w)
        flat = [np.concatenate([[e[n].t0], e[n].x0, [e[n].tf], e[n].xf]) for n in self.order]
        out = self.stats["endpoint_gradient"](np.concatenate(flat), self.problem.parameter_values,
                                              lam_e)
        grad = np.asarray(out).ravel()
        res, at = {}, 0
        for n in self.order:
            nx = self.forms[n].n_x
            res[n] = {"t0": grad[at], "x0": grad[at + 1:at + 1 + nx], "tf": grad[at + 1 + nx],
                      "xf": grad[at + 2 + nx:at + 2 + 2 * nx]}
            at += 2 + 2 * nx
        return res

    def interpolated(self, src: MultiPhaseTranscription, res) -> PrimalDualPoint:
        """The optimum ``res`` of ``src`` (the same problem on other meshes) mapped onto this
        NLP: each phase's block by :func:`sstopt.solvers.interpolate.interpolate` on the
        two views, the start times and the endpoint rows' multipliers copied."""
        w, lam_w, lam_g = np.zeros(self.n_w), np.zeros(self.n_w), np.zeros(self.n_g)
        for name, view in self.views.items():
            p = interpolate(src.views[name], res, view)
            lay = view.layout
            own_w = np.arange(lay.w0, lay.w0 + lay.n_w)
            own_g = np.concatenate([np.arange(lay.g0, lay.g0 + lay.n_rows), lay.g_knots])
            w[own_w], lam_w[own_w], lam_g[own_g] = p.w[own_w], p.lam_w[own_w], p.lam_g[own_g]
            w[self.idx_t0[name]] = res.w[src.idx_t0[name]]
            lam_w[self.idx_t0[name]] = res.lam_w[src.idx_t0[name]]
        lam_g[self.g_end] = res.lam_g[src.g_end]
        return PrimalDualPoint(w, lam_w, lam_g)

    def rebind(self, problem: MultiPhaseProblem, forms: dict[str, OptimalControlProblem]
               ) -> MultiPhaseTranscription:
        """The cached NLP serving another problem of the same structure."""
        views = {n: dataclasses.replace(v, problem=forms[n]) for n, v in self.views.items()}
        return dataclasses.replace(self, problem=problem, forms=forms, views=views, build_s=0.0)


def _local(g: InitialGuess) -> InitialGuess:
    t = np.asarray(g.t, float)
    return InitialGuess(t=t - t[0], x=g.x, u=g.u)


_CACHE: dict[Any, MultiPhaseTranscription] = {}


def clear_cache() -> None:
    """Forget every compiled multi-phase NLP."""
    _CACHE.clear()


def _cache_key(problem, forms, meshes, t_scale, *options) -> Any:
    """Everything compiled into the NLP (None when a phase or the problem has no key)."""
    keys = [problem.structure_key] + [forms[n].structure_key for n in forms]
    if any(k is None for k in keys):
        return None
    return (tuple(keys), _cache_key_parts(problem, forms, meshes, t_scale), *options)


def _cache_key_parts(problem, forms, meshes, t_scale) -> tuple:
    """Scales, links, meshes: what shapes the NLP besides the functions."""
    def floats(v):
        return tuple(map(float, v))

    scales = tuple((floats(f.x_scale), floats(f.u_scale), float(f.tf_guess),
                    floats(f.path_scale)) for f in forms.values())
    links = tuple((lk.a, lk.b, tuple(sorted(problem.state_map(lk).items())))
                  for lk in problem.links)
    return (scales, links, floats(problem.boundary_scale), float(t_scale),
            tuple(meshes[n] for n in forms))


def _identity_key(problem, forms, meshes, t_scale, *options) -> tuple:
    """The NLP named by its functions' identities (a problem without structure keys).

    A solution holds its problem, hence those functions: while it can start a warm
    start, no other function takes their identities.
    """
    funcs = [id(problem.objective), id(problem.boundary)]
    for n in forms:
        ph = problem.phase(n)
        funcs += [id(ph.dynamics), id(ph.lagrange), id(ph.path)]
    return ("identity", tuple(funcs), _cache_key_parts(problem, forms, meshes, t_scale),
            *options)


def transcribe(problem: MultiPhaseProblem, forms: dict[str, OptimalControlProblem],
               meshes: dict[str, RadauMesh], t_scale: float, *, tol: float = 1e-9,
               max_iter: int = 1000, print_level: int = 0, graph: str = "MX",
               compile_mode: str | None = None) -> MultiPhaseTranscription:
    """Compile (or fetch from the cache) the NLP of ``problem`` on one mesh per phase.

    ``forms`` are the phases' single-phase forms with every scale, in the order of the
    blocks (the problem's :attr:`~sstopt.problem.phases.MultiPhaseProblem.order`);
    ``t_scale`` the scale of the start times, s.  The options are those of
    :func:`sstopt.solvers.collocation.transcribe`.
    """
    key = _cache_key(problem, forms, meshes, t_scale, tol, max_iter, print_level, graph,
                     (compile_mode or compiled.default_mode()) == "off")
    hit = _CACHE.get(key) if key is not None else None
    if hit is not None:
        compiled.upgrade(hit.stats["compile"])
        return hit.rebind(problem, forms)
    point_key = key if key is not None else _identity_key(
        problem, forms, meshes, t_scale, tol, max_iter, graph)
    t_start = time.perf_counter()
    tr = _build(problem, forms, meshes, t_scale, tol=tol, max_iter=max_iter,
                print_level=print_level, graph=graph, compile_mode=compile_mode)
    tr.build_s = time.perf_counter() - t_start
    tr.key, tr.point_key = key, point_key
    if key is not None:
        _CACHE[key] = tr
    return tr


def _layouts(forms, meshes) -> tuple[dict[str, PhaseLayout], int, int]:
    """Each phase's layout (variables and dynamics rows first, knot rows placed later)."""
    out, w0, g0 = {}, 0, 0
    for name, f in forms.items():
        m = meshes[name]
        lay = PhaseLayout(f.n_x, f.n_u, f.n_path, m.intervals, m.degree, len(m.free_knots),
                          w0=w0, g0=g0)
        out[name] = lay
        w0 += lay.n_w
        g0 += lay.n_rows
    return out, w0, g0


def _build(problem, forms, meshes, t_scale, *, tol, max_iter, print_level, graph,
           compile_mode, kernel_mode: str | None | bool = False
           ) -> MultiPhaseTranscription | ca.Function:
    """The multi-phase NLP; with ``kernel_mode`` (the compile mode) only its oracle, around
    compiled kernels (:func:`.layout.phase_block`), for the symbolic solvers."""
    order = tuple(forms)
    layouts, n_blocks, n_dyn = _layouts(forms, meshes)
    idx_t0 = {n: n_blocks + k for k, n in enumerate(order)}
    n_w = n_blocks + len(order)
    sym = ca.MX if graph == "MX" else ca.SX
    w = sym.sym("w", n_w)
    p = sym.sym("p", problem.n_p)
    blocks = {n: phase_block(forms[n], meshes[n], w, p, layouts[n],
                             t0=w[idx_t0[n]] * t_scale, kernel_mode=kernel_mode) for n in order}
    ends = {n: Ends(t0=b.t0, tf=b.tf, x0=b.x0, xf=b.xf) for n, b in blocks.items()}
    rows = [r for n in order for r in blocks[n].rows]

    g_ends = _stack(endpoint_rows(problem, forms, ends, p, t_scale), sym)
    n_end = int(g_ends.shape[0])
    g_links, at = [], n_dyn
    for lk in problem.links:
        n = 1 + len(problem.state_map(lk))
        g_links.append(np.arange(at, at + n))
        at += n
    g_bnd = np.arange(at, at + problem.n_boundary)
    g_end = np.arange(n_dyn, n_dyn + n_end)
    gk = n_dyn + n_end
    for n in order:
        layouts[n] = dataclasses.replace(layouts[n], gk=gk)
        gk += layouts[n].n_knot_rows
    J = problem.cost(ends, p)
    for b in blocks.values():
        if b.lagrange is not None:
            J = J + b.lagrange
    # the smoothing of each phase's singular arcs (taken off the reported objective)
    penalties = []
    for n in order:
        smoothing, smoothed = singular_mesh.nlp_smoothing(meshes[n], layouts[n].idx_u,
                                                          forms[n], w)
        if smoothed is not None:
            J = J + smoothing
            penalties.append(smoothed)
    knots = [r for n in order for r in blocks[n].knot_rows]
    g = ca.vertcat(*rows, g_ends, *knots)
    oracle = ca.Function("nlp", [w, p], [J, g], ["x", "p"], ["f", "g"])
    if kernel_mode is not False:
        return oracle
    opts = _ipopt_options(tol, max_iter, print_level)
    info = compiled.prepare(oracle, mode=compile_mode)

    # the endpoint Lagrangian on plain endpoint symbols: its gradient with respect to w
    # (the views' costates) and with respect to each phase's (t0, x0, tf, xf)
    lam_e = sym.sym("lam_e", n_end)
    e_syms = {n: (ca.SX.sym(f"t0_{k}"), ca.SX.sym(f"x0_{k}", forms[n].n_x),
                  ca.SX.sym(f"tf_{k}"), ca.SX.sym(f"xf_{k}", forms[n].n_x))
              for k, n in enumerate(order)}
    ps, ls = ca.SX.sym("p", problem.n_p), ca.SX.sym("nu", n_end)
    e_plain = {n: Ends(t0=s[0], x0=s[1], tf=s[2], xf=s[3]) for n, s in e_syms.items()}
    flat = ca.vertcat(*[ca.vertcat(*s) for s in e_syms.values()])
    G_plain = problem.cost(e_plain, ps) + ca.dot(
        ls, _stack(endpoint_rows(problem, forms, e_plain, ps, t_scale), ca.SX))
    endpoint_gradient = ca.Function("dG", [flat, ps, ls], [ca.gradient(G_plain, flat)])
    G_w = problem.cost(ends, p) + ca.dot(lam_e, g_ends)
    terminal = ca.Function("terminal", [w, p, lam_e], [ca.gradient(G_w, w)])
    def symbolic_oracle() -> ca.Function:
        return _build(problem, forms, meshes, t_scale, tol=tol, max_iter=max_iter,
                      print_level=print_level, graph=graph, compile_mode=compile_mode,
                      kernel_mode=compile_mode)

    stats = {"compile": info, "ipopt_options": opts, "oracle": oracle,
             "kernel_solver": kernels.nlp_solver(symbolic_oracle, compile_mode),
             "endpoint_gradient": endpoint_gradient, "terminal_gradient": terminal,
             "singular_penalties": penalties}
    n_g = int(g.shape[0])
    views = {n: Transcription(problem=forms[n], mesh=meshes[n], layout=layouts[n], n_w=n_w,
                              n_g=n_g, build_s=0.0, stats=stats, g_boundary=g_end)
             for n in order}
    return MultiPhaseTranscription(problem=problem, forms=dict(forms), views=views, order=order,
                                   idx_t0=idx_t0, t_scale=float(t_scale), g_links=g_links,
                                   g_end=g_end, g_bnd=g_bnd, n_w=n_w, n_g=n_g, stats=stats)


def endpoint_rows(problem, forms, e, p, t_scale):
    """The endpoint rows (links, boundary functions; scaled) of the endpoints ``e``."""
    out = []
    for lk in problem.links:
        xs = np.asarray(forms[lk.b].x_scale, float)
        out.append((e[lk.b].t0 - e[lk.a].tf) / t_scale)
        out += [(e[lk.b].x0[i] - e[lk.a].xf[j]) / xs[i] for i, j in problem.state_map(lk).items()]
    if problem.n_boundary:
        bs = np.asarray(problem.boundary_scale, float)
        b = _rows(problem.boundary(e, p))
        out += [b[k] / bs[k] for k in range(len(b))]
    return out


def _rows(value) -> list:
    """The entries of a boundary function's value (a CasADi column, a list, a scalar)."""
    if isinstance(value, ca.SX | ca.MX | ca.DM):
        return [value[k] for k in range(value.shape[0])]
    if isinstance(value, list | tuple):
        out = []
        for v in value:
            out += _rows(v)
        return out
    return [value]


def _stack(rows: list, sym=ca.MX):
    """A CasADi column of ``rows`` (an empty one of type ``sym`` when there are none)."""
    return ca.vertcat(*rows) if rows else sym.zeros(0, 1)


__all__ = ["MultiPhaseTranscription", "clear_cache", "transcribe"]
