"""OpenImageDenoise of the diffuse light passes, in real Cycles renders (Blender 4.5 and 5.x).

A small version of scripts/measure_light.py's scene (objects on a floor, a sun
with shadows, a red wall bouncing red light), 192x108:

- 16 samples with the light denoised vs 256 samples (the reference; the script
  uses 1024 at 960x540): the toon bands agree on >= 98 % of the foreground and
  >= 95 % within 3 px of object edges, the hue within 10 % on >= 99 % (the
  issue's figures hold here too); small band islands: at this size the band
  edges crossing slow gradients leave a few per 10,000 pixels even in the
  reference, so the test asks for at most the reference's count plus 4 per
  10,000 (measured: see the report of scripts/measure_light.py) and for a tenth
  of the raw passes' count;
- the denoised light is at least twice as close to the reference as the raw;
- the light is denoised inside the frame's own render (one render, no second
  compositor render), once: Diffuse Direct holds the denoised sum of direct
  and indirect, Diffuse Indirect 0, and the header says so;
- nothing but the light channels changes, the time is reported, and the user's
  compositor neither runs nor changes.
"""

from __future__ import annotations

import math

import bpy
import numpy as np
import pytest

import toon_core
from blender_addon import render_passes
from scene_kit import compositor_tree, cycles_scene, principled_material, world
from toon_core.colour import srgb_decode
from toon_core.io.exr import read_exr
from toon_core.measures import hue_of, near, small_islands
from toon_core.styles.intensity import shade
from toon_core.styles.toon import toon_bands

SIZE = (192, 108)
FAST, REFERENCE = 16, 256
V5 = bpy.app.version >= (5, 0, 0)


def bounce_scene():
    """Floor, red wall, sphere, cube and cylinder; sun and a weak sky; Cycles CPU at SIZE."""
    scene = cycles_scene(SIZE)
    for op, name, colour, kwargs in (
        (bpy.ops.mesh.primitive_plane_add, "Floor", (0.8, 0.8, 0.8), dict(size=30)),
        (bpy.ops.mesh.primitive_cube_add, "RedWall", (0.8, 0.04, 0.03),
         dict(location=(3.2, 1.0, 2.0), scale=(0.15, 4.0, 2.0))),
        (bpy.ops.mesh.primitive_uv_sphere_add, "Sphere", (0.9, 0.9, 0.85),
         dict(location=(1.6, 0.0, 1.0), segments=48, ring_count=24)),
        (bpy.ops.mesh.primitive_cube_add, "Cube", (0.3, 0.45, 0.8),
         dict(location=(-1.2, 0.8, 0.7), scale=(0.7, 0.7, 0.7), rotation=(0.0, 0.0, 0.6))),
        (bpy.ops.mesh.primitive_cylinder_add, "Cylinder", (0.85, 0.7, 0.3),
         dict(location=(0.2, 2.4, 1.0), radius=0.6, depth=2.0, vertices=48)),
    ):
        op(**kwargs)
        obj = bpy.context.object
        obj.name = name
        obj.data.materials.append(principled_material(name, colour, roughness=0.9))
        if name in ("Sphere", "Cylinder"):
            bpy.ops.object.shade_smooth()
    bpy.ops.object.light_add(type="SUN", rotation=(math.radians(50), math.radians(20), math.radians(-60)))
    bpy.context.object.data.energy = 3.0
    world("Sky", (0.6, 0.7, 0.9), 0.3)
    bpy.ops.object.camera_add(location=(-1.5, -9.5, 4.2), rotation=(math.radians(70), 0.0, math.radians(-8)))
    scene.camera = bpy.context.object
    return scene


def user_compositor(scene, folder):
    """A compositor of the user's own, with a File Output node that would write into ``folder``."""
    tree = compositor_tree(scene, "User Comp")
    layers = tree.nodes.new("CompositorNodeRLayers")
    output = tree.nodes.new("CompositorNodeOutputFile")
    if V5:
        output.directory, output.file_name = str(folder) + "/", "user_"
        output.file_output_items.new("RGBA", "Image")
    else:
        output.base_path = str(folder / "user_")
    tree.links.new(layers.outputs["Image"], output.inputs[0])
    return tree


