"""Frames as tasks on a Dask distributed cluster (a render farm).

    dask scheduler                                  # on one machine: tcp://HOST:8786
    dask worker tcp://HOST:8786 --nthreads 1        # on each machine (this project installed)
    toon-core stylize shot_####.exr --frames 1-240 -o out/shot_####_{style}.png --scheduler tcp://HOST:8786

Each :class:`~toon_core.batch.jobs.FrameJob` becomes one task (``client.submit``
with ``retries=``), and results stream back with ``as_completed`` as frames
finish, so the per-frame lines, the summary and the exit code are the client's,
exactly as for a local run.  Paths in the jobs must mean the same on every
machine (shared storage); relative paths are made absolute on the client.  Outputs are written atomically on the workers: a
task that Dask runs again after its worker was lost writes the whole file
again under the same name, never a second copy, and the lost worker's hidden
temporary file is removed by the next writer of that file (or by the client's
sweep at the end, see :func:`toon_core.io.atomic.remove_stale_partials`).

Requires the ``farm`` extra: ``pip install 'toon_core[farm]'`` (``dask[distributed]``).
"""

from __future__ import annotations

import dataclasses
import logging
import uuid
from typing import Callable, Iterable

from ..errors import ParameterError
from .jobs import FrameJob, FrameResult
from .runner import call_work, error_message

CONNECT_TIMEOUT = 5.0  # seconds to reach a scheduler before it is a usage error


def connect(address: str, *, timeout: float = CONNECT_TIMEOUT):
    """A ``distributed.Client`` for the scheduler at ``address`` (``tcp://host:8786``).

    ParameterError (a usage error, exit 2) when Dask is not installed, or the
    scheduler does not answer within ``timeout`` seconds.
    """
    try:
        from distributed import Client
    except ImportError:
        raise ParameterError(
            "--scheduler needs Dask: install the farm extra, pip install 'toon_core[farm]' "
            "(or pip install 'dask[distributed]')"
        ) from None
    logging.getLogger("distributed").setLevel(logging.ERROR)  # its reconnect chatter is not ours to show
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except Exception as error:  # noqa: BLE001 - OSError, TimeoutError, ValueError for bad addresses
        raise ParameterError(
            f"cannot reach the Dask scheduler at {address} within {timeout:g} s ({' '.join(str(error).split())}); "
            "start one with 'dask scheduler' and give its address, e.g. --scheduler tcp://HOST:8786"
        ) from None


def run_on_cluster(
    jobs: Iterable[FrameJob | FrameResult],
    work: Callable[[FrameJob], FrameResult],
    *,
    scheduler,
    retries: int = 2,
    on_result: Callable[[FrameResult], None] | None = None,
) -> list[FrameResult]:
    """Run ``work(job)`` for every job as a task on the cluster; results in finishing order.

    jobs : FrameJobs (FrameResults are passed to ``on_result`` as they are).
        Every job is submitted at once; the cluster decides where each runs.
    work : a picklable callable, importable on the workers (the workers run this
        project's code: install it there).  Exceptions inside it fail that frame
        only (as :func:`toon_core.batch.runner.call_work`); a task that fails
        outright (e.g. its workers kept dying: KilledWorker) also fails only its
        frame, with a message saying so.
    scheduler : the scheduler's address, or a ``distributed.Client`` (left open).
    retries : how often Dask runs a task again after it raised (a lost worker's
        tasks are rescheduled by Dask on its own).
    on_result : called on this machine as each frame's result arrives.

    Ctrl-C cancels the tasks not yet done and re-raises KeyboardInterrupt.
    """
    from distributed import as_completed

    client = connect(scheduler) if isinstance(scheduler, str) else scheduler
    report = on_result or (lambda result: None)
    results: list[FrameResult] = []
    futures = {}
    token = uuid.uuid4().hex[:8]
    try:
        for number, item in enumerate(jobs):
            if isinstance(item, FrameResult):
                results.append(item)
                report(item)
                continue
            future = client.submit(call_work, work, _absolute(item), retries=retries, pure=False,
                                   key=f"toon-frame-{token}-{number}")
            futures[future] = item
        for future in as_completed(list(futures), loop=client.loop):
            job = futures[future]
            try:
                result = dataclasses.replace(future.result(), job=job)  # the paths as the user wrote them
            except Exception as error:  # noqa: BLE001
                result = FrameResult(job, error=f"{job.source}: lost on the cluster: {error_message(error)}")
            future.release()  # done with it: a worker lost later must not make Dask compute it again
            del futures[future]
            results.append(result)
            report(result)
    except BaseException:
        if futures:
            try:
                client.cancel(list(futures))
            except Exception:  # noqa: BLE001 - the cluster may be gone already
                pass
        raise
    finally:
        if client is not scheduler:
            client.close()
    return results


