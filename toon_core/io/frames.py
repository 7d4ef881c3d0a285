"""Frame ranges and frame-numbered paths, following Blender's and oiiotool's conventions."""

from __future__ import annotations

import re

from ..errors import ParameterError

_RANGE = re.compile(r"^\s*(-?\d+)(?:\s*-\s*(-?\d+)(?:\s*x\s*(\d+))?)?\s*$")
_HASHES = re.compile(r"#+")


def parse_frames(text: str) -> list[int]:
    """Frames from a list of ranges: ``"1-100x2,150"`` -> 1, 3, ..., 99, 150.

    Each item is ``N``, ``A-B`` (inclusive) or ``A-BxSTEP``.  Order is kept and
    duplicates are dropped.
    """
    frames: list[int] = []
    for item in str(text).split(","):
        match = _RANGE.match(item)
        if not match:
            raise ParameterError(
                f"frames: cannot read {item.strip()!r}; write frames like 7, 1-24 or 1-100x2, "
                "separated by commas"
            )
        first = int(match[1])
        last = int(match[2]) if match[2] is not None else first
        step = int(match[3]) if match[3] is not None else 1
        if last < first or step < 1:
            raise ParameterError(f"frames: {item.strip()!r} is empty (the end is before the start)")
        frames.extend(range(first, last + 1, step))
    return list(dict.fromkeys(frames))


def has_frame_placeholder(pattern: str) -> bool:
    return "#" in str(pattern)


def frame_path(pattern: str, frame: int) -> str:
    """Blender's rule: the last run of ``#`` becomes the zero-padded frame.

    With no ``#`` in the file name, four digits are appended (before the extension
    if the name has one: ``shot.png`` -> ``shot0007.png``).
    """
    pattern = str(pattern)
    runs = list(_HASHES.finditer(pattern))
    if runs:
        run = runs[-1]
        return f"{pattern[:run.start()]}{frame:0{len(run.group())}d}{pattern[run.end():]}"
    head, dot, extension = pattern.rpartition(".")
    if dot and "/" not in extension:
        return f"{head}{frame:04d}.{extension}"
    return f"{pattern}{frame:04d}"


def output_path(pattern: str, frame: int | None, style: str) -> str:
    """Fill ``{style}`` and, when a frame is given, the ``#`` run of an output pattern."""
    path = str(pattern).replace("{style}", style)
    if frame is not None and has_frame_placeholder(path):
        path = frame_path(path, frame)
    return path
