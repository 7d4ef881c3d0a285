"""Hatch: pen-and-ink hatching whose ink follows the tone, cross-hatched in the darks.

Rules of pen illustration this follows: evenly spaced parallel strokes; darker
tones get wider strokes and then more directions (a second at +90 degrees below
the first cross level, a third at 45 degrees to both below the second); paper
stays white at and above the white threshold; outlines on top.

The style in parts:

- :mod:`toon_core.styles.hatch_tone`: the ink coverage the tone asks for and its
  split between the directions (read per pixel from tables over the linear light);
- :mod:`toon_core.styles.surface_frame`: strokes anchored to surfaces
  (``anchor="surface"`` with the camera known), each pixel's world frame and its
  screen derivatives;
- :mod:`toon_core.styles.hatch_strokes`: each direction's stroke phase, level of
  detail and anti-aliased ink;
- this module: :func:`hatch_ink` (per pixel: tone, frame, the directions' ink),
  the style's ``draw`` (strokes and lines, painted ink on paper) and its
  registration; it re-exports the parts' public names.

:func:`hatch_ink` and :func:`paint` are NumPy references compiled as
:mod:`toon_core.kernels.hatch` (see :mod:`toon_core.backends`).  The reference
runs only on the pixels that get ink, compressed by bool masks (cheaper than
gathering by index): direction 1 on all of them, direction 2 on those below the
first cross level, direction 3 on those of these below the second.
All arrays (h, w) float32 unless stated; inputs are never modified.
"""

from __future__ import annotations

from collections.abc import Callable
import math

import numpy as np

from ..backends import compiled_as
from ..colour import luminance, srgb_decode, srgb_encode
from .hatch_strokes import (  # noqa: F401  (re-exported: the hatch's public names)
    _anchored_ink, _strokes, direction_angles, level_of_detail, screen_phase, stroke_ink,
)
from .hatch_tone import (  # noqa: F401
    FIRST_SLOPES, MAX_INK, SECOND_SLOPE, TONE_STEPS, _tabulated_coverages, coverage_tables,
    direction_coverages, sorted_direction_coverages, tone_darkness,
)
from .surface_frame import FRAME_AXES, SurfaceFrame, _one_sided_steps  # noqa: F401


