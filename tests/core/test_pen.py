"""Pen: blank above the white threshold, a line at every band edge below it, closer when darker."""

import numpy as np
import pytest

import toon_core
from toon_core.styles.pen import pen_ink

from synthetic_passes import flat_passes, grey_for_intensity, ramp_passes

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


# Anti-aliased (the default): the lines where the shading crosses each band edge, between the pixels.

def line_centres_and_ink(ink, levels):
    """Per band edge inside a ramp row: (where the level crosses it, centroid of the ink around it, ink)."""
    columns = np.arange(ink.size)
    rows = []
    for n in range(int(np.ceil(levels.min())), int(np.floor(levels.max())) + 1):
        x = np.interp(n, levels[::-1], columns[::-1])  # the levels fall from left to right
        if 5 < x < ink.size - 6:
            near = slice(int(x) - 4, int(x) + 5)
            rows.append((x, (ink[near] * columns[near]).sum() / ink[near].sum(), ink[near].sum()))
    return np.array(rows)


@pytest.mark.parametrize("width", [1, 2])
def test_antialiased_lines_lie_where_the_shading_crosses_each_band_edge(width):
    low, high, size = 0.2, 0.79, 400  # linear curve: level = 50 (1 - I), a band every 13.6 px
    ramp = ramp_passes(size, low=low, high=high)
    levels = 50 * (1 - np.linspace(low, high, size))
    options = dict(shading="flat", outer_lines=False, curve="linear", line_width=width)
    smooth = line_centres_and_ink(1 - toon_core.stylize(ramp, "pen", **options)[2, :, 0], levels)
    assert len(smooth) == 29
    np.testing.assert_allclose(smooth[:, 1], smooth[:, 0], atol=0.02)  # centred on the crossing
    np.testing.assert_allclose(smooth[:, 2], width, rtol=0.01)  # width pixels of ink across it
    whole = line_centres_and_ink(1 - toon_core.stylize(ramp, "pen", antialias=False, **options)[2, :, 0], levels)
    assert np.abs(whole[:, 1] - whole[:, 0]).max() > 0.5  # the original's: on a whole pixel, off by up to one


def test_antialiased_lines_closer_than_two_pixels_keep_one_line_width_of_ink_each():
    # 200 layers over a linear ramp: a band edge every 2.01 px; 126 of them in the middle 253 columns
    low, high, size = 0.05, 0.75, 283
    levels = 200 * (1 - np.linspace(low, high, size))
    rgba = toon_core.stylize(ramp_passes(size, low=low, high=high), "pen", shading="flat", outer_lines=False,
                             curve="linear", layers=200)
    ink = 1 - rgba[1:3, 15:-15, 0]
    edges = np.floor(levels[14]) - np.floor(levels[-16])
    np.testing.assert_allclose(ink.sum(axis=1), edges, atol=1)
    assert ink.max() > 0.9 and ink.min() < 0.1  # lines with paper between, not a flat grey


def test_antialiased_lines_stay_off_the_white_border():
    # square curve, 50 layers: I = 0.8 is level 2 exactly, the border of the blank area; the
    # original draws no line there (the lighter side of that band edge is blank): the first is level 3
    low, high, size = 0.7, 0.9, 400
    intensity = np.linspace(low, high, size)
    rgba = toon_core.stylize(ramp_passes(size, low=low, high=high), "pen", shading="flat", outer_lines=False)
    ink = 1 - rgba[2, :, 0]
    first = 1 - np.sqrt(3 / 50)  # level 3, I = 0.755
    assert np.all(ink[intensity > first + 0.005] == 0)
    assert ink[np.abs(intensity - first) < 0.005].sum() == pytest.approx(1, rel=0.01)


