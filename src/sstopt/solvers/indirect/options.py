"""Options of the indirect (shooting) solver."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["IndirectOptions"]


@dataclass(frozen=True)
class IndirectOptions:
    """Options of the indirect (shooting) solver.

    Parameters
    ----------
    steps : int
        Fourth-order Runge-Kutta steps over the trajectory.  600 reproduces
        2400 steps to 1e-9 in the unknowns on the baseline.
    max_steps : int
        When the only failed checks are those of the integration accuracy
        (Hamiltonian constancy, step halving, re-simulation), the converged
        answer is re-solved with twice the steps, up to this many.  Junctions
        of clamped and free control arcs (a kink in the control) cost RK4 its
        order locally: the saturated double integrator of the tests needs
        2400 steps for ``|H - H_ref| T < 1e-7``.
    segments : int
        Shooting segments: 1 is the seed's single shooting; more (a divisor
        of ``steps``) is multiple shooting, more robust from poor guesses.
    grid_exponent : float or None
        Steps are uniform in ``s = sigma ** (1 / grid_exponent)``; an exponent
        above 1 crowds steps near ``t0``.  None: 2.5 when stopping on a state
        (the ascent's ``Q`` grows slowly during the fast initial dive: with 600
        steps this brings the final-state error from 2e-5 at exponent 1.5 to
        1.4e-6), 1.0 in time.
    newton_per_stage : int
        Newton iterations on ``dH/du = 0`` at each Runge-Kutta stage, started
        from the previous stage's control.
    newton_start : int
        Newton iterations at ``t0`` (and at each segment start).
    newton_guess : int
        Newton iterations on ``dH/du = 0`` at the start of every step from the
        guess's control there (interpolated in time); the result replaces the
        control carried from the previous step when its Hamiltonian is lower
        (the minimum principle picks the control of least ``H``), so that the
        integration follows a control that jumps (a switch between bounds, a
        change of branch) where the guess does.  0 disables the candidate.
    control_step_max : float
        Largest Newton step of the control, control units (rad).
    u_start : tuple of float or None
        First guess of the control at ``t0`` when the guess has no control
        (the seed's continuation from scratch); None is the seed's 1 deg
        (0.01745 rad) for every control, clamped into the bounds.
    stop_state : str or None
        Name of the monotone state used as the stopping condition; "auto"
        takes the problem's ``stop_state``; None forces the final time as
        the unknown.
    free_stop : {"joint", "search"}
        When the stopping state's final value is free: solve its value together
        with the adjoints ("joint"), or search it by the seed's outer iteration
        on ``lambda_Q = 0`` ("search").
    tol : float
        Convergence of the shooting: ``max |r| <= tol`` (scaled residuals).
    max_iter : int
        Newton iterations.
    sigma_min : float
        Smallest Newton step size before giving up.
    broyden : bool
        Broyden updates of the Jacobian between exact evaluations.
    hamiltonian_tol : float
        Largest accepted ``max |H(t) + dphi/dtf| T`` and ``max |dH/du| T``
        along the solution (``T`` the problem's typical final time, s); also
        the tolerance on the sign of the switching function ``dH/du T`` where
        the control is on a bound.
    refine_tol : float
        Largest accepted change of the unknowns (scaled) when the integration
        step is halved, estimated by one Newton step (the integration error of
        the answer).
    resim_tol : float
        Largest accepted re-simulation error (``Solution.check``), in state
        scales over the whole path (``resim_path_max_scaled_error``).
    objective_tol : float
        Largest accepted ``|J - J_direct|`` when started from a direct solution.
    jit : bool
        Compile the shooting functions in this process with CasADi's jit
        (needs a C compiler; about 10 s once per structure).  Without it they
        come as machine code from the disk cache of :mod:`.native` when it
        holds them (``SSTOPT_COMPILE``; filled in the background by default),
        and run in CasADi's virtual machine otherwise; the numbers are the same.
    scales : tuple of float or None
        State scales ``S`` of the unknowns and residuals; None: the problem's
        ``adjoint_scales``.
    time_limit_s : float
        Wall-time budget of one shooting solve from a guess (``solve_from``: the active
        sets tried, the Newton iterations, the finer integrations), s; ``inf``: none.
        Newton stops at it, not converged, and says so.  The auto method's polish gets
        what the direct solve left of its ``time_limit_s``.
    """

    steps: int = 600
    max_steps: int = 4800
    segments: int = 1
    grid_exponent: float | None = None
    newton_per_stage: int = 2
    newton_start: int = 40
    newton_guess: int = 3
    control_step_max: float = 0.1
    u_start: tuple[float, ...] | None = None
    stop_state: str | None = "auto"
    free_stop: str = "joint"
    tol: float = 1e-10
    max_iter: int = 30
    sigma_min: float = 1.0 / 1024
    broyden: bool = True
    hamiltonian_tol: float = 1e-7
    refine_tol: float = 1e-6
    resim_tol: float = 1e-6
    objective_tol: float = 1e-5
    jit: bool = False
    scales: tuple[float, ...] | None = None
    time_limit_s: float = math.inf
