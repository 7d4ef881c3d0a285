"""Compiled anti-aliased lines (reference: :mod:`toon_core.styles.antialias`).

The crossings and their cells are listed as the reference lists them (NumPy: few, sorted);
the compiled parts are the work per crossing and per cell: the Taubin smoothing of the
crossing points (:func:`_taubin`) and, per cell, its polyline's distance to the pixels
around it (:func:`_cover_cells`), written straight into the picture (no groups of probes,
no gathers and scatters).  Same values as the reference within 1e-6 (float32, the same
operations; only the order of the last minimum of a pixel's distances may differ).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import device, pixel_kernel, serial_kernel
from ..styles import antialias as reference
from ..styles import neighbours as nb

DISTANCE, COVERAGE, FOREGROUND = 0, 1, 2
"""What :func:`_cover_cells` writes: the least distance, the largest line coverage, or the
foreground's coverage (least inside, largest outside)."""


@device
def _least(first, second):
    """The smaller of two values, NaN when either is NaN (``np.minimum``)."""
    if first != first or second != second:
        return first + second
    return first if first <= second else second


@device
def _most(first, second):
    """The larger of two values, NaN when either is NaN (``np.maximum``)."""
    if first != first or second != second:
        return first + second
    return first if first >= second else second


@serial_kernel
def _taubin_step(t, movable, left, right, left_u, left_f, left_along, left_across, right_u, right_f,
                 right_along, right_across, step, moved):
    """One step of :func:`toon_core.styles.antialias._smooth` for every movable point i (reads
    ``t``, writes ``moved[i]``): towards where the chord between its two
    neighbours crosses its pair, by ``step``, clipped to +-0.5 pixel."""
    half = np.float32(0.5)
    for i in range(movable.size):
        t_left, t_right = t[left[i]], t[right[i]]
        lu = left_u[i] + t_left * left_along[i]
        lf = left_f[i] + t_left * left_across[i]
        ru = right_u[i] + t_right * right_along[i]
        span = right_f[i] + t_right * right_across[i] - lf
        fraction = half
        if abs(span) > np.float32(0.25):
            fraction = -lf / span
        fraction = _least(_most(fraction, np.float32(0)), np.float32(1))
        target = lu + fraction * (ru - lu)
        here = moved[i] + step * (target - moved[i])
        moved[i] = _least(_most(here, -half), half)


@serial_kernel
def _put(t, movable, moved):
    """t[movable[i]] = moved[i]."""
    for i in range(movable.size):
        t[movable[i]] = moved[i]


def _taubin(t, movable, left, right, parts):
    """The reference's rounds of Taubin steps on the movable points (its loop, compiled)."""
    (left_u, left_f, left_along, left_across), (right_u, right_f, right_along, right_across) = parts
    t = t.copy()
    moved = t[movable]
    arrays = [np.ascontiguousarray(a, np.float32) for a in (left_u, left_f, left_along, left_across,
                                                            right_u, right_f, right_along, right_across)]
    for _ in range(reference.SMOOTHING_ROUNDS):
        for step in (reference._LAMBDA, reference._MU):
            _taubin_step(t, movable, left, right, *arrays, np.float32(step), moved)
            _put(t, movable, moved)
    return t