def footprint(scene):
    tree = scene.compositing_node_group if V5 else scene.node_tree
    return {
        "scenes": sorted(s.name for s in bpy.data.scenes),
        "node_groups": sorted(g.name for g in bpy.data.node_groups),
        "images": sorted(i.name for i in bpy.data.images if i.type != "RENDER_RESULT"),
        "tree": tree.name if V5 else tree is not None,
        "nodes": sorted(n.name for n in tree.nodes),
        "use_compositing": scene.render.use_compositing,
        "use_nodes": getattr(scene, "use_nodes", None) if not V5 else None,
    }


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    folder = tmp_path_factory.mktemp("denoise")
    scene = bounce_scene()
    user_files = folder / "user_output"
    user_compositor(scene, user_files)
    before = footprint(scene)
    rendered = []

    def count(scene, *_args):
        rendered.append(scene.name)

    bpy.app.handlers.render_pre.append(count)
    try:
        denoised = render_passes.render_frame_passes(scene, folder / "denoised.exr", samples=FAST)
    finally:
        bpy.app.handlers.render_pre.remove(count)
    after = footprint(scene)
    raw = render_passes.render_frame_passes(scene, folder / "raw.exr", samples=FAST, denoise_light=False)
    reference = render_passes.render_frame_passes(
        scene, folder / "reference.exr", samples=REFERENCE, denoise_light=False
    )
    return {"denoised": denoised, "raw": raw, "reference": reference, "before": before, "after": after,
            "user_files": user_files, "rendered": rendered, "scene": scene.name}


def bands(passes, smoothing, cleanup=None):
    """The toon preset's bands of the light level (its band cleanup unless ``cleanup`` is given)."""
    params = toon_core.PRESETS["toon"]
    cleanup = params.band_cleanup if cleanup is None else cleanup
    return toon_bands(shade(passes, "scene", light_smoothing=smoothing), layers=params.layers, cleanup=cleanup)


def hue(passes, smoothing):
    params = toon_core.PRESETS["toon"].replace(outer_lines=False, inner_lines=False, light_smoothing=smoothing)
    return hue_of(srgb_decode(toon_core.stylize(passes, params)[..., :3]))


def test_the_denoised_light_is_closer_to_the_reference(renders):
    denoised, raw, reference = (toon_core.read_passes(renders[k]) for k in ("denoised", "raw", "reference"))
    fg = reference.foreground
    error_raw = np.abs(raw.light - reference.light)[fg].mean()
    error_denoised = np.abs(denoised.light - reference.light)[fg].mean()
    # measured: about 3.4x closer at 320x240
    print(f"light error vs reference: denoised {error_denoised:.4f}, raw {error_raw:.4f}")
    assert error_denoised < error_raw / 2, (error_denoised, error_raw)
    # no light gained or lost on the whole
    assert abs(denoised.light[fg].mean() - raw.light[fg].mean()) < 0.01 * raw.light[fg].mean()


def test_bands_and_hue_at_the_batch_defaults_match_the_reference(renders):
    denoised, raw, reference = (toon_core.read_passes(renders[k]) for k in ("denoised", "raw", "reference"))
    smoothing = toon_core.PRESETS["toon"].light_smoothing
    fg = reference.foreground
    ids = reference.object_id
    assert ids is not None  # Cryptomatte
    edges = ~fg
    edges[1:] |= ids[1:] != ids[:-1]
    edges[:-1] |= ids[1:] != ids[:-1]
    edges[:, 1:] |= ids[:, 1:] != ids[:, :-1]
    edges[:, :-1] |= ids[:, 1:] != ids[:, :-1]
    around = near(edges, 3) & fg
    truth = bands(reference, smoothing)
    ours = bands(denoised, smoothing)
    assert np.mean(ours[fg] == truth[fg]) >= 0.98
    assert np.mean(ours[around] == truth[around]) >= 0.95
    truth_hue, our_hue = hue(reference, smoothing), hue(denoised, smoothing)
    close = np.abs(our_hue - truth_hue).max(axis=-1) <= 0.1 * truth_hue.max(axis=-1)
    assert np.mean(close[fg]) >= 0.99
    per_10k = 1e4 / fg.sum()
    islands = small_islands(ours, fg) * per_10k
    reference_islands = small_islands(truth, fg) * per_10k
    raw_islands = small_islands(bands(raw, 0, cleanup=0), fg) * per_10k
    print(f"bands {np.mean(ours[fg] == truth[fg]):.4f}, near edges {np.mean(ours[around] == truth[around]):.4f}, "
          f"hue {np.mean(close[fg]):.4f}, islands per 10k {islands:.2f} (reference {reference_islands:.2f}, "
          f"raw unsmoothed {raw_islands:.2f})")
    assert islands <= reference_islands + 4, (islands, reference_islands)
    assert islands <= raw_islands / 10, (islands, raw_islands)


