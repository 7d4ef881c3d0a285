"""Toon shading: intensity quantised into flat bands.

Band k of N covers intensity [k/N, (k+1)/N); the top band includes 1.  Band k
is drawn at display intensity (k + 1)/N, so the brightest band shows the full
colour and the darkest is never black.
"""

from __future__ import annotations

import numpy as np

from ..colour import encode_in_place, luminance, planar, srgb_decode, srgb_encode


def band_index(intensity: np.ndarray, layers: int) -> np.ndarray:
    """(H, W) display intensity in [0, 1] -> (H, W) int band in [0, layers - 1]."""
    bands = (np.fmax(intensity, np.float32(0)) * np.float32(layers)).astype(np.intp)  # floor, as >= 0
    return np.minimum(bands, layers - 1, out=bands)


def band_index_of_luminance(luminance_linear: np.ndarray, layers: int) -> np.ndarray:
    """The same bands as ``band_index(srgb_encode(luminance_linear))``, without encoding.

    Band k starts where the display intensity reaches k/N, that is where the linear
    luminance reaches decode(k/N): for a few bands, counting the edges passed is
    cheaper than encoding every pixel.
    """
    if layers > 16:
        return band_index(srgb_encode(luminance_linear), layers)
    edges = srgb_decode(np.arange(1, layers, dtype=np.float32) / np.float32(layers))
    bands = np.zeros(luminance_linear.shape, np.intp)
    for edge in edges:
        bands += luminance_linear >= edge
    return bands


def band_level(intensity: np.ndarray, layers: int) -> np.ndarray:
    """The display intensity each pixel's band is drawn at: (k + 1) / layers."""
    return (band_index(intensity, layers) + 1).astype(np.float32) / np.float32(layers)


def toon_colour(
    shaded: np.ndarray,
    bands: np.ndarray,
    albedo: np.ndarray,
    *,
    layers: int,
    colour_mode: str = "value",
    shaded_luminance: np.ndarray | None = None,
    foreground: np.ndarray | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """(H, W, 3) display-referred toon colour.

    Parameters
    ----------
    shaded : (H, W, 3) linear lit colour.
    bands : (H, W) int band of each pixel, from :func:`band_index` of its intensity.
    albedo : (H, W, 3) linear albedo, for the hue where the shaded colour is black.
    layers : number of bands N.
    colour_mode : ``value`` scales the colour so its display intensity is exactly
        the band's level, keeping its hue; ``channels`` quantises the sRGB R, G and
        B values separately into N levels each.
    shaded_luminance : (H, W) linear luminance of ``shaded``, if already known.
    foreground : (H, W) bool, optional: where the colour matters (unlit background
        pixels are then left black rather than given the albedo's hue).
    out : (H, W, 3) array to write into (a view of a larger picture is fine).
    """
    if out is None:
        out = planar(bands.shape)
    if colour_mode == "channels":
        for c in range(3):
            out[..., c] = band_level(srgb_encode(shaded[..., c]), layers)
        return out
    levels = srgb_decode((np.arange(layers, dtype=np.float32) + 1) / np.float32(layers))
    target = np.take(levels, bands)  # the linear luminance each pixel must reach
    lum = luminance(shaded) if shaded_luminance is None else shaded_luminance
    scale = np.divide(target, lum, out=np.zeros_like(lum), where=lum > 0)
    channel, work, spare = (np.empty_like(scale) for _ in range(3))  # reused for every channel
    for c in range(3):
        np.multiply(shaded[..., c], scale, out=channel)
        np.fmin(channel, np.float32(1), out=channel)  # non-negative: only the top needs clipping
        encode_in_place(channel, work, spare, out=out[..., c])
    unlit = np.flatnonzero(lum <= 0 if foreground is None else (lum <= 0) & foreground)
    if unlit.size:  # black in the shaded colour: take the hue from the albedo (black stays black)
        albedo_unlit = albedo.reshape(-1, 3)[unlit]
        albedo_lum = luminance(albedo_unlit)
        hue_scale = np.divide(target.reshape(-1)[unlit], albedo_lum, out=np.zeros_like(albedo_lum),
                              where=albedo_lum > 0)
        out[np.unravel_index(unlit, bands.shape)] = srgb_encode(albedo_unlit * hue_scale[:, None])
    return out


# The toon style's entry in the style table (see toon_core/styles/stylize.py).

from . import compose  # noqa: E402
from .params import ToonParams  # noqa: E402
from .registry import register_style  # noqa: E402


def paint(work, params: ToonParams, out: np.ndarray) -> np.ndarray:
    """The toon colour with its lines, over white, into ``out`` (h, w, 3); returns ``out``."""
    lit = work.shading(params)
    bands = band_index_of_luminance(lit.lit_luminance, params.layers)
    rgb = toon_colour(lit.colour, bands, work.passes.albedo, layers=params.layers,
                      colour_mode=params.colour_mode, shaded_luminance=lit.colour_luminance,
                      foreground=work.passes.foreground, out=out)
    return compose.lines_over_colour(rgb, fill=work.fill(params), outer=work.outer(params),
                                     inner=work.inner(params), inner_darkness=params.inner_line_darkness,
                                     debug=params.debug)


def draw(work, params: ToonParams, out: np.ndarray) -> None:
    """The toon style into the (h, w, 4) canvas ``out``."""
    paint(work, params, out[..., :3])
    compose.toon_alpha(out, fill=work.fill(params), outer=work.outer(params), inner=work.inner(params),
                       transparent=params.transparent)


register_style(ToonParams, draw=draw)
