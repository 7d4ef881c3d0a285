"""Reading render passes from multilayer OpenEXR files (and writing them, for tests and tools).

Blender 5.x writes one part per pass (``ViewLayer.Depth`` holding
``ViewLayer.Depth.Z``, ...); Blender 4.x writes one part whose channels carry
older pass names (``ViewLayer.DiffCol.R``, ``ViewLayer.IndexOB.X``).  Both are
read the same way, by channel name.  Files from other renderers are read through
an explicit ``pass_map`` of roles to channel names.
"""

from __future__ import annotations

import contextlib
import os
import struct
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import cryptomatte
from .atomic import atomic_path
from ..errors import PassError
from ..pass_roles import IDENTITY_ROLES, LIGHT_PARTS, PASS_ROLES, PASSES_ROLES, REQUIRED_ROLES, WHERE_TO_ENABLE
from ..passes import Passes, object_id_of

EXR_MAGIC = b"\x76\x2f\x31\x01"

BACKGROUND_FILL = 1e10
"""Depth outside a data window, and in place of NaN/inf depth: Blender's background."""

_VECTOR_SUFFIXES = (("X", "Y", "Z"), ("R", "G", "B"))

_ID_ROLES = IDENTITY_ROLES
"""Identity roles (one plane each): from Cryptomatte, a pass_map channel, or the object index."""


DEFAULT_MAX_PIXELS = 2**30  # pixels x channels decoded at most by default: 1.07 G values, 4.3 GB as float32

_DEEP_HINT = ("toon-core reads flat images: flatten it first (oiiotool in.exr --flatten -o flat.exr; "
              "Nuke: DeepToImage) or render a flat multilayer EXR (Blender: OpenEXR MultiLayer)")
_LOSSY = ("B44", "B44A", "DWAA", "DWAB")
_NON_IMAGE_FLAG = 0x800  # version field: the file holds deep data


@dataclass(frozen=True)
class ExrContents:
    """What an EXR holds: channels by full name (file order), headers merged, layer names.

    ``size`` is the display window's (width, height): every decoded channel has that
    size, its data window placed in it (see :func:`read_exr`).
    """

    channels: dict[str, np.ndarray]
    header: dict
    size: tuple[int, int]  # (width, height) of the first part's display window
    chunk_counts: list[int]  # chunks of each part, in file order
    path: str = ""


@dataclass(frozen=True)
class _Layout:
    """What the headers say, checked: enough to decide what to decode."""

    path: Path
    headers: list[dict]
    declared: list[list[str]]  # channel names of each part
    boxes: list[tuple[int, int, int, int]]  # data window of each part: x0, y0, x1, y1 (inclusive)
    display: tuple[int, int, int, int]  # the first part's display window
    chunk_counts: list[int]
    values: int  # decoded values (pixels x channels over the data windows)

    @property
    def size(self) -> tuple[int, int]:
        x0, y0, x1, y1 = self.display
        return x1 - x0 + 1, y1 - y0 + 1

    def merged_header(self) -> dict:
        header: dict = {}
        for part_header in self.headers:
            for key, value in part_header.items():
                header.setdefault(key, value)
        return header


def read_exr(path: str | os.PathLike, *, header_only: bool = False,
             max_pixels: int | None = DEFAULT_MAX_PIXELS) -> ExrContents:
    """Every channel of every part of an EXR file, by name.  Raises PassError on bad files.

    The headers are read and checked first: a file that is not a regular file
    (a folder, a FIFO, a device: never opened), unreadable, damaged (any
    exception from OpenEXR or from decoding its names), holding several views,
    holding deep data (several samples per pixel), or declaring more than
    ``max_pixels`` decoded values (pixels x channels, summed over parts, over the
    data windows and over the display window; None for no limit) is refused with
    a one-line PassError before any pixel memory is allocated.  Running out of
    memory while decoding is reported as such, not as a damaged file.

    Each channel comes out the size of the display window, as compositors show
    it: the data window is placed where the header puts it, pixels outside it
    are 0 (depth channels: 1e10, Blender's background), and parts of a data
    window reaching outside the display window (overscan) are cut off.
    """
    layout = _read_layout(path, max_pixels)
    if header_only:
        channels = {name: None for names in layout.declared for name in names}
        return ExrContents(channels, layout.merged_header(), layout.size, layout.chunk_counts, str(layout.path))
    names = [name for names in layout.declared for name in names]
    return _decode(layout, set(names), _depth_fills(names, layout.merged_header()))


