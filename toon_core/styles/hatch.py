"""Hatch: pen-and-ink hatching whose ink follows the tone, cross-hatched in the darks.

Rules of pen illustration this follows: evenly spaced parallel strokes; darker
tones get wider strokes and then more directions (a second at +90 degrees below
the first cross level, a third at 45 degrees to both below the second); paper
stays white at and above the white threshold; outlines on top.

Tone
    The target ink coverage is ``MAX_INK * (1 - I / white_threshold)`` for a
    display intensity I below the threshold, 0 at or above it.  Crossing strokes
    cover ``1 - prod(1 - c_i)`` of the paper, so the coverage is split between
    directions as optical density (``-ln(1 - c)``), which adds: direction 1 takes
    all of it down to the first cross level, then shares what is added below it
    (:func:`direction_coverages`).  Each stroke's width is its coverage times the
    local stroke period, drawn with a box filter across the stroke, so a flat
    patch's mean ink is the target whatever the angle or spacing.

Strokes anchored to surfaces (``anchor="surface"`` with the camera known)
    Each pixel's position is reconstructed from its planar depth
    (:func:`toon_core.camera.unproject_depth`) and the stroke coordinate is the
    position's component along a fixed direction ``d`` perpendicular to the view
    axis: the strokes are the traces, on every surface, of a family of parallel
    planes fixed in the world.  So they are seamless over any geometry (no
    per-normal projection seams), at ``angle`` on screen on surfaces facing the
    camera, and they stay on the surfaces when the camera translates (pan, truck,
    crane, dolly): only the camera's rotation orients ``d``.
    To keep the on-screen spacing near ``spacing`` px at every depth, the world
    period is chosen per pixel among powers of two (levels) from the stroke
    coordinate's screen gradient; between two levels the lines of the finer level
    that are not in the coarser one (every other line) fade out and the others
    widen to keep the coverage (the "infinite zoom" of Benard et al., Dynamic
    Solid Textures, 2010).  The result depends only on the pixel's own position
    and depth: no frame-wide statistic, so nothing pops when a slow dolly crosses
    a threshold, strips of rows give the same picture as the whole, and a
    sideways move of the camera moves every stroke with its surface.

Strokes in screen space (``anchor="screen"`` or no camera)
    The stroke coordinate is the pixel position itself: ``spacing`` px apart.

All arrays (h, w) float32 unless stated; nothing here is modified in place.
"""

from __future__ import annotations

import math

import numpy as np

from .. import camera as cam

MAX_INK = 0.8
"""Ink coverage the tone asks for at intensity 0 (paper shows between the strokes)."""

SECOND_SHARE = 0.7
"""Below the first cross level, the share of added density that goes to direction 2."""

THIRD_SHARES = (0.2, 0.3, 0.5)
"""Below the second cross level, the shares of added density of directions 1, 2 and 3."""

FADE_START = 0.5
"""Fraction of a level's depth octave after which its in-between lines start to fade."""

OFFSET_MODULUS = 2.0 ** 11
"""Scene units: the camera's offset along a stroke normal is reduced modulo this (periods up to 1024 units)."""

LEVEL_OFFSET = 0.5
"""Levels are centred on ``spacing``: full-lattice spacing runs from sqrt(2) x spacing down."""


def tone_darkness(intensity: np.ndarray, *, white_threshold: float = 0.8) -> np.ndarray:
    """The ink coverage a display intensity asks for: ``MAX_INK * (1 - I / t)`` below ``t``, else 0.

    Coverage under 1/512 (invisible in 8 bits) is 0.
    """
    if white_threshold <= 0:
        return np.zeros(np.shape(intensity), np.float32)
    darkness = np.float32(1) - np.asarray(intensity, np.float32) * np.float32(1 / white_threshold)
    darkness = np.clip(darkness, np.float32(0), np.float32(1))
    darkness *= np.float32(MAX_INK)
    # less than an 8-bit step of ink (a rounding error away from the threshold) is none
    return np.where(darkness < np.float32(1 / 512), np.float32(0), darkness)


def _density(coverage: float) -> float:
    return -math.log(max(1.0 - coverage, 1e-6))


