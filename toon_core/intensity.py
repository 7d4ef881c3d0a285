"""The light that the styles quantise: a shaded colour and its display-referred intensity.

Intensity is the sRGB-encoded luminance of the shaded colour, in [0, 1]: the
scale an artist sees, so band edges and thresholds look evenly spaced.
"""

from __future__ import annotations

import numpy as np

from .colour import luminance, srgb_encode
from .errors import PassError
from .passes import Passes
from .smoothing import smooth_light


def resolve_shading(passes: Passes, shading: str) -> str:
    """The concrete shading mode for ``auto`` (scene, then headlight), checked against the passes."""
    if shading == "auto":
        if passes.light is not None:
            return "scene"
        if passes.camera_known:
            return "headlight"
        raise PassError(
            "shading 'auto' needs diffuse light passes or the camera, and the passes have "
            "neither. Enable View Layer Properties ▸ Passes ▸ Light ▸ Diffuse ▸ Direct and "
            "Indirect in Blender, write the worldToCamera attribute, or choose shading 'flat'."
        )
    if shading == "scene" and passes.light is None:
        raise PassError(
            "shading 'scene' needs the diffuse light passes: enable View Layer Properties ▸ "
            "Passes ▸ Light ▸ Diffuse ▸ Direct and Indirect in Blender, or choose "
            "shading 'headlight' or 'flat'."
        )
    if shading == "headlight" and not passes.camera_known:
        raise PassError(
            "shading 'headlight' needs the camera: the EXR has no worldToCamera attribute "
            "and the normals are not camera-space. Render with the toon add-on's pass "
            "writer, or choose shading 'scene' or 'flat'."
        )
    return shading


def shaded_colour(passes: Passes, shading: str, *, light_smoothing: int = 0) -> np.ndarray:
    """(H, W, 3) linear colour lit by ``shading`` (scene, headlight or flat; not auto).

    scene: albedo x the diffuse light, its brightness blurred over
    ``light_smoothing`` pixels (foreground only) to hide render noise.
    headlight: albedo x max(0, n . v), with n in camera space and v the view axis,
    as the original shaders did.
    """
    if shading == "scene":
        light = smooth_light(passes.light, light_smoothing, passes.foreground)
        return passes.albedo * light
    if shading == "headlight":
        facing = np.maximum(passes.camera_normals()[..., 2], 0.0)
        return passes.albedo * facing[..., None]
    if shading == "flat":
        return passes.albedo
    raise ValueError(f"unresolved shading mode {shading!r}")


def display_intensity(linear_rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) linear colour -> (H, W) sRGB-encoded luminance in [0, 1]."""
    return srgb_encode(luminance(linear_rgb))