def _read_layout(path: str | os.PathLike, max_pixels: int | None) -> _Layout:
    """The checked headers of an EXR (see :func:`read_exr`); nothing is decoded."""
    import OpenEXR

    path = Path(path)
    _check_readable(path)
    try:
        with open(path, "rb") as handle:
            start = handle.read(8)
    except OSError as error:
        raise PassError(f"{path}: cannot read it: {error.strerror or error}") from None
    if start[:4] != EXR_MAGIC:
        raise PassError(f"{path} is not an OpenEXR file (render to OpenEXR MultiLayer in Blender)")
    try:
        with OpenEXR.File(str(path), separate_channels=True, header_only=True) as exr:
            headers = [dict(part.header) for part in exr.parts]
            declared = [[str(c.name) for c in header.get("channels", [])] for header in headers]
            boxes = [_box(header["dataWindow"]) for header in headers]
            display = _box(headers[0].get("displayWindow", headers[0]["dataWindow"])) if headers else None
            chunk_counts = [int(header.get("chunkCount", 0)) for header in headers]
    except MemoryError:
        raise PassError(f"{path}: out of memory reading the header (damaged header?)") from None
    except Exception as error:  # noqa: BLE001 - whatever a damaged header makes OpenEXR (or us) raise
        raise PassError(f"{path}: cannot read it as OpenEXR (truncated or damaged header?): {_reason(error)}") from None
    if not headers:
        raise PassError(f"{path}: cannot read it as OpenEXR: no parts in the file")
    odd = next((name for names in declared for name in names if not name.isprintable()), None)
    if odd is not None:
        raise PassError(f"{path}: the channel name {odd!r} has control characters (damaged header?)")
    _check_deep(path, headers, len(start) == 8 and struct.unpack("<i", start[4:])[0] & _NON_IMAGE_FLAG)
    for header in headers[1:]:
        other = _box(header.get("displayWindow", header["dataWindow"]))
        if other != display:
            name = header.get("name", "a part")
            raise PassError(
                f"{path}: passes have different sizes: the display window of {str(headers[0].get('name', 'the first part'))!r} "
                f"is {_size(display)[0]}x{_size(display)[1]} but {str(name)!r}'s is {_size(other)[0]}x{_size(other)[1]}; "
                "render them together"
            )
    _check_views(path, headers, declared)
    windows = [_size(box) for box in boxes]
    values = sum(w * h * len(names) for (w, h), names in zip(windows, declared))
    layout = _Layout(path, headers, declared, boxes, display, chunk_counts, values)
    width, height = layout.size
    placed = width * height * sum(map(len, declared)) if any(box != display for box in boxes) else 0
    if max_pixels is not None and max(values, placed) > max_pixels:
        if placed > values:
            what, count = f"a display window of {width}x{height} pixels", placed
        else:
            (w, h), count = windows[0], values
            what = f"{w}x{h} pixels"
        raise PassError(
            f"{path}: declares {what} x {sum(map(len, declared))} channels = "
            f"{count / 1e9:.2f} G values ({count * 4 / 1e9:.1f} GB decoded), over the limit of "
            f"{max_pixels / 1e9:.2f} G; if the file is right, raise the limit (--max-pixels, max_pixels=)"
        )
    return layout


