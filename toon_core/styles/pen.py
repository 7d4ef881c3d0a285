"""Pen and ink: hatching lines along the iso-intensity contours.

Rules of pen illustration: lines of one width; darker areas get more, closer
lines instead of solid black; lines follow the surface (they are contours of the
shading); they break in highlights; near-white areas stay blank.

The original draws each band edge on one pixel of every pair of 4-neighbours
whose bands step (:func:`pen_ink_pairs`).  Anti-aliased, the lines lie where
the shading actually crosses each band edge, between the pixels
(:func:`hatching_coverage`: a pixel's ink is the share of its footprint within
half a line width of an iso-contour, from the distance ``|level - n| / |grad
level|``), so lines keep their place and width at any slope, and lines closer
than a pixel shade it in proportion instead of aliasing (but the lit bands keep
paper: :data:`LIT_BAND_INK`).  Where the shading jumps (an occlusion, a crease,
a shadow's edge: neighbours more than :data:`JUMP_LEVELS` bands apart, or
across an outer line) there is no contour to follow: the band edges the jump
crosses are drawn as one line along it, on its darker side (:func:`jump_pairs`),
anti-aliased along the edge.  (The original marks such a pair only when the
parity of both bands and its break rule say so, which along a crease whose
bands vary gives a dotted line; ``antialias=False`` keeps that.)
"""

from __future__ import annotations

import numpy as np

from ..backends import compiled_as
from . import neighbours as nb


def hatching_level(intensity: np.ndarray, *, layers: int = 50, curve: str = "square") -> np.ndarray:
    """(H, W) float32 level = curve(1 - I) * layers: band k is k <= level < k + 1, so the band
    edges are where the level crosses a whole number; ``square`` makes darker bands narrower."""
    darkness = np.float32(1.0) - intensity
    if curve == "square":
        darkness *= darkness
    darkness *= np.float32(layers)
    return darkness


def hatching_bands(intensity: np.ndarray, *, layers: int = 50, curve: str = "square") -> np.ndarray:
    """(H, W) int band = floor(curve(1 - I) * layers): ``square`` makes darker bands narrower."""
    return np.floor(hatching_level(intensity, layers=layers, curve=curve)).astype(np.int32)


def pen_ink(intensity: np.ndarray, drawable: np.ndarray, **options) -> np.ndarray:
    """(H, W) bool: the hatching lines, the pixels :func:`pen_ink_pairs` marks (same options)."""
    return nb.mark_pairs(intensity.shape, pen_ink_pairs(intensity, drawable, **options))


@compiled_as("pen.pen_ink_pairs")
def pen_ink_pairs(
    intensity: np.ndarray,
    drawable: np.ndarray,
    *,
    layers: int = 50,
    white_threshold: float = 0.8,
    break_threshold: float = 0.5,
    curve: str = "square",
) -> dict:
    """The hatching lines as marked pairs of 4-neighbours: ``{axis: (mark_first, mark_second)}``.

    Parameters
    ----------
    intensity : (H, W) display intensity in [0, 1].
    drawable : (H, W) bool, where lines may go (the foreground).
    layers : bands over the intensity range; black and lit bands alternate.
    white_threshold : at or above this intensity nothing is drawn.
    break_threshold : a pixel is ink where a 4-neighbour's value exceeds its own
        by more than this fraction of its own value.

    value = (band mod 2) * I, and 0 wherever nothing is drawn.
    """
    blank = ~drawable | (intensity >= white_threshold)
    odd = (hatching_bands(intensity, layers=layers, curve=curve) & 1).astype(bool)
    value = np.where(odd & ~blank, intensity, np.float32(0))
    factor = np.float32(1.0 + break_threshold)
    pairs = {}
    for axis in nb.AXES:
        a, b = nb.first(value, axis), nb.second(value, axis)
        pairs[axis] = (
            (b > a * factor) & ~nb.first(blank, axis),
            (a > b * factor) & ~nb.second(blank, axis),
        )
    return pairs


JUMP_LEVELS = 2.0
"""4-neighbours whose levels differ by more than this many bands are across a discontinuity of the
shading (an occlusion, a crease, a shadow's edge), not on one smooth slope of it."""

LIT_BAND_INK = 0.5
"""At most this share of a lit (odd) band is ink: where lines come closer than two widths, they thin
inside the lit bands, which keep paper between the dark ones (the original's black and lit bands
alternate: it inks the dark band's pixel of every band edge), instead of merging into solid black."""

