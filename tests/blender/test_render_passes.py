"""Real renders through bpy: blender_addon.render_passes writes what toon_core reads.

Small images, few samples: the whole file takes seconds per Blender version
(EEVEE's first shader compile on a fresh machine can add ~25 s).
"""

from __future__ import annotations

import math

import bpy
import numpy as np
import OpenEXR
import pytest
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Matrix, Vector

import toon_core
from blender_addon import render_passes
from blender_addon.render_passes import RenderSetupError
from toon_core.io.exr import blender_layers, describe_roles, read_exr

MARKER_INDEX = 7
MARKER_SIZE = 0.5
MARKER_DEPTH = 6.0
# Up and to the left of the view's centre, in Blender camera space (-Z forward).
MARKER_IN_CAMERA = Vector((-1.3, 0.9, -MARKER_DEPTH))
LAYER = "Ink Layer"


# --------------------------------------------------------------------------
# Scenes


def build_marker_scene(engine: str = "CYCLES", size=(96, 64)):
    """A tilted, shifted camera and one small cube up-left of the view's centre.

    The view layer is called "Ink Layer" and a second layer "Other" must not
    end up in the file.  Returns (scene, cube).
    """
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = engine
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.view_layers[0].name = LAYER
    scene.view_layers.new("Other")
    data = bpy.data.cameras.new("Camera")
    data.lens = 35.0
    data.shift_x = 0.08
    camera = bpy.data.objects.new("Camera", data)
    scene.collection.objects.link(camera)
    camera.location = (1.0, -7.0, 2.0)
    camera.rotation_euler = (math.radians(80.0), 0.0, math.radians(10.0))
    scene.camera = camera
    bpy.context.view_layer.update()
    bpy.ops.mesh.primitive_cube_add(size=MARKER_SIZE)
    cube = bpy.context.object
    cube.name = "Marker"
    cube.pass_index = MARKER_INDEX
    # Faces the camera: its front face is at planar depth MARKER_DEPTH - size / 2.
    cube.matrix_world = camera.matrix_world @ Matrix.Translation(MARKER_IN_CAMERA)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    scene.collection.objects.link(sun)
    sun.rotation_euler = (math.radians(30.0), 0.0, math.radians(20.0))
    bpy.context.view_layer.update()
    return scene, cube


def corners(obj) -> np.ndarray:
    return np.array([list(obj.matrix_world @ Vector(c)) for c in obj.bound_box])


def to_ndc(points, world_to_ndc) -> np.ndarray:
    """(N, 3) world points -> (N, 3) OpenEXR NDC (x right, y down) with the matrix's convention."""
    homogeneous = np.c_[points, np.ones(len(points))] @ world_to_ndc.astype(np.float64)
    return homogeneous[:, :3] / homogeneous[:, 3:]


def bounding_box(mask) -> tuple[int, int, int, int]:
    rows, columns = np.nonzero(mask)
    return rows.min(), rows.max(), columns.min(), columns.max()


def header_of_every_part(path):
    with OpenEXR.File(str(path), header_only=True) as exr:
        return [dict(part.header) for part in exr.parts]


def render_settings(scene) -> dict:
    """The user's settings render_passes must leave as they were."""
    render, image = scene.render, scene.render.image_settings
    layer = scene.view_layers[0]
    settings = {
        "file_format": image.file_format,
        "color_depth": image.color_depth,
        "color_mode": image.color_mode,
        "exr_codec": image.exr_codec,
        "compression": image.compression,
        "color_management": image.color_management,
        "filepath": render.filepath,
        "film_transparent": render.film_transparent,
        "use_sequencer": render.use_sequencer,
        "use_compositing": render.use_compositing,
        "samples": scene.cycles.samples,
        "resolution": (render.resolution_x, render.resolution_y, render.resolution_percentage),
        "cryptomatte_depth": layer.pass_cryptomatte_depth,
        "use_denoising": scene.cycles.use_denoising,
        "frame_current": scene.frame_current,
        "layer_use": [view_layer.use for view_layer in scene.view_layers],
    }
    if hasattr(image, "media_type"):
        settings["media_type"] = image.media_type
    for attribute, _, _ in render_passes.PASSES:
        settings[attribute] = getattr(layer, attribute)
    return settings


