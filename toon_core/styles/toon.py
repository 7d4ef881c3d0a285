"""Toon shading: the light quantised into flat bands, painted with the surface colour.

Band k of N covers display intensity [k/N, (k+1)/N) of what is banded (the
light level, or the lit colour's intensity); the top band includes 1.  Band k
stands for (k + 1)/N, so the brightest band shows the full colour and the
darkest is never black.  No band is ever clipped: a colour whose channel would
pass 1 is scaled down as a whole, keeping its R:G:B.
"""

from __future__ import annotations

import numpy as np

from .band_cleanup import majority_bands
from .band_edges import soft_band_levels
from .smoothing import identity_of
from ..backends import compiled_as
from ..colour import encode_in_place, luminance, planar, srgb_decode, srgb_encode


def band_index(intensity: np.ndarray, layers: int) -> np.ndarray:
    """(H, W) display intensity in [0, 1] -> (H, W) int band in [0, layers - 1]."""
    bands = (np.fmax(intensity, np.float32(0)) * np.float32(layers)).astype(np.intp)  # floor, as >= 0
    return np.minimum(bands, layers - 1, out=bands)


def band_starts(layers: int) -> np.ndarray:
    """(N - 1,) linear levels where bands 1 .. N - 1 start: decode(k / N)."""
    return srgb_decode(np.arange(1, layers, dtype=np.float32) / np.float32(layers))


def band_levels(layers: int) -> np.ndarray:
    """(N,) linear level band k is drawn at: decode((k + 1) / N)."""
    return srgb_decode((np.arange(layers, dtype=np.float32) + 1) / np.float32(layers))


@compiled_as("toon.band_index_of_luminance")
def band_index_of_luminance(luminance_linear: np.ndarray, layers: int) -> np.ndarray:
    """The same bands as ``band_index(srgb_encode(luminance_linear))``, without encoding (any int dtype).

    Band k starts where the display intensity reaches k/N, that is where the linear
    luminance reaches decode(k/N): for a few bands, counting the edges passed is
    cheaper than encoding every pixel.
    """
    if layers > 16:
        return band_index(srgb_encode(luminance_linear), layers)
    edges = band_starts(layers)
    bands = np.zeros(luminance_linear.shape, np.uint8)  # small ints add fast
    for edge in edges:
        bands += luminance_linear >= edge
    return bands


def band_level(intensity: np.ndarray, layers: int) -> np.ndarray:
    """The display intensity each pixel's band is drawn at: (k + 1) / layers."""
    return (band_index(intensity, layers) + 1).astype(np.float32) / np.float32(layers)


