"""The to-orbit mission solved: the seed's problem inside it, the orbit reached, the rocket
equation, the Hohmann limit (each against an independent reference)."""

import math

import numpy as np
import pytest

import sstopt
from sstopt.config.loader import load_case
from sstopt.models.orbit import circular_speed, hohmann_delta_v, relative_speed
from sstopt.orbit.mission import orbit_problem
from sstopt.orbit.outputs import delta_v_budget, orbit_record, orbit_summary, resimulate_chain
from sstopt.orbit.plan import PHASE_AIR, phase_eom

SEED_PLANET = ['planet.gravity="constant"', "planet.centrifugal=false"]
FORCED_25 = ["mission.switch.mach_min=25", "mission.switch.mach_max=25",
             "mission.switch.h_min_ft=2e5", "mission.switch.h_max_ft=2e5"]
#: A vacuum without drag: the test configuration of the rocket-only checks.
VACUUM = ["atmosphere.p_ref_psf=1e-6", "atmosphere.rho_ref_slug_ft3=1e-12",
          "vehicle.aero.CD0=0.0"]


def _certified(sol):
    assert sol.status == "optimal", sol.message
    cert = sol.checks["minimum_principle"]
    assert cert["passed"] and cert["phases"] and "junctions" in cert
    return sol


def test_forced_switch_at_the_seeds_end_point_is_the_seeds_problem():
    case = load_case("to-orbit", SEED_PLANET + FORCED_25)
    air = _certified(sstopt.solve(orbit_problem(case, insertion=False), method="direct"))
    seed = sstopt.solve(load_case("baseline"), method="direct")
    assert seed.status == "optimal"
    W0 = case.vehicle.W0_lb
    assert air.phases[PHASE_AIR].x[3, -1] / W0 == pytest.approx(seed.x[3, -1] / W0, abs=1e-8)


@pytest.fixture(scope="module")
def preset(to_orbit_solution):
    # the case's problem has phases: direct (the session's solve, shared with the figures)
    return load_case("to-orbit"), _certified(to_orbit_solution)


def _inertial(case, x):
    """``(r, |v|, gamma)`` of the planar state ``x`` in the inertial frame, from Cartesian
    vectors: position ``r e_x``, velocity the Earth-relative one (``V sin gamma`` along
    ``e_x``, ``V cos gamma`` east along ``e_y``) plus ``omega x r`` (``omega`` along
    ``e_z``); the flight-path angle from ``r . v = |r| |v| sin gamma``."""
    pl = case.planet
    r_vec = np.array([pl.R_e_ft + x[1], 0.0, 0.0])
    V = float(case.eom.speed(x[0], x[1]))
    v_rel = V * np.array([math.sin(x[2]), math.cos(x[2]), 0.0])
    v = v_rel + np.cross([0.0, 0.0, pl.omega_rad_s], r_vec)
    r, vn = np.linalg.norm(r_vec), np.linalg.norm(v)
    return r, vn, math.asin(float(r_vec @ v) / (r * vn))


def test_insertion_is_stated_in_the_inertial_frame(preset):
    """`orbit` / `coast_end` (and their re-simulated twins) give radius, inertial speed and
    flight-path angle as an independent Cartesian computation from the states does; at
    insertion they are the circular orbit's, at the coast's end nearly its apoapsis."""
    case, sol = preset
    s = orbit_summary(case, sol)
    resim = resimulate_chain(case, sol)
    mu = case.planet.g_fps2 * case.planet.R_e_ft**2
    h = case.mission.orbit.altitude_ft
    for key, x in (("orbit", sol.phases["circularise"].x[:, -1]),
                   ("coast_end", sol.phases["coast"].x[:, -1]),
                   ("orbit_resimulated", resim["circularise"]),
                   ("coast_end_resimulated", resim["coast"])):
        r, v, gam = _inertial(case, x)
        rec = s[key]
        assert rec["r_ft"] == pytest.approx(r, rel=1e-12), key
        assert rec["v_inertial_fps"] == pytest.approx(v, rel=1e-12), key
        assert math.radians(rec["gamma_inertial_deg"]) == pytest.approx(gam, abs=1e-12), key
    ins = s["orbit_resimulated"]
    assert ins["r_ft"] == pytest.approx(case.planet.R_e_ft + h, rel=1e-5)
    assert ins["v_inertial_fps"] == pytest.approx(math.sqrt(mu / ins["r_ft"]), rel=1e-5)
    assert abs(ins["gamma_inertial_deg"]) < 1e-3
    coast = s["coast_end_resimulated"]
    assert coast["apogee_ft"] == pytest.approx(h, rel=1e-3)     # the coast ends near apoapsis
    assert coast["v_inertial_fps"] < math.sqrt(mu / coast["r_ft"])   # before circularising


