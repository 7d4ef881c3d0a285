"""Camera algebra in OpenEXR's conventions: world -> camera -> NDC, and depth back to positions.

Conventions (``ImfStandardAttributes.h``, as ``blender_addon.render_passes`` writes them):

``world_to_camera`` : (4, 4), row vectors, ``[x, y, z, 1] @ M``
    Camera space is left-handed: +X right, +Y up, +Z the viewing direction, so a
    point in front of the camera has z > 0 and z is its planar depth (the value
    Blender's Depth pass holds).
``world_to_ndc`` : (4, 4), row vectors, ``[x, y, z, 1] @ M`` then divide by the
    fourth component ``w``
    x runs right and y *down* over [0, 1]: pixel (row r, column c) of an H x W
    image covers ``[c/W, (c+1)/W] x [r/H, (r+1)/H]``, its centre is at
    ``((c + 0.5)/W, (r + 0.5)/H)``.  z is 0 at the clip start and 1 at the clip
    end; ``w`` is the planar depth for a perspective camera, 1 for an orthographic one.

Everything here is pure NumPy: matrices are float64 while they are combined,
per-pixel results float32.  :func:`unproject_depth` is the inverse of what the
pass writer stores: the camera-space point seen at each pixel centre at its depth.
"""

from __future__ import annotations

import numpy as np

# Clip space of an OpenGL projection (Blender's ``calc_matrix_camera``) -> OpenEXR NDC,
# column vectors: x' = (x/w + 1) / 2, y' = (1 - y/w) / 2, z' = (z/w + 1) / 2, w' = w.
CLIP_TO_NDC = np.array(
    [
        [0.5, 0.0, 0.0, 0.5],
        [0.0, -0.5, 0.0, 0.5],
        [0.0, 0.0, 0.5, 0.5],
        [0.0, 0.0, 0.0, 1.0],
    ]
)
FLIP_Z = np.diag([1.0, 1.0, -1.0, 1.0])
"""Blender / OpenGL camera space (right-handed, looks down -Z) <-> OpenEXR's (left-handed, +Z)."""


def _matrix(m, name: str) -> np.ndarray:
    m = np.asarray(m, dtype=np.float64)
    if m.shape != (4, 4) or not np.isfinite(m).all():
        raise ValueError(f"{name} must be a finite 4x4 matrix, got shape {m.shape}")
    return m


def openexr_matrices(camera_to_world, projection) -> tuple[np.ndarray, np.ndarray]:
    """``(world_to_camera, world_to_ndc)`` from a Blender camera, OpenEXR convention, float32.

    Parameters
    ----------
    camera_to_world : (4, 4), column vectors: Blender's ``camera.matrix_world``
        (camera looks down its -Z).  Any scale is removed: Blender renders through
        the camera's rotation and location only.
    projection : (4, 4), column vectors: the OpenGL projection of Blender's
        ``camera.calc_matrix_camera(...)`` (clip space in [-1, 1]^3).
    """
    camera_to_world = _matrix(camera_to_world, "camera_to_world").copy()
    projection = _matrix(projection, "projection")
    camera_to_world[:3, :3] /= np.linalg.norm(camera_to_world[:3, :3], axis=0)
    view = np.linalg.inv(camera_to_world)  # Blender camera space: -Z forward
    world_to_camera = FLIP_Z @ view
    world_to_ndc = CLIP_TO_NDC @ projection @ view
    return (
        np.ascontiguousarray(world_to_camera.T, dtype=np.float32),
        np.ascontiguousarray(world_to_ndc.T, dtype=np.float32),
    )


def perspective_projection(
    width: int, height: int, *, fov_degrees: float = 50.0, clip_start: float = 0.1,
    clip_end: float = 100.0,
) -> np.ndarray:
    """(4, 4) OpenGL projection (column vectors) of a centred pinhole camera.

    ``fov_degrees`` is the horizontal field of view across ``width`` square pixels.
    """
    aspect = width / height
    fx = 1.0 / np.tan(np.radians(fov_degrees) / 2)
    n, f = clip_start, clip_end
    return np.array([
        [fx, 0, 0, 0],
        [0, fx * aspect, 0, 0],
        [0, 0, (f + n) / (n - f), 2 * f * n / (n - f)],
        [0, 0, -1, 0],
    ], dtype=np.float64)


def orthographic_projection(
    width: int, height: int, *, ortho_scale: float = 4.0, clip_start: float = 0.1,
    clip_end: float = 100.0,
) -> np.ndarray:
    """(4, 4) OpenGL projection (column vectors) of an orthographic camera ``ortho_scale`` units wide."""
    aspect = width / height
    n, f = clip_start, clip_end
    sx = 2.0 / ortho_scale
    return np.array([
        [sx, 0, 0, 0],
        [0, sx * aspect, 0, 0],
        [0, 0, -2 / (f - n), -(f + n) / (f - n)],
        [0, 0, 0, 1],
    ], dtype=np.float64)


