"""Compiled hatching (reference: :mod:`toon_core.styles.hatch` and its parts).

One kernel per picture, written as a shader: per pixel, the tone's coverage of each
stroke direction (:func:`toon_core.styles.hatch_tone.coverage_tables`), the surface
frame (:mod:`toon_core.styles.surface_frame`: world position from the depth and the
camera, frame axes from the normal, their screen derivatives from the one-sided
depth steps), each direction's stroke phase, level of detail and anti-aliased ink
(:mod:`toon_core.styles.hatch_strokes`), the directions' union; and a second kernel
paints the union of the strokes and lines as ink on paper into the RGBA canvas.

Every value is float32 and follows the reference's operations in the same order;
where the reference picks by 0/1 weights or flips sign bits, the kernel selects
and negates (within a rounding of the reference), and the level of detail is a
``floor(log2(.))`` instead of the float's exponent bits (the same numbers).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import device, pixel_kernel

F0, F1, HALF = np.float32(0), np.float32(1), np.float32(0.5)
TWO = np.float32(2)
SMALLEST_NORMAL = np.float32(2.0 ** -126)
"""Gradients below this (0 and the subnormals) draw the finest level, as the reference does."""
LARGEST = np.float32(np.finfo(np.float32).max)
TINY = np.float32(1e-30)


# ------------------------------------------------------------------------------- the tone

@device
def coverage_index(light, white, scale, steps):
    """Entry of the coverage tables for linear ``light``: ``int(sqrt(clip(light, 0, white)) x scale)``, clipped."""
    level = min(max(light, F0), white)
    index = int(np.float32(math.sqrt(level)) * scale)
    return min(max(index, 0), steps - 1)


# ------------------------------------------------------------------------------- the strokes

@device
def level_of_detail_value(scaled_gradient, start):
    """(scale, thinning) of one pixel from g = ``spacing x gradient`` of its plane coordinate (units/px).

    The scale is the power of two with g x scale in [1, 2): the fine strokes are 1 / scale
    units apart, their on-screen period spacing / (g x scale) px in (spacing / 2, spacing];
    thinning = g x scale - 1, 0 at a period of ``spacing`` and 1 at half of it.  Found by
    halving or doubling from ``start`` (a power of two: the neighbour's scale, which is
    usually the same; the result does not depend on it).  A zero, subnormal or non-finite
    g draws the finest level, scale 2 and thinning 0."""
    g = scaled_gradient
    if not (g >= SMALLEST_NORMAL and g <= LARGEST):
        return TWO, F0
    scale = start
    while g * scale >= TWO:
        scale *= HALF
    while g * scale < F1:
        scale *= TWO
    return scale, g * scale - F1


@device
def stroke_ink_value(phase, reach, coverage, thinning):
    """Ink of one pixel from the strokes at the whole values of ``phase`` (periods).

    ``reach`` = the on-screen period over the pixel's extent across the strokes; ``thinning``
    q: an odd stroke is (1 - q) x coverage periods wide, an even one (1 + q) x coverage.  The
    pixel (a box) overlaps its nearest stroke by ``clip((width / 2 - d) reach + 1/2, 0, 1)``,
    at most ``width x reach``."""
    nearest = np.rint(phase)
    distance = abs(phase - nearest)
    half = nearest * HALF
    odd = half != np.floor(half)
    width = (F1 - thinning if odd else F1 + thinning) * coverage
    ink = (width * HALF - distance) * reach + HALF
    ink = min(max(ink, F0), F1)
    return min(ink, width * reach)


@device
def anchored_ink_value(u, v, u_cols, u_rows, v_cols, v_rows, sine, cosine, coverage, spacing, start):
    """(ink, scale) of the anchored strokes ``-sin u + cos v = k x period`` of one direction at one
    pixel; ``start`` is where the level of detail's search starts (:func:`level_of_detail_value`)."""
    phase = v * cosine - u * sine
    across = v_cols * cosine - u_cols * sine  # the phase's screen gradient (units/px)
    down = v_rows * cosine - u_rows * sine
    gradient = np.float32(math.sqrt(across * across + down * down))
    scale, thinning = level_of_detail_value(gradient * spacing, start)
    # period P = 1 / (gradient x scale) px over the pixel's extent (|across| + |down|) / gradient px
    reach = F1 / ((abs(across) + abs(down)) * scale + TINY)
    return stroke_ink_value(phase * scale, reach, coverage, thinning), scale


