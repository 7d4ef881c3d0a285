"""The light that the styles quantise, and the surface colour it multiplies.

A shading mode gives, per pixel, a *surface* colour (albedo plus emission: the
colour at full light) and a *light level* (linear, 1 = full light): the
smoothed luminance of the diffuse light passes (scene), max(0, n . v)
(headlight) or 1 (flat).  Toon bands quantise the light level and colour the
band with the surface colour, so textures keep their detail; the lit colour
(albedo x light + emission) is there for the original's way of banding it.

Intensities are display-referred: the sRGB encoding of a linear luminance,
in [0, 1], the scale an artist sees.
"""

from __future__ import annotations

import warnings
from functools import cached_property

import numpy as np

from ..colour import luminance, srgb_encode
from ..errors import PassError, ToonWarning
from ..passes import Passes
from .smoothing import LineCandidates, identity_of, smooth_light

UNCOLOURED_FRACTION = 0.5
"""Warn when more than this fraction of the foreground has neither diffuse colour nor emission."""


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


class Shading:
    """A frame lit by one shading mode; every piece is computed when first asked for.

    surface : (H, W, 3) linear albedo + emission: the colour at full light.
    surface_luminance : (H, W) its linear luminance.
    light_level : (H, W) linear light level: the (smoothed) diffuse light's
        luminance, n . v or 1, where emission counts as full light in proportion
        to its share of the surface colour.  What toon bands quantise.
    lit_luminance : (H, W) linear luminance of the lit surface, surface_luminance x light_level.
    intensity : (H, W) display intensity of ``lit_luminance`` in [0, 1] (pen's shading).
    lit_colour : (H, W, 3) linear albedo x light + emission, with the RGB light
        smoothed as one (hue and brightness from the same filtered light).
    lit_colour_luminance : (H, W) its linear luminance.
    """

    def __init__(self, passes: Passes, mode: str, light_smoothing: int = 0, *, block_rows: int | None = None,
                 candidates: LineCandidates | None = None):
        if mode not in ("scene", "headlight", "flat"):
            raise ValueError(f"unresolved shading mode {mode!r}")
        self.passes = passes
        self.mode = mode
        self.light_smoothing = light_smoothing if mode == "scene" else 0
        emission = passes.emission
        # most frames emit nothing: then skip the emission's arithmetic
        self.emission = emission if emission is not None and np.any(emission > 0) else None
        self._whole: tuple[Shading, slice] | None = None  # set by rows(): (the shading of all rows, ours)
        self.block_rows = block_rows  # the light is smoothed in blocks of this many rows (None: at once)
        self.candidates = candidates  # filled by the first smoothing of the light (smoothing.LineCandidates)

    def rows(self, rows: slice) -> "Shading":
        """The same shading over ``rows`` only, its light smoothed over all of this shading's rows
        (for work that reads a few rows around the ones it paints)."""
        if rows == slice(0, self.passes.shape[0]):
            return self
        part = object.__new__(Shading)
        part.passes = self.passes.crop(rows, slice(None))
        part.mode, part.light_smoothing = self.mode, self.light_smoothing
        part.emission = None if self.emission is None else self.emission[rows]
        part._whole = (self, rows)
        part.block_rows = self.block_rows
        part.candidates = None
        return part

    @cached_property
    def surface(self) -> np.ndarray:
        if self.emission is None:
            return self.passes.albedo
        return self.passes.albedo + np.fmax(self.emission, np.float32(0))

    @cached_property
    def surface_luminance(self) -> np.ndarray:
        if self._whole is not None:
            whole, rows = self._whole
            return whole.surface_luminance[rows]
        return luminance(self.surface)

    @cached_property
    def _diffuse_level(self) -> np.ndarray:
        """(H, W) the light's own level, before emission is mixed in."""
        if self.mode == "scene":
            return self._smoothed_light_luminance
        if self.mode == "headlight":
            return np.maximum(self.passes.camera_normals()[..., 2], np.float32(0))
        return np.ones(self.passes.shape, np.float32)

    @cached_property
    def light_level(self) -> np.ndarray:
        level = self._diffuse_level
        if self.emission is None:
            return level
        # emission is light the surface makes itself: full light for its share of the colour
        diffuse = luminance(self.passes.albedo)
        total = self.surface_luminance
        mixed = diffuse * level
        mixed += total - diffuse
        return np.divide(mixed, total, out=level.copy(), where=total > 0)

    @cached_property
    def lit_luminance(self) -> np.ndarray:
        return np.multiply(self.surface_luminance, self.light_level)

    def lit_luminance_in(self, rows: slice) -> np.ndarray:
        """``lit_luminance[rows]``, made for those rows alone unless it is already there (the same
        numbers): for work that goes through a frame a block of rows at a time and wants its
        temporaries in cache, not frame-sized images."""
        whole = self.__dict__.get("lit_luminance")
        if whole is not None:
            return whole[rows]
        surface = self.__dict__.get("surface_luminance")
        surface = luminance(self.surface[rows]) if surface is None else surface[rows]
        return np.multiply(surface, self.light_level[rows])

    @cached_property
    def intensity(self) -> np.ndarray:
        return srgb_encode(self.lit_luminance)

    @cached_property
    def lit_colour(self) -> np.ndarray:
        albedo = self.passes.albedo
        if self.mode == "scene":
            colour = albedo * self._smoothed_light
        elif self.mode == "headlight":
            colour = albedo * self._diffuse_level[..., None]
        else:
            colour = albedo.copy()
        if self.emission is not None:
            colour += np.fmax(self.emission, np.float32(0))
        return colour

    @cached_property
    def lit_colour_luminance(self) -> np.ndarray:
        return luminance(self.lit_colour)

    @cached_property
    def _smoothed_light_luminance(self) -> np.ndarray:
        """(H, W) the diffuse light's luminance, smoothed (scene shading)."""
        if self._whole is not None:
            whole, rows = self._whole
            return whole._smoothed_light_luminance[rows]
        return self._smoothed(luminance(self.passes.light))  # (in chunks of rows: temporaries stay in cache)

    @cached_property
    def _smoothed_light(self) -> np.ndarray:
        """(H, W, 3) the diffuse light, its channels smoothed as one (scene shading)."""
        if self._whole is not None:
            whole, rows = self._whole
            return whole._smoothed_light[rows]
        return self._smoothed(self.passes.light)

    def _smoothed(self, light: np.ndarray) -> np.ndarray:
        passes = self.passes
        if self.light_smoothing <= 0:
            return light
        return smooth_light(light, self.light_smoothing, foreground=passes.foreground,
                            depth=passes.depth, normal=passes.normal,
                            identity=identity_of(passes.object_id, passes.object_index),
                            block_rows=self.block_rows, candidates=self.candidates)


