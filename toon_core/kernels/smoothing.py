"""Compiled edge-aware light smoothing (reference: :mod:`toon_core.styles.smoothing`).

The reference's two steps, as kernels over the foreground's bounding box:

- *links*: per pixel, whether it lies on the same smooth surface as its neighbour to the
  right (:func:`_row_link_kernel`) or below (:func:`_column_link_kernel`): both foreground,
  same object, normals turning by less than a crease, no discontinuity in inverse depth (the
  step compared with the steps on either side), and optionally no sharp shadow edge
  (:func:`_shadow_kernel`);
- *boxes*: per pixel, the mean of the light over the pixels it reaches through unbroken links
  within a half width, at a stride.  A box of 2r + 1 is made, as in the reference, of 3-tap
  boxes at strides 1, 3, 9, ... (:func:`~toon_core.styles.smoothing.box_stages`), each stage
  averaging the previous one's result: all the stages along a row in one kernel
  (:func:`_row_pass_kernel`, a row's light stays in two row buffers), then one kernel per
  stage down the columns (:func:`_column_stage_kernel`).

Sums are taken in the reference's order (the pixel, then +1 and -1 strides, +2, ...) and
divided as it divides, so the results are equal, bit for bit.  Nothing reads across an image
border or a row's end.  Inner loops run over the pixels of a row with simple indices (row
views from column 0), so that they vectorise.
"""

from __future__ import annotations

import numba
import numpy as np

from . import device, pixel_kernel
from .colour import luminance_value
from ..styles.smoothing import CREASE_COSINE, DEPTH_STEP, DEPTH_STEP_RATIO, box_stages

LIGHT_CEILING = np.float32(1e6)
"""Light above this (inf) is clipped to it before averaging, as the reference does."""

ZERO = np.float32(0)


@device
def _maximum(a, b):
    """np.maximum of two float32: NaN when either is NaN (neither comparison holds)."""
    return a if a >= b else (b if b > a else a + b)


@device
def _minimum(a, b):
    """np.minimum of two float32: NaN when either is NaN (neither comparison holds)."""
    return a if a <= b else (b if b < a else a + b)


@pixel_kernel
def _inverse_kernel(depth, inverse):
    """inverse (H, W) float32: 1 / depth (0 for inf, NaN for NaN), as the reference's test reads it."""
    height, width = depth.shape
    for row in numba.prange(height):
        for col in range(width):
            inverse[row, col] = np.float32(1) / depth[row, col]


@device
def _smooth_join(foreground, normal, identity, row, col, down, across):
    """Pixel (row, col) and the next one along (down, across) (inside the image) are both
    foreground, of one object, and their normals turn by less than a crease."""
    row2, col2 = row + down, col + across
    crease = normal[row, col, 0] * normal[row2, col2, 0]
    crease += normal[row, col, 1] * normal[row2, col2, 1]
    crease += normal[row, col, 2] * normal[row2, col2, 2]
    # all at once (& of booleans, no short-circuit: the loop over the row vectorises)
    return (foreground[row, col] & foreground[row2, col2] & (identity[row, col] == identity[row2, col2])
            & (crease >= CREASE_COSINE))  # False for NaN too


@device
def _depth_continues(inverse, row, col, down, across, has_sides):
    """No discontinuity in inverse depth between (row, col) and the next pixel along (down,
    across): the step is at most DEPTH_STEP of the inverse depth or DEPTH_STEP_RATIO times the
    smaller of the steps before and after (a plane has them equal; NaN: a discontinuity).
    ``has_sides``: the pixels before and after are inside the image (else only the first test;
    a constant at each call, so the loops calling this vectorise)."""
    row2, col2 = row + down, col + across
    step = abs(inverse[row2, col2] - inverse[row, col])
    limit = _maximum(inverse[row, col] * DEPTH_STEP, inverse[row2, col2] * DEPTH_STEP)
    if has_sides:
        before = abs(inverse[row, col] - inverse[row - down, col - across])
        after = abs(inverse[row2 + down, col2 + across] - inverse[row2, col2])
        limit = _maximum(limit, _minimum(before, after) * DEPTH_STEP_RATIO)
    return step <= limit


