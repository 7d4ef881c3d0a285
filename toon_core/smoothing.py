"""Smoothing the diffuse light passes: path tracing leaves per-pixel noise in them.

A box blur normalised by a mask (foreground only: the background's zeros do not
darken the edges), built from cumulative sums so its cost does not depend on
the radius.  Never wraps around the image borders.
"""

from __future__ import annotations

import numpy as np


def masked_box_blur(image: np.ndarray, radius: int, mask: np.ndarray) -> np.ndarray:
    """Average of ``image`` over the (2r+1)^2 box around each pixel, counting only ``mask`` pixels.

    Parameters
    ----------
    image : (H, W) or (H, W, C) float32.
    radius : box half-size in pixels; 0 returns ``image`` unchanged.
    mask : (H, W) bool; pixels outside it neither contribute nor change.
    """
    if radius <= 0:
        return image
    weight = mask.astype(np.float32)
    count = _box_sum(_box_sum(weight, radius, 0), radius, 1)
    inverse = np.divide(np.float32(1), count, out=np.zeros_like(count), where=count > 0)
    keep = ~mask
    channels = [image] if image.ndim == 2 else [image[..., c] for c in range(image.shape[-1])]
    out = np.empty_like(image) if image.ndim == 2 else np.moveaxis(
        np.empty((image.shape[-1],) + image.shape[:2], np.float32), 0, -1)
    planes = [out] if image.ndim == 2 else [out[..., c] for c in range(image.shape[-1])]
    for source, target in zip(channels, planes):
        blurred = _box_sum(_box_sum(source * weight, radius, 0), radius, 1)
        np.multiply(blurred, inverse, out=target)
        np.copyto(target, source, where=keep)
    return out


def _box_sum(values: np.ndarray, radius: int, axis: int) -> np.ndarray:
    """Sum over a window of 2r+1 along ``axis``, cut off (not wrapped) at the borders."""
    length = values.shape[axis]
    total = np.cumsum(values, axis=axis, dtype=np.float32)
    upper = np.minimum(np.arange(length) + radius, length - 1)
    lower = np.arange(length) - radius - 1
    out = np.take(total, upper, axis=axis)
    valid = lower >= 0
    if valid.any():
        index = [slice(None)] * values.ndim
        index[axis] = np.flatnonzero(valid)
        out[tuple(index)] -= np.take(total, lower[valid], axis=axis)
    return out
