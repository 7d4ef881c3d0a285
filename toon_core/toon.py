"""Toon shading: intensity quantised into flat bands.

Band k of N covers intensity [k/N, (k+1)/N); the top band includes 1.  Band k
is drawn at display intensity (k + 1)/N, so the brightest band shows the full
colour and the darkest is never black.
"""

from __future__ import annotations

import numpy as np

from .colour import luminance, srgb_decode, srgb_encode


def band_index(intensity: np.ndarray, layers: int) -> np.ndarray:
    """(H, W) intensity in [0, 1] -> (H, W) int band in [0, layers - 1]."""
    bands = (np.fmax(intensity, np.float32(0)) * np.float32(layers)).astype(np.int32)  # floor, as >= 0
    return np.minimum(bands, np.int32(layers - 1), out=bands)


def band_level(intensity: np.ndarray, layers: int) -> np.ndarray:
    """The display intensity each pixel's band is drawn at: (k + 1) / layers."""
    return (band_index(intensity, layers) + 1).astype(np.float32) / np.float32(layers)


def toon_colour(
    shaded: np.ndarray,
    intensity: np.ndarray,
    albedo: np.ndarray,
    *,
    layers: int,
    colour_mode: str = "value",
    shaded_luminance: np.ndarray | None = None,
) -> np.ndarray:
    """(H, W, 3) display-referred toon colour.

    Parameters
    ----------
    shaded : (H, W, 3) linear lit colour.
    intensity : (H, W) its display intensity in [0, 1].
    albedo : (H, W, 3) linear albedo, for the hue where the shaded colour is black.
    layers : number of bands N.
    colour_mode : ``value`` scales the colour so its display intensity is exactly
        the band's level, keeping its hue; ``channels`` quantises the sRGB R, G and
        B values separately into N levels each.
    shaded_luminance : (H, W) linear luminance of ``shaded``, if already known.
    """
    if colour_mode == "channels":
        return band_level(srgb_encode(shaded), layers)
    levels = srgb_decode((np.arange(layers, dtype=np.float32) + 1) / np.float32(layers))
    target = levels[band_index(intensity, layers)]  # linear luminance each pixel must reach
    lum = luminance(shaded) if shaded_luminance is None else shaded_luminance
    # Where the shaded colour is black, the hue comes from the albedo: adding a
    # trace of albedo changes nothing visible elsewhere.
    trace = np.float32(1e-6)
    source = albedo * trace
    source += shaded
    lum = lum + luminance(albedo) * trace
    scale = np.divide(target, lum, out=np.zeros_like(lum), where=lum > 0)
    source *= scale[..., None]
    return srgb_encode(source)
