"""Figures of optimal trajectories (the seed's Figures 5 and 7-11), written as PNG.

Each function takes either one :class:`~sstopt.solution.Solution` or a
mapping ``label -> Solution`` (overlaid, e.g. the unconstrained and the
heat-constrained trajectory as in the seed's Figures 10-11) and a path,
writes the PNG atomically (:func:`~sstopt.report.figures.save_figure`) and
returns the path.  Plotting only reads the solutions (their histories and
their case's model, through :meth:`Solution.flight`); Figure 10's contours
are evaluated from the first solution's model on a Mach-altitude grid.

Non-dimensional forms follow the seed (section 4.3): ``E/E_ref`` with
``E_ref = h_ref + V_ref^2/(2 g)`` (6.3612e6 ft), ``W/W0``, the heat load
``Q``, and lift, drag and thrust over ``p_ref Ae0`` (2.51 psf x 840 ft^2 =
2108 lb for the baseline).  Altitude is dimensional and relative,
``h - h0`` (ft), as in the seed.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from ..ascent import case_of, flight, range_ft, reference_energy_ft
from ..solution import Solution
from ..status import Status
from .figures import _fix_layout, _new_figure, save_figure
from .labels import label_contours, place_label

__all__ = [
    "TRAJECTORY_FIGURES", "case_limits", "default_label", "fig05_states", "fig07_velocity_q",
    "fig08_thrust_drag_fuel", "fig09_lift_gamma", "fig10_altitude_mach",
    "fig11_altitude_range", "short_number", "trajectory_figures",
]

TRAJECTORY_FIGURES: tuple[str, ...] = (
    "fig05_states.png", "fig07_velocity_q.png", "fig08_thrust_drag_fuel.png",
    "fig09_lift_gamma.png", "fig10_altitude_mach.png", "fig11_altitude_range.png",
)
"""File names written by :func:`trajectory_figures`, in order."""

Solutions = Solution | Mapping[str, Solution]

_MARKERS = ("*", "o", "s", "^", "D", "v")


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------

def short_number(value: float) -> str:
    """``value`` as a legend writes it: ``3000``, ``-30000``, ``2.5``; from 1e5 on ``2.48e5``."""
    v = float(value)
    if v == 0 or 1e-3 <= abs(v) < 1e5:
        return f"{v:g}"
    mant, _, exp = format(v, ".3g").partition("e")
    return f"{mant}e{int(exp)}"


#: The mission's optional limits as legend texts: key of :class:`~case_of(sstopt.config).Mission`
#: and the text of its value.
_LIMIT_TEXTS: tuple[tuple[str, str], ...] = (
    ("heat_load_max_BTU_ft2", "Q_f <= {} BTU/ft^2"),
    ("q_max_psf", "q <= {} psf"),
    ("heat_rate_max_BTU_ft2_s", "heating rate <= {} BTU/ft^2/s"),
    ("load_factor_max_g", "load factor <= {} g"),
    ("h_min_ft", "h >= {} ft"),
    ("tf_max_s", "t_f <= {} s"),
)


def case_limits(case) -> list[str]:
    """The case's active limits as short texts (``"q <= 3000 psf"``), for legends and captions.

    The heat-load limit, the path limits (dynamic pressure, heating rate, load
    factor, altitude floor), the final-time cap and a throttle range; an
    empty list for the seed's unconstrained ascent.
    """
    out = [text.format(short_number(value)) for key, text in _LIMIT_TEXTS
           if (value := getattr(case.mission, key)) is not None]
    throttle = getattr(case.vehicle.propulsion, "throttle_min", None)
    if throttle is not None:
        out.append(f"throttle in [{throttle:g}, 1]")
    return out


def default_label(solution: Solution, *, method: bool = False) -> str:
    """A legend label: case name, its active limits (or "unconstrained"), status if not optimal.

    ``method=True`` adds the solver's method in parentheses.
    """
    case = case_of(solution)
    label = "solution" if case is None else case.name
    limits = [] if case is None else case_limits(case)
    label += ", " + (", ".join(limits) if limits else "unconstrained")
    if method:
        label += f" ({solution.method})"
    if solution.status != Status.OPTIMAL:
        label += f" [{solution.status}]"
    return label


def _labelled(solutions: Solutions) -> dict[str, Solution]:
    if isinstance(solutions, Solution):
        return {default_label(solutions): solutions}
    if not isinstance(solutions, Mapping):
        raise TypeError(f"expected a Solution or a mapping label -> Solution, "
                        f"got {type(solutions).__name__}")
    out = dict(solutions)
    if not out:
        raise ValueError("no solutions to plot")
    for label, sol in out.items():
        if not isinstance(sol, Solution) or case_of(sol) is None:
            raise TypeError(f"{label!r}: expected an ascent Solution")
    return out


def _force_scale_lb(solution: Solution) -> float:
    """The seed's force scale ``p_ref Ae0``, lb."""
    case = case_of(solution)
    return case.atmosphere.p_ref_psf * case.vehicle.propulsion.Ae0_ft2


