"""The compiled pen kernels equal the NumPy reference exactly (levels, steps, jumps, marks, coverage)."""

import numpy as np
import pytest

from toon_core import PenParams
from toon_core.backends import BACKEND_VARIABLE
from toon_core.styles import pen
from toon_core.styles.stylize import FrameWork
from toon_core.synthetic import sphere_on_floor, still_life

pytest.importorskip("numba")
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the reference on NaN and inf


def _shaded(passes):
    intensity = FrameWork(passes).shading(PenParams()).intensity
    return np.ascontiguousarray(intensity), passes.foreground


def _random(height, width, seed=0, *, strange=False):
    rng = np.random.default_rng(seed)
    intensity = rng.random((height, width), dtype=np.float32)
    # smooth stretches (lines to follow) and jumps (creases) alike
    intensity[:, : width // 2] = np.linspace(0.05, 0.95, width // 2, dtype=np.float32)
    drawable = rng.random((height, width)) < 0.9
    if strange:
        values = np.float32([np.nan, np.inf, -np.inf, -3.0, 7.0, 0.8, 0.0, 1.0, 1e30])
        intensity.reshape(-1)[rng.integers(0, intensity.size, size=max(intensity.size // 10, 1))] = \
            rng.choice(values, size=max(intensity.size // 10, 1))
    return intensity, drawable


def _cases():
    yield "still_life", _shaded(still_life(160, 120))
    yield "sphere_noisy", _shaded(sphere_on_floor(120, 90, noise_seed=3, textured=True, emissive=True))
    yield "nan_inf", _random(37, 53, 1, strange=True)
    for height, width in [(1, 1), (1, 9), (9, 1), (2, 2), (3, 17)]:
        yield f"{height}x{width}", _random(height, width, height * 31 + width, strange=True)
    intensity, drawable = _random(20, 30, 5)
    yield "empty_foreground", (intensity, np.zeros_like(drawable))
    yield "strided", (_random(40, 60, 9)[0][::2, 1::2], _random(40, 60, 9)[1][::2, 1::2])  # views


CASES = list(_cases())


def _same(compiled, reference, what=""):
    if isinstance(reference, dict):
        assert compiled.keys() == reference.keys()
        for key in reference:
            _same(compiled[key], reference[key], f"{what}[{key}]")
    elif isinstance(reference, tuple):
        assert len(compiled) == len(reference)
        for index, (a, b) in enumerate(zip(compiled, reference)):
            _same(a, b, f"{what}[{index}]")
    else:
        assert compiled.shape == reference.shape and compiled.dtype == reference.dtype, what
        np.testing.assert_array_equal(compiled, reference, err_msg=what)  # NaN equals NaN here


@pytest.mark.parametrize("case", CASES, ids=lambda c: c[0])
@pytest.mark.parametrize("curve", ["square", "linear"])
def test_original_pairs_are_the_reference(case, curve):
    _, (intensity, drawable) = case
    for options in (dict(), dict(layers=7, white_threshold=0.6, break_threshold=0.2)):
        _same(pen.pen_ink_pairs.compiled(intensity, drawable, curve=curve, **options),
              pen.pen_ink_pairs.reference(intensity, drawable, curve=curve, **options))


@pytest.mark.parametrize("case", CASES, ids=lambda c: c[0])
def test_levels_steps_jumps_and_jump_marks_are_the_reference(case):
    _, (intensity, drawable) = case
    for curve in ("square", "linear"):
        _same(pen.drawable_level.compiled(intensity, drawable, layers=13, curve=curve),
              pen.drawable_level.reference(intensity, drawable, layers=13, curve=curve))
    level = pen.drawable_level.reference(intensity, drawable)
    height, width = level.shape
    rng = np.random.default_rng(height * width)
    breaks = {0: rng.random((height - 1, width)) < 0.05, 1: rng.random((height, width - 1)) < 0.05}
    for given in (None, breaks):
        steps, jumped = pen.jumps.reference(level, given)
        _same(pen.jumps.compiled(level, given), (steps, jumped))
        for white in (0.8, 0.5):
            marks = pen.jump_pairs(intensity, drawable, jumped, level, white_threshold=white)
            _same(pen.jumps_and_marks.compiled(intensity, drawable, level, given, white_threshold=white),
                  (steps, jumped, marks))
            _same(pen.jumps_and_marks.reference(intensity, drawable, level, given, white_threshold=white),
                  (steps, jumped, marks))


@pytest.mark.parametrize("case", CASES, ids=lambda c: c[0])
@pytest.mark.parametrize("width", [1, 2, 3.5])
def test_contour_coverage_is_the_reference(case, width):
    _, (intensity, drawable) = case
    level = pen.drawable_level.reference(intensity, drawable)
    height, breadth = level.shape
    rng = np.random.default_rng(7)
    breaks = {0: rng.random((height - 1, breadth)) < 0.02, 1: rng.random((height, breadth - 1)) < 0.02}
    steps, jumped = pen.jumps.reference(level, breaks)
    blank = (intensity >= np.float32(0.8)) | ~drawable
    for first_line in (pen.first_line(0.8), np.float32(4), np.float32(0)):  # odd and even first lines
        compiled = pen._contour_coverage.compiled(level, steps, jumped, width, blank, first_line)
        _same(compiled, pen._contour_coverage.reference(level, steps, jumped, width, blank, first_line))
        assert compiled.dtype == np.float32 and np.all((compiled >= 0) & (compiled <= 1))


def test_the_compiled_coverage_has_the_reference_lines(monkeypatch):
    # the whole hatching coverage on the compiled kernels (levels, jumps, coverage) is the reference's,
    # and it does draw lines (the comparisons above do not only compare blanks)
    _, (intensity, drawable) = CASES[0]
    monkeypatch.setenv(BACKEND_VARIABLE, "numpy")
    reference = pen.hatching_coverage(intensity, drawable)
    monkeypatch.setenv(BACKEND_VARIABLE, "numba")
    compiled = pen.hatching_coverage(intensity, drawable)
    assert 0.02 < np.mean(compiled[drawable] > 0) < 0.6
    np.testing.assert_array_equal(compiled, reference)
