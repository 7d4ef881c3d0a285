"""stylize(): passes in, an RGBA picture out, for any style.

The work happens on the foreground's bounding box (plus a margin for lines);
the rest of the picture is background.  Several styles made from the same
passes share their intermediate results (shading, lines) through
:func:`stylize_many`.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..colour import planar
from ..errors import ParameterError
from .intensity import Shading, resolve_shading, shade
from .neighbours import widen
from .outlines import inner_lines, outer_lines
from .params import PenParams, SketchParams, StyleParams, ToonParams, preset
from ..passes import Passes
from .pen import pen_ink
from .sketch import colour_change_ink
from .toon import band_index_of_luminance, toon_colour

WHITE = np.float32(1.0)
RED = np.array([1, 0, 0], np.float32)
GREEN = np.array([0, 1, 0], np.float32)


def stylize(passes: Passes, style: str | StyleParams = "toon", **overrides: Any) -> np.ndarray:
    """One stylised picture.

    Parameters
    ----------
    passes : the frame's passes.
    style : a preset name ("toon", "debug", "sketch", "pen") or a parameters object.
    **overrides : parameters changed from the preset, e.g. ``layers=60``.

    Returns
    -------
    (H, W, 4) float32 RGBA, display-referred (sRGB-encoded) in [0, 1], row 0 at the top.
    """
    return stylize_many(passes, {"image": _params(style, overrides)})["image"]


STRIP_ROWS = 128
"""Rows processed at a time: small enough that temporaries stay in cache and are reused."""


def stylize_many(passes: Passes, styles: Mapping[str, str | StyleParams]) -> dict[str, np.ndarray]:
    """Several pictures from the same passes: ``{name: style}`` -> ``{name: rgba}``.

    Intermediate results shared by styles (shading, line masks) are computed once.
    The foreground's bounding box is processed in strips of rows, each read with
    enough rows around it that every neighbourhood is complete: the result is the
    same as processing it whole.
    """
    resolved = {name: _params(style, {}) for name, style in styles.items()}
    height, width = passes.shape
    widest = max((p.line_width for p in resolved.values()), default=1)
    box = _foreground_box(passes.foreground, 1 + widest)
    canvases = {}
    for name, params in resolved.items():
        canvas = np.empty((height, width, 4), np.float32)
        background = (0, 0, 0, 0) if params.transparent else (1, 1, 1, 1)
        if box is None:
            canvas[...] = background
        else:
            rows, cols = box
            canvas[: rows.start] = canvas[rows.stop:] = background
            canvas[rows, : cols.start] = canvas[rows, cols.stop:] = background
        canvases[name] = canvas
    if box is None:
        return canvases
    rows, cols = box
    halo = _neighbourhood_rows(resolved.values())
    for start in range(rows.start, rows.stop, STRIP_ROWS):
        stop = min(start + STRIP_ROWS, rows.stop)
        low, high = max(start - halo, rows.start), min(stop + halo, rows.stop)
        shared = _SharedWork(passes.crop(slice(low, high), cols))
        for name, params in resolved.items():
            strip = np.empty((high - low, cols.stop - cols.start, 4), np.float32)
            _render_crop(shared, params, strip)
            canvases[name][start:stop, cols] = strip[start - low:stop - low]
    return canvases


def _neighbourhood_rows(styles) -> int:
    """How far (in rows) any output pixel looks: lines (2), light smoothing, line width, sketch."""
    return max(
        p.light_smoothing + 2 * p.line_width + 4 + (2 if isinstance(p, SketchParams) else 0)
        for p in styles
    )


def _params(style: str | StyleParams, overrides: dict) -> StyleParams:
    if isinstance(style, StyleParams):
        return style.replace(**overrides) if overrides else style
    if isinstance(style, str):
        return preset(style, **overrides)
    raise ParameterError(f"style must be a preset name or a parameters object, got {style!r}")


def _foreground_box(foreground: np.ndarray, margin: int):
    """(rows, cols) slices around the foreground, grown by ``margin``; None when empty."""
    rows = np.flatnonzero(foreground.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(foreground.any(axis=0))
    height, width = foreground.shape
    return (
        slice(max(rows[0] - margin, 0), min(rows[-1] + 1 + margin, height)),
        slice(max(cols[0] - margin, 0), min(cols[-1] + 1 + margin, width)),
    )


class _SharedWork:
    """Lazily computed results that several styles of one frame may share."""

    def __init__(self, passes: Passes | None):
        self.passes = passes
        self._cache: dict[tuple, Any] = {}

    def _get(self, key: tuple, compute):
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    def shading(self, params: StyleParams) -> Shading:
        """The frame lit by a style's shading mode (light smoothing applies to scene shading)."""
        mode = resolve_shading(self.passes, params.shading)
        smoothing = params.light_smoothing if mode == "scene" else 0
        return self._get(("shading", mode, smoothing),
                         lambda: shade(self.passes, mode, light_smoothing=smoothing))

    def outer(self, params: StyleParams) -> np.ndarray:
        key = ("outer", params.depth_threshold, params.depth_threshold_mode, params.line_width)
        return self._get(key, lambda: widen(outer_lines(
            self.passes.depth,
            self.passes.foreground,
            threshold=params.depth_threshold,
            mode=params.depth_threshold_mode,
        ), params.line_width))

    def inner(self, params: StyleParams) -> np.ndarray:
        key = ("inner", params.normal_threshold, params.line_width)
        return self._get(key, lambda: widen(inner_lines(
            self.passes.normal,
            self.passes.foreground,
            depth=self.passes.depth,
            threshold=params.normal_threshold,
        ), params.line_width))

    def paint_toon(self, params: ToonParams, out: np.ndarray) -> np.ndarray:
        """Paint the toon colour with its lines, over white, into ``out`` (h, w, 3)."""
        lit = self.shading(params)
        bands = band_index_of_luminance(lit.lit_luminance, params.layers)
        rgb = toon_colour(lit.colour, bands, self.passes.albedo, layers=params.layers,
                          colour_mode=params.colour_mode, shaded_luminance=lit.colour_luminance,
                          foreground=self.passes.foreground, out=out)
        background = ~self.passes.foreground
        inner = self.inner(params) if params.inner_lines else None
        outer = self.outer(params) if params.outer_lines else None
        for c in range(3):
            channel = rgb[..., c]
            np.copyto(channel, WHITE, where=background)
            if inner is not None:
                if params.debug:
                    np.copyto(channel, GREEN[c], where=inner)
                else:
                    np.multiply(channel, np.float32(params.inner_line_darkness), out=channel, where=inner)
            if outer is not None:
                np.copyto(channel, RED[c] if params.debug else np.float32(0), where=outer)
        return rgb