def _h_rel(solution: Solution) -> np.ndarray:
    return np.asarray(solution.x[1], float) - case_of(solution).mission.h0_ft


def _flight(solution: Solution):
    """Flight quantities as arrays over ``solution.t``."""
    fl = flight(solution)
    n = solution.t.size
    return SimpleNamespace(**{
        name: np.broadcast_to(np.asarray(getattr(fl, name), float), (n,))
        for name in ("V", "mach", "q", "L", "D", "T", "Wf", "density_ratio")})


def _plot(ax: Axes, t, y, i: int, label: str | None, color=None, **kw):
    """Line with a marker at each end (visible also for a one-point history)."""
    kw.setdefault("lw", 1.4)
    line, = ax.plot(t, y, color=color if color is not None else f"C{i}", label=label, **kw)
    ax.plot([t[0], t[-1]], [y[0], y[-1]], _MARKERS[i % len(_MARKERS)],
            color=line.get_color(), ms=4, ls="none")
    return line


def _phase_marks(ax: Axes, solution: Solution, i: int, x=None, y=None) -> None:
    """Mark where a multi-phase solution's phases meet (its ``phase_boundaries``, s): a
    dotted vertical line on a time axis, else a bar marker at that point of ``(x, y)``."""
    times = getattr(solution, "phase_boundaries", ())
    for tb in times:
        if x is None:
            ax.axvline(tb, color=f"C{i}", lw=0.8, ls=":", alpha=0.8)
        else:
            k = min(int(np.searchsorted(solution.t, tb)), len(x) - 1)
            ax.plot([x[k]], [y[k]], "|", color=f"C{i}", ms=10, mew=1.5)