def direction_coverages(
    darkness: np.ndarray,
    *,
    white_threshold: float = 0.8,
    cross_level_1: float = 0.55,
    cross_level_2: float = 0.3,
) -> list[np.ndarray | None]:
    """Coverage of each stroke direction so that together they cover ``darkness``.

    Returns three (h, w) arrays (None for a direction no pixel needs): the union
    ``1 - prod(1 - c_i)`` equals ``darkness``; each c_i falls as the tone brightens;
    direction 2 is 0 at and above ``cross_level_1``, direction 3 at and above
    ``cross_level_2`` (both display intensities).
    """
    level_1 = _density(float(tone_darkness(np.float32(cross_level_1), white_threshold=white_threshold)))
    level_2 = _density(float(tone_darkness(np.float32(cross_level_2), white_threshold=white_threshold)))
    level_2 = max(level_2, level_1)
    density = np.negative(np.log1p(-np.minimum(darkness, np.float32(1 - 1e-6))))
    first = np.minimum(density, np.float32(level_1))
    second = np.clip(density - np.float32(level_1), np.float32(0), np.float32(level_2 - level_1))
    third = np.maximum(density - np.float32(level_2), np.float32(0))
    shares = [
        first + np.float32(1 - SECOND_SHARE) * second + np.float32(THIRD_SHARES[0]) * third,
        np.float32(SECOND_SHARE) * second + np.float32(THIRD_SHARES[1]) * third,
        np.float32(THIRD_SHARES[2]) * third,
    ]
    coverages: list[np.ndarray | None] = []
    for share in shares:
        if not share.any():
            coverages.append(None)
            continue
        coverages.append(-np.expm1(-share))
    return coverages


def direction_angles(angle: float) -> tuple[float, float, float]:
    """Stroke angles in degrees (counter-clockwise from screen right): base, +90, +45."""
    return (angle, angle + 90.0, angle + 45.0)


