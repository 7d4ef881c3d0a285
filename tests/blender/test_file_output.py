"""EXRs written by Blender's own compositor File Output node are read without --pass (4.5 and 5.x).

A File Output node (multilayer OpenEXR) gets the Render Layers' passes as
inputs, named as Blender names the sockets, so its channels are ``Depth.V``,
``Alpha.V``, ``Normal.X``, ``Diffuse Color.R`` (4.x ``DiffCol.R``),
``Object Index.V`` (4.x ``IndexOB.V``), with no view layer prefix; 5.x writes
a part per input, 4.5 one part.  ``toon_core.read_passes`` reads them by
itself, and they hold the same pixels as the passes ``render_frame_passes``
writes from the same render.
"""

from __future__ import annotations

import bpy
import numpy as np
import pytest

import toon_core
from blender_addon import render_passes
from scene_kit import compositor_tree
from toon_core.io.exr import read_exr

V5 = bpy.app.version >= (5, 0, 0)
SIZE = (64, 48)


def scene_with_file_output(folder):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 4
    scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = SIZE
    scene.render.film_transparent = True
    bpy.ops.mesh.primitive_uv_sphere_add(location=(0, 0, 0))
    bpy.context.object.pass_index = 3
    bpy.ops.mesh.primitive_cube_add(location=(1.6, 1.5, 0), scale=(0.5, 0.5, 0.5))
    bpy.context.object.pass_index = 5
    bpy.ops.object.light_add(type="SUN", rotation=(0.6, 0.2, 0.4))
    bpy.ops.object.camera_add(location=(0, -6, 0), rotation=(1.5708, 0, 0))
    scene.camera = bpy.context.object
    render_passes.enable_passes(scene)

    tree = compositor_tree(scene, "Comp", cleared=True)
    layers = tree.nodes.new("CompositorNodeRLayers")
    output = tree.nodes.new("CompositorNodeOutputFile")
    output.format.file_format = "OPEN_EXR_MULTILAYER"
    if V5:
        output.directory, output.file_name = str(folder) + "/", "passes"
        output.format.media_type = "MULTI_LAYER_IMAGE"
        output.format.file_format = "OPEN_EXR_MULTILAYER"
    else:
        output.base_path = str(folder / "passes_")
        output.layer_slots.clear()
    output.format.color_depth = "32"
    wanted = {"Depth", "Alpha", "Normal", "Object Index", "IndexOB", "Diffuse Color", "DiffCol",
              "Diffuse Direct", "DiffDir", "Diffuse Indirect", "DiffInd", "Emission", "Emit"}
    names = []
    for socket in layers.outputs:
        if not socket.enabled or socket.name not in wanted:
            continue
        if V5:
            kind = {"VALUE": "FLOAT", "VECTOR": "VECTOR"}.get(socket.type, "RGBA")
            output.file_output_items.new(kind, socket.name)
        else:
            output.layer_slots.new(socket.name)
        tree.links.new(socket, output.inputs[socket.name])
        names.append(socket.name)
    scene.render.use_compositing = True
    return scene, names


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    folder = tmp_path_factory.mktemp("file_output")
    scene, names = scene_with_file_output(folder)
    assert bpy.ops.render.render() == {"FINISHED"}
    files = sorted(folder.glob("passes*.exr"))
    assert len(files) == 1, files
    # The same scene through render_frame_passes (its own settings, the same samples and seed).
    reference = render_passes.render_frame_passes(scene, folder / "reference.exr", denoise_light=False)
    return files[0], reference, names


def test_the_file_output_names_are_blenders_own(written):
    path, _, names = written
    channels = set(read_exr(path, header_only=True).channels)
    assert {"Depth.V", "Alpha.V", "Normal.X", "Normal.Y", "Normal.Z"} <= channels
    index = "Object Index" if V5 else "IndexOB"
    colour = "Diffuse Color" if V5 else "DiffCol"
    assert f"{index}.V" in channels and f"{colour}.R" in channels
    assert not any(name.startswith("ViewLayer.") for name in channels)  # no view layer prefix
    assert len(names) == 8


def test_read_passes_finds_every_role_without_a_pass_map(written):
    path, reference_path, _ = written
    passes = toon_core.read_passes(path)
    reference = toon_core.read_passes(reference_path)
    assert passes.depth.shape == SIZE[::-1]
    for role in ("depth", "normal", "albedo", "light", "alpha", "object_index", "emission"):
        ours, theirs = getattr(passes, role), getattr(reference, role)
        assert ours is not None, role
        np.testing.assert_allclose(ours, theirs, rtol=1e-5, atol=1e-5, err_msg=role)
    # pass indices are set: they are the object identity
    assert set(np.unique(passes.object_id)) == {0.0, 3.0, 5.0}
    # and the styles run on it as on the passes render_frame_passes writes
    np.testing.assert_allclose(toon_core.stylize(passes, "toon"), toon_core.stylize(reference, "toon"),
                               atol=1.5 / 255)
