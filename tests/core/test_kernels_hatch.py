"""The compiled hatching (toon_core/kernels/hatch.py) agrees with the NumPy reference (toon_core/styles/hatch*.py).

Tolerances: the reference picks the frame's axes by 0/1 weights (``b + 1 x (a - b)``, within a
rounding of ``a``) where the kernel selects, and takes the smaller one-sided depth step by a formula
((f + b - copysign(|f - b|, f + b)) / 2) where the kernel compares: the frame agrees within a few
float32 roundings (relative 1e-5), the ink within 1e-3 on all but a handful of pixels (a stroke edge
moved by a rounding); the level of detail, screen-space strokes and the paint are exact.
"""

import dataclasses
import math

import numpy as np
import pytest

import toon_core
from toon_core import camera
from toon_core.backends import BACKEND_VARIABLE
from toon_core.synthetic import sphere_on_floor, still_life
from toon_core.styles import hatch, hatch_strokes
from toon_core.styles.params import HatchParams

pytest.importorskip("numba")
from toon_core.kernels import hatch as kernels  # noqa: E402


def _light(passes, seed=0):
    """A tone ramp with noise over the frame, every tone from white to black (linear light)."""
    height, width = passes.shape
    ramp = np.linspace(0, 0.7, width, dtype=np.float32)[None, :] * np.ones((height, 1), np.float32)
    ramp += np.random.default_rng(seed).random((height, width), np.float32) * np.float32(0.1)
    return ramp


def _skewed_or_camera_normals(passes):
    return dataclasses.replace(passes, normal=passes.camera_normals(), normal_space="camera")


def _frames():
    yield "still_life", still_life(240, 180)
    yield "camera_normals", _skewed_or_camera_normals(still_life(200, 150))
    location = np.eye(4)
    location[:3, 3] = (0.3, -0.2, 0.5)
    wc, wn = camera.openexr_matrices(location, camera.orthographic_projection(160, 120, ortho_scale=6.0))
    life = still_life(160, 120)
    yield "orthographic", dataclasses.replace(life, world_to_camera=wc, world_to_ndc=wn)


def _ink_agrees(compiled, reference):
    difference = np.abs(compiled - reference)
    assert compiled.dtype == np.float32 and compiled.shape == reference.shape
    assert np.mean(difference <= 1e-3) >= 0.9999, np.mean(difference <= 1e-3)
    assert difference.mean() < 2e-5, difference.mean()
    assert difference.max() < 0.1


@pytest.mark.parametrize("frame", list(_frames()), ids=lambda f: f[0])
def test_anchored_ink_agrees_with_the_reference(frame):
    _, passes = frame
    surface = hatch.surface_frame(passes)
    assert surface is not None and surface.separable
    light = _light(passes)
    compiled = hatch.hatch_ink.compiled(lambda rows: light[rows], passes.foreground, surface=surface)
    reference = hatch.hatch_ink.reference(lambda rows: light[rows], passes.foreground, surface=surface)
    assert reference.max() > 0.5 and (reference == 0).any()
    _ink_agrees(compiled, reference)


@pytest.mark.parametrize("angle, spacing", [(45.0, 7.0), (-20.0, 4.0), (90.0, 11.5)])
def test_anchored_ink_agrees_at_other_angles_and_spacings(angle, spacing):
    passes = still_life(200, 150)
    surface, light = hatch.surface_frame(passes), _light(passes, seed=2)
    args = dict(surface=surface, angle=angle, spacing=spacing, white_threshold=0.9, cross_level_1=0.6,
                cross_level_2=0.35)
    _ink_agrees(hatch.hatch_ink.compiled(light, passes.foreground, **args),
                hatch.hatch_ink.reference(light, passes.foreground, **args))


