"""The minimum-fuel SSTO ascent (MODEL.md section 6) as a generic optimal-control problem."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..config.case import Case
from ..models.eom import STATE_NAMES
from .ocp import InitialGuess, OptimalControlProblem

#: Index of each state in ``x = [E, h, gamma, W, Q]``.
IE, IH, IGAMMA, IW, IQ = range(5)

#: Altitude bound used when ``mission.h_min_ft`` is absent, ft below ``h0``.  It is a
#: safeguard for the NLP (keeps ``E - h`` away from the thin-air and negative-speed
#: regions during iterations), far below the optimum's dive (about 18,000 ft) and
#: below the poor local solutions' dives (35,000 ft); a solution touching it is
#: reported as such by the solution checks.
DEFAULT_DIVE_LIMIT_FT = 120_000.0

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


def _get(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def _replace(obj, parts: list[str], value):
    if len(parts) == 1:
        return dataclasses.replace(obj, **{parts[0]: value})
    child = getattr(obj, parts[0])
    return dataclasses.replace(obj, **{parts[0]: _replace(child, parts[1:], value)})


def with_parameters(case: Case, names, values) -> Case:
    """Return ``case`` with the dotted fields ``names`` set to ``values`` (numbers or symbols)."""
    for name, value in zip(names, values, strict=True):
        case = _replace(case, name.split("."), value)
    return case


def ascent_problem(case: Case) -> OptimalControlProblem:
    """Build the ascent OCP of ``case``: maximise ``W(tf)`` from (M0, h0) to (Mf, hf).

    States ``[E (ft), h (ft), gamma (rad), W (lb), Q (1)]``, control ``alpha`` (rad),
    objective ``J = -W(tf)/W0``.  The heat-load limit is ``Q(tf) <= C_Q``; the
    dynamic-pressure limit is a path constraint ``q <= q_max``.
    """
    eom = case.eom
    m = case.mission
    so = case.solver
    W0 = case.vehicle.W0_lb
    E0, Ef = case.E0_ft, case.Ef_ft
    x0 = case.initial_state

    final_eq: dict[int, float] = {IE: Ef, IH: m.hf_ft}
    if m.gammaf_deg is not None:
        final_eq[IGAMMA] = math.radians(m.gammaf_deg)
    final_upper: dict[int, float] = {}
    if case.C_Q is not None:
        final_upper[IQ] = case.C_Q

    h_lo = m.h_min_ft if m.h_min_ft is not None else m.h0_ft - DEFAULT_DIVE_LIMIT_FT
    x_lower = [0.5 * E0, h_lo, -0.5 * math.pi, 0.02 * W0, 0.0]
    x_upper = [1.02 * Ef, max(Ef, 1.5 * m.hf_ft), 0.5 * math.pi, W0, math.inf]

    names = VEHICLE_PARAMETERS
    values = tuple(float(_get(case, n)) for n in names)

    def dynamics(x, u, p):
        return with_parameters(case, names, [p[i] for i in range(len(names))]).eom.rhs(x, u[0])

    def objective(xf, tf):
        return -xf[IW] / W0

    path = None
    path_upper: list[float] = []
    path_scale: list[float] = []
    path_names: tuple[str, ...] = ()
    if m.q_max_psf is not None:
        def path(x, u, p):
            return eom.evaluate(x, u[0]).q

        path_upper = [m.q_max_psf]
        path_scale = [m.q_max_psf]
        path_names = ("q_psf",)

    tf_upper = m.tf_max_s if m.tf_max_s is not None else 3000.0
    return OptimalControlProblem(
        name=f"ascent[{case.name}]",
        state_names=STATE_NAMES,
        control_names=("alpha",),
        dynamics=dynamics,
        objective=objective,
        x0=x0,
        final_equalities=final_eq,
        final_upper=final_upper,
        x_lower=x_lower,
        x_upper=x_upper,
        u_lower=[math.radians(so.alpha_min_deg)],
        u_upper=[math.radians(so.alpha_max_deg)],
        x_scale=[reference_energy_ft(case), case.atmosphere.h_ref_ft, 1.0, W0, Q_SCALE],
        u_scale=[0.1],
        tf_lower=1.0,
        tf_upper=tf_upper,
        tf_guess=min(250.0, tf_upper),
        path=path,
        path_upper=path_upper,
        path_scale=path_scale,
        path_names=path_names,
        parameter_names=names,
        parameter_values=values,
        structure_key=_structure_key(case),
        initial_guess=lambda: energy_state_guess(case),
        meta={"case": case},
    )


def reference_energy_ft(case: Case) -> float:
    """The seed's ``E_ref = h_ref + V_ref^2/(2 g)`` (6.3612e6 ft), the scale of ``E``."""
    return case.eom.energy_height(case.atmosphere.h_ref_ft, case.heating.V_ref_fps)


def _structure_key(case: Case):
    """Everything that shapes the NLP except bounds and the symbolic vehicle parameters."""
    blank = with_parameters(case, VEHICLE_PARAMETERS, [0.0] * len(VEHICLE_PARAMETERS))
    m = case.mission
    flags = tuple(getattr(m, f) is not None for f in ("heat_load_max_BTU_ft2", "q_max_psf"))
    return ("ascent", blank.vehicle, blank.atmosphere, blank.planet, blank.heating, flags)


def energy_state_guess(case: Case, tf: float = 250.0, n: int = 101) -> InitialGuess:
    """A generic cold-start guess: energy rising linearly, a shallow dive, then the climb.

    No stored solution is used.  ``E`` grows linearly from ``E0`` to ``Ef``;
    the altitude follows a smooth path that dips below ``h0`` early (the
    shape every minimum-fuel ascent of this class shares: trade height for
    dynamic pressure) and climbs to ``hf``; ``gamma`` is consistent with
    ``dh/dt``; ``W`` falls linearly to 60 %; ``Q`` follows the heating rate.
    """
    m = case.mission
    eom = case.eom
    tau = np.linspace(0.0, 1.0, n)
    t = tf * tau
    E = case.E0_ft + (case.Ef_ft - case.E0_ft) * tau
    h = m.h0_ft + (m.hf_ft - m.h0_ft) * tau**2 - 0.1 * (m.hf_ft - m.h0_ft) * np.sin(np.pi * tau)
    V = eom.speed(E, np.minimum(h, E - 1.0))
    dh = np.gradient(h, t)
    gamma = np.arcsin(np.clip(dh / V, -0.9, 0.9))
    W = case.vehicle.W0_lb * (1.0 - 0.4 * tau)
    sigma = case.atmosphere.density_ratio(h)
    qdot = case.heating.rate(sigma, V)
    Q = np.concatenate([[0.0], np.cumsum(0.5 * (qdot[1:] + qdot[:-1]) * np.diff(t))])
    alpha = np.full(n, math.radians(1.0))
    return InitialGuess(t=t, x=np.vstack([E, h, gamma, W, Q]), u=alpha[None, :])
