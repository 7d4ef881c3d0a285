"""Analytic test scenes: passes ray-cast in NumPy, for trying styles without Blender.

``still_life(width, height)`` gives a floor, two spheres and a box lit by a sun,
seen by a camera at the origin looking down -Z (Blender's camera convention),
with every pass the styles use and the camera in ``world_to_camera``.
"""

from __future__ import annotations

import numpy as np

from .passes import Passes

BACKGROUND = np.float32(1e10)


def camera_rays(width: int, height: int, *, fov_degrees: float = 50.0) -> np.ndarray:
    """(H, W, 3) unit ray directions through pixel centres; row 0 is the top."""
    focal = (width / 2) / np.tan(np.radians(fov_degrees) / 2)
    x = (np.arange(width, dtype=np.float32) + 0.5 - width / 2) / focal
    y = (height / 2 - (np.arange(height, dtype=np.float32) + 0.5)) / focal
    rays = np.empty((height, width, 3), np.float32)
    rays[..., 0] = x[None, :]
    rays[..., 1] = y[:, None]
    rays[..., 2] = -1.0
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def pinhole_world_to_ndc(width: int, height: int, *, fov_degrees: float = 50.0) -> np.ndarray:
    """(4, 4) ``worldToNDC`` of :func:`camera_rays`' camera (at the origin, looking down -Z)."""
    from .camera import openexr_matrices, perspective_projection

    return openexr_matrices(np.eye(4), perspective_projection(width, height, fov_degrees=fov_degrees))[1]


def _sphere(rays, centre, radius):
    """Ray distance to a sphere (inf where missed) and the hit normals."""
    centre = np.asarray(centre, np.float32)
    b = rays @ centre
    disc = b * b - (centre @ centre - radius * radius)
    t = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0)), np.inf).astype(np.float32)
    t = np.where(t > 0, t, np.inf)
    with np.errstate(invalid="ignore"):  # a missed ray: 0 x inf, chosen away by the nearest hit
        normal = (rays * t[..., None] - centre) / radius
    return t, normal


def _box(rays, centre, half_size, angle_degrees):
    """Ray distance to a box rotated about Y, and the hit normals."""
    angle = np.radians(angle_degrees)
    rotation = np.array([[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]], np.float32)
    origin = -np.asarray(centre, np.float32) @ rotation  # camera origin in box space
    direction = rays @ rotation
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = 1.0 / direction
        t1 = (-np.asarray(half_size) - origin) * inverse
        t2 = (np.asarray(half_size) - origin) * inverse
    near = np.minimum(t1, t2)
    far = np.maximum(t1, t2)
    t_near = near.max(axis=-1)
    t_far = far.min(axis=-1)
    hit = (t_near <= t_far) & (t_far > 0)
    t = np.where(hit, t_near, np.inf).astype(np.float32)
    axis = near.argmax(axis=-1)
    local = np.zeros_like(direction)
    np.put_along_axis(local, axis[..., None], -np.sign(np.take_along_axis(direction, axis[..., None], -1)), -1)
    return t, local @ rotation.T


def _floor(rays, height, extent):
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(rays[..., 1] < 0, height / rays[..., 1], np.inf).astype(np.float32)
        point = rays * t[..., None]  # a ray that misses: 0 x inf, outside the floor either way
    inside = (np.abs(point[..., 0]) < extent) & (point[..., 2] > -extent * 2.5)
    t = np.where(inside, t, np.inf)
    normal = np.zeros_like(rays)
    normal[..., 1] = 1.0
    return t, normal


def still_life(width: int = 320, height: int = 240) -> Passes:
    """A floor, two spheres and a box under a sun; about 60% of the picture is foreground."""
    rays = camera_rays(width, height)
    objects = [
        (_floor(rays, -1.0, 3.2), (0.55, 0.55, 0.5)),
        (_sphere(rays, (-0.9, -0.2, -4.5), 0.8), (0.8, 0.2, 0.15)),
        (_sphere(rays, (0.2, 0.1, -6.5), 1.1), (0.2, 0.45, 0.8)),
        (_box(rays, (1.3, -0.45, -4.0), (0.5, 0.55, 0.5), 35.0), (0.9, 0.75, 0.2)),
    ]
    distance = np.full((height, width), np.inf, np.float32)
    normal = np.zeros((height, width, 3), np.float32)
    albedo = np.zeros((height, width, 3), np.float32)
    index = np.zeros((height, width), np.float32)
    for number, ((t, n), colour) in enumerate(objects, start=1):
        nearer = t < distance
        distance = np.where(nearer, t, distance)
        normal[nearer] = n[nearer]
        albedo[nearer] = colour
        index[nearer] = number
    hit = np.isfinite(distance)
    depth = np.where(hit, distance * -rays[..., 2], BACKGROUND).astype(np.float32)
    sun = np.array([0.4, 0.8, 0.45], np.float32)
    sun /= np.linalg.norm(sun)
    direct = np.maximum(normal @ sun, 0)[..., None] * np.float32(1.0)
    light = np.where(hit[..., None], direct + np.float32(0.08), 0).astype(np.float32) * np.ones(3, np.float32)
    world_to_camera = np.diag([1, 1, -1, 1]).astype(np.float32)  # camera at the origin, looking down -Z
    return Passes(
        depth=depth,
        normal=normal,
        albedo=albedo,
        light=light,
        alpha=hit.astype(np.float32),
        object_index=index,
        world_to_camera=world_to_camera,
        world_to_ndc=pinhole_world_to_ndc(width, height),
        source="synthetic still life",
    )


