"""The compiled anti-aliased band edges give the reference's levels."""

import numpy as np
import pytest

import toon_core.styles.toon as toon
from toon_core.styles.band_edges import soft_band_levels
from toon_core.styles.toon import band_index_of_luminance, band_levels, band_starts
from toon_core.synthetic import sphere_on_floor, still_life

from recorded_calls import recorded_calls

pytest.importorskip("numba")

TOLERANCE = 0.0  # the same float32 operations in the same order


def _case(rng, shape, layers, *, cleaned=False):
    """A smooth light with noise, its bands (some moved by a 'cleanup'), a ragged foreground, objects."""
    height, width = shape
    yy, xx = np.mgrid[:height, :width]
    level = (0.5 + 0.45 * np.sin(xx / 7.0) * np.cos(yy / 5.0) + rng.normal(0, 0.01, shape)).astype(np.float32)
    level.reshape(-1)[::97] = np.nan
    level.reshape(-1)[5::101] = np.inf
    bands = band_index_of_luminance(level, layers)
    if cleaned:  # bands moved off their level, as the cleanup does
        moved = rng.random(shape) < 0.05
        bands[moved] = np.clip(bands[moved].astype(int) + 1, 0, layers - 1)
    drawable = rng.random(shape) < 0.9
    identity = (xx // 13 + yy // 17).astype(np.float32)
    return level, bands, drawable, identity


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # the reference, on inf levels
@pytest.mark.parametrize("layers", [2, 4, 7])
@pytest.mark.parametrize("shape", [(1, 1), (2, 30), (30, 2), (3, 3), (48, 64)])
def test_levels_equal_the_reference_with_and_without_objects(shape, layers):
    rng = np.random.default_rng(layers * 1000 + shape[0])
    level, bands, drawable, identity = _case(rng, shape, layers, cleaned=True)
    edges, levels = band_starts(layers), band_levels(layers)
    for ids in (None, identity):
        reference = soft_band_levels.reference(level, bands, edges, levels, drawable=drawable, identity=ids)
        compiled = soft_band_levels.compiled(level, bands, edges, levels, drawable=drawable, identity=ids)
        assert compiled.dtype == np.float32 and compiled.shape == reference.shape
        np.testing.assert_allclose(compiled, reference, atol=TOLERANCE, rtol=0)
    if min(shape) > 10:
        assert np.count_nonzero(reference != np.take(levels, bands)) > 20  # edges were blended


def test_one_band_and_a_band_past_the_last_behave_as_the_reference():
    level, bands, drawable, _ = _case(np.random.default_rng(1), (10, 10), 3)
    one = soft_band_levels.compiled(level, np.zeros_like(bands), band_starts(1), band_levels(1), drawable=drawable)
    np.testing.assert_array_equal(one, np.ones((10, 10), np.float32))
    bands[3, 3] = 9
    with pytest.raises(IndexError):
        soft_band_levels.compiled(level, bands, band_starts(3), band_levels(3), drawable=drawable)


@pytest.mark.parametrize("frame", [still_life(200, 150), sphere_on_floor(120, 90, noise_seed=3, textured=True,
                                                                           emissive=True)], ids=["still", "sphere"])
def test_the_toons_band_edges_equal_the_reference(monkeypatch, frame):
    for args, kwargs in recorded_calls(monkeypatch, toon, "soft_band_levels", frame, "toon"):
        reference = soft_band_levels.reference(*args, **kwargs)
        np.testing.assert_allclose(soft_band_levels.compiled(*args, **kwargs), reference, atol=TOLERANCE, rtol=0)
