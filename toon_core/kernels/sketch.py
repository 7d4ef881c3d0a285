"""Compiled sketch: the pairs of 4-neighbours whose colours differ (reference: :mod:`toon_core.styles.sketch`).

Each kernel is a loop over the pixels of the image (``prange`` over rows) whose body
handles the pairs the pixel starts: with the pixel below (axis 0) and with the pixel to
its right (axis 1).  A pair whose colours are more than the threshold apart (Euclidean
distance in display-referred RGB) is marked on its darker pixel (the smaller R + G + B;
the first on ties).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import device, pixel_kernel
from .toon import hue_kept, painted_channel

ONE = np.float32(1)


@device
def change_marks(first_red, first_green, first_blue, second_red, second_green, second_blue, limit):
    """(mark first, mark second) of one pair of display colours: the darker pixel of a pair whose
    squared distance exceeds ``limit``."""
    red, green, blue = second_red - first_red, second_green - first_green, second_blue - first_blue
    change = red * red + green * green + blue * blue > limit
    first_darker = first_red + first_green + first_blue <= second_red + second_green + second_blue
    return change and first_darker, change and not first_darker


@pixel_kernel
def _colour_change_kernel(red, green, blue, limit, first_down, second_down, first_right, second_right):
    height, width = red.shape
    for row in numba.prange(height - 1):
        for col in range(width):
            first_down[row, col], second_down[row, col] = change_marks(
                red[row, col], green[row, col], blue[row, col],
                red[row + 1, col], green[row + 1, col], blue[row + 1, col], limit)
    for row in numba.prange(height):
        for col in range(width - 1):
            first_right[row, col], second_right[row, col] = change_marks(
                red[row, col], green[row, col], blue[row, col],
                red[row, col + 1], green[row, col + 1], blue[row, col + 1], limit)


def _pair_marks(height: int, width: int, fill=np.empty) -> list[np.ndarray]:
    """The four pair images (mark first, mark second along axis 0, then along axis 1), bool."""
    down, right = (max(height - 1, 0), width), (height, max(width - 1, 0))
    return [fill(shape, np.bool_) for shape in (down, down, right, right)]


def colour_change_pairs(rgb: np.ndarray, *, threshold: float = 0.15) -> dict:
    """As :func:`toon_core.styles.sketch.colour_change_pairs`: ``{axis: (mark_first, mark_second)}`` of
    the (H, W, 3) display colour ``rgb`` (any layout; planar is read without a copy)."""
    height, width = rgb.shape[:2]
    red, green, blue = (np.ascontiguousarray(rgb[..., c], dtype=np.float32) for c in range(3))
    marks = _pair_marks(height, width)
    _colour_change_kernel(red, green, blue, np.float32(threshold) ** 2, *marks)
    return {0: (marks[0], marks[1]), 1: (marks[2], marks[3])}


# --- the plain toon's changes, traced without painting it ------------------------------------------

@pixel_kernel
def _planes_within_unit(colour, red, green, blue, within):
    """The (H, W, 3) ``colour`` into three (H, W) planes, and within (H,) bool: whether every channel
    of each row lies in [0, 1] (False at a NaN)."""
    for row in numba.prange(colour.shape[0]):
        inside = True
        for col in range(colour.shape[1]):
            red[row, col], green[row, col], blue[row, col] = colour[row, col, 0], colour[row, col, 1], colour[row, col, 2]
        for col in range(colour.shape[1]):
            inside &= (red[row, col] >= 0) & (red[row, col] <= 1)
            inside &= (green[row, col] >= 0) & (green[row, col] <= 1)
            inside &= (blue[row, col] >= 0) & (blue[row, col] <= 1)
        within[row] = inside


@device
def may_change(first_band, second_band, first_drawn, second_drawn, first_red, first_green, first_blue,
               second_red, second_green, second_blue, tolerance):
    """Whether a pair's toon colours may differ by more than the threshold: the foreground differs, or
    both pixels are drawn and the bands differ or a channel of the surface by more than ``tolerance``
    (with ``tolerance`` 0: differs at all).  (Two background pixels are both white.)"""
    if tolerance > 0:
        surface_differs = ((abs(first_red - second_red) > tolerance) | (abs(first_green - second_green) > tolerance)
                           | (abs(first_blue - second_blue) > tolerance))
    else:
        surface_differs = (first_red != second_red) | (first_green != second_green) | (first_blue != second_blue)
    both_drawn = first_drawn & second_drawn
    return (first_drawn != second_drawn) | (both_drawn & ((first_band != second_band) | surface_differs))


@device
def toon_pixel(band, drawn, red, green, blue, band_levels):
    """The plain toon's display colour of one pixel: its band's colour, white off the foreground."""
    if not drawn:
        return ONE, ONE, ONE
    factor = hue_kept(band_levels[band], red, green, blue)
    return painted_channel(red, factor), painted_channel(green, factor), painted_channel(blue, factor)


@device
def traced_marks(first_band, second_band, first_drawn, second_drawn, first_red, first_green, first_blue,
                 second_red, second_green, second_blue, band_levels, limit):
    """(mark first, mark second) of one pair of pixels of the plain toon (a candidate pair)."""
    r1, g1, b1 = toon_pixel(first_band, first_drawn, first_red, first_green, first_blue, band_levels)
    r2, g2, b2 = toon_pixel(second_band, second_drawn, second_red, second_green, second_blue, band_levels)
    return change_marks(r1, g1, b1, r2, g2, b2, limit)


@pixel_kernel
def _traced_kernel(bands, drawn, red, green, blue, band_levels, tolerance, limit,
                   first_down, second_down, first_right, second_right, candidates_down, candidates_right):
    """The marks of every pair of pixels of (H, W) ``bands``, ``drawn`` and linear surface colour
    (``red``, ``green``, ``blue``); candidates_* (H,) int: how many pairs of each row may change.

    A row at a time: first which pairs may change (noted in the first marks), then the colours of
    those few pairs' pixels and their marks."""
    height, width = bands.shape
    for row in numba.prange(height - 1):
        below = row + 1
        for col in range(width):
            first_down[row, col] = may_change(
                bands[row, col], bands[below, col], drawn[row, col], drawn[below, col],
                red[row, col], green[row, col], blue[row, col],
                red[below, col], green[below, col], blue[below, col], tolerance)
            second_down[row, col] = False
        count = 0
        for col in range(width):
            if first_down[row, col]:
                count += 1
                first_down[row, col], second_down[row, col] = traced_marks(
                    bands[row, col], bands[below, col], drawn[row, col], drawn[below, col],
                    red[row, col], green[row, col], blue[row, col],
                    red[below, col], green[below, col], blue[below, col], band_levels, limit)
        candidates_down[row] = count
    for row in numba.prange(height):
        for col in range(width - 1):
            right = col + 1
            first_right[row, col] = may_change(
                bands[row, col], bands[row, right], drawn[row, col], drawn[row, right],
                red[row, col], green[row, col], blue[row, col],
                red[row, right], green[row, right], blue[row, right], tolerance)
            second_right[row, col] = False
        count = 0
        for col in range(width - 1):
            if first_right[row, col]:
                count += 1
                right = col + 1
                first_right[row, col], second_right[row, col] = traced_marks(
                    bands[row, col], bands[row, right], drawn[row, col], drawn[row, right],
                    red[row, col], green[row, col], blue[row, col],
                    red[row, right], green[row, right], blue[row, right], band_levels, limit)
        candidates_right[row] = count


