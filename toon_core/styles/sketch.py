"""Sketch: ink wherever a colour image changes."""

from __future__ import annotations

import math

import numpy as np

from ..backends import compiled_as
from ..colour import srgb_decode
from . import neighbours as nb


def colour_change_ink(rgb: np.ndarray, *, threshold: float = 0.15) -> np.ndarray:
    """(H, W) bool: pixels whose RGB distance to a 4-neighbour exceeds ``threshold``.

    The pixels :func:`colour_change_pairs` marks.
    """
    return nb.mark_pairs(rgb.shape[:2], colour_change_pairs(rgb, threshold=threshold))


@compiled_as("sketch.colour_change_pairs")
def colour_change_pairs(rgb: np.ndarray, *, threshold: float = 0.15) -> dict:
    """The pairs of 4-neighbours whose RGB distance exceeds ``threshold``, marked on the darker pixel.

    Returns ``{axis: (mark_first, mark_second)}``, pair images as ``neighbours.mark_pairs`` takes.

    Parameters
    ----------
    rgb : (H, W, 3) display-referred colour in [0, 1].
    threshold : Euclidean RGB distance.

    Each change is inked once, on the darker pixel of the pair, so lines are one
    pixel wide.
    """
    height, width = rgb.shape[:2]
    planes = [np.ascontiguousarray(rgb[..., c]) for c in range(3)]  # no copy when rgb is planar
    brightness = planes[0] + planes[1]  # (not rgb.sum(axis=-1): a reduction 3 long per pixel is slow)
    brightness += planes[2]
    limit = np.float32(threshold) ** 2
    pairs = {}
    for axis in nb.AXES:
        # along rows, on the flat pixels (twice as fast as 2-D column slices); the pairs that
        # straddle the end of a row are dropped when the pair image is cut out below
        step = width if axis == 0 else 1
        flat = [plane.reshape(-1) for plane in planes]
        distance_squared = None
        for plane in flat:
            delta = plane[step:] - plane[:-step]
            delta *= delta
            if distance_squared is None:
                distance_squared = delta
            else:
                distance_squared += delta
        change = distance_squared > limit
        bright = brightness.reshape(-1)
        first_darker = bright[:-step] <= bright[step:]
        first_marked = change & first_darker
        second_marked = np.logical_xor(change, first_marked, out=change)
        pairs[axis] = tuple(_pair_image(marks, height, width, axis) for marks in (first_marked, second_marked))
    return pairs


def _pair_image(flat: np.ndarray, height: int, width: int, axis: int) -> np.ndarray:
    """A pair image (see :mod:`toon_core.styles.neighbours`) from flat pair values: entry i pairs
    pixel i with pixel i + width (axis 0) or i + 1 (axis 1, whose row-end entries are dropped)."""
    if axis == 0:
        return flat.reshape(height - 1, width)
    padded = np.empty(height * width, flat.dtype)
    padded[:-1] = flat
    return np.ascontiguousarray(padded.reshape(height, width)[:, :-1])


CANDIDATE_SHARE = 0.25
"""traced_changes gives up (and the whole picture is traced) when more pairs than this share may change."""


def traced_changes(work, plain, *, threshold: float) -> dict | None:
    """:func:`colour_change_pairs` of the toon picture ``plain`` paints (no lines), without painting it.

    A pair of pixels can differ in colour by more than ``threshold`` only where
    the foreground or the band differs between them, or the surface colour by more
    than ``e`` in some channel: within a band, channels of surface colours within
    ``e`` of each other are drawn within ``encode(e)`` of each other (the sRGB
    curve is concave from 0, so ``|encode(a) - encode(b)| <= encode(|a - b|)``),
    and ``e`` is chosen so that three such channels stay below the threshold.
    Those pairs are found first, and the toon colour (exactly as
    :func:`toon_core.styles.toon.band_colour` computes it, white off the
    foreground) is computed at their pixels alone.  Returns None where that does
    not apply (other band sources and colour modes, flat shading) or does not pay
    (more than :data:`CANDIDATE_SHARE` of the pairs).
    """
    shading = work.shading(plain)
    if plain.colour_mode != "value" or plain.band_source != "light" or shading.mode == "flat":
        return None
    height, width = work.passes.shape
    if height < 2 or width < 2:
        return None
    bands = toon.toon_bands(shading, layers=plain.layers, band_source="light", cleanup=plain.band_cleanup)
    return traced_pairs(bands, work.passes.foreground, shading.surface, layers=plain.layers, threshold=threshold)


