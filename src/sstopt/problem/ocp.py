"""A generic optimal-control problem, independent of any transcription.

A problem is (docs/problems.md)::

    minimize    objective(x(tf), tf) + integral_0^tf lagrange(x, u, p) dt
    subject to  dx/dt = dynamics(x, u, p)
                x0_lower <= x(0) <= x0_upper          (fixed where lower == upper)
                x_i(tf) = value                       for i, value in final_equalities
                final_lower[i] <= x_i(tf) <= final_upper[i]
                boundary_lower <= boundary(x(0), x(tf), tf, p) <= boundary_upper
                path_lower <= path(x, u, p) <= path_upper    for every t
                x_lower <= x <= x_upper,  u_lower <= u <= u_upper
                tf_lower <= tf <= tf_upper            (fixed where lower == upper)

``p`` is a vector of fixed problem parameters (e.g. vehicle constants).  A
transcription keeps them symbolic, so that one compiled NLP serves every
value (warm starts, sweeps) and the optimum's parametric sensitivity
``dJ*/dp`` comes from the multipliers without re-solving.

The callables take and return physical (unscaled) quantities, CasADi symbols
or numpy arrays alike.  The solvers work in scaled variables
(``x / x_scale``, ``u / u_scale``, ``tf / tf_guess``); scales left out are
derived from the bounds and the guess by :meth:`OptimalControlProblem.with_scales`.

Everything a problem knows beyond its mathematics (how to summarise a
solution, which outputs derive from it, which state the shooting method may
stop on, the seed's costate scaling, ...) is supplied through the documented
*hooks* below; the generic layer (this module, :mod:`sstopt.solution`,
:mod:`sstopt.solvers`) never branches on ``meta``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class ProblemInfeasible(ValueError):
    """Raised by a problem's guess builder when it can prove that no trajectory exists.

    Solvers turn it into a solution with status "infeasible" and this message.
    """


@dataclass(frozen=True)
class InitialGuess:
    """A trajectory guess: times ``t`` (s), states ``x`` (n_x by n_t), controls ``u`` (n_u by n_t).

    ``costates`` (n_x by n_t), when known, are the adjoints of the same
    problem in physical units (dJ/dx).  ``warm_start``, when known, is the
    opaque warm-start object of the solver whose solution the guess is
    (:attr:`sstopt.solution.Solution.warm_start`): only that solver reads it.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    costates: np.ndarray | None = None
    warm_start: Any = None

    @property
    def tf(self) -> float:
        """Final time of the guess, s."""
        return float(self.t[-1])


def _no_mayer(xf, tf):
    """The Mayer term of a problem with a Lagrange cost only: zero."""
    return 0.0


