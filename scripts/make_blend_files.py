"""Build the sample scenes in blend_files/ from nothing, deterministically.

    .venv-blender45/bin/python scripts/make_blend_files.py [--out blend_files]

Run it with Blender 4.5 (the bpy 4.5 wheel): Blender 5.x opens 4.5 files, but
4.5 cannot open files saved by 5.x.

suzanne.blend     Suzanne (smooth, with sharp creases) on a floor, a sun, a camera.
still_life.blend  A cube, cone, torus and sphere overlapping each other in front
                  of a poster textured with a packed, generated "quadrants"
                  image (top-left red, top-right green, bottom-left blue,
                  bottom-right yellow) so flips and mirrors show.
turntable.blend   The camera orbits Suzanne once over frames 1-24.

The stills have one frame (frame_start == frame_end == 1), so a batch render
of them makes one picture, not Blender's default 250 identical ones.

Every scene: Cycles, 320x240, 16 samples, no denoising, the toon passes on,
transparent film, a distinct diffuse colour and pass index per object.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import bpy
from mathutils import Vector

ROOT = Path(__file__).resolve().parent.parent

# The poster texture, as seen in the image: (top-left, top-right, bottom-left, bottom-right).
QUADRANT_COLOURS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 0.0))
QUADRANT_SIZE = 64  # pixels per side of the whole image

PASS_PROPERTIES = (
    "use_pass_z",
    "use_pass_normal",
    "use_pass_diffuse_color",
    "use_pass_diffuse_direct",
    "use_pass_diffuse_indirect",
    "use_pass_object_index",
)


def new_scene(name: str):
    """An empty Cycles scene with the project's render settings."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.name = name
    render = scene.render
    render.engine = "CYCLES"
    render.resolution_x, render.resolution_y, render.resolution_percentage = 320, 240, 100
    render.film_transparent = True
    render.filepath = f"//render/{name}_####"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.cycles.preview_samples = 8
    scene.cycles.use_denoising = False
    scene.cycles.seed = 0
    scene.eevee.taa_render_samples = 16
    layer = scene.view_layers[0]
    for attribute in PASS_PROPERTIES:
        setattr(layer, attribute, True)
    world = bpy.data.worlds.new("World")
    world.color = (0.05, 0.05, 0.05)
    world.use_nodes = True
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (0.05, 0.05, 0.05, 1.0)
    background.inputs["Strength"].default_value = 1.0
    scene.world = world
    return scene


def material(name: str, colour, *, roughness: float = 0.6):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    mat.diffuse_color = (*colour, 1.0)  # viewport colour
    return mat


def finish_object(obj, name: str, mat, pass_index: int):
    obj.name = name
    obj.data.name = name
    obj.data.materials.append(mat)
    obj.pass_index = pass_index
    return obj


def add_camera(scene, location, target, *, lens: float = 50.0, parent=None):
    data = bpy.data.cameras.new("Camera")
    data.lens = lens
    data.clip_start, data.clip_end = 0.1, 100.0
    camera = bpy.data.objects.new("Camera", data)
    scene.collection.objects.link(camera)
    camera.location = location
    direction = Vector(target) - Vector(location)
    camera.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    if parent is not None:
        camera.parent = parent
    scene.camera = camera
    return camera


def add_sun(scene, rotation_degrees=(50.0, 10.0, 30.0), strength: float = 3.0):
    data = bpy.data.lights.new("Sun", "SUN")
    data.energy = strength
    data.angle = math.radians(2.0)
    sun = bpy.data.objects.new("Sun", data)
    scene.collection.objects.link(sun)
    sun.rotation_euler = [math.radians(a) for a in rotation_degrees]
    return sun


def add_floor(size: float, z: float, colour, pass_index: int):
    bpy.ops.mesh.primitive_plane_add(size=size, location=(0.0, 0.0, z))
    return finish_object(bpy.context.object, "Floor", material("Floor", colour), pass_index)


def add_suzanne():
    """Suzanne, smooth shaded with sharp edges above 40 degrees, subdivided at render time."""
    bpy.ops.mesh.primitive_monkey_add(size=2.0, location=(0.0, 0.0, 0.0))
    suzanne = bpy.context.object
    suzanne.rotation_euler = (math.radians(-10.0), 0.0, 0.0)
    mesh = suzanne.data
    mesh.shade_smooth()
    mesh.set_sharp_from_angle(angle=math.radians(40.0))
    modifier = suzanne.modifiers.new("Subdivision", "SUBSURF")
    modifier.levels, modifier.render_levels = 1, 1
    return finish_object(suzanne, "Suzanne", material("Suzanne", (0.8, 0.35, 0.1), roughness=0.5), 1)


def quadrant_image(name: str = "Quadrants"):
    """A packed generated image: red, green / blue, yellow (as seen, top row first)."""
    size = QUADRANT_SIZE
    half = size // 2
    image = bpy.data.images.new(name, size, size, alpha=False)
    top_left, top_right, bottom_left, bottom_right = QUADRANT_COLOURS
    pixels = []
    for row in range(size):  # bpy rows run bottom-up
        for column in range(size):
            if row >= half:
                colour = top_left if column < half else top_right
            else:
                colour = bottom_left if column < half else bottom_right
            pixels.extend((*colour, 1.0))
    image.pixels.foreach_set(pixels)
    image.pack()
    return image