# ------------------------------------------------------------------------------- the surface frame

@device
def smaller_step(forward, backward):
    """Of the two one-sided steps, the one smaller in size: the lower when they sum to >= 0, else the higher
    (on a tie of sizes with opposite signs, the negative one)."""
    return min(forward, backward) if forward + backward >= F0 else max(forward, backward)


@device
def depth_steps(z, row, col):
    """(z, z_cols, z_rows): the foreground depth ``z`` (0 elsewhere) at a pixel and its one-sided steps along
    columns and rows (the smaller of the two sides; one-sided at the borders, 0 on a 1-pixel side)."""
    height, width = z.shape
    here = z[row, col]
    if col > 0 and col + 1 < width:
        z_cols = smaller_step(z[row, col + 1] - here, here - z[row, col - 1])
    elif col + 1 < width:
        z_cols = z[row, col + 1] - here
    elif col > 0:
        z_cols = here - z[row, col - 1]
    else:
        z_cols = F0
    if row > 0 and row + 1 < height:
        z_rows = smaller_step(z[row + 1, col] - here, here - z[row - 1, col])
    elif row + 1 < height:
        z_rows = z[row + 1, col] - here
    elif row > 0:
        z_rows = here - z[row - 1, col]
    else:
        z_rows = F0
    return here, z_cols, z_rows


@device
def frame_value(row, col, z, normal, slope_cols, offset_cols, row_parts, camera, to_world):
    """(u, v, u_cols, u_rows, v_cols, v_rows) of one pixel (see ``SurfaceFrame.at``).

    The world position is ``z A + B``: per world axis j, A_j = slope_cols[j, col] + row_parts[j]
    and B_j = offset_cols[j, col] + row_parts[3 + j] (the row's parts, :func:`row_parts_of`).
    u is world Y where the normal is mostly along X, else X; v is Y where it is mostly along Z,
    else Z; their signs make the frame right-handed about the outward normal.  The screen
    derivatives: d/dcolumn = z_cols A + (z sax + sbx) R0, d/drow = z_rows A + (z say + sby) R1,
    ``camera`` = (sax, sbx, say, sby, R0 (3), R1 (3)); ``to_world`` = (1 for camera-space
    normals else 0, then the 3 x 3 rotation of the normals into the world, row-major).
    """
    z, z_cols, z_rows = depth_steps(z, row, col)
    nx, ny, nz = normal[row, col, 0], normal[row, col, 1], normal[row, col, 2]
    if to_world[0] != 0:  # camera-space normals into the world
        nx, ny, nz = (nx * to_world[1] + ny * to_world[4] + nz * to_world[7],
                      nx * to_world[2] + ny * to_world[5] + nz * to_world[8],
                      nx * to_world[3] + ny * to_world[6] + nz * to_world[9])
    along_z = abs(nz) > max(abs(nx), abs(ny))
    along_x = abs(nx) > abs(ny) and not along_z
    if along_x:
        flip_u = nx < 0
    elif along_z:
        flip_u = False
    else:
        flip_u = ny > 0
    flip_v = along_z and nz < 0
    across = z * camera[0] + camera[1]
    down = z * camera[2] + camera[3]
    # u along world Y where the normal is mostly along X, else X; v along Y where mostly along Z, else Z
    if along_x:
        u, u_cols, u_rows = axis_coordinate(flip_u, z, z_cols, z_rows, across, down, slope_cols[1, col] + row_parts[1],
                                            offset_cols[1, col] + row_parts[4], camera[5], camera[8])
    else:
        u, u_cols, u_rows = axis_coordinate(flip_u, z, z_cols, z_rows, across, down, slope_cols[0, col] + row_parts[0],
                                            offset_cols[0, col] + row_parts[3], camera[4], camera[7])
    if along_z:
        v, v_cols, v_rows = axis_coordinate(flip_v, z, z_cols, z_rows, across, down, slope_cols[1, col] + row_parts[1],
                                            offset_cols[1, col] + row_parts[4], camera[5], camera[8])
    else:
        v, v_cols, v_rows = axis_coordinate(flip_v, z, z_cols, z_rows, across, down, slope_cols[2, col] + row_parts[2],
                                            offset_cols[2, col] + row_parts[5], camera[6], camera[9])
    return u, v, u_cols, u_rows, v_cols, v_rows


