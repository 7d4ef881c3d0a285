"""Anti-aliased lines: fractional coverage from the distance to an edge contour.

A line is given as 4-neighbour pairs that cross it (``{axis: (mark_first,
mark_second)}``, the pair images :func:`toon_core.styles.neighbours.mark_pairs`
takes).  Every crossing pair puts a point of the line on the segment between its
two pixel centres: a quarter pixel from the midpoint towards the marked pixel
(``centre="edge"``: the line runs along the edge between the two pixels, on its
nearer side, e.g. a silhouette's line), at the midpoint (``"midpoint"``) or on
the marked pixel's centre (``"marks"``: the line runs through the marked
pixels, e.g. ink traced on a picture).  Inside every cell of 2x2 pixel centres the points are joined as
in marching squares (two points: one segment; one, three or four: a segment
from each to the cell's centre), which gives a continuous polyline, also along
diagonals.  A pixel's coverage by a line ``width`` pixels wide is the box filter
of a band of that width around the polyline: ``clip(width / 2 + 0.5 - d, 0, 1)``
with ``d`` the distance from the pixel's centre to the polyline.

Only cells with a crossing are visited (lines are sparse), so the cost is
proportional to the length of the lines.  Pixels are (row, column), row 0 at
the top; nothing wraps around the image border.
"""

from __future__ import annotations

import numpy as np

from ..backends import compiled_as
from . import neighbours as nb

_TOWARD_MARK = {"midpoint": 0.0, "edge": 0.25, "marks": 0.5}
"""How far (in pixels) from a crossing pair's midpoint towards its marked pixel the line runs.

``edge`` runs a quarter pixel on the marked (nearer, darker) side of the edge, as
a line drawn on the marked side's pixels does when supersampled; ``midpoint``
exactly between the pixels (the silhouette itself); ``marks`` through the marked
pixels' centres."""


def reach(width: float) -> int:
    """Rows (and columns) beyond a crossing's cell that a line ``width`` wide can cover."""
    return max(int(np.ceil(width / 2 + 0.5)) - 1, 0)


@compiled_as("antialias.edge_distance")
def edge_distance(shape: tuple[int, int], pairs: dict, *, within: float, centre: str = "edge",
                  smooth: bool = True, positions=None) -> np.ndarray:
    """(H, W) float32 distance in pixels from each pixel centre to the line; inf beyond ``within``.

    Parameters
    ----------
    shape : (H, W).
    pairs : ``{axis: (mark_first, mark_second)}`` pair images (bool); a pair
        crosses the line when either of its pixels is marked.
    within : distances below this are exact (the polyline's); others may be inf.
    centre : "edge", "midpoint" or "marks" (see ``_TOWARD_MARK``), or a distance
        in pixels from the midpoint towards the marked pixel (the midpoint
        when both pixels of a pair are marked).
    smooth : straighten the staircase of whole-pixel crossings first (see
        :func:`_smooth`); the result then depends on crossings up to
        ``SMOOTHING_REACH`` pixels away.
    positions : optional function ``(axis, flat pair indices) -> offsets``, where
        each crossing lies, in pixels from the pair's midpoint towards its second
        pixel (:func:`silhouette_positions_at`); ``centre``'s shift towards the
        mark is added.
    """
    distance = np.full(shape, np.inf, np.float32)
    _scatter(distance, _distance_groups(shape, pairs, within=within, centre=centre, smooth=smooth,
                                        positions=positions), np.minimum)
    return distance


