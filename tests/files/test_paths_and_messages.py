"""Issue 16, items 12-17 and the folder-output name: paths, write errors and messages.

Every test runs the real ``toon-core`` command on real EXR files (and, for a full
disk, a real 64 kB tmpfs when this runs as root; a real file size limit
otherwise) and checks what the user sees.
"""

from __future__ import annotations

import os
import resource
import shutil
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

import toon_core
from toon_core.io.atomic import atomic_path, is_partial
from toon_core.io.exr import write_passes
from toon_core.io.image_io import read_png
from toon_core.synthetic import still_life

TOON_CORE = [sys.executable, "-m", "toon_core"]


def run(*args, timeout=600, **kwargs):  # a first Numba compile of every style can take minutes on a loaded machine
    return subprocess.run([*TOON_CORE, *map(str, args)], capture_output=True, text=True, timeout=timeout, **kwargs)


def assert_clean(result):
    for text in (result.stdout, result.stderr):
        assert "Traceback" not in text and "RuntimeWarning" not in text and "unexpected error" not in text, text[-3000:]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    folder = tmp_path_factory.mktemp("small")
    write_passes(folder / "good_0001.exr", still_life(48, 32))
    return folder / "good_0001.exr"


@pytest.fixture(scope="module")
def large(tmp_path_factory):
    """800x600: its PNGs (tens of kB) do not fit a 64 kB disk."""
    folder = tmp_path_factory.mktemp("large")
    write_passes(folder / "large_0001.exr", still_life(800, 600))
    return folder / "large_0001.exr"


# ----------------------------------------------------------------------------
# Item 12: long names


@pytest.mark.parametrize("length", [239, 251])
def test_legal_long_output_names_are_written(small, tmp_path, length):
    name = "x" * (length - 4) + ".png"
    result = run("stylize", small, "-o", tmp_path / name)
    assert_clean(result)
    assert result.returncode == 0, result.stderr
    assert read_png(tmp_path / name).shape == (32, 48, 4)
    assert [p.name for p in tmp_path.iterdir()] == [name]  # no temporary file left


def test_a_long_unicode_name_counts_bytes(small, tmp_path):
    name = "é" * 125 + ".png"  # 254 bytes in UTF-8
    result = run("stylize", small, "-o", tmp_path / name)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / name).is_file()


@pytest.mark.parametrize("output", ["x" * 252 + ".png", "x" * 300 + "/a.png"])
def test_a_name_over_the_limit_is_a_usage_error_up_front(small, tmp_path, output):
    result = run("stylize", small, "-o", tmp_path / output)
    assert_clean(result)
    assert result.returncode == 2
    assert "bytes long, over the file system's limit of 255; choose a shorter name" in result.stderr
    assert list(tmp_path.iterdir()) == []


def test_long_temporary_names_are_still_swept_when_stale(tmp_path):
    """A writer killed mid-write leaves a shortened temporary name; the next writer of that target removes it."""
    target = tmp_path / ("y" * 245 + ".png")
    script = ("import os, sys; from toon_core.io.atomic import atomic_path\n"
              "with atomic_path(sys.argv[1]) as t:\n    t.write_bytes(b'half'); os.kill(os.getpid(), 9)\n")
    subprocess.run([sys.executable, "-c", script, str(target)], timeout=60)
    left = [p for p in tmp_path.iterdir()]
    assert len(left) == 1 and is_partial(left[0]) and len(os.fsencode(left[0].name)) <= 255
    os.utime(left[0], (1e9, 1e9))  # stale by age too: the dead writer's pid may already be someone else's
    with atomic_path(target) as temporary:
        temporary.write_bytes(b"whole")
    assert sorted(tmp_path.iterdir()) == [target]


# ----------------------------------------------------------------------------
# Item 13: write errors name the output


@pytest.fixture
def full_disk(tmp_path):
    """A 64 kB tmpfs (needs root); skipped where it cannot be mounted."""
    folder = tmp_path / "tiny"
    folder.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {mounted.stderr!r}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], capture_output=True)


