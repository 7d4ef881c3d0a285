"""Hatch: pen-and-ink hatching whose ink follows the tone, cross-hatched in the darks.

Rules of pen illustration this follows: evenly spaced parallel strokes; darker
tones get wider strokes and then more directions (a second at +90 degrees below
the first cross level, a third at 45 degrees to both below the second); paper
stays white at and above the white threshold; outlines on top.

Tone
    The target ink coverage is ``MAX_INK * (1 - I / white_threshold)`` for a
    display intensity I below the threshold, 0 at or above it.  Crossing strokes
    cover ``1 - prod(1 - c_i)`` of the paper, so the coverage is split between
    directions to make that union exact: direction 1 takes all of it down to the
    first cross level, then widens more slowly while the next directions take the
    rest (:func:`direction_coverages`).  Each stroke's width is its coverage times the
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
    crane, dolly): only the camera's rotation orients ``d``.  Those planes all
    contain the view axis, so on surfaces parallel to it (a floor under a level
    camera) the crossing directions come from planes of constant depth instead
    (:func:`surface_directions`), blended by how much the surface faces the camera.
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

Everything per stroke runs only on the pixels that get ink, compressed by bool
masks (cheaper than gathering by index): direction 1 on all of them, direction 2
on those below the first cross level, direction 3 on those of these below the
second.  Per pixel, float32 arithmetic only: the level of detail is read from the
bits of the gradient, a stroke's parity sets a sign bit, no branch or select.
All arrays (h, w) float32 unless stated; inputs are never modified.
"""

from __future__ import annotations

import math

import numpy as np

from .. import camera as cam

MAX_INK = 0.8
"""Ink coverage the tone asks for at intensity 0 (paper shows between the strokes)."""

FIRST_SLOPES = (0.3, 0.15)
"""How fast direction 1 still widens per unit of darkness between the cross levels, and below the second."""

SECOND_SLOPE = 0.25
"""How fast direction 2 still widens per unit of darkness below the second cross level."""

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
    darkness = np.asarray(np.multiply(np.asarray(intensity, np.float32), np.float32(1 / white_threshold)))
    np.subtract(np.float32(1), darkness, out=darkness)
    np.clip(darkness, np.float32(0), np.float32(1), out=darkness)
    darkness *= np.float32(MAX_INK)
    # less than an 8-bit step of ink (a rounding error away from the threshold) is none
    faint = darkness < np.float32(1 / 512)
    if faint.any():
        darkness[faint] = 0
    return darkness


def direction_coverages(
    darkness: np.ndarray,
    *,
    white_threshold: float = 0.8,
    cross_level_1: float = 0.55,
    cross_level_2: float = 0.3,
) -> list[np.ndarray | None]:
    """Coverage of each stroke direction so that together they cover ``darkness``.

    Returns three arrays like ``darkness`` (None for a direction no pixel needs):
    the union ``1 - prod(1 - c_i)`` equals ``darkness``; each c_i falls as the tone
    brightens; direction 2 is 0 at and above ``cross_level_1``, direction 3 at and
    above ``cross_level_2`` (display intensities).  Direction 1 takes all the
    darkness down to the first cross level and then grows more slowly
    (``FIRST_SLOPES``), direction 2 takes what is left until the second cross
    level and then grows at ``SECOND_SLOPE``, direction 3 takes the rest.
    """
    d1 = float(tone_darkness(np.float32(cross_level_1), white_threshold=white_threshold))
    d2 = max(float(tone_darkness(np.float32(cross_level_2), white_threshold=white_threshold)), d1)
    darkness = np.asarray(darkness, np.float32)
    first = np.minimum(darkness, np.float32(d1))
    middle = np.clip(darkness - np.float32(d1), np.float32(0), np.float32(d2 - d1))
    dark = np.maximum(darkness - np.float32(d2), np.float32(0))
    first += middle * np.float32(FIRST_SLOPES[0])
    first += dark * np.float32(FIRST_SLOPES[1])
    coverages: list[np.ndarray | None] = [first, None, None]
    if middle.any():
        # up to the second level: direction 2 makes the union exact
        reached = np.minimum(darkness, np.float32(d2))
        first_there = np.minimum(first, np.float32(d1 + FIRST_SLOPES[0] * (d2 - d1)))
        second = np.float32(1) - (np.float32(1) - reached) / (np.float32(1) - first_there)
        np.maximum(second, np.float32(0), out=second)
        second += dark * np.float32(SECOND_SLOPE)
        coverages[1] = second
        if dark.any():
            third = np.float32(1) - (np.float32(1) - darkness) / ((np.float32(1) - first) * (np.float32(1) - second))
            np.maximum(third, np.float32(0), out=third)
            third[dark <= 0] = 0
            coverages[2] = third
    return coverages


