"""The multi-phase direct solver against independent references.

The split identity (a catalogue problem cut in two at a free junction time has the
single-phase optimum, and its junction costates are the single-phase costates
there: the brachistochrone's by integrating the adjoint equation along the
single-phase answer, Bryson-Denham's in closed form), a staged burn whose optimum
follows from the rocket equation, and a finite-thrust transfer whose cost tends to
Hohmann's as the thrust grows.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import sstopt
from sstopt.problem.library import (
    brachistochrone,
    bryson_denham,
    saturated_transfer,
    time_energy_transfer,
)
from sstopt.problem.library.phased import burn_coast_burn, split, two_stage_burn
from sstopt.problem.phases import Link, MultiPhaseProblem, Phase
from sstopt.solution_phases import MultiPhaseSolution
from sstopt.solvers.options import CertificateOptions


def _adjoint_forward(sol, t1: float) -> np.ndarray:
    """``lambda(t1)`` by integrating ``lambda' = -(df/dx)^T lambda - dL/dx`` and the state
    from ``sol``'s ``t = 0`` under its control: a reference independent of the junction."""
    pr = sol.problem
    x, u = ca.SX.sym("x", pr.n_x), ca.SX.sym("u", pr.n_u)
    lam = ca.SX.sym("lam", pr.n_x)
    H = ca.dot(lam, ca.vertcat(pr.dynamics(x, u, []))) + (
        0 if pr.lagrange is None else pr.lagrange(x, u, []))
    rhs = ca.Function("rhs", [x, lam, u], [ca.vertcat(pr.dynamics(x, u, [])),
                                            -ca.gradient(H, x)])

    def f(t, z):
        dx, dl = rhs(z[:pr.n_x], z[pr.n_x:], sol.control(t))
        return np.concatenate([np.asarray(dx).ravel(), np.asarray(dl).ravel()])

    z0 = np.concatenate([sol.x[:, 0], sol.costates[:, 0]])
    out = solve_ivp(f, (0.0, t1), z0, method="DOP853", rtol=1e-11, atol=1e-12)
    return out.y[pr.n_x:, -1]


def test_split_brachistochrone_is_the_single_phase_optimum():
    single = brachistochrone()
    one = sstopt.solve(single)
    sol = sstopt.solve(split(single, 0, 5.0, time_cost=True))
    assert isinstance(sol, MultiPhaseSolution) and sol.success, sol.message
    assert abs(sol.objective - one.objective) < 1e-9
    assert abs(sol.objective - single.meta["analytic_tf"]) < 1e-9
    a, b = sol.phases["first"], sol.phases["second"]
    t1 = a.t[-1]
    assert b.t[0] == t1 and a.t[0] == 0.0 and abs(b.t[-1] - sol.objective) < 1e-12
    ref = _adjoint_forward(one, t1)
    scale = np.max(np.abs(one.costates))
    np.testing.assert_allclose(a.costates[:, -1], ref, atol=1e-6 * scale)
    np.testing.assert_allclose(b.costates[:, 0], ref, atol=1e-6 * scale)
    # the whole trajectory, concatenated on the problem's clock
    assert sol.t.size == a.t.size + b.t.size and np.all(np.diff(sol.t) >= 0)
    np.testing.assert_array_equal(sol.x[:, :a.t.size], a.x)
    mp = sol.checks["minimum_principle"]
    assert mp["passed"] and set(mp["phases"]) == {"first", "second"}
    assert mp["junctions"][0]["hamiltonian_jump"] < 1e-6


