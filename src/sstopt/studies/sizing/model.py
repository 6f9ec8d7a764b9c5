"""One design point: the certified trajectory, the payload and its exact gradient.

:class:`SizingModel` maps design values (dotted keys of
:data:`~sstopt.studies.sizing.spec.DESIGN_KEYS`) to the payload
``W(tf) - W_empty`` (:mod:`sstopt.models.structure`) and its gradient.  The
trajectory is solved by the direct solver, warm-started from the last
certified solution; the gradient of ``W(tf)`` comes from the NLP's
multipliers without re-solving (the envelope theorem):

- a vehicle constant that stays symbolic in the NLP (``VEHICLE_PARAMETERS``):
  ``dW(tf)/dp = -W0 dJ*/dp`` with ``J = -W(tf)/W0`` (``Solution.parameter_sensitivity``);
- the gross weight ``W0``: it is the initial value of the state ``W`` (the
  ``1/W0`` of the objective is a constant factor), so ``dW(tf)/dW0 =
  -W0 lambda_W(t0)``, the multiplier of the initial-weight constraint
  (``Solution.costates[W, 0]``).  The equations of motion are homogeneous of
  degree 0 in ``(W, S, Ae0)`` (forces over weight), which gives the independent
  check ``W0 dR/dW0 = -(S dR/dS + Ae0 dR/dAe0)`` for ``R = W(tf)/W0``
  (:func:`homogeneity_residual`);
- the heat-load limit ``H`` (a bound ``Q(tf) <= H / K_Q``, not a parameter):
  ``dW(tf)/dH = -W0 mu_Q / K_Q`` with ``mu_Q = dJ*/dC_Q`` the terminal
  multiplier (``Solution.constraint_multipliers["Q"]``; zero when inactive).

The payload's own partials (structure, engine, thermal protection, tanks)
are added from the empty-weight model.  The to-orbit mission's design point is
:mod:`sstopt.studies.sizing.orbit`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ...ascent import IQ, IW, VEHICLE_PARAMETERS, case_of
from ...config.case import Case
from ...config.loader import ConfigError, case_with
from ...dotted import get_dotted
from ...solution import Solution
from ...status import Status
from .spec import HEAT_KEY, W0_KEY

__all__ = ["DesignEvaluation", "SizingModel", "homogeneity_residual", "payload_of",
           "weight_gradient"]

_S_KEY = "vehicle.aero.S_ft2"
_AE_KEY = "vehicle.propulsion.Ae0_ft2"


def _tps_heat_load(case: Case) -> float:
    """The heat load the thermal protection is sized for, BTU/ft^2 (the limit; 0 if none)."""
    lim = case.mission.heat_load_max_BTU_ft2
    if lim is None:
        if case.vehicle.structure.tps_lb_per_BTU > 0:
            raise ConfigError(f"{HEAT_KEY} is absent, but the thermal protection "
                              f"(vehicle.structure.tps_lb_per_BTU > 0) is sized for it; set "
                              f"it or set vehicle.structure.tps_lb_per_BTU = 0", key=HEAT_KEY)
        return 0.0
    return float(lim)


def _structure_inputs(case: Case, Wf: float) -> tuple[float, float, float, float, float]:
    v = case.vehicle
    return (float(v.aero.S_ft2), float(v.propulsion.Ae0_ft2), float(v.W0_lb),
            _tps_heat_load(case), float(Wf))


def payload_of(case: Case, Wf_lb: float) -> tuple[float, dict[str, float]]:
    """Payload (lb) and the empty-weight breakdown (lb) of ``case`` reaching orbit at ``Wf_lb``."""
    parts = case.vehicle.structure.breakdown(*_structure_inputs(case, Wf_lb))
    parts = {k: float(v) for k, v in parts.items()}
    return float(Wf_lb) - parts["total"], parts


def weight_gradient(sol: Solution, key: str) -> float:
    """``dW(tf)/d(key)`` (lb per unit of the key) of an optimal ascent, from its multipliers."""
    case = case_of(sol)
    W0 = float(case.vehicle.W0_lb)
    if key in VEHICLE_PARAMETERS:
        return -W0 * float(sol.parameter_sensitivity[key])
    if key == W0_KEY:
        return -W0 * float(sol.costates[IW, 0])
    if key == HEAT_KEY:
        if case.mission.heat_load_max_BTU_ft2 is None:
            return 0.0
        return -W0 * float(sol.constraint_multipliers.get("Q", 0.0)) / case.heating.K_Q_BTU_ft2
    raise KeyError(f"no adjoint gradient for {key}")


def homogeneity_residual(sol: Solution) -> float:
    """``W0 dR/dW0 + S dR/dS + Ae0 dR/dAe0`` for ``R = W(tf)/W0`` (zero by the physics).

    The equations of motion see weight only through ``T/W``, ``D/W``, ``L/W``
    and ``Wf/W``, with thrust and fuel flow proportional to ``Ae0`` and lift
    and drag to ``S``: scaling ``(W0, S, Ae0)`` together leaves ``R`` unchanged.
    The residual compares the initial-weight multiplier with the two
    parametric ones.  Returned relative to ``R``.
    """
    case = case_of(sol)
    W0 = float(case.vehicle.W0_lb)
    Wf = float(sol.x[IW, -1])
    R = Wf / W0
    dR_dW0 = (weight_gradient(sol, W0_KEY) - R) / W0
    dR_dS = weight_gradient(sol, _S_KEY) / W0
    dR_dA = weight_gradient(sol, _AE_KEY) / W0
    S = float(case.vehicle.aero.S_ft2)
    A = float(case.vehicle.propulsion.Ae0_ft2)
    return (W0 * dR_dW0 + S * dR_dS + A * dR_dA) / R


@dataclass
class DesignEvaluation:
    """The outcome of one design point.

    Attributes
    ----------
    design : dict
        Design key -> value.
    status : Status
        The inner solve's status (only OPTIMAL points carry a payload and gradient).
    message : str
        The inner solver's message.
    payload_lb, W_ratio, heat_load_BTU_ft2, tf_s : float
        Payload (lb), W(tf)/W0, flown heat load (BTU/ft^2) and final time (s); NaN if not optimal.
    gradient : dict
        ``d payload / d key`` (lb per unit of the key) for every design key.
    weight_gradient : dict
        ``d W(tf) / d key`` for every design key.
    breakdown : dict
        The empty weight by component, lb.
    solution : Solution or None
        The inner solution.
    solve_s : float
        Wall time of the inner solve, s.
    """

    design: dict[str, float]
    status: Status
    message: str
    payload_lb: float = math.nan
    W_ratio: float = math.nan
    heat_load_BTU_ft2: float = math.nan
    tf_s: float = math.nan
    gradient: dict[str, float] = field(default_factory=dict)
    weight_gradient: dict[str, float] = field(default_factory=dict)
    breakdown: dict[str, float] = field(default_factory=dict)
    solution: Solution | None = field(default=None, repr=False)
    solve_s: float = 0.0

    @property
    def success(self) -> bool:
        """True when the inner solve was certified optimal."""
        return self.status == Status.OPTIMAL

    def record(self) -> dict[str, Any]:
        """JSON-serialisable summary (no solution)."""
        return {"design": dict(self.design), "status": str(self.status),
                "message": self.message, "payload_lb": self.payload_lb, "W_ratio": self.W_ratio,
                "heat_load_BTU_ft2": self.heat_load_BTU_ft2, "tf_s": self.tf_s,
                "gradient": dict(self.gradient), "solve_s": self.solve_s}


class SizingModel:
    """Design values -> certified trajectory, payload and gradient (warm-started).

    Parameters
    ----------
    base : Case
        The base case; design values replace its keys.
    keys : sequence of str
        The design keys (:data:`~sstopt.studies.sizing.spec.DESIGN_KEYS`).
    guess : Solution, optional
        A solution to warm-start the first solve from.
    """

    def __init__(self, base: Case, keys, guess: Solution | None = None):
        self.base = base
        self.keys = tuple(keys)
        self.last_good: Solution | None = guess
        self.inner_solves = 0

    def case_at(self, design: Mapping[str, float]) -> Case:
        """The validated case of ``design`` (raises ConfigError for a bad value)."""
        return case_with(self.base, {k: float(v) for k, v in design.items()})

    def evaluate(self, design: Mapping[str, float]) -> DesignEvaluation:
        """Solve the trajectory at ``design`` and return payload and gradient.

        A failed inner solve (not optimal) returns its status and message
        and leaves the warm-start solution unchanged.
        """
        from ...solvers.driver import solve  # noqa: PLC0415  (keeps the spec import light)

        design = {k: float(design[k]) for k in self.keys}
        case = self.case_at(design)
        t0 = time.perf_counter()
        sol = solve(case, method="direct", guess=self.last_good, diagnose=False)
        self.inner_solves += 1
        ev = DesignEvaluation(design=design, status=Status(sol.status), message=sol.message,
                              solution=sol, solve_s=time.perf_counter() - t0)
        if not sol.success:
            return ev
        self.last_good = sol
        return fill_evaluation(ev, sol, self.keys)


def fill_evaluation(ev: DesignEvaluation, sol: Solution, keys) -> DesignEvaluation:
    """Payload, outputs and gradients of an optimal solution into ``ev`` (the to-orbit
    mission's: :func:`~sstopt.studies.sizing.orbit.fill_orbit_evaluation`)."""
    case = case_of(sol)
    if case.mission.target == "orbit":
        from .orbit import fill_orbit_evaluation  # noqa: PLC0415  (to orbit only)

        return fill_orbit_evaluation(ev, sol, keys)
    Wf = float(sol.x[IW, -1])
    W0 = float(case.vehicle.W0_lb)
    ev.payload_lb, ev.breakdown = payload_of(case, Wf)
    ev.W_ratio = Wf / W0
    ev.heat_load_BTU_ft2 = float(case.heating.to_BTU_ft2(sol.x[IQ, -1]))
    ev.tf_s = float(sol.tf)
    structure = case.vehicle.structure
    partials = structure.partials(*_structure_inputs(case, Wf))
    explicit = {_S_KEY: partials["S_ft2"], _AE_KEY: partials["Ae0_ft2"],
                W0_KEY: partials["W0_lb"], HEAT_KEY: partials["heat_load_BTU_ft2"]}
    dP_dWf = partials["Wf_lb"]
    for k in keys:
        gw = weight_gradient(sol, k)
        ev.weight_gradient[k] = gw
        ev.gradient[k] = dP_dWf * gw + explicit.get(k, 0.0)
    return ev


def design_of(case: Case, keys) -> dict[str, float]:
    """The values of ``keys`` in ``case``."""
    return {k: float(get_dotted(case, k)) for k in keys}
