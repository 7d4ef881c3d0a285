"""Measures of a stylized picture's quality, for the tests and the measuring scripts.

Small band islands (the speckle an artist sees), neighbourhoods of lines and
edges, and chromaticity.  Pure NumPy, no SciPy; none is on a style's hot path.
"""

from __future__ import annotations

import numpy as np


def components(labels_in: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(H, W) int: 4-connected components of equal ``labels_in`` inside ``mask`` (-1 outside).

    Each component is named by the flat index of one of its pixels (min-label
    propagation with pointer jumping: vectorised, no SciPy).
    """
    height, width = mask.shape
    label = np.where(mask, np.arange(height * width).reshape(height, width), height * width)
    same_h = mask[:, :-1] & mask[:, 1:] & (labels_in[:, :-1] == labels_in[:, 1:])
    same_v = mask[:-1] & mask[1:] & (labels_in[:-1] == labels_in[1:])
    while True:
        before = label.copy()
        left, right = label[:, :-1], label[:, 1:]
        np.minimum(left, np.where(same_h, right, left), out=left)
        np.minimum(right, np.where(same_h, left, right), out=right)
        up, down = label[:-1], label[1:]
        np.minimum(up, np.where(same_v, down, up), out=up)
        np.minimum(down, np.where(same_v, up, down), out=down)
        flat = label.reshape(-1)
        inside = flat < height * width
        flat[inside] = flat[flat[inside]]  # jump to the label's label
        if np.array_equal(before, label):
            break
    return np.where(mask, label, -1)


def small_islands(bands: np.ndarray, mask: np.ndarray, *, below: int = 9) -> int:
    """How many 4-connected regions of one band inside ``mask`` have fewer than ``below`` pixels."""
    label = components(bands, mask)
    sizes = np.bincount(label[mask])
    return int(np.count_nonzero((sizes > 0) & (sizes < below)))


def near(mask: np.ndarray, distance: int) -> np.ndarray:
    """(H, W) bool: pixels within ``distance`` (Chebyshev) of ``mask``, no wrap-around."""
    out = mask.copy()
    for _ in range(distance):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        out = grown
    return out


def hue_of(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) chromaticity (r, g, b) / (r + g + b) of linear colours; 0 where the colour is black."""
    total = rgb.sum(axis=-1, keepdims=True)
    return np.divide(rgb, total, out=np.zeros_like(rgb), where=total > 0)
