"""What every way of running frames shares: a frame's failure as one line, and the CPUs.

:func:`call_work` and :func:`error_message` turn whatever a frame's work raises
into a failed :class:`~toon_core.batch.jobs.FrameResult`; :func:`cpu_count`,
:func:`threads_per_process` and :func:`use_kernel_threads` divide the cores
among processes.  Used by :mod:`.runner` (this process, pool workers) and
:mod:`.farm` (Dask workers), so neither imports the other for them.
"""

from __future__ import annotations

import os
import time
from typing import Callable

from .jobs import FrameJob, FrameResult

Work = Callable[[FrameJob], FrameResult]


def cpu_count() -> int:
    """CPUs this process may use (affinity-aware)."""
    if hasattr(os, "process_cpu_count"):
        return os.process_cpu_count() or 1
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


def threads_per_process(requested: int | None, processes: int = 1, cpus: int | None = None) -> int:
    """Threads for the compiled kernels of each of ``processes`` processes sharing ``cpus``
    (default: this machine's): ``requested``, or the CPUs divided among the processes
    (``max(1, cpus // processes)``), and never more than that share, so that processes x
    threads never exceeds the CPUs (each process gets one thread at least)."""
    share = max(1, (cpus or cpu_count()) // max(1, int(processes)))
    return share if requested is None else max(1, min(int(requested), share))


def use_kernel_threads(count: int | None) -> None:
    """Give the compiled kernels run from this thread ``count`` threads (Numba's setting is
    per thread: call it in the thread that runs the work); None leaves Numba's default."""
    if count is None:
        return
    from ..backends import set_threads

    set_threads(count)


def call_work(work: Work, job: FrameJob) -> FrameResult:
    """``work(job)``, with any Exception turned into a failed FrameResult (one line)."""
    started = time.perf_counter()
    try:
        result = work(job)
    except Exception as error:  # noqa: BLE001 - one frame's failure must not stop the others
        return FrameResult(job, error=error_message(error, job.source), seconds=time.perf_counter() - started)
    if not isinstance(result, FrameResult):
        return FrameResult(job, seconds=time.perf_counter() - started)
    return result


def error_message(error: BaseException, source: str | os.PathLike | None = None) -> str:
    """One line naming the file and the cause.  Our own errors (ToonError) and OS errors
    keep their text; anything else is prefixed with its type (it is a bug or a damaged file)."""
    from ..errors import ToonError

    text = " ".join((str(error).strip() or type(error).__name__).split())
    if isinstance(error, MemoryError):
        text = f"out of memory ({text})" if text != "MemoryError" else "out of memory"
    elif isinstance(error, OSError) and error.strerror:
        where = error.filename if error.filename is not None else ""
        text = f"{where}: {error.strerror}" if where else error.strerror
    elif not isinstance(error, ToonError):
        text = f"{type(error).__name__}: {text}"
    if source is not None and str(source) not in text:
        text = f"{source}: {text}"
    return text
