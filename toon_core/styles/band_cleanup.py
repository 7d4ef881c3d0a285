"""Cleaning toon bands: a majority vote between two neighbouring bands.

Quantising a light that varies slowly, or carries a trace of noise, leaves
specks where the light hovers at a band edge: single pixels and one-pixel
slivers of a band inside its neighbour, ragged steps along an edge, and a
one-pixel ring of another band where two surfaces meet inside a pixel.  Each
pass here lets every pixel whose 3x3 neighbourhood holds exactly two adjacent
bands take the band most of the neighbourhood's foreground pixels have (a tie
keeps its own).  That removes specks and slivers, rounds ragged edges, and
leaves a straight band edge exactly where it was.  Windows with three or more
bands (a steep gradient, where every band is narrow) are left alone, so no
band ever disappears from a gradient.  Never wraps around the image borders.
"""

from __future__ import annotations

import numpy as np

from ..backends import compiled_as


@compiled_as("band_cleanup.majority_bands")
def majority_bands(bands: np.ndarray, drawable: np.ndarray, *, passes: int = 2) -> np.ndarray:
    """Bands after ``passes`` rounds of the two-band majority vote (a new array).

    Parameters
    ----------
    bands : (H, W) non-negative int band index (at most 255).
    drawable : (H, W) bool: the pixels that vote and are voted on (the
        foreground); the others keep their band and do not count.
    passes : rounds of voting; each reads one more pixel around every pixel.

    Returns (H, W) uint8.
    """
    result = np.asarray(bands).astype(np.uint8)
    if passes <= 0 or result.size == 0:
        return result
    voting = np.asarray(drawable, bool).view(np.uint8)  # 1 on the foreground, 0 elsewhere
    not_voting = np.subtract(np.uint8(1), voting) * np.uint8(255)  # 255 off the foreground
    voters = _box_sum(voting)  # foreground pixels in each 3x3 window
    # the sums of 9 bands fit in uint8 while bands stay below 29 (the usual few bands)
    sum_type = np.uint8 if int(result.max(initial=0)) <= 28 else np.uint16
    for _ in range(passes):
        voted = result * voting  # 0 off the foreground: adds nothing, raises no maximum
        low = _box_min(np.maximum(result, not_voting))  # 255 off the foreground: lowers no minimum
        high = _box_max(voted)
        low_plus_one = low + np.uint8(1)  # wraps to 0 where no pixel votes: never equals high then
        two_bands = np.equal(high, low_plus_one)
        two_bands &= voting.view(bool)
        at = np.flatnonzero(two_bands)
        if at.size == 0:
            break
        flat = result.reshape(-1)
        low_at, high_at, count = low.reshape(-1)[at], high.reshape(-1)[at], voters.reshape(-1)[at]
        # in a window of bands low and low + 1, the sum of its bands is low x voters + the upper votes
        total = _box_sum(voted.astype(sum_type, copy=False)).reshape(-1)[at].astype(np.uint16)
        upper = total - low_at.astype(np.uint16) * count
        upper *= 2
        goes_up = (upper > count) | ((upper == count) & (flat[at] == high_at))
        flat[at] = low_at + goes_up
    return result


def _box_sum(values: np.ndarray) -> np.ndarray:
    """3x3 sums (over the pixels inside the image), in the dtype of ``values``."""
    return _box(values, np.add)


def _box_min(values: np.ndarray) -> np.ndarray:
    return _box(values, np.minimum)


def _box_max(values: np.ndarray) -> np.ndarray:
    return _box(values, np.maximum)


def _box(values: np.ndarray, combine) -> np.ndarray:
    """``combine`` (a binary ufunc) over each 3x3 window inside the image: rows, then columns."""
    rows = values.copy()
    combine(rows[:, 1:], values[:, :-1], out=rows[:, 1:])
    combine(rows[:, :-1], values[:, 1:], out=rows[:, :-1])
    out = rows.copy()
    combine(out[1:], rows[:-1], out=out[1:])
    combine(out[:-1], rows[1:], out=out[:-1])
    return out
