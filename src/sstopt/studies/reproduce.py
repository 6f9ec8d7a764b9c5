"""``sstopt reproduce``: the seed's whole study, end to end, and more.

Stages (each timed in ``results.json["timing_s"]``; they overlap: every task is
a node of one graph, :func:`study_nodes`, and starts as soon as the solutions it
needs are done, the longest chain of work first):

1. ``baselines``: the baseline, heat-unconstrained and heat-limited, from cold starts.
2. ``studies``: in parallel, every warm-started solve of the study:
   the configuration matrix (walks from the baseline, seed appendix B.2),
   finite-difference re-solves that check the adjoint sensitivities, the
   carpet grid, and the payload / heat-load trade curve out to its frontier
   (the minimum heat load, :mod:`sstopt.studies.trade`).
3. ``indirect``: the seed's shooting method polishes both baselines (Figure 6,
   lambda_Q), when the indirect solver is available.
4. ``figures`` and ``report`` (by :mod:`sstopt.report.study`, which the command
   line calls; this module computes and writes nothing): Figures 2-13, rendered
   by extra nodes of the same graph (:func:`sstopt.report.study.figure_nodes`)
   while the solves go on, ``report.md``, ``report.html``, ``results.json``.

Every result is a pure function of its inputs, so ``--jobs N`` changes the
wall time only.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..ascent import VEHICLE_PARAMETERS, case_of
from ..config.case import Case
from ..config.loader import case_to_dict, case_with
from ..dotted import get_dotted
from ..solution import Solution
from ..solvers import kernels, solve
from . import switch_trade as orbit_trade
from .matrix import (
    CONFIGS,
    HEAT_CASES,
    config_case,
    efficiency_sensitivities,
    payload_sensitivities,
    table2_row,
    trajectory_averages,
)
from .parallel import Node, Progress, run_graph
from .table1 import initial_efficiency, table1
from .trade import frontier_solve, merge_trade, trade_from_frontier, trade_from_top
from .walk import walk

#: Relative step of the finite-difference re-solves that check dW/dp.
FD_RELATIVE_STEP = 0.01

#: Carpet grid: C3 factors (SFC0 levels) and C_D0 values ((L/D)0 levels).
CARPET_C3_FACTORS = (1.0, 29.0 / 30.0, 28.0 / 30.0, 0.9)
CARPET_CD0 = (0.024, 0.016, 0.008, 0.0)

# ---------------------------------------------------------------------------
# Tasks (top-level functions: they run in worker processes)
# ---------------------------------------------------------------------------
def _task_cold(case: Case) -> Solution:
    return solve(case)


def _task_walk(start: Solution, target: Case) -> tuple[Solution, list[dict]]:
    res = walk(start, target)
    return res.solution, res.log


def _task_fd(start: Solution, key: str, step: float) -> tuple[float, float, str]:
    """Central difference of W(tf) (lb) in parameter ``key``: (dW/dp, h, statuses)."""
    case = case_of(start)
    p0 = float(get_dotted(case, key))
    h = step * abs(p0) if p0 != 0 else step
    out = []
    for sign in (+1.0, -1.0):
        s = solve(case_with(case, {key: p0 + sign * h}), guess=start)
        out.append(s)
    W = [s.x[3, -1] for s in out]
    statuses = ",".join(s.status for s in out)
    return (W[0] - W[1]) / (2 * h), h, statuses


def carpet_case(base: Case, cd0: float, factor: float) -> Case:
    """The carpet point ``(C_D0, C3 factor)`` of the baseline case ``base``."""
    c3_base = base.vehicle.propulsion.C3_per_ft
    return case_with(base, {"vehicle.aero.CD0": cd0,
                            "vehicle.propulsion.C3_per_ft": c3_base * factor})


def _task_carpet_column(start: Solution, heat: str, cd0: float,
                        first: Solution | None = None) -> list[dict]:
    """One C_D0 column of the carpet grid, walking C3 down from the baseline value.

    ``first``: the solution of the column's first point when the matrix has
    solved that very case already (the baseline itself, or the high-L/D walk
    from the baseline: :func:`_matrix_config`).
    """
    rows = []
    current = start
    for factor in CARPET_C3_FACTORS:
        target = carpet_case(case_of(start), cd0, factor)
        if first is not None and factor == 1.0:
            sol = first
        else:
            sol = walk(current, target).solution
        eff = initial_efficiency(target)
        rows.append({"heat": heat, "CD0": cd0, "C3_factor": factor, "SFC0": eff["SFC0"],
                     "TW0": eff["TW0"], "LD0": eff["LD0"], "TWxLD0": eff["TW0"] * eff["LD0"],
                     "W_ratio": float(sol.x[3, -1] / target.vehicle.W0_lb),
                     "status": sol.status})
        if sol.success:
            current = sol
    return rows


# ---------------------------------------------------------------------------
def _task_polish(sol: Solution) -> Solution:
    """The seed's indirect method on a direct optimum: the polish stage of method "auto".

    ``sol`` is the direct optimum itself, so the direct stage of "auto" (a
    warm start from ``sol``, which lands on ``sol`` again: W(tf)/W0 within
    5e-11) is not run again.
    """
    from ..solvers.driver import AutoOptions, AutoSolver, guarded

    case = case_of(sol)
    options = case.solver_options(AutoOptions) if case is not None else AutoOptions()
    return guarded(lambda: AutoSolver(options).polish(sol), sol.problem, AutoSolver.method)


def _task_lambda_q(unconstrained_case: Case, con: Solution) -> Solution | None:
    """The seed's search for lambda_Q = 0 over C_Q from the polished heat-limited optimum.

    None when that polish did not succeed by the indirect method.
    """
    from ..ascent import ascent_problem
    from ..solvers import indirect

    if not con.success or con.method == "direct":
        return None
    return indirect.search_lambda_q_zero(ascent_problem(unconstrained_case), con)


#: Estimated CPU seconds of each kind of task (the order of the timings a
#: ``sstopt reproduce --jobs 2`` run writes to results.json, warm compile caches); they
#: only order the ready tasks (the longest chain of work first: the
#: frontier and the walk up from it, then the unconstrained baseline and the walk down
#: from it, then the heat-limited baseline, its polish and the lambda_Q search).
TASK_COST_S = {"base": 0.2, "frontier": 1.5, "trade_low": 1.6, "trade_top": 1.6,
               "config": 0.07, "carpet": 0.2, "fd": 0.07, "polish": 0.1, "lambda_q": 1.4}


def base_name(heat: str) -> str:
    """Node name of the baseline solve of heat case ``heat``."""
    return f"base:{heat}"


def polish_name(heat: str) -> str:
    """Node name of the indirect polish of the baseline of ``heat``."""
    return f"polish:{heat}"


def carpet_names() -> list[str]:
    """Node names of the carpet columns (heat case by heat case, C_D0 levels in order)."""
    return [f"carpet:{h}:{i}" for h in HEAT_CASES for i in range(len(CARPET_CD0))]


TRADE_NAMES = ("trade_top", "trade_low")


def carpet_rows(values: dict[str, Any]) -> dict[str, list[dict]]:
    """``{heat: rows}`` of the carpet grid from the finished nodes."""
    out: dict[str, list[dict]] = {h: [] for h in HEAT_CASES}
    for name in carpet_names():
        out[name.split(":")[1]].extend(values[name])
    return out


def heat_trade(values: dict[str, Any]) -> list[dict]:
    """The payload / heat-load trade points from the finished nodes (both walks merged)."""
    return merge_trade(values["trade_top"], values["trade_low"][1])


def study_nodes(indirect_available: bool = True) -> dict[str, Node]:
    """Every task of the study as a graph: what each needs, its estimated cost and its stage.

    The frontier (minimum heat load) needs no other solve, so it starts with
    the baselines; every walk starts from the baseline of its heat case; the
    indirect polish of each baseline runs beside the studies.
    """
    heats = list(HEAT_CASES)
    unc = base_name("unconstrained")
    n: dict[str, Node] = {}
    for h in heats:
        n[base_name(h)] = Node(_task_cold, (config_case("baseline", h),),
                               cost=TASK_COST_S["base"], group="baselines")
    n["frontier"] = Node(frontier_solve, (config_case("baseline", "unconstrained"),),
                         cost=TASK_COST_S["frontier"], group="studies")
    n["trade_low"] = Node(trade_from_frontier, lambda v: (v[unc], v["frontier"]),
                          (unc, "frontier"), TASK_COST_S["trade_low"], "studies")
    n["trade_top"] = Node(trade_from_top, lambda v: (v[unc],), (unc,),
                          TASK_COST_S["trade_top"], "studies")
    for h in heats:
        b = base_name(h)
        for cfg in CONFIGS:
            if cfg != "baseline":
                target = config_case(cfg, h)
                n[f"config:{h}:{cfg}"] = Node(
                    _task_walk, lambda v, b=b, c=target: (v[b], c), (b,),
                    TASK_COST_S["config"], "studies")
        for i, cd0 in enumerate(CARPET_CD0):
            same = _matrix_config(carpet_case(config_case("baseline", h), cd0, 1.0), h)
            node = {None: None, "baseline": b}.get(same, f"config:{h}:{same}")
            n[f"carpet:{h}:{i}"] = Node(
                _task_carpet_column, lambda v, b=b, h=h, c=cd0, f=node:
                (v[b], h, c, None if f is None else (v[f] if f == b else v[f][0])),
                (b,) if node in (None, b) else (b, node), TASK_COST_S["carpet"], "studies")
        for key in VEHICLE_PARAMETERS:
            n[f"fd:{h}:{key}"] = Node(_task_fd, lambda v, b=b, k=key: (v[b], k, FD_RELATIVE_STEP),
                                      (b,), TASK_COST_S["fd"], "studies")
        if indirect_available:
            n[polish_name(h)] = Node(_task_polish, lambda v, b=b: (v[b],), (b,),
                                     TASK_COST_S["polish"], "indirect")
    if indirect_available:
        con = polish_name("constrained")
        unc_case = config_case("baseline", "unconstrained")
        n["lambda_q"] = Node(_task_lambda_q, lambda v: (unc_case, v[con]), (con,),
                             TASK_COST_S["lambda_q"], "indirect")
    return n


def _matrix_config(case: Case, heat: str) -> str | None:
    """The configuration of the matrix whose case (in ``heat``) is ``case``, but for its name.

    Such a carpet point is the same walk from the same baseline as the
    configuration's, or (the baseline) its start: it is not solved twice.
    """
    flat = {k: v for k, v in case_to_dict(case, flat=True).items() if k != "name"}
    for cfg in CONFIGS:
        other = case_to_dict(config_case(cfg, heat), flat=True)
        if {k: v for k, v in other.items() if k != "name"} == flat:
            return cfg
    return None


@dataclass
class Study:
    """What :func:`run_study` computed: the results dict and the solutions behind it.

    Attributes
    ----------
    results : dict
        The content of ``results.json`` (JSON-safe after :func:`~sstopt.io.json_safe`).
    solutions : dict
        ``{heat: {CFG: Solution}}`` of the configuration matrix.
    base : dict
        ``{heat: Solution}``: the baselines from cold starts.
    indirect : dict
        ``{heat: Solution}``: the indirect polish of each baseline (may be empty).
    outputs : dict
        The values of the extra nodes given to :func:`run_study` (e.g. figure paths).
    """

    results: dict
    solutions: dict[str, dict[str, Solution]]
    base: dict[str, Solution]
    indirect: dict[str, Solution] = field(default_factory=dict)
    outputs: dict[str, Any] = field(default_factory=dict)


def _indirect_available() -> str | None:
    """None when the indirect solver imports, else why not."""
    try:
        from ..solvers import indirect  # noqa: F401
    except ImportError as exc:
        return str(exc)
    return None


def run_study(jobs: int = 1, progress: bool = True,
              extra: Mapping[str, Node] | None = None) -> Study:
    """Run the seed's study and return it; nothing is written (the report renders it).

    ``jobs`` worker processes run the tasks of :func:`study_nodes` (and the
    ``extra`` nodes, e.g. the report's figures, which may depend on them), each
    as soon as what it needs is done; the numbers do not depend on ``jobs``.
    ``results["timing_s"]`` holds each stage's wall time (from its first task's
    start to its last task's end; the stages overlap) and
    ``results["timing_cpu_s"]`` its CPU seconds.
    """
    t_all = time.perf_counter()
    why_not = _indirect_available()
    nodes = study_nodes(indirect_available=why_not is None)
    nodes.update(extra or {})
    bar = Progress(len(nodes), "reproduce", enabled=progress)
    kernels.expect_many_solves()          # its 53 NLPs pay for their kernels at once
    run = run_graph(nodes, jobs, bar)
    v = run.values
    timing = run.group_wall_s(nodes)
    cpu = run.group_cpu_s(nodes)

    heats = list(HEAT_CASES)
    base = {h: v[base_name(h)] for h in heats}
    solutions: dict[str, dict[str, Solution]] = {
        h: {"baseline": base[h], **{cfg: v[f"config:{h}:{cfg}"][0] for cfg in CONFIGS
                                    if cfg != "baseline"}} for h in heats}
    walks = {h: {cfg: v[f"config:{h}:{cfg}"][1] for cfg in CONFIGS if cfg != "baseline"}
             for h in heats}
    fd = {h: {key: v[f"fd:{h}:{key}"] for key in VEHICLE_PARAMETERS} for h in heats}
    frontier, _low = v["trade_low"]
    indirect = (_indirect_summary(base, v) if why_not is None
                else {"summary": {"available": False, "reason": why_not}})

    # Tables ---------------------------------------------------------------------
    t1 = table1()
    W0 = case_of(base["unconstrained"]).vehicle.W0_lb
    table2 = {h: {cfg: table2_row(solutions[h][cfg]) for cfg in CONFIGS} for h in heats}
    averages = {h: {cfg: trajectory_averages(solutions[h][cfg]) for cfg in CONFIGS}
                for h in heats}
    tables34 = {h: {cfg: {k: averages[h][cfg][k] for k in ("LD", "TW", "SFC", "dEdWf")}
                    for cfg in CONFIGS} for h in heats}
    sens = payload_sensitivities(table2, t1, W0)
    sens["constrained"]["S4_Q_local"] = _local_s4(base["constrained"])
    eff_sens = efficiency_sensitivities(tables34, t1)
    adjoint = {h: _adjoint_table(base[h], fd[h]) for h in heats}
    results_json = {
        "table1": t1,
        "table2": table2,
        "sensitivities": sens,
        "table3": tables34["unconstrained"],
        "table4": tables34["constrained"],
        "efficiency_sensitivities": eff_sens,
        "trajectory_averages": averages,
        "adjoint_sensitivities": adjoint,
        "heat_trade": heat_trade(v),
        "heat_frontier": frontier,
        "carpet": carpet_rows(v),
        "baseline": {h: base[h].summary() for h in heats},
        "walks": walks,
        "indirect": indirect.get("summary", {}),
        "jobs": jobs,
        "timing_s": timing,
        "timing_cpu_s": cpu,
    }
    if orbit_trade.TRADE_NODE in v:     # the to-orbit switch trade, when its node was given
        results_json["switch_trade"] = orbit_trade.switch_trade(v)
    timing["total"] = time.perf_counter() - t_all
    return Study(results=results_json, solutions=solutions, base=base,
                 indirect=indirect.get("solutions", {}),
                 outputs={k: v[k] for k in (extra or {})})


def _local_s4(sol: Solution) -> float | None:
    """Local S4 at the heat-limited optimum: lb of W(tf) per percent of Q_f, from the multiplier.

    ``dW/dQ_f = -W0 dJ/dC_Q / K_Q`` with ``dJ/dC_Q`` the multiplier of
    ``Q(tf) <= C_Q``; times ``Q_f / 100``.
    """
    mult = sol.constraint_multipliers.get("Q")
    if mult is None or not sol.success:
        return None
    W0 = case_of(sol).vehicle.W0_lb
    C_Q = float(sol.x[4, -1])
    return float(-W0 * mult * C_Q / 100.0)


def _adjoint_table(sol: Solution, fd: dict[str, tuple]) -> dict[str, dict]:
    """dW(tf)/dp (lb per unit of p) from the NLP multipliers, beside the finite differences."""
    W0 = case_of(sol).vehicle.W0_lb
    table = {}
    for key in VEHICLE_PARAMETERS:
        adj = -W0 * sol.parameter_sensitivity.get(key, math.nan)
        fd_val, h, statuses = fd.get(key, (math.nan, math.nan, ""))
        p0 = float(get_dotted(case_of(sol), key))
        table[key] = {
            "value": p0,
            "dW_dp_adjoint": adj,
            "dW_dp_finite_difference": fd_val,
            "fd_step": h,
            "fd_status": statuses,
            "rel_difference": (adj - fd_val) / fd_val if fd_val not in (0.0,) and
            math.isfinite(fd_val) else math.nan,
            "lb_per_percent": adj * p0 / 100.0,
        }
    return table


def _indirect_summary(base: dict[str, Solution], values: dict[str, Any]) -> dict:
    """The seed's method on both baselines: the polish, and the lambda_Q = 0 search (A.2).

    The search starts from the heat-limited optimum (C_Q = 66.56) and moves
    C_Q until the constant adjoint lambda_Q vanishes: the heat-unconstrained
    optimum, which the seed found near C_Q = 142 with lambda_Q of order 1e-7.
    """
    out: dict[str, Any] = {"solutions": {}, "summary": {"available": True}}
    for h, sol in base.items():
        pol = values[polish_name(h)]
        out["solutions"][h] = pol
        sm = pol.summary()
        out["summary"][h] = {"status": sm["status"], "method": sm["method"],
                             "message": sm["message"], "W_ratio": sm["W_ratio"],
                             "direct_W_ratio": sol.summary()["W_ratio"],
                             "lambda_Q": pol.info.get("lambda_Q"), "C_Q": sm["Q"]}
    found = values.get("lambda_q")
    if found is not None:
        con = out["solutions"]["constrained"]
        sm = found.summary()
        out["summary"]["lambda_Q_search"] = {
            "status": sm["status"], "message": sm["message"], "start_C_Q": float(con.x[4, -1]),
            "C_Q": sm["Q"], "heat_load_BTU_ft2": sm["heat_load_BTU_ft2"],
            "lambda_Q": found.info.get("lambda_Q"), "W_ratio": sm["W_ratio"],
            "direct_unconstrained_W_ratio": base["unconstrained"].summary()["W_ratio"],
            "path": found.info.get("lambda_Q_search", [])}
    return out


__all__ = ["TASK_COST_S", "TRADE_NAMES", "Study", "base_name", "carpet_names", "carpet_rows",
           "heat_trade", "polish_name", "run_study", "study_nodes"]