def test_the_orbit_is_reached_and_the_rocket_equation_holds(preset):
    """The preset's optimum: the osculating orbit of the independently re-simulated final
    state is the target within 0.1 %; the propellant burned is the rocket equation's for
    the integrated ideal velocity increment."""
    case, sol = preset
    assert sol.checks["durations_at_lower_bound"] == ["burn"]    # the switch needs no burn
    s = orbit_summary(case, sol)
    names = list(sol.phases)
    x_end = resimulate_chain(case, sol)[names[-1]]
    orb = orbit_record(case, x_end)
    h = case.mission.orbit.altitude_ft
    assert orb["perigee_ft"] == pytest.approx(h, rel=1e-3)
    assert orb["apogee_ft"] == pytest.approx(h, rel=1e-3)
    assert orb["inclination_deg"] == 0.0
    W_sw, W_orb = s["switch"]["W_lb"], s["W_orbit_lb"]
    assert W_orb < W_sw
    c = case.vehicle.rocket.exhaust_speed_fps(case.planet.g_fps2)
    dv = s["delta_v_fps"]
    assert W_sw - W_orb == pytest.approx(W_sw * (1 - math.exp(-dv["ideal_integral"] / c)),
                                         rel=1e-4)
    assert abs(dv["balance"]) < 1e-3 * dv["ideal"] + 1.0




def test_a_throttle_on_the_air_phase_keeps_working(preset):
    """With the scramjet throttled (vehicle.propulsion.throttle_min) the air phase keeps the
    throttle on its upper bound, weakly active: the optimum is the preset's, certified (the
    re-simulation flies the solution's throttle inside the bound arc, not the bound)."""
    case = load_case("to-orbit", ["vehicle.propulsion.throttle_min=0.5"])
    sol = _certified(sstopt.solve(case))
    assert sol.objective == pytest.approx(preset[1].objective, abs=1e-7)
    assert sol.checks["resim_max_scaled_error"] < 1e-4

@pytest.mark.slow
def test_the_1976_atmosphere_flies_to_orbit_certified():
    """With the U.S. 1976 atmosphere (the standard's thermosphere above 86 km) the to-orbit
    optimum is certified and its independently re-simulated orbit is the target within
    0.1 %, and the mass in orbit is within 1 % of the exponential atmosphere's (0.59488
    against 0.59449 W0, measured)."""
    case = load_case("to-orbit", ['atmosphere.model="us1976"'])
    sol = _certified(sstopt.solve(case))
    names = list(sol.phases)
    orb = orbit_record(case, resimulate_chain(case, sol)[names[-1]])
    h = case.mission.orbit.altitude_ft
    assert orb["perigee_ft"] == pytest.approx(h, rel=1e-3)
    assert orb["apogee_ft"] == pytest.approx(h, rel=1e-3)
    top = max(float(ph.x[1].max()) for ph in sol.phases.values())
    assert top > 86_000.0 / 0.3048          # it flew through the thermosphere
    base = orbit_summary(load_case("to-orbit"), sstopt.solve(load_case("to-orbit")))
    assert orbit_summary(case, sol)["W_orbit_ratio"] == pytest.approx(
        base["W_orbit_ratio"], rel=1e-2)

#: Configurations where a forced switch at Mach 25 and 200,000 ft can reach the orbit: with
#: the preset's planet (inverse-square gravity, the Earth's rotation) the switch's energy
#: height (9.903e6 ft) is above the 100 nmi orbit's (9.547e6 ft), which the rocket, adding
#: energy only, cannot reach (docs/model.md section 10.5); a 1.5e6 ft orbit's is 9.930e6 ft.
#: The seed's planet (constant gravity, no centrifugal terms) puts the 100 nmi orbit at
#: 1.013e7 ft, above the switch.
FORCED_25_FEASIBLE = {
    "preset planet, 1.5e6 ft orbit": ["mission.orbit.altitude_ft=1.5e6"],
    "seed planet, 100 nmi orbit": SEED_PLANET,
}


