"""Direct collocation on the SSTO ascent: the seed's answers, checks, limits, failures.

Tolerances: W(tf)/W0 within 0.002 of the seed (the reconstruction of S, K_Q and
the propulsion exponents leaves about 4e-4 on the baseline, docs/model.md 2-3).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sstopt.ascent import ascent_problem, case_of, flight
from sstopt.config.loader import case_with, load_case
from sstopt.seed import seed_results
from sstopt.solvers import DirectCollocation, DirectOptions, solve
from sstopt.solvers.collocation import RadauMesh, transcribe
from sstopt.solvers.direct import WarmStart
from sstopt.solvers.direct_checks import control_polynomials
from sstopt.solvers.direct_levels import Levels, point_result

SEED = seed_results()["table2_final_values"]


def test_baseline_matches_seed(baseline_solution):
    s = baseline_solution
    assert s.status == "optimal", s.message
    seed = SEED["unconstrained"]["baseline"]["W_ratio"]
    assert s.summary()["W_ratio"] == pytest.approx(seed, abs=0.002)


def test_baseline_reaches_the_orbit_condition(baseline_solution):
    s = baseline_solution
    case = case_of(s)
    assert s.x[0, -1] == pytest.approx(case.Ef_ft, rel=1e-9)
    assert s.x[1, -1] == pytest.approx(case.mission.hf_ft, abs=1e-3)
    assert flight(s).mach[-1] == pytest.approx(25.0, rel=1e-9)
    # The seed's shape: dives below the initial altitude, then climbs.
    assert s.x[1].min() < -5_000.0
    assert s.summary()["peak_q_psf"] == pytest.approx(9000.0, rel=0.15)


def test_resimulation_with_solve_ivp(baseline_solution, heat_limited_solution):
    for s in (baseline_solution, heat_limited_solution):
        errs = s.checks["resim_final_rel_errors"]
        assert errs["h"] < 1e-4 and errs["V"] < 1e-4, errs
        # and an independent integration here, at other tolerances
        sim = s.resimulate(rtol=1e-9)
        assert sim.success
        V = case_of(s).eom.speed(sim.y[0, -1], sim.y[1, -1])
        assert abs(V - 25_000.0) / 25_000.0 < 1e-4
        assert abs(sim.y[1, -1] - 200_000.0) / 200_000.0 < 1e-4


def test_heat_limit_matches_seed_and_costs_payload(baseline_solution, heat_limited_solution):
    s = heat_limited_solution
    assert s.status == "optimal", s.message
    sm = s.summary()
    assert sm["W_ratio"] == pytest.approx(SEED["constrained"]["baseline"]["W_ratio"], abs=0.002)
    assert sm["W_ratio"] < baseline_solution.summary()["W_ratio"]
    assert sm["heat_load_BTU_ft2"] == pytest.approx(2.48e5, rel=1e-6)
    assert sm["tf_s"] < baseline_solution.tf  # the seed: a much shorter flight


def test_mesh_refinement_converged(baseline_solution):
    c = baseline_solution.checks
    assert c["mesh_converged"] and c["mesh_change"] < 1e-6
    assert len(baseline_solution.info["meshes"]) >= 2


def test_costates_have_the_indirect_form(baseline_solution):
    """Estimates of dJ/dx, J = -W(tf)/W0: lambda_W(tf) = -1/W0, lambda_gamma(tf) = 0, H = 0."""
    s = baseline_solution
    W0 = case_of(s).vehicle.W0_lb
    lam = s.costates
    assert lam.shape == s.x.shape
    assert lam[3, -1] * W0 == pytest.approx(-1.0, rel=1e-6)
    assert abs(lam[2, -1]) < 1e-6
    f = s.problem.numeric_dynamics
    H = np.array([lam[:, k] @ f(list(s.x[:, k]), list(s.u[:, k])) for k in range(s.t.size)])
    # scale: |lambda_W * dW/dt| ~ fuel flow / W0
    scale = np.max(np.abs(lam[3] * flight(s).Wf))
    assert np.max(np.abs(H)) < 0.05 * scale


def test_parameter_sensitivity_matches_finite_difference(baseline_solution):
    s = baseline_solution
    d = 0.01 * 0.024
    plus = solve(case_with(case_of(s), {"vehicle.aero.CD0": 0.024 + d}), guess=s)
    minus = solve(case_with(case_of(s), {"vehicle.aero.CD0": 0.024 - d}), guess=s)
    assert plus.success and minus.success
    fd = (plus.objective - minus.objective) / (2 * d)
    adj = s.parameter_sensitivity["vehicle.aero.CD0"]
    assert adj == pytest.approx(fd, rel=0.02)


def test_warm_start_from_a_neighbour_is_quick_and_equal(baseline_solution):
    s = baseline_solution
    case = case_with(case_of(s), {"vehicle.aero.CD0": 0.024 * 1.05})
    warm = solve(case, guess=s)
    cold = solve(case)
    assert warm.success and cold.success
    assert warm.objective == pytest.approx(cold.objective, abs=2e-6)
    assert warm.iterations < cold.iterations


def test_warm_start_starts_ipopt_from_the_neighbours_multipliers(baseline_solution):
    """A solution carries the primal-dual optima of its mesh levels; a warm start on the same
    NLPs starts IPOPT from them and reaches the cold start's optimum (checks all on)."""
    s = baseline_solution
    points = s.warm_start.points
    assert set(points) and all(len(v) == 3 for v in points.values())
    case = case_with(case_of(s), {"vehicle.aero.CD0": 0.024 * 1.05})
    warm = DirectCollocation().solve(ascent_problem(case), guess=s)
    cold = DirectCollocation().solve(ascent_problem(case))
    assert warm.success and cold.success, warm.message
    # the first level from the neighbour's optimum (at the screens' tolerance), the
    # refinement from the neighbour's optimum of its NLP corrected by the change of this
    # solve's first level (Levels.starts)
    log = warm.info["log"]
    assert [e["start"] for e in log] == ["primal-dual"] + ["corrected"] * (len(log) - 1)
    assert log[0]["tol"] == DirectOptions().screen_nlp_tol
    assert log[-1]["tol"] == DirectOptions().nlp_tol
    assert warm.summary()["W_ratio"] == pytest.approx(cold.summary()["W_ratio"], abs=1e-8)
    assert warm.checks["minimum_principle"]["passed"] and warm.checks["mesh_converged"]
    assert "basin" in warm.checks
    # an InitialGuess carries no multipliers: IPOPT's default start
    plain = DirectCollocation().solve(ascent_problem(case), guess=s.as_guess())
    assert s.as_guess().warm_start == WarmStart(meshes=tuple(s.info["meshes"]))
    assert plain.success and plain.info["log"][0]["start"] == "cold"
    assert plain.summary()["W_ratio"] == pytest.approx(cold.summary()["W_ratio"], abs=1e-8)
    # ... unless it carries them (a study may keep them beside its compact guesses)
    g = dataclasses.replace(s.as_guess(), warm_start=WarmStart(meshes=tuple(s.info["meshes"]),
                                                               points=points))
    kept = DirectCollocation().solve(ascent_problem(case), guess=g)
    assert kept.success and kept.info["log"][0]["start"] == "primal-dual"