@compiled_as("sketch.traced_pairs")
def traced_pairs(bands: np.ndarray, drawn: np.ndarray, surface: np.ndarray, *, layers: int,
                 threshold: float) -> dict | None:
    """:func:`traced_changes` from the plain toon's (H, W) int ``bands`` (in [0, layers - 1]), the
    (H, W) bool foreground ``drawn`` and the (H, W, 3) linear ``surface`` colour (H, W >= 2): the
    pairs whose colours differ by more than ``threshold``, or None (more than
    :data:`CANDIDATE_SHARE` of the pairs are candidates)."""
    height, width = drawn.shape
    bands = np.ascontiguousarray(bands).reshape(-1)
    drawn = np.ascontiguousarray(drawn).reshape(-1)
    planes = [np.ascontiguousarray(surface[..., c]).reshape(-1) for c in range(3)]
    limit = np.float32(threshold) ** 2
    # surfaces within [0, 1] are drawn at their band's level unclipped (else compare them exactly)
    within = all(toon.within_unit(plane) for plane in planes)
    tolerance = np.float32(srgb_decode(np.float32(max(threshold - 1e-4, 0.0) / math.sqrt(3))) if within else 0)
    found = {}
    for axis in nb.AXES:
        step = width if axis == 0 else 1
        differs = np.not_equal(bands[:-step], bands[step:])
        for plane in planes:
            if tolerance > 0:
                delta = np.subtract(plane[:-step], plane[step:])
                differs |= np.abs(delta, out=delta) > tolerance
            else:
                differs |= plane[:-step] != plane[step:]
        differs &= drawn[:-step] | drawn[step:]  # two background pixels are both white
        differs |= drawn[:-step] != drawn[step:]
        if axis == 1:
            differs[width - 1::width] = False  # a row's last pixel and the next row's first
        index = np.flatnonzero(differs)
        if index.size > CANDIDATE_SHARE * differs.size:
            return None
        found[axis] = index
    pairs = {}
    for axis, index in found.items():
        step = width if axis == 0 else 1
        first, second = (_colours_at(pixels, planes, bands, drawn, layers) for pixels in (index, index + step))
        distance = sum((b - a) ** 2 for a, b in zip(first, second))
        change = distance > limit
        first_darker = (first[0] + first[1] + first[2]) <= (second[0] + second[1] + second[2])
        shape = (height - 1, width) if axis == 0 else (height, width - 1)
        at = index if axis == 0 else index - index // width  # flat pixel -> flat pair index
        marks = []
        for mark in (change & first_darker, change & ~first_darker):
            image = np.zeros(shape, bool)
            image.reshape(-1)[at[mark]] = True
            marks.append(image)
        pairs[axis] = tuple(marks)
    return pairs


def _colours_at(pixels, planes, bands, drawn, layers):
    """(r, g, b) display colours of plain toon at flat ``pixels``: band_colour's, white off the foreground."""
    base = np.moveaxis(np.stack([plane[pixels] for plane in planes]), 0, -1)  # (n, 3), channel by channel
    colours = toon.band_colour(base, bands[pixels], layers=layers, scale="light")
    colours[~drawn[pixels]] = 1  # the background is white paper
    return [colours[:, c] for c in range(3)]


# The sketch style's entry in the style table (see toon_core/styles/stylize.py).

from . import compose, toon  # noqa: E402
from ..colour import planar  # noqa: E402
from .params import SketchParams  # noqa: E402
from .registry import register_style  # noqa: E402


def draw(work, params: SketchParams, out: np.ndarray) -> None:
    """The sketch style into the (h, w, 4) canvas ``out``: ink where the toon picture changes.

    Anti-aliased, the toon's lines are not traced from the picture but inked
    directly: a traced line is inked along both its edges, which makes one stroke
    twice the line's width (what tracing draws when supersampled).
    """
    if not params.antialias:  # the original: trace the picture with its one-pixel lines
        traced = toon.paint(work, params, planar(work.passes.shape))
        ink = work.ink(colour_change_pairs(traced, threshold=params.threshold), params)
    else:
        # derived parameters, made once per frame (validating a dataclass costs a fraction of a ms)
        frame = work
        plain = frame.cached(("sketch plain", params), lambda: params.replace(
            antialias=False, outer_lines=False, inner_lines=False))
        changes = traced_changes(work, plain, threshold=params.threshold)
        if changes is None:  # colours too varied to be worth finding the changes first
            changes = colour_change_pairs(toon.paint(work, plain, planar(work.passes.shape)),
                                          threshold=params.threshold)
        ink = work.ink(changes, params)
        # the toon's lines as the tracing of a line draws them: as wide as both its edges
        # (computed once per frame, on the whole foreground, like every style's lines)
        stroke = frame.cached(("sketch stroke", params), lambda: params.replace(
            line_width=min(2 * params.line_width, 32)))
        if params.outer_lines or params.inner_lines:
            compose.ink_on_paper(out, compose.union(ink, work.lines(stroke)), transparent=params.transparent)
            return
    compose.ink_on_paper(out, ink, transparent=params.transparent)


register_style(SketchParams, draw=draw)
