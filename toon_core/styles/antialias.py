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


def edge_distance(shape: tuple[int, int], pairs: dict, *, within: float, centre: str = "edge",
                  smooth: bool = True, positions: dict | None = None) -> np.ndarray:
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
        :func:`_smoothed_offsets`); the result then depends on crossings up to
        ``SMOOTHING_REACH`` pixels away.
    positions : optional ``{axis: pair image}``, where each crossing lies, in
        pixels from the pair's midpoint towards its second pixel (e.g. from
        :func:`silhouette_positions`); ``centre``'s shift towards the mark is added.
    """
    height, width = shape
    distance = np.full(shape, np.inf, np.float32)
    if height < 2 or width < 2:  # no cells: the marked pixels themselves
        distance[nb.mark_pairs(shape, pairs)] = 0
        return distance
    crossing, offset = {}, {}
    for axis in nb.AXES:
        mark_a, mark_b = pairs[axis]
        crossing[axis] = mark_a | mark_b
        toward = _TOWARD_MARK[centre] if isinstance(centre, str) else float(centre)
        offset[axis] = None
        if toward:
            offset[axis] = (mark_b.astype(np.float32) - mark_a.astype(np.float32)) * np.float32(toward)
        if positions is not None:
            at = np.clip(positions[axis], np.float32(-0.5), np.float32(0.5))
            offset[axis] = at if offset[axis] is None else np.clip(at + offset[axis], -0.5, 0.5)
    across, down = crossing[1], crossing[0]  # (H, W-1) and (H-1, W)
    # cell (i, j) has corners (i, j) .. (i+1, j+1); its four sides:
    sides = (across[:-1, :], across[1:, :], down[:, :-1], down[:, 1:])  # top, bottom, left, right
    any_side = sides[0] | sides[1] | sides[2] | sides[3]
    ci, cj = np.nonzero(any_side)
    if ci.size == 0:
        return distance
    present = [side[ci, cj] for side in sides]
    if smooth:
        offset = _smoothed_offsets(crossing, offset, ci, cj, present)
    half = np.float32(0.5)

    def shift(axis, rows, cols):
        if offset[axis] is None:
            return np.full(rows.shape, half, np.float32)
        return half + offset[axis][rows, cols]

    # the crossing points of each cell's sides, (row, col) relative to its first corner
    zero, one = np.zeros(ci.shape, np.float32), np.ones(ci.shape, np.float32)
    points = (
        (zero, shift(1, ci, cj)),  # top
        (one, shift(1, ci + 1, cj)),  # bottom
        (shift(0, ci, cj), zero),  # left
        (shift(0, ci, cj + 1), one),  # right
    )
    count = present[0].astype(np.int8) + present[1] + present[2] + present[3]
    segments = []  # (cells, start_y, start_x, end_y, end_x)
    two = count == 2
    if two.any():  # one segment between the two points
        first_y, first_x = np.empty((2, int(two.sum())), np.float32)
        second_y, second_x = np.empty((2, first_y.size), np.float32)
        seen = np.zeros(first_y.size, bool)
        for side in range(4):
            here = present[side][two]
            take_first = here & ~seen
            take_second = here & seen
            py, px = points[side][0][two], points[side][1][two]
            first_y[take_first], first_x[take_first] = py[take_first], px[take_first]
            second_y[take_second], second_x[take_second] = py[take_second], px[take_second]
            seen |= here
        segments.append((np.flatnonzero(two), first_y, first_x, second_y, second_x))
    for side in range(4):  # one, three or four points: a segment from each to the cell's centre
        cells = np.flatnonzero(present[side] & ~two)
        if cells.size:
            centre_yx = np.full(cells.size, half, np.float32)
            segments.append((cells, points[side][0][cells], points[side][1][cells], centre_yx, centre_yx))
    r = max(int(np.ceil(within)) - 1, 0)  # probes farther from the cell are >= within away
    flat = distance.reshape(-1)
    limit = np.float32(within) ** 2
    for dy in range(-r, r + 2):
        for dx in range(-r, r + 2):
            nearest = np.full(ci.size, np.inf, np.float32)
            for cells, sy, sx, ey, ex in segments:
                vy, vx = ey - sy, ex - sx
                ry, rx = np.float32(dy) - sy, np.float32(dx) - sx
                length2 = np.maximum(vy * vy + vx * vx, np.float32(1e-12))
                t = np.clip((ry * vy + rx * vx) / length2, np.float32(0), np.float32(1))
                ry -= t * vy
                rx -= t * vx
                d2 = ry * ry + rx * rx
                nearest[cells] = np.minimum(nearest[cells], d2)  # cells are unique within a group
            rows, cols = ci + dy, cj + dx
            keep = (nearest < limit) & (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
            index = rows[keep] * width + cols[keep]  # unique: one pixel per cell at this offset
            flat[index] = np.minimum(flat[index], np.sqrt(nearest[keep]))
    return distance


SMOOTHING_ROUNDS = 4
"""Rounds of Taubin smoothing (a shrinking step, then an inflating one) of the crossing points."""

SMOOTHING_REACH = 2 * SMOOTHING_ROUNDS
"""How far (in pixels) the smoothing of a line's points looks along it."""

