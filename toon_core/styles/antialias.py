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


def edge_distance(shape: tuple[int, int], pairs: dict, *, within: float, centre: str = "edge") -> np.ndarray:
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
        if toward:
            offset[axis] = (mark_b.astype(np.float32) - mark_a.astype(np.float32)) * np.float32(toward)
        else:
            offset[axis] = None
    across, down = crossing[1], crossing[0]  # (H, W-1) and (H-1, W)
    # cell (i, j) has corners (i, j) .. (i+1, j+1); its four sides:
    sides = (across[:-1, :], across[1:, :], down[:, :-1], down[:, 1:])  # top, bottom, left, right
    any_side = sides[0] | sides[1] | sides[2] | sides[3]
    ci, cj = np.nonzero(any_side)
    if ci.size == 0:
        return distance
    n = ci.size
    present = np.stack([s[ci, cj] for s in sides], axis=1)  # (n, 4)
    points = np.empty((n, 4, 2), np.float32)  # (row, col) relative to the cell's first corner
    half = np.float32(0.5)

    def shift(axis, rows, cols):
        if offset[axis] is None:
            return half
        return half + offset[axis][rows, cols]

    points[:, 0, 0], points[:, 0, 1] = 0, shift(1, ci, cj)
    points[:, 1, 0], points[:, 1, 1] = 1, shift(1, ci + 1, cj)
    points[:, 2, 0], points[:, 2, 1] = shift(0, ci, cj), 0
    points[:, 3, 0], points[:, 3, 1] = shift(0, ci, cj + 1), 1
    count = present.sum(axis=1)
    start = points.copy()
    end = np.full((n, 4, 2), half, np.float32)  # the cell's centre
    valid = present.copy()
    two = np.flatnonzero(count == 2)
    if two.size:
        order = np.argsort(~present[two], axis=1, kind="stable")
        start[two, 0] = points[two, order[:, 0]]
        end[two, 0] = points[two, order[:, 1]]
        valid[two] = False
        valid[two, 0] = True
    r = max(int(np.ceil(within)) - 1, 0)  # probes farther from the cell are >= within away
    steps = np.arange(-r, r + 2)
    dy, dx = (a.reshape(-1) for a in np.meshgrid(steps, steps, indexing="ij"))
    probe = np.stack([dy, dx], axis=1).astype(np.float32)  # (m, 2) pixel centres relative to the cell
    # distance from every probe to every segment: (n, m, 4)
    seg = end - start  # (n, 4, 2)
    length2 = np.maximum((seg * seg).sum(-1), np.float32(1e-12))  # (n, 4)
    rel = probe[None, :, None, :] - start[:, None, :, :]  # (n, m, 4, 2)
    t = np.clip((rel * seg[:, None]).sum(-1) / length2[:, None], 0, 1)  # (n, m, 4)
    nearest = rel - t[..., None] * seg[:, None]
    d = np.sqrt((nearest * nearest).sum(-1))
    d = np.where(valid[:, None, :], d, np.inf).min(axis=-1)  # (n, m)
    rows = ci[:, None] + dy[None, :]
    cols = cj[:, None] + dx[None, :]
    keep = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width) & (d < within)
    np.minimum.at(distance.reshape(-1), rows[keep] * width + cols[keep], d[keep].astype(np.float32))
    return distance


def coverage_of_distance(distance: np.ndarray, width: float) -> np.ndarray:
    """Box-filtered coverage of a band ``width`` pixels wide: clip(width/2 + 0.5 - d, 0, 1)."""
    cover = np.float32(width / 2 + 0.5) - distance
    return np.clip(cover, np.float32(0), np.float32(1), out=cover)


def line_coverage(shape: tuple[int, int], pairs: dict, width: float, *, centre: str = "edge") -> np.ndarray:
    """(H, W) float32 coverage in [0, 1] of the line the marked pairs cross, ``width`` pixels wide."""
    return coverage_of_distance(edge_distance(shape, pairs, within=width / 2 + 0.5, centre=centre), width)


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