def test_only_the_light_channels_change_and_the_time_is_reported(renders):
    denoised, raw = renders["denoised"], renders["raw"]
    assert isinstance(denoised, render_passes.PassesPath)
    assert denoised.denoise_seconds > 0 and raw.denoise_seconds == 0
    header = read_exr(denoised, header_only=True).header
    assert float(header["toonDenoiseSeconds"]) == pytest.approx(denoised.denoise_seconds, abs=1e-3)
    assert "toonDenoiseSeconds" not in read_exr(raw, header_only=True).header
    ours, theirs = read_exr(denoised, header_only=True), read_exr(raw, header_only=True)
    crypto = {k: v for k, v in ours.header.items() if k.startswith("cryptomatte/")}
    assert crypto and crypto == {k: v for k, v in theirs.header.items() if k.startswith("cryptomatte/")}
    assert ours.chunk_counts == theirs.chunk_counts  # the same parts (5.x: one per pass; 4.x: one)
    a, b = read_exr(denoised).channels, read_exr(raw).channels
    assert list(a) == list(b)  # same channels, same layout
    light = {n for n in a if any(f".{p}." in n for p in ("Diffuse Direct", "Diffuse Indirect", "DiffDir", "DiffInd"))}
    assert len(light) == 6
    for name in a:
        if name in light:
            assert not np.array_equal(a[name], b[name]), name
        else:  # the same seed renders the same noisy passes
            assert np.array_equal(a[name], b[name]), name


def test_the_users_compositor_neither_runs_nor_changes(renders):
    assert renders["after"] == renders["before"]
    assert not renders["user_files"].exists()


def test_the_light_is_denoised_once_inside_the_render(renders):
    assert renders["rendered"] == [renders["scene"]]  # no compositor-only scene rendered afterwards
    header = read_exr(renders["denoised"], header_only=True).header
    assert header[render_passes.LIGHT_NOTE] == render_passes.LIGHT_NOTE_VALUE
    assert render_passes.LIGHT_NOTE not in read_exr(renders["raw"], header_only=True).header
    denoised, raw = read_exr(renders["denoised"]).channels, read_exr(renders["raw"]).channels
    rgb = "RGB".index
    direct = sorted((n for n in denoised if any(f".{p}." in n for p in ("Diffuse Direct", "DiffDir"))),
                    key=lambda n: rgb(n[-1]))
    indirect = sorted((n for n in denoised if any(f".{p}." in n for p in ("Diffuse Indirect", "DiffInd"))),
                      key=lambda n: rgb(n[-1]))
    assert len(direct) == len(indirect) == 3
    for name in indirect:
        assert not np.any(denoised[name]), name
    total = sum(raw[d].astype(np.float64) + raw[i] for d, i in zip(direct, indirect))
    ours = sum(denoised[d].astype(np.float64) for d in direct)
    assert abs(ours.mean() - total.mean()) < 0.01 * total.mean()  # the sum of both, denoised
    passes = toon_core.read_passes(renders["denoised"])
    np.testing.assert_array_equal(passes.light, np.dstack([denoised[d] for d in direct]))