def camera_to_ndc(world_to_camera, world_to_ndc) -> np.ndarray:
    """(4, 4) float64, row vectors: OpenEXR camera space -> NDC (before the divide by w)."""
    return np.linalg.inv(_matrix(world_to_camera, "world_to_camera")) @ _matrix(world_to_ndc, "world_to_ndc")


def is_orthographic(world_to_camera, world_to_ndc) -> bool:
    """True when ``w`` does not depend on depth (an orthographic camera)."""
    q = camera_to_ndc(world_to_camera, world_to_ndc)
    return abs(q[2, 3]) <= 1e-9 * max(abs(q[3, 3]), 1e-30)


def transform_points(points, matrix) -> np.ndarray:
    """(..., 3) points @ a (4, 4) row-vector matrix, divided by w: (..., 3) float64."""
    points = np.asarray(points, dtype=np.float64)
    m = _matrix(matrix, "matrix")
    h = points @ m[:3] + m[3]
    return h[..., :3] / h[..., 3:]


def world_to_camera_points(points, world_to_camera) -> np.ndarray:
    """(..., 3) world points -> (..., 3) OpenEXR camera space (z is planar depth), float64."""
    return transform_points(points, world_to_camera)


def world_to_ndc_points(points, world_to_ndc) -> np.ndarray:
    """(..., 3) world points -> (..., 3) NDC after the divide (x right, y down in [0, 1]), float64."""
    return transform_points(points, world_to_ndc)


def ndc_to_pixel(ndc, shape: tuple[int, int]) -> np.ndarray:
    """(..., 2+) NDC -> (..., 2) (row, column) in pixels; pixel centres are whole numbers."""
    ndc = np.asarray(ndc, dtype=np.float64)
    height, width = shape
    return np.stack([ndc[..., 1] * height - 0.5, ndc[..., 0] * width - 0.5], axis=-1)


def crop_world_to_ndc(world_to_ndc, shape: tuple[int, int], rows: slice, cols: slice) -> np.ndarray:
    """(4, 4) float32: the NDC of a sub-rectangle, so [0, 1] spans the crop instead of the image.

    ``shape`` is the (H, W) of the whole image, ``rows`` and ``cols`` the crop.
    """
    height, width = shape
    r0, r1, _ = rows.indices(height)
    c0, c1, _ = cols.indices(width)
    h, w = max(r1 - r0, 1), max(c1 - c0, 1)
    # u' = (u * W - c0) / w: in homogeneous terms x' = x * W/w - w_h * c0/w.
    s = np.eye(4)
    s[0, 0], s[3, 0] = width / w, -c0 / w
    s[1, 1], s[3, 1] = height / h, -r0 / h
    return np.ascontiguousarray(_matrix(world_to_ndc, "world_to_ndc") @ s, dtype=np.float32)


def separable(world_to_camera, world_to_ndc) -> bool:
    """True for a camera without skew whose w does not depend on x and y (every usual camera).

    Then :func:`unprojection_coefficients` are per column (x) and per row (y).
    """
    q = camera_to_ndc(world_to_camera, world_to_ndc)
    scale = max(abs(q[0, 0]), abs(q[1, 1]), 1e-30)
    return max(abs(q[0, 3]), abs(q[1, 3]), abs(q[1, 0]), abs(q[0, 1])) <= 1e-12 * scale


def unprojection_steps(world_to_camera, world_to_ndc,
                       frame_shape: tuple[int, int]) -> tuple[float, float, float, float]:
    """For a :func:`separable` camera: how ``(ax, bx)`` change per column and ``(ay, by)`` per row.

    Exact constants of the frame (the coefficients are linear in the pixel
    position), so every crop of it uses the same numbers.
    """
    height, width = frame_shape
    q = camera_to_ndc(world_to_camera, world_to_ndc)
    return (q[2, 3] / (q[0, 0] * width), q[3, 3] / (q[0, 0] * width),
            q[2, 3] / (q[1, 1] * height), q[3, 3] / (q[1, 1] * height))