def sorted_direction_coverages(
    darkness: np.ndarray,
    runs: tuple[int, int],
    *,
    white_threshold: float = 0.8,
    cross_level_1: float = 0.55,
    cross_level_2: float = 0.3,
) -> list[np.ndarray | None]:
    """:func:`direction_coverages` of a 1-D ``darkness`` ordered darkest tones first.

    ``runs`` = (pixels below ``cross_level_2``, pixels below ``cross_level_1``): the
    leading runs that directions 3 and 2 cover.  Returns c1 (all pixels), c2 (its
    run) and c3 (its run), or None for an empty run; the same numbers as
    :func:`direction_coverages` at a fraction of the work.
    """
    third_run, second_run = runs
    d1 = float(tone_darkness(np.float32(cross_level_1), white_threshold=white_threshold))
    d2 = max(float(tone_darkness(np.float32(cross_level_2), white_threshold=white_threshold)), d1)
    a, b1 = (np.float32(v) for v in FIRST_SLOPES)
    first = np.array(darkness, np.float32)
    coverages: list[np.ndarray | None] = [first, None, None]
    if second_run == 0:
        return coverages
    one = np.float32(1)
    middle = slice(third_run, second_run)
    reached = darkness[middle]
    first[middle] = np.float32(d1) + a * (reached - np.float32(d1))
    second = np.empty(second_run, np.float32)
    np.divide(one - reached, one - first[middle], out=second[middle])
    np.subtract(one, second[middle], out=second[middle])
    if third_run:
        dark = darkness[:third_run] - np.float32(d2)
        first_there = d1 + FIRST_SLOPES[0] * (d2 - d1)
        second_there = 1 - (1 - d2) / (1 - first_there)
        first[:third_run] = np.float32(first_there) + b1 * dark
        second[:third_run] = np.float32(second_there) + np.float32(SECOND_SLOPE) * dark
        third = (one - first[:third_run]) * (one - second[:third_run])
        np.divide(one - darkness[:third_run], third, out=third)
        np.subtract(one, third, out=third)
        coverages[2] = np.maximum(third, np.float32(0), out=third)
    np.maximum(second, np.float32(0), out=second)
    coverages[1] = second
    return coverages


def direction_angles(angle: float) -> tuple[float, float, float]:
    """Stroke angles in degrees (counter-clockwise from screen right): base, +90, +45."""
    return (angle, angle + 90.0, angle + 45.0)


