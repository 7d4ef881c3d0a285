"""Sketch: ink wherever a colour image changes."""

from __future__ import annotations

import numpy as np

from . import neighbours as nb


def colour_change_ink(rgb: np.ndarray, *, threshold: float = 0.15) -> np.ndarray:
    """(H, W) bool: pixels whose RGB distance to a 4-neighbour exceeds ``threshold``.

    The pixels :func:`colour_change_pairs` marks.
    """
    return nb.mark_pairs(rgb.shape[:2], colour_change_pairs(rgb, threshold=threshold))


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
        frame = work.line_work
        plain = frame.cached(("sketch plain", params), lambda: params.replace(
            antialias=False, outer_lines=False, inner_lines=False))
        traced = toon.paint(work, plain, planar(work.passes.shape))
        ink = work.ink(colour_change_pairs(traced, threshold=params.threshold), params)
        # the toon's lines as the tracing of a line draws them: as wide as both its edges
        # (computed once per frame, on the whole foreground, like every style's lines)
        stroke = frame.cached(("sketch stroke", params), lambda: params.replace(
            line_width=min(2 * params.line_width, 32)))
        if params.outer_lines or params.inner_lines:
            kept = work.kept_rows or slice(None)
            compose.ink_on_paper(out[kept], compose.union(ink[kept], work.lines(stroke)[kept]),
                                 transparent=params.transparent)
            return
    kept = work.kept_rows or slice(None)
    compose.ink_on_paper(out[kept], ink[kept], transparent=params.transparent)


register_style(SketchParams, draw=draw, neighbourhood=lambda params: 2)  # the traced picture's pairs
