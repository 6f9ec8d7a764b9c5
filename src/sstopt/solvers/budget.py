"""The budget of one direct solve: wall time, and the memory of each NLP it builds.

A solve (:class:`~sstopt.solvers.direct.DirectCollocation`) starts a :class:`Budget`
from its options (``time_limit_s``, ``memory_limit_mb``).  Every IPOPT run is given
what is left of the time (IPOPT's ``max_wall_time``, rounded down by less than 9 % to
a grid of eight steps per doubling, :func:`wall_bucket`, so that a transcription
solved again keeps a few solver variants), no NLP is started once the time is out,
and no mesh is built whose NLP the memory estimate (:func:`nlp_memory_mb`) puts above
the limit: the refinement then stops with :class:`BudgetExhausted`, and the solve ends
``not_converged`` with the best answer found, the reason and what to try next.  A
refinement whose pace cannot reach its tolerance within what is left (:func:`forecast`)
ends the solve the same way, at once, rather than at the limit.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

#: Memory of one Radau NLP (graph, derivatives, IPOPT and its linear solver), bytes per
#: squared collocation point: it grows with the square of the points, not with the
#: states (3 and 5 states alike: 27-34 MB at 500 points, 346 MB at 2,000, 10.8 GB at
#: 11,000; benchmarks/README.md, "Memory of one NLP").
MEMORY_BYTES_PER_POINT2 = 90.0

#: Shortest IPOPT wall-time limit given, s (below it the solve is as good as out of time).
MIN_WALL_S = 0.5

#: IPOPT's return status when its ``max_wall_time`` stopped it.
WALL_TIME_STATUS = "Maximum_WallTime_Exceeded"


#: Levels the refinement must have solved before :func:`forecast` judges its progress.
FORECAST_LEVELS = 3

#: :func:`forecast` stops a refinement whose projected need is this many times what is left
#: (a margin: hp refinement converges in steps, an error may drop tenfold in one level).
FORECAST_MARGIN = 3.0

#: :func:`forecast` judges only an error above this many times the tolerance (near it, the
#: last levels' knots and objective decide, not the pace).
FORECAST_FAR = 100.0


def forecast(history: list[tuple[float, float]], tol: float, levels_left: int,
             remaining_s: float) -> str | None:
    """Why the refinement cannot end within its budget at its pace, or None.

    ``history`` holds ``(elapsed s, estimated error)`` of each level solved so far.  An
    error within :data:`FORECAST_FAR` times ``tol`` is never judged.  From
    the last :data:`FORECAST_LEVELS`, the error falls by a factor ``r`` per level
    (geometric mean); reaching ``tol`` needs ``n = log(e / tol) / log(1 / r)`` more levels,
    each at least as long as the last one.  When ``n`` exceeds :data:`FORECAST_MARGIN`
    times the refinements left (``levels_left``), or its time the margin times the time
    left (``remaining_s``), the refinement would end by one of those limits anyway,
    minutes later: the sentence says so (the caller ends the solve ``not_converged``).
    """
    if len(history) < FORECAST_LEVELS:
        return None
    e0, e1 = history[-FORECAST_LEVELS][1], history[-1][1]
    if not (e1 > FORECAST_FAR * tol and e0 > 0.0):
        return None
    r = (e1 / e0) ** (1.0 / (FORECAST_LEVELS - 1))
    per_level = history[-1][0] - history[-2][0]
    n = math.inf if r >= 1.0 else math.log(e1 / tol) / math.log(1.0 / r)
    need_s = n * per_level
    if n <= FORECAST_MARGIN * levels_left and need_s <= FORECAST_MARGIN * remaining_s:
        return None
    pace = ("does not fall" if r >= 1.0 else
            f"falls by {1.0 / r:.2g}x per level: about {math.ceil(n)} more levels"
            + (f" of {per_level:.0f} s or more" if per_level >= 1.0 else ""))
    return (f"the mesh refinement cannot end within its budget at its pace: the estimated "
            f"error {e1:.1e} (tolerance {tol:.0e}) {pace}, against "
            f"{levels_left} refinements (refinement.max_refinements) and {remaining_s:.0f} s "
            f"(time_limit_s) left")


class BudgetExhausted(Exception):
    """The solve's time or memory budget ends the refinement (the message says which)."""