def _strokes(phase: np.ndarray, period, coverage: np.ndarray, thinning: np.ndarray | None = None) -> np.ndarray:
    """Ink of strokes at the whole values of ``phase`` (1-D float32, overwritten); see :func:`stroke_ink`.

    ``thinning`` = 1 - odd_weight.  Each pixel sees only its nearest stroke (coverages
    stay below half a period): its distance is |phase - rint(phase)| periods, and its
    width ``(1 - q) w`` for an odd stroke, ``(1 + q) w`` for an even one (``w`` =
    coverage x period): the parity of rint(phase), as an int32, sets the sign bit of q.
    The pixel (a unit box) overlaps the stroke by ``clip(width/2 + 1/2 - distance, 0, min(width, 1))``.
    """
    nearest = np.rint(phase)
    phase -= nearest
    np.abs(phase, out=phase)
    distance = np.multiply(phase, period, out=phase)
    width = np.multiply(coverage, period)
    if thinning is not None:
        with np.errstate(invalid="ignore"):  # phases beyond int32 have no precision left anyway
            parity = nearest.astype(np.int32)
        np.left_shift(parity, np.int32(31), out=parity)  # bit 0 (odd) becomes the sign bit
        signed = np.bitwise_xor(thinning.view(np.int32), parity, out=parity).view(np.float32)
        signed += np.float32(1)
        width *= signed
    ink = np.multiply(width, np.float32(0.5), out=nearest)
    ink += np.float32(0.5)
    ink -= distance
    np.maximum(ink, np.float32(0), out=ink)
    np.minimum(width, np.float32(1), out=width)
    return np.minimum(ink, width, out=ink)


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
    phase = np.array(phase, np.float32).reshape(-1)
    shape = np.shape(coverage)
    coverage = np.asarray(coverage, np.float32).reshape(-1)
    period = period if np.isscalar(period) else np.asarray(period, np.float32).reshape(-1)
    thinning = None if odd_weight is None else np.subtract(
        np.float32(1), np.asarray(odd_weight, np.float32)).reshape(-1)
    return _strokes(phase, period, coverage, thinning).reshape(shape)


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


def _one_sided_steps(z: np.ndarray, out_cols: np.ndarray, out_rows: np.ndarray) -> None:
    """Per-pixel depth step to a neighbour, along columns and rows: of the two one-sided steps, the smaller.

    Across a depth jump the other side is taken, so a surface never borrows its
    neighbour's slope (one-sided at the borders).  Written into ``out_cols`` and ``out_rows``.
    """
    for out, axis in ((out_cols, 1), (out_rows, 0)):
        if z.shape[axis] < 2:
            out[...] = 0
            continue
        step = np.diff(z, axis=axis)
        size = np.abs(step)
        if axis == 1:
            first, last, inner = out[:, :1], out[:, -1:], out[:, 1:-1]
            head, tail, forward, backward = step[:, :1], step[:, -1:], step[:, 1:], step[:, :-1]
            smaller = np.less(size[:, 1:], size[:, :-1])
        else:
            first, last, inner = out[:1], out[-1:], out[1:-1]
            head, tail, forward, backward = step[:1], step[-1:], step[1:], step[:-1]
            smaller = np.less(size[1:], size[:-1])
        first[...] = head
        last[...] = tail
        np.copyto(inner, backward)
        np.copyto(inner, forward, where=smaller)


