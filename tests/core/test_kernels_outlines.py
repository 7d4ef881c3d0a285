"""The compiled line searches (outer and inner pairs, hysteresis) equal the NumPy reference exactly."""

import dataclasses

import numpy as np
import pytest

from toon_core.styles import outlines
from toon_core.styles.hysteresis import connected_to_seeds
from toon_core.styles.outlines import weak_threshold
from toon_core.synthetic import sphere_on_floor, still_life

pytest.importorskip("numba")


@pytest.fixture(autouse=True)
def reference_all_numpy(monkeypatch):
    """The references' own calls (the inner lines' hysteresis) run on NumPy too; .compiled ignores it."""
    monkeypatch.setenv("TOON_CORE_BACKEND", "numpy")


def assert_same_pairs(compiled, reference):
    assert set(compiled) == set(reference) == {0, 1}
    for axis in (0, 1):
        for mark in (0, 1):
            assert compiled[axis][mark].dtype == bool
            assert compiled[axis][mark].shape == reference[axis][mark].shape
            assert np.array_equal(compiled[axis][mark], reference[axis][mark]), (axis, mark)
        assert compiled.crossed[axis].dtype == reference.crossed[axis].dtype
        assert np.array_equal(compiled.crossed[axis], reference.crossed[axis]), axis


def frames():
    yield "still life", still_life(320, 180)
    yield "sphere", sphere_on_floor(240, 135, noise_seed=3, textured=True, emissive=True)


def outer_both(passes, **options):
    args = (passes.depth, passes.foreground)
    return outlines.outer_line_pairs.compiled(*args, **options), outlines.outer_line_pairs.reference(*args, **options)


def inner_both(passes, **options):
    args = (passes.normal, passes.foreground)
    return outlines.inner_line_pairs.compiled(*args, **options), outlines.inner_line_pairs.reference(*args, **options)


@pytest.mark.parametrize("mode, threshold", [("relative", 0.02), ("relative", 0.0), ("relative", 0.3),
                                             ("absolute", 0.05), ("absolute", 0.0)])
def test_outer_pairs_equal_the_reference(mode, threshold):
    for _, passes in frames():
        ids = (passes.object_id,)
        for identities in ((), ids, ids + (passes.object_index * 0 + (passes.depth > 5),)):
            compiled, reference = outer_both(passes, threshold=threshold, mode=mode, identities=identities)
            assert_same_pairs(compiled, reference)
        assert sum(c.size for c in compiled.crossed.values()) > 100  # there are lines to compare


def test_outer_pairs_with_more_identities_than_two_and_given_candidates():
    passes = sphere_on_floor(120, 68)
    ids = (passes.object_id, passes.object_id * 0, (passes.depth > 5).astype(np.float32))
    assert_same_pairs(*outer_both(passes, identities=ids))
    reference = outlines.outer_line_pairs.reference(passes.depth, passes.foreground)
    given = outlines.outer_line_pairs.compiled(passes.depth, passes.foreground, silhouettes=outlines.silhouette_pairs(
        passes.foreground), candidates=reference.crossed)
    assert_same_pairs(given, reference)


@pytest.mark.parametrize("threshold, fraction, with_depth", [(0.8, 0.6, True), (0.8, 1.0, True), (0.8, 0.6, False),
                                                             (0.95, 0.3, True), (-1.0, 1.0, True), (1.0, 0.5, True)])
def test_inner_pairs_equal_the_reference(threshold, fraction, with_depth):
    for name, passes in frames():
        weak = weak_threshold(threshold, fraction) if fraction < 1 else None
        depth = passes.depth if with_depth else None
        compiled, reference = inner_both(passes, threshold=threshold, continue_threshold=weak, depth=depth)
        assert_same_pairs(compiled, reference)


