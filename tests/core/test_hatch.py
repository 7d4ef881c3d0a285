"""Hatch: ink follows the tone, cross-hatching in the darks, strokes anchored to the surfaces.

Measured on analytic passes: camera-facing walls seen by an explicit pinhole
camera (worldToCamera and worldToNDC, as the pass writer stores them).
"""

import math

import numpy as np
import pytest

import toon_core
from toon_core import camera
from toon_core.colour import srgb_decode, srgb_encode
from toon_core.synthetic import sphere_on_floor, still_life
from toon_core.styles import hatch
from toon_core.styles.params import HatchParams
from toon_core.styles.stylize import FrameWork

from hatch_measures import dominant_period, off_lattice_share, stroke_directions as directions, stroke_spacing
from synthetic_passes import grey_for_intensity

WIDTH, HEIGHT = 256, 192
FOV = 50.0
FOCAL = (WIDTH / 2) / math.tan(math.radians(FOV) / 2)  # px
NO_LINES = dict(outer_lines=False, inner_lines=False, object_lines=False, shading="flat")


def wall(intensity, *, depth=4.0, camera_x=0.0, size=(WIDTH, HEIGHT), patches=None):
    """Passes of a wall at ``depth`` facing a camera at (camera_x, 0, 0) that looks down -Z.

    ``intensity`` is the flat-shaded display intensity everywhere, or ``patches``
    gives (H, W) intensities.
    """
    width, height = size
    location = np.eye(4)
    location[0, 3] = camera_x
    world_to_camera, world_to_ndc = camera.openexr_matrices(
        location, camera.perspective_projection(width, height, fov_degrees=FOV))
    normal = np.zeros((height, width, 3), np.float32)
    normal[..., 2] = 1.0
    tone = np.full((height, width), intensity, np.float32) if patches is None else patches
    return toon_core.Passes(
        depth=np.full((height, width), depth, np.float32), normal=normal,
        albedo=grey_for_intensity(tone), world_to_camera=world_to_camera, world_to_ndc=world_to_ndc,
    )


def ink_of(passes, **params):
    rgba = toon_core.stylize(passes, "hatch", **{**NO_LINES, **params})
    return 1.0 - rgba[..., 0]


def inside(image, margin=16):
    return image[margin:-margin, margin:-margin]


# --------------------------------------------------------------------------
# Tone


@pytest.mark.parametrize("anchor", ["surface", "screen"])
def test_coverage_follows_the_tone_on_flat_patches(anchor):
    levels = np.round(np.arange(0.1, 0.95, 0.1), 2)
    coverage = np.array([inside(ink_of(wall(level), anchor=anchor)).mean() for level in levels])
    assert np.all(np.diff(coverage) <= 1e-6), dict(zip(levels, coverage.round(3)))
    assert np.all(coverage[levels >= 0.8] == 0)
    assert coverage[levels == 0.2][0] >= 0.35
    assert coverage[levels == 0.6][0] <= 0.25
    # and close to what the tone asks for (crossing strokes cover 1 - prod(1 - c))
    target = hatch.tone_darkness(levels.astype(np.float32))
    np.testing.assert_allclose(coverage, target, atol=0.04)


def test_coverage_follows_a_gradient_of_tone():
    """Along a ramp of intensity the local coverage stays near the flat-patch value."""
    ramp = np.linspace(0.05, 0.85, WIDTH, dtype=np.float32)[None, :].repeat(HEIGHT, axis=0)
    ink = ink_of(wall(None, patches=ramp))
    window = 24
    for start in range(16, WIDTH - 16 - window, window):
        local = ink[16:-16, start:start + window].mean()
        target = hatch.tone_darkness(ramp[0, start:start + window]).mean()
        assert abs(local - target) <= 0.06, (ramp[0, start], local, target)