def set_user_settings(scene, file_format: str) -> None:
    """Settings a user might have that differ from everything the render needs."""
    render, image = scene.render, scene.render.image_settings
    if hasattr(image, "media_type"):
        image.media_type = "IMAGE"
    image.file_format = file_format
    if file_format == "PNG":
        image.color_depth, image.compression = "16", 30
    else:
        image.color_depth, image.exr_codec = "16", "PIZ"
    image.color_mode = "RGB"
    image.color_management = "OVERRIDE"
    render.filepath = "//renders/user_####"
    render.film_transparent = False
    render.use_sequencer = True
    render.use_compositing = True
    scene.cycles.samples = 37
    scene.cycles.use_denoising = True
    layer = scene.view_layers[0]
    for attribute in ("use_pass_normal", "use_pass_diffuse_color", "use_pass_object_index", "use_pass_z"):
        setattr(layer, attribute, False)
    scene.view_layers["Other"].use = False


@pytest.fixture(scope="module")
def marker_render(tmp_path_factory):
    """The marker scene rendered once with Cycles: (passes, exr path, facts about the scene)."""
    scene, cube = build_marker_scene()
    path = tmp_path_factory.mktemp("marker") / "marker.exr"
    written = render_passes.render_frame_passes(scene, path, samples=4, view_layer=LAYER)
    world_to_camera, world_to_ndc = render_passes.camera_matrices(scene)
    facts = {
        "size": (scene.render.resolution_x, scene.render.resolution_y),
        "centre": np.array(cube.matrix_world.translation),
        "corners": corners(cube),
        "camera_location": np.array(scene.camera.matrix_world.translation),
        "blender_view": world_to_camera_view(scene, scene.camera, cube.matrix_world.translation),
        "world_to_camera": world_to_camera,
        "world_to_ndc": world_to_ndc,
    }
    return toon_core.read_passes(written, layer=LAYER), written, facts


@pytest.fixture(scope="module")
def suzanne_render(tmp_path_factory, open_blend):
    scene = open_blend("suzanne")
    scene.render.resolution_x, scene.render.resolution_y = 80, 60
    path = tmp_path_factory.mktemp("suzanne") / "frames" / "suzanne_0001.exr"
    written = render_passes.render_frame_passes(scene, path, samples=2)
    return written, render_passes.camera_matrices(scene)


# --------------------------------------------------------------------------
# The file


def test_exr_holds_every_pass_toon_core_reads(suzanne_render):
    path, (world_to_camera, world_to_ndc) = suzanne_render
    assert path.name == "suzanne_0001.exr" and path.is_file()  # folders were created
    passes = toon_core.read_passes(path)
    for role in ("depth", "normal", "albedo", "light", "alpha", "object_index"):
        assert getattr(passes, role) is not None, role
        assert getattr(passes, role).shape[:2] == (60, 80), role
    roles = describe_roles(read_exr(path))
    assert len(roles["light"]) == 6  # Diffuse Direct and Indirect
    assert set(np.unique(passes.object_index)) == {0.0, 1.0, 2.0}  # background, Suzanne, floor
    foreground = passes.alpha >= 0.5
    assert 0.3 < foreground.mean() < 0.95  # the floor fills the lower part, the sky is empty
    assert np.all(passes.depth[passes.alpha == 1.0] < 100.0)  # depth is not anti-aliased: inside only
    assert np.all(passes.depth[passes.alpha == 0.0] >= 1e9)
    assert np.all(passes.object_index[passes.alpha == 0.0] == 0.0)
    np.testing.assert_array_equal(passes.world_to_camera, world_to_camera)
    for header in header_of_every_part(path):
        np.testing.assert_array_equal(header["worldToCamera"], world_to_camera)
        np.testing.assert_array_equal(header["worldToNDC"], world_to_ndc)
        assert header["compression"] == OpenEXR.NO_COMPRESSION  # read back fast (render_passes.PASSES_CODEC)


def test_only_the_chosen_view_layer_is_in_the_file(marker_render):
    _, path, _ = marker_render
    layers = blender_layers(read_exr(path, header_only=True).channels)
    assert list(layers) == [LAYER]
    assert "Object Index.X" in layers[LAYER] or "IndexOB.X" in layers[LAYER]


# --------------------------------------------------------------------------
# Camera matrices and orientation


