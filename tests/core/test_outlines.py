"""Outer lines on depth jumps and silhouettes, inner lines on creases, the debug colours."""

import numpy as np
import pytest

import toon_core
from toon_core.styles.outlines import inner_lines, outer_lines
from toon_core.synthetic import camera_rays

from synthetic_passes import flat_passes

H, W = 12, 16


def step_depth(near=2.0, far=4.0, column=8):
    depth = np.full((H, W), far, np.float32)
    depth[:, :column] = near
    return depth


def test_a_depth_step_draws_one_line_on_the_nearer_side():
    depth = step_depth()
    lines = outer_lines(depth, np.ones((H, W), bool))
    assert lines[:, 7].all()  # the last near column
    lines[:, 7] = False
    assert not lines.any()  # nothing else: no line on the far side, none at the borders


def test_a_depth_step_facing_the_other_way_still_lands_on_the_nearer_pixel():
    depth = step_depth(near=4.0, far=2.0)  # now the right part is nearer
    lines = outer_lines(depth, np.ones((H, W), bool))
    assert lines[:, 8].all() and lines.sum() == H


def test_silhouettes_are_drawn_on_the_foreground_side_of_every_boundary():
    yy, xx = np.mgrid[:H, :W]
    disc = (yy - 6) ** 2 + (xx - 8) ** 2 <= 16
    depth = np.where(disc, 3.0, 1e10).astype(np.float32)
    lines = outer_lines(depth, disc)
    touching_background = disc & ~(
        np.pad(disc, 1)[:-2, 1:-1] & np.pad(disc, 1)[2:, 1:-1] & np.pad(disc, 1)[1:-1, :-2] & np.pad(disc, 1)[1:-1, 2:]
    )
    assert np.array_equal(lines, touching_background)


def grazing_floor_depth(angle_from_normal_degrees, width=320, height=240):
    """Planar depth of an infinite plane whose normal is at the given angle from the view axis."""
    rays = camera_rays(width, height)
    angle = np.radians(angle_from_normal_degrees)
    normal = np.array([0.0, np.sin(angle), np.cos(angle)], np.float32)
    point = np.array([0.0, 0.0, -5.0], np.float32)
    with np.errstate(divide="ignore"):
        t = (point @ normal) / (rays @ normal)
    depth = np.where(t > 0, t * -rays[..., 2], np.inf).astype(np.float32)
    return depth


def test_a_floor_at_a_grazing_angle_draws_no_outer_lines_across_itself():
    depth = grazing_floor_depth(80.0)
    foreground = np.isfinite(depth) & (depth < 1e9)
    assert foreground.mean() > 0.3
    # the floor's own depth changes a lot from row to row: a plain relative test would draw on it
    with np.errstate(invalid="ignore"):
        rows = depth[1:] / depth[:-1]
    valid = foreground[1:] & foreground[:-1]
    assert np.abs(rows[valid] - 1).max() > 0.02
    lines = outer_lines(depth, foreground)
    interior = foreground.copy()
    interior[[0, -1], :] = interior[:, [0, -1]] = False
    edge_of_floor = foreground & ~np.roll(foreground, -1, 0) | foreground & ~np.roll(foreground, 1, 0)
    assert not (lines & interior & ~edge_of_floor).any()


def test_relative_threshold_is_scale_invariant(synthetic_still_life):
    p = synthetic_still_life
    base = outer_lines(p.depth, p.foreground)
    scaled = outer_lines(p.depth * 100, p.foreground)
    assert base.any() and np.array_equal(base, scaled)


def test_absolute_threshold_is_in_scene_units():
    depth = step_depth(near=2.0, far=2.5)
    everywhere = np.ones((H, W), bool)
    assert outer_lines(depth, everywhere, threshold=0.4, mode="absolute").sum() == H
    assert not outer_lines(depth, everywhere, threshold=0.6, mode="absolute").any()
    # the same jump is 25% of the depth: relative mode draws it at 0.2, not at 0.3
    assert outer_lines(depth, everywhere, threshold=0.2).sum() == H
    assert not outer_lines(depth, everywhere, threshold=0.3).any()


def test_no_wrap_around_at_the_image_borders():
    depth = step_depth(near=1.0, far=5.0, column=1)  # only column 0 is near
    lines = outer_lines(depth, np.ones((H, W), bool))
    assert lines[:, 0].all() and not lines[:, -1].any() and lines.sum() == H
    depth = np.full((H, W), 5.0, np.float32)
    depth[0] = 1.0  # only the top row is near
    lines = outer_lines(depth, np.ones((H, W), bool))
    assert lines[0].all() and not lines[-1].any() and lines.sum() == W


def crease_normals(angle_degrees, column=8):
    """Left part faces the camera, right part is turned by ``angle_degrees`` about Y."""
    normal = np.zeros((H, W, 3), np.float32)
    normal[..., 2] = 1.0
    angle = np.radians(angle_degrees)
    normal[:, column:] = (np.sin(angle), 0.0, np.cos(angle))
    return normal


