"""The compiled toon bands, band colours and luminance equal the NumPy reference.

Bands are integers: equal.  Colours: within 2e-7 (the two sRGB encodings differ by
up to 1.2e-7), whatever the input, on the views of a canvas the style writes into.
"""

import numpy as np
import pytest

import toon_core.styles.intensity as intensity
import toon_core.styles.toon as toon
from toon_core.colour import luminance
from toon_core.styles.toon import band_colour, band_index_of_luminance, band_starts
from toon_core.synthetic import sphere_on_floor, still_life

from recorded_calls import recorded_calls, strided_like

pytest.importorskip("numba")

COLOUR_TOLERANCE = 2e-7
AWKWARD = pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # the reference, on NaN and inf


def _frames():
    yield "still_life", still_life(200, 150)
    yield "sphere_noisy", sphere_on_floor(120, 90, noise_seed=3, textured=True, emissive=True)


FRAMES = list(_frames())
SETTINGS = [
    {},  # toon: light bands, cleanup, anti-aliased edges (the level given)
    {"antialias": False, "band_cleanup": 0},
    {"band_source": "lit_colour"},
    {"shading": "flat"},
    {"shading": "headlight", "layers": 3},
]


def _settings_id(settings):
    return ",".join(f"{k}={v}" for k, v in settings.items()) or "preset"


@pytest.mark.parametrize("settings", SETTINGS, ids=_settings_id)
@pytest.mark.parametrize("frame", FRAMES, ids=lambda f: f[0])
def test_band_colour_as_the_style_calls_it_writes_the_references_colours_into_a_canvas_view(monkeypatch, frame,
                                                                                           settings):
    _, passes = frame
    for args, kwargs in recorded_calls(monkeypatch, toon, "band_colour", passes, "toon", **settings):
        reference = band_colour.reference(*args, **{**kwargs, "out": None})
        out = strided_like(np.zeros(reference.shape, np.float32), 4)  # (h, w, 3) of an RGBA canvas
        result = band_colour.compiled(*args, **{**kwargs, "out": out})
        assert result is out
        np.testing.assert_allclose(out, reference, atol=COLOUR_TOLERANCE, rtol=0)
        assert np.all(out.base[..., 3] == np.float32(0.25))  # the alpha channel left alone


def _awkward_colours(rng, shape):
    """Colours over and under [0, 1], NaN and inf channels, black pixels."""
    base = rng.uniform(-0.2, 2.5, shape + (3,)).astype(np.float32)
    flat = base.reshape(-1, 3)
    flat[::7] = 0  # black stays black
    flat[1::11, 1] = np.nan
    flat[2::13, 0] = np.inf
    flat[3::17] = np.nan
    flat[4::19, 2] = -np.inf
    flat[5::23] = rng.uniform(0, 1e-6, (len(flat[5::23]), 3))  # nearly black
    return base


@AWKWARD
@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (37, 53)])
@pytest.mark.parametrize("scale", ["light", "intensity"])
def test_band_colour_of_out_of_range_nan_and_inf_colours_equals_the_reference(shape, scale):
    rng = np.random.default_rng(sum(shape))
    layers = 6
    base = _awkward_colours(rng, shape)
    bands = rng.integers(0, layers, shape).astype(np.uint8)
    level = rng.uniform(-0.1, 1.3, shape).astype(np.float32)
    level.reshape(-1)[::5] = np.nan
    for kwargs in ({}, {"level": level}, {"base_luminance": np.abs(level)}):
        reference = band_colour.reference(base, bands, layers=layers, scale=scale, **kwargs)
        compiled = band_colour.compiled(base, bands, layers=layers, scale=scale, **kwargs)
        np.testing.assert_allclose(compiled, reference, atol=COLOUR_TOLERANCE, rtol=0, err_msg=str(kwargs.keys()))
        assert compiled.dtype == np.float32 and compiled.shape == reference.shape


def test_band_colour_of_the_sketchs_pixel_lists_and_of_empty_images():
    rng = np.random.default_rng(5)
    base = rng.random((1000, 3), np.float32)
    bands = rng.integers(0, 8, 1000)
    np.testing.assert_allclose(band_colour.compiled(base, bands, layers=8, scale="light"),
                               band_colour.reference(base, bands, layers=8, scale="light"), atol=COLOUR_TOLERANCE)
    empty = band_colour.compiled(np.zeros((0, 4, 3), np.float32), np.zeros((0, 4), np.uint8), layers=3, scale="light")
    assert empty.shape == (0, 4, 3)


