"""Compiled pen and ink (reference: :mod:`toon_core.styles.pen`).

Each kernel is a loop over the pixels of the image (``prange`` over rows), whose body
reads the pixel's 4-neighbours and writes the pixel, or the pairs it starts (the pair
with the pixel below, along axis 0, and with the pixel to its right, along axis 1).
Levels are in bands (``curve(1 - intensity) * layers``); every value is float32 and
every result equals the reference's exactly.
"""

from __future__ import annotations

import numba
import numpy as np

from . import device, pixel_kernel
from ..styles import pen as reference

ZERO = np.float32(0)
HALF = np.float32(0.5)
ONE = np.float32(1)
TWO = np.float32(2)
MINUS_TWO = np.float32(-2)
TINY_SLOPE = np.float32(1e-30)
JUMP_LEVELS = np.float32(reference.JUMP_LEVELS)
HALF_LIT_BAND_INK = np.float32(reference.LIT_BAND_INK / 2)
OUTSIDE = reference._OUTSIDE


# --- the level --------------------------------------------------------------------------------

@device
def level_of(intensity, square, layers):
    """One pixel's hatching level (bands): curve(1 - intensity) * layers."""
    darkness = ONE - intensity
    if square:
        darkness = darkness * darkness
    return darkness * layers


@pixel_kernel
def _drawable_level_kernel(intensity, drawable, square, layers, level):
    for row in numba.prange(intensity.shape[0]):
        for col in range(intensity.shape[1]):
            if drawable[row, col]:
                level[row, col] = level_of(intensity[row, col], square, layers)
            else:
                level[row, col] = OUTSIDE


def drawable_level(intensity: np.ndarray, drawable: np.ndarray, *, layers: int = 50,
                   curve: str = "square") -> np.ndarray:
    """As :func:`toon_core.styles.pen.drawable_level`: (H, W) float32 level, far beyond any band
    outside ``drawable`` (H, W bool)."""
    intensity = np.ascontiguousarray(intensity, dtype=np.float32)
    level = np.empty(intensity.shape, np.float32)
    _drawable_level_kernel(intensity, np.ascontiguousarray(drawable, dtype=np.bool_), curve == "square",
                           np.float32(layers), level)
    return level


# --- steps and jumps between 4-neighbours --------------------------------------------------------

@device
def jump_marks(jumped, first_drawable, second_drawable, first_level, second_level, first_intensity,
               second_intensity, white):
    """(mark first, mark second) of one pair of pixels: a jump inside the drawable area is marked on
    its darker pixel (the level rises as the shade darkens) unless that one is white."""
    inked = jumped & first_drawable & second_drawable
    first_darker = first_level >= second_level
    return (inked & first_darker & (first_intensity < white),
            inked & (not first_darker) & (second_intensity < white))


@pixel_kernel
def _jumps_kernel(level, has_breaks, break_down, break_right, step_down, step_right, jump_down, jump_right,
                  marking, intensity, drawable, white, first_down, second_down, first_right, second_right):
    """The steps and jumps of every pair; with ``marking``, the jumps' marks too (:func:`jump_marks`)."""
    height, width = level.shape
    for row in numba.prange(height - 1):  # the pairs of each pixel with the one below
        for col in range(width):
            step = level[row + 1, col] - level[row, col]
            step_down[row, col] = step
            jump_down[row, col] = abs(step) > JUMP_LEVELS
        if has_breaks:
            for col in range(width):
                jump_down[row, col] |= break_down[row, col]
        if marking:
            for col in range(width):
                first_down[row, col], second_down[row, col] = jump_marks(
                    jump_down[row, col], drawable[row, col], drawable[row + 1, col], level[row, col],
                    level[row + 1, col], intensity[row, col], intensity[row + 1, col], white)
    for row in numba.prange(height):  # the pairs of each pixel with the one to its right
        for col in range(width - 1):
            step = level[row, col + 1] - level[row, col]
            step_right[row, col] = step
            jump_right[row, col] = abs(step) > JUMP_LEVELS
        if has_breaks:
            for col in range(width - 1):
                jump_right[row, col] |= break_right[row, col]
        if marking:
            for col in range(width - 1):
                first_right[row, col], second_right[row, col] = jump_marks(
                    jump_right[row, col], drawable[row, col], drawable[row, col + 1], level[row, col],
                    level[row, col + 1], intensity[row, col], intensity[row, col + 1], white)


