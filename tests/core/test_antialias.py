"""Anti-aliased lines and silhouettes: measured against 4x supersampled one-pixel lines."""

import numpy as np
import pytest

import toon_core
from toon_core.colour import LUMINANCE_WEIGHTS
from toon_core.styles.stylize import FrameWork
from toon_core.synthetic import still_life

from synthetic_passes import flat_passes

SCALE = 4


def luminance(rgba):
    return rgba[..., :3] @ LUMINANCE_WEIGHTS


@pytest.fixture(scope="module")
def scenes():
    return still_life(240, 160), still_life(240 * SCALE, 160 * SCALE)


def near_lines(passes, width):
    """Pixels within 2 px of an outer or inner line (the one-pixel lines of the debug view)."""
    rgb = toon_core.stylize(passes, "debug", antialias=False, line_width=width)[..., :3]
    line = np.all(rgb == (1, 0, 0), -1) | np.all(rgb == (0, 1, 0), -1)
    padded = np.pad(line, 2)
    height, width_px = line.shape
    return np.any([padded[dy:dy + height, dx:dx + width_px] for dy in range(5) for dx in range(5)], axis=0)


@pytest.mark.parametrize("style, width, overrides", [
    ("toon", 1, {}),
    ("toon", 2, {}),
    ("pen", 1, {}),
    ("pen", 2, {}),
    ("pen", 1, {"layers": 10}),
    ("sketch", 1, {"outer_lines": True, "inner_lines": True}),
    ("sketch", 1, {"outer_lines": False, "inner_lines": False}),
])
def test_lines_are_closer_to_a_supersampled_reference_than_one_pixel_lines(scenes, style, width, overrides):
    small, large = scenes
    params = toon_core.preset(style, line_width=width, **overrides)
    # the reference: the original one-pixel lines at 4x the resolution, 4x as wide, averaged over 4x4 blocks
    reference = toon_core.stylize(large, params.replace(
        antialias=False, line_width=width * SCALE, light_smoothing=min(16, params.light_smoothing * SCALE)))
    height, width_px = small.shape
    reference = luminance(reference).reshape(height, SCALE, width_px, SCALE).mean(axis=(1, 3))
    near = near_lines(small, width)
    error = {aa: np.abs(luminance(toon_core.stylize(small, params.replace(antialias=aa))) - reference)[near].mean()
             for aa in (False, True)}
    assert error[True] <= 0.6 * error[False], error


def half_plane(angle_degrees, size=120):
    """Passes of a card covering one side of a straight edge through the middle, at ``angle_degrees``."""
    angle = np.radians(angle_degrees)
    yy, xx = np.mgrid[:size, :size].astype(np.float32) + 0.5
    side = (xx - size / 2) * np.sin(angle) + (yy - size / 2) * np.cos(angle) - 0.31
    length = (size - 40) / max(abs(np.cos(angle)), abs(np.sin(angle)))  # of the edge inside [20, size - 20)^2
    return flat_passes(np.where(side > 0, 3.0, 1e10).astype(np.float32)), length


def outer_coverage(passes, **params):
    return FrameWork(passes).outer(toon_core.ToonParams(**params)).astype(np.float32)


@pytest.mark.parametrize("angle", [0, 10, 27, 45, 63, 80])
@pytest.mark.parametrize("width", [1, 2, 3])
def test_a_silhouette_line_carries_line_width_of_ink_at_every_angle(angle, width):
    passes, length = half_plane(angle)
    ink = outer_coverage(passes, line_width=width)[20:-20, 20:-20].sum() / length
    assert ink == pytest.approx(width, rel=0.05)
    if angle == 45 and width == 1:  # one-pixel lines read lighter on diagonals
        assert outer_coverage(passes, line_width=1, antialias=False)[20:-20, 20:-20].sum() / length < 0.75


@pytest.mark.parametrize("angle", [27, 45, 63])
def test_diagonal_lines_are_continuous_not_pixels_touching_at_corners(angle):
    passes, _ = half_plane(angle)
    inked = outer_coverage(passes)[20:-20, 20:-20] >= 0.25
    assert four_connected_pieces(inked) == 1
    whole = outer_coverage(passes, antialias=False)[20:-20, 20:-20] > 0
    assert four_connected_pieces(whole) > 10 or angle != 45  # one-pixel lines: pixels touching at corners


def four_connected_pieces(mask):
    """Number of 4-connected pieces of a small mask."""
    labels = np.where(mask, np.arange(mask.size).reshape(mask.shape), -1)
    while True:
        padded = np.pad(labels, 1, constant_values=-1)
        best = labels.copy()
        for dy, dx in ((0, 1), (2, 1), (1, 0), (1, 2)):
            neighbour = padded[dy:dy + mask.shape[0], dx:dx + mask.shape[1]]
            best = np.where(mask & (neighbour >= 0), np.maximum(best, neighbour), best)
        if np.array_equal(best, labels):
            return len(np.unique(labels[mask]))
        labels = best


