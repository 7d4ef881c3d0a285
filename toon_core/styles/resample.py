"""Supersampling: stylize passes rendered at N x the resolution, then filter down.

A picture stylized at ``factor`` times the output size, with every width in
pixels scaled by ``factor`` (:func:`supersampled_params`), and then averaged
over ``factor`` x ``factor`` blocks (:func:`downsample`) has lines and edges
anti-aliased by area coverage.
"""

from __future__ import annotations

import numpy as np

from .params import StyleParams, parameter_specs

PIXEL_PARAMETERS = ("line_width", "light_smoothing")
"""Parameters measured in pixels: scaled by the supersampling factor."""


def downsample(rgba: np.ndarray, factor: int) -> np.ndarray:
    """Box-filter an RGBA picture down by ``factor`` in each direction, with premultiplied alpha.

    Parameters
    ----------
    rgba : (H, W, 4) array, straight (not premultiplied) alpha, values in [0, 1]
        (display-referred, as :func:`toon_core.stylize` returns them).  H and W
        must be multiples of ``factor``.
    factor : int >= 1; 1 returns a float32 copy.

    Returns (H / factor, W / factor, 4) float32, straight alpha: each output
    pixel's alpha is the mean of its block's, its colour the alpha-weighted
    mean of the block's colours (so a transparent background does not darken
    an anti-aliased edge); fully transparent blocks get colour 0.  The input
    is not modified.
    """
    array = np.asarray(rgba)
    if array.ndim != 3 or array.shape[-1] != 4:
        raise ValueError(f"downsample needs an (H, W, 4) RGBA array, got shape {array.shape}")
    if isinstance(factor, bool) or not isinstance(factor, (int, np.integer)) or factor < 1:
        raise ValueError(f"factor must be a whole number >= 1, got {factor!r}")
    factor = int(factor)
    height, width = array.shape[:2]
    if height % factor or width % factor:
        raise ValueError(
            f"downsample: the size {width}x{height} is not a multiple of the factor {factor}"
        )
    if factor == 1:
        return np.array(array, dtype=np.float32, copy=True)
    blocks = array.astype(np.float32, copy=False).reshape(height // factor, factor, width // factor, factor, 4)
    alpha = blocks[..., 3]
    colour_sum = np.einsum("ijklc,ijkl->ikc", blocks[..., :3], alpha, dtype=np.float32)
    alpha_sum = alpha.sum(axis=(1, 3), dtype=np.float32)
    out = np.empty((height // factor, width // factor, 4), dtype=np.float32)
    np.divide(colour_sum, alpha_sum[..., None], out=out[..., :3], where=alpha_sum[..., None] > 0)
    out[..., :3][alpha_sum <= 0] = 0.0
    out[..., 3] = alpha_sum / (factor * factor)
    np.clip(out, 0.0, 1.0, out=out)
    return out


def supersampled_params(params: StyleParams, factor: int) -> StyleParams:
    """``params`` for stylizing at ``factor`` x the resolution: widths in pixels scaled by ``factor``.

    Each of :data:`PIXEL_PARAMETERS` the style has is multiplied by ``factor``
    and kept within its documented maximum (a 32 px line stays 32 px).
    """
    if isinstance(factor, bool) or not isinstance(factor, (int, np.integer)) or factor < 1:
        raise ValueError(f"factor must be a whole number >= 1, got {factor!r}")
    if factor == 1:
        return params
    changes = {}
    for spec in parameter_specs(type(params)):
        if spec.name in PIXEL_PARAMETERS:
            scaled = getattr(params, spec.name) * int(factor)
            if spec.maximum is not None:
                scaled = min(scaled, type(scaled)(spec.maximum))
            changes[spec.name] = scaled
    return params.replace(**changes)