def test_screen_space_ink_equals_the_reference():
    passes = sphere_on_floor(150, 200, noise_seed=3, textured=True, emissive=True)
    intensity = toon_core.styles.intensity.shade(passes, "scene").intensity
    for origin in ((0, 0), (37, 1000)):
        compiled = hatch.hatch_ink.compiled(intensity, passes.foreground, origin=origin, angle=30.0)
        reference = hatch.hatch_ink.reference(intensity, passes.foreground, origin=origin, angle=30.0)
        assert reference.max() > 0.5
        np.testing.assert_array_equal(compiled, reference)


def test_the_frame_agrees_with_the_reference_at_every_pixel():
    for _, passes in _frames():
        surface = hatch.surface_frame(passes)
        compiled = kernels.frame_at(surface)
        reference = surface.at(np.ones(passes.shape, bool))
        for name, mine, theirs in zip(("u", "v", "u_cols", "u_rows", "v_cols", "v_rows"), compiled, reference):
            mine = mine.reshape(-1)
            scale = np.abs(theirs).max()
            np.testing.assert_allclose(mine, theirs, rtol=1e-5, atol=1e-6 * scale, err_msg=name)


def test_the_level_of_detail_is_the_reference_s_exactly():
    powers = np.float32(2.0) ** np.arange(-30, 30, dtype=np.float32)
    values = np.concatenate([
        np.float32([0.0, 1e-40, 1.2e-38, 1.0, 0.5, 2.0, 7.0, 1e30]), powers,
        np.nextafter(powers, np.float32(0)), np.nextafter(powers, np.float32(np.inf)),
        np.random.default_rng(4).random(10_000, np.float32) * np.float32(50),
    ]).astype(np.float32)
    scale, thinning = kernels.level_of_detail(values)
    ref_scale, ref_thinning = hatch.level_of_detail(values.copy(), 7.0)
    np.testing.assert_array_equal(scale, ref_scale)
    np.testing.assert_array_equal(thinning, ref_thinning)
    assert ((thinning >= 0) & (thinning < 1)).all()


def test_stroke_ink_agrees_with_the_reference():
    rng = np.random.default_rng(5)
    phase = (rng.random((64, 50), np.float32) - np.float32(0.5)) * np.float32(400)
    coverage = rng.random((64, 50), np.float32) * np.float32(0.45)
    odd = rng.random((64, 50), np.float32)
    for period, weight in ((7.0, None), (rng.random((64, 50), np.float32) * 10 + 1, odd), (3.0, odd)):
        compiled = hatch_strokes.stroke_ink.compiled(phase, period, coverage, odd_weight=weight)
        reference = hatch_strokes.stroke_ink.reference(phase, period, coverage, odd_weight=weight)
        np.testing.assert_allclose(compiled, reference, atol=1e-6, rtol=0)


@pytest.mark.parametrize("transparent", [False, True])
def test_paint_equals_the_reference(transparent):
    rng = np.random.default_rng(6)
    layers = [rng.random((33, 47), np.float32) for _ in range(4)]
    params = HatchParams(transparent=transparent, ink_r=0.1, ink_g=0.05, ink_b=0.2, paper_r=0.95, paper_g=0.9,
                         paper_b=0.8)
    for count in (1, 2, 3, 4):
        canvas = np.zeros((40, 47, 4), np.float32)
        expected = np.zeros((40, 47, 4), np.float32)
        hatch.paint.compiled(canvas[3:36], layers[:count], params)
        hatch.paint.reference(expected[3:36], layers[:count], params)
        np.testing.assert_array_equal(canvas, expected)


def test_no_ink_off_the_foreground_nor_where_the_tone_is_nan():
    passes = still_life(120, 90)
    surface = hatch.surface_frame(passes)
    light = _light(passes)
    light[::7] = np.nan
    for drawable in (np.zeros(passes.shape, bool), passes.foreground):
        compiled = hatch.hatch_ink.compiled(light, drawable, surface=surface)
        reference = hatch.hatch_ink.reference(light, drawable, surface=surface)
        assert not compiled[::7].any() and not compiled[~drawable].any()
        _ink_agrees(compiled, reference)


