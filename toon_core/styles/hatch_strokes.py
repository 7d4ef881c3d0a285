"""Hatch's strokes: their phase, level of detail and anti-aliased ink.

Each stroke's width is its coverage times the local stroke period, drawn with a
box filter across the stroke as wide as the pixel is that way (1 to sqrt 2 px),
so a flat patch's mean ink is the target whatever the angle or spacing, and each
stroke's ink does not depend on where it falls between pixel centres (no flicker
as strokes move).

Anchored strokes (:mod:`toon_core.styles.surface_frame` gives each pixel's frame)
keep their on-screen spacing at ``spacing`` px at every depth by choosing the
world period per pixel among powers of two (levels) from the plane coordinate's
screen gradient, so that the lines are between spacing / 2 and spacing apart on
screen; every other line (those not in the next, coarser level) fades
continuously over the whole octave while the others widen to keep the coverage:
a line faded by q counts as (1 - q) / (1 + q) of one and the effective spacing
stays ``spacing`` exactly (:func:`level_of_detail`; the "infinite zoom" of Benard
et al., Dynamic Solid Textures, 2010).

Screen-space strokes (``anchor="screen"`` or no camera): the stroke coordinate is
the pixel position itself, ``spacing`` px apart (:func:`screen_phase`).

NumPy reference: per pixel, float32 arithmetic on 1-D arrays of the pixels that
get ink; the level of detail is read from the bits of the gradient, a stroke's
parity sets a sign bit (the compiled kernel, :mod:`toon_core.kernels.hatch`, does
the same in plain arithmetic).
"""

from __future__ import annotations

import math

import numpy as np

from ..backends import compiled_as


def direction_angles(angle: float) -> tuple[float, float, float]:
    """Stroke angles in degrees (counter-clockwise from screen right): base, +90, +45."""
    return (angle, angle + 90.0, angle + 45.0)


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
    nearest = np.rint(phase)
    if thinning is not None:
        odd = np.fmod(nearest, np.float32(2)) != 0  # the nearest stroke is an odd one: it thins
        width = np.where(odd, -thinning, thinning)
    distance = np.subtract(phase, nearest, out=phase)
    np.abs(distance, out=distance)
    if thinning is not None:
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


@compiled_as("hatch.stroke_ink")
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

    spacing x gradient = m x 2^e with m in [0.5, 1) (``np.frexp``): scale = 2^(1 - e), so
    the period is spacing / (2 m), and q = 2 m - 1.  A zero (or subnormal) gradient draws
    the finest level (scale 2, m = 0.5).
    """
    flat = np.abs(scaled_gradient) < np.finfo(np.float32).tiny
    mantissa, exponent = np.frexp(np.where(flat, np.float32(0.5), scaled_gradient))  # flat: m 0.5, e 0
    mantissa = np.abs(mantissa).astype(np.float32, copy=False)
    scale = np.ldexp(np.float32(1), 1 - exponent).astype(np.float32, copy=False)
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