@pixel_kernel
def _row_link_kernel(foreground, inverse, normal, identity, linked):
    """linked[row, col]: pixel (row, col) and its right neighbour lie on one smooth surface
    (:func:`_smooth_join`, :func:`_depth_continues`).

    foreground (H, W) bool; inverse (H, W) float32 inverse planar depth (1 / scene units);
    normal (H, W, 3) float32 unit normals; identity (H, W) object labels; linked (H, W) bool,
    False in the last column.  A row's first and last links have no step before / after them.
    Two loops over the row (each vectorises; one loop with all the tests does not)."""
    height, width = foreground.shape
    for row in numba.prange(height):
        for col in range(width - 1):
            linked[row, col] = _smooth_join(foreground, normal, identity, row, col, 0, 1)
        for col in range(1, width - 2):
            linked[row, col] &= _depth_continues(inverse, row, col, 0, 1, True)
        for col in (0, width - 2):
            if 0 <= col < width - 1:
                linked[row, col] &= _depth_continues(inverse, row, col, 0, 1, False)
        linked[row, width - 1] = False


@pixel_kernel
def _column_link_kernel(foreground, inverse, normal, identity, linked):
    """linked[row, col]: pixel (row, col) and the one below lie on one smooth surface (as
    :func:`_row_link_kernel`); False in the last row.  The first and last rows' links have no
    step before / after them."""
    height, width = foreground.shape
    for row in numba.prange(height):
        if row + 1 >= height:
            for col in range(width):
                linked[row, col] = False
            continue
        for col in range(width):
            linked[row, col] = _smooth_join(foreground, normal, identity, row, col, 1, 0)
        if row >= 1 and row + 2 < height:
            for col in range(width):
                linked[row, col] &= _depth_continues(inverse, row, col, 1, 0, True)
        else:
            for col in range(width):
                linked[row, col] &= _depth_continues(inverse, row, col, 1, 0, False)


@device
def _lit_alike(guide, row, col, down, across, shadow_ratio):
    """No sharp shadow edge between (row, col) and the next pixel: the guide's sums over the two
    pixels on each side of the link differ by at most ``shadow_ratio`` (sides inside the image)."""
    before = guide[row - down, col - across] + guide[row, col]
    after = guide[row + down, col + across] + guide[row + 2 * down, col + 2 * across]
    return _maximum(before, after) <= _minimum(before, after) * shadow_ratio


@pixel_kernel
def _shadow_kernel(guide, shadow_ratio, down, across, linked):
    """Break the links (row, col) -> (row + down, col + across) that cross a sharp shadow edge
    (:func:`_lit_alike`), where the pixels before and after the link are inside the image;
    guide (H, W) float32 light luminance; linked (H, W) bool, updated in place."""
    height, width = linked.shape
    for row in numba.prange(height):
        for col in range(width):
            has_sides = (row - down >= 0 and col - across >= 0
                         and row + 2 * down < height and col + 2 * across < width)
            if linked[row, col] and has_sides:
                linked[row, col] = _lit_alike(guide, row, col, down, across, shadow_ratio)


@device
def _clean(value, foreground):
    """The light the reference averages: NaN and negatives 0, inf clipped to LIGHT_CEILING,
    background 0."""
    if not value > ZERO:  # negative or NaN
        value = ZERO
    if value > LIGHT_CEILING:
        value = LIGHT_CEILING
    return value if foreground else ZERO


@device
def _count_reached(ahead, behind, stride, half, count):
    """count (W,) float32: 1 + the pixels at 1..half strides either side reached through unbroken
    links; ahead / behind (W,) float32: the unbroken links from each pixel forward / backward."""
    one, none = np.float32(1), np.float32(0)
    for col in range(count.size):
        count[col] = one
    for k in range(1, half + 1):
        links = np.float32(k * stride)  # the links it takes to be k strides away
        for col in range(count.size):
            count[col] += (one if ahead[col] >= links else none) + (one if behind[col] >= links else none)


@device
def _linked_mean(source, ahead, behind, stride, half, count, total):
    """total (W,): the mean of the line ``source`` (W,) over each pixel and those 1..half strides
    either side that it reaches (``ahead``, ``behind``, ``count``: :func:`_count_reached`).
    Sums in the reference's order: the pixel, + 1 stride on, + 1 back, + 2 on, ..."""
    width = source.size
    one, none = np.float32(1), np.float32(0)
    for col in range(width):
        total[col] = source[col]
    for k in range(1, half + 1):
        reach = k * stride
        links = np.float32(reach)
        # the pixel ``reach`` on / back as a view from col 0 (simple indices: the loops vectorise)
        on = source[reach:]
        for col in range(width - reach):
            total[col] += (one if ahead[col] >= links else none) * on[col]
        at, back = total[reach:], behind[reach:]
        for col in range(width - reach):  # pixel col + reach gains the one reach back (col)
            at[col] += (one if back[col] >= links else none) * source[col]
    for col in range(width):
        total[col] /= count[col]


