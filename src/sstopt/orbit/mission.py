"""The to-orbit mission as a multi-phase problem (docs/model.md section 10.5).

Phases, each on the energy-state equations of :mod:`sstopt.models.eom` with the states
``[E, h, gamma, W, Q]``:

1. ``air``: the case's vehicle, engine, limits and throttle, from the case's initial
   condition (``t = 0``) to the switch, whose Mach number is bounded by
   ``mission.switch.mach_min``/``mach_max`` (a boundary function of the end state) and
   whose altitude by ``mission.switch.h_min_ft``/``h_max_ft``;
2. ``burn``: the same airframe on its rocket (:func:`~sstopt.models.vehicle.rocket_vehicle`),
   controls ``alpha`` and the throttle ``eta`` in ``[vehicle.rocket.throttle_min, 1]``, to
   insertion, or with ``mission.orbit.coast`` to a transfer orbit, then
3. ``coast`` (engine off, ``alpha = 0``) and 4. ``circularise`` (a second burn) to insertion.

Insertion (:func:`insertion_state`): altitude of the circular orbit (or the perigee),
Earth-relative flight-path angle 0 (so the inertial one is 0 too: ``v_r = V sin gamma``)
and the inertial speed of the orbit there, ``V + omega r = v_orbit``; every link is
continuous in time and state.  The objective is the mass in orbit, ``-W_orbit / W0``, or
the payload in orbit (:meth:`~sstopt.models.structure.EmptyWeight.orbit_payload`) over W0.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..ascent import hooks, limits
from ..ascent.hooks import reference_energy_ft
from ..ascent.limits import IE, IGAMMA, IH, IQ, IW, SAFEGUARD_TF, state_box
from ..ascent.problem import Q_SCALE, VEHICLE_PARAMETERS, with_parameters
from ..dotted import get_dotted
from ..models.eom import STATE_NAMES
from ..models.orbit import (
    circular_speed,
    gravitational_parameter,
    perigee_speed,
    relative_speed,
)
from ..problem.phases import Link, MultiPhaseProblem, Phase
from . import outputs
from .guess import GuessPlan
from .plan import (
    PHASE_AIR,
    PHASE_BURN,
    PHASE_CIRCULARISE,
    PHASE_COAST,
    insertion_altitude_ft,
    phase_eom,
    phase_names,
    rocket_case,
)

if TYPE_CHECKING:
    from ..config.case import Case

#: Longest rocket burn or coast the NLP allows, s: a safeguard, far above any burn of the
#: preset's engine (its whole propellant load burns in under 300 s at full throttle).
SAFEGUARD_BURN_S = 3000.0

#: Shortest duration of a burn, s: keeps its time mesh from collapsing.  A first burn
#: that a switch on the transfer orbit does not need ends on it (0.1 s at the lowest
#: throttle: under 10 ft/s) and the solver reports the bound; the coast may last 0 s.
MIN_PHASE_S = 0.1

#: Upper altitude bound of the rocket phases as a multiple of the insertion altitude: room
#: for a trajectory that overshoots the orbit's altitude and comes back.
ALTITUDE_ROOM = 1.5

#: The rocket's constants kept symbolic in the NLP beside the seed's vehicle constants
#: (``dJ*/dp`` from the multipliers: the switch trade's sensitivities, ``sstopt size``).
ROCKET_PARAMETERS: tuple[str, ...] = (
    "vehicle.rocket.thrust_vac_lb",
    "vehicle.rocket.isp_vac_s",
    "vehicle.rocket.exit_area_ft2",
)

#: Every symbolic parameter of the to-orbit NLP (``parameter_names``), in this order.
ORBIT_PARAMETERS: tuple[str, ...] = (*VEHICLE_PARAMETERS, *ROCKET_PARAMETERS)


def insertion_state(case: Case) -> tuple[float, float, float]:
    """``(E ft, h ft, gamma rad)`` at insertion into the case's target orbit.

    The circular orbit at ``mission.orbit.altitude_ft``, or the perigee of the orbit of
    ``mission.orbit.perigee_ft``/``apogee_ft``; ``gamma = 0``; the Earth-relative speed
    is the orbit's inertial speed less ``omega r`` (eastward, equatorial).
    """
    orb, pl = case.mission.orbit, case.planet
    h = insertion_altitude_ft(case)
    if orb.perigee_ft is not None:
        v = perigee_speed(pl, orb.perigee_ft, orb.apogee_ft)
    else:
        v = float(circular_speed(pl, h))
    V = relative_speed(pl, h, v)
    return float(case.eom.energy_height(h, V)), h, 0.0


def orbital_period_s(case: Case) -> float:
    """Period of the target orbit, s (two-body, ``mu = g0 R_e^2``): the longest coast."""
    orb, pl = case.mission.orbit, case.planet
    h_mean = (0.5 * (orb.perigee_ft + orb.apogee_ft) if orb.perigee_ft is not None
              else orb.altitude_ft)
    a = pl.R_e_ft + h_mean
    return 2.0 * math.pi * math.sqrt(a**3 / gravitational_parameter(pl))


def switch_mach(case: Case, x):
    """Mach number of the state ``x`` (the switch's boundary function; CasADi or float)."""
    return case.eom.speed(x[IE], x[IH]) / case.atmosphere.sound_speed(x[IH])


def _dynamics(case: Case, rocket: bool, n_u: int, coast: bool = False):
    names = ORBIT_PARAMETERS

    def dynamics(x, u, p):
        eom = phase_eom(with_parameters(case, names, [p[i] for i in range(len(names))]),
                        rocket)
        alpha, eta = limits.split_controls(u, n_u)
        return eom.rhs(x, alpha, 0.0 * eta if coast else eta)

    eom_num = phase_eom(case, rocket)

    def numeric(x, u):
        alpha, eta = limits.split_controls(u, n_u)
        return eom_num.rhs(x, alpha, 0.0 * eta if coast else eta)

    return dynamics, numeric


def _phase(case: Case, name: str, rocket: bool, boxes, final_eq, final_lo, final_hi,
           guess, coast: bool = False, **start) -> Phase:
    c = rocket_case(case) if rocket else case
    u_names, u_lo, u_hi, u_scale = limits.controls(c)
    if coast:
        u_lo, u_hi = [0.0] * len(u_names), [0.0] * len(u_names)
    n_u = len(u_names)
    dynamics, numeric = _dynamics(case, rocket, n_u, coast)
    pl = limits.path_limits(c)
    W0 = case.vehicle.W0_lb
    return Phase(
        name=name, state_names=STATE_NAMES, control_names=u_names, dynamics=dynamics,
        numeric_dynamics=numeric,
        final_equalities=final_eq, final_lower=final_lo, final_upper=final_hi,
        x_lower=boxes[0], x_upper=boxes[1], u_lower=u_lo, u_upper=u_hi, u_scale=u_scale,
        x_scale=[reference_energy_ft(case), case.atmosphere.h_ref_ft, 1.0, W0, Q_SCALE],
        path=pl.function(c.eom, n_u) if len(pl) else None,
        path_lower=pl.lower, path_upper=pl.upper, path_scale=pl.scale, path_names=pl.names,
        duration_lower=(1.0 if name == PHASE_AIR else
                        0.0 if coast or (name == PHASE_BURN and case.mission.orbit.coast)
                        else MIN_PHASE_S),
        duration_upper=(SAFEGUARD_TF if name == PHASE_AIR else
                        orbital_period_s(case) if coast else SAFEGUARD_BURN_S),
        integrals={"range_ft": lambda x, u: hooks.range_rate(case, x, u)},
        initial_guess=guess, meta={"rocket": rocket, "coast": coast}, **start)


def _boxes(case: Case) -> tuple[tuple[list, list], tuple[list, list]]:
    """State bounds ``(lower, upper)`` of the air-breathing and of the rocket phases.

    The ascent's box (:func:`~sstopt.ascent.limits.state_box`) with the energy bounded by
    the switch's highest Mach number at its highest altitude (the air-breathing phase;
    the switch altitudes bound its end only, as the seed's final altitude does), and by
    the larger of that and the insertion energy (the rocket phases), whose altitude may
    reach :data:`ALTITUDE_ROOM` times the insertion altitude.
    """
    m, sw = case.mission, case.mission.switch
    lo, hi = state_box(case)
    E_ins, h_ins, _ = insertion_state(case)
    h_top = sw.h_max_ft if sw.h_max_ft is not None else 1.5 * m.hf_ft
    E_air = 1.02 * float(case.eom.energy_height(
        h_top, sw.mach_max * case.atmosphere.sound_speed(h_top)))
    air_hi = list(hi)
    air_hi[IE] = E_air
    rocket_hi = list(hi)
    rocket_hi[IE] = 1.05 * max(E_air, E_ins)
    rocket_hi[IH] = max(hi[IH], ALTITUDE_ROOM * h_ins)
    return (list(lo), air_hi), (list(lo), rocket_hi)


def orbit_problem(case: Case, start=None, insertion: bool = True) -> MultiPhaseProblem:
    """The to-orbit mission of ``case`` (``mission.target = "orbit"``) as one problem.

    Parameters
    ----------
    case : Case
        The case.
    start : sequence of float or None
        None: the whole mission from the case's initial condition.  A state ``[E, h,
        gamma, W, Q]``: the rocket phases alone from that state at ``t = 0`` (no
        air-breathing phase, no switch; a test configuration).
    insertion : bool
        False: the air-breathing phase alone, to the switch, maximising the weight there
        (with a forced switch at the seed's end point, the seed's problem).
    """
    m = case.mission
    sw = m.switch
    W0 = case.vehicle.W0_lb
    E_ins, h_ins, g_ins = insertion_state(case)
    names = phase_names(case, start, insertion)
    if not names:
        raise ValueError("orbit_problem: a rocket-only start needs the insertion phases")
    first, last = names[0], names[-1]
    air_box, rocket_box = _boxes(case)
    plan = GuessPlan(case, (E_ins, h_ins, g_ins),
                     (PHASE_AIR, PHASE_BURN, PHASE_COAST, PHASE_CIRCULARISE), start)

    sw_lo, sw_hi = {}, {}
    if sw.h_min_ft is not None:
        sw_lo[IH] = sw.h_min_ft
    if sw.h_max_ft is not None:
        sw_hi[IH] = sw.h_max_ft
    ins = {IE: E_ins, IH: h_ins, IGAMMA: g_ins}
    heat = {IQ: case.C_Q} if case.C_Q is not None else {}

    phases = []
    for name in names:
        begin = {"x0": tuple(start if start is not None else case.initial_state), "t0": 0.0} \
            if name == first else {}
        final_hi = dict(heat) if name == last else {}
        if name == PHASE_AIR:
            final_hi.update(sw_hi)
            phases.append(_phase(case, name, False, air_box, {}, sw_lo, final_hi,
                                 lambda: plan.guess(PHASE_AIR), **begin))
            continue
        phases.append(_phase(case, name, True, rocket_box, ins if name == last else {}, {},
                             final_hi, (lambda n=name: plan.guess(n)),
                             coast=name == PHASE_COAST, **begin))
    links = [Link(a, b) for a, b in zip(names[:-1], names[1:], strict=True)]

    payload = m.objective == "max-payload" and start is None
    struct = case.vehicle.structure
    H = m.heat_load_max_BTU_ft2 or 0.0
    iS, iA, iT = (ORBIT_PARAMETERS.index(k) for k in (
        "vehicle.aero.S_ft2", "vehicle.propulsion.Ae0_ft2", "vehicle.rocket.thrust_vac_lb"))

    def objective(ends, p):
        W_end = ends[last].xf[IW]
        if payload and insertion:
            return -struct.orbit_payload(p[iS], p[iA], W0, H, ends[PHASE_AIR].xf[IW],
                                         W_end, p[iT]) / W0
        return -W_end / W0

    boundary = {}
    if start is None:
        boundary = {
            "boundary": lambda ends, p: switch_mach(case, ends[PHASE_AIR].xf),
            "boundary_lower": [sw.mach_min], "boundary_upper": [sw.mach_max],
            "boundary_scale": [max(sw.mach_max, 1.0)],
            "boundary_names": ("switch Mach number",)}
    values = tuple(float(get_dotted(case, n)) for n in ORBIT_PARAMETERS)
    return MultiPhaseProblem(
        name=f"to-orbit[{case.name}]", phases=tuple(phases), links=tuple(links),
        objective=objective, **boundary,
        parameter_names=ORBIT_PARAMETERS, parameter_values=values,
        structure_key=None, recipe=(orbit_problem, (case, start, insertion)),
        summary=lambda sol: outputs.summary(case, sol),
        derived_outputs=lambda sol: outputs.derived_outputs(case, sol),
        meta={"case": case, "objective": m.objective, "insertion": (E_ins, h_ins, g_ins),
              "phases": names},
    )