def _time_step(tf: float) -> float:
    """A round time step (1, 2, 5 x 10^k s) giving 4-8 ticks over ``tf`` seconds."""
    if not (tf > 0 and math.isfinite(tf)):
        return 1.0
    raw = tf / 8.0
    k = 10.0 ** math.floor(math.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if raw <= m * k:
            return m * k
    return 10.0 * k


def altitude_note(solutions: Mapping[str, Solution]) -> str:
    """What ``h - h0`` means, and how far the paths dive below the start (when they do)."""
    sols = [s for s in solutions.values() if case_of(s) is not None and s.t.size]
    if not sols:
        return ""
    case = case_of(sols[0])
    h0 = case.mission.h0_ft
    low = min(float(np.nanmin(np.asarray(s.x[1], float))) - case_of(s).mission.h0_ft
              for s in sols)
    if case.atmosphere.model == "exponential":
        where = (f"h0 = {h0:,.0f} ft is the start, measured in the model's exponential "
                 f"atmosphere from its reference altitude (pressure "
                 f"{float(case.atmosphere.pressure(h0)):,.0f} psf at h0), not from sea level")
    else:
        where = f"h0 = {h0:,.0f} ft is the start altitude above sea level"
    dive = (f"; the ascent first dives to {abs(low):,.0f} ft below the start, trading height "
            f"for speed, so h - h0 is negative there" if low < 0 else "")
    return f"Altitude is h - h0: {where}{dive}."


def _time_ticks(ax: Axes, solution: Solution, x, y, i: int, step: float) -> None:
    """Mark ``(x(t), y(t))`` every ``step`` seconds and annotate the times.

    ``t=0`` is written for the first trajectory only (they all start at the
    same point).
    """
    t = np.asarray(solution.t, float)
    if t.size < 2:
        if i == 0:
            ax.annotate("t=0", (x[0], y[0]), textcoords="offset points", xytext=(4, 4),
                        fontsize=7, color=f"C{i}")
        return
    ticks = np.arange(0.0, t[-1] + 1e-9, step)
    xt, yt = np.interp(ticks, t, x), np.interp(ticks, t, y)
    ax.plot(xt, yt, _MARKERS[i % len(_MARKERS)], color=f"C{i}", ms=5, ls="none")
    for k, (tk, a, b) in enumerate(zip(ticks, xt, yt, strict=True)):
        if tk == 0 and i > 0:
            continue
        rivals = [(xt[j], yt[j]) for j in range(len(ticks)) if j != k]
        place_label(ax, f"t = {tk:g} s" if tk in (0.0, step) else f"{tk:g}", (a, b),
                    color=f"C{i}", rivals=rivals)


def _finish(ax: Axes, xlabel: str | None, ylabel: str, legend: bool = False) -> None:
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel, fontsize=9)
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(fontsize=7)


#: Line style of a limit (a dashed line in the colour of the trajectory it limits).
_LIMIT_STYLE = {"ls": (0, (5, 3)), "lw": 1.0, "alpha": 0.8}


def _limit_line(ax: Axes, value: float, i: int, label: str) -> None:
    """A horizontal line at a limit's ``value``; one legend entry per distinct label."""
    seen = {h.get_label() for h in ax.get_lines()}
    ax.axhline(value, color=f"C{i}", label=None if label in seen else label, **_LIMIT_STYLE)


def _has_labels(ax: Axes) -> bool:
    return any(not h.get_label().startswith("_") for h in ax.get_lines())


