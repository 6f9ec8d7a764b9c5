"""Solutions of multi-phase problems: one :class:`~sstopt.solution.Solution` per phase.

A :class:`MultiPhaseSolution` is a :class:`~sstopt.solution.Solution` of the whole
trajectory (status, message, objective, checks, parameter sensitivities, and the
phases' histories concatenated on the problem's clock in :attr:`t`, :attr:`x`,
:attr:`u`) with each phase's own solution in :attr:`MultiPhaseSolution.phases`.  A
phase's solution (:class:`PhaseSolution`) carries its times on the problem's clock
too; it re-simulates on its own clock from its own initial state (the chain through
the links is the solver's check, ``checks["phases"]``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .solution import Solution, generic_summary


@dataclass(frozen=True)
class ShiftedControl:
    """``control(t - t0)``: a phase's control (on its own clock) on the problem's clock."""

    base: Any
    t0: float

    def __call__(self, t: float) -> np.ndarray:
        """The control at time ``t`` (s, the problem's clock)."""
        return self.base(t - self.t0)

    def at_times(self, t: np.ndarray) -> np.ndarray:
        """The control at every time of ``t`` (n_u by t.size)."""
        t = np.asarray(t, float)
        at = getattr(self.base, "at_times", None)
        if at is not None:
            return at(t - self.t0)
        return np.column_stack([np.atleast_1d(self.base(v - self.t0)) for v in t])


@dataclass
class PhaseSolution(Solution):
    """One phase of a :class:`MultiPhaseSolution`: times on the problem's clock.

    ``problem`` is the phase's single-phase form (on its own clock, ``tf`` its
    duration: :meth:`~sstopt.problem.phases.MultiPhaseProblem.phase_problem`);
    ``t0`` its start time, s.  :meth:`resimulate` and :meth:`check` work on the
    phase's own clock and return times on the problem's.
    """

    t0: float = 0.0
    name: str = ""

    @property
    def duration(self) -> float:
        """The phase's duration, s."""
        return float(self.t[-1] - self.t[0])

    def local(self) -> Solution:
        """This phase on its own clock (times from 0, the control unshifted)."""
        control = self.control.base if isinstance(self.control, ShiftedControl) else self.control
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(Solution)}
        fields.update(t=self.t - self.t0, control=control)
        return Solution(**fields)

    def resimulate(self, *args, **kwargs):
        """:meth:`Solution.resimulate` on the phase's clock; times on the problem's."""
        t_eval = kwargs.get("t_eval")
        if t_eval is not None:
            kwargs["t_eval"] = np.asarray(t_eval, float) - self.t0
        out = self.local().resimulate(*args, **kwargs)
        out.t = np.asarray(out.t, float) + self.t0
        return out

    def check(self) -> dict[str, Any]:
        """:meth:`Solution.check` on the phase's clock (figures stored here too)."""
        local = self.local()
        checks = local.check()
        self.checks.update(checks)
        return checks


@dataclass(repr=False)        # Solution's one-line repr, not a field-by-field dump
class MultiPhaseSolution(Solution):
    """The solution of a :class:`~sstopt.problem.phases.MultiPhaseProblem`.

    Attributes (beyond :class:`~sstopt.solution.Solution`'s)
    ------------------------------------------------------
    phases : dict of str to PhaseSolution
        Each phase's solution, in the problem's phase order.
    state_names, control_names : tuple of str
        The rows of the concatenated :attr:`x` and :attr:`u`: every phase's states
        (controls) in order of first appearance; a phase without one of them has NaN
        there.
    """

    phases: dict[str, PhaseSolution] = field(default_factory=dict)
    state_names: tuple[str, ...] = ()
    control_names: tuple[str, ...] = ()

    @property
    def phase_boundaries(self) -> list[float]:
        """The start time of every phase after the first, s (where the figures mark them)."""
        return [ph.t0 for ph in list(self.phases.values())[1:]]

    def integral(self, name: str) -> np.ndarray:
        """The running integral ``name`` over the whole trajectory (at every time of :attr:`t`):
        each phase's (:meth:`Solution.integral`) added to where the phases before it ended;
        constant over a phase that does not define it."""
        if not any(name in ph.problem.integrals for ph in self.phases.values()):
            raise KeyError(f"{self.problem.name}: no phase has an integral {name!r}")
        parts, offset = [], 0.0
        for ph in self.phases.values():
            own = (ph.integral(name) if name in ph.problem.integrals
                   else np.zeros(ph.t.size))
            parts.append(own + offset)
            offset = float(parts[-1][-1])
        return np.concatenate(parts)

    def __reduce__(self):
        """Pickle by the problem's ``recipe`` (as :class:`~sstopt.solution.Solution`): the
        problem is rebuilt on loading, each phase's form from it with the scales it was
        solved with."""
        recipe = self.problem.recipe
        if recipe is None:
            raise TypeError(f"{self.problem.name}: a solution can be pickled only when its "
                            f"problem has a recipe (MultiPhaseProblem.recipe)")
        state = {k: v for k, v in self.__dict__.items() if k not in ("problem", "phases")}
        phases = {n: ({k: v for k, v in ph.__dict__.items() if k != "problem"},
                      {k: getattr(ph.problem, k) for k in _SCALES})
                  for n, ph in self.phases.items()}
        return (_rebuild, (recipe[0], tuple(recipe[1]), state, phases))

    def as_guess(self):
        """A multi-phase solution starts another solve as itself (pass it as ``guess``)."""
        return self

    def resimulate(self, *args, **kwargs):
        """Not defined on the whole trajectory: re-simulate ``phases[name]``, or read the
        solver's chained re-simulation in ``checks["phases"]``."""
        raise TypeError(f"{self.problem.name}: re-simulate a multi-phase solution phase by "
                        f"phase (solution.phases[name].resimulate())")

    def check(self) -> dict[str, Any]:
        """The solver's checks (a multi-phase solution is checked when it is solved)."""
        return self.checks

    def summary(self) -> dict[str, Any]:
        """Status, objective, and each phase's start, end and final state (JSON-safe)."""
        if self.problem.summary is not None:
            return self.problem.summary(self)
        return generic_summary(self, phases=phase_records(self))


