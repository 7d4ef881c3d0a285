"""Compiled line searches (reference: :mod:`toon_core.styles.outlines`).

Every pixel tests the pair it makes with its right neighbour (axis 1) and with the one
below it (axis 0), and writes its marks in the pair images ``{axis: (mark_first,
mark_second)}`` (see :mod:`toon_core.styles.neighbours`); the wrappers list the crossed
pairs' flat indices as the reference does.  The pair images and the indices are the
reference's, exactly (the same float32 operations in the same order).
"""

from __future__ import annotations

import numba
import numpy as np

from . import device, pixel_kernel, serial_kernel
from .hysteresis import flood_from

NO_TURN = np.float32(2)
"""The dot product a pair not both in the foreground counts as (no turn) in the non-maximum test."""


@device
def _least(first, second):
    """The smaller of two values, NaN when either is NaN (``np.minimum``)."""
    if first != first or second != second:
        return first + second
    return first if first <= second else second


@device
def _value(depth, row, col, relative):
    """What a pixel's depth steps are measured in: its inverse depth in relative mode, else its depth."""
    if relative:
        return np.float32(1) / depth[row, col]
    return depth[row, col]


@device
def _step_exceeds(first, second, threshold, relative):
    """The step test alone: |second - first| > the limit (``threshold`` x the smaller of the two
    values in relative mode, which is never passed where either is NaN; else ``threshold``)."""
    step = abs(second - first)
    if relative:
        first_limit, second_limit = first * threshold, second * threshold
        return (((step > first_limit) | (step > second_limit))
                & (first_limit == first_limit) & (second_limit == second_limit))
    return step > threshold


@device
def _depth_jump(depth, foreground, row, col, dy, dx, threshold, relative):
    """Whether the step of :func:`_value` (inverse depth in relative mode, else depth) between pixel
    (row, col) and its neighbour (row + dy, col + dx), both in the foreground, is larger than the
    threshold after the part that continuing the surface on either side explains (the smallest of
    the step and its differences from the steps before and after it along the axis, where those
    pairs are in the foreground; see ``outlines._unexplained_at``)."""
    height, width = depth.shape
    first, second = _value(depth, row, col, relative), _value(depth, row + dy, col + dx, relative)
    here = second - first
    unexplained = abs(here)
    before_row, before_col = row - dy, col - dx
    if before_row >= 0 and before_col >= 0 and foreground[before_row, before_col]:
        step_before = -(_value(depth, before_row, before_col, relative) - first)
        unexplained = _least(unexplained, abs(step_before - here))
    after_row, after_col = row + 2 * dy, col + 2 * dx
    if after_row < height and after_col < width and foreground[after_row, after_col]:
        step_after = _value(depth, after_row, after_col, relative) - second
        unexplained = _least(unexplained, abs(step_after - here))
    limit = _least(first * threshold, second * threshold) if relative else threshold
    return unexplained > limit


@device
def _identity_changes(ids, row, col, dy, dx):
    """Whether an identity image in use differs between pixel (row, col) and (row + dy, col + dx).
    ``ids``: (first (H, W) image, whether it is used, second, whether it is used); branch-free (an
    image not in use is any array of the picture's shape, read but ignored)."""
    first_ids, use_first, second_ids, use_second = ids
    return ((use_first & (first_ids[row, col] != first_ids[row + dy, col + dx]))
            | (use_second & (second_ids[row, col] != second_ids[row + dy, col + dx])))


@device
def _outer_pair(depth, foreground, ids, row, col, dy, dx, threshold, relative,
                mark_first, mark_second):
    """The candidate marks of the pair of (row, col) and (row + dy, col + dx): on the foreground
    pixel at a silhouette; on the nearer pixel of two foreground ones where an identity changes
    or the step passes the step test (:func:`_confirm_jumps` then runs the exact test on those)."""
    first_inside = foreground[row, col]
    second_inside = foreground[row + dy, col + dx]
    line = (first_inside & second_inside) & (
        _identity_changes(ids, row, col, dy, dx)
        | _step_exceeds(_value(depth, row, col, relative), _value(depth, row + dy, col + dx, relative),
                        threshold, relative))
    first_is_nearer = depth[row, col] <= depth[row + dy, col + dx]
    mark_first[row, col] = (first_inside & (not second_inside)) | (line & first_is_nearer)
    mark_second[row, col] = (second_inside & (not first_inside)) | (line & (not first_is_nearer))