def _crossings(shape, pairs, centre, positions, crossed=None):
    """The crossing pairs as lists: axis, row and column of the pair, offset towards its second pixel.

    ``crossed``: ``{axis: flat indices of the pairs with a mark}``, increasing, if known (then
    ``pairs`` may be None: every first pixel marked, as in a silhouette's ``(a ^ b, 0)``)."""
    toward = np.float32(_TOWARD_MARK[centre] if isinstance(centre, str) else float(centre))
    axes, rows, cols, offsets = [], [], [], []
    for axis in nb.AXES:
        if pairs is None:
            flat = crossed[axis]
            marked_a, marked_b = np.ones(flat.size, bool), np.zeros(flat.size, bool)
            pair_width = shape[1] - axis
        else:
            mark_a, mark_b = pairs[axis]
            flat = np.flatnonzero(mark_a | mark_b) if crossed is None else crossed[axis]  # (faster than 2-D nonzero)
            marked_a, marked_b = mark_a.reshape(-1)[flat], mark_b.reshape(-1)[flat]
            pair_width = mark_a.shape[1]
        i, j = np.divmod(flat, pair_width)
        t = (marked_b.astype(np.float32) - marked_a.astype(np.float32)) * toward
        if positions is not None:
            t += np.clip(positions(axis, flat), np.float32(-0.5), np.float32(0.5))
        axes.append(np.full(i.size, axis, np.int8))
        rows.append(i)
        cols.append(j)
        offsets.append(np.clip(t, np.float32(-0.5), np.float32(0.5)))
    return np.concatenate(axes), np.concatenate(rows), np.concatenate(cols), np.concatenate(offsets)


def _cells(shape, axis, rows, cols):
    """The cells (2x2 pixel centres) that crossings lie on, and which crossing is on each side.

    Returns (cell_rows, cell_cols, side_crossing) with side_crossing (cells, 4) the
    index of the crossing on the top, bottom, left and right side, or -1.
    """
    height, width = shape
    across = axis == 1
    # a crossing along axis 1 at (i, j) is the top of cell (i, j) and the bottom of cell (i - 1, j);
    # along axis 0 at (i, j), the left of cell (i, j) and the right of cell (i, j - 1)
    cell_i = np.concatenate([rows, np.where(across, rows - 1, rows)])
    cell_j = np.concatenate([cols, np.where(across, cols, cols - 1)])
    side = np.concatenate([np.where(across, 0, 2), np.where(across, 1, 3)]).astype(np.int8)
    crossing = np.concatenate([np.arange(rows.size), np.arange(rows.size)])
    ok = (cell_i >= 0) & (cell_i < height - 1) & (cell_j >= 0) & (cell_j < width - 1)
    key = cell_i[ok] * (width - 1) + cell_j[ok]
    # np.unique(key, return_inverse=True), with a stable sort: the keys are a few sorted runs
    order = np.argsort(key, kind="stable")
    ordered = key[order]
    new_cell = np.empty(ordered.size, bool)
    new_cell[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=new_cell[1:])
    cells = ordered[new_cell]
    inverse = np.empty(key.size, np.intp)
    inverse[order] = np.cumsum(new_cell) - 1
    side_crossing = np.full((cells.size, 4), -1, np.int64)
    side_crossing[inverse, side[ok]] = crossing[ok]
    return cells // (width - 1), cells % (width - 1), side_crossing


def _scatter(target: np.ndarray, groups, combine) -> None:
    """``target[i] = combine(target[i], value)`` for every (indices, values) group, in place.

    Within a group the indices are distinct, so a gather, ``combine`` and a
    scatter do it: much faster than ``combine.at`` over all groups at once."""
    flat = target.reshape(-1)
    for index, values in groups:
        flat[index] = combine(flat[index], values)