def test_camera_matrices_follow_the_openexr_convention(marker_render):
    _, _, facts = marker_render
    world_to_camera = facts["world_to_camera"].astype(np.float64)
    assert world_to_camera.shape == (4, 4) and facts["world_to_camera"].dtype == np.float32
    rotation = world_to_camera[:3, :3]
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-6)
    assert np.linalg.det(rotation) == pytest.approx(-1.0, abs=1e-6)  # left-handed
    np.testing.assert_allclose(world_to_camera[:, 3], [0, 0, 0, 1], atol=1e-7)  # row vectors
    np.testing.assert_allclose(np.r_[facts["camera_location"], 1] @ world_to_camera, [0, 0, 0, 1], atol=1e-5)
    in_camera = np.r_[facts["centre"], 1] @ world_to_camera
    x, y, z = MARKER_IN_CAMERA
    np.testing.assert_allclose(in_camera[:3], [x, y, -z], atol=1e-4)  # +Z forward, +Y up
    # Blender's own projection (origin bottom-left) agrees once y is turned down.
    ndc = to_ndc(facts["centre"][None], facts["world_to_ndc"])[0]
    view = facts["blender_view"]
    assert ndc[0] == pytest.approx(view.x, abs=1e-5)
    assert ndc[1] == pytest.approx(1.0 - view.y, abs=1e-5)
    assert 0.0 < ndc[2] < 1.0


@pytest.mark.parametrize(
    "lens, size, pixel_aspect, sensor_fit, shift",
    [
        ("PERSP", (96, 64), (1.0, 1.0), "AUTO", (0.0, 0.0)),
        ("PERSP", (48, 96), (1.0, 1.0), "AUTO", (0.1, -0.2)),  # portrait
        ("PERSP", (96, 64), (2.0, 1.0), "VERTICAL", (0.0, 0.15)),
        ("PERSP", (96, 64), (1.0, 1.5), "HORIZONTAL", (-0.1, 0.0)),
        ("ORTHO", (64, 96), (1.0, 1.0), "AUTO", (0.05, 0.05)),
    ],
)
def test_world_to_ndc_agrees_with_blenders_camera_view(lens, size, pixel_aspect, sensor_fit, shift):
    scene, _ = build_marker_scene(size=size)
    scene.render.pixel_aspect_x, scene.render.pixel_aspect_y = pixel_aspect
    data = scene.camera.data
    data.type, data.sensor_fit = lens, sensor_fit
    data.shift_x, data.shift_y = shift
    _, world_to_ndc = render_passes.camera_matrices(scene)
    generator = np.random.default_rng(1)
    for _ in range(20):
        local = Vector((*generator.uniform(-2.0, 2.0, 2), -generator.uniform(1.0, 20.0)))
        point = scene.camera.matrix_world @ local
        ndc = to_ndc(np.array(point)[None], world_to_ndc)[0]
        view = world_to_camera_view(scene, scene.camera, point)  # origin bottom-left
        assert ndc[0] == pytest.approx(view.x, abs=1e-5)
        assert ndc[1] == pytest.approx(1.0 - view.y, abs=1e-5)


def test_world_to_ndc_puts_the_object_where_it_renders(marker_render):
    passes, _, facts = marker_render
    width, height = facts["size"]
    marker = passes.object_index == MARKER_INDEX
    assert marker.sum() > 20
    projected = to_ndc(facts["corners"], facts["world_to_ndc"])
    top, bottom = projected[:, 1].min() * height, projected[:, 1].max() * height
    left, right = projected[:, 0].min() * width, projected[:, 0].max() * width
    first_row, last_row, first_column, last_column = bounding_box(marker)
    # Pixel (r, c) covers [c, c + 1) x [r, r + 1) in NDC * size.
    assert abs(first_row + 0.5 - top) <= 1.0 and abs(last_row + 0.5 - bottom) <= 1.0
    assert abs(first_column + 0.5 - left) <= 1.0 and abs(last_column + 0.5 - right) <= 1.0
    # Coverage-weighted centre against the projected centre, to a fraction of a pixel.
    rows, columns = np.mgrid[0:height, 0:width] + 0.5
    weight = passes.alpha
    centre = to_ndc(facts["centre"][None], facts["world_to_ndc"])[0]
    assert (weight * columns).sum() / weight.sum() == pytest.approx(centre[0] * width, abs=0.35)
    assert (weight * rows).sum() / weight.sum() == pytest.approx(centre[1] * height, abs=0.35)
    assert_planar_front_face(passes.depth[marker & (passes.alpha > 0.999)], rtol=1e-4)


