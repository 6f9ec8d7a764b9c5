"""One entry point for every solver: ``solve(problem_or_case, method=..., options=...)``.

A registry (:data:`SOLVERS`) maps each method name to a solver class; every
class has one options dataclass (``options_class()``) and a
``solve(problem, guess, **kwargs) -> Solution`` method.  The generic layer
knows no configuration: a "case" is anything with ``to_problem()`` (e.g.
:class:`sstopt.config.Case`), and, when it also has
``solver_options(options_class)``, that method gives the default options.

No exception escapes the numerics: :func:`solve` returns a
:class:`~sstopt.solution.Solution` with :attr:`Status.ERROR
<sstopt.status.Status.ERROR>` and a one-line reason instead, and collects
the numerical warnings in ``info["warnings"]``.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import interrupt
from ..problem.ocp import InitialGuess, OptimalControlProblem
from ..problem.phases import MultiPhaseProblem
from ..solution import Solution, unsolved_solution
from ..status import Status
from .direct import DirectCollocation
from .mayer import from_mayer, to_mayer
from .options import DirectOptions


def _indirect_options_class():
    from .indirect import IndirectOptions  # noqa: PLC0415  (shooting loads on demand)

    return IndirectOptions


def _default_options(cls, source):
    """``source.solver_options(cls)`` when ``source`` offers it (and answers), else ``cls()``."""
    ask = getattr(source, "solver_options", None)
    chosen = ask(cls) if ask is not None else None
    return cls() if chosen is None else chosen


class IndirectShooting:
    """The seed's indirect method (adjoint shooting) behind the driver's interface.

    Started from ``guess`` (costates needed) or from its own continuation.
    Options: :class:`sstopt.solvers.indirect.IndirectOptions`.
    """

    method = "indirect"

    def __init__(self, options=None):
        self.options = options if options is not None else self.options_class()()

    @staticmethod
    def options_class():
        """The options dataclass of this solver."""
        return _indirect_options_class()

    def solve(self, problem: OptimalControlProblem, guess=None, *, cold_fallback: bool = True,
              diagnose: bool = True) -> Solution:
        """Solve ``problem`` by shooting (see :func:`sstopt.solvers.indirect.solve_indirect`).

        ``cold_fallback`` and ``diagnose`` (the keywords of every registered solver) do not
        apply: the shooting has no warm start to fall back from, and no diagnosis.

        A Lagrange cost is handled through the problem's Mayer form
        (:mod:`sstopt.solvers.mayer`); without any guess the shooting starts
        from straight lines between the boundary values.  A problem with
        features the shooting method does not handle (see
        :func:`~sstopt.solvers.indirect.scope.unsupported_features`) gets a
        not_converged solution saying so.
        """
        from .indirect import solve_indirect  # noqa: PLC0415

        why = _unsupported(problem)
        if why is not None:
            return unsolved_solution(
                problem, self.method, Status.NOT_CONVERGED,
                f"The indirect method does not handle {why}; solve it with method='direct'.")
        g = guess.as_guess() if isinstance(guess, Solution) else guess
        problem = problem.with_scales(g if problem.initial_guess is None else None)
        work = problem.mayer_form()
        start = to_mayer(guess, problem, work)
        if start is None and work.initial_guess is None:
            start = work.linear_guess()
        return from_mayer(solve_indirect(work, start, self.options), problem)


def _unsupported(problem: OptimalControlProblem) -> str | None:
    """What the indirect method cannot state in ``problem``
    (:func:`sstopt.solvers.indirect.scope.unsupported_features`; loads the shooting)."""
    from .indirect.scope import unsupported_features  # noqa: PLC0415

    return unsupported_features(problem)


@dataclass(frozen=True)
class AutoOptions:
    """Options of :class:`AutoSolver`: those of its two stages.

    Parameters
    ----------
    direct : DirectOptions
        The direct solve.
    indirect : IndirectOptions or None
        The indirect polish; None: its defaults.
    """

    direct: DirectOptions = field(default_factory=DirectOptions)
    indirect: Any = None


#: Fewest seconds left of the time budget for which the auto method still polishes.
POLISH_MIN_S = 1.0


class AutoSolver:
    """Direct first; its costate estimates start the indirect method, which polishes.

    If the polish fails the direct answer stands and its message says so.
    """

    method = "auto"

    def __init__(self, options: AutoOptions | None = None):
        self.options = options or AutoOptions()

    @staticmethod
    def options_class():
        """The options dataclass of this solver."""
        return AutoOptions

    def solve(self, problem: OptimalControlProblem, guess=None, *,
              cold_fallback: bool = True, diagnose: bool = True) -> Solution:
        """Solve directly, then polish (see :func:`sstopt.solvers.indirect.polish`)."""
        direct = DirectCollocation(self.options.direct).solve(
            problem, guess, cold_fallback=cold_fallback, diagnose=diagnose)
        return self.polish(direct)

    def polish(self, direct: Solution) -> Solution:
        """The second stage alone: polish a direct solution (e.g. one solved before)."""
        from .indirect import polish  # noqa: PLC0415

        why = _unsupported(direct.problem)
        if why is not None:
            out = dataclasses.replace(direct, method=self.method)
            out.info = {**direct.info, "polish": {"used": False, "reason": why}}
            out.message = (f"{direct.message} Not polished by the indirect method: it does not "
                           f"handle {why}.")
            return out
        # the polish gets what the direct solve left of the one time budget
        left = self.options.direct.time_limit_s - direct.timings.get("total", 0.0)
        if not left > POLISH_MIN_S:
            out = dataclasses.replace(direct, method=self.method)
            why = (f"the direct solve used the time budget ({self.options.direct.time_limit_s:g}"
                   f" s, time_limit_s)")
            out.info = {**direct.info, "polish": {"used": False, "reason": why}}
            out.message = f"{direct.message} Not polished by the indirect method: {why}."
            return out
        o = self.options.indirect or _indirect_options_class()()
        o = dataclasses.replace(o, time_limit_s=min(o.time_limit_s, left))
        work = direct.problem.mayer_form()
        start = to_mayer(direct, direct.problem, work)
        return from_mayer(polish(work, start, options=o), direct.problem)


#: Method name -> solver class (``options_class()``, ``solve(problem, guess, **kw)``).
SOLVERS: dict[str, type] = {"direct": DirectCollocation, "indirect": IndirectShooting,
                            "auto": AutoSolver}

#: Methods accepted by :func:`solve`.
METHODS = tuple(SOLVERS)


def register(name: str, solver_class: type) -> None:
    """Add (or replace) a method of :func:`solve`.

    ``solver_class(options)`` takes an instance of its ``options_class()``, and its
    ``solve(problem, guess, *, cold_fallback, diagnose)`` receives the same keywords as
    the built-in solvers' (their meaning in :func:`solve`; a solver may ignore them).
    """
    global METHODS
    SOLVERS[name] = solver_class
    METHODS = tuple(SOLVERS)


def solve(problem: Any, method: str = "direct",
          guess: Solution | InitialGuess | None = None, options: Any = None, *,
          cold_fallback: bool = True, diagnose: bool = True) -> Solution:
    """Solve an optimal-control problem (or a case) and return a :class:`Solution`.

    Parameters
    ----------
    problem : OptimalControlProblem, MultiPhaseProblem or case
        A ready problem, or anything with ``to_problem()`` (e.g. a
        :class:`~sstopt.config.Case`) and optionally ``solver_options(options_class)``,
        which gives the default options.  A multi-phase problem is
        solved by :class:`sstopt.solvers.multiphase.direct.MultiPhaseDirect` ("direct";
        "indirect" refuses it with the reason, "auto" keeps the direct answer).
    method : str
        A key of :data:`SOLVERS`: "direct" (Radau collocation + IPOPT),
        "indirect" (the seed's adjoint shooting, from ``guess`` with costates
        or from its own continuation) or "auto" (direct, then the indirect
        polish from its costate estimates).
    guess : Solution or InitialGuess, optional
        A neighbouring solution for a warm start.
    options : dataclass, optional
        An instance of the method's options class
        (``SOLVERS[method].options_class()``); default: the object's
        ``solver_options``, else the class defaults.
    cold_fallback : bool
        Whether a failed warm start is followed by a cold start (direct stage).
    diagnose : bool
        Whether an unsolved final answer gets the problem's ``diagnose`` sentence (direct
        stage; e.g. the ascent's least heat load against its limit).  Off for the inner
        solves of an optimiser.

    Returns
    -------
    Solution
        Never raises for a failure of the numerics: an escaped exception
        gives ``status`` :attr:`Status.ERROR` with a one-line message.

    Raises
    ------
    ValueError, TypeError
        An unknown method, or options of the wrong class (programming errors,
        detected before any work).
    """
    if method not in SOLVERS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(SOLVERS)}")
    if isinstance(problem, MultiPhaseProblem):
        return _solve_multiphase(problem, method, guess, options)
    cls = SOLVERS[method]
    opts_cls = cls.options_class()
    source = None
    if not isinstance(problem, OptimalControlProblem):
        if not hasattr(problem, "to_problem"):
            raise TypeError(f"solve() takes an OptimalControlProblem or an object with "
                            f"to_problem(), not {type(problem).__name__}")
        source, problem = problem, problem.to_problem()
        if isinstance(problem, MultiPhaseProblem):      # a case whose problem has phases
            if options is None:
                options = _default_options(SOLVERS["direct"].options_class(), source)
            return _solve_multiphase(problem, method, guess, options)
    if options is None:
        options = _default_options(opts_cls, source)
    elif not isinstance(options, opts_cls):
        raise TypeError(f"options of method {method!r} must be {opts_cls.__name__}, "
                        f"not {type(options).__name__}")
    return guarded(lambda: cls(options).solve(problem, guess, cold_fallback=cold_fallback,
                                              diagnose=diagnose), problem, method)


def _solve_multiphase(problem: MultiPhaseProblem, method: str, guess, options) -> Solution:
    """A multi-phase problem: "direct" solves it (``options`` a :class:`DirectOptions`),
    "indirect" refuses with the reason, "auto" keeps the direct answer and says why it was
    not polished (:mod:`sstopt.solvers.multiphase`)."""
    from .multiphase import INDIRECT_REASON  # noqa: PLC0415  (loads on demand)
    from .multiphase.checks import unsolved  # noqa: PLC0415
    from .multiphase.direct import MultiPhaseDirect  # noqa: PLC0415

    if method == "indirect":
        return unsolved(problem, method, Status.NOT_CONVERGED,
                        f"{problem.name}: {INDIRECT_REASON}; solve it with method='direct'.")
    if method not in ("direct", "auto"):
        raise ValueError(f"method {method!r} does not solve multi-phase problems; use 'direct'")
    direct = options.direct if isinstance(options, AutoOptions) else options
    if direct is not None and not isinstance(direct, DirectOptions):
        raise TypeError(f"options of a multi-phase solve must be DirectOptions, not "
                        f"{type(direct).__name__}")

    def run() -> Solution:
        sol = MultiPhaseDirect(direct).solve(problem, guess)
        if method == "auto":
            sol = dataclasses.replace(sol, method="auto")
            sol.info["polish"] = {"used": False, "reason": INDIRECT_REASON}
            sol.message = f"{sol.message} Not polished: {INDIRECT_REASON}."
        return sol

    return guarded(run, problem, method)


def guarded(run, problem: OptimalControlProblem, method: str) -> Solution:
    """``run()`` with numpy warnings collected and any exception turned into an error Solution.

    ``KeyboardInterrupt`` and ``SystemExit`` pass through (Ctrl-C stops), and so
    does an interrupt that CasADi turned into an error or swallowed
    (:func:`sstopt.interrupt.check`).
    """
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
        warnings.simplefilter("always")
        try:
            sol = run()
        except Exception as exc:  # noqa: BLE001  (the point: no traceback reaches the user)
            interrupt.check()     # an interrupt a C library turned into an error
            sol = error_solution(problem, method, exc)
    interrupt.check()             # ... or swallowed: the work stops all the same
    if caught:
        seen = dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught)
        sol.info.setdefault("warnings", []).extend(list(seen)[:20])
    return sol


def error_solution(problem: OptimalControlProblem, method: str, exc: BaseException) -> Solution:
    """A Solution with :attr:`Status.ERROR` and the exception's one-line reason."""
    text = " ".join(str(exc).split()) or "(no message)"
    message = (f"{method} solver failed with {type(exc).__name__}: {text[:300]}. This is a "
               f"fault of the numerics, not a verdict on the problem: try another method or "
               f"a different guess, and report it if it persists.")
    if isinstance(problem, MultiPhaseProblem):
        from .multiphase.checks import unsolved  # noqa: PLC0415

        return unsolved(problem, method, Status.ERROR, message)
    return unsolved_solution(problem, method, Status.ERROR, message)


__all__ = ["METHODS", "SOLVERS", "AutoOptions", "AutoSolver", "IndirectShooting",
           "error_solution", "guarded", "register", "solve"]
