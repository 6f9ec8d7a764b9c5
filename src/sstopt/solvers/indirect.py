"""The seed's indirect method: adjoint equations, Newton shooting, checks (appendix A).

:func:`solve_indirect` solves any :class:`~sstopt.problem.OptimalControlProblem`
through its necessary conditions: states and costates are integrated
together (:mod:`sstopt.solvers.shooting`, everything derived by CasADi AD
from the problem's one ``dynamics``), the control comes from ``dH/du = 0``
by Newton at every step, and the unknown initial costates (and the final
time, or the value of the stopping state, when it is free) are found by a
damped Newton iteration on the terminal residuals.

For the ascent the seed's formulation is used: the heat load ``Q`` rises
monotonically and is the stopping condition (``Q(tf) = C_Q``); the unknowns
are the five initial adjoints and the residuals ``[E - E_f, h - h_f,
lambda_gamma, lambda_W + 1, H]`` in the seed's non-dimensional scaling
(``E/E_ref``, ``h/h_ref``, ``gamma``, ``W/W0``, ``Q``).  Without a heat limit
``Q(tf)`` is free: its transversality ``lambda_Q = 0`` (``lambda_Q`` is
constant) closes the system with ``C_Q`` as one more unknown, or the seed's
search over ``C_Q`` (:func:`search_lambda_q_zero`) finds it.  Other problems
(no monotone state) use the final time as the unknown, closed by ``H(tf) =
-dphi/dtf``.

A solution is called "optimal" only when the shooting residual is below
tolerance, the Hamiltonian is constant and ``dH/du = 0`` along the whole
trajectory with ``d2H/du2 > 0`` (Legendre-Clebsch), the transversality
conditions and the sign of any active inequality multiplier hold, the
residual survives halving the integration step, a ``solve_ivp``
re-simulation of the control reproduces the final state, and, when started
from a direct solution, the objective agrees with it.

Costates are reported in physical units as ``dJ/dx`` (the convention of the
direct solver); the seed's scaled adjoints are ``lambda * S`` with the scales
of :func:`seed_scales`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline

from ..problem.ocp import InitialGuess, OptimalControlProblem
from ..solution import INFEASIBLE, NOT_CONVERGED, OPTIMAL, Solution
from .shooting import NewtonResult, Shooter, ShootingLayout, damped_newton, shooter_for

__all__ = ["IndirectOptions", "ShootingSetup", "estimate_costates", "polish",
           "search_lambda_q_zero", "seed_scales", "solve_indirect"]


@dataclass(frozen=True)
class IndirectOptions:
    """Options of the indirect (shooting) solver.

    Parameters
    ----------
    steps : int
        Fourth-order Runge-Kutta steps over the trajectory.  600 reproduces
        2400 steps to 1e-9 in the unknowns on the baseline.
    segments : int
        Shooting segments: 1 is the seed's single shooting; more (a divisor
        of ``steps``) is multiple shooting, more robust from poor guesses.
    grid_exponent : float or None
        Steps are uniform in ``s = sigma ** (1 / grid_exponent)``; an exponent
        above 1 crowds steps near ``t0``.  None: 2.5 when stopping on a state
        (the ascent's ``Q`` grows slowly during the fast initial dive: with 600
        steps this brings the final-state error from 2e-5 at exponent 1.5 to
        1.4e-6), 1.0 in time.
    newton_per_stage : int
        Newton iterations on ``dH/du = 0`` at each Runge-Kutta stage, started
        from the previous stage's control.
    newton_start : int
        Newton iterations at ``t0`` (and at each segment start).
    control_step_max : float
        Largest Newton step of the control, control units (rad).
    u_start : tuple of float or None
        First guess of the control at ``t0``; None is the seed's 1 deg
        (0.01745 rad) for every control, clamped into the bounds.
    stop_state : str or None
        Name of the monotone state used as the stopping condition; "auto"
        picks ``Q`` for the ascent (``meta["stop_state"]`` when a problem
        names one) and none otherwise; None forces the final time as unknown.
    free_stop : {"joint", "search"}
        When the stopping state's final value is free: solve its value together
        with the adjoints ("joint"), or search it by the seed's outer iteration
        on ``lambda_Q = 0`` ("search").
    tol : float
        Convergence of the shooting: ``max |r| <= tol`` (scaled residuals).
    max_iter : int
        Newton iterations.
    sigma_min : float
        Smallest Newton step size before giving up.
    broyden : bool
        Broyden updates of the Jacobian between exact evaluations.
    hamiltonian_tol : float
        Largest accepted ``max |H(t) + dphi/dtf| T`` and ``max |dH/du| T``
        along the solution (``T`` the problem's typical final time, s).
    refine_tol : float
        Largest accepted change of the unknowns (scaled) when the integration
        step is halved, estimated by one Newton step (the integration error of
        the answer).
    resim_tol : float
        Largest accepted relative re-simulation error (``Solution.check``).
    objective_tol : float
        Largest accepted ``|J - J_direct|`` when started from a direct solution.
    jit : bool
        Compile the shooting functions to machine code (needs a C compiler;
        about 10 s once per structure, then a few times faster).
    scales : tuple of float or None
        State scales ``S`` of the unknowns and residuals; None: :func:`seed_scales`.
    """

    steps: int = 600
    segments: int = 1
    grid_exponent: float | None = None
    newton_per_stage: int = 2
    newton_start: int = 40
    control_step_max: float = 0.1
    u_start: tuple[float, ...] | None = None
    stop_state: str | None = "auto"
    free_stop: str = "joint"
    tol: float = 1e-10
    max_iter: int = 30
    sigma_min: float = 1.0 / 1024
    broyden: bool = True
    hamiltonian_tol: float = 1e-7
    refine_tol: float = 1e-6
    resim_tol: float = 1e-6
    objective_tol: float = 1e-5
    jit: bool = False
    scales: tuple[float, ...] | None = None


# ----------------------------------------------------------------------
# Scales and structure
# ----------------------------------------------------------------------
def seed_scales(problem: OptimalControlProblem) -> np.ndarray:
    """State scales ``S`` of the seed's non-dimensional variables (section 4.3).

    For the ascent ``[E_ref, h_ref, 1, W0, 1]`` (ft, ft, rad, lb, 1): ``E/E_ref``
    with ``E_ref = h_ref + V_ref^2/(2 g)``, ``h/h_ref``, ``gamma``, ``W/W0`` and
    the already non-dimensional ``Q``; the seed's adjoints are then ``lambda S``
    (so ``lambda_W(tf) = -1``).  Other problems: their ``x_scale``.
    """
    case = problem.meta.get("case")
    if case is None or problem.state_names != ("E", "h", "gamma", "W", "Q"):
        return np.asarray(problem.x_scale, float)
    from ..problem.ascent import reference_energy_ft  # noqa: PLC0415

    return np.array([reference_energy_ft(case), case.atmosphere.h_ref_ft, 1.0,
                     case.vehicle.W0_lb, 1.0])


def stop_index(problem: OptimalControlProblem, options: IndirectOptions) -> int | None:
    """Index of the stopping state, or None for the final time as unknown."""
    name = options.stop_state
    if name == "auto":
        name = problem.meta.get("stop_state")
        if name is None and problem.meta.get("case") is not None and "Q" in problem.state_names:
            name = "Q"
    if name is None:
        return None
    if name not in problem.state_names:
        raise ValueError(f"stop_state {name!r} is not a state of {problem.name}")
    return problem.state_names.index(name)


@dataclass
class ShootingSetup:
    """A shooting problem ready to run: layout, compiled shooter and numeric inputs.

    Attributes
    ----------
    problem : OptimalControlProblem
        The problem.
    options : IndirectOptions
        Options.
    layout : ShootingLayout
        What is fixed, free and unknown.
    shooter : Shooter
        The compiled functions.
    args : list
        Numeric inputs after ``z``: ``p, x0, target, L, lo, hi, a_guess, ds``.
    active_upper : tuple of int
        ``final_upper`` states treated as active (``x_i(tf) = bound``).
    """

    problem: OptimalControlProblem
    options: IndirectOptions
    layout: ShootingLayout
    shooter: Shooter
    args: list
    active_upper: tuple[int, ...] = ()

    @property
    def scales(self) -> np.ndarray:
        """State scales ``S``."""
        return np.asarray(self.layout.scales, float)

    @property
    def L_given(self) -> float:
        """The given ``L`` (stopping value) when it is not an unknown."""
        return float(self.args[3])

    def with_inputs(self, **changes: Any) -> ShootingSetup:
        """A copy with some numeric inputs replaced (``p``, ``x0``, ``target``, ``L``, ...)."""
        order = ["p", "x0", "target", "L", "lo", "hi", "a_guess", "ds"]
        args = list(self.args)
        for k, v in changes.items():
            args[order.index(k)] = np.asarray(v, float) if k != "L" else float(v)
        return dataclasses.replace(self, args=args)

    def residual(self, z: np.ndarray) -> np.ndarray:
        """Scaled residuals at ``z``."""
        return self.shooter.residual(z, self.args)

    def residual_jacobian(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Residuals, ``dr/dz`` and ``dr/dL``."""
        return self.shooter.residual_jacobian(z, self.args)

    def newton(self, z0: np.ndarray, **overrides: Any) -> NewtonResult:
        """Damped Newton from ``z0`` (options from :class:`IndirectOptions`)."""
        o = self.options
        lay = self.layout

        def project(z):
            if lay.L_free:
                lo = (float(self.args[1][lay.stop]) / lay.L_scale if lay.mode == "stop"
                      else 0.0)
                z = z.copy()
                z[-1] = max(z[-1], lo + 1e-3 * abs(z[-1] - lo) + 1e-9)
            return z

        kw = dict(tol=o.tol, max_iter=o.max_iter, sigma_min=o.sigma_min, broyden=o.broyden,
                  project=project)
        kw.update(overrides)
        return damped_newton(lambda z: self.residual_jacobian(z)[:2], self.residual, z0, **kw)

    def trajectory(self, z: np.ndarray) -> dict[str, np.ndarray]:
        """Histories from ``z`` (see :meth:`Shooter.unpack_trajectory`)."""
        return self.shooter.unpack_trajectory(z, self.args)

    def L_of(self, z: np.ndarray) -> float:
        """``L`` (tf or the stopping value) at the unknowns ``z``."""
        return float(z[-1] * self.layout.L_scale) if self.layout.L_free else self.L_given

    def refined(self, factor: int = 2) -> ShootingSetup:
        """The same problem with ``factor`` times as many integration steps."""
        lay = dataclasses.replace(self.layout, steps=self.layout.steps * factor)
        sh = shooter_for(self.problem, lay, jit=False)
        ds = np.asarray(self.args[-1], float).ravel()
        s = np.concatenate([[0.0], np.cumsum(ds)])
        fine = np.interp(np.arange(lay.steps + 1) / factor, np.arange(s.size), s)
        return dataclasses.replace(self, layout=lay, shooter=sh,
                                   args=[*self.args[:-1], np.diff(fine)[None, :]])


def _grid(n: int, exponent: float) -> np.ndarray:
    s = (np.arange(n + 1) / n) ** exponent
    return np.diff(s)[None, :]


def make_setup(problem: OptimalControlProblem, options: IndirectOptions | None = None, *,
               stop_fixed: bool | None = None, L: float | None = None,
               active_upper: tuple[int, ...] | None = None,
               a_guess: np.ndarray | None = None) -> ShootingSetup:
    """Build the shooting problem of ``problem``.

    Parameters
    ----------
    problem : OptimalControlProblem
        The problem.
    options : IndirectOptions, optional
        Options.
    stop_fixed : bool, optional
        With a stopping state: whether its final value ``L`` is given (True)
        or an unknown (False).  None: given when the problem fixes it (an
        equality or an active upper bound), unknown otherwise.
    L : float, optional
        The stopping value when given (default: the problem's bound on it).
    active_upper : tuple of int, optional
        ``final_upper`` states to treat as active (default: all).
    a_guess : ndarray, optional
        Control guesses at the segment starts (n_u by segments); the first
        column is replaced by ``u_start``.
    """
    o = options or IndirectOptions()
    pr = problem
    nx = pr.n_x
    s = stop_index(pr, o)
    upper = tuple(pr.final_upper) if active_upper is None else tuple(active_upper)
    fixed_vals: dict[int, float] = dict(pr.final_equalities)
    for i in upper:
        fixed_vals[i] = float(pr.final_upper[i])
    S = np.asarray(o.scales if o.scales is not None else seed_scales(pr), float)
    target = np.zeros(nx)
    for i, v in fixed_vals.items():
        target[i] = v
    if s is None:
        mode, L_free, Lv = "time", True, 0.0
        fixed = tuple(sorted(fixed_vals))
        L_scale = float(pr.tf_guess)
    else:
        mode = "stop"
        if stop_fixed is None:
            stop_fixed = s in fixed_vals
        L_free = not stop_fixed
        if stop_fixed:
            Lv = float(L if L is not None else fixed_vals[s])
            target[s] = Lv
        else:
            Lv = 0.0
            fixed_vals.pop(s, None)
        fixed = tuple(sorted(i for i in fixed_vals if i != s))
        L_scale = float(pr.x_scale[s])
    free = tuple(i for i in range(nx) if i not in fixed and not (mode == "stop" and i == s
                                                                  and not L_free))
    expo = o.grid_exponent if o.grid_exponent is not None else (2.5 if mode == "stop" else 1.0)
    lay = ShootingLayout(mode=mode, stop=s, fixed=fixed, free=free, L_free=L_free,
                         steps=o.steps, segments=o.segments,
                         newton_per_stage=o.newton_per_stage, newton_start=o.newton_start,
                         control_step_max=o.control_step_max, scales=tuple(float(v) for v in S),
                         time_scale=float(pr.tf_guess), L_scale=L_scale)
    sh = shooter_for(pr, lay, jit=o.jit)
    lo = np.asarray(pr.u_lower, float)
    hi = np.asarray(pr.u_upper, float)
    u0 = (np.full(pr.n_u, math.radians(1.0)) if o.u_start is None
          else np.asarray(o.u_start, float))
    u0 = np.clip(u0, lo, hi)
    ag = np.tile(u0[:, None], (1, o.segments))
    if a_guess is not None and o.segments > 1:
        ag[:, 1:] = np.asarray(a_guess, float)[:, 1:]
    args = [np.asarray(pr.parameter_values, float), np.asarray(pr.x0, float), target, Lv,
            lo, hi, ag, _grid(o.steps, expo)]
    return ShootingSetup(pr, o, lay, sh, args, tuple(i for i in upper if i != s or stop_fixed))


# ----------------------------------------------------------------------
# Starting points
# ----------------------------------------------------------------------
def z_from_guess(setup: ShootingSetup, guess: InitialGuess | Solution) -> np.ndarray:
    """Unknowns from a guess with costates (``dJ/dx``, physical units).

    Initial costates (scaled), and for multiple shooting the states and
    costates at the segment starts, interpolated where the guess's stopping
    state (or time) equals the node's value; ``L`` from the guess's end.
    The segment-start control guesses are set in ``setup`` as a side effect.
    """
    g = guess.as_guess() if isinstance(guess, Solution) else guess
    if g.costates is None:
        raise ValueError("the guess has no costates")
    lay = setup.layout
    S = setup.scales
    nx = lay.n_x
    t = np.asarray(g.t, float)
    z = [np.asarray(g.costates, float)[:, 0] * S]
    L = (float(g.x[lay.stop, -1]) if lay.mode == "stop" else float(t[-1]))
    if lay.mode == "stop" and not lay.L_free:
        L = setup.L_given
    if lay.segments > 1:
        ds = np.asarray(setup.args[-1], float).ravel()
        sig = np.concatenate([[0.0], np.cumsum(ds)])
        n_seg = lay.steps // lay.segments
        ag = np.asarray(setup.args[6], float).copy()
        for j in range(1, lay.segments):
            sj = sig[j * n_seg]
            if lay.mode == "stop":
                x_s = np.asarray(g.x[lay.stop], float)
                target_s = x_s[0] + sj * (L - x_s[0])
                tj = float(np.interp(target_s, np.maximum.accumulate(x_s), t))
            else:
                tj = sj * t[-1]
            xj = np.array([np.interp(tj, t, g.x[i]) for i in range(nx)])
            lj = np.array([np.interp(tj, t, g.costates[i]) for i in range(nx)])
            z += [xj / S, lj * S]
            ag[:, j] = [np.interp(tj, t, g.u[k]) for k in range(g.u.shape[0])]
        setup.args[6] = ag
    if lay.L_free:
        z.append(np.array([L / lay.L_scale]))
    return np.concatenate(z)


def estimate_costates(problem: OptimalControlProblem, guess: InitialGuess) -> InitialGuess:
    """Costates consistent with a state/control guess, by least squares (no solver run).

    Along the guess, the adjoint equation is linear: ``lambda(t) = Psi(t)
    lambda(tf)`` with ``dPsi/dt = -f_x^T Psi``, ``Psi(tf) = I`` (integrated
    backwards with the Jacobians at the guess points).  ``lambda(tf)`` is
    ``dphi/dx`` on the free final states; its other components are chosen
    so that ``dH/du = 0`` at the guess points and ``H(tf) = -dphi/dtf`` hold
    in the least-squares sense.  A crude but generic first guess for the
    shooting when no costates are known.
    """
    from scipy.linalg import expm  # noqa: PLC0415

    nx, nu = problem.n_x, problem.n_u
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", nu)
    p = ca.SX.sym("p", problem.n_p)
    f = ca.vertcat(problem.dynamics(x, u, p))
    jac = ca.Function("guess_jacobians", [x, u, p], [f, ca.jacobian(f, x), ca.jacobian(f, u)])
    xf = ca.SX.sym("xf", nx)
    tfs = ca.SX.sym("tf")
    phi = problem.objective(xf, tfs)
    term = ca.Function("term", [xf, tfs], [ca.gradient(phi, xf), ca.gradient(phi, tfs)])
    pv = np.asarray(problem.parameter_values, float)
    t = np.asarray(guess.t, float)
    n = t.size
    F, A, B = [], [], []
    for k in range(n):
        fk, Ak, Bk = jac(guess.x[:, k], guess.u[:, k], pv)
        F.append(np.asarray(fk).ravel())
        A.append(np.asarray(Ak))
        B.append(np.asarray(Bk))
    Psi = [np.eye(nx)]
    for k in range(n - 1, 0, -1):
        Abar = 0.5 * (A[k] + A[k - 1])
        Psi.append(expm(Abar.T * (t[k] - t[k - 1])) @ Psi[-1])
    Psi = Psi[::-1]
    dphi, dphit = (np.asarray(v).ravel() for v in term(guess.x[:, -1], t[-1]))
    fixed = sorted(set(problem.final_equalities) | set(problem.final_upper))
    free = [i for i in range(nx) if i not in fixed]
    # lambda(tf) = base + E nu, nu the unknown components on the fixed states.
    base = np.zeros(nx)
    base[free] = dphi[free]
    base[fixed] = dphi[fixed]
    Emat = np.zeros((nx, len(fixed)))
    for c, i in enumerate(fixed):
        Emat[i, c] = 1.0
    rows, rhs = [], []
    scale_u = 1.0 / max(n, 1)
    for k in range(n):
        G = B[k].T @ Psi[k]
        rows.append(scale_u * G @ Emat)
        rhs.append(-scale_u * G @ base)
    rows.append((F[-1] @ Emat)[None, :])
    rhs.append(np.array([-dphit[0] - F[-1] @ base]))
    Amat = np.vstack(rows)
    bvec = np.concatenate(rhs)
    nu_ls = np.linalg.lstsq(Amat, bvec, rcond=None)[0] if fixed else np.zeros(0)
    lam_f = base + Emat @ nu_ls
    lam = np.column_stack([Psi[k] @ lam_f for k in range(n)])
    return InitialGuess(t=t, x=np.asarray(guess.x, float), u=np.asarray(guess.u, float),
                        costates=lam)


# ----------------------------------------------------------------------
# The solver
# ----------------------------------------------------------------------
def solve_indirect(problem: OptimalControlProblem, guess: InitialGuess | Solution | None = None,
                   options: IndirectOptions | None = None, *,
                   reference: Solution | None = None, method: str = "indirect") -> Solution:
    """Solve ``problem`` by the seed's indirect method (Newton shooting on the adjoints).

    Parameters
    ----------
    problem : OptimalControlProblem
        The problem.
    guess : InitialGuess or Solution, optional
        A start with costates (``dJ/dx``): a direct solution, a neighbouring
        indirect solution.  Without costates (or without a guess): the ascent
        is started by the seed's continuation from short trajectories
        (:func:`~sstopt.solvers.continuation.continuation_from_scratch`);
        other problems from :func:`estimate_costates` on their own guess.
    options : IndirectOptions, optional
        Options.
    reference : Solution, optional
        A solution whose objective the answer must match (``objective_tol``).
    method : str
        Label stored in the returned solution.

    Returns
    -------
    Solution
        ``status`` "optimal" only after every check (see the module
        docstring); ``info["shooting"]`` has the unknowns, residuals and the
        Newton log.
    """
    t_start = time.perf_counter()
    o = options or IndirectOptions()
    if guess is None or (guess.costates if isinstance(guess, Solution | InitialGuess)
                         else None) is None:
        if problem.meta.get("case") is not None and stop_index(problem, o) is not None:
            from .continuation import continuation_from_scratch  # noqa: PLC0415

            return continuation_from_scratch(problem, options=o)
        base = guess if guess is not None else (
            problem.initial_guess() if problem.initial_guess is not None else None)
        if base is None:
            raise ValueError(f"{problem.name}: no guess to start the indirect method from")
        if isinstance(base, Solution):
            base = base.as_guess()
        guess = estimate_costates(problem, base)
    sol = _solve_from(problem, guess, o, reference=reference, method=method)
    sol.timings["total"] = time.perf_counter() - t_start
    return sol


def _structures(problem: OptimalControlProblem, guess, o: IndirectOptions):
    """Active-set candidates ``(stop_fixed, active_upper)`` in the order to try.

    First the active set the guess suggests (an upper bound the guess ends
    strictly inside is taken inactive), then all upper bounds active, then none.
    """
    s = stop_index(problem, o)
    g = guess.as_guess() if isinstance(guess, Solution) else guess
    uppers = tuple(problem.final_upper)

    def inside(i: int) -> bool:
        b = float(problem.final_upper[i])
        return bool(g.x[i, -1] < b - 1e-6 * max(abs(b), float(problem.x_scale[i])))

    first = tuple(i for i in uppers if not inside(i))
    out: list[tuple[bool | None, tuple[int, ...]]] = []
    for act in (first, uppers, ()):
        cand = (None if s is None else bool(s in problem.final_equalities or s in act), act)
        if cand not in out:
            out.append(cand)
    return out


def _solve_from(problem, guess, o, *, reference=None, method="indirect") -> Solution:
    attempts: list[Solution] = []
    s = stop_index(problem, o)
    for stop_fixed, active in _structures(problem, guess, o):
        t0 = time.perf_counter()
        if s is not None and not stop_fixed and o.free_stop == "search":
            sol = search_lambda_q_zero(problem, guess, o, reference=reference, method=method)
        else:
            setup = make_setup(problem, o, stop_fixed=stop_fixed, active_upper=active)
            build = time.perf_counter() - t0
            z0 = z_from_guess(setup, guess)
            nr = setup.newton(z0)
            sol = assemble_solution(setup, nr, method=method, reference=reference,
                                    timings={"build": build,
                                             "solve": time.perf_counter() - t0 - build})
        attempts.append(sol)
        if sol.success or not _wrong_active_set(sol):
            break
        if sol.costates is not None and np.all(np.isfinite(sol.costates)):
            guess = sol
    best = next((a for a in attempts if a.success), attempts[-1])
    if len(attempts) > 1:
        best.info["active_set_attempts"] = [a.info.get("shooting", {}).get("active_upper")
                                            for a in attempts]
    return best


def _wrong_active_set(sol: Solution) -> bool:
    return bool(sol.checks.get("inequality_multiplier_sign_ok") is False
                or sol.checks.get("final_upper_violated"))


# ----------------------------------------------------------------------
# Assembling and checking a solution
# ----------------------------------------------------------------------
def assemble_solution(setup: ShootingSetup, nr: NewtonResult, *, method: str = "indirect",
                      reference: Solution | None = None, timings: dict | None = None,
                      check: bool = True) -> Solution:
    """Turn a shooting result into a checked :class:`Solution`."""
    t0 = time.perf_counter()
    pr, o, lay = setup.problem, setup.options, setup.layout
    names = pr.state_names
    tr = setup.trajectory(nr.z)
    t, x, lam, u = tr["t"], tr["x"], tr["lam"], tr["u"]
    S = setup.scales
    can = setup.shooter.canonical
    pv = np.asarray(pr.parameter_values, float)
    n_t = t.size
    finite = bool(np.all(np.isfinite(x)) and np.all(np.isfinite(lam)) and np.all(np.isfinite(u))
                  and np.all(np.diff(t) > 0))
    T = lay.time_scale
    checks: dict[str, Any] = {"shooting_residual": nr.residual_norm,
                              "shooting_converged": bool(nr.converged)}
    info: dict[str, Any] = {
        "shooting": {
            "mode": lay.mode,
            "stop_state": None if lay.stop is None else names[lay.stop],
            "stop_value": None if lay.stop is None else tr["L"],
            "active_upper": [names[i] for i in setup.active_upper],
            "unknowns": dict(zip(lay.unknown_names(names), (float(v) for v in nr.z),
                                 strict=True)),
            "residuals": dict(zip(lay.residual_names(names), (float(v) for v in nr.r),
                                  strict=True)),
            "z": nr.z.copy(),
            "scales": S.tolist(),
            "lambda0_scaled": (nr.z[:pr.n_x]).tolist(),
            "steps": lay.steps,
            "segments": lay.segments,
            "newton_log": nr.log,
            "newton_message": nr.message,
            "sigma": [e["sigma"] for e in nr.log],
        },
    }
    problems: list[str] = []
    if not nr.converged:
        problems.append(f"the shooting did not converge ({nr.message})")
    if not finite:
        sol = Solution(problem=pr, method=method, status=NOT_CONVERGED,
                       message="The indirect method failed: the integration of states and "
                       f"adjoints broke down ({nr.message}).", t=t, x=x, u=u,
                       control=lambda _t: np.full(pr.n_u, np.nan), objective=math.inf,
                       costates=lam, iterations=nr.iterations, nfev=nr.nfev,
                       timings=dict(timings or {}), checks=checks, info=info)
        return sol
    H, Hu, Huu, Hp = (np.asarray(v) for v in can.diagnostics.map(n_t)(x, lam, u, pv))
    tf = float(t[-1])
    phi, dphi_dx, dphi_dt = (np.asarray(v).ravel() for v in can.terminal(x[:, -1], tf))
    lo = np.asarray(pr.u_lower, float)[:, None]
    hi = np.asarray(pr.u_upper, float)[:, None]
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    at_lo = np.abs(u - lo) <= 1e-9 * span
    at_hi = np.abs(u - hi) <= 1e-9 * span
    clamped = at_lo | at_hi
    interior = ~clamped
    H_dev = float(np.max(np.abs(H.ravel() + dphi_dt[0]))) * T
    Hu_max = float(np.max(np.abs(Hu[interior]))) * T if np.any(interior) else 0.0
    huu = np.array([np.linalg.eigvalsh(np.atleast_2d(Huu[:, k * pr.n_u:(k + 1) * pr.n_u])).min()
                    for k in range(n_t)]) if pr.n_u > 1 else Huu.ravel()
    lc_min = float(np.min(huu[interior.all(axis=0)])) * T if np.any(interior.all(axis=0)) \
        else math.nan
    # At a bound, minimising H needs dH/du >= 0 on the lower and <= 0 on the upper bound.
    kkt_ok = bool(np.all(Hu[at_lo] >= -o.hamiltonian_tol / T)
                  and np.all(Hu[at_hi] <= o.hamiltonian_tol / T))
    checks.update(hamiltonian_max_dev=H_dev, control_eq_max=Hu_max,
                  legendre_clebsch_min=lc_min, control_clamped_fraction=float(clamped.mean()),
                  clamped_control_minimises_H=kkt_ok)
    lamf_s = lam[:, -1] * S
    trans = {f"lambda_{names[i]}(tf)": float(lamf_s[i] - dphi_dx[i] * S[i]) for i in lay.free}
    trans["H(tf)+dphi/dtf"] = float((H.ravel()[-1] + dphi_dt[0]) * T)
    checks["transversality"] = trans
    checks["transversality_max"] = float(max(abs(v) for v in trans.values()))
    if H_dev > o.hamiltonian_tol:
        problems.append(f"H is not constant along the trajectory (max |H + dphi/dtf| T = "
                        f"{H_dev:.1e} > {o.hamiltonian_tol:.0e})")
    if Hu_max > o.hamiltonian_tol:
        problems.append(f"dH/du is not zero along the trajectory (max |dH/du| T = "
                        f"{Hu_max:.1e} > {o.hamiltonian_tol:.0e})")
    if not (lc_min > 0.0) and math.isfinite(lc_min):
        problems.append(f"the Legendre-Clebsch condition fails (min d2H/du2 T = {lc_min:.2e}"
                        f" <= 0: a maximum of H, not a minimum)")
    if not kkt_ok:
        problems.append("the control is clamped on a bound where H would decrease inside")
    if clamped.any():
        info["clamped_times"] = t[clamped.any(axis=0)].tolist()
    # Multipliers of the terminal constraints, nu_i = lambda_i(tf) - dphi/dx_i; the
    # Solution reports dJ*/d(target_i) = -nu_i.  An active upper bound needs nu_i >= 0.
    nu = {names[i]: float(lam[i, -1] - dphi_dx[i])
          for i in (*pr.final_equalities, *setup.active_upper)}
    mult = {k: -v for k, v in nu.items()}
    sign_ok = all(nu[names[i]] >= -1e-9 * abs(dphi_dx).max() - 1e-14
                  for i in setup.active_upper)
    checks["inequality_multiplier_sign_ok"] = sign_ok
    if not sign_ok:
        problems.append("an inequality treated as active has a multiplier of the wrong sign ("
                        + ", ".join(f"{names[i]}: {nu[names[i]]:.2e}"
                                    for i in setup.active_upper) + "): the bound is not active")
    violated = [names[i] for i, v in pr.final_upper.items() if i not in setup.active_upper
                and x[i, -1] > v * (1 + 1e-9) + 1e-12]
    checks["final_upper_violated"] = violated
    if violated:
        problems.append(f"final upper bounds violated: {', '.join(violated)}")
    xlo = np.asarray(pr.x_lower, float)[:, None]
    xhi = np.asarray(pr.x_upper, float)[:, None]
    out = [names[i] for i in range(pr.n_x) if np.any(x[i] < xlo[i]) or np.any(x[i] > xhi[i])]
    checks["state_bounds_violated"] = out
    if out:
        problems.append(f"the trajectory leaves the state bounds ({', '.join(out)}), which the "
                        f"indirect method does not enforce")
    if not (pr.tf_lower <= tf <= pr.tf_upper):
        problems.append(f"tf = {tf:.4g} s is outside [{pr.tf_lower:.4g}, {pr.tf_upper:.4g}]")
    if pr.n_path:
        xs_, us_, ps_ = ca.SX.sym("x", pr.n_x), ca.SX.sym("u", pr.n_u), ca.SX.sym("p", pr.n_p)
        gfun = ca.Function("path", [xs_, us_, ps_], [ca.vertcat(pr.path(xs_, us_, ps_))])
        gv = np.asarray(gfun.map(n_t)(x, u, pv))
        up = np.asarray(pr.path_upper, float)[:, None]
        worst = float(np.max((gv - up) / np.asarray(pr.path_scale, float)[:, None]))
        checks["path_max_violation"] = worst
        if worst > 1e-9:
            problems.append("a path constraint is violated; the indirect method does not "
                            "handle path constraints")

    spline = CubicSpline(t, u, axis=1)

    def control(tq: float, spline=spline, tf=tf) -> np.ndarray:
        return np.asarray(spline(min(max(tq, 0.0), tf)), float).reshape(-1)

    sens = {}
    if pr.n_p:
        Hp_int = CubicSpline(t, Hp, axis=1).integrate(0.0, tf)
        sens = dict(zip(pr.parameter_names, (float(v) for v in np.atleast_1d(Hp_int)),
                        strict=True))
    if "Q" in names:
        # lambda_Q (seed's scaling): constant; zero at the heat-unconstrained optimum.
        info["lambda_Q"] = float(np.median(lam[names.index("Q")] * S[names.index("Q")]))
    info["H"] = H.ravel()
    info["H_u"] = Hu
    info["H_uu"] = Huu
    case = pr.meta.get("case")
    if case is not None:
        rate = case.eom.range_rate(list(x))
        info["range_ft"] = CubicSpline(t, rate).antiderivative()(t)
    sol = Solution(problem=pr, method=method, status=NOT_CONVERGED, message="", t=t, x=x, u=u,
                   control=control, objective=float(phi[0]), costates=lam,
                   iterations=nr.iterations, nfev=nr.nfev, timings=dict(timings or {}),
                   checks=checks, parameter_sensitivity=sens, constraint_multipliers=mult,
                   info=info)
    sol.timings["assemble"] = time.perf_counter() - t0
    if check and nr.converged:
        tc = time.perf_counter()
        if o.refine_tol is not None:
            # Halve the step: the residual there, through the Jacobian, estimates how much
            # the solution (the unknowns) would move: the integration error of the answer.
            try:
                r2 = setup.refined(2).residual(nr.z)
                Jr = nr.jacobian if nr.jacobian is not None else nr.last_jacobian
                dz = -np.linalg.lstsq(Jr, r2, rcond=None)[0]
                # The answer is defined by the initial adjoints (and L); the node values
                # of multiple shooting follow from them.
                keep = list(range(pr.n_x)) + ([lay.n_z - 1] if lay.L_free else [])
                checks["refined_residual"] = float(np.max(np.abs(r2)))
                checks["refined_change"] = float(np.max(np.abs(dz[keep])))
            except (RuntimeError, np.linalg.LinAlgError, TypeError) as exc:
                checks["refined_change"] = math.inf
                checks["refined_error"] = str(exc)
            if not checks["refined_change"] <= o.refine_tol:
                problems.append(f"halving the integration step moves the unknowns by "
                                f"{checks['refined_change']:.1e} (> {o.refine_tol:.0e}): "
                                f"raise the number of steps")
        rc = sol.check()
        if not rc.get("resim_max_rel_error", math.inf) <= o.resim_tol:
            problems.append(f"re-simulating the control with solve_ivp misses the final state "
                            f"by {rc.get('resim_max_rel_error', math.inf):.1e} (> "
                            f"{o.resim_tol:.0e})")
        sol.timings["check"] = time.perf_counter() - tc
    elif check:
        checks["resim_max_rel_error"] = math.inf
    if reference is not None:
        dJ = abs(sol.objective - reference.objective)
        checks["objective_vs_reference"] = float(sol.objective - reference.objective)
        if reference.success and not dJ <= o.objective_tol:
            problems.append(f"the objective differs from the reference (direct) solution by "
                            f"{dJ:.1e} (> {o.objective_tol:.0e})")
    if problems:
        sol.status = NOT_CONVERGED
        sol.message = "Indirect method: " + "; ".join(problems) + "."
    else:
        sol.status = OPTIMAL
        sol.message = (f"Optimal (indirect shooting, {lay.segments} segment(s), {lay.steps} RK4 "
                       f"steps): max residual {nr.residual_norm:.1e} after {nr.iterations} "
                       f"Newton iterations, max |H + dphi/dtf| T {H_dev:.1e}, max |dH/du| T "
                       f"{Hu_max:.1e}, min d2H/du2 T {lc_min:.2e}, re-simulation error "
                       f"{checks.get('resim_max_rel_error', math.nan):.1e}.")
        if clamped.any():
            sol.message += (f" The control is clamped on its bounds at {clamped.sum()} of "
                            f"{clamped.size} points (t = {t[clamped.any(axis=0)].min():.4g} to "
                            f"{t[clamped.any(axis=0)].max():.4g} s), where dH/du = 0 has no "
                            f"root inside the bounds.")
    return sol


# ----------------------------------------------------------------------
# The heat-unconstrained optimum: lambda_Q = 0 (seed appendix A.2)
# ----------------------------------------------------------------------
def search_lambda_q_zero(problem: OptimalControlProblem, guess: InitialGuess | Solution,
                         options: IndirectOptions | None = None, *,
                         tol: float = 1e-9, max_iter: int = 20,
                         reference: Solution | None = None,
                         method: str = "indirect") -> Solution:
    """Find the stopping value ``C_Q`` whose optimum has ``lambda_Q = 0`` (seed A.2).

    The seed's procedure: solve the shooting problem for a given ``C_Q``
    (the stopping condition ``Q(tf) = C_Q``), read ``lambda_Q`` (constant
    along the trajectory), change ``C_Q`` and repeat until ``lambda_Q`` is
    zero to within ``tol`` (in the seed's scaling, ``lambda_Q`` per unit of
    the non-dimensional ``Q``).  Here each update is a Newton step on
    ``C_Q`` with ``d lambda_Q / d C_Q`` from the implicit-function theorem on
    the converged shooting Jacobian (no extra integration), each inner
    solve is warm-started from the previous one, and the path is logged in
    ``info["lambda_Q_search"]``.

    Parameters
    ----------
    problem : OptimalControlProblem
        An ascent problem (a monotone stopping state).
    guess : InitialGuess or Solution
        A start with costates; its final value of the stopping state is the
        first ``C_Q``.
    options : IndirectOptions, optional
        Options.
    tol : float
        Accepted ``|lambda_Q|`` (scaled).
    max_iter : int
        Outer iterations.
    reference : Solution, optional
        Reference objective for the checks.
    method : str
        Label of the returned solution.
    """
    from .continuation import ContinuationOptions, march  # noqa: PLC0415

    t_start = time.perf_counter()
    o = options or IndirectOptions()
    s = stop_index(problem, o)
    if s is None:
        raise ValueError(f"{problem.name} has no stopping state")
    g = guess.as_guess() if isinstance(guess, Solution) else guess
    C = float(g.x[s, -1])
    # Coarse integration until lambda_Q is small, then the solver's own steps.
    coarse = dataclasses.replace(o, steps=max(o.segments, (o.steps // 2) - (o.steps // 2)
                                              % o.segments), tol=max(o.tol, 1e-8))
    path: list[dict[str, Any]] = []
    iters = nfev = 0
    ok = False
    co = ContinuationOptions(first_step=1.0, max_step=1.0, steps=None)
    z = None
    for stage_o, stage_tol in ((coarse, max(tol, 1e-7)), (o, tol)):
        setup = make_setup(problem, stage_o, stop_fixed=True, L=C, active_upper=())
        setup = setup.with_inputs(target=_target_with(setup, s, C))
        nr = setup.newton(z_from_guess(setup, g) if z is None else z)
        iters, nfev = iters + nr.iterations, nfev + nr.nfev
        ok = False
        for _ in range(max_iter):
            if not nr.converged:
                path.append({"C_Q": C, "lambda_Q": math.nan, "converged": False,
                             "steps": stage_o.steps, "message": nr.message})
                break
            lam_q = float(nr.z[s])      # lambda_bar_Q(t0) = lambda_bar_Q(tf): constant
            r, J, JL = setup.residual_jacobian(nr.z)
            dz_dC = -np.linalg.solve(J, JL)
            path.append({"C_Q": C, "lambda_Q": lam_q, "converged": True,
                         "steps": stage_o.steps, "dlambda_Q_dC_Q": float(dz_dC[s])})
            if abs(lam_q) <= stage_tol:
                ok = True
                break
            # Newton step on C_Q (at most 25 %), walked with step control.
            dC = float(np.clip(-lam_q / float(dz_dC[s]), -0.25 * C, 0.25 * C))
            target = setup.with_inputs(L=C + dC, target=_target_with(setup, s, C + dC))
            m = march(setup, nr.z, target, co, label="C_Q search")
            iters += m.iterations
            nfev += m.nfev
            setup, nr = m.setup, m.newton
            C = setup.L_given
            if not m.ok:
                path.append({"C_Q": C + dC, "lambda_Q": math.nan, "converged": False,
                             "steps": stage_o.steps,
                             "message": f"could not reach this C_Q (stopped at s = "
                                        f"{m.reached:.3g})"})
                break
        if not ok:
            break
        z = nr.z
    sol = assemble_solution(setup, nr, method=method, reference=reference,
                            timings={"solve": time.perf_counter() - t_start})
    sol.info["lambda_Q_search"] = path
    sol.iterations, sol.nfev = iters, nfev
    if not ok:
        sol.status = NOT_CONVERGED
        sol.message = (f"The search for lambda_Q = 0 did not converge in {max_iter} steps "
                       f"(last C_Q = {C:.6g}, lambda_Q = {path[-1]['lambda_Q']:.2e}). "
                       + sol.message)
    elif sol.success:
        sol.message += (f" Heat-unconstrained optimum: C_Q = {C:.6g} with lambda_Q = "
                        f"{path[-1]['lambda_Q']:.1e} after {len(path)} values of C_Q.")
    sol.timings["total"] = time.perf_counter() - t_start
    return sol


def _target_with(setup: ShootingSetup, i: int, value: float) -> np.ndarray:
    target = np.asarray(setup.args[2], float).copy()
    target[i] = value
    return target


# ----------------------------------------------------------------------
# --method auto
# ----------------------------------------------------------------------
def _polish_not_applicable(problem: OptimalControlProblem, direct: Solution) -> str | None:
    """Why the indirect polish cannot apply to ``direct``, or None when it can."""
    if not direct.success:
        return f"the direct solver's status is {direct.status}"
    if problem.n_path:
        return ("the indirect method does not handle path constraints ("
                + ", ".join(problem.path_names) + ")")
    if direct.checks.get("tf_at_bound") or abs(direct.tf - problem.tf_upper) < 1e-6 * direct.tf:
        return "the final time is on its bound, which the indirect method does not handle"
    return None


def polish(problem: OptimalControlProblem, direct: Solution,
           options: IndirectOptions | None = None) -> Solution:
    """Polish a direct solution with the indirect method (``--method auto``).

    The direct solution's costate estimates (and, for multiple shooting, its
    states) start the shooting.  If the indirect answer passes every check,
    including agreement of the objective with the direct one, it is
    returned (method "auto"); otherwise the direct answer stands, with its
    own status, and its message says why the polish was not used.
    """
    t_start = time.perf_counter()
    o = options or IndirectOptions()
    reason = None
    sol = None
    skip = _polish_not_applicable(problem, direct)
    if skip is not None:
        out = dataclasses.replace(direct, method="auto")
        out.info = {**direct.info, "polish": {"used": False, "reason": skip}}
        out.message = f"{direct.message} Not polished by the indirect method: {skip}."
        return out
    if direct.costates is None or not np.all(np.isfinite(direct.costates)):
        reason = "the direct solution has no costate estimates"
    else:
        try:
            sol = _solve_from(problem, direct, o, reference=direct, method="auto")
        except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
            reason = f"the indirect solver raised {type(exc).__name__}: {exc}"
    elapsed = time.perf_counter() - t_start
    if sol is not None and sol.success:
        sol.timings["polish"] = elapsed
        sol.timings["direct"] = direct.timings.get("total", 0.0)
        sol.timings["total"] = sol.timings["direct"] + elapsed
        sol.info["direct"] = {"objective": direct.objective, "message": direct.message,
                              "tf": direct.tf}
        sol.parameter_sensitivity = sol.parameter_sensitivity or direct.parameter_sensitivity
        sol.message = (f"{sol.message} Polished from the direct solution (objective change "
                       f"{sol.objective - direct.objective:+.1e}).")
        return sol
    if reason is None:
        reason = sol.message if sol is not None else "unknown failure"
    out = dataclasses.replace(direct, method="auto")
    out.info = dict(direct.info)
    out.info["polish"] = {"used": False, "reason": reason,
                          "indirect_checks": None if sol is None else dict(sol.checks)}
    out.timings = dict(direct.timings)
    out.timings["polish"] = elapsed
    out.timings["total"] = direct.timings.get("total", 0.0) + elapsed
    out.message = (f"{direct.message} The indirect polish failed, so the direct answer stands: "
                   f"{reason}")
    if out.status not in (OPTIMAL, NOT_CONVERGED, INFEASIBLE):  # pragma: no cover
        out.status = NOT_CONVERGED
    return out