def assert_planar_front_face(depth, *, rtol):
    """Depth is planar: the cube's front face, which faces the camera, is at one depth.

    (As ray length it would grow towards the face's corners: ~5.96 at its centre.)
    """
    front = MARKER_DEPTH - MARKER_SIZE / 2
    assert depth.min() == pytest.approx(front, rel=rtol)
    on_front = np.isclose(depth, front, rtol=rtol)
    assert on_front.mean() > 0.5  # the side faces seen off-axis are farther


def test_world_to_ndc_for_an_orthographic_camera(out_dir):
    scene, cube = build_marker_scene(size=(64, 48))
    scene.camera.data.type = "ORTHO"
    scene.camera.data.ortho_scale = 7.0
    path = render_passes.render_frame_passes(scene, out_dir / "ortho.exr", samples=1, view_layer=LAYER)
    passes = toon_core.read_passes(path, layer=LAYER)
    _, world_to_ndc = render_passes.camera_matrices(scene)
    homogeneous = np.c_[corners(cube), np.ones(8)] @ world_to_ndc
    np.testing.assert_allclose(homogeneous[:, 3], 1.0, atol=1e-6)  # no perspective divide
    projected = homogeneous[:, :3]
    first_row, last_row, first_column, last_column = bounding_box(passes.object_index == MARKER_INDEX)
    assert abs(first_row + 0.5 - projected[:, 1].min() * 48) <= 1.0
    assert abs(last_row + 0.5 - projected[:, 1].max() * 48) <= 1.0
    assert abs(first_column + 0.5 - projected[:, 0].min() * 64) <= 1.0
    assert abs(last_column + 0.5 - projected[:, 0].max() * 64) <= 1.0
    assert sorted(p.name for p in out_dir.iterdir()) == ["ortho.exr"]  # no partial files left


def test_object_up_left_of_the_camera_is_top_left_in_every_pass(marker_render):
    passes, _, facts = marker_render
    width, height = facts["size"]
    masks = {
        "object index": passes.object_index == MARKER_INDEX,
        "alpha": passes.alpha >= 0.5,
        "depth": passes.depth < 100.0,
        "normal": np.linalg.norm(passes.normal, axis=-1) > 0.5,
        "diffuse colour": passes.albedo.sum(axis=-1) > 0.1,
    }
    for name, mask in masks.items():
        assert mask.any(), name
        first_row, last_row, first_column, last_column = bounding_box(mask)
        assert last_row < height / 2 and last_column < width / 2, f"{name} pass is not top-left"
    # Object Index is not anti-aliased: the two may differ on the outline only.
    differ = masks["alpha"] != masks["object index"]
    assert differ.sum() <= 0.15 * masks["object index"].sum()


# still_life.blend's poster image as seen: top-left red, top-right green,
# bottom-left blue, bottom-right yellow; UV (0, 0) is the image's bottom-left.
QUADRANTS = {(0, 1): (1, 0, 0), (1, 1): (0, 1, 0), (0, 0): (0, 0, 1), (1, 0): (1, 1, 0)}
POSTER_INDEX = 5


