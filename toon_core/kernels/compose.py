"""Compiled canvas finishing: lines over colour, alpha, ink on paper (reference: :mod:`toon_core.styles.compose`).

Coverages are (h, w): bool masks (whole-pixel lines) or float32 in [0, 1].  The
picture ``rgb`` (h, w, 3) and the canvas ``out`` (h, w, 4) are float32 and may be
strided views of a larger canvas: the kernels write into them.
"""

from __future__ import annotations

import numba
import numpy as np

from . import device, pixel_kernel

_NEIGHBOURS = ((0, -1), (0, 1), (-1, 0), (1, 0))
"""The 4-neighbours a partly covered background pixel takes its colour from, first found first."""


def _coverage(values: np.ndarray) -> np.ndarray:
    """A coverage as a contiguous float32 (h, w) image (bool: 0 or 1)."""
    return np.ascontiguousarray(values, dtype=np.float32)


def _is_mask(*coverages: np.ndarray) -> bool:
    return all(np.asarray(c).dtype == bool for c in coverages)


@pixel_kernel
def _lines_on_masks(rgb, fill, outer, inner, inner_darkness, debug):
    """Whole-pixel lines, in place: white off ``fill``; inner lines darken the colour by
    ``inner_darkness`` (debug: green), outer lines are black (debug: red).
    rgb (h, w, 3) float32; fill, outer, inner (h, w) bool."""
    for row in numba.prange(rgb.shape[0]):
        for col in range(rgb.shape[1]):
            for c in range(3):
                value = rgb[row, col, c]
                if not fill[row, col]:
                    value = np.float32(1)
                if inner[row, col]:
                    if debug:
                        value = np.float32(1) if c == 1 else np.float32(0)
                    else:
                        value = value * inner_darkness
                if outer[row, col]:
                    value = np.float32(1) if debug and c == 0 else np.float32(0)
                rgb[row, col, c] = value


@device
def _colour_source(fill, row, col):
    """The pixel whose colour a pixel starts from: a partly covered background pixel
    (0 < fill < 0.5) takes its first 4-neighbour inside the image with fill >= 0.5, if any."""
    height, width = fill.shape
    source_row, source_col = np.int64(row), np.int64(col)  # (prange's index may be unsigned)
    a = fill[row, col]
    if a > 0 and a < 0.5:
        for dy, dx in _NEIGHBOURS:
            y, x = source_row + dy, source_col + dx
            if 0 <= y < height and 0 <= x < width and fill[y, x] >= 0.5:
                return y, x
    return source_row, source_col


@pixel_kernel
def _lines_on_coverage(rgb, fill, outer, inner, darkened, darkness_loss, debug, partly_background):
    """Anti-aliased lines over the colour over white, in place, for one set of pixels: those with
    0 < fill < 0.5 when ``partly_background``, the others otherwise (the first set reads the
    second's colours, so it runs first).

    rgb (h, w, 3) float32 display colour; fill, outer, inner (h, w) float32 coverages.
    With ``darkened``, inner lines scale the colour by 1 - inner x ``darkness_loss``; outer lines
    are black; ``debug`` paints inner lines green (on the foreground) and outer lines red.
    """
    for row in numba.prange(rgb.shape[0]):
        for col in range(rgb.shape[1]):
            a, o, i = fill[row, col], outer[row, col], inner[row, col]
            if (a > 0 and a < 0.5) != partly_background:
                continue
            outer_line = o > 0
            white = a <= 0 and not outer_line
            partly = (a > 0 and a < 1) or outer_line or (darkened and i > 0)
            if not (white or partly or debug):
                continue  # wholly covered, no line: its colour stays
            y, x = _colour_source(fill, row, col)
            kept = np.float32(1) - o
            share = a * kept  # the foreground's share after the outer lines
            for c in range(3):
                value = np.float32(1) if white else rgb[y, x, c]
                if partly:
                    if darkened:
                        value = value * (np.float32(1) - i * darkness_loss)
                    value = value * share + (kept - share)  # premultiplied, over white
                if debug:
                    if i != 0 and a >= 0.5:
                        value = np.float32(1) if c == 1 else np.float32(0)
                    if o != 0:
                        value = np.float32(1) if c == 0 else np.float32(0)
                rgb[row, col, c] = value


