"""Frame ranges and frame-numbered paths, following Blender's and oiiotool's conventions.

Frame ranges are read by ``fileseq`` (the VFX pipelines' frame-range library:
``1-100``, ``1-100x2``, ``1,5,9``, also ``10-1`` backwards, ``1-10y3`` and
``1-10:3``).  Frame *paths* keep Blender's own rule, which ``fileseq`` does not
follow: the last run of ``#`` in the file name is the frame (``a_#_b_###.exr``
numbers the ``###``), and a ``#`` in a folder name is just a character.
"""

from __future__ import annotations

import os
import re

from ..errors import ParameterError

MAX_FRAMES = 100_000  # frames in one --frames list; larger lists are split across runs
_HASHES = re.compile(r"#+")
_HINT = "write frames like 7, 1-24 or 1-100x2, separated by commas"


def parse_frames(text: str, *, limit: int = MAX_FRAMES) -> list[int]:
    """Frames from a list of ranges: ``"1-100x2,150"`` -> 1, 3, ..., 99, 150.

    Each comma-separated item is ``N``, ``A-B`` (inclusive; ``B < A`` counts
    down), ``A-BxSTEP``, ``A-ByN`` (all but every Nth) or ``A-B:N`` (stepped
    fill), as ``fileseq.FrameSet`` reads them.  Order is kept and duplicates are
    dropped.  More than ``limit`` frames is a ParameterError, raised before any
    list is built (``1-100000000`` fails at once).
    """
    from fileseq import FrameSet
    from fileseq.exceptions import MaxSizeException

    compact = re.sub(r"\s+", "", str(text))
    items = compact.split(",")
    if not compact or not all(items):
        raise ParameterError(f"frames: {str(text).strip()!r} is empty; {_HINT}")
    total = 0
    for item in items:
        try:
            size = len(FrameSet(item))
        except MaxSizeException:  # over fileseq's own cap (10 million): over ours too
            size = limit + 1
        except (ValueError, TypeError, ArithmeticError):  # fileseq's ParseException is a ValueError
            raise ParameterError(f"frames: cannot read {item!r}; {_HINT}") from None
        total += size
        if total > limit:
            raise ParameterError(
                f"frames: {str(text).strip()!r} is more than {limit} frames; "
                "split the range across several runs (e.g. --frames 1-1000, then 1001-2000)"
            )
    frames = [frame for item in items for frame in FrameSet(item)]
    if any(int(frame) != frame for frame in frames):
        raise ParameterError(f"frames: {str(text).strip()!r} has fractional frames; {_HINT}")
    return list(dict.fromkeys(int(frame) for frame in frames))


def _split_name(pattern: str) -> tuple[str, str]:
    """(folder part including the last separator, file name)."""
    cut = max(pattern.rfind("/"), pattern.rfind(os.sep))
    return pattern[: cut + 1], pattern[cut + 1:]


def has_frame_placeholder(pattern: str) -> bool:
    """True if the FILE name (not a folder) holds a ``#``: ``out#2/a.png`` has none."""
    return "#" in _split_name(str(pattern))[1]


def frame_path(pattern: str, frame: int) -> str:
    """Blender's rule: the last run of ``#`` in the file name becomes the zero-padded frame.

    ``#`` in folder names are kept as they are.  With no ``#`` in the file name,
    four digits are appended (before the extension if the name has one:
    ``shot.png`` -> ``shot0007.png``).  Negative frames keep their sign in
    front of the digits (``####`` -> ``-0007``), as Blender writes them.
    """
    folder, name = _split_name(str(pattern))
    runs = list(_HASHES.finditer(name))
    if runs:
        run = runs[-1]
        return f"{folder}{name[:run.start()]}{_padded(frame, len(run.group()))}{name[run.end():]}"
    head, dot, extension = name.rpartition(".")
    if dot and head:
        return f"{folder}{head}{_padded(frame, 4)}.{extension}"
    return f"{folder}{name}{_padded(frame, 4)}"


def _padded(frame: int, digits: int) -> str:
    """``digits`` digits at least, the sign not counted (C's ``%.*d``, as Blender writes frames: -0007)."""
    return f"{'-' if frame < 0 else ''}{abs(frame):0{digits}d}"


def output_path(pattern: str, frame: int | None, style: str) -> str:
    """Fill ``{style}`` and, when a frame is given, the ``#`` run of an output pattern's file name."""
    path = str(pattern).replace("{style}", style)
    if frame is not None and has_frame_placeholder(path):
        path = frame_path(path, frame)
    return path
