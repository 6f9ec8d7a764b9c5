"""The compiled shooting function: states and costates integrated together (seed appendix A).

From the problem's canonical system (:mod:`.hamiltonian`) one CasADi function
integrates states and costates from ``t0`` with a fixed-step fourth-order
Runge-Kutta scheme, the control being found at every stage by the control
law of :mod:`.control`: a safeguarded Newton iteration on ``dH/du = 0``
started from the previous stage's value, and at every step also from the
guess's control there, keeping the candidate of least ``H``.  The Jacobian
of the shooting residuals (the seed's state-transition matrix product, eq.
A.1.6) comes from CasADi's forward AD through that integrator.  Without their compiled
objects (:mod:`.native`) the functions run in CasADi's virtual machine, around the RK4
step compiled as a kernel once that pays (:mod:`..kernels`): the same numbers.

Two parametrisations of the trajectory are supported:

* ``"time"``: ``t = L sigma`` with ``sigma`` in [0, 1] and the final time
  ``L = tf`` an unknown, closed by ``H(tf) + dphi/dtf = 0``, or given when
  the problem fixes the final time (no Hamiltonian residual then).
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

import copy
import hashlib
import time
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from ...problem.ocp import OptimalControlProblem
from .. import kernels
from ..kernels import kernel
from . import native
from .control import SX_OPTIONS, least_hamiltonian, newton_control
from .hamiltonian import Canonical
from .jacobian import forward_jacobian
from .last_call import LastCall
from .layout import ShootingLayout

__all__ = ["INPUT_NAMES", "ShootingLayout", "Shooter", "clear_cache", "shooter_for"]

#: Regula-falsi iterations locating a switch of a bang-bang control inside a step.
SWITCH_ITERATIONS = 4

#: Directions of the step's one compiled derivative around kernels (its ``max_num_dir``):
#: the Jacobian's ``n_z + 1`` directions are evaluated this many at a time, padded with
#: zero directions to a multiple.  On the ascent's heat-limited polish
#: (``benchmarks/bench_shooting_jacobian.py --kernels``, 3 runs) the step with its
#: derivative in 1, 2, 3 and all 6 directions took 1.2-1.4, 1.8-2.3, 2.4-2.5 and 4.1-4.4 s
#: to build (the compiles) and 21-29, 18-20, 16-17 and 15-16 ms per Jacobian (110-127 ms
#: in the virtual machine): one direction, since a first run evaluates some 40 Jacobians.
KERNEL_DIRECTIONS = 1

#: Largest step compiled as a kernel (``SX`` instructions; :func:`..kernels.kernel`): the
#: ascent's has 1,890, compiled with its derivative in one direction in 1.2-1.4 s; the
#: limit bounds that to some 6 s for a user's heavier model.
KERNEL_MAX_INSTRUCTIONS = 8_000

#: Names of the numeric inputs of every shooting call after the unknowns ``z``.
INPUT_NAMES: tuple[str, ...] = ("p", "x0", "target", "L", "lo", "hi", "a_guess", "ds", "u_ref")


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
    control bounds, a control guess at the start of each segment, the
    step sizes in ``sigma`` (``steps`` values summing to 1) and the guess's
    control at the end of every step (n_u by ``steps``).  They are inputs
    rather than constants so one compiled shooter serves every vehicle,
    terminal condition and continuation step of the same structure.
    """

    def __init__(self, canonical: Canonical, layout: ShootingLayout, jit: bool = False):
        t0 = time.perf_counter()
        self.canonical = canonical
        self.layout = layout
        self._opts: dict[str, Any] = {}
        if jit:
            self._opts = {"jit": True, "compiler": "shell", "jit_cleanup": True,
                          "jit_options": {"flags": ["-O1"], "verbose": False}}
        self._exprs: dict[str, Any] | None = None      # the graph, built on first need
        self._kernels = True        # the graph around compiled kernels (:mod:`..kernels`)
        self._kernel_graph = False  # whether the graph built has them
        self._twin: Shooter | None = None   # the same without kernels (:meth:`_plain`)
        self._functions: dict[str, ca.Function] = {}
        self._symbolic_functions: dict[str, ca.Function] = {}
        self._native_key: str | None = None
        #: How each function runs: ``{name: info}`` with ``compiled`` (machine code
        #: from the disk cache of :mod:`.native`) or not, and why.
        self.native_info: dict[str, dict[str, Any]] = {}
        self._last_rj = LastCall()          # the last residual_jacobian: (r, J, J_L)
        self._step, self._a_start, self._parts_digest = _parts(canonical, layout, self)
        self.build_s = time.perf_counter() - t0

    # ------------------------------------------------------------------
    def _step_function(self) -> ca.Function:
        can, lay = self.canonical, self.layout
        pr = can.problem
        nx, nu, npar = pr.n_x, pr.n_u, pr.n_p
        Y = ca.SX.sym("Y", 2 * nx + 1)
        a = ca.SX.sym("a", nu)
        a_ref = ca.SX.sym("a_ref", nu)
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
        if lay.newton_guess:
            # The minimum principle's control at the step's end (the next step's start):
            # the one carried along, or the one Newton finds from the guess's control
            # there, whichever has the lower H.
            b = newton_control(can, Yn[:nx], Yn[nx:2 * nx], a_ref, p, lo, hi,
                               lay.newton_guess, smax)
            an = least_hamiltonian(can, Yn[:nx], Yn[nx:2 * nx], p, an, b)
        return ca.Function("rk4_step", [Y, a, ds, a_ref, L, p, lo, hi, x0s],
                           [Yn, an, ca.SX(-1.0)], SX_OPTIONS)

    def _bang_bang_step_function(self) -> ca.Function:
        """The RK4 step of a control-affine H: the control is bang-bang, switching inside the step.

        With one control entering ``H`` linearly, the minimum principle gives
        ``u = lo`` where the switching function ``sigma = dH/du > 0`` and ``u =
        hi`` where it is negative (:data:`SWITCH_ITERATIONS` regula-falsi steps
        locate a sign change of ``sigma`` inside a step, which is then split
        there).  The residuals stay smooth in the unknowns, since the switching
        time moves smoothly with them.  The third output is the switching time
        within the step (s), or -1 without a switch.
        """
        can, lay = self.canonical, self.layout
        pr = can.problem
        nx, npar = pr.n_x, pr.n_p
        Y = ca.SX.sym("Y", 2 * nx + 1)
        a = ca.SX.sym("a", 1)
        a_ref = ca.SX.sym("a_ref", 1)
        ds = ca.SX.sym("ds")
        L = ca.SX.sym("L")
        p = ca.SX.sym("p", npar)
        lo = ca.SX.sym("lo", 1)
        hi = ca.SX.sym("hi", 1)
        x0s = ca.SX.sym("x0s")

        def F(Yv, uv):
            f, mHx = can.rhs(Yv[:nx], Yv[nx:2 * nx], uv, p)
            kappa = L if lay.mode == "time" else (L - x0s) / f[lay.stop]
            return kappa * ca.vertcat(f, mHx, 1.0)

        def rk4(Yv, h, uv):
            k1 = F(Yv, uv)
            k2 = F(Yv + 0.5 * h * k1, uv)
            k3 = F(Yv + 0.5 * h * k2, uv)
            k4 = F(Yv + h * k3, uv)
            return Yv + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

        def sigma(Yv):
            return can.control_eq(Yv[:nx], Yv[nx:2 * nx], a, p)[0]

        s0 = sigma(Y)
        u0 = ca.if_else(s0 > 0, lo, hi)
        u1 = ca.if_else(s0 > 0, hi, lo)
        Y_full = rk4(Y, ds, u0)
        s1 = sigma(Y_full)
        # regula falsi on theta in (0, 1), sigma(theta) from an RK4 sub-step of theta ds
        ta, sa, tb, sb = ca.SX(0.0), s0, ca.SX(1.0), s1
        for _ in range(SWITCH_ITERATIONS):
            th = ta - sa * (tb - ta) / (sb - sa)
            sth = sigma(rk4(Y, th * ds, u0))
            same = sth * sa > 0
            ta, sa, tb, sb = (ca.if_else(same, th, ta), ca.if_else(same, sth, sa),
                              ca.if_else(same, tb, th), ca.if_else(same, sb, sth))
        th = ta - sa * (tb - ta) / (sb - sa)
        Y_mid = rk4(Y, th * ds, u0)
        Y_split = rk4(Y_mid, (1.0 - th) * ds, u1)
        switch = s0 * s1 < 0
        Yn = ca.if_else(switch, Y_split, Y_full)
        an = ca.if_else(sigma(Yn) > 0, lo, hi)
        t_sw = ca.if_else(switch, Y_mid[2 * nx], -1.0)
        return ca.Function("rk4_bang_bang_step", [Y, a, ds, a_ref, L, p, lo, hi, x0s],
                           [Yn, an, t_sw], SX_OPTIONS)

    def _start_function(self) -> ca.Function:
        """The control at a segment start: Newton on ``dH/du = 0`` from a guess.

        One safeguarded Newton iteration (:func:`~.control.newton_control`)
        repeated ``newton_start`` times by ``mapaccum``: the same operations in
        the same order as the unrolled iterations (the same numbers), with a graph
        ``newton_start`` times smaller to build (it runs once per segment only).
        """
        can, lay = self.canonical, self.layout
        pr = can.problem
        nx, nu, npar = pr.n_x, pr.n_u, pr.n_p
        u = ca.SX.sym("u", nu)
        x = ca.SX.sym("x", nx)
        lam = ca.SX.sym("lam", nx)
        p = ca.SX.sym("p", npar)
        lo = ca.SX.sym("lo", nu)
        hi = ca.SX.sym("hi", nu)
        one = ca.Function("newton_control_step", [u, x, lam, p, lo, hi],
                          [newton_control(can, x, lam, u, p, lo, hi, 1, lay.control_step_max)],
                          SX_OPTIONS)
        xs, ls = ca.MX.sym("xs", nx), ca.MX.sym("ls", nx)
        ag, pm = ca.MX.sym("ag", nu), ca.MX.sym("p", npar)
        lom, him = ca.MX.sym("lo", nu), ca.MX.sym("hi", nu)
        if lay.newton_start == 0:
            return ca.Function("a_start", [xs, ls, ag, pm, lom, him], [ag])
        us = one.mapaccum("newton_start", lay.newton_start)(ag, xs, ls, pm, lom, him)
        return ca.Function("a_start", [xs, ls, ag, pm, lom, him], [us[:, -1]])

    def _segment_function(self, acc: ca.Function, n_seg: int) -> ca.Function:
        """One segment: the start control by Newton from a guess, then ``n_seg`` RK4 steps."""
        pr = self.canonical.problem
        nx, nu, npar = pr.n_x, pr.n_u, pr.n_p
        a_start_fn = self._a_start
        xs_m = ca.MX.sym("xs", nx)
        ls_m = ca.MX.sym("ls", nx)
        ag_m = ca.MX.sym("ag", nu)
        ds_m = ca.MX.sym("ds", 1, n_seg)
        ur_m = ca.MX.sym("u_ref", nu, n_seg)
        L_m = ca.MX.sym("L")
        p_m = ca.MX.sym("p", npar)
        lo_m = ca.MX.sym("lo", nu)
        hi_m = ca.MX.sym("hi", nu)
        x0s_m = ca.MX.sym("x0s")
        a0 = a_start_fn(xs_m, ls_m, ag_m, p_m, lo_m, hi_m)
        Ytr, Atr, Tsw = acc(ca.vertcat(xs_m, ls_m, 0.0), a0, ds_m, ur_m, L_m, p_m, lo_m, hi_m,
                            x0s_m)
        segment = ca.Function("segment", [xs_m, ls_m, ag_m, ds_m, ur_m, L_m, p_m, lo_m, hi_m,
                                          x0s_m], [Ytr, Atr, a0, Tsw])
        return segment


    def _graph(self) -> dict[str, Any]:
        """The expression graph of the shooting (built once, only when a function is
        evaluated symbolically: a compiled one does not need it)."""
        if self._exprs is None:
            t0 = time.perf_counter()
            self._build()
            self.build_s += time.perf_counter() - t0
        return self._exprs

    def _build(self) -> None:
        can, lay = self.canonical, self.layout
        pr = can.problem
        nx, nu, npar = pr.n_x, pr.n_u, pr.n_p
        M = lay.segments
        n_seg = lay.steps // M
        S = ca.DM(np.asarray(lay.scales, float))
        # the step as a compiled kernel (the same numbers) unless the whole function is jit
        step = self._step
        if self._kernels and not self._opts:
            step = kernel(self._step, {**SX_OPTIONS, "max_num_dir": KERNEL_DIRECTIONS},
                          max_instructions=KERNEL_MAX_INSTRUCTIONS)
        self._kernel_graph = step is not self._step
        acc = step.mapaccum("rk4_segment", n_seg, [0, 1], [0, 1])

        segment = self._segment_function(acc, n_seg)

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
        u_ref = ca.MX.sym("u_ref", nu, lay.steps)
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
            Ytr, Atr, a0, Tsw = segment(starts_x[0], starts_l[0], a_guess, ds_all, u_ref, Lv,
                                        pv, lov, hiv, x0s_v)
        else:
            seg_map = segment.map(M)
            Ytr, Atr, a0, Tsw = seg_map(ca.horzcat(*starts_x), ca.horzcat(*starts_l), a_guess,
                                        ds_all, u_ref, Lv, pv, lov, hiv, x0s_v)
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
        if lay.free_time:
            Hf = can.hamiltonian(xf, lf, uf, pv)
            res.append((Hf + dphi_dt) * lay.time_scale)
        r = ca.vertcat(*res)
        self._inputs = [z, pv, x0, target, L_given, lov, hiv, a_guess, ds_all, u_ref]
        self._names = ["z", *INPUT_NAMES]
        self._exprs = {"r": r, "Y": Ytr, "A": Atr, "a0": a0, "L_used": Lv, "T_sw": Tsw}

    def _function(self, name: str) -> ca.Function:
        """The function ``name`` ("r", "rJ", "traj"): compiled when :mod:`.native` has it."""
        fn = self._functions.get(name)
        if fn is None:
            if self._opts:                          # CasADi's own jit
                fn, info = None, {"compiled": False, "reason": "jit"}
            else:
                t0 = time.perf_counter()
                fn, info = native.lookup(name, self.key_material, self._plain,
                                         key=self._native_key)
                self._native_key = info.get("shooter_key")
                info["lookup_s"] = time.perf_counter() - t0
            self.native_info[name] = info
            fn = fn or self._symbolic(name)
            self._functions[name] = fn
        return fn

    def _call(self, name: str, *args):
        """``self._function(name)(*args)``; a symbolic call is accounted (:func:`.native.note_use`)
        and the compiled object taken up as soon as the background worker has published it."""
        fn = self._function(name)
        info = self.native_info.get(name, {})
        if info.get("compiled") or self._opts:
            return fn(*args)
        c0 = time.process_time()
        out = fn(*args)
        cpu = time.process_time() - c0
        if not self._kernel_graph:
            kernels.note_symbolic(cpu)              # would kernels pay? (:mod:`..kernels`)
        if not info.get("queued"):
            return out
        native.note_use(info, cpu, kernels=self._kernel_graph)
        compiled_fn = native.upgrade(name, info)
        if compiled_fn is not None:
            self._functions[name] = compiled_fn
        return out

    @property
    def key_material(self) -> str:
        """What determines the shooting graph: the serialized step and start-control
        functions and the canonical functions the residuals use (their digest), and the
        layout; with this module's source (:mod:`.native` hashes it) that is everything
        :meth:`_build` reads."""
        return f"{self._parts_digest}\0{self.layout!r}"

    def _symbolic(self, name: str) -> ca.Function:
        """The function ``name`` in CasADi's virtual machine (built once); around compiled
        kernels unless one does not compile (then without, for this shooter)."""
        try:
            return self._symbolic_built(name)
        except RuntimeError as exc:
            if not self._kernels or self._opts:
                raise
            kernels.failed(exc)                      # KeyboardInterrupt if interrupted
            self._kernels, self._exprs = False, None
            self._symbolic_functions.clear()
            return self._symbolic_built(name)

    def _plain(self, name: str) -> ca.Function:
        """The function ``name`` without compiled kernels: what :mod:`.native` generates
        its C from (a graph of plain ``SX`` functions, serialized for the background
        compiler; it asks for ``r`` and ``traj`` only, and derives ``rJ`` from ``r``:
        :func:`.jacobian.jacobian_function`).  The symbolic function itself when that has no
        kernels; otherwise that of a twin without them."""
        self._graph()
        if self._opts or not self._kernel_graph:
            return self._symbolic(name)
        if self._twin is None:
            self._twin = copy.copy(self)
            self._twin._kernels, self._twin._exprs = False, None
            self._twin._symbolic_functions = {}
        return self._twin._symbolic(name)

    def _symbolic_built(self, name: str) -> ca.Function:
        fn = self._symbolic_functions.get(name)
        if fn is None:
            e = self._graph()
            t0 = time.perf_counter()
            if name == "r":
                outs, onames = [e["r"]], ["r"]
            elif name == "rJ":
                # around kernels, directions padded to a multiple of KERNEL_DIRECTIONS
                multiple = KERNEL_DIRECTIONS if self._kernel_graph else 1
                outs = [e["r"], *forward_jacobian(self._symbolic_built("r"), self._inputs,
                                                  e["r"], multiple)]
                onames = ["r", "J", "J_L"]
            else:
                outs, onames = [e["r"], e["Y"], e["A"], e["a0"], e["L_used"], e["T_sw"]], \
                    ["r", "Y", "A", "a0", "L_used", "T_sw"]
            fn = ca.Function(f"shoot_{name}", self._inputs, outs, self._names, onames,
                             self._opts)
            self._symbolic_functions[name] = fn
            self.build_s += time.perf_counter() - t0
        return fn

    def residual(self, z: np.ndarray, args: Sequence[Any]) -> np.ndarray:
        """Scaled shooting residuals at the unknowns ``z`` (see :meth:`residual_names`)."""
        last = self._last_rj.get(z, args)
        return last[0] if last is not None else np.asarray(self._call("r", z, *args)).ravel()

    def residual_jacobian(self, z: np.ndarray, args: Sequence[Any]
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Residuals, their Jacobian ``dr/dz`` and their derivative ``dr/dL`` (given ``L``;
        the last point's answer is kept: :class:`.last_call.LastCall`)."""
        last = self._last_rj.get(z, args)
        if last is not None:
            return last
        r, J, JL = self._call("rJ", z, *args)
        return self._last_rj.put(z, args, (np.asarray(r).ravel(), np.asarray(J),
                                           np.asarray(JL).ravel()))

    # ------------------------------------------------------------------
    def unpack_trajectory(self, z: np.ndarray, args: Sequence[Any]) -> dict[str, np.ndarray]:
        """Integrate from ``z`` and return the histories in physical units.

        Returns a dict with ``t`` (s, n_t), ``x`` and ``lam`` (n_x by n_t),
        ``u`` (n_u by n_t), ``sigma`` (n_t), ``r`` (residuals), ``L`` and
        ``t_switch`` (s: the switching times of a bang-bang control).
        """
        lay = self.layout
        nx = lay.n_x
        M, n_seg = lay.segments, lay.steps // lay.segments
        r, Y, A, a0, L, T_sw = (np.asarray(v) for v in self._call("traj", z, *args))
        S = np.asarray(lay.scales, float)
        x0 = np.asarray(args[1], float).ravel()
        ts, xs, ls, us, sw = [], [], [], [], []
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
            tsw = np.asarray(T_sw, float).reshape(-1)[j * n_seg:(j + 1) * n_seg]
            sw.extend(float(v) + t_off for v in tsw if v >= 0.0)
            t_off = float(ts[-1][-1])
        # Segment j's first point duplicates segment j-1's last (up to the defect): drop it.
        t = np.concatenate([ts[0]] + [tj[1:] for tj in ts[1:]])
        x = np.hstack([xs[0]] + [v[:, 1:] for v in xs[1:]])
        lam = np.hstack([ls[0]] + [v[:, 1:] for v in ls[1:]])
        u = np.hstack([us[0]] + [v[:, 1:] for v in us[1:]])
        sigma = np.concatenate([[0.0], np.cumsum(np.asarray(args[INPUT_NAMES.index("ds")],
                                                            float).ravel())])
        return {"t": t, "x": x, "lam": lam, "u": u, "sigma": sigma, "r": r.ravel(),
                "t_switch": np.asarray(sw, float),
                "L": float(L.ravel()[0])}


_SHOOTERS: dict[Any, Shooter] = {}
_CANONICAL: dict[Any, Canonical] = {}
_PARTS: dict[tuple, tuple[Canonical, ca.Function, ca.Function, str]] = {}


def _parts(can: Canonical, lay: ShootingLayout, sh: Shooter
           ) -> tuple[ca.Function, ca.Function, str]:
    """The RK4 step and start-control functions of ``can`` with the step options of
    ``lay`` (shared by the shooters that differ in steps or segments only), and the
    digest of everything the shooting graph takes from ``can``
    (:attr:`Shooter.key_material`)."""
    key = (id(can), lay.mode, lay.stop, lay.newton_per_stage, lay.newton_start,
           lay.newton_guess, lay.control_step_max)
    hit = _PARTS.get(key)
    if hit is not None and hit[0] is can:
        return hit[1], hit[2], hit[3]
    step = sh._bang_bang_step_function() if can.control_affine else sh._step_function()
    a_start = sh._start_function()
    h = hashlib.sha256()
    for fn in (step, a_start, can.hamiltonian, can.terminal):
        h.update(fn.serialize().encode())
        h.update(b"\0")
    _PARTS[key] = (can, step, a_start, h.hexdigest())
    return step, a_start, _PARTS[key][3]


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
    _PARTS.clear()