#: The scales of a phase's form that a pickled solution keeps (derived when it was solved).
_SCALES = ("x_scale", "u_scale", "tf_guess")


def _rebuild(builder, args: tuple, state: dict, phases: dict) -> MultiPhaseSolution:
    sol = MultiPhaseSolution.__new__(MultiPhaseSolution)
    sol.__dict__.update(state)
    sol.problem = builder(*args)
    sol.phases = {}
    for name, (fields, scales) in phases.items():
        ph = PhaseSolution.__new__(PhaseSolution)
        ph.__dict__.update(fields)
        ph.problem = dataclasses.replace(sol.problem.phase_problem(name), **scales)
        sol.phases[name] = ph
    return sol


def phase_records(sol: MultiPhaseSolution) -> list[dict[str, Any]]:
    """Each phase's name, start and end times (s) and initial and final states."""
    out = []
    for name, ph in sol.phases.items():
        names = ph.problem.state_names
        out.append({"name": name, "t0_s": float(ph.t[0]), "tf_s": float(ph.t[-1]),
                    "initial": {n: float(ph.x[i, 0]) for i, n in enumerate(names)},
                    "final": {n: float(ph.x[i, -1]) for i, n in enumerate(names)}})
    return out


def concatenate(phases: dict[str, PhaseSolution]) -> tuple[np.ndarray, ...]:
    """``(t, x, u, costates, state_names, control_names)`` of the phases end to end."""
    states: list[str] = []
    controls: list[str] = []
    for ph in phases.values():
        states += [n for n in ph.problem.state_names if n not in states]
        controls += [n for n in ph.problem.control_names if n not in controls]
    parts = []
    for ph in phases.values():
        n = ph.t.size
        x, u, lam = (np.full((len(states), n), np.nan), np.full((len(controls), n), np.nan),
                     np.full((len(states), n), np.nan))
        for i, s in enumerate(ph.problem.state_names):
            x[states.index(s)] = ph.x[i]
            if ph.costates is not None:
                lam[states.index(s)] = ph.costates[i]
        for i, c in enumerate(ph.problem.control_names):
            u[controls.index(c)] = ph.u[i]
        parts.append((ph.t, x, u, lam))
    t = np.concatenate([p[0] for p in parts])
    return (t, np.hstack([p[1] for p in parts]), np.hstack([p[2] for p in parts]),
            np.hstack([p[3] for p in parts]), tuple(states), tuple(controls))


@dataclass(frozen=True)
class PhasedControl:
    """The control of a multi-phase solution on the problem's clock (each phase's in turn)."""

    starts: tuple[float, ...]
    controls: tuple[Any, ...]
    rows: tuple[tuple[int, ...], ...]
    n_u: int

    def __call__(self, t: float) -> np.ndarray:
        """The control at ``t`` (s); NaN for a control the phase there does not have."""
        k = max(0, int(np.searchsorted(self.starts, t, side="right")) - 1)
        out = np.full(self.n_u, np.nan)
        out[list(self.rows[k])] = self.controls[k](t)
        return out


__all__ = ["MultiPhaseSolution", "PhaseSolution", "PhasedControl", "ShiftedControl",
           "concatenate", "phase_records"]