@pixel_kernel
def _row_pass_kernel(light, foreground, linked, strides, halves, out):
    """out[c, row]: the cleaned light[row, :, c] averaged along its row through the box stages
    (strides[i], halves[i]) in turn, each over the pixels reached through unbroken links.

    light (H, W, C) float32, any strides (planar or interleaved); out (C, H, W) float32; foreground (H, W) bool; linked (H, W) bool: (row, col) links
    to (row, col + 1) (False in the last column); strides, halves (S,) int64 (box_stages)."""
    height, width, channels = light.shape
    one, none = np.float32(1), np.float32(0)
    most = 0  # the links the widest stage needs
    for stage in range(strides.size):
        most = max(most, strides[stage] * halves[stage])
    for row in numba.prange(height):
        ahead = np.zeros(width, np.float32)  # unbroken links to the right of each pixel (up to most)
        behind = np.zeros(width, np.float32)  # ... and to its left
        for offset in range(min(most, width - 1)):  # a run that reached offset goes on if the next holds
            reached = np.float32(offset)
            on = linked[row, offset:]  # the link ``offset`` on from each pixel, as a view from col 0
            for col in range(width - offset):
                ahead[col] += one if (ahead[col] == reached) & on[col] else none
            at, back = behind[offset + 1:], linked[row, :width - 1 - offset]  # pixel col + offset + 1 ...
            for col in range(width - 1 - offset):  # ... gains the link into the pixel offset before it
                at[col] += one if (at[col] == reached) & back[col] else none
        counts = np.empty((strides.size, width), np.float32)
        for stage in range(strides.size):
            _count_reached(ahead, behind, strides[stage], halves[stage], counts[stage])
        line = np.empty((2, width), np.float32)  # each stage reads one and writes the other
        for c in range(channels):
            for col in range(width):
                line[0, col] = _clean(light[row, col, c], foreground[row, col])
            for stage in range(strides.size):
                _linked_mean(line[stage % 2], ahead, behind, strides[stage], halves[stage], counts[stage],
                             line[(stage + 1) % 2])
            result = line[strides.size % 2]
            for col in range(width):
                out[c, row, col] = result[col]


@pixel_kernel
def _column_stage_kernel(values, linked, stride, half, out):
    """out[c, row, col]: the mean of values[c] over (row, col) and the pixels 1..half strides
    above and below it reached through unbroken links down the column (the rows' order of sums).

    values, out (C, H, W) float32; linked (H, W) bool: (row, col) links to (row + 1, col)."""
    channels, height, width = values.shape
    one, none = np.float32(1), np.float32(0)
    most = stride * half
    for row in numba.prange(height):
        ahead = np.zeros(width, np.float32)  # unbroken links below each pixel (up to most)
        behind = np.zeros(width, np.float32)  # ... and above it
        for offset in range(min(most, height - 1 - row)):  # a run that reached offset goes on if the next holds
            reached = np.float32(offset)
            below = linked[row + offset]
            for col in range(width):
                ahead[col] += one if (ahead[col] == reached) & below[col] else none
        for offset in range(min(most, row)):
            reached = np.float32(offset)
            above = linked[row - 1 - offset]
            for col in range(width):
                behind[col] += one if (behind[col] == reached) & above[col] else none
        count = np.empty(width, np.float32)
        _count_reached(ahead, behind, stride, half, count)
        for c in range(channels):
            total = out[c, row]
            for col in range(width):
                total[col] = values[c, row, col]
            for k in range(1, half + 1):
                reach = k * stride
                links = np.float32(reach)
                if row + reach < height:
                    below = values[c, row + reach]
                    for col in range(width):
                        total[col] += (one if ahead[col] >= links else none) * below[col]
                if row - reach >= 0:
                    above = values[c, row - reach]
                    for col in range(width):
                        total[col] += (one if behind[col] >= links else none) * above[col]
            for col in range(width):
                total[col] /= count[col]


@pixel_kernel
def _guide_kernel(light, foreground, column_sum, out):
    """out (H, W): the luminance of the cleaned light (H, W, C) (the light itself for one
    channel); with ``column_sum`` the sum of it over the pixel, the one above and the one below,
    in that order (the reference's guide for the rows)."""
    height, width, channels = light.shape
    for row in numba.prange(height):
        for col in range(width):
            out[row, col] = _luminance_at(light, foreground, row, col, channels)
            if column_sum:
                if row > 0:
                    out[row, col] += _luminance_at(light, foreground, row - 1, col, channels)
                if row + 1 < height:
                    out[row, col] += _luminance_at(light, foreground, row + 1, col, channels)