def lines_over_colour(rgb, *, fill, outer, inner, inner_darkness, debug=False):
    """As :func:`toon_core.styles.compose.lines_over_colour`: in place, returns ``rgb``."""
    if _is_mask(fill, outer, inner):
        _lines_on_masks(rgb, np.ascontiguousarray(fill), np.ascontiguousarray(outer), np.ascontiguousarray(inner),
                        np.float32(inner_darkness), bool(debug))
        return rgb
    a, o, i = _coverage(fill), _coverage(outer), _coverage(inner)
    darkened = not debug and bool(np.any(inner))
    for partly_background in (True, False):
        _lines_on_coverage(rgb, a, o, i, darkened, np.float32(1 - inner_darkness), bool(debug), partly_background)
    return rgb


@pixel_kernel
def _opaque(out):
    """Alpha 1 everywhere: out (h, w, 4) float32."""
    for row in numba.prange(out.shape[0]):
        for col in range(out.shape[1]):
            out[row, col, 3] = np.float32(1)


@pixel_kernel
def _alpha_of_masks(out, fill, outer, inner):
    """Alpha 1 where anything is drawn (fill, outer, inner: (h, w) bool), 0 and black elsewhere."""
    for row in numba.prange(out.shape[0]):
        for col in range(out.shape[1]):
            if fill[row, col] or outer[row, col] or inner[row, col]:
                out[row, col, 3] = np.float32(1)
            else:
                out[row, col, 3] = np.float32(0)
                for c in range(3):
                    out[row, col, c] = np.float32(0)


@pixel_kernel
def _alpha_of_coverage(out, fill, outer):
    """Alpha A = fill (1 - outer) + outer (0 below 1/4096), and the picture over white
    ``out[..., :3]`` turned into the straight colour (picture - (1 - A)) / A, in [0, 1]."""
    for row in numba.prange(out.shape[0]):
        for col in range(out.shape[1]):
            o = outer[row, col]
            alpha = fill[row, col] * (np.float32(1) - o) + o
            inverse = np.float32(0)
            if alpha <= np.float32(1 / 4096):
                alpha = np.float32(0)
            else:
                inverse = np.float32(1) / alpha
            missing = np.float32(1) - alpha
            out[row, col, 3] = alpha
            for c in range(3):
                value = (out[row, col, c] - missing) * inverse
                if value < 0:
                    value = np.float32(0)
                elif value > 1:
                    value = np.float32(1)
                out[row, col, c] = value  # (NaN stays NaN, as np.clip)


def toon_alpha(out, *, fill, outer, inner, transparent):
    """As :func:`toon_core.styles.compose.toon_alpha`: the canvas's alpha, in place."""
    if not transparent:
        _opaque(out)
    elif _is_mask(fill, outer, inner):
        _alpha_of_masks(out, np.ascontiguousarray(fill), np.ascontiguousarray(outer), np.ascontiguousarray(inner))
    else:
        _alpha_of_coverage(out, _coverage(fill), _coverage(outer))


@pixel_kernel
def _ink(out, ink, transparent):
    """Black ink of coverage ``ink`` (h, w) float32: on white paper (alpha 1), or on
    transparency (black, alpha = ink)."""
    for row in numba.prange(out.shape[0]):
        for col in range(out.shape[1]):
            coverage = ink[row, col]
            paper = np.float32(0) if transparent else np.float32(1) - coverage
            for c in range(3):
                out[row, col, c] = paper
            out[row, col, 3] = coverage if transparent else np.float32(1)


def ink_on_paper(out, ink, *, transparent):
    """As :func:`toon_core.styles.compose.ink_on_paper`: into the (h, w, 4) canvas ``out``."""
    _ink(out, _coverage(ink), bool(transparent))
