#!/usr/bin/env python3
"""How much do our styles and the light denoising add to a batch render?  Seconds per frame, five ways.

    python scripts/bench_batch.py [--frames 1-4] [--rounds 2] [--resolution 960 540]

renders frames of ``blend_files/turntable.blend`` through ``bpy`` with the
batch defaults (its samples, no Cycles denoising, the light passes denoised):

1. passes only: ``render_passes.render_frame_passes`` per frame with nothing
   else (no light denoising): what rendering the passes costs;
2. passes with the light denoised (the batch default, inside the render):
   also prints the denoising's own seconds per frame;
3. every style: the batch command (``blender_addon.batch``, what
   ``scripts/batch_render.py`` runs) with ``--style`` all of them and the
   default look (stylizing overlapped with the next render, the default);
4. the same with ``--serial`` (stylize, then render the next frame);
5. Freestyle lines instead of ours: the same passes render with Blender's
   Freestyle line rendering switched on;

and prints seconds per frame for each and the overhead of each over the
passes alone.  The target: every style with the defaults adds at most 15 %.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from blender_addon import batch
from blender_addon.batch_options import DEFAULT_SAMPLES
from toon_core.io.frames import parse_frames

REPO = Path(__file__).resolve().parent.parent
SCENE = REPO / "blend_files" / "turntable.blend"
TARGET_OVERHEAD = 15.0


class _Clock:
    """Wall-clock and process CPU seconds (all threads, Cycles' included) since creation."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), _cpu()

    def per_frame(self, frames: int) -> tuple[float, float]:
        return (time.perf_counter() - self.wall) / frames, (_cpu() - self.cpu) / frames


def _cpu() -> float:
    times = os.times()
    return times.user + times.system


@contextlib.contextmanager
def _blender_quiet():
    """Blender's own output (printed from C) to /dev/null meanwhile."""
    terminal = batch.Terminal(quiet=True)
    terminal.open()
    try:
        yield
    finally:
        terminal.close()


@contextlib.contextmanager
def _stdout_to_stderr():
    """File descriptor 1 onto 2 meanwhile: the batch's lines stay out of our table."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def _open(resolution):
    import bpy

    with _blender_quiet():
        bpy.ops.wm.open_mainfile(filepath=str(SCENE))
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    return scene


DENOISE_SECONDS: list[float] = []
"""The light denoising's seconds of every frame rendered with it (``PassesPath.denoise_seconds``)."""


def passes_only(frames, resolution, samples, work: Path, *, freestyle: bool = False,
                denoise_light: bool = False) -> float:
    """Seconds per frame for render_frame_passes alone (optionally with Freestyle on, or the light denoised)."""
    import bpy
    from blender_addon import render_passes

    scene = _open(resolution)
    if freestyle:
        scene.render.use_freestyle = True
        scene.render.line_thickness_mode = "ABSOLUTE"
        scene.render.line_thickness = 1.0
        for layer in scene.view_layers:
            layer.use_freestyle = True
            linesets = layer.freestyle_settings.linesets
            if not linesets:
                linesets.new("LineSet")
            for lineset in linesets:
                if lineset.linestyle is None:  # without one Freestyle draws nothing ("strokes set empty")
                    lineset.linestyle = bpy.data.linestyles.new("Ink")
    clock = _Clock()
    for frame in frames:
        with _blender_quiet():
            written = render_passes.render_frame_passes(scene, work / f"passes_{frame:04d}.exr", frame=frame,
                                                        samples=samples, denoise_light=denoise_light)
        if denoise_light:
            DENOISE_SECONDS.append(written.denoise_seconds)
    return clock.per_frame(len(frames))


def every_style() -> list[str]:
    import toon_core

    return list(toon_core.PRESETS)


def with_styles(frames, resolution, samples, work: Path, *, serial: bool) -> float:
    """Seconds per frame for the whole batch script, every style with the defaults."""
    _open(resolution)
    argv = [
        "batch_render.py", str(SCENE), "--style", ",".join(every_style()),
        "--frames", ",".join(map(str, frames)), "--samples", str(samples),
        "--resolution", *map(str, resolution), "-o", str(work / "bench_####_{style}.png"),
    ] + (["--serial"] if serial else [])
    clock = _Clock()
    with _stdout_to_stderr():  # keep our table readable; the batch's lines go to stderr
        status = batch.main(argv)
    result = clock.per_frame(len(frames))
    if status != 0:
        raise SystemExit(f"bench_batch: batch_render failed with status {status}")
    return result


def stylize_only(exr: Path, repeats: int = 3) -> float:
    """Seconds to read one frame's passes and make every style, no render running."""
    import toon_core

    params = {name: toon_core.preset(name) for name in every_style()}
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        toon_core.stylize_many(toon_core.read_passes(exr), params)
        best = min(best, time.perf_counter() - started)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", default="1-4", help="frames of turntable.blend (default: 1-4)")
    parser.add_argument("--resolution", type=int, nargs=2, default=(960, 540), metavar=("W", "H"))
    parser.add_argument("--samples", type=int, default=DEFAULT_SAMPLES,
                        help=f"render samples (default: the batch default, {DEFAULT_SAMPLES})")
    parser.add_argument("--rounds", type=int, default=2, help="repeat every mode this often, order alternating (default: 2)")
    parser.add_argument("--no-freestyle", action="store_true", help="skip the Freestyle run")
    args = parser.parse_args(argv)
    frames = parse_frames(args.frames)
    resolution = tuple(args.resolution)
    print(f"bench_batch: {SCENE.name}, frames {args.frames} ({len(frames)}), "
          f"{resolution[0]}x{resolution[1]}, {args.samples} samples, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}", flush=True)
    styles = f"all {len(every_style())} styles"
    modes = {
        "passes only": lambda work: passes_only(frames, resolution, args.samples, work),
        "passes, light denoised": lambda work: passes_only(frames, resolution, args.samples, work,
                                                           denoise_light=True),
        f"{styles} (overlapped)": lambda work: with_styles(frames, resolution, args.samples, work, serial=False),
        f"{styles} (--serial)": lambda work: with_styles(frames, resolution, args.samples, work, serial=True),
    }
    if not args.no_freestyle:
        modes["Freestyle lines instead"] = lambda work: passes_only(
            frames, resolution, args.samples, work, freestyle=True
        )
    results: dict[str, list[tuple[float, float]]] = {name: [] for name in modes}
    with tempfile.TemporaryDirectory(prefix="bench_batch_") as tmp:
        work = Path(tmp)
        passes_only(frames[:1], resolution, args.samples, work)  # warm-up: first load and render
        single = stylize_only(work / f"passes_{frames[0]:04d}.exr")
        for round_number in range(args.rounds):
            # Alternate the order so slow drift (other work on the machine) hits every mode alike.
            order = list(modes) if round_number % 2 == 0 else list(modes)[::-1]
            for name in order:
                results[name].append(modes[name](work))
                wall, cpu = results[name][-1]
                print(f"  round {round_number + 1}: {name:30s} {wall:6.2f} s/frame wall, {cpu:6.2f} s/frame CPU", flush=True)
    base_wall = statistics.median(w for w, _ in results["passes only"])
    base_cpu = statistics.median(c for _, c in results["passes only"])
    print(f"\n{'median of ' + str(args.rounds) + ' round(s)':30s}{'s/frame':>9s}{'overhead':>10s}{'CPU s/frame':>13s}{'overhead':>10s}")
    overheads, cpu_overheads = {}, {}
    for name, values in results.items():
        wall = statistics.median(w for w, _ in values)
        cpu = statistics.median(c for _, c in values)
        overheads[name] = 100 * (wall / base_wall - 1)
        cpu_overheads[name] = 100 * (cpu / base_cpu - 1)
        cells = ("", "") if name == "passes only" else (
            f"{overheads[name]:+8.1f} %", f"{100 * (cpu / base_cpu - 1):+8.1f} %")
        print(f"{name:30s}{wall:9.2f}{cells[0]:>10s}{cpu:13.2f}{cells[1]:>10s}")
    print(f"(load average now {os.getloadavg()[0]:.1f}: other work on the machine makes wall-clock figures noisy)")
    print(f"(stylizing one frame alone, {styles}, read + stylize, no render running: {single:.2f} s)")
    if DENOISE_SECONDS:
        print(f"light denoising inside the render: {statistics.median(DENOISE_SECONDS):.2f} s a frame "
              f"(median of {len(DENOISE_SECONDS)}; OpenImageDenoise in the render's compositor + merging it into the file)")
    overhead = overheads[f"{styles} (overlapped)"]
    verdict = "within" if overhead <= TARGET_OVERHEAD else "OVER"
    print(f"batch with defaults ({styles}, light denoised) adds {overhead:.1f} % wall clock "
          f"({cpu_overheads[f'{styles} (overlapped)']:.1f} % CPU) to the passes alone: "
          f"{verdict} the {TARGET_OVERHEAD:.0f} % target (wall clock; on a loaded machine read the CPU figure)")
    return 0 if overhead <= TARGET_OVERHEAD else 1

if __name__ == "__main__":
    sys.exit(main())