def _distance_groups(shape, pairs, *, within, centre, smooth, positions, crossed=None):
    """The pixels near the line and their distances to it, as a list of (flat indices, distances)
    groups, one per probe offset from the cells: distinct pixels within a group; a pixel may be in
    several groups (take the least distance).  ``crossed``: see :func:`_crossings`."""
    height, width = shape
    if height < 2 or width < 2:  # no cells: the marked pixels themselves
        marked = np.flatnonzero(nb.mark_pairs(shape, pairs))
        return [(marked, np.zeros(marked.size, np.float32))]
    axis, rows, cols, t = _crossings(shape, pairs, centre, positions, crossed)
    if rows.size == 0:
        return []
    ci, cj, side_crossing = _cells(shape, axis, rows, cols)
    present = side_crossing >= 0
    count = present.sum(axis=1)
    if smooth:
        t = _smooth(axis, rows, cols, t, side_crossing, count)
    half = np.float32(0.5)
    # each side's crossing point, (row, col) relative to the cell's first corner
    safe = np.where(present, side_crossing, 0)
    along = half + t[safe]  # (cells, 4)
    point_y = np.stack([np.zeros_like(along[:, 0]), np.ones_like(along[:, 0]), along[:, 2], along[:, 3]], 1)
    point_x = np.stack([along[:, 0], along[:, 1], np.zeros_like(along[:, 0]), np.ones_like(along[:, 0])], 1)
    segments = []  # (cells, start_y, start_x, end_y, end_x)
    two = np.flatnonzero(count == 2)
    if two.size:  # one segment between the two points
        first, second = _first_and_last(present[two])
        segments.append((two, point_y[two, first], point_x[two, first], point_y[two, second], point_x[two, second]))
    for side in range(4):  # one, three or four points: a segment from each to the cell's centre
        cells = np.flatnonzero(present[:, side] & (count != 2))
        if cells.size:
            middle = np.full(cells.size, half, np.float32)
            segments.append((cells, point_y[cells, side], point_x[cells, side], middle, middle))
    r = max(int(np.ceil(within)) - 1, 0)  # probes farther from the cell are >= within away
    limit = np.float32(within) ** 2
    zero, one = np.float32(0), np.float32(1)
    groups = []  # per group of segments: cells, start, direction and its squared length (probe-independent)
    for cells, sy, sx, ey, ex in segments:
        vy, vx = ey - sy, ex - sx
        groups.append((cells, sy, sx, vy, vx, np.maximum(vy * vy + vx * vx, np.float32(1e-12))))
    corner = ci * width + cj  # flat index of each cell's first pixel (distinct: cells are)
    probes = []
    for dy in range(-r, r + 2):
        row_ok = (ci + dy >= 0) & (ci + dy < height)
        for dx in range(-r, r + 2):
            nearest = np.full(ci.size, np.inf, np.float32)
            for cells, sy, sx, vy, vx, length2 in groups:
                ry, rx = np.float32(dy) - sy, np.float32(dx) - sx
                f = ry * vy
                f += rx * vx
                f /= length2
                np.maximum(f, zero, out=f)  # clip to [0, 1] (as np.clip, NaN stays NaN)
                np.minimum(f, one, out=f)
                ry -= f * vy
                rx -= f * vx
                ry *= ry
                rx *= rx
                ry += rx
                nearest[cells] = np.minimum(nearest[cells], ry)  # cells unique within a group
            keep = nearest < limit
            keep &= row_ok
            keep &= (cj + dx >= 0) & (cj + dx < width)
            probes.append((corner[keep] + (dy * width + dx), np.sqrt(nearest[keep])))
    return probes


