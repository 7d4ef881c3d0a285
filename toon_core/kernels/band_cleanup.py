"""Compiled band cleanup: the two-band majority vote (reference: :mod:`toon_core.styles.band_cleanup`)."""

from __future__ import annotations

import numba
import numpy as np

from . import device, pixel_kernel


@device
def _one_band_around(bands, row, col):
    """Whether the pixel and its 8 neighbours (all inside the image) are of one band: no vote to hold."""
    own = bands[row, col]
    for y in (row - 1, row, row + 1):
        if bands[y, col - 1] != own or bands[y, col] != own or bands[y, col + 1] != own:
            return False
    return True


@device
def _window_votes(bands, drawable, row, col):
    """(lowest band, highest band, voters, sum of bands) over the drawable pixels of the 3x3 window
    around (row, col), inside the image."""
    height, width = bands.shape
    inside = 0 < row < height - 1 and 0 < col < width - 1  # the whole window is in the image
    low, high, voters, total = 255, 0, 0, 0
    for y in (row - 1, row, row + 1):
        for x in (col - 1, col, col + 1):
            if (inside or (0 <= y < height and 0 <= x < width)) and drawable[y, x]:
                band = bands[y, x]
                low = min(low, band)
                high = max(high, band)
                voters += 1
                total += band
    return low, high, voters, total


@pixel_kernel
def _vote(bands, drawable, voted):
    """One round of the vote: ``voted`` (H, W) uint8 from ``bands`` (H, W) uint8, ``drawable`` (H, W) bool.

    A drawable pixel whose 3x3 window (inside the image) holds drawable pixels of
    exactly two adjacent bands, low and low + 1, takes the band most of them have;
    a tie keeps its own.  Every other pixel keeps its band.
    """
    height, width = bands.shape
    for y in numba.prange(height):
        row = np.int64(y)  # (prange's index may be unsigned: row - 1 must not wrap)
        for col in range(width):
            own = bands[row, col]
            voted[row, col] = own
            if not drawable[row, col]:
                continue
            if 0 < row < height - 1 and 0 < col < width - 1 and _one_band_around(bands, row, col):
                continue  # inside a band (most pixels): nothing to vote on
            low, high, voters, total = _window_votes(bands, drawable, row, col)
            if high != low + 1:
                continue
            upper = total - low * voters  # the pixels of band low + 1
            if 2 * upper > voters or (2 * upper == voters and own == high):
                voted[row, col] = high
            else:
                voted[row, col] = low


def majority_bands(bands, drawable, *, passes=2):
    """As :func:`toon_core.styles.band_cleanup.majority_bands`: (H, W) uint8 bands after ``passes`` votes."""
    result = np.asarray(bands).astype(np.uint8)
    if passes <= 0 or result.size == 0:
        return result
    voting = np.ascontiguousarray(drawable, dtype=bool)
    spare = np.empty_like(result)
    for _ in range(passes):
        _vote(result, voting, spare)
        result, spare = spare, result
    return result
