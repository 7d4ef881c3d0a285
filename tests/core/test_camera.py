"""Camera algebra: world -> camera -> NDC, and depth at pixel centres back to positions."""

import math

import numpy as np
import pytest

from toon_core import camera

WIDTH, HEIGHT = 64, 48
FOV = 50.0


def blender_camera_to_world(location, yaw_degrees=20.0, pitch_degrees=75.0):
    """A Blender camera matrix (column vectors, looks down its -Z) tilted and turned."""
    pitch, yaw = math.radians(pitch_degrees), math.radians(yaw_degrees)
    rx = np.array([[1, 0, 0], [0, math.cos(pitch), -math.sin(pitch)], [0, math.sin(pitch), math.cos(pitch)]])
    rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ rx
    m[:3, 3] = location
    return m


CAMERA_TO_WORLD = blender_camera_to_world((1.5, -6.0, 2.0))


def pinhole_point(row, col, depth, *, camera_to_world=CAMERA_TO_WORLD, ortho_scale=None):
    """The world point at a pixel centre and planar depth, worked out independently (tan of the fov)."""
    if ortho_scale is None:
        focal = (WIDTH / 2) / math.tan(math.radians(FOV) / 2)
        x = (col + 0.5 - WIDTH / 2) / focal * depth
        y = (HEIGHT / 2 - row - 0.5) / focal * depth
    else:
        x = (col + 0.5 - WIDTH / 2) * ortho_scale / WIDTH
        y = (HEIGHT / 2 - row - 0.5) * ortho_scale / WIDTH
    return (camera_to_world @ np.array([x, y, -depth, 1.0]))[:3]


def matrices(kind="perspective", shift=(0.0, 0.0), skew=0.0, scale=1.0):
    if kind == "perspective":
        projection = camera.perspective_projection(WIDTH, HEIGHT, fov_degrees=FOV)
    else:
        projection = camera.orthographic_projection(WIDTH, HEIGHT, ortho_scale=4.0)
    projection = projection.copy()
    projection[0, 2] += 2 * shift[0] * (-1 if kind == "perspective" else 0)
    projection[1, 2] += 2 * shift[1] * (-1 if kind == "perspective" else 0)
    projection[0, 1] += skew
    camera_to_world = CAMERA_TO_WORLD.copy()
    camera_to_world[:3, :3] *= scale  # a scaled camera object renders the same
    return camera.openexr_matrices(camera_to_world, projection)


def depth_image(seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.5, 40.0, (HEIGHT, WIDTH)).astype(np.float32)


