"""What a to-orbit solution reports: phases, switch, orbit, mass and payload, velocity budget.

Everything is computed from the solution's phases with the one model definition
(:mod:`sstopt.models`): the flight state of each phase from its equations of motion
(:func:`~sstopt.orbit.mission.phase_eom`), the orbit from the two-body formulas of
:mod:`sstopt.models.orbit`, and the orbit check from an independent re-simulation of the
whole chain of phases (:func:`resimulate_chain`: scipy's DOP853 from the fixed initial
state, each phase from the previous one's re-simulated end state, under the solution's
controls).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..ascent import limits
from ..ascent.limits import IE, IGAMMA, IH, IQ, IW
from ..io import json_safe
from ..models.eom import FlightState
from ..models.orbit import osculating_orbit
from .plan import PHASE_AIR, PHASE_COAST, phase_eom

if TYPE_CHECKING:
    from ..config.case import Case

#: Tolerances of the chained re-simulation (relative; absolute in the states' scales).
RESIM_RTOL = 1e-10
RESIM_ATOL = 1e-9


def _is_rocket(name: str) -> bool:
    return name != PHASE_AIR


def _controls(ph) -> tuple[Any, Any]:
    n_u = ph.u.shape[0]
    return limits.split_controls(ph.u, n_u)


def flight_state(case: Case, name: str, ph):
    """The :class:`~sstopt.models.eom.FlightState` (arrays) along phase ``name``'s points."""
    alpha, eta = _controls(ph)
    if name == PHASE_COAST:          # the engine is off
        eta = 0.0 * alpha
    return phase_eom(case, _is_rocket(name)).evaluate(list(ph.x), alpha, eta)


def derived_outputs(case: Case, sol) -> dict[str, Any]:
    """``{"flight": FlightState over every phase end to end, "range_ft": ground range (ft),
    "phase_starts_s": each phase's start}``, in the order of the solution's ``t``."""
    flights = [flight_state(case, n, ph) for n, ph in sol.phases.items()]
    sizes = [ph.t.size for ph in sol.phases.values()]
    fields = {}
    for f in FlightState._fields:
        if f == "rates":
            continue
        fields[f] = np.concatenate([np.broadcast_to(np.asarray(getattr(fl, f), float), (n,))
                                    for fl, n in zip(flights, sizes, strict=True)])
    fields["rates"] = tuple(
        np.concatenate([np.broadcast_to(np.asarray(fl.rates[i], float), (n,))
                        for fl, n in zip(flights, sizes, strict=True)]) for i in range(5))
    return {"flight": FlightState(**fields), "range_ft": sol.integral("range_ft"),
            "phase_starts_s": [float(ph.t[0]) for ph in sol.phases.values()]}


def _state_record(case: Case, x) -> dict[str, float]:
    V = float(case.eom.speed(x[IE], x[IH]))
    return {"h_ft": float(x[IH]), "V_fps": V,
            "mach": V / float(case.atmosphere.sound_speed(x[IH])),
            "gamma_deg": math.degrees(float(x[IGAMMA])), "W_lb": float(x[IW]),
            "Q": float(x[IQ])}


def phase_records(case: Case, sol) -> list[dict[str, Any]]:
    """Each phase's name, start and end times (s) and initial and final states (ft, ft/s
    Earth-relative, Mach, deg, lb)."""
    return [{"name": name, "t0_s": float(ph.t[0]), "tf_s": float(ph.t[-1]),
             "initial": _state_record(case, ph.x[:, 0]),
             "final": _state_record(case, ph.x[:, -1])}
            for name, ph in sol.phases.items()]


