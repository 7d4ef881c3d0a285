"""Batch renders end to end (scripts/batch_render.py -> blender_addon.batch): real renders in real subprocesses.

Both command forms run for real on every sample scene:

* ``python scripts/batch_render.py scene.blend ARGS`` through the ``bpy`` module;
* Blender's ``blender -b scene.blend --python-exit-code 1 --python scripts/batch_render.py -- ARGS``:
  there is no Blender binary here, so a subprocess does what Blender does (load the
  file, set ``sys.argv`` to Blender's command line, run the script as ``__main__``).

Small renders (160x120, few samples) keep this tier quick.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from blender_addon import batch_options
from toon_core import PRESETS, read_passes
from toon_core.colour import luminance, srgb_decode, srgb_encode
from toon_core.io.image_io import read_png, write_image
from toon_core.measures import near
from toon_core.styles.intensity import resolve_shading, shade

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "batch_render.py"
BLENDS = ROOT / "blend_files"
SCENES = ("suzanne", "still_life", "turntable")
STYLES = ("toon", "debug", "sketch", "pen")
SIZE = (160, 120)  # every sample scene is 320x240: --percent 50 gives the same size
SAMPLES = "8"
FRAME_LINE = re.compile(
    r"^frame\s+(\d+)\s+render\s+([\d.]+) s\s+(?:denoise\s+[\d.]+ s\s+)?stylize\s+([\d.]+) s\s+-> (.+)$", re.M
)
OUR_LINE = re.compile(r"^(batch_render: |frame\s+\d+\s|interrupted)")

# What `blender -b BLEND --python-exit-code 1 --python SCRIPT -- ARGS` does: Blender
# loads BLEND, then runs SCRIPT as __main__ with its own command line in sys.argv.
BLENDER_FORM = """
import runpy, sys
import bpy
blend, script, *args = sys.argv[1:]
bpy.ops.wm.open_mainfile(filepath=blend)
sys.argv = ["blender", "-b", blend, "--python-exit-code", "1", "--python", script, "--", *args]
runpy.run_path(script, run_name="__main__")
"""


def run_python_form(blend: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), str(blend), *args],
        capture_output=True, text=True, timeout=timeout, cwd=ROOT,
    )


def run_blender_form(blend: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", BLENDER_FORM, str(blend), str(SCRIPT), *args],
        capture_output=True, text=True, timeout=timeout, cwd=ROOT,
    )


def read_to_end(process: subprocess.Popen, timeout: float = 120) -> str:
    """The rest of ``process``'s stdout, through the buffer readline() filled (communicate()
    with a timeout reads the pipe itself and would lose what is buffered); then wait for it."""
    watchdog = threading.Timer(timeout, process.kill)
    watchdog.start()
    try:
        rest = process.stdout.read()
        process.wait()
    finally:
        watchdog.cancel()
    return rest


def frame_lines(result: subprocess.CompletedProcess) -> dict[int, tuple[float, float]]:
    return {int(f): (float(r), float(s)) for f, r, s, _ in FRAME_LINE.findall(result.stdout)}


def explain(result: subprocess.CompletedProcess) -> str:
    return f"exit {result.returncode}\n--- stdout\n{result.stdout[-3000:]}\n--- stderr\n{result.stderr[-3000:]}"


def erode(mask: np.ndarray, steps: int = 2) -> np.ndarray:
    out = mask.copy()
    for _ in range(steps):
        shrunk = out.copy()
        shrunk[1:] &= out[:-1]
        shrunk[:-1] &= out[1:]
        shrunk[:, 1:] &= out[:, :-1]
        shrunk[:, :-1] &= out[:, 1:]
        shrunk[[0, -1], :] = False
        shrunk[:, [0, -1]] = False
        out = shrunk
    return out


def shade_levels(rgba: np.ndarray, mask: np.ndarray, cover: float = 0.95) -> int:
    """How many display intensities (to 0.01) it takes to cover ``cover`` of the pixels in ``mask``."""
    intensity = srgb_encode(luminance(srgb_decode(rgba[..., :3])))
    _, counts = np.unique(np.rint(intensity[mask] * 100).astype(int), return_counts=True)
    counts = np.sort(counts)[::-1]
    return int(np.searchsorted(np.cumsum(counts) / counts.sum(), cover) + 1)


def ink(rgba: np.ndarray) -> np.ndarray:
    return rgba[..., :3].mean(axis=-1) < 0.5


# ----------------------------------------------------------------------------
# Both command forms parse to the same options (no render needed)

ARGUMENT_SETS = [
    ["--style", "toon,pen", "--frames", "1-24", "-o", "out/shot_####_{style}.png"],
    ["--style", "debug", "--frames", "1-100x2,150", "--samples", "4", "--resolution", "640", "360",
     "--engine", "EEVEE", "--skip-existing", "--keep-passes", "passes", "-o", "//x_##.exr",
     "--supersample", "2", "--no-denoise-light", "--scheduler", "tcp://farm:8786"],
    ["--style", "pen,sketch", "--percent", "50", "--layers", "12", "--no-outer-lines",
     "--param", "pen.white_threshold=0.6", "--normal-threshold", "37deg", "--denoise", "--serial"],
    [],
]


@pytest.mark.parametrize("args", ARGUMENT_SETS, ids=["issue-example", "render-options", "style-params", "defaults"])
def test_both_command_forms_parse_to_identical_options(args):
    python_form = batch_options.parse_options(["scripts/batch_render.py", "blend_files/suzanne.blend", *args])
    blender_form = batch_options.parse_options(
        ["blender", "-b", "blend_files/suzanne.blend", "--python-exit-code", "1",
         "--python", "scripts/batch_render.py", "--", *args]
    )
    assert vars(python_form) == vars(blender_form)
    assert python_form.blend == str((Path.cwd() / "blend_files/suzanne.blend").resolve())
    assert batch_options.is_blender_form(["blender", "-b", "x.blend", "-P", "s.py", "--", "a.blend"])
    assert not batch_options.is_blender_form(["scripts/batch_render.py", "x.blend", "--style", "toon"])


def test_a_negative_frame_range_is_taken_as_written_in_both_forms():
    for argv in (["scripts/batch_render.py", "x.blend", "--frames", "-3--1"],
                 ["blender", "-b", "x.blend", "--python", "scripts/batch_render.py", "--", "--frames", "-3--1"]):
        options = batch_options.parse_options(argv)
        assert options.frames == "-3--1"


def test_blender_scene_flag_and_style_flags_reach_the_options():
    options = batch_options.parse_options(
        ["blender", "-b", "--factory-startup", "s.blend", "-S", "Shot 2", "-P", "batch_render.py", "--",
         "--style", "toon,pen", "--layers", "7", "--param", "pen.white_threshold=0.6"]
    )
    assert options.blend.endswith("s.blend") and options.scene == "Shot 2"
    assert options.style_params["toon"].layers == 7
    assert options.style_params["pen"].layers == 7
    assert options.style_params["pen"].white_threshold == 0.6
    assert options.style_params["toon"].outer_lines and not options.style_params["pen"].inner_lines


def test_help_says_the_defaults_render_fast():
    result = subprocess.run([sys.executable, str(SCRIPT), "--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, explain(result)
    text = " ".join(result.stdout.split())
    assert f"{batch_options.DEFAULT_SAMPLES} samples and no denoising" in text
    for flag in ("--keep-passes", "--samples", "--resolution", "--percent", "--engine", "--skip-existing",
                 "--layers", "--white-threshold", "--line-width", "--frames", "--denoise",
                 "--no-denoise-light", "--supersample", "--scheduler", "--verbose"):
        assert flag in text
    assert "blender -b" in text and "-- [options]" in text


NO_BPY = """
import runpy, sys
sys.modules["bpy"] = None  # this Python has no Blender
from blender_addon import batch_options
options = batch_options.parse_options(["batch_render.py", "x.blend", "--style", "toon,pen", "--layers", "6"])
assert options.style_params["pen"].layers == 6
sys.argv = ["batch_render.py", sys.argv[1], "--style", "toon"]
runpy.run_path(SCRIPT, run_name="__main__")
"""


def test_options_parse_without_bpy_and_a_python_without_it_is_told_what_to_use():
    code = NO_BPY.replace("SCRIPT", repr(str(SCRIPT)))
    result = subprocess.run([sys.executable, "-c", code, str(BLENDS / "suzanne.blend")],
                            capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert result.returncode == 2, explain(result)
    assert "has no bpy module" in result.stderr and "Traceback" not in result.stderr, explain(result)


# ----------------------------------------------------------------------------
# End to end on every sample scene


@pytest.fixture(scope="module")
def python_form_runs(tmp_path_factory):
    """Each scene rendered once through `python scripts/batch_render.py`, all four styles."""
    runs = {}

    def run(scene: str):
        if scene not in runs:
            folder = tmp_path_factory.mktemp(f"python_form_{scene}")
            frames = "1-2" if scene == "turntable" else "1"
            result = run_python_form(
                BLENDS / f"{scene}.blend", "--style", ",".join(STYLES), "--frames", frames,
                "--resolution", *map(str, SIZE), "--samples", SAMPLES,
                "--keep-passes", str(folder / "passes"),
                "--param", "pen.outer_lines=false", "--param", "pen.white_threshold=0.6", "--band-source", "lit_colour",
                "-o", str(folder / "img" / "shot_####_{style}.png"),
            )
            runs[scene] = (result, folder, [int(f) for f in frames.split("-")])
        return runs[scene]

    return run


@pytest.mark.parametrize("scene", SCENES)
def test_python_form_writes_every_style_with_its_properties(python_form_runs, scene):
    result, folder, frames = python_form_runs(scene)
    assert result.returncode == 0, explain(result)
    lines = frame_lines(result)
    assert sorted(lines) == frames, explain(result)
    assert all(render > 0 and stylize > 0 for render, stylize in lines.values())
    assert f"wrote {len(frames) * len(STYLES)} image(s) from {len(frames)} of {len(frames)} input(s) in" in result.stdout
    assert sorted(p.name for p in (folder / "img").iterdir()) == sorted(
        f"shot_{f:04d}_{s}.png" for f in frames for s in STYLES
    ), "exactly the requested images, no temporary files left"

    for frame in frames:
        passes = read_passes(folder / "passes" / f"{scene}_{frame:04d}.exr")
        images = {s: read_png(folder / "img" / f"shot_{frame:04d}_{s}.png") for s in STYLES}
        for style, image in images.items():
            assert image.shape == (SIZE[1], SIZE[0], 4), style
        assert passes.depth.shape == (SIZE[1], SIZE[0])

        # debug: outer lines pure red, inner lines pure green (where toon has its lines instead)
        debug = np.rint(images["debug"][..., :3] * 255).astype(int)
        toon = np.rint(images["toon"][..., :3] * 255).astype(int)
        red, green = (255, 0, 0), (0, 255, 0)
        outer = np.all(debug == red, axis=-1) & ~np.all(toon == red, axis=-1)
        inner = np.all(debug == green, axis=-1) & ~np.all(toon == green, axis=-1)
        assert outer.sum() > 50 and inner.sum() > 10, (outer.sum(), inner.sum())
        # toon's lines are anti-aliased: dark, not all pure black
        darkness = toon[outer].max(axis=-1)
        assert np.median(darkness) < 64 and (darkness < 128).mean() > 0.8, "toon's outer lines are dark"
        assert toon[inner].mean() < toon[passes.foreground & ~outer & ~inner].mean() * 0.7, "inner lines darken"
        same = ~near(outer | inner, 2)
        assert np.abs(toon[same] - debug[same]).max() <= 1, "away from its lines debug is the toon image"

        # toon: a few flat shades per material (object) off its lines, where the render has many
        index = np.rint(passes.object_index).astype(int)
        smoothing = PRESETS["pen"].light_smoothing  # the styles see the light passes smoothed
        lit = shade(passes, resolve_shading(passes, "auto"), light_smoothing=smoothing).intensity
        rendered = np.dstack([lit] * 3 + [np.ones_like(lit)])
        off_lines = passes.foreground & same
        # --band-source lit_colour (the original shader's bands of albedo x light, whatever the
        # Diffuse Color pass does across a surface): a few shades per object and texture colour
        colour = np.rint(passes.albedo[..., :3] * 8).astype(int) @ np.array([81, 9, 1])
        checked = 0
        for value in np.unique(index[passes.foreground]):
            for surface in np.unique(colour[(index == value) & passes.foreground]):
                region = erode((index == value) & (colour == surface)) & off_lines
                if region.sum() < 150:
                    continue
                checked += 1
                assert shade_levels(images["toon"], region, cover=0.98) <= 5, (scene, value)  # preset: 5 layers
                assert shade_levels(rendered, region, cover=0.98) > 5 or np.ptp(lit[region]) < 0.2
        assert checked >= 2

        # pen (white_threshold 0.6, no outer lines): blank at or above the threshold, ink below;
        # black ink (anti-aliased: grey at its edges) on white
        pen = images["pen"]
        assert np.abs(pen[..., :3] - pen[..., :1]).max() <= 2 / 255, "no colour in pen-and-ink"
        pen_ink = ink(pen)
        light = erode(lit >= 0.6, 2)  # 2 px clear of darker areas, whose lines are anti-aliased
        assert not pen_ink[light].any()
        assert light.sum() > 100, "the check above must cover some pixels"
        dark = (lit < 0.5) & passes.foreground
        assert dark.sum() > 100 and pen_ink[dark].mean() > 0.05

        # sketch: black ink on white, a drawing rather than a fill
        sketch = ink(images["sketch"])
        assert 0.002 < sketch.mean() < 0.4


@pytest.mark.parametrize("scene", SCENES)
def test_blender_form_gives_the_same_images(python_form_runs, scene, tmp_path):
    reference, folder, frames = python_form_runs(scene)
    assert reference.returncode == 0, explain(reference)
    frame_list = "1-2" if scene == "turntable" else "1"
    result = run_blender_form(
        BLENDS / f"{scene}.blend", "--style", ",".join(STYLES), "--frames", frame_list,
        "--percent", "50", "--samples", SAMPLES,
        "--param", "pen.outer_lines=false", "--param", "pen.white_threshold=0.6", "--band-source", "lit_colour",
        "-o", str(tmp_path / "shot_####_{style}.png"),
    )
    assert result.returncode == 0, explain(result)
    assert sorted(frame_lines(result)) == frames
    for frame in frames:
        for style in STYLES:
            ours = read_png(tmp_path / f"shot_{frame:04d}_{style}.png")
            theirs = read_png(folder / "img" / f"shot_{frame:04d}_{style}.png")
            assert ours.shape == theirs.shape == (SIZE[1], SIZE[0], 4)
            differing = np.any(np.abs(ours - theirs) > 2 / 255, axis=-1).mean()
            assert differing < 0.01, (style, differing)


# ----------------------------------------------------------------------------
# Reruns, farms, failures


def test_skip_existing_reruns_only_what_is_missing(tmp_path):
    blend = BLENDS / "turntable.blend"
    args = ["--style", "toon,sketch", "--frames", "1-3", "--resolution", "80", "60", "--samples", "2",
            "--keep-passes", str(tmp_path / "passes"), "-o", str(tmp_path / "t_####_{style}.png")]
    first = run_python_form(blend, *args)
    assert first.returncode == 0, explain(first)
    images = sorted(tmp_path.glob("t_*.png"))
    assert len(images) == 6
    stamps = {p: p.stat().st_mtime_ns for p in images}

    again = run_python_form(blend, *args, "--skip-existing")
    assert again.returncode == 0, explain(again)
    assert frame_lines(again) == {}
    assert again.stdout.count("skipped") >= 3 and "from 0 of 3 input(s), 3 skipped" in again.stdout
    assert {p: p.stat().st_mtime_ns for p in images} == stamps

    (tmp_path / "t_0002_sketch.png").unlink()  # frame 2 incomplete: restylized from its kept passes
    (tmp_path / "t_0003_toon.png").unlink()
    (tmp_path / "passes" / "turntable_0003.exr").unlink()  # frame 3: no passes either, so rendered
    third = run_python_form(blend, *args, "--skip-existing")
    assert third.returncode == 0, explain(third)
    assert re.search(r"^frame\s+2\s+kept passes\s+[\d.]+ s\s+stylize", third.stdout, re.M), third.stdout
    assert sorted(frame_lines(third)) == [3]
    assert "from 2 of 3 input(s), 1 skipped" in third.stdout
    assert (tmp_path / "t_0002_sketch.png").is_file() and (tmp_path / "t_0003_toon.png").is_file()
    assert (tmp_path / "passes" / "turntable_0003.exr").is_file()
    assert stamps[tmp_path / "t_0001_toon.png"] == (tmp_path / "t_0001_toon.png").stat().st_mtime_ns
    assert not [p for p in tmp_path.rglob("*") if "partial" in p.name or p.name.startswith(".")]

    # Kept passes of another size are not reused: the frame is rendered again at the new size.
    (tmp_path / "t_0001_toon.png").unlink()
    resized = [{"80": "64", "60": "50"}.get(a, a) for a in args]
    fourth = run_python_form(blend, *resized, "--skip-existing")
    assert fourth.returncode == 0, explain(fourth)
    assert sorted(frame_lines(fourth)) == [1]
    assert read_png(tmp_path / "t_0001_toon.png").shape[:2] == (50, 64)


def test_frame_ranges_split_across_processes_share_nothing(tmp_path):
    """Two 'machines' render halves of the range at once into one folder."""
    blend = BLENDS / "turntable.blend"
    common = ["--style", "toon,pen", "--resolution", "80", "60", "--samples", "2",
              "-o", str(tmp_path / "farm_####_{style}.png")]
    workers = [
        subprocess.Popen([sys.executable, str(SCRIPT), str(blend), "--frames", frames, *common],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        for frames in ("1-2", "3-4")
    ]
    outputs = [worker.communicate(timeout=120) for worker in workers]
    assert [w.returncode for w in workers] == [0, 0], outputs
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"farm_{f:04d}_{s}.png" for f in range(1, 5) for s in ("toon", "pen")
    )
    assert {int(m) for out, _ in outputs for m in re.findall(r"^frame\s+(\d+)\s+render", out, re.M)} == {1, 2, 3, 4}


def test_a_failed_frame_is_reported_and_the_others_go_on(tmp_path):
    (tmp_path / "f_0002_toon.png").mkdir()  # frame 2's image cannot be written: a folder is in the way
    result = run_python_form(
        BLENDS / "turntable.blend", "--style", "toon", "--frames", "1-3", "--resolution", "80", "60",
        "--samples", "2", "-o", str(tmp_path / "f_####_{style}.png"),
    )
    assert result.returncode == 1, explain(result)
    assert re.search(r"^frame\s+2\s+FAILED", result.stdout, re.M), result.stdout
    assert sorted(frame_lines(result)) == [1, 3]
    assert (tmp_path / "f_0001_toon.png").is_file() and (tmp_path / "f_0003_toon.png").is_file()
    assert "1 input(s) failed:" in result.stdout and "f_0002_toon.png" in result.stdout.split("failed:")[-1]


# ----------------------------------------------------------------------------
# Bad input: exit status 2, a message that says what to do, nothing written


@pytest.fixture(scope="module")
def broken_blends(tmp_path_factory):
    """suzanne.blend saved without a camera, and saved with the Workbench engine."""
    folder = tmp_path_factory.mktemp("broken")
    code = (
        "import bpy, sys\n"
        "bpy.ops.wm.open_mainfile(filepath=sys.argv[1])\n"
        "scene = bpy.context.scene\n"
        "scene.render.engine = 'BLENDER_WORKBENCH'\n"
        "bpy.ops.wm.save_as_mainfile(filepath=sys.argv[2] + '/workbench.blend')\n"
        "scene.render.engine = 'CYCLES'\n"
        "bpy.data.objects.remove(scene.camera)\n"
        "bpy.ops.wm.save_as_mainfile(filepath=sys.argv[2] + '/no_camera.blend')\n"
    )
    made = subprocess.run([sys.executable, "-c", code, str(BLENDS / "suzanne.blend"), str(folder)],
                          capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, explain(made)
    return folder


@pytest.mark.parametrize("form", ["python", "blender"])
@pytest.mark.parametrize(
    "case, expected",
    [
        ("no_camera", "has no camera"),
        ("workbench", "Workbench"),
        ("unwritable", "cannot write images to"),
        ("unknown_style", "valid styles: toon, debug, sketch, pen"),
        ("frames_outside", "whose range is 1-24"),
        ("view_layer", "no view layer 'Nope' in scene 'turntable'; view layers: ViewLayer"),
    ],
)
def test_bad_input_is_a_usage_error(broken_blends, tmp_path, form, case, expected):
    blend = BLENDS / "turntable.blend"
    output = tmp_path / "out" / "x_####_{style}.png"
    args = ["--frames", "1", "--resolution", "80", "60", "--samples", "1", "--style", "toon,pen"]
    if case in ("no_camera", "workbench"):
        blend = broken_blends / f"{case}.blend"
    elif case == "unwritable":
        (tmp_path / "out").write_text("a file where the output folder should be")
    elif case == "unknown_style":
        args[args.index("toon,pen")] = "toon,watercolour"
    elif case == "frames_outside":
        args[1] = "20-30"
    elif case == "view_layer":
        args += ["--view-layer", "Nope"]
    run = run_python_form if form == "python" else run_blender_form
    result = run(blend, *args, "-o", str(output))
    assert result.returncode == 2, explain(result)
    assert expected in result.stderr, explain(result)
    assert frame_lines(result) == {}
    assert not list(tmp_path.rglob("*.png"))


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root can write anywhere")
def test_a_read_only_output_folder_is_a_usage_error(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    result = run_python_form(BLENDS / "turntable.blend", "--frames", "1", "-o", str(locked / "x_####.png"))
    assert result.returncode == 2 and "cannot write images to" in result.stderr, explain(result)


def test_the_readme_batch_commands_parse():
    """Every batch_render.py command line in the README is accepted as written."""
    import shlex

    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"^```(?:sh|bash|console)\n(.*?)^```$", text, re.S | re.M)
    commands = []
    for block in blocks:
        for command in block.replace("\\\n", " ").splitlines():
            command = command.split("  #")[0].strip()
            if "batch_render.py" in command and not command.startswith("make"):
                commands.append(shlex.split(command))
    if not commands:
        pytest.skip("the README shows no batch_render.py command yet")
    for words in commands:
        argv = words[1:] if Path(words[0]).name.startswith("python") else words
        options = batch_options.parse_options(argv)
        assert options.blend and options.style_params


def test_engine_flag_renders_with_eevee_and_blender_output_stays_off_the_terminal(tmp_path):
    """EEVEE prints EGL_BAD_MATCH here, and Blender its log ("Read blend", render progress): hidden unless --verbose."""
    common = ["--engine", "eevee", "--samples", "2", "--resolution", "96", "72", "--frames", "1"]
    result = run_python_form(BLENDS / "suzanne.blend", *common, "--style", "toon,debug",
                             "-o", str(tmp_path / "e_####_{style}.png"))
    assert result.returncode == 0, explain(result)
    assert re.search(r"BLENDER_EEVEE(_NEXT)?, 2 samples", result.stdout), result.stdout
    debug = np.rint(read_png(tmp_path / "e_0001_debug.png")[..., :3] * 255)
    assert debug.shape == (72, 96, 3)
    assert np.all(debug == (255, 0, 0), axis=-1).sum() > 20
    assert result.stderr == "", explain(result)
    assert all(OUR_LINE.match(line) for line in result.stdout.splitlines()), result.stdout

    verbose = run_python_form(BLENDS / "suzanne.blend", *common[2:], "--style", "toon", "--verbose",
                              "-o", str(tmp_path / "v_####.png"))  # Cycles: quicker, chatty too
    assert verbose.returncode == 0, explain(verbose)
    shown = (verbose.stdout + verbose.stderr).splitlines()
    assert any("Read blend" in line for line in shown), explain(verbose)
    assert any(not OUR_LINE.match(line) for line in verbose.stderr.splitlines() + verbose.stdout.splitlines())


def test_denoising_only_when_asked(tmp_path):
    """Plain passes by default; --denoise smooths the render (Combined) of the same samples."""
    from toon_core.io.exr import read_exr

    roughness = {}
    for flag in ("", "--denoise"):
        folder = tmp_path / (flag.strip("-") or "plain")
        result = run_python_form(
            BLENDS / "suzanne.blend", "--frames", "1", "--resolution", "160", "120", "--samples", "1",
            *([flag] if flag else []), "--keep-passes", str(folder), "-o", str(folder / "x_####.png"),
        )
        assert result.returncode == 0, explain(result)
        channels = read_exr(folder / "suzanne_0001.exr").channels
        red = np.asarray(channels[next(n for n in channels if n.endswith("Combined.R"))])
        roughness[flag] = np.abs(np.diff(red, axis=1)).mean()
    assert roughness["--denoise"] < roughness[""] / 2, roughness


def test_light_denoising_and_supersampling_reach_the_render(tmp_path):
    """--supersample 2 renders the passes at twice the size and writes the output size;
    the light denoising (on by default) shows its time in the frame's line, --no-denoise-light none."""
    common = ["--frames", "1", "--resolution", "80", "60", "--samples", "4", "--style", "toon,pen"]
    on = run_python_form(BLENDS / "suzanne.blend", *common, "--supersample", "2", "--keep-passes",
                         str(tmp_path / "on"), "-o", str(tmp_path / "on" / "x_####_{style}.png"))
    assert on.returncode == 0, explain(on)
    assert re.search(r"^frame\s+1\s+render\s+[\d.]+ s\s+denoise\s+[\d.]+ s\s+stylize", on.stdout, re.M), on.stdout
    assert "supersampled 2x" in on.stdout
    assert read_passes(tmp_path / "on" / "suzanne_0001.exr").depth.shape == (120, 160)
    for style in ("toon", "pen"):
        assert read_png(tmp_path / "on" / f"x_0001_{style}.png").shape == (60, 80, 4)

    off = run_python_form(BLENDS / "suzanne.blend", *common, "--no-denoise-light", "--keep-passes",
                          str(tmp_path / "off"), "-o", str(tmp_path / "off" / "x_####_{style}.png"))
    assert off.returncode == 0, explain(off)
    assert sorted(frame_lines(off)) == [1] and "denoise" not in off.stdout, off.stdout
    assert read_passes(tmp_path / "off" / "suzanne_0001.exr").depth.shape == (60, 80)


