"""Compiled anti-aliased band edges (reference: :mod:`toon_core.styles.band_edges`)."""

from __future__ import annotations

import numba
import numpy as np

from . import device, pixel_kernel


@device
def _next_to_another_band(bands, row, col):
    """Whether one of the pixel's 4-neighbours (all inside the image) is in another band."""
    own = bands[row, col]
    return (bands[row, col - 1] != own or bands[row, col + 1] != own
            or bands[row - 1, col] != own or bands[row + 1, col] != own)


@device
def _neighbours_alike(drawable, identity, check_identity, row, col):
    """Whether the pixel's 4 neighbours are all drawable and (if ``check_identity``) of its object."""
    if not (drawable[row, col - 1] and drawable[row, col + 1] and drawable[row - 1, col] and drawable[row + 1, col]):
        return False
    if not check_identity:
        return True
    own = identity[row, col]
    return (identity[row, col - 1] == own and identity[row, col + 1] == own
            and identity[row - 1, col] == own and identity[row + 1, col] == own)


@pixel_kernel
def _soft_levels(level, bands, edges, levels, drawable, identity, check_identity, drawn):
    """drawn (H, W) float32: each pixel's band level, blended with the neighbouring band's by coverage
    where a band edge crosses it.

    level : (H, W) float32 linear light level that was banded; bands : (H, W) int in [0, N - 1];
    edges : (N - 1,) float32 linear levels where bands 1 .. N - 1 start; levels : (N,) float32
    linear level each band is drawn at; drawable : (H, W) bool; identity : (H, W) object labels
    (read when ``check_identity``).  Only pixels one or more pixels inside the border are blended.
    """
    height, width = bands.shape
    count = levels.shape[0]
    for row in numba.prange(height):
        for col in range(width):
            band = bands[row, col]
            drawn[row, col] = levels[band]
            if row < 1 or row > height - 2 or col < 1 or col > width - 2:
                continue
            if not drawable[row, col] or not _next_to_another_band(bands, row, col):
                continue
            if not _neighbours_alike(drawable, identity, check_identity, row, col):
                continue
            here = level[row, col]
            gx = (level[row, col + 1] - level[row, col - 1]) * np.float32(0.5)
            gy = (level[row + 1, col] - level[row - 1, col]) * np.float32(0.5)
            gradient = np.sqrt(gx * gx + gy * gy)
            lower_edge = edges[band - 1] if band > 0 else -np.inf
            upper_edge = edges[band] if band < count - 1 else np.inf
            lower_edge, upper_edge = np.float32(lower_edge), np.float32(upper_edge)
            if not (here >= lower_edge and here < upper_edge and gradient > np.float32(1e-6)):
                continue  # the cleanup moved it out of its band, or the level is flat
            below = here - lower_edge  # how far above the band's lower edge, in levels
            above = upper_edge - here
            toward_lower = below <= above
            distance = (below if toward_lower else above) / gradient
            own_share = min(max(np.float32(0.5) + distance, np.float32(0)), np.float32(1))
            if not own_share < 1:
                continue
            other = band - 1 if toward_lower else band + 1
            other = min(max(other, 0), count - 1)
            drawn[row, col] = own_share * levels[band] + (np.float32(1) - own_share) * levels[other]


def soft_band_levels(level, bands, edges, levels, *, drawable, identity=None):
    """As :func:`toon_core.styles.band_edges.soft_band_levels`: (H, W) float32 linear level each pixel
    is drawn at, band edges anti-aliased."""
    from ..styles.band_edges import soft_band_levels as reference

    bands = np.asarray(bands)
    levels = np.asarray(levels)
    if bands.size and (bands.dtype.kind not in "iu" or int(bands.min()) < 0 or int(bands.max()) >= levels.size):
        return reference.reference(level, bands, edges, levels, drawable=drawable, identity=identity)
    bands = np.ascontiguousarray(bands)
    drawn = np.empty(bands.shape, np.float32)
    if bands.shape[0] < 3 or bands.shape[1] < 3 or levels.size < 2:
        drawn[...] = np.take(levels, bands)
        return drawn
    check_identity = identity is not None
    _soft_levels(np.ascontiguousarray(level, dtype=np.float32), bands,
                 np.ascontiguousarray(edges, dtype=np.float32), np.ascontiguousarray(levels, dtype=np.float32),
                 np.ascontiguousarray(drawable, dtype=bool),
                 np.ascontiguousarray(identity) if check_identity else _NO_IDENTITY, check_identity, drawn)
    return drawn


_NO_IDENTITY = np.zeros((1, 1), np.float32)
"""Stands for the object labels when there are none (the kernel does not read it then)."""
