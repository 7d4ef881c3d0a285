"""toon_core.batch.runner.run_jobs as a batch render uses it: jobs from a generator
(rendered when asked), FrameResults passed through, threads or processes, real EXRs."""

from __future__ import annotations


import pytest

from toon_core.batch.jobs import FrameJob, FrameResult, frame_jobs
from toon_core.batch.runner import cpu_count, run_jobs, threads_per_process
from toon_core.batch.work import StylizeWork
from toon_core.io.exr import write_passes
from toon_core.io.image_io import read_png
from toon_core.styles.params import PRESETS
from toon_core.synthetic import still_life


@pytest.fixture(scope="module")
def passes():
    return still_life(64, 48)


@pytest.mark.parametrize("threads", [True, False])
def test_a_generator_is_consumed_lazily_and_failures_stay_with_their_frame(passes, tmp_path, threads):
    jobs = frame_jobs(range(1, 7), tmp_path / "out" / "f_####_{style}.png", ["toon", "pen"], tmp_path / "p_####.exr")
    done: list[FrameResult] = []
    pulled_after: list[int] = []

    def rendered():
        for job in jobs:
            pulled_after.append(len(done))  # results reported before this frame was "rendered"
            if job.frame == 3:
                yield FrameResult(job, error="rendering failed: no camera")  # passed through as it is
                continue
            if job.frame == 5:
                job.source.write_bytes(b"not an exr")  # fails while reading: that frame only
            else:
                write_passes(job.source, passes)
            yield job

    work = StylizeWork({"toon": PRESETS["toon"], "pen": PRESETS["pen"]})
    results = run_jobs(rendered(), work, workers=2, threads=threads, on_result=done.append)
    assert results == done and len(results) == 6
    by_frame = {result.job.frame: result for result in results}
    assert sorted(by_frame) == [1, 2, 3, 4, 5, 6]
    assert by_frame[3].error == "rendering failed: no camera"
    assert "p_0005.exr is not an OpenEXR file" in by_frame[5].error
    for frame in (1, 2, 4, 6):
        assert by_frame[frame].ok and set(by_frame[frame].timings) == {"stylize"}
        for path in by_frame[frame].job.outputs.values():
            assert read_png(path).shape == (48, 64, 4)
    assert not (tmp_path / "out" / "f_0005_toon.png").exists()
    # at most two frames in flight: frame k is rendered only once k-2 results came back
    assert all(after >= index - 2 for index, after in enumerate(pulled_after)), pulled_after


def test_serial_runs_in_order_and_any_exception_is_one_line(tmp_path):
    jobs = [FrameJob(f, tmp_path / f"in_{f}.exr", {"toon": tmp_path / f"o_{f}.png"}) for f in (1, 2, 3)]

    def work(job):
        if job.frame == 2:
            raise ZeroDivisionError("division by zero\nsecond line")
        return FrameResult(job, seconds=0.0)

    results = run_jobs(jobs, work)
    assert [r.job.frame for r in results] == [1, 2, 3]
    assert results[1].error == f"{tmp_path / 'in_2.exr'}: ZeroDivisionError: division by zero second line"
    assert results[0].ok and results[2].ok


def test_the_cpus_are_divided_among_the_processes():
    assert [threads_per_process(None, n, cpus=8) for n in (1, 2, 3, 8, 16)] == [8, 4, 2, 1, 1]
    assert threads_per_process(16, 2, cpus=8) == 4  # capped: 2 x 4 = 8
    assert threads_per_process(1, 2, cpus=8) == 1
    assert threads_per_process(3, 1, cpus=8) == 3


def kernel_threads_of(job):  # module level: spawned pool workers import it by name
    """Work that reports the compiled kernels' threads of the thread (and process) running it."""
    from toon_core.backends import threads

    return FrameResult(job, warnings=(str(threads()),))


@pytest.mark.parametrize("how", ["serial", "threads", "processes"])
def test_each_process_and_thread_gets_its_share_of_kernel_threads(tmp_path, monkeypatch, how):
    pytest.importorskip("numba")
    monkeypatch.setenv("TOON_CORE_BACKEND", "numba")
    monkeypatch.setenv("NUMBA_NUM_THREADS", str(cpu_count()))
    jobs = [FrameJob(f, tmp_path / f"in_{f}.exr", {"toon": tmp_path / f"o_{f}.png"}) for f in (1, 2, 3, 4)]
    workers = {"serial": 1, "threads": 2, "processes": 2}[how]

    def seen(**options) -> set[int]:
        results = run_jobs(jobs, kernel_threads_of, workers=workers, threads=how == "threads", **options)
        return {int(r.warnings[0]) for r in results}

    assert seen(kernel_threads=1) == {1}
    if how == "processes":  # two processes share the CPUs
        count = min(2, cpu_count())
        assert seen() == {threads_per_process(None, count)}
        assert seen(kernel_threads=64) == {threads_per_process(None, count)}
    else:  # one process: its kernels take turns (backends._KERNEL_LOCK), each on every CPU
        assert seen(kernel_threads=64) == {cpu_count()}