@device
def axis_coordinate(flip, z, z_cols, z_rows, across, down, slope, offset, r0, r1):
    """(coordinate, d/dcolumn, d/drow) of the world position along a world axis whose ray slope and offset
    are ``slope`` and ``offset`` and whose camera rotation components are ``r0``, ``r1`` (negated where ``flip``)."""
    coordinate = z * slope + offset
    cols = z_cols * slope + across * r0
    rows = z_rows * slope + down * r1
    if flip:
        return -coordinate, -cols, -rows
    return coordinate, cols, rows


@device
def row_parts_of(slope_rows, offset_rows, row):
    """The per-row parts of the world position's slope (3) and offset (3) at ``row``."""
    return (slope_rows[0, row], slope_rows[1, row], slope_rows[2, row],
            offset_rows[0, row], offset_rows[1, row], offset_rows[2, row])


# ------------------------------------------------------------------------------- the kernels

@pixel_kernel
def _foreground_depth(depth, foreground, z):
    """(h, w) ``z``: the planar depth where the foreground is, 0 elsewhere (also where the depth is inf or NaN)."""
    for row in numba.prange(depth.shape[0]):
        for col in range(depth.shape[1]):
            z[row, col] = depth[row, col] if foreground[row, col] else F0


@pixel_kernel
def _anchored_hatch(light, drawable, tables, thresholds, tone_scale, sines, cosines, spacing,
                    z, normal, slope_cols, slope_rows, offset_cols, offset_rows, camera, to_world, ink):
    """Ink (h, w) of strokes anchored to the surfaces: per pixel the tone's coverages, the frame,
    each direction's strokes (direction 2 below the first cross level, 3 below the second)."""
    height, width = light.shape
    white, cross_1, cross_2 = thresholds[0], thresholds[1], thresholds[2]
    sine_1, sine_2, sine_3, cosine_1, cosine_2, cosine_3 = sines[0], sines[1], sines[2], cosines[0], cosines[1], cosines[2]
    for row in numba.prange(height):
        level_1 = level_2 = level_3 = F1  # each direction's last scale along the row: where the next search starts
        row_parts = row_parts_of(slope_rows, offset_rows, row)
        for col in range(width):
            tone = light[row, col]
            if not (drawable[row, col] and tone < white):
                ink[row, col] = F0
                continue
            entry = coverage_index(tone, white, tone_scale, tables.shape[1])
            u, v, u_cols, u_rows, v_cols, v_rows = frame_value(row, col, z, normal, slope_cols, offset_cols,
                                                               row_parts, camera, to_world)
            stroke, level_1 = anchored_ink_value(u, v, u_cols, u_rows, v_cols, v_rows, sine_1, cosine_1,
                                                 tables[0, entry], spacing, level_1)
            paper = F1 - stroke
            if tone < cross_1:
                stroke, level_2 = anchored_ink_value(u, v, u_cols, u_rows, v_cols, v_rows, sine_2, cosine_2,
                                                     tables[1, entry], spacing, level_2)
                paper *= F1 - stroke
                if tone < cross_2:
                    stroke, level_3 = anchored_ink_value(u, v, u_cols, u_rows, v_cols, v_rows, sine_3, cosine_3,
                                                         tables[2, entry], spacing, level_3)
                    paper *= F1 - stroke
            ink[row, col] = F1 - paper


@pixel_kernel
def _screen_hatch(light, drawable, tables, thresholds, tone_scale, phase_cols, phase_rows, reaches, ink):
    """Ink (h, w) of screen-space strokes: a direction's phase is its per-column plus its per-row part."""
    height, width = light.shape
    white, cross_1, cross_2 = thresholds[0], thresholds[1], thresholds[2]
    for row in numba.prange(height):
        for col in range(width):
            tone = light[row, col]
            if not (drawable[row, col] and tone < white):
                ink[row, col] = F0
                continue
            entry = coverage_index(tone, white, tone_scale, tables.shape[1])
            directions = 1 if not tone < cross_1 else (2 if not tone < cross_2 else 3)
            paper = F1
            for number in range(directions):
                phase = phase_cols[number, col] + phase_rows[number, row]
                paper *= F1 - stroke_ink_value(phase, reaches[number], tables[number, entry], F0)
            ink[row, col] = F1 - paper


