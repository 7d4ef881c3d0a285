"""Anti-aliased band edges: known coverage on a linear light ramp, hard where it means nothing."""

import numpy as np
import pytest

import toon_core
from toon_core.colour import srgb_decode
from toon_core.styles.band_edges import soft_band_levels
from toon_core.styles.toon import band_index_of_luminance, band_levels, band_starts

from synthetic_passes import flat_passes

PLAIN = dict(outer_lines=False, inner_lines=False, light_smoothing=0, band_cleanup=0)
LAYERS = 4


def linear_ramp(edge_x: float, *, width=40, height=7, slope=0.004):
    """A light level rising linearly (in linear light) left to right, crossing band 2's start at
    ``edge_x`` and no other band's (pixel centres at x + 0.5)."""
    start = band_starts(LAYERS)[1]
    x = np.arange(width, dtype=np.float64) + 0.5
    level = (start + slope * (x - edge_x)).astype(np.float32)
    return np.repeat(level[None, :], height, axis=0)


@pytest.mark.parametrize("edge_x", [20.0, 20.3, 20.5, 20.85])
def test_a_straight_edge_gets_the_exact_box_filtered_coverage(edge_x):
    level = linear_ramp(edge_x)
    bands = band_index_of_luminance(level, LAYERS)
    drawn = soft_band_levels(level, bands, band_starts(LAYERS), band_levels(LAYERS),
                             drawable=np.ones(level.shape, bool))
    low, high = band_levels(LAYERS)[1:3]
    x = np.arange(level.shape[1]) + 0.5
    upper_share = np.clip(x + 0.5 - edge_x, 0, 1)  # of each pixel's box, the part right of the edge
    expected = (1 - upper_share) * low + upper_share * high
    np.testing.assert_allclose(drawn[3, 1:-1], expected[1:-1], atol=2e-5)
    assert np.count_nonzero((drawn[3] != low) & (drawn[3] != high)) <= 2  # one or two pixels blend


def test_away_from_edges_the_bands_own_level_is_drawn():
    level = linear_ramp(20.3)
    bands = band_index_of_luminance(level, LAYERS)
    drawn = soft_band_levels(level, bands, band_starts(LAYERS), band_levels(LAYERS),
                             drawable=np.ones(level.shape, bool))
    hard = band_levels(LAYERS)[bands]
    far = np.ones(level.shape, bool)
    far[:, 18:23] = False
    np.testing.assert_array_equal(drawn[far], hard[far])


def test_no_blending_across_objects_or_the_foreground_edge_or_the_border():
    level = linear_ramp(20.3)
    bands = band_index_of_luminance(level, LAYERS)
    hard = band_levels(LAYERS)[bands]
    identity = np.zeros(level.shape, np.float32)
    identity[:, 21:] = 1  # another object starts right at the band edge
    drawn = soft_band_levels(level, bands, band_starts(LAYERS), band_levels(LAYERS),
                             drawable=np.ones(level.shape, bool), identity=identity)
    np.testing.assert_array_equal(drawn, hard)
    drawable = np.ones(level.shape, bool)
    drawable[:, 21:] = False
    drawn = soft_band_levels(level, bands, band_starts(LAYERS), band_levels(LAYERS), drawable=drawable)
    np.testing.assert_array_equal(drawn, hard)
    np.testing.assert_array_equal(drawn[[0, -1]], hard[[0, -1]])  # border rows stay hard


def test_toon_band_edges_are_closer_to_a_supersampled_render_than_hard_ones():
    # a card lit by a light that falls off in a circle: curved band edges at every angle
    scale, size = 4, 96
    def card(n):
        yy, xx = (np.mgrid[:n, :n].astype(np.float32) + 0.5) / n
        level = srgb_decode(np.clip(1.1 - 1.3 * np.hypot(xx - 0.4, yy - 0.45), 0, 1).astype(np.float32))
        return flat_passes(np.full((n, n), 5.0), albedo=np.full((n, n, 3), 0.8, np.float32),
                           light=np.repeat(level[..., None], 3, axis=-1))

    reference = toon_core.stylize(card(size * scale), "toon", antialias=False, **PLAIN)[..., :3]
    reference = srgb_decode(reference).reshape(size, scale, size, scale, 3).mean(axis=(1, 3))
    errors = {}
    for antialias in (False, True):
        picture = srgb_decode(toon_core.stylize(card(size), "toon", antialias=antialias, **PLAIN)[..., :3])
        errors[antialias] = np.abs(picture - reference).mean()
    print(errors)
    assert errors[True] <= 0.3 * errors[False], errors  # measured 0.15


def test_antialias_off_keeps_exactly_n_levels():
    level = linear_ramp(20.3, width=200, slope=0.003)
    light = np.repeat(level[..., None], 3, axis=-1)
    passes = flat_passes(np.full(level.shape, 5.0), albedo=np.full(level.shape + (3,), 0.5, np.float32), light=light)
    hard = toon_core.stylize(passes, "toon", layers=LAYERS, antialias=False, **PLAIN)[..., 0]
    soft = toon_core.stylize(passes, "toon", layers=LAYERS, antialias=True, **PLAIN)[..., 0]
    assert len(np.unique(hard)) <= LAYERS
    assert len(np.unique(soft[3])) > len(np.unique(hard[3]))
