"""Pen and ink: hatching lines along the iso-intensity contours.

Rules of pen illustration: lines of one width; darker areas get more, closer
lines instead of solid black; lines follow the surface (they are contours of the
shading); they break in highlights; near-white areas stay blank.
"""

from __future__ import annotations

import numpy as np

from . import neighbours as nb


def hatching_bands(intensity: np.ndarray, *, layers: int = 50, curve: str = "square") -> np.ndarray:
    """(H, W) int band = floor(curve(1 - I) * layers): ``square`` makes darker bands narrower."""
    darkness = np.float32(1.0) - intensity
    if curve == "square":
        darkness = darkness * darkness
    return np.floor(darkness * np.float32(layers)).astype(np.int32)


def pen_ink(intensity: np.ndarray, drawable: np.ndarray, **options) -> np.ndarray:
    """(H, W) bool: the hatching lines, the pixels :func:`pen_ink_pairs` marks (same options)."""
    return nb.mark_pairs(intensity.shape, pen_ink_pairs(intensity, drawable, **options))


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


# The pen style's entry in the style table (see toon_core/styles/stylize.py).

from . import compose  # noqa: E402
from .params import PenParams  # noqa: E402
from .registry import register_style  # noqa: E402


def draw(work, params: PenParams, out: np.ndarray) -> None:
    """The pen style into the (h, w, 4) canvas ``out``: hatching and lines, black on white."""
    hatching = work.ink(pen_ink_pairs(
        work.shading(params).intensity,
        work.passes.foreground,
        layers=params.layers,
        white_threshold=params.white_threshold,
        break_threshold=params.break_threshold,
        curve=params.curve,
    ), params)
    compose.ink_on_paper(out, compose.union(hatching, work.lines(params)), transparent=params.transparent)


register_style(PenParams, draw=draw)