@compiled_as("hatch.hatch_ink")
def hatch_ink(
    intensity: np.ndarray | Callable[[slice], np.ndarray],
    drawable: np.ndarray,
    *,
    spacing: float = 7.0,
    angle: float = 45.0,
    white_threshold: float = 0.8,
    cross_level_1: float = 0.55,
    cross_level_2: float = 0.3,
    surface: SurfaceFrame | None = None,
    origin: tuple[int, int] = (0, 0),
) -> np.ndarray:
    """(h, w) float32 ink coverage in [0, 1] of the hatching.

    Parameters
    ----------
    intensity : (h, w) display intensity of the tone, in [0, 1]; or a function giving the
        tone's linear light (the intensity's sRGB decoding) for a slice of rows
        (:func:`lit_in_rows`: computed a block at a time, in cache).
    drawable : (h, w) bool, where strokes may go (the foreground).
    spacing : on-screen distance between parallel strokes, px.
    angle : stroke angle on screen, degrees counter-clockwise from the right.
    white_threshold : no ink at or above this intensity.
    cross_level_1, cross_level_2 : below these intensities a second (+90 degrees)
        and a third (+45 degrees) direction is added.
    surface : strokes anchored to the surfaces (see :class:`SurfaceFrame`);
        None for screen-space strokes.
    origin : (row, column) of this image in the whole frame (screen space only).
    """
    height, width = drawable.shape
    ink = np.zeros((height, width), np.float32)
    light = intensity if callable(intensity) else srgb_decode(np.asarray(intensity, np.float32))
    tables = coverage_tables(float(white_threshold), float(cross_level_1), float(cross_level_2))
    # Row blocks of about BLOCK_PIXELS: every temporary of the per-pixel work stays in the cache.
    block = max(1, BLOCK_PIXELS // max(width, 1))
    for start in range(0, height, block):
        rows = slice(start, min(start + block, height))
        _hatch_rows(ink, rows, light, drawable, tables, spacing=spacing, angle=angle, surface=surface, origin=origin)
    return ink


BLOCK_PIXELS = 65536
"""Pixels per block of rows in :func:`hatch_ink` (its temporaries, at most 256 kB each, mostly stay in a 2 MB cache)."""


def _hatch_rows(ink, rows, light, drawable, tables, *, spacing, angle, surface, origin) -> None:
    """:func:`hatch_ink` of the ``rows`` (a slice), written into those rows of ``ink`` (zeros); ``light``
    the tone's linear light (or a function of rows giving it), ``tables`` from :func:`coverage_tables`."""
    ink = ink[rows]
    light = light(rows) if callable(light) else light[rows]
    drawable = drawable[rows]
    # Everything runs on the pixels that get ink (bool masks: compressing is cheap),
    # direction 2 on those of them below cross_1, direction 3 on those of these below cross_2.
    inked = np.less(light, tables[2][0])
    inked &= drawable
    light_1 = light[inked]
    if light_1.size == 0:
        return
    c1, c2, c3, second, third = _tabulated_coverages(light_1, tables)
    coverages = (c1, c2, c3)
    angles = direction_angles(angle)
    if surface is None:
        def strokes(number, coverage, chosen):
            phase = screen_phase(light.shape, angles[number], spacing,
                                 origin=(origin[0] + rows.start, origin[1]))[inked]
            for part in chosen:
                phase = phase[part]
            normal = math.radians(angles[number] + 90.0)
            footprint = abs(math.cos(normal)) + abs(math.sin(normal))
            return _strokes(phase, np.float32(spacing / footprint), coverage)
        paper = np.subtract(np.float32(1), strokes(0, c1, ()))
        if second is not None:
            paper_2 = paper[second]
            paper_2 *= np.subtract(np.float32(1), strokes(1, c2, (second,)))
            if third is not None:
                paper_3 = paper_2[third]
                paper_3 *= np.subtract(np.float32(1), strokes(2, c3, (second, third)))
                paper_2[third] = paper_3
            paper[second] = paper_2
        ink[inked] = np.subtract(np.float32(1), paper, out=paper)
        return
    frame = surface.at(inked, rows)
    paper = np.subtract(np.float32(1), _anchored_ink(frame, angles[0], c1, spacing))
    if second is not None:
        frame_2 = tuple(x[second] for x in frame)
        paper_2 = paper[second]
        paper_2 *= np.subtract(np.float32(1), _anchored_ink(frame_2, angles[1], c2, spacing))
        if third is not None:
            frame_3 = tuple(x[third] for x in frame_2)
            paper_3 = paper_2[third]
            paper_3 *= np.subtract(np.float32(1), _anchored_ink(frame_3, angles[2], c3, spacing))
            paper_2[third] = paper_3
        paper[second] = paper_2
    ink[inked] = np.subtract(np.float32(1), paper, out=paper)


# The hatch style's entry in the style table (see toon_core/styles/stylize.py).

from .intensity import Shading  # noqa: E402
from .params import HatchParams, PenParams  # noqa: E402
from .pen import pen_ink_pairs  # noqa: E402
from .registry import register_style  # noqa: E402

_PEN = PenParams()


def tone(shading, *, albedo_tone: bool = True) -> np.ndarray:
    """(h, w) display intensity the hatching follows: the lit surface's, or (albedo_tone off) the light's own."""
    if albedo_tone:
        return shading.intensity
    level = getattr(shading, "light_level", None)
    if level is None:  # a Shading without the light on its own: divide the surface out
        surface = luminance(shading.passes.albedo if hasattr(shading, "passes") else shading.colour)
        level = np.divide(shading.lit_luminance, surface, out=np.ones_like(surface), where=surface > 1e-6)
    return srgb_encode(level)


def lit_in_rows(shading, *, albedo_tone: bool = True) -> Callable[[slice], np.ndarray]:
    """The linear light :func:`tone` encodes, as a function of a slice of rows, made for those rows alone.

    The lit surface's luminance (:meth:`Shading.lit_luminance_in`) or the light level alone,
    made a block of rows at a time while :func:`hatch_ink` works on them: the temporaries
    stay in cache, and there is no encoding at all (:func:`coverage_tables` reads the
    coverages by the linear light).
    """
    if isinstance(shading, Shading):
        if not albedo_tone:
            level = shading.light_level
            return lambda rows: level[rows]
        return shading.lit_luminance_in
    whole = srgb_decode(tone(shading, albedo_tone=albedo_tone))
    return lambda rows: whole[rows]


def surface_frame(passes) -> SurfaceFrame | None:
    """The anchored strokes' frame of the passes (:class:`SurfaceFrame`), or None without a camera."""
    frame_shape, frame_ndc = passes.frame
    if passes.world_to_camera is None or frame_ndc is None:
        return None
    return SurfaceFrame(passes.depth, passes.world_to_camera, frame_ndc, normal=passes.normal,
                        normal_space=passes.normal_space, origin=passes.origin, frame_shape=frame_shape,
                        foreground=passes.foreground)


def strokes(work, params: HatchParams) -> np.ndarray:
    """(h, w) float32 ink of the hatching's strokes over ``work``'s passes (:func:`hatch_ink` as the style sets it)."""
    passes = work.passes
    return hatch_ink(
        lit_in_rows(work.shading(params), albedo_tone=params.albedo_tone),
        passes.foreground,
        spacing=params.spacing * params.line_width,
        angle=params.angle,
        white_threshold=params.white_threshold,
        cross_level_1=params.cross_level_1,
        cross_level_2=params.cross_level_2,
        surface=surface_frame(passes) if params.anchor == "surface" else None,
        origin=getattr(passes, "origin", (0, 0)),
    )


def contours(work, params: HatchParams) -> np.ndarray:
    """(h, w) float32 coverage of the pen's contours of the tone over ``work``'s passes."""
    return work.ink(pen_ink_pairs(
        work.shading(params).intensity, work.passes.foreground, layers=_PEN.layers,
        white_threshold=params.white_threshold, break_threshold=_PEN.break_threshold,
        curve=_PEN.curve,
    ), params)


def draw(work, params: HatchParams, out: np.ndarray) -> None:
    """The hatch style into the (h, w, 4) canvas ``out``: strokes and lines in ink on paper
    (the strokes and the contours cached for the frame: a style of the same parameters shares them)."""
    layers = [work.cached(("hatch strokes", params), lambda: strokes(work, params)), work.lines(params)]
    if params.contours:
        layers.append(work.cached(("hatch contours", params), lambda: contours(work, params)))
    paint(out, layers, params)


PAINT_ROWS_PIXELS = 16384
"""Pixels per block of rows in :func:`paint`: an RGBA block (256 kB) stays in cache while its channels are written."""


def paint_colours(params: HatchParams) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(base, step) per RGBA channel: a pixel of ink coverage k is ``base + k x step``.

    RGB paper + (ink - paper) x k and alpha 1, or (transparent) the ink colour and alpha k."""
    ink_colour, paper_colour = params.ink_colour, params.paper_colour
    if params.transparent:
        return (*ink_colour, 0.0), (0.0, 0.0, 0.0, 1.0)
    return (*paper_colour, 1.0), (*(i - p for i, p in zip(ink_colour, paper_colour)), 0.0)


@compiled_as("hatch.paint")
def paint(out: np.ndarray, layers: list[np.ndarray], params: HatchParams) -> None:
    """(h, w, 4) ``out`` from (h, w) ink coverages (the strokes, the lines...): their union painted
    as ink on paper, or (transparent) ink over alpha (:func:`paint_colours`)."""
    ink = layers[0]
    for number, layer in enumerate(layers[1:]):  # (the layers are shared: the first union is a new array)
        ink = np.maximum(ink, layer, out=None if number == 0 else ink)
    _paint(out, ink, params)


def _paint(out: np.ndarray, ink: np.ndarray, params: HatchParams) -> None:
    """(h, w, 4) ``out`` from the (h, w) ink coverage: ink on paper, or (transparent) ink over alpha.

    Each channel is base + coverage x step: RGB paper + (ink - paper) x coverage and alpha 1,
    or the ink colour and alpha the coverage; channels alike are computed once.  Written a
    block of rows at a time through a small RGBA buffer, then copied whole: writing one
    channel at a time straight into a large picture costs a pass over all of it per channel.
    """
    base, step = paint_colours(params)
    height, width = ink.shape
    if height == 0 or width == 0:
        return
    rows = max(1, PAINT_ROWS_PIXELS // max(width, 1))
    buffer = np.empty((min(rows, height), width, 4), np.float32)
    for c in range(4):  # constant channels once
        if np.float32(step[c]) == 0:
            buffer[..., c] = np.float32(base[c])
    for low in range(0, height, rows):
        high = min(low + rows, height)
        block, coverage = buffer[:high - low], ink[low:high]
        planes = {}
        for c in range(4):
            b, k = np.float32(base[c]), np.float32(step[c])
            if k == 0:
                continue
            if (b, k) not in planes:
                plane = coverage if k == 1 and b == 0 else np.multiply(coverage, k)
                if b != 0:
                    plane += b
                planes[b, k] = plane
            block[..., c] = planes[b, k]
        out[low:high] = block


register_style(HatchParams, draw=draw)
