"""Sketch: ink wherever a colour image changes."""

from __future__ import annotations

import numpy as np

from . import neighbours as nb


def colour_change_ink(rgb: np.ndarray, *, threshold: float = 0.15) -> np.ndarray:
    """(H, W) bool: pixels whose RGB distance to a 4-neighbour exceeds ``threshold``.

    Parameters
    ----------
    rgb : (H, W, 3) display-referred colour in [0, 1].
    threshold : Euclidean RGB distance.

    Each change is inked once, on the darker pixel of the pair, so lines are one
    pixel wide.
    """
    brightness = rgb.sum(axis=-1)
    pairs = {}
    for axis in nb.AXES:
        a, b = nb.first(rgb, axis), nb.second(rgb, axis)
        distance_squared = np.zeros(a.shape[:2], np.float32)
        for channel in range(3):
            delta = b[..., channel] - a[..., channel]
            delta *= delta
            distance_squared += delta
        change = distance_squared > np.float32(threshold) ** 2
        first_darker = nb.first(brightness, axis) <= nb.second(brightness, axis)
        pairs[axis] = (change & first_darker, change & ~first_darker)
    return nb.mark_pairs(brightness.shape, pairs)