@pytest.mark.parametrize("suffix", [".png", ".exr"])
def test_a_full_disk_names_the_output(large, full_disk, suffix):
    output = full_disk / f"large_{{style}}{suffix}"
    result = run("stylize", large, "-o", output, "--style", "toon,pen")
    assert_clean(result)
    assert result.returncode == 1
    failed = next(line for line in result.stderr.splitlines() if "FAILED" in line)
    assert f"cannot write {full_disk}/large_" in failed and "No space left on device (the disk is full)" in failed
    assert ".partial" not in result.stderr
    assert [p for p in full_disk.iterdir() if p.name.startswith(".")] == []
    assert not any(p.name.startswith("large_") for p in full_disk.iterdir())  # the frame's images: none or all


def test_a_file_size_limit_names_the_output(large, tmp_path):
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() then fails with EFBIG, as with ulimit -f

    # the NumPy styles: a size limit would also stop Numba writing its cache
    result = run("stylize", large, "-o", tmp_path / "big.png", preexec_fn=limit, env=REFERENCE)
    assert_clean(result)
    assert result.returncode == 1
    assert f"cannot write {tmp_path / 'big.png'}: File too large (over the file size limit: ulimit -f?)" in result.stderr
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------
# Item 14: --skip-existing with every frame skipped still sweeps


def test_skip_existing_sweeps_killed_writers_files_when_nothing_runs(small, tmp_path):
    out = tmp_path / "out"
    first = run("stylize", small, "-o", out / "a_{style}.png", "--style", "toon,pen")
    assert first.returncode == 0, first.stderr
    host = socket.gethostname().split(".")[0]
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    stale = out / f".a_toon.png.{host}.{dead}.x1y2z3.partial.png"
    stale.write_bytes(b"half a png")
    again = run("stylize", small, "-o", out / "a_{style}.png", "--style", "toon,pen", "--skip-existing")
    assert_clean(again)
    assert again.returncode == 0, again.stderr
    assert "skipping 1 frame(s)" in again.stderr
    assert not stale.exists()
    assert sorted(p.name for p in out.iterdir()) == ["a_pen.png", "a_toon.png"]


# ----------------------------------------------------------------------------
# Item 15: a file whose name holds '#'


def test_an_existing_file_named_with_a_hash_is_read_as_that_file(small, tmp_path):
    literal = tmp_path / "take#2_0005.exr"
    literal.write_bytes(small.read_bytes())
    result = run("stylize", literal, "-o", tmp_path / "out" / "t_####.png")
    assert_clean(result)
    assert result.returncode == 0, result.stderr
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["t_0005.png"]
    to_folder = run("stylize", literal, "-o", f"{tmp_path / 'folder'}/")
    assert to_folder.returncode == 0, to_folder.stderr
    assert [p.name for p in (tmp_path / "folder").iterdir()] == ["take#2_0005_toon.png"]
    # with --frames, a '#' is the frame, whatever exists
    (tmp_path / "shot_0001.exr").write_bytes(small.read_bytes())
    pattern = run("stylize", tmp_path / "shot_####.exr", "--frames", "1", "-o", tmp_path / "p_####.png")
    assert pattern.returncode == 0, pattern.stderr
    missing = run("stylize", tmp_path / "nothere_####.exr", "-o", tmp_path / "q.png")
    assert missing.returncode == 2 and "is a frame pattern: say which frames with --frames" in missing.stderr


def test_a_folder_output_keeps_the_input_name_as_it_is(small, tmp_path):
    """x_{style}.exr into a folder: x_{style}_toon.png, not x_toon_toon.png."""
    for name in ("x_{style}.exr", "y_####.exr"):
        (tmp_path / name).write_bytes(small.read_bytes())
    result = run("stylize", tmp_path / "x_{style}.exr", tmp_path / "y_####.exr", "-o", f"{tmp_path / 'out'}/",
                 "--style", "toon,pen")
    assert_clean(result)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "x_{style}_pen.png", "x_{style}_toon.png", "y_####_pen.png", "y_####_toon.png"]


