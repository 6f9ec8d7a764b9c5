"""Problems with a singular arc on a free final time, and a mixed control-state constraint.

- :func:`goddard_rocket_problem`: the Goddard rocket of the COPS collection,
  maximum final altitude with a free final time: full thrust, a singular
  thrust arc, then a coast with the mass on its lower bound (the fuel spent);
  published optimum :data:`GODDARD_ROCKET_OPTIMUM`;
- :func:`mixed_constraint_growth`: a growth problem whose control is limited
  by the state (``u <= x``) on an initial arc: the control minimises the
  Hamiltonian over ``U(x) = {u in box : u <= x}``, not over the box; solved in
  closed form (:func:`mixed_constraint_growth_solution`).
"""

from __future__ import annotations

import math

import numpy as np

from ...models.backend import ops, stack
from ..ocp import InitialGuess, OptimalControlProblem

#: Optimal final altitude ``h(tf)`` of the Goddard rocket (COPS units: ``h0 = 1``).
#: COPS 3.0 (E. D. Dolan, J. J. Moré, T. S. Munson, "Benchmarking optimization
#: software with COPS 3.0", ANL/MCS-TM-273, 2004, problem "rocket") lists the optima of
#: its discretisations 1.0128319, 1.0128356 and 1.0128363 for nh = 100, 200 and 400
#: intervals (as quoted by public COPS verification scripts); their differences shrink
#: by 5.2 per halving of h, and the extrapolation to h -> 0 gives 1.0128365, which
#: rounds to the value below (the continuous problem's optimum, within 2e-7).  The direct
#: solver's certified optimum is 1.0128369 (32 intervals of degree 5, its singular arc
#: smoothed; the re-simulated control reaches it within 4e-8): the same value to 1e-6.
GODDARD_ROCKET_OPTIMUM = 1.012837

#: The COPS rocket's constants (``h0 = m0 = g0 = 1``): the thrust limit over the weight
#: ``Tc``, the drag's scale-height factor ``hc``, the drag coefficient ``vc`` and the
#: final mass fraction ``mc``.
GODDARD_COPS = {"Tc": 3.5, "hc": 500.0, "vc": 620.0, "mc": 0.6}


def goddard_rocket_problem() -> OptimalControlProblem:
    """The Goddard rocket (COPS 3.0 "rocket"): maximise ``h(tf)``, free ``tf``.

    States ``[h, v, m]`` (altitude, speed, mass; units ``h0 = m0 = g0 = 1``),
    control the thrust ``T`` in ``[0, Tmax]``:
    ``h' = v``, ``v' = (T - D)/m - g``, ``m' = -T/c`` with the drag
    ``D = Dc v^2 exp(-hc (h - 1))``, ``g = 1/h^2``, ``c = sqrt(1)/2``,
    ``Dc = vc / 2``, ``Tmax = Tc``; ``x(0) = (1, 0, 1)``, ``m(tf) = mc``
    (:data:`GODDARD_COPS`), ``mc <= m <= 1``.  The optimum (Goddard 1919;
    H. Seywald and E. M. Cliff, "Goddard problem in presence of a dynamic
    pressure limit", J. Guidance 16, 1993) is full thrust, a singular arc on
    which the thrust balances drag and gravity, and a coast with the mass on its
    lower bound until the speed vanishes.  Published optimum:
    :data:`GODDARD_ROCKET_OPTIMUM` (objective ``-h(tf)``).
    """
    k = GODDARD_COPS
    c, dc, t_max, mc = 0.5, 0.5 * k["vc"], k["Tc"], k["mc"]

    def rates(x, u):
        drag = dc * x[1] ** 2 * ops(x[0]).exp(-k["hc"] * (x[0] - 1.0))
        return x[1], (u[0] - drag) / x[2] - 1.0 / x[0] ** 2, -u[0] / c

    def dynamics(x, u, p):
        return stack(*rates(x, u))

    def guess() -> InitialGuess:
        t = np.linspace(0.0, 0.2, 21)
        s = t / t[-1]
        return InitialGuess(t=t, x=np.vstack([1.0 + 0.0128 * s, 0.1 * np.sin(math.pi * s),
                                              1.0 - (1.0 - mc) * np.minimum(2 * s, 1.0)]),
                            u=np.atleast_2d(np.where(s < 0.5, 0.5 * t_max, 0.0)))

    return OptimalControlProblem(
        name="goddard_rocket",
        state_names=("h", "v", "m"), control_names=("T",),
        dynamics=dynamics, objective=lambda xf, tf: -xf[0],
        x0=(1.0, 0.0, 1.0), final_equalities={2: mc},
        x_lower=(1.0, 0.0, mc), x_upper=(math.inf, math.inf, 1.0),
        u_lower=(0.0,), u_upper=(t_max,),
        x_scale=(1.0, 0.1, 1.0), u_scale=(t_max,),
        tf_lower=0.02, tf_upper=2.0, tf_guess=0.2,
        numeric_dynamics=rates,
        initial_guess=guess,
        meta={"reference_objective": -GODDARD_ROCKET_OPTIMUM,
              "source": "COPS 3.0 (Dolan, More & Munson, ANL/MCS-TM-273, 2004), 'rocket'"},
    )