# ----------------------------------------------------------------------------
# Failures contained: Ctrl-C, outputs that would overwrite each other, damaged kept passes


def test_ctrl_c_stops_the_batch_and_a_rerun_finishes_it(tmp_path):
    """SIGINT during a render: exit 130 soon, only whole images, and --skip-existing does the rest."""
    blend = BLENDS / "turntable.blend"
    images = tmp_path / "img"
    args = ["--style", "toon,pen", "--frames", "1-24", "--resolution", "160", "120", "--no-denoise-light",
            "-o", str(images / "c_####_{style}.png")]
    with open(tmp_path / "stderr.txt", "w+") as errors:
        process = subprocess.Popen([sys.executable, str(SCRIPT), str(blend), *args, "--samples", "32"],
                                   stdout=subprocess.PIPE, stderr=errors, text=True, cwd=ROOT)
        seen = []
        while line := process.stdout.readline():  # wait until a frame is written: the renders are running
            seen.append(line)
            if FRAME_LINE.match(line):
                break
        interrupted_at = time.monotonic()
        process.send_signal(signal.SIGINT)
        rest = read_to_end(process)
        stopped_after = time.monotonic() - interrupted_at
        errors.seek(0)
        first = subprocess.CompletedProcess(process.args, process.returncode, "".join(seen) + rest, errors.read())
    assert first.returncode == 130, explain(first)
    assert "interrupted" in first.stdout and "rerun with --skip-existing" in first.stdout, explain(first)
    written = sorted(frame_lines(first))
    assert 1 <= len(written) < 24, explain(first)
    assert stopped_after < 30, stopped_after  # the frame being rendered, not the other twenty
    names = sorted(p.name for p in images.iterdir())
    assert not [n for n in names if n.startswith(".") or "partial" in n], names
    assert names == sorted(f"c_{f:04d}_{s}.png" for f in written for s in ("toon", "pen")), (names, explain(first))
    for name in names:
        assert read_png(images / name).shape == (120, 160, 4)

    rerun = run_python_form(blend, *args, "--samples", "1", "--skip-existing")
    assert rerun.returncode == 0, explain(rerun)
    assert sorted(frame_lines(rerun)) == sorted(set(range(1, 25)) - set(written))
    assert sorted(p.name for p in images.iterdir()) == sorted(
        f"c_{f:04d}_{s}.png" for f in range(1, 25) for s in ("toon", "pen"))