@pytest.mark.parametrize("left, right, original_inks", [
    (0.315, 0.545, True),  # bands 23 (odd) and 10 (even): the original inks the even side's pixel
    (0.30, 0.59, False),  # bands 24 and 8, both even: the original draws nothing
])
def test_a_step_of_the_shading_is_one_continuous_line(left, right, original_inks):
    size = 60
    intensity = np.where(np.arange(size) < size // 2, left, right).astype(np.float32)[None].repeat(9, axis=0)
    passes = flat_passes(np.full((9, size), 5.0), albedo=grey_for_intensity(intensity))
    whole = toon_core.stylize(passes, "pen", shading="flat", outer_lines=False, antialias=False)[..., 0]
    ink = 1 - toon_core.stylize(passes, "pen", shading="flat", outer_lines=False)[..., 0]
    assert (whole[4] == 0).sum() == (1 if original_inks else 0)  # the original's parity rule
    # anti-aliased: the band edges the step crosses are one line's ink per row, on the darker side,
    # whatever the bands' parity (along a crease whose bands vary the original's line is dotted)
    np.testing.assert_allclose(ink[2:-2].sum(axis=1), 1, rtol=0.02)
    assert ink[2:-2, : size // 2].sum() > ink[2:-2, size // 2:].sum()  # the left is darker
    assert not ink[:, : size // 2 - 2].any() and not ink[:, size // 2 + 2:].any()


def test_a_crease_whose_bands_vary_along_it_is_not_dotted():
    # a cube's edge: a white top face beside a front face whose shade changes along the edge
    height, size = 40, 60
    front = np.linspace(0.5, 0.7, height, dtype=np.float32)[:, None]
    intensity = np.where(np.arange(size)[None, :] < size // 2, np.float32(0.9), front).astype(np.float32)
    passes = flat_passes(np.full((height, size), 5.0), albedo=grey_for_intensity(intensity))
    near_edge = slice(size // 2 - 2, size // 2 + 2)
    ink = 1 - toon_core.stylize(passes, "pen", shading="flat", outer_lines=False)[..., 0]
    assert ink[2:-2, near_edge].sum(axis=1).min() >= 0.95  # every row of the edge inked
    # the original marks the edge only where the front face's band is odd: a dotted line
    original = 1 - toon_core.stylize(passes, "pen", shading="flat", outer_lines=False, antialias=False)[..., 0]
    assert np.count_nonzero(original[2:-2, near_edge].sum(axis=1) == 0) > 5


def test_antialiased_lines_closer_than_their_width_leave_the_lit_bands_paper():
    # 600 layers over a linear ramp: 1.5 bands a pixel; the dark bands fill, the lit ones stay half paper
    low, high, size = 0.05, 0.75, 281
    rgba = toon_core.stylize(ramp_passes(size, low=low, high=high), "pen", shading="flat", outer_lines=False,
                             curve="linear", layers=600)
    ink = 1 - rgba[1:3, 10:-10, 0]
    assert ink.mean() == pytest.approx(0.75, abs=0.02)
    sparse = toon_core.stylize(ramp_passes(size, low=low, high=high), "pen", shading="flat", outer_lines=False,
                               curve="linear", layers=100, line_width=2)  # 0.25 bands a pixel: 0.5 of ink
    assert (1 - sparse[1:3, 10:-10, 0]).mean() == pytest.approx(0.5, abs=0.02)


def shaded_disc(shift, size=128, radius=50.3):
    """A flat disc moved right by ``shift`` pixels, shaded darkest at its centre (intensity 0.15 + 0.7 r^2)."""
    yy, xx = np.mgrid[:size, :size].astype(np.float32) + 0.5
    r2 = ((xx - size / 2 - shift) ** 2 + (yy - size / 2 - 0.23) ** 2) / radius ** 2
    depth = np.where(r2 < 1, 5.0, 1e10).astype(np.float32)
    return flat_passes(depth, albedo=grey_for_intensity(np.clip(0.15 + 0.7 * r2, 0, 1)))


def test_hatching_on_a_disc_moved_by_half_a_pixel_moves_with_it():
    def ink(shift, antialias=True):
        return 1 - toon_core.stylize(shaded_disc(shift), "pen", shading="flat", outer_lines=False,
                                     antialias=antialias)[..., 0]

    def popping_share(before, after):  # pixels whose ink jumps by more than half, over the inked ones
        return (np.abs(after - before) > 0.5).sum() / (before > 0.25).sum()

    assert popping_share(ink(0.0, False), ink(0.5, False)) > 0.5  # the original's lines pop from pixel to pixel
    still, half, quarter = ink(0.0), ink(0.5), ink(0.25)
    assert popping_share(still, half) < 0.03
    assert popping_share(still, quarter) < 0.01
    totals = np.array([still.sum(), quarter.sum(), half.sum()])
    assert np.ptp(totals) < 0.005 * totals.mean()  # the amount of ink does not flicker
