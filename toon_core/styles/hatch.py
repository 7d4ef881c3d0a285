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
    rest (:func:`direction_coverages`; read per pixel from tables over the linear
    light, :func:`coverage_tables`, within 3e-4).  Each stroke's width is its coverage times the
    local stroke period, drawn with a box filter across the stroke as wide as the
    pixel is that way (1 to sqrt 2 px), so a flat patch's mean ink is the target
    whatever the angle or spacing, and each stroke's ink does not depend on where
    it falls between pixel centres (no flicker as strokes move).

Strokes anchored to surfaces (``anchor="surface"`` with the camera known)
    Each pixel's world position is reconstructed from its planar depth
    (:func:`toon_core.camera.unprojection_coefficients`) and the strokes are the
    traces, on the surfaces, of families of parallel planes fixed in the world:
    the planes ``-sin(a) u + cos(a) v = k x period`` of a frame (u, v) of two world
    axes chosen by the surface's normal (the two other than the normal's largest
    component, :data:`FRAME_AXES`; triplanar mapping without blending).  So the
    pattern is a function of the world position and the surface alone: when the
    camera pans, dollies or rotates the strokes stay on the surfaces (with their
    direction); a face seen head-on shows them at ``angle`` (+90, +45 degrees).
    Where the normal's largest component changes (a 45 degree edge of a rounded
    shape) the frame changes: the strokes keep their spacing there but not their
    phase, and keep their direction too except between the +-X and the +-Z faces
    (Z up, as in Blender), where it turns by 90 degrees (a visible seam on round
    shapes there; a scene with another axis up shows it elsewhere).
    To keep the on-screen spacing at ``spacing`` px at every depth, the world
    period is chosen per pixel among powers of two (levels) from the plane
    coordinate's screen gradient, so that the lines are between spacing / 2 and
    spacing apart on screen; every other line (those not in the next, coarser
    level) fades continuously over the whole octave while the others widen to keep
    the coverage: a line faded by q counts as (1 - q) / (1 + q) of one and the
    effective spacing stays ``spacing`` exactly (:func:`level_of_detail`; the
    "infinite zoom" of Benard et al., Dynamic Solid Textures, 2010).  The result
    depends only on the pixel's own position, normal and depth steps: no
    frame-wide statistic, so nothing pops during a slow dolly, strips of rows
    give the same picture as the whole, and a camera move moves every stroke
    with its surface.

Strokes in screen space (``anchor="screen"`` or no camera)
    The stroke coordinate is the pixel position itself: ``spacing`` px apart.

Everything per stroke runs only on the pixels that get ink, compressed by bool
masks (cheaper than gathering by index): direction 1 on all of them, direction 2
on those below the first cross level, direction 3 on those of these below the
second.  Per pixel, float32 arithmetic only: the frame is chosen by arithmetic on
0/1 weights (a select by a mask runs ten times slower), the level of detail is read
from the bits of the gradient, a stroke's parity sets a sign bit.
All arrays (h, w) float32 unless stated; inputs are never modified.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
import math

import numpy as np

from .. import camera as cam
from ..colour import luminance, srgb_decode, srgb_encode

MAX_INK = 0.8
"""Ink coverage the tone asks for at intensity 0 (paper shows between the strokes)."""

FIRST_SLOPES = (0.3, 0.15)
"""How fast direction 1 still widens per unit of darkness between the cross levels, and below the second."""

SECOND_SLOPE = 0.25
"""How fast direction 2 still widens per unit of darkness below the second cross level."""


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


ROUNDING = np.float32(1.5 * 2 ** 23)
"""Added to a float32 below 2^22 in size, rounds it to a whole number (round half to even, as np.rint)."""