class SurfaceFrame:
    """What anchored strokes need, for one image (or crop) of planar depth and its camera.

    depth : (h, w) planar depth; world_to_camera, world_to_ndc : the image's matrices
    (or, for a crop, the frame's ``world_to_ndc`` with the crop's ``origin`` and the
    ``frame_shape``: then every crop computes the same bits).

    Camera-space positions are ``x = z * ax + bx``, ``y = z * ay + by`` with
    per-column and per-row coefficients (:func:`toon_core.camera.unprojection_coefficients`);
    their change from pixel to pixel uses the depth step on the side where the
    surface continues.  :meth:`at` gathers what the strokes need at chosen pixels.
    """

    def __init__(self, depth: np.ndarray, world_to_camera, world_to_ndc, *,
                 origin: tuple[int, int] = (0, 0), frame_shape: tuple[int, int] | None = None,
                 foreground: np.ndarray | None = None):
        if foreground is None:
            foreground = np.isfinite(depth) & (depth < 1e9)
        self.shape = depth.shape
        coefficients = cam.unprojection_coefficients(depth.shape, world_to_camera, world_to_ndc,
                                                     origin=origin, frame_shape=frame_shape)
        inverse = np.linalg.inv(np.asarray(world_to_camera, np.float64))
        self.rotation = inverse[:3, :3]  # camera -> world directions (row vectors)
        self.position = inverse[3, :3]  # the camera in the world
        self.depth, self.foreground = depth, foreground  # read block by block (:meth:`depth_steps`)
        ax, bx, ay, by = coefficients
        if cam.separable(world_to_camera, world_to_ndc):
            # x = z ax(column) + bx(column), y = z ay(row) + by(row), linear in the position
            steps = cam.unprojection_steps(world_to_camera, world_to_ndc, frame_shape or depth.shape)
            self.separable = True
            self.columns = {"ax": _constant_or(ax[0]), "bx": _constant_or(bx[0])}
            self.rows = {"ay": _constant_or(ay[:, 0]), "by": _constant_or(by[:, 0])}
            self.steps = dict(zip(("ax", "bx", "ay", "by"), (np.float32(v) for v in steps)))
        else:  # skewed: per-pixel coefficients and their finite differences
            self.separable = False
            names = ("ax", "bx", "ay", "by")
            self.full = {name: np.ascontiguousarray(np.broadcast_to(c, depth.shape))
                         for name, c in zip(names, coefficients)}
            self.full_steps = {name: tuple(np.gradient(c, axis=axis).astype(np.float32) for axis in (1, 0))
                               for name, c in self.full.items()}

    def depth_steps(self, rows: slice = slice(None)):
        """(z, z_cols, z_rows) of the ``rows``: foreground depth (0 elsewhere) and its one-sided steps.

        Computed from those rows and one more each side, so a block of rows gets the
        same numbers as the whole image (and stays in the cache).
        """
        start, stop, _ = rows.indices(self.shape[0])
        low, high = max(start - 1, 0), min(stop + 1, self.shape[0])
        z = np.where(self.foreground[low:high], self.depth[low:high], np.float32(0)).astype(np.float32, copy=False)
        z_cols, z_rows = np.empty_like(z), np.empty_like(z)
        _one_sided_steps(z, z_cols, z_rows)
        inner = slice(start - low, stop - low)
        return z[inner], z_cols[inner], z_rows[inner]

    def at(self, chosen: np.ndarray, rows: slice = slice(None)) -> dict:
        """What :meth:`phase` needs at the ``chosen`` pixels, as 1-D float32 arrays or scalars.

        ``chosen`` : bool, the image's shape, or that of its ``rows`` (a slice).
        """
        z, z_cols, z_rows = self.depth_steps(rows)
        z = z[chosen]
        base = {"z": z, "z_cols": z_cols[chosen], "z_rows": z_rows[chosen]}
        if self.separable:
            for name, table in (("ax", self.columns), ("bx", self.columns), ("ay", self.rows), ("by", self.rows)):
                value = table[name]
                if not np.isscalar(value):  # per column or per row, spread over the image
                    spread = value[None, :] if name[1] == "x" else value[rows, None]
                    value = np.broadcast_to(spread, chosen.shape)[chosen]
                base[name] = value
            step = self.steps  # the changes z * a + b, computed by phase (no arrays to gather)
            base["x_cols"] = (step["ax"], step["bx"])
            base["x_rows"] = None
            base["y_cols"] = None
            base["y_rows"] = (step["ay"], step["by"])
        else:
            for name in ("ax", "bx", "ay", "by"):
                base[name] = self.full[name][rows][chosen]
            for axis_name in ("x", "y"):
                (a_cols, a_rows), (b_cols, b_rows) = self.full_steps["a" + axis_name], self.full_steps["b" + axis_name]
                base[axis_name + "_cols"] = z * a_cols[rows][chosen] + b_cols[rows][chosen]
                base[axis_name + "_rows"] = z * a_rows[rows][chosen] + b_rows[rows][chosen]
        return base

    def phase(self, direction, base: dict):
        """(coordinate, offset, gradient) of strokes across a camera-space ``direction``, at ``base`` (:meth:`at`).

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
        kx, ky, kz = (np.float32(v) if abs(v) > 1e-7 else None for v in k)
        # coordinate = z * alpha + beta, alpha = kx ax + ky ay + kz, beta = kx bx + ky by
        alpha = _weighted([(kx, base["ax"]), (ky, base["ay"])], constant=kz)
        alpha = np.float32(0) if alpha is None else alpha
        coordinate = base["z"] * alpha
        beta = _weighted([(kx, base["bx"]), (ky, base["by"])])
        if beta is not None:
            coordinate += beta
        gradient = None
        for step, x_change, y_change in (("z_cols", "x_cols", "y_cols"), ("z_rows", "x_rows", "y_rows")):
            g = base[step] * alpha
            for weight, change in ((kx, base[x_change]), (ky, base[y_change])):
                if weight is None or change is None:
                    continue
                if isinstance(change, tuple):  # z * a + b (separable cameras)
                    a, b = change
                    if a != 0:
                        g += base["z"] * (weight * a)
                    if b != 0:
                        g += weight * b
                else:
                    g += change * weight
            g *= g
            gradient = g if gradient is None else np.add(gradient, g, out=gradient)
        return coordinate, offset, np.sqrt(gradient, out=gradient)


def _constant_or(values: np.ndarray):
    """A float32 scalar when every value is the same (exactly), else the 1-D array."""
    values = np.ascontiguousarray(values, dtype=np.float32)
    return np.float32(values[0]) if np.all(values == values[0]) else values


def _weighted(terms, constant=None):
    """sum(weight * value) over the terms whose weight and value exist (arrays or scalars), plus ``constant``.

    None if nothing is left; a scalar if every value is a scalar.
    """
    out = None
    for weight, value in terms:
        if weight is None or value is None or (not isinstance(value, np.ndarray) and value == 0):
            continue
        term = value * weight
        if out is None:
            out = term
        elif isinstance(out, np.ndarray) and isinstance(term, np.ndarray):
            out = np.add(out, term, out=out)
        else:
            out = out + term
    if constant is not None:
        if isinstance(out, np.ndarray):
            out += constant
        else:
            out = constant if out is None else out + constant
    return out


def level_of_detail(gradient: np.ndarray, spacing: float):
    """(scale, period, thinning) per pixel from a stroke coordinate's screen gradient (units/px, float32).

    The world period is ``1 / scale``, a power of two of scene units, chosen so
    that its on-screen ``period`` (px) lies in (spacing / sqrt 2, spacing * sqrt 2];
    ``thinning`` (1 - the odd strokes' weight, see :func:`stroke_ink`) thins every
    other stroke out over the upper half of the octave (where the period is below
    ``spacing``), so the next level, twice the period, takes over without a jump.

    gradient * spacing * sqrt 2 = m * 2^e with m in [0.5, 1) (``np.frexp``), read
    from the float32 bits: the level is e - 1, so scale = 2^(1 - e) has the biased
    exponent 254 - (e + 126); m is the mantissa bits under the exponent of 0.5.
    A zero gradient draws the finest level (m = 0.5, scale 2), as frexp(0) would.
    """
    mantissa = np.multiply(gradient, np.float32(spacing * math.sqrt(2.0)))
    bits = mantissa.view(np.int32)
    exponent = np.bitwise_and(bits, np.int32(0x7F800000))
    flat = (exponent == 0) if exponent.size and exponent.min() == 0 else None
    np.bitwise_and(bits, np.int32(0x007FFFFF), out=bits)
    np.bitwise_or(bits, np.int32(0x3F000000), out=bits)
    scale = np.subtract(np.int32(0x7F000000), exponent, out=exponent).view(np.float32)
    if flat is not None:
        scale[flat] = 2
        mantissa[flat] = 0.5
    period = np.divide(np.float32(spacing / math.sqrt(2.0)), mantissa)  # = 2^(e-1) / gradient
    thinning = np.multiply(mantissa, np.float32(4), out=mantissa)  # 1 - min(4 - 4 m, 1)
    thinning -= np.float32(3)
    return scale, period, np.maximum(thinning, np.float32(0), out=thinning)


def surface_directions(angle: float):
    """Camera-space stroke normals of the anchored strokes, per direction: (facing, grazing).

    Facing surfaces get planes perpendicular to the screen (strokes at exactly
    ``angle``, +90, +45 degrees on a wall that faces the camera).  Those planes all
    contain the view axis, so on a surface parallel to it (a floor under a level
    camera, a side wall) every direction would draw the same lines; there the
    second direction comes from planes of constant depth (lines along the
    horizon on a floor, following the silhouette near the rim of a round object),
    and the third direction's ink is drawn by those strokes too (widening them):
    any third family there runs nearly parallel to one of the first two and
    beats with it.  Direction 1 is the same everywhere (on a floor: lines towards
    the vanishing point), so single hatching never mixes two kinds of strokes.
    """
    normals = []
    for a in direction_angles(angle):
        n = math.radians(a + 90.0)
        normals.append(np.array([math.cos(n), math.sin(n), 0.0]))
    forward = np.array([0.0, 0.0, 1.0])
    return ((normals[0], None), (normals[1], forward), (normals[2], None))


FACING_RANGE = (0.2, 0.45)
"""|n . view axis| below the first value uses the grazing strokes, above the second the facing ones."""


def _anchored_ink(surface: SurfaceFrame, direction, coverage, spacing: float, base: dict) -> np.ndarray:
    coordinate, offset, gradient = surface.phase(direction, base)
    scale, period, thinning = level_of_detail(gradient, spacing)
    # The camera's own offset, reduced in float64 so far-away cameras keep their
    # precision; modulo a power of two (of scene units) at least twice any level's
    # period, so every level keeps its odd and even strokes.
    coordinate += np.float32(math.fmod(offset, OFFSET_MODULUS))
    coordinate *= scale
    return _strokes(coordinate, period, coverage, thinning)


def _sliced(base: dict, part) -> dict:
    """``base`` at a slice, an index array or a bool mask of its pixels."""
    return {k: (v[part] if isinstance(v, np.ndarray) else v) for k, v in base.items()}


def _coverages(darkness: np.ndarray, tone: np.ndarray, cross_1: float, cross_2: float, *,
               white_threshold: float, cross_level_1: float, cross_level_2: float):
    """:func:`direction_coverages` of 1-D pixels, each direction on the pixels it covers.

    Returns (c1, c2, c3, second, third): c1 on every pixel; ``second`` (bool, per
    pixel) the pixels below ``cross_1`` and c2 on them; ``third`` (bool, per pixel
    of ``second``) those below ``cross_2`` and c3 on them.  c2, c3, second, third
    are None when no pixel is that dark.  The arithmetic of
    :func:`sorted_direction_coverages`, so the same numbers.
    """
    d1 = float(tone_darkness(np.float32(cross_level_1), white_threshold=white_threshold))
    d2 = max(float(tone_darkness(np.float32(cross_level_2), white_threshold=white_threshold)), d1)
    a, b1 = (np.float32(v) for v in FIRST_SLOPES)
    one = np.float32(1)
    first = darkness.copy()
    second = np.less(tone, np.float32(cross_1))
    if not second.any():
        return first, None, None, None, None
    reached = darkness[second]
    first_2 = reached - np.float32(d1)
    first_2 *= a
    first_2 += np.float32(d1)
    c2 = np.divide(one - reached, one - first_2)
    np.subtract(one, c2, out=c2)
    third = np.less(tone[second], np.float32(cross_2))
    c3 = None
    if third.any():
        darkest = reached[third]
        dark = darkest - np.float32(d2)
        first_there = d1 + FIRST_SLOPES[0] * (d2 - d1)
        second_there = 1 - (1 - d2) / (1 - first_there)
        first_3 = np.float32(first_there) + b1 * dark
        second_3 = np.float32(second_there) + np.float32(SECOND_SLOPE) * dark
        c3 = (one - first_3) * (one - second_3)
        np.divide(one - darkest, c3, out=c3)
        np.subtract(one, c3, out=c3)
        np.maximum(c3, np.float32(0), out=c3)
        first_2[third] = first_3
        c2[third] = second_3
    else:
        third = None
    first[second] = first_2
    np.maximum(c2, np.float32(0), out=c2)
    return first, c2, c3, second, third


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
    ink = np.zeros(intensity.shape, np.float32)
    # Row blocks of about BLOCK_PIXELS: every temporary of the per-pixel work stays in the cache.
    block = max(1, BLOCK_PIXELS // max(intensity.shape[1], 1))
    for start in range(0, intensity.shape[0], block):
        rows = slice(start, min(start + block, intensity.shape[0]))
        _hatch_rows(ink, rows, intensity, drawable, spacing=spacing, angle=angle, white_threshold=white_threshold,
                    cross_level_1=cross_level_1, cross_level_2=cross_level_2, surface=surface, facing=facing,
                    origin=origin)
    return ink


BLOCK_PIXELS = 65536
"""Pixels per block of rows in :func:`hatch_ink` (its temporaries, 256 kB each, stay in a 2 MB cache)."""


def _hatch_rows(ink, rows, intensity, drawable, *, spacing, angle, white_threshold, cross_level_1, cross_level_2,
                surface, facing, origin) -> None:
    """:func:`hatch_ink` of the ``rows`` (a slice), written into those rows of ``ink`` (zeros)."""
    ink = ink[rows]
    intensity = intensity[rows]
    drawable = drawable[rows]
    cross_1 = min(cross_level_1, white_threshold)
    cross_2 = min(cross_level_2, cross_1)
    # Everything runs on the pixels that get ink (bool masks: compressing is cheap),
    # direction 2 on those of them below cross_1, direction 3 on those of these below cross_2.
    inked = np.less(intensity, np.float32(white_threshold))
    inked &= drawable
    tone_1 = intensity[inked]
    if tone_1.size == 0:
        return
    darkness = tone_darkness(tone_1, white_threshold=white_threshold)
    c1, c2, c3, second, third = _coverages(darkness, tone_1, cross_1, cross_2, white_threshold=white_threshold,
                                           cross_level_1=cross_level_1, cross_level_2=cross_level_2)
    coverages = (c1, c2, c3)
    angles = direction_angles(angle)
    if surface is None:
        def strokes(number, coverage, chosen):
            phase = screen_phase(intensity.shape, angles[number], spacing,
                                 origin=(origin[0] + rows.start, origin[1]))[inked]
            for part in chosen:
                phase = phase[part]
            return _strokes(phase, np.float32(spacing), coverage)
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
    normals = surface_directions(angle)
    base = surface.at(inked, rows)
    paper = np.subtract(np.float32(1), _anchored_ink(surface, normals[0][0], c1, spacing, base))
    if second is not None:
        base_2 = _sliced(base, second)
        # the pixels (of set 2) whose facing is below FACING_RANGE's top take some grazing strokes
        grazing = None
        if facing is not None:
            low, high = FACING_RANGE
            facing_2 = facing[rows][inked][second]
            grazing = facing_2 < np.float32(high)
            if grazing.any():
                weight = np.subtract(np.float32(high), facing_2[grazing])  # per grazing pixel
                weight *= np.float32(1 / (high - low))
                np.clip(weight, np.float32(0), np.float32(1), out=weight)
            else:
                grazing = None
        paper_2 = paper[second]
        share = c2
        if grazing is not None:  # the facing strokes' share (1 - weight) x c2
            share = c2.copy()
            share[grazing] = c2[grazing] * (np.float32(1) - weight)
        paper_2 *= np.subtract(np.float32(1), _anchored_ink(surface, normals[1][0], share, spacing, base_2))
        if grazing is not None:  # the grazing strokes take the rest, and direction 3's share there
            share = c2[grazing] * weight
            if third is not None:
                inside = third[grazing]
                if inside.any():
                    extra = c3[grazing[third]] * weight[inside]
                    share[inside] = np.float32(1) - (np.float32(1) - share[inside]) * (np.float32(1) - extra)
            ink_g = _anchored_ink(surface, normals[1][1], share, spacing, _sliced(base_2, grazing))
            paper_g = paper_2[grazing]
            paper_g *= np.subtract(np.float32(1), ink_g, out=ink_g)
            paper_2[grazing] = paper_g
        if third is not None:
            share = c3
            if grazing is not None:
                grazing_3 = grazing[third]
                if grazing_3.any():
                    share = c3.copy()
                    share[grazing_3] = c3[grazing_3] * (np.float32(1) - weight[third[grazing]])
            paper_3 = paper_2[third]
            paper_3 *= np.subtract(np.float32(1), _anchored_ink(surface, normals[2][0], share, spacing,
                                                                  _sliced(base_2, third)))
            paper_2[third] = paper_3
        paper[second] = paper_2
    ink[inked] = np.subtract(np.float32(1), paper, out=paper)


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
    if passes.normal_space == "camera":
        facing = np.abs(passes.normal[..., 2])
    else:  # |n . view axis| with world normals: the view axis is the camera's z column
        axis = passes.world_to_camera[:3, 2].astype(np.float64)
        axis /= max(np.linalg.norm(axis), 1e-30)
        facing = np.matmul(passes.normal, axis.astype(np.float32))  # contiguous, unlike per channel
        np.abs(facing, out=facing)
    frame = SurfaceFrame(passes.depth, passes.world_to_camera, frame_ndc,
                         origin=passes.origin, frame_shape=frame_shape, foreground=passes.foreground)
    return frame, facing


def draw(work, params: HatchParams, out: np.ndarray) -> None:
    """The hatch style into the (h, w, 4) canvas ``out``: strokes and lines in ink on paper."""
    intensity = tone(work.shading(params), albedo_tone=params.albedo_tone)
    # the strokes only on the rows the canvas keeps (and a margin: they read one row each side)
    height = work.passes.shape[0]
    kept = getattr(work, "kept_rows", None) or slice(0, height)
    low, high = max(kept.start - 2, 0), min(kept.stop + 2, height)
    passes = work.passes if (low, high) == (0, height) else work.passes.crop(slice(low, high), slice(None))
    anchored = surface_frame(passes) if params.anchor == "surface" else None
    strokes = hatch_ink(
        intensity[low:high],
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
    if strokes.shape[0] == height:
        ink = strokes
    else:  # rows beyond the margin are not kept: left blank
        ink = np.zeros(work.passes.shape, np.float32)
        ink[low:high] = strokes
    layers = [work.lines(params)]
    if params.contours:
        layers.append(work.ink(pen_ink_pairs(
            work.shading(params).intensity, work.passes.foreground, layers=_PEN.layers,
            white_threshold=params.white_threshold, break_threshold=_PEN.break_threshold,
            curve=_PEN.curve,
        ), params))
    for layer in layers:
        np.maximum(ink, layer, out=ink)
    # each channel is base + coverage x step: RGB paper + (ink - paper) x coverage and alpha 1, or
    # (transparent) the ink colour and alpha the coverage; channels alike are computed once
    ink_colour, paper_colour = params.ink_colour, params.paper_colour
    if params.transparent:
        base, step = (*ink_colour, 0.0), (0.0, 0.0, 0.0, 1.0)
    else:
        base, step = (*paper_colour, 1.0), (*(i - p for i, p in zip(ink_colour, paper_colour)), 0.0)
    planes = {}
    for c in range(4):
        b, k = np.float32(base[c]), np.float32(step[c])
        if k == 0:
            out[..., c] = b
            continue
        if (b, k) not in planes:
            plane = ink if k == 1 and b == 0 else np.multiply(ink, k)
            if b != 0:
                plane += b
            planes[b, k] = plane
        out[..., c] = planes[b, k]


def halo(params: HatchParams) -> int:
    """Rows a strip needs in all: the shading's (as the toon's; the strokes' depth steps read one row
    each side, within that; the lines have a window of their own).  The contours (the pen's pairs of
    the shading) look as far as the shared work and two rows more."""
    if params.contours:
        from .stylize import shared_rows
        return shared_rows(params) + 2
    return params.light_smoothing + 6


register_style(HatchParams, draw=draw, halo=halo)