@pixel_kernel
def _outer_marks(depth, foreground, ids, threshold, relative, down_first, down_second,
                 right_first, right_second):
    """Candidate outer line marks of every pair (a branch-free body: the loops vectorise).

    depth : (H, W) planar depth (steps measured in inverse depth if ``relative``, else in depth);
    foreground : (H, W) bool; ids : (first (H, W) id image, whether it is used, second, whether it
    is used); threshold : float32 (a fraction of the inverse depth if ``relative``, else scene units).
    Writes every pair of the pair images along axis 0 (``down_*``, (H - 1, W)) and axis 1
    (``right_*``, (H, W - 1))."""
    height, width = foreground.shape
    for row in numba.prange(height):  # each pixel with its right neighbour
        for col in range(width - 1):
            _outer_pair(depth, foreground, ids, row, col, 0, 1, threshold, relative,
                        right_first, right_second)
    for row in numba.prange(height - 1):  # each pixel with the one below (a loop of its own: both
        for col in range(width):          # in one row's loop run at a fifth of the speed)
            _outer_pair(depth, foreground, ids, row, col, 1, 0, threshold, relative,
                        down_first, down_second)


@serial_kernel
def _confirm_jumps(depth, foreground, ids, threshold, relative, down, crossed, mark_first, mark_second,
                   kept):
    """The exact depth test on the candidate pairs ``crossed`` (flat indices into the pair images
    ``mark_*`` along axis 0 if ``down``, else 1): a pair of foreground pixels with the same
    identities whose depth step continuing the surface explains loses its marks; ``kept[i]``
    says whether pair i still crosses a line."""
    dy, dx = (1, 0) if down else (0, 1)
    pair_width = mark_first.shape[1]
    for i in range(crossed.size):
        row, col = crossed[i] // pair_width, crossed[i] % pair_width
        kept[i] = True
        if (foreground[row, col] and foreground[row + dy, col + dx]
                and not _identity_changes(ids, row, col, dy, dx)
                and not _depth_jump(depth, foreground, row, col, dy, dx, threshold, relative)):
            kept[i] = False
            mark_first[row, col] = False
            mark_second[row, col] = False


def crossed_pairs(mark_first: np.ndarray, mark_second: np.ndarray) -> np.ndarray:
    """Flat indices (increasing) of the pairs of two pair images with either pixel marked.
    (NumPy's vectorised scan is faster than a compiled loop over bools.)"""
    return np.flatnonzero(mark_first | mark_second)


def _pair_images(shape: tuple[int, int]):
    """Pair images (uninitialised) along axis 0 and axis 1 of a picture of ``shape``."""
    height, width = shape
    return ((np.empty((height - 1, width), bool), np.empty((height - 1, width), bool)),
            (np.empty((height, width - 1), bool), np.empty((height, width - 1), bool)))


def _identity_images(identities, depth):
    """(first id image, used, second id image, used): at most two identity images, contiguous
    (an unused one is ``depth``, read but ignored)."""
    images = [np.ascontiguousarray(ids) for ids in identities]
    images += [depth] * (2 - len(images))
    return images[0], len(identities) > 0, images[1], len(identities) > 1


def outer_line_pairs(depth, foreground, *, threshold=0.02, mode="relative", identities=(),
                     candidates=None, changes=None, silhouettes=None):
    """As :func:`toon_core.styles.outlines.outer_line_pairs` (same pairs, same ``crossed``).

    ``candidates``, ``changes`` and ``silhouettes`` only save the reference work: the kernel
    tests every pair itself."""
    depth = np.ascontiguousarray(depth)
    foreground = np.ascontiguousarray(foreground, dtype=bool)
    relative = mode == "relative"
    identities = tuple(identities)
    if len(identities) > 2:  # (the styles compare two at most: object and material)
        from ..styles.outlines import outer_line_pairs as lines

        return lines.reference(depth, foreground, threshold=threshold, mode=mode, identities=identities)
    ids = _identity_images(identities, depth)
    down, right = _pair_images(foreground.shape)
    threshold = np.float32(threshold)
    _outer_marks(depth, foreground, ids, threshold, relative, *down, *right)
    from ..styles.outlines import Pairs

    pairs = Pairs()
    pairs.crossed = {}
    for axis, marks in ((0, down), (1, right)):
        candidates = crossed_pairs(*marks)
        kept = np.empty(candidates.size, bool)
        _confirm_jumps(depth, foreground, ids, threshold, relative, axis == 0, candidates, *marks, kept)
        pairs[axis] = marks
        pairs.crossed[axis] = candidates[kept]
    return pairs


