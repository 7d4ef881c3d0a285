"""Hatch's tone: the ink coverage a display intensity asks for, and its share per stroke direction.

The target ink coverage is ``MAX_INK * (1 - I / white_threshold)`` for a
display intensity I below the threshold, 0 at or above it.  Crossing strokes
cover ``1 - prod(1 - c_i)`` of the paper, so the coverage is split between
directions to make that union exact: direction 1 takes all of it down to the
first cross level, then widens more slowly while the next directions take the
rest (:func:`direction_coverages`; read per pixel from tables over the linear
light, :func:`coverage_tables`, within 3e-4).
All arrays float32; inputs are never modified.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..colour import srgb_decode, srgb_encode


MAX_INK = 0.8
"""Ink coverage the tone asks for at intensity 0 (paper shows between the strokes)."""


FIRST_SLOPES = (0.3, 0.15)
"""How fast direction 1 still widens per unit of darkness between the cross levels, and below the second."""


SECOND_SLOPE = 0.25
"""How fast direction 2 still widens per unit of darkness below the second cross level."""


def tone_darkness(intensity: np.ndarray, *, white_threshold: float = 0.8) -> np.ndarray:
    """The ink coverage a display intensity asks for: ``MAX_INK * (1 - I / t)`` below ``t``, else 0.

    Coverage under 1/512 (invisible in 8 bits) is 0.
    """
    if white_threshold <= 0:
        return np.zeros(np.shape(intensity), np.float32)
    darkness = np.asarray(np.multiply(np.asarray(intensity, np.float32), np.float32(1 / white_threshold)))
    np.subtract(np.float32(1), darkness, out=darkness)
    np.clip(darkness, np.float32(0), np.float32(1), out=darkness)
    darkness *= np.float32(MAX_INK)
    # less than an 8-bit step of ink (a rounding error away from the threshold) is none
    faint = darkness < np.float32(1 / 512)
    if faint.any():
        darkness[faint] = 0
    return darkness


def direction_coverages(
    darkness: np.ndarray,
    *,
    white_threshold: float = 0.8,
    cross_level_1: float = 0.55,
    cross_level_2: float = 0.3,
) -> list[np.ndarray | None]:
    """Coverage of each stroke direction so that together they cover ``darkness``.

    Returns three arrays like ``darkness`` (None for a direction no pixel needs):
    the union ``1 - prod(1 - c_i)`` equals ``darkness``; each c_i falls as the tone
    brightens; direction 2 is 0 at and above ``cross_level_1``, direction 3 at and
    above ``cross_level_2`` (display intensities).  Direction 1 takes all the
    darkness down to the first cross level and then grows more slowly
    (``FIRST_SLOPES``), direction 2 takes what is left until the second cross
    level and then grows at ``SECOND_SLOPE``, direction 3 takes the rest.
    """
    d1 = float(tone_darkness(np.float32(cross_level_1), white_threshold=white_threshold))
    d2 = max(float(tone_darkness(np.float32(cross_level_2), white_threshold=white_threshold)), d1)
    darkness = np.asarray(darkness, np.float32)
    first = np.minimum(darkness, np.float32(d1))
    middle = np.clip(darkness - np.float32(d1), np.float32(0), np.float32(d2 - d1))
    dark = np.maximum(darkness - np.float32(d2), np.float32(0))
    first += middle * np.float32(FIRST_SLOPES[0])
    first += dark * np.float32(FIRST_SLOPES[1])
    coverages: list[np.ndarray | None] = [first, None, None]
    if middle.any():
        # up to the second level: direction 2 makes the union exact
        reached = np.minimum(darkness, np.float32(d2))
        first_there = np.minimum(first, np.float32(d1 + FIRST_SLOPES[0] * (d2 - d1)))
        second = np.float32(1) - (np.float32(1) - reached) / (np.float32(1) - first_there)
        np.maximum(second, np.float32(0), out=second)
        second += dark * np.float32(SECOND_SLOPE)
        coverages[1] = second
        if dark.any():
            third = np.float32(1) - (np.float32(1) - darkness) / ((np.float32(1) - first) * (np.float32(1) - second))
            np.maximum(third, np.float32(0), out=third)
            third[dark <= 0] = 0
            coverages[2] = third
    return coverages


def sorted_direction_coverages(
    darkness: np.ndarray,
    runs: tuple[int, int],
    *,
    white_threshold: float = 0.8,
    cross_level_1: float = 0.55,
    cross_level_2: float = 0.3,
) -> list[np.ndarray | None]:
    """:func:`direction_coverages` of a 1-D ``darkness`` ordered darkest tones first.

    ``runs`` = (pixels below ``cross_level_2``, pixels below ``cross_level_1``): the
    leading runs that directions 3 and 2 cover.  Returns c1 (all pixels), c2 (its
    run) and c3 (its run), or None for an empty run; the same numbers as
    :func:`direction_coverages` at a fraction of the work.
    """
    third_run, second_run = runs
    d1 = float(tone_darkness(np.float32(cross_level_1), white_threshold=white_threshold))
    d2 = max(float(tone_darkness(np.float32(cross_level_2), white_threshold=white_threshold)), d1)
    a, b1 = (np.float32(v) for v in FIRST_SLOPES)
    first = np.array(darkness, np.float32)
    coverages: list[np.ndarray | None] = [first, None, None]
    if second_run == 0:
        return coverages
    one = np.float32(1)
    middle = slice(third_run, second_run)
    reached = darkness[middle]
    first[middle] = np.float32(d1) + a * (reached - np.float32(d1))
    second = np.empty(second_run, np.float32)
    np.divide(one - reached, one - first[middle], out=second[middle])
    np.subtract(one, second[middle], out=second[middle])
    if third_run:
        dark = darkness[:third_run] - np.float32(d2)
        first_there = d1 + FIRST_SLOPES[0] * (d2 - d1)
        second_there = 1 - (1 - d2) / (1 - first_there)
        first[:third_run] = np.float32(first_there) + b1 * dark
        second[:third_run] = np.float32(second_there) + np.float32(SECOND_SLOPE) * dark
        third = (one - first[:third_run]) * (one - second[:third_run])
        np.divide(one - darkness[:third_run], third, out=third)
        np.subtract(one, third, out=third)
        coverages[2] = np.maximum(third, np.float32(0), out=third)
    np.maximum(second, np.float32(0), out=second)
    coverages[1] = second
    return coverages


TONE_STEPS = 8192
"""Steps of the tabulated coverages (:func:`coverage_tables`)."""


@functools.lru_cache(maxsize=64)
def coverage_tables(white_threshold: float, cross_level_1: float, cross_level_2: float):
    """:func:`direction_coverages` of the display intensity, tabulated over the linear light.

    Returns (scale, (c1, c2, c3), (white, cross_1, cross_2)): the coverages at
    ``TONE_STEPS`` steps uniform in sqrt(linear light) up to the white threshold
    (dense where the sRGB curve is steep), a pixel of light L reading entry
    ``int(sqrt(L) x scale)``; and the three thresholds as linear light.  A step of
    the table moves the intensity by at most 1.4e-4, so every coverage read is within
    3e-4 of the formula's at the pixel's own intensity (a twelfth of an 8-bit step;
    only the cut of ink fainter than 1/512 to none may move by one step); and it is
    one table read per direction instead of the encode and the formula's dozen passes
    per pixel.
    """
    cross_1 = min(cross_level_1, white_threshold)
    cross_2 = min(cross_level_2, cross_1)
    white, first, second = (np.float32(srgb_decode(np.float32(t))) for t in (white_threshold, cross_1, cross_2))
    root = math.sqrt(float(white))
    steps = (np.arange(TONE_STEPS, dtype=np.float64) + 0.5) * (root / TONE_STEPS)
    darkness = tone_darkness(srgb_encode((steps * steps).astype(np.float32)), white_threshold=white_threshold)
    tables = tuple(np.zeros(TONE_STEPS, np.float32) if c is None else np.asarray(c, np.float32)
                   for c in direction_coverages(darkness, white_threshold=white_threshold,
                                                cross_level_1=cross_level_1, cross_level_2=cross_level_2))
    for table in tables:
        table.flags.writeable = False
    scale = np.float32(TONE_STEPS / root) if root > 0 else np.float32(0)
    return scale, tables, (white, first, second)


def _tabulated_coverages(light: np.ndarray, tables):
    """The coverages of 1-D pixels of linear ``light`` (below the white threshold), each direction on the
    pixels it covers: (c1, c2, c3, second, third) as :func:`coverage_tables` gives them.

    c1 on every pixel; ``second`` (bool, per pixel) those below the first cross level and c2 on
    them; ``third`` (bool, per pixel of ``second``) those below the second and c3 on them.  c2, c3,
    second, third are None when no pixel is that dark.
    """
    scale, (first, second_table, third_table), (white, cross_1, cross_2) = tables
    index = np.clip(light, np.float32(0), white)
    np.sqrt(index, out=index)
    index *= scale
    index = index.astype(np.intp)
    c1 = first.take(index, mode="clip")
    second = np.less(light, cross_1)
    if not second.any():
        return c1, None, None, None, None
    index = index[second]
    c2 = second_table.take(index, mode="clip")
    third = np.less(light[second], cross_2)
    if not third.any():
        return c1, c2, None, second, None
    return c1, c2, third_table.take(index[third], mode="clip"), second, third
