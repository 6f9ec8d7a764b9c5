"""The minimum-fuel SSTO ascent (docs/model.md section 7) as a generic optimal-control problem."""

from __future__ import annotations

import math

import numpy as np

from ..config.case import Case, get_dotted, replace_dotted
from ..config.loader import case_with
from ..models.eom import STATE_NAMES
from . import ascent_hooks as hooks
from . import ascent_limits as limits
from .ascent_hooks import reference_energy_ft
from .ocp import InitialGuess, OptimalControlProblem, ProblemInfeasible
from .reachability import check_target_reachable

#: Index of each state in ``x = [E, h, gamma, W, Q]``.
IE, IH, IGAMMA, IW, IQ = range(5)

#: Altitude bound used when ``mission.h_min_ft`` is absent, ft below ``h0``.  It is a
#: safeguard for the NLP (keeps ``E - h`` away from the thin-air and negative-speed
#: regions during iterations), far below the optimum's dive (about 18,000 ft) and
#: below the poor local solutions' dives (35,000 ft); a solution touching it is
#: reported as such by the solution checks.
DEFAULT_DIVE_LIMIT_FT = 120_000.0

#: Relative back-off of the dynamic-pressure limit (and of every upper path limit) in the
#: transcription: see :data:`sstopt.problem.ascent_limits.PATH_LIMIT_BACKOFF`.
Q_LIMIT_BACKOFF = limits.PATH_LIMIT_BACKOFF

#: Scale of the non-dimensional heat load ``Q`` for the NLP (the seed's optimum has Q = 142).
Q_SCALE = 100.0

#: Final-time upper bound when the mission sets none (``mission.tf_max_s``), s.  A
#: safeguard for the NLP, not a limit: every optimum found lasts under 400 s, and an
#: answer that runs into it is rejected (``tf_upper_is_safeguard``).
SAFEGUARD_TF = 3000.0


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
    (:mod:`sstopt.problem.ascent_limits`).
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
#: (``DirectOptions.screen_all``).  Its coarse screens land on distinct local
#: solutions (baseline: heat-load objectives 0.631, 0.416 and 0.490 on 8, 8 and 12
#: intervals), and refining the first (the 12-interval one, tf 306 s against the
#: optimum's 65 s) takes four refinements, 305 IPOPT iterations on 32 to 71
#: intervals; refining the best screen takes two, 46 iterations on 18 and 25
#: intervals.  Measured on the four configurations' frontiers (CPU s, medians of 3,
#: loaded 2-core machine; refine-the-first against screen-all): baseline 2.42 / 0.71,
#: high L/D 0.30 / 0.44, high T/W 0.28 / 1.08, low SFC 0.31 / 0.52, in all 3.31 / 2.75;
#: the same optima (W(tf)/W0 within 6.4e-9, heat load within 2e-9).  The study
#: (``sstopt reproduce``) solves the baseline's frontier only.
FRONTIER_SCREEN_ALL = True


def frontier_case(case: Case) -> Case:
    """The minimum-heat-load ascent of ``case`` (no heat-load limit)."""
    return case_with(case, {"mission.objective": "min-heat-load",
                            "mission.heat_load_max_BTU_ft2": None})


def _heat_limit(case: Case) -> float | None:
    """The heat-load limit a solve of ``case`` may fail on (BTU/ft^2) for the failure hint and
    the diagnosis; None without a limit, and for the minimum-heat-load objective (the
    problem both would point the user to)."""
    if case.mission.objective == "min-heat-load":
        return None
    return case.mission.heat_load_max_BTU_ft2


def _failure_hint(case: Case) -> str | None:
    """What an unconverged solve may mean besides IPOPT's own trouble (``failure_hint``).

    A heat-load limit below the least this vehicle can fly has no trajectory, but IPOPT
    rarely proves it: it runs to its iteration limit (the baseline at 1.36e5 BTU/ft^2,
    whose least heat load is 1.55e5: 1000 iterations on each of three screens).
    """
    lim = _heat_limit(case)
    if lim is None:
        return None
    return (f"The heat-load limit of {lim:.4g} BTU/ft^2 may also be below the least this "
            f"vehicle can fly: `sstopt solve --objective min-heat-load` (same case, no "
            f"limit) finds that least heat load.")