def _check_deep(path: Path, headers: list[dict], flagged: bool) -> None:
    """Refuse deep parts (their sample counts are not in the header: no limit can be checked)."""
    deep = [header for header in headers if "deep" in str(header.get("type", "")).lower()]
    if not deep and not flagged:
        return
    name = next((str(h["name"]) for h in deep if h.get("name")), None) if len(headers) > 1 else None
    what = f"its part {name!r} is" if name else "it is"
    raise PassError(f"{path}: {what} a deep image (several samples per pixel, not read); {_DEEP_HINT}")


def _decode(layout: _Layout, keep: set[str], fills: dict[str, float]) -> ExrContents:
    """Decode the file; keep the channels named in ``keep``, placed in the display window."""
    import OpenEXR

    path, values = layout.path, layout.values
    size = layout.size
    channels: dict[str, np.ndarray] = {}
    said: list[str] = []  # what OpenEXR printed meanwhile (it reports some failures only there)
    try:
        with _output_captured(said), OpenEXR.File(str(path), separate_channels=True) as exr:
            for part, box in zip(exr.parts, layout.boxes):
                for name, channel in part.channels.items():
                    if name in keep:
                        pixels = channel.pixels
                        if box != layout.display and pixels is not None:
                            pixels = _placed(pixels, box, layout.display, fills.get(name, 0.0))
                        channels[name] = pixels
    except MemoryError:
        raise PassError(_out_of_memory(path, size, values)) from None
    except Exception as error:  # noqa: BLE001
        if _is_memory_error(error):
            raise PassError(_out_of_memory(path, size, values)) from None
        raise PassError(f"{path}: cannot read it as OpenEXR (truncated or damaged file?): {_reason(error)}") from None
    expected = [name for names in layout.declared for name in names if name in keep]
    if set(expected) != set(channels):
        missing = set(expected) - set(channels)
        windows = [_size(box) for box in layout.boxes]
        if _is_memory_error(" ".join(said)) or _cannot_allocate(windows, layout.declared, missing):
            raise PassError(_out_of_memory(path, size, values))
        shown = sorted(missing)
        lost = ", ".join(shown[:3]) + (f" and {len(shown) - 3} more" if len(shown) > 3 else "")
        detail = next((line.strip() for line in said if line.strip()), "").removeprefix(f"{path}: ")
        raise PassError(
            f"{path}: the file is truncated or damaged (no pixel data for {lost}"
            f"{'; OpenEXR: ' + ' '.join(detail.split()) if detail else ''}); render or copy it again"
        )
    if said:  # the read went well: what was printed meanwhile (maybe not OpenEXR's) goes on to stderr
        with contextlib.suppress(Exception):
            sys.stderr.write("\n".join(said) + "\n")
    return ExrContents(channels, layout.merged_header(), size, layout.chunk_counts, str(path))


def _placed(pixels: np.ndarray, box, display, fill: float) -> np.ndarray:
    """``pixels`` (the data window ``box``) placed in a new array the size of ``display``."""
    x0, y0, x1, y1 = box
    dx0, dy0, dx1, dy1 = display
    dtype = np.float32 if pixels.dtype.kind == "f" else pixels.dtype
    out = np.full((dy1 - dy0 + 1, dx1 - dx0 + 1), fill if pixels.dtype.kind == "f" else 0, dtype=dtype)
    left, top, right, bottom = max(x0, dx0), max(y0, dy0), min(x1, dx1), min(y1, dy1)
    if left <= right and top <= bottom and pixels.shape == (y1 - y0 + 1, x1 - x0 + 1):
        out[top - dy0:bottom - dy0 + 1, left - dx0:right - dx0 + 1] = \
            pixels[top - y0:bottom - y0 + 1, left - x0:right - x0 + 1]
    elif pixels.shape != (y1 - y0 + 1, x1 - x0 + 1):  # subsampled: leave it as it is
        return pixels
    return out