def _jumps(level, breaks, intensity=None, drawable=None, white_threshold=0.8):
    """The steps, the jumps and (given the intensity and drawable) the jumps' marks."""
    level = np.ascontiguousarray(level, dtype=np.float32)
    height, width = level.shape
    down_shape, right_shape = (max(height - 1, 0), width), (height, max(width - 1, 0))
    step_down, step_right = np.empty(down_shape, np.float32), np.empty(right_shape, np.float32)
    jump_down, jump_right = np.empty(down_shape, np.bool_), np.empty(right_shape, np.bool_)
    nothing = np.zeros((0, 0), np.bool_)
    if breaks is None:
        break_down = break_right = nothing
    else:
        break_down = np.ascontiguousarray(breaks[0], dtype=np.bool_)
        break_right = np.ascontiguousarray(breaks[1], dtype=np.bool_)
    marking = intensity is not None
    if marking:
        intensity = np.ascontiguousarray(intensity, dtype=np.float32)
        drawable = np.ascontiguousarray(drawable, dtype=np.bool_)
        marks = [np.empty(shape, np.bool_) for shape in (down_shape, down_shape, right_shape, right_shape)]
    else:
        intensity, drawable, marks = np.zeros((0, 0), np.float32), nothing, [nothing] * 4
    _jumps_kernel(level, breaks is not None, break_down, break_right, step_down, step_right, jump_down, jump_right,
                  marking, intensity, drawable, np.float32(white_threshold), *marks)
    steps, jumped = {0: step_down, 1: step_right}, {0: jump_down, 1: jump_right}
    return steps, jumped, ({0: (marks[0], marks[1]), 1: (marks[2], marks[3])} if marking else None)


def jumps(level: np.ndarray, breaks: dict | None = None) -> tuple[dict, dict]:
    """As :func:`toon_core.styles.pen.jumps`: ``({axis: step}, {axis: jumped})`` pair images of the
    (H, W) float32 level (bands), ``breaks`` optional ``{axis: bool pair image}``."""
    return _jumps(level, breaks)[:2]


def jumps_and_marks(intensity: np.ndarray, drawable: np.ndarray, level: np.ndarray, breaks: dict | None = None, *,
                    white_threshold: float = 0.8) -> tuple[dict, dict, dict]:
    """As :func:`toon_core.styles.pen.jumps_and_marks`: ``(steps, jumped, marks)`` in one pass."""
    return _jumps(level, breaks, intensity, drawable, white_threshold)


# --- the contours' coverage ------------------------------------------------------------------------

@device
def slope_between(step_before, jumped_before, has_before, step_after, jumped_after, has_after):
    """d level / d axis at a pixel from the pairs before and after it (``has_*``: the pair exists):
    central differences, one-sided beside a jump (or at the border), 0 between two jumps."""
    if (has_before and jumped_before) or (has_after and jumped_after):
        total = ZERO
        if has_before and not jumped_before:
            total = total + step_before
        if has_after and not jumped_after:
            total = total + step_after
        return total
    if has_before and has_after:
        return (step_before + step_after) * HALF
    if has_before:
        return step_before
    if has_after:
        return step_after
    return ZERO  # a single row or column: no slope along it


@device
def maximum(a, b):
    """np.maximum of two values (NaN if either is)."""
    if a != a or b != b:
        return a + b
    return a if a >= b else b


@device
def minimum(a, b):
    """np.minimum of two values (NaN if either is)."""
    if a != a or b != b:
        return a + b
    return a if a <= b else b


@device
def ink_before(v, length, second):
    """The ink in [0, v) (bands) of stretches [0, length) and [second, second + length) every 2 bands."""
    periods = np.floor(v * HALF)
    rest = periods * MINUS_TWO + v  # v mod 2
    ink = periods * length
    ink = ink + ink  # two stretches a period
    ink = ink + minimum(rest, length)
    rest = minimum(maximum(rest - second, ZERO), length)
    return ink + rest


@device
def footprint_ink(level, slope, half_width, first_line, first_line_odd):
    """The coverage of a pixel of level ``level`` (bands) and slope ``slope`` (bands per pixel) by
    lines ``2 * half_width`` pixels wide along the whole levels from ``first_line`` on."""
    reach = slope * half_width  # a: the line's half width in bands
    lit_reach = minimum(reach, HALF_LIT_BAND_INK)  # o: its side in the lit band
    reach = minimum(reach, HALF)
    length = reach + lit_reach  # each stretch of ink
    second = (reach - lit_reach) + ONE
    first = -(((reach if first_line_odd else lit_reach) - reach) - (first_line - ONE))
    bottom = (reach - ONE) + level
    half = slope * HALF
    top = maximum(bottom + half, first)
    bottom = maximum(bottom - half, first)
    cover = ink_before(top, length, second) - ink_before(bottom, length, second)
    cover = cover / maximum(slope, TINY_SLOPE)
    return maximum(minimum(cover, ONE), ZERO)


