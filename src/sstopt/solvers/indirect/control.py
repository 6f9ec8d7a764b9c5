"""The control law of the indirect method: the minimum principle, solved by safeguarded Newton.

At every point the control minimises the Hamiltonian over its box
``[lo, hi]``.  Where ``d2H/du2 > 0`` and the minimiser is inside the box it is
the root of ``dH/du = 0``; where that root lies outside, the control is
clamped on the bound, and the switching function ``dH/du`` must then have
the sign that keeps it there (``>= 0`` on a lower bound, ``<= 0`` on an upper
bound).  The functions here build that law symbolically (CasADi SX), so the
shooting Jacobian follows it by AD.
"""

from __future__ import annotations

import casadi as ca

from .hamiltonian import Canonical

__all__ = ["BRANCH_MARGIN", "SX_OPTIONS", "least_hamiltonian", "newton_control"]

#: Options of the shooter's SX step functions (and of their derivatives): common
#: subexpressions merged, the same operations on the same operands, so the same numbers.
#: The baseline's RK4 step: 2,637 -> 1,890 instructions, its 7-direction forward
#: derivative (the Jacobian's) 31,306 -> 23,583; CasADi's virtual machine runs them in
#: proportion.
SX_OPTIONS: dict = {"cse": True, "der_options": {"cse": True}}

#: Relative decrease of ``H`` (in units of ``sum_i |lambda_i f_i|``) that a second
#: candidate control must bring to replace the first.  Two Newton results on the same
#: branch differ in ``H`` only by ``d2H/du2 e^2 / 2`` (``e`` their tiny distance) but
#: in the dynamics by ``f_u e``: without a margin the choice between them would flip
#: with rounding and make the shooting residual noisy at the 1e-9 level (on the
#: ascent).  A genuinely better branch lowers ``H`` by far more than 1e-6 of its
#: terms.
BRANCH_MARGIN = 1e-6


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


def least_hamiltonian(can: Canonical, x, lam, p, first, second):
    """Of two candidate controls, ``second`` if it lowers ``H`` significantly, else ``first``.

    The minimum principle asks for the global minimiser of ``H`` over the
    control box; Newton from one start finds a local one.  Comparing the
    control carried from the previous step with the one found from the
    guess's control keeps the lower branch (symbolic, differentiable along
    the branch taken); "significantly" is :data:`BRANCH_MARGIN`.
    """
    H1, size = can.hamiltonian_size(x, lam, first, p)
    H2 = can.hamiltonian(x, lam, second, p)
    return ca.if_else(H2 < H1 - BRANCH_MARGIN * size, second, first)