def switch_point(case: Case, sol) -> dict[str, float]:
    """``{mach, h_ft, t_s, W_lb, q_psf, gamma_deg}`` at the end of the air-breathing phase
    (at the start of the first rocket phase when it flies alone)."""
    if PHASE_AIR in sol.phases:
        ph, k = sol.phases[PHASE_AIR], -1
    else:
        ph, k = next(iter(sol.phases.values())), 0
    rec = _state_record(case, ph.x[:, k])
    fs = phase_eom(case, PHASE_AIR not in sol.phases).evaluate(
        list(ph.x[:, k:k + 1] if k == 0 else ph.x[:, -1:]), ph.u[0, k], 1.0)
    return {"mach": rec["mach"], "h_ft": rec["h_ft"], "t_s": float(ph.t[k]),
            "W_lb": rec["W_lb"], "q_psf": float(np.ravel(fs.q)[0]),
            "gamma_deg": rec["gamma_deg"]}


def orbit_record(case: Case, x) -> dict[str, float]:
    """The state ``x`` in the planet's inertial frame and its osculating orbit.

    The planar model flies due east in the equatorial plane: ``r_ft`` is the radius
    ``R_e + h``, ``v_inertial_fps`` the inertial speed (the Earth-relative velocity plus
    ``omega r`` eastward), ``gamma_inertial_deg`` the inertial flight-path angle
    ``atan2(v_r, v_h)``; with them the osculating two-body orbit's perigee and apogee
    altitudes (ft), inclination (deg) and eccentricity.
    """
    o = osculating_orbit(case.planet, float(x[IH]), float(case.eom.speed(x[IE], x[IH])),
                         float(x[IGAMMA]))
    return {"perigee_ft": float(o.perigee_ft), "apogee_ft": float(o.apogee_ft),
            "inclination_deg": float(o.inclination_deg), "eccentricity": float(o.eccentricity),
            "v_inertial_fps": float(o.v_inertial_fps),
            "gamma_inertial_deg": math.degrees(float(o.gamma_inertial_rad)),
            "r_ft": case.planet.R_e_ft + float(x[IH])}


def resimulate_chain(case: Case, sol) -> dict[str, np.ndarray]:
    """Each phase's re-simulated final state, integrating the whole chain of phases.

    scipy's ``solve_ivp`` (DOP853, :data:`RESIM_RTOL`) with the phase's own equations
    (numpy), from the first phase's fixed initial state, each phase from the previous phase's
    re-simulated end state, under the solution's control, interval by interval of the
    control's mesh (no step across a jump of the control).
    """
    from scipy.integrate import solve_ivp  # noqa: PLC0415  (0.1-0.3 s to import)

    first = next(iter(sol.phases.values()))
    x = np.asarray(first.problem.x0 if first.problem.x0 is not None else first.x[:, 0], float)
    out: dict[str, np.ndarray] = {}
    for name, ph in sol.phases.items():
        eom = phase_eom(case, _is_rocket(name))
        coast = name == PHASE_COAST
        local = ph.local()
        control = local.control
        n_u = ph.u.shape[0]
        scale = np.abs(np.asarray(ph.problem.x_scale, float))
        duration = float(ph.t[-1] - ph.t[0])
        starts = list(getattr(control, "starts", None) or [0.0])
        edges = [float(s) for s in starts if 0.0 <= s < duration] + [duration]
        if edges[0] > 0.0:
            edges.insert(0, 0.0)

        def rhs(t, y, control=control, eom=eom, coast=coast, n_u=n_u):
            alpha, eta = limits.split_controls(np.atleast_1d(control(t)), n_u)
            return eom.rhs(list(y), float(alpha), 0.0 if coast else float(eta))

        for a, b in zip(edges[:-1], edges[1:], strict=True):
            if b <= a:
                continue
            r = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=RESIM_RTOL,
                          atol=RESIM_ATOL * scale)
            if not r.success:
                raise RuntimeError(f"re-simulation of phase {name} failed: {r.message}")
            x = r.y[:, -1]
        out[name] = x.copy()
    return out


#: Gauss-Legendre points per control interval of the velocity budget's quadrature.
GAUSS_POINTS = 8