def test_split_bryson_denham_junction_costates_in_closed_form():
    """Cut where ``v = 1/2`` on the first unconstrained arc, ``t1 = 3 l (1 - 1/sqrt 2)``.

    There ``u = -(2/(3l))(1 - t/(3l))``, so ``lambda_v = -u`` (from ``dH/du = u +
    lambda_v = 0``) and ``lambda_x = -lambda_v' = 2/(9 l^2)``.  The objective is
    compared at the accuracy the boundary arc's exit allows both solutions (the
    control's kink there, inside the second phase, limits the collocation to
    algebraic convergence: about 1e-7 in the objective at the default mesh tolerances,
    single-phase and split alike, and some 2e-7 in the junction time).
    """
    single = bryson_denham()
    l = 0.1  # noqa: E741
    sol = sstopt.solve(split(single, 1, 0.5))
    assert sol.success, sol.message
    one = sstopt.solve(single)
    J = single.meta["reference_objective"]
    assert abs(sol.objective - J) < 3e-7 and abs(sol.objective - one.objective) < 2e-7
    a, b = sol.phases["first"], sol.phases["second"]
    t1 = 3 * l * (1 - 1 / math.sqrt(2))
    assert abs(a.t[-1] - t1) < 1e-6
    ref = np.array([2 / (9 * l**2), (2 / (3 * l)) * (1 - t1 / (3 * l))])
    np.testing.assert_allclose(a.costates[:, -1], ref, rtol=1e-5)
    np.testing.assert_allclose(b.costates[:, 0], ref, rtol=1e-5)
    assert abs(b.t[-1] - 1.0) < 1e-12


def test_one_phase_problem_gives_the_single_phase_answer():
    single = brachistochrone()
    one = sstopt.solve(single)
    phase = Phase(name="only", state_names=single.state_names,
                  control_names=single.control_names, dynamics=single.dynamics,
                  x0=single.x0, t0=0.0, final_equalities=single.final_equalities,
                  x_lower=single.x_lower, x_upper=single.x_upper, u_lower=single.u_lower,
                  u_upper=single.u_upper, x_scale=single.x_scale, u_scale=single.u_scale,
                  duration_lower=single.tf_lower, duration_upper=single.tf_upper,
                  duration_guess=single.tf_guess, initial_guess=single.initial_guess)
    sol = sstopt.solve(MultiPhaseProblem(name="one", phases=(phase,),
                                         objective=lambda e, p: e["only"].tf))
    assert sol.success, sol.message
    assert abs(sol.objective - one.objective) < 1e-10
    ph = sol.phases["only"]
    np.testing.assert_allclose(ph.x[:, -1], one.x[:, -1], atol=1e-8)


def test_two_stage_burn_has_the_rocket_equation_split():
    pr = two_stage_burn()
    sol = sstopt.solve(pr)
    assert sol.success, sol.message
    m = pr.meta
    assert abs(sol.objective - m["reference_objective"]) < 1e-8
    s1 = sol.phases["stage1"]
    assert abs((s1.x[1, 0] - s1.x[1, -1]) - m["reference_stage1_propellant"]) < 1e-7
    # the structure dropped at staging: m jumps, and so does its costate (the boundary
    # function's multiplier), as the certificate's junction check confirms
    junction = sol.checks["minimum_principle"]["junctions"][0]
    assert abs(junction["costate_jump_values"][1]) > 0.1
    assert junction["costate_jump"] < 1e-6
    for name, want in m["reference_sensitivity"].items():
        assert abs(sol.parameter_sensitivity[name] - want) < 1e-7 * max(1.0, abs(want))


def test_parameter_sensitivity_matches_finite_differences():
    pr = two_stage_burn()
    sol = sstopt.solve(pr)
    h = 1e-4
    for k, name in enumerate(pr.parameter_names):
        values = []
        for sign in (1, -1):
            pv = list(pr.parameter_values)
            pv[k] += sign * h
            other = sstopt.solve(dataclasses.replace(pr, parameter_values=tuple(pv)), guess=sol)
            assert other.success, other.message
            values.append(other.objective)
        fd = (values[0] - values[1]) / (2 * h)
        assert abs(sol.parameter_sensitivity[name] - fd) < 1e-6, name


def test_warm_start_resumes_from_the_primal_dual_point():
    pr = two_stage_burn()
    cold = sstopt.solve(pr)
    warm = sstopt.solve(pr, guess=cold)
    assert warm.success and abs(warm.objective - cold.objective) < 1e-10
    assert warm.info["log"][0]["start"] == "primal-dual"
    assert warm.iterations < cold.iterations


@pytest.mark.parametrize("method", ["indirect", "auto"])
def test_other_methods_say_why(method):
    pr = two_stage_burn()
    sol = sstopt.solve(pr, method=method)
    assert "indirect method shoots one phase" in sol.message
    if method == "auto":
        assert sol.success and abs(sol.objective - pr.meta["reference_objective"]) < 1e-8
        assert sol.info["polish"]["used"] is False
    else:
        assert not sol.success


