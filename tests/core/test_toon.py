"""Toon: exactly N bands with edges at k/N, one shade per band, the hue kept."""

import numpy as np
import pytest

import toon_core
from toon_core.colour import luminance, srgb_decode, srgb_encode
from toon_core.styles.toon import band_index, band_level

from synthetic_passes import flat_passes, grey_for_intensity, ramp_passes


@pytest.mark.parametrize("layers", [1, 2, 5, 7])
def test_band_edges_are_exactly_k_over_n(layers):
    edges = np.arange(layers + 1, dtype=np.float32) / layers
    just_below = np.nextafter(edges[1:-1], np.float32(0))
    assert list(band_index(edges[:-1], layers)) == list(range(layers))  # [k/N, ...) starts band k
    assert list(band_index(just_below, layers)) == list(range(layers - 1))
    assert band_index(np.float32([1.0]), layers)[0] == layers - 1  # the top band includes 1
    assert band_level(np.float32([0.0, 1.0]), layers).tolist() == pytest.approx([1 / layers, 1.0])


def test_a_ramp_gives_exactly_n_flat_shades_brighter_to_the_right():
    layers = 5
    passes = ramp_passes(width=1000, low=0.0005)  # 0 would be a black albedo, which stays black
    rgba = toon_core.stylize(passes, "toon", shading="flat", outer_lines=False, inner_lines=False)
    row = rgba[2, :, :3]
    assert np.allclose(row[:, 0], row[:, 1]) and np.allclose(row[:, 1], row[:, 2])  # grey stays grey
    shades = np.unique(np.round(row[:, 0], 4))
    assert len(shades) == layers
    # each band is drawn at intensity (k + 1) / N, increasing left to right
    assert shades == pytest.approx((np.arange(layers) + 1) / layers, abs=2e-3)
    assert np.all(np.diff(row[:, 0]) >= -1e-6)  # float rounding within a band only
    # the band changes where the ramp crosses k / N (within one pixel of the ramp)
    ramp = np.linspace(0.0005, 1, 1000)
    changes = np.flatnonzero(np.diff(row[:, 0]) > 1e-3) + 1
    assert ramp[changes] == pytest.approx(np.arange(1, layers) / layers, abs=1.5 / 1000)


def test_colour_keeps_the_albedo_hue_and_hits_the_band_level():
    albedo = np.zeros((4, 4, 3), np.float32)
    albedo[...] = (0.30, 0.12, 0.05)
    passes = flat_passes(np.full((4, 4), 3.0), albedo=albedo)
    rgb = toon_core.stylize(passes, "toon", shading="flat", inner_lines=False, outer_lines=False)[1, 1, :3]
    linear = srgb_decode(rgb)
    assert linear / linear.sum() == pytest.approx(albedo[0, 0] / albedo[0, 0].sum(), rel=1e-3)
    intensity = float(srgb_encode(luminance(albedo[0, 0])))
    expected = (np.floor(intensity * 5) + 1) / 5
    assert float(srgb_encode(luminance(linear))) == pytest.approx(expected, abs=1e-3)


def test_channels_mode_quantises_each_channel_into_n_levels():
    rng = np.random.default_rng(1)
    albedo = rng.random((32, 32, 3), dtype=np.float32)
    passes = flat_passes(np.full((32, 32), 3.0), albedo=albedo)
    rgb = toon_core.stylize(passes, "toon", shading="flat", colour_mode="channels", layers=4,
                            inner_lines=False, outer_lines=False)[..., :3]
    assert set(np.round(np.unique(rgb), 4)) <= {0.25, 0.5, 0.75, 1.0}
    expected = (np.clip(np.floor(srgb_encode(albedo) * 4), 0, 3) + 1) / 4
    assert rgb == pytest.approx(expected, abs=1e-6)


def test_scene_shading_quantises_the_light_on_a_white_surface():
    light = np.zeros((2, 3, 3), np.float32)
    light[:, 0], light[:, 1], light[:, 2] = 0.0, 0.2, 1.0
    passes = flat_passes(np.full((2, 3), 2.0), albedo=np.ones((2, 3, 3), np.float32), light=light)
    grey = toon_core.stylize(passes, "toon", inner_lines=False, outer_lines=False, light_smoothing=0)[0, :, 0]
    intensity = srgb_encode(np.float32([0.0, 0.2, 1.0]))
    assert grey == pytest.approx((np.clip(np.floor(intensity * 5), 0, 4) + 1) / 5, abs=1e-3)