def _depth_fills(names, header) -> dict[str, float]:
    """Background for the depth channels outside the data window: Blender's 1e10."""
    contents = ExrContents(dict.fromkeys(names), header, (0, 0), [])
    with contextlib.suppress(PassError):
        found, _ = _find_roles(contents, "", None, None)
        return {name: BACKGROUND_FILL for name in found.get("depth", [])}
    return {}


@contextlib.contextmanager
def _output_captured(lines: list[str]):
    """Collect what C/C++ code prints on file descriptors 1 and 2 meanwhile (OpenEXR reports
    some read failures only there, as text).  Main thread only: the descriptors belong to
    the whole process, so another thread's output would be taken too."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    try:
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
        saved = [os.dup(1), os.dup(2)]
    except (OSError, ValueError, AttributeError):
        yield
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            _flush_c_streams()
            for fd, copy in zip((1, 2), saved):
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            lines.extend(sink.read(64 * 1024).decode("utf-8", "replace").splitlines())


def _flush_c_streams() -> None:
    with contextlib.suppress(Exception):
        sys.stdout.flush()
        sys.stderr.flush()
    with contextlib.suppress(Exception):
        import ctypes

        ctypes.CDLL(None).fflush(None)  # C stdio buffers, where std::cout's text waits


def _cannot_allocate(windows, declared, missing) -> bool:
    """True if memory for a missing channel cannot be had now (OpenEXR then drops it silently)."""
    for (width, height), names in zip(windows, declared):
        if missing.intersection(names):
            try:
                np.empty((height, width), np.float32)
            except MemoryError:
                return True
    return False


def _check_readable(path: Path) -> None:
    """PassError unless ``path`` is an existing regular file (a FIFO would block, a device stream)."""
    import stat

    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise PassError(f"{path}: no such file") from None
    except NotADirectoryError:
        blocker = next((p for p in reversed(path.parents) if p.exists() and not p.is_dir()), path.parent)
        raise PassError(f"{path}: no such file ({blocker} is a file, not a folder)") from None
    except OSError as error:
        raise PassError(f"{path}: cannot read it: {error.strerror or error}") from None
    if stat.S_ISDIR(mode):
        raise PassError(f"{path} is a folder, not an EXR file")
    if not stat.S_ISREG(mode):
        kind = "a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "not a regular file"
        raise PassError(f"{path} is {kind}, not an EXR file: copy the frame to a file first")


def _box(box) -> tuple[int, int, int, int]:
    """A header's box2i as (x0, y0, x1, y1), inclusive; ValueError if it is empty."""
    (x0, y0), (x1, y1) = box
    result = int(x0), int(y0), int(x1), int(y1)
    _size(result)
    return result


def _size(box) -> tuple[int, int]:
    x0, y0, x1, y1 = box
    width, height = x1 - x0 + 1, y1 - y0 + 1
    if width < 1 or height < 1:
        raise ValueError(f"empty window {width}x{height}")
    return width, height


def _check_views(path: Path, headers: list[dict], declared: list[list[str]]) -> None:
    """Refuse multi-view (stereo) files: the parts or channels of two views share names."""
    views = []
    for header in headers:
        multi = header.get("multiView")
        if isinstance(multi, (list, tuple)) and len(multi) > 1:
            views = [str(v) for v in multi]
            break
        view = header.get("view")
        if view is not None and str(view) not in views:
            views.append(str(view))
    if len(views) > 1:
        raise PassError(
            f"{path}: holds {len(views)} views ({', '.join(views)}); toon-core reads single-view files: "
            "write each view to its own file (Blender: Output Properties ▸ Views ▸ Views Format: Individual)"
        )
    seen: set[str] = set()
    for names in declared:
        twice = seen.intersection(names)
        if twice:
            raise PassError(f"{path}: the channel {sorted(twice)[0]!r} appears in two parts (damaged file?)")
        seen.update(names)