def test_inner_pairs_on_interleaved_normals_and_where_hysteresis_continues_lines():
    passes = sphere_on_floor(200, 120)
    interleaved = np.ascontiguousarray(passes.normal)  # (H, W, 3) pixel by pixel, not plane by plane
    assert interleaved.strides[-1] == 4
    weak = weak_threshold(0.99, 0.2)
    compiled = outlines.inner_line_pairs.compiled(interleaved, passes.foreground, depth=passes.depth,
                                                  threshold=0.99, continue_threshold=weak)
    reference = outlines.inner_line_pairs.reference(passes.normal, passes.foreground, depth=passes.depth,
                                                    threshold=0.99, continue_threshold=weak)
    assert_same_pairs(compiled, reference)
    plain = outlines.inner_line_pairs.reference(passes.normal, passes.foreground, depth=passes.depth, threshold=0.99)
    assert sum(c.size for c in compiled.crossed.values()) != sum(c.size for c in plain.crossed.values())


def awkward_passes(height, width, *, foreground="some"):
    """Depth with NaN, inf, -inf, 0, negative and huge values on foreground pixels; random normals."""
    rng = np.random.default_rng(height * 100 + width)
    depth = rng.uniform(1, 3, (height, width)).astype(np.float32)
    depth[rng.random((height, width)) < 0.1] = np.nan
    depth[rng.random((height, width)) < 0.05] = np.inf
    depth[rng.random((height, width)) < 0.05] = -np.inf
    depth[rng.random((height, width)) < 0.05] = 0
    depth[rng.random((height, width)) < 0.05] = -2
    depth[rng.random((height, width)) < 0.05] = 1e10
    normal = rng.normal(size=(height, width, 3)).astype(np.float32)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    normal[rng.random((height, width)) < 0.05] = np.nan
    fg = {"some": rng.random((height, width)) < 0.8, "all": np.ones((height, width), bool),
          "none": np.zeros((height, width), bool)}[foreground]
    ids = rng.integers(0, 3, (height, width)).astype(np.float32)
    ids[rng.random((height, width)) < 0.05] = np.nan
    return depth, normal, fg, ids


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (7, 1), (2, 2), (3, 5), (37, 29)])
@pytest.mark.parametrize("foreground", ["some", "all", "none"])
def test_tiny_sizes_empty_foregrounds_and_nan_inf_depths(shape, foreground):
    depth, normal, fg, ids = awkward_passes(*shape, foreground=foreground)
    for mode, threshold in (("relative", 0.02), ("absolute", 0.1), ("relative", 0.0)):
        for identities in ((), (ids,), (ids, depth)):
            options = dict(threshold=threshold, mode=mode, identities=identities)
            assert_same_pairs(outlines.outer_line_pairs.compiled(depth, fg, **options),
                              outlines.outer_line_pairs.reference(depth, fg, **options))
    for weak in (None, weak_threshold(0.8, 0.3)):
        for with_depth in (depth, None):
            options = dict(depth=with_depth, threshold=0.8, continue_threshold=weak)
            assert_same_pairs(outlines.inner_line_pairs.compiled(normal, fg, **options),
                              outlines.inner_line_pairs.reference(normal, fg, **options))


def test_views_into_bigger_arrays():
    passes = still_life(160, 90)
    rows, cols = slice(10, 70), slice(20, 150)
    crop = dataclasses.replace(passes).crop(rows, cols)
    assert not crop.depth.flags.c_contiguous
    assert_same_pairs(*outer_both(crop, identities=(crop.object_id,)))
    assert_same_pairs(*inner_both(crop, depth=crop.depth, threshold=0.8, continue_threshold=weak_threshold(0.8, 0.6)))


@pytest.mark.parametrize("seed", range(4))
def test_hysteresis_fill_equals_the_reference(seed):
    rng = np.random.default_rng(seed)
    for shape in ((1, 1), (1, 40), (40, 1), (64, 80)):
        allowed = rng.random(shape) < 0.55  # near percolation: long winding components
        seeds = rng.random(shape) < 0.01
        compiled = connected_to_seeds.compiled(seeds, allowed)
        assert np.array_equal(compiled, connected_to_seeds.reference(seeds, allowed))
        assert not (compiled & ~allowed).any()
    assert compiled.any() and not compiled.all()
    strided = connected_to_seeds.compiled(seeds[:, ::2], allowed[:, ::2])
    assert np.array_equal(strided, connected_to_seeds.reference(seeds[:, ::2], allowed[:, ::2]))
