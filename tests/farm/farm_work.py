"""Work for the farm tests that keeps a record: every output write, and when.

The farm's processes import it (LocalFarm(env={"PYTHONPATH": this folder})).  Each write appends ``<pid> <style>`` to
``<log>/<output name>.writes`` (O_APPEND: one line per write, whichever process);
``<log>/<frame>.start`` marks that a worker has begun the frame.  Images are tiny
PNGs written with the product's atomic writer.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class CountingWork:
    log: str
    before: float = 0.0  # seconds after the start mark, before the first write
    between: float = 0.0  # seconds after each write
    threads_seen: bool = False  # record the compiled kernels' threads of the process

    def __call__(self, job):
        from toon_core.batch.jobs import FrameResult
        from toon_core.io.image_io import write_image

        log = Path(self.log)
        note(log / f"{job.frame}.start", f"{os.getpid()}")
        if self.threads_seen:
            from toon_core.backends import threads

            note(log / f"{job.frame}.threads", f"{threads()}")
        time.sleep(self.before)
        picture = np.full((4, 6, 4), 0.5, np.float32)
        for style, path in job.outputs.items():
            write_image(path, picture)
            note(log / f"{Path(path).name}.writes", f"{os.getpid()} {style}")
            time.sleep(self.between)
        return FrameResult(job, seconds=0.0)


def note(path: Path, text: str) -> None:
    handle = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        os.write(handle, (text + "\n").encode())
    finally:
        os.close(handle)


def lines(path: Path) -> list[str]:
    try:
        return path.read_text().split("\n")[:-1]
    except FileNotFoundError:
        return []


def wait_until(condition, timeout: float, step: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(step)
    raise AssertionError(f"not within {timeout} s: {condition.__doc__ or condition}")


def read_line(stream, timeout: float) -> str:
    """The next line of a child's pipe, or AssertionError after ``timeout`` seconds (never hangs)."""
    import queue
    import threading

    got: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: got.put(stream.readline()), daemon=True).start()
    try:
        return got.get(timeout=timeout)
    except queue.Empty:
        raise AssertionError(f"no line within {timeout} s") from None
