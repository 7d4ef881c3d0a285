"""Bands of the light, colour of the surface; bands never clip; the original way as an option."""

import numpy as np
import pytest

import toon_core
from toon_core.colour import luminance, srgb_decode, srgb_encode

from synthetic_passes import flat_passes

PLAIN = dict(outer_lines=False, inner_lines=False, light_smoothing=0, antialias=False)


def light_ramp(width=1000, albedo=(1.0, 1.0, 1.0)):
    """A card under a light whose display intensity rises from 0.0005 to 1 left to right."""
    intensity = np.linspace(0.0005, 1, width, dtype=np.float32)
    light = np.repeat(srgb_decode(intensity)[None, :, None], 3, axis=-1).repeat(4, axis=0)
    albedo = np.broadcast_to(np.float32(albedo), (4, width, 3))
    return flat_passes(np.full((4, width), 5.0), albedo=albedo, light=light), intensity


@pytest.mark.parametrize("layers", [2, 3, 5, 8])
def test_light_bands_are_exactly_n_with_edges_at_k_over_n(layers):
    passes, intensity = light_ramp()
    row = toon_core.stylize(passes, "toon", layers=layers, **PLAIN)[2, :, 0]
    shades = np.unique(np.round(row, 4))
    assert shades == pytest.approx((np.arange(layers) + 1) / layers, abs=2e-3)  # white: drawn at (k+1)/N
    changes = np.flatnonzero(np.diff(row) > 1e-3) + 1
    assert intensity[changes] == pytest.approx(np.arange(1, layers) / layers, abs=1.5 / 1000)


def test_the_albedo_multiplies_the_banded_light_so_texture_survives():
    # a fine texture (alternating albedo) under one light level: one band, both albedos visible
    albedo = np.zeros((4, 8, 3), np.float32)
    albedo[:, ::2] = (0.8, 0.6, 0.4)
    albedo[:, 1::2] = (0.2, 0.15, 0.1)
    light = np.full((4, 8, 3), 0.3, np.float32)
    passes = flat_passes(np.full((4, 8), 5.0), albedo=albedo, light=light)
    layers = 3
    band_light = srgb_decode(np.float32(2 / 3))  # light 0.3 (display 0.58) lies in band 1 of 3
    rgb = srgb_decode(toon_core.stylize(passes, "toon", layers=layers, **PLAIN)[1, :, :3])
    np.testing.assert_allclose(rgb, albedo[1] * band_light, rtol=2e-3)
    # the original way bands albedo x light: the dark texels fall to a lower band than the light ones
    original = srgb_decode(toon_core.stylize(passes, "toon", layers=layers, band_source="lit_colour",
                                             **PLAIN)[1, :, :3])
    levels = np.round(srgb_encode(luminance(original)) * layers).astype(int)
    assert set(levels[::2]) == {2} and set(levels[1::2]) == {1}


@pytest.mark.parametrize("band_source", ["light", "lit_colour"])
def test_the_top_band_never_clips_and_keeps_the_albedo_hue(band_source):
    albedo = np.zeros((2, 2, 3), np.float32)
    albedo[...] = (0.9, 0.35, 0.05)  # a saturated orange
    passes = flat_passes(np.full((2, 2), 5.0), albedo=albedo, light=np.full((2, 2, 3), 0.95, np.float32))
    rgb = srgb_decode(toon_core.stylize(passes, "toon", layers=3, band_source=band_source, **PLAIN)[0, 0, :3])
    assert rgb.max() <= 1.0 + 1e-6
    assert rgb / rgb.max() == pytest.approx(albedo[0, 0] / albedo[0, 0].max(), rel=2e-3)  # R:G:B kept


def test_flat_shading_bands_the_albedo_and_never_clips():
    albedo = np.zeros((2, 2, 3), np.float32)
    albedo[...] = (0.9, 0.35, 0.05)
    passes = flat_passes(np.full((2, 2), 5.0), albedo=albedo)
    rgb = srgb_decode(toon_core.stylize(passes, "toon", shading="flat", layers=3, **PLAIN)[0, 0, :3])
    # intensity 0.70: the top band of 3, drawn at 1 only by clipping; instead the largest channel is 1
    np.testing.assert_allclose(rgb, albedo[0, 0] / albedo[0, 0].max(), rtol=2e-3)
    half = flat_passes(np.full((2, 2), 5.0), albedo=albedo * 0.5)  # intensity 0.50: band 1, drawn at 2/3
    rgb = srgb_decode(toon_core.stylize(half, "toon", shading="flat", layers=3, **PLAIN)[0, 0, :3])
    assert float(srgb_encode(luminance(rgb))) == pytest.approx(2 / 3, abs=2e-3)
    assert rgb / rgb.max() == pytest.approx(albedo[0, 0] / albedo[0, 0].max(), rel=2e-3)


def test_headlight_bands_n_dot_v_and_keeps_the_albedo():
    angles = np.radians([0.0, 50.0, 80.0])
    normal = np.zeros((1, 3, 3), np.float32)
    normal[0, :, 1], normal[0, :, 2] = np.sin(angles), np.cos(angles)
    albedo = np.broadcast_to(np.float32([0.5, 0.4, 0.3]), (1, 3, 3))
    passes = flat_passes(np.full((1, 3), 2.0), normal=normal, albedo=albedo, world_to_camera=np.diag([1, 1, -1, 1]))
    rgb = srgb_decode(toon_core.stylize(passes, "toon", shading="headlight", layers=4, **PLAIN)[0, :, :3])
    bands = np.floor(srgb_encode(np.cos(angles).astype(np.float32)) * 4).clip(0, 3)
    np.testing.assert_allclose(rgb, albedo[0] * srgb_decode(((bands + 1) / 4).astype(np.float32))[:, None],
                               rtol=2e-3)
