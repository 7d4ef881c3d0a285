"""Supersampling's filter: box averages with premultiplied alpha, and widths in pixels scaled."""

import numpy as np
import pytest

import toon_core
from toon_core.styles.resample import downsample, supersampled_params
from toon_core.synthetic import still_life


def test_downsample_averages_each_block_of_opaque_pixels():
    rgba = np.ones((4, 6, 4), np.float32)
    rgba[:2, :2, :3] = [[[0, 0, 0], [1, 1, 1]], [[1, 1, 1], [1, 1, 1]]]  # one black pixel in block (0, 0)
    out = downsample(rgba, 2)
    assert out.shape == (2, 3, 4) and out.dtype == np.float32
    np.testing.assert_allclose(out[0, 0], [0.75, 0.75, 0.75, 1.0])
    np.testing.assert_allclose(out[1:, :], 1.0)
    np.testing.assert_allclose(out[0, 1:], 1.0)


def test_transparent_pixels_do_not_darken_the_colour_and_alpha_is_the_coverage():
    rgba = np.zeros((3, 3, 4), np.float32)  # transparent black background
    rgba[0, 0] = [1.0, 0.5, 0.25, 1.0]  # one red-orange opaque pixel of nine
    out = downsample(rgba, 3)
    np.testing.assert_allclose(out[0, 0], [1.0, 0.5, 0.25, 1 / 9], rtol=1e-6)
    empty = downsample(np.zeros((2, 2, 4), np.float32), 2)
    assert np.all(empty == 0)


def test_factor_one_is_a_copy_and_the_input_is_never_modified():
    rgba = np.random.default_rng(1).random((4, 4, 4)).astype(np.float64)
    before = rgba.copy()
    same = downsample(rgba, 1)
    assert same.dtype == np.float32 and np.allclose(same, rgba) and same is not rgba
    downsample(rgba, 2)
    assert np.array_equal(rgba, before)


@pytest.mark.parametrize("factor, shape", [(2, (5, 4, 4)), (0, (4, 4, 4)), (2.0, (4, 4, 4)), (2, (4, 4, 3))])
def test_bad_sizes_and_factors_are_refused(factor, shape):
    with pytest.raises(ValueError):
        downsample(np.zeros(shape, np.float32), factor)


def test_supersampled_params_scale_widths_in_pixels_within_their_maximum():
    toon = toon_core.ToonParams(line_width=3, light_smoothing=4)
    twice = supersampled_params(toon, 2)
    assert (twice.line_width, twice.light_smoothing, twice.layers) == (6, 8, toon.layers)
    assert supersampled_params(toon, 4).light_smoothing == 16  # the maximum
    assert supersampled_params(toon_core.ToonParams(line_width=20), 2).line_width == 32
    assert supersampled_params(toon, 1) is toon


def test_a_supersampled_line_is_as_wide_and_anti_aliased():
    """Stylized at 2x with 2x line width and filtered down: as much ink as at 1x, fractional at the edges."""
    small, big = still_life(160, 120), still_life(320, 240)
    params = toon_core.ToonParams(antialias=False, shading="flat")
    ink_small = 1 - toon_core.stylize(small, params)[..., :3].mean(axis=-1)
    ink_big = 1 - downsample(toon_core.stylize(big, supersampled_params(params, 2)), 2)[..., :3].mean(axis=-1)
    assert ink_big.shape == ink_small.shape
    # Mean darkness agrees within 10 % of the one-pixel picture's, and the filtered lines have levels.
    assert abs(ink_big.mean() - ink_small.mean()) < 0.1 * ink_small.mean()
    levels = np.unique(np.round(ink_big[ink_big > 0.02], 2))
    assert len(levels) > 10, levels
