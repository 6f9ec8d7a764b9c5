"""What the shooting can state.

The shooting integrates from a fixed initial state with the costate
equations of a Mayer cost.  A Lagrange cost becomes an extra state ``J_L``
(:meth:`~sstopt.problem.ocp.OptimalControlProblem.mayer_form`); the guess
and the solution are converted by :mod:`sstopt.solvers.mayer`, the one
definition of that conversion.
"""

from __future__ import annotations

import math

from ...problem.ocp import OptimalControlProblem

__all__ = ["unsupported", "unsupported_features"]


def unsupported_features(problem: OptimalControlProblem) -> str | None:
    """The features of ``problem`` the shooting cannot state (None when it can try).

    Lagrange costs (through :mod:`sstopt.solvers.mayer`), fixed or free final times,
    terminal equalities and upper bounds, and control bounds (clamped or
    bang-bang arcs) are handled; path constraints bounded above are checked
    (not enforced) on the answer, as are the state bounds.
    """
    why = []
    if not all(problem.initial_fixed):
        why.append("free initial states")
    if problem.boundary is not None:
        why.append("boundary functions g(x0, xf, tf, p)")
    if problem.final_lower:
        why.append("lower bounds on final states")
    if any(math.isfinite(v) for v in problem.path_lower):
        why.append("lower bounds on path functions")
    return ", ".join(why) or None


def unsupported(problem: OptimalControlProblem) -> str | None:
    """Why the shooting cannot state ``problem`` (None when it can), with what to use instead."""
    why = unsupported_features(problem)
    if why is None:
        return None
    return f"the indirect method does not handle {why}: use the direct method (method='direct')"