def test_warm_start_begins_on_the_guess_s_own_last_but_one_nlp(heat_limited_solution):
    """The heat-limited optimum's mesh levels are refined (non-uniform) meshes: the warm
    start begins on the very NLP of its last-but-one level (WarmStart.nlp_meshes), from its
    optimum,
    not on a uniform mesh of as many intervals from the trajectory; same W(tf)/W0 as from
    the trajectory alone, and a chain of warm starts stays on the same meshes."""
    s = heat_limited_solution
    meshes = s.warm_start.nlp_meshes
    assert [m.intervals for m in meshes] == s.info["meshes"] and len(meshes) > 1
    assert s.warm_start.meshes == tuple(s.info["meshes"])
    assert meshes[-2] != RadauMesh.uniform(meshes[-2].intervals, meshes[-2].degree)
    case = case_with(case_of(s), {"vehicle.aero.CD0": 0.024 * 1.02})
    warm = DirectCollocation().solve(ascent_problem(case), guess=s)
    plain = DirectCollocation().solve(ascent_problem(case), guess=s.as_guess())
    assert warm.success and plain.success, warm.message
    first = warm.info["log"][0]
    assert first["start"] == "primal-dual" and first["intervals"] == meshes[-2].intervals
    assert warm.warm_start.nlp_meshes[0] == meshes[-2]
    assert plain.info["log"][0]["start"] == "cold"
    assert warm.iterations < plain.iterations
    assert warm.summary()["W_ratio"] == pytest.approx(plain.summary()["W_ratio"], abs=1e-8)
    again = DirectCollocation().solve(
        ascent_problem(case_with(case_of(s), {"vehicle.aero.CD0": 0.024 * 1.04})), guess=warm)
    assert again.success and again.info["meshes"] == warm.info["meshes"]