def test_texture_is_the_right_way_round(open_blend, out_dir):
    """Points of the poster land, through worldToNDC, on the colour its UVs give them."""
    scene = open_blend("still_life")
    width, height = 160, 120
    scene.render.resolution_x, scene.render.resolution_y = width, height
    path = render_passes.render_frame_passes(scene, out_dir / "still_life.exr", samples=2)
    passes = toon_core.read_passes(path)
    _, world_to_ndc = render_passes.camera_matrices(scene)
    poster = bpy.data.objects["Poster"]
    assert poster.pass_index == POSTER_INDEX
    # The plane's local corners (-1, -1) .. (1, 1) are UV (0, 0) .. (1, 1).
    uv = np.array([(u, v) for u in np.linspace(0.03, 0.97, 33) for v in np.linspace(0.03, 0.97, 33)])
    uv = uv[(np.abs(uv[:, 0] - 0.5) > 0.06) & (np.abs(uv[:, 1] - 0.5) > 0.06)]
    matrix = np.array(poster.matrix_world)
    local = np.c_[2.0 * uv - 1.0, np.zeros(len(uv)), np.ones(len(uv))]
    ndc = to_ndc((local @ matrix.T)[:, :3], world_to_ndc)
    columns, rows = (ndc[:, 0] * width).astype(int), (ndc[:, 1] * height).astype(int)
    inside = (columns >= 1) & (columns < width - 1) & (rows >= 1) & (rows < height - 1)
    palette = np.array(list(QUADRANTS.values()), dtype=np.float32)
    seen = {quadrant: 0 for quadrant in QUADRANTS}
    for (u, v), row, column in zip(uv[inside], rows[inside], columns[inside]):
        if not np.all(passes.object_index[row - 1 : row + 2, column - 1 : column + 2] == POSTER_INDEX):
            continue  # behind another object, or at the poster's edge
        quadrant = (int(u > 0.5), int(v > 0.5))
        colour = passes.albedo[row, column]
        nearest = int(np.argmin(np.linalg.norm(palette - colour, axis=1)))
        assert list(QUADRANTS)[nearest] == quadrant, (
            f"UV ({u:.2f}, {v:.2f}) at row {row}, column {column} is {colour}, "
            f"expected {QUADRANTS[quadrant]}"
        )
        seen[quadrant] += 1
    assert all(count >= 5 for count in seen.values()), seen


# --------------------------------------------------------------------------
# Settings


@pytest.mark.parametrize("user_format", ["PNG", "OPEN_EXR"])
def test_user_settings_are_restored_after_rendering(out_dir, user_format):
    scene, _ = build_marker_scene(size=(32, 24))
    set_user_settings(scene, user_format)
    scene.frame_set(5)
    before = render_settings(scene)
    assert before["file_format"] == user_format and before["use_pass_normal"] is False
    path = render_passes.render_frame_passes(scene, out_dir / "frame.exr", frame=2, samples=1)
    assert render_settings(scene) == before
    passes = toon_core.read_passes(path, layer=LAYER)  # the passes that were off are in the file
    assert passes.object_index is not None and passes.alpha.min() == 0.0
    assert read_exr(path, header_only=True).header["Frame"] == "002"


def test_settings_are_restored_when_the_render_fails(out_dir):
    scene, _ = build_marker_scene(size=(32, 24))
    set_user_settings(scene, "PNG")
    before = render_settings(scene)
    folder = out_dir / "a folder.exr"
    folder.mkdir()
    with pytest.raises(RenderSetupError, match="folder"):
        render_passes.render_frame_passes(scene, folder, frame=3, samples=1)
    assert render_settings(scene) == before


def test_temporary_settings_apply_inside_and_revert_on_error():
    scene, _ = build_marker_scene(size=(32, 24))
    set_user_settings(scene, "PNG")
    before = render_settings(scene)
    with pytest.raises(KeyError):
        with render_passes.temporary_pass_settings(scene, LAYER, samples=3) as layer:
            image = scene.render.image_settings
            assert layer.name == LAYER
            assert image.file_format == "OPEN_EXR_MULTILAYER" and image.color_depth == "32"
            assert image.color_mode == "RGBA" and image.exr_codec == render_passes.PASSES_CODEC == "NONE"
            assert scene.render.film_transparent and not scene.render.use_sequencer
            assert not scene.render.use_compositing
            assert scene.cycles.samples == 3 and not scene.cycles.use_denoising
            assert all(getattr(layer, attribute) for attribute, _, _ in render_passes.PASSES)
            assert [view_layer.use for view_layer in scene.view_layers] == [True, False]
            raise KeyError("the render failed")
    assert render_settings(scene) == before


