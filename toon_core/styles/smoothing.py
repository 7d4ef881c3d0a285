"""Smoothing the diffuse light passes: path tracing leaves per-pixel noise in them.

A box blur normalised by a mask (foreground only: the background's zeros do not
darken the edges).  Never wraps around the image borders.
"""

from __future__ import annotations

import numpy as np

from ..colour import luminance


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
    count_type = np.uint8 if (2 * radius + 1) ** 2 < 256 else np.uint16
    count = _box_sum(_box_sum(mask.astype(count_type), radius, 0), radius, 1)
    inverse = np.divide(np.float32(1), count, out=np.zeros(count.shape, np.float32), where=count > 0)
    keep = ~mask
    if image.ndim == 2:
        sources, out = [image], np.empty_like(image)
        targets = [out]
    else:
        out = np.moveaxis(np.empty((image.shape[-1],) + image.shape[:2], np.float32), 0, -1)
        sources = [image[..., c] for c in range(image.shape[-1])]
        targets = [out[..., c] for c in range(image.shape[-1])]
    for source, target in zip(sources, targets):
        np.multiply(source, mask, out=target)
        _box_sum(_box_sum(target, radius, 0), radius, 1, out=target)
        target *= inverse
        np.copyto(target, source, where=keep)
    return out


def light_smoothing_ratio(light: np.ndarray, radius: int, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How much to scale each pixel's light so its luminance is box-blurred over ``radius`` pixels.

    Path-tracing noise is mostly in the brightness; blurring the luminance alone
    and rescaling each pixel's light to it keeps the light's colour, for a third
    of the work of blurring every channel.

    Returns (ratio, blurred luminance), both (H, W); where the light is black the
    ratio is 0 and the blurred luminance says what grey light to use instead.
    """
    lum = luminance(light)
    blurred = masked_box_blur(lum, radius, mask)
    ratio = np.divide(blurred, lum, out=np.zeros_like(lum), where=lum > 0)
    return ratio, blurred


def _box_sum(values: np.ndarray, radius: int, axis: int, *, out: np.ndarray | None = None) -> np.ndarray:
    """Sum over a window of 2r+1 along ``axis``, cut off (not wrapped) at the borders.

    Shifted adds, except for floats along rows (axis 1), where a running sum
    beats unaligned shifted adds.  ``out`` may be ``values`` itself only along rows.
    """
    length = values.shape[axis]
    radius = min(radius, length - 1)
    if axis == 0 or values.dtype.kind != "f":
        result = values.copy() if out is None else np.copyto(out, values) or out
        view = result if axis == 0 else result.T
        source = values if axis == 0 else values.T
        for shift in range(1, radius + 1):
            view[shift:] += source[:-shift]
            view[:-shift] += source[shift:]
        return result
    total = np.cumsum(values, axis=1)
    result = np.empty_like(total) if out is None else out
    # result[i] = total[min(i + r, n - 1)] - total[i - r - 1], the second term only when i > r
    head = min(radius + 1, length)  # i <= r: nothing to subtract
    for i in range(head):
        result[:, i] = total[:, min(i + radius, length - 1)]
    middle_end = length - radius  # i < n - r: the window's upper end is inside the row
    if middle_end > head:
        np.subtract(total[:, head + radius:middle_end + radius], total[:, :middle_end - head],
                    out=result[:, head:middle_end])
    for i in range(max(middle_end, head), length):
        result[:, i] = total[:, length - 1] - total[:, i - radius - 1]
    return result
