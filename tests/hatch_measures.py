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


def stroke_spacing(ink: np.ndarray) -> float:
    """On-screen distance between strokes (px): 1 / the strongest spatial frequency."""
    return 1.0 / float(np.hypot(*strongest_frequency(ink)))


def off_lattice_share(ink: np.ndarray, *, threshold: float = 0.5, tolerance: float = 0.3) -> float:
    """Share of ink pixels (coverage > threshold) farther than ``tolerance`` periods from the stroke lattice.

    The lattice is the strongest frequency's wave: its phase at each pixel; the
    strokes' phase is the ink-weighted circular mean.  A regular pattern scores
    near 0; stray curves and blobs between the strokes raise it.
    """
    fx, fy = strongest_frequency(ink)
    rows, cols = np.mgrid[:ink.shape[0], :ink.shape[1]]
    phase = (cols * fx + rows * fy) % 1.0
    angle = 2 * np.pi * phase
    centre = np.angle(np.sum(ink * np.exp(1j * angle))) / (2 * np.pi) % 1.0
    distance = np.abs((phase - centre + 0.5) % 1.0 - 0.5)
    inked = ink > threshold
    return float((inked & (distance > tolerance)).sum() / max(inked.sum(), 1))
