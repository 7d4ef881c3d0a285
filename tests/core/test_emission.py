"""Emission: added to the lit colour, banded like the rest; a warning when materials have no colour."""

import warnings

import numpy as np
import pytest

import toon_core
from toon_core import ToonWarning
from toon_core.colour import srgb_decode
from toon_core.synthetic import sphere_on_floor

from synthetic_passes import flat_passes

PLAIN = dict(outer_lines=False, inner_lines=False, antialias=False)


def test_an_emission_only_object_shows_its_colour_in_the_top_band():
    passes = sphere_on_floor(320, 180, emissive=True)
    emitter = (passes.object_id == 3) & passes.foreground
    assert emitter.sum() > 100 and np.all(passes.albedo[emitter] == 0)
    rgb = srgb_decode(toon_core.stylize(passes, "toon", **PLAIN)[..., :3])[emitter]
    emission = passes.emission[emitter][0]
    np.testing.assert_allclose(rgb / rgb.max(axis=-1, keepdims=True), np.broadcast_to(emission / emission.max(), rgb.shape),
                               rtol=2e-3)  # its own R:G:B, the largest channel at 1 (never clipped)
    assert rgb.max(axis=-1).min() == pytest.approx(1.0, abs=1e-3)
    without = toon_core.Passes(depth=passes.depth, normal=passes.normal, albedo=passes.albedo, light=passes.light,
                               alpha=passes.alpha)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ToonWarning)
        black = toon_core.stylize(without, "toon", **PLAIN)[..., :3][emitter]
    assert np.all(black == 0)  # the complaint, without the emission pass


def test_emission_mixes_with_diffuse_light_as_full_light_for_its_share():
    albedo = np.full((1, 2, 3), 0.5, np.float32)
    light = np.zeros((1, 2, 3), np.float32)  # unlit: only the emission shows
    emission = np.zeros((1, 2, 3), np.float32)
    emission[0, 1] = 0.5  # the right pixel emits as much as its albedo reflects at full light
    passes = flat_passes(np.full((1, 2), 2.0), albedo=albedo, light=light, emission=emission)
    lit = toon_core.styles.intensity.shade(passes, "scene")
    np.testing.assert_allclose(lit.light_level[0], [0.0, 0.5], atol=1e-6)
    np.testing.assert_allclose(lit.lit_colour[0, 1], [0.5, 0.5, 0.5], atol=1e-6)


@pytest.mark.parametrize("size", [10, 600])  # 600 x 600: the large-frame path counts every 4th pixel
def test_mostly_uncoloured_foreground_warns_once_and_says_what_to_enable(size):
    depth = np.full((size, size), 3.0, np.float32)
    albedo = np.zeros((size, size, 3), np.float32)
    albedo[:size * 3 // 10] = 0.5  # 70 % of the foreground has no diffuse colour
    passes = flat_passes(depth, albedo=albedo, light=np.ones((size, size, 3), np.float32))
    with pytest.warns(ToonWarning, match=r"70% of the foreground.*Emission.*Passes ▸ Light ▸ Emission") as caught:
        toon_core.stylize_many(passes, {"a": "toon", "b": "pen", "c": "sketch"})
    assert len([w for w in caught if issubclass(w.category, ToonWarning)]) == 1  # once per call
    coloured = flat_passes(depth, light=np.ones((size, size, 3), np.float32))
    with warnings.catch_warnings():
        warnings.simplefilter("error", ToonWarning)
        toon_core.stylize(coloured, "toon")  # no warning for coloured materials
        emissive = flat_passes(depth, albedo=albedo, light=np.ones((size, size, 3), np.float32),
                               emission=np.full((size, size, 3), 0.3, np.float32))
        toon_core.stylize(emissive, "toon")  # nor when the colour is in the emission pass


@pytest.mark.parametrize("layout, name", [("blender5", "Emission"), ("blender4", "Emit")])
def test_emission_is_written_and_read_under_blenders_names(tmp_path, layout, name):
    import OpenEXR

    passes = sphere_on_floor(64, 36, emissive=True)
    path = toon_core.write_passes(tmp_path / "frame.exr", passes, layout=layout)
    with OpenEXR.File(str(path), separate_channels=True, header_only=True) as exr:
        names = {c.name for part in exr.parts for c in part.header["channels"]}
    assert {f"ViewLayer.{name}.{c}" for c in "RGB"} <= names
    read = toon_core.read_passes(path)
    np.testing.assert_array_equal(read.emission, passes.emission)
