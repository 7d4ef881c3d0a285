"""The toon-core command, run for real as a subprocess."""

import os
import pty
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from toon_core.io.exr import write_passes
from toon_core.io.image_io import read_png
from toon_core.synthetic import still_life

TOON_CORE = [sys.executable, "-m", "toon_core"]


def run(*args, cwd=None):
    return subprocess.run([*TOON_CORE, *map(str, args)], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    """Three frames shot_0001..0003.exr (Blender 5 layout) in a folder."""
    folder = tmp_path_factory.mktemp("frames")
    passes = still_life(96, 64)
    for frame in (1, 2, 3):
        write_passes(folder / f"shot_{frame:04d}.exr", passes)
    return folder


def test_console_script_and_module_both_run():
    script = Path(sys.executable).with_name("toon-core")
    assert subprocess.run([script, "presets"], capture_output=True).returncode == 0
    result = run("presets")
    assert result.returncode == 0
    for name in ("toon", "debug", "sketch", "pen"):
        assert f"\n{name} (" in "\n" + result.stdout
    assert "white_threshold" in result.stdout and "0.8" in result.stdout


def test_info_lists_roles_size_camera_and_styles(frames):
    result = run("info", frames / "shot_0001.exr")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "96x64" in out and "ViewLayer.Depth.Z" in out and "ViewLayer.Diffuse Color.R" in out
    assert "camera known: yes" in out and "styles: toon, debug, sketch, pen" in out


def test_info_on_a_file_missing_albedo_says_how_to_fix_it(tmp_path):
    import OpenEXR

    z = np.ones((4, 4), np.float32)
    OpenEXR.File({"type": OpenEXR.scanlineimage}, {"ViewLayer.Depth.Z": z}).write(str(tmp_path / "depth_only.exr"))
    result = run("info", tmp_path / "depth_only.exr")
    assert result.returncode == 1
    assert "albedo       (missing)" in result.stdout and "Diffuse ▸ Color" in result.stdout


def test_stylize_every_style_from_one_read(frames, tmp_path):
    result = run("stylize", frames / "shot_0002.exr", "-o", tmp_path / "f_{style}.png", "--style", "toon,debug,sketch,pen")
    assert result.returncode == 0, result.stderr
    images = {s: read_png(tmp_path / f"f_{s}.png") for s in ("toon", "debug", "sketch", "pen")}
    assert all(img.shape == (64, 96, 4) for img in images.values())
    debug = images["debug"][..., :3]
    assert np.all(debug == (1, 0, 0), axis=-1).any() and np.all(debug == (0, 1, 0), axis=-1).any()
    pen = images["pen"][..., :3]
    assert np.all(pen == pen[..., :1]) and pen.min() < 0.3 and pen.max() == 1.0  # black ink on white


def test_frame_patterns_jobs_and_skip_existing(frames, tmp_path):
    out = tmp_path / "out_####_{style}.png"
    result = run("stylize", frames / "shot_####.exr", "--frames", "1-3", "-o", out, "--style", "toon,pen", "--jobs", "2")
    assert result.returncode == 0, result.stderr
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == [f"out_{f:04d}_{s}.png" for f in (1, 2, 3) for s in ("pen", "toon")]
    before = {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
    (tmp_path / "out_0002_pen.png").unlink()
    again = run("stylize", frames / "shot_####.exr", "--frames", "1-3", "-o", out, "--style", "toon,pen", "--skip-existing")
    assert again.returncode == 0 and "skipping 2 frame(s)" in again.stderr
    for path, mtime in before.items():
        if path.name.startswith(("out_0001", "out_0003")):
            assert path.stat().st_mtime_ns == mtime
    assert (tmp_path / "out_0002_pen.png").exists()


def test_style_flags_reach_the_styles(frames, tmp_path):
    few = run("stylize", frames / "shot_0001.exr", "-o", tmp_path / "few.png", "--style", "pen", "--layers", "10")
    many = run("stylize", frames / "shot_0001.exr", "-o", tmp_path / "many.png", "--style", "pen",
               "--param", "pen.layers=200", "--no-outer-lines")
    assert few.returncode == many.returncode == 0, few.stderr + many.stderr
    ink = {name: (1 - read_png(tmp_path / f"{name}.png")[..., 0]).sum() for name in ("few", "many")}
    assert ink["many"] > ink["few"]
    angle = run("stylize", frames / "shot_0001.exr", "-o", tmp_path / "a.png", "--normal-threshold", "20deg")
    assert angle.returncode == 0, angle.stderr


def test_one_bad_input_fails_the_run_but_not_the_others(frames, tmp_path):
    broken = tmp_path / "broken_0002.exr"
    broken.write_bytes(b"nope")
    result = run("stylize", frames / "shot_0001.exr", broken, frames / "shot_0003.exr",
                 "-o", tmp_path / "o_####.png")
    assert result.returncode == 1
    assert (tmp_path / "o_0001.png").exists() and (tmp_path / "o_0003.png").exists()
    assert "1 input(s) failed" in result.stderr and "broken_0002.exr is not an OpenEXR file" in result.stderr


@pytest.mark.parametrize("args, message", [
    (["--style", "watercolour"], "unknown style 'watercolour'; valid styles: toon, debug, sketch, pen"),
    (["--layers", "0", "--style", "pen"], "layers must be in [1, 1000], got 0"),
    (["--white-threshold", "0.5", "--style", "toon"], "not to toon"),
    (["--param", "pen.layers=3", "--style", "toon"], "style 'pen' is not among --style toon"),
    (["--retries", "-5"], "argument --retries: expected 0 or more, got -5"),
    (["--threads", "0"], "argument --threads: expected a number of at least 1, got 0"),
    (["--worker-timeout", "0"], "argument --worker-timeout: expected a number of seconds above 0"),
    (["--scheduler", ""], "argument --scheduler: '': give the scheduler's address"),
])
def test_usage_errors_exit_2_with_a_clear_message(frames, tmp_path, args, message):
    result = run("stylize", frames / "shot_0001.exr", "-o", tmp_path / "x_{style}.png", *args)
    assert result.returncode == 2 and message in result.stderr
    assert not list(tmp_path.iterdir())


def test_an_output_that_is_an_input_is_refused(frames, tmp_path):
    copy = tmp_path / "same.exr"
    copy.write_bytes((frames / "shot_0001.exr").read_bytes())
    result = run("stylize", copy, "-o", copy)
    assert result.returncode == 2 and "is one of the inputs" in result.stderr
    assert copy.read_bytes() == (frames / "shot_0001.exr").read_bytes()


def test_a_missing_output_folder_is_created_and_a_file_in_the_way_is_named(frames, tmp_path):
    result = run("stylize", frames / "shot_0001.exr", "-o", tmp_path / "new" / "deeper" / "a.png")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "new" / "deeper" / "a.png").is_file()
    folder = run("stylize", frames / "shot_####.exr", "--frames", "1-2", "-o", f"{tmp_path / 'newdir'}/")
    assert folder.returncode == 0, folder.stderr
    assert sorted(p.name for p in (tmp_path / "newdir").iterdir()) == ["shot_0001_toon.png", "shot_0002_toon.png"]
    (tmp_path / "plain").write_text("a file")
    through = run("stylize", frames / "shot_0001.exr", "-o", tmp_path / "plain" / "a.png")
    assert through.returncode == 2 and f"{tmp_path / 'plain'} is a file, not a folder" in through.stderr
    if os.geteuid() != 0:  # root can write anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        assert run("stylize", frames / "shot_0001.exr", "-o", locked / "a.png").returncode == 1


def test_pass_map_flags_read_other_renderers(tmp_path):
    import OpenEXR

    p = still_life(48, 32)
    channels = {"depth": p.depth, **{f"N.{c}": p.normal[..., i] for i, c in enumerate("XYZ")},
                **{f"base.{c}": p.albedo[..., i] for i, c in enumerate("RGB")}, "A": p.alpha}
    OpenEXR.File({"type": OpenEXR.scanlineimage, "worldToCamera": p.world_to_camera},
                 {k: np.ascontiguousarray(v) for k, v in channels.items()}).write(str(tmp_path / "other.exr"))
    missing = run("stylize", tmp_path / "other.exr", "-o", tmp_path / "a.png")
    assert missing.returncode == 1 and "--pass ROLE=NAME" in missing.stderr
    mapped = run("stylize", tmp_path / "other.exr", "-o", tmp_path / "b.png",
                 "--pass", "depth=depth", "--pass", "normal=N", "--pass", "albedo=base", "--pass", "alpha=A")
    assert mapped.returncode == 0, mapped.stderr
    assert read_png(tmp_path / "b.png").shape == (32, 48, 4)


def test_a_progress_bar_on_a_terminal_and_a_line_per_frame_otherwise(frames, tmp_path):
    import fcntl
    import struct
    import termios

    args = [*TOON_CORE, "stylize", str(frames / "shot_####.exr"), "--frames", "1-3", "-o", str(tmp_path / "p_####.png")]
    piped = subprocess.run(args, capture_output=True, text=True)
    assert piped.returncode == 0, piped.stderr
    lines = [line for line in piped.stderr.splitlines() if line.startswith("frame")]
    assert len(lines) == 3 and "\r" not in piped.stderr
    assert lines[1].startswith("frame     2  stylize") and lines[1].endswith(f"-> {tmp_path / 'p_0002.png'}")
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    with subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=follower) as process:
        os.close(follower)
        output = b""
        while True:
            try:
                chunk = os.read(leader, 1024)
            except OSError:
                break
            if not chunk:
                break
            output += chunk
    os.close(leader)
    assert process.returncode == 0 and b"3/3 frames" in output and b"\r" in output
    assert b"frame     2  stylize" not in output  # the bar replaces the lines