def test_supersampling_renders_n_times_the_size_with_the_samples_divided(out_dir):
    scene, _ = build_marker_scene(size=(32, 24))
    set_user_settings(scene, "PNG")
    scene.render.resolution_percentage = 50
    before = render_settings(scene)
    path = render_passes.render_frame_passes(scene, out_dir / "ss.exr", samples=9, supersample=3,
                                             view_layer=LAYER, denoise_light=False)
    assert render_settings(scene) == before
    assert path.supersample == 3
    header = read_exr(path, header_only=True)
    assert header.size == (48, 36)  # 32x24 at 50 %, times 3
    assert header.header["toonSupersample"] == "3"
    assert header.header[f"cycles.{LAYER}.samples"] == "1"  # 9 / 3^2
    # the scene's own samples when none are given: 37 / 2^2, rounded
    path = render_passes.render_frame_passes(scene, out_dir / "ss2.exr", supersample=2,
                                             view_layer=LAYER, denoise_light=False)
    assert read_exr(path, header_only=True).header[f"cycles.{LAYER}.samples"] == "9"
    with pytest.raises(ValueError, match="supersample"):
        render_passes.render_frame_passes(scene, out_dir / "never.exr", supersample=0)
    assert render_settings(scene) == before


def test_enable_passes_reports_what_it_turned_on(empty_scene, eevee_engine):
    layer = empty_scene.view_layers[0]
    layer.use_pass_normal = False
    empty_scene.render.film_transparent = False
    empty_scene.render.engine = "CYCLES"
    turned_on = render_passes.enable_passes(empty_scene)
    assert "Normal" in turned_on and "Object Index" in turned_on and "Diffuse Indirect" in turned_on
    assert render_passes.FILM_TRANSPARENT in turned_on and "Combined" not in turned_on
    assert layer.use_pass_normal and layer.use_pass_object_index and empty_scene.render.film_transparent
    assert render_passes.enable_passes(empty_scene) == []

    layer.use_pass_object_index = False
    empty_scene.render.engine = eevee_engine
    assert render_passes.enable_passes(empty_scene, layer) == []  # EEVEE has no Object Index
    assert not layer.use_pass_object_index


# --------------------------------------------------------------------------
# Scenes that cannot work


def test_workbench_is_refused_with_what_to_change(out_dir):
    scene, _ = build_marker_scene(size=(32, 24))
    scene.render.engine = "BLENDER_WORKBENCH"
    before = render_settings(scene)
    with pytest.raises(RenderSetupError, match=r"Workbench.*Render Engine to Cycles or EEVEE"):
        render_passes.render_frame_passes(scene, out_dir / "never.exr")
    with pytest.raises(toon_core.ToonError):
        render_passes.check_scene(scene)
    assert render_settings(scene) == before
    assert list(out_dir.iterdir()) == []


def test_missing_or_wrong_camera_is_refused_with_what_to_change(out_dir):
    scene, cube = build_marker_scene(size=(32, 24))
    scene.camera = None
    with pytest.raises(RenderSetupError, match=r"no camera: add one and set it in Scene Properties ▸ Camera"):
        render_passes.render_frame_passes(scene, out_dir / "never.exr")
    with pytest.raises(RenderSetupError, match="Scene Properties ▸ Camera"):
        render_passes.camera_matrices(scene)
    scene.camera = cube
    with pytest.raises(RenderSetupError, match="not a camera"):
        render_passes.check_scene(scene)
    assert list(out_dir.iterdir()) == []


def test_unknown_view_layer_is_refused(out_dir):
    scene, _ = build_marker_scene(size=(32, 24))
    with pytest.raises(RenderSetupError, match="no view layer 'Paint'.*'Ink Layer'"):
        render_passes.render_frame_passes(scene, out_dir / "never.exr", view_layer="Paint")


# --------------------------------------------------------------------------
# EEVEE


def test_eevee_writes_the_passes_with_coverage(out_dir, eevee_engine):
    scene, cube = build_marker_scene(eevee_engine, size=(64, 48))
    render_passes.check_scene(scene)
    path = render_passes.render_frame_passes(scene, out_dir / "eevee.exr", samples=1)
    assert path.denoise_seconds == 0  # EEVEE's light is not path-traced: not denoised
    passes = toon_core.read_passes(path, layer=LAYER)
    assert passes.object_id is not None  # Cryptomatte: EEVEE renders it too
    assert passes.light is not None and passes.alpha is not None
    marker = passes.alpha >= 0.5
    # EEVEE's background depth is not Cycles' 1e10: coverage is what tells them apart.
    assert marker.sum() > 10 and np.all(passes.depth[~marker] > 50.0)
    _, world_to_ndc = render_passes.camera_matrices(scene)
    centre = to_ndc(np.array(cube.matrix_world.translation)[None], world_to_ndc)[0]
    rows, columns = np.nonzero(marker)
    assert columns.mean() + 0.5 == pytest.approx(centre[0] * 64, abs=0.75)
    assert rows.mean() + 0.5 == pytest.approx(centre[1] * 48, abs=0.75)
    assert_planar_front_face(passes.depth[passes.alpha > 0.999], rtol=2e-3)


