"""Inner lines with hysteresis: a crease of constant angle is one unbroken line, smooth surfaces draw none."""

import numpy as np
import pytest

import toon_core
from toon_core.styles.hysteresis import connected_to_seeds
from toon_core.styles.outlines import inner_lines, weak_threshold

from synthetic_passes import flat_passes


def flood_fill(seeds, allowed):
    """Reference: grow the seeds through 8-neighbours within ``allowed`` until nothing changes."""
    height, width = allowed.shape
    reached = seeds & allowed
    while True:
        padded = np.pad(reached, 1)
        grown = reached.copy()
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                grown |= padded[1 + dy:height + 1 + dy, 1 + dx:width + 1 + dx]
        grown &= allowed
        if np.array_equal(grown, reached):
            return reached
        reached = grown


def test_connected_to_seeds_is_exact_on_random_masks():
    rng = np.random.default_rng(7)
    for _ in range(100):
        allowed = rng.random((30, 41)) < rng.uniform(0.2, 0.65)
        seeds = rng.random((30, 41)) < 0.03
        np.testing.assert_array_equal(connected_to_seeds(seeds, allowed), flood_fill(seeds, allowed))
    snake = np.zeros((40, 40), bool)  # one long path: exact however far the seed is
    snake[::2] = True
    snake[1::4, -1] = snake[3::4, 0] = True
    seed = np.zeros_like(snake)
    seed[0, 0] = True
    assert np.array_equal(connected_to_seeds(seed, snake), snake)


def rounded_crease(angle_degrees, *, height=200, width=120, slope=0.37, bevel=1.4):
    """Normals of a card that turns by ``angle_degrees`` about a slanted line, over a bevel ``bevel`` px wide.

    The turn between neighbouring pixels across the crease depends on where the
    crease falls between them, so it changes along the line: close to the
    threshold, a plain test flips on and off.
    """
    yy, xx = np.mgrid[:height, :width].astype(np.float32)
    across = xx - (width / 3 + slope * yy)  # signed distance along x to the crease line
    turn = np.radians(angle_degrees) * np.clip(across / bevel + 0.5, 0, 1)
    normal = np.stack([np.sin(turn), np.zeros_like(turn), np.cos(turn)], -1).astype(np.float32)
    return normal, across


def crease_measures(mask, across):
    """(share of rows inked within 1.5 px of the crease, number of 8-connected pieces)."""
    near = np.abs(across) <= 1.5
    rows = (mask & near).any(axis=1)[5:-5]
    pieces, left = 0, mask & near
    while left.any():
        seed = np.zeros_like(left)
        seed.reshape(-1)[np.flatnonzero(left)[0]] = True
        left &= ~connected_to_seeds(seed, left)
        pieces += 1
    return rows.mean(), pieces


@pytest.mark.parametrize("angle", [52.0, 56.0, 64.0])
def test_a_crease_of_constant_angle_draws_one_unbroken_line(angle):
    normal, across = rounded_crease(angle)
    fg = np.ones(across.shape, bool)
    strong = 0.8  # cos 37 degrees: the turn across the bevel hovers around it
    plain = inner_lines(normal, fg, threshold=strong)
    inked, pieces = crease_measures(plain, across)
    assert inked < 0.95 and pieces > 10, "without hysteresis the line is dashed here"
    continued = inner_lines(normal, fg, threshold=strong, continue_threshold=weak_threshold(strong, 0.6))
    inked, pieces = crease_measures(continued, across)
    assert inked >= 0.95 and pieces == 1
    assert not (continued & (np.abs(across) > 2)).any(), "nothing away from the crease"


def test_the_styles_draw_the_crease_whole_through_their_parameters():
    normal, across = rounded_crease(54.0)
    passes = flat_passes(np.full(across.shape, 4.0, np.float32), normal=normal)
    green = lambda rgb: np.all(rgb == (0, 1, 0), -1)
    default = green(toon_core.stylize(passes, "debug", shading="flat")[..., :3])
    off = green(toon_core.stylize(passes, "debug", shading="flat", inner_hysteresis=1.0)[..., :3])
    assert crease_measures(default, across)[0] >= 0.95
    assert crease_measures(off, across)[0] < crease_measures(default, across)[0]


def test_smooth_surfaces_that_never_reach_the_strong_threshold_draw_nothing():
    # a cylinder turning 30 degrees per pixel: every pair passes the weak threshold (22 degrees), none the strong
    height, width = 40, 6
    turn = np.radians(30.0) * (np.arange(width) - width / 2 + 0.5)
    normal = np.zeros((height, width, 3), np.float32)
    normal[..., 0], normal[..., 2] = np.sin(turn), np.cos(turn)
    fg = np.ones((height, width), bool)
    assert not inner_lines(normal, fg, threshold=0.8, continue_threshold=weak_threshold(0.8, 0.6)).any()
    assert inner_lines(normal, fg, threshold=0.9).any(), "a stricter strong threshold does draw it"


def test_a_continued_line_stays_thin_beside_a_gently_curved_band():
    # a strong crease (45 degrees) at column 10, then a band turning 25 degrees per pixel (weak, not strong)
    height, width = 30, 30
    turn = np.zeros(width, np.float32)
    turn[10:] = 45.0
    turn[11:17] = 45.0 + 25.0 * np.arange(1, 7)
    turn[17:] = turn[16]
    angle = np.radians(turn)
    normal = np.zeros((height, width, 3), np.float32)
    normal[..., 0], normal[..., 2] = np.sin(angle), np.cos(angle)
    fg = np.ones((height, width), bool)
    lines = inner_lines(normal, fg, threshold=0.8, continue_threshold=weak_threshold(0.8, 0.6))
    assert lines[:, 9:11].any(axis=1).all()  # the crease
    assert lines.sum(axis=1).max() <= 2, "the band's pairs are not all continued"