@device
def _luminance_at(light, foreground, row, col, channels):
    """The luminance of the cleaned light at one pixel."""
    red = _clean(light[row, col, 0], foreground[row, col])
    if channels == 1:
        return red
    return luminance_value(red, _clean(light[row, col, 1], foreground[row, col]),
                           _clean(light[row, col, 2], foreground[row, col]))


def smooth_light(light, radius, *, foreground, depth, normal, identity=None, shadow_ratio=None,
                 block_rows=None, candidates=None):
    """As :func:`toon_core.styles.smoothing.smooth_light`: (H, W) or (H, W, C) light averaged over
    a (2r + 1)^2 box of connected pixels; float32, background 0 (``light`` itself when r <= 0).

    ``block_rows`` changes nothing here (the reference's cache blocking); ``candidates`` is not
    filled (left not done, so the lines search their candidates themselves).  The guides and
    the light are read as float32, in whatever layout they come (planar or interleaved: the
    kernels index any strides, no copies)."""
    if radius <= 0:
        return light
    pixels = np.asarray(light, dtype=np.float32)
    pixels = pixels[..., None] if pixels.ndim == 2 else pixels  # (H, W, C)
    height, width, channels = pixels.shape
    foreground = np.asarray(foreground, dtype=bool)
    out = np.zeros((channels, height, width), np.float32)  # background: 0
    window = _foreground_window(foreground)
    if window is not None:
        rows, cols = window
        _smooth_window(pixels[rows, cols], radius, foreground[rows, cols],
                       np.asarray(depth, dtype=np.float32)[rows, cols], np.asarray(normal, dtype=np.float32)[rows, cols],
                       None if identity is None else np.asarray(identity)[rows, cols], shadow_ratio,
                       out[:, rows, cols])
    if light.ndim == 2:
        return out[0]
    return np.moveaxis(out, 0, -1)  # (H, W, C), stored channel by channel as the reference's


MARGIN = 2
"""Background pixels kept around the foreground's bounding box: a link's depth test reads the
steps before and after it, so the links of the box's foreground read nothing outside it."""


def _foreground_window(foreground):
    """(rows, columns) slices of the foreground's bounding box and MARGIN pixels around it (within
    the image), or None without foreground: outside it the light is 0 and nothing links."""
    rows = np.flatnonzero(np.any(foreground, axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(np.any(foreground[rows[0]:rows[-1] + 1], axis=0))
    height, width = foreground.shape
    return (slice(max(rows[0] - MARGIN, 0), min(rows[-1] + 1 + MARGIN, height)),
            slice(max(cols[0] - MARGIN, 0), min(cols[-1] + 1 + MARGIN, width)))


def _smooth_window(pixels, radius, foreground, depth, normal, identity, shadow_ratio, out):
    """The smoothing of a window of the passes (pixels (h, w, C), guides (h, w)) into ``out``
    (C, h, w), a view of the result."""
    channels, height, width = out.shape
    if identity is None:  # without labels every pixel is one object
        identity = np.zeros((height, width), np.uint8)
    guide = None if shadow_ratio is None else np.empty((height, width), np.float32)
    stages = box_stages(radius)
    strides = np.array([stride for stride, _ in stages], np.int64)
    halves = np.array([half for _, half in stages], np.int64)

    inverse = np.empty((height, width), np.float32)
    _inverse_kernel(depth, inverse)
    linked = np.empty((height, width), bool)
    _row_link_kernel(foreground, inverse, normal, identity, linked)
    if guide is not None:  # the rows' guide: the light summed over 3 pixels down each column
        _guide_kernel(pixels, foreground, True, guide)
        _shadow_kernel(guide, np.float32(shadow_ratio), 0, 1, linked)
    along_rows = np.empty((channels, height, width), np.float32)
    _row_pass_kernel(pixels, foreground, linked, strides, halves, along_rows)

    _column_link_kernel(foreground, inverse, normal, identity, linked)
    if guide is not None:  # the columns' guide: the light the rows smoothed
        _guide_kernel(np.moveaxis(along_rows, 0, -1), foreground, False, guide)
        _shadow_kernel(guide, np.float32(shadow_ratio), 1, 0, linked)
    buffers = [along_rows, np.empty((channels, height, width), np.float32) if len(stages) > 1 else None]
    source = 0
    for number, (stride, half) in enumerate(stages):  # each stage into the other buffer, the last into out
        target = out if number == len(stages) - 1 else buffers[1 - source]
        _column_stage_kernel(buffers[source], linked, stride, half, target)
        source = 1 - source