@device
def _dot(normal, row, col, other_row, other_col):
    """Dot product of two pixels' normals, summed x, then y, then z (as the reference).
    ``normal``: the (H, W) planes of x, y and z (Passes' normals are stored plane by plane, so
    each plane is contiguous: the loops over a row vectorise)."""
    x, y, z = normal
    dot = x[row, col] * x[other_row, other_col]
    dot += y[row, col] * y[other_row, other_col]
    dot += z[row, col] * z[other_row, other_col]
    return dot


@device
def _turn(normal, foreground, row, col, dy, dx, widest):
    """Whether the pair of (row, col) and (row + dy, col + dx), both in the foreground, turns: its
    normals' dot below ``widest`` (branch-free)."""
    dot = _dot(normal, row, col, row + dy, col + dx)
    return foreground[row, col] & foreground[row + dy, col + dx] & (dot < widest)


@pixel_kernel
def _turns(normal, foreground, widest, down, right):
    """Every pair's :func:`_turn`: normal the (H, W) planes of x, y, z of unit normals, foreground (H, W) bool;
    writes (H - 1, W) ``down`` and (H, W - 1) ``right`` (bool).  One loop per axis (vectorised)."""
    height, width = foreground.shape
    for row in numba.prange(height):
        for col in range(width - 1):
            right[row, col] = _turn(normal, foreground, row, col, 0, 1, widest)
    for row in numba.prange(height - 1):
        for col in range(width):
            down[row, col] = _turn(normal, foreground, row, col, 1, 0, widest)


@device
def _turns_most(normal, foreground, row, col, dy, dx):
    """Non-maximum suppression along the axis: the pair of (row, col) and (row + dy, col + dx)
    turns more than the pair before it and at least as much as the pair after it (a pair not
    both in the foreground counts as no turn; none beyond the border)."""
    height, width = foreground.shape
    here = _dot(normal, row, col, row + dy, col + dx)
    before_row, before_col = row - dy, col - dx
    if before_row >= 0 and before_col >= 0:
        before = NO_TURN
        if foreground[before_row, before_col]:
            before = _dot(normal, before_row, before_col, row, col)
        if not here < before:
            return False
    after_row, after_col = row + 2 * dy, col + 2 * dx
    if after_row < height and after_col < width:
        after = NO_TURN
        if foreground[after_row, after_col]:
            after = _dot(normal, row + dy, col + dx, after_row, after_col)
        if not here <= after:
            return False
    return True


@serial_kernel
def _suppress(normal, foreground, threshold, hysteresis, down, turning, pair_width, strong, kept):
    """Per turning pair ``turning[i]`` (flat index into the pair image along axis 0 if ``down``,
    else 1; ``pair_width`` its width): ``strong[i]``, its normals' dot is below ``threshold``;
    ``kept[i]``, it passes :func:`_turns_most` (always without ``hysteresis``)."""
    dy, dx = (1, 0) if down else (0, 1)
    for i in range(turning.size):
        row, col = turning[i] // pair_width, turning[i] % pair_width
        strong[i] = _dot(normal, row, col, row + dy, col + dx) < threshold
        kept[i] = (not hysteresis) or _turns_most(normal, foreground, row, col, dy, dx)


@serial_kernel
def _allow_line_pixels(down, turning, pair_width, kept, allowed):
    """The pixels of the kept turning pairs (flat indices into the pair image along axis 0 if
    ``down``, else 1) are ``allowed``: an inner line may continue through them ((H, W) bool)."""
    for i in range(turning.size):
        if kept[i]:
            row, col = turning[i] // pair_width, turning[i] % pair_width
            other_row, other_col = (row + 1, col) if down else (row, col + 1)
            allowed[row, col] = allowed[other_row, other_col] = True


