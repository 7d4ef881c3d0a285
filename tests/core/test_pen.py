"""Pen: blank above the white threshold, a line at every band edge below it, closer when darker."""

import numpy as np
import pytest

import toon_core
from toon_core.styles.pen import pen_ink

from synthetic_passes import ramp_passes

WIDTH = 4000


def ink_columns(rgba):
    return np.flatnonzero(np.all(rgba[2, :, :3] == 0, axis=-1))


def test_near_white_stays_blank_and_darker_areas_are_drawn():
    ramp = np.linspace(0.05, 0.95, WIDTH)
    rgba = toon_core.stylize(ramp_passes(WIDTH, low=0.05, high=0.95), "pen", shading="flat", outer_lines=False,
                             antialias=False)  # the original's one-pixel lines
    ink = ink_columns(rgba)
    assert ink.size and ramp[ink].max() < 0.8
    assert np.all(rgba[:, ramp >= 0.8, :3] == 1.0)


@pytest.mark.parametrize("curve, expected_lines", [
    # linear: 1 - I runs over (0.2, 0.95]: bands 10..47, so 37 band edges
    ("linear", 37),
    # square: (1 - I)^2 runs over (0.04, 0.9025]: bands 2..45, so 43 band edges
    ("square", 43),
])
def test_one_line_per_band_edge_along_an_intensity_ramp(curve, expected_lines):
    rgba = toon_core.stylize(ramp_passes(WIDTH, low=0.05, high=0.95), "pen", shading="flat",
                             outer_lines=False, curve=curve, antialias=False)
    ink = ink_columns(rgba)
    assert ink.size == expected_lines
    assert np.all(np.diff(ink) > 1)  # one pixel wide, never solid


def test_square_curve_puts_lines_closer_where_it_is_darker():
    rgba = toon_core.stylize(ramp_passes(WIDTH, low=0.05, high=0.95), "pen", shading="flat", outer_lines=False,
                             antialias=False)
    gaps = np.diff(ink_columns(rgba))
    assert gaps[0] < gaps[-1] / 3  # dark side (left) much denser than the light side
    linear = toon_core.stylize(ramp_passes(WIDTH, low=0.05, high=0.95), "pen", shading="flat",
                               outer_lines=False, curve="linear", antialias=False)
    even = np.diff(ink_columns(linear))
    assert even.max() - even.min() <= 3  # linear: even spacing (88.9 px a band, pixel rounding)


def test_break_threshold_decides_whether_brighter_neighbours_make_ink():
    # two lit (odd-band) intensities side by side: the brighter is 30% brighter
    intensity = np.tile(np.float32([0.3, 0.39]), (3, 2))
    drawable = np.ones_like(intensity, bool)
    lit = dict(layers=2, white_threshold=0.8, curve="linear")  # floor(0.7*2) = floor(0.61*2) = 1: both odd
    assert not pen_ink(intensity, drawable, break_threshold=0.5, **lit).any()  # 30% < 50%: no line
    ink = pen_ink(intensity, drawable, break_threshold=0.2, **lit)  # 30% > 20%: the darker pixels are ink
    assert ink[:, [0, 2]].all() and not ink[:, [1, 3]].any()


def test_pen_is_black_on_white_with_outlines_and_never_solid(synthetic_still_life):
    rgba = toon_core.stylize(synthetic_still_life, "pen", antialias=False)  # whole-pixel ink
    rgb = rgba[..., :3]
    assert set(np.unique(rgb)) <= {0.0, 1.0}
    ink = np.all(rgb == 0, axis=-1)
    fg = synthetic_still_life.foreground
    assert not ink[~fg].any()  # the background stays white
    assert 0.01 < ink[fg].mean() < 0.5  # drawn with lines, not filled
    no_outlines = toon_core.stylize(synthetic_still_life, "pen", outer_lines=False, antialias=False)
    assert np.all(no_outlines[..., :3] == 0, axis=-1).sum() < ink.sum()
