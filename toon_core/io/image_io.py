"""Writing (and, for checks, reading) the stylized images.

``.png``: 8-bit (or 16-bit) sRGB RGBA, values taken as display-referred.
``.exr``: float32 RGBA, linear (the sRGB encoding is undone), alpha unchanged.
Writes go to a temporary file first, so a failure never leaves a partial image.
"""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

import numpy as np

from .atomic import atomic_path
from ..colour import srgb_decode
from ..errors import ToonError

IMAGE_SUFFIXES = (".png", ".exr")


def write_image(path: str | os.PathLike, rgba: np.ndarray, *, bit_depth: int = 8) -> Path:
    """Write an (H, W, 4) display-referred image in [0, 1] to ``path`` (.png or .exr).

    ``bit_depth`` (8 or 16) applies to PNG; EXR is always float32.
    """
    path = Path(path)
    image = np.asarray(rgba)
    if image.ndim != 3 or image.shape[-1] != 4:
        raise ToonError(f"write_image expects an (H, W, 4) RGBA image, got shape {image.shape}")
    suffix = path.suffix.lower()
    if suffix not in IMAGE_SUFFIXES:
        raise ToonError(f"cannot write {path}: use a .png or .exr file name")
    if bit_depth not in (8, 16):
        raise ToonError(f"bit_depth must be 8 or 16, got {bit_depth}")
    with atomic_path(path) as temporary:
        if suffix == ".png":
            temporary.write_bytes(encode_png(image, bit_depth=bit_depth))
        else:
            _write_exr(temporary, image)
    return path


def encode_png(rgba: np.ndarray, *, bit_depth: int = 8) -> bytes:
    """PNG bytes for an (H, W, 4) image in [0, 1] (no filtering, zlib level 6)."""
    height, width = rgba.shape[:2]
    scale = 255 if bit_depth == 8 else 65535
    values = np.clip(np.nan_to_num(rgba, nan=0.0), 0.0, 1.0) * scale + 0.5
    pixels = values.astype(">u1" if bit_depth == 8 else ">u2")
    rows = np.zeros((height, 1 + pixels[0].nbytes), dtype=np.uint8)  # filter byte 0 per row
    rows[:, 1:] = pixels.reshape(height, -1).view(np.uint8)
    header = struct.pack(">IIBBBBB", width, height, bit_depth, 6, 0, 0, 0)
    return b"".join(
        [
            b"\x89PNG\r\n\x1a\n",
            _chunk(b"IHDR", header),
            _chunk(b"sRGB", b"\x00"),
            _chunk(b"IDAT", zlib.compress(rows.tobytes(), 6)),
            _chunk(b"IEND", b""),
        ]
    )


def read_png(path: str | os.PathLike) -> np.ndarray:
    """Read an 8- or 16-bit RGB/RGBA PNG into float32 (H, W, 4) in [0, 1].

    Supports the unfiltered and "up"-filtered rows that simple writers (this
    module among them) produce; other filters raise ToonError.
    """
    data = Path(path).read_bytes()
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        raise ToonError(f"{path} is not a PNG file")
    position, idat = 8, []
    width = height = bit_depth = colour_type = None
    while position < len(data):
        (length,) = struct.unpack(">I", data[position:position + 4])
        kind = data[position + 4:position + 8]
        body = data[position + 8:position + 8 + length]
        position += 12 + length
        if kind == b"IHDR":
            width, height, bit_depth, colour_type = struct.unpack(">IIBB", body[:10])
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    channels = {2: 3, 6: 4}.get(colour_type)
    if channels is None or bit_depth not in (8, 16):
        raise ToonError(f"{path}: only 8/16-bit RGB or RGBA PNGs can be read")
    sample = bit_depth // 8
    raw = np.frombuffer(zlib.decompress(b"".join(idat)), dtype=np.uint8)
    raw = raw.reshape(height, 1 + width * channels * sample)
    filters, rows = raw[:, 0], raw[:, 1:].copy()
    for y in range(height):
        if filters[y] == 2 and y > 0:
            rows[y] = rows[y] + rows[y - 1]
        elif filters[y] != 0:
            raise ToonError(f"{path}: PNG row filter {filters[y]} is not supported by read_png")
    pixels = rows.view(">u1" if sample == 1 else ">u2").reshape(height, width, channels)
    image = pixels.astype(np.float32) / np.float32(255 if sample == 1 else 65535)
    if channels == 3:
        image = np.concatenate([image, np.ones((height, width, 1), np.float32)], axis=-1)
    return image


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def _write_exr(path: Path, rgba: np.ndarray) -> None:
    import OpenEXR

    linear = srgb_decode(rgba[..., :3])
    channels = {name: np.ascontiguousarray(linear[..., i]) for i, name in enumerate("RGB")}
    channels["A"] = np.ascontiguousarray(rgba[..., 3], dtype=np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, channels).write(str(path))
