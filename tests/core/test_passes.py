"""Passes: foreground rules, renormalised normals, bad buffers, inputs never changed."""

import numpy as np
import pytest

import toon_core
from toon_core import Passes, PassError

from synthetic_passes import flat_passes


def test_foreground_uses_alpha_when_present_else_depth_and_normal():
    depth = np.float32([[1, 1e10, np.nan, np.inf, 2]])
    normal = np.zeros((1, 5, 3), np.float32)
    normal[..., 2] = 1
    normal[0, 4] = 0  # no normal: background without alpha
    passes = Passes(depth=depth, normal=normal, albedo=np.ones((1, 5, 3)))
    assert passes.foreground.tolist() == [[True, False, False, False, False]]
    alpha = np.float32([[0.49, 0.5, 1, 1, 1]])
    with_alpha = Passes(depth=depth, normal=normal, albedo=np.ones((1, 5, 3)), alpha=alpha)
    assert with_alpha.foreground.tolist() == [[False, False, False, False, True]]


def test_normals_are_renormalised_and_broken_normals_become_background():
    normal = np.float32([[[0, 0, 0.5], [3, 4, 0], [np.nan, 0, 1], [0, 0, 0]]])
    passes = Passes(depth=np.ones((1, 4)), normal=normal, albedo=np.ones((1, 4, 3)))
    np.testing.assert_allclose(passes.normal[0, :2], [[0, 0, 1], [0.6, 0.8, 0]], rtol=1e-6)
    assert np.all(passes.normal[0, 2:] == 0)
    assert passes.normal.dtype == np.float32


def test_nan_and_inf_are_background_and_do_not_crash():
    depth = np.full((8, 8), 3.0, np.float32)
    depth[2:4, 2:4] = np.nan
    depth[5, 5] = np.inf
    albedo = np.full((8, 8, 3), 0.5, np.float32)
    albedo[0, 0] = np.nan
    passes = flat_passes(depth, albedo=albedo)
    for style in toon_core.PRESETS:
        rgba = toon_core.stylize(passes, style, shading="flat")
        assert np.isfinite(rgba).all() and rgba.min() >= 0 and rgba.max() <= 1
    assert not passes.foreground[2:4, 2:4].any() and not passes.foreground[5, 5]


def test_passes_of_different_sizes_are_refused():
    with pytest.raises(PassError, match="different sizes.*normal is 4x3"):
        Passes(depth=np.ones((2, 2)), normal=np.ones((3, 4, 3)), albedo=np.ones((2, 2, 3)))


@pytest.mark.parametrize("shape", [(0, 5), (5, 0)])
def test_an_empty_image_is_refused(shape):
    with pytest.raises(PassError, match="empty"):
        Passes(depth=np.ones(shape), normal=np.ones(shape + (3,)), albedo=np.ones(shape + (3,)))


def test_wrong_shapes_name_the_pass():
    with pytest.raises(PassError, match="albedo must have shape"):
        Passes(depth=np.ones((2, 2)), normal=np.ones((2, 2, 3)), albedo=np.ones((2, 2)))


def test_inputs_are_never_modified(synthetic_still_life):
    original = synthetic_still_life
    arrays = {k: getattr(original, k).copy() for k in ("depth", "normal", "albedo", "light", "alpha")}
    for name in arrays:
        getattr(original, name).setflags(write=False)  # any write would raise
    toon_core.stylize_many(original, {s: s for s in toon_core.PRESETS})
    for name, before in arrays.items():
        assert np.array_equal(getattr(original, name), before, equal_nan=True)
    raw_normal = np.zeros((3, 3, 3), np.float32)
    raw_normal[..., 2] = 2.0
    Passes(depth=np.ones((3, 3)), normal=raw_normal, albedo=np.ones((3, 3, 3)))
    assert np.all(raw_normal[..., 2] == 2.0)  # renormalising made a copy


def test_auto_shading_picks_scene_then_headlight_else_says_what_is_missing():
    from toon_core.styles.intensity import resolve_shading

    base = dict(depth=np.ones((2, 2)), normal=np.ones((2, 2, 3)), albedo=np.ones((2, 2, 3)))
    assert resolve_shading(Passes(**base, light=np.ones((2, 2, 3))), "auto") == "scene"
    assert resolve_shading(Passes(**base, world_to_camera=np.eye(4)), "auto") == "headlight"
    assert resolve_shading(Passes(**base, normal_space="camera"), "auto") == "headlight"
    with pytest.raises(PassError, match="Diffuse.*worldToCamera.*flat"):
        resolve_shading(Passes(**base), "auto")
    with pytest.raises(PassError, match="Direct and Indirect"):
        toon_core.stylize(Passes(**base), "toon", shading="scene")


def test_camera_normals_follow_the_world_to_camera_rotation():
    # OpenEXR worldToCamera for a camera at the origin turned 90 degrees to look down -X in Blender terms
    # (row vectors, camera +Z forward): world -X maps to camera +Z (forward).
    blender_world_to_camera = np.array([[0, 0, -1, 0], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]], np.float32)
    exr = (blender_world_to_camera * np.array([1, 1, -1, 1])[:, None]).T  # flip Z, transpose
    normal = np.float32([[[1, 0, 0], [-1, 0, 0], [0, 1, 0]]])  # facing +X (towards the camera), away, up
    passes = Passes(depth=np.ones((1, 3)), normal=normal, albedo=np.ones((1, 3, 3)), world_to_camera=exr)
    np.testing.assert_allclose(passes.camera_normals()[0], [[0, 0, 1], [0, 0, -1], [0, 1, 0]], atol=1e-6)


def test_empty_foreground_gives_plain_background():
    passes = flat_passes(np.full((4, 4), 1e10))
    for style in toon_core.PRESETS:
        assert np.all(toon_core.stylize(passes, style, shading="flat") == 1.0)
