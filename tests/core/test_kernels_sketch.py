"""The compiled sketch kernels equal the NumPy reference: the colour changes of a picture, and the plain
toon's changes traced from its bands and surface colour without painting it."""

import numpy as np
import pytest

from toon_core import SketchParams
from toon_core.backends import BACKEND_VARIABLE
from toon_core.colour import planar
from toon_core.styles import sketch, toon
from toon_core.styles.stylize import FrameWork
from toon_core.synthetic import sphere_on_floor, still_life

pytest.importorskip("numba")
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the reference on NaN and inf

PLAIN = SketchParams(antialias=False, outer_lines=False, inner_lines=False)


def _frames():
    yield "still_life", still_life(160, 120)
    yield "sphere_noisy", sphere_on_floor(120, 90, noise_seed=3, textured=True, emissive=True)


FRAMES = list(_frames())


def _plain_toon(passes):
    """(painted plain toon, its bands, foreground, surface) of a frame."""
    work = FrameWork(passes)
    shading = work.shading(PLAIN)
    bands = toon.toon_bands(shading, layers=PLAIN.layers, band_source="light", cleanup=PLAIN.band_cleanup)
    return toon.paint(work, PLAIN, planar(passes.shape)), bands, passes.foreground, shading.surface


def _same(compiled, reference):
    assert (compiled is None) == (reference is None)
    if reference is None:
        return
    assert compiled.keys() == reference.keys()
    for axis in reference:
        for a, b in zip(compiled[axis], reference[axis]):
            assert a.shape == b.shape and a.dtype == b.dtype == np.bool_
            np.testing.assert_array_equal(a, b)


