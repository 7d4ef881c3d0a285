"""The band cleanup: a majority vote between two neighbouring bands, known answers."""

import numpy as np
import pytest

import toon_core
from toon_core.colour import srgb_decode
from toon_core.measures import small_islands
from toon_core.styles.band_cleanup import majority_bands

from synthetic_passes import flat_passes

EVERYWHERE = np.ones((9, 12), bool)


def test_a_speck_and_a_one_pixel_sliver_take_the_band_around_them():
    bands = np.full((9, 12), 2, np.uint8)
    bands[4, 3] = 3  # a speck
    bands[1:8, 8] = 1  # a one-pixel sliver, 7 long
    cleaned = majority_bands(bands, EVERYWHERE, passes=1)
    assert np.all(cleaned == 2)


@pytest.mark.parametrize("slope", [0.0, 0.5, 1.0, 2.0])
def test_a_straight_band_edge_stays_exactly_where_it_is(slope):
    yy, xx = np.mgrid[:40, :40]
    bands = (xx + slope * yy >= 20 + slope * 10).astype(np.uint8) + 1
    np.testing.assert_array_equal(majority_bands(bands, np.ones(bands.shape, bool), passes=3), bands)


def test_a_gradient_of_narrow_bands_keeps_every_band():
    bands = np.repeat(np.arange(12, dtype=np.uint8)[None, :], 6, axis=0)  # one-pixel-wide bands side by side
    np.testing.assert_array_equal(majority_bands(bands, np.ones(bands.shape, bool), passes=2), bands)


def test_the_background_neither_votes_nor_changes():
    bands = np.full((9, 12), 3, np.uint8)
    drawable = np.ones((9, 12), bool)
    drawable[:, :6] = False
    bands[:, :6] = 0  # background band 0 on the left half
    bands[0, 6] = 3
    cleaned = majority_bands(bands, drawable, passes=2)
    np.testing.assert_array_equal(cleaned, bands)  # the foreground's edge column is not pulled to 0
    speck = bands.copy()
    speck[2, 6] = 2  # a speck on the foreground's edge: its 5 foreground neighbours say 3
    assert majority_bands(speck, drawable, passes=1)[2, 6] == 3


def test_a_tie_keeps_the_pixels_own_band():
    bands = np.array([[1, 1], [2, 2]], np.uint8)  # each pixel sees 2 of each
    np.testing.assert_array_equal(majority_bands(bands, np.ones((2, 2), bool)), bands)


def test_the_toon_style_cleans_noisy_bands_of_the_light_and_zero_passes_keeps_them():
    rng = np.random.default_rng(7)
    height, width = 60, 200
    level = np.linspace(0.2, 0.9, width, dtype=np.float32)[None, :] + rng.normal(0, 0.02, (height, width))
    light = np.repeat(srgb_decode(level.clip(0, 1).astype(np.float32))[..., None], 3, axis=-1)
    passes = flat_passes(np.full((height, width), 5.0), light=light)
    plain = dict(outer_lines=False, inner_lines=False, light_smoothing=0, antialias=False, layers=4)

    def islands(cleanup):
        grey = toon_core.stylize(passes, "toon", band_cleanup=cleanup, **plain)[..., 0]
        return small_islands(np.round(grey * 1000).astype(int), passes.foreground)

    raw, cleaned = islands(0), islands(1)
    assert raw > 30  # noise at every band edge
    assert cleaned <= raw / 5, (raw, cleaned)


def test_band_cleanup_leaves_texture_alone_when_bands_carry_it():
    albedo = np.zeros((6, 8, 3), np.float32)
    albedo[:, ::2] = 0.8
    albedo[:, 1::2] = 0.2
    albedo[3, 3] = 0.8  # one light texel among dark ones: texture, not noise
    passes = flat_passes(np.full((6, 8), 5.0), albedo=albedo, light=np.full((6, 8, 3), 0.3, np.float32))
    plain = dict(outer_lines=False, inner_lines=False, light_smoothing=0, antialias=False, layers=3)
    for source in ("lit_colour",):
        with_cleanup = toon_core.stylize(passes, "toon", band_source=source, band_cleanup=2, **plain)
        without = toon_core.stylize(passes, "toon", band_source=source, band_cleanup=0, **plain)
        np.testing.assert_array_equal(with_cleanup, without)
