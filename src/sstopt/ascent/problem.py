"""The minimum-fuel SSTO ascent (docs/model.md section 7) as a generic optimal-control problem."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..dotted import get_dotted, replace_dotted
from ..models.eom import STATE_NAMES
from ..problem.ocp import OptimalControlProblem
from . import hooks, limits
from .guess import energy_state_guess
from .hooks import reference_energy_ft
from .limits import IE, IGAMMA, IH, IQ, IW, final_time_bound, state_box
from .reachability import check_reachable

if TYPE_CHECKING:
    from ..config.case import Case

__all__ = ["FRONTIER_SCREEN_ALL", "IE", "IGAMMA", "IH", "IQ", "IW", "Q_SCALE",
           "VEHICLE_PARAMETERS", "ascent_problem", "energy_state_guess", "frontier_case",
           "with_parameters"]

#: Relative back-off of the dynamic-pressure limit (and of every upper path limit) in the
#: transcription: see :data:`sstopt.ascent.limits.PATH_LIMIT_BACKOFF`.
Q_LIMIT_BACKOFF = limits.PATH_LIMIT_BACKOFF

#: Scale of the non-dimensional heat load ``Q`` for the NLP (the seed's optimum has Q = 142).
Q_SCALE = 100.0


#: Vehicle constants kept symbolic in the transcription (``parameter_names`` of the
#: OCP): one compiled NLP serves every value, and ``dJ*/dp`` comes from its multipliers.
VEHICLE_PARAMETERS: tuple[str, ...] = (
    "vehicle.aero.S_ft2",
    "vehicle.aero.alpha_n_deg",
    "vehicle.aero.CD0",
    "vehicle.propulsion.C1",
    "vehicle.propulsion.C2",
    "vehicle.propulsion.C3_per_ft",
    "vehicle.propulsion.C4",
    "vehicle.propulsion.Ae0_ft2",
)


def with_parameters(case: Case, names, values) -> Case:
    """Return ``case`` with the dotted fields ``names`` set to ``values`` (numbers or symbols)."""
    for name, value in zip(names, values, strict=True):
        case = replace_dotted(case, name, value)
    return case


def ascent_problem(case: Case) -> OptimalControlProblem:
    """Build the ascent OCP of ``case``: from (M0, h0) to (Mf, hf), optimising its objective.

    States ``[E (ft), h (ft), gamma (rad), W (lb), Q (1)]``, controls ``alpha`` (rad) and,
    with a throttle, ``eta`` (1).  Objective ``J = -W(tf)/W0`` (``"max-final-weight"``,
    minimum fuel, the seed's problem) or ``J = Q(tf)/Q_SCALE`` (``"min-heat-load"``: the
    smallest heat load that reaches the target within the alpha box, the frontier of the
    payload-heat trade).  The heat-load limit is ``Q(tf) <= C_Q``; the dynamic-pressure,
    heating-rate and load-factor limits and the decks' Mach range are path constraints
    (:mod:`sstopt.ascent.limits`).
    """
    eom = case.eom
    m = case.mission
    W0 = case.vehicle.W0_lb
    Ef = case.Ef_ft
    x0 = case.initial_state

    final_eq: dict[int, float] = {IE: Ef, IH: m.hf_ft}
    if m.gammaf_deg is not None:
        final_eq[IGAMMA] = math.radians(m.gammaf_deg)
    final_upper: dict[int, float] = {}
    if case.C_Q is not None:
        final_upper[IQ] = case.C_Q

    x_lower, x_upper = state_box(case)

    names = VEHICLE_PARAMETERS
    values = tuple(float(get_dotted(case, n)) for n in names)
    u_names, u_lower, u_upper, u_scale = limits.controls(case)
    n_u = len(u_names)

    def dynamics(x, u, p):
        eom_p = with_parameters(case, names, [p[i] for i in range(len(names))]).eom
        return eom_p.rhs(x, *limits.split_controls(u, n_u))

    if m.objective == "min-heat-load":
        def objective(xf, tf):
            return xf[IQ] / Q_SCALE
    else:
        def objective(xf, tf):
            return -xf[IW] / W0

    pl = limits.path_limits(case)
    path = pl.function(eom, n_u) if len(pl) else None

    tf_upper = final_time_bound(case)
    return OptimalControlProblem(
        name=f"ascent[{case.name}]",
        state_names=STATE_NAMES,
        control_names=u_names,
        dynamics=dynamics,
        objective=objective,
        x0=x0,
        final_equalities=final_eq,
        final_upper=final_upper,
        x_lower=x_lower,
        x_upper=x_upper,
        u_lower=u_lower,
        u_upper=u_upper,
        x_scale=[reference_energy_ft(case), case.atmosphere.h_ref_ft, 1.0, W0, Q_SCALE],
        u_scale=u_scale,
        tf_lower=1.0,
        tf_upper=tf_upper,
        tf_guess=min(250.0, tf_upper),
        path=path,
        path_lower=pl.lower,
        path_upper=pl.upper,
        path_scale=pl.scale,
        path_names=pl.names,
        path_check_lower=pl.check_lower if len(pl) else None,
        path_check_upper=pl.check_upper if len(pl) else None,
        parameter_names=names,
        parameter_values=values,
        structure_key=_structure_key(case),
        numeric_dynamics=lambda x, u: eom.rhs(x, *limits.split_controls(u, n_u)),
        initial_guess=lambda: energy_state_guess(case),
        meta={"case": case, "objective": m.objective},
        tf_upper_is_safeguard=m.tf_max_s is None,
        stop_state="Q",
        costate_scales=hooks.seed_costate_scales(case),
        terminal_outputs=lambda xf: hooks.terminal_speed(case, xf),
        integrals={"range_ft": lambda x, u: hooks.range_rate(case, x, u)},
        derived_outputs=lambda sol: hooks.derived_outputs(case, sol),
        summary=lambda sol: hooks.summary(case, sol),
        recipe=(ascent_problem, (case,)),
        check_reachable=lambda: check_reachable(case),
        basin_states=("Q",),
        failure_hint=_failure_hint(case),
        diagnose=_diagnosis(case),
    )


#: The frontier's cold start screens every start before refining the best
#: (``DirectOptions.screen_all``).  Its coarse screens land on distinct local solutions,
#: the first of which can lie far from the optimum (a final time several times the
#: optimum's), and refining that one takes more refinements and IPOPT iterations than
#: refining the best screen; both end on the same optimum, so the choice changes only the
#: time (benchmarks/bench_frontier.py times the frontier as ``sstopt reproduce`` solves it).
FRONTIER_SCREEN_ALL = True


def frontier_case(case: Case) -> Case:
    """The minimum-heat-load ascent of ``case`` (no heat-load limit)."""
    case = replace_dotted(case, "mission.objective", "min-heat-load")
    return replace_dotted(case, "mission.heat_load_max_BTU_ft2", None)


def _heat_limit(case: Case) -> float | None:
    """The heat-load limit a solve of ``case`` may fail on (BTU/ft^2) for the failure hint and
    the diagnosis; None without a limit, and for the minimum-heat-load objective (the
    problem both would point the user to)."""
    if case.mission.objective == "min-heat-load":
        return None
    return case.mission.heat_load_max_BTU_ft2


#: A fixed final flight-path angle at least this steep (deg) gets its own sentence in the
#: failure hint: the answers found at 89 deg turn with lift at 36,000-40,000 psf (the
#: baseline's peak is 9,040 psf), and their refinement does not converge.
STEEP_GAMMAF_DEG = 45.0


def _failure_hint(case: Case) -> str:
    """What a failed solve may mean besides IPOPT's own trouble (``failure_hint``).

    The mission may be beyond the vehicle.  A heat-load limit below the least this vehicle
    can fly has no trajectory, but IPOPT rarely proves it: it runs to its iteration limit
    on every screen.
    """
    hint = ("The mission may be beyond this vehicle: loosen its limits (heat load, dynamic "
            "pressure, final time) or strengthen the engine.")
    g = case.mission.gammaf_deg
    if g is not None and abs(g) >= STEEP_GAMMAF_DEG:
        hint = (f"A final flight-path angle of {g:g} deg makes the flight turn hard at its "
                f"end, with lift at a high dynamic pressure: a trajectory the mesh resolves "
                f"slowly, if at all; a shallower mission.gammaf_deg or a dynamic-pressure "
                f"limit (mission.q_max_psf) may make it tractable. {hint}")
    lim = _heat_limit(case)
    if lim is None:
        return hint
    return (f"{hint} The heat-load limit of {lim:.4g} BTU/ft^2 may also be below the least "
            f"this vehicle can fly: `sstopt solve --objective min-heat-load` (same case, no "
            f"limit) finds that least heat load.")


def _diagnosis(case: Case):
    """The ``diagnose`` hook of a heat-limited ascent: the least heat load, against the limit.

    When a solve with a heat-load limit ends unconverged, its minimum-heat-load problem
    (:func:`frontier_case`; the solver's diagnosis screens every start first) says
    whether the limit is below the least heat load the vehicle can fly (a short solve
    beside the failed one, whose answer names the number to change).  That optimum is
    local, so the answer stays
    not_converged (no proof); the number says what to change.
    """
    lim = _heat_limit(case)
    if lim is None:
        return None

    def diagnose(solve) -> str:
        sol = solve(ascent_problem(frontier_case(case)))
        if not sol.success:
            return (f"The minimum-heat-load problem of the same case did not solve either "
                    f"({sol.status}), so whether the heat-load limit of {lim:.4g} BTU/ft^2 "
                    f"can be met is not known.")
        q = float(sol.summary()["heat_load_BTU_ft2"])
        if q > lim:
            return (f"The heat-load limit of {lim:.4g} BTU/ft^2 is below the least heat load "
                    f"found for this vehicle, {q:.4g} BTU/ft^2 (the certified optimum of "
                    f"--objective min-heat-load, a local optimum): raise the limit to at "
                    f"least that, or change the vehicle.")
        return (f"The heat-load limit of {lim:.4g} BTU/ft^2 can be met: the least heat load "
                f"found for this vehicle is {q:.4g} BTU/ft^2; start from that "
                f"minimum-heat-load solution, or walk the limit down from the unconstrained "
                f"optimum (sstopt.studies.walk).")

    return diagnose


def _structure_key(case: Case):
    """Everything that shapes the NLP except bounds and the symbolic vehicle parameters."""
    blank = with_parameters(case, VEHICLE_PARAMETERS, [0.0] * len(VEHICLE_PARAMETERS))
    m = case.mission
    flags = tuple(getattr(m, f) is not None for f in (
        "heat_load_max_BTU_ft2", "q_max_psf", "heat_rate_max_BTU_ft2_s", "load_factor_max_g"))
    return ("ascent", m.objective, blank.vehicle, blank.atmosphere, blank.planet, blank.heating,
            flags)


