"""Text labels placed where they cover no curve, no other label and stay inside the axes.

Two placements, both judged in display (pixel) coordinates of the figure's
final layout, so a figure must be laid out before it calls them
(:func:`~sstopt.report.figures.fix_layout`):

- :func:`place_label` puts a short annotation (a time mark's "t = 50 s")
  beside its point, at the first of :data:`LABEL_OFFSETS` where the label
  covers no plotted line (a curve's or a contour's), no label placed before
  (a contour's inline labels included) and no text of the axes,
  lies wholly inside the axes and is nearer to its point than to the other
  points of its series; when none of them is free (among close contour
  lines), at the nearest free place of :data:`FAR_OFFSETS`, a finer ring of
  places around the point; when no place is free, at the one that covers least.
- :func:`label_contours` gives each level of a contour set one inline label
  at the point of its line farthest from the plotted lines and the labels
  already on the axes (``clabel``'s own choice ignores them: a contour label
  printed on a trajectory or under a time label).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.contour import ContourSet
from matplotlib.lines import Line2D
from matplotlib.path import Path
from matplotlib.transforms import Bbox, Transform

__all__ = ["FAR_OFFSETS", "LABEL_OFFSETS", "label_contours", "place_label"]

#: Offsets (points) tried in turn for a label, with its alignment: right, below right,
#: above right, left, above, below, further out; a label takes the first that is free.
LABEL_OFFSETS: tuple[tuple[tuple[float, float], str, str], ...] = (
    ((6, -9), "left", "center"), ((7, 7), "left", "center"),
    ((-6, -9), "right", "center"), ((-7, 7), "right", "center"),
    ((0, 9), "center", "bottom"), ((0, -9), "center", "top"),
    ((12, -18), "left", "center"), ((12, 16), "left", "center"),
    ((-12, -18), "right", "center"), ((-12, 16), "right", "center"),
    ((0, 20), "center", "bottom"), ((0, -20), "center", "top"),
)


def _ring_offsets(radii: Sequence[float], n_angles: int
                  ) -> tuple[tuple[tuple[float, float], str, str], ...]:
    """Offsets (points) at ``n_angles`` directions on each of ``radii``, nearest first, each
    with the alignment that keeps the label on the far side of its point."""
    out = []
    for r in radii:
        for a in np.linspace(0.0, 2.0 * np.pi, n_angles, endpoint=False):
            c, s = float(np.cos(a)), float(np.sin(a))
            ha = "left" if c > 0.38 else "right" if c < -0.38 else "center"
            va = "center" if ha != "center" else "bottom" if s > 0 else "top"
            out.append(((round(r * c, 2), round(r * s, 2)), ha, va))
    return tuple(out)


#: Offsets (points) tried, nearest first, when none of :data:`LABEL_OFFSETS` is free: 24
#: directions on rings out to 30 points (about four label heights at 7 pt), so that a label
#: among close contour lines finds a gap between them.
FAR_OFFSETS = _ring_offsets((8.0, 12.0, 16.0, 20.0, 25.0, 30.0), 24)

#: Spacing of the points sampled along each plotted line, pixels: finer than a label's
#: height (about 9 px at 7 pt and 100 dpi), so that a line crossing a label is seen.
SAMPLE_SPACING_PX = 2.0

#: Smallest distance, pixels, kept between a contour label's centre and a plotted line or
#: another label: half a label's width at 6 pt (the labels are 3-6 characters).
CONTOUR_CLEARANCE_PX = 14.0

#: Penalty of a label that leaves the axes, against one per covered line sample: outside
#: the axes is worse than any overlap (it is clipped or collides with the tick labels).
_OUTSIDE_PENALTY = 1.0e6
#: Penalty of a label that covers another label, against one per covered line sample:
#: both become unreadable (worse than any place short of leaving the axes).
_LABEL_PENALTY = 1.0e4
#: Penalty of a label that is not clearly its own point's: another point of its series
#: lies less than :data:`AMBIGUITY_RATIO` times as far from it (it would be read as that
#: point's label; worse than covering a line, better than covering a label).
_AMBIGUOUS_PENALTY = 1.0e3
#: How much farther than its own point every other point of the series must be from a
#: label: at 1 the nearer point wins, which the eye does not tell at a few pixels' odds.
AMBIGUITY_RATIO = 1.5


def _line_points(ax: Axes, *, contours: bool = True) -> np.ndarray:
    """Display coordinates of points every :data:`SAMPLE_SPACING_PX` along ``ax``'s lines.

    The lines are the axes' :class:`~matplotlib.lines.Line2D` (a marker-only one gives
    its markers) and, with ``contours``, the drawn lines of its line collections and
    unfilled contour sets (each piece of a path on its own: no points across its gaps).
    """
    chunks = []
    for line in ax.get_lines():
        if not line.get_visible() or not isinstance(line, Line2D):
            continue
        xy = np.column_stack([np.asarray(line.get_xdata(), float),
                              np.asarray(line.get_ydata(), float)])
        if xy.size == 0:
            continue
        if line.get_linestyle() in ("None", "none", "", " "):
            pts = line.get_transform().transform(xy)       # markers only
        else:
            pts = _densify(line.get_transform().transform(xy))
        chunks.append(pts[np.all(np.isfinite(pts), axis=1)])
    if contours:
        for coll in ax.collections:
            if (not coll.get_visible() or getattr(coll, "filled", False)
                    or not isinstance(coll, LineCollection | ContourSet)):
                continue
            chunks += [_path_points(path, coll.get_transform()) for path in coll.get_paths()]
    return np.concatenate(chunks) if chunks else np.empty((0, 2))


def _path_points(path: Path, transform: Transform) -> np.ndarray:
    """Display points every :data:`SAMPLE_SPACING_PX` along ``path`` drawn with ``transform``,
    each of its pieces (matplotlib's polylines of it: split at its moves, closed where
    it closes) densified on its own."""
    pieces = [_densify(p) for p in path.to_polygons(transform, closed_only=False) if len(p)]
    return np.concatenate(pieces) if pieces else np.empty((0, 2))


def _densify(pts: np.ndarray) -> np.ndarray:
    """``pts`` with points inserted so that neighbours are at most the sample spacing apart."""
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 2:
        return pts
    seg = np.diff(pts, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / SAMPLE_SPACING_PX)).astype(int)
    frac = np.concatenate([np.arange(k) / k for k in n])
    start = np.repeat(pts[:-1], n, axis=0)
    return np.vstack([start + np.repeat(seg, n, axis=0) * frac[:, None], pts[-1:]])


def _text_boxes(ax: Axes, renderer) -> list[Bbox]:
    """Extents of the texts on ``ax`` and of its legend (obstacles for a new label)."""
    boxes = [t.get_window_extent(renderer) for t in ax.texts
             if t.get_visible() and t.get_text()]
    legend = ax.get_legend()
    if legend is not None and legend.get_visible():
        boxes.append(legend.get_window_extent(renderer))
    return boxes


def _covered(box: Bbox, pts: np.ndarray) -> int:
    if not len(pts):
        return 0
    inside = ((pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1)
              & (pts[:, 1] >= box.y0) & (pts[:, 1] <= box.y1))
    return int(np.count_nonzero(inside))


def place_label(ax: Axes, text: str, xy: Sequence[float], *, color,
                fontsize: float = 7.0, rivals: Sequence[Sequence[float]] = ()) -> None:
    """Annotate the data point ``xy`` with ``text`` where it covers nothing (see the module).

    Parameters
    ----------
    ax : Axes
        Axes of a figure already laid out (its final size).
    text : str
        The label.
    xy : (float, float)
        The point labelled, data coordinates.
    color
        Text colour (that of the curve it labels).
    fontsize : float
        Points.
    rivals : sequence of (float, float)
        The other labelled points of the same series (data coordinates): a place
        nearer to one of them than to ``xy`` is taken only when no other is free.
    """
    renderer = ax.figure.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    pts = _line_points(ax)
    texts = _text_boxes(ax, renderer)
    own = ax.transData.transform(np.asarray(xy, float).reshape(1, 2))[0]
    others = (ax.transData.transform(np.asarray(rivals, float).reshape(-1, 2))
              if len(rivals) else np.empty((0, 2)))
    px_per_pt = ax.figure.dpi / 72.0
    style = {"fontsize": fontsize, "color": color, "annotation_clip": False}
    at_point: dict[tuple[str, str], Bbox] = {}   # the label's box without offset, by alignment
    best, best_cost = None, None
    for (dx, dy), ha, va in LABEL_OFFSETS + FAR_OFFSETS:
        if (ha, va) not in at_point:
            probe = ax.annotate(text, xy, textcoords="offset points", xytext=(0, 0),
                                ha=ha, va=va, **style)
            at_point[ha, va] = probe.get_window_extent(renderer)
            probe.remove()
        box = at_point[ha, va].translated(dx * px_per_pt, dy * px_per_pt)
        pad = box.expanded(1.06, 1.15)
        cost = (_OUTSIDE_PENALTY * (not _contains(frame, box))
                + _LABEL_PENALTY * sum(pad.overlaps(o) for o in texts) + _covered(pad, pts)
                + _AMBIGUOUS_PENALTY * _ambiguous(box, own, others))
        if best_cost is None or cost < best_cost:
            best, best_cost = ((dx, dy), ha, va), cost
        if cost == 0:
            break
    (dx, dy), ha, va = best
    ann = ax.annotate(text, xy, textcoords="offset points", xytext=(dx, dy), ha=ha, va=va,
                      **style)
    ann.set_in_layout(False)


def _box_distance(box: Bbox, pts: np.ndarray) -> np.ndarray:
    """Distance (display units) from ``box`` to each of the points ``pts`` (0 inside)."""
    dx = np.maximum(np.maximum(box.x0 - pts[:, 0], pts[:, 0] - box.x1), 0.0)
    dy = np.maximum(np.maximum(box.y0 - pts[:, 1], pts[:, 1] - box.y1), 0.0)
    return np.hypot(dx, dy)


def _ambiguous(box: Bbox, own: np.ndarray, others: np.ndarray) -> bool:
    """Whether one of ``others`` is less than :data:`AMBIGUITY_RATIO` times as far from a
    label in ``box`` as its own point ``own``."""
    if not len(others):
        return False
    near = AMBIGUITY_RATIO * _box_distance(box, own[None, :])[0]
    return bool(np.min(_box_distance(box, others)) < near)


def _contains(outer: Bbox, inner: Bbox) -> bool:
    return (inner.x0 >= outer.x0 and inner.x1 <= outer.x1
            and inner.y0 >= outer.y0 and inner.y1 <= outer.y1)


def label_contours(ax: Axes, cs, fmt: Callable[[float], str], *, fontsize: float = 6.0,
                   margin_px: float = 24.0) -> None:
    """One inline label per level of ``cs``, where it is farthest from lines and labels.

    Parameters
    ----------
    ax : Axes
        The axes of ``cs``, laid out (final size).
    cs : ContourSet
        The contour lines to label.
    fmt : callable
        Text of a level's label.
    fontsize : float
        Points.
    margin_px : float
        A label's centre stays this far inside the axes, pixels.
    """
    renderer = ax.figure.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    obstacles = _line_points(ax, contours=False)
    boxes = _text_boxes(ax, renderer)
    to_data = ax.transData.inverted()
    chosen: list[np.ndarray] = []
    levels, where = [], []
    for level, path in zip(cs.levels, cs.get_paths(), strict=False):
        pts = _path_points(path, ax.transData)
        keep = ((pts[:, 0] > frame.x0 + margin_px) & (pts[:, 0] < frame.x1 - margin_px)
                & (pts[:, 1] > frame.y0 + margin_px) & (pts[:, 1] < frame.y1 - margin_px))
        pts = pts[keep]
        if not len(pts):
            continue
        clear = np.full(len(pts), np.inf)
        others = np.vstack([obstacles, *chosen]) if chosen else obstacles
        if len(others):
            clear = _nearest(pts, others)
        for b in boxes:
            clear = np.minimum(clear, _box_distance(b, pts))
        k = int(np.argmax(clear))
        if clear[k] < CONTOUR_CLEARANCE_PX:
            continue            # no free place on this level's line: no label, no clutter
        chosen.append(_ring(pts[k], 2.0 * CONTOUR_CLEARANCE_PX))
        levels.append(level)
        where.append(tuple(to_data.transform(pts[k])))
    if levels:
        texts = ax.clabel(cs, levels=levels, manual=where, fontsize=fontsize, fmt=fmt,
                          inline=True)
        for t in texts:
            t.set_in_layout(False)


def _nearest(pts: np.ndarray, others: np.ndarray, chunk: int = 200) -> np.ndarray:
    """Distance from each of ``pts`` to the nearest of ``others`` (in chunks)."""
    out = np.empty(len(pts))
    for i in range(0, len(pts), chunk):
        p = pts[i:i + chunk]
        out[i:i + chunk] = np.hypot(p[:, None, 0] - others[None, :, 0],
                                    p[:, None, 1] - others[None, :, 1]).min(axis=1)
    return out


def _ring(centre: np.ndarray, radius: float, n: int = 12) -> np.ndarray:
    """Points around ``centre``: a label chosen there keeps the next ones away."""
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.vstack([centre, centre + radius * np.column_stack([np.cos(a), np.sin(a)])])
