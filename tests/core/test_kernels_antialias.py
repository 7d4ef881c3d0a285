"""The compiled anti-aliased line coverage, distance to the edge and foreground coverage equal the
NumPy reference within 1e-6 (float32, the same operations per cell)."""

import numpy as np
import pytest

from toon_core.styles import antialias as aa
from toon_core.styles import outlines
from toon_core.styles.outlines import weak_threshold
from toon_core.synthetic import sphere_on_floor, still_life

pytest.importorskip("numba")

TOLERANCE = 1e-6


@pytest.fixture(autouse=True)
def reference_all_numpy(monkeypatch):
    monkeypatch.setenv("TOON_CORE_BACKEND", "numpy")


def line_sets(passes):
    fg = passes.foreground
    ids = (passes.object_id,) if passes.object_id is not None else ()
    outer = outlines.outer_line_pairs.reference(passes.depth, fg, identities=ids)
    inner = outlines.inner_line_pairs.reference(passes.normal, fg, depth=passes.depth, threshold=0.8,
                                                continue_threshold=weak_threshold(0.8, 0.6))
    return outer, inner


def frames():
    yield still_life(320, 180)
    yield sphere_on_floor(240, 135, noise_seed=3, textured=True, emissive=True)


def assert_close(compiled, reference):
    assert compiled.dtype == np.float32 and compiled.shape == reference.shape
    assert np.array_equal(np.isinf(compiled), np.isinf(reference))
    finite = np.isfinite(reference)
    assert np.abs(compiled[finite] - reference[finite]).max(initial=0) <= TOLERANCE


@pytest.mark.parametrize("width", [1, 2, 3, 6])
@pytest.mark.parametrize("centre", ["edge", "midpoint", "marks", 0.1])
def test_line_coverage_equals_the_reference(width, centre):
    for passes in frames():
        positions = aa.silhouette_positions_at(passes.foreground, passes.alpha)
        for pairs in line_sets(passes):
            for crossed, at in ((None, None), (pairs.crossed, positions)):
                options = dict(centre=centre, crossed=crossed, positions=at)
                compiled = aa.line_coverage.compiled(passes.shape, pairs, width, **options)
                reference = aa.line_coverage.reference(passes.shape, pairs, width, **options)
                assert_close(compiled, reference)
                assert (reference > 0).sum() > 100


@pytest.mark.parametrize("within", [0.5, 1.5, 3.0])
@pytest.mark.parametrize("smooth", [True, False])
def test_edge_distance_equals_the_reference(within, smooth):
    for passes in frames():
        for pairs in line_sets(passes):
            assert_close(aa.edge_distance.compiled(passes.shape, pairs, within=within, smooth=smooth),
                         aa.edge_distance.reference(passes.shape, pairs, within=within, smooth=smooth))


def test_foreground_coverage_equals_the_reference():
    for passes in frames():
        fg = passes.foreground
        for silhouettes in (None, outlines.silhouette_pairs(fg)):
            assert_close(aa.foreground_coverage.compiled(fg, silhouettes=silhouettes),
                         aa.foreground_coverage.reference(fg, silhouettes=silhouettes))


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (2, 2), (5, 3), (31, 40)])
@pytest.mark.parametrize("fill", ["random", "empty", "full"])
def test_tiny_sizes_and_empty_or_full_foregrounds(shape, fill):
    rng = np.random.default_rng(sum(shape))
    fg = {"random": rng.random(shape) < 0.5, "empty": np.zeros(shape, bool), "full": np.ones(shape, bool)}[fill]
    alpha = np.where(fg, rng.uniform(0.5, 1, shape), rng.uniform(0, 0.5, shape)).astype(np.float32)
    alpha[rng.random(shape) < 0.1] = np.nan
    depth = rng.uniform(1, 2, shape).astype(np.float32)
    pairs = outlines.outer_line_pairs.reference(depth, fg, threshold=0.05)
    positions = aa.silhouette_positions_at(fg, alpha)
    for width in (1, 4):
        for crossed, at in ((None, None), (pairs.crossed, positions)):
            assert_close(aa.line_coverage.compiled(shape, pairs, width, crossed=crossed, positions=at),
                         aa.line_coverage.reference(shape, pairs, width, crossed=crossed, positions=at))
    assert_close(aa.edge_distance.compiled(shape, pairs, within=2.0), aa.edge_distance.reference(shape, pairs, within=2.0))
    assert_close(aa.foreground_coverage.compiled(fg), aa.foreground_coverage.reference(fg))


def test_views_into_bigger_arrays():
    passes = sphere_on_floor(200, 120)
    fg = passes.foreground[5:100, 30:190]
    assert not fg.flags.c_contiguous
    assert_close(aa.foreground_coverage.compiled(fg), aa.foreground_coverage.reference(fg))
    pairs = outlines.outer_line_pairs.reference(passes.depth[5:100, 30:190], fg)
    assert_close(aa.line_coverage.compiled(fg.shape, pairs, 2), aa.line_coverage.reference(fg.shape, pairs, 2))
