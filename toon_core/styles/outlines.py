"""Outer lines (depth discontinuities, silhouettes, object changes) and inner lines (normal creases).

Each effect comes in two forms: ``*_pairs`` returns the 4-neighbour pairs that
cross a line, marked on the nearer pixel (``{axis: (mark_first, mark_second)}``,
see :mod:`toon_core.styles.neighbours`), which anti-aliasing turns into
fractional coverage (:mod:`toon_core.styles.antialias`); the plain form returns
the (H, W) bool mask of one-pixel lines, the marked pixels.
"""

from __future__ import annotations

import math

import numpy as np

from ..backends import compiled_as
from . import neighbours as nb
from .hysteresis import connected_to_seeds


def outer_lines(
    depth: np.ndarray,
    foreground: np.ndarray,
    *,
    threshold: float = 0.02,
    mode: str = "relative",
    identities: tuple[np.ndarray, ...] = (),
) -> np.ndarray:
    """(H, W) bool one-pixel outer lines: the pixels :func:`outer_line_pairs` marks."""
    return nb.mark_pairs(depth.shape, outer_line_pairs(
        depth, foreground, threshold=threshold, mode=mode, identities=identities))


@compiled_as("outlines.outer_line_pairs")
def outer_line_pairs(
    depth: np.ndarray,
    foreground: np.ndarray,
    *,
    threshold: float = 0.02,
    mode: str = "relative",
    identities: tuple[np.ndarray, ...] = (),
    candidates: dict[int, np.ndarray] | None = None,
    changes: tuple[dict[int, np.ndarray] | None, ...] | None = None,
    silhouettes: dict[int, np.ndarray] | None = None,
) -> "Pairs":
    """Pairs crossing an outer line: where depth jumps, at every foreground/background
    boundary, and where an identity (object, material) changes.

    Parameters
    ----------
    depth : (H, W) float32, planar camera depth in scene units.
    foreground : (H, W) bool.
    threshold : smallest jump that draws a line; in ``relative`` mode a fraction of
        the depth (so scaling the scene changes nothing), in ``absolute`` mode scene units.
    mode : "relative" or "absolute".
    identities : (H, W) id images (e.g. ``Passes.object_id``): a pair of
        foreground pixels whose ids differ crosses a line even where the depths
        touch (a sphere resting on a floor).
    candidates : optional ``{axis: flat indices into the pair image along axis}``, increasing:
        the pairs of foreground pixels whose step (in inverse depth, relative mode only) exceeds
        ``threshold`` times the smaller inverse depth, e.g. from the light smoothing, which
        computes the same steps (:class:`toon_core.styles.smoothing.LineCandidates`).
    changes : optional, one per identity: None or ``{axis: flat pair indices}`` of the pairs of
        foreground pixels whose ids differ.
    silhouettes : optional :func:`silhouette_pairs` of ``foreground``.  With these given, the
        picture is not searched for them; the result is the same.

    Returns a :class:`Pairs` (its ``crossed`` set).

    A jump counts only when it cannot be explained by continuing the surface on
    either side of the pair (linear extrapolation, in inverse depth for relative
    mode, where any plane is exactly linear): a floor seen at a grazing angle
    draws nothing across itself, however steep its depth gradient.
    Each crossing is marked on the nearer pixel of the pair (the foreground one
    at a silhouette).
    """
    # Values are read only on foreground pixels (every test below is of foreground pairs), so the
    # inverse depth is taken without a mask.  A pair's unexplained step is at most its step: the
    # cheap test |step| > limit, in blocks of rows that stay in cache, finds the few candidates,
    # and the exact test (with the steps before and after) runs on those alone.
    relative = mode == "relative"
    t = np.float32(threshold)
    height, width = depth.shape
    search_steps = candidates is None or not relative
    known = tuple(changes) if changes is not None else (None,) * len(identities)
    searched = [ids for ids, given in zip(identities, known) if given is None]
    found = {axis: [] for axis in nb.AXES}
    changed_pairs = {axis: [given[axis] for given in known if given is not None] for axis in nb.AXES}
    if silhouettes is None:
        silhouettes = silhouette_pairs(foreground)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for low, high, end in _row_blocks(height, width) if search_steps or searched else ():
            fg = _flat_block(foreground[low:end])
            if search_steps:
                block = depth[low:end]
                values = np.float32(1) / block if relative else _flat_block(block)
                values = values.reshape(-1)
                scaled = values * t if relative else None
            blocks = [_flat_block(ids[low:end]) for ids in searched]
            for axis in nb.AXES:  # on the flat block: column slices of 2-D arrays run at half speed
                n, step = _flat_pairs(high - low, end - low, width, axis)
                if n <= 0:
                    continue
                offset = low * (width - axis)  # first flat pair index of the block
                both = fg[:n] & fg[step:n + step]
                if search_steps:
                    size = values[step:n + step] - values[:n]
                    np.abs(size, out=size)
                    if relative:  # threshold x the smaller inverse depth of the pair
                        limit = np.minimum(scaled[:n], scaled[step:n + step])
                        candidate = size > limit
                    else:
                        candidate = size > t
                    candidate &= both
                    found[axis].append(_pair_indices(candidate, axis, width, offset))
                for ids in blocks:
                    changed = ids[:n] != ids[step:n + step]
                    changed &= both
                    changed_pairs[axis].append(_pair_indices(changed, axis, width, offset))
        pairs = Pairs()
        pairs.crossed = {}
        for axis in nb.AXES:
            if not search_steps:
                flat = candidates[axis]
            else:
                flat = np.concatenate(found[axis]) if found[axis] else np.zeros(0, np.intp)
            flat = flat[_unexplained_at(depth, foreground, axis, flat, relative) > _limit_at(
                depth, axis, flat, t, relative)]
            if identities and changed_pairs[axis]:
                flat = _union(flat, np.concatenate(changed_pairs[axis]))
            shape = (height - 1, width) if axis == 0 else (height, width - 1)
            near_a, near_b = np.zeros(shape, bool), np.zeros(shape, bool)
            edge = silhouettes[axis]  # silhouettes: the foreground pixel of the pair
            (ya, xa), _ = _pair_cells(edge, axis, width)
            first_inside = foreground[ya, xa]
            near_a.reshape(-1)[edge[first_inside]] = True
            near_b.reshape(-1)[edge[~first_inside]] = True
            if flat.size:
                (ya, xa), (yb, xb) = _pair_cells(flat, axis, width)
                first_is_nearer = depth[ya, xa] <= depth[yb, xb]
                near_a.reshape(-1)[flat[first_is_nearer]] = True
                near_b.reshape(-1)[flat[~first_is_nearer]] = True
            pairs[axis] = (near_a, near_b)
            pairs.crossed[axis] = _union(edge, flat)
    return pairs