def _diagnosis(case: Case):
    """The ``diagnose`` hook of a heat-limited ascent: the least heat load, against the limit.

    When a solve with a heat-load limit ends unconverged, its minimum-heat-load problem
    (:func:`frontier_case`, every screening start first, :data:`FRONTIER_SCREEN_ALL`) says
    whether the limit is below the least heat load the vehicle can fly: measured on the
    baseline at 1.36e5 BTU/ft^2, 0.5 s more after the 4 s of the failed solve, for "the
    least heat load found is 1.551e5".  That optimum is local, so the answer stays
    not_converged (no proof); the number says what to change.
    """
    lim = _heat_limit(case)
    if lim is None:
        return None

    def diagnose(solve) -> str:
        sol = solve(ascent_problem(frontier_case(case)), screen_all=FRONTIER_SCREEN_ALL)
        if not sol.success:
            return (f"The minimum-heat-load problem of the same case did not solve either "
                    f"({sol.status}).")
        q = float(sol.summary()["heat_load_BTU_ft2"])
        if q > lim:
            return (f"Solved here: the least heat load found for this vehicle (the certified "
                    f"optimum of --objective min-heat-load) is {q:.4g} BTU/ft^2, above the "
                    f"limit: raise the limit to at least that, or change the vehicle.")
        return (f"Solved here: the least heat load found for this vehicle is {q:.4g} "
                f"BTU/ft^2, below the limit, so the limit can be met: start from that "
                f"minimum-heat-load solution, or walk the limit down from the unconstrained "
                f"optimum (sstopt.studies.walk).")

    return diagnose


def state_box(case: Case) -> tuple[list[float], list[float]]:
    """Lower and upper bounds of ``[E, h, gamma, W, Q]`` in the transcription (ft, rad, lb)."""
    m = case.mission
    W0 = case.vehicle.W0_lb
    h_lo = m.h_min_ft if m.h_min_ft is not None else m.h0_ft - DEFAULT_DIVE_LIMIT_FT
    h_lo, h_hi = limits.altitude_bounds(case, h_lo, max(case.Ef_ft, 1.5 * m.hf_ft))
    x_lower = [0.5 * case.E0_ft, h_lo, -0.5 * math.pi, 0.02 * W0, 0.0]
    x_upper = [1.02 * case.Ef_ft, h_hi, 0.5 * math.pi, W0, math.inf]
    return x_lower, x_upper


def final_time_bound(case: Case) -> float:
    """Upper bound of the final time, s: ``mission.tf_max_s`` or the safeguard ``SAFEGUARD_TF``."""
    m = case.mission
    return m.tf_max_s if m.tf_max_s is not None else SAFEGUARD_TF


def check_reachable(case: Case) -> None:
    """Raise :class:`ProblemInfeasible` with a proof when the mission cannot be flown.

    Two proofs, from the one model definition and the problem's own bounds:
    the vehicle cannot gain energy at the initial condition
    (:func:`check_can_accelerate`), or the target Mach number lies beyond a
    Mach number above which thrust cannot exceed drag at any altitude and
    angle of attack (:func:`~sstopt.problem.reachability.check_target_reachable`).
    """
    check_can_accelerate(case)
    lo, hi = state_box(case)
    check_target_reachable(case, h_lo=lo[IH], h_hi=hi[IH], E_hi=hi[IE], W_lo=lo[IW],
                           tf_max=final_time_bound(case))


def _structure_key(case: Case):
    """Everything that shapes the NLP except bounds and the symbolic vehicle parameters."""
    blank = with_parameters(case, VEHICLE_PARAMETERS, [0.0] * len(VEHICLE_PARAMETERS))
    m = case.mission
    flags = tuple(getattr(m, f) is not None for f in (
        "heat_load_max_BTU_ft2", "q_max_psf", "heat_rate_max_BTU_ft2_s", "load_factor_max_g"))
    return ("ascent", m.objective, blank.vehicle, blank.atmosphere, blank.planet, blank.heating,
            flags)


