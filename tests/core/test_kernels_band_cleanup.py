"""The compiled band cleanup (two-band majority vote) gives exactly the reference's bands."""

import numpy as np
import pytest

import toon_core.styles.toon as toon
from toon_core.styles.band_cleanup import majority_bands
from toon_core.synthetic import sphere_on_floor, still_life

from recorded_calls import recorded_calls

pytest.importorskip("numba")


def _noisy_bands(rng, shape, layers):
    """Bands of a noisy ramp: specks, slivers, ragged edges, and narrow bands side by side."""
    height, width = shape
    ramp = np.linspace(0, layers - 0.01, max(width, 1))[None, :] + rng.normal(0, 0.35, shape)
    return np.clip(ramp, 0, layers - 1).astype(np.uint8)


@pytest.mark.parametrize("passes", [1, 2, 3])
@pytest.mark.parametrize("shape", [(1, 1), (1, 17), (17, 1), (2, 2), (45, 61)])
def test_votes_on_noisy_bands_and_a_ragged_foreground_equal_the_reference(shape, passes):
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    bands = _noisy_bands(rng, shape, layers=6)
    drawable = rng.random(shape) < 0.8
    reference = majority_bands.reference(bands, drawable, passes=passes)
    compiled = majority_bands.compiled(bands, drawable, passes=passes)
    assert compiled.dtype == np.uint8 and compiled is not bands
    np.testing.assert_array_equal(compiled, reference)


def test_many_bands_and_bands_up_to_255_equal_the_reference():
    rng = np.random.default_rng(7)
    bands = rng.choice(np.array([27, 28, 29, 30, 200, 201, 254, 255], np.uint8), (30, 30))
    drawable = np.ones(bands.shape, bool)
    drawable[:, :4] = False
    np.testing.assert_array_equal(majority_bands.compiled(bands, drawable, passes=2),
                                  majority_bands.reference(bands, drawable, passes=2))


def test_the_input_is_not_changed_and_nothing_voting_changes_nothing():
    bands = _noisy_bands(np.random.default_rng(1), (20, 30), layers=4)
    kept = bands.copy()
    np.testing.assert_array_equal(majority_bands.compiled(bands, np.zeros(bands.shape, bool)), bands)
    majority_bands.compiled(bands, np.ones(bands.shape, bool), passes=3)
    np.testing.assert_array_equal(bands, kept)
    assert majority_bands.compiled(np.zeros((0, 5), np.uint8), np.zeros((0, 5), bool)).shape == (0, 5)
    np.testing.assert_array_equal(majority_bands.compiled(bands, np.ones(bands.shape, bool), passes=0), bands)


@pytest.mark.parametrize("frame", [still_life(200, 150), sphere_on_floor(120, 90, noise_seed=3, textured=True,
                                                                           emissive=True)], ids=["still", "sphere"])
@pytest.mark.parametrize("cleanup", [1, 2])
def test_the_toons_votes_equal_the_reference(monkeypatch, frame, cleanup):
    for args, kwargs in recorded_calls(monkeypatch, toon, "majority_bands", frame, "toon", band_cleanup=cleanup,
                                       light_smoothing=0):
        np.testing.assert_array_equal(majority_bands.compiled(*args, **kwargs),
                                      majority_bands.reference(*args, **kwargs))