def test_an_infinite_background_draws_as_a_far_one():
    """Background depth 1e10 or inf (NaN) gives the same strokes on the foreground: the frame reads depth 0 there."""
    passes = still_life(160, 120)
    background = ~passes.foreground
    pictures = []
    for far in (np.inf, np.nan, 1e10):
        depth = np.where(background, np.float32(far), passes.depth).astype(np.float32)
        changed = dataclasses.replace(passes, depth=depth)
        surface = hatch.surface_frame(changed)
        light = _light(changed)
        compiled = hatch.hatch_ink.compiled(light, changed.foreground, surface=surface)
        reference = hatch.hatch_ink.reference(light, changed.foreground, surface=surface)
        assert np.isfinite(compiled).all() and np.isfinite(reference).all()
        _ink_agrees(compiled, reference)
        pictures.append(compiled)
    np.testing.assert_array_equal(pictures[0], pictures[2])
    np.testing.assert_array_equal(pictures[1], pictures[2])


def test_strided_views_are_read_as_their_values():
    passes = still_life(130, 100)
    big = np.zeros((100, 260), np.float32)
    big[:, ::2] = _light(passes)
    view = big[:, ::2]
    surface = hatch.surface_frame(passes)
    np.testing.assert_array_equal(hatch.hatch_ink.compiled(view, passes.foreground, surface=surface),
                                  hatch.hatch_ink.compiled(view.copy(), passes.foreground, surface=surface))


@pytest.mark.parametrize("size", [(1, 1), (1, 7), (7, 1), (2, 2), (3, 5)], ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("make", [still_life, lambda w, h: sphere_on_floor(w, h, noise_seed=3, textured=True)],
                         ids=["still_life", "sphere"])
def test_every_image_size_works_on_both_backends(monkeypatch, size, make):
    width, height = size
    passes = make(width, height)
    pictures = {}
    for name in ("numpy", "numba"):
        monkeypatch.setenv(BACKEND_VARIABLE, name)
        pictures[name] = {anchor: toon_core.stylize(passes, "hatch", anchor=anchor, contours=True)
                          for anchor in ("surface", "screen")}
    for anchor, reference in pictures["numpy"].items():
        assert reference.shape == (height, width, 4) and np.isfinite(reference).all()
        np.testing.assert_allclose(pictures["numba"][anchor], reference, atol=2 / 255)


def test_the_style_agrees_on_both_backends_with_contours_and_transparency(monkeypatch):
    passes = still_life(240, 300)  # taller than a strip: strokes and contours per frame, strips cut from them
    styles = {"plain": HatchParams(), "contours": HatchParams(contours=True), "transparent": HatchParams(
        transparent=True), "screen": HatchParams(anchor="screen")}
    monkeypatch.setenv(BACKEND_VARIABLE, "numpy")
    reference = toon_core.stylize_many(passes, styles)
    monkeypatch.setenv(BACKEND_VARIABLE, "numba")
    compiled = toon_core.stylize_many(passes, styles)
    for name in styles:
        difference = np.abs(compiled[name] - reference[name]).max(axis=-1)
        assert np.mean(difference <= 2 / 255) >= 0.999, name
        assert np.mean(difference <= 1e-5) >= 0.99, name


def test_a_skewed_camera_runs_the_reference():
    passes = still_life(80, 60)
    projection = camera.perspective_projection(80, 60, fov_degrees=50.0)
    projection[0, 1] = 0.15
    wc, wn = camera.openexr_matrices(np.eye(4), projection)
    skewed = dataclasses.replace(passes, world_to_camera=wc, world_to_ndc=wn)
    surface = hatch.surface_frame(skewed)
    assert not surface.separable
    light = _light(skewed)
    np.testing.assert_array_equal(hatch.hatch_ink.compiled(light, skewed.foreground, surface=surface),
                                  hatch.hatch_ink.reference(light, skewed.foreground, surface=surface))
    assert math.isfinite(float(hatch.hatch_ink.compiled(light, skewed.foreground, surface=surface).sum()))
