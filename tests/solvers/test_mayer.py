"""The Mayer form of a Lagrange cost: one conversion of guesses and solutions (solvers/mayer.py).

The reference for the cost state is an independent quadrature of the
running cost, :func:`scipy.integrate.cumulative_trapezoid` of ``u^2/2``
along the guess; ``dJ/dJ_L = 1`` because ``J = phi + J_L(tf)``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
from scipy.integrate import cumulative_trapezoid

from sstopt.problem.ocp import InitialGuess, OptimalControlProblem
from sstopt.solvers.mayer import to_mayer

PKG = Path(__file__).resolve().parents[2] / "src" / "sstopt"


def _problem() -> OptimalControlProblem:
    return OptimalControlProblem(
        name="double integrator, minimum energy", state_names=("x", "v"), control_names=("u",),
        dynamics=lambda x, u, p: [x[1], u[0]], lagrange=lambda x, u, p: 0.5 * u[0] ** 2,
        x0=(0.0, 0.0), final_equalities={0: 1.0, 1: 0.0}, tf_lower=1.0, tf_upper=1.0)


def test_the_cost_state_is_the_running_integral_and_its_costate_is_one():
    pr = _problem()
    pm = pr.mayer_form()
    t = np.linspace(0.0, 1.0, 31) ** 1.5                   # uneven steps
    u = (6.0 * (1.0 - 2.0 * t))[None, :]
    x = np.vstack([3 * t**2 - 2 * t**3, 6 * t * (1 - t)])
    g = to_mayer(InitialGuess(t=t, x=x, u=u, costates=np.zeros((2, t.size))), pr, pm)
    assert g.x.shape == (3, t.size)
    np.testing.assert_array_equal(g.x[:2], x)
    np.testing.assert_allclose(g.x[2], cumulative_trapezoid(0.5 * u[0] ** 2, t, initial=0.0),
                               rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(g.costates[2], np.ones(t.size))
    assert to_mayer(None, pr, pm) is None


def test_a_mayer_problem_is_its_own_mayer_form():
    pr = _problem()
    pm = pr.mayer_form()
    assert pm.mayer_form() is pm
    g = InitialGuess(t=np.linspace(0, 1, 3), x=np.zeros((3, 3)), u=np.zeros((1, 3)))
    assert to_mayer(g, pm, pm) is g


def test_one_definition_of_the_conversion():
    """'Never two copies': only solvers/mayer.py defines to_mayer / from_mayer."""
    where = []
    for f in sorted(PKG.rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.FunctionDef) and node.name in ("to_mayer", "from_mayer"):
                where.append(f.relative_to(PKG).as_posix())
    assert sorted(set(where)) == ["solvers/mayer.py"]
