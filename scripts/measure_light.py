"""Measure the toon bands of a fast render against a converged one (issue 7, item 1).

    .venv/bin/python scripts/measure_light.py                    # 960x540, 16 samples vs 1024
    .venv/bin/python scripts/measure_light.py --width 480 --height 270 --reference-samples 256

A scene of several objects on a floor, lit by a sun (hard shadows) and a weak
sky, beside a red wall that bounces red light onto the floor and the objects,
is built through ``bpy`` and rendered twice with ``render_frame_passes``:

- at the batch defaults: 16 samples, the diffuse light passes denoised
  (OpenImageDenoise through the compositor), stylized with the toon
  preset's defaults (its edge-aware light smoothing);
- a reference: 1024 samples, no denoising, stylized alike (the same light
  smoothing as the case it is compared with).  It is cached
  in ``--cache`` (default /tmp/toon_measure_light), keyed by the size and the
  samples: the 1024-sample render at 960x540 takes minutes on two cores.

Printed, for the defaults and for two ablations (no denoising; no denoising
and no smoothing), with the issue's targets:

- bands: the toon preset's band index of the light level (what the bands
  quantise) equal to the reference's, over the foreground, and within 3 px
  of object edges (silhouettes and object boundaries, from Cryptomatte);
- hue: chromaticity of the toon picture (no lines) within 10 % of the
  reference's (largest channel difference over the reference's largest);
- islands: 4-connected regions of one band smaller than 9 pixels, per
  10,000 foreground pixels.

Pictures of both are written to the cache folder to look at.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from toon_core.measures import hue_of, near, small_islands

TARGETS = {"bands": 0.98, "bands near edges": 0.95, "hue": 0.99, "islands per 10k": 1.0}


def build_scene(width: int, height: int):
    """Sphere, cube, cylinder and Suzanne on a floor beside a red wall; sun and sky; Cycles on the CPU."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100

    def material(name, colour):
        mat = bpy.data.materials.new(name)
        mat.use_nodes = True
        bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
        bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
        bsdf.inputs["Roughness"].default_value = 0.9
        return mat

    def add(operator, name, colour, smooth=False, **kwargs):
        operator(**kwargs)
        obj = bpy.context.object
        obj.name = name
        obj.data.materials.append(material(name, colour))
        if smooth:
            bpy.ops.object.shade_smooth()
        return obj

    add(bpy.ops.mesh.primitive_plane_add, "Floor", (0.8, 0.8, 0.8), size=30)
    add(bpy.ops.mesh.primitive_cube_add, "RedWall", (0.8, 0.04, 0.03), location=(3.2, 1.0, 2.0),
        scale=(0.15, 4.0, 2.0))
    add(bpy.ops.mesh.primitive_uv_sphere_add, "Sphere", (0.9, 0.9, 0.85), smooth=True,
        location=(1.6, 0.0, 1.0), segments=64, ring_count=32)
    add(bpy.ops.mesh.primitive_cube_add, "Cube", (0.3, 0.45, 0.8), location=(-1.2, 0.8, 0.7),
        scale=(0.7, 0.7, 0.7), rotation=(0.0, 0.0, 0.6))
    add(bpy.ops.mesh.primitive_cylinder_add, "Cylinder", (0.85, 0.7, 0.3), smooth=True,
        location=(0.2, 2.4, 1.0), radius=0.6, depth=2.0, vertices=64)
    monkey = add(bpy.ops.mesh.primitive_monkey_add, "Suzanne", (0.9, 0.55, 0.4), smooth=True,
                 location=(-0.4, -1.6, 0.75), rotation=(0.0, 0.0, -0.5), size=1.2)
    monkey.modifiers.new("Subdivision", "SUBSURF").levels = 2

    bpy.ops.object.light_add(type="SUN", rotation=(math.radians(50), math.radians(20), math.radians(-60)))
    sun = bpy.context.object.data
    sun.energy = 3.0
    sun.angle = math.radians(1.0)
    world = bpy.data.worlds.new("Sky")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.6, 0.7, 0.9, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.3
    scene.world = world

    bpy.ops.object.camera_add(location=(-1.5, -9.5, 4.2), rotation=(math.radians(70), 0.0, math.radians(-8)))
    scene.camera = bpy.context.object
    return scene


def render(scene, path: Path, *, samples: int, denoise_light: bool):
    from blender_addon import render_passes

    start = time.perf_counter()
    written = render_passes.render_frame_passes(scene, path, samples=samples, denoise_light=denoise_light)
    return written, time.perf_counter() - start


def light_bands(passes, light_smoothing: int, layers: int) -> np.ndarray:
    """The toon preset's bands of the light level (with its band cleanup), at ``light_smoothing``."""
    import toon_core
    from toon_core.styles.intensity import shade
    from toon_core.styles.toon import toon_bands

    cleanup = toon_core.PRESETS["toon"].band_cleanup
    return toon_bands(shade(passes, "scene", light_smoothing=light_smoothing), layers=layers, cleanup=cleanup)