def traced_pairs(bands: np.ndarray, drawn: np.ndarray, surface: np.ndarray, *, layers: int,
                 threshold: float) -> dict | None:
    """As :func:`toon_core.styles.sketch.traced_pairs`: the plain toon's changes from its (H, W) bands,
    foreground and (H, W, 3) linear surface colour, or None where too many pairs may change."""
    from ..colour import srgb_decode
    from ..styles import sketch as reference
    from ..styles.toon import band_levels

    bands = np.ascontiguousarray(bands)
    if bands.size and (int(bands.min()) < 0 or int(bands.max()) >= layers):
        return reference.traced_pairs.reference(bands, drawn, surface, layers=layers, threshold=threshold)
    height, width = bands.shape
    red, green, blue = (np.empty((height, width), np.float32) for _ in range(3))
    within_rows = np.empty(height, np.bool_)
    _planes_within_unit(np.asarray(surface, dtype=np.float32), red, green, blue, within_rows)
    within = bool(within_rows.all())
    tolerance = np.float32(srgb_decode(np.float32(max(threshold - 1e-4, 0.0) / math.sqrt(3))) if within else 0)
    marks = _pair_marks(height, width)
    candidates_down, candidates_right = np.empty(max(height - 1, 0), np.int64), np.empty(height, np.int64)
    _traced_kernel(bands, np.ascontiguousarray(drawn, dtype=np.bool_), red, green, blue,
                   band_levels(layers).astype(np.float32), tolerance, np.float32(threshold) ** 2,
                   *marks, candidates_down, candidates_right)
    # the reference gives up when either axis has too many candidates (over its flat pairs: H W - step)
    if candidates_down.sum() > reference.CANDIDATE_SHARE * (height * width - width) or \
            candidates_right.sum() > reference.CANDIDATE_SHARE * (height * width - 1):
        return None
    return {0: (marks[0], marks[1]), 1: (marks[2], marks[3])}