def _peak(values) -> float:
    """Largest finite value of ``values`` (-inf when there is none)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return float(np.max(v)) if v.size else -math.inf


def _nice_levels(lo: float, hi: float, max_n: int = 7) -> list[float]:
    """Round 1-2-5 levels between ``lo`` and ``hi`` (both > 0), at most about ``max_n``."""
    if not (lo > 0 and hi > lo and math.isfinite(hi)):
        return []
    levels = []
    for k in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1):
        for m in (1.0, 2.0, 5.0):
            v = m * 10.0**k
            if lo <= v <= hi:
                levels.append(v)
    while len(levels) > max_n:
        levels = levels[::2]
    return levels


# ---------------------------------------------------------------------------
# the figures
# ---------------------------------------------------------------------------

def fig05_states(solutions: Solutions, path: str | os.PathLike[str]) -> Path:
    """Seed Figure 5: state histories against time (s).

    Panels: energy ``E/E_ref`` (non-dimensional, ``E_ref`` = 6.3612e6 ft),
    altitude ``h - h0`` (ft, dimensional as in the seed), flight-path angle
    ``gamma`` (deg), weight fraction ``W/W0``, heat load ``Q``
    (non-dimensional; BTU/ft^2 = K_Q Q on the right axis) and, as a sixth
    panel, the control ``alpha`` (deg).

    Parameters
    ----------
    solutions : Solution or mapping label -> Solution
        Trajectories to overlay.
    path : path
        PNG file to write.
    """
    sols = _labelled(solutions)
    fig = _new_figure(figsize=(9.0, 8.0))
    axs = fig.subplots(3, 2, sharex=True).ravel()
    for i, (label, s) in enumerate(sols.items()):
        case = case_of(s)
        t = np.asarray(s.t, float)
        _plot(axs[0], t, s.x[0] / reference_energy_ft(case), i, label)
        _plot(axs[1], t, _h_rel(s), i, None)
        _plot(axs[2], t, np.degrees(s.x[2]), i, None)
        _plot(axs[3], t, s.x[3] / case.vehicle.W0_lb, i, None)
        _plot(axs[4], t, s.x[4], i, None)
        _plot(axs[5], t, np.degrees(s.u[0]), i, None)
        for ax in axs:
            _phase_marks(ax, s, i)
        lim = case.mission.heat_load_max_BTU_ft2
        if lim is not None:
            _limit_line(axs[4], case.heating.from_BTU_ft2(lim), i,
                        f"limit Q_f <= {short_number(lim)} BTU/ft^2")
        if case.mission.h_min_ft is not None:
            _limit_line(axs[1], case.mission.h_min_ft - case.mission.h0_ft, i,
                        f"limit h >= {short_number(case.mission.h_min_ft)} ft")
    first = case_of(next(iter(sols.values())))
    _finish(axs[0], None, "energy E / E_ref (non-dim.)", legend=True)
    _finish(axs[1], None, "altitude h - h0 (ft)", legend=_has_labels(axs[1]))
    _finish(axs[2], None, "flight-path angle gamma (deg)")
    _finish(axs[3], None, "weight fraction W / W0 (non-dim.)")
    _finish(axs[4], "time (s)", "heat load Q (non-dim.)", legend=_has_labels(axs[4]))
    _finish(axs[5], "time (s)", "angle of attack alpha (deg)")
    K = first.heating.K_Q_BTU_ft2
    sec = axs[4].secondary_yaxis("right", functions=(lambda q: q * K, lambda b: b / K))
    sec.set_ylabel("heat load (BTU/ft^2)", fontsize=8)
    fig.suptitle(f"Fig. 5  State histories (E_ref = {reference_energy_ft(first):.5g} ft; "
                 f"alpha is the control)", fontsize=10)
    return save_figure(fig, path)


def fig07_velocity_q(solutions: Solutions, path: str | os.PathLike[str]) -> Path:
    """Seed Figure 7: speed ``V`` (ft/s) and dynamic pressure ``q`` (lb/ft^2) against time (s).

    Parameters
    ----------
    solutions : Solution or mapping label -> Solution
        Trajectories to overlay.
    path : path
        PNG file to write.
    """
    sols = _labelled(solutions)
    fig = _new_figure(figsize=(6.4, 6.4))
    ax_v, ax_q = fig.subplots(2, 1, sharex=True)
    for i, (label, s) in enumerate(sols.items()):
        f = _flight(s)
        _plot(ax_v, s.t, f.V, i, label)
        _plot(ax_q, s.t, f.q, i, f"{label}: peak {_peak(f.q):.0f} psf")
        for ax in (ax_v, ax_q):
            _phase_marks(ax, s, i)
        if case_of(s).mission.q_max_psf is not None:
            _limit_line(ax_q, case_of(s).mission.q_max_psf, i,
                        f"limit q <= {case_of(s).mission.q_max_psf:g} psf")
    _finish(ax_v, None, "velocity V (ft/s)", legend=True)
    _finish(ax_q, "time (s)", "dynamic pressure q (lb/ft^2)", legend=True)
    fig.suptitle("Fig. 7  Velocity and dynamic pressure histories", fontsize=10)
    return save_figure(fig, path)


def fig08_thrust_drag_fuel(solutions: Solutions, path: str | os.PathLike[str]) -> Path:
    """Seed Figure 8: thrust and drag (non-dim. by ``p_ref Ae0``) and fuel flow (lb/s) vs time (s).

    Thrust is solid, drag dashed; the force scale ``p_ref Ae0`` (lb) is in
    the axis label.

    Parameters
    ----------
    solutions : Solution or mapping label -> Solution
        Trajectories to overlay.
    path : path
        PNG file to write.
    """
    sols = _labelled(solutions)
    fig = _new_figure(figsize=(6.4, 6.4))
    ax_f, ax_w = fig.subplots(2, 1, sharex=True)
    scales = set()
    for i, (label, s) in enumerate(sols.items()):
        f = _flight(s)
        scale = _force_scale_lb(s)
        scales.add(round(scale, 6))
        _plot(ax_f, s.t, f.T / scale, i, f"{label}: thrust T")
        _plot(ax_f, s.t, f.D / scale, i, f"{label}: drag D", ls="--")
        _plot(ax_w, s.t, f.Wf, i, f"{label}: peak {_peak(f.Wf):.0f} lb/s")
        for ax in (ax_f, ax_w):
            _phase_marks(ax, s, i)
    scale_text = ", ".join(f"{v:.5g}" for v in sorted(scales))
    _finish(ax_f, None, f"T, D / (p_ref Ae0) (non-dim.)\np_ref Ae0 = {scale_text} lb",
            legend=True)
    _finish(ax_w, "time (s)", "fuel flow rate Wf (lb/s)", legend=True)
    fig.suptitle("Fig. 8  Thrust, drag and fuel flow histories", fontsize=10)
    return save_figure(fig, path)


def fig09_lift_gamma(solutions: Solutions, path: str | os.PathLike[str]) -> Path:
    """Seed Figure 9: lift (non-dim. by ``p_ref Ae0``) and flight-path angle (deg) vs time (s).

    Parameters
    ----------
    solutions : Solution or mapping label -> Solution
        Trajectories to overlay.
    path : path
        PNG file to write.
    """
    sols = _labelled(solutions)
    fig = _new_figure(figsize=(6.4, 6.4))
    ax_l, ax_g = fig.subplots(2, 1, sharex=True)
    scales = set()
    for i, (label, s) in enumerate(sols.items()):
        f = _flight(s)
        scale = _force_scale_lb(s)
        scales.add(round(scale, 6))
        _plot(ax_l, s.t, f.L / scale, i, label)
        _plot(ax_g, s.t, np.degrees(s.x[2]), i, None)
        for ax in (ax_l, ax_g):
            _phase_marks(ax, s, i)
    scale_text = ", ".join(f"{v:.5g}" for v in sorted(scales))
    _finish(ax_l, None, f"lift L / (p_ref Ae0) (non-dim.)\np_ref Ae0 = {scale_text} lb",
            legend=True)
    ax_l.axhline(0.0, color="0.6", lw=0.7)
    ax_g.axhline(0.0, color="0.6", lw=0.7)
    _finish(ax_g, "time (s)", "flight-path angle gamma (deg)")
    fig.suptitle("Fig. 9  Lift and flight-path angle histories", fontsize=10)
    return save_figure(fig, path)


def fig10_altitude_mach(solutions: Solutions, path: str | os.PathLike[str], *,
                        grid: tuple[int, int] = (181, 141)) -> Path:
    """Seed Figure 10: altitude ``h - h0`` (ft) against Mach number, with model contours.

    Contours, evaluated from the first solution's model on a Mach-altitude
    grid of ``grid = (n_mach, n_h)`` points: constant energy height E (ft,
    thin grey), constant dynamic pressure q (lb/ft^2, dashed), constant
    stagnation heating rate (BTU/ft^2/s, dotted).  Each trajectory is
    indexed with time: marks every round number of seconds, annotated on the
    first trajectory.

    Parameters
    ----------
    solutions : Solution or mapping label -> Solution
        Trajectories to overlay.
    path : path
        PNG file to write.
    grid : (int, int)
        Contour grid size in Mach and altitude.
    """
    sols = _labelled(solutions)
    first = next(iter(sols.values()))
    case = case_of(first)
    eom, atm, heating = case.eom, case.atmosphere, case.heating
    h0 = case.mission.h0_ft
    fig = _new_figure(figsize=(8.0, 6.8))
    ax = fig.add_subplot()

    paths = []
    for s in sols.values():
        f = _flight(s)
        paths.append((s, np.asarray(f.mach), _h_rel(s), f))
    m_max = max([_peak(p[1]) for p in paths] + [case.mission.machf, case.mission.mach0])
    h_lo = min([-_peak(-p[2]) for p in paths] + [0.0])
    h_hi = max([_peak(p[2]) for p in paths] + [case.mission.hf_ft - h0])
    span = max(h_hi - h_lo, 10_000.0)
    M = np.linspace(0.0, 1.05 * m_max, grid[0])
    H = np.linspace(h_lo - 0.08 * span, h_hi + 0.08 * span, grid[1])
    MM, HH = np.meshgrid(M, H)
    V = MM * atm.sound_speed_fps
    h_abs = HH + h0
    sigma = atm.density_ratio(h_abs)
    E = eom.energy_height(h_abs, V)
    q = 0.5 * atm.rho_ref_slug_ft3 * sigma * V**2
    qdot = heating.heat_rate_BTU_ft2_s(sigma, V)

    q_path = np.concatenate([np.asarray(p[3].q) for p in paths])
    r_path = np.concatenate([heating.heat_rate_BTU_ft2_s(np.asarray(p[3].density_ratio),
                                                         np.asarray(p[3].V)) for p in paths])
    e_levels = [v for v in MaxNLocator(nbins=8).tick_values(0.0, float(np.max(E)))
                if 0.0 < v < float(np.max(E))]
    q_max, r_max = _peak(q_path), _peak(r_path)
    q_levels = _nice_levels(q_max / 20.0, 2.0 * q_max, max_n=6)
    r_levels = _nice_levels(r_max / 50.0, 2.0 * r_max, max_n=6)
    cs_e = ax.contour(MM, HH, E, levels=e_levels, colors="0.55", linewidths=0.7,
                      linestyles="solid")
    labelled = [(cs_e, lambda v: f"{v / 1e6:g}e6")]
    if q_levels:
        labelled.append((ax.contour(MM, HH, q, levels=q_levels, colors="tab:olive",
                                    linewidths=0.8, linestyles="dashed"), lambda v: f"{v:g}"))
    if r_levels:
        labelled.append((ax.contour(MM, HH, qdot, levels=r_levels, colors="tab:red",
                                    linewidths=0.8, linestyles="dotted"), lambda v: f"{v:g}"))
    # the case's own path limits, drawn as the boundary of the region they allow
    m = case.mission
    limits = []
    if m.q_max_psf is not None:
        ax.contour(MM, HH, q, levels=[m.q_max_psf], colors="tab:olive", linewidths=2.0)
        limits.append(Line2D([], [], color="tab:olive", lw=2.0,
                             label=f"limit q <= {m.q_max_psf:g} psf"))
    if m.heat_rate_max_BTU_ft2_s is not None:
        ax.contour(MM, HH, qdot, levels=[m.heat_rate_max_BTU_ft2_s], colors="tab:red",
                   linewidths=2.0)
        limits.append(Line2D([], [], color="tab:red", lw=2.0,
                             label=f"limit heating rate <= {m.heat_rate_max_BTU_ft2_s:g} "
                                   f"BTU/ft^2/s"))
    if m.h_min_ft is not None:
        ax.axhline(m.h_min_ft - h0, color="k", lw=1.5)
        limits.append(Line2D([], [], color="k", lw=1.5, label=f"limit h >= {m.h_min_ft:g} ft"))

    ax.set_xlim(M[0], M[-1])
    ax.set_ylim(H[0], H[-1])
    step = _time_step(max(s.tf for s in sols.values()))
    handles = []
    for i, (label, (s, mach, hrel, _f)) in enumerate(zip(sols, paths, strict=True)):
        handles.append(_plot(ax, mach, hrel, i, f"{label}: t_f = {s.tf:.1f} s", lw=1.8))
        _phase_marks(ax, s, i, mach, hrel)
    handles += [
        Line2D([], [], color="0.55", lw=0.7, label="lines of constant energy E (ft)"),
        Line2D([], [], color="tab:olive", lw=0.8, ls="--",
               label="lines of constant dynamic pressure q (lb/ft^2)"),
        Line2D([], [], color="tab:red", lw=0.8, ls=":",
               label="lines of constant heating rate (BTU/ft^2/s)"),
        Line2D([], [], color="k", marker=_MARKERS[0], ls="none",
               label=f"time marks every {step:g} s"),
        *limits,
    ]
    # below the axes: inside, the legend would cover contour labels
    fig.legend(handles=handles, fontsize=7, loc="outside lower center", ncol=2,
               frameon=False)
    _finish(ax, "Mach number M (-)", "altitude h - h0 (ft)")
    ax.set_title("Fig. 10  Vehicle trajectory: altitude vs Mach number", fontsize=10)
    # the labels go where they cover nothing, judged in the final layout: first the time
    # marks' (beside their points), then the contours' (anywhere along their lines)
    _fix_layout(fig)
    for i, (s, mach, hrel, _f) in enumerate(paths):
        _time_ticks(ax, s, mach, hrel, i, step)
    for cs, fmt in labelled:
        label_contours(ax, cs, fmt)
    return save_figure(fig, path)


def fig11_altitude_range(solutions: Solutions, path: str | os.PathLike[str]) -> Path:
    """Seed Figure 11: altitude ``h - h0`` (ft) against ground range (ft), indexed with time.

    Parameters
    ----------
    solutions : Solution or mapping label -> Solution
        Trajectories to overlay.
    path : path
        PNG file to write.
    """
    sols = _labelled(solutions)
    fig = _new_figure(figsize=(8.0, 5.0))
    ax = fig.add_subplot()
    step = _time_step(max(s.tf for s in sols.values()))
    paths = []
    for i, (label, s) in enumerate(sols.items()):
        x = np.asarray(range_ft(s), float)
        h = _h_rel(s)
        _plot(ax, x, h, i, f"{label}: range {x[-1]:.4g} ft", lw=1.8)
        _phase_marks(ax, s, i, x, h)
        paths.append((s, x, h))
        if case_of(s).mission.h_min_ft is not None:
            _limit_line(ax, case_of(s).mission.h_min_ft - case_of(s).mission.h0_ft, i,
                        f"limit h >= {short_number(case_of(s).mission.h_min_ft)} ft")
    ax.plot([], [], "k" + _MARKERS[0], ls="none", label=f"time marks every {step:g} s")
    ax.axhline(0.0, color="0.6", lw=0.7)
    ax.margins(x=0.04, y=0.08)          # room for the labels at the ends
    _finish(ax, "range (ft)", "altitude h - h0 (ft)", legend=True)
    ax.set_title("Fig. 11  Vehicle trajectory: altitude vs range", fontsize=10)
    _fix_layout(fig)                    # the time labels avoid the lines in the final layout
    ax.set_xlim(ax.get_xlim())
    ax.set_ylim(ax.get_ylim())
    for i, (s, x, h) in enumerate(paths):
        _time_ticks(ax, s, x, h, i, step)
    return save_figure(fig, path)


def trajectory_figures(solutions: Solutions, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write Figures 5 and 7-11 for ``solutions`` into ``out_dir`` (created if needed).

    Parameters
    ----------
    solutions : Solution or mapping label -> Solution
        Trajectories to overlay.
    out_dir : path
        Output directory.

    Returns
    -------
    list of Path
        The files written, named as :data:`TRAJECTORY_FIGURES`, in that order.
    """
    sols = _labelled(solutions)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    makers = (fig05_states, fig07_velocity_q, fig08_thrust_drag_fuel, fig09_lift_gamma,
              fig10_altitude_mach, fig11_altitude_range)
    return [make(sols, out / name) for make, name in zip(makers, TRAJECTORY_FIGURES, strict=True)]