# --------------------------------------------------------------------------
# Animation


def orbit_position(frame: int) -> np.ndarray:
    """turntable.blend: the camera starts at (0, -6, 1.2) and turns 15 degrees a frame about Z."""
    angle = math.radians(15.0 * (frame - 1))
    x, y, z = 0.0, -6.0, 1.2
    cos, sin = math.cos(angle), math.sin(angle)
    return np.array([x * cos - y * sin, x * sin + y * cos, z])


def camera_position(world_to_camera) -> np.ndarray:
    return np.linalg.inv(world_to_camera.astype(np.float64))[3, :3]


def test_frame_is_rendered_and_the_current_frame_restored(open_blend, out_dir):
    scene = open_blend("turntable")
    assert (scene.frame_start, scene.frame_end, scene.frame_current) == (1, 24, 1)
    scene.render.resolution_x, scene.render.resolution_y = 48, 36
    path = render_passes.render_frame_passes(scene, out_dir / "f7.exr", frame=7, samples=1)
    assert scene.frame_current == 1
    passes = toon_core.read_passes(path)
    np.testing.assert_allclose(camera_position(passes.world_to_camera), orbit_position(7), atol=1e-4)


def test_handler_saves_each_frame_of_an_animation(open_blend, out_dir):
    scene = open_blend("turntable")
    scene.render.resolution_x, scene.render.resolution_y = 48, 36
    scene.frame_start, scene.frame_end = 1, 3
    scene.cycles.samples = 1
    scene.render.filepath = str(out_dir / "beauty_####")
    image = scene.render.image_settings
    if hasattr(image, "media_type"):
        image.media_type = "IMAGE"
    image.file_format = "PNG"
    saved = []

    def save_passes(scene, *_):
        path = out_dir / f"passes_{scene.frame_current:04d}.exr"
        saved.append(render_passes.save_render_result_passes(scene, path))

    bpy.app.handlers.render_write.append(save_passes)
    try:
        assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    finally:
        bpy.app.handlers.render_write.remove(save_passes)
    assert [path.name for path in saved] == ["passes_0001.exr", "passes_0002.exr", "passes_0003.exr"]
    assert sorted(path.name for path in out_dir.glob("beauty_*")) == [f"beauty_000{f}.png" for f in (1, 2, 3)]
    assert image.file_format == "PNG"
    for frame, path in enumerate(saved, start=1):
        passes = toon_core.read_passes(path)
        assert passes.object_index is not None and passes.depth.shape == (36, 48)
        np.testing.assert_allclose(camera_position(passes.world_to_camera), orbit_position(frame), atol=1e-4)


# --------------------------------------------------------------------------
# The sample files


@pytest.mark.parametrize("name", ["suzanne", "still_life", "turntable"])
def test_sample_files_open_here_and_are_set_up_for_the_styles(open_blend, blend_files, name):
    assert (blend_files / f"{name}.blend").stat().st_size < 1024 * 1024
    scene = open_blend(name)
    assert bpy.data.version < (5, 0, 0), "saved by Blender 5.x: Blender 4.5 cannot open it"
    assert scene.render.engine == "CYCLES"
    assert (scene.render.resolution_x, scene.render.resolution_y) == (320, 240)
    render_passes.check_scene(scene)
    # Every pass the styles read is on; the files predate the Emission and
    # Cryptomatte passes, which render_frame_passes turns on for its render.
    newer = {"Emission", "Cryptomatte Object", "Cryptomatte Material"}
    assert set(render_passes.enable_passes(scene)) <= newer
    indices = [obj.pass_index for obj in scene.objects if obj.type == "MESH"]
    assert len(set(indices)) == len(indices) and 0 not in indices
    if name == "still_life":
        image = bpy.data.images["Quadrants"]
        assert image.packed_file is not None and tuple(image.size) == (64, 64)
    if name == "turntable":
        assert (scene.frame_start, scene.frame_end) == (1, 24)
