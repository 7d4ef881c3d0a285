"""The compiled canvas finishing (lines over colour, alpha, ink on paper) equals the reference,
written into strided views of an RGBA canvas as the styles call it."""

import numpy as np
import pytest

import toon_core.styles.compose as compose
from toon_core.styles.compose import ink_on_paper, lines_over_colour, toon_alpha
from toon_core.synthetic import sphere_on_floor, still_life

from recorded_calls import fresh, recorded_calls, strided_like

pytest.importorskip("numba")

EXACT = dict(atol=0, rtol=0)  # the same float32 operations per pixel, in the same order
FRAMES = [("still_life", still_life(200, 150)),
          ("sphere_noisy", sphere_on_floor(120, 90, noise_seed=3, textured=True, emissive=True))]
SETTINGS = [{}, {"antialias": False}, {"transparent": True}, {"antialias": False, "transparent": True},
            {"debug": True}, {"debug": True, "antialias": False}]


def _settings_id(settings):
    return ",".join(f"{k}={v}" for k, v in settings.items()) or "preset"


def _both(function, args, kwargs, image_of):
    """Run the reference and the kernel on copies of the same arguments; return what each wrote."""
    reference_args, compiled_args = fresh((args, kwargs)), fresh((args, kwargs))
    function.reference(*reference_args[0], **reference_args[1])
    function.compiled(*compiled_args[0], **compiled_args[1])
    return image_of(reference_args), image_of(compiled_args)


@pytest.mark.parametrize("settings", SETTINGS, ids=_settings_id)
@pytest.mark.parametrize("frame", FRAMES, ids=lambda f: f[0])
def test_the_toons_lines_and_alpha_equal_the_reference_in_a_canvas_view(monkeypatch, frame, settings):
    _, passes = frame
    for name in ("lines_over_colour", "toon_alpha"):
        function = getattr(compose, name)
        for args, kwargs in recorded_calls(monkeypatch, compose, name, passes, "toon", **settings):
            image = args[0]
            channels = image.shape[2]
            reference, compiled = strided_like(image, channels + 1), strided_like(image, channels + 1)
            function.reference(reference, *args[1:], **kwargs)
            function.compiled(compiled, *args[1:], **kwargs)
            np.testing.assert_allclose(compiled.base, reference.base, **EXACT, err_msg=name)


@pytest.mark.parametrize("style", ["pen", "sketch"])
@pytest.mark.parametrize("transparent", [False, True])
def test_ink_on_paper_as_pen_and_sketch_call_it(monkeypatch, style, transparent):
    passes = still_life(160, 120)
    for args, kwargs in recorded_calls(monkeypatch, compose, "ink_on_paper", passes, style, transparent=transparent):
        reference, compiled = _both(ink_on_paper, args, kwargs, lambda a: a[0][0])
        np.testing.assert_allclose(compiled, reference, **EXACT)


def _coverages(rng, shape, *, masks):
    """Fill with soft edges and holes, outer and inner lines crossing it, some NaN."""
    height, width = shape
    yy, xx = np.mgrid[:height, :width]
    fill = np.clip((min(height, width) / 2.5 - np.hypot(yy - height / 2, xx - width / 2)) / 2, 0, 1)
    fill[rng.random(shape) < 0.05] = 0.3
    outer = np.clip(1 - np.abs(np.hypot(yy - height / 2, xx - width / 2) - min(height, width) / 2.5), 0, 1)
    inner = np.clip(1 - np.abs(xx - yy) / 1.5, 0, 1) * (fill > 0.5)
    if masks:
        return fill >= 0.5, outer > 0.5, inner > 0.5
    fill, outer, inner = (c.astype(np.float32) for c in (fill, outer, inner))
    fill.reshape(-1)[::89] = np.nan
    outer.reshape(-1)[::97] = np.nan
    return fill, outer, inner


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # the reference, on NaN coverage
@pytest.mark.parametrize("masks", [True, False])
@pytest.mark.parametrize("debug", [False, True])
@pytest.mark.parametrize("shape", [(1, 1), (1, 13), (13, 1), (2, 2), (33, 47)])
def test_lines_and_alpha_of_synthetic_coverages_equal_the_reference(shape, debug, masks):
    rng = np.random.default_rng(shape[0] * 31 + shape[1])
    fill, outer, inner = _coverages(rng, shape, masks=masks)
    colour = rng.random(shape + (3,), np.float32)
    lines = dict(fill=fill, outer=outer, inner=inner)
    reference, compiled = strided_like(colour, 4), strided_like(colour, 4)
    lines_over_colour.reference(reference, **lines, inner_darkness=0.3, debug=debug)
    assert lines_over_colour.compiled(compiled, **lines, inner_darkness=0.3, debug=debug) is compiled
    np.testing.assert_allclose(compiled.base, reference.base, **EXACT)
    for transparent in (False, True):
        reference_canvas, compiled_canvas = reference.base.copy(), reference.base.copy()
        toon_alpha.reference(reference_canvas, **lines, transparent=transparent)
        toon_alpha.compiled(compiled_canvas, **lines, transparent=transparent)
        np.testing.assert_allclose(compiled_canvas, reference_canvas, **EXACT)


def test_partly_covered_background_takes_its_foreground_neighbours_colour_before_its_lines():
    fill = np.float32([[0.0, 0.3, 1.0, 1.0]])
    outer = np.float32([[0.0, 0.0, 0.6, 0.0]])  # the neighbour the colour comes from has a line
    inner = np.zeros_like(fill)
    colour = np.float32([[[0.1, 0.1, 0.1], [0.9, 0.9, 0.9], [0.2, 0.4, 0.6], [0.5, 0.5, 0.5]]])
    reference, compiled = colour.copy(), colour.copy()
    lines_over_colour.reference(reference, fill=fill, outer=outer, inner=inner, inner_darkness=0.3)
    lines_over_colour.compiled(compiled, fill=fill, outer=outer, inner=inner, inner_darkness=0.3)
    np.testing.assert_array_equal(compiled, reference)
    expected = colour[0, 2] * np.float32(0.3) + np.float32(0.7)  # its neighbour's own colour, over white
    np.testing.assert_allclose(compiled[0, 1], expected, rtol=1e-6)


@pytest.mark.parametrize("ink_type", [bool, np.float32])
def test_ink_on_paper_of_synthetic_ink(ink_type):
    ink = (np.random.default_rng(2).random((17, 23)) ** 3).astype(ink_type) if ink_type is np.float32 else \
        np.random.default_rng(2).random((17, 23)) < 0.3
    for transparent in (False, True):
        reference, compiled = np.full((2, 17, 23, 4), 0.5, np.float32)
        ink_on_paper.reference(reference, ink, transparent=transparent)
        ink_on_paper.compiled(compiled, ink, transparent=transparent)
        np.testing.assert_array_equal(compiled, reference)