@serial_kernel
def _reach_from_strong(down, turning, pair_width, strong, kept, allowed, reached, stack):
    """Flood ``reached`` through the ``allowed`` pixels from both pixels of every kept strong pair
    (the seeds), without scanning the picture for them."""
    for i in range(turning.size):
        if kept[i] and strong[i]:
            row, col = turning[i] // pair_width, turning[i] % pair_width
            other_row, other_col = (row + 1, col) if down else (row, col + 1)
            flood_from(row, col, allowed, reached, stack)
            flood_from(other_row, other_col, allowed, reached, stack)


@serial_kernel
def _mark_nearer(depth, use_depth, down, flat, reached, use_reached, pair_width, kept, mark_first, mark_second):
    """Marks of the pairs ``flat`` (flat indices into the pair images ``mark_*`` along axis 0 if
    ``down``, else 1) that are ``kept`` and, when ``use_reached``, touch a ``reached`` pixel (then
    ``kept`` is cleared for the others): on the nearer pixel (``depth``), the first without depth."""
    for i in range(flat.size):
        row, col = flat[i] // pair_width, flat[i] % pair_width
        other_row, other_col = (row + 1, col) if down else (row, col + 1)
        if use_reached and not (reached[row, col] or reached[other_row, other_col]):
            kept[i] = False
        if kept[i]:
            first_is_nearer = True
            if use_depth:
                first_is_nearer = depth[row, col] <= depth[other_row, other_col]
            mark_first[row, col] = first_is_nearer
            mark_second[row, col] = not first_is_nearer


def inner_line_pairs(normal, foreground, *, depth=None, threshold=0.8, continue_threshold=None, candidates=None):
    """As :func:`toon_core.styles.outlines.inner_line_pairs` (same pairs, same ``crossed``).

    Every pair is tested (``candidates`` only saves the reference work); the few that turn are
    listed, then (with hysteresis) thinned by non-maximum suppression and kept where 8-connected
    to a pair that starts a line (:func:`toon_core.kernels.hysteresis.connected_to_seeds`)."""
    from ..styles.outlines import Pairs

    normal = tuple(np.ascontiguousarray(np.asarray(normal)[..., channel]) for channel in range(3))  # planes
    # (views of Passes' normals, which are stored plane by plane; copies of interleaved ones)
    foreground = np.ascontiguousarray(foreground, dtype=bool)
    height, width = foreground.shape
    hysteresis = continue_threshold is not None and continue_threshold > threshold
    widest = np.float32(continue_threshold if hysteresis else threshold)
    states = {0: np.empty((height - 1, width), bool), 1: np.empty((height, width - 1), bool)}
    _turns(normal, foreground, widest, states[0], states[1])
    found = {}  # axis -> (turning pairs, strong, kept)
    for axis, state in states.items():
        turning = np.flatnonzero(state)
        strong, kept = np.empty(turning.size, bool), np.empty(turning.size, bool)
        _suppress(normal, foreground, np.float32(threshold), hysteresis, axis == 0, turning, width - axis, strong, kept)
        found[axis] = turning, strong, kept
    reached = np.zeros((1, 1), bool)
    if hysteresis:  # the pixels 8-connected through turning pairs to a pair that starts a line
        allowed, reached = np.zeros((height, width), bool), np.zeros((height, width), bool)
        for axis, (turning, _, kept) in found.items():
            _allow_line_pixels(axis == 0, turning, width - axis, kept, allowed)
        stack = np.empty(height * width, np.int64)
        for axis, (turning, strong, kept) in found.items():
            _reach_from_strong(axis == 0, turning, width - axis, strong, kept, allowed, reached, stack)
    use_depth = depth is not None
    depth = np.asarray(depth) if use_depth else foreground
    pairs = Pairs()
    pairs.crossed = {}
    for axis, (turning, strong, kept) in found.items():
        marks = np.zeros(states[axis].shape, bool), np.zeros(states[axis].shape, bool)
        _mark_nearer(depth, use_depth, axis == 0, turning, reached, hysteresis, width - axis, kept, *marks)
        pairs[axis] = marks
        pairs.crossed[axis] = turning[kept]
    return pairs
