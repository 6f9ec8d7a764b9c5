"""The verdict on a multi-phase answer: the certificate per phase and per junction, and
the re-simulation carried through the links.

For each phase (the single-phase functions on the phase's own data):

- the minimum principle at every collocation point with the phase's costates, and
  ``H`` constant (:func:`sstopt.solvers.certificate.certify`);
- the transversality of a free duration, ``H(tf) = -dG/dtf``, and of a free start
  time, ``dG/dt0 + dG/dtf = 0`` (so that ``H(t0) = dG/dt0``), with ``G`` the
  endpoint Lagrangian ``objective + nu^T (links, boundary)`` and ``nu`` the NLP's
  multipliers of those rows (``MultiPhaseTranscription.endpoint_derivatives``);
- the costates at both ends: those the endpoint multipliers give
  (``lambda(t0) = -dG/dx0 - mu``, ``lambda(tf) = dG/dxf + mu``, ``mu`` the bound
  multipliers) against the defect multipliers' own estimate there (at the last Radau
  point, and extrapolated to the first interval's start).

At each link ``a -> b``: the costate jump ``lambda_b(t0_b) - lambda_a(tf_a)`` of the
defect estimates against the jump the link multipliers give (zero for a continuous
state whose junction no other row involves), and, where both durations are free, the
Hamiltonian jump ``H_b - H_a = dG/dt0_b + dG/dtf_a``.  Every figure is normalised as
the single-phase certificate's (by ``S``, the scale of the Hamiltonian's terms; a
costate by ``max(max |lambda_i|, S duration / x_scale_i)``).

The re-simulation integrates phase by phase (:meth:`Solution.check` of each phase's
own form), each phase from the previous phase's re-simulated end state carried
through the link with the solution's jump, and compares the boundary functions on the
re-simulated ends.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ...problem.phases import Ends, MultiPhaseProblem
from ...solution import CHECK_RTOL, PiecewisePolynomialControl, Solution
from ...solution_phases import (
    MultiPhaseSolution,
    PhasedControl,
    PhaseSolution,
    ShiftedControl,
    concatenate,
)
from ...status import Status
from ..certificate import grid_hamiltonian
from ..direct_checks import penalty_failures, smoothing_record
from ..direct_checks import solution as phase_solution
from ..options import CertificateOptions
from ..radau import radau_points
from ..refinement import arc_control, assess
from ..verdict import Failure, standard_failures, verdict

#: A duration within this fraction (or 1e-12 s) of a bound is on it.
ON_BOUND = 1e-6

#: A phase shorter than this fraction of its typical duration (``tf_guess``) is not
#: re-simulated (an integrator cannot step over a zero-length interval): its end is its start.
ZERO_DURATION = 1e-9


def verify(problem: MultiPhaseProblem, levels, method: str, o, stop: str = ""
           ) -> MultiPhaseSolution:
    """The solution of the last level with every check, its status and message."""
    key, tr, res, _m = levels[-1]
    cert, ropt = o.certificate, o.refinement
    found = assess_phases(tr, res, ropt, cert)
    t0 = tr.t0(res.w)
    phases: dict[str, PhaseSolution] = {}
    for n, a in found.items():
        local = phase_solution(a.tr, res, method)
        local.control = arc_control(local.control, a)
        fields = {f.name: getattr(local, f.name) for f in dataclasses.fields(Solution)}
        fields.update(t=local.t + t0[n], control=ShiftedControl(local.control, t0[n]))
        phases[n] = PhaseSolution(**fields, t0=t0[n], name=n)
    change = abs(res.objective - levels[-2][2].objective) if len(levels) > 1 else math.inf
    worst_error = max(a.error.worst for a in found.values())
    converged = bool(change < ropt.objective_tol and worst_error <= ropt.tol and not stop)
    sol = _assemble(problem, phases, method, res)
    sol.checks.update(
        nlp_status=res.return_status, mesh_change=change, mesh_error=worst_error,
        mesh_converged=converged,
        mesh_reason="" if converged else (
            f"the mesh did not converge ({stop + ', ' if stop else ''}estimated error "
            f"{worst_error:.1e}, tolerance {ropt.tol:.0e}; last objective change "
            f"{change:.1e}, tolerance {ropt.objective_tol:.0e})"))
    sol.info.update(meshes=[sum(m.intervals for m in lv[3].values()) for lv in levels],
                    phase_meshes={n: v.mesh.intervals for n, v in tr.views.items()},
                    degree=o.degree)
    if not res.success:
        sol.status = Status.NOT_CONVERGED
        sol.message = (f"IPOPT stopped with {res.return_status} after {res.iterations} "
                       f"iterations; try another initial_guess for the phases, or a warm "
                       f"start from a neighbouring solution.")
        if problem.failure_hint:
            sol.message += f" {problem.failure_hint}"
        return sol
    sol.checks["minimum_principle"] = certificate(problem, tr, res, found, cert)
    sol.checks.update(resimulation(problem, phases))
    collapsed = collapsed_durations(problem, tr, res)
    sol.checks["durations_at_lower_bound"] = collapsed
    tol = o.tolerances
    mp = sol.checks["minimum_principle"]
    intervals = ", ".join(f"{n} {v.mesh.intervals}" for n, v in tr.views.items())
    v = verdict(standard_failures(sol.checks, tol) + smoothing_failures(tr, res, sol, ropt),
                success=(
        f"Optimal: IPOPT converged on one NLP of {len(phases)} phases (intervals: "
        f"{intervals}; degree {o.degree}); estimated mesh error {worst_error:.1e}, mesh "
        f"change {change:.1e}, re-simulation through the links "
        f"{sol.checks['resim_max_scaled_error']:.1e} (relative, at least in state scales), "
        f"necessary conditions on every phase and junction violated by at most "
        f"{mp['worst']:.1e}."))
    sol.status, sol.message = v.status, v.message
    for n in collapsed:
        lower = problem.phase(n).duration_lower
        sol.message += (f" The duration of phase {n} collapsed to its lower bound ({lower:g} s): "
                        f"the optimum does not fly it (raise duration_lower if it must be "
                        f"flown).")
    return sol


def assess_phases(tr, res, ropt, cert) -> dict:
    """Every phase of a solved level assessed, its singular arcs smoothed on the next mesh
    (the NLP carries each phase's smoothing: :mod:`sstopt.solvers.singular_mesh`)."""
    return {n: assess(v, res, ropt, cert, smooth_singular=True) for n, v in tr.views.items()}


def smoothing_failures(tr, res, sol: MultiPhaseSolution, ropt) -> list[Failure]:
    """``checks["singular_smoothing"]`` of a level whose phases have smoothed singular arcs
    (``{phase: {"arcs": [[control, t_start, t_end]], "weight"}}`` on the problem's clock,
    and ``"penalty"``, the NLP's whole smoothing term), and a failure when that penalty,
    which bounds what the smoothing costs the objective to first order
    (:mod:`sstopt.solvers.singular_mesh`), exceeds ``refinement.objective_tol``."""
    marked = {n: v.mesh for n, v in tr.views.items() if v.mesh.singular}
    if not marked:
        return []
    pen = float(res.penalty)
    t0 = tr.t0(res.w)
    sol.checks["singular_smoothing"] = {
        "phases": {n: smoothing_record(mesh, t0[n], sol.phases[n].duration)
                   for n, mesh in marked.items()},
        "penalty": pen}
    return penalty_failures(pen, ropt.objective_tol)


def _assemble(problem, phases, method, res) -> MultiPhaseSolution:
    t, x, u, lam, states, controls = concatenate(phases)
    first = next(iter(phases.values()))
    rows = tuple(tuple(controls.index(c) for c in ph.problem.control_names)
                 for ph in phases.values())
    control = PhasedControl(tuple(ph.t0 for ph in phases.values()),
                            tuple(ph.control for ph in phases.values()), rows, len(controls))
    return MultiPhaseSolution(
        problem=problem, method=method, status=Status.NOT_CONVERGED, message="", t=t, x=x, u=u,
        control=control, objective=res.objective, costates=lam,
        parameter_sensitivity=dict(first.parameter_sensitivity),
        constraint_multipliers={}, info={"nlp_status": res.return_status},
        phases=phases, state_names=states, control_names=controls)


def certificate(problem, tr, res, found, cert: CertificateOptions) -> dict[str, Any]:
    """The minimum principle on every phase and the conditions at every end and junction.

    Returns the single-phase certificate's keys (``passed``, ``worst``, ``where``,
    ``reason``) over all of them, with ``phases`` (each phase's
    :func:`~sstopt.solvers.certificate.certify` figures and its end conditions) and
    ``junctions`` (each link's costate and Hamiltonian jumps).
    """
    dG = tr.endpoint_derivatives(res.w, res.lam_g[tr.g_end])
    t0 = tr.t0(res.w)
    per_phase: dict[str, Any] = {}
    ends: dict[str, dict[str, Any]] = {}
    items: list[tuple[float, str, str]] = []        # (value, where, reason)
    for n, a in found.items():
        form, nodes = a.tr.problem, a.nodes
        dur = nodes.tf
        free_d = _inside(dur, form.tf_lower, form.tf_upper)
        a.nodes = dataclasses.replace(nodes, t=nodes.t + t0[n], tf_free=free_d,
                                      dphi_dtf=float(dG[n]["tf"]))
        a._certificate = None
        c = a.certificate
        S = c["H_scale"]
        pv = np.asarray(form.parameter_values, float)
        H = np.asarray(grid_hamiltonian(form, a.nodes.x, a.nodes.u, a.nodes.lam, pv)).ravel()
        lam_kkt = a.tr.mesh_costates(res) / np.asarray(form.x_scale, float)[:, None]
        lam_def = {"t0": _extrapolated_start(a.tr, a.nodes.lam), "tf": a.nodes.lam[:, -1]}
        ref = np.maximum(np.max(np.abs(a.nodes.lam), axis=1),
                         S * max(dur, 1e-300) / np.asarray(form.x_scale, float))
        ref = np.where(ref > 0, ref, 1.0)
        e_start = np.abs(lam_kkt[:, 0] - lam_def["t0"]) / ref
        e_end = np.abs(lam_kkt[:, -1] - lam_def["tf"]) / ref
        rec = {**c, "costate_start": float(e_start.max()), "costate_end": float(e_end.max()),
               "H_median": float(np.median(H))}
        rec["flown"] = not (form.tf_lower == 0.0 and dur <= ON_BOUND * max(form.tf_guess, 1.0))
        if rec["flown"]:    # a phase of zero duration has no interior where u minimises H
            items.append((c["worst"], f"phase {n}: {c['where']}",
                          f"phase {n}: {c.get('reason', '')}"))
            items.append((rec["costate_start"], f"phase {n}: costates at its start",
                          f"phase {n}: the costates at its start disagree with the endpoint "
                          f"multipliers"))
            items.append((rec["costate_end"], f"phase {n}: costates at its end",
                          f"phase {n}: the costates at its end disagree with the endpoint "
                          f"multipliers"))
        if _inside(t0[n], *problem.phase(n).t0_bounds):
            rec["start_transversality"] = float(abs(dG[n]["t0"] + dG[n]["tf"]) / S)
            items.append((rec["start_transversality"], f"phase {n}: start time",
                          f"phase {n}: dG/dt0 + dG/dtf is not zero (free start time)"))
        per_phase[n] = rec
        ends[n] = {"lam_kkt": lam_kkt, "lam_def": lam_def, "H": rec["H_median"], "S": S,
                   "ref": ref, "free_d": free_d}
    junctions = []
    for lk in problem.links:
        a, b = ends[lk.a], ends[lk.b]
        m = problem.state_map(lk)
        ib, ia = list(m), list(m.values())
        jump_def = b["lam_def"]["t0"][ib] - a["lam_def"]["tf"][ia]
        jump_kkt = b["lam_kkt"][ib, 0] - a["lam_kkt"][ia, -1]
        ref = np.maximum(b["ref"][ib], a["ref"][ia])
        rec = {"link": f"{lk.a} -> {lk.b}",
               "costate_jump": float(np.max(np.abs(jump_def - jump_kkt) / ref, initial=0.0)),
               "costate_jump_values": (jump_kkt).tolist()}
        items.append((rec["costate_jump"], f"junction {lk.a} -> {lk.b}: costate jump",
                      f"junction {lk.a} -> {lk.b}: the costate jump differs from the link "
                      f"multipliers'"))
        if a["free_d"] and b["free_d"]:
            S = max(a["S"], b["S"])
            want = float(dG[lk.b]["t0"] + dG[lk.a]["tf"])
            rec["hamiltonian_jump"] = float(abs(b["H"] - a["H"] - want) / S)
            items.append((rec["hamiltonian_jump"], f"junction {lk.a} -> {lk.b}: H jump",
                          f"junction {lk.a} -> {lk.b}: the Hamiltonian jump differs from "
                          f"dG/dt0_b + dG/dtf_a (free junction time)"))
        junctions.append(rec)
    worst, where, reason = max(items, key=lambda it: it[0]) if items else (0.0, "", "")
    out = {"passed": bool(worst <= cert.tol), "worst": float(worst), "where": where,
           "tol": cert.tol, "phases": per_phase, "junctions": junctions}
    if not out["passed"]:
        out["reason"] = reason
    return out


def _inside(v: float, lo: float, hi: float) -> bool:
    """Whether ``v`` is strictly inside ``[lo, hi]`` (not on a bound, not fixed)."""
    tol = ON_BOUND * max(abs(v), 1.0)
    return bool(v > lo + tol and v < hi - tol)


def _extrapolated_start(view, lam: np.ndarray) -> np.ndarray:
    """The defect costates of the first interval's Radau points extrapolated to its start."""
    d = view.mesh.degree
    c = radau_points(d)
    if d == 1:
        return lam[:, 0].copy()
    weights = np.ones(d)
    for j in range(d):
        for r in range(d):
            if r != j:
                weights[j] *= (0.0 - c[r]) / (c[j] - c[r])
    return lam[:, :d] @ weights


def resimulation(problem: MultiPhaseProblem, phases: dict[str, PhaseSolution]) -> dict:
    """Re-simulate phase by phase through the links (the module docstring).

    Returns ``resim_max_scaled_error`` and ``resim_max_rel_error`` over every phase and
    the boundary functions, ``phases`` (each phase's :meth:`Solution.check` figures) and
    ``resim_boundary_errors``.
    """
    sim_end: dict[str, np.ndarray] = {}
    sim_start: dict[str, np.ndarray] = {}
    per: dict[str, Any] = {}
    for n in problem.order:
        ph = phases[n]
        x0 = ph.x[:, 0].copy()
        for lk in problem.incoming(n):
            prev = phases[lk.a]
            for i, j in problem.state_map(lk).items():
                x0[i] = sim_end[lk.a][j] + (ph.x[i, 0] - prev.x[j, -1])
        sim_start[n] = x0
        scale = np.asarray(ph.problem.x_scale, float)
        if ph.duration <= ZERO_DURATION * ph.problem.tf_guess:
            # a collapsed phase is not flown: its end is its start
            sim_end[n] = x0
            err = float(np.max(np.abs(ph.x[:, -1] - x0) / scale))
            per[n] = {"resim_success": True, "resim_max_scaled_error": err,
                      "resim_max_rel_error": err, "resim_skipped": "zero duration"}
            continue
        local = ph.local()
        local.problem = dataclasses.replace(ph.problem, x0=tuple(map(float, x0)), x0_lower=None,
                                            x0_upper=None)
        local.checks = {}
        sim = local.resimulate(rtol=CHECK_RTOL, t_eval=local.t)
        ok = bool(sim.success and sim.y.shape[1] == local.t.size)
        sim_end[n] = sim.y[:, -1] if ok else np.full(ph.x.shape[0], np.nan)
        per[n] = local.check()
    errs = {}
    if problem.n_boundary:
        sol_e = {n: Ends(ph.t[0], ph.t[-1], ph.x[:, 0], ph.x[:, -1]) for n, ph in phases.items()}
        sim_e = {n: Ends(ph.t[0], ph.t[-1], sim_start[n], sim_end[n])
                 for n, ph in phases.items()}
        here, there = _boundary(problem, sol_e), _boundary(problem, sim_e)
        errs = {name: float(abs(there[k] - here[k]) / problem.boundary_scale[k])
                for k, name in enumerate(problem.boundary_names)}
    scaled = [per[n].get("resim_max_scaled_error", math.inf) for n in per]
    rel = [per[n].get("resim_max_rel_error", math.inf) for n in per] + list(errs.values())
    return {"phases_resim": per, "resim_boundary_errors": errs,
            "resim_max_scaled_error": float(max(scaled)), "resim_max_rel_error": float(max(rel)),
            "resim_success": all(per[n].get("resim_success", False) for n in per)}


def _boundary(problem: MultiPhaseProblem, ends) -> np.ndarray:
    import casadi as ca  # noqa: PLC0415

    value = problem.boundary(ends, np.asarray(problem.parameter_values, float))
    if isinstance(value, ca.DM | ca.SX | ca.MX):
        return np.asarray(ca.evalf(value), float).ravel()
    return np.asarray([float(v) for v in np.atleast_1d(np.asarray(value, dtype=object))])


def collapsed_durations(problem, tr, res) -> list[str]:
    """The phases whose duration sits on its (positive or zero) lower bound, being free."""
    out = []
    for n, v in tr.views.items():
        form = v.problem
        dur = float(res.w[v.layout.idx_duration] * form.tf_guess)
        if form.tf_lower < form.tf_upper and dur <= form.tf_lower + ON_BOUND * max(
                abs(form.tf_lower), form.tf_guess):
            out.append(n)
    return out


def unsolved(problem: MultiPhaseProblem, method: str, status: Status, message: str
             ) -> MultiPhaseSolution:
    """An answer no solve produced: the status and message alone."""
    control = PiecewisePolynomialControl((0.0,), ((( 0.0,),),))
    return MultiPhaseSolution(problem=problem, method=method, status=status, message=message,
                              t=np.zeros(1), x=np.zeros((0, 1)), u=np.zeros((0, 1)),
                              control=control, objective=math.nan)


__all__ = ["certificate", "collapsed_durations", "resimulation", "unsolved", "verify"]