def test_a_refinement_level_tries_the_corrected_then_the_interpolated_point(baseline_solution,
                                                                           monkeypatch):
    """The order of the primal-dual starts of a refinement level: the guess's optimum of the
    same NLP corrected by this solve's change, this solve's previous level interpolated, then
    the guess's optimum itself; when the first two do not converge fully, the neighbour's
    optimum still starts IPOPT (not the trajectory)."""
    import sstopt.solvers.direct_levels as levels_module
    from sstopt.solvers.interpolate import interpolate

    s = baseline_solution
    case = case_with(case_of(s), {"vehicle.aero.CD0": 0.024 * 1.05})
    calls = []

    def useless(src, res, dst):          # interpolations IPOPT cannot finish from
        calls.append(1)
        p = interpolate(src, res, dst)
        return dataclasses.replace(p, w=p.w * 0.0 + 1e3 * len(calls))

    monkeypatch.setattr(levels_module, "interpolate", useless)
    warm = DirectCollocation().solve(ascent_problem(case), guess=s)
    starts = [e["start"] for e in warm.info["log"]]
    assert starts[:4] == ["primal-dual", "corrected", "interpolated", "primal-dual"]
    assert warm.success, warm.message


def test_the_corrected_start_is_the_guess_s_optimum_plus_the_coarse_change(baseline_solution):
    """From the guess's own previous level the correction is zero: the corrected start is
    the guess's optimum of the NLP, variables and multipliers, exactly."""
    s = baseline_solution
    pr = s.problem
    o = DirectOptions()
    coarse, fine = s.warm_start.nlp_meshes[-2:]
    tr_c = transcribe(pr, coarse, tol=o.nlp_tol, max_iter=o.max_iter)
    tr_f = transcribe(pr, fine, tol=o.nlp_tol, max_iter=o.max_iter)
    points = s.warm_start.points
    res_c = point_result(points[tr_c.key])
    first = next(Levels.starts(tr_f, points, (tr_c, res_c, tr_c.key)))
    assert first[0] == "corrected"
    for got, want in zip(first[1], points[tr_f.key], strict=True):
        np.testing.assert_array_equal(got, want)
    # without the guess's optimum of the previous level's NLP: no correction
    only_fine = {tr_f.key: points[tr_f.key]}
    starts = [k for k, _ in Levels.starts(tr_f, only_fine, (tr_c, res_c, tr_c.key))]
    assert starts == ["interpolated", "primal-dual"]


