"""Damped Newton on the shooting residuals (the seed's eq. A.1.9 with a step size sigma)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["BROYDEN_REDUCTION", "NewtonResult", "damped_newton"]

#: A full Newton step that brings the residual norm below this fraction of its value is
#: followed by Broyden's update of the Jacobian instead of a new one (a Jacobian costs
#: about ten integrations): a step that reduces the residual five-fold is converging,
#: and a fresh Jacobian there costs more than the Broyden steps it saves.  The Table 2
#: cases and the basin designs end on the same answers as with 0.1 (W(tf)/W0 within
#: 2e-12; the Jacobians saved: benchmarks/README.md).
BROYDEN_REDUCTION = 0.2


@dataclass
class NewtonResult:
    """Outcome of :func:`damped_newton`.

    Attributes
    ----------
    z : ndarray
        Last accepted unknowns.
    r : ndarray
        Residuals there.
    converged : bool
        Whether ``max|r| <= tol``.
    iterations : int
        Newton iterations (Jacobian evaluations).
    nfev : int
        Residual evaluations (integrations), including the line search.
    message : str
        Why it stopped.
    log : list of dict
        One entry per iteration: residual norm, step size sigma, step norm.
    jacobian : ndarray or None
        Exact Jacobian at the last accepted point (None when it was a Broyden update).
    njev : int
        Jacobian evaluations.
    last_jacobian : ndarray or None
        The last Jacobian used, exact or Broyden-updated.
    """

    z: np.ndarray
    r: np.ndarray
    converged: bool
    iterations: int
    nfev: int
    message: str
    log: list[dict[str, float]] = field(default_factory=list)
    jacobian: np.ndarray | None = None
    njev: int = 0
    last_jacobian: np.ndarray | None = None

    @property
    def residual_norm(self) -> float:
        """``max |r|`` at the last accepted point."""
        return float(np.max(np.abs(self.r))) if self.r.size else 0.0


def _line_search(fun_r, z, dz, norm, tol, sigma_min, project):
    """Halve ``sigma`` from 1 until ``z + sigma dz`` decreases the residual sufficiently.

    Returns ``(accepted, sigma, z_trial, r_trial, norm_trial, evaluations)``.
    """
    sigma, n = 1.0, 0
    zt, rt, nt = z, None, math.inf
    while sigma >= sigma_min:
        zt = z + sigma * dz
        if project is not None:
            zt = project(zt)
        rt = fun_r(zt)
        n += 1
        if np.all(np.isfinite(rt)):
            nt = float(np.linalg.norm(rt))
            if nt < (1.0 - 1e-4 * sigma) * norm or float(np.max(np.abs(rt))) <= tol:
                return True, sigma, zt, rt, nt, n
        sigma *= 0.5
    return False, sigma, zt, rt, nt, n


def damped_newton(fun_rj: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                  fun_r: Callable[[np.ndarray], np.ndarray], z0: np.ndarray, *,
                  tol: float = 1e-10, max_iter: int = 30, sigma_min: float = 1.0 / 1024,
                  project: Callable[[np.ndarray], np.ndarray] | None = None,
                  max_step: float | None = None, broyden: bool = True,
                  deadline: float | None = None,
                  jacobian: np.ndarray | None = None,
                  residual: np.ndarray | None = None) -> NewtonResult:
    """Solve ``r(z) = 0`` by Newton's method damped by a step size ``sigma`` in (0, 1].

    This is the seed's update (A.1.9), ``z <- z - sigma J^-1 r``.  The full
    step is tried first; while the residual norm does not decrease
    sufficiently (or the integration fails: non-finite residuals) ``sigma``
    is halved, down to ``sigma_min``.  With ``broyden`` the Jacobian is
    updated by Broyden's rank-one formula after a full step that brought the
    residual norm below :data:`BROYDEN_REDUCTION` times its value, and evaluated
    afresh otherwise (a full Jacobian costs about ten integrations).

    Parameters
    ----------
    fun_rj : callable
        ``z -> (r, J)``.
    fun_r : callable
        ``z -> r`` (cheaper, for the line search).
    z0 : ndarray
        Start.
    tol : float
        Convergence when ``max |r| <= tol``.
    max_iter : int
        Newton iterations.
    sigma_min : float
        Smallest step size before giving up.
    project : callable, optional
        Maps a trial point back into the admissible set (e.g. keeps tf > 0).
    max_step : float, optional
        Largest ``max |sigma dz|`` of one step (a trust region on the unknowns).
    broyden : bool
        Allow Broyden updates of the Jacobian.
    deadline : float or None
        ``time.monotonic()`` past which no new iteration starts (the solve's budget): it
        ends not converged, saying so.
    jacobian : ndarray, optional
        A Jacobian from near ``z0`` (a continuation's previous point): the first step
        uses it instead of a new one, and it is treated as a Broyden-updated one
        afterwards (replaced by an exact one once a step with it fails or converges
        slowly).  A continuation step then costs one Jacobian fewer.
    residual : ndarray, optional
        ``fun_r(z0)``, when the caller has evaluated it already: with ``jacobian`` it is
        not evaluated again (without, the start's Jacobian evaluation returns it anyway).
    """
    z = np.asarray(z0, float).copy()
    n = z.size
    if (jacobian is not None and np.shape(jacobian) == (n, n)
            and np.all(np.isfinite(jacobian))):
        given = residual is not None and np.shape(residual) == np.shape(z)
        r = np.array(residual, float) if given else fun_r(z)
        J = np.array(jacobian, float)
        nfev, njev = 0 if given else 1, 0
        exact = False
    else:
        r, J = fun_rj(z)
        nfev, njev = 1, 1
        exact = True
    log: list[dict[str, float]] = []

    def done(converged, it, message):
        return NewtonResult(z, r, converged, it, nfev, message, log, J if exact else None,
                            njev, J)

    if not np.all(np.isfinite(r)):
        return done(False, 0, "the integration from the start point failed (non-finite "
                    "residuals)")
    norm = float(np.linalg.norm(r))
    for it in range(1, max_iter + 1):
        if float(np.max(np.abs(r))) <= tol:
            return done(True, it - 1, f"converged: max|r| = {np.max(np.abs(r)):.2e} after "
                        f"{it - 1} iterations")
        if deadline is not None and time.monotonic() > deadline:
            return done(False, it - 1, f"the time budget (time_limit_s) ran out after "
                        f"{it - 1} Newton iterations; max|r| = {np.max(np.abs(r)):.2e}")
        if not np.all(np.isfinite(J)):
            return done(False, it - 1, "non-finite Jacobian")
        try:
            dz = -np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            dz = -np.linalg.lstsq(J, r, rcond=None)[0]
        if max_step is not None:
            big = float(np.max(np.abs(dz)))
            if big > max_step:
                dz *= max_step / big
        accepted, sigma, zt, rt, nt, n = _line_search(fun_r, z, dz, norm, tol, sigma_min,
                                                      project)
        nfev += n
        if not accepted:
            if not exact:           # a stale Jacobian: refresh it and try again
                r, J = fun_rj(z)
                nfev += 1
                njev += 1
                exact = True
                continue
            return done(False, it, f"the damped Newton step failed (no decrease of the "
                        f"residual down to sigma = {sigma_min:.1e}); max|r| = "
                        f"{np.max(np.abs(r)):.2e}")
        step = zt - z
        log.append({"iteration": it, "residual_norm": nt, "sigma": sigma,
                    "step_norm": float(np.max(np.abs(step)))})
        if broyden and sigma == 1.0 and nt < BROYDEN_REDUCTION * norm:
            # Broyden's rank-one update of J from the step just taken.
            J = J + np.outer(rt - r - J @ step, step) / float(step @ step)
            exact = False
            z, r, norm = zt, rt, nt
        else:
            z = zt
            r, J = fun_rj(z)
            nfev += 1
            njev += 1
            exact = True
            norm = float(np.linalg.norm(r))
        if not math.isfinite(norm):
            return done(False, it, "non-finite residual")
    converged = float(np.max(np.abs(r))) <= tol
    return done(converged, max_iter,
                f"converged: max|r| = {np.max(np.abs(r)):.2e} after {max_iter} iterations"
                if converged else f"no convergence in {max_iter} Newton iterations; max|r| = "
                f"{np.max(np.abs(r)):.2e}")
