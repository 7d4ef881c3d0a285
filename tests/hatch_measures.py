"""Measures of hatching on pictures, shared by the pure and the Blender tests of the hatch style."""

from __future__ import annotations

import numpy as np


def stroke_directions(ink: np.ndarray, *, share: float = 0.2, apart: float = 20.0) -> list[float]:
    """Stroke directions in a patch of ink coverage: orientations (degrees, mod 180, screen y up).

    The FFT's energy between 1/20 and 1/2.2 cycles per pixel, binned by the
    orientation of the strokes (perpendicular to the frequency vector) in 5 degree
    bins; each run of bins holding at least ``share`` of the strongest bin is one
    direction, and directions less than ``apart`` degrees apart count once (one
    family of slightly converging strokes can split its peak).
    """
    patch = ink - ink.mean()
    window = np.outer(np.hanning(patch.shape[0]), np.hanning(patch.shape[1]))
    spectrum = np.abs(np.fft.fftshift(np.fft.fft2(patch * window))) ** 2
    fy, fx = np.meshgrid(np.fft.fftshift(np.fft.fftfreq(patch.shape[0])),
                         np.fft.fftshift(np.fft.fftfreq(patch.shape[1])), indexing="ij")
    radius = np.hypot(fx, fy)
    band = (radius > 0.05) & (radius < 0.45)
    stroke_angle = (np.degrees(np.arctan2(fy, -fx)) + 90.0) % 180.0
    histogram, _ = np.histogram(stroke_angle[band], bins=36, range=(0, 180), weights=spectrum[band])
    strong = histogram >= share * histogram.max()
    starts = strong & ~np.roll(strong, 1)
    if strong.all():
        return [float(a) for a in np.arange(36) * 5 + 2.5]
    found = []
    for start in np.flatnonzero(starts):
        run = [start]
        while strong[(run[-1] + 1) % 36]:
            run.append((run[-1] + 1) % 36)
        found.append(float(np.average(np.array(run) * 5 + 2.5, weights=histogram[run])))
    return _merged(sorted(found), apart)


def _merged(angles: list[float], apart: float) -> list[float]:
    """Angles (mod 180) closer than ``apart`` degrees to a neighbour count once (their mean)."""
    groups: list[list[float]] = []
    for angle in angles:
        if groups and angle - groups[-1][-1] < apart:
            groups[-1].append(angle)
        else:
            groups.append([angle])
    if len(groups) > 1 and groups[0][0] + 180 - groups[-1][-1] < apart:  # across 0 / 180
        groups[0] = [a - 180 for a in groups.pop()] + groups[0]
    return [float(np.mean(g)) % 180 for g in groups]


def strongest_frequency(ink: np.ndarray) -> tuple[float, float]:
    """(fx, fy) in cycles per pixel (x right, y down) of the strongest spatial frequency of ``ink``."""
    patch = ink - ink.mean()
    window = np.outer(np.hanning(patch.shape[0]), np.hanning(patch.shape[1]))
    size = 512  # zero padding: finer frequency steps
    spectrum = np.abs(np.fft.fft2(patch * window, s=(size, size))) ** 2
    fy, fx = np.meshgrid(np.fft.fftfreq(size), np.fft.fftfreq(size), indexing="ij")
    spectrum[np.hypot(fx, fy) < 0.04] = 0
    peak = np.unravel_index(np.argmax(spectrum), spectrum.shape)
    return float(fx[peak]), float(fy[peak])


def dominant_period(ink: np.ndarray) -> float:
    """1 / the strongest spatial frequency (px): jumps by 2 where every other stroke is faint enough."""
    return 1.0 / float(np.hypot(*strongest_frequency(ink)))