def test_the_corrected_start_saves_iterations_over_the_interpolated_one(baseline_solution):
    """C_D0 + 5 % from the baseline: the refinement level from the corrected start takes
    fewer IPOPT iterations than from the interpolated one (2 against 4 when measured), to
    the same optimum."""
    s = baseline_solution
    case = case_with(case_of(s), {"vehicle.aero.CD0": 0.024 * 1.05})
    warm = DirectCollocation().solve(ascent_problem(case), guess=s)
    # the same guess without the optimum of its last NLP: the interpolated start
    last = transcribe(s.problem, s.warm_start.nlp_meshes[-1], tol=DirectOptions().nlp_tol,
                      max_iter=DirectOptions().max_iter).key
    blind = dataclasses.replace(s, warm_start=dataclasses.replace(
        s.warm_start, points={k: v for k, v in s.warm_start.points.items() if k != last}))
    plain = DirectCollocation().solve(ascent_problem(case), guess=blind)
    assert warm.success and plain.success, (warm.message, plain.message)
    (w_ref,) = [e for e in warm.info["log"] if e["stage"] == "refine"]
    (p_ref,) = [e for e in plain.info["log"] if e["stage"] == "refine"]
    assert (w_ref["start"], p_ref["start"]) == ("corrected", "interpolated")
    assert w_ref["iterations"] < p_ref["iterations"]
    assert warm.summary()["W_ratio"] == pytest.approx(plain.summary()["W_ratio"], abs=1e-10)


def test_screening_tolerance_only_on_the_screens(baseline_solution):
    """Screens solve at screen_nlp_tol, the answer's mesh at nlp_tol; the optimum is the one
    of screens at nlp_tol (same meshes, W(tf)/W0 within 1e-10)."""
    s = baseline_solution
    o = DirectOptions()
    log = s.info["log"]
    assert [e["tol"] for e in log if e["stage"].startswith("screen")] == [o.screen_nlp_tol]
    assert log[-1]["tol"] == o.nlp_tol and log[-1]["stage"] == "refine"
    strict = DirectCollocation(DirectOptions(screen_nlp_tol=None)).solve(s.problem)
    assert strict.success and strict.info["meshes"] == s.info["meshes"]
    assert all(e["tol"] == o.nlp_tol for e in strict.info["log"])
    assert strict.summary()["W_ratio"] == pytest.approx(s.summary()["W_ratio"], abs=1e-10)


def test_control_polynomials_interpolate_and_evaluate_at_once(baseline_solution):
    """The polynomials against numpy.polyfit per interval, and the batched evaluation
    against the control's own (scalar) evaluation, bit for bit."""
    s = baseline_solution
    pr = s.problem.with_scales(None)
    tr = transcribe(pr, RadauMesh.uniform(10, 5), compile_mode="off")
    tf, _, u = tr.unpack(tr.pack(s.as_guess()))
    control = control_polynomials(tr, u, tf)
    C = np.asarray(control.coefficients)
    tb = tr.mesh.breakpoints * tf
    tc = tr.tau_colloc.reshape(10, 5) * tf
    uc = u.reshape(u.shape[0], 10, 5)
    for i in range(u.shape[0]):
        for k in range(10):
            ref = np.polyfit(tc[k] - tb[k], uc[i, k], 4)
            assert np.allclose(C[i, k], ref, rtol=1e-9, atol=1e-14)
    t = np.concatenate([tr.tau_nodes * tf, np.linspace(-1.0, tf + 1.0, 37)])
    assert np.array_equal(control.at_times(t), np.array([control(v) for v in t]).T)


def test_dynamic_pressure_limit_holds_on_the_resimulated_flight(baseline_solution):
    case = load_case("baseline", ["mission.q_max_psf=3000"])
    s = solve(case)
    assert s.status == "optimal", s.message
    t = np.linspace(0.0, s.tf, 4001)
    sim = s.resimulate(t_eval=t)
    alpha = np.array([s.control(ti)[0] for ti in t])
    q = case.eom.evaluate(list(sim.y), alpha).q
    assert q.max() <= 3000.0
    assert s.summary()["W_ratio"] < baseline_solution.summary()["W_ratio"] - 1e-3