def _smooth(axis, rows, cols, t, side_crossing, count):
    """As :func:`toon_core.styles.antialias._smooth` (its set-up in NumPy, its rounds compiled)."""
    two = count == 2
    fixed = np.zeros(t.size, bool)
    fixed[side_crossing[~two][side_crossing[~two] >= 0]] = True
    linked = side_crossing[two]
    first_side, last_side = reference._first_and_last(linked >= 0)
    rows_two = np.arange(linked.shape[0])
    first, second = linked[rows_two, first_side], linked[rows_two, last_side]
    ends = np.concatenate([first, second])
    others = np.concatenate([second, first])
    degree = np.bincount(ends, minlength=t.size)
    movable = np.flatnonzero((degree == 2) & ~fixed)
    if movable.size == 0:
        return t
    low = np.full(t.size, t.size, np.int64)
    high = np.full(t.size, -1, np.int64)
    np.minimum.at(low, ends, others)
    np.maximum.at(high, ends, others)
    left, right = low[movable], high[movable]
    down = axis == 0
    y2 = np.where(down, rows * 2 + 1, rows * 2)
    x2 = np.where(down, cols * 2, cols * 2 + 1)
    down_m = down[movable]
    half = np.float32(0.5)

    def fixed_parts(other):
        dy = (y2[other] - y2[movable]).astype(np.float32) * half
        dx = (x2[other] - x2[movable]).astype(np.float32) * half
        along = (down[other] == down_m).astype(np.float32)
        return np.where(down_m, dy, dx), np.where(down_m, dx, dy), along, np.float32(1) - along

    return _taubin(np.ascontiguousarray(t, np.float32), movable, left, right, (fixed_parts(left), fixed_parts(right)))


@device
def _segment_distance2(probe_y, probe_x, start_y, start_x, end_y, end_x):
    """Squared distance from a probe to a segment (relative to a cell's first corner), as the
    reference computes it (projection clipped to the segment)."""
    vy, vx = end_y - start_y, end_x - start_x
    length2 = _most(vy * vy + vx * vx, np.float32(1e-12))
    ry, rx = probe_y - start_y, probe_x - start_x
    f = ry * vy
    f += rx * vx
    f /= length2
    f = _least(_most(f, np.float32(0)), np.float32(1))
    ry -= f * vy
    rx -= f * vx
    return ry * ry + rx * rx


@device
def _cell_distance2(probe_y, probe_x, point_y, point_x, present, count):
    """Squared distance from a probe to a cell's polyline: its two points joined (two points),
    else each point joined to the cell's centre."""
    half = np.float32(0.5)
    nearest = np.float32(np.inf)
    if count == 2:
        first, last = -1, -1
        for side in range(4):
            if present[side]:
                if first < 0:
                    first = side
                last = side
        return _segment_distance2(probe_y, probe_x, point_y[first], point_x[first], point_y[last], point_x[last])
    for side in range(4):
        if present[side]:
            nearest = _least(nearest, _segment_distance2(probe_y, probe_x, point_y[side], point_x[side], half, half))
    return nearest


@serial_kernel
def _cover_cells(cell_rows, cell_cols, side_crossing, t, reach_cells, within, width, what, foreground, out):
    """Per cell (2x2 pixel centres holding crossings): its polyline's distance to each pixel within
    ``reach_cells`` of it, written into (H, W) ``out`` where below ``within`` (pixels): the least
    distance (``what`` DISTANCE), the largest coverage of a line ``width`` wide (COVERAGE), or the
    foreground's coverage (FOREGROUND: least inside ``foreground``, largest outside).  Serial:
    neighbouring cells write the same pixels."""
    height, picture_width = out.shape
    limit = np.float32(within) * np.float32(within)
    half = np.float32(0.5)
    band = np.float32(width / 2 + 0.5)
    point_y, point_x = np.empty(4, np.float32), np.empty(4, np.float32)
    present = np.empty(4, np.bool_)
    for cell in range(cell_rows.size):
        count = 0
        for side in range(4):
            present[side] = side_crossing[cell, side] >= 0
            along = half + t[side_crossing[cell, side]] if present[side] else half
            count += present[side]
            point_y[side] = np.float32(side == 1) if side < 2 else along
            point_x[side] = along if side < 2 else np.float32(side == 3)
        for dy in range(-reach_cells, reach_cells + 2):
            row = cell_rows[cell] + dy
            if row < 0 or row >= height:
                continue
            for dx in range(-reach_cells, reach_cells + 2):
                col = cell_cols[cell] + dx
                if col < 0 or col >= picture_width:
                    continue
                nearest = _cell_distance2(np.float32(dy), np.float32(dx), point_y, point_x, present, count)
                if not nearest < limit:
                    continue
                distance = np.float32(math.sqrt(nearest))
                if what == DISTANCE:
                    out[row, col] = min(out[row, col], distance)
                elif what == COVERAGE:
                    out[row, col] = max(out[row, col], min(max(band - distance, np.float32(0)), np.float32(1)))
                elif foreground[row, col]:
                    out[row, col] = min(out[row, col], min(max(half + distance, np.float32(0)), np.float32(1)))
                else:
                    out[row, col] = max(out[row, col], min(max(half - distance, np.float32(0)), np.float32(1)))


