"""Run frame jobs: in this process, on a pool of worker processes (or threads), or on Dask.

    results = run_jobs(jobs, work, workers=2, on_result=progress.report)

``work`` is a picklable callable ``work(job) -> FrameResult`` (e.g.
:class:`toon_core.batch.work.StylizeWork`).  Whatever it raises while on one
frame (a damaged file, a bug, MemoryError) fails that frame only: the runner
turns the exception into a failed :class:`FrameResult` with a one-line
message, and the other frames go on.  Only KeyboardInterrupt / SystemExit
stop a run.

Process pool guarantees (``workers > 1``, ``threads=False``):

- at most ``min(workers, CPU count, number of jobs)`` processes;
- a worker that dies (killed, out of memory, crashed in C) fails the frame it
  was on, naming the signal; a new worker takes its place for the rest;
- workers never see Ctrl-C: the main process stops them (SIGTERM, so a file
  being written is removed, not left partial) and re-raises KeyboardInterrupt;
- a worker ends by itself when the main process is gone (even after SIGKILL);
- hidden temporary files of killed writers are removed at the end
  (:func:`toon_core.io.atomic.remove_stale_partials`).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Callable, Iterable, Iterator

from .farm import WORKER_TIMEOUT, run_on_cluster
from .jobs import FrameJob, FrameResult
from .tasks import Work, call_work, cpu_count, error_message, threads_per_process, use_kernel_threads

__all__ = ["call_work", "cpu_count", "error_message", "run_jobs", "threads_per_process", "worker_count"]

OnResult = Callable[[FrameResult], None]


def worker_count(requested: int, jobs: int | None = None) -> int:
    """``requested`` capped at the CPU count and at the number of jobs (at least 1)."""
    count = min(max(1, int(requested)), cpu_count())
    if jobs is not None:
        count = min(count, max(1, jobs))
    return count


def run_jobs(
    jobs: Iterable[FrameJob | FrameResult],
    work: Work,
    *,
    workers: int = 1,
    scheduler=None,
    retries: int = 2,
    threads: bool = False,
    kernel_threads: int | None = None,
    worker_timeout: float = WORKER_TIMEOUT,
    on_result: OnResult | None = None,
    on_message: Callable[[str], None] | None = None,
) -> list[FrameResult]:
    """Run ``work(job)`` for every job; returns the results in the order they finished.

    jobs : FrameJobs, consumed lazily: the next job is taken only when a worker is
        free, so a generator that renders each frame's passes when asked overlaps
        its render with the stylizing of the frames before.  An item that is
        already a FrameResult (e.g. a frame whose render failed, or was skipped)
        is passed to ``on_result`` as it is, in turn.
    work : picklable callable ``work(job) -> FrameResult``; any Exception it raises
        becomes a failed FrameResult ``"<source>: <Type>: <message>"``.
    workers : 1 runs in this process, one job after the other; N > 1 uses up to
        N worker processes (capped at the CPU count and, for a sized ``jobs``,
        its length).
    threads : with workers > 1, use threads of this process instead of processes
        (for ``work`` that releases the GIL, or that cannot leave the process,
        e.g. inside Blender); a thread cannot be killed, so a hung frame hangs.
    kernel_threads : threads of the compiled kernels in each process
        (:func:`toon_core.set_threads`, called in every thread that runs ``work``);
        None: the CPUs divided among the processes (:func:`threads_per_process`),
        and a request above that share is capped to it.  On a cluster, None means
        each worker's CPUs divided by its ``--nthreads``.
    scheduler : a Dask scheduler address (``tcp://host:8786``) or a
        ``distributed.Client``: every job becomes a task on the cluster
        (:func:`toon_core.batch.farm.run_on_cluster`, with ``retries`` and
        ``worker_timeout``); ``workers`` and ``threads`` are then ignored.
    on_result : called in this process, in this thread, once per job as it finishes.
    on_message : where a cluster run says what it is waiting for (default: stderr).

    Raises KeyboardInterrupt after stopping every worker when interrupted (the
    results so far went to ``on_result``); ParameterError for an unusable
    ``scheduler`` (see farm.connect).
    """
    report = on_result or (lambda result: None)
    results: list[FrameResult] = []

    def emit(result: FrameResult) -> None:
        results.append(result)
        report(result)

    folders: set[Path] = set()

    def noted(items: Iterable[FrameJob | FrameResult]) -> Iterator[FrameJob | FrameResult]:
        for item in items:
            job = item.job if isinstance(item, FrameResult) else item
            folders.update(path.parent for path in job.outputs.values())
            yield item

    sized = len(jobs) if hasattr(jobs, "__len__") else None
    alone = None if kernel_threads is None else threads_per_process(kernel_threads, 1)  # None: Numba's default, every CPU
    try:
        if scheduler is not None:
            run_on_cluster(noted(jobs), work, scheduler=scheduler, retries=retries, on_result=emit,
                           worker_timeout=worker_timeout, kernel_threads=kernel_threads, on_message=on_message)
        elif workers <= 1 or sized == 1:
            use_kernel_threads(alone)
            for item in noted(jobs):
                emit(item if isinstance(item, FrameResult) else call_work(work, item))
        elif threads:  # one process: its kernels run one at a time (backends._KERNEL_LOCK), each on every thread
            _run_threads(noted(jobs), work, worker_count(workers, sized), emit, alone)
        else:
            count = worker_count(workers, sized)
            _ProcessPool(work, count, threads_per_process(kernel_threads, count)).run(noted(jobs), emit)
    finally:
        from ..io.atomic import remove_stale_partials

        remove_stale_partials(folders)
    return results


# ----------------------------------------------------------------------------
# Threads


def _run_threads(items: Iterator, work: Work, count: int, emit: OnResult, kernel_threads: int | None = None) -> None:
    with ThreadPoolExecutor(max_workers=count, thread_name_prefix="toon-frame", initializer=use_kernel_threads,
                            initargs=(kernel_threads,)) as pool:
        running = set()
        try:
            for item in items:
                if isinstance(item, FrameResult):
                    emit(item)
                    continue
                while len(running) >= count:
                    done, running = wait(running, return_when=FIRST_COMPLETED)
                    for future in done:
                        emit(future.result())
                running.add(pool.submit(call_work, work, item))
            for future in _as_done(running):
                emit(future.result())
        except BaseException:
            for future in running:
                future.cancel()
            raise


def _as_done(futures):
    pending = set(futures)
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        yield from done


# ----------------------------------------------------------------------------
# Processes


class _ProcessPool:
    """Worker processes fed one job at a time, so the runner knows which job each has.

    Unlike concurrent.futures.ProcessPoolExecutor, a worker's death breaks only
    its own frame (BrokenProcessPool would fail every pending frame).
    """

    def __init__(self, work: Work, count: int, kernel_threads: int | None = None) -> None:
        self.work = work
        self.count = count
        self.kernel_threads = kernel_threads
        self.context = multiprocessing.get_context("spawn")  # no fork of a threaded parent
        self.idle: list[_Worker] = []
        self.busy: dict[_Worker, FrameJob] = {}

    def run(self, items: Iterator, emit: OnResult) -> None:
        from multiprocessing.connection import wait as wait_ready

        try:
            self.idle = [self._start() for _ in range(self.count)]
            exhausted = False
            while True:
                while self.idle and not exhausted:
                    item = next(items, None)
                    if item is None:
                        exhausted = True
                    elif isinstance(item, FrameResult):
                        emit(item)
                    else:
                        worker = self.idle.pop()
                        try:
                            worker.connection.send(item)
                        except (OSError, EOFError):  # died while idle: replace it, retry the job
                            worker.close()
                            self.idle.append(self._start())
                            items = _prepend(item, items)
                            continue
                        self.busy[worker] = item
                if not self.busy:
                    break
                ready = set(wait_ready([w.connection for w in self.busy] + [w.process.sentinel for w in self.busy]))
                for worker in list(self.busy):
                    if worker.connection not in ready and worker.process.sentinel not in ready:
                        continue
                    job = self.busy.pop(worker)
                    result = worker.receive()
                    if result is None:  # the process is gone without an answer
                        emit(FrameResult(job, error=f"{job.source}: {worker.death()}; the frame was not written"))
                        worker.close()
                        if not exhausted:
                            self.idle.append(self._start())
                    else:
                        emit(result)
                        self.idle.append(worker)
        finally:
            self._stop()

    def _start(self) -> "_Worker":
        # Start it with SIGINT and SIGTERM blocked: a Ctrl-C while it is still importing stays
        # pending until it ignores SIGINT (no KeyboardInterrupt traceback from a worker).
        blocked = {signal.SIGINT, signal.SIGTERM}
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, blocked)
        try:
            return _Worker(self.context, self.work, self.kernel_threads)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)

    def _stop(self) -> None:
        workers = list(self.idle) + list(self.busy)
        for worker in workers:
            if worker in self.idle:
                with contextlib.suppress(OSError, ValueError):
                    worker.connection.send(None)  # finish and exit
            else:
                worker.terminate()  # SIGTERM: its atomic write removes its temporary file
        deadline = time.monotonic() + 10
        for worker in workers:
            worker.process.join(max(0.0, deadline - time.monotonic()))
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join(2)
            worker.close()
        self.idle, self.busy = [], {}


def _prepend(item, items: Iterator) -> Iterator:
    yield item
    yield from items


class _Worker:
    def __init__(self, context, work: Work, kernel_threads: int | None = None) -> None:
        ours, theirs = context.Pipe(duplex=True)
        self.connection = ours
        self.process = context.Process(
            target=_worker_main, args=(theirs, work, os.getpid(), kernel_threads), daemon=True,
            name="toon-core worker",
        )
        self.process.start()
        theirs.close()

    def receive(self) -> FrameResult | None:
        try:
            if self.connection.poll():
                return self.connection.recv()
        except (EOFError, OSError):
            pass
        return None

    def death(self) -> str:
        self.process.join(5)
        code = self.process.exitcode
        if code is not None and code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = f"signal {-code}"
            hint = " (killed; out of memory?)" if -code == signal.SIGKILL else ""
            return f"the worker process (pid {self.process.pid}) died of {name}{hint}"
        return f"the worker process (pid {self.process.pid}) died (exit status {code})"

    def terminate(self) -> None:
        with contextlib.suppress(OSError, AttributeError):
            self.process.terminate()

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.connection.close()


def _worker_main(connection, work: Work, parent: int, kernel_threads: int | None = None) -> None:
    """A pool worker: jobs in, results out, until None or the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to handle
    signal.signal(signal.SIGTERM, _raise_exit)
    sys.unraisablehook = _quiet_unraisable
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    _end_with_parent(parent)
    use_kernel_threads(kernel_threads)
    while True:
        try:
            job = connection.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        result = call_work(work, job)
        try:
            connection.send(result)
        except (OSError, EOFError):
            return


def _raise_exit(signum, frame):
    """SIGTERM: leave the frame being written (its atomic write removes its temporary file)."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once: the clean-up must not be cut short again
    raise SystemExit(128 + signum)


def _quiet_unraisable(unraisable) -> None:
    """A SIGTERM that lands inside a finaliser is an 'Exception ignored' with a traceback on stderr;
    on the way out that is noise, not news.  Everything else is reported as usual."""
    if isinstance(unraisable.exc_value, (SystemExit, KeyboardInterrupt)):
        return
    sys.__unraisablehook__(unraisable)


def _end_with_parent(parent: int) -> None:
    """SIGTERM this worker when ``parent`` exits (Linux: at once via prctl; else polled)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    def watch():
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(5)
                os._exit(143)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()