def _box(distance: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Coverage of a pixel (a unit box) whose centre is ``distance`` >= 0 px from a stroke ``width`` px wide.

    Exactly the overlap of [distance - 1/2, distance + 1/2] with [-width/2, width/2]:
    ``clip(width/2 + 1/2 - distance, 0, min(width, 1))``.  Overwrites ``distance``.
    """
    covered = np.negative(distance, out=distance)
    covered += width * np.float32(0.5)
    covered += np.float32(0.5)
    np.maximum(covered, np.float32(0), out=covered)
    return np.minimum(covered, np.minimum(width, np.float32(1)), out=covered)


def stroke_ink(
    phase: np.ndarray,
    period: np.ndarray | float,
    coverage: np.ndarray,
    *,
    odd_weight: np.ndarray | None = None,
) -> np.ndarray:
    """Anti-aliased coverage of strokes at the whole values of ``phase``.

    phase : stroke coordinate in periods (strokes where it is a whole number).
    period : on-screen distance between strokes, px (scalar or per pixel).
    coverage : fraction of the period each stroke covers (its width / period).
    odd_weight : in [0, 1], the width share of strokes at odd phases; None is 1
        (every stroke alike).  Towards 0 the odd strokes thin out and the even
        ones widen, keeping the coverage, until only every other stroke is left.
    """
    scaled = coverage * period  # a stroke's width when all are alike
    if odd_weight is None:
        distance = phase - np.rint(phase)
        np.abs(distance, out=distance)
        distance *= period
        ink = _box(distance, scaled)
    else:
        from_even = np.rint(phase * np.float32(0.5))
        from_even *= np.float32(-2)
        from_even += phase
        np.abs(from_even, out=from_even)  # periods to the nearest even stroke, in [0, 1]
        from_even *= period
        from_odd = np.subtract(period, from_even)
        odd_width = scaled * odd_weight
        ink = _box(from_odd, odd_width)
        scaled *= np.float32(2)
        scaled -= odd_width  # the even strokes' width
        ink += _box(from_even, scaled)
    return np.minimum(ink, np.float32(1), out=ink)


def screen_phase(shape: tuple[int, int], angle: float, spacing: float, *, origin=(0, 0)) -> np.ndarray:
    """Stroke coordinate (periods) of screen-space strokes at ``angle`` degrees, ``spacing`` px apart.

    ``origin`` is the (row, column) of this image's top-left pixel in the whole
    frame, so crops of a frame continue the same strokes.
    """
    height, width = shape
    normal = math.radians(angle + 90.0)
    cols = (np.arange(width, dtype=np.float64) + origin[1]) * (math.cos(normal) / spacing)
    rows = (np.arange(height, dtype=np.float64) + origin[0]) * (-math.sin(normal) / spacing)
    # whole periods removed in float64, so far-away origins keep their precision
    cols -= np.floor(cols)
    rows -= np.floor(rows)
    return cols.astype(np.float32)[None, :] + rows.astype(np.float32)[:, None]


def _signed_min_difference(values: np.ndarray, axis: int) -> np.ndarray:
    """Per-pixel step to a neighbour along ``axis``: of the two one-sided steps, the smaller.

    Across a depth jump the other side is taken, so a surface never borrows its
    neighbour's slope; same shape as ``values`` (one-sided at the borders).
    """
    v = np.moveaxis(values, axis, 0)
    out = np.zeros_like(v)
    if v.shape[0] < 2:
        return np.moveaxis(out, 0, axis)
    step = v[1:] - v[:-1]
    out[0] = step[0]
    out[-1] = step[-1]
    forward, backward = step[1:], step[:-1]
    out[1:-1] = np.where(np.abs(forward) < np.abs(backward), forward, backward)
    return np.moveaxis(out, 0, axis)


def _derivative(coefficient: np.ndarray, axis: int) -> np.ndarray | None:
    """The change of a per-pixel coefficient from one pixel to the next along ``axis`` (None: constant)."""
    if coefficient.shape[axis] == 1:
        return None
    return np.gradient(coefficient, axis=axis).astype(np.float32)


class SurfaceFrame:
    """What anchored strokes need, for one image (or crop) of planar depth and its camera.

    depth : (h, w) planar depth; world_to_camera, world_to_ndc : the image's matrices
    (or, for a crop, the frame's ``world_to_ndc`` with the crop's ``origin`` and the
    ``frame_shape``: then every crop computes the same bits).
    Holds the camera-space x and y of every pixel (:func:`toon_core.camera.unproject_depth`)
    and their change per pixel along rows and columns (depth steps taken on the
    side where the surface continues).
    """

    def __init__(self, depth: np.ndarray, world_to_camera, world_to_ndc, *,
                 origin: tuple[int, int] = (0, 0), frame_shape: tuple[int, int] | None = None):
        z = np.where(np.isfinite(depth) & (depth < 1e9), depth, np.float32(0)).astype(np.float32)
        ax, bx, ay, by = cam.unprojection_coefficients(depth.shape, world_to_camera, world_to_ndc,
                                                       origin=origin, frame_shape=frame_shape)
        inverse = np.linalg.inv(np.asarray(world_to_camera, np.float64))
        self.rotation = inverse[:3, :3]  # camera -> world directions (row vectors)
        self.position = inverse[3, :3]  # the camera in the world
        self.z = z
        self.x = z * ax + bx
        self.y = z * ay + by
        steps = {1: _signed_min_difference(z, 1), 0: _signed_min_difference(z, 0)}
        self.z_step = steps
        self.x_step, self.y_step = {}, {}
        for axis, step in steps.items():
            for target, a, b in ((self.x_step, ax, bx), (self.y_step, ay, by)):
                value = step * a
                da, db = _derivative(a, axis), _derivative(b, axis)
                if da is not None:
                    value += z * da
                if db is not None:
                    value += db
                target[axis] = value

    def phase(self, direction, region=(slice(None), slice(None))):
        """(coordinate, offset, gradient) of strokes across a camera-space ``direction``, in ``region``.

        The stroke coordinate is the world position's component along the world
        direction the camera sees as ``direction`` (a 3-vector, +X right, +Y up,
        +Z forward): ``coordinate + offset`` in scene units (``offset``, a float,
        is the camera's own share), and ``gradient`` its change per pixel on
        screen (units/px).  Strokes at angle a on screen: direction (cos, sin, 0)
        of a + 90 degrees.
        """
        world = np.asarray(direction, np.float64) @ self.rotation
        world /= np.linalg.norm(world)
        # position_world . d = position_camera . (R d) + camera . d
        k = self.rotation @ world
        offset = float(self.position @ world)
        terms = [(float(k[0]), self.x, self.x_step), (float(k[1]), self.y, self.y_step),
                 (float(k[2]), self.z, self.z_step)]
        terms = [t for t in terms if abs(t[0]) > 1e-7]
        coordinate = _combine([(c, v[region]) for c, v, _ in terms])
        gradient_cols = _combine([(c, s[1][region]) for c, _, s in terms])
        gradient_rows = _combine([(c, s[0][region]) for c, _, s in terms])
        gradient_cols *= gradient_cols
        gradient_rows *= gradient_rows
        gradient_cols += gradient_rows
        return coordinate, offset, np.sqrt(gradient_cols, out=gradient_cols)


def _combine(terms) -> np.ndarray:
    """sum(c * array) over (c, array) pairs, into a new float32 array."""
    (c, first), *rest = terms
    out = first * np.float32(c)
    for c, array in rest:
        out += array * np.float32(c)
    return out


def level_of_detail(gradient: np.ndarray, spacing: float):
    """(scale, period, odd_weight) per pixel from a stroke coordinate's screen gradient (units/px).

    The world period is ``1 / scale``, a power of two of scene units, chosen so
    that its on-screen ``period`` (px) lies in (spacing / sqrt 2, spacing * sqrt 2];
    ``odd_weight`` thins every other stroke out over the upper half of the octave
    (where the period is below ``spacing``), so the next level, twice the period,
    takes over without a jump.
    """
    # gradient * spacing * sqrt 2 = m * 2^e, m in [0.5, 1): the level is e - 1.
    mantissa, exponent = np.frexp(gradient * np.float32(spacing * math.sqrt(2.0)))
    np.maximum(mantissa, np.float32(0.5), out=mantissa)  # a zero gradient: the finest level drawn
    scale = np.ldexp(np.float32(1), np.subtract(1, exponent, out=exponent)).astype(np.float32, copy=False)
    period = np.divide(np.float32(spacing / math.sqrt(2.0)), mantissa)  # = 2^(e-1) / gradient
    odd_weight = np.minimum(np.float32(4) - np.float32(4) * mantissa, np.float32(1), out=mantissa)
    return scale, period, odd_weight


def surface_directions(angle: float):
    """Camera-space stroke normals of the anchored strokes, per direction: (facing, grazing).

    Facing surfaces get planes perpendicular to the screen (strokes at exactly
    ``angle``, +90, +45 degrees on a wall that faces the camera).  Those planes all
    contain the view axis, so on a surface parallel to it (a floor under a level
    camera, a side wall) every direction would draw the same lines; there the
    crossing directions use planes of constant depth instead (lines along the
    horizon on a floor) and half-way between (diagonals).  Direction 1 is the same
    everywhere, so single hatching never switches.
    """
    normals = []
    for a in direction_angles(angle):
        n = math.radians(a + 90.0)
        normals.append(np.array([math.cos(n), math.sin(n), 0.0]))
    forward = np.array([0.0, 0.0, 1.0])
    diagonal = forward + normals[0]
    return (
        (normals[0], None),
        (normals[1], forward),
        (normals[2], diagonal / np.linalg.norm(diagonal)),
    )


FACING_RANGE = (0.2, 0.45)
"""|n . view axis| below the first value uses the grazing strokes, above the second the facing ones."""


def _anchored_ink(surface: SurfaceFrame, direction, coverage, spacing: float, region) -> np.ndarray:
    coordinate, offset, gradient = surface.phase(direction, region)
    scale, period, odd_weight = level_of_detail(gradient, spacing)
    # The camera's own offset, reduced in float64 so far-away cameras keep their
    # precision; modulo a power of two (of scene units) at least twice any level's
    # period, so every level keeps its odd and even strokes.
    coordinate += np.float32(math.fmod(offset, OFFSET_MODULUS))
    coordinate *= scale
    return stroke_ink(coordinate, period, coverage, odd_weight=odd_weight)


def _box_of(mask: np.ndarray):
    """(rows, cols) slices around the True pixels of ``mask``; None when there are none."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)


def hatch_ink(
    intensity: np.ndarray,
    drawable: np.ndarray,
    *,
    spacing: float = 7.0,
    angle: float = 45.0,
    white_threshold: float = 0.8,
    cross_level_1: float = 0.55,
    cross_level_2: float = 0.3,
    surface: SurfaceFrame | None = None,
    facing: np.ndarray | None = None,
    origin: tuple[int, int] = (0, 0),
) -> np.ndarray:
    """(h, w) float32 ink coverage in [0, 1] of the hatching.

    Parameters
    ----------
    intensity : (h, w) display intensity of the tone, in [0, 1].
    drawable : (h, w) bool, where strokes may go (the foreground).
    spacing : on-screen distance between parallel strokes, px.
    angle : stroke angle on screen, degrees counter-clockwise from the right.
    white_threshold : no ink at or above this intensity.
    cross_level_1, cross_level_2 : below these intensities a second (+90 degrees)
        and a third (+45 degrees) direction is added.
    surface : strokes anchored to the surfaces (see :class:`SurfaceFrame`);
        None for screen-space strokes.
    facing : (h, w) |camera-space normal z| in [0, 1], for anchored strokes
        (see :func:`surface_directions`); None counts every surface as facing.
    origin : (row, column) of this image in the whole frame (screen space only).
    """
    darkness = tone_darkness(intensity, white_threshold=white_threshold)
    darkness[~drawable] = 0
    coverages = direction_coverages(darkness, white_threshold=white_threshold,
                                    cross_level_1=cross_level_1, cross_level_2=cross_level_2)
    grazing_weight = None
    if surface is not None and facing is not None:
        low, high = FACING_RANGE
        grazing_weight = np.clip((np.float32(high) - facing) * np.float32(1 / (high - low)),
                                 np.float32(0), np.float32(1))
        if not grazing_weight.any():
            grazing_weight = None
    paper = np.ones(intensity.shape, np.float32)
    for (facing_normal, grazing_normal), angle_i, coverage in zip(
            surface_directions(angle), direction_angles(angle), coverages):
        region = None if coverage is None else _box_of(coverage > 0)
        if region is None:
            continue
        coverage = coverage[region]
        if surface is None:
            shape = coverage.shape
            inks = [stroke_ink(screen_phase(shape, angle_i, spacing,
                                            origin=(origin[0] + region[0].start, origin[1] + region[1].start)),
                               np.float32(spacing), coverage)]
        elif grazing_normal is None or grazing_weight is None:
            inks = [_anchored_ink(surface, facing_normal, coverage, spacing, region)]
        else:  # the coverage shared between the two kinds of strokes
            weight = grazing_weight[region]
            inks = [
                _anchored_ink(surface, facing_normal, coverage * (np.float32(1) - weight), spacing, region),
                _anchored_ink(surface, grazing_normal, coverage * weight, spacing, region),
            ]
        for ink in inks:
            paper[region] *= np.float32(1) - ink
    ink = np.subtract(np.float32(1), paper, out=paper)
    ink[~drawable] = 0
    return ink


# The hatch style's entry in the style table (see toon_core/styles/stylize.py).

from ..colour import srgb_encode  # noqa: E402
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
        from ..colour import luminance
        surface = luminance(shading.passes.albedo if hasattr(shading, "passes") else shading.colour)
        level = np.divide(shading.lit_luminance, surface, out=np.ones_like(surface), where=surface > 1e-6)
    return srgb_encode(level)


def surface_frame(passes) -> tuple[SurfaceFrame, np.ndarray] | None:
    """The anchored-strokes frame and the surfaces' facing (|n . view axis|), or None without a camera."""
    frame_shape, frame_ndc = passes.frame
    if passes.world_to_camera is None or frame_ndc is None:
        return None
    facing = np.abs(passes.camera_normals()[..., 2])
    frame = SurfaceFrame(passes.depth, passes.world_to_camera, frame_ndc,
                         origin=passes.origin, frame_shape=frame_shape)
    return frame, facing


def draw(work, params: HatchParams, out: np.ndarray) -> None:
    """The hatch style into the (h, w, 4) canvas ``out``: strokes and lines in ink on paper."""
    passes = work.passes
    intensity = tone(work.shading(params), albedo_tone=params.albedo_tone)
    anchored = surface_frame(passes) if params.anchor == "surface" else None
    ink = hatch_ink(
        intensity,
        passes.foreground,
        spacing=params.spacing * params.line_width,
        angle=params.angle,
        white_threshold=params.white_threshold,
        cross_level_1=params.cross_level_1,
        cross_level_2=params.cross_level_2,
        surface=None if anchored is None else anchored[0],
        facing=None if anchored is None else anchored[1],
        origin=getattr(passes, "origin", (0, 0)),
    )
    layers = [work.lines(params)]
    if params.contours:
        layers.append(work.ink(pen_ink_pairs(
            work.shading(params).intensity, passes.foreground, layers=_PEN.layers,
            white_threshold=params.white_threshold, break_threshold=_PEN.break_threshold,
            curve=_PEN.curve,
        ), params))
    for layer in layers:
        np.maximum(ink, layer, out=ink)
    ink_colour, paper_colour = params.ink_colour, params.paper_colour
    for c in range(3):
        if params.transparent:
            out[..., c] = ink_colour[c]
        else:  # paper + (ink - paper) x coverage
            np.multiply(ink, np.float32(ink_colour[c] - paper_colour[c]), out=out[..., c])
            out[..., c] += np.float32(paper_colour[c])
    out[..., 3] = ink if params.transparent else 1.0


def neighbourhood(params: HatchParams) -> int:
    """Rows read beyond the shared work: one each side for the depth steps (and the contours' pairs)."""
    return 2


register_style(HatchParams, draw=draw, neighbourhood=neighbourhood)
