"""The arc structure of a control, and a control that flies it exactly (for re-simulation).

A direct solution gives the control at the collocation points only; between
them a polynomial per mesh interval interpolates it.  Where the control rides
a bound, that polynomial wiggles around the bound (and is clipped), and
across a switch inside an interval it cannot follow the jump at all, so a
re-simulation with it misses the final state by far more than the
discretisation error.  :func:`control_arcs` splits the horizon at the
detected switching times (:func:`sstopt.solvers.mesh.switch_times`) into
arcs, each on a bound or interior; :class:`ArcControl` holds the control
exactly at its bound on a bound arc's mesh intervals that contain a switch
(built without the solution's nodes: on the whole arc), flies the solution's
clipped polynomials on the arc's other intervals (there they follow the bound
without a jump, and hold the values the NLP left a little inside it) and on
an interior arc.  Its :attr:`ArcControl.starts` lists every time where it may
jump (mesh knots and switches), so that
:meth:`sstopt.solution.Solution.resimulate` integrates piece by piece and
never steps across a jump.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Arc:
    """One arc of one control: ``[t0, t1]`` (s) and its kind.

    ``kind`` is ``"lower"``, ``"upper"`` (the control holds that bound) or
    ``"interior"``.
    """

    control: int
    t0: float
    t1: float
    kind: str


def control_arcs(t: np.ndarray, u: np.ndarray, lower: Sequence[float], upper: Sequence[float],
                 switches: Sequence[float], tf: float, on_bound: float = 1e-4) -> list[Arc]:
    """Split ``[0, tf]`` at ``switches`` into arcs and classify each, for every control.

    An arc holds a bound when every collocation point strictly inside it has
    that control within ``on_bound`` (fraction of its range) of the bound;
    otherwise it is interior.  Adjacent arcs of one kind are merged.

    Parameters
    ----------
    t : ndarray
        Collocation times, s (n).
    u : ndarray
        Controls there (n_u by n).
    lower, upper : sequence of float
        Control bounds.
    switches : sequence of float
        Switching times, s.
    tf : float
        Final time, s.
    on_bound : float
        Tolerance of "on the bound", as a fraction of the control's range.
    """
    lo = np.asarray(lower, float)
    hi = np.asarray(upper, float)
    edges = [0.0, *sorted(s for s in switches if 0.0 < s < tf), tf]
    out: list[Arc] = []
    for i in range(u.shape[0]):
        span = hi[i] - lo[i] if np.isfinite(hi[i] - lo[i]) else 1.0
        arcs: list[Arc] = []
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            pad = 1e-9 * max(tf, 1.0)
            sel = (t > a + pad) & (t < b - pad)
            kind = "interior"
            if np.any(sel):
                v = u[i, sel]
                if np.isfinite(lo[i]) and np.all(v - lo[i] <= on_bound * span):
                    kind = "lower"
                elif np.isfinite(hi[i]) and np.all(hi[i] - v <= on_bound * span):
                    kind = "upper"
            if arcs and arcs[-1].kind == kind:
                arcs[-1] = Arc(i, arcs[-1].t0, b, kind)
            else:
                arcs.append(Arc(i, a, b, kind))
        out.extend(arcs)
    return out


@dataclass(frozen=True)
class ArcControl:
    """A control that holds its bounds exactly on bound arcs (picklable).

    Parameters
    ----------
    base : callable
        ``base(t) -> u`` (n_u), the solution's interpolated control, used on
        interior arcs.
    arcs : tuple of Arc
        From :func:`control_arcs`.
    lower, upper : tuple of float
        Control bounds.
    starts : tuple of float
        Every time where the control may jump (the base control's interval
        starts and the arc ends), increasing, starting at 0.
    """

    base: Callable[[float], np.ndarray]
    arcs: tuple[Arc, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    starts: tuple[float, ...]
    held: tuple[tuple[float, ...] | None, ...] | None = field(default=None, compare=False)

    @classmethod
    def build(cls, base, arcs: Sequence[Arc], lower, upper, tf: float | None = None
              ) -> ArcControl:
        """Combine ``base`` (which may have its own ``starts``) with the arcs.

        With ``tf`` (s; the end of the base's last interval) a bound arc holds its bound
        only on the base's intervals that contain one of its ends,
        and flies the base's clipped polynomial on the intervals wholly inside it
        (:func:`held_values`): an interior-point NLP leaves a control on a weakly active
        bound a little inside it, and a trajectory sensitive to that control,
        re-simulated at the bound instead, drifts from the states that control produced
        (docs/problems.md, "Multi-phase problems").
        """
        edges = set(getattr(base, "starts", None) or (0.0,))
        edges.update(a.t0 for a in arcs)
        held = None
        if tf is not None and getattr(base, "starts", None):
            held = held_values(arcs, np.asarray(base.starts, float), float(tf), lower, upper)
        return cls(base, tuple(arcs), tuple(map(float, lower)), tuple(map(float, upper)),
                   tuple(sorted(edges)), held)

    def bound_values(self, j: int, n_intervals: int) -> np.ndarray:
        """What bound arc ``j`` holds on each of the base's ``n_intervals`` intervals: its
        bound, or NaN where the base's polynomial is flown (:func:`held_values`)."""
        arc = self.arcs[j]
        if self.held is not None and self.held[j] is not None:
            return np.asarray(self.held[j], float)
        bound = self.lower[arc.control] if arc.kind == "lower" else self.upper[arc.control]
        return np.full(n_intervals, bound)

    def __call__(self, t: float) -> np.ndarray:
        """Control values at time ``t`` (s); at a jump, the value after it."""
        return self.at(t, self.piece(t))

    def piece(self, t: float) -> int:
        """Index of the piece (between consecutive :attr:`starts`) that contains ``t``."""
        return min(max(bisect.bisect_right(self.starts, t) - 1, 0), len(self.starts) - 1)

    def at(self, t: float, piece: int) -> np.ndarray:
        """Control values at ``t`` (s) as defined on piece ``piece``, even at its ends.

        An integrator that works piece by piece evaluates the control at the
        piece's end too; there the value must be the left limit, not the
        next piece's.
        """
        a = self.starts[piece]
        end = max((arc.t1 for arc in self.arcs), default=a)
        b = self.starts[piece + 1] if piece + 1 < len(self.starts) else max(end, a)
        mid = 0.5 * (a + b)
        base = self.base
        starts = getattr(base, "starts", None) or (0.0,)
        k = min(max(bisect.bisect_right(starts, mid) - 1, 0), len(starts) - 1)
        coefs = getattr(base, "coefficients", None)
        if coefs is not None:
            s = t - starts[k]
            out = np.empty(len(coefs))
            for i, ci in enumerate(coefs):
                acc = 0.0
                for c in ci[k]:
                    acc = acc * s + c
                out[i] = acc
            out = np.clip(out, self.lower, self.upper)
        else:
            out = np.array(base(t), float)
        for j, arc in enumerate(self.arcs):
            if arc.kind != "interior" and arc.t0 <= mid <= arc.t1:
                v = self.bound_values(j, len(starts))[k]
                if not math.isnan(v):
                    out[arc.control] = v
        return out


def held_values(arcs: Sequence[Arc], starts: np.ndarray, tf: float, lower, upper
                ) -> tuple[tuple[float, ...] | None, ...]:
    """Per arc (None for an interior one) and per base interval (from ``starts``, the last
    ending at ``tf``): NaN where the interval lies wholly inside the bound arc (the base's
    own polynomial, clipped, is flown there: the solution's control, whose values an
    interior-point NLP leaves a little inside a weakly active bound), the bound where it
    holds part of the arc (an interval with a switch in it, where the polynomial cannot
    follow the jump)."""
    ends = np.append(starts[1:], tf)
    out: list[tuple[float, ...] | None] = []
    for arc in arcs:
        if arc.kind == "interior":
            out.append(None)
            continue
        c = arc.control
        bound = float(lower[c] if arc.kind == "lower" else upper[c])
        tol = 1e-9 * max(abs(arc.t1), 1.0)
        whole = (starts >= arc.t0 - tol) & (ends <= arc.t1 + tol)
        out.append(tuple(float("nan") if w else bound for w in whole))
    return tuple(out)
