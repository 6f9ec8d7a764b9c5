"""The case's ``solver.*`` keys mapped onto the solvers' options (sstopt.config.solver_keys)."""

from __future__ import annotations

import dataclasses

import pytest

from sstopt.config.case import Case, SolverOptions
from sstopt.config.loader import ConfigError, load_case
from sstopt.config.solver_keys import CASE_KEYS, direct_options, solver_options
from sstopt.dotted import get_dotted
from sstopt.solvers.driver import AutoOptions
from sstopt.solvers.indirect import IndirectOptions
from sstopt.solvers.options import DirectOptions


def test_the_defaults_of_the_keys_are_those_of_the_options():
    section = SolverOptions()
    assert direct_options(section) == DirectOptions()
    for key, (name, _convert) in CASE_KEYS.items():
        default = get_dotted(DirectOptions(), name)
        assert getattr(section, key) == (default[0] if key == "screen_intervals" else default)


def test_each_key_sets_its_option():
    custom = dataclasses.replace(SolverOptions(), screen_intervals=10, collocation_degree=3,
                                 nlp_tol=1e-8, max_refinements=4, mesh_tol=1e-5, max_iter=77,
                                 resim_tol=1e-3)
    o = direct_options(custom)
    assert o.screen_intervals == (10, 15) and o.degree == 3 and o.nlp_tol == 1e-8
    assert (o.refinement.max_refinements, o.refinement.objective_tol, o.max_iter,
            o.tolerances.resim) == (4, 1e-5, 77, 1e-3)
    assert o.refinement.tol == DirectOptions().refinement.tol        # no key sets it
    assert solver_options(AutoOptions, custom) == AutoOptions(direct=o)
    assert solver_options(IndirectOptions, custom) == IndirectOptions()   # no key sets them



def test_the_node_and_memory_budgets_are_keys_that_end_a_solve_with_the_reason():
    case = load_case("baseline", ["solver.max_nodes=70", "solver.memory_limit_mb=512"])
    o = case.solver_options(DirectOptions)
    assert o.refinement.max_nodes == 70 and o.memory_limit_mb == 512.0
    import sstopt  # noqa: PLC0415

    sol = sstopt.solve(case, method="direct")
    assert sol.status == "not_converged" and "node guard (70 points" in sol.message
    small = load_case("baseline", ["solver.memory_limit_mb=0.5"])
    sol = sstopt.solve(small, method="direct")
    assert sol.status == "not_converged" and "memory_limit_mb (0.5 MB" in sol.message
    for bad in ("solver.max_nodes=0", "solver.memory_limit_mb=0"):
        with pytest.raises(ConfigError, match=bad.partition("=")[0]):
            load_case("baseline", [bad])

def test_a_case_gives_the_options_of_its_solver_section():
    case = load_case("baseline", ["solver.screen_intervals=10", "solver.max_refinements=3"])
    o = case.solver_options(DirectOptions)
    assert o.screen_intervals == (10, 15) and o.refinement.max_refinements == 3
    assert case.solver_options(AutoOptions).direct == o
    assert Case().solver_options(DirectOptions) == DirectOptions()


@pytest.mark.parametrize(("old", "new"), [("solver.mesh_intervals", "solver.screen_intervals"),
                                          ("solver.max_mesh_iterations", "solver.max_refinements")])
def test_a_former_key_is_unknown_and_the_error_names_the_new_one(old, new):
    with pytest.raises(ConfigError) as err:
        load_case("baseline", [f"{old}=8"])
    assert str(err.value).startswith(f"unknown key {old} = 8; did you mean {new}?")
    assert err.value.allowed == new