def _quasi_steady_alpha(eom, E, h, W, alpha_lo, alpha_hi, iterations: int = 40):
    """Angle of attack for level quasi-steady flight (``dgamma/dt = 0`` at ``gamma = 0``).

    Vectorised bisection on ``L + T sin(alpha) = W (1 - V^2/(g R) - 2 omega V / g)``;
    returns NaN where no alpha in the bounds balances the weight.  Only the lift
    depends on alpha (full throttle): the flight state is evaluated once and each
    step evaluates the aerodynamic forces alone (the same sums as
    :meth:`~sstopt.models.eom.EnergyStateEOM.evaluate`, so the same answer, at a
    seventh of the cost).  Only the points whose bounds bracket the balance are
    bisected (a tenth of the energy-state grid: the same values, elementwise, at a
    quarter of the cost of bisecting every point).
    """
    g = eom.planet.g_fps2
    V = eom.speed(E, h)
    need = W * (1.0 - V**2 / (g * (eom.planet.R_e_ft + h)) - 2.0 * eom.planet.omega_rad_s * V / g)
    lo = np.full(np.shape(E), alpha_lo)
    hi = np.full(np.shape(E), alpha_hi)
    fs = eom.evaluate([E, h, 0.0 * E, W, 0.0 * E], lo)
    eps = eom.vehicle.propulsion.thrust_axis_rad

    def excess(a, q, mach, T, need):
        return eom.vehicle.aero.forces(q, a, mach)[0] + T * np.sin(a + eps) - need

    f_lo = excess(lo, fs.q, fs.mach, fs.T, need)
    f_hi = excess(hi, fs.q, fs.mach, fs.T, need)
    ok = (f_lo <= 0.0) & (f_hi >= 0.0)
    shape = ok.shape
    q, mach, T, need_ok = (np.broadcast_to(v, shape)[ok] for v in (fs.q, fs.mach, fs.T, need))
    lo, hi = np.broadcast_to(lo, shape)[ok], np.broadcast_to(hi, shape)[ok]
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        f_mid = excess(mid, q, mach, T, need_ok)
        up = f_mid < 0.0
        lo = np.where(up, mid, lo)
        hi = np.where(up, hi, mid)
    out = np.full(shape, np.nan)
    out[ok] = 0.5 * (lo + hi)
    return out


