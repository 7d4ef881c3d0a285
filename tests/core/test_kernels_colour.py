"""The compiled sRGB encoding equals the NumPy reference."""

import numpy as np
import pytest

from toon_core.colour import srgb_encode

pytest.importorskip("numba")


def test_encode_matches_the_reference_on_a_ramp_with_nan_inf_and_out_of_range_values():
    values = np.concatenate([np.linspace(-0.5, 1.5, 100_004, dtype=np.float32),
                             np.array([np.nan, np.inf, -np.inf, 0.0031308, 0.0], np.float32)]).reshape(-1, 13)
    compiled = srgb_encode.compiled(values)
    reference = srgb_encode.reference(values)
    np.testing.assert_allclose(compiled, reference, atol=2e-7, rtol=0)
    assert compiled.dtype == np.float32 and compiled.shape == values.shape


def test_encode_writes_into_a_strided_out():
    values = np.random.default_rng(1).random((13, 11, 3), np.float32)
    out = np.zeros((13, 11, 3), np.float32)
    srgb_encode.compiled(values[..., 1], out=out[..., 1])
    np.testing.assert_allclose(out[..., 1], srgb_encode.reference(values[..., 1]), atol=2e-7)
    assert not out[..., 0].any() and not out[..., 2].any()