def textured_material(name: str, image):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = 0.8
    texture = nodes.new("ShaderNodeTexImage")
    texture.image = image
    texture.interpolation = "Closest"
    texture.location = (-350.0, 300.0)
    links.new(texture.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def still(scene):
    """A scene without animation: a single frame, 1."""
    scene.frame_start = scene.frame_end = scene.frame_current = 1
    return scene


def build_suzanne(name: str = "suzanne"):
    scene = new_scene(name)
    add_suzanne()
    add_floor(20.0, -1.0, (0.6, 0.6, 0.6), 2)
    add_sun(scene)
    add_camera(scene, (0.0, -6.0, 1.2), (0.0, 0.0, 0.0))
    return still(scene)


def build_turntable():
    """Suzanne with the camera parented to a pivot that turns once over frames 1-24."""
    scene = new_scene("turntable")
    add_suzanne()
    add_floor(20.0, -1.0, (0.6, 0.6, 0.6), 2)
    add_sun(scene)
    pivot = bpy.data.objects.new("Pivot", None)
    scene.collection.objects.link(pivot)
    add_camera(scene, (0.0, -6.0, 1.2), (0.0, 0.0, 0.0), parent=pivot)
    scene.frame_start, scene.frame_end = 1, 24
    # Frame 25 would repeat frame 1, so the loop is seamless.
    for frame, angle in ((1, 0.0), (25, 2.0 * math.pi)):
        pivot.rotation_euler = (0.0, 0.0, angle)
        pivot.keyframe_insert("rotation_euler", index=2, frame=frame)
    _make_linear(pivot)
    scene.frame_set(1)
    return scene


def _make_linear(obj):
    action = obj.animation_data.action
    curves = getattr(action, "fcurves", None)
    if curves is None or len(curves) == 0:  # 5.x: layered actions
        curves = [
            curve
            for layer in action.layers
            for strip in layer.strips
            for bag in strip.channelbags
            for curve in bag.fcurves
        ]
    for curve in curves:
        for point in curve.keyframe_points:
            point.interpolation = "LINEAR"


def build_still_life():
    scene = new_scene("still_life")
    add_floor(30.0, 0.0, (0.55, 0.55, 0.5), 6)
    bpy.ops.mesh.primitive_cube_add(size=1.2, location=(-1.5, 0.4, 0.6))
    cube = finish_object(bpy.context.object, "Cube", material("Cube", (0.75, 0.15, 0.15)), 1)
    cube.rotation_euler = (0.0, 0.0, math.radians(25.0))
    bpy.ops.mesh.primitive_cone_add(radius1=0.7, depth=1.8, vertices=48, location=(0.45, 0.5, 0.9))
    cone = finish_object(bpy.context.object, "Cone", material("Cone", (0.15, 0.6, 0.2)), 2)
    cone.data.shade_smooth()
    cone.data.set_sharp_from_angle(angle=math.radians(40.0))
    bpy.ops.mesh.primitive_torus_add(
        major_radius=0.6, minor_radius=0.22, major_segments=48, minor_segments=16,
        location=(1.05, -0.6, 0.7), rotation=(math.radians(70.0), 0.0, math.radians(-20.0)),
    )
    torus = finish_object(bpy.context.object, "Torus", material("Torus", (0.85, 0.7, 0.1)), 3)
    torus.data.shade_smooth()
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.7, segments=32, ring_count=16, location=(-0.55, -0.5, 0.7))
    sphere = finish_object(bpy.context.object, "Sphere", material("Sphere", (0.2, 0.3, 0.8)), 4)
    sphere.data.shade_smooth()
    # The poster stands behind them, facing the camera, texture upright:
    # local +X -> world +X (image right), local +Y -> world +Z (image up).
    bpy.ops.mesh.primitive_plane_add(
        size=2.0, location=(0.0, 2.5, 2.4), rotation=(math.radians(90.0), 0.0, 0.0)
    )
    poster = finish_object(bpy.context.object, "Poster", textured_material("Poster", quadrant_image()), 5)
    poster.scale = (3.2, 2.2, 1.0)
    add_sun(scene, rotation_degrees=(40.0, 0.0, -35.0))
    add_camera(scene, (0.0, -8.5, 2.6), (0.0, 0.0, 1.4))
    return still(scene)


def save(scene, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    bpy.context.view_layer.update()
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=True, relative_remap=True)
    size = path.stat().st_size
    print(f"wrote {path} ({size / 1024:.0f} KiB, Blender {bpy.app.version_string})")
    if size > 1024 * 1024:
        raise SystemExit(f"{path} is over 1 MB")


BUILDERS = {"suzanne": build_suzanne, "still_life": build_still_life, "turntable": build_turntable}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "blend_files", help="folder for the .blend files")
    parser.add_argument("names", nargs="*", help=f"scenes to build: {', '.join(BUILDERS)} (default all)")
    args = parser.parse_args(argv)
    if bpy.app.version >= (5, 0, 0):
        print(f"warning: Blender {bpy.app.version_string} saves files that Blender 4.5 cannot open; "
              "the committed files are made with .venv-blender45/bin/python", file=sys.stderr)
    unknown = [name for name in args.names if name not in BUILDERS]
    if unknown:
        parser.error(f"unknown scene {unknown[0]!r}; choose from {', '.join(BUILDERS)}")
    for name in args.names or BUILDERS:
        scene = BUILDERS[name]()
        save(scene, args.out / f"{name}.blend")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else None))
