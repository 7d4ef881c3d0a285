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

_VECTOR_SUFFIXES = (("X", "Y", "Z"), ("R", "G", "B"))

_ID_ROLES = IDENTITY_ROLES
"""Identity roles (one plane each): from Cryptomatte, a pass_map channel, or the object index."""


DEFAULT_MAX_PIXELS = 2**30  # pixels x channels decoded at most by default: 1.07 G values, 4.3 GB as float32


@dataclass(frozen=True)
class ExrContents:
    """What an EXR holds: channels by full name (file order), headers merged, layer names."""

    channels: dict[str, np.ndarray]
    header: dict
    size: tuple[int, int]  # (width, height) of the first part
    chunk_counts: list[int]  # chunks of each part, in file order
    path: str = ""


def read_exr(path: str | os.PathLike, *, header_only: bool = False,
             max_pixels: int | None = DEFAULT_MAX_PIXELS) -> ExrContents:
    """Every channel of every part of an EXR file, by name.  Raises PassError on bad files.

    The headers are read and checked first: a file that is not a regular file
    (a folder, a FIFO, a device: never opened), unreadable, damaged (any
    exception from OpenEXR or from decoding its names), holding several views,
    or declaring more than ``max_pixels`` decoded values (pixels x channels,
    summed over parts; None for no limit) is refused with a one-line PassError
    before any pixel memory is allocated.  Running out of memory while decoding
    is reported as such, not as a damaged file.
    """
    import OpenEXR

    path = Path(path)
    _check_readable(path)
    try:
        with open(path, "rb") as handle:
            magic = handle.read(4)
    except OSError as error:
        raise PassError(f"{path}: cannot read it: {error.strerror or error}") from None
    if magic != EXR_MAGIC:
        raise PassError(f"{path} is not an OpenEXR file (render to OpenEXR MultiLayer in Blender)")
    try:
        with OpenEXR.File(str(path), separate_channels=True, header_only=True) as exr:
            headers = [dict(part.header) for part in exr.parts]
            declared = [[str(c.name) for c in header.get("channels", [])] for header in headers]
            windows = [_window(header["dataWindow"]) for header in headers]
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
    _check_views(path, headers, declared)
    values = sum(w * h * len(names) for (w, h), names in zip(windows, declared))
    if max_pixels is not None and values > max_pixels:
        width, height = windows[0]
        raise PassError(
            f"{path}: declares {width}x{height} pixels x {sum(map(len, declared))} channels = "
            f"{values / 1e9:.2f} G values ({values * 4 / 1e9:.1f} GB decoded), over the limit of "
            f"{max_pixels / 1e9:.2f} G; if the file is right, raise the limit (--max-pixels, max_pixels=)"
        )
    header: dict = {}
    for part_header in headers:
        for key, value in part_header.items():
            header.setdefault(key, value)
    size = windows[0]
    channels: dict[str, np.ndarray] = {}
    if header_only:
        for names in declared:
            channels.update(dict.fromkeys(names))
        return ExrContents(channels, header, size, chunk_counts, str(path))
    said: list[str] = []  # what OpenEXR printed meanwhile (it reports some failures only there)
    try:
        with _output_captured(said), OpenEXR.File(str(path), separate_channels=True) as exr:
            for part in exr.parts:
                for name, channel in part.channels.items():
                    channels[name] = channel.pixels
    except MemoryError:
        raise PassError(_out_of_memory(path, size, values)) from None
    except Exception as error:  # noqa: BLE001
        if _is_memory_error(error):
            raise PassError(_out_of_memory(path, size, values)) from None
        raise PassError(f"{path}: cannot read it as OpenEXR (truncated or damaged file?): {_reason(error)}") from None
    expected = [name for names in declared for name in names]
    if set(expected) != set(channels):
        missing = set(expected) - set(channels)
        if _is_memory_error(" ".join(said)) or _cannot_allocate(windows, declared, missing):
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
    return ExrContents(channels, header, size, chunk_counts, str(path))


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


def _window(box) -> tuple[int, int]:
    (x0, y0), (x1, y1) = box
    width, height = int(x1) - int(x0) + 1, int(y1) - int(y0) + 1
    if width < 1 or height < 1:
        raise ValueError(f"empty data window {width}x{height}")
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
    contents = read_exr(path, max_pixels=max_pixels)
    found, layer_name = _find_roles(contents, str(path), layer, pass_map)
    arrays = _role_arrays(contents, found)
    missing = [role for role in REQUIRED_ROLES if role not in arrays]
    if missing:
        raise PassError(_missing_message(path, missing, contents, layer_name))
    matrix = _camera_matrix(path, contents.header.get("worldToCamera"))
    ndc = _camera_matrix(path, contents.header.get("worldToNDC"), "worldToNDC")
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


def _role_arrays(contents: ExrContents, found: dict[str, list[str]]) -> dict[str, np.ndarray]:
    """The pixels of each role found: one plane, or three stored channel by channel."""
    arrays = {}
    for role, channel_names in found.items():
        stack = [contents.channels[name] for name in channel_names]
        if role == "light" and len(stack) == 6:
            arrays[role] = np.moveaxis(np.stack(stack[:3], axis=0) + np.stack(stack[3:], axis=0), 0, -1)
        elif role in _ID_ROLES:  # one channel, or Cryptomatte ranks
            arrays[role] = (cryptomatte.top_ids(stack[0::2], stack[1::2]) if len(stack) > 1
                            else np.asarray(stack[0], dtype=np.float32))
        elif len(stack) == 1:
            arrays[role] = stack[0]
        else:  # channel by channel in memory, indexed as (H, W, 3)
            arrays[role] = np.moveaxis(np.stack(stack, axis=0), 0, -1)
    return arrays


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