def _strokes(phase: np.ndarray, reach, coverage: np.ndarray, thinning: np.ndarray | None = None) -> np.ndarray:
    """Ink of strokes at the whole values of ``phase`` (1-D float32, overwritten); see :func:`stroke_ink`.

    ``reach`` = P / F (scalar or per pixel): the on-screen period P (px) over the pixel's
    extent F across the strokes (px; |cos| + |sin| of the strokes' normal, 1 to sqrt 2,
    the square pixel's width that way); ``thinning`` = 1 - odd_weight.  Each pixel sees
    only its nearest stroke (coverages stay below half a period): its distance is
    d = |phase - rint(phase)| periods, and its width h = (1 - q) c periods for an odd
    stroke, (1 + q) c for an even one (c the coverage): the parity of rint(phase) sets
    the sign bit of q.  The pixel, a box F px wide, overlaps the stroke by
    ``clip((h / 2 - d) P / F + 1/2, 0, min(h P / F, 1))``: each stroke's total ink is its
    width wherever it falls between pixel centres.
    """
    if thinning is None:
        nearest = np.rint(phase)
    else:
        # adding 1.5 x 2^23 rounds |phase| < 2^22 to a whole number held in the low mantissa
        # bits (beyond, float32 phases have no precision left anyway): its bit 0, the parity,
        # shifted to the sign bit
        shifted = np.add(phase, ROUNDING)
        parity = np.left_shift(shifted.view(np.int32), np.int32(31))
        nearest = np.subtract(shifted, ROUNDING, out=shifted)
    distance = np.subtract(phase, nearest, out=phase)
    np.abs(distance, out=distance)
    if thinning is not None:
        width = np.bitwise_xor(thinning.view(np.int32), parity, out=parity).view(np.float32)
        width += np.float32(1)
        width *= coverage
    else:
        width = np.array(coverage, np.float32)
    ink = np.multiply(width, np.float32(0.5), out=nearest)
    ink -= distance
    ink *= reach
    ink += np.float32(0.5)
    width *= reach
    # min(max(ink, 0), min(width, 1)) in two passes (np.clip with an array bound, and np.minimum
    # or np.maximum with a scalar, run 2-4 times slower than one with two arrays)
    np.clip(ink, np.float32(0), np.float32(1), out=ink)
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
    return _strokes(phase, period, coverage, thinning).reshape(shape)  # a 1 px footprint: reach = period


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
    neighbour's slope (one-sided at the borders).  Written into ``out_cols`` and ``out_rows``
    (contiguous, like ``z``).  Worked on the flat arrays (2-D column slices run at half speed):
    along columns the steps across the end of a row are garbage, and the first and last
    column are then set one-sided.
    """
    height, width = z.shape
    flat = np.ascontiguousarray(z).reshape(-1)
    for out, step, count in ((out_cols, 1, width), (out_rows, width, height)):
        target = out.reshape(-1)
        if count < 2:
            target[...] = 0
            continue
        steps = np.subtract(flat[step:], flat[:-step])  # steps[i]: from pixel i to i + step
        backward, forward = steps[:-step], steps[step:]  # either side of pixel i + step
        # of f and b the one smaller in size, without a mask (which side is smaller is noise on a
        # smooth surface, and a select by a noisy mask runs ten times slower than arithmetic):
        # (f + b) / 2 - copysign(|f - b|, f + b) / 2
        inner = np.add(forward, backward, out=target[step:-step])
        spread = np.subtract(forward, backward)
        bits = spread.view(np.int32)  # copysign(|f - b|, f + b) on the bits (np.copysign is slow)
        np.bitwise_and(bits, np.int32(0x7FFFFFFF), out=bits)
        bits |= np.bitwise_and(inner.view(np.int32), np.int32(-0x80000000))
        inner -= spread
        inner *= np.float32(0.5)
        target[:step] = steps[:step]
        target[-step:] = steps[-step:]
        if step == 1:  # the first and last pixel of every row: the step inside the row
            out[:, 0] = z[:, 1] - z[:, 0]
            out[:, -1] = z[:, -1] - z[:, -2]


FRAME_AXES = ((1, 2), (0, 2), (0, 1))
"""World axes (u, v) of the stroke frame of surfaces whose normal is mostly along world X, Y, Z.

