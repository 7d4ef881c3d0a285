"""Keeping the weak parts of lines that connect to strong ones (the continuation step of Canny's hysteresis)."""

from __future__ import annotations

import numpy as np

from ..backends import compiled_as


@compiled_as("hysteresis.connected_to_seeds")
def connected_to_seeds(seeds: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """(H, W) bool: the ``allowed`` pixels 8-connected, through ``allowed`` pixels, to a seed.

    Parameters
    ----------
    seeds : (H, W) bool; seeds outside ``allowed`` are ignored.
    allowed : (H, W) bool, where the connection may go.

    Exact, however long the connection: the connected components of the allowed
    pixels are labelled (union-find in NumPy: every link between two components
    hooks the larger root to the smaller, then pointer jumping, until no link
    joins two components), and every component holding a seed is kept.  Works on the allowed pixels only (a
    sparse graph), so its cost follows the number of line pixels, not the image size.
    """
    height, width = allowed.shape
    nodes = np.flatnonzero(allowed)
    kept = np.zeros(allowed.shape, bool)
    if nodes.size == 0:
        return kept
    if seeds.reshape(-1)[nodes].all():  # nothing to continue: every allowed pixel is a seed
        kept.reshape(-1)[nodes] = True
        return kept
    rows, cols = np.divmod(nodes, width)
    heads, tails = [], []
    for dy, dx in ((0, 1), (1, -1), (1, 0), (1, 1)):  # each link once
        ok = np.flatnonzero((rows + dy < height) & (cols + dx >= 0) & (cols + dx < width))
        target = nodes[ok] + dy * width + dx
        position = np.searchsorted(nodes, target)
        position[position == nodes.size] = 0
        linked = nodes[position] == target
        heads.append(ok[linked])
        tails.append(position[linked])
    head, tail = np.concatenate(heads), np.concatenate(tails)
    labels = np.arange(nodes.size)  # every label is a node of the same component, never above its own index
    while True:
        low, high = labels[head], labels[tail]
        apart = low != high
        if not apart.any():
            break
        low, high = low[apart], high[apart]
        np.minimum.at(labels, np.maximum(low, high), np.minimum(low, high))  # hook roots to smaller roots
        while True:  # pointer jumping until every node points at its root
            jumped = labels[labels]
            if np.array_equal(jumped, labels):
                break
            labels = jumped
    seeded = np.zeros(nodes.size, bool)
    seeded[labels[seeds.reshape(-1)[nodes]]] = True
    kept.reshape(-1)[nodes[seeded[labels]]] = True
    return kept