def mixed_constraint_growth_solution(k: float = 2.0) -> dict[str, float]:
    """Closed-form optimum of :func:`mixed_constraint_growth` (``1 < k < e``).

    The problem is convex (linear dynamics and constraint, convex cost), so the
    first-order conditions suffice.  With ``H = u^2/2 + lambda u`` and the
    constraint ``u - x <= 0`` adjoined with ``mu >= 0`` (the direct adjoining of
    R. F. Hartl, S. P. Sethi and R. G. Vickson, "A survey of the maximum
    principles for optimal control problems with state constraints", SIAM
    Review 37, 1995, sec. 3): on the final free arc ``lambda = -k`` and
    ``u = k``; before it the constraint binds, ``u = x = e^t``,
    ``lambda' = mu = -lambda - e^t``.  The junction where ``e^t1 = k`` gives
    ``t1 = ln k``, ``lambda = -e^t/2 - (k^2/2) e^-t`` and
    ``mu = (k^2 e^-t - e^t)/2 >= 0`` on ``[0, t1]``.  Then
    ``x(1) = k (2 - ln k)`` and ``J* = -k x(1) + (k^2 - 1)/4 + k^2 (1 - ln k)/2``
    (-3.8637059 for ``k = 2``).
    """
    if not 1.0 < k < math.e:
        raise ValueError("mixed_constraint_growth's closed form needs 1 < k < e")
    t1 = math.log(k)
    xf = k * (2.0 - t1)
    return {"t1": t1, "xf": xf,
            "objective": -k * xf + 0.25 * (k * k - 1.0) + 0.5 * k * k * (1.0 - t1)}


def mixed_constraint_growth(k: float = 2.0) -> OptimalControlProblem:
    """``x' = u``, ``0 <= u <= 2k``, mixed constraint ``u <= x``; minimise ``-k x(1) + int u^2/2``.

    ``x(0) = 1``, ``tf = 1``.  The constraint binds on ``[0, ln k]`` (``u = x``),
    then ``u = k``: at the optimum the control lies inside its box everywhere,
    and on the binding arc it does not minimise the Hamiltonian over the box
    (that minimum is ``-lambda > x``) but over ``U(x) = {0 <= u <= min(2k, x)}``.
    The path function ``g = u - x`` is stated with ``path_upper = 0``.
    Closed form: :func:`mixed_constraint_growth_solution`.
    """
    ref = mixed_constraint_growth_solution(k)

    def dynamics(x, u, p):
        return stack(u[0])

    return OptimalControlProblem(
        name="mixed_constraint_growth",
        state_names=("x",), control_names=("u",),
        dynamics=dynamics, objective=lambda xf, tf: -k * xf[0],
        lagrange=lambda x, u, p: 0.5 * u[0] ** 2,
        x0=(1.0,),
        u_lower=(0.0,), u_upper=(2.0 * k,),
        path=lambda x, u, p: u[0] - x[0], path_lower=(-math.inf,), path_upper=(0.0,),
        path_names=("u_below_x",), path_scale=(1.0,), path_check_upper=(0.0,),
        x_scale=(k,), u_scale=(k,),
        tf_lower=1.0, tf_upper=1.0, tf_guess=1.0,
        numeric_dynamics=lambda x, u: (u[0],),
        meta={"reference_objective": ref["objective"], "reference_junction": ref["t1"],
              "reference_final_state": (ref["xf"],),
              "source": "analytic (convex; direct adjoining, Hartl, Sethi & Vickson 1995)"},
    )


__all__ = ["GODDARD_COPS", "GODDARD_ROCKET_OPTIMUM", "goddard_rocket_problem",
           "mixed_constraint_growth", "mixed_constraint_growth_solution"]
