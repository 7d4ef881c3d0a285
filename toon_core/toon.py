"""Toon shading: intensity quantised into flat bands.

Band k of N covers intensity [k/N, (k+1)/N); the top band includes 1.  Band k
is drawn at display intensity (k + 1)/N, so the brightest band shows the full
colour and the darkest is never black.
"""

from __future__ import annotations

import numpy as np

from .colour import LUMINANCE_WEIGHTS, luminance, srgb_decode, srgb_encode


def band_index(intensity: np.ndarray, layers: int) -> np.ndarray:
    """(H, W) intensity in [0, 1] -> (H, W) int band in [0, layers - 1]."""
    bands = np.floor(intensity * np.float32(layers))
    return np.clip(bands, 0, layers - 1).astype(np.int32)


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
    """
    if colour_mode == "channels":
        return band_level(srgb_encode(shaded), layers)
    target = srgb_decode(band_level(intensity, layers))  # linear luminance to reach
    lum = luminance(shaded)
    hue_source = np.where((lum > 1e-6)[..., None], shaded, albedo)
    hue_luminance = np.maximum(hue_source @ LUMINANCE_WEIGHTS, np.float32(1e-6))
    grey = (hue_source.max(axis=-1) <= 1e-6)[..., None]
    hue = np.where(grey, np.float32(1.0), hue_source / hue_luminance[..., None])
    return srgb_encode(hue * target[..., None])