def test_a_collapsed_duration_is_reported():
    """A first phase that only costs time (``L = 1 + u^2/2``, the state standing still)
    collapses to its lower bound of zero."""
    move = time_energy_transfer()
    wait = Phase(name="wait", state_names=move.state_names, control_names=move.control_names,
                 dynamics=lambda x, u, p: 0.0 * u[0],
                 lagrange=lambda x, u, p: 1.0 + 0.5 * u[0] ** 2,
                 x0=move.x0, t0=0.0, duration_upper=5.0, duration_guess=1.0)
    go = Phase(name="go", state_names=move.state_names, control_names=move.control_names,
               dynamics=move.dynamics, lagrange=move.lagrange,
               final_equalities=move.final_equalities, duration_upper=move.tf_upper,
               duration_guess=1.0)
    pr = MultiPhaseProblem(name="wait_then_go", phases=(wait, go), links=(Link("wait", "go"),))
    sol = sstopt.solve(pr)
    assert sol.checks["durations_at_lower_bound"] == ["wait"]
    assert "phase wait collapsed to its lower bound" in sol.message
    assert abs(sol.objective - move.meta["reference_objective"]) < 1e-6


def test_burn_coast_burn_tends_to_hohmann():
    """The excess of the finite burns over the Hohmann impulses is positive and falls
    as ``thrust**-2`` (the impulsive limit): doubling the thrust divides it by 4."""
    excess = []
    for thrust in (2.0, 4.0):
        pr = burn_coast_burn(thrust=thrust)
        sol = sstopt.solve(pr)
        assert sol.success, sol.message
        dv = math.log(1.0 / sol.phases["burn2"].x[3, -1])     # c = 1
        excess.append(dv - pr.meta["hohmann_dv"])
        d = {n: ph.duration for n, ph in sol.phases.items()}
        coast = d["coast"] + 0.5 * (d["burn1"] + d["burn2"])
        assert abs(coast - pr.meta["hohmann_coast"]) < 1e-3 * 2.0 / thrust
    assert 0.0 < excess[1] < excess[0] < 1e-5
    assert 3.5 < excess[0] / excess[1] < 4.5