def test_a_second_ctrl_c_stops_at_once(tmp_path):
    """The first Ctrl-C waits for the frame being rendered; a second one does not."""
    images = tmp_path / "img"
    process = subprocess.Popen(
        [sys.executable, str(SCRIPT), str(BLENDS / "turntable.blend"), "--style", "toon", "--frames", "1-24",
         "--resolution", "320", "240", "--samples", "1024", "--no-denoise-light", "-o", str(images / "h_####.png")],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=ROOT)
    seen = [process.stdout.readline()]  # the header: the scene is loaded, the first render starts
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    seen.append(process.stdout.readline())  # "interrupted: stopping after the frame being rendered ..."
    second = time.monotonic()
    process.send_signal(signal.SIGINT)
    rest = read_to_end(process)
    output = "".join(seen) + rest
    assert process.returncode == 130, output
    assert time.monotonic() - second < 10, "a 1024-sample frame (a minute here) was not waited for"
    assert "stopping after the frame being rendered" in output and "stopping now" in output, output
    assert not [p for p in tmp_path.rglob("*") if p.is_file() and p.name.startswith(".")]


@pytest.mark.parametrize("form", ["python", "blender"])
def test_several_frames_into_one_file_is_a_usage_error(tmp_path, form):
    run = run_python_form if form == "python" else run_blender_form
    result = run(BLENDS / "turntable.blend", "--frames", "1-2", "--style", "toon", "-o", str(tmp_path / "x.png"))
    assert result.returncode == 2, explain(result)
    assert "several frames would write the same file" in result.stderr and "####" in result.stderr
    assert not list(tmp_path.iterdir())


