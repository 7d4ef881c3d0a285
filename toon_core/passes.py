"""The render passes the styles are computed from.

All images are row 0 at the top (OpenEXR order), float32, shape (H, W) or
(H, W, 3).  Depth is planar camera depth (along the view axis) in scene units.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .camera import crop_world_to_ndc
from .colour import planar
from .errors import PassError
from .pass_roles import PASSES_ROLES

BACKGROUND_DEPTH = 1e9
"""Depth at or beyond this is background (Cycles and Workbench write 1e10)."""

NORMAL_SPACES = ("world", "camera")

IMAGE_FIELDS: dict[str, int] = PASSES_ROLES
"""Every per-pixel field of ``Passes`` and its channel count (1: (H, W), 3: (H, W, 3))."""


@dataclass(frozen=True, eq=False)
class Passes:
    """One frame's render passes.

    Parameters
    ----------
    depth : (H, W) array
        Planar camera depth in scene units.  NaN, inf, and values >= 1e9 are background.
    normal : (H, W, 3) array
        Surface normals, renormalised here to unit length (background stays 0).
        World space unless ``normal_space == "camera"`` (then X right, Y up,
        +Z towards the viewer, as Blender's and OpenGL's camera space).
    albedo : (H, W, 3) array
        Diffuse colour, linear.
    light : (H, W, 3) array, optional
        Diffuse light (direct plus indirect), linear.
    alpha : (H, W) array, optional
        Coverage in [0, 1]; where present, foreground is alpha >= 0.5.
    object_index : (H, W) array, optional
        Blender's object index pass (0 unless the user set pass indices).  Where it is
        not all 0 and no ``object_id`` is given, it is the object identity (see
        :func:`object_id_of`), as when read from an EXR.
    emission : (H, W, 3) array, optional
        Emitted light, linear; added to the lit colour (emission-only and unlit
        materials have no diffuse colour).
    object_id : (H, W) array, optional
        Object identity: equal values are the same object (e.g. from Cryptomatte;
        by default the object index where pass indices are set).  Values are labels,
        not quantities.
    material_id : (H, W) array, optional
        Material identity, as ``object_id``.
    world_to_camera : (4, 4) array, optional
        OpenEXR's ``worldToCamera``: row vectors, camera looks down +Z.
    world_to_ndc : (4, 4) array, optional
        OpenEXR's ``worldToNDC``: row vectors, then divide by w; x right and y down
        over [0, 1] of these passes (a crop gets its own, see :mod:`toon_core.camera`).

    The arrays given are never modified; they are converted to float32
    (copied only when needed) and NaN/inf are treated as background.
    """

    depth: np.ndarray
    normal: np.ndarray
    albedo: np.ndarray
    light: np.ndarray | None = None
    alpha: np.ndarray | None = None
    object_index: np.ndarray | None = None
    emission: np.ndarray | None = None
    object_id: np.ndarray | None = None
    material_id: np.ndarray | None = None
    world_to_camera: np.ndarray | None = None
    world_to_ndc: np.ndarray | None = None
    normal_space: str = "world"
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        where = f" in {self.source}" if self.source else ""
        depth = _as_float32("depth", self.depth, 2)
        height, width = depth.shape
        if height == 0 or width == 0:
            raise PassError(f"the image{where} is empty ({width}x{height} pixels)")
        converted = {"depth": depth}
        for role, channels in IMAGE_FIELDS.items():
            if role == "depth":
                continue
            ndim = 2 if channels == 1 else 3
            value = getattr(self, role)
            if value is None:
                continue
            value = _as_float32(role, value, ndim)
            if value.shape[:2] != (height, width):
                raise PassError(
                    f"passes{where} have different sizes: depth is {width}x{height} but "
                    f"{role} is {value.shape[1]}x{value.shape[0]}; render them together"
                )
            converted[role] = value
        identity = object_id_of(converted.get("object_id"), converted.get("object_index"))
        if identity is not None:
            converted["object_id"] = identity
        if self.normal_space not in NORMAL_SPACES:
            raise PassError(f"normal_space must be one of {NORMAL_SPACES}, got {self.normal_space!r}")
        converted["normal"] = _unit_normals(converted["normal"])
        for name in ("world_to_camera", "world_to_ndc"):
            if getattr(self, name) is not None:
                matrix = np.asarray(getattr(self, name), dtype=np.float32)
                if matrix.shape != (4, 4) or not np.isfinite(matrix).all():
                    raise PassError(f"{name} must be a finite 4x4 matrix, got shape {matrix.shape}")
                converted[name] = matrix
        for name, value in converted.items():
            object.__setattr__(self, name, value)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) in pixels."""
        return self.depth.shape

    @property
    def camera_known(self) -> bool:
        """True when normals can be put in camera space (needed for headlight shading)."""
        return self.normal_space == "camera" or self.world_to_camera is not None

    @cached_property
    def foreground(self) -> np.ndarray:
        """(H, W) bool: pixels covered by geometry.

        Where alpha exists, alpha >= 0.5; otherwise depth finite and below 1e9
        and a non-zero normal.  NaN and inf are background either way.
        """
        depth, alpha, normal = self.depth, self.alpha, self.normal
        height, width = depth.shape
        mask = np.empty((height, width), bool)
        rows = max(1, 32768 // max(width, 1))  # blocks of rows: the temporaries stay in cache
        for low in range(0, height, rows):
            block = slice(low, low + rows)
            part = np.less(depth[block], np.float32(BACKGROUND_DEPTH), out=mask[block])
            part &= np.isfinite(depth[block])
            if alpha is not None:
                part &= alpha[block] >= 0.5
            else:  # a non-zero normal
                part &= (normal[block, :, 0] != 0) | (normal[block, :, 1] != 0) | (normal[block, :, 2] != 0)
        mask.setflags(write=False)
        return mask

    def camera_normals(self) -> np.ndarray:
        """(H, W, 3) unit normals in camera space, +Z towards the viewer."""
        if self.normal_space == "camera":
            return self.normal
        if self.world_to_camera is None:
            raise PassError(
                "normals are in world space and the camera is unknown: the EXR has no "
                "worldToCamera attribute (render with blender_addon's pass writer, or "
                "choose shading 'scene' or 'flat')"
            )
        # Row vectors: n_cam = n_world @ M[:3, :3]; OpenEXR's camera looks down +Z,
        # so flip Z to get +Z towards the viewer.
        rotation = self.world_to_camera[:3, :3] * np.array([1, 1, -1], dtype=np.float32)
        return _unit_normals(self.normal @ rotation)

    @property
    def origin(self) -> tuple[int, int]:
        """(row, column) of the top-left pixel in the frame these passes were cropped from; (0, 0) if whole."""
        return self.__dict__.get("_origin", (0, 0))

    @property
    def frame(self) -> tuple[tuple[int, int], np.ndarray | None]:
        """((H, W), world_to_ndc) of the whole frame these passes were cropped from (their own if whole).

        Per-pixel camera rays computed from it and :attr:`origin` are the same bits
        in every crop of a frame.
        """
        return self.__dict__.get("_frame", (self.shape, self.world_to_ndc))

    def crop(self, rows: slice, cols: slice) -> "Passes":
        """The passes inside a rectangle (views, no copies)."""
        return _cropped(self, rows, cols)


def object_id_of(object_id: np.ndarray | None, object_index: np.ndarray | None) -> np.ndarray | None:
    """The object identity of a frame: ``object_id`` when given (Cryptomatte, a mapped channel),
    else the object index where pass indices are set (not all 0), else None (no object lines).

    The one rule for passes built in Python and passes read from an EXR."""
    if object_id is not None:
        return object_id
    if object_index is not None and np.any(object_index != 0):
        return np.asarray(object_index, dtype=np.float32)
    return None


def _cropped(passes: Passes, rows: slice, cols: slice) -> Passes:
    """A Passes over a sub-rectangle, sharing memory and skipping re-validation."""
    result = object.__new__(Passes)
    for name in IMAGE_FIELDS:
        value = getattr(passes, name)
        object.__setattr__(result, name, None if value is None else value[rows, cols])
    object.__setattr__(result, "world_to_camera", passes.world_to_camera)
    ndc = passes.world_to_ndc
    if ndc is not None:  # NDC [0, 1] spans the crop
        ndc = crop_world_to_ndc(ndc, passes.shape, rows, cols)
    object.__setattr__(result, "world_to_ndc", ndc)
    (row, col), height, width = passes.origin, *passes.shape
    result.__dict__["_origin"] = (row + rows.indices(height)[0], col + cols.indices(width)[0])
    result.__dict__["_frame"] = passes.frame
    object.__setattr__(result, "normal_space", passes.normal_space)
    object.__setattr__(result, "source", passes.source)
    if "foreground" in passes.__dict__:
        result.__dict__["foreground"] = passes.foreground[rows, cols]
    return result


def _as_float32(role: str, value, ndim: int) -> np.ndarray:
    array = np.asarray(value)
    if ndim == 3 and array.ndim == 3 and array.shape[-1] > 3:
        array = array[..., :3]
    if array.ndim != ndim or (ndim == 3 and array.shape[-1] != 3):
        wanted = "(H, W)" if ndim == 2 else "(H, W, 3)"
        raise PassError(f"{role} must have shape {wanted}, got {array.shape}")
    if not np.issubdtype(array.dtype, np.number):
        raise PassError(f"{role} must be numeric, got dtype {array.dtype}")
    return array.astype(np.float32, copy=False)


def _unit_normals(normal: np.ndarray) -> np.ndarray:
    """Normals scaled to unit length (stored channel by channel); zero, NaN and inf normals become 0."""
    squared = normal[..., 0] * normal[..., 0]
    squared += normal[..., 1] * normal[..., 1]
    squared += normal[..., 2] * normal[..., 2]
    length = np.sqrt(squared, out=squared)
    valid = np.isfinite(length) & (length > 1e-6)
    scale = np.divide(np.float32(1), length, out=np.zeros_like(length), where=valid)
    out = planar(normal.shape[:-1])
    for channel in range(3):
        np.multiply(normal[..., channel], scale, out=out[..., channel])
        out[..., channel][~valid] = 0  # NaN * 0 is NaN: clear explicitly
    return out