class Pairs(dict):
    """``{axis: (mark_first, mark_second)}`` pair images (see :mod:`toon_core.styles.neighbours`),
    as the line effects return them, with ``crossed``: ``{axis: flat indices of the pairs with
    either pixel marked}``, increasing (what anti-aliasing reads first,
    :func:`toon_core.styles.antialias.line_coverage`'s ``crossed``), or None.  Valid while the
    images are not changed."""

    crossed: dict[int, np.ndarray] | None = None


def silhouette_pairs(foreground: np.ndarray) -> dict[int, np.ndarray]:
    """``{axis: flat indices into the pair image along axis}``, increasing, of the pairs with one
    pixel in the foreground and one not (on flat blocks of rows, which stay in cache)."""
    height, width = foreground.shape
    found = {axis: [] for axis in nb.AXES}
    for low, high, end in _row_blocks(height, width):
        fg = _flat_block(foreground[low:end])
        for axis in nb.AXES:
            n, step = _flat_pairs(high - low, end - low, width, axis)
            if n > 0:
                found[axis].append(_pair_indices(fg[:n] ^ fg[step:n + step], axis, width, low * (width - axis)))
    return {axis: np.concatenate(parts) if parts else np.zeros(0, np.intp) for axis, parts in found.items()}


_BLOCK_PIXELS = 65536
"""Pixels per block of rows in the whole-picture tests (their temporaries stay in cache)."""


