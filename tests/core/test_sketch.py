"""Sketch: black lines wherever the toon colour changes, the toon's lines included, at the defaults."""

import numpy as np

import toon_core
from toon_core.styles.intensity import shade
from toon_core.styles.outlines import outer_lines
from toon_core.styles.sketch import colour_change_ink
from toon_core.styles.toon import band_index_of_luminance
from toon_core.synthetic import sphere_on_floor, still_life

from toon_core.measures import near

from synthetic_passes import flat_passes


def ink_of(rgba):
    return rgba[..., :3].mean(axis=-1) < 0.5


def test_the_sketch_is_the_colour_change_of_the_toon_picture_lines_included():
    passes = still_life(320, 240)
    sketch = toon_core.PRESETS["sketch"]
    assert sketch.outer_lines and sketch.inner_lines  # the toon picture is traced with its lines
    exact = dict(antialias=False)
    toon_picture = toon_core.stylize(passes, toon_core.ToonParams(**{
        name: value for name, value in sketch.replace(**exact).as_dict().items() if name != "threshold"}))
    expected = colour_change_ink(toon_picture[..., :3], threshold=sketch.threshold)
    drawn = ink_of(toon_core.stylize(passes, "sketch", **exact))
    assert np.array_equal(drawn, expected)


def band_steps(passes, params):
    """(H, W) bool: both pixels of every 4-neighbour pair whose light band differs (on the foreground)."""
    bands = band_index_of_luminance(shade(passes, "scene", light_smoothing=params.light_smoothing).light_level,
                                    params.layers)
    fg = passes.foreground
    steps = np.zeros_like(fg)
    for axis in (0, 1):
        a = np.swapaxes(bands, 0, axis)
        f = np.swapaxes(fg, 0, axis)
        change = (a[1:] != a[:-1]) & f[1:] & f[:-1]
        mark = np.swapaxes(steps, 0, axis)
        mark[1:] |= change
        mark[:-1] |= change
    return steps


def test_every_band_step_and_every_outer_line_is_inked_at_the_defaults():
    params = toon_core.PRESETS["sketch"]
    for passes in (still_life(480, 270), sphere_on_floor(480, 270)):
        drawn = ink_of(toon_core.stylize(passes, "sketch"))
        steps = band_steps(passes, params)
        assert steps.sum() > 200
        assert np.mean(near(drawn, 1)[steps]) >= 0.95  # each band step has ink on it or next to it
        lines = outer_lines(passes.depth, passes.foreground)
        assert np.mean(near(drawn, 1)[lines]) >= 0.98
        # the old defaults (20 bands, threshold 0.15, no lines): most of their band steps are below 0.15
        old = params.replace(layers=20, threshold=0.15, outer_lines=False, inner_lines=False)
        sparse = ink_of(toon_core.stylize(passes, old))
        assert np.mean(near(sparse, 1)[band_steps(passes, old)]) < 0.5


def _traced_both_ways(passes, **overrides):
    """(traced_changes, colour_change_pairs of the painted plain toon) for the sketch preset."""
    from toon_core.colour import planar
    from toon_core.styles import toon
    from toon_core.styles.sketch import colour_change_pairs, traced_changes
    from toon_core.styles.stylize import FrameWork

    params = toon_core.preset("sketch", **overrides)
    plain = params.replace(antialias=False, outer_lines=False, inner_lines=False)
    found = traced_changes(FrameWork(passes), plain, threshold=params.threshold)
    painted = colour_change_pairs(toon.paint(FrameWork(passes), plain, planar(passes.shape)),
                                  threshold=params.threshold)
    return found, painted


def _noisy_albedo(passes, amplitude, seed=2):
    rng = np.random.default_rng(seed)
    albedo = np.clip(passes.albedo + rng.normal(0, amplitude, passes.albedo.shape), 0, 1).astype(np.float32)
    fields = {f: getattr(passes, f) for f in ("depth", "normal", "light", "alpha", "object_id", "world_to_camera")}
    return toon_core.Passes(albedo=albedo, **fields)


def test_changes_found_without_painting_are_exactly_the_traced_pictures():
    dark_steps = np.where(np.arange(60)[None, :, None] % 8 < 4, np.float32(0.004), np.float32(0.03))
    dark_steps = np.broadcast_to(dark_steps, (40, 60, 3)).astype(np.float32)  # small in linear, large on screen
    scenes = [still_life(240, 160), sphere_on_floor(200, 150, noise_seed=5),
              _noisy_albedo(sphere_on_floor(200, 150), 1e-3),  # render-like: albedo never exactly equal
              flat_passes(np.full((40, 60), 5.0), albedo=dark_steps, light=np.ones((40, 60, 3), np.float32))]
    for passes in scenes:
        for layers in (3, 8):
            found, painted = _traced_both_ways(passes, layers=layers)
            assert found is not None  # the candidates are few: the shortcut applies
            for axis in (0, 1):
                for mark in (0, 1):
                    np.testing.assert_array_equal(found[axis][mark], painted[axis][mark])


def test_a_surface_brighter_than_one_is_compared_exactly_and_a_busy_texture_is_painted():
    bright = still_life(160, 120)
    fields = {f: getattr(bright, f) for f in ("depth", "normal", "light", "alpha", "object_id", "world_to_camera")}
    glowing = toon_core.Passes(albedo=bright.albedo * np.float32(1.6), **fields)  # channels past 1: the no-clip limit
    found, painted = _traced_both_ways(glowing)
    assert found is not None
    for axis in (0, 1):
        for mark in (0, 1):
            np.testing.assert_array_equal(found[axis][mark], painted[axis][mark])
    busy = _noisy_albedo(still_life(160, 120), 0.2)  # every neighbour differs: not worth the shortcut
    assert _traced_both_ways(busy)[0] is None
