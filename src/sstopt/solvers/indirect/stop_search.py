"""The free stopping value: the seed's outer search for ``lambda_Q = 0`` (appendix A.2).

When the final value of the problem's monotone ``stop_state`` (the ascent's
heat load ``Q``) is free, its transversality condition is ``lambda_s = 0``
(the costate of the stopping state is constant when the dynamics do not
depend on it).  The seed solved the shooting problem for a given stopping
value ``C_Q``, read ``lambda_Q``, changed ``C_Q`` and repeated.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from ...problem.ocp import InitialGuess, OptimalControlProblem
from ...solution import Solution
from ...status import Status
from .assemble import assemble_solution
from .continuation import ContinuationOptions, march
from .options import IndirectOptions
from .setup import ShootingSetup, make_setup, start_from, stop_index

__all__ = ["search_lambda_q_zero"]


def search_lambda_q_zero(problem: OptimalControlProblem, guess: InitialGuess | Solution,
                         options: IndirectOptions | None = None, *,
                         tol: float = 1e-9, max_iter: int = 20,
                         reference: Solution | None = None,
                         method: str = "indirect") -> Solution:
    """Find the stopping value ``C_Q`` whose optimum has ``lambda_Q = 0`` (seed A.2).

    The seed's procedure: solve the shooting problem for a given ``C_Q``
    (the stopping condition ``Q(tf) = C_Q``), read ``lambda_Q`` (constant
    along the trajectory), change ``C_Q`` and repeat until ``lambda_Q`` is
    zero to within ``tol`` (in the problem's adjoint scaling: for the ascent,
    ``lambda_Q`` per unit of the non-dimensional ``Q``).  Here each update is
    a Newton step on ``C_Q`` with ``d lambda_Q / d C_Q`` from the
    implicit-function theorem on the converged shooting Jacobian (no extra
    integration), each inner solve is warm-started from the previous one,
    and the path is logged in ``info["lambda_Q_search"]`` (the stopping
    state's name replaces ``Q`` for other problems).

    Parameters
    ----------
    problem : OptimalControlProblem
        A problem with a ``stop_state``.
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
    z = None
    for stage_o, stage_tol in ((coarse, max(tol, 1e-7)), (o, tol)):
        setup, z_g = start_from(_fixed_stop_setup(problem, stage_o, s, C), g)
        nr = setup.newton(z_g if z is None else z)
        iters, nfev = iters + nr.iterations, nfev + nr.nfev
        setup, nr, C, ok, it, nf = _search_stage(setup, nr, s, C, stage_tol, max_iter, path)
        iters, nfev = iters + it, nfev + nf
        if not ok:
            break
        z = nr.z
    sol = assemble_solution(setup, nr, method=method, reference=reference,
                            timings={"solve": time.perf_counter() - t_start})
    name = problem.state_names[s]
    sol.info[f"lambda_{name}_search"] = path
    sol.iterations, sol.nfev = iters, nfev
    if not ok:
        sol.status = Status.NOT_CONVERGED
        sol.message = (f"The search for lambda_{name} = 0 did not converge in {max_iter} steps "
                       f"(last {name}(tf) = {C:.6g}, lambda_{name} = "
                       f"{path[-1]['lambda_Q']:.2e}); start it closer (from a solution with "
                       f"a larger free {name}(tf)) or use the joint solve (free_stop='joint'). "
                       + sol.message)
    elif sol.success:
        sol.message += (f" Free optimum of {name}(tf): {C:.6g} with lambda_{name} = "
                        f"{path[-1]['lambda_Q']:.1e} after {len(path)} values.")
    sol.timings["total"] = time.perf_counter() - t_start
    return sol


def _fixed_stop_setup(problem, o: IndirectOptions, s: int, C: float) -> ShootingSetup:
    setup = make_setup(problem, o, stop_fixed=True, L=C, active_upper=())
    return setup.with_inputs(target=_target_with(setup, s, C))


def _search_stage(setup: ShootingSetup, nr, s: int, C: float, tol: float, max_iter: int,
                  path: list[dict[str, Any]]):
    """Newton steps on ``C`` until ``|lambda_s| <= tol`` on one integration grid.

    Returns ``(setup, newton, C, ok, iterations, nfev)``.
    """
    # Each Newton step on C is walked in two halves first (the step control grows or
    # halves them): the whole step, tried first, failed on the baseline's first step
    # after 15 Newton iterations (benchmarks/README.md: the lambda_Q search).
    co = ContinuationOptions(first_step=0.5, max_step=1.0, steps=None)
    steps = setup.layout.steps
    iters = nfev = 0
    for _ in range(max_iter):
        if not nr.converged:
            path.append({"C_Q": C, "lambda_Q": math.nan, "converged": False,
                         "steps": steps, "message": nr.message})
            return setup, nr, C, False, iters, nfev
        lam_q = float(nr.z[s])      # lambda_bar_Q(t0) = lambda_bar_Q(tf): constant
        _r, J, JL = setup.residual_jacobian(nr.z)
        dz_dC = -np.linalg.solve(J, JL)
        path.append({"C_Q": C, "lambda_Q": lam_q, "converged": True,
                     "steps": steps, "dlambda_Q_dC_Q": float(dz_dC[s])})
        if abs(lam_q) <= tol:
            return setup, nr, C, True, iters, nfev
        # Newton step on C_Q (at most 25 %), walked with step control.
        dC = float(np.clip(-lam_q / float(dz_dC[s]), -0.25 * C, 0.25 * C))
        target = setup.with_inputs(L=C + dC, target=_target_with(setup, s, C + dC))
        m = march(setup, nr.z, target, co, label="C_Q search")
        iters, nfev = iters + m.iterations, nfev + m.nfev
        setup, nr = m.setup, m.newton
        C = setup.L_given
        if not m.ok:
            path.append({"C_Q": C + dC, "lambda_Q": math.nan, "converged": False,
                         "steps": steps,
                         "message": f"could not reach this C_Q (stopped at s = "
                                    f"{m.reached:.3g})"})
            return setup, nr, C, False, iters, nfev
    return setup, nr, C, False, iters, nfev


def _target_with(setup: ShootingSetup, i: int, value: float) -> np.ndarray:
    target = np.asarray(setup.arg("target"), float).copy()
    target[i] = value
    return target