def _first_and_last(present: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of an (n, 4) bool array: the index of its first and of its last True."""
    return np.argmax(present, axis=1), 3 - np.argmax(present[:, ::-1], axis=1)


SMOOTHING_ROUNDS = 4
"""Rounds of Taubin smoothing (a shrinking step, then an inflating one) of the crossing points."""

SMOOTHING_REACH = 2 * SMOOTHING_ROUNDS
"""How far (in pixels) the smoothing of a line's points looks along it."""

_LAMBDA, _MU = np.float32(0.5), np.float32(-0.53)


def _smooth(axis, rows, cols, t, side_crossing, count):
    """Crossing points moved along their pairs towards the line through their neighbours.

    Whole-pixel data puts a line's crossings on a staircase: along a shallow
    slope, runs of points at one height and a jump of a pixel between runs.
    Each point where the line simply passes (its two cells join it to one
    neighbour each) moves, along the segment between its pair's two pixel
    centres, towards where the chord between its neighbours crosses that
    segment; Taubin's alternating steps (lambda, mu) keep curves from
    shrinking.  Ends and junctions stay.  Returns the new offsets (pixels
    from each pair's midpoint towards its second pixel, within +-0.5).
    """
    two = count == 2
    fixed = np.zeros(t.size, bool)
    fixed[side_crossing[~two][side_crossing[~two] >= 0]] = True  # ends and junctions
    linked = side_crossing[two]
    first_side, last_side = _first_and_last(linked >= 0)
    rows_two = np.arange(linked.shape[0])
    first, second = linked[rows_two, first_side], linked[rows_two, last_side]
    ends = np.concatenate([first, second])
    others = np.concatenate([second, first])
    degree = np.bincount(ends, minlength=t.size)
    movable = np.flatnonzero((degree == 2) & ~fixed)
    if movable.size == 0:
        return t
    low = np.full(t.size, t.size, np.int64)  # a point's two neighbours: the smaller and the larger index
    high = np.full(t.size, -1, np.int64)
    np.minimum.at(low, ends, others)
    np.maximum.at(high, ends, others)
    left, right = low[movable], high[movable]
    down = axis == 0  # axis-0 pairs: the point moves in y
    # twice each pair's midpoint, in whole numbers, so that differences are exact wherever the strip is
    y2 = np.where(down, rows * 2 + 1, rows * 2)
    x2 = np.where(down, cols * 2, cols * 2 + 1)
    down_m = down[movable]
    half = np.float32(0.5)

    def fixed_parts(other):
        """A neighbour's midpoint relative to the moving point's, along the point's free axis and
        across it; and whether the neighbour's own offset runs along (1) or across (0) that axis."""
        dy = (y2[other] - y2[movable]).astype(np.float32) * half
        dx = (x2[other] - x2[movable]).astype(np.float32) * half
        along = (down[other] == down_m).astype(np.float32)
        return np.where(down_m, dy, dx), np.where(down_m, dx, dy), along, np.float32(1) - along

    left_u, left_f, left_along, left_across = fixed_parts(left)
    right_u, right_f, right_along, right_across = fixed_parts(right)
    t = t.copy()
    moved = t[movable]
    for _ in range(SMOOTHING_ROUNDS):
        for step in (_LAMBDA, _MU):
            t_left, t_right = t[left], t[right]
            lu = left_u + t_left * left_along
            lf = left_f + t_left * left_across
            ru = right_u + t_right * right_along
            span = right_f + t_right * right_across - lf
            steep = np.abs(span) > 0.25
            fraction = np.negative(lf)  # -lf / span where steep, else a half (no masked divide: slow)
            fraction /= np.where(steep, span, np.float32(1))
            fraction = np.where(steep, fraction, half)
            np.maximum(fraction, np.float32(0), out=fraction)  # clip to [0, 1]
            np.minimum(fraction, np.float32(1), out=fraction)
            target = lu + fraction * (ru - lu)  # where the chord crosses the point's pair
            moved += step * (target - moved)
            np.maximum(moved, -half, out=moved)  # clip to [-0.5, 0.5]
            np.minimum(moved, half, out=moved)
            t[movable] = moved
    return t


def coverage_of_distance(distance: np.ndarray, width: float) -> np.ndarray:
    """Box-filtered coverage of a band ``width`` pixels wide: clip(width/2 + 0.5 - d, 0, 1)."""
    cover = np.float32(width / 2 + 0.5) - distance
    return np.clip(cover, np.float32(0), np.float32(1), out=cover)


@compiled_as("antialias.line_coverage")
def line_coverage(shape: tuple[int, int], pairs: dict, width: float, *, centre: str = "edge",
                  positions=None, crossed: dict | None = None) -> np.ndarray:
    """(H, W) float32 coverage in [0, 1] of the line the marked pairs cross, ``width`` pixels wide.

    ``crossed``: optional ``{axis: flat indices of the pairs with a mark}``, increasing, when known
    (``Pairs.crossed`` of :mod:`toon_core.styles.outlines`): the pair images are not searched."""
    groups = _distance_groups(shape, pairs, within=width / 2 + 0.5, centre=centre, smooth=True, positions=positions,
                              crossed=crossed)
    cover = np.zeros(shape, np.float32)
    _scatter(cover, [(index, coverage_of_distance(near, width)) for index, near in groups], np.maximum)
    return cover


@compiled_as("antialias.foreground_coverage")
def foreground_coverage(foreground: np.ndarray, *, silhouettes: dict | None = None) -> np.ndarray:
    """(H, W) float32 coverage of the foreground with its silhouettes anti-aliased.

    The silhouette is the polyline through the midpoints between foreground and
    background pixels; a pixel's coverage is 0.5 plus (inside) or minus
    (outside) its distance to it, clipped to [0, 1].  ``silhouettes``: optional
    :func:`toon_core.styles.outlines.silhouette_pairs` of ``foreground``, if known.
    """
    pairs = None
    if silhouettes is None or min(foreground.shape) < 2:
        pairs = {}
        for axis in nb.AXES:
            a, b = nb.first(foreground, axis), nb.second(foreground, axis)
            pairs[axis] = (a ^ b, np.zeros_like(a))
        silhouettes = None
    groups = _distance_groups(foreground.shape, pairs, within=0.5, centre="midpoint", smooth=True, positions=None,
                              crossed=silhouettes)
    # clip(0.5 +- d) is monotone in d: the least distance of a pixel gives its smallest coverage
    # inside (from 1) and its largest outside (from 0), so no (H, W) array of distances is needed
    cover = foreground.astype(np.float32)
    half, zero, one = np.float32(0.5), np.float32(0), np.float32(1)
    inner_groups, outer_groups = [], []
    for index, near in groups:
        inside = foreground.reshape(-1)[index]
        inner_groups.append((index[inside], np.minimum(np.maximum(half + near[inside], zero), one)))
        outside = ~inside
        outer_groups.append((index[outside], np.minimum(np.maximum(half - near[outside], zero), one)))
    _scatter(cover, inner_groups, np.minimum)
    _scatter(cover, outer_groups, np.maximum)
    return cover


def silhouette_positions_at(foreground: np.ndarray, alpha: np.ndarray):
    """Where the silhouette crosses foreground/background pairs, from the alpha pass's coverage:
    a function of (axis, flat pair indices) -> offsets, for :func:`edge_distance`'s ``positions``.

    For an edge across the pair at distance ``u`` (in pixels, from the foreground
    pixel's centre towards the background one), box-filtered coverage gives
    ``alpha_fg + alpha_bg = u + 0.5``; so ``u = alpha_fg + alpha_bg - 0.5``,
    clipped to [0, 1].  The offsets are from the pair's midpoint towards its
    second pixel, 0 for pairs not across the silhouette.  Computed at the asked
    pairs only: a line's crossings are few.
    """
    width = foreground.shape[1]
    fg, cover = foreground.reshape(-1), alpha.reshape(-1)
    zero, half, one = np.float32(0), np.float32(0.5), np.float32(1)

    def at(axis: int, flat: np.ndarray) -> np.ndarray:
        first = flat + flat // (width - 1) if axis == 1 else flat
        second = first + (1 if axis == 1 else width)
        summed = np.clip(cover[first], zero, one) + np.clip(cover[second], zero, one)
        u = np.clip(summed - half, zero, one) - half
        toward_second = np.where(fg[first], u, -u).astype(np.float32, copy=False)
        toward_second[fg[first] == fg[second]] = 0
        return toward_second

    return at
