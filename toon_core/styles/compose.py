"""Finishing a style's canvas: lines over colour, ink on paper, alpha.

Coverages are (h, w) arrays in [0, 1] (bool or float32); colours are
display-referred.  The canvas ``out`` is (h, w, 4) float32 RGBA, straight alpha.
"""

from __future__ import annotations

import numpy as np

WHITE = np.float32(1.0)
RED = np.array([1, 0, 0], np.float32)
GREEN = np.array([0, 1, 0], np.float32)


def lines_over_colour(
    rgb: np.ndarray,
    *,
    fill: np.ndarray,
    outer: np.ndarray,
    inner: np.ndarray,
    inner_darkness: float,
    debug: bool = False,
) -> np.ndarray:
    """Paint, in place, a coloured foreground over white with its lines on top.

    rgb : (h, w, 3) the foreground's colour (anything in the background).
    fill : (h, w) foreground coverage.
    outer, inner : (h, w) line coverages: outer lines are black, inner lines the
        colour times ``inner_darkness``; with ``debug`` they are pure red and
        green wherever drawn.
    """
    background = ~fill
    for c in range(3):
        channel = rgb[..., c]
        np.copyto(channel, WHITE, where=background)
        if debug:
            np.copyto(channel, GREEN[c], where=inner)
        else:
            np.multiply(channel, np.float32(inner_darkness), out=channel, where=inner)
        np.copyto(channel, RED[c] if debug else np.float32(0), where=outer)
    return rgb


def toon_alpha(out: np.ndarray, *, fill: np.ndarray, outer: np.ndarray, inner: np.ndarray,
               transparent: bool) -> None:
    """Set the canvas's alpha: 1 everywhere, or (transparent) the foreground and its lines."""
    if not transparent:
        out[..., 3] = 1.0
        return
    drawn = fill | outer | inner
    out[..., 3] = drawn
    for c in range(3):
        np.copyto(out[..., c], np.float32(0), where=~drawn)


def ink_on_paper(out: np.ndarray, ink: np.ndarray, *, transparent: bool) -> None:
    """Black ink of coverage ``ink`` (h, w) on white paper, or on transparency."""
    if transparent:
        out[..., :3] = 0.0
        out[..., 3] = ink
        return
    paper = np.logical_not(ink).astype(np.float32)
    for c in range(3):
        out[..., c] = paper
    out[..., 3] = 1.0


def union(*coverages: np.ndarray) -> np.ndarray:
    """Coverage of several layers of ink together: the largest (bool masks: their union)."""
    result = coverages[0]
    for other in coverages[1:]:
        result = result | other if result.dtype == bool and other.dtype == bool else np.maximum(result, other)
    return result
