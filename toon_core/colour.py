"""Colour encodings: linear light <-> display-referred sRGB, and luminance.

Reference: IEC 61966-2-1 (sRGB transfer function); Rec. ITU-R BT.709 luminance weights.
"""

from __future__ import annotations

import numpy as np

from .backends import compiled_as

LUMINANCE_WEIGHTS = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


_CHUNK_PIXELS = 32768
"""Pixels per chunk of rows in :func:`luminance` (its temporary stays in L1/L2)."""


@compiled_as("colour.luminance")
def luminance(rgb: np.ndarray, *, out: np.ndarray | None = None) -> np.ndarray:
    """(..., 3) linear RGB -> (...) relative luminance (BT.709 weights), into ``out`` if given
    (float32, of shape ``rgb.shape[:-1]``)."""
    rgb = np.asarray(rgb, dtype=np.float32)
    if rgb.ndim < 2 and out is None:  # one colour: a scalar
        out = rgb[..., 0] * LUMINANCE_WEIGHTS[0]
        out += rgb[..., 1] * LUMINANCE_WEIGHTS[1]
        out += rgb[..., 2] * LUMINANCE_WEIGHTS[2]
        return out
    if out is None:
        out = np.empty(rgb.shape[:-1], np.float32)
    if out.ndim == 0:
        return _luminance_into(rgb, out, None)
    rows = max(1, _CHUNK_PIXELS // max(int(np.prod(out.shape[1:])), 1))  # chunks of rows: temporaries stay in cache
    work = np.empty(out[:rows].shape, np.float32)
    for low in range(0, out.shape[0], rows):
        part = out[low:low + rows]
        _luminance_into(rgb[low:low + rows], part, work[:part.shape[0]])
    return out


def _luminance_into(rgb: np.ndarray, out: np.ndarray, work: np.ndarray | None) -> np.ndarray:
    """``out`` = the luminance of ``rgb``, with ``work`` (``out``'s shape) as scratch."""
    np.multiply(rgb[..., 0], LUMINANCE_WEIGHTS[0], out=out)
    out += np.multiply(rgb[..., 1], LUMINANCE_WEIGHTS[1], out=work)
    out += np.multiply(rgb[..., 2], LUMINANCE_WEIGHTS[2], out=work)
    return out


def planar(shape: tuple[int, ...]) -> np.ndarray:
    """An uninitialised (..., 3) float32 image stored channel by channel.

    ``image[..., c]`` is contiguous, which makes per-channel work fast; the array
    still indexes as (..., 3).
    """
    return np.moveaxis(np.empty((3, *shape), np.float32), 0, -1)


def _clip_unit(x: np.ndarray) -> np.ndarray:
    """A float32 copy clipped to [0, 1], with NaN as 0 (fmax/fmin skip NaN)."""
    out = np.fmax(np.asarray(x, dtype=np.float32), np.float32(0))
    if out.ndim == 0:
        return np.asarray(np.fmin(out, np.float32(1)))
    return np.clip(out, _NEGATIVE_INFINITY, np.float32(1), out=out)  # = fmin here (no NaN left), faster


@compiled_as("colour.srgb_encode")
def srgb_encode(linear: np.ndarray, *, out: np.ndarray | None = None) -> np.ndarray:
    """Linear [0, 1] -> sRGB-encoded [0, 1]; clipped to [0, 1] first, NaN becomes 0.

    1.055 x^(1/2.4) is computed as 2^(log2(x) / 2.4 + log2(1.055)): NumPy's
    float32 log2 and exp2 are vectorised and within 2e-7 of the formula in
    float64, and together cost about 60 % of ``np.power`` or of roots.
    ``out``, if given, receives the result (it may be a strided view).
    """
    if out is not None and out.flags.c_contiguous and out.ndim > 0 and out.dtype == np.float32 and \
            np.asarray(linear).dtype == np.float32:  # clipped and encoded in ``out`` itself
        np.fmax(linear, np.float32(0), out=out)
        np.clip(out, _NEGATIVE_INFINITY, np.float32(1), out=out)
        return encode_in_place(out, np.empty_like(out))
    x = _clip_unit(linear)
    if x.ndim == 0:
        return srgb_encode(x.reshape(1))[0]
    return encode_in_place(x, np.empty_like(x), out=out)


_LINEAR_END = np.float32(0.0031308)
_INFINITY, _NEGATIVE_INFINITY = np.float32(np.inf), np.float32(-np.inf)
"""Bounds for np.clip, which with a scalar bound runs faster than np.maximum / np.minimum with one (same values)."""
_LOG2_SCALE = np.float32(np.log2(1.055))


def _power_part(x: np.ndarray) -> np.ndarray:
    """1.055 x^(1/2.4), in place (x > 0)."""
    np.log2(x, out=x)
    x *= np.float32(1 / 2.4)
    x += _LOG2_SCALE
    return np.exp2(x, out=x)


_POWER_AT_LINEAR_END = _power_part(np.array([_LINEAR_END]))[0]
"""power(t), computed as the encoding computes it: so 0 encodes to exactly 0."""


def encode_in_place(x: np.ndarray, work: np.ndarray, *, out: np.ndarray | None = None) -> np.ndarray:
    """:func:`srgb_encode` of ``x`` (already in [0, 1], contiguous), reusing ``x`` and ``work``.

    For loops over channels that want no new full-size arrays: ``x`` is overwritten
    with the result, which is returned (or copied into ``out``).

    Both pieces of the curve at once, without a mask: with t = 0.0031308, where
    the pieces meet (to 3e-8), encode(x) = power(max(x, t)) - power(t) + 12.92 min(x, t).
    """
    _power_part(np.clip(x, _LINEAR_END, _INFINITY, out=work))  # max(x, t)
    work -= _POWER_AT_LINEAR_END
    np.clip(x, _NEGATIVE_INFINITY, _LINEAR_END, out=x)  # min(x, t)
    x *= np.float32(12.92)
    x += work
    if out is None:
        return x
    out[...] = x  # one pass into a strided view beats computing in it
    return out


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """sRGB-encoded [0, 1] -> linear [0, 1]; values are clipped to [0, 1] first."""
    x = np.clip(encoded, 0.0, 1.0).astype(np.float32, copy=False)
    low = x / np.float32(12.92)
    high = np.power((x + np.float32(0.055)) / np.float32(1.055), np.float32(2.4))
    return np.where(x <= np.float32(0.04045), low, high)