def _random_rgb(height, width, seed, *, strange=True):
    rng = np.random.default_rng(seed)
    rgb = rng.random((height, width, 3), dtype=np.float32)
    rgb[: height // 2] = rgb[: height // 2].round(1)  # flat patches and steps
    if strange:
        flat = rgb.reshape(-1)
        chosen = rng.integers(0, flat.size, size=max(flat.size // 20, 1))
        flat[chosen] = rng.choice(np.float32([np.nan, np.inf, -np.inf, -0.5, 1.5]), size=chosen.size)
    return rgb


@pytest.mark.parametrize("frame", FRAMES, ids=lambda f: f[0])
@pytest.mark.parametrize("threshold", [0.15, 0.02])
def test_colour_changes_of_the_painted_toon_are_the_reference(frame, threshold):
    painted = _plain_toon(frame[1])[0]
    reference = sketch.colour_change_pairs.reference(painted, threshold=threshold)
    assert sum(int(m.sum()) for pair in reference.values() for m in pair) > 100  # there are lines
    _same(sketch.colour_change_pairs.compiled(painted, threshold=threshold), reference)


@pytest.mark.parametrize("size", [(1, 1), (1, 9), (9, 1), (2, 2), (37, 53)], ids=str)
def test_colour_changes_of_any_size_layout_and_value_are_the_reference(size):
    rgb = _random_rgb(*size, seed=size[0] * 100 + size[1])
    planes = planar(size)
    planes[...] = rgb
    for image in (rgb, planes, np.ascontiguousarray(np.pad(rgb, ((1, 1), (2, 2), (0, 0))))[1:-1, 2:-2]):
        _same(sketch.colour_change_pairs.compiled(image, threshold=0.1),
              sketch.colour_change_pairs.reference(image, threshold=0.1))


@pytest.mark.parametrize("frame", FRAMES, ids=lambda f: f[0])
def test_traced_changes_are_the_reference_and_the_painted_pictures(frame, monkeypatch):
    painted, bands, drawn, surface = _plain_toon(frame[1])
    compiled = sketch.traced_pairs.compiled(bands, drawn, surface, layers=PLAIN.layers, threshold=0.15)
    assert compiled is not None
    # the reference paints its candidates with toon.band_colour: on the compiled backend exactly the
    # kernel's colours (the NumPy sRGB encoding differs from the compiled one by up to 2e-7)
    monkeypatch.setenv(BACKEND_VARIABLE, "numba")
    _same(compiled, sketch.traced_pairs.reference(bands, drawn, surface, layers=PLAIN.layers, threshold=0.15))
    _same(compiled, sketch.colour_change_pairs.compiled(painted, threshold=0.15))  # tracing without painting
    monkeypatch.setenv(BACKEND_VARIABLE, "numpy")
    numpy_marks = sketch.traced_pairs.reference(bands, drawn, surface, layers=PLAIN.layers, threshold=0.15)
    differing = sum(int((a != b).sum()) for axis in compiled for a, b in zip(compiled[axis], numpy_marks[axis]))
    assert differing <= 2  # only a pair within the encodings' 2e-7 of the threshold may differ


def _random_toon(height, width, seed, *, layers=4, surface_range=(0.0, 1.0), strange=False):
    rng = np.random.default_rng(seed)
    bands = np.repeat(rng.integers(0, layers, size=(height, (width + 3) // 4)), 4, axis=1)[:, :width].astype(np.uint8)
    drawn = np.ones((height, width), bool)
    drawn[:, : width // 3] = False
    drawn[rng.random((height, width)) < 0.05] = False
    low, high = surface_range
    surface = np.repeat(rng.uniform(low, high, size=(height, (width + 1) // 2, 3)), 2, axis=1)[:, :width]
    surface = np.ascontiguousarray(surface, dtype=np.float32)
    surface[..., 1] += rng.normal(0, 0.01, size=(height, width)).astype(np.float32)  # small texture
    if strange:
        surface.reshape(-1)[rng.integers(0, surface.size, size=max(surface.size // 30, 1))] = np.nan
    return bands, drawn, surface


@pytest.mark.parametrize("size", [(1, 1), (1, 9), (9, 1), (2, 2), (40, 61)], ids=str)
@pytest.mark.parametrize("kind", ["within", "beyond_one", "nan"])
def test_traced_changes_of_any_size_and_surface_are_the_reference(size, kind, monkeypatch):
    monkeypatch.setenv(BACKEND_VARIABLE, "numba")
    options = {"within": {}, "beyond_one": {"surface_range": (0.0, 3.0)}, "nan": {"strange": True}}[kind]
    bands, drawn, surface = _random_toon(*size, seed=size[0] + size[1], **options)
    for threshold in (0.15, 0.4):
        _same(sketch.traced_pairs.compiled(bands, drawn, surface, layers=4, threshold=threshold),
              sketch.traced_pairs.reference(bands, drawn, surface, layers=4, threshold=threshold))


def test_traced_changes_give_up_as_the_reference_where_most_pairs_may_change(monkeypatch):
    monkeypatch.setenv(BACKEND_VARIABLE, "numba")
    rng = np.random.default_rng(3)
    bands = rng.integers(0, 4, size=(30, 40)).astype(np.uint8)  # bands change at most pairs
    drawn = np.ones((30, 40), bool)
    surface = rng.random((30, 40, 3), dtype=np.float32)
    assert sketch.traced_pairs.reference(bands, drawn, surface, layers=4, threshold=0.15) is None
    assert sketch.traced_pairs.compiled(bands, drawn, surface, layers=4, threshold=0.15) is None
    drawn[:] = False  # two background pixels never change
    _same(sketch.traced_pairs.compiled(bands, drawn, surface, layers=4, threshold=0.15),
          sketch.traced_pairs.reference(bands, drawn, surface, layers=4, threshold=0.15))


def test_a_change_between_colours_as_bright_is_marked_on_the_first_pixel_as_the_reference():
    # red beside green beside blue: every pair changes, and no pixel of it is darker than the other
    rgb = np.zeros((3, 3, 3), np.float32)
    for col in range(3):
        rgb[:, col, col] = 1
    rgb[1] = rgb[1, ::-1]  # columns and rows alike
    compiled = sketch.colour_change_pairs.compiled(rgb, threshold=0.5)
    _same(compiled, sketch.colour_change_pairs.reference(rgb, threshold=0.5))
    assert compiled[1][0].all() and not compiled[1][1].any()  # along rows, the first of each pair
