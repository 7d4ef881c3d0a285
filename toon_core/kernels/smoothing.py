"""Compiled edge-aware light smoothing (reference: :mod:`toon_core.styles.smoothing`).

Two kinds of kernel, as the reference's two steps:

- a *link* pass: per pixel, whether it lies on the same smooth surface as its neighbour to
  the right (or below): both foreground, same object, normals turning by less than a crease,
  no discontinuity in inverse depth (the step is compared with the steps on either side), and
  optionally no sharp shadow edge;
- *box* passes: per pixel, the mean of the light over the pixels it reaches through unbroken
  links within a half width, at a stride.  A box of 2r + 1 is made, as in the reference, of
  3-tap boxes at strides 1, 3, 9, ... (:func:`~toon_core.styles.smoothing.box_stages`), each
  stage averaging the previous stage's result, rows first, then columns.

Sums are taken in the reference's order (centre, then right and left at offset 1, at 2, ...),
so the results agree exactly.  Nothing reads across an image border or a row's end.
"""

from __future__ import annotations

import math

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
    """np.maximum of two float32: NaN when either is NaN."""
    if math.isnan(a) or math.isnan(b):
        return np.float32(np.nan)
    return a if a >= b else b


@device
def _minimum(a, b):
    """np.minimum of two float32: NaN when either is NaN."""
    if math.isnan(a) or math.isnan(b):
        return np.float32(np.nan)
    return a if a <= b else b


@device
def _inverse_step(depth, row, col, down, across):
    """|1/depth| step between pixel (row, col) and the next one along (down, across)."""
    near = np.float32(1) / depth[row, col]
    far = np.float32(1) / depth[row + down, col + across]
    return abs(far - near)


@device
def _same_surface(foreground, depth, normal, identity, has_identity, row, col, down, across, has_sides):
    """Whether pixel (row, col) and the next one along (down, across) lie on one smooth surface.

    The next pixel must be inside the image; ``has_sides``: the pixels before (row, col) and
    after the next one are inside too, so the steps in inverse depth on either side are known."""
    row2, col2 = row + down, col + across
    if not (foreground[row, col] and foreground[row2, col2]):
        return False
    if has_identity and not (identity[row, col] == identity[row2, col2]):
        return False
    crease = normal[row, col, 0] * normal[row2, col2, 0]
    crease += normal[row, col, 1] * normal[row2, col2, 1]
    crease += normal[row, col, 2] * normal[row2, col2, 2]
    if not crease >= CREASE_COSINE:  # also NaN
        return False
    # a discontinuity: the step in inverse depth exceeds DEPTH_STEP of the inverse depth and
    # DEPTH_STEP_RATIO times the smaller of the steps before and after (a plane has them equal)
    step = _inverse_step(depth, row, col, down, across)
    limit = _maximum((np.float32(1) / depth[row, col]) * DEPTH_STEP,
                     (np.float32(1) / depth[row2, col2]) * DEPTH_STEP)
    if has_sides:
        before = _inverse_step(depth, row - down, col - across, down, across)
        after = _inverse_step(depth, row2, col2, down, across)
        limit = _maximum(limit, _minimum(before, after) * DEPTH_STEP_RATIO)
    return step <= limit


@device
def _lit_alike(guide, row, col, down, across, shadow_ratio):
    """No sharp shadow edge between (row, col) and the next pixel: the guide's sums over the two
    pixels on each side of the link differ by at most ``shadow_ratio`` (sides inside the image)."""
    before = guide[row - down, col - across] + guide[row, col]
    after = guide[row + down, col + across] + guide[row + 2 * down, col + 2 * across]
    return _maximum(before, after) <= _minimum(before, after) * shadow_ratio


@pixel_kernel
def _link_kernel(foreground, depth, normal, identity, has_identity, guide, has_guide, shadow_ratio,
                 down, across, linked):
    """linked[row, col]: pixel (row, col) links to (row + down, col + across); False at the border.

    foreground (H, W) bool; depth (H, W) float32 planar depth; normal (H, W, 3) float32 unit
    normals; identity (H, W) labels (read when ``has_identity``); guide (H, W) float32 light
    luminance (read when ``has_guide``); (down, across) = (0, 1) along rows or (1, 0) down columns."""
    height, width = foreground.shape
    for row in numba.prange(height):
        for col in range(width):
            inside = row + down < height and col + across < width
            has_sides = (row - down >= 0 and col - across >= 0
                         and row + 2 * down < height and col + 2 * across < width)
            link = inside and _same_surface(foreground, depth, normal, identity, has_identity,
                                            row, col, down, across, has_sides)
            if link and has_guide and has_sides:
                link = _lit_alike(guide, row, col, down, across, shadow_ratio)
            linked[row, col] = link