@compiled_as("toon.band_colour")
def band_colour(
    base: np.ndarray,
    bands: np.ndarray,
    *,
    layers: int,
    scale: str,
    base_luminance: np.ndarray | None = None,
    level: np.ndarray | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """(H, W, 3) display-referred colour of each pixel's band: ``base`` scaled, never clipped.

    Parameters
    ----------
    base : (H, W, 3) linear colour the band is painted with (its R:G:B is kept).
    bands : (H, W) int band of each pixel, in [0, layers - 1].
    layers : number of bands N.
    scale : ``light``: band k multiplies ``base`` by the light level decode((k + 1)/N),
        so a textured surface keeps its detail; ``intensity``: ``base`` is scaled so
        its luminance is decode((k + 1)/N), i.e. the band is drawn at display
        intensity (k + 1)/N.
    base_luminance : (H, W) linear luminance of ``base``, if known (``intensity`` only).
    level : (H, W) linear level each pixel is drawn at, instead of its band's
        (``light`` only; e.g. blended across anti-aliased band edges).
    out : (H, W, 3) array to write into (a view of a larger picture is fine).

    Either way, where a channel would pass 1 the colour is scaled down until the
    largest channel is 1, so the band keeps the hue of ``base`` (no bleaching).
    A black ``base`` stays black.
    """
    if out is None:
        out = planar(bands.shape)
    if level is not None and scale == "light":
        factor = level.copy()
    else:
        factor = np.take(band_levels(layers), bands)  # the linear level each pixel's band stands for
    if scale == "intensity":
        lum = luminance(base) if base_luminance is None else base_luminance
        factor = np.where(lum > 0, factor, np.float32(0))
        factor /= np.fmax(lum, np.float32(1e-30))
    elif scale != "light":
        raise ValueError(f"scale must be 'light' or 'intensity', got {scale!r}")
    # a base within [0, 1] times a light level within [0, 1] can neither clip nor leave [0, 1]
    # (the usual case: albedo without emission); NaN fails these tests and takes the safe way
    unclipped = scale == "light" and within_unit(base) and within_unit(factor)
    if not unclipped:
        brightest = np.fmax(base[..., 0], base[..., 1])
        np.fmax(brightest, base[..., 2], out=brightest)
        # the top band of a saturated colour: the largest channel at 1, the hue kept
        with np.errstate(divide="ignore"):  # a black base: 1/0 = inf, no limit
            np.fmin(factor, np.divide(np.float32(1), brightest, out=brightest), out=factor)
    channel, work = np.empty_like(factor), np.empty_like(factor)  # reused for every channel
    for c in range(3):
        np.multiply(base[..., c], factor, out=channel)
        if not unclipped:
            np.fmin(channel, np.float32(1), out=channel)  # rounding only (fmin, fmax: NaN becomes 1)
            np.fmax(channel, np.float32(0), out=channel)
        encode_in_place(channel, work, out=out[..., c])
    return out


def within_unit(image: np.ndarray) -> bool:
    """Whether every value of ``image`` lies in [0, 1] (False if any is NaN)."""
    if image.size == 0:
        return True
    return bool(image.min() >= 0) and bool(image.max() <= 1)


def channel_colour(lit: np.ndarray, *, layers: int, out: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 3): the sRGB R, G and B of ``lit`` quantised separately into N levels (the original shader)."""
    if out is None:
        out = planar(lit.shape[:2])
    for c in range(3):
        out[..., c] = band_level(srgb_encode(lit[..., c]), layers)
    return out


def toon_colour(
    shading,
    *,
    layers: int,
    band_source: str = "light",
    colour_mode: str = "value",
    cleanup: int = 0,
    antialias: bool = False,
    rows: slice | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """(h, W, 3) display-referred toon colour of a :class:`~toon_core.styles.intensity.Shading`.

    band_source ``light``: bands of the light level (scene: the diffuse light;
    headlight: n . v), each painted as the surface colour times the band's light,
    so textures keep their detail.  ``lit_colour``: bands of the lit colour's
    intensity, painted with the lit colour's hue (the original shader).  Flat
    shading bands the surface colour's own intensity either way.
    colour_mode ``channels`` quantises R, G and B of the lit colour separately.
    cleanup : passes of the band majority vote (see :func:`toon_bands`).
    antialias : band edges of the light drawn with fractional coverage
        (:mod:`toon_core.styles.band_edges`); bands that carry texture stay hard.
    rows : only these rows (h of them; default all), the bands cleaned and
        anti-aliased with the rows around them.
    """
    height = shading.passes.shape[0]
    rows = slice(0, height) if rows is None else slice(*rows.indices(height)[:2])
    if colour_mode == "channels":
        return channel_colour(shading.rows(rows).lit_colour, layers=layers, out=out)
    soft = antialias and shading.mode != "flat" and band_source == "light" and layers > 1
    reach = cleanup + (1 if soft else 0)  # rows the votes and the gradients read
    around = slice(max(rows.start - reach, 0), min(rows.stop + reach, height))
    lit_around = shading.rows(around)
    bands = toon_bands(lit_around, layers=layers, band_source=band_source, cleanup=cleanup)
    ours = slice(rows.start - around.start, rows.stop - around.start)
    level = None
    if soft:
        passes = lit_around.passes
        level = soft_band_levels(lit_around.light_level, bands, band_starts(layers), band_levels(layers),
                                 drawable=passes.foreground,
                                 identity=identity_of(passes.object_id, passes.object_index))[ours]
    bands = bands[ours]
    shading = shading.rows(rows)
    if shading.mode == "flat":
        return band_colour(shading.surface, bands, layers=layers, scale="intensity",
                           base_luminance=shading.surface_luminance, out=out)
    if band_source == "lit_colour":
        lit = shading.lit_colour
        # where no light arrives, the band's hue is the surface's (black stays black)
        dark = shading.lit_colour_luminance <= 0
        base = np.where(dark[..., None], shading.surface, lit) if dark.any() else lit
        base_luminance = np.where(dark, shading.surface_luminance, shading.lit_colour_luminance)
        return band_colour(base, bands, layers=layers, scale="intensity", base_luminance=base_luminance, out=out)
    return band_colour(shading.surface, bands, layers=layers, scale="light", level=level, out=out)


def toon_bands(shading, *, layers: int, band_source: str = "light", cleanup: int = 0) -> np.ndarray:
    """(H, W) int band of each pixel of a :class:`~toon_core.styles.intensity.Shading`, in [0, layers - 1].

    What is banded: the light level (``band_source="light"``), the lit colour's
    luminance (``"lit_colour"``), or under flat shading the surface's own.
    ``cleanup``: passes of the two-band majority vote over the foreground
    (:mod:`toon_core.styles.band_cleanup`) on bands of the light (never on
    bands that carry the surface's texture); 0 gives the bands exactly as quantised.
    """
    if shading.mode == "flat":
        banded = shading.surface_luminance
    elif band_source == "lit_colour":
        banded = shading.lit_colour_luminance
    elif band_source == "light":
        banded = shading.light_level
    else:
        raise ValueError(f"band_source must be 'light' or 'lit_colour', got {band_source!r}")
    bands = band_index_of_luminance(banded, layers)
    if cleanup > 0 and layers > 1 and banded is shading.light_level:  # texture detail is not cleaned
        bands = majority_bands(bands, shading.passes.foreground, passes=cleanup)
    return bands


# The toon style's entry in the style table (see toon_core/styles/stylize.py).

from . import compose  # noqa: E402
from .params import ToonParams  # noqa: E402
from .registry import register_style  # noqa: E402


def paint(work, params: ToonParams, out: np.ndarray, *, rows: slice | None = None) -> np.ndarray:
    """The toon colour with its lines, over white, into ``out`` (h, w, 3); returns ``out``.

    ``rows``: paint only these rows of ``out`` (the others are left as they were);
    the light is still smoothed over all of the work's rows.
    """
    rows = slice(0, work.passes.shape[0]) if rows is None else rows
    painted = out[rows]
    toon_colour(work.shading(params), layers=params.layers, band_source=params.band_source,
                colour_mode=params.colour_mode, cleanup=params.band_cleanup, antialias=params.antialias,
                rows=rows, out=painted)
    compose.lines_over_colour(painted, fill=work.fill(params)[rows], outer=work.outer(params)[rows],
                              inner=work.inner(params)[rows], inner_darkness=params.inner_line_darkness,
                              debug=params.debug)
    return out


def draw(work, params: ToonParams, out: np.ndarray) -> None:
    """The toon style into the (h, w, 4) canvas ``out``."""
    paint(work, params, out[..., :3])
    compose.toon_alpha(out, fill=work.fill(params), outer=work.outer(params), inner=work.inner(params),
                       transparent=params.transparent)


register_style(ToonParams, draw=draw)