def energy_state_guess(case: Case, n_energy: int = 80, heat_weight: float | None = None,
                       tf_max: float | None = None) -> InitialGuess:
    """A cold-start guess from the energy-state approximation (seed eq. 3.4).

    For each energy height ``E`` between ``E0`` and ``Ef`` the altitude is
    chosen that minimises the fuel spent per unit energy gained,
    ``dWf/dE = Wf W / (V (T cos alpha - D))``, in quasi-steady level flight
    (``alpha`` balancing weight less centrifugal relief).  With a heat-load
    limit the heat per unit energy is added with a weight found by bisection
    so that the path's total heat load meets the limit.  Time, weight, heat
    load and flight-path angle then follow by quadrature along the path, and
    the path is blended into the fixed initial and final altitudes.  No
    stored solution is used.

    Parameters
    ----------
    case : Case
        The case.
    n_energy : int
        Number of energy levels.
    heat_weight : float, optional
        Weight of the heat load (lb of fuel per unit of Q); found automatically
        for a heat-limited case when None.
    tf_max : float, optional
        Not used by the construction; the guess is rescaled in time to this
        duration when it would be longer.
    """
    m = case.mission
    eom = case.eom
    W0 = case.vehicle.W0_lb
    check_reachable(case)
    grid = _energy_grid(case, n_energy)
    if (heat_weight is None and case.C_Q is not None
            and _energy_path(case, n_energy, 0.0, grid=grid)[4][-1] > case.C_Q):
        # Heat weight (lb of fuel per unit Q) that brings the path's heat load to
        # the limit: bracket geometrically, then bisect in log space.
        lo, hi = 0.0, 100.0
        for _ in range(20):
            if _energy_path(case, n_energy, hi, grid=grid)[4][-1] <= case.C_Q:
                break
            lo, hi = hi, hi * 4.0
        for _ in range(12):
            mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
            if _energy_path(case, n_energy, mid, grid=grid)[4][-1] > case.C_Q:
                lo = mid
            else:
                hi = mid
        heat_weight = hi
    t, E, h, W, Q, alpha = _energy_path(case, n_energy, heat_weight or 0.0, grid=grid)
    # Blend into the boundary altitudes over the first and last 10 % of the path.
    s = (E - E[0]) / (E[-1] - E[0])
    w_start = np.clip(1.0 - s / 0.1, 0.0, 1.0) ** 2
    w_end = np.clip((s - 0.9) / 0.1, 0.0, 1.0) ** 2
    h = (1 - w_start - w_end) * h + w_start * m.h0_ft + w_end * m.hf_ft
    h = np.minimum(h, E - 0.5 * (case.V0_fps**2) / case.planet.g_fps2 * 0.5)
    V = eom.speed(E, h)
    gamma = np.arcsin(np.clip(np.gradient(h, t) / V, -0.5, 0.5))
    gamma[0] = math.radians(m.gamma0_deg)
    if tf_max is not None and t[-1] > tf_max:
        t = t * (tf_max / t[-1])
    _, (lo, *_), (hi, *_), _ = limits.controls(case)
    alpha = np.clip(np.where(np.isnan(alpha), 0.0, alpha), lo, hi)   # (nan_to_num: 5 ms np.finfo)
    W = np.minimum(W, W0)
    u = alpha[None, :]
    if case.vehicle.propulsion.throttle_min is not None:   # full throttle, as the seed flies
        u = np.vstack([u, np.ones_like(alpha)])
    return InitialGuess(t=t, x=np.vstack([E, h, gamma, W, Q]), u=u)


def check_can_accelerate(case: Case, n_h: int = 200, n_alpha: int = 61) -> float:
    """Largest ``T cos(alpha + eps) - D`` (lb) at the initial energy over altitude and alpha.

    ``dE/dt = V (T cos(alpha + eps) - D) / W``: if thrust minus drag is
    negative at every altitude below the initial energy height and every
    allowed angle of attack, the energy can never rise above ``E0`` and the
    mission is unreachable.  Checked on a grid of ``n_h`` altitudes (from the
    altitude floor, or 60,000 ft below ``h0``, up to where the speed falls to
    a tenth of ``V0``) and ``n_alpha`` angles.

    Raises
    ------
    ProblemInfeasible
        When the margin is not positive anywhere on the grid.
    """
    m = case.mission
    eom = case.eom
    so = case.solver
    E0 = case.E0_ft
    h_lo = m.h_min_ft if m.h_min_ft is not None else m.h0_ft - 60_000.0
    h_hi = E0 - (0.1 * case.V0_fps) ** 2 / (2.0 * case.planet.g_fps2)
    h_lo, h_hi = limits.altitude_bounds(case, h_lo, h_hi)
    _, (a_lo, *_), (a_hi, *_), _ = limits.controls(case)
    H, A = np.meshgrid(np.linspace(h_lo, h_hi, n_h), np.linspace(a_lo, a_hi, n_alpha))
    # only the drag depends on alpha (full throttle): the flight state once per altitude,
    # the forces on the grid (the same sums as EnergyStateEOM.evaluate)
    h = H[:1]
    fs = eom.evaluate([np.full_like(h, E0), h, 0 * h, np.full_like(h, case.vehicle.W0_lb),
                       0 * h], A[:1])
    drag = eom.vehicle.aero.forces(fs.q, A, fs.mach)[1]
    margin = fs.T * np.cos(A + eom.vehicle.propulsion.thrust_axis_rad) - drag
    best = float(np.max(margin))
    if not best > 0.0:
        raise ProblemInfeasible(
            f"the vehicle cannot gain energy at the initial condition: thrust minus drag is at "
            f"most {best:.4g} lb over altitudes {h_lo:.0f} to {h_hi:.0f} ft and angles of attack "
            f"{so.alpha_min_deg:g} to {so.alpha_max_deg:g} deg, so Mach {m.machf:g} is out of "
            f"reach; strengthen the engine (C1) or reduce drag (CD0, S)")
    return best