@pytest.mark.parametrize("label", [
    "preset planet, 1.5e6 ft orbit",
    pytest.param("seed planet, 100 nmi orbit", marks=pytest.mark.slow)])
def test_forced_switch_with_insertion_burns_the_rocket_equations_propellant(label):
    """Forced switch at Mach 25, 200,000 ft with the insertion phases: the switch weight is
    the air-breathing phase's alone, the mass in orbit is below it, and the difference is
    the rocket equation's for the reported velocity increment (its quadrature of
    ``g0 eta T_vac / W`` over the burns), in a configuration where the orbit is above the
    switch's energy (:data:`FORCED_25_FEASIBLE`)."""
    case = load_case("to-orbit", FORCED_25_FEASIBLE[label] + FORCED_25)
    sol = _certified(sstopt.solve(orbit_problem(case), method="direct"))
    s = orbit_summary(case, sol)
    air = sstopt.solve(orbit_problem(case, insertion=False), method="direct")
    assert s["switch"]["mach"] == pytest.approx(25.0, rel=1e-9)
    assert s["switch"]["h_ft"] == pytest.approx(2e5, rel=1e-9)
    assert s["switch"]["W_lb"] == pytest.approx(air.phases[PHASE_AIR].x[3, -1], rel=1e-3)
    W_sw, W_orb = s["switch"]["W_lb"], s["W_orbit_lb"]
    assert W_orb < W_sw
    c = case.vehicle.rocket.exhaust_speed_fps(case.planet.g_fps2)
    assert W_orb == pytest.approx(W_sw * math.exp(-s["delta_v_fps"]["ideal_integral"] / c),
                                  rel=1e-6)


def test_forced_switch_at_mach_25_cannot_reach_the_preset_orbit():
    """With the preset's planet the 100 nmi orbit's energy is below the switch's: the
    insertion is infeasible (why the switch trade stops at Mach 24)."""
    from sstopt.orbit.mission import insertion_state

    case = load_case("to-orbit", FORCED_25)
    h = 2e5
    V = 25.0 * float(case.atmosphere.sound_speed(h))
    assert float(case.eom.energy_height(h, V)) > 1.03 * insertion_state(case)[0]


def _rocket_losses(case, sol, n=4001):
    """Gravity and steering losses and the speed gained, from a scipy re-integration."""
    from scipy.integrate import solve_ivp

    out = {"gravity": 0.0, "steering": 0.0, "rotation": 0.0, "burn_gravity": 0.0}
    x = None
    for name, ph in sol.phases.items():
        eom = phase_eom(case, True)
        local = ph.local()
        x0 = np.asarray(ph.x[:, 0] if x is None else x, float)
        coast = name == "coast"

        def rhs(t, y, control=local.control, eom=eom, coast=coast):
            u = np.atleast_1d(control(t))
            return eom.rhs(list(y), float(u[0]), 0.0 if coast else float(u[1]))

        T = local.tf
        t = np.linspace(0.0, T, n)
        r = solve_ivp(rhs, (0.0, T), x0, method="DOP853", rtol=1e-11, atol=1e-8,
                      t_eval=t)
        u = np.column_stack([np.atleast_1d(local.control(v)) for v in t])
        eta = 0.0 * u[0] if coast else u[1]
        fs = eom.evaluate(list(r.y), u[0], eta)
        g0 = case.planet.g_fps2
        thrust = eta * case.vehicle.rocket.thrust_vac_lb
        gravity = np.trapezoid(fs.g * np.sin(r.y[2]), t)
        out["gravity"] += gravity
        out["burn_gravity"] += 0.0 if coast else gravity
        out["steering"] += np.trapezoid(g0 * thrust * (1 - np.cos(u[0])) / r.y[3], t)
        out["rotation"] += np.trapezoid(case.planet.omega_rad_s**2 * fs.R * np.sin(r.y[2]), t)
        if x is None:
            V_a = float(fs.V[0])
        x = r.y[:, -1]
        V_b = float(fs.V[-1])
    out["gained"] = V_b - V_a
    return out, x


