"""Every style and preset gives the same picture on the compiled kernels and on the NumPy reference.

Agreement: within 2/255 on at least 99.5 % of the pixels (float rounding moves an
anti-aliased edge by a hair); with the original shader's settings (no anti-aliasing,
no band cleanup, no smoothing) every pixel is equal within 1e-5.
"""

import warnings

import numpy as np
import pytest

import toon_core
from toon_core.backends import BACKEND_VARIABLE, backend, compiled_as
from toon_core.synthetic import sphere_on_floor, still_life

pytest.importorskip("numba")

ORIGINAL = {"antialias": False, "light_smoothing": 0, "inner_hysteresis": 1.0}


def _frames():
    yield "still_life", still_life(240, 180)
    yield "sphere_noisy", sphere_on_floor(150, 200, noise_seed=4, textured=True, emissive=True)


def _both(monkeypatch, passes, styles):
    monkeypatch.setenv(BACKEND_VARIABLE, "numpy")
    reference = toon_core.stylize_many(passes, styles)
    monkeypatch.setenv(BACKEND_VARIABLE, "numba")
    assert backend() == "numba"
    compiled = toon_core.stylize_many(passes, styles)
    return reference, compiled


@pytest.mark.parametrize("frame", list(_frames()), ids=lambda f: f[0])
def test_every_preset_agrees_on_both_backends(monkeypatch, frame):
    _, passes = frame
    styles = {name: name for name in toon_core.PRESETS}
    reference, compiled = _both(monkeypatch, passes, styles)
    for name in styles:
        difference = np.abs(compiled[name] - reference[name]).max(axis=-1)
        agreeing = np.mean(difference <= 2 / 255)
        assert agreeing >= 0.995, f"{name}: {agreeing:.2%} of pixels within 2/255"


@pytest.mark.parametrize("name", ["toon", "debug", "sketch", "pen"])
def test_original_settings_are_equal_on_both_backends(monkeypatch, name):
    passes = still_life(200, 150)
    params = toon_core.preset(name, **ORIGINAL, **({"band_cleanup": 0} if name != "pen" else {}))
    reference, compiled = _both(monkeypatch, passes, {name: params})
    np.testing.assert_allclose(compiled[name], reference[name], atol=1e-5, err_msg=name)


def test_the_environment_forces_the_reference(monkeypatch):
    monkeypatch.setenv(BACKEND_VARIABLE, "numpy")
    assert backend() == "numpy"
    monkeypatch.setenv(BACKEND_VARIABLE, "numba")
    assert backend() == "numba"


def test_a_kernel_that_fails_to_compile_falls_back_with_one_warning(monkeypatch, tmp_path):
    import numba

    @numba.njit
    def broken(values):
        return values.no_such_attribute  # a typing error, raised at the first call

    import toon_core.kernels.colour as kernels

    monkeypatch.setattr(kernels, "broken_for_test", lambda values: broken(values), raising=False)

    @compiled_as("colour.broken_for_test")
    def doubled(values):
        return values * 2

    monkeypatch.setenv(BACKEND_VARIABLE, "numba")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = doubled(np.ones(3, np.float32))
        second = doubled(np.ones(3, np.float32))
    np.testing.assert_array_equal(first, 2)
    np.testing.assert_array_equal(second, 2)
    messages = [str(w.message) for w in caught if issubclass(w.category, toon_core.ToonWarning)]
    assert len(messages) == 1 and "colour.broken_for_test" in messages[0] and "NumPy reference" in messages[0]


def test_the_compiled_backend_is_the_default_where_the_project_is_installed(monkeypatch):
    monkeypatch.delenv(BACKEND_VARIABLE, raising=False)
    assert backend() == "numba"  # numba is a dependency: make test's setup installs it


def test_without_numba_the_reference_runs_with_one_warning_saying_why():
    import subprocess
    import sys

    code = (
        "import sys, warnings\n"
        "sys.modules['numba'] = None  # as if Numba were missing or failed to load\n"
        "warnings.simplefilter('always')\n"
        "import toon_core\n"
        "from toon_core.synthetic import still_life\n"
        "with warnings.catch_warnings(record=True) as caught:\n"
        "    warnings.simplefilter('always')\n"
        "    pictures = toon_core.stylize_many(still_life(40, 30), {n: n for n in toon_core.PRESETS})\n"
        "    print(toon_core.backend())\n"
        "said = [str(w.message) for w in caught if issubclass(w.category, toon_core.ToonWarning)]\n"
        "print(len(said)); print(said[0] if said else '')\n"
        "assert all(p.shape == (30, 40, 4) for p in pictures.values())\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**__import__("os").environ, BACKEND_VARIABLE: "numba"})
    assert done.returncode == 0, done.stderr
    chosen, count, message = done.stdout.strip().splitlines()
    assert chosen == "numpy"
    assert count == "1", done.stdout
    assert "Numba could not be imported" in message and "NumPy reference" in message


@pytest.mark.parametrize("size", [(1, 1), (1, 7), (7, 1), (2, 2), (3, 5)], ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("chosen", ["numba", "numpy"])
def test_every_style_draws_every_image_size_from_one_pixel_up(monkeypatch, size, chosen):
    monkeypatch.setenv(BACKEND_VARIABLE, chosen)
    height, width = size
    big = still_life(64, 48)  # a crop of a real frame: foreground, lines and light in a few pixels
    passes = big.crop(slice(20, 20 + height), slice(30, 30 + width))
    pictures = toon_core.stylize_many(passes, {name: name for name in toon_core.PRESETS})
    for name, picture in pictures.items():
        assert picture.shape == (height, width, 4), name
        assert np.isfinite(picture).all() and picture.min() >= 0 and picture.max() <= 1, name
