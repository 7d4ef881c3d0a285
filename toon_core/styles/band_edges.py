"""Anti-aliased band edges: pixels a band edge crosses get both bands' light, by coverage.

A band edge is the contour where the light level crosses a band's threshold.
Quantising each pixel's centre draws it as a staircase of whole pixels.  Here a
pixel next to another band (a 4-neighbour in the band below or above) is
treated as a box the contour crosses: with the light level ``L`` and its
gradient ``g`` (central differences, in levels per pixel), the contour lies
``(L - e) / |g|`` pixels from the centre, so the pixel's own band covers
``clip(0.5 + (L - e) / |g|, 0, 1)`` of it and the neighbouring band the rest.
The pixel is drawn at the light level blended by those shares: in linear light,
as a supersampled render would average it.

Pixels are left hard where the estimate means nothing: next to the border of the
picture or of the drawable region, next to another object, where the band was
changed by the band cleanup (the level lies outside its band), and where the
level is flat.  Nothing wraps around the image borders.
"""

from __future__ import annotations

import numpy as np

from ..backends import compiled_as


@compiled_as("band_edges.soft_band_levels")
def soft_band_levels(
    level: np.ndarray,
    bands: np.ndarray,
    edges: np.ndarray,
    levels: np.ndarray,
    *,
    drawable: np.ndarray,
    identity: np.ndarray | None = None,
) -> np.ndarray:
    """(H, W) float32 linear light level each pixel is drawn at, band edges anti-aliased (a new array).

    Parameters
    ----------
    level : (H, W) linear light level that was banded.
    bands : (H, W) int band of each pixel, in [0, N - 1].
    edges : (N - 1,) linear levels where bands 1 .. N - 1 start (ascending).
    levels : (N,) linear level each band is drawn at.
    drawable : (H, W) bool, the foreground.
    identity : (H, W) object labels, optional: pixels next to another object stay hard.

    Away from band edges the result is ``levels[bands]``.
    """
    drawn = np.take(levels, bands).astype(np.float32, copy=False)
    height, width = bands.shape
    if height < 3 or width < 3 or levels.size < 2:
        return drawn
    inner = (slice(1, -1), slice(1, -1))
    b = bands
    # interior pixels with a 4-neighbour in another band
    changes = b[1:-1, 1:-1] != b[1:-1, :-2]
    changes |= b[1:-1, 1:-1] != b[1:-1, 2:]
    changes |= b[1:-1, 1:-1] != b[:-2, 1:-1]
    changes |= b[1:-1, 1:-1] != b[2:, 1:-1]
    changes &= drawable[inner]
    rows, cols = np.divmod(np.flatnonzero(changes), width - 2)
    rows += 1
    cols += 1
    if rows.size == 0:
        return drawn
    flat = rows * width + cols
    neighbours = (flat - 1, flat + 1, flat - width, flat + width)
    fg = drawable.reshape(-1)
    keep = np.ones(flat.size, bool)
    for n in neighbours:
        keep &= fg[n]
    if identity is not None:
        ids = identity.reshape(-1)
        own = ids[flat]
        for n in neighbours:
            keep &= ids[n] == own
    flat = flat[keep]
    left, right, up, down = (n[keep] for n in neighbours)
    values = level.reshape(-1)
    here = values[flat]
    gx = (values[right] - values[left]) * np.float32(0.5)
    gy = (values[down] - values[up]) * np.float32(0.5)
    gradient = np.sqrt(gx * gx + gy * gy)
    band = bands.reshape(-1)[flat].astype(np.intp)
    count = levels.size
    lower_edge = np.where(band > 0, edges[np.maximum(band - 1, 0)], -np.inf).astype(np.float32)
    upper_edge = np.where(band < count - 1, edges[np.minimum(band, count - 2)], np.inf).astype(np.float32)
    inside = (here >= lower_edge) & (here < upper_edge) & (gradient > np.float32(1e-6))
    below = here - lower_edge  # how far above the band's lower edge, in levels
    above = upper_edge - here
    toward_lower = below <= above
    distance = np.where(toward_lower, below, above) / np.where(inside, gradient, np.float32(1))
    own_share = np.clip(np.float32(0.5) + distance, np.float32(0), np.float32(1))
    other = np.where(toward_lower, band - 1, band + 1).clip(0, count - 1)
    blended = own_share * levels[band] + (np.float32(1) - own_share) * levels[other]
    soft = inside & (own_share < 1)
    drawn.reshape(-1)[flat[soft]] = blended[soft].astype(np.float32)
    return drawn
