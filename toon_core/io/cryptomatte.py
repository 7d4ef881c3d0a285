"""Object and material identity from Cryptomatte layers.

Cryptomatte (Psyop's open standard; Blender, Arnold, V-Ray, RenderMan write it)
stores, per pixel, a ranked list of (id, coverage) pairs: the layer
``<type>00`` holds ranks 0 and 1 in its channels r, g (id, coverage of rank 0)
and b, a (rank 1); ``<type>01`` holds ranks 2 and 3, and so on.  An id is a
32-bit hash of the object's (or material's) name whose bits are stored as a
float32 (exponent kept away from 0 and 255, so never NaN, inf, a denormal or
zero).  Blender names the type ``<view layer>.CryptoObject`` and
``<view layer>.CryptoMaterial``; the header's ``cryptomatte/<key>/name``
entries name the types present.

The identity of a pixel is the id of its highest-coverage rank: at an
anti-aliased boundary between two objects each pixel takes the object that
covers most of it.  Pixels no rank covers (background) are 0.
"""

from __future__ import annotations

import re
from typing import Mapping, Sequence

import numpy as np

KINDS: dict[str, tuple[str, ...]] = {
    "object": ("CryptoObject", "crypto_object"),
    "material": ("CryptoMaterial", "crypto_material"),
}
"""Type names by kind: Blender's first, then the lower-case spelling of other renderers."""

_RANK_CHANNELS = (("r", "g"), ("b", "a"))


def type_names(header: Mapping | None, kind: str, *, layer: str | None = None) -> list[str]:
    """Candidate Cryptomatte type names (channel prefixes) of ``kind`` ("object" or "material").

    The header's ``cryptomatte/*/name`` entries that end in a type name of
    ``kind`` come first, then Blender's ``<layer>.CryptoObject`` (or
    ``CryptoObject`` without a layer) and the other renderers' spelling.
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    suffixes = tuple(name.lower() for name in KINDS[kind])
    names = []
    for key, value in (header or {}).items():
        if re.fullmatch(r"cryptomatte/[^/]+/name", str(key)) and isinstance(value, str):
            if value.lower().endswith(suffixes):
                names.append(value)
    prefix = f"{layer}." if layer else ""
    names += [f"{prefix}{name}" for name in KINDS[kind]]
    return list(dict.fromkeys(names))


def rank_channels(channel_names, type_name: str) -> list[tuple[str, str]]:
    """``(id channel, coverage channel)`` of each rank of ``type_name``, rank 0 first; [] if none.

    Layers ``<type_name>00``, ``01``, ... are taken while they exist, with
    channels ``r g b a`` (or ``R G B A``).
    """
    present = set(channel_names)
    ranks: list[tuple[str, str]] = []
    for level in range(100):
        layer = f"{type_name}{level:02d}"
        for case in (str.lower, str.upper):
            names = [f"{layer}.{case(c)}" for pair in _RANK_CHANNELS for c in pair]
            if all(name in present for name in names):
                ranks += [(names[0], names[1]), (names[2], names[3])]
                break
        else:
            break
    return ranks


def find_rank_channels(channel_names, header: Mapping | None, kind: str, *, layer: str | None = None,
                       type_name: str | None = None) -> list[tuple[str, str]]:
    """The ranks of the first type of ``kind`` present (or of ``type_name`` if given); [] if none."""
    candidates = [type_name] if type_name is not None else type_names(header, kind, layer=layer)
    for name in candidates:
        ranks = rank_channels(channel_names, name)
        if ranks:
            return ranks
    return []


def top_ids(ids: Sequence[np.ndarray], coverages: Sequence[np.ndarray]) -> np.ndarray:
    """(H, W) float32: per pixel, the id of the rank with the highest coverage (0 where none covers).

    ``ids`` and ``coverages`` are sequences of (H, W) arrays, one per rank.
    Ties go to the lower rank.  The inputs are not modified.
    """
    if len(ids) != len(coverages) or not ids:
        raise ValueError("top_ids needs one coverage per id, at least one rank")
    best_id = np.array(ids[0], dtype=np.float32, copy=True)
    best_coverage = np.array(coverages[0], dtype=np.float32, copy=True)
    for rank_id, coverage in zip(ids[1:], coverages[1:]):
        better = coverage > best_coverage
        np.copyto(best_id, rank_id, where=better, casting="unsafe")
        np.copyto(best_coverage, coverage, where=better, casting="unsafe")
    best_id[~(best_coverage > 0)] = 0.0
    return best_id


def decode(channels: Mapping[str, np.ndarray], ranks: Sequence[tuple[str, str]]) -> np.ndarray:
    """(H, W) float32 identity from the pixels of ``ranks`` (see :func:`find_rank_channels`)."""
    return top_ids([channels[i] for i, _ in ranks], [channels[c] for _, c in ranks])