def test_too_small_heat_load_is_infeasible():
    s = solve(load_case("baseline", ["mission.heat_load_max_BTU_ft2=1000"]))
    assert s.status != "optimal"
    assert s.status == "infeasible"
    assert "unreachable" in s.message or "No trajectory" in s.message
    # IPOPT's infeasibility is no proof: the diagnosis (the ascent's own words: the least
    # heat load against the limit) leads; the generic part follows it
    assert s.message.startswith("The heat-load limit of 1000 BTU/ft^2 is below the least "
                                "heat load found for this vehicle, 1.55"), s.message
    assert s.message.startswith(s.info["diagnosis"])
    generic = s.message[len(s.info["diagnosis"]):].split("The mission may be beyond")[0]
    assert "vehicle" not in generic


def test_an_unconverged_heat_limited_solve_names_the_limit_as_a_cause():
    """1.36e5 BTU/ft^2 is below the baseline's least heat load (1.55e5): IPOPT cannot
    prove it and stops at its iteration limit; the message says what to check."""
    s = solve(load_case("baseline", ["mission.heat_load_max_BTU_ft2=1.36e5",
                                     "solver.max_iter=40"]))
    assert s.status == "not_converged"
    assert "raise max_iter (DirectOptions)" in s.message
    assert "strengthen the engine" in s.message       # the ascent's failure_hint
    assert "heat-load limit of 1.36e+05 BTU/ft^2 may also be below" in s.message
    assert "--objective min-heat-load" in s.message
    # the diagnosis solved the minimum-heat-load problem with the same 40 iterations
    assert "minimum-heat-load problem of the same case did not solve either" in s.message
    # the diagnosis leads the message, before the solver's generic advice
    assert s.message.startswith(s.info["diagnosis"]) and s.timings["diagnosis"] > 0.0
    for unlimited in (load_case("baseline"),
                      load_case("baseline", ["mission.heat_load_max_BTU_ft2=2e5",
                                             'mission.objective="min-heat-load"'])):
        hint = ascent_problem(unlimited).failure_hint
        assert "strengthen the engine" in hint and "heat-load limit of" not in hint


def test_the_heat_limit_diagnosis_states_the_least_heat_load():
    """The ascent's ``diagnose`` hook solves the minimum-heat-load problem (every screening
    start) and puts the least heat load beside the limit: 1.551e5 BTU/ft^2 for the baseline
    (the frontier of README's results), above 1.36e5 and below 2e5."""
    frontier = {}

    def solve_once(problem):
        assert problem.meta["objective"] == "min-heat-load"
        if "sol" not in frontier:
            frontier["sol"] = DirectCollocation(DirectOptions(screen_all=True)).solve(problem)
        return frontier["sol"]

    low = ascent_problem(load_case("baseline", ["mission.heat_load_max_BTU_ft2=1.36e5"]))
    note = low.diagnose(solve_once)
    assert frontier["sol"].success
    q = frontier["sol"].summary()["heat_load_BTU_ft2"]
    assert q == pytest.approx(1.551e5, rel=1e-3)
    assert note.startswith("The heat-load limit of 1.36e+05 BTU/ft^2 is below the least heat "
                           f"load found for this vehicle, {q:.4g} BTU/ft^2")
    high = ascent_problem(load_case("baseline", ["mission.heat_load_max_BTU_ft2=2e5"]))
    assert high.diagnose(solve_once).startswith("The heat-load limit of 2e+05 BTU/ft^2 can be "
                                                f"met: the least heat load found for this "
                                                f"vehicle is {q:.4g} BTU/ft^2")
    assert ascent_problem(load_case("baseline")).diagnose is None