def _is_memory_error(error: BaseException) -> bool:
    text = str(error).lower()
    return any(sign in text for sign in ("bad_alloc", "out of memory", "memoryerror", "unable to allocate",
                                         "cannot allocate"))


def _out_of_memory(path: Path, size: tuple[int, int], values: int) -> str:
    return (
        f"{path}: out of memory decoding {size[0]}x{size[1]} pixels ({values / 1e6:.0f} M values, "
        f"{values * 4 / 1e9:.1f} GB): close other programs, or process fewer frames at once (--jobs)"
    )


def _reason(error: BaseException) -> str:
    if isinstance(error, UnicodeDecodeError):
        return f"a name in its header is not UTF-8 text (byte 0x{error.object[error.start]:02x})"
    text = " ".join(str(error).split()) or "no detail"
    return text if isinstance(error, RuntimeError) else f"{type(error).__name__}: {text}"


def blender_layers(channel_names) -> dict[str, dict[str, str]]:
    """Blender view layers in a list of channel names: layer -> {"Depth.Z": full name, ...}.

    Names are ``<layer>.<pass>.<channel>`` (the layer may itself contain dots);
    only known pass names count, in file order.
    """
    known = {name for role in PASS_ROLES for name in (*role.blender_names, *role.file_output_names)}
    layers: dict[str, dict[str, str]] = {}
    for full in channel_names:
        pieces = full.rsplit(".", 2)
        if len(pieces) == 3:
            layer, pass_name, channel = pieces
        elif len(pieces) == 2:
            layer, (pass_name, channel) = "", pieces
        else:
            continue
        if pass_name in known:
            layers.setdefault(layer, {})[f"{pass_name}.{channel}"] = full
    return layers


def describe_roles(contents: ExrContents, *, layer: str | None = None, pass_map=None) -> dict[str, list[str]]:
    """Role -> channel names that :func:`read_passes` would use (roles found only)."""
    return _find_roles(contents, contents.path, layer, pass_map)[0]


def read_passes(
    path: str | os.PathLike,
    *,
    layer: str | None = None,
    pass_map: dict[str, str] | None = None,
    normal_space: str = "world",
    max_pixels: int | None = DEFAULT_MAX_PIXELS,
) -> Passes:
    """Read one frame's passes from a multilayer OpenEXR.

    Parameters
    ----------
    path : EXR file written by Blender 4.x or 5.x, or by any renderer with ``pass_map``.
    layer : view layer name; default the first in the file.
    pass_map : role -> channel name, e.g. ``{"depth": "Z", "normal": "N", "albedo": "albedo"}``.
        Roles: depth, normal, albedo, light, alpha, object_index, emission.  A name is a channel,
        or the prefix of ``.X/.Y/.Z`` or ``.R/.G/.B`` channels.  Roles not in the map
        are looked up under Blender's names.
    normal_space : "world" (Blender) or "camera" (+Z towards the viewer).
    max_pixels : largest decoded size accepted, in pixels x channels (None: no limit);
        checked from the header before any pixel is decoded.

    The file's ``worldToCamera`` and ``worldToNDC`` attributes, when present, become
    ``world_to_camera`` and ``world_to_ndc`` (a PassError if one is not a 4x4 matrix).
    Every problem with the file is a
    PassError naming it (see :func:`read_exr`).
    """
    layout = _read_layout(path, max_pixels)
    names = [name for part_names in layout.declared for name in part_names]
    outline = ExrContents(dict.fromkeys(names), layout.merged_header(), layout.size, layout.chunk_counts, str(path))
    found, layer_name = _find_roles(outline, str(path), layer, pass_map)
    missing = [role for role in REQUIRED_ROLES if role not in found]
    if missing:  # said from the header, before anything is decoded
        raise PassError(_missing_message(path, missing, outline, layer_name))
    matrix = _camera_matrix(path, outline.header.get("worldToCamera"))
    ndc = _camera_matrix(path, outline.header.get("worldToNDC"), "worldToNDC")
    # Only the channels of the roles found are kept, each freed once its role's array is built.
    keep = {name for channel_names in found.values() for name in channel_names}
    contents = _decode(layout, keep, {name: BACKGROUND_FILL for name in found["depth"]})
    _warn_lossy_half_depth(path, layout, contents.channels, found["depth"])
    arrays = _role_arrays(contents.channels, found)
    del contents
    _replace_bad_values(path, arrays)
    return Passes(
        depth=arrays["depth"],
        normal=arrays["normal"],
        albedo=arrays["albedo"],
        light=arrays.get("light"),
        alpha=arrays.get("alpha"),
        object_index=arrays.get("object_index"),
        emission=arrays.get("emission"),
        object_id=_object_id(arrays),
        material_id=arrays.get("material_id"),
        world_to_camera=matrix,
        world_to_ndc=ndc,
        normal_space=normal_space,
        source=str(path),
    )