def _render_crop(shared: _SharedWork, params: StyleParams, out: np.ndarray) -> None:
    """Draw the style into every pixel of ``out``, the (h, w, 4) canvas over the cropped passes."""
    passes = shared.passes
    if isinstance(params, ToonParams) and not isinstance(params, SketchParams):
        shared.paint_toon(params, out[..., :3])
        if not params.transparent:
            out[..., 3] = 1.0
            return
        drawn = passes.foreground | _lines(shared, params)
    else:
        if isinstance(params, SketchParams):
            toon = shared.paint_toon(params, planar(passes.shape))
            ink = colour_change_ink(toon, threshold=params.threshold)
            drawn = widen(ink, params.line_width)
        elif isinstance(params, PenParams):
            drawn = widen(pen_ink(
                shared.shading(params).intensity,
                passes.foreground,
                layers=params.layers,
                white_threshold=params.white_threshold,
                break_threshold=params.break_threshold,
                curve=params.curve,
            ), params.line_width) | _lines(shared, params)
        else:  # pragma: no cover - every StyleParams subclass is handled above
            raise ParameterError(f"no renderer for {type(params).__name__}")
        paper = np.logical_not(drawn).astype(np.float32)  # black ink on white
        for c in range(3):
            out[..., c] = paper
    if params.transparent:
        out[..., 3] = drawn
        for c in range(3):
            np.copyto(out[..., c], np.float32(0), where=~drawn)
    else:
        out[..., 3] = 1.0


def _lines(shared: _SharedWork, params: StyleParams) -> np.ndarray:
    mask = np.zeros(shared.passes.shape, bool)
    if params.outer_lines:
        mask |= shared.outer(params)
    if params.inner_lines:
        mask |= shared.inner(params)
    return mask