def _energy_grid(case: Case, n_energy: int, n_h: int = 200):
    """The quasi-steady flight states over the energy grid and ``n_h`` altitudes per level.

    Independent of the heat weight, so that the bisection on it in
    :func:`energy_state_guess` evaluates the model once.  The weight used for
    the quasi-steady balance falls linearly with energy from ``W0`` to 60 % of
    it (the order of every configuration's final weight).
    """
    m = case.mission
    eom = case.eom
    W0 = case.vehicle.W0_lb
    E = np.linspace(case.E0_ft, case.Ef_ft, n_energy)
    _, (lo, *_), (hi, *_), _ = limits.controls(case)
    h_lo = m.h_min_ft if m.h_min_ft is not None else m.h0_ft - 60_000.0
    h_lo, h_hi = limits.altitude_bounds(case, h_lo, math.inf)
    h_top = np.minimum(E - (0.8 * case.V0_fps) ** 2 / (2.0 * case.planet.g_fps2), h_hi)
    frac = np.linspace(0.0, 1.0, n_h)
    H = h_lo + np.maximum(h_top - h_lo, 1.0)[:, None] * frac[None, :]
    EE = np.broadcast_to(E[:, None], H.shape)
    WW = np.broadcast_to((W0 * (1.0 - 0.4 * (E - E[0]) / (E[-1] - E[0])))[:, None], H.shape)
    a = _quasi_steady_alpha(eom, EE, H, WW, lo, hi)
    a0 = np.where(np.isnan(a), 0.0, a)        # finite or NaN (no np.finfo set-up)
    fs = eom.evaluate([EE, H, 0 * EE, WW, 0 * EE], a0)
    Edot = fs.V * (fs.T * np.cos(a0 + eom.vehicle.propulsion.thrust_axis_rad) - fs.D) / WW
    ok = np.isfinite(a) & (Edot > 0.0)
    if m.q_max_psf is not None:
        ok &= fs.q <= m.q_max_psf
    return E, H, a, fs, Edot, ok


def _energy_path(case: Case, n_energy: int, heat_weight: float, n_h: int = 200, grid=None):
    """The minimum-``dWf/dE`` (+ weighted heat) altitude schedule over the energy grid.

    ``grid`` is :func:`_energy_grid`'s answer (computed when None); the actual
    weight history follows by quadrature along the path.
    """
    W0 = case.vehicle.W0_lb
    E, H, a, fs, Edot, ok = grid if grid is not None else _energy_grid(case, n_energy, n_h)
    cost = np.where(ok, (fs.Wf + heat_weight * fs.heat_rate) / np.where(ok, Edot, 1.0), np.inf)
    j = np.argmin(cost, axis=1)
    none = ~np.isfinite(cost[np.arange(n_energy), j])
    if np.any(none):          # nothing climbs there: take the largest energy rate
        j = np.where(none, np.argmax(np.where(np.isfinite(a), Edot, -np.inf), axis=1), j)
    rows = np.arange(n_energy)
    h = H[rows, j]
    edot = np.maximum(Edot[rows, j], 1e-3 * (E[-1] - E[0]))
    dt_dE = 1.0 / edot
    t = np.concatenate([[0.0], np.cumsum(0.5 * (dt_dE[1:] + dt_dE[:-1]) * np.diff(E))])
    dtv = np.diff(t)
    wf = fs.Wf[rows, j]
    qr = fs.heat_rate[rows, j]
    W = W0 - np.concatenate([[0.0], np.cumsum(0.5 * (wf[1:] + wf[:-1]) * dtv)])
    Q = np.concatenate([[0.0], np.cumsum(0.5 * (qr[1:] + qr[:-1]) * dtv)])
    return t, E, h, np.maximum(W, 0.05 * W0), Q, a[rows, j]