_OUTSIDE = np.float32(1e6)
"""The level given to pixels outside the drawable area: every pair reaching out of it is a jump."""


def hatching_coverage(
    intensity: np.ndarray,
    drawable: np.ndarray,
    *,
    width: float = 1.0,
    layers: int = 50,
    white_threshold: float = 0.8,
    curve: str = "square",
    breaks: dict | None = None,
) -> np.ndarray:
    """(H, W) float32 coverage in [0, 1] of the hatching lines of the smooth shading: lines
    ``width`` pixels wide centred on the iso-contours ``level = n`` (every whole ``n``),
    box-filtered over each pixel.

    Parameters
    ----------
    intensity, drawable, layers, white_threshold, curve : as :func:`pen_ink_pairs`.
    width : line width in pixels.
    breaks : optional ``{axis: pair image}`` (bool) of pairs the shading's slope is not taken
        across (e.g. the outer lines' pairs); nor is it across pairs more than
        :data:`JUMP_LEVELS` bands apart or reaching out of ``drawable`` (:func:`jumps`).

    With ``g = |grad level|`` (bands per pixel: central differences, one-sided beside a jump,
    0 between two), a pixel's footprint spans ``level +- g / 2`` along the slope, and its ink is
    the length of that span lying within ``g * width / 2`` of a whole number, over ``g``.  One
    line gives ``clip((width + 1) / 2 - d, 0, 1)``, ``d = |level - n| / g`` its distance in
    pixels (as the anti-aliased outer lines); lines add up, ``g * width`` of ink on average
    while they are at least two widths apart.  Closer, a line keeps its half in the dark band
    (even: the one the original inks, up to the whole band) but thins in the lit band (odd) to
    leave it at least ``1 - LIT_BAND_INK`` paper: at most 75 % ink however close.  Lines start
    at :func:`first_line`; blank pixels (not drawable, or at or above ``white_threshold``) get
    none.  The band edges across the jumps are :func:`jump_pairs`'.
    """
    level = drawable_level(intensity, drawable, layers=layers, curve=curve)
    steps, jumped = jumps(level, breaks)
    blank = (intensity >= np.float32(white_threshold)) | ~drawable
    return _contour_coverage(level, steps, jumped, width, blank,
                             first_line(white_threshold, layers=layers, curve=curve))


def first_line(white_threshold: float, *, layers: int = 50, curve: str = "square") -> np.float32:
    """The first band edge the original draws (a whole level): below it, an edge's lighter band is
    blank (intensity at or above ``white_threshold``), so no line lies along the blank area's border.

    An edge is drawn when its lighter band reaches above the white level (by more than a
    thousandth of a band: at the default 0.8 and 50 layers the white level is 2 up to rounding,
    and the first line is 3)."""
    white = hatching_level(np.full(1, white_threshold, np.float32), layers=layers, curve=curve)[0]
    return np.floor(white + np.float32(1e-3)) + np.float32(1)


@compiled_as("pen.drawable_level")
def drawable_level(intensity: np.ndarray, drawable: np.ndarray, *, layers: int = 50,
                   curve: str = "square") -> np.ndarray:
    """(H, W) float32 :func:`hatching_level`, and a level far beyond any band outside ``drawable``
    (so that every pair reaching out of it is a jump)."""
    level = hatching_level(intensity, layers=layers, curve=curve)
    np.copyto(level, _OUTSIDE, where=~drawable)
    return level


@compiled_as("pen.jumps")
def jumps(level: np.ndarray, breaks: dict | None = None) -> tuple[dict, dict]:
    """``({axis: steps}, {axis: jumped})``: the level's step across each pair of 4-neighbours
    (second minus first, float32 pair images), and the pairs across a discontinuity (bool): more
    than :data:`JUMP_LEVELS` bands apart, or in ``breaks``."""
    steps, jumped = {}, {}
    for axis in nb.AXES:
        step = np.diff(level, axis=axis)
        jump = np.abs(step) > np.float32(JUMP_LEVELS)
        if breaks is not None:
            jump |= breaks[axis]
        steps[axis], jumped[axis] = step, jump
    return steps, jumped