def _absolute(job: FrameJob) -> FrameJob:
    """The job with absolute paths: a worker's current folder is not the client's."""
    return FrameJob(job.frame, job.source.absolute(), {style: path.absolute() for style, path in job.outputs.items()})


class LocalFarm:
    """A Dask cluster on this machine, of separate processes: ``dask scheduler`` and
    ``workers`` x ``dask worker`` (one thread each, no nanny), on 127.0.0.1 and random ports.

        with LocalFarm(workers=2) as farm:
            run_jobs(jobs, work, scheduler=farm.address)
            farm.workers[0].kill()          # a lost machine

    The same commands as on a real farm, for trying it on one machine and for
    tests.  Workers run ``python`` (default: this interpreter), so they import
    this checkout's packages (and bpy where that Python has it).  Everything is
    stopped on exit.
    """

    def __init__(self, workers: int = 2, *, python: str | None = None, directory=None,
                 timeout: float = 60.0) -> None:
        import sys
        import tempfile
        from pathlib import Path

        self.count = workers
        self.python = python or sys.executable
        self._own_directory = directory is None
        self.directory = Path(directory or tempfile.mkdtemp(prefix="toon-farm-"))
        self.timeout = timeout
        self.address: str | None = None
        self.scheduler = None
        self.workers: list = []

    def __enter__(self) -> "LocalFarm":
        import json
        import subprocess
        import time

        self.directory.mkdir(parents=True, exist_ok=True)
        file = self.directory / "scheduler.json"
        log = open(self.directory / "dask.log", "ab")
        common = dict(stdout=log, stderr=subprocess.STDOUT, cwd=self.directory)
        try:
            self.scheduler = subprocess.Popen(
                [self.python, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                 "--no-dashboard", "--scheduler-file", str(file)], **common)
            deadline = time.monotonic() + self.timeout
            while not file.exists() or not file.read_text().strip().endswith("}"):
                if self.scheduler.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"dask scheduler did not start; see {self.directory / 'dask.log'}")
                time.sleep(0.1)
            self.address = json.loads(file.read_text())["address"]
            for number in range(self.count):
                self.workers.append(self.start_worker(f"worker-{number}", log))
            client = connect(self.address, timeout=self.timeout)
            try:
                client.wait_for_workers(self.count, timeout=self.timeout)
            finally:
                client.close()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        finally:
            log.close()
        return self

    def start_worker(self, name: str, log=None):
        """Start one more ``dask worker`` process (returns its Popen)."""
        import subprocess

        output = log or open(self.directory / "dask.log", "ab")
        try:
            return subprocess.Popen(
                [self.python, "-m", "dask", "worker", self.address, "--nthreads", "1", "--no-nanny",
                 "--no-dashboard", "--name", name, "--host", "127.0.0.1",
                 "--local-directory", str(self.directory / name)],
                stdout=output, stderr=subprocess.STDOUT, cwd=self.directory)
        finally:
            if log is None:
                output.close()

    def __exit__(self, *exc) -> None:
        import shutil
        import subprocess

        for process in [*self.workers, self.scheduler]:
            if process is not None and process.poll() is None:
                process.terminate()
        for process in [*self.workers, self.scheduler]:
            if process is not None:
                try:
                    process.wait(10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait(5)
        if self._own_directory:
            shutil.rmtree(self.directory, ignore_errors=True)