def nlp_memory_mb(points: int) -> float:
    """Estimated peak memory of the NLP of a mesh with ``points`` collocation points, MB."""
    return MEMORY_BYTES_PER_POINT2 * float(points) ** 2 / 1e6


#: Steps of :func:`wall_bucket`'s grid per doubling of the time: IPOPT gets at least
#: ``2^(-1/8)`` (92 %) of what is left.
WALL_STEPS = 8


def wall_bucket(remaining: float) -> float | None:
    """IPOPT's ``max_wall_time`` for ``remaining`` seconds: the grid value at or below it.

    The grid is ``2^(k / WALL_STEPS)`` s (:data:`WALL_STEPS`): within 9 % of what is left,
    and the same value for solves that start with about as much left (the solver variant
    of a transcription is built once per value).  None (no limit) for an infinite
    budget; :data:`MIN_WALL_S` at least.
    """
    if not math.isfinite(remaining):
        return None
    r = max(remaining, MIN_WALL_S)
    k = math.floor(WALL_STEPS * math.log2(r) + 1e-9)
    return max(MIN_WALL_S, min(r, 2.0 ** (k / WALL_STEPS)))


@dataclass
class Budget:
    """What is left of one solve's budget.

    Parameters
    ----------
    time_limit_s : float
        Wall seconds from the start (``inf``: none).
    memory_limit_mb : float
        Largest estimated memory of one NLP, MB.
    """

    time_limit_s: float = math.inf
    memory_limit_mb: float = math.inf
    start: float = field(default_factory=time.monotonic)
    #: Set once the budget has stopped something: the solve then starts nothing new.
    exhausted: bool = False

    @classmethod
    def from_options(cls, options) -> Budget:
        """The budget of ``options`` (a :class:`~sstopt.solvers.options.DirectOptions`)."""
        return cls(float(options.time_limit_s), float(options.memory_limit_mb))

    def elapsed(self) -> float:
        """Seconds since the solve started."""
        return time.monotonic() - self.start

    def remaining(self) -> float:
        """Seconds left (``inf`` without a limit)."""
        return self.time_limit_s - self.elapsed()

    def expired(self) -> bool:
        """True once the time is out."""
        return self.remaining() <= 0.0

    def ipopt_wall_time(self) -> float | None:
        """The ``max_wall_time`` of the next IPOPT run (:func:`wall_bucket`)."""
        return wall_bucket(self.remaining())

    def time_message(self) -> str:
        """Why the time ended the solve, and what to try."""
        return (f"the time budget of {self.time_limit_s:g} s (time_limit_s, DirectOptions) "
                f"ran out after {self.elapsed():.1f} s; raise time_limit_s, or loosen "
                f"refinement.tol or refinement.objective_tol")

    def check_time(self) -> None:
        """Raise :class:`BudgetExhausted` once the time is out."""
        if self.expired():
            self.stop()

    def stop(self) -> None:
        """Raise :class:`BudgetExhausted` for the time (IPOPT's wall-time limit was hit)."""
        self.exhausted = True
        raise BudgetExhausted(self.time_message())

    def give_up(self) -> None:
        """Mark the budget as spent without raising (the refinement's :func:`forecast` said
        it cannot end within it): the solve then starts nothing new."""
        self.exhausted = True

    def check_memory(self, intervals: int, points: int) -> None:
        """Raise :class:`BudgetExhausted` when a mesh's NLP would exceed the memory limit."""
        need = nlp_memory_mb(points)
        if need > self.memory_limit_mb:
            self.exhausted = True
            raise BudgetExhausted(
                f"the next mesh ({intervals} intervals, {points} collocation points) would "
                f"need about {need:.0f} MB by the memory estimate, above memory_limit_mb "
                f"({self.memory_limit_mb:g} MB, DirectOptions); raise memory_limit_mb, or "
                f"loosen refinement.tol")

    def remaining_options(self, options):
        """``options`` with ``time_limit_s`` set to what is left (for a nested solve)."""
        return dataclasses.replace(options, time_limit_s=max(self.remaining(), 0.0))


__all__ = ["FORECAST_LEVELS", "FORECAST_MARGIN", "MEMORY_BYTES_PER_POINT2", "Budget",
           "BudgetExhausted", "FORECAST_FAR", "WALL_STEPS", "forecast", "nlp_memory_mb",
           "wall_bucket"]
