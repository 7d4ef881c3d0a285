"""Failures contained (issue 9): damaged files, colliding outputs, killed workers, signals.

Every test runs the real ``toon-core`` command as a subprocess on real EXR files
and checks what a user would see: a one-line message naming the file and the
cause, the other frames processed, the exit status, no traceback, no partial
or temporary files left.
"""

from __future__ import annotations

import os
import resource
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from toon_core.batch.runner import cpu_count
from toon_core.io.exr import add_header_attributes, write_passes
from toon_core.io.exr_header import headers_end
from toon_core.io.image_io import read_png
from toon_core.synthetic import still_life

TOON_CORE = [sys.executable, "-m", "toon_core"]


def run(*args, timeout=120, **kwargs):
    return subprocess.run([*TOON_CORE, *map(str, args)], capture_output=True, text=True, timeout=timeout, **kwargs)


def assert_clean(result):
    """No traceback, whatever happened."""
    for text in (result.stdout, result.stderr):
        assert "Traceback" not in text and "BrokenProcessPool" not in text, text[-3000:]


def hidden_files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob(".*")]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A 48x32 Blender-5 EXR."""
    folder = tmp_path_factory.mktemp("small")
    write_passes(folder / "good_0001.exr", still_life(48, 32))
    return folder / "good_0001.exr"


@pytest.fixture(scope="module")
def slow_frames(tmp_path_factory):
    """24 frames of 640x360 (about 0.2 s each in four styles): time to kill things mid-run."""
    folder = tmp_path_factory.mktemp("slow")
    passes = still_life(640, 360)
    write_passes(folder / "shot_0001.exr", passes)
    data = (folder / "shot_0001.exr").read_bytes()
    for frame in range(2, 25):
        (folder / f"shot_{frame:04d}.exr").write_bytes(data)
    return folder


# ----------------------------------------------------------------------------
# Damaged headers


def test_a_non_utf8_channel_name_or_a_text_camera_fails_that_frame_only(small, tmp_path):
    data = small.read_bytes()
    at = data.index(b"ViewLayer.Depth.Z")
    (tmp_path / "utf_0002.exr").write_bytes(data[:at] + b"ViewLayer.Dep\xff\xfe.Z" + data[at + 17:])
    (tmp_path / "text_0003.exr").write_bytes(data)
    add_header_attributes(tmp_path / "text_0003.exr", {"worldToCamera": "identity, please"})
    (tmp_path / "good_0004.exr").write_bytes(data)
    result = run("stylize", tmp_path / "utf_0002.exr", tmp_path / "text_0003.exr", tmp_path / "good_0004.exr",
                 "-o", tmp_path / "out" / "o_####.png")
    assert_clean(result)
    assert result.returncode == 1
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["o_0004.png"]
    failures = [line for line in result.stderr.splitlines() if "FAILED" in line]
    assert len(failures) == 2
    assert "utf_0002.exr" in failures[0] and "not UTF-8" in failures[0]
    assert "text_0003.exr" in failures[1] and "worldToCamera attribute is text, not a 4x4 matrix" in failures[1]
    assert "wrote 1 image(s) from 1 of 3 input(s), 2 failed" in result.stderr


@pytest.mark.parametrize("layout", ["blender5", "blender4"])
def test_random_header_corruption_never_escapes(tmp_path, layout):
    """200 seeded cases of 1-3 random bytes changed in the header(s) of a small EXR."""
    write_passes(tmp_path / "base.exr", still_life(24, 16), layout=layout)
    data = (tmp_path / "base.exr").read_bytes()
    end = headers_end(data)
    rng = np.random.default_rng(2026 if layout == "blender5" else 9)
    inputs = tmp_path / "in"
    inputs.mkdir()
    for case in range(200):
        damaged = bytearray(data)
        for position in rng.integers(8, end, size=rng.integers(1, 4)):
            damaged[position] ^= int(rng.integers(1, 256))
        (inputs / f"fuzz_{case:03d}.exr").write_bytes(bytes(damaged))
    files = sorted(inputs.iterdir())
    result = run("stylize", *files, "-o", f"{tmp_path / 'out'}/", timeout=300)
    assert_clean(result)
    assert result.returncode == 1
    lines = result.stderr.splitlines()
    summary = next(line for line in lines if line.startswith("wrote "))
    written = int(summary.split(" from ")[1].split(" of ")[0])
    failed = [line for line in lines if "  FAILED: " in line]
    assert written + len(failed) == 200 and len(failed) > 100, summary
    for line in failed:  # one line, naming the file
        assert str(inputs / "fuzz_") in line
    assert len(list((tmp_path / "out").glob("*.png"))) == written
    assert not hidden_files(tmp_path / "out")

    info = run("info", *files, timeout=300)
    assert_clean(info)
    assert info.returncode == 1
    described = [line for line in info.stdout.splitlines() if not line.startswith(" ")]
    assert [line for line in described if not line.startswith(str(inputs / "fuzz_"))] == []
    assert len(described) == 200


def big_declared(path: Path) -> Path:
    """A small valid EXR whose header then claims 12000x12000 pixels (15 channels)."""
    write_passes(path, still_life(48, 32), layout="blender4")
    data = bytearray(path.read_bytes())
    for name in (b"dataWindow\0box2i\0", b"displayWindow\0box2i\0"):
        at = data.index(name) + len(name) + 4
        data[at:at + 16] = struct.pack("<4i", 0, 0, 11999, 11999)
    path.write_bytes(bytes(data))
    return path


def test_the_decoded_size_limit_is_checked_from_the_header(small, tmp_path):
    big = big_declared(tmp_path / "big.exr")
    # The command runs under a parent of its own, whose only child it is: that parent's
    # RUSAGE_CHILDREN peak is the command's peak memory.
    measure = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
               "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); print(r.stderr)")
    measured = subprocess.run([sys.executable, "-c", measure, *TOON_CORE, "stylize", str(big), "-o",
                               str(tmp_path / "big.png")], capture_output=True, text=True, timeout=120)
    status, peak_kb = map(int, measured.stdout.split("\n", 1)[0].split())
    stderr = measured.stdout.split("\n", 1)[1]
    assert "Traceback" not in stderr
    assert status == 1
    assert "declares 12000x12000 pixels x 15 channels = 2.16 G values (8.6 GB decoded), over the limit" in stderr
    assert "--max-pixels" in stderr
    assert peak_kb < 400_000, peak_kb  # nothing near the 8.6 GB was allocated
    tight = run("stylize", small, "-o", tmp_path / "a.png", "--max-pixels", "1000")
    assert tight.returncode == 1 and "over the limit of 0.00 G" in tight.stderr
    raised = run("stylize", small, "-o", tmp_path / "b.png", "--max-pixels", "1M")
    assert raised.returncode == 0, raised.stderr


def test_running_out_of_memory_is_not_called_damage(tmp_path):
    big = big_declared(tmp_path / "big.exr")

    def limit_memory():
        resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))

    result = run("stylize", big, "-o", tmp_path / "big.png", "--max-pixels", "100G", preexec_fn=limit_memory)
    assert_clean(result)
    assert result.returncode == 1
    assert "big.exr: out of memory decoding 12000x12000 pixels" in result.stderr
    assert "damaged" not in result.stderr
    assert "Warning: Exception raised" not in result.stderr + result.stdout  # OpenEXR's own print is folded in


def test_a_two_view_exr_is_refused_naming_the_views(tmp_path):
    import OpenEXR

    p = still_life(16, 12)
    planes = {"ViewLayer.Depth.Z": p.depth, **{f"ViewLayer.Normal.{c}": p.normal[..., i] for i, c in enumerate("XYZ")},
              **{f"ViewLayer.DiffCol.{c}": p.albedo[..., i] for i, c in enumerate("RGB")}}
    planes = {k: np.ascontiguousarray(v, np.float32) for k, v in planes.items()}
    parts = [OpenEXR.Part({"type": OpenEXR.scanlineimage, "view": view}, planes, name=f"{view}.ViewLayer")
             for view in ("left", "right")]
    OpenEXR.File(parts).write(str(tmp_path / "stereo.exr"))
    result = run("stylize", tmp_path / "stereo.exr", "-o", tmp_path / "s.png")
    assert_clean(result)
    assert result.returncode == 1 and "stereo.exr: holds 2 views (left, right)" in result.stderr
    assert not (tmp_path / "s.png").exists()


# ----------------------------------------------------------------------------
# Inputs that are not files


def test_a_fifo_input_is_refused_without_opening_it(small, tmp_path):
    os.mkfifo(tmp_path / "pipe_0002.exr")
    result = run("stylize", small, tmp_path / "pipe_0002.exr", "-o", tmp_path / "o_####.png", timeout=30)
    assert_clean(result)
    assert result.returncode == 1
    assert "pipe_0002.exr is a FIFO (named pipe), not an EXR file" in result.stderr
    assert read_png(tmp_path / "o_0001.png").shape == (32, 48, 4)
    assert not (tmp_path / "o_0002.png").exists()


def test_a_path_through_a_file_is_reported_as_such(small, tmp_path):
    result = run("stylize", small / "shot_0001.exr", "-o", tmp_path / "a.png")
    assert result.returncode == 1
    assert f"no such file ({small} is a file, not a folder)" in result.stderr


def test_info_reports_an_unreadable_file_and_goes_on(small, tmp_path):
    (tmp_path / "loop.exr").symlink_to(tmp_path / "loop.exr")
    locked = tmp_path / "locked.exr"
    locked.write_bytes(small.read_bytes())
    locked.chmod(0)
    result = run("info", tmp_path / "loop.exr", locked, small)
    assert_clean(result)
    assert result.returncode == 1
    lines = result.stdout.splitlines()
    assert lines[0].startswith(f"{tmp_path / 'loop.exr'}: cannot read it: Too many levels of symbolic links")
    if os.geteuid() != 0:  # root reads any file
        assert lines[1] == f"{locked}: cannot read it: Permission denied"
    assert f"{small}: 48x32" in lines
    assert "styles: toon, debug, sketch, pen" in result.stdout


def test_info_layer_names_the_file(small):
    result = run("info", small, "--layer", "Nope")
    assert result.returncode == 1
    assert f"{small}: no view layer named 'Nope'; layers in the file: 'ViewLayer'" in result.stdout


# ----------------------------------------------------------------------------
# Usage errors, found before any work


def test_two_inputs_writing_one_output_are_refused_up_front(small, tmp_path):
    for name in ("a_0001.exr", "b_0001.exr"):
        (tmp_path / name).write_bytes(small.read_bytes())
    result = run("stylize", tmp_path / "a_0001.exr", tmp_path / "b_0001.exr", "-o", tmp_path / "x_####.png")
    assert result.returncode == 2
    assert f"{tmp_path / 'a_0001.exr'} and {tmp_path / 'b_0001.exr'} would both write {tmp_path / 'x_0001.png'}" in result.stderr
    for folder in ("one", "two"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "shot.exr").write_bytes(small.read_bytes())
    same = run("stylize", tmp_path / "one" / "shot.exr", tmp_path / "two" / "shot.exr", "-o", f"{tmp_path / 'out'}/")
    assert same.returncode == 2
    assert f"{tmp_path / 'one' / 'shot.exr'} and {tmp_path / 'two' / 'shot.exr'} would both write" in same.stderr
    assert not list(tmp_path.glob("*.png")) and not (tmp_path / "out").exists()


def test_a_hash_in_a_folder_name_is_not_the_frame(small, tmp_path):
    (tmp_path / "shot_0012.exr").write_bytes(small.read_bytes())
    result = run("stylize", tmp_path / "shot_0012.exr", "-o", tmp_path / "out#2" / "x_####.png")
    assert result.returncode == 0, result.stderr
    assert [p.name for p in (tmp_path / "out#2").iterdir()] == ["x_0012.png"]


@pytest.mark.parametrize("args, message", [
    (["--normal-threshold", "400deg"], "the angle must be in [0, 180] degrees, got '400deg'"),
    (["--frames", "1-100000000"], "is more than 100000 frames; split the range"),
    (["--frames", "1-5x0"], "frames: cannot read '1-5x0'"),
])
def test_bad_values_are_usage_errors(small, tmp_path, args, message):
    source = small.parent / "good_####.exr" if "--frames" in args else small
    started = time.monotonic()
    result = run("stylize", source, "-o", tmp_path / "x_####.png", *args, timeout=30)
    assert result.returncode == 2 and message in result.stderr, result.stderr
    assert time.monotonic() - started < 10
    assert_clean(result)


def test_jobs_are_capped_at_the_cpu_count(small, tmp_path):
    for frame in (1, 2, 3):
        (tmp_path / f"f_{frame:04d}.exr").write_bytes(small.read_bytes())
    one_cpu = run("stylize", tmp_path / "f_####.exr", "--frames", "1-3", "-o", tmp_path / "o" / "f_####.png",
                  "--jobs", "1000", preexec_fn=lambda: os.sched_setaffinity(0, {min(os.sched_getaffinity(0))}))
    assert one_cpu.returncode == 0, one_cpu.stderr
    assert "--jobs 1000: using 1 worker process(es) (1 CPUs)" in one_cpu.stderr
    assert len(list((tmp_path / "o").iterdir())) == 3


# ----------------------------------------------------------------------------
# The parts of toon_core's API that the command line relies on


def test_parameters_from_numpy_and_infinities(small):
    import toon_core
    from toon_core.errors import ParameterError

    passes = toon_core.read_passes(small)
    assert toon_core.PenParams(layers=np.int64(60), white_threshold=np.float32(0.75)).layers == 60
    assert toon_core.stylize(passes, "pen", layers=np.int32(12)).shape == (32, 48, 4)
    with pytest.raises(ParameterError, match="layers must be a finite number in \\[1, 1000\\], got inf"):
        toon_core.PenParams(layers=float("inf"))
    with pytest.raises(ParameterError, match="stylize_many needs a non-empty mapping"):
        toon_core.stylize_many(passes, {})


# ----------------------------------------------------------------------------
# Workers and signals


def children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def pool_workers(pid: int) -> list[int]:
    """The CLI's worker processes (not multiprocessing's resource tracker)."""
    return [child for child in children(pid)
            if b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes()]


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def start(args, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([*TOON_CORE, *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **kwargs)


def wait_for_frames(process: subprocess.Popen, count: int) -> list[str]:
    """Read stderr until ``count`` per-frame lines arrived."""
    lines = []
    while sum(line.startswith("frame") for line in lines) < count:
        line = process.stderr.readline()
        assert line, "".join(lines)
        lines.append(line)
    return lines


def stylize_slow(slow_frames, out: Path, *extra):
    return ["stylize", slow_frames / "shot_####.exr", "--frames", "1-24", "-o", out / "shot_####_{style}.png",
            "--style", "toon,debug,sketch,pen", *extra]


two_cpus = pytest.mark.skipif(cpu_count() < 2, reason="--jobs 2 needs two CPUs (capped at the CPU count)")


@two_cpus
def test_a_killed_worker_fails_its_frame_not_the_run(slow_frames, tmp_path):
    out = tmp_path / "out"
    process = start(stylize_slow(slow_frames, out, "--jobs", "2"))
    early = wait_for_frames(process, 2)
    workers = pool_workers(process.pid)
    assert len(workers) == 2, workers
    os.kill(workers[0], signal.SIGKILL)
    _, late = process.communicate(timeout=120)
    stderr = "".join(early) + late
    assert "Traceback" not in stderr and "BrokenProcessPool" not in stderr, stderr
    assert process.returncode == 1, stderr
    failed = [line for line in stderr.splitlines() if "FAILED" in line]
    assert len(failed) == 1, stderr
    assert f"the worker process (pid {workers[0]}) died of SIGKILL" in failed[0]
    frame = int(failed[0].split()[1])
    written = {p.name for p in out.iterdir()}
    assert not hidden_files(out)  # its temporary file was cleaned up
    expected = {f"shot_{f:04d}_{s}.png" for f in range(1, 25) if f != frame for s in ("toon", "debug", "sketch", "pen")}
    assert written == expected
    assert "wrote 92 image(s) from 23 of 24 input(s), 1 failed" in stderr


@two_cpus
def test_killing_the_main_process_ends_the_workers(slow_frames, tmp_path):
    process = start(stylize_slow(slow_frames, tmp_path / "out", "--jobs", "2"))
    wait_for_frames(process, 1)
    workers = pool_workers(process.pid)
    assert len(workers) == 2
    workers = children(process.pid)  # the resource tracker too
    process.kill()
    process.wait()
    deadline = time.monotonic() + 10
    while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(pid) for pid in workers)
    time.sleep(0.5)
    from toon_core.io.atomic import is_partial
    # a worker may have been writing: its temporary file goes with it (SIGTERM) or with the next run
    rerun = run(*stylize_slow(slow_frames, tmp_path / "out", "--skip-existing", "--jobs", "2"))
    assert rerun.returncode == 0, rerun.stderr
    assert not [p for p in (tmp_path / "out").iterdir() if is_partial(p)]
    assert len(list((tmp_path / "out").glob("*.png"))) == 96


@two_cpus
def test_ctrl_c_stops_cleanly_and_skip_existing_finishes(slow_frames, tmp_path):
    out = tmp_path / "out"
    process = start(stylize_slow(slow_frames, out, "--jobs", "2"), start_new_session=True)
    wait_for_frames(process, 2)
    os.killpg(process.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole process group
    _, stderr = process.communicate(timeout=60)
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert process.returncode == 130
    assert "interrupted after" in stderr and "--skip-existing" in stderr
    assert not hidden_files(out)
    images = sorted(out.glob("*.png"))
    assert 8 <= len(images) < 96
    for image in images:  # every image there is whole
        assert read_png(image).shape == (360, 640, 4)
    rest = run(*stylize_slow(slow_frames, out, "--skip-existing", "--jobs", "2"))
    assert rest.returncode == 0, rest.stderr
    assert len(list(out.glob("*.png"))) == 96


def test_stale_temporary_files_are_removed_by_the_next_writer(small, tmp_path):
    host = socket.gethostname().split(".")[0]
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    stale = tmp_path / f".a.png.{host}.{dead}.x1y2z3.partial.png"
    live = tmp_path / f".a.png.{host}.{os.getpid()}.q7r8s9.partial.png"
    stale.write_bytes(b"half a png")
    live.write_bytes(b"being written")
    result = run("stylize", small, "-o", tmp_path / "a.png")
    assert result.returncode == 0, result.stderr
    assert not stale.exists() and live.exists()
    assert read_png(tmp_path / "a.png").shape == (32, 48, 4)