def object_edges(reference) -> np.ndarray:
    """Background, and both sides of every change of object identity."""
    fg = reference.foreground
    ids = reference.object_id if reference.object_id is not None else np.zeros(fg.shape, np.float32)
    edges = ~fg
    for axis in (0, 1):
        change = np.diff(ids, axis=axis) != 0
        if axis == 0:
            edges[1:] |= change
            edges[:-1] |= change
        else:
            edges[:, 1:] |= change
            edges[:, :-1] |= change
    return edges


def measure(passes, reference, *, light_smoothing: int, reference_bands, reference_hue) -> dict[str, float]:
    import toon_core
    from toon_core.colour import srgb_decode

    params = toon_core.PRESETS["toon"]
    fg = reference.foreground
    around = near(object_edges(reference), 3) & fg
    bands = light_bands(passes, light_smoothing, params.layers)
    picture = toon_core.stylize(passes, params.replace(outer_lines=False, inner_lines=False,
                                                       light_smoothing=light_smoothing))
    hue = hue_of(srgb_decode(picture[..., :3]))
    close = np.abs(hue - reference_hue).max(axis=-1) <= 0.1 * reference_hue.max(axis=-1)
    return {
        "bands": float(np.mean(bands[fg] == reference_bands[fg])),
        "bands near edges": float(np.mean(bands[around] == reference_bands[around])),
        "hue": float(np.mean(close[fg])),
        "islands per 10k": small_islands(bands, fg) / fg.sum() * 1e4,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=540)
    parser.add_argument("--samples", type=int, default=16, help="the batch default (16)")
    parser.add_argument("--reference-samples", type=int, default=1024)
    parser.add_argument("--cache", type=Path, default=Path("/tmp/toon_measure_light"))
    args = parser.parse_args(argv)

    import bpy  # noqa: F401  (the bpy module, or Blender's own Python)
    import toon_core
    from toon_core.colour import srgb_decode

    args.cache.mkdir(parents=True, exist_ok=True)
    size = f"{args.width}x{args.height}"
    scene = build_scene(args.width, args.height)
    reference_path = args.cache / f"reference_{size}_{args.reference_samples}.exr"
    if reference_path.exists():
        print(f"reference: {reference_path} (cached)")
    else:
        _, seconds = render(scene, reference_path, samples=args.reference_samples, denoise_light=False)
        print(f"reference: {args.reference_samples} samples, {seconds:.1f} s -> {reference_path}")
    reference = toon_core.read_passes(reference_path)

    fast, seconds = render(scene, args.cache / f"fast_{size}_{args.samples}.exr",
                           samples=args.samples, denoise_light=True)
    print(f"fast: {args.samples} samples, light denoised: {seconds:.1f} s "
          f"(denoising {fast.denoise_seconds:.2f} s)")
    raw, seconds = render(scene, args.cache / f"raw_{size}_{args.samples}.exr",
                          samples=args.samples, denoise_light=False)
    print(f"raw: {args.samples} samples, not denoised: {seconds:.1f} s")

    params = toon_core.PRESETS["toon"]
    fg = reference.foreground
    print(f"{size}, {int(fg.sum())} foreground pixels, toon: {params.layers} bands, "
          f"light_smoothing {params.light_smoothing}")
    cases = [
        ("defaults (denoised + smoothed)", toon_core.read_passes(fast), params.light_smoothing),
        ("not denoised, smoothed", toon_core.read_passes(raw), params.light_smoothing),
        ("not denoised, not smoothed", toon_core.read_passes(raw), 0),
    ]
    print(f"{'':32}" + "".join(f"{name:>18}" for name in TARGETS))
    print(f"{'target':32}" + "".join(
        f"{('<= ' if 'islands' in name else '>= ') + format(value, '.3g'):>18}" for name, value in TARGETS.items()))
    for label, passes, smoothing in cases:
        # The reference is stylized alike: only the samples (and the denoising) differ.
        reference_bands = light_bands(reference, smoothing, params.layers)
        reference_picture = toon_core.stylize(reference, params.replace(
            outer_lines=False, inner_lines=False, light_smoothing=smoothing))
        reference_hue = hue_of(srgb_decode(reference_picture[..., :3]))
        figures = measure(passes, reference, light_smoothing=smoothing,
                          reference_bands=reference_bands, reference_hue=reference_hue)
        row = []
        for name, value in figures.items():
            ok = value <= TARGETS[name] if "islands" in name else value >= TARGETS[name]
            row.append(f"{value:.4f} {'ok' if ok else 'NO'}" if "islands" not in name else f"{value:.2f} {'ok' if ok else 'NO'}")
        print(f"{label:32}" + "".join(f"{cell:>18}" for cell in row))

    own = small_islands(light_bands(reference, params.light_smoothing, params.layers), fg) / fg.sum() * 1e4
    print(f"{'the reference itself':32}{'':54}{own:>15.2f}   "
          "(band edges along slow gradients: islands no noise makes)")

    toon_core.write_image(args.cache / f"toon_{size}_reference.png", toon_core.stylize(reference, params))
    toon_core.write_image(args.cache / f"toon_{size}_fast.png", toon_core.stylize(toon_core.read_passes(fast), params))
    toon_core.write_image(args.cache / f"toon_{size}_raw.png", toon_core.stylize(toon_core.read_passes(raw), params))
    print(f"pictures: {args.cache}/toon_{size}_{{reference,fast,raw}}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