def test_a_failed_final_answer_gets_the_problem_s_diagnosis_once():
    """The direct solver runs ``diagnose`` once, on its final unsolved answer, with a solver of
    other problems; a step of a walk (``cold_fallback=False``) is not diagnosed."""
    from sstopt.problem.brachistochrone import brachistochrone_problem

    calls = []

    def diagnose(solve):
        calls.append(solve)
        other = solve(brachistochrone_problem())       # with the failing solver's options
        return f"The default brachistochrone solves: {other.status}."

    p = dataclasses.replace(brachistochrone_problem(), diagnose=diagnose)
    failed = DirectCollocation(DirectOptions(max_iter=1)).solve(p)
    assert failed.status == "not_converged" and len(calls) == 1
    assert failed.message.startswith("The default brachistochrone solves: not_converged. ")
    assert failed.info["diagnosis"] == "The default brachistochrone solves: not_converged."
    good = DirectCollocation().solve(p)
    assert good.success and len(calls) == 1 and "diagnosis" not in good.info
    step = DirectCollocation(DirectOptions(max_iter=1)).solve(p, guess=good,
                                                              cold_fallback=False)
    assert not step.success and len(calls) == 1
    inner = DirectCollocation(DirectOptions(max_iter=1)).solve(p, diagnose=False)
    assert not inner.success and len(calls) == 1 and "diagnosis" not in inner.info


def test_too_weak_engine_is_refused_with_the_reason():
    s = solve(load_case("baseline", ["vehicle.propulsion.C1=0.01"]))
    assert s.status == "infeasible"
    assert "cannot gain energy" in s.message
    assert math.isnan(s.objective)
    s.summary()  # still reportable


def test_brachistochrone_through_the_same_interface():
    from sstopt.problem.brachistochrone import brachistochrone_problem

    p = brachistochrone_problem()
    s = DirectCollocation().solve(p)
    assert s.status == "optimal", s.message
    assert s.tf == pytest.approx(p.meta["analytic_tf"], rel=1e-8)
    # H = lambda^T f = -1 along the optimum (J = tf)
    lam = s.costates
    H = [lam[:, k] @ p.numeric_dynamics(list(s.x[:, k]), list(s.u[:, k]))
         for k in range(s.t.size)]
    np.testing.assert_allclose(H, -1.0, atol=5e-3)


def _slower_brachistochrone(factor, guess_tf):
    """The brachistochrone with gravity / factor**2 (a flight factor times longer), whose
    tf_guess is ``guess_tf``: only the caps, not the problem's own guess, know the way."""
    from sstopt.problem.brachistochrone import brachistochrone_problem

    p = brachistochrone_problem(g=9.80665 / factor**2)
    return dataclasses.replace(p, tf_guess=guess_tf)


@pytest.fixture(scope="module")
def brachistochrone_solution():
    from sstopt.problem.brachistochrone import brachistochrone_problem

    return DirectCollocation().solve(brachistochrone_problem())


def test_a_cap_that_makes_the_nlp_infeasible_is_lifted_not_reported(brachistochrone_solution):
    """A flight 3x longer than the guess's: infeasible under the first cap (1.6x), not in truth."""
    base = brachistochrone_solution
    p = _slower_brachistochrone(3.0, base.tf)
    s = DirectCollocation().solve(p, guess=base, cold_fallback=False)
    assert s.status == "optimal", s.message
    assert s.tf == pytest.approx(p.meta["analytic_tf"], rel=1e-8)
    warm = [e for e in s.info["log"] if e["stage"] == "warm"]
    assert warm[0]["status"] == "Infeasible_Problem_Detected"
    assert warm[1]["tf_cap"] == pytest.approx(2.0 * warm[0]["tf_cap"])


def test_a_cold_start_whose_guess_is_too_short_is_not_called_infeasible():
    """tf_guess and the problem's own guess 3x too short: every capped screen is infeasible.

    Before the lift on an infeasible capped NLP, this feasible problem was reported
    ``infeasible`` ("No trajectory satisfies the constraints").
    """
    from sstopt.problem.brachistochrone import brachistochrone_problem

    fast = brachistochrone_problem()
    p = dataclasses.replace(_slower_brachistochrone(3.0, fast.tf_guess),
                            initial_guess=fast.initial_guess)
    s = DirectCollocation().solve(p)
    assert s.status == "optimal", s.message
    assert s.tf == pytest.approx(p.meta["analytic_tf"], rel=1e-8)