@compiled_as("pen._contour_coverage")
def _contour_coverage(level, steps, jumped, width, blank, first_line):
    """:func:`hatching_coverage` from the level, its steps and jumps (pair images over the same rows).

    Lines are sparse: the coverage is computed only where a line can reach, pixels within
    ``g * (width + 1) / 2`` bands of a whole level (a tenth of them, or less, on the sample scenes)."""
    g = _slope(level.shape, steps[0], jumped[0], 0)
    g *= g
    across = _slope(level.shape, steps[1], jumped[1], 1)
    across *= across
    g += across  # |grad level| squared
    near = np.round(level)
    near -= level
    near *= near
    reach = across  # (reused)
    np.multiply(g, np.float32(((width + 1) / 2) ** 2), out=reach)
    candidates = np.less(near, reach)
    candidates[blank] = False
    index = np.flatnonzero(candidates)
    cover = np.zeros(level.shape, np.float32)
    cover.reshape(-1)[index] = _footprint_ink(level.reshape(-1)[index], np.sqrt(g.reshape(-1)[index]),
                                              width, first_line)
    return cover


def _footprint_ink(level, g, width, first_line):
    """Coverage of pixels of levels ``level`` and slopes ``g`` (1-D float32), :func:`hatching_coverage`'s."""
    # In bands, around each odd edge 2k + 1: a below it (in the dark band) and o above; around each
    # even edge 2k + 2: o below (in the lit band) and a above; one period, 2 bands, holds two
    # stretches of ink a + o long, at v in [0, a + o) and [1 + a - o, 1 + 2a) from v = level - (1 - a).
    a = g * np.float32(width / 2)
    o = np.minimum(a, np.float32(LIT_BAND_INK / 2))
    np.minimum(a, np.float32(0.5), out=a)
    length = a + o  # each stretch of ink
    second = a - o
    second += np.float32(1)
    # v = z + a - 1, the footprint level +- g / 2, from the first line's ink on (the lines below
    # have a blank side)
    first = (a if int(first_line) % 2 else o) - a
    first -= np.float32(first_line - 1)
    np.negative(first, out=first)
    bottom = a - np.float32(1)
    bottom += level
    half = g * np.float32(0.5)
    top = bottom + half
    bottom -= half
    np.maximum(top, first, out=top)
    np.maximum(bottom, first, out=bottom)
    cover = _ink_before(top, length, second)
    cover -= _ink_before(bottom, length, second)
    np.maximum(g, np.float32(1e-30), out=g)
    cover /= g
    np.minimum(cover, np.float32(1), out=cover)
    np.maximum(cover, np.float32(0), out=cover)
    return cover


def _ink_before(v, length, second):
    """The ink in [0, v) (bands, v overwritten) of stretches [0, length) and [second, second + length)
    every 2 bands."""
    periods = v * np.float32(0.5)
    np.floor(periods, out=periods)
    rest = periods * np.float32(-2)
    rest += v  # v mod 2 (np.divmod is many times slower)
    periods *= length
    periods += periods  # two stretches a period
    periods += np.minimum(rest, length, out=v)
    rest -= second
    np.maximum(rest, np.float32(0), out=rest)
    np.minimum(rest, length, out=rest)
    periods += rest
    return periods


def _slope(shape, step, jumped, axis):
    """(H, W) float32 d level / d axis: central differences, one-sided beside a jump, 0 between two.

    The central differences everywhere, then the few pixels beside a jump again from their pairs."""
    slope = np.empty(shape, np.float32)
    size = shape[axis]
    if size < 2:
        slope[...] = 0
        return slope
    inner = (slice(1, -1), slice(None)) if axis == 0 else (slice(None), slice(1, -1))
    np.add(nb.first(step, axis), nb.second(step, axis), out=slope[inner])
    slope[inner] *= np.float32(0.5)
    slope[(0,) if axis == 0 else (slice(None), 0)] = step[(0,) if axis == 0 else (slice(None), 0)]
    slope[(-1,) if axis == 0 else (slice(None), -1)] = step[(-1,) if axis == 0 else (slice(None), -1)]
    index = np.flatnonzero(jumped)
    if index.size == 0:
        return slope
    pairs_across = jumped.shape[1]
    row, col = np.divmod(index, pairs_across)
    # the pixels on either side of a jumped pair; each takes its other pair's step, if that one is whole
    rows = np.concatenate([row, row + (axis == 0)])
    cols = np.concatenate([col, col + (axis == 1)])
    position = rows if axis == 0 else cols
    flat_step, flat_jumped = step.reshape(-1), jumped.reshape(-1)
    total = np.zeros(rows.size, np.float32)
    for offset in (-1, 0):  # the pair before the pixel, then the pair after it
        pair = position + offset
        ok = (pair >= 0) & (pair < size - 1)
        pair_index = np.where(axis == 0, pair * pairs_across + cols, rows * pairs_across + pair)[ok]
        whole = ~flat_jumped[pair_index]
        part = np.zeros(rows.size, np.float32)
        part[np.flatnonzero(ok)[whole]] = flat_step[pair_index[whole]]
        total += part
    slope[rows, cols] = total
    return slope