@dataclass(frozen=True, kw_only=True)
class OptimalControlProblem:
    """Generic Bolza optimal control problem (Mayer plus Lagrange cost), free or fixed tf.

    Every argument is a keyword.  Sequences indexed by state, control, path
    or boundary function must have the matching length; :meth:`__post_init__`
    fills the optional ones and raises ``ValueError`` naming what is wrong.

    Parameters
    ----------
    name : str
        Short label.
    state_names, control_names : tuple of str
        Names, in order (any number of controls, at least one).
    dynamics : callable
        ``dynamics(x, u, p) -> dx/dt`` with ``x`` (n_x), ``u`` (n_u) and ``p``
        (n_p) CasADi columns (or indexable numpy values); returns a CasADi
        column (or a numpy stack) of the n_x rates, physical units per second.
    objective : callable, optional
        Mayer term ``objective(xf, tf) -> J`` (CasADi or float); zero when absent.
    lagrange : callable or None
        Running cost ``lagrange(x, u, p) -> L`` (a scalar, per second); the
        cost is ``objective + integral of L dt``.
    x0 : sequence of float or None
        Fixed initial state; shorthand for ``x0_lower = x0_upper = x0``.
    x0_lower, x0_upper : sequence of float or None
        Bounds on the initial state when ``x0`` is None (``-inf``/``inf`` for
        a free state; equal bounds fix a state).
    final_equalities : mapping of int to float
        ``x_i(tf) = value``.
    final_lower, final_upper : mapping of int to float
        ``x_i(tf) >= value`` and ``x_i(tf) <= value``.
    x_lower, x_upper, u_lower, u_upper : sequence of float
        Simple bounds (``-inf``/``inf`` for none; default none).
    boundary : callable or None
        ``boundary(x0, xf, tf, p) -> b`` (CasADi column or numpy stack),
        constrained by ``boundary_lower <= b <= boundary_upper``
        (nonlinear boundary conditions; equal bounds for equalities).
    boundary_lower, boundary_upper, boundary_scale : sequence of float
        Its bounds (default ``-inf``/``inf``) and typical magnitudes.
    boundary_names : tuple of str
        Labels of the boundary functions (for messages).
    path : callable or None
        ``path(x, u, p) -> g`` (CasADi column or numpy stack) constrained by
        ``path_lower <= g <= path_upper`` at every time.
    path_lower, path_upper : sequence of float
        Bounds of the path constraints (default ``-inf``/``inf``; give at
        least one of the two).
    path_scale : sequence of float
        Typical magnitudes of the path functions (default: from the bounds).
    path_names : tuple of str
        Labels of the path constraints (for messages).
    x_scale, u_scale : sequence of float or None
        Typical magnitudes used to scale the NLP variables; derived when None
        (see :meth:`with_scales`).
    tf_lower, tf_upper : float
        Final-time bounds, s (equal for a fixed final time).
    tf_guess : float or None
        A typical final time, s, the scale of ``tf``; derived when None.
    parameter_names : tuple of str
        Names of the parameters ``p``.
    parameter_values : sequence of float
        Their values for this problem.
    structure_key : hashable or None
        Identifies everything that shapes the dynamics, costs, path and
        boundary functions except the parameter values; problems with equal
        keys (and equal scales, which transcriptions compare themselves) may
        share one compiled transcription, since bounds and boundary values
        are arguments of the solve.  None disables sharing.
    numeric_dynamics : callable or None
        ``numeric_dynamics(x, u) -> dx/dt`` on plain floats at this problem's
        parameter values, from the same model definition as ``dynamics``:
        a fast path for re-simulation and shooting.  When None, a compiled
        CasADi function of ``dynamics`` is used.
    initial_guess : callable or None
        ``initial_guess() -> InitialGuess``: a cold start that needs no
        stored solution (may raise :class:`ProblemInfeasible`).  When None,
        solvers start from :meth:`linear_guess`.
    meta : mapping
        Free-form information for users and problem-specific code (e.g. the
        ascent's Case, read by :func:`sstopt.ascent.case_of`); the generic layer
        never reads it.

    Hooks (all optional)
    --------------------
    tf_upper_is_safeguard : bool
        ``tf_upper`` is a numerical safeguard, not a limit the user asked
        for: an answer on it is not an optimum of the stated problem and is
        rejected.
    stop_state : str or None
        A state that grows monotonically along every candidate trajectory;
        the shooting method may integrate until it reaches its final value
        instead of solving for ``tf`` (the seed's ``Q``).
    costate_scales : sequence of float or None
        State scales ``S`` of the reported non-dimensional adjoints
        ``lambda_i S_i`` (the seed's scaling); None: ``x_scale``.
    terminal_outputs : callable or None
        ``terminal_outputs(xf) -> {name: value}`` on a numeric final state:
        quantities (e.g. the speed) whose re-simulated final values the
        solution check compares, besides the terminally fixed states.
    integrals : mapping of str to callable
        ``{name: rate}`` with ``rate(x, u) -> ndarray`` on numeric arrays
        (n_x by n_t, n_u by n_t): quantities the solvers integrate along the
        solution with their own quadrature (e.g. the ascent's ground range);
        read them with :meth:`Solution.integral <sstopt.solution.Solution.integral>`.
    derived_outputs : callable or None
        ``derived_outputs(solution) -> dict``: named outputs derived from a
        solution (e.g. the ascent's forces and Mach number), read with
        :meth:`Solution.output <sstopt.solution.Solution.output>`.
    summary : callable or None
        ``summary(solution) -> dict``: the figures a CLI prints and writes
        for a solution (JSON-safe); None: a generic summary.
    path_check_lower, path_check_upper : sequence of float or None
        The bounds the *re-simulated* path must keep (the solution check
        evaluates the path functions on it, at the solution's times and
        midway); None: the path bounds.  A problem that backs its NLP bounds
        off a limit (so that the flown trajectory keeps it) gives the limit
        here; the direct solver then rejects a candidate whose re-simulated
        path exceeds it (without them the excess is only reported).
    path_check_tol : sequence of float or None
        Per path function, the excess over its ``path_check_*`` bound the flown path may
        have, in units of its ``path_scale`` (None: 1e-7 each,
        ``sstopt.solvers.direct_checks.PATH_RESIM_TOL``).  The direct solver refines the
        mesh where the flown path exceeds it (between the collocation points, where the
        NLP does not see the limit) until it holds.
    recipe : tuple or None
        ``(builder, args)`` with ``builder(*args)`` rebuilding this problem
        from plain data (both picklable); it lets solutions be pickled
        (problems hold closures).  None: solutions cannot be pickled.
    check_reachable : callable or None
        ``check_reachable()`` raises :class:`ProblemInfeasible` with a proof
        when no trajectory can exist; cheap (milliseconds), so solvers run it
        before a warm start too.  A function of the problem alone (the same
        outcome on every call): the direct solver keeps its outcome with the
        callable.  None: no proof is attempted.
    basin_states : tuple of str
        States whose final values tell distinct local optima apart (with
        ``tf``): a warm start whose answer moves them far from the start's is
        checked against a cold start (:mod:`sstopt.solvers.basins`).
    failure_hint : str or None
        A sentence the direct solver adds to its message when IPOPT stops without
        converging (its iteration limit, a restoration failure) or finds the NLP
        infeasible: what else, in this problem's own terms, may make it fail and what to
        change (e.g. the ascent names its limits and the engine, and a heat-load limit
        below the least the vehicle can fly, which IPOPT cannot prove).  None: nothing is
        added.
    diagnose : callable or None
        ``diagnose(solve)`` runs once when a direct solve's final answer is neither optimal
        nor proved infeasible, and returns a sentence of evidence that leads its message
        (before the solver's own account and advice, which it may overrule; None: nothing
        to add).  ``solve(problem) -> Solution`` is the solver's own, for other
        problems (e.g. the ascent solves its minimum-heat-load problem and states the
        least heat load found against the limit); the answer is kept in
        ``Solution.info["diagnosis"]``.  None: no diagnosis.
    """

    name: str
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    dynamics: Callable[..., Any]
    objective: Callable[..., Any] = _no_mayer
    lagrange: Callable[..., Any] | None = None
    x0: Sequence[float] | None = None
    x0_lower: Sequence[float] | None = None
    x0_upper: Sequence[float] | None = None
    final_equalities: Mapping[int, float] = field(default_factory=dict)
    final_lower: Mapping[int, float] = field(default_factory=dict)
    final_upper: Mapping[int, float] = field(default_factory=dict)
    x_lower: Sequence[float] | None = None
    x_upper: Sequence[float] | None = None
    u_lower: Sequence[float] | None = None
    u_upper: Sequence[float] | None = None
    boundary: Callable[..., Any] | None = None
    boundary_lower: Sequence[float] = ()
    boundary_upper: Sequence[float] = ()
    boundary_scale: Sequence[float] = ()
    boundary_names: tuple[str, ...] = ()
    path: Callable[..., Any] | None = None
    path_lower: Sequence[float] = ()
    path_upper: Sequence[float] = ()
    path_scale: Sequence[float] = ()
    path_names: tuple[str, ...] = ()
    x_scale: Sequence[float] | None = None
    u_scale: Sequence[float] | None = None
    tf_lower: float = 0.0
    tf_upper: float = math.inf
    tf_guess: float | None = None
    parameter_names: tuple[str, ...] = ()
    parameter_values: Sequence[float] = ()
    structure_key: Any = None
    numeric_dynamics: Callable[..., Any] | None = None
    initial_guess: Callable[[], InitialGuess] | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)
    # ---- hooks ----
    tf_upper_is_safeguard: bool = False
    stop_state: str | None = None
    costate_scales: Sequence[float] | None = None
    terminal_outputs: Callable[[np.ndarray], Mapping[str, float]] | None = None
    integrals: Mapping[str, Callable[..., Any]] = field(default_factory=dict)
    derived_outputs: Callable[[Any], dict] | None = None
    summary: Callable[[Any], dict] | None = None
    path_check_lower: Sequence[float] | None = None
    path_check_upper: Sequence[float] | None = None
    path_check_tol: Sequence[float] | None = None
    recipe: tuple[Callable[..., Any], tuple] | None = None
    check_reachable: Callable[[], None] | None = None
    basin_states: tuple[str, ...] = ()
    failure_hint: str | None = None
    diagnose: Callable[[Callable[..., Any]], str | None] | None = None

    def __post_init__(self) -> None:
        _normalise(self)

    # ---- sizes ------------------------------------------------------------
    @property
    def n_x(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def n_u(self) -> int:
        """Number of controls."""
        return len(self.control_names)

    @property
    def n_p(self) -> int:
        """Number of parameters."""
        return len(self.parameter_names)

    @property
    def n_path(self) -> int:
        """Number of path constraints."""
        return len(self.path_upper)

    @property
    def n_boundary(self) -> int:
        """Number of boundary functions."""
        return len(self.boundary_upper)

    @property
    def initial_fixed(self) -> tuple[bool, ...]:
        """For each state, whether its initial value is fixed (``x0_lower == x0_upper``)."""
        return tuple(bool(lo == hi) for lo, hi in zip(self.x0_lower, self.x0_upper, strict=True))

    @property
    def fixed_time(self) -> bool:
        """Whether the final time is fixed (``tf_lower == tf_upper``)."""
        return self.tf_lower == self.tf_upper

    @property
    def scaled(self) -> bool:
        """Whether every scale is known (no derivation left for :meth:`with_scales`)."""
        return self.x_scale is not None and self.u_scale is not None and self.tf_guess is not None

    def initial_point(self) -> np.ndarray:
        """The fixed initial state, or a representative point of the initial bounds.

        A free state takes the middle of its finite bounds, else its final
        target (or zero) clipped into its bounds.
        """
        x0 = np.zeros(self.n_x)
        for i, (lo, hi) in enumerate(zip(self.x0_lower, self.x0_upper, strict=True)):
            if math.isfinite(lo) and math.isfinite(hi):
                x0[i] = 0.5 * (lo + hi)
            else:
                x0[i] = min(max(self.final_equalities.get(i, 0.0), lo), hi)
        return x0

    def linear_guess(self, n: int = 21) -> InitialGuess:
        """Straight lines between the boundary values over ``tf_guess``, ``n`` points.

        The states go from :meth:`initial_point` to their final equality, else their
        final lower bound, else their final upper bound, else stay where they start;
        clipped into the state bounds.  The controls are constant: the middle of their
        bounds when both are finite, else zero clipped into them.  The duration is
        ``tf_guess`` (derived from the final-time bounds when None).
        """
        tf = float(self.tf_guess) if self.tf_guess is not None else _tf_scale(self, None)
        t = np.linspace(0.0, tf, n)
        x0 = self.initial_point()
        x = np.zeros((self.n_x, n))
        for i in range(self.n_x):
            xf = self.final_equalities.get(
                i, self.final_lower.get(i, self.final_upper.get(i, x0[i])))
            x[i] = np.clip(np.linspace(x0[i], xf, n), self.x_lower[i], self.x_upper[i])
        lo, hi = np.asarray(self.u_lower, float), np.asarray(self.u_upper, float)
        mid = np.clip(0.0, lo, hi)
        both = np.isfinite(lo) & np.isfinite(hi)
        mid[both] = 0.5 * (lo[both] + hi[both])
        return InitialGuess(t=t, x=x, u=np.tile(mid[:, None], (1, n)))

    # ---- derived problems ---------------------------------------------------
    def with_scales(self, guess: InitialGuess | None = None) -> OptimalControlProblem:
        """This problem with every missing scale derived (itself when none is missing).

        For each state the scale is the largest magnitude among the guess's
        values (``guess``, else the problem's own ``initial_guess``), the
        finite initial bounds and the final targets; where that is zero, the
        largest finite bound; else 1.  Controls likewise from the guess and
        their finite bounds.  ``tf_guess`` is the guess's duration, else the
        geometric mean of finite positive final-time bounds, else 1 s.
        """
        if self.scaled:
            return self
        if guess is None and self.initial_guess is not None:
            try:
                guess = self.initial_guess()
            except ProblemInfeasible:
                guess = None
        changes: dict[str, Any] = {}
        if self.x_scale is None:
            known = [self.x0_lower, self.x0_upper]
            targets = {**self.final_lower, **self.final_upper, **self.final_equalities}
            tv = [targets.get(i, 0.0) for i in range(self.n_x)]
            changes["x_scale"] = _scales(guess.x if guess is not None else None,
                                         [*known, tv], [self.x_lower, self.x_upper], self.n_x)
        if self.u_scale is None:
            changes["u_scale"] = _scales(guess.u if guess is not None else None, [],
                                         [self.u_lower, self.u_upper], self.n_u)
        if self.tf_guess is None:
            changes["tf_guess"] = _tf_scale(self, guess)
        return dataclasses.replace(self, **changes)

    def mayer_form(self, name: str = "cost") -> OptimalControlProblem:
        """The equivalent problem with the Lagrange cost as an extra last state ``name``.

        ``dJ_L/dt = lagrange(x, u, p)``, ``J_L(0) = 0``, objective
        ``objective(xf, tf) + J_L(tf)``: for methods that handle Mayer costs
        only (e.g. shooting).  Itself when there is no Lagrange cost.
        """
        if self.lagrange is None:
            return self
        return _mayer_form(self, name)


# ----------------------------------------------------------------------
def _normalise(pr: OptimalControlProblem) -> None:
    """Fill the optional sequences of ``pr`` and check every length (ValueError)."""
    def put(name: str, value) -> None:
        object.__setattr__(pr, name, value)

    nx, nu = pr.n_x, pr.n_u
    if nx < 1 or nu < 1:
        raise ValueError(f"{pr.name}: a problem needs at least one state and one control")
    if pr.x0 is not None:
        x0 = tuple(float(v) for v in pr.x0)
        _length(pr, "x0", x0, nx)
        put("x0", x0)
        put("x0_lower", x0 if pr.x0_lower is None else tuple(map(float, pr.x0_lower)))
        put("x0_upper", x0 if pr.x0_upper is None else tuple(map(float, pr.x0_upper)))
    else:
        if pr.x0_lower is None or pr.x0_upper is None:
            raise ValueError(f"{pr.name}: give x0, or both x0_lower and x0_upper")
        put("x0_lower", tuple(map(float, pr.x0_lower)))
        put("x0_upper", tuple(map(float, pr.x0_upper)))
        if all(lo == hi for lo, hi in zip(pr.x0_lower, pr.x0_upper, strict=False)):
            put("x0", tuple(pr.x0_lower))
    for name, n, fill in (("x0_lower", nx, None), ("x0_upper", nx, None),
                          ("x_lower", nx, -math.inf), ("x_upper", nx, math.inf),
                          ("u_lower", nu, -math.inf), ("u_upper", nu, math.inf)):
        value = getattr(pr, name)
        value = (fill,) * n if value is None else tuple(map(float, value))
        _length(pr, name, value, n)
        put(name, value)
    for name, n in (("x_scale", nx), ("u_scale", nu)):
        if getattr(pr, name) is not None:
            _length(pr, name, getattr(pr, name), n)
    for mapping in ("final_equalities", "final_lower", "final_upper"):
        for i in getattr(pr, mapping):
            if not 0 <= int(i) < nx:
                raise ValueError(f"{pr.name}: {mapping} names state {i}, not one of 0..{nx - 1}")
    _refuse_crossed_bounds(pr)
    _normalise_functions(pr, "path", put)
    _normalise_functions(pr, "boundary", put)
    if not pr.tf_lower <= pr.tf_upper:
        raise ValueError(f"{pr.name}: tf_lower {pr.tf_lower} exceeds tf_upper {pr.tf_upper}")
    if pr.tf_guess is not None and not pr.tf_guess > 0.0:
        raise ValueError(f"{pr.name}: tf_guess must be positive, got {pr.tf_guess}")
    if pr.stop_state is not None and pr.stop_state not in pr.state_names:
        raise ValueError(f"{pr.name}: stop_state {pr.stop_state!r} is not a state")


def _refuse_crossed_bounds(pr: OptimalControlProblem) -> None:
    """A ValueError naming the field of every pair of bounds that no value can meet.

    The state, control and initial-state boxes; a free initial state's bounds against the
    state box (the NLP takes both); the final bounds against each other and the state box.
    A fixed initial state or a final equality replaces the state box at its node, so it may
    lie outside it.
    """
    def refuse(what: str, i: int, names, lo: float, lo_name: str, hi: float,
               hi_name: str) -> None:
        if not lo <= hi:
            raise ValueError(f"{pr.name}: {what} of {names[i]!r} (index {i}) cross: "
                             f"{lo_name} = {lo} exceeds {hi_name} = {hi}")

    xs, us = pr.state_names, pr.control_names
    for i in range(pr.n_x):
        refuse("the state bounds", i, xs, pr.x_lower[i], "x_lower", pr.x_upper[i], "x_upper")
        refuse("the initial-state bounds", i, xs, pr.x0_lower[i], "x0_lower", pr.x0_upper[i],
               "x0_upper")
        if pr.x0_lower[i] != pr.x0_upper[i]:
            refuse("the initial-state and state bounds", i, xs, pr.x0_lower[i], "x0_lower",
                   pr.x_upper[i], "x_upper")
            refuse("the initial-state and state bounds", i, xs, pr.x_lower[i], "x_lower",
                   pr.x0_upper[i], "x0_upper")
        if i not in pr.final_equalities:
            lo, hi = pr.final_lower.get(i, -math.inf), pr.final_upper.get(i, math.inf)
            refuse("the final-state bounds", i, xs, lo, "final_lower", hi, "final_upper")
            refuse("the final-state and state bounds", i, xs, lo, "final_lower",
                   pr.x_upper[i], "x_upper")
            refuse("the final-state and state bounds", i, xs, pr.x_lower[i], "x_lower", hi,
                   "final_upper")
    for i in range(pr.n_u):
        refuse("the control bounds", i, us, pr.u_lower[i], "u_lower", pr.u_upper[i], "u_upper")


def _normalise_functions(pr: OptimalControlProblem, kind: str, put) -> None:
    """Bounds, scales and names of the ``path`` or ``boundary`` functions."""
    lower = tuple(map(float, getattr(pr, f"{kind}_lower")))
    upper = tuple(map(float, getattr(pr, f"{kind}_upper")))
    names = tuple(getattr(pr, f"{kind}_names"))
    n = max(len(lower), len(upper), len(names))
    if getattr(pr, kind) is None:
        if n:
            raise ValueError(f"{pr.name}: {kind} bounds given without a {kind} function")
        return
    if n == 0:
        raise ValueError(f"{pr.name}: give {kind}_lower or {kind}_upper for the {kind} function")
    lower = lower or (-math.inf,) * n
    upper = upper or (math.inf,) * n
    names = names or tuple(f"{kind}{i}" for i in range(n))
    scale = tuple(map(float, getattr(pr, f"{kind}_scale")))
    if not scale:
        scale = tuple(_magnitude([lo, hi]) or 1.0 for lo, hi in zip(lower, upper, strict=False))
    for attr, value in ((f"{kind}_lower", lower), (f"{kind}_upper", upper),
                        (f"{kind}_names", names), (f"{kind}_scale", scale)):
        _length(pr, attr, value, n)
        put(attr, value)
    for i in range(n):
        if not lower[i] <= upper[i]:
            raise ValueError(f"{pr.name}: {kind} {names[i]!r} has lower bound {lower[i]} above "
                             f"its upper bound {upper[i]}")
    if kind == "path" and pr.path_check_tol is not None:
        tol = tuple(map(float, pr.path_check_tol))
        _length(pr, "path_check_tol", tol, n)
        if not all(v > 0.0 for v in tol):
            raise ValueError(f"{pr.name}: path_check_tol must be positive, got {tol}")
        put("path_check_tol", tol)


def _length(pr: OptimalControlProblem, name: str, value, n: int) -> None:
    if len(value) != n:
        raise ValueError(f"{pr.name}: {name} has {len(value)} entries, expected {n}")


def _magnitude(values) -> float:
    """Largest finite magnitude among ``values`` (0.0 when none)."""
    finite = [abs(float(v)) for v in values if math.isfinite(float(v))]
    return max(finite, default=0.0)


def _scales(history, known, bounds, n: int) -> tuple[float, ...]:
    """Per-row magnitudes: guess history and known values, else finite bounds, else 1."""
    out = []
    for i in range(n):
        vals = [row[i] for row in known]
        if history is not None:
            vals += list(np.abs(np.asarray(history[i], float)))
        s = _magnitude(vals) or _magnitude([b[i] for b in bounds]) or 1.0
        out.append(float(s))
    return tuple(out)


def _tf_scale(pr: OptimalControlProblem, guess: InitialGuess | None) -> float:
    if guess is not None and guess.tf > 0.0:
        return float(guess.tf)
    lo, hi = pr.tf_lower, pr.tf_upper
    if lo > 0.0 and math.isfinite(hi):
        return math.sqrt(lo * hi)
    if math.isfinite(hi) and hi > 0.0:
        return 0.5 * hi
    return max(lo, 1.0)


def _mayer_form(pr: OptimalControlProblem, name: str) -> OptimalControlProblem:
    """See :meth:`OptimalControlProblem.mayer_form`."""
    nx = pr.n_x
    dyn, lag, obj, nd = pr.dynamics, pr.lagrange, pr.objective, pr.numeric_dynamics

    def dynamics(x, u, p):
        from ..models.backend import is_symbolic  # noqa: PLC0415  (casadi on demand)

        rates, L = dyn(x[:nx], u, p), lag(x[:nx], u, p)
        if is_symbolic(rates, L):
            import casadi as ca  # noqa: PLC0415

            return ca.vertcat(rates, L)
        r, L = np.asarray(rates, float), np.asarray(L, float)
        return np.concatenate([r, L[None]], axis=0)

    def objective(xf, tf):
        return obj(xf[:nx], tf) + xf[nx]

    numeric = None
    if nd is not None:
        pv = list(pr.parameter_values)

        def numeric(x, u):
            return np.append(np.asarray(nd(x[:nx], u), float), float(lag(x[:nx], u, pv)))

    def extend(seq, value):
        return None if seq is None else (*seq, value)

    guess = pr.initial_guess
    if guess is not None:
        def guess_with_cost():
            g = guess()
            return InitialGuess(t=g.t, x=np.vstack([g.x, np.zeros(g.t.size)]), u=g.u)
    else:
        guess_with_cost = None
    key = None if pr.structure_key is None else ("mayer_form", pr.structure_key, name)
    return dataclasses.replace(
        pr, state_names=(*pr.state_names, name), dynamics=dynamics, objective=objective,
        lagrange=None, x0=None if pr.x0 is None else (*pr.x0, 0.0),
        x0_lower=(*pr.x0_lower, 0.0), x0_upper=(*pr.x0_upper, 0.0),
        x_lower=(*pr.x_lower, -math.inf), x_upper=(*pr.x_upper, math.inf),
        x_scale=extend(pr.x_scale, 1.0), costate_scales=extend(pr.costate_scales, 1.0),
        numeric_dynamics=numeric, initial_guess=guess_with_cost, structure_key=key,
        boundary=None if pr.boundary is None else
        (lambda x0, xf, tf, p, b=pr.boundary: b(x0[:nx], xf[:nx], tf, p)))
