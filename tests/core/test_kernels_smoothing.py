"""The compiled light smoothing equals the NumPy reference exactly (same links, same sums in
the same order), on every size, with NaN/inf, without foreground, and never wraps at borders."""

import numpy as np
import pytest

from toon_core.styles.smoothing import LineCandidates, identity_of, smooth_light
from toon_core.synthetic import sphere_on_floor, still_life

pytest.importorskip("numba")


def guides(passes):
    return dict(foreground=passes.foreground, depth=passes.depth, normal=passes.normal,
                identity=identity_of(passes.object_id, passes.object_index))


def assert_same(light, radius, **options):
    reference = smooth_light.reference(light, radius, **options)
    compiled = smooth_light.compiled(light, radius, **options)
    assert compiled.shape == reference.shape and compiled.dtype == np.float32
    np.testing.assert_array_equal(compiled, reference)
    return compiled


@pytest.fixture(scope="module")
def scenes():
    return [still_life(203, 131), sphere_on_floor(190, 117, noise_seed=3, textured=True, emissive=True)]


@pytest.mark.parametrize("radius", [1, 2, 4, 7, 13])
@pytest.mark.parametrize("shadow_ratio", [None, 6.0])
def test_equal_to_the_reference_on_synthetic_scenes(scenes, radius, shadow_ratio):
    for passes in scenes:
        rgb = assert_same(passes.light, radius, shadow_ratio=shadow_ratio, **guides(passes))
        grey = assert_same(np.ascontiguousarray(passes.light[..., 1]), radius, shadow_ratio=shadow_ratio,
                           **guides(passes))
        assert grey.ndim == 2 and rgb.ndim == 3
        fg = passes.foreground
        assert not rgb[~fg].any()
        assert np.abs(rgb[fg] - passes.light[fg]).max() > 0.01  # it did smooth something


def test_without_identity_and_with_the_default_block_rows(scenes):
    passes = scenes[1]
    options = dict(foreground=passes.foreground, depth=passes.depth, normal=passes.normal)
    assert_same(passes.light, 4, **options)
    assert_same(passes.light, 4, block_rows=16, **options)


def random_guides(height, width, seed):
    """Mostly a smooth tilted surface with jumps, creases, holes, two objects, NaN and inf depth."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    depth = (3 + 0.01 * x + 0.02 * y).astype(np.float32)
    depth[rng.random((height, width)) < 0.05] += 2  # steps
    depth[rng.random((height, width)) < 0.02] = np.nan
    depth[rng.random((height, width)) < 0.02] = np.inf
    normal = np.zeros((height, width, 3), np.float32)
    normal[..., 2] = 1
    bent = rng.random((height, width)) < 0.05
    normal[bent] = (0.6, 0, 0.8)  # creases
    foreground = rng.random((height, width)) < 0.9
    identity = (x > width / 2).astype(np.int32)
    light = rng.random((height, width, 3), np.float32)
    light[rng.random((height, width)) < 0.02] = np.nan
    light[rng.random((height, width)) < 0.02] = np.inf
    light[rng.random((height, width)) < 0.02] = -1
    return light, dict(foreground=foreground, depth=depth, normal=normal, identity=identity)


@pytest.mark.parametrize("shape", [(1, 1), (1, 2), (1, 9), (9, 1), (2, 2), (3, 3), (4, 4), (3, 17), (17, 3),
                                   (40, 33)])
@pytest.mark.parametrize("radius", [1, 4, 13])
def test_equal_on_tiny_and_odd_sizes_with_nan_inf_and_holes(shape, radius):
    light, options = random_guides(*shape, seed=shape[0] * 100 + shape[1])
    for shadow_ratio in (None, 6.0):
        out = assert_same(light, radius, shadow_ratio=shadow_ratio, **options)
        assert np.isfinite(out).all()


def test_empty_foreground_gives_black_and_radius_0_the_light_itself():
    light, options = random_guides(20, 30, seed=1)
    options["foreground"] = np.zeros((20, 30), bool)
    assert not assert_same(light, 4, **options).any()
    assert smooth_light.compiled(light, 0, **options) is light


def test_views_into_bigger_arrays_and_interleaved_light():
    light, options = random_guides(50, 60, seed=2)
    window = (slice(5, 45), slice(7, 52))
    cropped = {name: value[window] for name, value in options.items()}
    assert not cropped["depth"].flags.c_contiguous
    out = assert_same(light[window], 4, **cropped)
    planar = np.moveaxis(np.ascontiguousarray(np.moveaxis(light[window], -1, 0)), 0, -1)
    np.testing.assert_array_equal(smooth_light.compiled(planar, 4, **cropped), out)


@pytest.mark.parametrize("version", ["reference", "compiled"])
def test_the_depth_test_does_not_read_across_a_rows_end(version):
    """A zigzag in depth at the left border: whether its links hold must not depend on the far
    right column (the flat reference used to take the previous row's last step as the step
    before a row's first link)."""
    height, width = 6, 10
    light = np.random.default_rng(4).random((height, width), np.float32)
    normal = np.zeros((height, width, 3), np.float32)
    normal[..., 2] = 1
    results = []
    for last in (2.0, 1.0):  # a step into the next row's column 0 as large as the zigzag's, or none
        depth = np.ones((height, width), np.float32)
        depth[:, 1] = 2.0
        depth[:, -1] = last
        out = getattr(smooth_light, version)(light, 1, foreground=np.ones((height, width), bool),
                                             depth=depth, normal=normal)
        results.append(out)
    np.testing.assert_array_equal(results[0][:, :3], results[1][:, :3])
    # the zigzag's first link has no step before it: a discontinuity, so column 0 is averaged
    # only down its column (the rows' pass leaves it alone)
    column = np.pad(light[:, 0], 1)
    counts = np.array([2] + [3] * (height - 2) + [2], np.float32)
    np.testing.assert_allclose(results[1][:, 0], (column[:-2] + column[1:-1] + column[2:]) / counts, rtol=1e-6)


def test_the_compiled_smoothing_leaves_the_line_candidates_to_the_lines(scenes):
    passes = scenes[1]
    found = LineCandidates(passes.shape, crease_threshold=0.5, depth_threshold=0.02, identity_changes=True)
    smooth_light.compiled(passes.light, 4, candidates=found, **guides(passes))
    assert not found.done and found.pairs("creases") is None
    smooth_light.reference(passes.light, 4, candidates=found, **guides(passes))
    assert found.done