def shade(passes: Passes, shading: str, *, light_smoothing: int = 0, block_rows: int | None = None,
          candidates: LineCandidates | None = None) -> Shading:
    """Light the passes with ``shading`` (scene, headlight or flat; not auto).

    scene: the diffuse light passes, smoothed over ``light_smoothing`` pixels
    without crossing edges (:mod:`toon_core.styles.smoothing`).
    headlight: max(0, n . v), with n in camera space and v the view axis, as the
    original shaders did.  flat: full light everywhere.
    candidates : optional :class:`~toon_core.styles.smoothing.LineCandidates`, filled by the
    first smoothing of the light with the pairs the lines test.
    """
    return Shading(passes, shading, light_smoothing, block_rows=block_rows, candidates=candidates)


def warn_if_uncoloured(passes: Passes) -> bool:
    """Warn (:class:`ToonWarning`) when most of the foreground has no diffuse colour and no emission.

    Returns True when it warned.  Such pixels come out black: typically
    emission-only or unlit (glTF) materials, whose colour is only in the
    emission pass.
    """
    step = 4 if passes.depth.size > 250_000 else 1  # every 16th pixel of a large frame tells the fraction
    sample = (slice(None, None, step), slice(None, None, step))
    foreground = passes.foreground[sample]
    count = int(np.count_nonzero(foreground))
    if count == 0:
        return False
    colour = None
    for image in (passes.albedo, passes.emission):
        if image is not None:
            for c in range(3):
                plane = image[sample + (c,)]
                colour = plane if colour is None else np.fmax(colour, plane)
    dark = np.count_nonzero((colour <= np.float32(1e-4)) & foreground)
    if dark <= UNCOLOURED_FRACTION * count:
        return False
    where = f"{passes.source}: " if passes.source else ""
    if passes.emission is None:
        advice = ("Likely unlit or emission-only materials: enable the Emission pass in Blender "
                  "(View Layer Properties ▸ Passes ▸ Light ▸ Emission) and render again.")
    else:
        advice = "The emission pass is black there too: check the materials' colours."
    warnings.warn(
        f"{where}{dark / count:.0%} of the foreground has no diffuse colour and no emission, "
        f"so it comes out black. {advice}",
        ToonWarning,
        stacklevel=3,
    )
    return True