# ----------------------------------------------------------------------------
# Item 16: no NumPy warnings for bad values


def half_file(path, passes, compression):
    planes = {"ViewLayer.Depth.Z": passes.depth}
    for index, c in enumerate("XYZ"):
        planes[f"ViewLayer.Normal.{c}"] = passes.normal[..., index]
    for index, c in enumerate("RGB"):
        planes[f"ViewLayer.DiffCol.{c}"] = passes.albedo[..., index]
        planes[f"ViewLayer.DiffDir.{c}"] = passes.light[..., index]
    with np.errstate(over="ignore"):  # 1e10 is inf in half floats: that is the point
        halves = {name: np.ascontiguousarray(plane, np.float16) for name, plane in planes.items()}
    OpenEXR.File({"compression": compression, "type": OpenEXR.scanlineimage}, halves).write(str(path))
    return path


ALL_STYLES = "toon,debug,sketch,pen,hatch"
REFERENCE = {**os.environ, "TOON_CORE_BACKEND": "numpy"}  # the NumPy styles: where RuntimeWarnings came from


def test_nan_and_inf_values_give_one_line_and_no_numpy_warning(tmp_path):
    p = still_life(120, 90)
    depth, normal, albedo, light = p.depth.copy(), p.normal.copy(), p.albedo.copy(), p.light.copy()
    depth[:10], depth[-5:], depth[20:25] = np.nan, np.inf, -np.inf
    normal[30:35], normal[40:45] = np.nan, np.inf
    albedo[50:55], albedo[56:60] = np.nan, np.inf
    light[60:65], light[66:70] = np.inf, np.nan
    with np.errstate(invalid="ignore"):
        passes = toon_core.Passes(depth=depth, normal=normal, albedo=albedo, light=light)
    write_passes(tmp_path / "nan_0001.exr", passes)
    result = run("stylize", tmp_path / "nan_0001.exr", "-o", f"{tmp_path / 'out'}/", "--style", ALL_STYLES,
                 env=REFERENCE)
    assert_clean(result)
    assert result.returncode == 0, result.stderr
    notes = [line for line in result.stderr.splitlines() if "NaN or infinite values" in line]
    assert len(notes) == 1 and "nan_0001.exr" in notes[0], result.stderr
    for style in ALL_STYLES.split(","):
        image = read_png(tmp_path / "out" / f"nan_0001_{style}.png")
        assert np.isfinite(image).all()


@pytest.mark.parametrize("compression", ["B44_COMPRESSION", "DWAA_COMPRESSION", "PIZ_COMPRESSION"])
def test_half_float_files_give_no_numpy_warning(tmp_path, compression):
    path = half_file(tmp_path / "half_0001.exr", still_life(120, 90), getattr(OpenEXR, compression))
    result = run("stylize", path, "-o", f"{tmp_path / 'out'}/", "--style", ALL_STYLES, env=REFERENCE)
    assert_clean(result)
    assert result.returncode == 0, result.stderr
    lossy = compression != "PIZ_COMPRESSION"
    assert ("depth is stored in half floats with" in result.stderr) == lossy, result.stderr
    assert result.stderr.count("met while stylizing") <= 1
    assert len(list((tmp_path / "out").iterdir())) == 5


# ----------------------------------------------------------------------------
# Item 17: negative frame ranges


def test_negative_frame_ranges_need_no_equals_sign(small, tmp_path):
    for frame in (-3, -2, -1):
        (tmp_path / f"neg_-{abs(frame):04d}.exr").write_bytes(small.read_bytes())  # Blender's names: shot_-0003
    for flag in (["--frames", "-3--1"], ["--frames=-3--1"]):
        out = tmp_path / f"out{len(flag)}"
        result = run("stylize", tmp_path / "neg_####.exr", *flag, "-o", out / "n_####.png")
        assert_clean(result)
        assert result.returncode == 0, result.stderr
        assert sorted(p.name for p in out.iterdir()) == ["n_-0001.png", "n_-0002.png", "n_-0003.png"]
