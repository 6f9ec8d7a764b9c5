"""The seed's indirect method: adjoint equations, Newton shooting, continuation (appendices A, B).

:func:`solve_indirect` solves any :class:`~sstopt.problem.OptimalControlProblem`
through its necessary conditions: states and costates are integrated
together (everything derived by CasADi AD from the problem's one
``dynamics``), the control comes from the minimum principle by safeguarded
Newton at every step (started from the guess's control), and the unknown
initial costates (and the final time, or the value of the problem's
``stop_state`` when it is free) are found by a damped Newton iteration on
the terminal residuals.

For the ascent the seed's formulation is used: the heat load ``Q`` (the
problem's ``stop_state``) rises monotonically and is the stopping condition
(``Q(tf) = C_Q``); the unknowns are the five initial adjoints and the
residuals ``[E - E_f, h - h_f, lambda_gamma, lambda_W + 1, H]`` in the seed's
non-dimensional scaling (the problem's ``adjoint_scale``).  Without a heat
limit ``Q(tf)`` is free: its transversality ``lambda_Q = 0`` closes the
system with ``C_Q`` as one more unknown, or the seed's search over ``C_Q``
(:func:`search_lambda_q_zero`) finds it.  Problems without a stopping state
use the final time as the unknown, closed by ``H(tf) = -dphi/dtf``.

Costates are reported in physical units as ``dJ/dx`` (the convention of the
direct solver); the seed's scaled adjoints are ``lambda * S`` with the
scales of :func:`seed_scales`.

Modules, each with one job (imports only go down this list):

* :mod:`.options` -- :class:`IndirectOptions`;
* :mod:`.hamiltonian` -- the necessary conditions derived by AD;
* :mod:`.control` -- the control law (minimum principle, safeguarded Newton);
* :mod:`.native` -- the shooter's functions as machine code, from a disk cache;
* :mod:`.shooter` -- the compiled state-costate integrator and residuals;
* :mod:`.newton` -- damped Newton on the residuals;
* :mod:`.setup` -- a shooting problem with its inputs and starting points;
* :mod:`.costates` -- costate estimates along a guess;
* :mod:`.scope` -- what the shooting can state;
* :mod:`.spline` -- not-a-knot cubic splines (the control between the nodes);
* :mod:`.assemble` -- the checked solution and its verdict;
* :mod:`.continuation` -- the march and the seed's continuation from scratch (B.1);
* :mod:`.walk` -- the parameter walk (B.2);
* :mod:`.stop_search` -- the seed's search for ``lambda_Q = 0`` (A.2);
* :mod:`.solve` -- :func:`solve_indirect`;
* :mod:`.polish` -- :func:`polish` (``--method auto``).
"""

from __future__ import annotations

import importlib
from typing import Any

from .assemble import assemble_solution
from .options import IndirectOptions
from .polish import polish
from .scope import unsupported_features
from .setup import ShootingSetup, make_setup, seed_scales, start_from, stop_index, z_from_guess
from .solve import solve_indirect

#: Imported on first use (the polish of ``--method auto`` needs none of them).
_LAZY = {
    "ContinuationOptions": ".continuation",
    "continuation_from_scratch": ".continuation",
    "march": ".continuation",
    "estimate_costates": ".costates",
    "search_lambda_q_zero": ".stop_search",
    "walk_parameters": ".walk",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["ContinuationOptions", "IndirectOptions", "ShootingSetup", "assemble_solution",
           "continuation_from_scratch", "estimate_costates", "make_setup", "march", "polish",
           "search_lambda_q_zero", "seed_scales", "solve_indirect", "start_from", "stop_index",
           "unsupported_features", "walk_parameters", "z_from_guess"]
