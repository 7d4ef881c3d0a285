"""Outer lines (depth discontinuities, silhouettes) and inner lines (normal creases).

Both return an (H, W) bool mask of one-pixel lines, drawn on the nearer pixel
of each 4-neighbour pair that crosses an edge.
"""

from __future__ import annotations

import numpy as np

from . import neighbours as nb


def outer_lines(
    depth: np.ndarray,
    foreground: np.ndarray,
    *,
    threshold: float = 0.02,
    mode: str = "relative",
) -> np.ndarray:
    """Lines where depth jumps between 4-neighbours, and at every foreground/background boundary.

    Parameters
    ----------
    depth : (H, W) float32, planar camera depth in scene units.
    foreground : (H, W) bool.
    threshold : smallest jump that draws a line; in ``relative`` mode a fraction of
        the depth (so scaling the scene changes nothing), in ``absolute`` mode scene units.
    mode : "relative" or "absolute".

    A jump counts only when it cannot be explained by continuing the surface on
    either side of the pair (linear extrapolation, in inverse depth for relative
    mode, where any plane is exactly linear): a floor seen at a grazing angle
    draws nothing across itself, however steep its depth gradient.
    """
    if mode == "relative":
        values = np.divide(np.float32(1), depth, out=np.zeros_like(depth), where=foreground)
    else:
        values = np.where(foreground, depth, np.float32(0))
    scaled = values * np.float32(threshold) if mode == "relative" else None
    pairs = {}
    for axis in nb.AXES:
        fg_a, fg_b = nb.first(foreground, axis), nb.second(foreground, axis)
        both = fg_a & fg_b
        step = nb.second(values, axis) - nb.first(values, axis)
        unexplained = _unexplained_step(step, both, axis)
        if mode == "relative":  # threshold x the smaller inverse depth of the pair
            limit = np.minimum(nb.first(scaled, axis), nb.second(scaled, axis))
        else:
            limit = np.float32(threshold)
        edge = np.greater(unexplained, limit, out=np.zeros_like(both), where=both)
        near_a, near_b = nb.mark_nearer(edge, depth, axis)
        near_a |= fg_a & ~fg_b
        near_b |= fg_b & ~fg_a
        pairs[axis] = (near_a, near_b)
    return nb.mark_pairs(depth.shape, pairs)


def _unexplained_step(step: np.ndarray, valid: np.ndarray, axis: int) -> np.ndarray:
    """The part of each step that continuing the surface cannot explain.

    The smallest of: the step itself, and its difference from the step before and
    the step after it (where those pairs are valid).  Zero on any plane.
    """
    unexplained = np.abs(step)
    if step.shape[axis] > 1:
        deviation = np.abs(nb.second(step, axis) - nb.first(step, axis))
        pair_ok = nb.first(valid, axis) & nb.second(valid, axis)
        np.copyto(deviation, np.float32(np.inf), where=~pair_ok)
        np.minimum(nb.second(unexplained, axis), deviation, out=nb.second(unexplained, axis))
        np.minimum(nb.first(unexplained, axis), deviation, out=nb.first(unexplained, axis))
    return unexplained


def inner_lines(
    normal: np.ndarray,
    foreground: np.ndarray,
    *,
    depth: np.ndarray | None = None,
    threshold: float = 0.8,
) -> np.ndarray:
    """Lines where neighbouring unit normals turn: their dot product falls below ``threshold``.

    Parameters
    ----------
    normal : (H, W, 3) float32 unit normals (any space).
    foreground : (H, W) bool; only pairs of foreground pixels count.
    depth : (H, W), optional: the line goes on the nearer pixel (else the first).
    threshold : cosine in [-1, 1]; 0.8 is about 37 degrees.
    """
    pairs = {}
    for axis in nb.AXES:
        both = nb.first(foreground, axis) & nb.second(foreground, axis)
        a, b = nb.first(normal, axis), nb.second(normal, axis)
        dot = a[..., 0] * b[..., 0]
        dot += a[..., 1] * b[..., 1]
        dot += a[..., 2] * b[..., 2]
        edge = np.less(dot, np.float32(threshold), out=np.zeros_like(both), where=both)
        pairs[axis] = nb.mark_nearer(edge, depth, axis)
    return nb.mark_pairs(foreground.shape, pairs)
