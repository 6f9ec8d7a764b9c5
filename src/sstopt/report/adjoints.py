"""The seed's Figure 6: adjoint (costate) histories, written as PNG.

The adjoints are shown in the seed's non-dimensional scaling (section 4.3):
for states ``x_bar = x / S`` the adjoints are ``lambda_bar = lambda S`` with
``S = [E_ref, h_ref, 1, W0, 1]`` (the problem's ``costate_scales``),
where ``lambda = dJ/dx`` are the solution's costates in physical units and
``J = -W(tf)/W0``.  Then ``lambda_bar_W(tf) = -1`` and ``lambda_bar_gamma(tf)
= 0`` (transversality), as in the seed's (A.1.5); time is in seconds, as in
the seed's plots.  Plotting only reads :class:`~sstopt.solution.Solution`
objects (an indirect solution's adjoints, or a direct solution's estimates
from its multipliers).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..ascent import case_of
from ..solution import Solution
from .figures import _new_figure, save_figure
from .trajectory import default_label

__all__ = ["ADJOINT_FIGURES", "LAMBDA_Q_ZERO", "fig06_adjoints", "lambda_q_text",
           "scaled_adjoints"]

ADJOINT_FIGURES: tuple[str, ...] = ("fig06_adjoints.png",)
"""File names written by this module."""

#: Panels of the figure: state name, axis label (the seed's scaling).
_PANELS: tuple[tuple[str, str], ...] = (
    ("E", r"$\lambda_E\,E_{ref}$  (non-dim.)"),
    ("h", r"$\lambda_h\,h_{ref}$  (non-dim.)"),
    ("gamma", r"$\lambda_\gamma$  (per rad, non-dim.)"),
    ("W", r"$\lambda_W\,W_0$  (non-dim.)"),
)


def scaled_adjoints(solution: Solution) -> dict[str, np.ndarray]:
    """The solution's adjoints in the seed's scaling, ``lambda_i S_i``, by state name.

    Raises
    ------
    ValueError
        If the solution has no costates.
    """
    if solution.costates is None:
        raise ValueError("the solution has no costates to plot")
    pr = solution.problem
    S = np.asarray(pr.costate_scales if pr.costate_scales is not None else
                   pr.with_scales(solution.as_guess()).x_scale, float)
    lam = np.asarray(solution.costates, float) * S[:, None]
    return dict(zip(solution.problem.state_names, lam, strict=True))


#: |lambda_Q| (scaled, per unit of Q) below which the legend prints "0": a multiplier
#: this small against lambda_W W0 = -1 at t_f is a rounding residue (of order 1e-30), not
#: an active heat-load limit.
LAMBDA_Q_ZERO = 1e-12


def lambda_q_text(solution: Solution, lam_q: np.ndarray | None) -> str:
    """The legend's ``lambda_Q`` (constant along the trajectory): its value, or why it is 0."""
    if lam_q is None:
        return ""
    case = case_of(solution)
    if case is not None and case.mission.heat_load_max_BTU_ft2 is None:
        return ", $\\lambda_Q$ = 0 (no heat-load limit)"
    value = float(np.median(lam_q))
    if not abs(value) > LAMBDA_Q_ZERO:
        return ", $\\lambda_Q$ = 0 (heat-load limit inactive)"
    return f", $\\lambda_Q$ = {value:.2g}"


def fig06_adjoints(solutions: Solution | Mapping[str, Solution],
                   path: str | os.PathLike[str]) -> Path:
    """Write the seed's Figure 6, the adjoint histories, and return the path.

    Four panels against time (s): ``lambda_E E_ref``, ``lambda_h h_ref``,
    ``lambda_gamma`` and ``lambda_W W0`` (the seed's non-dimensional
    adjoints; ``lambda = dJ/dx`` with ``J = -W(tf)/W0``).  The constant
    ``lambda_Q`` is given in the legend: 0 with its reason when the case
    has no heat-load limit or the multiplier is a numerical zero
    (:data:`LAMBDA_Q_ZERO`).

    Parameters
    ----------
    solutions : Solution or mapping of str to Solution
        One solution, or several to overlay (label -> solution).
    path : path-like
        PNG file to write (atomically).
    """
    sols = {default_label(solutions, method=True): solutions} \
        if isinstance(solutions, Solution) else dict(solutions)
    if not sols:
        raise ValueError("no solutions to plot")
    fig = _new_figure(figsize=(8.0, 6.0))
    axes = fig.subplots(2, 2, sharex=True).ravel()
    for k, (label, sol) in enumerate(sols.items()):
        lam = scaled_adjoints(sol)
        extra = lambda_q_text(sol, lam.get("Q"))
        for ax, (name, _ylabel) in zip(axes, _PANELS, strict=True):
            if name not in lam:
                continue
            ax.plot(sol.t, lam[name], lw=1.4, color=f"C{k}",
                    label=label + extra if ax is axes[0] else None)
    for ax, (_name, ylabel) in zip(axes, _PANELS, strict=True):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("time (s)")
    # below the panels: inside one it covers a curve's start (the adjoints start apart)
    fig.legend(*axes[0].get_legend_handles_labels(), fontsize=7, loc="outside lower center")
    fig.suptitle("Fig. 6. Adjoint time histories (seed's non-dimensional scaling, "
                 r"$\lambda = \partial J/\partial x$, $J = -W(t_f)/W_0$)", fontsize=9)
    return save_figure(fig, path)