@pixel_kernel
def _paint(strokes, lines, contours, base, step, out):
    """RGBA (h, w, 4) ``out`` = base + coverage x step per channel, the coverage the union of the layers."""
    height, width = strokes.shape
    for row in numba.prange(height):
        for col in range(width):
            coverage = max(max(strokes[row, col], lines[row, col]), contours[row, col])
            for channel in range(4):
                out[row, col, channel] = coverage * step[channel] + base[channel]


@pixel_kernel
def _frame(z, normal, slope_cols, slope_rows, offset_cols, offset_rows, camera, to_world, frame):
    """(6, h, w) ``frame``: :func:`frame_value` at every pixel (for tests)."""
    height, width = z.shape
    for row in numba.prange(height):
        row_parts = row_parts_of(slope_rows, offset_rows, row)
        for col in range(width):
            values = frame_value(row, col, z, normal, slope_cols, offset_cols, row_parts, camera, to_world)
            for number in range(6):
                frame[number, row, col] = values[number]


@pixel_kernel
def _level_of_detail(scaled_gradient, scale, thinning):
    for row in numba.prange(scaled_gradient.shape[0]):
        for col in range(scaled_gradient.shape[1]):
            scale[row, col], thinning[row, col] = level_of_detail_value(scaled_gradient[row, col], F1)


@pixel_kernel
def _stroke_ink(phase, reach, coverage, thinning, ink):
    for row in numba.prange(phase.shape[0]):
        for col in range(phase.shape[1]):
            ink[row, col] = stroke_ink_value(phase[row, col], reach[row, col], coverage[row, col], thinning[row, col])


# ------------------------------------------------------------------------------- the wrappers

def _contiguous(values, dtype=np.float32) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=dtype)


def _typed(values, dtype=np.float32) -> np.ndarray:
    """``values`` as an array of ``dtype``, without a copy when it is one already: views (a crop of the
    frame's passes, rows of a bigger image) are read in place (the kernels index any strides)."""
    return np.asarray(values, dtype=dtype)


def _frame_arrays(surface):
    """The arrays :func:`frame_value` reads, from a separable ``SurfaceFrame``."""
    height, width = surface.shape
    tables = []
    for table, size, part in ((surface.slope, width, 0), (surface.slope, height, 1),
                              (surface.offset, width, 0), (surface.offset, height, 1)):
        values = np.empty((3, size), np.float32)
        for axis in range(3):
            values[axis] = table[axis][part]
        tables.append(values)
    rotation = np.asarray(surface.rotation, np.float32)
    camera = tuple(np.float32(value) for value in (*surface.steps, *rotation[0], *rotation[1]))
    to_world = np.zeros(10, np.float32)
    if surface.normal_to_world is not None:
        to_world[0] = 1
        to_world[1:] = np.asarray(surface.normal_to_world, np.float32).reshape(-1)
    z = np.empty(surface.shape, np.float32)
    _foreground_depth(_typed(surface.depth), _typed(surface.foreground, np.bool_), z)
    return (z, _typed(surface.normal), tables[0], tables[1], tables[2], tables[3], camera,
            tuple(np.float32(value) for value in to_world))


