"""Captions of the figures: what is plotted, for which case, and what to read from it.

One caption per figure file, in the reports of ``sstopt reproduce``
(``report.md``/``report.html``), ``sstopt solve --out`` and ``sstopt size
--out``.  The captions are built from the solutions shown (their case names
and active limits, the depth of the dive below the start), so that a caption
never describes another case than its figure.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..ascent import case_of
from ..solution import Solution
from .figures import MODEL_FIGURES
from .trajectory import TRAJECTORY_FIGURES, altitude_note, case_limits, short_number

__all__ = ["altitude_note", "model_captions", "study_captions", "trajectory_captions"]


def _cases(labels) -> str:
    labels = list(labels)
    if len(labels) <= 1:
        return labels[0] if labels else "the case"
    return ", ".join(labels[:-1]) + " and " + labels[-1]


def _phases_note(solutions: Mapping[str, Solution]) -> str:
    """Where a multi-phase flight changes phase, as the figures mark it (none: "")."""
    names = next((list(s.phases) for s in solutions.values()
                  if getattr(s, "phase_boundaries", ())), None)
    if not names:
        return ""
    return (f"  The phases ({', '.join(names)}) meet at the dotted vertical lines of the time "
            f"axes and at the short bars on the paths of Figs 10 and 11.")


def _limits_note(solutions: Mapping[str, Solution]) -> str:
    limits = sorted({text for s in solutions.values() if case_of(s) is not None
                     for text in case_limits(case_of(s))})
    if not limits:
        return ""
    return (f"  Active limits: {', '.join(limits)}; where a figure shows the limited quantity "
            f"the limit is drawn as a dashed line (Fig 10: a thick contour).")


def trajectory_captions(solutions: Mapping[str, Solution]) -> dict[str, str]:
    """Captions of Figures 5 and 7-11 and of Figure 6 for ``solutions`` (label -> Solution)."""
    who = _cases(solutions)
    alt = altitude_note(solutions)
    lim = _limits_note(solutions)
    ph = _phases_note(solutions)
    f05, f07, f08, f09, f10, f11 = TRAJECTORY_FIGURES
    return {
        f05: f"State histories of the optimal ascent, {who}: energy height E/E_ref, altitude "
             f"h - h0, flight-path angle gamma, weight fraction W/W0 (its end value W(tf)/W0 "
             f"is the payload figure of merit), heat load Q, and the control alpha, against "
             f"time.  Read how fast each ascent gains energy and where it burns its fuel. "
             f"{alt}{lim}{ph}",
        "fig06_adjoints.png":
            f"Adjoint (costate) histories, {who}, in the seed's non-dimensional scaling "
            f"(lambda = dJ/dx with J = -W(tf)/W0).  Read each as minus the payload fraction "
            f"one more unit of its state would be worth at that time: lambda_W W0 ends at -1 "
            f"and lambda_gamma at 0 (free final weight and angle), lambda_Q is constant and 0 "
            f"unless a heat-load limit is active (the legend gives it).",
        f07: f"Speed V and dynamic pressure q against time, {who}; the legend gives each peak "
             f"q.  Read how long the ascent stays at high dynamic pressure, where the scramjet "
             f"gives the most thrust.{lim}{ph}",
        f08: f"Thrust (solid) and drag (dashed) divided by the force scale p_ref Ae0, and the "
             f"fuel flow rate, against time, {who}.  Read the margin of thrust over drag, which "
             f"accelerates the vehicle; the area under the fuel flow is the fuel burnt, "
             f"W0 - W(tf).{ph}",
        f09: f"Lift divided by p_ref Ae0 and the flight-path angle gamma against time, {who}.  "
             f"Read the pull-up out of the dive (the lift peak, gamma turning from negative "
             f"to positive) and the lift falling afterwards, as the speed makes the "
             f"centrifugal relief carry more of the weight.{ph}",
        f10: f"Altitude h - h0 against Mach number, {who}, over lines of constant energy "
             f"height E (grey, labels in ft: 3e6 is 3,000,000 ft), dynamic pressure q "
             f"(dashed, psf) and stagnation heating rate (dotted, BTU/ft^2/s); the marks on "
             f"the paths are "
             f"equal steps of time.  Read which dynamic pressures and heating rates each path "
             f"flies through and how quickly it crosses the energy lines. {alt}{lim}{ph}",
        f11: f"Altitude h - h0 against ground range, {who}, with marks at equal steps of time; "
             f"the legend gives each final range.  Read where the ascent covers its distance: "
             f"a path that reaches its final altitude sooner has a shorter range. {alt}{ph}",
    }


def model_captions(labels) -> dict[str, str]:
    """Captions of the model Figures 2-4 for the configurations ``labels``."""
    who = _cases(labels)
    f02, f03, f04 = MODEL_FIGURES
    return {
        f02: f"Drag polar of the Newtonian forebody, lift coefficient C_L against drag "
             f"coefficient C_D for alpha from -10 to 30 deg (marks every 5 deg), {who}; curves "
             f"that coincide are drawn once and the legend names them.  Read the drag each "
             f"amount of lift costs: the slope from the origin is L/D.",
        f03: f"Scramjet thrust coefficient at full throttle against Mach number, {who}: solid "
             f"T/(p Ae0), thrust per unit static pressure and per unit of the reference exit "
             f"area Ae0 (it includes the exit area's shrinking with Mach, Ae/Ae0 = "
             f"exp(-C4 (M - 1))); dashed T/(p Ae), per unit of the actual exit area.  Log "
             f"scale: read the four decades of thrust gained from Mach 1.5 to 25.",
        f04: f"Specific fuel consumption 3600 Wf/T (lb of fuel per hour per lb of thrust) "
             f"against Mach number, {who}; it does not depend on altitude.  Read the fuel "
             f"each pound of thrust costs at each Mach number: a lower curve is a more "
             f"efficient engine.",
    }


def study_captions(base: Mapping[str, Solution], results: Mapping[str, Any],
                   heat_labels: Mapping[str, str], config_labels: Mapping[str, str]
                   ) -> dict[str, str]:
    """Captions of every figure of ``sstopt reproduce`` (Figures 2-13, and 15 with the
    switch trade).

    Parameters
    ----------
    base : mapping
        Heat case -> the baseline's solution shown in Figures 5-11.
    results : mapping
        The study's results (the trade's frontier for Figure 13).
    heat_labels, config_labels : mapping
        Display names of the heat cases and the configurations.
    """
    shown = {f"the baseline, {heat_labels.get(h, h)}": s for h, s in base.items()}
    captions = model_captions(config_labels.values())
    captions.update(trajectory_captions(shown))
    limit = next((case_of(s).mission.heat_load_max_BTU_ft2 for s in base.values()
                  if case_of(s) is not None and case_of(s).mission.heat_load_max_BTU_ft2), None)
    dashed = (f"dashed: heat load <= {short_number(limit)} BTU/ft^2" if limit
              else "dashed: the heat-limited case")
    captions["fig12_carpet.png"] = (
        f"The seed's carpet: W(tf)/W0 of the optimal ascents over a grid of engine efficiency "
        f"(SFC0, set by C3; lines of constant SFC0 labelled on the right) and aerodynamic "
        f"efficiency ((T/W)0 x (L/D)0, set by C_D0; lines of constant C_D0 labelled on the "
        f"top axis); solid: unconstrained heat load, {dashed}.  Read the payload a step in "
        f"SFC0 buys against a step in (T/W)0 (L/D)0; the gap between solid and dashed is what "
        f"the heat limit costs.")
    front = results.get("heat_frontier") or {}
    q_min = front.get("heat_load_BTU_ft2") if front.get("status") == "optimal" else None
    frontier = (f"from the frontier (star: {q_min:,.0f} BTU/ft^2, the smallest heat load the "
                f"baseline can fly; no trajectory exists in the grey region below it) "
                if q_min else "")
    failed = sum(p.get("status") != "optimal" for p in results.get("heat_trade", ()))
    dotted = (f"; the {failed} dotted vertical line(s) mark limits the solver did not "
              f"certify" if failed else "")
    captions["fig13_heat_trade.png"] = (
        f"W(tf)/W0 of the optimal baseline ascent against its total heat load Q(tf), one point "
        f"per heat-load limit, {frontier}up to the unconstrained optimum{dotted}.  Read the "
        f"payload each BTU/ft^2 of allowed heat load buys: steep near the frontier, flat near "
        f"the unconstrained optimum.")
    if "switch_trade" in results:
        from .orbit import SWITCH_TRADE_PNG, trade_caption  # noqa: PLC0415  (to orbit only)

        captions[SWITCH_TRADE_PNG] = trade_caption(results["switch_trade"])
    return captions