def unprojection_coefficients(shape: tuple[int, int], world_to_camera, world_to_ndc, *,
                              origin: tuple[int, int] = (0, 0), frame_shape: tuple[int, int] | None = None):
    """Per-pixel ``(ax, bx, ay, by)`` with camera-space x = depth * ax + bx and y = depth * ay + by.

    At each pixel centre of an (H, W) image.  The arrays broadcast to (H, W):
    (1, W) and (H, 1) for every usual camera (no skew), (H, W) in general.  float32.
    For a crop of a larger frame, give the frame's ``world_to_ndc``, its
    ``frame_shape`` and the crop's ``origin`` (row, column): the result is then the
    same bits as the frame's own coefficients at those pixels.

    Derivation: with Q = camera -> NDC (row vectors) and (u, v) the pixel centre's
    NDC, ``[x, y, d, 1] @ Q = (X, Y, Z, w)`` with u = X/w, v = Y/w is, for a known
    planar depth d, two linear equations in x and y whose coefficients depend on
    (u, v) only and whose right-hand side is linear in d; Cramer's rule solves them.
    """
    height, width = shape
    frame_height, frame_width = shape if frame_shape is None else frame_shape
    q = camera_to_ndc(world_to_camera, world_to_ndc)
    u = ((np.arange(origin[1], origin[1] + width) + 0.5) / frame_width)[None, :]
    v = ((np.arange(origin[0], origin[0] + height) + 0.5) / frame_height)[:, None]
    a11, a12 = q[0, 0] - u * q[0, 3], q[1, 0] - u * q[1, 3]
    a21, a22 = q[0, 1] - v * q[0, 3], q[1, 1] - v * q[1, 3]
    # right-hand sides: d * alpha + beta
    alpha1, beta1 = u * q[2, 3] - q[2, 0], u * q[3, 3] - q[3, 0]
    alpha2, beta2 = v * q[2, 3] - q[2, 1], v * q[3, 3] - q[3, 1]
    scale = max(abs(q[0, 0]), abs(q[1, 1]), 1e-30)
    if separable(world_to_camera, world_to_ndc):
        # No skew, w independent of x and y: the equations separate.
        coefficients = (alpha1 / a11, beta1 / a11, alpha2 / a22, beta2 / a22)
    else:
        det = a11 * a22 - a12 * a21
        coefficients = (
            (alpha1 * a22 - a12 * alpha2) / det,
            (beta1 * a22 - a12 * beta2) / det,
            (a11 * alpha2 - a21 * alpha1) / det,
            (a11 * beta2 - a21 * beta1) / det,
        )
    return tuple(np.asarray(c, dtype=np.float32) for c in coefficients)


def unproject_depth(depth: np.ndarray, world_to_camera, world_to_ndc) -> np.ndarray:
    """(H, W, 3) float32 camera-space positions seen at each pixel centre at its planar depth.

    Parameters
    ----------
    depth : (H, W) planar depth (camera-space z) in scene units, covering the whole
        NDC square of ``world_to_ndc`` (for a crop, see :func:`crop_world_to_ndc`).
    world_to_camera, world_to_ndc : (4, 4) row-vector matrices (module docstring).

    Works for perspective and orthographic cameras, with lens shift and any
    pixel aspect.  Background depths (huge, inf, NaN) give huge/non-finite positions.
    """
    depth = np.asarray(depth, dtype=np.float32)
    ax, bx, ay, by = unprojection_coefficients(depth.shape, world_to_camera, world_to_ndc)
    out = np.empty(depth.shape + (3,), np.float32)
    np.multiply(depth, ax, out=out[..., 0])
    out[..., 0] += bx
    np.multiply(depth, ay, out=out[..., 1])
    out[..., 1] += by
    out[..., 2] = depth
    return out


def camera_to_world_points(points, world_to_camera) -> np.ndarray:
    """(..., 3) OpenEXR camera-space points -> world, float32."""
    inverse = np.linalg.inv(_matrix(world_to_camera, "world_to_camera"))
    points = np.asarray(points, dtype=np.float32)
    out = points @ inverse[:3, :3].astype(np.float32)
    out += inverse[3, :3].astype(np.float32)
    return out


def unproject_depth_to_world(depth: np.ndarray, world_to_camera, world_to_ndc) -> np.ndarray:
    """(H, W, 3) float32 world positions seen at each pixel centre at its planar depth."""
    return camera_to_world_points(unproject_depth(depth, world_to_camera, world_to_ndc), world_to_camera)


def pixel_size_at_depth(shape: tuple[int, int], world_to_camera, world_to_ndc) -> tuple[float, float]:
    """``(a, b)``: the width of one pixel in scene units at planar depth d is ``a * d + b``.

    Measured at the image centre: a > 0, b = 0 for a perspective camera; a = 0, b > 0
    for an orthographic one.
    """
    height, width = shape
    q = camera_to_ndc(world_to_camera, world_to_ndc)
    # d(u)/d(x) at fixed depth: u = (x q00 + ...)/w; one pixel is 1/W in u.
    if is_orthographic(world_to_camera, world_to_ndc):
        return 0.0, float(abs(q[3, 3] / q[0, 0]) / width)
    return float(abs(q[2, 3] / q[0, 0]) / width), 0.0