def jump_pairs(
    intensity: np.ndarray,
    drawable: np.ndarray,
    jumped: dict,
    level: np.ndarray,
    *,
    white_threshold: float = 0.8,
) -> dict:
    """The ``jumped`` pairs (:func:`jumps`) inside ``drawable`` as marked pairs, marked on the darker
    pixel unless it is white (at or above ``white_threshold``): one line along each jump, for the band
    edges it crosses, which :func:`hatching_coverage` leaves out.  Pairs reaching out of ``drawable``
    are silhouettes: the outer lines' to draw.

    ``level`` : (H, W) :func:`drawable_level` of the same intensity, layers and curve."""
    height, width = intensity.shape
    flat_intensity, flat_level, flat_drawable = intensity.reshape(-1), level.reshape(-1), drawable.reshape(-1)
    out = {}
    for axis in nb.AXES:
        jump = jumped[axis]
        index = np.flatnonzero(jump)
        row, col = np.divmod(index, jump.shape[1])
        first = row * width + col
        second = first + (width if axis == 0 else 1)
        inside = flat_drawable[first] & flat_drawable[second]
        first_darker = flat_level[first] >= flat_level[second]  # the level rises as the shade darkens
        darker = np.where(first_darker, first, second)
        inked = inside & (flat_intensity[darker] < np.float32(white_threshold))
        mark_first, mark_second = np.zeros(jump.shape, bool), np.zeros(jump.shape, bool)
        mark_first.reshape(-1)[index] = inked & first_darker
        mark_second.reshape(-1)[index] = inked & ~first_darker
        out[axis] = (mark_first, mark_second)
    return out


@compiled_as("pen.jumps_and_marks")
def jumps_and_marks(intensity: np.ndarray, drawable: np.ndarray, level: np.ndarray, breaks: dict | None = None, *,
                    white_threshold: float = 0.8) -> tuple[dict, dict, dict]:
    """``(steps, jumped, marks)``: :func:`jumps` of ``level`` and ``breaks``, and :func:`jump_pairs` of
    those jumps (the compiled kernel finds both in one pass over the pairs)."""
    steps, jumped = jumps.reference(level, breaks)
    return steps, jumped, jump_pairs(intensity, drawable, jumped, level, white_threshold=white_threshold)


# The pen style's entry in the style table (see toon_core/styles/stylize.py).

from . import compose  # noqa: E402
from .params import PenParams  # noqa: E402
from .registry import register_style  # noqa: E402


def draw(work, params: PenParams, out: np.ndarray) -> None:
    """The pen style into the (h, w, 4) canvas ``out``: hatching and lines, black on white."""
    intensity = work.shading(params).intensity
    drawable = work.passes.foreground
    if not params.antialias:  # the original's whole pixels
        hatching = work.ink(pen_ink_pairs(intensity, drawable, layers=params.layers,
                                          white_threshold=params.white_threshold,
                                          break_threshold=params.break_threshold, curve=params.curve), params)
        compose.ink_on_paper(out, compose.union(hatching, work.lines(params)), transparent=params.transparent)
        return
    level = drawable_level(intensity, drawable, layers=params.layers, curve=params.curve)
    outer = work.outer_pairs(params)
    steps, jumped, marks = jumps_and_marks(intensity, drawable, level,
                                           {axis: outer[axis][0] | outer[axis][1] for axis in nb.AXES},
                                           white_threshold=params.white_threshold)
    # the band edges at jumps (marks): their anti-aliasing looks along the line
    across = work.ink(marks, params)
    ink = _contour_coverage(
        level, steps, jumped, params.line_width, (intensity >= np.float32(params.white_threshold)) | ~drawable,
        first_line(params.white_threshold, layers=params.layers, curve=params.curve))
    np.maximum(ink, across, out=ink)
    if params.outer_lines:
        np.maximum(ink, work.outer(params), out=ink)
    if params.inner_lines:
        np.maximum(ink, work.inner(params), out=ink)
    compose.ink_on_paper(out, ink, transparent=params.transparent)


register_style(PenParams, draw=draw)
