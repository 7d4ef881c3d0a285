"""Pairs of 4-neighbours, and line widths: the building blocks the line effects share.

A "pair image" along axis 1 has shape (H, W - 1): entry [y, x] is the pair of
pixels (y, x) and (y, x + 1).  Along axis 0 it has shape (H - 1, W).  Pairs never
wrap around the image border.
"""

from __future__ import annotations

import numpy as np

AXES = (0, 1)


def first(a: np.ndarray, axis: int) -> np.ndarray:
    """The first pixel of every pair along ``axis`` (a view)."""
    return a[:-1] if axis == 0 else a[:, :-1]


def second(a: np.ndarray, axis: int) -> np.ndarray:
    """The second pixel of every pair along ``axis`` (a view)."""
    return a[1:] if axis == 0 else a[:, 1:]


def mark_pairs(shape: tuple[int, int], pairs: dict[int, tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """(H, W) bool: pixels marked by pairs.

    ``pairs[axis] = (mark_first, mark_second)``, two pair images saying which
    member of each pair to mark.
    """
    out = np.zeros(shape, dtype=bool)
    for axis, (mark_a, mark_b) in pairs.items():
        first(out, axis)[...] |= mark_a
        second(out, axis)[...] |= mark_b
    return out


def mark_nearer(edge: np.ndarray, depth: np.ndarray | None, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Split a pair image of edges onto the nearer pixel of each pair (the first on ties)."""
    if depth is None:
        return edge, np.zeros_like(edge)
    first_is_nearer = first(depth, axis) <= second(depth, axis)
    return edge & first_is_nearer, edge & ~first_is_nearer


def disk_offsets(width: int) -> list[tuple[int, int]]:
    """Offsets of a disk ``width`` pixels across (a single pixel for width 1)."""
    low, high = -((width - 1) // 2), width // 2
    centre = (low + high) / 2
    radius = width / 2
    return [
        (dy, dx)
        for dy in range(low, high + 1)
        for dx in range(low, high + 1)
        if (dy - centre) ** 2 + (dx - centre) ** 2 <= radius ** 2 + 1e-9
    ]


def widen(mask: np.ndarray, width: int) -> np.ndarray:
    """Lines of one pixel made ``width`` pixels wide (dilation by a disk, no wrap-around)."""
    if width <= 1:
        return mask
    height, breadth = mask.shape
    out = np.zeros_like(mask)
    for dy, dx in disk_offsets(width):
        ys, yd = (slice(0, height - dy), slice(dy, height)) if dy >= 0 else (slice(-dy, height), slice(0, height + dy))
        xs, xd = (slice(0, breadth - dx), slice(dx, breadth)) if dx >= 0 else (slice(-dx, breadth), slice(0, breadth + dx))
        out[yd, xd] |= mask[ys, xs]
    return out
