"""The light that the styles quantise: a shaded colour and its display-referred intensity.

Intensity is the sRGB-encoded luminance of the shaded colour, in [0, 1]: the
scale an artist sees, so band edges and thresholds look evenly spaced.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..colour import luminance, srgb_encode
from ..errors import PassError
from ..passes import Passes
from .smoothing import light_smoothing_ratio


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


@dataclass(frozen=True)
class Shading:
    """A frame lit by one shading mode.

    colour : (H, W, 3) linear lit colour (albedo x light); its hue is what toon keeps.
    colour_luminance : (H, W) linear luminance of ``colour``.
    lit_luminance : (H, W) linear luminance after light smoothing.
    intensity : (H, W) display intensity in [0, 1] that the styles quantise:
        ``lit_luminance`` sRGB-encoded (computed when first asked for).
    """

    colour: np.ndarray
    colour_luminance: np.ndarray
    lit_luminance: np.ndarray

    @cached_property
    def intensity(self) -> np.ndarray:
        return srgb_encode(self.lit_luminance)


def shade(passes: Passes, shading: str, *, light_smoothing: int = 0) -> Shading:
    """Light the passes with ``shading`` (scene, headlight or flat; not auto).

    scene: albedo x the diffuse light; the light's brightness is box-blurred over
    ``light_smoothing`` pixels (foreground only) to hide render noise, which
    changes the intensity but not the hue.
    headlight: albedo x max(0, n . v), with n in camera space and v the view axis,
    as the original shaders did.
    flat: albedo alone.
    """
    if shading == "scene":
        colour = passes.albedo * passes.light
    elif shading == "headlight":
        facing = np.maximum(passes.camera_normals()[..., 2], np.float32(0))
        colour = passes.albedo * facing[..., None]
    elif shading == "flat":
        colour = passes.albedo
    else:
        raise ValueError(f"unresolved shading mode {shading!r}")
    lum = luminance(colour)
    lit = lum
    if shading == "scene" and light_smoothing > 0:
        ratio, blurred_light = light_smoothing_ratio(passes.light, light_smoothing, passes.foreground)
        lit = lum * ratio
        unlit = np.flatnonzero((ratio <= 0) & passes.foreground)
        if unlit.size:  # no light sampled here: grey light at the blurred level
            lit.reshape(-1)[unlit] = luminance(passes.albedo.reshape(-1, 3)[unlit]) * blurred_light.reshape(-1)[unlit]
    return Shading(colour=colour, colour_luminance=lum, lit_luminance=lit)