def hatch_ink(intensity, drawable, *, spacing=7.0, angle=45.0, white_threshold=0.8, cross_level_1=0.55,
              cross_level_2=0.3, surface=None, origin=(0, 0)):
    """As :func:`toon_core.styles.hatch.hatch_ink`: (h, w) float32 ink coverage of the hatching.

    ``intensity``: (h, w) display intensity, or a function of a slice of rows giving the linear
    light (called once, for every row).  A skewed camera (not ``surface.separable``) runs the reference.
    """
    from ..colour import srgb_decode
    from ..styles import hatch as reference
    from ..styles.hatch_strokes import direction_angles

    if surface is not None and not surface.separable:
        return reference.hatch_ink.reference(
            intensity, drawable, spacing=spacing, angle=angle, white_threshold=white_threshold,
            cross_level_1=cross_level_1, cross_level_2=cross_level_2, surface=surface, origin=origin)
    height, width = drawable.shape
    ink = np.empty((height, width), np.float32)  # (the kernels write every pixel)
    if height == 0 or width == 0:
        return ink
    light = intensity(slice(0, height)) if callable(intensity) else srgb_decode(np.asarray(intensity, np.float32))
    light, drawable = _typed(light), _typed(drawable, np.bool_)
    tone_scale, tables, thresholds = reference.coverage_tables(
        float(white_threshold), float(cross_level_1), float(cross_level_2))
    tables, thresholds = np.stack(tables), np.array(thresholds, np.float32)
    angles = direction_angles(angle)
    if surface is None:
        phase_cols, phase_rows = np.empty((3, width), np.float32), np.empty((3, height), np.float32)
        reaches = np.empty(3, np.float32)
        for number, stroke_angle in enumerate(angles):
            normal = math.radians(stroke_angle + 90.0)
            cols = (np.arange(width, dtype=np.float64) + origin[1]) * (math.cos(normal) / spacing)
            rows = (np.arange(height, dtype=np.float64) + origin[0]) * (-math.sin(normal) / spacing)
            phase_cols[number], phase_rows[number] = cols - np.floor(cols), rows - np.floor(rows)
            reaches[number] = spacing / (abs(math.cos(normal)) + abs(math.sin(normal)))
        _screen_hatch(light, drawable, tables, thresholds, np.float32(tone_scale), phase_cols, phase_rows,
                      reaches, ink)
        return ink
    sines = np.array([math.sin(math.radians(a)) for a in angles], np.float32)
    cosines = np.array([math.cos(math.radians(a)) for a in angles], np.float32)
    _anchored_hatch(light, drawable, tables, thresholds, np.float32(tone_scale), sines, cosines,
                    np.float32(spacing), *_frame_arrays(surface), ink)
    return ink


def paint(out, layers, params) -> None:
    """As :func:`toon_core.styles.hatch.paint`: the union of the (h, w) ``layers`` as ink on paper into ``out``."""
    from ..styles.hatch import paint_colours

    base, step = (np.array(values, np.float32) for values in paint_colours(params))
    layers = [_contiguous(layer) for layer in layers]
    if len(layers) > 3:
        layers = [layers[0], layers[1], np.maximum.reduce(layers[2:])]
    while len(layers) < 3:
        layers.append(layers[-1])
    if out.size:
        _paint(*layers, base, step, out)


def frame_at(surface):
    """(u, v, u_cols, u_rows, v_cols, v_rows) of a separable ``SurfaceFrame`` at every pixel, (h, w) float32 each."""
    frame = np.empty((6, *surface.shape), np.float32)
    _frame(*_frame_arrays(surface), frame)
    return tuple(frame)


def level_of_detail(scaled_gradient):
    """(scale, thinning) as :func:`toon_core.styles.hatch_strokes.level_of_detail` (the input kept)."""
    values = _contiguous(scaled_gradient)
    rows = values.reshape(1, -1) if values.ndim < 2 else values.reshape(-1, values.shape[-1])
    scale, thinning = np.empty(rows.shape, np.float32), np.empty(rows.shape, np.float32)
    if rows.size:
        _level_of_detail(rows, scale, thinning)
    return scale.reshape(values.shape), thinning.reshape(values.shape)


def stroke_ink(phase, period, coverage, *, odd_weight=None):
    """As :func:`toon_core.styles.hatch_strokes.stroke_ink`."""
    shape = np.shape(coverage)
    flat = lambda values: np.ascontiguousarray(np.broadcast_to(np.asarray(values, np.float32), shape)).reshape(1, -1)
    thinning = flat(0 if odd_weight is None else np.subtract(np.float32(1), np.asarray(odd_weight, np.float32)))
    ink = np.empty((1, int(np.prod(shape))), np.float32)
    if ink.size:
        _stroke_ink(flat(phase), flat(period), flat(coverage), thinning, ink)
    return ink.reshape(shape)