def test_band_colour_with_a_band_past_the_last_raises_as_the_reference():
    base = np.full((2, 2, 3), 0.5, np.float32)
    bands = np.full((2, 2), 5, np.uint8)
    with pytest.raises(IndexError):
        band_colour.reference(base, bands, layers=5, scale="light")
    with pytest.raises(IndexError):
        band_colour.compiled(base, bands, layers=5, scale="light")
    with pytest.raises(IndexError):  # (no NumPy reference is called under the kernels' lock: it would wait forever)
        band_colour.compiled(base, bands, layers=5, scale="intensity")
    negative = np.array([[-1, 0], [-5, 4]])  # counted from the end, as np.take does
    for scale in ("light", "intensity"):
        np.testing.assert_allclose(band_colour.compiled(base, negative, layers=5, scale=scale),
                                   band_colour.reference(base, negative, layers=5, scale=scale), atol=COLOUR_TOLERANCE)
    with pytest.raises(ValueError, match="scale"):
        band_colour.compiled(base, bands, layers=5, scale="shadow")


def test_band_colour_keeps_the_hue_where_a_channel_would_pass_one():
    base = np.array([[[4.0, 2.0, 1.0]]], np.float32)  # emission: the top band scales down to R = 1
    colour = band_colour.compiled(base, np.array([[4]]), layers=5, scale="light")
    assert colour[0, 0, 0] == 1.0
    np.testing.assert_allclose(colour, band_colour.reference(base, np.array([[4]]), layers=5, scale="light"),
                               atol=COLOUR_TOLERANCE)


def _luminances(rng, shape):
    """Luminances exactly at every band start (and a float32 step either side), NaN, inf, negatives."""
    values = rng.uniform(-0.1, 1.2, shape).astype(np.float32)
    flat = values.reshape(-1)
    starts = np.concatenate([band_starts(n) for n in range(1, 17)]).astype(np.float32)
    exact = np.concatenate([starts, np.nextafter(starts, np.float32(0)), np.nextafter(starts, np.float32(2)),
                            np.float32([np.nan, np.inf, -np.inf, 0, 1])])
    flat[:min(exact.size, flat.size)] = exact[:flat.size]
    return values


@pytest.mark.parametrize("layers", [1, 2, 5, 16])
@pytest.mark.parametrize("shape", [(1, 1), (1, 300), (300, 1), (41, 29)])
def test_band_index_of_luminance_is_equal_to_the_reference_at_every_band_start(layers, shape):
    values = _luminances(np.random.default_rng(layers), shape)
    compiled = band_index_of_luminance.compiled(values, layers)
    reference = band_index_of_luminance.reference(values, layers)
    assert compiled.dtype == reference.dtype and compiled.shape == reference.shape
    np.testing.assert_array_equal(compiled, reference)


def test_band_index_of_luminance_with_many_bands_is_the_encoded_luminances_band():
    values = _luminances(np.random.default_rng(2), (50, 40))
    compiled = band_index_of_luminance.compiled(values, 60)
    reference = band_index_of_luminance.reference(values, 60)
    assert compiled.dtype == reference.dtype
    # the encodings differ by 1.2e-7 at most: only a luminance that close to a band start may differ
    assert np.count_nonzero(compiled != reference) <= 2
    assert np.abs(compiled.astype(int) - reference).max() <= 1


@pytest.mark.parametrize("frame", FRAMES, ids=lambda f: f[0])
def test_band_index_of_luminance_as_the_style_calls_it(monkeypatch, frame):
    _, passes = frame
    for args, kwargs in recorded_calls(monkeypatch, toon, "band_index_of_luminance", passes, "toon"):
        np.testing.assert_array_equal(band_index_of_luminance.compiled(*args, **kwargs),
                                      band_index_of_luminance.reference(*args, **kwargs))


@pytest.mark.parametrize("frame", FRAMES, ids=lambda f: f[0])
def test_luminance_as_the_shading_calls_it_is_equal(monkeypatch, frame):
    _, passes = frame
    for args, kwargs in recorded_calls(monkeypatch, intensity, "luminance", passes, "toon"):
        reference = luminance.reference(*args, **kwargs)
        compiled = luminance.compiled(*args, **{**kwargs, "out": None})
        np.testing.assert_array_equal(compiled, reference)  # the same three products, summed in the same order


@AWKWARD
def test_luminance_writes_into_out_views_and_takes_any_layout():
    rng = np.random.default_rng(3)
    rgb = _awkward_colours(rng, (23, 31))
    reference = luminance.reference(rgb)
    planar = np.moveaxis(np.ascontiguousarray(np.moveaxis(rgb, -1, 0)), 0, -1)
    canvas = np.zeros((23, 40), np.float32)
    assert luminance.compiled(planar, out=canvas[:, 5:36]) is not None
    np.testing.assert_array_equal(canvas[:, 5:36], reference)
    assert not canvas[:, :5].any() and not canvas[:, 36:].any()
    np.testing.assert_array_equal(luminance.compiled(rgb.reshape(-1, 3)), reference.reshape(-1))
    np.testing.assert_array_equal(luminance.compiled(rgb.reshape(23, 31, 1, 3)), reference.reshape(23, 31, 1))
    np.testing.assert_array_equal(luminance.compiled(rgb[0, 1]), reference[0, 1])
    assert luminance.compiled(np.zeros((0, 3), np.float32)).shape == (0,)