def test_inner_lines_follow_a_crease_sharper_than_the_threshold():
    everywhere = np.ones((H, W), bool)
    sharp = inner_lines(crease_normals(60), everywhere, threshold=0.8)  # cos 60 = 0.5 < 0.8
    assert sharp[:, 7].all() and sharp.sum() == H
    gentle = inner_lines(crease_normals(30), everywhere, threshold=0.8)  # cos 30 = 0.87
    assert not gentle.any()
    depth = step_depth(near=4.0, far=3.0)  # right side nearer: the line moves there
    assert inner_lines(crease_normals(60), everywhere, depth=depth)[:, 8].all()


def test_debug_paints_outer_red_inner_green_outer_wins():
    depth = step_depth(near=2.0, far=4.0, column=8)
    normal = crease_normals(60, column=4)  # a crease at column 3/4, the step at 7/8
    normal[:, 8:] = crease_normals(60, column=0)[:, 8:]
    passes = flat_passes(depth, normal=normal)
    rgb = toon_core.stylize(passes, "debug", shading="flat")[..., :3]
    assert np.all(rgb[:, 7] == (1, 0, 0))  # depth step (also a normal change): red wins
    assert np.all(rgb[:, 3] == (0, 1, 0))  # crease only: green
    others = np.delete(rgb, [3, 7], axis=1)
    assert not np.any(np.all(others == (1, 0, 0), axis=-1) | np.all(others == (0, 1, 0), axis=-1))


def test_toon_lines_black_outside_darkened_inside():
    depth = step_depth()
    passes = flat_passes(depth, normal=crease_normals(60, column=4))
    rgba = toon_core.stylize(passes, "toon", shading="flat", antialias=False)  # whole-pixel lines
    assert np.all(rgba[:, 7, :3] == 0)
    body = rgba[0, 1, :3]
    assert rgba[:, 3, :3] == pytest.approx(np.broadcast_to(body * 0.3, (H, 3)), abs=1e-6)


@pytest.mark.parametrize("width", [1, 2, 3, 5])
def test_every_line_is_line_width_pixels_wide(width):
    passes = flat_passes(step_depth())
    rgba = toon_core.stylize(passes, "toon", shading="flat", line_width=width, inner_lines=False,
                             antialias=False)
    black = np.all(rgba[..., :3] == 0, axis=-1)
    assert (black[H // 2].sum()) == width  # across the vertical line, away from the ends
    assert black.any(axis=1).all()


@pytest.mark.parametrize("width", [1, 2, 3, 5])
def test_anti_aliased_lines_carry_line_width_pixels_of_ink_a_quarter_pixel_on_the_nearer_side(width):
    passes = flat_passes(step_depth())  # the step lies between columns 7 (near) and 8
    rgba = toon_core.stylize(passes, "toon", shading="flat", line_width=width, inner_lines=False)
    body = rgba[H // 2, 0, 0]
    ink = 1 - rgba[H // 2, :, 0] / body  # 0 on the flat colour, 1 on black
    assert ink.sum() == pytest.approx(width, abs=1e-5)
    centre = (ink * np.arange(W)).sum() / ink.sum()
    assert centre == pytest.approx(7.5 - 0.25, abs=1e-5)
    assert ((ink > 0) & (ink < 1)).sum() == 2  # soft on both sides, solid between
    assert np.all(rgba[:, :, :3] == rgba[H // 2, :, :3]), "the same in every row"


def test_line_pairs_say_which_pairs_they_cross_and_anti_aliasing_gives_the_same_coverage_from_them():
    from toon_core.styles import antialias
    from toon_core.styles.outlines import inner_line_pairs, outer_line_pairs, silhouette_pairs
    from toon_core.synthetic import sphere_on_floor

    passes = sphere_on_floor(160, 96, noise_seed=3)
    fg = passes.foreground
    silhouettes = silhouette_pairs(fg)
    for axis in (0, 1):
        a, b = (fg[:-1], fg[1:]) if axis == 0 else (fg[:, :-1], fg[:, 1:])
        assert np.array_equal(silhouettes[axis], np.flatnonzero(a ^ b)) and silhouettes[axis].size > 50
    outer = outer_line_pairs(passes.depth, fg, identities=(passes.object_id,))
    inner = inner_line_pairs(passes.normal, fg, depth=passes.depth, threshold=0.95)
    assert outer_line_pairs(passes.depth, fg, identities=(passes.object_id,), silhouettes=silhouettes).keys() == {0, 1}
    for pairs in (outer, inner):
        for axis in (0, 1):
            assert np.array_equal(pairs.crossed[axis], np.flatnonzero(pairs[axis][0] | pairs[axis][1]))
        for width in (1, 2):
            given = antialias.line_coverage(fg.shape, pairs, width, crossed=pairs.crossed)
            assert given.max() > 0.5 and np.array_equal(given, antialias.line_coverage(fg.shape, dict(pairs), width))
    assert np.array_equal(antialias.foreground_coverage(fg, silhouettes=silhouettes), antialias.foreground_coverage(fg))
