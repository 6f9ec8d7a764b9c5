"""Empty weight of the vehicle, and so the payload it delivers to orbit (``vehicle.structure``).

The trajectory gives the weight at orbit ``W(tf)``; the vehicle's empty weight
(structure, engine, thermal protection, tanks) is what stays on board besides
the payload::

    payload = W(tf) - W_empty
    W_empty = W_fixed + f_W W0 + w_S S + w_A Ae0 + w_TPS S H + f_tank (W0 - W(tf))

with ``S`` the aerodynamic reference area (ft^2), ``Ae0`` the engine exit area
at Mach 1 (ft^2), ``W0`` the gross weight (lb), ``H`` the heat-load limit the
thermal protection is sized for (``mission.heat_load_max_BTU_ft2``, BTU/ft^2)
and ``W0 - W(tf)`` the fuel burned on the ascent (lb).  The same ``S``, ``Ae0``
and ``W0`` enter the trajectory (drag and lift, thrust and fuel flow, initial
weight), so enlarging the engine buys thrust (less fuel) at the price of
engine weight, a larger gross weight carries more to orbit at the price of
structure, and a higher heat-load limit frees the trajectory at the price of
thermal protection: each has an interior payload optimum (docs/model.md).

Every coefficient is an **[assumption]** of this reconstruction (the seed
sizes no vehicle): each value below is an order-of-magnitude choice,
documented with its reasoning, and a configuration key
(``vehicle.structure.*``) so that studies can replace it.

The expression is written once (:meth:`EmptyWeight.breakdown`) for floats and
CasADi symbols alike; its partial derivatives are taken from it by CasADi
(:meth:`EmptyWeight.partials`), never written a second time.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Names of the inputs of :meth:`EmptyWeight.breakdown`, in order, and their units.
EMPTY_WEIGHT_INPUTS: tuple[str, ...] = ("S_ft2", "Ae0_ft2", "W0_lb", "heat_load_BTU_ft2",
                                        "Wf_lb")

#: Names of the inputs of :meth:`EmptyWeight.orbit_payload`, in order (to-orbit mission).
ORBIT_PAYLOAD_INPUTS: tuple[str, ...] = ("S_ft2", "Ae0_ft2", "W0_lb", "heat_load_BTU_ft2",
                                         "W_switch_lb", "W_orbit_lb", "thrust_vac_lb")


@dataclass(frozen=True)
class EmptyWeight:
    """Empty-weight model of the lifting body (all coefficients **[assumption]**).

    Parameters
    ----------
    W_fixed_lb : float
        Weight that does not scale with the design (avionics, subsystems,
        landing gear of a fixed size), lb.  **[assumption]** 20,000 lb.
    gross_fraction : float
        Structure proportional to the gross weight (thrust structure, gear,
        body structure carrying the propellant load), lb per lb of ``W0``.
        **[assumption]** 0.30; with the other terms the baseline's empty
        weight is 50 % of ``W0``, the order of published air-breathing SSTO
        concepts (empty fractions 0.4-0.6 of the weight at Mach 2.5 and
        above).
    area_lb_ft2 : float
        Body, wing and cold structure per ft^2 of the reference area ``S``, lb/ft^2.
        **[assumption]** 20 lb/ft^2 (the Space Shuttle orbiter's empty weight
        per ft^2 of its planform is about 30).
    engine_lb_ft2 : float
        Scramjet (inlet, combustor, nozzle, fuel system) per ft^2 of the exit
        area at Mach 1 ``Ae0``, lb/ft^2.  **[assumption]** 6 lb/ft^2: the
        baseline's 840 ft^2 engine then weighs 5,040 lb against its 147,000 lb
        of thrust at Mach 2.5, an installed thrust-to-weight of 29 (optimistic:
        an airframe-integrated scramjet whose inlet and nozzle are the
        vehicle's under-surface, counted in ``area_lb_ft2``).
    tps_lb_per_BTU : float
        Thermal protection per ft^2 of ``S`` per BTU/ft^2 of the heat-load
        limit ``H`` (``mission.heat_load_max_BTU_ft2``), lb/BTU (lb/ft^2 per
        BTU/ft^2).  **[assumption]** 7.5e-6 lb/BTU: 1.9 lb/ft^2 (1,860 lb on
        the baseline) for the seed's limit of 2.48e5 BTU/ft^2, the areal weight of
        reusable tile or metallic systems; ``H`` is the stagnation-reference
        heat load of the model, the acreage sees a fraction of it.
    tank_fraction : float
        Tank weight per lb of fuel burned on the ascent ``W0 - W(tf)``.
        **[assumption]** 0.10 (integral cryogenic hydrogen tanks: 0.08-0.15
        of the propellant weight).
    rocket_engine_lb_per_lb : float
        Rocket engine weight per lb of its vacuum thrust ``vehicle.rocket.thrust_vac_lb``
        (to-orbit mission only), lb/lb.  **[assumption]** 0.0149: the RS-25 weighs
        7,004 lb (3,177 kg) for 469,800 lbf of vacuum thrust at its rated power level
        (vacuum thrust-to-weight 67), engine only, without thrust structure (counted in
        ``gross_fraction``).
    rocket_tank_fraction : float
        Tank weight per lb of rocket propellant burned (LOX and LH2 at the RS-25's
        mixture ratio 6, to-orbit mission only).  **[assumption]** 0.06: the Shuttle's
        expendable super-lightweight external tank is 58,500 lb for 1.585e6 lb of
        propellant (0.037); reusable integral tanks are heavier, and the mostly-LOX
        propellant is denser than the scramjet's hydrogen (``tank_fraction`` 0.10).
    """

    W_fixed_lb: float = 20_000.0
    gross_fraction: float = 0.30
    area_lb_ft2: float = 20.0
    engine_lb_ft2: float = 6.0
    tps_lb_per_BTU: float = 7.5e-6
    tank_fraction: float = 0.10
    rocket_engine_lb_per_lb: float = 0.0149
    rocket_tank_fraction: float = 0.06

    def breakdown(self, S_ft2, Ae0_ft2, W0_lb, heat_load_BTU_ft2, Wf_lb) -> dict:
        """The empty weight by component, lb (floats or CasADi symbols).

        Parameters
        ----------
        S_ft2 : float
            Aerodynamic reference area, ft^2.
        Ae0_ft2 : float
            Engine exit area at Mach 1, ft^2.
        W0_lb : float
            Gross weight, lb.
        heat_load_BTU_ft2 : float
            Heat-load limit the thermal protection is sized for, BTU/ft^2
            (0 for a vehicle without thermal protection sizing).
        Wf_lb : float
            Weight at the end of the ascent ``W(tf)``, lb.

        Returns
        -------
        dict
            ``fixed``, ``gross``, ``structure``, ``engine``, ``tps``, ``tanks`` and
            their sum ``total``, lb.
        """
        parts = {
            "fixed": self.W_fixed_lb + 0.0 * S_ft2,
            "gross": self.gross_fraction * W0_lb,
            "structure": self.area_lb_ft2 * S_ft2,
            "engine": self.engine_lb_ft2 * Ae0_ft2,
            "tps": self.tps_lb_per_BTU * S_ft2 * heat_load_BTU_ft2,
            "tanks": self.tank_fraction * (W0_lb - Wf_lb),
        }
        total = 0.0
        for v in parts.values():
            total = total + v
        parts["total"] = total
        return parts

    def empty_weight(self, S_ft2, Ae0_ft2, W0_lb, heat_load_BTU_ft2, Wf_lb):
        """Total empty weight, lb (see :meth:`breakdown`)."""
        return self.breakdown(S_ft2, Ae0_ft2, W0_lb, heat_load_BTU_ft2, Wf_lb)["total"]

    def payload(self, S_ft2, Ae0_ft2, W0_lb, heat_load_BTU_ft2, Wf_lb):
        """Payload ``W(tf) - W_empty``, lb."""
        return Wf_lb - self.empty_weight(S_ft2, Ae0_ft2, W0_lb, heat_load_BTU_ft2, Wf_lb)

    def rocket_breakdown(self, thrust_vac_lb, Wp_rocket_lb) -> dict:
        """The rocket's share of the empty weight, lb (to-orbit mission).

        Parameters
        ----------
        thrust_vac_lb : float
            Rocket vacuum thrust, lb.
        Wp_rocket_lb : float
            Rocket propellant burned (weight at the switch less weight in orbit), lb.

        Returns
        -------
        dict
            ``rocket_engine``, ``rocket_tanks`` and their sum ``total``, lb.
        """
        engine = self.rocket_engine_lb_per_lb * thrust_vac_lb
        tanks = self.rocket_tank_fraction * Wp_rocket_lb
        return {"rocket_engine": engine, "rocket_tanks": tanks, "total": engine + tanks}

    def orbit_payload(self, S_ft2, Ae0_ft2, W0_lb, heat_load_BTU_ft2, W_switch_lb,
                      W_orbit_lb, thrust_vac_lb):
        """Payload in orbit ``W_orbit - W_empty - W_rocket``, lb.

        ``W_empty`` is :meth:`empty_weight` with the air-breathing fuel ``W0 - W_switch``
        in its tank term; ``W_rocket`` is :meth:`rocket_breakdown` with the rocket
        propellant ``W_switch - W_orbit``.
        """
        return (W_orbit_lb
                - self.empty_weight(S_ft2, Ae0_ft2, W0_lb, heat_load_BTU_ft2, W_switch_lb)
                - self.rocket_breakdown(thrust_vac_lb, W_switch_lb - W_orbit_lb)["total"])

    def partials(self, S_ft2: float, Ae0_ft2: float, W0_lb: float, heat_load_BTU_ft2: float,
                 Wf_lb: float) -> dict[str, float]:
        """Partial derivatives of :meth:`payload` w.r.t. each input (:data:`EMPTY_WEIGHT_INPUTS`).

        Taken by CasADi from the one expression of :meth:`breakdown`; units lb
        per unit of the input (e.g. ``S_ft2``: lb/ft^2).
        """
        import casadi as ca  # noqa: PLC0415  (only the derivative needs it)

        z = ca.SX.sym("z", len(EMPTY_WEIGHT_INPUTS))
        P = self.payload(*(z[i] for i in range(z.shape[0])))
        g = ca.Function("dP", [z], [ca.gradient(P, z)])
        vals = g([S_ft2, Ae0_ft2, W0_lb, heat_load_BTU_ft2, Wf_lb])
        return {k: float(vals[i]) for i, k in enumerate(EMPTY_WEIGHT_INPUTS)}

    def orbit_partials(self, S_ft2: float, Ae0_ft2: float, W0_lb: float,
                       heat_load_BTU_ft2: float, W_switch_lb: float, W_orbit_lb: float,
                       thrust_vac_lb: float) -> dict[str, float]:
        """Partial derivatives of :meth:`orbit_payload` w.r.t. each input
        (:data:`ORBIT_PAYLOAD_INPUTS`), lb per unit of the input; taken by CasADi from
        the one expression, as :meth:`partials`."""
        import casadi as ca  # noqa: PLC0415  (only the derivative needs it)

        z = ca.SX.sym("z", len(ORBIT_PAYLOAD_INPUTS))
        P = self.orbit_payload(*(z[i] for i in range(z.shape[0])))
        g = ca.Function("dP", [z], [ca.gradient(P, z)])
        vals = g([S_ft2, Ae0_ft2, W0_lb, heat_load_BTU_ft2, W_switch_lb, W_orbit_lb,
                  thrust_vac_lb])
        return {k: float(vals[i]) for i, k in enumerate(ORBIT_PAYLOAD_INPUTS)}