def _object_id(arrays: dict[str, np.ndarray]) -> np.ndarray | None:
    """Object identity: Cryptomatte's (or a mapped channel), else the object index where pass indices
    are set (the rule of :func:`toon_core.passes.object_id_of`, which Passes applies)."""
    return object_id_of(arrays.get("object_id"), arrays.get("object_index"))


def _camera_matrix(path, value, name: str = "worldToCamera") -> np.ndarray | None:
    """The ``worldToCamera`` (or ``name``) attribute as a float32 4x4 matrix, or None; PassError if it is something else."""
    if value is None:
        return None
    try:
        matrix = np.asarray(value, dtype=np.float32)
    except (TypeError, ValueError):
        matrix = None
    if matrix is None or matrix.shape != (4, 4) or not np.isfinite(matrix).all():
        kind = "text" if isinstance(value, (str, bytes)) else f"{type(value).__name__}"
        raise PassError(
            f"{path}: its {name} attribute is {kind}, not a 4x4 matrix of numbers; "
            "write it as an m44f (toon_core.add_header_attributes) or remove it"
        )
    return matrix


def _find_roles(contents: ExrContents, path: str, layer: str | None, pass_map):
    names = list(contents.channels)
    layers = blender_layers(names)
    if layer is not None and layer not in layers:
        available = ", ".join(repr(name) for name in layers) or "none"
        raise PassError(f"{path}: no view layer named {layer!r}; layers in the file: {available}")
    layer_name = layer if layer is not None else next(iter(layers), None)
    blender = layers.get(layer_name, {})

    found: dict[str, list[str]] = {}
    for role in PASS_ROLES:
        # Render names first, then a compositor File Output node's (Depth.V, Alpha.V).
        spellings = [(name, role.suffixes) for name in role.blender_names]
        spellings += [(name, role.file_output_suffixes) for name in role.file_output_names]
        for pass_name, suffixes in spellings:
            keys = [f"{pass_name}.{suffix}" for suffix in suffixes]
            if all(key in blender for key in keys):
                found[role.name] = [blender[key] for key in keys]
                break
    light = tuple(found.pop(part, []) for part in LIGHT_PARTS)
    if light[0] or light[1]:
        found["light"] = light[0] + light[1]

    for role, kind in _ID_ROLES.items():  # Cryptomatte: [id, coverage] of each rank
        ranks = cryptomatte.find_rank_channels(names, contents.header, kind, layer=layer_name)
        if ranks:
            found[role] = [name for rank in ranks for name in rank]

    roles = PASSES_ROLES
    for role, name in (pass_map or {}).items():
        if role not in roles:
            raise PassError(f"pass map: unknown role {role!r}; roles are {', '.join(roles)}")
        ranks = cryptomatte.rank_channels(names, name) if role in _ID_ROLES else []
        found[role] = [c for rank in ranks for c in rank] or _mapped_channels(path, role, name, names)

    return found, layer_name


