"""Compiled colour encodings (reference: :mod:`toon_core.colour`)."""

from __future__ import annotations

import numba
import numpy as np

from . import device, pixel_kernel

LINEAR_END = np.float32(0.0031308)

ROOT_STEPS = 8192
"""Steps of :data:`ENCODED_BY_ROOT` over the square root of the linear value, [0, 1]."""
ENCODED_BY_ROOT = 1.055 * (np.arange(ROOT_STEPS + 2, dtype=np.float64) / ROOT_STEPS) ** (5 / 6) - 0.055
"""The power piece of the encoding, 1.055 x^(1/2.4) - 0.055, tabulated at x = (k / ROOT_STEPS)^2: over the
square root the curve bends so little that straight lines between its steps stay within 1e-8 of it
(above 0.0031308, where it is used); a table read and an interpolation cost a third of a powf."""


@device
def srgb_encode_value(linear):
    """One linear value -> its sRGB encoding in [0, 1] (clipped first; NaN -> 0).

    Within 6e-8 of the formula in float64, and 1.2e-7 of the NumPy encoding, for every
    float32 in (0.0031308, 1) (checked exhaustively).
    """
    if not linear > 0:  # also NaN
        return np.float32(0)
    if linear >= 1:
        return np.float32(1)
    if linear <= LINEAR_END:
        return np.float32(12.92) * linear
    position = np.sqrt(np.float64(linear)) * ROOT_STEPS  # the power piece, read from its table
    step = int(position)
    low = ENCODED_BY_ROOT[step]
    return np.float32(low + (position - step) * (ENCODED_BY_ROOT[step + 1] - low))


@device
def luminance_value(red, green, blue):
    """BT.709 relative luminance of one linear colour."""
    return np.float32(0.2126) * red + np.float32(0.7152) * green + np.float32(0.0722) * blue


@pixel_kernel
def _encode_rows(linear, out):
    for row in numba.prange(linear.shape[0]):
        for col in range(linear.shape[1]):
            out[row, col] = srgb_encode_value(linear[row, col])


def srgb_encode(linear: np.ndarray, *, out: np.ndarray | None = None) -> np.ndarray:
    """As :func:`toon_core.colour.srgb_encode`: linear [0, 1] -> sRGB-encoded [0, 1]."""
    values = np.asarray(linear, dtype=np.float32)
    if values.ndim == 0:
        from ..colour import srgb_encode as reference

        return reference.reference(values, out=out)
    rows = values.reshape(-1, values.shape[-1]) if values.ndim > 1 else values.reshape(1, -1)
    result = np.empty(values.shape, np.float32)
    _encode_rows(rows, result.reshape(rows.shape))
    if out is None:
        return result
    out[...] = result
    return out


@pixel_kernel
def luminance_rows(rgb, out):
    """(H, W, 3) float32 linear colour -> ``out`` (H, W) relative luminance (any strides)."""
    for row in numba.prange(rgb.shape[0]):
        for col in range(rgb.shape[1]):
            out[row, col] = luminance_value(rgb[row, col, 0], rgb[row, col, 1], rgb[row, col, 2])


def luminance(rgb: np.ndarray, *, out: np.ndarray | None = None) -> np.ndarray:
    """As :func:`toon_core.colour.luminance`: (..., 3) linear RGB -> (...) luminance, into ``out`` if given."""
    from .toon import grid

    rgb = np.asarray(rgb, dtype=np.float32)
    if rgb.ndim < 2 or (out is not None and out.ndim == 0):  # one colour
        from ..colour import luminance as reference

        return reference.reference(rgb, out=out)
    if out is None:
        out = np.empty(rgb.shape[:-1], np.float32)
    target = grid(out)
    direct = out.dtype == np.float32 and np.may_share_memory(target, out)
    result = target if direct else np.empty(target.shape, np.float32)
    luminance_rows(grid(rgb, 1), result)  # any strides: a copy of a view costs more than reading it
    if not direct:
        out[...] = result.reshape(out.shape)
    return out