def _row_blocks(height: int, width: int):
    """(low, high, end) per block of rows: rows [low, high), read with one more row (up to ``end``)
    for the vertical pairs."""
    step = max(1, _BLOCK_PIXELS // max(width, 1))
    for low in range(0, height, step):
        high = min(low + step, height)
        yield low, high, min(high + 1, height)


def _flat_block(block: np.ndarray) -> np.ndarray:
    """A block of rows as one flat contiguous array (a view when its rows are contiguous)."""
    return np.ascontiguousarray(block).reshape(-1)


def _flat_pairs(rows: int, block_rows: int, width: int, axis: int) -> tuple[int, int]:
    """(n, step): the pairs of a flat block (``block_rows`` rows, ``width`` wide) whose first
    pixels lie in its first ``rows`` rows are entries i < n, pixel i and pixel i + step; along
    axis 1, entries at the end of a row pair it with the next row's first pixel (no pair)."""
    if axis == 1:
        return rows * width - 1, 1
    return min(rows, block_rows - 1) * width, width


def _pair_indices(candidate: np.ndarray, axis: int, width: int, offset: int) -> np.ndarray:
    """Flat pair indices (into the pair image along ``axis``, plus ``offset``) of the True
    entries of ``candidate`` over the pairs of a flat block (see :func:`_flat_pairs`);
    entries across the end of a row are cleared in place first."""
    if axis == 1:
        candidate[width - 1::width] = False
        index = np.flatnonzero(candidate)
        index -= index // width
    else:
        index = np.flatnonzero(candidate)
    index += offset
    return index


def _union(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """The sorted distinct values of two integer arrays (``np.union1d``, without its overhead)."""
    values = np.concatenate([first, second])
    values.sort()
    if values.size < 2:
        return values
    distinct = np.empty(values.size, bool)
    distinct[0] = True
    np.not_equal(values[1:], values[:-1], out=distinct[1:])
    return values[distinct]


def _pair_cells(flat: np.ndarray, axis: int, width: int):
    """((rows, cols) of the first pixels, (rows, cols) of the second) of pairs ``flat`` (flat
    indices into a pair image along ``axis`` of a picture ``width`` pixels wide)."""
    rows, cols = np.divmod(flat, width - axis)
    return (rows, cols), ((rows + 1, cols) if axis == 0 else (rows, cols + 1))


def _values_at(depth: np.ndarray, rows: np.ndarray, cols: np.ndarray, relative: bool) -> np.ndarray:
    return np.float32(1) / depth[rows, cols] if relative else depth[rows, cols]


def _limit_at(depth, axis, flat, t, relative):
    """The threshold of the pairs ``flat``: ``t`` x the smaller inverse depth (relative), else ``t``."""
    if not relative:
        return t
    (ya, xa), (yb, xb) = _pair_cells(flat, axis, depth.shape[1])
    return np.minimum(_values_at(depth, ya, xa, True) * t, _values_at(depth, yb, xb, True) * t)


def _unexplained_at(depth, foreground, axis, flat, relative) -> np.ndarray:
    """The part of the steps (of inverse depth when ``relative``, else of depth) at the foreground
    pairs ``flat`` (flat indices into the pair image along ``axis``) that continuing the surface
    cannot explain: the smallest of the step itself and its difference from the step before and the
    step after it along ``axis`` (where those pairs are both in the foreground).  Zero on any plane."""
    height, width = depth.shape
    (ya, xa), (yb, xb) = _pair_cells(flat, axis, width)
    here = _values_at(depth, yb, xb, relative) - _values_at(depth, ya, xa, relative)
    unexplained = np.abs(here)
    dy, dx = (1, 0) if axis == 0 else (0, 1)
    limit = height if axis == 0 else width
    for (y, x), (oy, ox), sign in (((ya, xa), (ya - dy, xa - dx), -1), ((yb, xb), (yb + dy, xb + dx), 1)):
        inside = (oy >= 0) & (ox >= 0) if sign < 0 else ((oy if axis == 0 else ox) < limit)
        oy, ox = np.where(inside, oy, y), np.where(inside, ox, x)
        other = _values_at(depth, oy, ox, relative) - _values_at(depth, y, x, relative)  # the step beside
        step = other if sign > 0 else -other
        deviation = np.abs(step - here)
        deviation[~(inside & foreground[oy, ox])] = np.inf
        np.minimum(unexplained, deviation, out=unexplained)
    return unexplained


def weak_threshold(threshold: float, fraction: float) -> float:
    """The cosine of ``fraction`` times the angle whose cosine is ``threshold``."""
    angle = math.acos(min(max(threshold, -1.0), 1.0))
    return math.cos(fraction * angle)


def inner_lines(
    normal: np.ndarray,
    foreground: np.ndarray,
    *,
    depth: np.ndarray | None = None,
    threshold: float = 0.8,
    continue_threshold: float | None = None,
) -> np.ndarray:
    """(H, W) bool one-pixel inner lines: the pixels :func:`inner_line_pairs` marks."""
    return nb.mark_pairs(foreground.shape, inner_line_pairs(
        normal, foreground, depth=depth, threshold=threshold, continue_threshold=continue_threshold))


@compiled_as("outlines.inner_line_pairs")
def inner_line_pairs(
    normal: np.ndarray,
    foreground: np.ndarray,
    *,
    depth: np.ndarray | None = None,
    threshold: float = 0.8,
    continue_threshold: float | None = None,
    candidates: dict[int, np.ndarray] | None = None,
) -> "Pairs":
    """Pairs crossing an inner line: where neighbouring unit normals turn.

    Parameters
    ----------
    normal : (H, W, 3) float32 unit normals (any space).
    foreground : (H, W) bool; only pairs of foreground pixels count.
    depth : (H, W), optional: the line goes on the nearer pixel (else the first).
    threshold : cosine in [-1, 1]; a pair whose normals' dot product falls below
        it starts a line (0.8 is about 37 degrees).
    continue_threshold : cosine >= ``threshold``, optional (hysteresis, as in
        Canny): pairs whose dot falls below this, and turn at least as much as
        the pairs before and after them along their axis, continue a line where
        they are 8-connected (through the pixels of such pairs) to a pair that
        started one, however far.  None: no hysteresis.  With hysteresis the result at a
        pixel depends on the whole line through it: compute it on the whole
        picture (stylize_many does), not on strips.
    candidates : optional ``{axis: flat indices into the pair image along axis}``, increasing,
        known to hold every pair of foreground pixels whose normals' dot falls below the
        widest threshold (``continue_threshold`` with hysteresis, else ``threshold``), e.g. from
        the light smoothing's crease test (:class:`toon_core.styles.smoothing.LineCandidates`):
        then the normals are read at those pairs only.  The result is the same.

    Returns a :class:`Pairs` (its ``crossed`` set).
    """
    height, width = foreground.shape
    hysteresis = continue_threshold is not None and continue_threshold > threshold
    widest = np.float32(continue_threshold if hysteresis else threshold)
    turning = {axis: [] for axis in nb.AXES}
    blocks = _row_blocks(height, width) if candidates is None else ()  # (the candidates known: no search)
    for low, high, end in blocks:  # blocks of rows: temporaries stay in cache
        planes = [_flat_block(normal[low:end, :, c]) for c in range(3)]
        fg = _flat_block(foreground[low:end])
        for axis in nb.AXES:  # on the flat block: column slices of 2-D arrays run at half speed
            n, step = _flat_pairs(high - low, end - low, width, axis)
            if n <= 0:
                continue
            dot = planes[0][:n] * planes[0][step:n + step]
            dot += planes[1][:n] * planes[1][step:n + step]
            dot += planes[2][:n] * planes[2][step:n + step]
            candidate = dot < widest  # few: the pairs that turn (a line needs both in the foreground)
            candidate &= fg[:n]
            candidate &= fg[step:n + step]
            turning[axis].append(_pair_indices(candidate, axis, width, low * (width - axis)))
    found = {}  # axis -> (flat pair indices of the candidates, whether they start a line)
    for axis in nb.AXES:
        flat = np.concatenate(turning[axis]) if turning[axis] else np.zeros(0, np.intp)
        if candidates is not None:
            flat = candidates[axis]
            (ya, xa), (yb, xb) = _pair_cells(flat, axis, width)
            flat = flat[foreground[ya, xa] & foreground[yb, xb]]
        dots = _dots_at(normal, *_pair_cells(flat, axis, width))
        if candidates is not None:
            turns = dots < widest
            flat, dots = flat[turns], dots[turns]
        if hysteresis:
            keep = _turns_most_at(normal, foreground, axis, flat, dots)
            flat, dots = flat[keep], dots[keep]
        found[axis] = flat, dots < np.float32(threshold)
    if hysteresis:
        seeds = np.zeros(foreground.shape, bool)
        allowed = np.zeros(foreground.shape, bool)
        for axis, (flat, strong) in found.items():
            first, second = _pair_pixels(flat, axis, width)
            allowed.reshape(-1)[first] = allowed.reshape(-1)[second] = True
            seeds.reshape(-1)[first[strong]] = seeds.reshape(-1)[second[strong]] = True
        reached = connected_to_seeds(seeds, allowed).reshape(-1)
        edges = {}
        for axis, (flat, _) in found.items():
            first, second = _pair_pixels(flat, axis, width)
            edges[axis] = flat[reached[first] | reached[second]]
    else:
        edges = {axis: flat for axis, (flat, _) in found.items()}
    pairs = Pairs()
    pairs.crossed = edges
    for axis, flat in edges.items():
        shape = (height - 1, width) if axis == 0 else (height, width - 1)
        near_a, near_b = np.zeros(shape, bool), np.zeros(shape, bool)
        if depth is None:
            near_a.reshape(-1)[flat] = True
        else:
            (ya, xa), (yb, xb) = _pair_cells(flat, axis, width)
            first_is_nearer = depth[ya, xa] <= depth[yb, xb]
            near_a.reshape(-1)[flat[first_is_nearer]] = True
            near_b.reshape(-1)[flat[~first_is_nearer]] = True
        pairs[axis] = (near_a, near_b)
    return pairs


def _pair_pixels(flat: np.ndarray, axis: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat pixel indices of both pixels of the pairs ``flat`` (flat indices into a pair image
    along ``axis`` of a picture ``width`` pixels wide)."""
    if axis == 0:
        return flat, flat + width
    first = flat + flat // (width - 1)
    return first, first + 1


def _dots_at(normal: np.ndarray, first: tuple, second: tuple) -> np.ndarray:
    """Dot products of the normals at pixels ``first`` and ``second`` ((rows, cols) each), summed
    in the order of the whole-picture products (x, then y, then z)."""
    a, b = normal[first[0], first[1]], normal[second[0], second[1]]
    dot = a[:, 0] * b[:, 0]
    dot += a[:, 1] * b[:, 1]
    dot += a[:, 2] * b[:, 2]
    return dot


def _turns_most_at(normal: np.ndarray, foreground: np.ndarray, axis: int, flat: np.ndarray,
                   here: np.ndarray) -> np.ndarray:
    """Bool per pair of ``flat`` (flat indices into the pair image along ``axis``, their dots
    ``here``): it turns more than the pair before it and at least as much as the pair after it
    along ``axis`` (pairs not both in the foreground count as no turn).  Non-maximum suppression,
    as in Canny: a continued line stays one pair wide instead of spreading over a gently curved band."""
    height, width = foreground.shape
    (ya, xa), (yb, xb) = _pair_cells(flat, axis, width)
    dy, dx = (1, 0) if axis == 0 else (0, 1)
    keep = np.ones(flat.size, bool)
    for (y, x), (oy, ox), more, before in (((ya, xa), (ya - dy, xa - dx), np.less, True),
                                            ((yb, xb), (yb + dy, xb + dx), np.less_equal, False)):
        inside = ((oy >= 0) & (ox >= 0)) if before else ((oy if axis == 0 else ox) < (height if axis == 0 else width))
        oy, ox = np.where(inside, oy, y), np.where(inside, ox, x)
        pair = ((oy, ox), (y, x)) if before else ((y, x), (oy, ox))  # the neighbouring pair, in order
        neighbour = _dots_at(normal, *pair)
        neighbour[~(foreground[oy, ox] & foreground[y, x])] = np.float32(2)
        keep &= ~inside | more(here, neighbour)
    return keep