def test_the_worked_example_of_the_docs_runs(capsys):
    """docs/problems.md's multi-phase example gives the library problem's optimum."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "problems.md").read_text()
    start = text.index("```python", text.index("## Multi-phase problems")) + len("```python")
    scope: dict = {}
    exec(text[start:text.index("```", start)], scope)  # noqa: S102
    sol = scope["sol"]
    assert sol.success and abs(sol.objective - two_stage_burn().meta["reference_objective"]) < 1e-8
    assert "optimal -1.72365" in capsys.readouterr().out


def test_phases_of_different_states_through_a_state_map():
    """The transfer with a coast that does not carry the mass (it cannot change there):
    the coast's ``state_map`` links the states it has, and a boundary function carries
    the mass from the first burn to the second.  Same optimum as with the mass carried."""
    ref = burn_coast_burn(thrust=2.0)
    b1, coast, b2 = ref.phases
    orbit = coast.dynamics

    def dynamics(x, u, p):
        return orbit(ca.vertcat(x[0], x[1], x[2], 1.0), u, p)[:3]

    short = dict(state_names=("r", "vr", "vt"), x_lower=coast.x_lower[:3],
                 x_upper=coast.x_upper[:3], x_scale=coast.x_scale[:3], dynamics=dynamics)
    coast3 = dataclasses.replace(coast, **short)
    carried = {n: n for n in short["state_names"]}
    pr = MultiPhaseProblem(
        name="burn_coast_burn_3", phases=(b1, coast3, b2),
        links=(Link("burn1", "coast", state_map=carried),
               Link("coast", "burn2", state_map=carried)),
        objective=ref.objective,
        boundary=lambda e, p: [e["burn2"].x0[3] - e["burn1"].xf[3]],
        boundary_lower=[0.0], boundary_upper=[0.0])
    sol, want = sstopt.solve(pr), sstopt.solve(ref)
    assert sol.success, sol.message
    assert abs(sol.objective - want.objective) < 1e-9
    assert sol.state_names == ("r", "vr", "vt", "m")
    k = slice(sol.phases["burn1"].t.size, sol.phases["burn1"].t.size + sol.phases["coast"].t.size)
    assert np.all(np.isnan(sol.x[3, k]))          # the coast has no mass


def test_integrals_run_on_across_the_phases():
    """A phase's ``integrals`` by its own quadrature, the whole trajectory's added end to
    end: the burned propellant ``flow u`` integrates to the mass lost in each stage."""
    pr = two_stage_burn()
    burn = {"burned": lambda x, u: pr.parameter_values[1] * u[0]}
    pr = dataclasses.replace(pr, phases=tuple(dataclasses.replace(ph, integrals=burn)
                                               for ph in pr.phases))
    sol = sstopt.solve(pr)
    assert sol.success, sol.message
    total = sol.integral("burned")
    s1 = sol.phases["stage1"]
    assert abs(s1.integral("burned")[-1] - (s1.x[1, 0] - s1.x[1, -1])) < 1e-9
    assert abs(total[-1] - 0.8) < 1e-9          # the propellant both stages burn
    assert total.size == sol.t.size and np.all(np.diff(total) >= -1e-12)
    with pytest.raises(KeyError, match="no phase has an integral 'heat'"):
        sol.integral("heat")


def test_a_solution_pickles_by_its_recipe():
    import pickle

    sol = sstopt.solve(two_stage_burn())
    back = pickle.loads(pickle.dumps(sol))
    assert back.objective == sol.objective and back.success
    ph, orig = back.phases["stage2"], sol.phases["stage2"]
    np.testing.assert_array_equal(ph.x, orig.x)
    assert ph.problem.x_scale == orig.problem.x_scale
    sim = ph.resimulate(t_eval=ph.t)                  # the rebuilt phase still flies
    assert np.max(np.abs(sim.y[:, -1] - ph.x[:, -1])) < 1e-6
    assert sim.t[0] == ph.t[0]


def test_a_free_start_time_meets_its_transversality():
    """One phase of ``time_energy_transfer`` whose start is free in [0, 10] and whose end
    should be at 3 s (``J = (tf - 3)^2 + integral of (1 + u^2/2)``): the duration keeps its
    optimum ``1/sqrt 2`` and the start moves to ``3 - 1/sqrt 2``."""
    move = time_energy_transfer()
    phase = Phase(name="move", state_names=move.state_names,
                  control_names=move.control_names, dynamics=move.dynamics,
                  lagrange=move.lagrange, x0=move.x0, t0_lower=0.0, t0_upper=10.0,
                  final_equalities=move.final_equalities, duration_upper=move.tf_upper,
                  duration_guess=1.0)
    pr = MultiPhaseProblem(name="late_move", phases=(phase,),
                           objective=lambda e, p: (e["move"].tf - 3.0) ** 2)
    sol = sstopt.solve(pr)
    assert sol.success, sol.message
    ph = sol.phases["move"]
    assert abs(ph.duration - move.meta["reference_tf"]) < 1e-8
    assert abs(ph.t0 - (3.0 - move.meta["reference_tf"])) < 1e-8
    assert sol.checks["minimum_principle"]["phases"]["move"]["start_transversality"] < 1e-6


def test_a_failed_condition_is_named_by_phase():
    """With an impossible certificate tolerance the verdict names where the worst
    condition failed: a phase or a junction, and the condition."""
    impossible = sstopt.DirectOptions(certificate=CertificateOptions(tol=1e-15))
    sol = sstopt.solve(two_stage_burn(), options=impossible)
    assert not sol.success
    assert "the necessary conditions fail: " in sol.message
    where = sol.checks["minimum_principle"]["where"]
    assert where.startswith(("phase stage", "junction stage1 -> stage2")), where
    assert where in sol.message


def test_split_keeps_a_path_constraint():
    """``saturated_transfer`` (the control limited by a two-sided path function, active on
    both sides) cut where ``x = 1/2``, at ``t = 1/2`` by the optimum's symmetry: the
    reference optimum at the accuracy the saturation's corners allow (as one phase)."""
    single = saturated_transfer()
    sol = sstopt.solve(split(single, 0, 0.5))
    assert sol.success, sol.message
    assert abs(sol.objective - single.meta["reference_objective"]) < 3e-7
    assert abs(sol.phases["first"].t[-1] - 0.5) < 1e-6
    u = sol.u[0]
    assert abs(u.max() - 5.0) < 1e-6 and abs(u.min() + 5.0) < 1e-6     # both sides active