def _gauss_grid(ph) -> tuple[np.ndarray, np.ndarray]:
    """Times (s, the problem's clock) and weights of the Gauss-Legendre rule on every
    interval of phase ``ph``'s control mesh (no node on a jump of the control)."""
    t0, tf = float(ph.t[0]), float(ph.t[-1])
    if not tf > t0:
        return np.zeros(0), np.zeros(0)
    starts = [float(s) for s in (getattr(ph.local().control, "starts", None) or [0.0])]
    edges = np.array(sorted({*(s for s in starts if 0.0 <= s < tf - t0), tf - t0}))
    if edges[0] > 0.0:
        edges = np.concatenate([[0.0], edges])
    z, w = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    a, b = edges[:-1, None], edges[1:, None]
    t = (0.5 * (b - a) * z[None, :] + 0.5 * (a + b)).ravel() + t0
    return t, (0.5 * (b - a) * w[None, :]).ravel()


def delta_v_budget(case: Case, sol) -> dict[str, float]:
    """The rocket burns' velocity budget, ft/s (Earth-relative, along the flight path).

    Along the path ``dV/dt = g0 (T cos alpha - D) / W - g sin gamma [+ omega^2 R sin gamma]``
    with ``T = eta T_vac - p A_exit``, so the speed gained is::

        ideal - gravity_loss - drag_loss - steering_loss - back_pressure_loss + rotation

    ``ideal = g0 Isp_vac ln(W_switch / W_orbit)`` (the rocket equation; also the integral
    of ``g0 eta T_vac / W``, reported as ``ideal_integral``), ``gravity_loss = int g sin
    gamma dt``, ``drag_loss = int g0 D / W dt``, ``steering_loss = int g0 eta T_vac (1 -
    cos alpha) / W dt``, ``back_pressure_loss = int g0 p A_exit cos alpha / W dt``,
    ``rotation = int omega^2 R sin gamma dt`` (0 without the centrifugal terms); the
    integrals by Gauss-Legendre quadrature (:data:`GAUSS_POINTS` per interval of the
    control's mesh) on each burn's re-simulation (the coast is not a burn).  ``achieved``
    is the speed gained over the burns and ``balance`` the difference of the two sides
    (the re-simulation's and the quadrature's error).
    """
    pl, rk = case.planet, case.vehicle.rocket
    g0 = pl.g_fps2
    parts = dict.fromkeys(("ideal_integral", "gravity_loss", "drag_loss", "steering_loss",
                           "back_pressure_loss", "rotation"), 0.0)
    names = [n for n in sol.phases if _is_rocket(n)]
    achieved = 0.0
    for name in names:
        ph = sol.phases[name]
        if name == PHASE_COAST:
            continue
        achieved += float(case.eom.speed(ph.x[IE, -1], ph.x[IH, -1])
                          - case.eom.speed(ph.x[IE, 0], ph.x[IH, 0]))
        t, wq = _gauss_grid(ph)
        if t.size == 0:
            continue
        x = np.asarray(ph.resimulate(t_eval=t).y, float)
        u = np.asarray(ph.control.at_times(t), float)
        alpha, eta = u[0], u[1]
        fs = phase_eom(case, True).evaluate(list(x), alpha, eta)
        W, gamma = x[IW], x[IGAMMA]
        thrust_vac = eta * rk.thrust_vac_lb
        rates = {
            "ideal_integral": g0 * thrust_vac / W,
            "gravity_loss": fs.g * np.sin(gamma),
            "drag_loss": g0 * fs.D / W,
            "steering_loss": g0 * thrust_vac * (1.0 - np.cos(alpha)) / W,
            "back_pressure_loss": g0 * fs.p * rk.exit_area_ft2 * np.cos(alpha) / W,
            "rotation": (pl.omega_rad_s**2 * fs.R * np.sin(gamma) if pl.centrifugal
                         else 0.0 * t),
        }
        for k, r in rates.items():
            parts[k] += float(np.sum(wq * np.broadcast_to(r, t.shape)))
    W_sw = float(sol.phases[names[0]].x[IW, 0])
    W_orb = float(sol.phases[names[-1]].x[IW, -1])
    ideal = rk.exhaust_speed_fps(g0) * math.log(W_sw / W_orb)
    balance = (ideal - parts["gravity_loss"] - parts["drag_loss"] - parts["steering_loss"]
               - parts["back_pressure_loss"] + parts["rotation"] - achieved)
    return {"ideal": ideal, **parts, "achieved": achieved, "balance": balance}


