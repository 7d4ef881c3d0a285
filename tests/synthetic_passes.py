"""Small synthetic passes with known answers, shared by the pure and file tiers."""

from __future__ import annotations

import numpy as np
from toon_core import Passes
from toon_core.colour import srgb_decode


def flat_passes(depth, *, normal=None, albedo=None, alpha=None, light=None, **extra) -> Passes:
    """Passes over ``depth`` facing the camera, grey albedo 0.5, unless told otherwise."""
    depth = np.asarray(depth, np.float32)
    shape = depth.shape
    if normal is None:
        normal = np.zeros(shape + (3,), np.float32)
        normal[..., 2] = 1.0
    if albedo is None:
        albedo = np.full(shape + (3,), 0.5, np.float32)
    return Passes(depth=depth, normal=normal, albedo=albedo, alpha=alpha, light=light, **extra)


def grey_for_intensity(intensity) -> np.ndarray:
    """(…, 3) linear grey albedo whose display intensity (flat shading) is ``intensity``."""
    linear = srgb_decode(np.asarray(intensity, np.float32))
    return np.repeat(linear[..., None], 3, axis=-1)


def ramp_passes(width: int = 1000, height: int = 4, low: float = 0.0, high: float = 1.0) -> Passes:
    """A flat, camera-facing card whose flat-shaded intensity rises from ``low`` to ``high`` left to right."""
    intensity = np.linspace(low, high, width, dtype=np.float32)[None, :].repeat(height, axis=0)
    return flat_passes(np.full((height, width), 5.0), albedo=grey_for_intensity(intensity))
