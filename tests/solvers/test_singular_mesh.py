"""The smoothing of singular arcs: its penalty, the arcs' detection, the meshes that carry them."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from sstopt.solvers import singular_mesh as sm
from sstopt.solvers.radau import RadauMesh


def _setup(d: int = 5):
    mesh = RadauMesh.uniform(6, d)
    mesh = sm.mark(mesh, [(0, 1 / 6, 5 / 6)], 1.0)
    n_colloc = 6 * d
    idx_u = np.arange(n_colloc)[None, :] + 3            # the controls after 3 other variables
    return mesh, idx_u, n_colloc


def test_a_smooth_control_costs_nothing_and_a_chattering_one_its_amplitude():
    mesh, idx_u, n = _setup()
    assert mesh.singular == ((0, 1, 5),)
    terms = sm.penalty_terms(mesh, idx_u, [2.0], [4.0])
    tau = mesh.nodes.reshape(6, 6)[:, 1:].ravel()
    w = np.zeros(n + 3)
    w[3:] = (1.0 + 0.3 * tau - 0.7 * tau ** 2) / 2.0     # a quadratic (u = 2 w)
    assert sm.penalty(w, terms, 1.0) < 1e-28
    chatter = w.copy()
    chatter[3:] += 0.1 * (-1.0) ** np.arange(n)           # +-0.1 in w: +-0.05 of the range
    p = sm.penalty(chatter, terms, 1.0)
    assert p > 4 * 0.05 ** 2                               # a few points per interval
    # one definition for the NLP: the CasADi expression gives the same number
    W = ca.MX.sym("w", n + 3)
    f = ca.Function("P", [W], [sm.penalty(W, terms, 1.0)])
    assert float(f(chatter)) == pytest.approx(p, rel=1e-12)
    # only the arc's intervals count
    outside = w.copy()
    outside[3:3 + 5] += 1.0
    assert sm.penalty(outside, terms, 1.0) < 1e-28


def test_meshes_keep_their_arcs_on_the_same_knots():
    mesh, _idx, _n = _setup()
    fine = mesh.refined()
    assert fine.singular == ((0, 2, 10),) and fine.singular_weight == 1.0
    moved = RadauMesh(mesh.fractions, 5, (1,), mesh.singular, 1.0).with_knots(np.array([0.2]))
    assert moved.singular == mesh.singular and moved.singular_weight == 1.0
    assert hash(mesh) != hash(RadauMesh.uniform(6, 5))      # another NLP


def test_detection_needs_a_flat_switching_function_and_interior_points():
    t = np.linspace(0.0, 1.0, 41)
    u = np.where(t < 0.2, 1.0, np.where(t < 0.7, 0.3 + 0.1 * np.sin(20 * t), 0.0))[None, :]
    sigma = np.where(t < 0.2, -(0.2 - t), np.where(t < 0.7, 1e-6, t - 0.7))[None, :]
    knots = np.linspace(0.0, 1.0, 11)
    (i, a, b, f, z), = sm.detect(t, u, sigma, 1.0, [0.0], [1.0], [0], knots)
    assert i == 0 and a == pytest.approx(0.2, abs=0.013) and b == pytest.approx(0.7, abs=0.03)
    # a control that does not enter H linearly, or a bang-bang switch, has no arc
    assert sm.detect(t, u, sigma, 1.0, [0.0], [1.0], [], knots) == []
    bang = np.where(t < 0.5, 1.0, 0.0)[None, :]
    assert sm.detect(t, bang, (t - 0.5)[None, :] * 1e-3, 1.0, [0.0], [1.0], [0], knots) == []


def test_the_weight_falls_while_the_penalty_is_too_large():
    mesh, _idx, _n = _setup()
    plain = RadauMesh.uniform(6, 5)
    assert sm.next_weight(plain, 0.0, 1e-6) == sm.FIRST_WEIGHT * 1e-6
    assert sm.next_weight(mesh, 1e-9, 1e-6) == 1.0
    low = sm.next_weight(mesh, 1e-5, 1e-6)
    assert low * 1e-5 / 1.0 <= 0.5 * sm.PENALTY_SHARE * 1e-6 * (1 + 1e-12)