def test_tone_and_direction_split():
    darkness = hatch.tone_darkness(np.linspace(0, 1, 101, dtype=np.float32))
    first, second, third = hatch.direction_coverages(darkness)
    union = 1 - (1 - first) * (1 - second) * (1 - third)
    np.testing.assert_allclose(union, darkness, atol=1e-5)
    intensity = np.linspace(0, 1, 101)
    assert np.all(second[intensity >= 0.55] == 0) and np.all(second[intensity < 0.54] > 0)
    assert np.all(third[intensity >= 0.3] == 0) and np.all(third[intensity < 0.29] > 0)
    for c in (first, second, third):
        assert np.all(np.diff(c) <= 1e-7)  # each direction thins as the tone brightens


def test_sorted_coverages_are_the_general_ones():
    intensity = np.sort(np.random.default_rng(3).uniform(0, 0.8, 5000).astype(np.float32))
    darkness = hatch.tone_darkness(intensity)
    runs = (int((intensity < 0.3).sum()), int((intensity < 0.55).sum()))
    fast = hatch.sorted_direction_coverages(darkness, runs)
    slow = hatch.direction_coverages(darkness)
    np.testing.assert_allclose(fast[0], slow[0], atol=2e-6)
    np.testing.assert_allclose(fast[1], slow[1][:runs[1]], atol=2e-6)
    np.testing.assert_allclose(fast[2], slow[2][:runs[0]], atol=2e-6)
    assert not slow[1][runs[1]:].any() and not slow[2][runs[0]:].any()


# --------------------------------------------------------------------------
# Strokes


@pytest.mark.parametrize("anchor", ["surface", "screen"])
def test_one_stroke_direction_in_light_tones_and_crossing_ones_in_the_darks(anchor):
    light = directions(inside(ink_of(wall(0.65), anchor=anchor)))
    assert len(light) == 1 and abs(light[0] - 45.0) <= 5, light
    dark = directions(inside(ink_of(wall(0.2), anchor=anchor)))
    assert len(dark) >= 2, dark
    assert any(abs(a - 135.0) <= 5 for a in dark), dark


def test_a_flat_light_wall_is_a_clean_lattice():
    assert off_lattice_share(inside(ink_of(wall(0.65)))) < 0.01


def test_the_angle_parameter_turns_the_strokes():
    found = directions(inside(ink_of(wall(0.65), angle=-20.0)))
    assert len(found) == 1 and abs(found[0] - 160.0) <= 5, found


def runs_along_columns(mask):
    """Lengths of vertical runs of True."""
    padded = np.pad(mask, ((1, 1), (0, 0))).astype(np.int8)
    edges = np.diff(padded, axis=0)
    starts = np.argwhere(edges == 1)
    stops = np.argwhere(edges == -1)
    order_a = np.lexsort((starts[:, 0], starts[:, 1]))
    order_b = np.lexsort((stops[:, 0], stops[:, 1]))
    return stops[order_b, 0] - starts[order_a, 0]


@pytest.mark.parametrize("anchor", ["surface", "screen"])
@pytest.mark.parametrize("angle", [45.0, 0.0])
def test_strokes_are_thin_outside_cross_hatching(anchor, angle):
    """line_width=1: no ink run across a stroke longer than 3 px where only one direction is drawn."""
    ramp = np.linspace(0.555, 0.8, WIDTH, dtype=np.float32)[None, :].repeat(HEIGHT, axis=0)
    ink = inside(ink_of(wall(None, patches=ramp), anchor=anchor, angle=angle, line_width=1))
    assert ink.mean() > 0.05  # there are strokes
    across = runs_along_columns(ink > 0.5) * abs(math.cos(math.radians(angle)))
    assert across.max() <= 3.0, across.max()


def test_strokes_are_anti_aliased():
    ink = inside(ink_of(wall(0.56)))  # one direction, strokes about 1.7 px wide
    partial = (ink > 0.05) & (ink < 0.95)
    assert partial.mean() > 0.05 and (ink > 0.95).mean() > 0.02


# --------------------------------------------------------------------------
# Anchored to the surfaces


