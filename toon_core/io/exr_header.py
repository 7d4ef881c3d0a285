"""Add attributes to an OpenEXR file's headers without decoding its pixels.

An EXR file is: magic and version, the header(s), one offset table per part
(absolute file offsets of the compressed chunks), then the chunks.  Adding an
attribute to a header moves everything after it by the same number of bytes, so
the chunks are copied as they are and only the offset tables are shifted: much
faster than reading and writing every pixel again.

Reference: "The OpenEXR File Layout", openexr.com/en/latest/OpenEXRFileLayout.html
"""

from __future__ import annotations

import struct

import numpy as np

from ..errors import PassError

_MULTIPART_FLAG = 0x1000
_MAGIC = b"\x76\x2f\x31\x01"


def encode_attribute(name: str, value) -> bytes:
    """One header attribute: name, type name, size, value.  Supports m44f (4x4 arrays) and string."""
    if isinstance(value, str):
        kind, payload = "string", value.encode()
    else:
        matrix = np.asarray(value, dtype="<f4")
        if matrix.shape != (4, 4):
            raise ValueError(f"attribute {name!r}: only 4x4 matrices and strings can be added, got {matrix.shape}")
        kind, payload = "m44f", matrix.tobytes()
    return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(payload)) + payload


def with_attributes(data: bytes, attributes: dict, chunk_counts: list[int]) -> bytes:
    """The bytes of an EXR file with ``attributes`` set in every part's header.

    ``chunk_counts`` is the number of chunks of each part (its offset table's length),
    as OpenEXR reports it.  Existing attributes of the same names are replaced.
    """
    if data[:4] != _MAGIC:
        raise PassError("not an OpenEXR file")
    (version,) = struct.unpack_from("<i", data, 4)
    multipart = bool(version & _MULTIPART_FLAG)
    position = 8
    headers: list[bytes] = []
    while True:
        header, position = _read_header(data, position)
        headers.append(header)
        if not multipart:
            break
        if data[position:position + 1] == b"\0":  # an empty header ends the list
            position += 1
            break
    if len(headers) != len(chunk_counts):
        raise PassError(f"EXR has {len(headers)} headers but OpenEXR reported {len(chunk_counts)} parts")
    new_headers = [_replace_attributes(header, attributes) for header in headers]
    delta = sum(map(len, new_headers)) - sum(len(header) + 1 for header in headers)  # each ends in a null byte
    tables_end = position + 8 * sum(chunk_counts)
    offsets = np.frombuffer(data, dtype="<u8", count=sum(chunk_counts), offset=position)
    shifted = (offsets.astype(np.int64) + delta).astype("<u8")
    out = [data[:8], *new_headers]
    if multipart:
        out.append(b"\0")
    out += [shifted.tobytes(), data[tables_end:]]
    return b"".join(out)


def headers_end(data: bytes) -> int:
    """The file offset where an EXR's header(s) end and its offset tables begin."""
    if data[:4] != _MAGIC:
        raise PassError("not an OpenEXR file")
    (version,) = struct.unpack_from("<i", data, 4)
    multipart = bool(version & _MULTIPART_FLAG)
    position = 8
    while True:
        _, position = _read_header(data, position)
        if not multipart:
            return position
        if data[position:position + 1] == b"\0":
            return position + 1


def _read_header(data: bytes, position: int) -> tuple[bytes, int]:
    """The attributes of one header (without its terminating null byte), and where it ends."""
    start = position
    while data[position] != 0:
        name_end = data.index(b"\0", position)
        type_end = data.index(b"\0", name_end + 1)
        (size,) = struct.unpack_from("<i", data, type_end + 1)
        position = type_end + 5 + size
    return data[start:position], position + 1


def _split_attributes(header: bytes) -> list[tuple[bytes, bytes]]:
    attributes, position = [], 0
    while position < len(header):
        name_end = header.index(b"\0", position)
        type_end = header.index(b"\0", name_end + 1)
        (size,) = struct.unpack_from("<i", header, type_end + 1)
        end = type_end + 5 + size
        attributes.append((header[position:name_end], header[position:end]))
        position = end
    return attributes


def _replace_attributes(header: bytes, attributes: dict) -> bytes:
    names = {name.encode() for name in attributes}
    kept = [raw for name, raw in _split_attributes(header) if name not in names]
    added = [encode_attribute(name, value) for name, value in attributes.items()]
    return b"".join(kept + added) + b"\0"
