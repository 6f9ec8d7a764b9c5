"""The to-orbit figures (altitude against speed with the circular speed; the switch trade)
and the switch trade's section of the report (the study: :mod:`sstopt.studies.switch_trade`)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..ascent import case_of
from ..ascent.limits import IE, IGAMMA, IH
from ..models.orbit import circular_speed, inertial_velocity
from ..orbit.plan import PHASE_AIR
from .figures import _new_figure, save_figure

#: File names of :func:`orbit_figures` and of the trade's figure.
ALTITUDE_VELOCITY_PNG = "fig14_altitude_velocity.png"
SWITCH_TRADE_PNG = "fig15_switch_trade.png"


def fig_altitude_velocity(sol, path: str | Path) -> Path:
    """Altitude against inertial and Earth-relative speed over every phase, the circular
    speed ``sqrt(g r)`` of the model's gravity beside them, the switch marked."""
    case = case_of(sol)
    pl = case.planet
    fig = _new_figure((7.0, 5.0))
    ax = fig.add_subplot()
    h_all = []
    for name, ph in sol.phases.items():
        x = ph.x
        V = np.asarray(case.eom.speed(x[IE], x[IH]), float)
        v_r, v_h = inertial_velocity(pl, x[IH], V, x[IGAMMA])
        ax.plot(np.hypot(v_r, v_h) / 1e3, x[IH] / 1e3, label=f"{name} (inertial)")
        ax.plot(V / 1e3, x[IH] / 1e3, ":", color=ax.lines[-1].get_color(),
                label=f"{name} (Earth-relative)")
        h_all.append(x[IH])
    h = np.linspace(0.0, max(float(np.max(np.concatenate(h_all))), 1.0), 200)
    ax.plot(np.asarray(circular_speed(pl, h), float) / 1e3, h / 1e3, "k--",
            label="circular speed (inertial)")
    if PHASE_AIR in sol.phases:
        xs = sol.phases[PHASE_AIR].x[:, -1]
        V = float(case.eom.speed(xs[IE], xs[IH]))
        ax.plot([V / 1e3], [xs[IH] / 1e3], "r*", ms=12, label="switch (Earth-relative)")
    ax.set_xlabel("speed (1000 ft/s)")
    ax.set_ylabel("altitude (1000 ft)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("Fig. 14  Altitude against speed, to orbit")
    return save_figure(fig, path)


def orbit_figures(sol, out: str | Path) -> list[Path]:
    """The figures a to-orbit solve adds to ``sstopt solve --out``
    (:data:`ALTITUDE_VELOCITY_PNG`)."""
    return [fig_altitude_velocity(sol, Path(out) / ALTITUDE_VELOCITY_PNG)]


def fig_switch_trade(trade: Mapping[str, Any], path: str | Path) -> Path:
    """Mass and payload in orbit against the forced switch Mach number, the free optimum
    marked (uncertified points hollow)."""
    pts = [p for p in trade["points"] if p.get("W_orbit_ratio") is not None]
    free = trade["free"]
    fig = _new_figure((7.0, 4.5))
    ax = fig.add_subplot()
    ok = [p for p in pts if p["certified"]]
    bad = [p for p in pts if not p["certified"]]
    ax.plot([p["mach_forced"] for p in ok], [p["W_orbit_ratio"] for p in ok], "o-",
            label="forced switch (certified)")
    if bad:
        ax.plot([p["mach_forced"] for p in bad], [p["W_orbit_ratio"] for p in bad], "o",
                mfc="none", label="forced switch (not certified)")
    if free.get("W_orbit_ratio") is not None:
        ax.plot([free["switch_mach"]], [free["W_orbit_ratio"]], "*", ms=14,
                label=f"free optimum (Mach {free['switch_mach']:.2f})")
    ax.set_xlabel("switch Mach number")
    ax.set_ylabel("weight in orbit W_orbit / W0")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title("Fig. 15  To orbit: mass in orbit against the switch Mach number")
    return save_figure(fig, path)


def write_trade_figure(trade: Mapping[str, Any], out) -> list:
    """Draw :func:`fig_switch_trade` into ``out``; the paths written."""
    return [fig_switch_trade(trade, Path(out) / SWITCH_TRADE_PNG)]


def trade_figure_node(out) -> dict:
    """The trade's figure as a node of the study's graph (after every trade solve)."""
    from ..studies.parallel import Node  # noqa: PLC0415
    from ..studies.switch_trade import switch_trade, trade_nodes  # noqa: PLC0415

    deps = tuple(trade_nodes())
    return {"fig:switch_trade": Node(write_trade_figure, lambda v: (switch_trade(v), out),
                                     deps, 0.1, "figures")}


def trade_blocks(trade: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """The report's section on the switch trade: ``(kind, content)`` pairs of
    :class:`~sstopt.report.text.Block` (heading, paragraphs, tables)."""
    def num(v, spec):
        return "n/a" if v is None else format(v, spec)

    rows = [[num(p["mach_forced"], ".0f"), p["status"], num(p["W_orbit_ratio"], ".5f"),
             num(p["payload_orbit_lb"], ",.0f"), num(p["switch_h_ft"], ",.0f"),
             num(p["switch_q_psf"], ".0f"), num(p["rocket_ideal_dv_fps"], ",.0f")]
            for p in trade["points"]]
    f = trade["free"]
    rows.append([f"free: {num(f['switch_mach'], '.2f')}", f["status"],
                 num(f["W_orbit_ratio"], ".5f"), num(f["payload_orbit_lb"], ",.0f"),
                 num(f["switch_h_ft"], ",.0f"), num(f["switch_q_psf"], ".0f"),
                 num(f["rocket_ideal_dv_fps"], ",.0f")])
    sens = [[k, num(v, ".4g"), num(f.get("dlnW_orbit_dlnp", {}).get(k), ".4g")]
            for k, v in (f.get("dW_orbit_dp") or {}).items()]
    return [
        ("h", "To orbit: the switch trade (preset to-orbit)"),
        ("p", "Mass in orbit (100 nmi circular) against a forced switch Mach number from "
                   "scramjet to rocket, the switch altitude free up to 200,000 ft, beside the "
                   "free optimum (docs/model.md section 10)."),
        ("table", (["switch Mach", "status", "W_orbit/W0", "payload (lb)",
                         "switch h (ft)", "switch q (psf)", "rocket ideal dv (ft/s)"], rows)),
        ("p", "Sensitivity of the mass in orbit at the free optimum to the seed's vehicle "
                   "constants, from the NLP's multipliers (dW_orbit/dp = -W0 dJ*/dp)."),
        ("table", (["constant p", "dW_orbit/dp (lb per unit)", "dln W_orbit / dln p"],
                        sens)),
    ]
