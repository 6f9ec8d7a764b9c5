"""Options of the solvers: one dataclass per solver class, the one source of the defaults.

Plain dataclasses without numerical imports, so that the defaults can be read
quickly (the application maps its own keys onto them: :mod:`sstopt.config.solver_keys`).
Each option is declared once: the direct
solver's groups (:class:`RefinementOptions`, :class:`CertificateOptions`,
:class:`Tolerances`) are the options of the functions that use them
(:func:`sstopt.solvers.mesh.refine_mesh`, :func:`sstopt.solvers.certificate.certify`,
:func:`sstopt.solvers.verdict.standard_failures`), nested in :class:`DirectOptions`.
Every value is checked when an options object is built: a bad one is a
``ValueError`` naming the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: Accepted values of ``DirectOptions.graph`` and ``DirectOptions.compile_mode``.
GRAPHS = ("MX", "SX")
COMPILE_MODES = (None, "off", "cached", "async", "sync", "fill")


def _check(obj, positive=(), at_least_one=(), non_negative=()) -> None:
    """ValueError naming the first field of ``obj`` out of its range."""
    name = type(obj).__name__
    for f in positive:
        v = getattr(obj, f)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name}.{f} must be a positive number, got {v!r}")
    for f in at_least_one:
        v = getattr(obj, f)
        if not (isinstance(v, int) and v >= 1):
            raise ValueError(f"{name}.{f} must be an integer of at least 1, got {v!r}")
    for f in non_negative:
        v = getattr(obj, f)
        if not (isinstance(v, int) and v >= 0):
            raise ValueError(f"{name}.{f} must be a non-negative integer, got {v!r}")


@dataclass(frozen=True)
class RefinementOptions:
    """How the direct solver refines its mesh, and when it stops.

    Parameters
    ----------
    tol : float
        Accepted estimated error of the dynamics on every interval, in state scales
        (:func:`sstopt.solvers.mesh.interval_errors`).
    objective_tol : float
        Refinement stops when the objective changes by less than this from the previous
        mesh (and the error estimate is within ``tol``).
    max_refinements : int
        Refinements of the mesh after the first.
    min_intervals : int
        No answer is accepted on a mesh coarser than this.
    resim_retries : int
        Times the refinement is resumed with a tenfold tighter ``tol`` when the error
        estimate is met but the re-simulation check fails (a switch misplaced by a
        coarse mesh).
    max_split : int
        Most parts one interval is split into per refinement.
    max_nodes : int
        Memory guard: no mesh with more collocation points (not a cap on the accuracy:
        refinement is local, where the error estimate asks).
    """

    tol: float = 1e-6
    objective_tol: float = 1e-6
    max_refinements: int = 12
    min_intervals: int = 16
    resim_retries: int = 2
    max_split: int = 4
    max_nodes: int = 20_000

    def __post_init__(self) -> None:
        _check(self, positive=("tol", "objective_tol"),
               at_least_one=("min_intervals", "max_split", "max_nodes"),
               non_negative=("max_refinements", "resim_retries"))
        if self.max_split < 2:
            raise ValueError(f"RefinementOptions.max_split must be at least 2, got "
                             f"{self.max_split!r}")


@dataclass(frozen=True)
class CertificateOptions:
    """Thresholds of :func:`sstopt.solvers.certificate.certify` (dimensionless).

    Parameters
    ----------
    tol : float
        Largest accepted normalised violation of any condition of the minimum principle.
    path_active : float
        A path constraint within this fraction of its scale of its bound is active.
    """

    tol: float = 1e-3
    path_active: float = 1e-6

    def __post_init__(self) -> None:
        _check(self, positive=("tol", "path_active"))


@dataclass(frozen=True)
class Tolerances:
    """Acceptance thresholds of :func:`sstopt.solvers.verdict.standard_failures`.

    Parameters
    ----------
    resim : float
        Largest accepted re-simulation error of the final states, relative to their
        magnitudes but never to less than their scales (``resim_max_scaled_error``; or
        ``resim_max_rel_error`` where only that is known).
    """

    resim: float = 1e-4

    def __post_init__(self) -> None:
        _check(self, positive=("resim",))


@dataclass(frozen=True)
class DirectOptions:
    """Options of :class:`~sstopt.solvers.direct.DirectCollocation`.

    Parameters
    ----------
    screen_intervals : tuple of int
        Meshes (intervals) on which a cold start screens its guesses.
    degree : int
        Radau points per interval.
    nlp_tol : float
        IPOPT tolerance.
    max_iter : int
        IPOPT iterations per solve.
    coarse_tf_cap : float
        A cold start first bounds ``tf <= coarse_tf_cap * tf_guess``: long
        horizons on coarse meshes produce artefacts that seem to beat the
        optimum.  The cap is doubled whenever the answer sits on it, so the
        final answer never depends on it.
    graph : {"MX", "SX"}
        CasADi graph of the NLP (see :func:`~sstopt.solvers.collocation.transcribe`).
    screen_all : bool
        Screen every start before refining the best by objective (False: refine the
        first screen that converges, and stop there if it is certified optimal; the
        other starts run only when it is not).
    screen_nlp_tol : float or None
        IPOPT tolerance of the screening solves and of a warm start's first level
        (never tighter than ``nlp_tol``; None: ``nlp_tol``).  Their answers only
        start the refinement and give the objective the first mesh change is measured
        from (to about 1e-11, against the mesh tolerance 1e-6); every answer called
        optimal comes from a solve at ``nlp_tol`` with every check.  1e-8 spares the
        screens the polishing of a very flat optimum at 1e-9, and every Table 2 case,
        and the basin cases of tests/solvers/test_basins.py, end on the same meshes and
        optima (W(tf)/W0 within 5e-14); the iterations saved: benchmarks/README.md.
    compile_mode : {"off", "cached", "async", "sync"} or None
        Compiled NLP functions (:mod:`sstopt.solvers.compiled`); None:
        ``$SSTOPT_COMPILE``, else "async".  The optimum does not depend on it.
    time_limit_s : float
        Wall-time budget of one solve, s (``inf``: none).  Each IPOPT run stops at what
        is left of it and no new one starts after it; the solve then ends
        ``not_converged`` with the best answer found, the reason and what to try next
        (:mod:`sstopt.solvers.budget`).
    memory_limit_mb : float
        Largest estimated memory of one NLP, MB (:func:`sstopt.solvers.budget.nlp_memory_mb`):
        refinement never builds a mesh whose NLP the estimate puts above it.
    refinement : RefinementOptions
        The mesh refinement and its stopping rules.
    certificate : CertificateOptions
        The minimum-principle certificate (:mod:`sstopt.solvers.certificate`).
    tolerances : Tolerances
        The other acceptance thresholds of an optimal answer (the re-simulation).
    """

    screen_intervals: tuple[int, ...] = (8, 12)
    degree: int = 5
    nlp_tol: float = 1e-9
    max_iter: int = 1000
    coarse_tf_cap: float = 1.6
    graph: str = "MX"
    screen_all: bool = False
    screen_nlp_tol: float | None = 1e-8
    compile_mode: str | None = None
    time_limit_s: float = 300.0
    memory_limit_mb: float = 2048.0
    refinement: RefinementOptions = field(default_factory=RefinementOptions)
    certificate: CertificateOptions = field(default_factory=CertificateOptions)
    tolerances: Tolerances = field(default_factory=Tolerances)

    def __post_init__(self) -> None:
        _check(self, positive=("nlp_tol", "coarse_tf_cap"), at_least_one=("degree", "max_iter"))
        if self.screen_nlp_tol is not None:
            _check(self, positive=("screen_nlp_tol",))
        si = self.screen_intervals
        if (not isinstance(si, tuple) or not si
                or not all(isinstance(n, int) and n >= 1 for n in si)):
            raise ValueError(f"DirectOptions.screen_intervals must be a non-empty tuple of "
                             f"positive integers, got {si!r}")
        if self.graph not in GRAPHS:
            raise ValueError(f"DirectOptions.graph must be one of {GRAPHS}, got {self.graph!r}")
        if self.compile_mode not in COMPILE_MODES:
            raise ValueError(f"DirectOptions.compile_mode must be one of {COMPILE_MODES}, got "
                             f"{self.compile_mode!r}")
        for name, what in (("time_limit_s", "non-negative"), ("memory_limit_mb", "positive")):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and (v > 0 or (v == 0 and what[0] == "n"))):
                raise ValueError(f"DirectOptions.{name} must be {what} (inf: no limit), got "
                                 f"{v!r}")
        for name, cls in (("refinement", RefinementOptions),
                          ("certificate", CertificateOptions), ("tolerances", Tolerances)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"DirectOptions.{name} must be a {cls.__name__}, got "
                                 f"{type(getattr(self, name)).__name__}")


__all__ = ["COMPILE_MODES", "GRAPHS", "CertificateOptions", "DirectOptions",
           "RefinementOptions", "Tolerances"]
