"""Processing in strips of rows gives exactly the picture processed whole."""

import sys

import numpy as np
import pytest

import toon_core
from toon_core.synthetic import sphere_on_floor, still_life

stylize_module = sys.modules["toon_core.styles.stylize"]


@pytest.mark.parametrize("overrides", [
    {},
    {"line_width": 3, "light_smoothing": 6},
    {"transparent": True, "line_width": 2},
    {"shading": "headlight", "light_smoothing": 0},
    {"light_smoothing": 16},
    {"line_width": 5, "light_smoothing": 1, "antialias": False},
])
def test_strips_change_nothing(monkeypatch, overrides):
    passes = still_life(200, 300)  # tall enough for many strips
    styles = {name: toon_core.preset(name, **overrides) for name in toon_core.PRESETS}
    monkeypatch.setattr(stylize_module, "STRIP_ROWS", 10_000)
    whole = toon_core.stylize_many(passes, styles)
    monkeypatch.setattr(stylize_module, "STRIP_ROWS", 17)  # odd size: strip edges land everywhere
    strips = toon_core.stylize_many(passes, styles)
    for name in styles:
        np.testing.assert_array_equal(strips[name], whole[name], err_msg=name)


def test_strips_change_nothing_with_object_ids_noise_and_partial_alpha(monkeypatch):
    passes = sphere_on_floor(160, 240, noise_seed=3)
    alpha = passes.alpha.copy()
    alpha[passes.foreground] *= 0.9  # levels between 0 and 1: silhouettes follow the alpha pass
    passes = toon_core.Passes(**{**{f: getattr(passes, f) for f in ("depth", "normal", "albedo", "light",
                                                                    "object_id", "world_to_camera")}, "alpha": alpha})
    styles = {name: toon_core.preset(name) for name in toon_core.PRESETS}
    monkeypatch.setattr(stylize_module, "STRIP_ROWS", 10_000)
    whole = toon_core.stylize_many(passes, styles)
    monkeypatch.setattr(stylize_module, "STRIP_ROWS", 13)
    strips = toon_core.stylize_many(passes, styles)
    for name in styles:
        np.testing.assert_array_equal(strips[name], whole[name], err_msg=name)


@pytest.mark.parametrize("emissive", [False, True])
@pytest.mark.parametrize("mode", ["scene", "flat"])
def test_overlapping_parts_of_a_shading_asked_in_order_give_the_rows_of_the_whole(mode, emissive):
    from toon_core.styles.intensity import shade

    passes = sphere_on_floor(120, 90, noise_seed=2, textured=True, emissive=emissive)
    whole = shade(passes, mode, light_smoothing=3)
    reference = shade(passes, mode, light_smoothing=3)
    names = ("surface_luminance", "lit_luminance", "intensity")
    # strips with halos (each overlaps the one before), then a part out of order, then one inside another
    for rows in (slice(0, 30), slice(20, 55), slice(45, 90), slice(10, 40), slice(15, 25)):
        part = whole.rows(rows)
        for name in reversed(names):  # intensity first: it asks for the others
            np.testing.assert_array_equal(getattr(part, name), getattr(reference, name)[rows], err_msg=f"{name} {rows}")
