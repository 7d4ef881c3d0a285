"""Colour encodings: linear light <-> display-referred sRGB, and luminance.

Reference: IEC 61966-2-1 (sRGB transfer function); Rec. ITU-R BT.709 luminance weights.
"""

from __future__ import annotations

import numpy as np

LUMINANCE_WEIGHTS = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) linear RGB -> (...) relative luminance (BT.709 weights)."""
    return rgb @ LUMINANCE_WEIGHTS


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear [0, 1] -> sRGB-encoded [0, 1]; values are clipped to [0, 1] first, NaN becomes 0."""
    x = np.clip(np.nan_to_num(linear, nan=0.0), 0.0, 1.0).astype(np.float32, copy=False)
    low = x * np.float32(12.92)
    high = np.float32(1.055) * np.power(x, np.float32(1 / 2.4)) - np.float32(0.055)
    return np.where(x <= np.float32(0.0031308), low, high)


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """sRGB-encoded [0, 1] -> linear [0, 1]; values are clipped to [0, 1] first."""
    x = np.clip(encoded, 0.0, 1.0).astype(np.float32, copy=False)
    low = x / np.float32(12.92)
    high = np.power((x + np.float32(0.055)) / np.float32(1.055), np.float32(2.4))
    return np.where(x <= np.float32(0.04045), low, high)