def test_rocket_alone_in_vacuum_burns_the_rocket_equations_propellant():
    """Burn, coast, circularise from a suborbital state at full throttle."""
    case = load_case("to-orbit", VACUUM + ["vehicle.rocket.throttle_min=1.0"])
    start = (case.eom.energy_height(3.0e5, 1.8e4), 3.0e5, math.radians(8.0), 2.0e5, 0.0)
    sol = _certified(sstopt.solve(orbit_problem(case, start=start), method="direct"))
    losses, _ = _rocket_losses(case, sol)
    c = case.vehicle.rocket.exhaust_speed_fps(case.planet.g_fps2)
    dv = losses["gained"] + losses["gravity"] + losses["steering"] - losses["rotation"]
    W_a, W_b = start[3], float(next(reversed(sol.phases.values())).x[3, -1])
    assert W_a - W_b == pytest.approx(W_a * (1.0 - math.exp(-dv / c)), rel=2e-4)
    assert losses["gravity"] > 100.0       # a finite burn climbing 300,000 ft loses to gravity
    assert delta_v_budget(case, sol)["gravity_loss"] == pytest.approx(
        losses["burn_gravity"], rel=1e-3)


def test_coast_and_circularise_approach_hohmann_as_thrust_grows():
    h1, h2 = 3.0e5, load_case("to-orbit").mission.orbit.altitude_ft
    excess = []
    for thrust in (2.0e4, 2.0e5):
        case = load_case("to-orbit", VACUUM + [f"vehicle.rocket.thrust_vac_lb={thrust}",
                                               "vehicle.rocket.throttle_min=1.0"])
        pl = case.planet
        V = relative_speed(pl, h1, float(circular_speed(pl, h1)))
        start = (case.eom.energy_height(h1, V), h1, 0.0, 2.0e5, 0.0)
        sol = _certified(sstopt.solve(orbit_problem(case, start=start), method="direct"))
        W_b = float(next(reversed(sol.phases.values())).x[3, -1])
        ideal = case.vehicle.rocket.exhaust_speed_fps(pl.g_fps2) * math.log(start[3] / W_b)
        hohmann = sum(hohmann_delta_v(pl, h1, h2))
        excess.append(ideal / hohmann - 1.0)
    assert 0.0 < excess[1] < excess[0] < 1e-4


def test_solve_out_draws_every_phase_and_the_altitude_velocity_figure(preset, tmp_path,
                                                                    capsys):
    """`sstopt solve --out` of a to-orbit answer: Figures 5, 7-11 with the phases marked,
    fig14 with its caption, no plotting warning."""
    from sstopt.report.solve import write_solve_outputs
    from sstopt.report.trajectory import TRAJECTORY_FIGURES

    case, sol = preset
    written = {p.name for p in write_solve_outputs(sol, sol.summary(), tmp_path)}
    assert "warning" not in capsys.readouterr().err
    assert {*TRAJECTORY_FIGURES, "fig14_altitude_velocity.png"} <= written
    assert len(sol.phase_boundaries) == 3          # the marks: switch, coast, circularise
    md = (tmp_path / "report.md").read_text()
    assert "fig14_altitude_velocity.png" in md and "circular speed" in md
    # the captions of Figs 5, 7-11 say what the phase marks are
    assert md.count(f"The phases ({', '.join(sol.phases)}) meet at the dotted vertical") == 6


def test_fig14_explains_its_altitude_and_names_each_phase_once(preset, tmp_path, monkeypatch):
    """Fig 14's axis is h - h0 like Figs 5, 10 and 11, and its caption says what h0 is and
    how far the ascent dives below it; the legend has one entry per phase (its colour), the
    line styles once, and a phase the optimum does not fly says so."""
    from sstopt.report import orbit

    case, sol = preset
    figs = []
    monkeypatch.setattr(orbit, "save_figure", lambda fig, path: figs.append(fig) or path)
    orbit.fig_altitude_velocity(sol, tmp_path / "14.png")
    ax = figs[0].axes[0]
    assert ax.get_ylabel() == "altitude h - h0 (1000 ft)"
    entries = [t.get_text() for t in ax.get_legend().get_texts()]
    collapsed = set(sol.checks.get("durations_at_lower_bound", ()))
    for name in sol.phases:
        assert sum(e.startswith(name) for e in entries) == 1, entries
        assert (f"{name} (not flown: no duration)" in entries) == (name in collapsed)
    assert "solid: inertial speed" in entries and "dotted: Earth-relative speed" in entries
    caption = orbit.orbit_captions(sol)[orbit.ALTITUDE_VELOCITY_PNG]
    assert "Altitude is h - h0: h0 = 0 ft is the start" in caption
    assert "below the start" in caption and "not from sea level" in caption
