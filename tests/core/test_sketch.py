"""Sketch: black lines wherever the toon colour changes, the toon's lines included, at the defaults."""

import numpy as np

import toon_core
from toon_core.styles.intensity import shade
from toon_core.styles.outlines import outer_lines
from toon_core.styles.sketch import colour_change_ink
from toon_core.styles.toon import band_index_of_luminance
from toon_core.synthetic import sphere_on_floor, still_life

from toon_core.measures import near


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
