"""Compiled hysteresis (reference: :mod:`toon_core.styles.hysteresis`)."""

from __future__ import annotations

import numpy as np

from . import device, serial_kernel


@device
def flood_from(seed_row, seed_col, allowed, reached, stack):
    """Mark ``reached`` every ``allowed`` pixel 8-connected through allowed pixels to the seed
    (seed_row, seed_col) (itself included when allowed); a stack-based flood fill.

    allowed, reached : (H, W) bool; stack : (H * W,) int64 scratch (a pixel is pushed once, when
    first reached, so it never overflows)."""
    height, width = allowed.shape
    if not allowed[seed_row, seed_col] or reached[seed_row, seed_col]:
        return
    reached[seed_row, seed_col] = True
    stack[0] = seed_row * width + seed_col
    top = 1
    while top > 0:
        top -= 1
        row = stack[top] // width
        col = stack[top] - row * width
        for dy in range(-1, 2):
            for dx in range(-1, 2):
                other_row, other_col = row + dy, col + dx
                if other_row < 0 or other_row >= height or other_col < 0 or other_col >= width:
                    continue
                if allowed[other_row, other_col] and not reached[other_row, other_col]:
                    reached[other_row, other_col] = True
                    stack[top] = other_row * width + other_col
                    top += 1


@serial_kernel
def _fill_from_seeds(seeds, allowed, reached, stack):
    """:func:`flood_from` every seed: (H, W) bool ``seeds``, ``allowed``; ``reached`` starts all False."""
    height, width = allowed.shape
    for row in range(height):
        for col in range(width):
            if seeds[row, col]:
                flood_from(row, col, allowed, reached, stack)


def connected_to_seeds(seeds: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """As :func:`toon_core.styles.hysteresis.connected_to_seeds`: (H, W) bool, the ``allowed``
    pixels 8-connected, through ``allowed`` pixels, to a seed (seeds outside ``allowed`` ignored)."""
    seeds = np.ascontiguousarray(seeds, dtype=bool)
    allowed = np.ascontiguousarray(allowed, dtype=bool)
    reached = np.zeros(allowed.shape, bool)
    _fill_from_seeds(seeds, allowed, reached, np.empty(max(allowed.size, 1), np.int64))
    return reached
