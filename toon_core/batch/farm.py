"""Frames as tasks on a Dask distributed cluster (a render farm).

    dask scheduler                                  # on one machine: tcp://HOST:8786
    dask worker tcp://HOST:8786 --nthreads 1        # on each machine (this project installed)
    toon-core stylize shot_####.exr --frames 1-240 -o out/shot_####_{style}.png --scheduler tcp://HOST:8786

Each :class:`~toon_core.batch.jobs.FrameJob` becomes one task (``client.submit``
with ``retries=``), and results stream back with ``as_completed`` as frames
finish, so the per-frame lines, the summary and the exit code are the client's,
exactly as for a local run.  Paths in the jobs must mean the same on every
machine (shared storage).  Outputs are written atomically on the workers: a
task that Dask runs again after its worker was lost writes the whole file
again under the same name, never a second copy, and the lost worker's hidden
temporary file is removed by the next writer of that file (or by the client's
sweep at the end, see :func:`toon_core.io.atomic.remove_stale_partials`).

Requires the ``farm`` extra: ``pip install 'toon_core[farm]'`` (``dask[distributed]``).
"""

from __future__ import annotations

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
            future = client.submit(call_work, work, item, retries=retries, pure=False,
                                   key=f"toon-frame-{token}-{number}")
            futures[future] = item
        for future in as_completed(list(futures)):
            job = futures[future]
            try:
                result = future.result()
            except Exception as error:  # noqa: BLE001
                result = FrameResult(job, error=f"{job.source}: lost on the cluster: {error_message(error)}")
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
