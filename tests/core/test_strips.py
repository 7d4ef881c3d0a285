"""Working on the foreground's bounding box gives exactly the picture worked on the whole frame.

stylize_many computes everything on the foreground's box grown by a margin and paints
the rest as background: the margin must hold every line, every anti-aliased silhouette
and every neighbourhood a style reads, for any parameters.
"""

import sys

import numpy as np
import pytest

import toon_core
from toon_core.synthetic import sphere_on_floor, still_life

stylize_module = sys.modules["toon_core.styles.stylize"]


def _small_object(passes, rows, cols):
    """The passes with everything outside ``rows`` x ``cols`` made background (a box well inside the frame)."""
    keep = np.zeros(passes.shape, bool)
    keep[rows, cols] = True
    depth = np.where(keep, passes.depth, np.float32(1e10))
    normal = np.where(keep[..., None], passes.normal, np.float32(0))
    alpha = None if passes.alpha is None else np.where(keep, passes.alpha, np.float32(0))
    return toon_core.Passes(depth=depth, normal=normal, albedo=passes.albedo, light=passes.light, alpha=alpha,
                            object_id=passes.object_id, world_to_camera=passes.world_to_camera,
                            world_to_ndc=passes.world_to_ndc)


def _whole_frame_box(foreground, margin):
    height, width = foreground.shape
    return slice(0, height), slice(0, width)


@pytest.mark.parametrize("overrides", [
    {},
    {"line_width": 3, "light_smoothing": 6},
    {"transparent": True, "line_width": 2},
    {"shading": "headlight", "light_smoothing": 0},
    {"line_width": 5, "light_smoothing": 1, "antialias": False},
])
def test_the_foreground_box_changes_nothing(monkeypatch, overrides):
    passes = _small_object(still_life(200, 150), slice(40, 110), slice(50, 160))
    styles = {name: toon_core.preset(name, **overrides) for name in toon_core.PRESETS}
    boxed = toon_core.stylize_many(passes, styles)
    monkeypatch.setattr(stylize_module, "foreground_box", _whole_frame_box)
    whole = toon_core.stylize_many(passes, styles)
    for name in styles:
        np.testing.assert_allclose(boxed[name], whole[name], atol=1e-6, err_msg=name)


def test_the_box_changes_nothing_with_object_ids_noise_and_partial_alpha(monkeypatch):
    passes = sphere_on_floor(160, 240, noise_seed=3)
    passes = _small_object(passes, slice(30, 130), slice(40, 200))
    alpha = passes.alpha.copy()
    alpha[passes.foreground] *= 0.9  # levels between 0 and 1: silhouettes follow the alpha pass
    passes = toon_core.Passes(depth=passes.depth, normal=passes.normal, albedo=passes.albedo, light=passes.light,
                              alpha=alpha, object_id=passes.object_id, world_to_camera=passes.world_to_camera)
    styles = {name: toon_core.preset(name) for name in toon_core.PRESETS}
    boxed = toon_core.stylize_many(passes, styles)
    monkeypatch.setattr(stylize_module, "foreground_box", _whole_frame_box)
    whole = toon_core.stylize_many(passes, styles)
    for name in styles:
        np.testing.assert_allclose(boxed[name], whole[name], atol=1e-6, err_msg=name)