_LAMBDA, _MU = np.float32(0.5), np.float32(-0.53)


def _smoothed_offsets(crossing: dict, offset: dict, ci, cj, present) -> dict:
    """Crossing points moved along their pairs towards the line through their neighbours.

    Whole-pixel data puts a line's crossings on a staircase: along a shallow
    slope, runs of points at one height and a jump of a pixel between runs.
    Each point where the line simply passes (its two cells join it to one
    neighbour each) moves, along the segment between its pair's two pixel
    centres, towards where the chord between its neighbours crosses that
    segment; Taubin's alternating steps (lambda, mu) keep curves from
    shrinking.  Ends and junctions stay.  Returns offset images like ``offset``
    (distance from each pair's midpoint, in pixels, positive towards the
    pair's second pixel).
    """
    rows0, width0 = crossing[0].shape
    rows1, width1 = crossing[1].shape
    n0 = rows0 * width0
    keys = np.concatenate([np.flatnonzero(crossing[0]), n0 + np.flatnonzero(crossing[1])])
    count = present[0].astype(np.int8) + present[1] + present[2] + present[3]
    side_keys = (  # the key of each cell side's pair: top, bottom (axis 1), left, right (axis 0)
        n0 + ci * width1 + cj, n0 + (ci + 1) * width1 + cj, ci * width0 + cj, ci * width0 + cj + 1)
    vertex = [np.searchsorted(keys, k) for k in side_keys]  # valid where present
    fixed = np.zeros(keys.size, bool)
    two = count == 2
    for side in range(4):
        fixed[vertex[side][present[side] & ~two]] = True  # ends and junctions
    first = np.full(int(two.sum()), -1, np.int64)
    second = first.copy()
    for side in range(4):
        here = present[side][two]
        v = vertex[side][two]
        unset = here & (first < 0)
        first[unset] = v[unset]
        second[here & ~unset] = v[here & ~unset]
    ends = np.concatenate([first, second])
    others = np.concatenate([second, first])
    order = np.argsort(ends, kind="stable")
    ends, others = ends[order], others[order]
    degree = np.bincount(ends, minlength=keys.size)
    movable = np.flatnonzero((degree == 2) & ~fixed)
    start = np.searchsorted(ends, movable)
    left, right = others[start], others[start + 1]
    is_down = keys < n0  # axis-0 pairs: the point moves in y
    flat0, flat1 = keys, keys - n0
    # twice each pair's midpoint, in whole numbers, so that differences are exact wherever the strip is
    y2 = np.where(is_down, (flat0 // width0) * 2 + 1, (flat1 // max(width1, 1)) * 2)
    x2 = np.where(is_down, (flat0 % width0) * 2, (flat1 % max(width1, 1)) * 2 + 1)
    t = np.zeros(keys.size, np.float32)
    for axis, mask in ((0, is_down), (1, ~is_down)):
        if offset[axis] is not None:
            t[mask] = offset[axis].reshape(-1)[(flat0 if axis == 0 else flat1)[mask]]
    down_m = is_down[movable]
    half = np.float32(0.5)

    def relative(other):  # (free, fixed) coordinates of neighbours, relative to each movable point's midpoint
        dy = (y2[other] - y2[movable]).astype(np.float32) * half + np.where(is_down[other], t[other], 0)
        dx = (x2[other] - x2[movable]).astype(np.float32) * half + np.where(is_down[other], 0, t[other])
        return np.where(down_m, dy, dx), np.where(down_m, dx, dy)

    for _ in range(SMOOTHING_ROUNDS):
        for step in (_LAMBDA, _MU):
            lu, lf = relative(left)
            ru, rf = relative(right)
            span = rf - lf
            steep = np.abs(span) > 0.25
            fraction = np.divide(-lf, span, out=np.full(span.shape, half), where=steep)
            target = lu + np.clip(fraction, 0, 1) * (ru - lu)  # where the chord crosses the point's pair
            moved = t[movable]
            t[movable] = np.clip(moved + step * (target - moved), -half, half)
    smoothed = {}
    for axis, mask in ((0, is_down), (1, ~is_down)):
        image = np.zeros(crossing[axis].shape, np.float32)
        image.reshape(-1)[(flat0 if axis == 0 else flat1)[mask]] = t[mask]
        smoothed[axis] = image
    return smoothed


def coverage_of_distance(distance: np.ndarray, width: float) -> np.ndarray:
    """Box-filtered coverage of a band ``width`` pixels wide: clip(width/2 + 0.5 - d, 0, 1)."""
    cover = np.float32(width / 2 + 0.5) - distance
    return np.clip(cover, np.float32(0), np.float32(1), out=cover)


def line_coverage(shape: tuple[int, int], pairs: dict, width: float, *, centre: str = "edge",
                  positions: dict | None = None) -> np.ndarray:
    """(H, W) float32 coverage in [0, 1] of the line the marked pairs cross, ``width`` pixels wide."""
    distance = edge_distance(shape, pairs, within=width / 2 + 0.5, centre=centre, positions=positions)
    return coverage_of_distance(distance, width)



def foreground_coverage(foreground: np.ndarray) -> np.ndarray:
    """(H, W) float32 coverage of the foreground with its silhouettes anti-aliased.

    The silhouette is the polyline through the midpoints between foreground and
    background pixels; a pixel's coverage is 0.5 plus (inside) or minus
    (outside) its distance to it, clipped to [0, 1].
    """
    pairs = {}
    for axis in nb.AXES:
        a, b = nb.first(foreground, axis), nb.second(foreground, axis)
        pairs[axis] = (a ^ b, np.zeros_like(a))
    distance = edge_distance(foreground.shape, pairs, within=0.5, centre="midpoint")
    signed = np.where(foreground, distance, -distance)
    signed += np.float32(0.5)
    return np.clip(signed, np.float32(0), np.float32(1), out=signed)


def silhouette_positions(foreground: np.ndarray, alpha: np.ndarray) -> dict:
    """Where the silhouette crosses each foreground/background pair, from the alpha pass's coverage.

    For an edge across the pair at distance ``u`` (in pixels, from the foreground
    pixel's centre towards the background one), box-filtered coverage gives
    ``alpha_fg + alpha_bg = u + 0.5``; so ``u = alpha_fg + alpha_bg - 0.5``,
    clipped to [0, 1].  Returns ``{axis: pair image}`` for :func:`edge_distance`'s
    ``positions`` (pixels from the midpoint towards the second pixel; 0 elsewhere).
    """
    out = {}
    for axis in nb.AXES:
        fg_a = nb.first(foreground, axis)
        u = np.clip(nb.first(alpha, axis) + nb.second(alpha, axis) - np.float32(0.5), 0, 1) - np.float32(0.5)
        toward_second = np.where(fg_a, u, -u)  # from the midpoint, towards the background pixel when it is second
        toward_second[fg_a == nb.second(foreground, axis)] = 0
        out[axis] = toward_second.astype(np.float32, copy=False)
    return out
