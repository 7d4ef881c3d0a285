"""The Dask tier: ``toon-core stylize --scheduler`` on a cluster of worker processes.

Each test starts its own cluster with the commands a studio runs on its
machines (``dask scheduler``, ``dask worker ADDRESS``: separate processes on
127.0.0.1, random ports; toon_core.batch.farm.LocalFarm), then runs the real
command line as a subprocess against it.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from farm_work import read_line  # noqa: E402
from toon_core.batch.farm import LocalFarm  # noqa: E402
from toon_core.io.exr import write_passes  # noqa: E402
from toon_core.io.image_io import read_png  # noqa: E402
from toon_core.synthetic import still_life  # noqa: E402

pytestmark = pytest.mark.farm

ROOT = Path(__file__).resolve().parents[2]
TOON_CORE = [sys.executable, "-m", "toon_core"]
STYLES = ("toon", "debug", "sketch", "pen")


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    """12 frames of 640x360 (about 0.2 s each in four styles), each a little different."""
    folder = tmp_path_factory.mktemp("frames")
    passes = still_life(640, 360)
    for frame in range(1, 13):
        albedo = (passes.albedo * (0.6 + 0.03 * frame)).astype(np.float32)
        write_passes(folder / f"shot_{frame:04d}.exr", dataclasses.replace(passes, albedo=albedo))
    return folder


@pytest.fixture
def farm(tmp_path):
    with LocalFarm(workers=2, directory=tmp_path / "farm") as cluster:
        yield cluster


def stylize(frames: Path, out: Path, *extra: str) -> list[str]:
    return [*TOON_CORE, "stylize", str(frames / "shot_####.exr"), "--frames", "1-12",
            "-o", str(out / "shot_####_{style}.png"), "--style", ",".join(STYLES), *extra]


def frame_lines(stderr: str) -> list[int]:
    return [int(line.split()[1]) for line in stderr.splitlines() if line.startswith("frame ")]


def test_twelve_frames_on_the_cluster_match_the_local_run(frames, tmp_path, farm):
    local = subprocess.run(stylize(frames, tmp_path / "local"), capture_output=True, text=True, timeout=300)
    assert local.returncode == 0, local.stderr
    remote = subprocess.run(stylize(frames, tmp_path / "remote", "--scheduler", farm.address),
                            capture_output=True, text=True, timeout=300)
    assert remote.returncode == 0, remote.stderr
    assert sorted(frame_lines(remote.stderr)) == list(range(1, 13))
    assert "wrote 48 image(s) from 12 of 12 input(s)" in remote.stderr
    names = sorted(p.name for p in (tmp_path / "remote").iterdir())
    assert names == sorted(f"shot_{f:04d}_{s}.png" for f in range(1, 13) for s in STYLES)
    for name in names:
        assert (tmp_path / "remote" / name).read_bytes() == (tmp_path / "local" / name).read_bytes(), name

    again = subprocess.run(stylize(frames, tmp_path / "remote", "--scheduler", farm.address, "--skip-existing"),
                           capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and "skipping 12 frame(s) whose outputs all exist" in again.stderr

    broken = tmp_path / "broken_0013.exr"
    broken.write_bytes((frames / "shot_0001.exr").read_bytes()[:3000])  # truncated
    mixed = subprocess.run([*TOON_CORE, "stylize", str(frames / "shot_0002.exr"), str(broken), "-o",
                            str(tmp_path / "mixed" / "m_####.png"), "--scheduler", farm.address],
                           capture_output=True, text=True, timeout=120)
    assert mixed.returncode == 1, mixed.stderr
    assert "frame    13  FAILED: " in mixed.stderr and "broken_0013.exr" in mixed.stderr
    assert "wrote 1 image(s) from 1 of 2 input(s), 1 failed" in mixed.stderr
    assert sorted(p.name for p in (tmp_path / "mixed").iterdir()) == ["m_0002.png"]


def test_a_worker_killed_mid_run_loses_no_frame_and_writes_none_twice(frames, tmp_path, farm):
    out = tmp_path / "out"
    client = subprocess.Popen(stylize(frames, out, "--scheduler", farm.address),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = read_line(client.stderr, 120)
    except AssertionError:
        client.kill()
        raise
    assert first.startswith("frame "), first
    farm.workers[0].kill()  # SIGKILL: a machine lost mid-frame
    farm.workers[0].wait()
    _, rest = client.communicate(timeout=300)
    stderr = first + rest
    assert client.returncode == 0, stderr
    assert "Traceback" not in stderr
    assert sorted(frame_lines(stderr)) == list(range(1, 13))  # each frame reported once
    assert "wrote 48 image(s) from 12 of 12 input(s)" in stderr
    files = sorted(p.name for p in out.iterdir())  # no duplicates, no hidden temporary files
    assert files == sorted(f"shot_{f:04d}_{s}.png" for f in range(1, 13) for s in STYLES)
    for name in files:
        assert read_png(out / name).shape == (360, 640, 4)


def test_an_unreachable_scheduler_is_a_usage_error_within_seconds(frames, tmp_path):
    import socket

    with socket.socket() as probe:  # a port with nothing behind it
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    started = time.monotonic()
    result = subprocess.run(stylize(frames, tmp_path / "out", "--scheduler", f"tcp://127.0.0.1:{port}"),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port} within 5 s" in result.stderr
    assert "Traceback" not in result.stderr
    assert time.monotonic() - started < 20
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


def test_scheduler_without_dask_installed_says_how_to_get_it(frames, tmp_path):
    """In a Python whose site-packages lack dask and distributed (python -S over a copy without them)."""
    import numpy

    site = Path(numpy.__file__).resolve().parents[1]
    bare = tmp_path / "site"
    bare.mkdir()
    for entry in site.iterdir():
        if not entry.name.lower().startswith(("dask", "distributed", "__editable__", "toon_core")) \
                and entry.suffix != ".pth":
            (bare / entry.name).symlink_to(entry)
    command = stylize(frames, tmp_path / "out", "--scheduler", "tcp://127.0.0.1:8786")
    result = subprocess.run([command[0], "-S", *command[1:]], capture_output=True, text=True, timeout=60,
                            env={**os.environ, "PYTHONPATH": f"{bare}{os.pathsep}{ROOT}"}, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert "--scheduler needs Dask: install the farm extra, pip install 'toon_core[farm]'" in result.stderr