def shift_score(before, after, k):
    """Share of ink pixels of ``before`` that reappear k px to the left in ``after``."""
    a = inside(before, 24) > 0.5
    b = inside(np.roll(after, k, axis=1), 24) > 0.5  # after[:, c - k] lined up with before[:, c]
    return (a & b).sum() / a.sum()


@pytest.mark.parametrize("k", [3, 5, 12])
@pytest.mark.parametrize("tone", [0.65, 0.2])
def test_strokes_move_with_the_wall_when_the_camera_pans(k, tone):
    depth = 4.0
    step = k * depth / FOCAL  # moves the wall k px to the left
    before, after = ink_of(wall(tone, depth=depth)), ink_of(wall(tone, depth=depth, camera_x=step))
    assert shift_score(before, after, k) >= 0.85
    screen = shift_score(ink_of(wall(tone, depth=depth), anchor="screen"),
                         ink_of(wall(tone, depth=depth, camera_x=step), anchor="screen"), k)
    if k == 5 and tone > 0.55:  # half a period across 45-degree strokes 7 px apart: they stay put
        assert screen < 0.3


def yawed_wall(tone, yaw_degrees, *, depth=4.0, size=(WIDTH, HEIGHT)):
    """Passes of the wall z = -depth (normal +Z) seen by a camera at the origin turned by ``yaw_degrees`` about Y."""
    width, height = size
    c, s = math.cos(math.radians(yaw_degrees)), math.sin(math.radians(yaw_degrees))
    location = np.eye(4)
    location[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    world_to_camera, world_to_ndc = camera.openexr_matrices(
        location, camera.perspective_projection(width, height, fov_degrees=FOV))
    ax, _, ay, _ = (np.broadcast_to(k, (height, width)) for k in
                    camera.unprojection_coefficients((height, width), world_to_camera, world_to_ndc))
    rotation = np.linalg.inv(world_to_camera.astype(np.float64))[:3, :3]  # camera -> world (rows)
    ray_z = ax * rotation[0, 2] + ay * rotation[1, 2] + rotation[2, 2]  # world z per unit of planar depth
    normal = np.zeros((height, width, 3), np.float32)
    normal[..., 2] = 1.0
    return toon_core.Passes(
        depth=(-depth / ray_z).astype(np.float32), normal=normal,
        albedo=grey_for_intensity(np.full((height, width), tone, np.float32)),
        world_to_camera=world_to_camera, world_to_ndc=world_to_ndc,
    )


def reprojection_score(before_passes, before, after_passes, after):
    """Share of ink pixels of ``before`` whose wall point lands (within 0.15 px of a pixel centre) on ink in ``after``."""
    world = camera.unproject_depth_to_world(before_passes.depth, before_passes.world_to_camera,
                                            before_passes.world_to_ndc)
    pixel = camera.ndc_to_pixel(camera.world_to_ndc_points(world, after_passes.world_to_ndc), before.shape)
    target = np.rint(pixel).astype(int)
    height, width = before.shape
    inside_after = ((target[..., 0] >= 24) & (target[..., 0] < height - 24)
                    & (target[..., 1] >= 24) & (target[..., 1] < width - 24))
    centred = np.all(np.abs(pixel - target) <= 0.15, axis=-1)
    chosen = (before > 0.5) & inside_after & centred
    rows, cols = target[chosen].T
    # (0.35 after: a turn changes the surface's depth and slant a little, so the level of detail's
    # faded strokes may thin by a few %: still there, no longer over half the pixel)
    return float((after[rows, cols] > 0.35).mean()), int(chosen.sum())


@pytest.mark.parametrize("yaw", [1.0, 3.0, -2.0, 10.0])
@pytest.mark.parametrize("tone", [0.65, 0.2])
def test_strokes_stay_on_the_wall_when_the_camera_turns(yaw, tone):
    """A pan (the camera turned about its vertical axis): the strokes, their direction too, stay on the wall."""
    before_passes, after_passes = yawed_wall(tone, 0.0), yawed_wall(tone, yaw)
    score, count = reprojection_score(before_passes, ink_of(before_passes), after_passes, ink_of(after_passes))
    assert count > 200 and score >= 0.85, (score, count)
    if yaw in (1.0, 3.0):  # the wall moves by about half a period across the strokes on screen
        screen, _ = reprojection_score(before_passes, ink_of(before_passes, anchor="screen"),
                                       after_passes, ink_of(after_passes, anchor="screen"))
        assert screen < 0.6, screen  # strokes fixed to the picture do not follow
    if tone > 0.55:  # and the turned camera still sees them about ``spacing`` apart (in tiles: perspective)
        spacing = HatchParams().spacing
        turned = ink_of(after_passes, angle=30.0)
        tiles = [stroke_spacing(turned[64:128, left:left + 64]) for left in (16, 96, 176)]
        assert spacing * 0.9 <= np.median(tiles) <= spacing * 1.1, tiles


def test_camera_space_normals_give_the_same_strokes():
    """The frame is chosen from the world normal: camera-space normals (Blender's, +Z to the viewer) are turned back."""
    world = yawed_wall(0.3, 20.0)
    in_camera = toon_core.Passes(depth=world.depth, normal=world.camera_normals(), albedo=world.albedo,
                                 world_to_camera=world.world_to_camera, world_to_ndc=world.world_to_ndc,
                                 normal_space="camera")
    expected = ink_of(world)
    assert inside(expected).mean() > 0.3
    np.testing.assert_array_equal(ink_of(in_camera), expected)


def box_corner(side, *, tone=0.65, size=(WIDTH, HEIGHT)):
    """A box's vertical corner at (0, 4, 0) seen from 45 degrees to its ``side`` (+1: from +X, -1: from -X), Z up.

    Two faces show: the -Y face and the +X face (``side`` +1) or the -X face (-1).
    Returns the passes and the (H, W) face mask: 1 the -Y face, 2 the side face.
    """
    width, height = size
    forward = np.array([-side, 1.0, 0.0]) / math.sqrt(2)
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(forward, up)
    location = np.eye(4)
    location[:3, 0], location[:3, 1], location[:3, 2] = right, up, -forward  # Blender camera: looks down -Z
    location[:3, 3] = (3.0 * side, 1.0, 0.0)
    world_to_camera, world_to_ndc = camera.openexr_matrices(
        location, camera.perspective_projection(width, height, fov_degrees=FOV))
    ax, _, ay, _ = (np.broadcast_to(k, (height, width)).astype(np.float64) for k in
                    camera.unprojection_coefficients((height, width), world_to_camera, world_to_ndc))
    inverse = np.linalg.inv(world_to_camera.astype(np.float64))
    rotation, origin = inverse[:3, :3], inverse[3, :3]
    ray = ax[..., None] * rotation[0] + ay[..., None] * rotation[1] + rotation[2]  # world, per unit of depth
    with np.errstate(divide="ignore", invalid="ignore"):
        front = (4.0 - origin[1]) / ray[..., 1]  # the plane y = 4, x between 0 and -3 side
        x_front = origin[0] + front * ray[..., 0]
        front[~((x_front * side <= 0) & (x_front * side >= -3))] = np.inf
        flank = (0.0 - origin[0]) / ray[..., 0]  # the plane x = 0, y from 4 to 7
        y_flank = origin[1] + flank * ray[..., 1]
        flank[~((y_flank >= 4) & (y_flank <= 7))] = np.inf
    front[front <= 0] = np.inf
    flank[flank <= 0] = np.inf
    face = np.where(np.isfinite(front) & (front <= flank), 1, np.where(np.isfinite(flank), 2, 0))
    normal = np.zeros((height, width, 3), np.float32)
    normal[face == 1] = (0, -1, 0)
    normal[face == 2] = (side, 0, 0)
    depth = np.where(face == 1, front, np.where(face == 2, flank, 1e10)).astype(np.float32)
    passes = toon_core.Passes(depth=depth, normal=normal, albedo=grey_for_intensity(np.full((height, width), tone,
                              np.float32)), world_to_camera=world_to_camera, world_to_ndc=world_to_ndc)
    return passes, face


@pytest.mark.parametrize("side", [1, -1])
def test_the_strokes_turn_the_corner_of_a_box_in_the_same_direction(side):
    """Both faces of a vertical corner show the strokes rising to the right (each face's frame is u right, v up)."""
    passes, face = box_corner(side)
    ink = ink_of(passes)
    found = {}
    for number in (1, 2):
        columns = np.flatnonzero((face == number).all(axis=0))
        rows = slice(HEIGHT // 2 - 40, HEIGHT // 2 + 40)
        patch = ink[rows, columns[8]:columns[-8]]
        assert patch.shape[1] >= 48
        found[number] = directions(patch)
    for number, angles in found.items():  # about 55 degrees: 45 degrees on a face turned by 45 degrees
        assert len(angles) == 1 and 35 <= angles[0] <= 75, found


DOLLY_DEPTHS = np.geomspace(3.0, 3.0 * 2 ** 2.5, 15)
"""Two and a half octaves of depth, so the level steps (every other stroke gone) fall in between."""


def test_a_slow_dolly_keeps_the_spacing_at_any_depth():
    """A 5 % dolly keeps the on-screen spacing within 10 %, across the octave steps too.

    At 30 degrees: at exactly 45 degrees the pixel centres fall on lines 0.71 px
    apart across the strokes, so the measure's stripes (half a period, down to
    1.75 px) hold unequal shares of a stroke's ink by where it falls (errors up to
    15 % between two depths there, in the measure, not in the strokes' ink).
    """
    spacing = HatchParams().spacing
    errors, jumps = [], []
    for depth in DOLLY_DEPTHS:
        before = stroke_spacing(inside(ink_of(wall(0.65, depth=depth), angle=30.0)))
        after = stroke_spacing(inside(ink_of(wall(0.65, depth=depth * 0.95), angle=30.0)))
        errors.append(before / spacing - 1)
        jumps.append(after / before - 1)
    assert max(np.abs(jumps)) <= 0.10, np.round(jumps, 3)
    assert max(np.abs(errors)) <= 0.10, np.round(errors, 3)  # and about ``spacing`` at every depth


def test_the_dominant_period_does_step_between_octaves():
    """The measure of the test above is needed: the strongest frequency alone jumps at an octave step."""
    periods = [dominant_period(inside(ink_of(wall(0.65, depth=depth)))) for depth in DOLLY_DEPTHS]
    assert max(periods) / min(periods) > 1.5, periods
    assert max(stroke_spacing(inside(ink_of(wall(0.65, depth=depth)))) for depth in DOLLY_DEPTHS[:3]) < 1.1 * 7


def test_on_screen_spacing_stays_near_spacing_at_any_depth():
    """From 0.7 to 40 units away (57 times the distance): within 10 % of ``spacing`` (at 30 degrees, as above)."""
    spacing = HatchParams().spacing
    found = [stroke_spacing(inside(ink_of(wall(0.65, depth=depth), angle=30.0))) for depth in np.geomspace(0.7, 40, 13)]
    assert spacing * 0.9 <= min(found) and max(found) <= spacing * 1.1, found


def test_without_a_camera_the_strokes_are_in_screen_space():
    with_camera = wall(0.65)
    no_camera = toon_core.Passes(depth=with_camera.depth, normal=with_camera.normal, albedo=with_camera.albedo)
    np.testing.assert_array_equal(ink_of(no_camera), ink_of(with_camera, anchor="screen"))


def test_strips_of_a_frame_continue_the_same_strokes():
    passes = wall(0.2, size=(64, 300))
    whole = hatch.hatch_ink(np.full((300, 64), 0.2, np.float32), np.ones((300, 64), bool),
                            surface=hatch.surface_frame(passes))
    top = passes.crop(slice(0, 150), slice(None))
    bottom = passes.crop(slice(150, 300), slice(None))
    parts = [hatch.hatch_ink(np.full((150, 64), 0.2, np.float32), np.ones((150, 64), bool),
                             surface=hatch.surface_frame(p)) for p in (top, bottom)]
    np.testing.assert_array_equal(np.concatenate(parts), whole)


@pytest.mark.parametrize("albedo_tone", [True, False])
@pytest.mark.parametrize("scene", [dict(emissive=True), dict(textured=True, noise_seed=2)])
def test_the_light_made_a_block_of_rows_at_a_time_is_the_light_the_tone_encodes(scene, albedo_tone):
    passes = sphere_on_floor(320, 180, **scene)
    params = HatchParams(albedo_tone=albedo_tone)
    shading = FrameWork(passes).shading(params)
    whole = shading.lit_luminance if albedo_tone else shading.light_level
    np.testing.assert_array_equal(srgb_encode(whole), hatch.tone(shading, albedo_tone=albedo_tone))
    rows_of = hatch.lit_in_rows(FrameWork(passes).shading(params), albedo_tone=albedo_tone)
    blocks = [rows_of(slice(low, min(low + 7, passes.shape[0]))) for low in range(0, passes.shape[0], 7)]
    np.testing.assert_array_equal(np.concatenate(blocks), whole)
    assert whole.std() > 0.05  # a picture with tones, not a constant


def test_the_tabulated_coverages_are_the_formula_at_each_intensity():
    intensity = np.linspace(0, 1, 200_001, dtype=np.float32)
    light = srgb_decode(intensity)
    tables = hatch.coverage_tables(0.8, 0.55, 0.3)
    below = light < tables[2][0]
    np.testing.assert_array_equal(below, intensity < np.float32(0.8))  # white at and above the threshold
    c1, c2, c3, second, third = hatch._tabulated_coverages(light[below], tables)
    darkness = hatch.tone_darkness(intensity[below])
    exact = hatch.direction_coverages(darkness)
    # within 3e-4 of the formula, except that the cut of ink fainter than 1/512 to none
    # may move by one step of the table (by at most 1.4e-4 in intensity)
    clear = darkness > np.float32(3 / 512)
    np.testing.assert_allclose(c1[clear], exact[0][clear], atol=3e-4)
    assert np.abs(c1 - exact[0]).max() <= 1 / 512 + 3e-4
    cut = 0.8 * (1 - 1 / (512 * hatch.MAX_INK))  # the intensity whose darkness is 1/512
    assert np.abs(intensity[below][(c1 > 0) != (exact[0] > 0)] - cut).max() < 3e-4
    np.testing.assert_allclose(c2, exact[1][second], atol=3e-4)
    np.testing.assert_allclose(c3, exact[2][second][third], atol=3e-4)
    assert np.all(exact[1][~second] == 0) and np.all(exact[2][second][~third] == 0)
    assert np.all(np.diff(c1) <= 0)  # never more ink where the light is brighter


# --------------------------------------------------------------------------
# The style


def test_hatch_is_a_preset_with_lines_paper_and_ink():
    assert isinstance(toon_core.PRESETS["hatch"], HatchParams)
    passes = still_life(160, 120)
    rgba = toon_core.stylize(passes, "hatch")
    assert rgba.shape == (120, 160, 4) and rgba.dtype == np.float32
    assert np.all(rgba[~passes.foreground & (rgba[..., 0] > 0.99)][:, :3] == 1.0)  # white paper
    lines_only = toon_core.stylize(passes, "hatch", white_threshold=0.0)
    assert (lines_only[..., 0] < 0.5).mean() > 0.01  # the outlines are drawn without strokes
    coloured = toon_core.stylize(passes, "hatch", ink_r=0.2, ink_g=0.1, ink_b=0.5,
                                 paper_r=1.0, paper_g=0.95, paper_b=0.85)
    dark = coloured[..., 2] < 0.6
    np.testing.assert_allclose(coloured[0, 0, :3], [1.0, 0.95, 0.85])  # paper in the background
    assert np.all(coloured[dark][:, 2] >= 0.5 - 1e-6)  # ink is blue-ish, never black
    transparent = toon_core.stylize(passes, "hatch", transparent=True)
    assert transparent[0, 0, 3] == 0 and transparent[..., 3].max() == 1.0
    np.testing.assert_allclose(transparent[..., 3], 1 - rgba[..., 0], atol=1e-6)


def test_contours_add_the_pen_band_lines():
    passes = still_life(160, 120)
    plain = toon_core.stylize(passes, "hatch")
    contours = toon_core.stylize(passes, "hatch", contours=True)
    assert np.all(contours[..., 0] <= plain[..., 0] + 1e-6) and (contours[..., 0] < plain[..., 0] - 0.5).any()


def test_albedo_tone_off_hatches_the_light_alone():
    dark_albedo = wall(0.2)
    light = np.ones(dark_albedo.shape + (3,), np.float32)
    passes = toon_core.Passes(depth=dark_albedo.depth, normal=dark_albedo.normal, albedo=dark_albedo.albedo,
                              light=light, world_to_camera=dark_albedo.world_to_camera,
                              world_to_ndc=dark_albedo.world_to_ndc)
    with_albedo = inside(ink_of(passes, shading="scene")).mean()
    without = inside(ink_of(passes, shading="scene", albedo_tone=False)).mean()
    assert with_albedo >= 0.35 and without == 0  # fully lit: no ink without the albedo's tone


def test_bad_parameters_are_refused():
    with pytest.raises(toon_core.ParameterError, match="spacing"):
        HatchParams(spacing=0.5)
    with pytest.raises(toon_core.ParameterError, match="anchor"):
        HatchParams(anchor="object")


def test_orthographic_cameras_anchor_the_strokes_too():
    def ortho_wall(tone, camera_x):
        location = np.eye(4)
        location[0, 3] = camera_x
        wc, wn = camera.openexr_matrices(location, camera.orthographic_projection(WIDTH, HEIGHT, ortho_scale=5.0))
        base = wall(tone)
        return toon_core.Passes(depth=base.depth, normal=base.normal, albedo=base.albedo,
                                world_to_camera=wc, world_to_ndc=wn)
    before = ink_of(ortho_wall(0.65, 0.0))
    assert abs(inside(before).mean() - float(hatch.tone_darkness(np.float32(0.65)))) < 0.02
    assert len(directions(inside(before))) == 1
    k = 5
    assert shift_score(before, ink_of(ortho_wall(0.65, k * 5.0 / WIDTH)), k) >= 0.85
    spacing = HatchParams().spacing  # (measured at 30 degrees, see test_a_slow_dolly_keeps_the_spacing_at_any_depth)
    assert spacing * 0.9 <= stroke_spacing(inside(ink_of(ortho_wall(0.65, 0.0), angle=30.0))) <= spacing * 1.1


def test_a_skewed_camera_anchors_the_strokes_too():
    """Cameras whose rays are not per column and per row (skew) take the general unprojection."""
    def skewed_wall(camera_x):
        location = np.eye(4)
        location[0, 3] = camera_x
        projection = camera.perspective_projection(WIDTH, HEIGHT, fov_degrees=FOV)
        projection[0, 1] = 0.15
        wc, wn = camera.openexr_matrices(location, projection)
        base = wall(0.65)
        return toon_core.Passes(depth=base.depth, normal=base.normal, albedo=base.albedo,
                                world_to_camera=wc, world_to_ndc=wn)
    assert not camera.separable(skewed_wall(0.0).world_to_camera, skewed_wall(0.0).world_to_ndc)
    before = ink_of(skewed_wall(0.0))
    assert abs(inside(before).mean() - float(hatch.tone_darkness(np.float32(0.65)))) < 0.02
    k = 4
    assert shift_score(before, ink_of(skewed_wall(k * 4.0 / FOCAL)), k) >= 0.85