@pixel_kernel
def _as_float(foreground, out):
    """(H, W) float32 ``out`` = 1 inside the bool ``foreground``, 0 outside."""
    for row in numba.prange(foreground.shape[0]):
        for col in range(foreground.shape[1]):
            out[row, col] = np.float32(1) if foreground[row, col] else np.float32(0)


def _cover(out, shape, pairs, *, within, centre, smooth, positions, crossed, what, width=1.0, foreground=None):
    """Write the line's distances or coverage into ``out`` (see :func:`_cover_cells`)."""
    axis, rows, cols, t = reference._crossings(shape, pairs, centre, positions, crossed)
    if rows.size == 0:
        return out
    ci, cj, side_crossing = reference._cells(shape, axis, rows, cols)
    if smooth:
        t = _smooth(axis, rows, cols, t, side_crossing, (side_crossing >= 0).sum(axis=1))
    reach_cells = max(int(np.ceil(within)) - 1, 0)
    _cover_cells(np.ascontiguousarray(ci), np.ascontiguousarray(cj), np.ascontiguousarray(side_crossing),
                 np.ascontiguousarray(t, np.float32), reach_cells, float(within), float(width), what,
                 foreground if foreground is not None else np.zeros((1, 1), bool), out)
    return out


def edge_distance(shape, pairs, *, within, centre="edge", smooth=True, positions=None):
    """As :func:`toon_core.styles.antialias.edge_distance`."""
    if min(shape) < 2:
        return reference.edge_distance.reference(shape, pairs, within=within, centre=centre, smooth=smooth,
                                                 positions=positions)
    distance = np.full(shape, np.inf, np.float32)
    return _cover(distance, shape, pairs, within=within, centre=centre, smooth=smooth, positions=positions,
                  crossed=None, what=DISTANCE)


def line_coverage(shape, pairs, width, *, centre="edge", positions=None, crossed=None):
    """As :func:`toon_core.styles.antialias.line_coverage`."""
    if min(shape) < 2:
        return reference.line_coverage.reference(shape, pairs, width, centre=centre, positions=positions,
                                                 crossed=crossed)
    cover = np.zeros(shape, np.float32)
    return _cover(cover, shape, pairs, within=width / 2 + 0.5, centre=centre, smooth=True, positions=positions,
                  crossed=crossed, what=COVERAGE, width=width)


def foreground_coverage(foreground, *, silhouettes=None):
    """As :func:`toon_core.styles.antialias.foreground_coverage`."""
    foreground = np.ascontiguousarray(foreground, dtype=bool)
    if min(foreground.shape) < 2:
        return reference.foreground_coverage.reference(foreground, silhouettes=silhouettes)
    pairs = None
    if silhouettes is None:
        pairs = {}
        for axis in nb.AXES:
            a, b = nb.first(foreground, axis), nb.second(foreground, axis)
            pairs[axis] = (a ^ b, np.zeros_like(a))
    cover = np.empty(foreground.shape, np.float32)
    _as_float(foreground, cover)
    return _cover(cover, foreground.shape, pairs, within=0.5, centre="midpoint", smooth=True, positions=None,
                  crossed=silhouettes, what=FOREGROUND, foreground=foreground)