@pixel_kernel
def _contour_coverage_kernel(level, step_down, step_right, jump_down, jump_right, blank,
                             half_width, reach_factor, first_line, first_line_odd, cover):
    height, width = level.shape
    for row in numba.prange(height):
        has_above, has_below = row > 0, row + 1 < height
        for col in range(width):
            cover[row, col] = ZERO
            if blank[row, col]:
                continue
            has_left, has_right = col > 0, col + 1 < width
            down = slope_between(step_down[row - 1, col] if has_above else ZERO,
                                 jump_down[row - 1, col] if has_above else False, has_above,
                                 step_down[row, col] if has_below else ZERO,
                                 jump_down[row, col] if has_below else False, has_below)
            right = slope_between(step_right[row, col - 1] if has_left else ZERO,
                                  jump_right[row, col - 1] if has_left else False, has_left,
                                  step_right[row, col] if has_right else ZERO,
                                  jump_right[row, col] if has_right else False, has_right)
            slope_squared = down * down + right * right
            here = level[row, col]
            off_line = np.rint(here) - here
            if off_line * off_line < slope_squared * reach_factor:  # within reach of a line
                cover[row, col] = footprint_ink(here, np.sqrt(slope_squared), half_width, first_line,
                                                first_line_odd)


def _contour_coverage(level, steps, jumped, width, blank, first_line):
    """As :func:`toon_core.styles.pen._contour_coverage`: (H, W) float32 coverage of the contour
    lines ``width`` pixels wide, from the level (bands), its steps and jumps (pair images) and
    ``blank`` (H, W bool, no ink)."""
    level = np.ascontiguousarray(level, dtype=np.float32)
    cover = np.empty(level.shape, np.float32)
    first_line = np.float32(first_line)
    _contour_coverage_kernel(level, np.ascontiguousarray(steps[0], dtype=np.float32),
                             np.ascontiguousarray(steps[1], dtype=np.float32),
                             np.ascontiguousarray(jumped[0], dtype=np.bool_),
                             np.ascontiguousarray(jumped[1], dtype=np.bool_),
                             np.ascontiguousarray(blank, dtype=np.bool_),
                             np.float32(width / 2), np.float32(((width + 1) / 2) ** 2), first_line,
                             int(first_line) % 2 == 1, cover)
    return cover


# --- the original's whole-pixel lines -------------------------------------------------------------

@device
def odd_band(level):
    """Whether the band floor(level) is odd (NaN counts as even, as in the reference's int32 bands;
    so do levels beyond 2**24, whose floats are all even)."""
    band = np.floor(level)
    half = band * HALF
    return half == half and np.floor(half) != half


@pixel_kernel
def _pen_values_kernel(intensity, drawable, square, layers, white, value, blank):
    for row in numba.prange(intensity.shape[0]):
        for col in range(intensity.shape[1]):
            here = intensity[row, col]
            nothing = (not drawable[row, col]) | (here >= white)
            blank[row, col] = nothing
            lit = odd_band(level_of(here, square, layers)) & (not nothing)
            value[row, col] = here if lit else ZERO


@device
def break_marks(first_value, second_value, first_blank, second_blank, factor):
    """(mark first, mark second) of one pair: a pixel is ink where its neighbour's value exceeds its
    own by more than ``factor`` times, unless it is blank."""
    return ((second_value > first_value * factor) & (not first_blank),
            (first_value > second_value * factor) & (not second_blank))


@pixel_kernel
def _pen_ink_pairs_kernel(value, blank, factor, first_down, second_down, first_right, second_right):
    height, width = value.shape
    for row in numba.prange(height - 1):
        for col in range(width):
            first_down[row, col], second_down[row, col] = break_marks(
                value[row, col], value[row + 1, col], blank[row, col], blank[row + 1, col], factor)
    for row in numba.prange(height):
        for col in range(width - 1):
            first_right[row, col], second_right[row, col] = break_marks(
                value[row, col], value[row, col + 1], blank[row, col], blank[row, col + 1], factor)


def pen_ink_pairs(intensity: np.ndarray, drawable: np.ndarray, *, layers: int = 50, white_threshold: float = 0.8,
                  break_threshold: float = 0.5, curve: str = "square") -> dict:
    """As :func:`toon_core.styles.pen.pen_ink_pairs`: the original's hatching lines as marked pairs
    ``{axis: (mark_first, mark_second)}`` of the (H, W) intensity inside ``drawable``."""
    intensity = np.ascontiguousarray(intensity, dtype=np.float32)
    height, width = intensity.shape
    down_shape, right_shape = (max(height - 1, 0), width), (height, max(width - 1, 0))
    marks = [np.empty(shape, np.bool_) for shape in (down_shape, down_shape, right_shape, right_shape)]
    value, blank = np.empty(intensity.shape, np.float32), np.empty(intensity.shape, np.bool_)
    _pen_values_kernel(intensity, np.ascontiguousarray(drawable, dtype=np.bool_), curve == "square",
                       np.float32(layers), np.float32(white_threshold), value, blank)
    _pen_ink_pairs_kernel(value, blank, np.float32(1.0 + break_threshold), *marks)
    return {0: (marks[0], marks[1]), 1: (marks[2], marks[3])}