def test_a_colourless_sequence_warns_once_for_the_run_and_still_writes(tmp_path):
    """Unlit/emission-only materials leave the diffuse colour black: one warning line, not one per frame."""
    import dataclasses

    passes = still_life(96, 64)
    black = dataclasses.replace(passes, albedo=np.zeros_like(passes.albedo))
    for frame in (1, 2):
        write_passes(tmp_path / f"dark_{frame:04d}.exr", black)
    result = run("stylize", tmp_path / "dark_####.exr", "--frames", "1-2",
                 "-o", tmp_path / "out_####_{style}.png", "--style", "toon")
    assert result.returncode == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1, result.stderr
    assert "Emission" in warnings[0] and "Traceback" not in result.stderr
    assert "ToonWarning" not in result.stderr  # our line, not Python's warning format
    assert (tmp_path / "out_0001_toon.png").exists() and (tmp_path / "out_0002_toon.png").exists()


def test_threads_above_the_cpus_share_are_capped_and_said(frames, tmp_path):
    from toon_core.batch.runner import cpu_count, threads_per_process, worker_count

    workers = worker_count(2, 3)
    result = run("stylize", frames / "shot_####.exr", "--frames", "1-3", "-o", tmp_path / "o_####.png",
                 "--jobs", "2", "--threads", "64")
    assert result.returncode == 0, result.stderr
    share = threads_per_process(None, workers)
    assert share == max(1, cpu_count() // workers)
    assert (f"--threads 64: using {share} thread(s) in each of {workers} process(es) ({cpu_count()} CPUs)"
            in result.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o_0001.png", "o_0002.png", "o_0003.png"]