def disc(shift, *, size=96, radius=30.3, coverage=False):
    """A flat disc moved right by ``shift`` pixels; with ``coverage`` its alpha is the pixels' covered area."""
    yy, xx = np.mgrid[:size, :size].astype(np.float32)
    sub = (np.arange(8, dtype=np.float32) + 0.5) / 8
    inside = np.zeros((size, size), np.float32)
    for oy in sub:
        for ox in sub:
            dx, dy = xx + ox - (size / 2 + shift), yy + oy - size / 2 - 0.23
            inside += dx * dx + dy * dy < radius * radius
    inside /= 64
    centre = ((xx + 0.5 - size / 2 - shift) ** 2 + (yy + 0.5 - size / 2 - 0.23) ** 2) < radius * radius
    alpha = inside if coverage else centre.astype(np.float32)
    depth = np.where(alpha >= 0.5, 5.0, 1e10).astype(np.float32)
    return flat_passes(depth, alpha=alpha)


def popping_share(ink_before, ink_after):
    """Share of the line's pixels whose ink jumps by more than half (a box-filtered line moved by
    half a pixel changes no pixel by more than half)."""
    return (np.abs(ink_after - ink_before) > 0.5).sum() / (ink_before > 0.25).sum()


@pytest.mark.parametrize("coverage", [False, True])
def test_a_disc_moved_by_half_a_pixel_changes_its_line_smoothly(coverage):
    before, after = (outer_coverage(disc(shift, coverage=coverage)) for shift in (0.0, 0.5))
    whole = [outer_coverage(disc(shift, coverage=coverage), antialias=False) for shift in (0.0, 0.5)]
    assert popping_share(*whole) > 0.6  # one-pixel lines: most of the line pops to other pixels
    assert popping_share(before, after) < 0.25
    quarter = outer_coverage(disc(0.25, coverage=coverage))
    assert popping_share(before, quarter) < 0.06
    totals = np.array([ink.sum() for ink in (before, quarter, after)])
    assert np.ptp(totals) < 0.01 * totals.mean()  # no flicker of the amount of ink
    assert totals.mean() == pytest.approx(2 * np.pi * 30.3, rel=0.02)  # one pixel of ink along the outline


def test_pen_ink_on_a_moving_disc_changes_smoothly():
    def ink(shift, antialias=True):
        return 1 - toon_core.stylize(disc(shift), "pen", shading="flat", antialias=antialias)[..., 0]
    assert popping_share(ink(0.0, False), ink(0.5, False)) > 0.6
    assert popping_share(ink(0.0), ink(0.5)) < 0.25


def test_debug_lines_stay_pure_red_and_green():
    passes = still_life(160, 120)
    smooth = toon_core.stylize(passes, "debug")[..., :3]
    whole = toon_core.stylize(passes, "debug", antialias=False)[..., :3]
    for colour in ((1, 0, 0), (0, 1, 0)):
        np.testing.assert_array_equal(np.all(smooth == colour, -1), np.all(whole == colour, -1))
    assert np.all(smooth == (1, 0, 0), -1).sum() > 100


def test_transparent_alpha_follows_the_alpha_pass_at_silhouettes():
    passes = disc(0.3, coverage=True)
    alpha = passes.alpha
    assert len(np.unique(alpha)) > 20
    bare = toon_core.stylize(passes, "toon", shading="flat", transparent=True, outer_lines=False, inner_lines=False)
    np.testing.assert_allclose(bare[..., 3], alpha, atol=1e-6)
    edge = (alpha > 0) & (alpha < 1)
    colour = np.broadcast_to(bare[48, 48, :3], (edge.sum(), 3))
    np.testing.assert_allclose(bare[edge][:, :3], colour, atol=1e-5)  # the disc's own colour, straight alpha
    lined = toon_core.stylize(passes, "toon", shading="flat", transparent=True)
    assert np.all(lined[..., 3] >= alpha - 1e-6)
    assert len(np.unique(np.round(lined[..., 3], 3))) > 20


def test_the_white_background_blends_with_the_silhouette_coverage():
    passes = disc(0.3, coverage=True)
    rgb = toon_core.stylize(passes, "toon", shading="flat", outer_lines=False, inner_lines=False)[..., 0]
    body = rgb[48, 48]
    np.testing.assert_allclose(rgb, body * passes.alpha + 1 - passes.alpha, atol=1e-5)


def test_silhouette_positions_follow_the_alpha_of_both_pixels_of_a_pair():
    from toon_core.styles.antialias import silhouette_positions_at

    foreground = np.zeros((3, 6), bool)
    foreground[:, :3] = True  # the foreground on the left; the pairs (y, 2)-(y, 3) cross the silhouette
    alpha = np.where(foreground, np.float32(1), np.float32(0)).astype(np.float32)
    alpha[:, 3] = 0.3  # the background pixel 30 % covered: the edge 0.8 px from the foreground's centre
    at = silhouette_positions_at(foreground, alpha)
    across = np.array([2, 7, 12])  # flat pair indices along axis 1 of the pairs (y, 2)-(y, 3), 5 pairs a row
    np.testing.assert_allclose(at(1, across), 0.3, atol=1e-6)  # 0.3 px past the midpoint, towards the second
    np.testing.assert_array_equal(at(1, np.array([0, 3, 4])), 0)  # pairs inside or outside: no offset
    flipped = silhouette_positions_at(foreground[:, ::-1].copy(), alpha[:, ::-1].copy())
    np.testing.assert_allclose(flipped(1, np.array([2, 7, 12])), -0.3, atol=1e-6)  # the second pixel is the foreground
