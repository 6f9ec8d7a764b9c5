"""The switch trade of the to-orbit mission (a study; its figure and report section are
:mod:`sstopt.report.orbit`): mass in orbit against a forced switch Mach number.

For each Mach number of :data:`TRADE_MACHS` the to-orbit preset is solved with the switch
forced there (``mission.switch.mach_min = mach_max``, the altitude free within the switch
altitudes), beside the free optimum, whose sensitivities ``dW_orbit/dp`` to the seed's
vehicle constants come from the multipliers of its NLP (``-W0 dJ*/dp``, no re-solve).
The trade is a set of tasks of ``sstopt reproduce --switch-trade``'s graph
(:func:`trade_nodes`): the free optimum, and the forced points in two chains of warm starts
(:func:`chains`: down from the free optimum, up from a cold start at the lowest Mach
number) that run in parallel; each task returns a JSON-safe row and the solution that
warm-starts the next point, so it runs in a worker process too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ..config.case import Case
from ..config.loader import case_with, load_case
from ..io import json_safe

#: Forced switch Mach numbers of the trade (Mach 8 to 24; a switch at Mach 25 is above the
#: orbit's energy in this model, where the rocket, which only adds energy, cannot go:
#: docs/model.md section 10.6).
TRADE_MACHS: tuple[float, ...] = (8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0, 24.0)

#: The preset the trade flies.
TRADE_PRESET = "to-orbit"

#: Name of the trade's node in the study's graph.
TRADE_NODE = "orbit:switch_trade"

#: Estimated seconds of one trade solve (the graph's scheduling hint).
TRADE_COST_S = 8.0


def forced_switch_case(case: Case, mach: float) -> Case:
    """``case`` with the switch forced at Mach ``mach``."""
    return case_with(case, {"mission.switch.mach_min": float(mach),
                            "mission.switch.mach_max": float(mach)})


def _row(case: Case, sol, mach: float | None) -> dict[str, Any]:
    from ..orbit.outputs import summary  # noqa: PLC0415  (numerical: on demand)

    s = summary(case, sol)
    row = {"mach_forced": mach, "status": sol.status,
           "certified": bool(sol.status == "optimal"
                             and sol.checks.get("minimum_principle", {}).get("passed", False)),
           "W_orbit_ratio": s.get("W_orbit_ratio"), "payload_orbit_lb": s.get("payload_orbit_lb")}
    sw = s.get("switch") or {}
    row.update({f"switch_{k}": sw.get(k) for k in ("mach", "h_ft", "t_s", "q_psf", "W_lb")})
    row["rocket_ideal_dv_fps"] = (s.get("delta_v_fps") or {}).get("ideal")
    row["solve_s"] = float(sol.timings.get("total", math.nan))
    row["message"] = sol.message
    return row


def _solve(case: Case, start):
    """Solve ``case`` warm-started from ``start`` (a certified neighbour, or None): the
    multi-phase solver follows a warm start that does not end optimal by its cold starts
    itself (:class:`~sstopt.solvers.multiphase.direct.MultiPhaseDirect`)."""
    import sstopt  # noqa: PLC0415

    return sstopt.solve(case, method="direct", guess=start)


def free_point() -> tuple[dict[str, Any], Any]:
    """The free optimum of the preset: ``(its row with the sensitivities, its solution)``.

    ``dW_orbit_dp`` (lb per unit of p) is ``-W0 dJ*/dp`` from the NLP's multipliers for
    every parameter of the to-orbit NLP (the seed's vehicle constants and the rocket's);
    ``S_lb_per_percent`` the same per percent of ``p`` (the form of the seed's S1-S4, lb
    of weight in orbit per percent: S1's L/D is ``CD0``'s, S2's T/W ``C1``/``Ae0``/the
    rocket thrust's, S3's SFC ``C3_per_ft``'s and the specific impulse's);
    ``S4_Q_local_lb_per_percent`` the heat-load analogue, ``-W0 dJ*/dC_Q`` per percent of the
    flown heat load (``W0 lambda_Q(0) Q_f / 100``: zero, up to the NLP's tolerance, without an
    active heat-load limit).
    """
    base = load_case(TRADE_PRESET)
    sol = _solve(base, None)
    row = _row(base, sol, None)
    W0 = base.vehicle.W0_lb
    values = dict(zip(sol.problem.parameter_names, sol.problem.parameter_values, strict=True))
    dW = {k: -W0 * float(v) for k, v in (sol.parameter_sensitivity or {}).items()}
    W_orbit = row["W_orbit_ratio"] * W0 if row["W_orbit_ratio"] else math.nan
    row["dW_orbit_dp"] = dW
    row["dlnW_orbit_dlnp"] = {k: v * values[k] / W_orbit for k, v in dW.items()}
    row["S_lb_per_percent"] = {k: v * values[k] / 100.0 for k, v in dW.items()}
    row["S4_Q_local_lb_per_percent"] = _local_s4(sol)
    return json_safe(row), (sol if sol.status == "optimal" else None)


def _local_s4(sol) -> float | None:
    """``W0 lambda_Q(0) Q_f / 100``: lb of weight in orbit per percent of the heat load."""
    from ..ascent.limits import IQ  # noqa: PLC0415

    if sol.status != "optimal" or not sol.phases:
        return None
    first, last = next(iter(sol.phases.values())), next(reversed(sol.phases.values()))
    W0 = sol.problem.meta["case"].vehicle.W0_lb
    return float(W0 * first.costates[IQ, 0] * last.x[IQ, -1] / 100.0)


def forced_point(mach: float, start) -> tuple[dict[str, Any], Any]:
    """The preset with the switch forced at ``mach``, warm-started from ``start`` (a
    certified neighbour's solution, or None: a cold start): ``(its row, the solution that
    starts the next point)`` (this one when certified, else ``start``)."""
    case = forced_switch_case(load_case(TRADE_PRESET), mach)
    sol = _solve(case, start)
    return _row(case, sol, mach), (sol if sol.status == "optimal" else start)


def collect(free: tuple, *points: tuple) -> dict[str, Any]:
    """:func:`switch_trade`'s dict from the finished nodes' values."""
    return json_safe({"points": sorted((p[0] for p in points), key=lambda r: r["mach_forced"]),
                      "free": free[0]})


def chains(machs) -> tuple[list[float], list[float]]:
    """The two chains of warm starts of the trade's points: the upper half from the free
    optimum down, the lower half (the larger when the count is odd) from a cold start at
    the lowest Mach number up; they run in parallel, each point from its chain's last
    certified answer."""
    ms = sorted({float(m) for m in machs})
    k = (len(ms) + 1) // 2 if len(ms) > 1 else 0
    return list(reversed(ms[k:])), ms[:k]


def point_node(mach: float) -> str:
    """Name of the node of the forced point at ``mach`` in the study's graph."""
    return f"{TRADE_NODE}:M{mach:g}"


