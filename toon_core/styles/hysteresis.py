"""Growing seeds through connected pixels (the continuation step of Canny's hysteresis)."""

from __future__ import annotations

import numpy as np


def grow_within(seeds: np.ndarray, allowed: np.ndarray, *, reach: int) -> np.ndarray:
    """(H, W) bool: the ``allowed`` pixels joined to a seed by a path of at most ``reach`` steps.

    Parameters
    ----------
    seeds : (H, W) bool; seeds outside ``allowed`` are ignored.
    allowed : (H, W) bool, where the path may go.
    reach : longest path in steps between 8-neighbours (bounded, so a pixel's
        answer depends only on the pixels within ``reach`` of it).

    Works on the allowed pixels only (a sparse graph of 8-neighbour links), so
    its cost follows the number of line pixels, not the image size.
    """
    height, width = allowed.shape
    nodes = np.flatnonzero(allowed)
    reached = np.zeros(allowed.shape, bool)
    if nodes.size == 0:
        return reached
    rows, cols = np.divmod(nodes, width)
    heads, tails = [], []
    for dy, dx in ((0, 1), (1, -1), (1, 0), (1, 1)):  # each link once
        ok = (rows + dy < height) & (cols + dx >= 0) & (cols + dx < width)
        target = nodes[ok] + dy * width + dx
        position = np.searchsorted(nodes, target)
        position[position == nodes.size] = 0
        linked = nodes[position] == target
        heads.append(np.flatnonzero(ok)[linked])
        tails.append(position[linked])
    head, tail = np.concatenate(heads), np.concatenate(tails)
    state = seeds.reshape(-1)[nodes].copy()
    for _ in range(reach):
        grown = state.copy()
        grown[tail[state[head]]] = True
        grown[head[state[tail]]] = True
        if np.array_equal(grown, state):
            break
        state = grown
    reached.reshape(-1)[nodes[state]] = True
    return reached