def test_damaged_kept_passes_are_rendered_again(tmp_path):
    """A kept EXR is reused only if it reads whole at this size; a truncated one is rendered again."""
    from toon_core.io.exr import read_exr

    blend = BLENDS / "turntable.blend"
    kept = tmp_path / "passes"
    args = ["--style", "toon", "--frames", "1-2", "--resolution", "80", "60", "--samples", "2",
            "--keep-passes", str(kept), "-o", str(tmp_path / "t_####.png")]
    first = run_python_form(blend, *args)
    assert first.returncode == 0, explain(first)
    for frame in (1, 2):
        (tmp_path / f"t_{frame:04d}.png").unlink()
    damaged = kept / "turntable_0002.exr"
    data = damaged.read_bytes()
    damaged.write_bytes(data[: len(data) * 2 // 3])  # the pixels cut short, the header intact
    assert tuple(read_exr(damaged, header_only=True).size) == (80, 60), "its header alone looks fine"

    again = run_python_form(blend, *args, "--skip-existing")
    assert again.returncode == 0, explain(again)
    assert re.search(r"^frame\s+1\s+kept passes", again.stdout, re.M), again.stdout
    assert sorted(frame_lines(again)) == [2], "frame 2 rendered again, frame 1 reused"
    assert read_passes(damaged).depth.shape == (60, 80), "the kept passes are whole again"
    assert read_png(tmp_path / "t_0002.png").shape == (60, 80, 4)


# ----------------------------------------------------------------------------
# Newcomer path: stills, kept-pass names, Blender sessions, farms


@pytest.fixture(scope="module")
def default_range_still(tmp_path_factory):
    """suzanne.blend saved as my_still.blend with Blender's default 1-250 range, at frame 7;
    and the frame ranges of the sample scenes."""
    folder = tmp_path_factory.mktemp("still")
    code = (
        "import bpy, json, sys\n"
        "ranges = {}\n"
        "for name in ('suzanne', 'still_life', 'turntable'):\n"
        "    bpy.ops.wm.open_mainfile(filepath=f'{sys.argv[1]}/{name}.blend')\n"
        "    s = bpy.context.scene\n"
        "    ranges[name] = [s.frame_start, s.frame_end, s.frame_current]\n"
        "bpy.ops.wm.open_mainfile(filepath=f'{sys.argv[1]}/suzanne.blend')\n"
        "scene = bpy.context.scene\n"
        "scene.frame_start, scene.frame_end = 1, 250\n"
        "scene.frame_current = 7\n"
        "bpy.ops.wm.save_as_mainfile(filepath=sys.argv[2] + '/my_still.blend')\n"
        "print('RANGES', json.dumps(ranges))\n"
    )
    made = subprocess.run([sys.executable, "-c", code, str(BLENDS), str(folder)],
                          capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, explain(made)
    ranges = json.loads(made.stdout.split("RANGES", 1)[1])
    return folder / "my_still.blend", ranges


def test_the_sample_stills_have_one_frame(default_range_still):
    _, ranges = default_range_still
    assert ranges == {"suzanne": [1, 1, 1], "still_life": [1, 1, 1], "turntable": [1, 24, 1]}


def test_a_scene_without_animation_renders_its_current_frame_once(default_range_still, tmp_path):
    blend, _ = default_range_still
    common = ["--style", "toon", "--resolution", "80", "60", "--samples", "2", "--keep-passes", str(tmp_path / "kept")]
    result = run_python_form(blend, *common, "-o", str(tmp_path / "img" / "s_####.png"))
    assert result.returncode == 0, explain(result)
    assert sorted(frame_lines(result)) == [7], explain(result)
    assert "has no animation: rendering its current frame, 7, once" in result.stdout
    assert [p.name for p in (tmp_path / "img").iterdir()] == ["s_0007.png"]
    # Kept passes are <blend>_####.exr (the scene inside is called 'suzanne').
    assert [p.name for p in (tmp_path / "kept").iterdir()] == ["my_still_0007.exr"]

    asked = run_python_form(blend, *common, "--frames", "2-3", "-o", str(tmp_path / "img" / "s_####.png"))
    assert asked.returncode == 0, explain(asked)
    assert sorted(frame_lines(asked)) == [2, 3] and "has no animation" not in asked.stdout


SESSION = """
import json, os, signal, sys
import bpy
from blender_addon import batch

blend, out = sys.argv[1:]
bpy.ops.wm.open_mainfile(filepath=blend)
scene = bpy.context.scene
scene.frame_set(5)

def state():
    render = scene.render
    return [render.engine, render.resolution_x, render.resolution_y, render.resolution_percentage,
            scene.frame_current, repr(signal.getsignal(signal.SIGINT)), repr(signal.getsignal(signal.SIGTERM)),
            os.fstat(1).st_ino, os.fstat(2).st_ino, len(bpy.app.handlers.render_cancel)]

before = state()
common = ["batch_render.py", blend, "--style", "toon", "--resolution", "64", "48"]
codes = [  # EEVEE and 64x48 set, then a usage error: frames outside the range; no such view layer
    batch.main(common + ["--engine", "eevee", "--frames", "30-31", "-o", out + "/a_####.png"]),
    batch.main(common + ["--engine", "eevee", "--frames", "2", "-o", out + "/a_####.png", "--view-layer", "Nope"]),
    batch.main(common + ["--frames", "2", "--samples", "1", "-o", out + "/b_####.png"]),  # a render at 64x48
]
print("STATE", json.dumps({"before": before, "after": state(), "codes": codes}), flush=True)
"""


def test_main_inside_a_blender_session_puts_everything_back(tmp_path):
    """Engine, resolution, frame, signal handlers, stdout/stderr: as they were, after errors too."""
    result = subprocess.run([sys.executable, "-c", SESSION, str(BLENDS / "turntable.blend"), str(tmp_path)],
                            capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert result.returncode == 0 and "STATE" in result.stdout, explain(result)
    state = json.loads(result.stdout.split("STATE", 1)[1].splitlines()[0])
    assert state["codes"] == [2, 2, 0], explain(result)
    assert state["after"] == state["before"], explain(result)
    assert state["before"][:5] == ["CYCLES", 320, 240, 100, 5]
    assert [p.name for p in tmp_path.iterdir()] == ["b_0002.png"]
    assert read_png(tmp_path / "b_0002.png").shape == (48, 64, 4)
    assert "whose range is 1-24" in result.stderr and "no view layer 'Nope'" in result.stderr


@pytest.mark.farm
def test_frames_render_on_a_dask_cluster(tmp_path):
    """--scheduler: two worker processes render and stylize the frames; the client reports them."""
    pytest.importorskip("distributed")
    from toon_core.batch.farm import LocalFarm

    with LocalFarm(workers=2, directory=tmp_path / "farm") as farm:
        result = run_python_form(
            BLENDS / "turntable.blend", "--scheduler", farm.address, "--frames", "1-4",
            "--resolution", "160", "90", "--samples", "4", "--style", ",".join(STYLES),
            "-o", str(tmp_path / "img" / "t_####_{style}.png"), timeout=300,
        )
    assert result.returncode == 0, explain(result)
    assert sorted(frame_lines(result)) == [1, 2, 3, 4], explain(result)
    assert f"on {farm.address}" in result.stdout
    assert sorted(p.name for p in (tmp_path / "img").iterdir()) == sorted(
        f"t_{f:04d}_{s}.png" for f in range(1, 5) for s in STYLES)
    for path in (tmp_path / "img").iterdir():
        assert read_png(path).shape == (90, 160, 4)


# ----------------------------------------------------------------------------
# make demo and its contact sheet


def test_contact_sheet_places_each_picture_under_its_labels(tmp_path):
    """scripts/make_gallery.py (a real subprocess) on two folders of flat pictures."""
    colours = {"toon": (1, 0, 0), "debug": (0, 1, 0), "sketch": (0, 0, 1), "pen": (1, 1, 0)}
    for scene in ("one", "two"):
        (tmp_path / scene).mkdir()
        for style, rgb in colours.items():
            if scene == "two" and style == "sketch":
                continue  # missing: a grey cell
            alpha = 0.0 if scene == "two" and style == "pen" else 1.0  # transparent: white on the sheet
            picture = np.dstack([np.full((30, 40), c, np.float32) for c in rgb] + [np.full((30, 40), alpha, np.float32)])
            write_image(tmp_path / scene / f"{scene}_0001_{style}.png", picture)
    sheet_path = tmp_path / "sheet.png"
    made = subprocess.run([sys.executable, str(ROOT / "scripts" / "make_gallery.py"), str(tmp_path),
                           "-o", str(sheet_path), "--cell-width", "80"], capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, explain(made)
    assert str(sheet_path) in made.stdout
    sheet = read_png(sheet_path)
    # Labels at scale 2: 7-px glyphs doubled, 8 px of padding around; cells 80 x 60 with 8 px between.
    header = 7 * 2 + 16
    assert sheet.shape[0] == header + 2 * 60 + 3 * 8
    centres = []
    for row in range(2):
        for column in range(4):
            centres.append(sheet[header + 8 + row * 68 + 30, sheet.shape[1] - 8 - (4 - column) * 88 + 40, :3])
    expected = [colours[s] for s in colours] + [colours["toon"], colours["debug"], (0.8, 0.8, 0.8), (1, 1, 1)]
    np.testing.assert_allclose(np.array(centres), np.array(expected, np.float32), atol=1 / 255)
    assert (sheet[:header, :, :3] < 0.5).any(), "column labels drawn in the header"
    assert (sheet[header:, :40, :3] < 0.5).any(), "row labels drawn on the left"


def test_demo_renders_every_scene_in_every_style_and_the_gallery(tmp_path):
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "demo.py"), "--out", str(tmp_path), "--samples", "4"],
                            capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert result.returncode == 0, explain(result)
    for scene in SCENES:
        for style in PRESETS:  # every style, hatch included
            assert list((tmp_path / scene).glob(f"{scene}_*_{style}.png")), (scene, style)
    assert len(list((tmp_path / "turntable").glob("*_toon.png"))) == 4
    gallery = read_png(tmp_path / "gallery.png")
    assert gallery.shape[0] > 3 * 180 and gallery.shape[1] > 4 * 240
    assert str(tmp_path / "gallery.png") in result.stdout
