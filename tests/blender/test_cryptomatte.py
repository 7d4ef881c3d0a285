"""Object and material identity from Cryptomatte in real renders (Blender 4.5 and 5.x), and emission.

A sphere resting on a floor (touching: depth does not jump at the contact),
no pass indices set (the object index pass is 0 everywhere), and a glowing
cube with an emission-only material.
"""

from __future__ import annotations

import json
import math
import struct

import bpy
import numpy as np
import pytest

import toon_core
from blender_addon import render_passes
from scene_kit import node_material
from toon_core.io.exr import read_exr

SIZE = (128, 96)


def material(name, colour, *, emission=False):
    mat = node_material(name)
    nodes = mat.node_tree.nodes
    if emission:
        for node in list(nodes):
            if node.type == "BSDF_PRINCIPLED":
                nodes.remove(node)
        glow = nodes.new("ShaderNodeEmission")
        glow.inputs["Color"].default_value = (*colour, 1.0)
        output = next(n for n in nodes if n.type == "OUTPUT_MATERIAL")
        mat.node_tree.links.new(glow.outputs[0], output.inputs["Surface"])
    else:
        next(n for n in nodes if n.type == "BSDF_PRINCIPLED").inputs["Base Color"].default_value = (*colour, 1)
    return mat


@pytest.fixture(scope="module")
def contact(tmp_path_factory):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.render.resolution_x, scene.render.resolution_y = SIZE
    grey = material("Grey", (0.8, 0.8, 0.8))
    bpy.ops.mesh.primitive_plane_add(size=20)
    bpy.context.object.name = "Floor"
    bpy.context.object.data.materials.append(grey)
    bpy.ops.mesh.primitive_uv_sphere_add(location=(0, 0, 1), segments=48, ring_count=24)
    bpy.ops.object.shade_smooth()
    bpy.context.object.name = "Ball"
    bpy.context.object.data.materials.append(grey)  # the same material as the floor
    bpy.ops.mesh.primitive_cube_add(location=(-2.2, 1.0, 0.5), scale=(0.5, 0.5, 0.5))
    bpy.context.object.name = "Lamp"
    bpy.context.object.data.materials.append(material("Glow", (1.0, 0.5, 0.1), emission=True))
    bpy.ops.object.light_add(type="SUN", rotation=(math.radians(40), 0, math.radians(30)))
    bpy.ops.object.camera_add(location=(0, -6.5, 1.6), rotation=(math.radians(86), 0, 0))
    scene.camera = bpy.context.object
    assert all(obj.pass_index == 0 for obj in scene.objects)
    path = render_passes.render_frame_passes(
        scene, tmp_path_factory.mktemp("crypto") / "contact.exr", samples=4, denoise_light=False
    )
    return scene, path


def manifest_ids(path, kind):
    """name -> float32 id from the file's Cryptomatte manifest (hex of the hash's bits)."""
    header = read_exr(path, header_only=True).header
    key = next(k for k, v in header.items() if k.endswith("/name") and v.endswith(kind))
    manifest = json.loads(header[key.replace("/name", "/manifest")])
    return {name: struct.unpack("<f", struct.pack("<I", int(value, 16)))[0] for name, value in manifest.items()}


def pixel_of(scene, obj_location):
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    ndc = world_to_camera_view(scene, scene.camera, Vector(obj_location))
    return int((1 - ndc.y) * SIZE[1]), int(ndc.x * SIZE[0])


def test_touching_objects_get_different_ids_with_no_pass_indices(contact):
    scene, path = contact
    passes = toon_core.read_passes(path)
    assert passes.object_index is not None and not passes.object_index.any()  # no pass indices set
    ids = passes.object_id
    assert ids is not None and ids.dtype == np.float32 and ids.shape == SIZE[::-1]
    expected = manifest_ids(path, "CryptoObject")
    ball, floor = pixel_of(scene, (0, 0, 1)), pixel_of(scene, (2.0, 0, 0))
    assert ids[ball] == np.float32(expected["Ball"])
    assert ids[floor] == np.float32(expected["Floor"])
    assert ids[pixel_of(scene, (-2.2, 1.0, 0.5))] == np.float32(expected["Lamp"])
    # Every foreground pixel belongs to one of the three, the background to none.
    fg = passes.foreground
    known = np.isin(ids, np.float32([expected["Ball"], expected["Floor"], expected["Lamp"]]))
    assert known[fg].mean() > 0.999
    assert np.all(ids[~(passes.alpha > 0)] == 0)


def test_material_ids_follow_the_materials(contact):
    scene, path = contact
    passes = toon_core.read_passes(path)
    materials = passes.material_id
    assert materials is not None
    ball, floor, lamp = (pixel_of(scene, p) for p in ((0, 0, 1), (2.0, 0, 0), (-2.2, 1.0, 0.5)))
    assert materials[ball] == materials[floor]  # one material
    assert materials[lamp] != materials[ball]
    assert materials[lamp] == np.float32(manifest_ids(path, "CryptoMaterial")["Glow"])


def test_the_contact_of_ball_and_floor_is_an_outer_line(contact):
    """Where the ball and the cube meet the floor (both sides foreground) is inked as outer line."""
    scene, path = contact
    passes = toon_core.read_passes(path)
    ids, fg = passes.object_id, passes.foreground
    expected = manifest_ids(path, "CryptoObject")
    standing = np.float32([expected["Ball"], expected["Lamp"]])
    floor = np.float32(expected["Floor"])
    contact_pixels = np.zeros_like(fg)
    # ball or cube above the floor they stand on (the cube's whole lower edge touches it)
    down = np.isin(ids[:-1], standing) & (ids[1:] == floor) & fg[:-1] & fg[1:]
    contact_pixels[:-1] |= down
    assert contact_pixels.sum() >= 10
    params = toon_core.ToonParams(debug=True, antialias=False, inner_lines=False)

    def red_fraction(picture):
        red = (picture[..., 0] > 0.9) & (picture[..., 1] < 0.1) & (picture[..., 2] < 0.1)
        grown = red.copy()
        grown[1:] |= red[:-1]
        grown[:-1] |= red[1:]
        return grown[contact_pixels].mean()

    with_ids = red_fraction(toon_core.stylize(passes, params))
    without = red_fraction(toon_core.stylize(passes, params.replace(object_lines=False)))
    assert with_ids >= 0.9, with_ids
    print(f"contact inked: {with_ids:.3f} with object lines, {without:.3f} without")
    assert without < with_ids - 0.2


def test_the_emission_pass_is_read(contact):
    scene, path = contact
    names = read_exr(path, header_only=True).channels
    pass_name = "Emission" if bpy.app.version >= (5, 0, 0) else "Emit"
    assert {f"ViewLayer.{pass_name}.{c}" for c in "RGB"} <= set(names)
    passes = toon_core.read_passes(path)
    lamp = pixel_of(scene, (-2.2, 1.0, 0.5))
    assert passes.emission is not None
    np.testing.assert_allclose(passes.emission[lamp], (1.0, 0.5, 0.1), rtol=0.05)
    assert not passes.albedo[lamp].any()  # no diffuse colour: the emission pass is all it has
    assert passes.emission[pixel_of(scene, (0, 0, 1))].max() == 0
