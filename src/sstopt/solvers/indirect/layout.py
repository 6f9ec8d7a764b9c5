"""The layout of a shooting problem: its unknowns, residuals, scales and parametrisation.

What :class:`~.shooter.Shooter` integrates and solves for is fixed by a
:class:`ShootingLayout` (see :mod:`.shooter` for the two parametrisations,
``"time"`` and ``"stop"``, and the scaling); its source is part of the
compiled shooting functions' cache key (:mod:`.native`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["ShootingLayout"]


@dataclass(frozen=True)
class ShootingLayout:
    """Structure of one shooting problem (what is known, free and unknown).

    Parameters
    ----------
    mode : {"time", "stop"}
        Independent variable: normalised time, or the stopping state.
    stop : int or None
        Index of the stopping state (mode "stop").
    fixed : tuple of int
        States with a prescribed final value (their target is a residual);
        in mode "stop" with a given ``L`` the stopping state is not listed.
    free : tuple of int
        States with a free final value (transversality is a residual).
    L_free : bool
        Whether ``L`` (tf, or the stopping value) is an unknown.
    steps : int
        Runge-Kutta steps over the whole trajectory.
    segments : int
        Shooting segments (1 = single shooting).
    newton_per_stage : int
        Newton iterations for the control at each Runge-Kutta stage.
    newton_start : int
        Newton iterations for the control at the start of each segment.
    newton_guess : int
        Newton iterations from the guess's control at the end of each step
        (0: no guess candidate, the control is carried from the previous step).
    control_step_max : float
        Largest Newton step of the control per iteration (control units).
    scales : tuple of float
        State scales ``S``: the unknowns and residuals use ``x / S`` and ``lambda S``.
    time_scale : float
        Scale of the Hamiltonian residual (s).
    L_scale : float
        Scale of the unknown ``L``.
    """

    mode: str
    stop: int | None
    fixed: tuple[int, ...]
    free: tuple[int, ...]
    L_free: bool
    steps: int
    segments: int
    newton_per_stage: int
    newton_start: int
    control_step_max: float
    scales: tuple[float, ...]
    time_scale: float
    L_scale: float
    newton_guess: int = 0

    def __post_init__(self):
        if self.steps % self.segments:
            raise ValueError(f"steps ({self.steps}) must be a multiple of segments "
                             f"({self.segments})")
        if self.mode not in ("time", "stop"):
            raise ValueError(f"unknown shooting mode {self.mode!r}")

    @property
    def n_x(self) -> int:
        """Number of states."""
        return len(self.scales)

    @property
    def free_time(self) -> bool:
        """Whether the final time is free (closed by ``H(tf) + dphi/dtf = 0``)."""
        return self.mode == "stop" or self.L_free

    @property
    def n_z(self) -> int:
        """Number of unknowns."""
        return self.n_x * (2 * self.segments - 1) + int(self.L_free)

    def unknown_names(self, state_names: Sequence[str]) -> list[str]:
        """Labels of the unknowns, in order."""
        names = [f"lambda_{s}(t0)" for s in state_names]
        for j in range(1, self.segments):
            names += [f"{s}[{j}]" for s in state_names]
            names += [f"lambda_{s}[{j}]" for s in state_names]
        if self.L_free:
            names.append("tf" if self.mode == "time" else f"{state_names[self.stop]}(tf)")
        return names

    def residual_names(self, state_names: Sequence[str]) -> list[str]:
        """Labels of the residuals, in order."""
        names = []
        for j in range(1, self.segments):
            names += [f"continuity {s}[{j}]" for s in state_names]
            names += [f"continuity lambda_{s}[{j}]" for s in state_names]
        names += [f"{state_names[i]}(tf) - target" for i in self.fixed]
        names += [f"lambda_{state_names[i]}(tf) - dphi/d{state_names[i]}" for i in self.free]
        if self.free_time:
            names.append("H(tf) + dphi/dtf")
        return names
