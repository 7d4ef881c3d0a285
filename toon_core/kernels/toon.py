"""Compiled toon bands and their colours (reference: :mod:`toon_core.styles.toon`).

Each kernel is one pixel's work: count the band edges its light has passed, or
paint its band (the surface colour times the band's light level, the hue kept
where a channel would pass 1, sRGB-encoded).
"""

from __future__ import annotations

import numba
import numpy as np

from . import device, pixel_kernel
from .colour import luminance_rows, srgb_encode_value

_MOST_COUNTED_BANDS = 16
"""Up to this many bands, a pixel's band is the number of band starts its luminance has reached (as the reference)."""


def grid(array: np.ndarray, trailing: int = 0) -> np.ndarray:
    """``array`` (..., *trailing dims) as a 2-D grid of pixels (rows, cols, *trailing dims).

    Fewer than two leading dimensions gain leading 1s (always a view); more are
    folded into the rows (a view when possible, else a copy: check with
    ``np.may_share_memory`` before writing into it).
    """
    lead = array.ndim - trailing
    if lead == 2:
        return array
    if lead < 2:
        return array.reshape((1,) * (2 - lead) + array.shape)
    return array.reshape((-1, array.shape[lead - 1]) + array.shape[lead:])


@device
def fmin(a, b):
    """np.fmin of two scalars: the smaller, a NaN losing to a number."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a <= b else b


@device
def fmax(a, b):
    """np.fmax of two scalars: the larger, a NaN losing to a number."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a >= b else b


@device
def painted_channel(base, factor):
    """One channel of a band's colour: linear ``base`` x ``factor`` sRGB-encoded (which clips it to
    [0, 1]); NaN -> 1, as the reference's np.fmin(channel, 1) makes it."""
    channel = base * factor
    if channel != channel:
        return np.float32(1)
    return srgb_encode_value(channel)


@device
def hue_kept(factor, red, green, blue):
    """``factor`` lowered so that no channel of ``factor`` x colour passes 1 (a black colour: no limit)."""
    brightest = fmax(fmax(red, green), blue)
    return fmin(factor, np.float32(1) / brightest)


@pixel_kernel
def _paint_bands(base, bands, band_levels, level, base_luminance, by_level, by_intensity, out):
    """Each pixel's band colour.

    base : (H, W, 3) float32 linear colour; bands : (H, W) int band in [0, N - 1];
    band_levels : (N,) float32 linear level each band is drawn at;
    level : (H, W) float32 linear level per pixel, used instead of its band's when ``by_level``;
    base_luminance : (H, W) float32 luminance of ``base``, used when ``by_intensity``
    (the band's level is then the luminance the colour is scaled to);
    out : (H, W, 3) float32 display-referred colour (any strides).
    """
    for row in numba.prange(bands.shape[0]):
        for col in range(bands.shape[1]):
            red, green, blue = base[row, col, 0], base[row, col, 1], base[row, col, 2]
            if by_level:
                factor = level[row, col]
            else:
                factor = band_levels[bands[row, col]]
            if by_intensity:
                lum = base_luminance[row, col]
                if not lum > 0:
                    factor = np.float32(0)
                factor = factor / fmax(lum, np.float32(1e-30))
            factor = hue_kept(factor, red, green, blue)
            out[row, col, 0] = painted_channel(red, factor)
            out[row, col, 1] = painted_channel(green, factor)
            out[row, col, 2] = painted_channel(blue, factor)


def band_colour(base, bands, *, layers, scale, base_luminance=None, level=None, out=None):
    """As :func:`toon_core.styles.toon.band_colour`: (..., 3) display-referred colour of each pixel's band."""
    from ..colour import planar
    from ..styles import toon as reference

    if scale not in ("light", "intensity"):
        raise ValueError(f"scale must be 'light' or 'intensity', got {scale!r}")
    bands = np.asarray(bands)
    by_level = level is not None and scale == "light"
    if not by_level and bands.size:  # the bands index the levels: as np.take, the reference's lookup
        lowest, highest = int(bands.min()), int(bands.max())
        if highest >= layers or lowest < -layers:
            raise IndexError(f"band {highest if highest >= layers else lowest} is out of bounds for {layers} bands")
        if lowest < 0:
            bands = np.where(bands < 0, bands + layers, bands)  # counted from the end
    if out is None:
        out = planar(bands.shape)
    base_rows = grid(np.asarray(base, dtype=np.float32), 1)  # any strides: a copy of a view costs more than reading it
    band_rows = np.ascontiguousarray(grid(bands))
    if band_rows.dtype.kind not in "iu":
        band_rows = band_rows.astype(np.intp)
    level_rows = grid(np.asarray(level, dtype=np.float32)) if by_level else _NO_IMAGE
    by_intensity = scale == "intensity"
    lum_rows = _NO_IMAGE
    if by_intensity:
        if base_luminance is None:
            lum_rows = np.empty(band_rows.shape, np.float32)
            luminance_rows(base_rows, lum_rows)
        else:
            lum_rows = grid(np.asarray(base_luminance, dtype=np.float32))
    target = grid(out, 1)
    direct = out.dtype == np.float32 and np.may_share_memory(target, out)
    painted = target if direct else np.empty(band_rows.shape + (3,), np.float32)
    _paint_bands(base_rows, band_rows, reference.band_levels(layers).astype(np.float32), level_rows, lum_rows,
                 by_level, by_intensity, painted)
    if not direct:
        out[...] = painted.reshape(out.shape)
    return out


_NO_IMAGE = np.zeros((1, 1), np.float32)
"""Stands for an image a kernel is told not to read."""


@pixel_kernel
def _counted_bands(luminance, band_starts, bands):
    """bands (H, W) uint8 = how many of ``band_starts`` (ascending linear levels) each pixel's
    ``luminance`` (H, W) float32 has reached (NaN: none)."""
    for row in numba.prange(luminance.shape[0]):
        for col in range(luminance.shape[1]):
            value = luminance[row, col]
            band = 0
            for k in range(band_starts.shape[0]):
                band += value >= band_starts[k]  # (an add, not a branch: 4x faster)
            bands[row, col] = band


@pixel_kernel
def _encoded_bands(luminance, layers, bands):
    """bands (H, W) intp = floor(srgb_encode(luminance) x layers), at most layers - 1."""
    top = layers - 1
    scale = np.float32(layers)
    for row in numba.prange(luminance.shape[0]):
        for col in range(luminance.shape[1]):
            band = int(srgb_encode_value(luminance[row, col]) * scale)
            bands[row, col] = band if band < top else top


def band_index_of_luminance(luminance_linear, layers):
    """As :func:`toon_core.styles.toon.band_index_of_luminance`: (...) band of each linear luminance.

    Up to 16 bands: uint8, equal to the reference.  More: intp from the encoded
    luminance (as the reference, whose NumPy encoding differs by up to 1.2e-7, so
    a pixel within that of a band start may fall on the other side).
    """
    from ..styles.toon import band_starts

    values = np.asarray(luminance_linear)
    rows = np.ascontiguousarray(grid(values), dtype=np.float32)
    if layers > _MOST_COUNTED_BANDS:
        bands = np.empty(rows.shape, np.intp)
        _encoded_bands(rows, layers, bands)
    else:
        bands = np.empty(rows.shape, np.uint8)
        _counted_bands(rows, band_starts(layers).astype(np.float32), bands)
    return bands.reshape(values.shape)