def summary(case: Case, sol) -> dict[str, Any]:
    """The figures of ``sstopt solve --json`` for a to-orbit solution (docs/interface.md):
    the usual fields over the whole flight (``W_ratio`` and ``final`` at insertion,
    ``fuel_lb`` the air-breathing fuel and rocket propellant together, peaks over every
    phase) and :func:`orbit_summary`'s."""
    W0 = case.vehicle.W0_lb
    if not sol.phases:                 # nothing solved (an error before any NLP)
        return json_safe({"status": sol.status, "message": sol.message, "method": sol.method,
                          "checks": dict(sol.checks), "objective": case.mission.objective})
    names = list(sol.phases)
    last = sol.phases[names[-1]]
    flights = [flight_state(case, n, sol.phases[n]) for n in names]
    Q = float(last.x[IQ, -1])
    W_end = float(last.x[IW, -1])
    end = _state_record(case, last.x[:, -1])
    out = {
        "status": sol.status, "message": sol.message, "method": sol.method,
        "W_ratio": W_end / W0, "fuel_lb": W0 - W_end, "tf_s": float(last.t[-1]),
        "range_ft": float(sol.integral("range_ft")[-1]),
        "Q": Q, "heat_load_BTU_ft2": case.heating.to_BTU_ft2(Q),
        "peak_q_psf": max(float(np.max(f.q)) for f in flights),
        "peak_fuel_flow_lb_s": max(float(np.max(f.Wf)) for f in flights),
        "peak_thrust_lb": max(float(np.max(f.T)) for f in flights),
        "final": {"h_ft": end["h_ft"], "mach": end["mach"], "gamma_deg": end["gamma_deg"]},
        "checks": {"resim_max_rel_error": math.nan, **sol.checks},
        "solve_s": float(sol.timings.get("total", 0.0)),
        "iterations": int(sol.iterations),
        "objective": case.mission.objective,
    }
    if sol.phases:
        out.update(orbit_summary(case, sol))
    return json_safe(out)


def orbit_summary(case: Case, sol) -> dict[str, Any]:
    """The to-orbit fields of ``sstopt solve --json`` (docs/interface.md)."""
    names = list(sol.phases)
    last = sol.phases[names[-1]]
    W0 = case.vehicle.W0_lb
    W_orbit = float(last.x[IW, -1])
    sw = switch_point(case, sol)
    struct = case.vehicle.structure
    H = case.mission.heat_load_max_BTU_ft2 or 0.0
    payload = struct.orbit_payload(case.vehicle.aero.S_ft2, case.vehicle.propulsion.Ae0_ft2,
                                   W0, H, sw["W_lb"], W_orbit, case.vehicle.rocket.thrust_vac_lb)
    out: dict[str, Any] = {
        "phases": phase_records(case, sol),
        "switch": sw,
        "orbit": orbit_record(case, last.x[:, -1]),
        "W_orbit_ratio": W_orbit / W0,
        "W_orbit_lb": W_orbit,
        "payload_orbit_lb": payload,
        "delta_v_fps": delta_v_budget(case, sol),
    }

    if PHASE_COAST in sol.phases:
        out["coast_end"] = orbit_record(case, sol.phases[PHASE_COAST].x[:, -1])
    try:
        resim = resimulate_chain(case, sol)
        out["orbit_resimulated"] = orbit_record(case, resim[names[-1]])
        if PHASE_COAST in resim:
            out["coast_end_resimulated"] = orbit_record(case, resim[PHASE_COAST])
    except RuntimeError as exc:
        out["orbit_resimulated"] = {"error": str(exc)}
    return json_safe(out)
