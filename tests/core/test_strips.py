"""Processing in strips of rows gives exactly the picture processed whole."""

import sys

import numpy as np
import pytest

import toon_core
from toon_core.synthetic import still_life

stylize_module = sys.modules["toon_core.styles.stylize"]


@pytest.mark.parametrize("overrides", [
    {},
    {"line_width": 3, "light_smoothing": 6},
    {"transparent": True, "line_width": 2},
    {"shading": "headlight", "light_smoothing": 0},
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
