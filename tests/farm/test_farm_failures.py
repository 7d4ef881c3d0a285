"""The farm's failure paths (issue 16, items 1-7): none hangs, none writes an image twice.

Real sockets, real ``dask scheduler`` / ``dask worker`` processes
(toon_core.batch.farm.LocalFarm), real files; every command runs with a
subprocess timeout and every in-process run with a worker timeout, far below CI's.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from farm_work import CountingWork, lines, read_line, wait_until  # noqa: E402
from toon_core.batch.farm import LocalFarm, check_address  # noqa: E402
from toon_core.batch.jobs import FrameJob, frame_jobs  # noqa: E402
from toon_core.batch.runner import run_jobs  # noqa: E402
from toon_core.errors import ParameterError  # noqa: E402
from toon_core.io.exr import write_passes  # noqa: E402
from toon_core.io.image_io import read_png  # noqa: E402
from toon_core.synthetic import still_life  # noqa: E402

pytestmark = pytest.mark.farm
HERE = {"PYTHONPATH": str(Path(__file__).resolve().parent)}  # the workers import farm_work too

ROOT = Path(__file__).resolve().parents[2]
TOON_CORE = [sys.executable, "-m", "toon_core"]
BATCH_RENDER = [sys.executable, str(ROOT / "scripts" / "batch_render.py"), str(ROOT / "blend_files" / "suzanne.blend")]


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    """12 frames of 320x180."""
    folder = tmp_path_factory.mktemp("frames")
    passes = still_life(320, 180)
    for frame in range(1, 13):
        write_passes(folder / f"shot_{frame:04d}.exr", passes)
    return folder


def stylize(frames: Path, out: Path, *extra: str, last: int = 12) -> list[str]:
    return [*TOON_CORE, "stylize", str(frames / "shot_####.exr"), "--frames", f"1-{last}",
            "-o", str(out / "shot_####_{style}.png"), "--style", "toon,pen", *extra]


def frame_lines(stderr: str) -> list[int]:
    return [int(line.split()[1]) for line in stderr.splitlines() if line.startswith("frame ")]


def whole_images(folder: Path) -> list[str]:
    names = []
    for path in sorted(folder.glob("*.png")) if folder.exists() else []:
        read_png(path)  # raises if it is not whole
        names.append(path.name)
    return names


# ----------------------------------------------------------------------------
# 1, 3, 6: connecting


@pytest.fixture
def silent_port():
    """A port that accepts connections (the kernel's backlog) and never says a word."""
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(64)
        yield listener.getsockname()[1]


def test_a_port_that_is_not_a_scheduler_is_a_usage_error_within_5_s(frames, tmp_path, silent_port):
    address = f"tcp://127.0.0.1:{silent_port}"
    started = time.monotonic()
    result = subprocess.run(stylize(frames, tmp_path / "out", "--scheduler", address),
                            capture_output=True, text=True, timeout=30)
    took = time.monotonic() - started
    assert result.returncode == 2, result.stderr
    assert f"cannot reach the Dask scheduler at {address} within 5 s" in result.stderr
    assert "Traceback" not in result.stderr
    assert took < 5 + 8, took  # 5 s of waiting, the rest is starting Python and importing Dask
    assert whole_images(tmp_path / "out") == []


def test_batch_render_to_a_port_that_is_not_a_scheduler_is_a_usage_error(tmp_path, silent_port):
    pytest.importorskip("bpy")
    address = f"tcp://127.0.0.1:{silent_port}"
    result = subprocess.run([*BATCH_RENDER, "--scheduler", address, "--frames", "1",
                             "-o", str(tmp_path / "img" / "s_####.png")],
                            capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"cannot reach the Dask scheduler at {address} within 5 s" in result.stderr
    assert "Traceback" not in result.stderr


BAD_ADDRESSES = {
    "nonsense": "write the scheduler's host and port",
    "tcp://127.0.0.1:notaport": "'notaport' is not a port number",
    "inproc://x": "exists only inside the process that made it",
    "": "give the scheduler's address",
    "   ": "give the scheduler's address",
    "tcp://127.0.0.1:0": "'0' is not a port number",
    "http://127.0.0.1:8786": "unknown protocol http://",
}


@pytest.mark.parametrize("address", list(BAD_ADDRESSES), ids=lambda a: repr(a))
def test_a_malformed_address_is_a_usage_error_at_once(address, tmp_path):
    for command in (stylize(tmp_path, tmp_path / "out", "--scheduler", address),
                    [*BATCH_RENDER, "--scheduler", address]):
        started = time.monotonic()
        result = subprocess.run(command, capture_output=True, text=True, timeout=30, cwd=tmp_path)
        assert result.returncode == 2, result.stderr
        assert BAD_ADDRESSES[address] in result.stderr, result.stderr
        assert "--scheduler" in result.stderr and "Traceback" not in result.stderr, result.stderr
        assert time.monotonic() - started < 10
    with pytest.raises(ParameterError, match="--scheduler"):
        check_address(address)


def test_an_unknown_host_and_a_refused_port_fail_at_once(frames, tmp_path):
    with socket.socket() as probe:  # a port with nothing behind it
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    for address, said in ((f"tcp://no-such-host.invalid:{port}", "unknown host 'no-such-host.invalid'"),
                          (f"tcp://127.0.0.1:{port}", "connection refused")):
        started = time.monotonic()
        result = subprocess.run(stylize(frames, tmp_path / "out", "--scheduler", address),
                                capture_output=True, text=True, timeout=30)
        assert result.returncode == 2 and said in result.stderr, result.stderr
        assert address in result.stderr and "Traceback" not in result.stderr and "__del__" not in result.stderr
        assert time.monotonic() - started < 8, result.stderr


def test_negative_retries_and_a_worker_address_are_refused(frames, tmp_path):
    for command in (stylize(frames, tmp_path / "out", "--retries", "-5"), [*BATCH_RENDER, "--retries", "-5"]):
        result = subprocess.run(command, capture_output=True, text=True, timeout=30, cwd=tmp_path)
        assert result.returncode == 2 and "--retries" in result.stderr and "expected 0 or more" in result.stderr
    with LocalFarm(workers=1, directory=tmp_path / "farm") as farm:
        from distributed import Client

        with Client(farm.address, set_as_default=False, timeout=10) as client:
            worker = next(iter(client.scheduler_info()["workers"]))
        result = subprocess.run(stylize(frames, tmp_path / "out", "--scheduler", worker),
                                capture_output=True, text=True, timeout=30)
    assert result.returncode == 2, result.stderr
    assert f"{worker} is a Dask worker, not the scheduler" in result.stderr


# ----------------------------------------------------------------------------
# 2: no live worker


def test_a_scheduler_without_workers_says_so_and_fails_after_the_worker_timeout(frames, tmp_path):
    with LocalFarm(workers=0, directory=tmp_path / "farm") as farm:
        started = time.monotonic()
        result = subprocess.run(stylize(frames, tmp_path / "out", "--scheduler", farm.address,
                                        "--worker-timeout", "3", last=2),
                                capture_output=True, text=True, timeout=30)
        took = time.monotonic() - started
    assert result.returncode == 1, result.stderr
    assert f"waiting for workers on {farm.address} (no worker connected" in result.stderr
    assert f"not run: no Dask worker on {farm.address} for 3 s" in result.stderr
    assert "wrote 0 image(s) from 0 of 2 input(s), 2 failed" in result.stderr
    assert sorted(frame_lines(result.stderr)) == [1, 2]
    assert 3 <= took < 20, took


def test_workers_all_lost_mid_run_fail_the_rest_after_the_worker_timeout(tmp_path):
    log = tmp_path / "log"
    log.mkdir()
    jobs = frame_jobs(range(1, 7), tmp_path / "out" / "f_####_{style}.png", ["a", "b"], tmp_path / "in_####.exr")
    messages, results = [], []
    with LocalFarm(workers=2, directory=tmp_path / "farm", env=HERE) as farm:
        def lose_every_worker(result):
            results.append(result)
            if len(results) == 1:
                for worker in farm.workers:
                    worker.kill()

        started = time.monotonic()
        run_jobs(jobs, CountingWork(str(log), before=0.5), scheduler=farm.address, worker_timeout=2,
                 on_result=lose_every_worker, on_message=messages.append)
        took = time.monotonic() - started
    assert sorted(r.job.frame for r in results) == [1, 2, 3, 4, 5, 6]  # each reported once
    failed = [r for r in results if not r.ok]
    assert failed and all("no Dask worker" in r.error for r in failed), [r.error for r in results]
    assert any(m.startswith(f"waiting for workers on {farm.address}") for m in messages), messages
    assert took < 25, took
    on_disk = {name.split("_")[1] for name in whole_images(tmp_path / "out")}
    assert on_disk == {f"{r.job.frame:04d}" for r in results if r.ok}


# ----------------------------------------------------------------------------
# 4: exactly once, whatever the moment of the kill


def _pid_running(log: Path, farm: LocalFarm, suffix: str, count: int = 1):
    """(frame, worker) of a frame whose log has ``count`` line(s) in ``suffix`` files, by a live worker."""
    live = {worker.pid: worker for worker in farm.workers if worker.poll() is None}
    for start in log.glob("*.start"):
        frame = start.stem
        pid = int(lines(start)[-1])
        if pid not in live:
            continue
        if suffix == "start":
            return frame, live[pid]
        writes = [line for path in log.glob(f"f_{int(frame):04d}_*.writes") for line in lines(path)
                  if line.split()[0] == str(pid)]
        if len(writes) == count:
            return frame, live[pid]
    return None


@pytest.mark.parametrize("moment", ["before any write", "between the two writes", "after both writes"])
def test_a_worker_killed_at_any_moment_writes_no_image_twice(tmp_path, moment):
    log = tmp_path / "log"
    log.mkdir()
    out = tmp_path / "out"
    jobs = frame_jobs(range(1, 3), out / "f_####_{style}.png", ["a", "b"], tmp_path / "in_####.exr")
    kind, count = {"before any write": ("start", 0), "between the two writes": ("writes", 1),
                   "after both writes": ("writes", 2)}[moment]
    # the moment aimed at lasts 2 s in every frame, so a loaded machine's polling cannot miss it
    pauses = {"before": 2.0, "between": 0.5} if kind == "start" else {"before": 0.5, "between": 2.0}
    with LocalFarm(workers=2, directory=tmp_path / "farm", env=HERE) as farm:
        killed, problems = [], []

        def killer():
            try:
                frame, worker = wait_until(lambda: _pid_running(log, farm, kind, count), timeout=20)
            except AssertionError as error:
                problems.append(str(error))
                return
            worker.kill()  # SIGKILL: the machine is gone, mid-frame
            worker.wait()
            killed.append(frame)  # the other worker does the frame again, and the rest

        thread = threading.Thread(target=killer, daemon=True)
        thread.start()
        results = run_jobs(jobs, CountingWork(str(log), **pauses), scheduler=farm.address, worker_timeout=20)
        thread.join(25)
    assert killed, f"no worker was killed: {problems}"
    assert sorted(r.job.frame for r in results) == [1, 2] and all(r.ok for r in results), results
    for job in jobs:
        for style, path in job.outputs.items():
            writes = lines(log / f"{path.name}.writes")
            assert len(writes) == 1, f"{path.name} written {len(writes)} times: {writes} (killed in frame {killed})"
            assert read_png(path).shape == (4, 6, 4)
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for j in jobs for p in j.outputs.values())


# ----------------------------------------------------------------------------
# 5: an interrupt's summary is what is on disk


def test_the_summary_after_sigterm_counts_the_images_on_disk(frames, tmp_path):
    out = tmp_path / "out"
    with LocalFarm(workers=2, directory=tmp_path / "farm") as farm:
        client = subprocess.Popen(stylize(frames, out, "--scheduler", farm.address, "--style", "toon,debug,sketch,pen"),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            first = read_line(client.stderr, 60)
        finally:
            if client.poll() is None and "first" not in locals():
                client.kill()
        assert first.startswith("frame "), first
        client.send_signal(signal.SIGTERM)
        _, rest = client.communicate(timeout=30)
        time.sleep(2)  # anything a worker still wrote after the client ended would show now
        on_disk = whole_images(out)
    stderr = first + rest
    assert client.returncode == 130, stderr
    assert "Traceback" not in stderr
    summary = next(line for line in stderr.splitlines() if line.startswith("wrote "))
    assert summary.startswith(f"wrote {len(on_disk)} image(s) from {len(on_disk) // 4} of 12 input(s)"), (summary, on_disk)
    assert len(frame_lines(stderr)) == len(on_disk) // 4
    assert "interrupted after" in stderr


# ----------------------------------------------------------------------------
# 7: an input a worker cannot see


def test_an_input_a_worker_cannot_see_names_the_worker_and_host(frames, tmp_path):
    missing = tmp_path / "elsewhere" / "shot_0007.exr"
    with LocalFarm(workers=1, directory=tmp_path / "farm") as farm:
        result = subprocess.run([*TOON_CORE, "stylize", str(frames / "shot_0001.exr"), str(missing),
                                 "-o", str(tmp_path / "out") + "/", "--scheduler", farm.address, "--retries", "1"],
                                capture_output=True, text=True, timeout=60)
    assert result.returncode == 1, result.stderr
    assert (f"{missing}: no such file on worker worker-0 (host {socket.gethostname()}): every worker must see "
            "the inputs at the same path (shared storage) (tried 2 times)") in result.stderr
    assert "wrote 1 image(s) from 1 of 2 input(s), 1 failed" in result.stderr


# ----------------------------------------------------------------------------
# Threads: processes x threads within the CPUs


def test_farm_tasks_divide_the_workers_cpus_among_their_threads(tmp_path):
    """A worker's task threads x kernel threads stays within its CPUs; --threads caps it further."""
    pytest.importorskip("numba")
    from toon_core.batch.tasks import cpu_count

    log = tmp_path / "log"
    log.mkdir()
    jobs = frame_jobs(range(1, 3), tmp_path / "out" / "f_####.png", ["a"], tmp_path / "in_####.exr")
    compiled = {**HERE, "TOON_CORE_BACKEND": "numba", "NUMBA_NUM_THREADS": str(cpu_count())}

    def seen() -> set[int]:
        return {int(lines(log / f"{frame}.threads")[-1]) for frame in (1, 2)}

    with LocalFarm(workers=1, nthreads=1, directory=tmp_path / "farm1", env=compiled) as farm:
        run_jobs(jobs, CountingWork(str(log), threads_seen=True), scheduler=farm.address, worker_timeout=20)
        assert seen() == {cpu_count()}
        run_jobs(jobs, CountingWork(str(log), threads_seen=True), scheduler=farm.address, worker_timeout=20,
                 kernel_threads=1)
        assert seen() == {1}
    with LocalFarm(workers=1, nthreads=2, directory=tmp_path / "farm2", env=compiled) as farm:
        run_jobs(jobs, CountingWork(str(log), threads_seen=True), scheduler=farm.address, worker_timeout=20,
                 kernel_threads=64)
        assert seen() == {max(1, cpu_count() // 2)}
