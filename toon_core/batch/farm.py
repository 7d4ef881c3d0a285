"""Frames as tasks on a Dask distributed cluster (a render farm).

    dask scheduler                                  # on one machine: tcp://HOST:8786
    dask worker tcp://HOST:8786 --nthreads 1        # on each machine (this project installed)
    toon-core stylize shot_####.exr --frames 1-240 -o out/shot_####_{style}.png --scheduler tcp://HOST:8786

Each :class:`~toon_core.batch.jobs.FrameJob` becomes one task (``client.submit``;
a failed frame is submitted again up to ``retries`` times), and results stream
back as frames finish, so the per-frame lines, the summary and the exit code are
the client's, exactly as for a local run.  Paths in the jobs must mean the same on every machine (shared storage);
relative paths are made absolute on the client.

What is promised, and how:

- **Every wait has a deadline.**  :func:`check_address` refuses a malformed
  address at once; :func:`connect` gives the scheduler ``CONNECT_TIMEOUT``
  seconds for the whole greeting (TCP connection, Dask handshake, an
  ``identity`` answer saying it is a scheduler), so a port where something else
  listens is a usage error too.  During a run, a cluster without a live worker
  is reported ("waiting for workers on ADDRESS") and after ``worker_timeout``
  seconds the frames not done fail, saying so.
- **Exactly once.**  The client notes each output's file identity (inode, size,
  mtime) when it submits the frame; the task, wherever and however often Dask
  runs it, leaves alone every output that has changed since (an earlier attempt
  of the same task wrote it whole, by atomic rename, before its worker was
  lost) and makes only the others.  A complete image is never written twice.
- **Interrupts count what is on disk.**  Ctrl-C / SIGTERM cancel the frames
  not started; the frames already running on workers cannot be stopped, so the
  client waits for them (saying so; a second Ctrl-C stops waiting) and counts
  them, so the summary matches the files.
- **Failures say where.**  A frame failing on a worker names the worker and its
  host; an input the worker cannot see says that the paths must be the same on
  every machine.

Requires the ``farm`` extra: ``pip install 'toon_core[farm]'`` (``dask[distributed]``).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import queue
import socket
import sys
import threading
import time
import uuid
from typing import Callable, Iterable, Mapping

from ..errors import ParameterError
from .jobs import FrameJob, FrameResult
from .tasks import Work, call_work, error_message, threads_per_process, use_kernel_threads

CONNECT_TIMEOUT = 5.0  # seconds for a scheduler to answer before it is a usage error
WORKER_TIMEOUT = 60.0  # seconds a run waits without any live worker before its frames fail
POLL = 1.0  # seconds between looks at the cluster while frames are running
SCHEMES = ("tcp", "tls", "ws", "wss")  # Dask protocols that reach another machine


# ----------------------------------------------------------------------------
# Connecting


def check_address(address: str) -> str:
    """``address`` as Dask writes it (``tcp://HOST:PORT``; a bare ``HOST:PORT`` is tcp), or
    ParameterError (a usage error) saying what is wrong with it, without any network use."""
    normal, why = address_problem(address)
    if why is not None:
        raise ParameterError(f"--scheduler {address!r}: {why}")
    return normal


def address_problem(address: str) -> tuple[str | None, str | None]:
    """(the address as Dask writes it, None), or (None, what is wrong with it)."""
    text = (address or "").strip()
    if not text:
        return None, "give the scheduler's address, e.g. --scheduler tcp://HOST:8786"
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    scheme = scheme.lower()
    if scheme == "inproc":
        return None, ("an inproc:// address exists only inside the process that made it; give the "
                      "address 'dask scheduler' prints, e.g. tcp://HOST:8786")
    if scheme not in SCHEMES:
        return None, (f"unknown protocol {scheme}://; use tcp://HOST:PORT "
                      f"(or {', '.join(s + '://' for s in SCHEMES[1:])})")
    host, colon, port = rest.rpartition(":")
    if not colon or not host or "/" in rest:
        example = (rest.split(":")[0].split("/")[0] or "HOST")
        return None, f"write the scheduler's host and port, e.g. tcp://{example}:8786"
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        return None, f"{port!r} is not a port number (1-65535), e.g. tcp://{host}:8786"
    return f"{scheme}://{host}:{int(port)}", None


def connect(address: str, *, timeout: float = CONNECT_TIMEOUT):
    """A ``distributed.Client`` for the scheduler at ``address`` (``tcp://host:8786``).

    ParameterError (a usage error, exit 2) when Dask is not installed, the
    address is malformed, or no Dask scheduler answers there within ``timeout``
    seconds (whatever else listens on the port).
    """
    address = check_address(address)
    try:
        from distributed import Client
    except ImportError:
        raise ParameterError(
            "--scheduler needs Dask: install the farm extra, pip install 'toon_core[farm]' "
            "(or pip install 'dask[distributed]')"
        ) from None
    logging.getLogger("distributed").setLevel(logging.ERROR)  # its reconnect chatter is not ours to show
    _greet(address, timeout)
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except Exception as error:  # noqa: BLE001 - it answered a moment ago: gone again, or refusing clients
        raise ParameterError(_unreachable(address, timeout, error)) from None


def _greet(address: str, timeout: float) -> None:
    """ParameterError unless a Dask scheduler at ``address`` connects, shakes hands and says
    it is a scheduler within ``timeout`` seconds.  Dask's own connect waits for the
    handshake without a deadline (a silent listener would hang it): this runs in a
    thread of its own with one."""
    import asyncio

    from distributed.comm import connect as open_comm

    answer: dict = {}
    host, _, port = address.partition("://")[2].rpartition(":")

    async def ask() -> None:
        try:  # a plain connection first: an unknown host or a refused port is known at once
            _, writer = await asyncio.open_connection(host.strip("[]"), int(port))
            writer.close()
        except socket.gaierror as error:
            raise ParameterError(f"--scheduler {address}: unknown host {host!r} ({error.strerror})") from None
        except ConnectionRefusedError:
            raise ParameterError(_unreachable(address, timeout, "connection refused: nothing listens there")) from None
        comm = await open_comm(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            answer["identity"] = await comm.read()
        finally:
            comm.abort()

    def run() -> None:
        try:
            asyncio.run(asyncio.wait_for(ask(), timeout))
        except BaseException as error:  # noqa: BLE001 - reported by the caller
            answer["error"] = error

    thread = threading.Thread(target=run, name="toon-scheduler-greeting", daemon=True)
    thread.start()
    thread.join(timeout)
    error = answer.get("error")
    if isinstance(error, ParameterError):
        raise error
    if thread.is_alive() or isinstance(error, TimeoutError):
        raise ParameterError(_unreachable(address, timeout, "nothing answered as a Dask scheduler does"))
    if isinstance(error, OSError):  # refused, unreachable network, ...
        raise ParameterError(_unreachable(address, timeout, error))
    if error is not None:  # it answered, but not in Dask's protocol
        raise ParameterError(_unreachable(address, timeout, "something answered, but not as a Dask scheduler does"))
    identity = answer.get("identity")
    kind = identity.get("type") if isinstance(identity, dict) else None
    if kind != "Scheduler":
        what = f"a Dask {kind.lower()}" if isinstance(kind, str) else "something that is not a Dask scheduler"
        raise ParameterError(f"{address} is {what}, not the scheduler: give the address 'dask scheduler' "
                             "prints, e.g. --scheduler tcp://HOST:8786")


def _unreachable(address: str, timeout: float, why) -> str:
    text = error_message(why) if isinstance(why, BaseException) else str(why)
    return (f"cannot reach the Dask scheduler at {address} within {timeout:g} s ({' '.join(text.split())}); "
            "start one with 'dask scheduler' and give its address, e.g. --scheduler tcp://HOST:8786")


# ----------------------------------------------------------------------------
# Running


def run_on_cluster(
    jobs: Iterable[FrameJob | FrameResult],
    work: Work,
    *,
    scheduler,
    retries: int = 2,
    worker_timeout: float = WORKER_TIMEOUT,
    kernel_threads: int | None = None,
    on_result: Callable[[FrameResult], None] | None = None,
    on_message: Callable[[str], None] | None = None,
) -> list[FrameResult]:
    """Run ``work(job)`` for every job as a task on the cluster; results in finishing order.

    jobs : FrameJobs (FrameResults are passed to ``on_result`` as they are).
        Every job is submitted at once; the cluster decides where each runs.
    work : a picklable callable, importable on the workers (the workers run this
        project's code: install it there).  Exceptions inside it fail that frame
        only (as :func:`toon_core.batch.tasks.call_work`); a task that fails
        outright (e.g. its workers kept dying: KilledWorker) also fails only its
        frame, with a message saying so.
    scheduler : the scheduler's address, or a ``distributed.Client`` (left open).
    retries : how often a failed frame is submitted again (to whichever worker is
        free); a lost worker's tasks are rescheduled by Dask on its own.
    worker_timeout : seconds without any live worker (none connected, or all
        lost) after which the frames not done fail; the wait is announced.
    kernel_threads : threads of the compiled kernels per task; None: the
        worker's CPUs divided by its number of task threads (``--nthreads``).
    on_result : called on this machine as each frame's result arrives.
    on_message : what the client is waiting for, in a line (default: stderr).

    Ctrl-C cancels the frames not started, waits for those running (a second
    Ctrl-C stops waiting) and re-raises KeyboardInterrupt.
    """
    if retries < 0:
        raise ParameterError(f"retries must be 0 or more, got {retries}")
    client = connect(scheduler) if isinstance(scheduler, str) else scheduler
    say = on_message or _to_stderr
    report = on_result or (lambda result: None)
    address = client.scheduler.address
    watch = _WorkerWatch(client, address, worker_timeout, say)
    results: list[FrameResult] = []
    futures: dict = {}  # future -> (job, its number, attempt, its outputs' signatures when submitted)
    finished: queue.Queue = queue.Queue()  # futures as they finish (Dask calls back from its own thread)
    token = uuid.uuid4().hex[:8]
    stopping = threading.Event()  # interrupted: no frame is submitted again

    def submit(job: FrameJob, number: int, attempt: int = 0) -> None:
        absolute = _absolute(job)
        task = FrameTask(work, _signatures(absolute), kernel_threads)
        future = client.submit(task, absolute, pure=False, key=f"toon-frame-{token}-{number}-{attempt}")
        futures[future] = (job, number, attempt, task.before)
        future.add_done_callback(finished.put)

    def collect(done) -> None:
        for future in done:
            if future not in futures:
                continue
            try:  # the worker holding a result can be lost after it finished: it is computed again
                value = future.result(timeout=CONNECT_TIMEOUT) if future.done() else None
            except TimeoutError:
                value = None
            except BaseException as error:  # noqa: BLE001 - CancelledError, KilledWorker, ...
                value = error
            if value is None:
                future.add_done_callback(finished.put)  # wait for the new run
                continue
            job, number, attempt, _ = futures.pop(future)
            if isinstance(value, FrameResult):
                result = dataclasses.replace(value, job=job)  # the paths as the user wrote them
            else:
                result = FrameResult(job, error=f"{job.source}: lost on the cluster: {error_message(value)}")
            future.release()  # done with it: a worker lost later must not make Dask compute it again
            if not result.ok and attempt < retries and not stopping.is_set():
                submit(job, number, attempt + 1)  # on whichever worker is free: maybe one that sees the file
                continue
            if not result.ok and attempt:
                result = dataclasses.replace(result, error=f"{result.error} (tried {attempt + 1} times)")
            results.append(result)
            report(result)

    try:
        for number, item in enumerate(jobs):
            if isinstance(item, FrameResult):
                results.append(item)
                report(item)
            else:
                submit(item, number)
        while futures:
            if watch.gave_up():
                _fail_all(client, futures, f"not run: no Dask worker on {address} for {worker_timeout:g} s "
                                           "(start workers with 'dask worker ADDRESS', or raise --worker-timeout)",
                          results, report)
                break
            collect(_next_finished(finished))
    except KeyboardInterrupt:
        stopping.set()
        if futures:
            _finish_running(client, futures, finished, collect, say, worker_timeout)
        raise
    except BaseException:
        _cancel(client, list(futures))
        raise
    finally:
        if client is not scheduler:
            client.close()
    return results


def _next_finished(finished: queue.Queue) -> list:
    """The futures finished within POLL seconds (none: the caller looks at the cluster again)."""
    try:
        done = [finished.get(timeout=POLL)]
    except queue.Empty:
        return []
    while not finished.empty():
        done.append(finished.get_nowait())
    return done


def _to_stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


class _WorkerWatch:
    """Says when the cluster has no live worker, and when it has had none for ``limit`` seconds."""

    def __init__(self, client, address: str, limit: float, say: Callable[[str], None]) -> None:
        self.client, self.address, self.limit, self.say = client, address, limit, say
        self.alone_since: float | None = None
        self.checked = 0.0

    def workers(self) -> int | None:
        """Live workers the scheduler knows of; None when the scheduler does not answer."""
        try:
            return len(self.client.sync(self.client.scheduler.ncores, callback_timeout=CONNECT_TIMEOUT))
        except Exception:  # noqa: BLE001 - lost connection, timeout
            return None

    def gave_up(self) -> bool:
        now = time.monotonic()
        if now - self.checked < POLL:
            return False
        self.checked = now
        count = self.workers()
        if count:
            if self.alone_since is not None:
                self.say(f"{count} worker(s) on {self.address}: going on")
            self.alone_since = None
            return False
        if self.alone_since is None:
            self.alone_since = now
            why = "the scheduler does not answer" if count is None else "no worker connected"
            self.say(f"waiting for workers on {self.address} ({why}; the frames not done fail after "
                     f"{self.limit:g} s, --worker-timeout)")
        return now - self.alone_since >= self.limit


def _fail_all(client, futures: dict, why: str, results: list, report) -> None:
    """Give up on the frames not done: those whose images this run has all written (a lost
    worker wrote them before it could report) count as written, the others fail with ``why``."""
    _cancel(client, list(futures))
    for job, _, _, before in list(futures.values()):
        written = dict(before)
        if all(_written_since(path, written.get(style)) for style, path in _absolute(job).outputs.items()):
            result = FrameResult(job)
        else:
            result = FrameResult(job, error=f"{job.source}: {why}")
        results.append(result)
        report(result)
    futures.clear()


def _cancel(client, futures: list) -> None:
    if futures:
        try:
            client.cancel(futures)
        except Exception:  # noqa: BLE001 - the cluster may be gone already
            pass


def _finish_running(client, futures: dict, finished: queue.Queue, collect, say, limit: float) -> None:
    """After Ctrl-C: cancel the frames no worker has started; wait (up to ``limit`` s) for the
    ones running, which Dask cannot stop, so that they are counted; a second Ctrl-C stops waiting."""
    try:
        processing = client.sync(client.scheduler.processing, callback_timeout=CONNECT_TIMEOUT)
        started = {key for keys in processing.values() for key in keys}
    except Exception:  # noqa: BLE001 - the scheduler is gone: nothing more will be written
        started = set()
    running = [future for future in futures if future.key in started]
    _cancel(client, [future for future in futures if future.key not in started])
    for future in [future for future in futures if future.key not in started]:
        futures.pop(future)
    if not running:
        return
    say(f"interrupted: waiting for the {len(running)} frame(s) running on the cluster to finish "
        f"(up to {limit:g} s; Ctrl-C again to stop waiting)")
    deadline = time.monotonic() + limit
    try:
        while futures and time.monotonic() < deadline:
            collect(_next_finished(finished))
    except KeyboardInterrupt:
        pass
    if futures:
        say(f"not waiting any longer: {len(futures)} frame(s) still running may yet be written by the workers")
        _cancel(client, list(futures))


def _absolute(job: FrameJob) -> FrameJob:
    """The job with absolute paths: a worker's current folder is not the client's."""
    return FrameJob(job.frame, job.source.absolute(), {style: path.absolute() for style, path in job.outputs.items()})


def _signature(path) -> "tuple[int, int, int, int] | None":
    """The file's identity (device, inode, size, mtime in ns), or None when it does not exist.
    An atomic write (rename of a new file) always changes it."""
    try:
        stat = os.stat(path)
    except OSError:
        return None
    return (stat.st_dev, stat.st_ino, stat.st_size, stat.st_mtime_ns)


def _signatures(job: FrameJob) -> tuple:
    return tuple((style, _signature(path)) for style, path in job.outputs.items())


@dataclasses.dataclass(frozen=True)
class FrameTask:
    """One frame as a Dask task: ``work`` on the outputs this run has not written yet.

    ``before`` holds each output's :func:`_signature` when the client submitted the
    frame.  An output whose file has changed since was written whole by an earlier
    attempt of this task (atomic rename), on a worker lost before it could report:
    it is left as it is, and ``work`` makes only the others (none: nothing is
    redone).  Failures name the worker and its host.
    """

    work: Work
    before: tuple
    kernel_threads: int | None = None

    def __call__(self, job: FrameJob) -> FrameResult:
        name, host, nthreads = _this_worker()
        use_kernel_threads(threads_per_process(self.kernel_threads, nthreads))
        before: Mapping = dict(self.before)
        todo = {style: path for style, path in job.outputs.items()
                if not _written_since(path, before.get(style))}
        if not todo:
            return FrameResult(job)  # an earlier attempt wrote every image, then its worker was lost
        if _reads_source(self.work) and not job.source.is_file():
            seen = "is not a file" if job.source.exists() else "no such file"
            return FrameResult(job, error=f"{job.source}: {seen} on worker {name} (host {host}): every worker "
                                          "must see the inputs at the same path (shared storage)")
        result = call_work(self.work, dataclasses.replace(job, outputs=todo))
        if not result.ok:
            result = dataclasses.replace(result, error=f"{result.error} (on worker {name}, host {host})")
        return dataclasses.replace(result, job=job)


def _written_since(path, before) -> bool:
    now = _signature(path)
    return now is not None and now != before


def _reads_source(work) -> bool:
    """True for work that reads ``job.source`` as its input (a batch render's work renders it)."""
    from .work import StylizeWork

    return isinstance(work, StylizeWork)


def _this_worker() -> tuple[str, str, int]:
    """(worker name, host name, task threads) of the Dask worker running this, or this process's."""
    host = socket.gethostname()
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return f"pid {os.getpid()}", host, 1
    nthreads = getattr(getattr(worker, "state", None), "nthreads", None) or getattr(worker, "nthreads", 1) or 1
    return str(worker.name), host, int(nthreads)


# ----------------------------------------------------------------------------
# A cluster on this machine


class LocalFarm:
    """A Dask cluster on this machine, of separate processes: ``dask scheduler`` and
    ``workers`` x ``dask worker`` (``nthreads`` threads each, no nanny), on 127.0.0.1 and random ports.

        with LocalFarm(workers=2) as farm:
            run_jobs(jobs, work, scheduler=farm.address)
            farm.workers[0].kill()          # a lost machine

    The same commands as on a real farm, for trying it on one machine and for
    tests.  Workers run ``python`` (default: this interpreter), so they import
    this checkout's packages (and bpy where that Python has it); ``env`` adds to
    their environment (e.g. ``PYTHONPATH`` for work defined outside the project).
    Everything is stopped on exit.
    """

    def __init__(self, workers: int = 2, *, python: str | None = None, directory=None,
                 timeout: float = 60.0, nthreads: int = 1, env: Mapping[str, str] | None = None) -> None:
        import tempfile
        from pathlib import Path

        self.count = workers
        self.nthreads = nthreads
        self.env = {**os.environ, **env} if env else None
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

        self.directory.mkdir(parents=True, exist_ok=True)
        file = self.directory / "scheduler.json"
        log = open(self.directory / "dask.log", "ab")
        common = dict(stdout=log, stderr=subprocess.STDOUT, cwd=self.directory, env=self.env)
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
            if self.count:
                self.wait_for_workers(self.count)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        finally:
            log.close()
        return self

    def wait_for_workers(self, count: int) -> None:
        """Until ``count`` workers are connected (RuntimeError after the farm's timeout)."""
        client = connect(self.address, timeout=self.timeout)
        try:
            client.wait_for_workers(count, timeout=self.timeout)
        finally:
            client.close()

    def start_worker(self, name: str, log=None):
        """Start one more ``dask worker`` process (returns its Popen)."""
        import subprocess

        output = log or open(self.directory / "dask.log", "ab")
        try:
            return subprocess.Popen(
                [self.python, "-m", "dask", "worker", self.address, "--nthreads", str(self.nthreads),
                 "--no-nanny", "--no-dashboard", "--name", name, "--host", "127.0.0.1",
                 "--local-directory", str(self.directory / name)],
                stdout=output, stderr=subprocess.STDOUT, cwd=self.directory, env=self.env)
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


__all__ = ["CONNECT_TIMEOUT", "WORKER_TIMEOUT", "FrameTask", "LocalFarm", "address_problem", "check_address", "connect",
           "run_on_cluster"]
