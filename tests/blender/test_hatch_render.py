"""Hatch on a real Cycles render: cross-hatching on a dark object, a clean single pattern on a lit floor.

One small scene (320x240, 16 samples) rendered once through
blender_addon.render_passes; a few seconds per Blender version.
"""

from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
from mathutils import Vector

import toon_core
from blender_addon import render_passes
from scene_kit import cycles_scene, principled_material, world
from toon_core import camera

from hatch_measures import off_lattice_share, stroke_directions, stroke_spacing

SIZE = (320, 240)
DARK_INDEX = 3


def material(name: str, grey: float):
    return principled_material(name, (grey, grey, grey), roughness=1.0)


def build_scene():
    """A lit grey floor (z = 0) and a dark block on it; the sun behind the camera's right shoulder."""
    scene = cycles_scene(SIZE)
    world("Black", (0, 0, 0))
    bpy.ops.mesh.primitive_plane_add(size=40.0, location=(0, 0, 0))
    floor = bpy.context.object
    floor.data.materials.append(material("Floor", 0.5))
    floor.pass_index = 1
    bpy.ops.mesh.primitive_cube_add(size=2.0, location=(0.0, 1.0, 1.0))
    block = bpy.context.object
    block.rotation_euler = (0, 0, math.radians(25))
    block.data.materials.append(material("Ink", 0.03))
    block.pass_index = DARK_INDEX
    data = bpy.data.cameras.new("Camera")
    data.lens = 35.0
    cam = bpy.data.objects.new("Camera", data)
    scene.collection.objects.link(cam)
    cam.location = (0.5, -8.0, 3.2)
    cam.rotation_euler = (Vector((0.0, 1.0, 0.6)) - cam.location).to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.data.energy = 4.0
    sun.data.angle = 0.0
    scene.collection.objects.link(sun)
    # from above, slightly behind the camera: the block's shadow falls behind it
    sun.rotation_euler = (math.radians(40), 0, math.radians(-15))
    bpy.context.view_layer.update()
    return scene


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    scene = build_scene()
    path = render_passes.render_frame_passes(scene, tmp_path_factory.mktemp("hatch") / "hatch.exr", samples=16)
    passes = toon_core.read_passes(path)
    rgba = toon_core.stylize(passes, "hatch")
    toon_core.write_image(tmp_path_factory.getbasetemp() / "hatch_render.png", rgba)
    return passes, 1.0 - rgba[..., 0]


def test_the_file_carries_the_camera_and_floor_depth_unprojects_onto_the_floor(rendered):
    passes, _ = rendered
    assert passes.world_to_camera is not None and passes.world_to_ndc is not None
    world = camera.unproject_depth_to_world(passes.depth, passes.world_to_camera, passes.world_to_ndc)
    floor = passes.foreground & (np.rint(passes.object_index) == 1)
    assert floor.mean() > 0.3
    distance = np.linalg.norm(world[floor] - np.linalg.inv(passes.world_to_camera)[3, :3], axis=-1)
    assert np.percentile(np.abs(world[floor][:, 2]) / distance, 99) < 2e-3  # z = 0, to a pixel's depth error


def region(mask: np.ndarray, shrink: float = 0.25):
    rows, cols = np.nonzero(mask)
    r0, r1, c0, c1 = rows.min(), rows.max(), cols.min(), cols.max()
    dr, dc = int((r1 - r0) * shrink), int((c1 - c0) * shrink)
    return slice(r0 + dr, r1 - dr), slice(c0 + dc, c1 - dc)


def test_the_dark_object_is_cross_hatched(rendered):
    passes, ink = rendered
    block = passes.foreground & (np.rint(passes.object_index) == DARK_INDEX)
    rows, cols = region(block)
    patch = ink[rows, cols]
    assert block[rows, cols].all() and patch.shape[0] >= 24 and patch.shape[1] >= 24
    assert patch.mean() >= 0.35  # dark tone, dark ink
    assert len(stroke_directions(patch)) >= 2, stroke_directions(patch)


def test_the_lit_floor_carries_one_clean_regular_pattern(rendered):
    """In tiles of the floor in front of the block: one direction, the spacing asked for, nothing off the lattice.

    (Tiles, because anchored strokes on a floor converge towards the vanishing
    point: parallel only locally.)
    """
    passes, ink = rendered
    floor = passes.foreground & (np.rint(passes.object_index) == 1)
    height, width = floor.shape
    spacing = toon_core.PRESETS["hatch"].spacing
    tile = 32
    measured = []
    for top in range(int(height * 0.7), height - tile - 2, tile // 2):
        for left in range(8, width - tile - 8, tile):
            rows, cols = slice(top, top + tile), slice(left, left + tile)
            assert floor[rows, cols].all()
            patch = ink[rows, cols]
            assert 0.03 < patch.mean() < 0.25  # a light tone
            measured.append((len(stroke_directions(patch)), stroke_spacing(patch), off_lattice_share(patch)))
    counts, spacings, strays = np.array(measured).T
    assert len(measured) >= 8
    assert np.all(counts == 1), measured
    assert np.all((spacings >= spacing / 1.6) & (spacings <= spacing * 1.6)), spacings
    assert strays.max() < 0.05, strays  # no stray curves or blobs between the strokes