@device
def _reach(linked, row, col, down, across, sign, stride, half):
    """How many strides (up to ``half``) pixel (row, col) reaches along sign x (down, across)
    through unbroken links (linked[p] joins p and the next pixel along (down, across))."""
    height, width = linked.shape
    for k in range(half):
        for j in range(stride):
            offset = k * stride + j
            if sign > 0:  # the link from the pixel at offset to the next one
                link_row, link_col = row + offset * down, col + offset * across
            else:  # the link into the pixel at -offset from the one before it
                link_row, link_col = row - (offset + 1) * down, col - (offset + 1) * across
            if link_row < 0 or link_col < 0 or link_row >= height or link_col >= width:
                return k
            if not linked[link_row, link_col]:
                return k
    return half


@pixel_kernel
def _box_kernel(values, linked, down, across, stride, half, out):
    """out[c, row, col]: the mean of values[c] over the pixels (row, col) reaches through unbroken
    links at offsets -half..half strides along (down, across); values, out (C, H, W) float32."""
    channels, height, width = values.shape
    for row in numba.prange(height):
        for col in range(width):
            right = _reach(linked, row, col, down, across, 1, stride, half)
            left = _reach(linked, row, col, down, across, -1, stride, half)
            count = np.float32(1 + right + left)
            for c in range(channels):
                total = values[c, row, col]
                for k in range(1, half + 1):  # the reference's order: +k then -k
                    if k <= right:
                        total += values[c, row + k * stride * down, col + k * stride * across]
                    if k <= left:
                        total += values[c, row - k * stride * down, col - k * stride * across]
                out[c, row, col] = total / count


@pixel_kernel
def _clean_kernel(light, foreground, out):
    """out[c]: light[c] with NaN and negatives as 0, inf clipped to LIGHT_CEILING, background 0."""
    channels, height, width = light.shape
    for row in numba.prange(height):
        for col in range(width):
            for c in range(channels):
                value = light[c, row, col]
                if not value > ZERO:  # negative or NaN
                    value = ZERO
                if value > LIGHT_CEILING:
                    value = LIGHT_CEILING
                out[c, row, col] = value if foreground[row, col] else ZERO


@pixel_kernel
def _guide_kernel(values, column_sum, out):
    """out: the luminance of values (C, H, W) (the value itself for one channel); with
    ``column_sum`` the sum of it over the pixel, the one above and the one below, in that order."""
    channels, height, width = values.shape
    for row in numba.prange(height):
        for col in range(width):
            out[row, col] = _luminance_at(values, row, col, channels)
            if column_sum:
                if row > 0:
                    out[row, col] += _luminance_at(values, row - 1, col, channels)
                if row + 1 < height:
                    out[row, col] += _luminance_at(values, row + 1, col, channels)


@device
def _luminance_at(values, row, col, channels):
    if channels == 1:
        return values[0, row, col]
    return luminance_value(values[0, row, col], values[1, row, col], values[2, row, col])


def smooth_light(light, radius, *, foreground, depth, normal, identity=None, shadow_ratio=None,
                 block_rows=None, candidates=None):
    """As :func:`toon_core.styles.smoothing.smooth_light`: (H, W) or (H, W, C) light averaged over
    a (2r + 1)^2 box of connected pixels; float32, background 0 (``light`` itself when r <= 0).

    ``block_rows`` changes nothing here (the reference's cache blocking); ``candidates`` is not
    filled (left not done, so the lines search their candidates themselves).  The guides and
    the light are read as float32."""
    if radius <= 0:
        return light
    planes = light[None] if light.ndim == 2 else np.moveaxis(light, -1, 0)  # (C, H, W): a view when planar
    planes = np.ascontiguousarray(planes, dtype=np.float32)
    channels, height, width = planes.shape
    foreground = np.ascontiguousarray(foreground, dtype=bool)
    depth = np.ascontiguousarray(depth, dtype=np.float32)
    normal = np.ascontiguousarray(normal, dtype=np.float32)
    has_identity = identity is not None
    identity = np.ascontiguousarray(identity) if has_identity else np.zeros((1, 1), np.int32)
    has_guide = shadow_ratio is not None
    ratio = np.float32(shadow_ratio if has_guide else 1)
    guide = np.zeros((height, width) if has_guide else (1, 1), np.float32)

    current = np.empty(planes.shape, np.float32)
    spare = np.empty(planes.shape, np.float32)
    _clean_kernel(planes, foreground, current)
    linked = np.empty((height, width), bool)
    stages = box_stages(radius)
    for down, across in ((0, 1), (1, 0)):  # rows, then columns (guided by the rows' result)
        if has_guide:
            _guide_kernel(current, across == 1, guide)
        _link_kernel(foreground, depth, normal, identity, has_identity, guide, has_guide, ratio,
                     down, across, linked)
        for stride, half in stages:
            _box_kernel(current, linked, down, across, stride, half, spare)
            current, spare = spare, current
    if light.ndim == 2:
        return current[0]
    return np.moveaxis(current, 0, -1)  # (H, W, C), stored channel by channel as the reference's