def test_a_warm_start_that_outgrows_its_cap_twice_gives_way(brachistochrone_solution):
    """A flight 5x longer than the guess's needs the cap lifted twice (WARM_CAP_LIFTS = 1)."""
    from sstopt.solvers.direct import WARM_CAP_LIFTS

    assert WARM_CAP_LIFTS == 1
    base = brachistochrone_solution
    p = _slower_brachistochrone(5.0, base.tf)
    alone = DirectCollocation().solve(p, guess=base, cold_fallback=False)
    assert alone.status == "not_converged"
    assert "left the guess's neighbourhood" in alone.message
    assert [e["stage"] for e in alone.info["log"]] == ["warm"] * 2     # caps 1.6x, 3.2x
    s = DirectCollocation().solve(p, guess=base)                      # the cold start answers
    assert s.status == "optimal", s.message
    assert s.tf == pytest.approx(p.meta["analytic_tf"], rel=1e-8)
    assert any(e["stage"].startswith("screen") for e in s.info["log"])


def test_poor_candidates_are_not_called_optimal():
    """A solve that cannot refine its mesh far enough reports not_converged."""
    import dataclasses

    from sstopt.solvers import DirectOptions

    case = load_case("baseline")
    o = case.solver_options(DirectOptions)
    opts = dataclasses.replace(o, refinement=dataclasses.replace(o.refinement, max_refinements=0),
                               screen_intervals=(8,))
    s = DirectCollocation(opts).solve(ascent_problem(case))
    assert s.status == "not_converged"
    assert "mesh" in s.message or "re-simulat" in s.message


@pytest.mark.parametrize(("tf_max", "drop"), [(238.8, 1.4e-5), (200.0, 4.8e-5)])
def test_final_weight_is_flat_in_final_time(baseline_solution, tf_max, drop):
    """docs/model.md 7: tf fixed at 238.8 s costs 1.4e-5 of W0; anywhere in 200-1000 s, < 6e-5."""
    s = solve(load_case("baseline", [f"mission.tf_max_s={tf_max}"]), guess=baseline_solution)
    assert s.status == "optimal", s.message
    assert s.tf == pytest.approx(tf_max, rel=1e-6)
    lost = baseline_solution.summary()["W_ratio"] - s.summary()["W_ratio"]
    assert 0.0 < lost < 6e-5
    assert lost == pytest.approx(drop, rel=0.1)


def test_compiled_transcriptions_are_shared_only_when_equal(baseline_solution):
    """Two q limits in one process give what each gives in a fresh cache."""
    from sstopt.solvers import clear_cache

    a = solve(load_case("baseline", ["mission.q_max_psf=4000"]), guess=baseline_solution)
    b = solve(load_case("baseline", ["mission.q_max_psf=6000"]), guess=a)
    clear_cache()
    b_fresh = solve(load_case("baseline", ["mission.q_max_psf=6000"]), guess=baseline_solution)
    assert a.success and b.success and b_fresh.success
    assert b.summary()["peak_q_psf"] <= 6000.0
    assert b.objective == pytest.approx(b_fresh.objective, abs=1e-7)
    assert a.objective > b.objective   # the tighter limit costs more


def test_reachability_proof_runs_once_per_problem_and_still_refuses(baseline_solution):
    """A warm start runs the problem's reachability proof (check_reachable) once per
    problem object: solved again, the kept outcome answers, a proof of infeasibility
    included; a problem whose proof passes is solved."""
    from sstopt.problem.ocp import ProblemInfeasible

    calls = []

    def refuse():
        calls.append(1)
        raise ProblemInfeasible("no energy gain anywhere (test)")

    pr = dataclasses.replace(baseline_solution.problem, check_reachable=refuse)
    solver = DirectCollocation(case_of(baseline_solution).solver_options(DirectOptions))
    for _ in range(2):
        s = solver.solve(pr, guess=baseline_solution)
        assert s.status == "infeasible" and "no energy gain anywhere (test)" in s.message
    assert len(calls) == 1
    passed = []
    ok = dataclasses.replace(baseline_solution.problem, check_reachable=lambda: passed.append(1))
    for _ in range(2):
        assert solver.solve(ok, guess=baseline_solution).status == "optimal"
    assert len(passed) == 1