def stroke_spacing(ink: np.ndarray) -> float:
    """On-screen distance between strokes (px), a fading stroke counting by its strength.

    The patch is cut into stripes along the strokes, half the strongest wave's
    period wide and centred on its crests (so each stroke of that wave, and each
    stroke halfway between two of them, has a stripe of its own); a stripe's
    strength is its mean ink relative to that of the full strokes (every fourth
    stripe holds the same kind of stroke: the strongest kind's mean).  The spacing is
    the stripes' total width over the sum of their strengths: a regular lattice
    gives its period, and one whose every other stroke is (1 - q) / (1 + q) as
    wide as the others gives period x (1 + q), continuously from the full lattice
    (q = 0) to every other stroke gone (q = 1, twice the period), where the
    dominant period (:func:`dominant_period`) jumps.  Stripes cut by the patch's
    border to less than half the longest are left out.
    """
    fx, fy = strongest_frequency(ink)
    frequency = float(np.hypot(fx, fy))
    rows, cols = np.mgrid[:ink.shape[0], :ink.shape[1]]
    half_periods = 2.0 * (cols * fx + rows * fy)
    centre = np.angle(np.sum(ink * np.exp(2j * np.pi * half_periods))) / (2 * np.pi)
    stripe = np.floor(half_periods - centre + 0.5).astype(np.int64)
    stripe -= stripe.min()
    mass = np.bincount(stripe.ravel(), weights=ink.ravel().astype(np.float64))
    count = np.bincount(stripe.ravel())
    kept = count >= 0.5 * count.max()
    strength = mass[kept] / count[kept]
    # every fourth stripe holds the same kind of stroke (full, faded or none): the full
    # strokes' strength is the strongest kind's mean
    kind = np.flatnonzero(kept) % 4
    strength /= max(strength[kind == k].mean() for k in range(4) if (kind == k).any())
    return float(0.5 / frequency * kept.sum() / strength.sum())


def off_lattice_share(ink: np.ndarray, *, threshold: float = 0.5, tolerance: float = 0.3) -> float:
    """Share of ink pixels (coverage > threshold) farther than ``tolerance`` periods from the stroke lattice.

    The lattice is the strongest frequency's wave: its phase at each pixel; the
    strokes' phase is the ink-weighted circular mean (per quarter of the patch); with strokes halfway between
    its crests too (fading ones, :func:`toon_core.styles.hatch.level_of_detail`)
    the lattice is twice as fine.  A regular pattern scores
    near 0; stray curves and blobs between the strokes raise it.
    """
    fx, fy = _best_lattice(ink, *strongest_frequency(ink))
    rows, cols = np.mgrid[:ink.shape[0], :ink.shape[1]]
    phase = (cols * fx + rows * fy) % 1.0
    wave = np.exp(2j * np.pi * phase)
    # the strokes' phase in each quarter of the patch (their ink-weighted circular mean):
    # strokes that converge slightly (a floor in perspective) drift from one lattice
    centre = np.zeros(ink.shape)
    half_rows, half_cols = (ink.shape[0] + 1) // 2, (ink.shape[1] + 1) // 2
    for block in [(slice(r, r + half_rows), slice(c, c + half_cols))
                  for r in (0, half_rows) for c in (0, half_cols)]:
        centre[block] = np.angle(np.sum(ink[block] * wave[block])) / (2 * np.pi) % 1.0
    distance = np.abs((phase - centre + 0.5) % 1.0 - 0.5)
    if ink[distance > 0.35].sum() > 0.1 * ink[distance < 0.15].sum():
        # strokes halfway too (every other one fading, so the wave of the full ones is the
        # strongest): the lattice is twice as fine, and so is the tolerance in periods
        distance = np.minimum(distance, 0.5 - distance)
        tolerance = tolerance / 2
    inked = ink > threshold
    return float((inked & (distance > tolerance)).sum() / max(inked.sum(), 1))


def _best_lattice(ink: np.ndarray, fx: float, fy: float, *, reach: float = 0.03, steps: int = 25):
    """The frequency near (fx, fy) whose wave the ink follows best: max |sum ink exp(2 pi i f . x)|.

    The windowed spectrum's peak (:func:`strongest_frequency`) is off by up to its
    window's resolution on a small patch; unwindowed, a regular lattice's coherence
    peaks sharply at its own frequency.
    """
    rows, cols = np.mgrid[:ink.shape[0], :ink.shape[1]]
    offsets = np.linspace(-reach, reach, steps)
    best, found = -1.0, (fx, fy)
    for dx in offsets:
        for dy in offsets:
            coherence = abs(np.sum(ink * np.exp(2j * np.pi * (cols * (fx + dx) + rows * (fy + dy)))))
            if coherence > best:
                best, found = coherence, (fx + dx, fy + dy)
    return found