def sphere_on_floor(
    width: int = 480,
    height: int = 270,
    *,
    noise_seed: int | None = None,
    textured: bool = False,
    emissive: bool = False,
    object_ids: bool = True,
) -> Passes:
    """A white sphere resting on a floor under a sun, casting a hard shadow; red bounce light near it.

    noise_seed : None for noise-free light; else the light carries seeded noise
        like a 16-sample Cycles render (:func:`noisy_light`).
    textured : the floor's albedo is a checkerboard (squares of 0.25 scene units).
    emissive : a small emission-only sphere (no diffuse colour) floats on the left.
    object_ids : fill ``object_id`` (floor 1, sphere 2, emitter 3); the object index always.
    """
    rays = camera_rays(width, height)
    centre = np.array([0.0, -0.2, -5.0], np.float32)
    objects = [(_floor(rays, -1.0, 3.2), 1), (_sphere(rays, centre, 0.8), 2)]
    emitter_centre = np.array([-1.7, 0.3, -5.5], np.float32)
    if emissive:
        objects.append((_sphere(rays, emitter_centre, 0.35), 3))
    distance = np.full((height, width), np.inf, np.float32)
    normal = np.zeros((height, width, 3), np.float32)
    index = np.zeros((height, width), np.float32)
    for (t, n), number in objects:
        nearer = t < distance
        distance = np.where(nearer, t, distance)
        normal[nearer] = n[nearer]
        index[nearer] = number
    hit = np.isfinite(distance)
    point = rays * np.where(hit, distance, 0)[..., None]
    albedo = np.zeros((height, width, 3), np.float32)
    floor, ball, emitter = index == 1, index == 2, index == 3
    albedo[ball] = (0.8, 0.8, 0.8)
    if textured:
        checker = (np.floor(point[..., 0] / 0.25) + np.floor(point[..., 2] / 0.25)) % 2 == 0
        albedo[floor] = np.where(checker[floor, None], (0.75, 0.7, 0.6), (0.3, 0.35, 0.45))
    else:
        albedo[floor] = (0.6, 0.6, 0.55)
    sun = np.array([0.55, 0.7, 0.35], np.float32)
    sun /= np.linalg.norm(sun)
    direct = np.maximum(normal @ sun, 0)
    # the sphere's cast shadow on the floor: does the ray from the floor point to the sun hit it?
    offset = point - centre
    b = offset @ sun
    c = np.einsum("...i,...i->...", offset, offset) - 0.8 ** 2
    shadowed = floor & (b * b - c > 0) & (b < 0)
    direct[shadowed] = 0
    sky = np.array([0.10, 0.12, 0.17], np.float32)
    indirect = np.where(hit[..., None], sky, 0).astype(np.float32)
    contact = np.array([0.0, -1.0, -5.0], np.float32)
    near_ball = np.exp(-np.sum((point - contact) ** 2, axis=-1) / 0.5).astype(np.float32)
    indirect[floor] += near_ball[floor, None] * np.float32([0.30, 0.06, 0.04])  # red bounce
    direct_rgb = np.where(hit[..., None], direct[..., None] * np.float32([1.0, 0.97, 0.9]), 0).astype(np.float32)
    if noise_seed is None:
        light = direct_rgb + indirect
    else:
        light = noisy_light(direct_rgb, indirect, seed=noise_seed)
    emission = None
    if emissive:
        emission = np.zeros((height, width, 3), np.float32)
        emission[emitter] = (2.0, 0.9, 0.2)
        light[emitter] = 0  # no diffuse component: the diffuse passes are black there
    depth = np.where(hit, distance * -rays[..., 2], BACKGROUND).astype(np.float32)
    return Passes(
        depth=depth,
        normal=normal,
        albedo=albedo,
        light=light.astype(np.float32),
        alpha=hit.astype(np.float32),
        object_index=index,
        emission=emission,
        object_id=index.copy() if object_ids else None,
        world_to_camera=np.diag([1, 1, -1, 1]).astype(np.float32),
        source="synthetic sphere on a floor",
    )


def noisy_light(direct: np.ndarray, indirect: np.ndarray, *, seed: int,
                direct_noise: float = 0.02, indirect_noise: float = 0.4) -> np.ndarray:
    """(H, W, 3) direct + indirect light with path-tracing-like noise, seeded.

    Measured on still_life.blend at 480x270 (16 vs 1024 samples, Cycles): the
    direct light of a sun is nearly clean (relative error ~1-2 %), the indirect
    light has ~20 % median and ~40 % standard relative error, partly per
    channel (coloured speckle), with rare bright outliers.  Here: direct x
    (1 + N(0, direct_noise)); indirect x a mean-1 gamma factor, half shared by
    the channels and half per channel, with relative deviation ``indirect_noise``;
    one pixel in 2000 is a firefly (x 4).
    """
    rng = np.random.default_rng(seed)
    shape = direct.shape[:2]
    shape_k = 0.5 / indirect_noise ** 2  # two halves, each gamma(k)/k with variance 1/k
    shared = rng.gamma(shape_k, 1 / shape_k, shape)[..., None]
    own = rng.gamma(shape_k, 1 / shape_k, shape + (3,))
    factor = 0.5 * shared + 0.5 * own
    factor[rng.random(shape) < 1 / 2000] *= 4
    noisy = direct * (1 + rng.normal(0, direct_noise, shape))[..., None] + indirect * factor
    return np.maximum(noisy, 0).astype(np.float32)
