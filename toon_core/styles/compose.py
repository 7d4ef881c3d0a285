"""Finishing a style's canvas: lines over colour, ink on paper, alpha.

Coverages are (h, w) arrays in [0, 1]: bool (whole-pixel lines, the original
look, and the debug view) or float32 (anti-aliased).  Colours are
display-referred.  The canvas ``out`` is (h, w, 4) float32 RGBA, straight alpha.

Compositing, with ``a`` the foreground's coverage, ``F`` its colour (inner lines
already darkening it) and ``o`` the outer lines' coverage (black, over
everything): premultiplied colour ``C = F a (1 - o)``, alpha ``A = a (1 - o) + o``;
over white the picture is ``C + 1 - A``.
"""

from __future__ import annotations

import numpy as np

from ..backends import compiled_as

WHITE = np.float32(1.0)
RED = np.array([1, 0, 0], np.float32)
GREEN = np.array([0, 1, 0], np.float32)

_NEIGHBOURS = ((0, -1), (0, 1), (-1, 0), (1, 0))


def _is_mask(*coverages: np.ndarray) -> bool:
    return all(c.dtype == bool for c in coverages)


@compiled_as("compose.lines_over_colour")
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

    rgb : (h, w, 3) the foreground's colour where ``fill >= 0.5`` (anything elsewhere).
    fill : (h, w) foreground coverage.
    outer, inner : (h, w) line coverages: outer lines are black, inner lines the
        colour times ``inner_darkness``; with ``debug`` (bool lines) they are pure
        red and green wherever drawn.
    """
    if _is_mask(fill, outer, inner):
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
    a = fill.astype(np.float32, copy=False)
    _extend_colour(rgb, a)
    o = outer.astype(np.float32, copy=False)
    lines = outer > 0
    empty = (a <= 0) & ~lines  # plain background: white
    for c in range(3):
        np.copyto(rgb[..., c], WHITE, where=empty)
    darkened = not debug and bool(inner.any())
    if darkened:
        lines |= inner > 0
    ys, xs = np.divmod(np.flatnonzero(((a > 0) & (a < 1)) | lines), a.shape[1])  # where anything is partly covered
    colour = rgb[ys, xs]  # (n, 3)
    if darkened:
        colour *= (np.float32(1) - inner[ys, xs].astype(np.float32) * np.float32(1 - inner_darkness))[:, None]
    kept = np.float32(1) - o[ys, xs]
    share = a[ys, xs] * kept  # the foreground's share after the outer lines
    colour *= share[:, None]  # premultiplied C
    colour += (kept - share)[:, None]  # C + 1 - A: over white
    rgb[ys, xs] = colour
    if debug:
        for c in range(3):
            np.copyto(rgb[..., c], GREEN[c], where=inner.astype(bool) & (fill >= 0.5))
            np.copyto(rgb[..., c], RED[c], where=outer.astype(bool))
    return rgb


def _extend_colour(rgb: np.ndarray, fill: np.ndarray) -> None:
    """Give partly covered background pixels (0 < fill < 0.5) the colour of a foreground 4-neighbour."""
    height, width = fill.shape
    ys, xs = np.divmod(np.flatnonzero((fill > 0) & (fill < 0.5)), width)
    if ys.size == 0:
        return
    todo = np.ones(ys.size, bool)
    for dy, dx in _NEIGHBOURS:
        ny, nx = ys + dy, xs + dx
        ok = todo & (ny >= 0) & (ny < height) & (nx >= 0) & (nx < width)
        ok[ok] = fill[ny[ok], nx[ok]] >= 0.5
        if ok.any():
            rgb[ys[ok], xs[ok]] = rgb[ny[ok], nx[ok]]
            todo &= ~ok


@compiled_as("compose.toon_alpha")
def toon_alpha(out: np.ndarray, *, fill: np.ndarray, outer: np.ndarray, inner: np.ndarray,
               transparent: bool) -> None:
    """Set the canvas's alpha: 1 everywhere, or (transparent) the foreground and its lines.

    ``out[..., :3]`` holds the picture over white (:func:`lines_over_colour`);
    when transparent, it becomes the straight colour ``(picture - (1 - A)) / A``
    (exact where A is 1; elsewhere off by float32 rounding over A, far below
    one 16-bit step while A > 1/256).
    """
    if not transparent:
        out[..., 3] = 1.0
        return
    if _is_mask(fill, outer, inner):
        drawn = fill | outer | inner
        out[..., 3] = drawn
        for c in range(3):
            np.copyto(out[..., c], np.float32(0), where=~drawn)
        return
    o = outer.astype(np.float32, copy=False)
    alpha = out[..., 3]
    np.multiply(fill, np.float32(1) - o, out=alpha)
    alpha += o
    clear = alpha <= np.float32(1 / 4096)
    np.copyto(alpha, np.float32(0), where=clear)
    inverse = np.float32(1) / np.where(clear, np.float32(1), alpha)  # (no masked divide: slow)
    np.copyto(inverse, np.float32(0), where=clear)
    missing = np.float32(1) - alpha
    for c in range(3):
        channel = out[..., c]
        channel -= missing
        channel *= inverse
        np.clip(channel, 0, 1, out=channel)


@compiled_as("compose.ink_on_paper")
def ink_on_paper(out: np.ndarray, ink: np.ndarray, *, transparent: bool) -> None:
    """Black ink of coverage ``ink`` (h, w) on white paper, or on transparency."""
    if transparent:
        out[..., :3] = 0.0
        out[..., 3] = ink
        return
    paper = np.logical_not(ink).astype(np.float32) if ink.dtype == bool else np.float32(1) - ink
    for c in range(3):
        out[..., c] = paper
    out[..., 3] = 1.0


def union(*coverages: np.ndarray) -> np.ndarray:
    """Coverage of several layers of ink together: the largest (bool masks: their union)."""
    result = coverages[0]
    for other in coverages[1:]:
        if result.dtype == bool and other.dtype == bool:
            result = result | other
        else:
            result = np.maximum(result, other, dtype=np.float32)
    return result