def _role_arrays(channels: dict[str, np.ndarray], found: dict[str, list[str]]) -> dict[str, np.ndarray]:
    """The pixels of each role found: one plane, or three stored channel by channel.

    Takes the channels out of ``channels`` as their last role is built, so that at
    most one role's worth of memory is held twice.
    """
    last_use = {name: role for role, channel_names in found.items() for name in channel_names}
    arrays = {}
    for role, channel_names in found.items():
        stack = [channels[name] for name in channel_names]
        if role in _ID_ROLES:  # one channel, or Cryptomatte ranks
            arrays[role] = (cryptomatte.top_ids(stack[0::2], stack[1::2]) if len(stack) > 1
                            else np.asarray(stack[0], dtype=np.float32))
        elif len(stack) == 1:
            arrays[role] = stack[0]
        else:  # channel by channel in memory, indexed as (H, W, 3)
            planes = np.empty((3, *stack[0].shape), np.float32)
            for index in range(3):
                planes[index] = stack[index]
                if len(stack) == 6:  # light: direct + indirect
                    planes[index] += stack[3 + index]
            arrays[role] = np.moveaxis(planes, 0, -1)
        del stack
        for name in channel_names:
            if last_use.get(name) == role:
                channels.pop(name, None)
    return arrays


def _replace_bad_values(path, arrays: dict[str, np.ndarray]) -> None:
    """NaN and inf: depth becomes background (1e10), other passes 0, said in one warning.

    Arrays are changed in place (they are this read's own); float16 planes become float32.
    """
    import warnings

    from ..errors import ToonWarning

    bad_roles, bad_pixels = [], 0
    for role, array in arrays.items():
        if role in _ID_ROLES or array.dtype.kind != "f":
            continue
        if array.dtype != np.float32:
            array = arrays[role] = np.asarray(array, np.float32)
        bad = ~np.isfinite(array)
        if not bad.any():
            continue
        if role == "depth":
            array[bad] = BACKGROUND_FILL
            continue
        array[bad] = 0.0
        bad_roles.append(role)
        bad_pixels = max(bad_pixels, int(np.count_nonzero(bad.any(axis=-1) if bad.ndim == 3 else bad)))
    if bad_roles:
        warnings.warn(ToonWarning(
            f"{path}: NaN or infinite values in {', '.join(bad_roles)} (up to {bad_pixels} pixel(s)): read as 0"))


def _warn_lossy_half_depth(path, layout: _Layout, channels: dict[str, np.ndarray], depth_names: list[str]) -> None:
    """One warning when depth is stored in half floats with a lossy compression (B44, DWA):
    Blender's background depth (1e10) is beyond half floats, and these compressions lose it."""
    import warnings

    from ..errors import ToonWarning

    for name in depth_names:
        if channels.get(name) is None or channels[name].dtype != np.float16:
            continue
        part = next(i for i, names in enumerate(layout.declared) if name in names)
        compression = str(layout.headers[part].get("compression", "")).rsplit(".", 1)[-1]
        kind = compression.removesuffix("_COMPRESSION")
        if kind in _LOSSY:
            warnings.warn(ToonWarning(
                f"{path}: depth is stored in half floats with {kind} (lossy) compression, which loses the "
                "background's depth and blurs edges: write depth as full float, or with ZIP or PIZ"))
            return


def _mapped_channels(path: str, role: str, name: str, names: list[str]) -> list[str]:
    if PASSES_ROLES.get(role, 1) == 1:
        if name in names:
            return [name]
    else:
        for suffixes in _VECTOR_SUFFIXES:
            candidates = [f"{name}.{s}" for s in suffixes]
            if all(c in names for c in candidates):
                return candidates
    shape = "a channel" if PASSES_ROLES.get(role, 1) == 1 else "a prefix of .X/.Y/.Z or .R/.G/.B channels"
    raise PassError(
        f"{path}: pass map {role}={name!r} matches nothing ({role} needs {shape}); "
        f"channels in the file: {', '.join(names)}"
    )


