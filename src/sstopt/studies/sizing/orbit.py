"""One design point of the to-orbit mission: the payload in orbit and its exact gradient.

The trajectory of every design maximises the payload in orbit itself
(``mission.objective = "max-payload"``, :mod:`sstopt.orbit.mission`), whose objective is
``J = -P / W0`` with (docs/model.md section 10.3)::

    P = W_orbit - W_empty(S, Ae0, W0, H, W_switch) - w_R T_vac - f_R (W_switch - W_orbit)

so the envelope theorem gives ``dP*/dkey`` from the NLP's multipliers, without a re-solve:

- a constant that stays symbolic in the NLP (:data:`~sstopt.orbit.mission.ORBIT_PARAMETERS`:
  the seed's vehicle constants and the rocket's thrust, specific impulse and exit area):
  ``dP*/dp = -W0 dJ*/dp`` (``Solution.parameter_sensitivity``); the objective's own
  dependence on ``S``, ``Ae0`` and ``T_vac`` is in it, since the objective reads them from
  the parameters;
- the gross weight ``W0``, the initial value of the state ``W`` and a constant of the
  empty weight: ``dP*/dW0 = dP/dW0|explicit - W0 lambda_W(t0)`` (the costate of ``W`` at
  the start of the air-breathing phase);
- the heat-load limit ``H`` (a bound ``Q(t_f) <= H / K_Q`` on the last phase; ``Q``
  enters neither the dynamics nor the objective, so raising the bound by ``d`` is
  lowering ``Q(0)`` by ``d``): ``dP*/dH = dP/dH|explicit + W0 lambda_Q(t0) / K_Q``.

The explicit partials are taken by CasADi from the one expression
(:meth:`~sstopt.models.structure.EmptyWeight.orbit_partials`).  ``weight_gradient`` (the
weight in orbit's) is not an optimum's derivative here and is left empty.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...ascent import IQ, IW, case_of
from ...orbit.mission import ORBIT_PARAMETERS
from ...orbit.plan import PHASE_AIR
from .spec import HEAT_KEY, W0_KEY

if TYPE_CHECKING:
    from ...config.case import Case
    from .model import DesignEvaluation

__all__ = ["fill_orbit_evaluation", "orbit_payload_of"]


def _inputs(case: Case, W_switch: float, W_orbit: float) -> tuple[float, ...]:
    v = case.vehicle
    H = case.mission.heat_load_max_BTU_ft2 or 0.0
    return (float(v.aero.S_ft2), float(v.propulsion.Ae0_ft2), float(v.W0_lb), float(H),
            float(W_switch), float(W_orbit), float(v.rocket.thrust_vac_lb))


def orbit_payload_of(case: Case, W_switch: float, W_orbit: float
                     ) -> tuple[float, dict[str, float]]:
    """Payload in orbit (lb) and the empty weight by component (lb, the rocket's engine and
    tanks among them) of ``case`` switching at ``W_switch`` and inserted at ``W_orbit``."""
    S, Ae0, W0, H, W_sw, W_orb, T = _inputs(case, W_switch, W_orbit)
    struct = case.vehicle.structure
    parts = {k: float(x) for k, x in struct.breakdown(S, Ae0, W0, H, W_sw).items()}
    rocket = struct.rocket_breakdown(T, W_sw - W_orb)
    parts["rocket_engine"] = float(rocket["rocket_engine"])
    parts["rocket_tanks"] = float(rocket["rocket_tanks"])
    parts["total"] += float(rocket["total"])
    payload = float(struct.orbit_payload(S, Ae0, W0, H, W_sw, W_orb, T))
    return payload, parts


def fill_orbit_evaluation(ev: DesignEvaluation, sol, keys) -> DesignEvaluation:
    """Payload, outputs and gradients of an optimal to-orbit solution into ``ev``."""
    case = case_of(sol)
    W0 = float(case.vehicle.W0_lb)
    names = list(sol.phases)
    W_orbit = float(sol.phases[names[-1]].x[IW, -1])
    W_switch = float(sol.phases[PHASE_AIR].x[IW, -1])
    ev.payload_lb, ev.breakdown = orbit_payload_of(case, W_switch, W_orbit)
    ev.W_ratio = W_orbit / W0
    ev.heat_load_BTU_ft2 = float(case.heating.to_BTU_ft2(sol.phases[names[-1]].x[IQ, -1]))
    ev.tf_s = float(sol.phases[names[-1]].t[-1])
    partials = case.vehicle.structure.orbit_partials(*_inputs(case, W_switch, W_orbit))
    lam0 = sol.phases[PHASE_AIR].costates[:, 0]
    for k in keys:
        if k in ORBIT_PARAMETERS:
            g = -W0 * float(sol.parameter_sensitivity[k])
        elif k == W0_KEY:
            g = partials["W0_lb"] - W0 * float(lam0[IW])
        elif k == HEAT_KEY:
            g = partials["heat_load_BTU_ft2"] + W0 * float(lam0[IQ]) / case.heating.K_Q_BTU_ft2
        else:
            raise KeyError(f"no adjoint gradient for {k}")
        ev.gradient[k] = g
    return ev