Strokes at ``angle`` are the traces of the planes ``-sin(angle) u + cos(angle) v =
k x period``.  The axes' signs (u = sign(n_x) Y, v = Z along X; u = -sign(n_y) X,
v = Z along Y; u = X, v = sign(n_z) Y along Z) make every frame right-handed about
the outward normal (u right and v up when the face is seen head-on from outside,
with Z up as in Blender): every face seen head-on shows the strokes at ``angle``,
and neighbouring faces continue them in the same direction (rotated by 0 or 180
degrees) except between the +-X faces and the +-Z ones, where they turn by 90
degrees (no choice of axis-aligned frames avoids that on all twelve edges).
"""


class SurfaceFrame:
    """What anchored strokes need, for one image (or crop) of planar depth, its normals and camera.

    depth : (h, w) planar depth; normal : (h, w, 3) unit normals, in world space
    (``normal_space="world"``) or camera space; world_to_camera, world_to_ndc :
    the image's matrices (or, for a crop, the frame's ``world_to_ndc`` with the
    crop's ``origin`` and the ``frame_shape``: then every crop computes the same bits).

    Each pixel's world position is ``P = C + z A + B`` (``C`` the camera, ``A``,
    ``B`` the world components of its ray's slope and offset, per column and per
    row for every usual camera, :func:`toon_core.camera.unprojection_coefficients`).
    Its stroke frame (u, v) is two world axes chosen by the normal's largest
    component (:data:`FRAME_AXES`): the strokes depend on the world position and
    the surface only, so they stay on the surfaces whatever the camera does.
    Their change from pixel to pixel uses the depth step on the side where the
    surface continues.  :meth:`at` computes, at chosen pixels of a block of rows,
    the frame coordinates and their screen metric.
    """

    def __init__(self, depth: np.ndarray, world_to_camera, world_to_ndc, *, normal: np.ndarray | None = None,
                 normal_space: str = "world", origin: tuple[int, int] = (0, 0),
                 frame_shape: tuple[int, int] | None = None, foreground: np.ndarray | None = None):
        if foreground is None:
            foreground = np.isfinite(depth) & (depth < 1e9)
        self.shape = depth.shape
        if normal is None:  # every surface facing the camera
            normal = np.zeros(depth.shape + (3,), np.float32)
            normal[..., 2] = 1
            normal_space = "camera"
        inverse = np.linalg.inv(np.asarray(world_to_camera, np.float64))
        rotation = inverse[:3, :3]  # camera -> world directions (row vectors)
        self.rotation, self.position = rotation, inverse[3, :3]
        self.depth, self.foreground, self.normal = depth, foreground, normal
        # camera-space normals are Blender's (+Z towards the viewer), the rotation's rows OpenEXR's (+Z forward)
        self.normal_to_world = None if normal_space == "world" else (rotation * [[1], [1], [-1]]).astype(np.float32)
        coefficients = cam.unprojection_coefficients(depth.shape, world_to_camera, world_to_ndc,
                                                     origin=origin, frame_shape=frame_shape)
        ax, bx, ay, by = (np.asarray(c, np.float64) for c in coefficients)
        self.separable = cam.separable(world_to_camera, world_to_ndc)
        if self.separable:
            steps = cam.unprojection_steps(world_to_camera, world_to_ndc, frame_shape or depth.shape)
            self.steps = tuple(np.float32(v) for v in steps)  # (ax, bx) per column, (ay, by) per row
            ax, bx, ay, by = ax[0], bx[0], ay[:, 0], by[:, 0]
            # world components: A_j = ax R0j + ay R1j + R2j, B_j = C_j + bx R0j + by R1j, as a
            # per-column and a per-row part (exact constants when they do not vary)
            self.slope = [(_constant_or(ax * rotation[0, j]), _constant_or(ay * rotation[1, j] + rotation[2, j]))
                          for j in range(3)]
            self.offset = [(_constant_or(bx * rotation[0, j]), _constant_or(by * rotation[1, j] + self.position[j]))
                           for j in range(3)]
        else:  # skewed: per-pixel coefficients and their finite differences
            full = [np.broadcast_to(c, depth.shape) for c in (ax, bx, ay, by)]
            self.full = [(full[0] * rotation[0, j] + full[2] * rotation[1, j] + rotation[2, j]).astype(np.float32)
                         for j in range(3)], \
                        [(full[1] * rotation[0, j] + full[3] * rotation[1, j] + self.position[j]).astype(np.float32)
                         for j in range(3)]
            self.full_steps = [tuple(np.gradient(c, axis=axis).astype(np.float32) for axis in (1, 0))
                               for c in full]  # d(ax, bx, ay, by) / d(column, row)

    def depth_steps(self, rows: slice = slice(None)):
        """(z, z_cols, z_rows) of the ``rows``: foreground depth (0 elsewhere) and its one-sided steps.

        Computed from those rows and one more each side, so a block of rows gets the
        same numbers as the whole image (and stays in the cache).
        """
        start, stop, _ = rows.indices(self.shape[0])
        low, high = max(start - 1, 0), min(stop + 1, self.shape[0])
        z = np.multiply(self.depth[low:high], self.foreground[low:high], dtype=np.float32)
        z_cols, z_rows = np.empty_like(z), np.empty_like(z)
        _one_sided_steps(z, z_cols, z_rows)
        inner = slice(start - low, stop - low)
        return z[inner], z_cols[inner], z_rows[inner]

    def _classes(self, chosen: np.ndarray, rows: slice):
        """(along_x, along_z, flip_u, flip_v) at the ``chosen`` pixels of the ``rows``, 1-D bool.

        along_x, along_z : the normal is mostly along world X (u is Y), along Z (v is Y);
        flip_u, flip_v : u, v point the other way (the frame's signs, see :data:`FRAME_AXES`).
        """
        n = self.normal[rows]
        planes = [n[..., j][chosen] for j in range(3)]
        if self.normal_to_world is not None:  # camera-space normals: into the world
            r = self.normal_to_world
            planes = [planes[0] * r[0, j] + planes[1] * r[1, j] + planes[2] * r[2, j] for j in range(3)]
        nx, ny, nz = (np.abs(p) for p in planes)
        along_z = np.greater(nz, np.maximum(nx, ny))
        along_x = np.greater(nx, ny)
        along_x &= ~along_z
        # u = sign(n_x) Y along X, -sign(n_y) X along Y, X along Z; v = Z, or sign(n_z) Y along Z
        flip_u = np.less(planes[0], 0)  # (bool logic: np.where runs ten times slower)
        flip_u &= along_x
        flip_u |= np.greater(planes[1], 0) & ~(along_x | along_z)
        flip_v = np.less(planes[2], 0)
        flip_v &= along_z
        return along_x, along_z, flip_u, flip_v

    def _grid(self, table, j, rows, shape):
        """The world component j of a (per-column, per-row) table over the ``rows``: a scalar or (rows, w)."""
        columns, per_row = table[j]
        per_row = per_row if np.isscalar(per_row) else per_row[rows, None]
        if np.isscalar(columns):
            if np.isscalar(per_row):
                return np.float32(columns + per_row)
            return np.broadcast_to(per_row + columns, shape)
        return np.broadcast_to(np.add(columns[None, :], per_row, dtype=np.float32), shape)

    def at(self, chosen: np.ndarray, rows: slice = slice(None)):
        """(u, v, u_cols, u_rows, v_cols, v_rows) at the ``chosen`` pixels (bool, the shape of the ``rows``), 1-D float32.

        u, v : the world position's coordinates along the pixel's frame axes (scene units);
        u_cols ... v_rows : their change per column and per row on screen (units/px), so a
        family of planes ``-s u + c v = const`` has the screen gradient
        ``(c v_cols - s u_cols, c v_rows - s u_rows)``.
        """
        z, z_cols, z_rows = (x[chosen] for x in self.depth_steps(rows))
        along_x, along_z, flip_u, flip_v = self._classes(chosen, rows)
        shape = chosen.shape
        r = self.rotation
        if self.separable:
            slopes = [_at(self._grid(self.slope, j, rows, shape), chosen) for j in range(3)]
            offsets = [_at(self._grid(self.offset, j, rows, shape), chosen) for j in range(3)]
            sax, sbx, say, sby = self.steps
            across = z * sax
            if sbx != 0:
                across += sbx
            down = z * say
            if sby != 0:
                down += sby
        else:
            slopes = [c[rows][chosen] for c in self.full[0]]
            offsets = [c[rows][chosen] for c in self.full[1]]
        frame = []
        for pick, first, second in ((along_x, 1, 0), (along_z, 1, 2)):  # u: Y where along X, else X; v: Y where along Z, else Z
            pick = _Pick(pick)
            slope = pick.choose(slopes[first], slopes[second])
            offset = pick.choose(offsets[first], offsets[second])
            coordinate = np.multiply(z, slope)
            if not (np.isscalar(offset) and offset == 0):  # (a camera at the origin: no offset)
                coordinate += offset
            if self.separable:  # d/dcolumn = z_cols A + (z sax + sbx) R0, d/drow = z_rows A + (z say + sby) R1
                r0 = pick.choose(np.float32(r[0, first]), np.float32(r[0, second]))
                r1 = pick.choose(np.float32(r[1, first]), np.float32(r[1, second]))
                cols = np.multiply(z_cols, slope)
                cols += across * r0
                rws = np.multiply(z_rows, slope)
                rws += down * r1
            else:
                (axc, axr), (bxc, bxr), (ayc, ayr), (byc, byr) = ((s[0][rows][chosen], s[1][rows][chosen])
                                                                  for s in self.full_steps)
                r0 = pick.choose(np.float32(r[0, first]), np.float32(r[0, second]))
                r1 = pick.choose(np.float32(r[1, first]), np.float32(r[1, second]))
                cols = z_cols * slope + (z * axc + bxc) * r0 + (z * ayc + byc) * r1
                rws = z_rows * slope + (z * axr + bxr) * r0 + (z * ayr + byr) * r1
            frame.append((coordinate, cols, rws))
        for (coordinate, cols, rws), flip in zip(frame, (flip_u, flip_v)):
            if flip.any():  # the frame's signs: the sign bits flipped where ``flip``
                sign = np.left_shift(flip.astype(np.int32), np.int32(31))
                for values in (coordinate, cols, rws):
                    np.bitwise_xor(values.view(np.int32), sign, out=values.view(np.int32))
        (u, uc, ur), (v, vc, vr) = frame
        return u, v, uc, ur, vc, vr


def _at(value, chosen):
    """A scalar as it is; a (rows, w) array (or a broadcast one) at the chosen pixels."""
    return value if np.isscalar(value) else value[chosen]


class _Pick:
    """Chooses, per pixel, ``when`` where a bool mask holds and ``otherwise`` elsewhere (1-D arrays or scalars).

    Without any work where one side is never picked (a block of one kind of surface) or
    both are the same scalar.  Otherwise ``otherwise + mask x (when - otherwise)``,
    arithmetic on the mask as 0/1 (np.where runs ten times slower than a product): exact
    where the mask is 0, within a rounding of ``when`` where it is 1.
    """

    def __init__(self, mask: np.ndarray):
        picked = bool(mask.any())
        self.side = None if picked and not mask.all() else picked  # True/False: one side everywhere
        self.weight = mask.astype(np.float32) if self.side is None else None

    def choose(self, when, otherwise):
        if np.isscalar(when) and np.isscalar(otherwise) and when == otherwise:
            return np.float32(when)
        if self.side is not None:
            return when if self.side else otherwise
        if np.isscalar(when) and np.isscalar(otherwise):
            chosen = np.multiply(self.weight, np.float32(when - otherwise))
        else:
            chosen = np.multiply(self.weight, np.subtract(when, otherwise, dtype=np.float32))
        chosen += otherwise
        return chosen


def _constant_or(values: np.ndarray):
    """A float32 scalar when every value is the same (exactly, in float32), else the 1-D float32 array."""
    values = np.ascontiguousarray(values, dtype=np.float32)
    return np.float32(values[0]) if np.all(values == values[0]) else values


def level_of_detail(scaled_gradient: np.ndarray, spacing: float):
    """(scale, thinning) per pixel from ``spacing`` x a stroke coordinate's screen gradient (units/px).

    Fine strokes are ``1 / scale`` scene units apart (a power of two), chosen so that
    their on-screen ``period`` (px) lies in (spacing / 2, spacing]; every other one
    (odd multiples) is ``thinning`` = q of the way to vanishing, the others widen by
    as much (see :func:`stroke_ink`): ``q = spacing / period - 1``, 0 where the period is ``spacing`` and 1 where it
    reaches spacing / 2, where the coarser level (twice the period, every other
    stroke at full weight) takes over without a jump.  A fading stroke counts as
    (1 - q) / (1 + q) of one, so the strokes' effective spacing, period x (1 + q),
    is exactly ``spacing`` at every depth: a dolly changes the strokes' width and
    weight, never their spacing.

    spacing x gradient = m x 2^e with m in [0.5, 1) (``np.frexp``), read from the
    float32 bits: scale = 2^(1 - e) (biased exponent 254 - (e + 126)), so the
    period is spacing / (2 m), and q = 2 m - 1.  ``scaled_gradient`` is overwritten.  A zero
    gradient draws the finest level (scale 2, m = 0.5), as frexp(0) would.
    """
    mantissa = scaled_gradient
    bits = mantissa.view(np.int32)
    exponent = np.bitwise_and(bits, np.int32(0x7F800000))
    flat = (exponent == 0) if exponent.size and exponent.min() == 0 else None
    np.bitwise_and(bits, np.int32(0x007FFFFF), out=bits)
    np.bitwise_or(bits, np.int32(0x3F000000), out=bits)
    scale = np.subtract(np.int32(0x7F000000), exponent, out=exponent).view(np.float32)
    if flat is not None:
        scale[flat] = 2
        mantissa[flat] = 0.5
    thinning = np.add(mantissa, mantissa, out=mantissa)
    thinning -= np.float32(1)
    return scale, thinning


def _anchored_ink(frame, angle: float, coverage: np.ndarray, spacing: float) -> np.ndarray:
    """Ink of the anchored strokes at ``angle`` in the pixels' frames (``frame`` from :meth:`SurfaceFrame.at`)."""
    u, v, uc, ur, vc, vr = frame
    s, c = np.float32(math.sin(math.radians(angle))), np.float32(math.cos(math.radians(angle)))
    phase = np.multiply(v, c)
    phase -= np.multiply(u, s)
    # the phase's screen gradient (units/px) across columns and rows
    across = np.multiply(vc, c)
    across -= np.multiply(uc, s)
    down = np.multiply(vr, c)
    down -= np.multiply(ur, s)
    gradient = np.multiply(across, across)
    gradient += np.square(down)
    np.sqrt(gradient, out=gradient)
    # the pixel's extent across the strokes is F = (|across| + |down|) / gradient px (1 to sqrt 2),
    # the filter's width: a stroke's ink then does not depend on where it falls between pixel centres
    extent = np.abs(across, out=across)
    extent += np.abs(down, out=down)
    scale, thinning = level_of_detail(np.multiply(gradient, np.float32(spacing), out=gradient), spacing)
    # the strokes' period P = 1 / (gradient x scale) px, so P / F = 1 / (scale (|across| + |down|))
    extent *= scale
    extent += np.float32(1e-30)
    reach = np.divide(np.float32(1), extent, out=extent)
    phase *= scale
    return _strokes(phase, reach, coverage, thinning)


TONE_STEPS = 8192
"""Steps of the tabulated coverages (:func:`coverage_tables`)."""


@functools.lru_cache(maxsize=64)
def coverage_tables(white_threshold: float, cross_level_1: float, cross_level_2: float):
    """:func:`direction_coverages` of the display intensity, tabulated over the linear light.

    Returns (scale, (c1, c2, c3), (white, cross_1, cross_2)): the coverages at
    ``TONE_STEPS`` steps uniform in sqrt(linear light) up to the white threshold
    (dense where the sRGB curve is steep), a pixel of light L reading entry
    ``int(sqrt(L) x scale)``; and the three thresholds as linear light.  A step of
    the table moves the intensity by at most 1.4e-4, so every coverage read is within
    3e-4 of the formula's at the pixel's own intensity (a twelfth of an 8-bit step;
    only the cut of ink fainter than 1/512 to none may move by one step); and it is
    one table read per direction instead of the encode and the formula's dozen passes
    per pixel.
    """
    cross_1 = min(cross_level_1, white_threshold)
    cross_2 = min(cross_level_2, cross_1)
    white, first, second = (np.float32(srgb_decode(np.float32(t))) for t in (white_threshold, cross_1, cross_2))
    root = math.sqrt(float(white))
    steps = (np.arange(TONE_STEPS, dtype=np.float64) + 0.5) * (root / TONE_STEPS)
    darkness = tone_darkness(srgb_encode((steps * steps).astype(np.float32)), white_threshold=white_threshold)
    tables = tuple(np.zeros(TONE_STEPS, np.float32) if c is None else np.asarray(c, np.float32)
                   for c in direction_coverages(darkness, white_threshold=white_threshold,
                                                cross_level_1=cross_level_1, cross_level_2=cross_level_2))
    for table in tables:
        table.flags.writeable = False
    scale = np.float32(TONE_STEPS / root) if root > 0 else np.float32(0)
    return scale, tables, (white, first, second)


def _tabulated_coverages(light: np.ndarray, tables):
    """The coverages of 1-D pixels of linear ``light`` (below the white threshold), each direction on the
    pixels it covers: (c1, c2, c3, second, third) as :func:`coverage_tables` gives them.

    c1 on every pixel; ``second`` (bool, per pixel) those below the first cross level and c2 on
    them; ``third`` (bool, per pixel of ``second``) those below the second and c3 on them.  c2, c3,
    second, third are None when no pixel is that dark.
    """
    scale, (first, second_table, third_table), (white, cross_1, cross_2) = tables
    index = np.clip(light, np.float32(0), white)
    np.sqrt(index, out=index)
    index *= scale
    index = index.astype(np.intp)
    c1 = first.take(index, mode="clip")
    second = np.less(light, cross_1)
    if not second.any():
        return c1, None, None, None, None
    index = index[second]
    c2 = second_table.take(index, mode="clip")
    third = np.less(light[second], cross_2)
    if not third.any():
        return c1, c2, None, second, None
    return c1, c2, third_table.take(index[third], mode="clip"), second, third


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


def draw(work, params: HatchParams, out: np.ndarray) -> None:
    """The hatch style into the (h, w, 4) canvas ``out``: strokes and lines in ink on paper."""
    ink = work.cached(("hatch strokes", params), lambda: strokes(work, params))
    layers = [work.lines(params)]
    if params.contours:
        layers.append(work.ink(pen_ink_pairs(
            work.shading(params).intensity, work.passes.foreground, layers=_PEN.layers,
            white_threshold=params.white_threshold, break_threshold=_PEN.break_threshold,
            curve=_PEN.curve,
        ), params))
    for number, layer in enumerate(layers):  # (the strokes are shared: the first union is a new array)
        ink = np.maximum(ink, layer, out=None if number == 0 else ink)
    _paint(out, ink, params)


PAINT_ROWS_PIXELS = 16384
"""Pixels per block of rows in :func:`_paint`: an RGBA block (256 kB) stays in cache while its channels are written."""


def _paint(out: np.ndarray, ink: np.ndarray, params: HatchParams) -> None:
    """(h, w, 4) ``out`` from the (h, w) ink coverage: ink on paper, or (transparent) ink over alpha.

    Each channel is base + coverage x step: RGB paper + (ink - paper) x coverage and alpha 1,
    or the ink colour and alpha the coverage; channels alike are computed once.  Written a
    block of rows at a time through a small RGBA buffer, then copied whole: writing one
    channel at a time straight into a large picture costs a pass over all of it per channel.
    """
    ink_colour, paper_colour = params.ink_colour, params.paper_colour
    if params.transparent:
        base, step = (*ink_colour, 0.0), (0.0, 0.0, 0.0, 1.0)
    else:
        base, step = (*paper_colour, 1.0), (*(i - p for i, p in zip(ink_colour, paper_colour)), 0.0)
    height, width = ink.shape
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