def _missing_message(path, missing, contents: ExrContents, layer_name) -> str:
    lines = []
    for role in missing:
        lines.append(f"{path}: no {role} pass. Enable it in Blender: {WHERE_TO_ENABLE[role]}.")
    shown = ", ".join(list(contents.channels)[:40]) or "no channels"
    if len(contents.channels) > 40:
        shown += f", ... ({len(contents.channels)} in all)"
    where = f" (view layer {layer_name!r})" if layer_name else ""
    lines.append(f"The file{where} has: {shown}.")
    lines.append(
        "For files from other renderers, name the channels with --pass ROLE=NAME "
        "(pass_map={'depth': 'Z', ...})."
    )
    return "\n".join(lines)


def write_passes(
    path: str | os.PathLike,
    passes: Passes,
    *,
    layer: str = "ViewLayer",
    layout: str = "blender5",
) -> Path:
    """Write passes as Blender would: ``layout`` "blender5" (a part per pass) or "blender4" (one part).

    Alpha becomes ``Combined.A`` (with RGB = albedo).  ``world_to_camera`` becomes the
    ``worldToCamera`` attribute.  Written atomically.
    """
    import OpenEXR

    if layout not in ("blender5", "blender4"):
        raise ValueError(f"layout must be 'blender5' or 'blender4', got {layout!r}")
    old = layout == "blender4"
    groups: list[tuple[str, dict[str, np.ndarray]]] = []

    def add(pass_5, pass_4, suffixes, array):
        pass_name = pass_4 if old else pass_5
        planes = [array] if array.ndim == 2 else [array[..., i] for i in range(array.shape[-1])]
        groups.append((
            f"{layer}.{pass_name}",
            {f"{layer}.{pass_name}.{s}": np.ascontiguousarray(p, dtype=np.float32) for s, p in zip(suffixes, planes)},
        ))

    if passes.alpha is not None:
        combined = np.concatenate([passes.albedo, passes.alpha[..., None]], axis=-1)
        add("Combined", "Combined", "RGBA", combined)
    add("Depth", "Depth", "Z", passes.depth)
    add("Normal", "Normal", "XYZ", passes.normal)
    add("Diffuse Color", "DiffCol", "RGB", passes.albedo)
    if passes.light is not None:
        add("Diffuse Direct", "DiffDir", "RGB", passes.light)
    if passes.object_index is not None:
        add("Object Index", "IndexOB", "X", passes.object_index)
    if passes.emission is not None:
        add("Emission", "Emit", "RGB", passes.emission)

    def header():
        h = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
        if passes.world_to_camera is not None:
            h["worldToCamera"] = np.asarray(passes.world_to_camera, dtype=np.float32)
        if passes.world_to_ndc is not None:
            h["worldToNDC"] = np.asarray(passes.world_to_ndc, dtype=np.float32)
        return h

    with atomic_path(path) as temporary:
        if old:
            merged = {name: plane for _, planes in groups for name, plane in planes.items()}
            OpenEXR.File(header(), merged).write(str(temporary))
        else:
            parts = [OpenEXR.Part(header(), planes, name=name) for name, planes in groups]
            OpenEXR.File(parts).write(str(temporary))
    return Path(path)


def add_header_attributes(path: str | os.PathLike, attributes: dict) -> Path:
    """Set header attributes (e.g. ``worldToCamera``, 4x4 arrays or strings) in every part of an EXR.

    The pixels are not decoded: the chunks are copied byte for byte and only the
    offset tables move (:mod:`toon_core.exr_header`).  The file is replaced
    atomically: on failure the original is untouched.
    """
    from .exr_header import with_attributes

    path = Path(path)
    contents = read_exr(path, header_only=True)  # clear errors for missing / non-EXR files
    data = path.read_bytes()
    edited = with_attributes(data, attributes, contents.chunk_counts)
    with atomic_path(path) as temporary:
        temporary.write_bytes(edited)
    return path