PIXELS = [(0, 0), (0, WIDTH - 1), (HEIGHT - 1, 0), (HEIGHT - 1, WIDTH - 1), (HEIGHT // 2, WIDTH // 2), (7, 41)]


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
@pytest.mark.parametrize("row, col", PIXELS)
def test_unprojected_depth_is_the_point_seen_at_the_pixel_centre(kind, row, col):
    world_to_camera, world_to_ndc = matrices(kind)
    depth = depth_image()
    world = camera.unproject_depth_to_world(depth, world_to_camera, world_to_ndc)
    expected = pinhole_point(row, col, float(depth[row, col]), ortho_scale=4.0 if kind != "perspective" else None)
    scale = np.linalg.norm(expected - CAMERA_TO_WORLD[:3, 3])
    assert np.linalg.norm(world[row, col] - expected) <= 1e-4 * scale


@pytest.mark.parametrize("variant", [
    dict(kind="perspective"),
    dict(kind="orthographic"),
    dict(kind="perspective", shift=(0.1, -0.05)),
    dict(kind="perspective", skew=0.2),  # the general (non-separable) solution
    dict(kind="perspective", scale=3.0),
])
def test_project_then_unproject_round_trips_every_pixel(variant):
    """A known world point projects to a pixel centre and depth; unprojecting them gives it back."""
    world_to_camera, world_to_ndc = matrices(**variant)
    depth = depth_image(1)
    world = camera.unproject_depth_to_world(depth, world_to_camera, world_to_ndc)
    ndc = camera.world_to_ndc_points(world, world_to_ndc)
    pixel = camera.ndc_to_pixel(ndc, depth.shape)
    rows, cols = np.mgrid[:HEIGHT, :WIDTH]
    np.testing.assert_allclose(pixel[..., 0], rows, atol=2e-3)
    np.testing.assert_allclose(pixel[..., 1], cols, atol=2e-3)
    cam = camera.world_to_camera_points(world, world_to_camera)
    np.testing.assert_allclose(cam[..., 2], depth, rtol=1e-4)
    # and forward from the world point: unprojecting its pixel and depth returns it
    again = camera.camera_to_world_points(camera.unproject_depth(cam[..., 2], world_to_camera, world_to_ndc),
                                          world_to_camera)
    distance = np.linalg.norm(world - CAMERA_TO_WORLD[:3, 3], axis=-1)
    assert np.all(np.linalg.norm(again - world, axis=-1) <= 1e-4 * distance)


def test_world_to_camera_is_left_handed_with_z_the_planar_depth():
    world_to_camera, _ = matrices()
    ahead = pinhole_point(HEIGHT // 2, WIDTH // 2, 10.0)
    right = pinhole_point(HEIGHT // 2, WIDTH - 1, 10.0)
    up = pinhole_point(0, WIDTH // 2, 10.0)
    cam = camera.world_to_camera_points(np.array([ahead, right, up]), world_to_camera)
    assert cam[0, 2] == pytest.approx(10.0, rel=1e-5)
    assert cam[1, 0] > 1 and cam[2, 1] > 1  # +X right, +Y up
    assert cam[1, 2] == pytest.approx(10.0, rel=1e-5) and cam[2, 2] == pytest.approx(10.0, rel=1e-5)


def test_ndc_y_runs_down_and_border_pixels_sit_half_a_pixel_in():
    _, world_to_ndc = matrices()
    top_left = camera.world_to_ndc_points(pinhole_point(0, 0, 5.0), world_to_ndc)
    bottom_right = camera.world_to_ndc_points(pinhole_point(HEIGHT - 1, WIDTH - 1, 5.0), world_to_ndc)
    np.testing.assert_allclose(top_left[:2], [0.5 / WIDTH, 0.5 / HEIGHT], atol=1e-6)
    np.testing.assert_allclose(bottom_right[:2], [1 - 0.5 / WIDTH, 1 - 0.5 / HEIGHT], atol=1e-6)


def test_orthographic_is_detected_and_its_rays_are_parallel():
    wc, wn = matrices("orthographic")
    assert camera.is_orthographic(wc, wn) and not camera.is_orthographic(*matrices())
    near = camera.unproject_depth(np.full((HEIGHT, WIDTH), 2.0, np.float32), wc, wn)
    far = camera.unproject_depth(np.full((HEIGHT, WIDTH), 20.0, np.float32), wc, wn)
    np.testing.assert_allclose(near[..., :2], far[..., :2], atol=1e-5)
    np.testing.assert_allclose(near[0, 1, 0] - near[0, 0, 0], 4.0 / WIDTH, rtol=1e-5)


def test_pixel_size_at_depth():
    a, b = camera.pixel_size_at_depth((HEIGHT, WIDTH), *matrices())
    assert b == 0 and a * 10 == pytest.approx(2 * 10 * math.tan(math.radians(FOV) / 2) / WIDTH, rel=1e-6)
    a, b = camera.pixel_size_at_depth((HEIGHT, WIDTH), *matrices("orthographic"))
    assert a == 0 and b == pytest.approx(4.0 / WIDTH, rel=1e-6)


def test_a_crop_unprojects_to_the_same_positions_as_the_whole():
    wc, wn = matrices(shift=(0.05, 0.02))
    depth = depth_image(2)
    whole = camera.unproject_depth(depth, wc, wn)
    rows, cols = slice(10, 31), slice(5, 60)
    cropped = camera.unproject_depth(depth[rows, cols], wc, camera.crop_world_to_ndc(wn, depth.shape, rows, cols))
    np.testing.assert_allclose(cropped, whole[rows, cols], rtol=1e-5, atol=1e-5)


def test_bad_matrices_are_refused():
    with pytest.raises(ValueError, match="4x4"):
        camera.unproject_depth(np.ones((2, 2)), np.eye(3), np.eye(4))


def test_world_to_ndc_goes_through_an_exr_and_crops_keep_it(tmp_path):
    import toon_core
    from toon_core.io.exr import add_header_attributes
    from toon_core.synthetic import still_life

    passes = still_life(64, 48)
    assert passes.world_to_ndc is not None
    path = toon_core.write_passes(tmp_path / "frame.exr", passes)
    back = toon_core.read_passes(path)
    np.testing.assert_array_equal(back.world_to_ndc, passes.world_to_ndc)
    crop = back.crop(slice(10, 30), slice(5, 50))
    assert crop.origin == (10, 5) and crop.frame[0] == (48, 64)
    np.testing.assert_allclose(camera.unproject_depth(crop.depth, crop.world_to_camera, crop.world_to_ndc),
                               camera.unproject_depth(back.depth, back.world_to_camera, back.world_to_ndc)[10:30, 5:50],
                               rtol=1e-5, atol=1e-4)
    add_header_attributes(path, {"worldToNDC": "not a matrix"})
    with pytest.raises(toon_core.PassError, match="worldToNDC attribute is text"):
        toon_core.read_passes(path)