def trade_nodes(machs=TRADE_MACHS) -> dict:
    """The trade as nodes of ``sstopt reproduce``'s graph (group ``"orbit"``): the free
    optimum, every forced point of ``machs`` in the two chains of :func:`chains`, and
    :data:`TRADE_NODE`, which collects them (:func:`collect`)."""
    from .parallel import Node  # noqa: PLC0415

    free = f"{TRADE_NODE}:free"
    nodes = {free: Node(free_point, (), cost=TRADE_COST_S, group="orbit")}
    down, up = chains(machs)
    for chain, first in ((down, free), (up, None)):
        prev = first
        for m in chain:
            if prev is None:
                nodes[point_node(m)] = Node(forced_point, (m, None), cost=TRADE_COST_S,
                                            group="orbit")
            else:
                nodes[point_node(m)] = Node(
                    forced_point, lambda v, m=m, p=prev: (m, v[p][1]), (prev,),
                    cost=TRADE_COST_S, group="orbit")
            prev = point_node(m)
    names = [point_node(m) for m in (*down, *up)]
    nodes[TRADE_NODE] = Node(collect, lambda v: (v[free], *(v[n] for n in names)),
                             (free, *names), cost=0.01, group="orbit")
    return nodes


def parse_points(text: str) -> tuple[float, ...]:
    """The Mach numbers of ``--switch-trade-points`` (``"8,12,24"``); raises ValueError
    (one line) for anything but numbers the preset accepts as a forced switch."""
    from ..config.schema import ConfigError  # noqa: PLC0415

    try:
        ms = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ValueError(f"--switch-trade-points {text!r}: not a comma-separated list of "
                         f"Mach numbers (e.g. 8,16,24)") from None
    if not ms:
        raise ValueError("--switch-trade-points: no Mach number given (e.g. 8,16,24)")
    base = load_case(TRADE_PRESET)
    for m in ms:
        try:
            forced_switch_case(base, m)
        except ConfigError as exc:
            raise ValueError(f"--switch-trade-points: Mach {m:g}: {exc}") from None
    return ms


def switch_trade(values: Mapping[str, Any]) -> dict[str, Any]:
    """``{"points": forced rows by Mach, "free": the free optimum's row}`` from the finished
    nodes of :func:`trade_nodes`."""
    return values[TRADE_NODE]