def test_a_fixed_jump_drops_mass_and_keeps_the_costate():
    """Stage 1 burns 0.4 of a unit mass, 0.05 is dropped (a fixed jump, ``jump={"m": -0.05}``),
    stage 2 burns down to 0.2: ``v(tf) = c ln(1/0.6) + c ln(0.55/0.2)`` by the rocket
    equation.  The costate of ``v`` is continuous; that of ``m`` jumps by the multiplier of
    stage 1's final mass (``dJ/d m1``, an interior-point condition), not by the constant
    jump, and the defect multipliers' costates agree (the certificate's junction check)."""
    base = two_stage_burn()
    s1, s2 = base.phases
    stage1 = dataclasses.replace(s1, final_equalities={1: 0.6})
    stage2 = dataclasses.replace(s2, final_equalities={1: 0.2})
    pr = MultiPhaseProblem(name="fixed_drop", phases=(stage1, stage2),
                           links=(Link("stage1", "stage2", jump={"m": -0.05}),),
                           objective=base.objective, parameter_names=base.parameter_names,
                           parameter_values=base.parameter_values)
    sol = sstopt.solve(pr)
    assert sol.success, sol.message
    speed = math.log(1 / 0.6) + math.log(0.55 / 0.2)
    assert abs(sol.phases["stage2"].x[0, -1] - speed) < 1e-9
    assert abs(sol.phases["stage1"].x[1, -1] - sol.phases["stage2"].x[1, 0] - 0.05) < 1e-12
    junction = sol.checks["minimum_principle"]["junctions"][0]
    jump_v, jump_m = junction["costate_jump_values"]
    assert abs(jump_v) < 1e-8 and junction["costate_jump"] < 1e-6
    assert abs(jump_m - sol.phases["stage1"].constraint_multipliers["m"]) < 1e-8
    assert abs(jump_m) > 0.1


def test_a_singular_arc_in_a_phase_is_smoothed_on_tens_of_intervals():
    """The Goddard rocket as a one-phase multi-phase problem: its singular arc found and
    smoothed in the phase as in the single-phase solver (sstopt.solvers.singular_mesh), the
    COPS 3.0 optimum on tens of intervals, the smoothing costing nothing measurable."""
    from sstopt.problem.library.singular import GODDARD_ROCKET_OPTIMUM, goddard_rocket_problem

    single = goddard_rocket_problem()
    only = Phase(name="only", state_names=single.state_names,
                 control_names=single.control_names, dynamics=single.dynamics,
                 numeric_dynamics=single.numeric_dynamics, x0=single.x0, t0=0.0,
                 final_equalities=single.final_equalities, x_lower=single.x_lower,
                 x_upper=single.x_upper, u_lower=single.u_lower, u_upper=single.u_upper,
                 x_scale=single.x_scale, u_scale=single.u_scale,
                 duration_lower=single.tf_lower, duration_upper=single.tf_upper,
                 duration_guess=single.tf_guess, initial_guess=single.initial_guess)
    sol = sstopt.solve(MultiPhaseProblem(name="goddard", phases=(only,),
                                         objective=lambda e, p: -e["only"].xf[0]))
    assert sol.success, sol.message
    assert -sol.objective == pytest.approx(GODDARD_ROCKET_OPTIMUM, abs=1e-6)
    assert sol.info["phase_meshes"]["only"] <= 100
    sm = sol.checks["singular_smoothing"]
    assert sm["penalty"] < 1e-8
    (i, ta, tb), = sm["phases"]["only"]["arcs"]
    assert i == 0 and 0.018 < ta < 0.026 and 0.07 < tb < 0.08