def test_headlight_is_brightest_where_the_surface_faces_the_camera():
    # world normals tilted by 0, 60 and 90 degrees about X; the camera looks down -Z (identity camera)
    angles = np.radians([0.0, 60.0, 90.0])
    normal = np.zeros((1, 3, 3), np.float32)
    normal[0, :, 1], normal[0, :, 2] = np.sin(angles), np.cos(angles)
    passes = flat_passes(np.full((1, 3), 2.0), normal=normal, albedo=grey_for_intensity(np.ones((1, 3))),
                         world_to_camera=np.diag([1, 1, -1, 1]))
    grey = toon_core.stylize(passes, "toon", shading="headlight", layers=10, inner_lines=False,
                             outer_lines=False)[0, :, 0]
    facing = np.cos(angles).clip(0)
    expected = (np.clip(np.floor(srgb_encode(facing) * 10), 0, 9) + 1) / 10
    assert grey == pytest.approx(expected, abs=1e-3)
    assert grey[0] > grey[1] > grey[2]


def test_transparent_background_and_white_background():
    depth = np.full((6, 6), 1e10, np.float32)
    depth[2:4, 2:4] = 3.0
    passes = flat_passes(depth)
    opaque = toon_core.stylize(passes, "toon", shading="flat", antialias=False)
    clear = toon_core.stylize(passes, "toon", shading="flat", transparent=True, antialias=False)
    assert np.all(opaque[0, 0] == 1.0)
    assert clear[0, 0, 3] == 0.0 and clear[2, 2, 3] == 1.0
    assert opaque.dtype == np.float32 and opaque.shape == (6, 6, 4)


@pytest.mark.parametrize("band_source", ["light", "lit_colour"])
def test_unlit_pixels_take_the_albedo_hue_and_black_stays_black(band_source):
    albedo = np.float32([[[0.6, 0.3, 0.1], [0.0, 0.0, 0.0]]])
    light = np.zeros((1, 2, 3), np.float32)  # no light reaches either pixel: band 0
    passes = flat_passes(np.full((1, 2), 2.0), albedo=albedo, light=light)
    rgb = toon_core.stylize(passes, "toon", inner_lines=False, outer_lines=False,
                            band_source=band_source)[0, :, :3]
    unlit = srgb_decode(rgb[0])
    assert unlit / unlit.sum() == pytest.approx(albedo[0, 0] / albedo[0, 0].sum(), rel=1e-3)
    if band_source == "light":  # the albedo times the darkest band's light, decode(1/5)
        assert unlit == pytest.approx(albedo[0, 0] * srgb_decode(np.float32(0.2)), rel=1e-3)
    else:  # the darkest band's display intensity
        assert float(srgb_encode(luminance(unlit))) == pytest.approx(1 / 5, abs=2e-3)
    assert np.all(rgb[1] == 0)


def test_srgb_encoding_matches_the_standard_formula():
    x = np.linspace(-0.1, 1.1, 200_001, dtype=np.float32)
    clipped = np.clip(x.astype(np.float64), 0, 1)
    reference = np.where(clipped <= 0.0031308, 12.92 * clipped, 1.055 * clipped ** (1 / 2.4) - 0.055)
    assert np.abs(srgb_encode(x) - reference).max() < 1e-6
    assert srgb_encode(np.float32([np.nan]))[0] == 0
    assert srgb_decode(srgb_encode(x.clip(0, 1))) == pytest.approx(x.clip(0, 1), abs=1e-5)


@pytest.mark.parametrize("layers", [1, 3, 5, 16, 40])
def test_bands_from_linear_luminance_match_bands_from_intensity(layers):
    from toon_core.styles.toon import band_index_of_luminance

    linear = np.linspace(0, 1, 100_001, dtype=np.float32)
    direct = band_index(srgb_encode(linear), layers)
    counted = band_index_of_luminance(linear, layers)
    assert np.mean(direct != counted) < 1e-4  # only float rounding right at an edge may differ
    assert np.abs(direct - counted).max() <= 1
