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
from .trajectory import altitude_note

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
    h0 = case.mission.h0_ft           # the axis is h - h0, as on Figs 5, 10 and 11
    h_all = []
    collapsed = set(sol.checks.get("durations_at_lower_bound", ()))   # the optimum skips
    for k, (name, ph) in enumerate(sol.phases.items()):
        x = ph.x
        V = np.asarray(case.eom.speed(x[IE], x[IH]), float)
        v_r, v_h = inertial_velocity(pl, x[IH], V, x[IGAMMA])
        ax.plot(np.hypot(v_r, v_h) / 1e3, (x[IH] - h0) / 1e3, color=f"C{k}",
                label=f"{name} (not flown: no duration)" if name in collapsed else name)
        ax.plot(V / 1e3, (x[IH] - h0) / 1e3, ":", color=f"C{k}")
        h_all.append(x[IH])
    h = np.linspace(0.0, max(float(np.max(np.concatenate(h_all))), 1.0), 200)
    ax.plot(np.asarray(circular_speed(pl, h), float) / 1e3, (h - h0) / 1e3, "k--",
            label="circular speed (inertial)")
    ax.plot([], [], "-", color="0.4", label="solid: inertial speed")
    ax.plot([], [], ":", color="0.4", label="dotted: Earth-relative speed")
    if PHASE_AIR in sol.phases:
        xs = sol.phases[PHASE_AIR].x[:, -1]
        V = float(case.eom.speed(xs[IE], xs[IH]))
        ax.plot([V / 1e3], [(xs[IH] - h0) / 1e3], "r*", ms=12, label="switch (Earth-relative)")
    ax.set_xlabel("speed (1000 ft/s)")
    ax.set_ylabel("altitude h - h0 (1000 ft)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("Fig. 14  Altitude against speed, to orbit")
    return save_figure(fig, path)


def orbit_captions(sol) -> dict[str, str]:
    """Captions of :func:`orbit_figures`' figures (name -> caption) for ``sol``."""
    case = case_of(sol)
    h = case.mission.orbit.altitude_ft if case is not None else float("nan")
    return {ALTITUDE_VELOCITY_PNG: (
        f"Altitude against speed over every phase of the to-orbit flight "
        f"({', '.join(sol.phases)}): inertial speed (solid; the Earth-relative velocity plus "
        f"omega r eastward, the planar model flying east in the equatorial plane) and "
        f"Earth-relative speed (dotted), the circular speed sqrt(g r) of the model's gravity "
        f"(dashed) and the switch from scramjet to rocket (star).  Read how close the "
        f"scramjet comes to orbital speed before the switch, and the insertion where the "
        f"inertial curve meets the circular speed at the orbit's {h:,.0f} ft. "
        f"{altitude_note({'': sol})}")}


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


def trade_caption(trade: Mapping[str, Any]) -> str:
    """The caption of :data:`SWITCH_TRADE_PNG` for ``trade``."""
    from ..config.loader import load_case  # noqa: PLC0415
    from ..studies.switch_trade import TRADE_PRESET  # noqa: PLC0415

    case = load_case(TRADE_PRESET)
    pts = trade["points"]
    ok = sum(bool(p["certified"]) for p in pts)
    machs = sorted(p["mach_forced"] for p in pts)
    span = ("no point" if not machs else f"Mach {machs[0]:g}" if len(machs) == 1
            else f"Mach {machs[0]:g} to {machs[-1]:g}")
    sw, orbit = case.mission.switch, case.mission.orbit
    h_max = (f"free up to {sw.h_max_ft:,.0f} ft" if sw.h_max_ft is not None else "free")
    free = trade["free"].get("W_orbit_ratio")
    below = [p for p in pts if p.get("W_orbit_ratio") is not None]
    if free is not None and below and all(p["W_orbit_ratio"] < free for p in below):
        read = (f"every forced switch puts less in orbit than the free optimum (the model's "
                f"scramjet burns less propellant per unit of impulse than the "
                f"{case.vehicle.rocket.isp_vac_s:g} s rocket)")
    else:
        read = "where a forced switch does better than the free optimum, that is a local optimum"
    return (f"The {TRADE_PRESET} preset's weight in orbit W_orbit/W0 (circular orbit at "
            f"{orbit.altitude_ft:,.0f} ft) against a forced switch Mach number from scramjet "
            f"to rocket ({span}, {ok} of {len(pts)} forced points certified; hollow markers: "
            f"not certified), the switch altitude {h_max}, and the free optimum (star).  Read "
            f"what an earlier hand-over to the rocket costs in this model: {read}.")


def write_trade_figure(trade: Mapping[str, Any], out) -> list:
    """Draw :func:`fig_switch_trade` into ``out``; the paths written."""
    return [fig_switch_trade(trade, Path(out) / SWITCH_TRADE_PNG)]


def trade_figure_node(out) -> dict:
    """The trade's figure as a node of the study's graph (after every trade solve)."""
    from ..studies.parallel import Node  # noqa: PLC0415
    from ..studies.switch_trade import TRADE_NODE, switch_trade  # noqa: PLC0415

    return {"fig:switch_trade": Node(write_trade_figure, lambda v: (switch_trade(v), out),
                                     (TRADE_NODE,), 0.1, "figures")}


#: Published references of the physical-sanity paragraph (docs/model.md section 10.6):
#: the dynamic-pressure corridor of air-breathing hypersonic flight, psf (Heiser and Pratt,
#: *Hypersonic Airbreathing Propulsion*, AIAA 1994, ch. 1), and the highest Mach number
#: flown on a scramjet (X-43A, 16 November 2004, NASA Dryden fact sheet).
CORRIDOR_PSF: tuple[float, float] = (500.0, 2000.0)
#: An S4 analogue below this (lb per percent of the heat load) is zero: no active limit.
S4_ZERO = 1e-2
SCRAMJET_MACH_FLOWN = 9.7


def seed_end_dynamic_pressure() -> dict[str, float]:
    """Dynamic pressure (psf) at the seed's end point, Mach 25 at 200,000 ft, in the
    model's exponential atmosphere and in the U.S. 1976 one (the same speed, and the
    1976's own Mach 25), from the project's atmosphere models."""
    from ..config.loader import load_case  # noqa: PLC0415

    h = 2.0e5
    exp = load_case("baseline").atmosphere
    us = load_case("baseline", ['atmosphere.model="us1976"']).atmosphere
    V = 25.0 * float(exp.sound_speed(h))
    return {"exponential_psf": 0.5 * float(exp.density(h)) * V**2,
            "us1976_psf": 0.5 * float(us.density(h)) * V**2,
            "us1976_mach25_psf": 0.5 * float(us.density(h)) * (25.0 * float(us.sound_speed(h)))**2}


def sanity_paragraph(trade: Mapping[str, Any]) -> str:
    """The report's physical-sanity paragraph: the switch against the state of the art."""
    f = trade["free"]
    qs = [p["switch_q_psf"] for p in trade["points"] if p.get("switch_q_psf") is not None]
    q = seed_end_dynamic_pressure()
    lo, hi = CORRIDOR_PSF
    free_q, mach = f.get("switch_q_psf"), f.get("switch_mach")
    where = ("n/a" if mach is None else
             f"{mach:.2f}, {mach / SCRAMJET_MACH_FLOWN:.1f} times the highest Mach number "
             f"flown on a scramjet (X-43A, Mach {SCRAMJET_MACH_FLOWN:g})")
    text = (f"Physical sanity (docs/model.md section 10.6, with sources): the free optimum "
            f"switches at Mach {where}, "
            f"at a dynamic pressure of "
            + ("n/a" if free_q is None else f"{free_q:.0f} psf")
            + f", below the {lo:.0f}-{hi:.0f} psf corridor of air-breathing hypersonic "
            f"flight (Heiser and Pratt 1994)")
    if qs:
        text += (f"; the forced switches fly {min(qs):.0f} to {max(qs):.0f} psf there, "
                 f"below it too")
    text += (f". The model's scramjet keeps its thrust at any altitude (thrust proportional "
             f"to the static pressure times a coefficient growing with Mach): it is "
             f"optimistic by more than an order of magnitude at the switch. At the seed's "
             f"end point (Mach 25, 200,000 ft) the model's exponential atmosphere gives "
             f"q = {q['exponential_psf']:.1f} psf, the U.S. 1976 atmosphere "
             f"{q['us1976_psf']:.1f} psf at the same speed ({q['us1976_mach25_psf']:.1f} psf "
             f"at its own Mach 25): the model's air is thinner there by "
             f"{100 * (1 - q['exponential_psf'] / q['us1976_psf']):.0f} %.")
    return text


def trade_blocks(trade: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """The report's section on the switch trade: ``(kind, content)`` pairs of
    :class:`~sstopt.report.text.Block` (heading, paragraphs, tables)."""
    def num(v, spec):
        return "n/a" if v is None else format(v, spec)

    rows = [[num(p["mach_forced"], ".0f"), p["status"], num(p["W_orbit_ratio"], ".5f"),
             num(p["payload_orbit_lb"], ",.0f"), num(p["switch_h_ft"], ",.0f"),
             num(p["switch_q_psf"], ".0f"), num(p["rocket_ideal_dv_fps"], ",.0f"),
             num(p.get("solve_s"), ".0f")]
            for p in trade["points"]]
    f = trade["free"]
    rows.append([f"free: {num(f['switch_mach'], '.2f')}", f["status"],
                 num(f["W_orbit_ratio"], ".5f"), num(f["payload_orbit_lb"], ",.0f"),
                 num(f["switch_h_ft"], ",.0f"), num(f["switch_q_psf"], ".0f"),
                 num(f["rocket_ideal_dv_fps"], ",.0f"), num(f.get("solve_s"), ".0f")])
    sens = [[k, num(v, ".4g"), num(f.get("dlnW_orbit_dlnp", {}).get(k), ".4g"),
             num(f.get("S_lb_per_percent", {}).get(k), ",.1f")]
            for k, v in (f.get("dW_orbit_dp") or {}).items()]
    s4 = f.get("S4_Q_local_lb_per_percent")
    return [
        ("h", "To orbit: the switch trade (preset to-orbit)"),
        ("p", "Mass in orbit (100 nmi circular) against a forced switch Mach number from "
                   "scramjet to rocket, the switch altitude free up to 200,000 ft, beside the "
                   "free optimum (docs/model.md section 10)."),
        ("table", (["switch Mach", "status", "W_orbit/W0", "payload (lb)",
                         "switch h (ft)", "switch q (psf)", "rocket ideal dv (ft/s)",
                         "solve (s)"], rows)),
        ("p", "Sensitivity of the mass in orbit at the free optimum to the seed's vehicle "
                   "constants and the rocket's, from the NLP's multipliers (dW_orbit/dp = -W0 "
                   "dJ*/dp); per percent of p it is the form of the seed's S1-S4 (lb in orbit "
                   "per percent: S1's L/D is CD0's, S2's T/W that of C1, Ae0 and the rocket "
                   "thrust, S3's SFC that of C3_per_ft and the specific impulse). The heat "
                   "load's (S4) from the costate of Q: "
                   f"{num(s4, ',.1f')} lb per percent of the flown heat load"
                   + (" (zero up to the NLP's tolerance: no heat-load limit is active)."
                      if s4 is not None and abs(s4) < S4_ZERO else ".")),
        ("table", (["constant p", "dW_orbit/dp (lb per unit)", "dln W_orbit / dln p",
                    "lb per percent of p"], sens)),
        ("p", sanity_paragraph(trade)),
        *[("p", f"Not certified: {label}: {r['status']}: "
                f"{' '.join(str(r.get('message') or '').split())[:600]}")
          for label, r in _uncertified(trade)],
    ]


def _uncertified(trade: Mapping[str, Any]) -> list[tuple[str, Mapping[str, Any]]]:
    """``(label, row)`` of every trade solve that was not certified."""
    rows = [(f"forced switch at Mach {p['mach_forced']:g}", p) for p in trade["points"]]
    rows.append(("free optimum", trade["free"]))
    return [(label, r) for label, r in rows if not r.get("certified")]
