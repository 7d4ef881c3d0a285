"""Progress of a run: a tqdm bar on a terminal, one line per frame otherwise.

    progress = Progress(total=len(jobs))    # bar if stderr is a terminal and total > 1
    for result in run_jobs(jobs, work, on_result=progress.report): ...
    progress.close()

Off a terminal (a log file, a farm manager's job output) each frame gets
:func:`frame_line`: ``frame     7  stylize 0.43 s  -> out/shot_0007_{toon,pen}.png``.
On a terminal the bar replaces those lines, but failures are still printed,
above the bar.
"""

from __future__ import annotations

import sys
from typing import TextIO

from .jobs import FrameResult


def frame_line(result: FrameResult) -> str:
    """One line for one frame: its timings and outputs, ``skipped`` or ``FAILED: why``.

    Timings come from ``result.timings`` in their order (``render 5.09 s  stylize
    0.43 s``), else ``result.seconds`` as ``stylize``.  A failure's message is
    joined onto one line.
    """
    job = result.job
    head = f"frame {job.frame:>5}" if job.frame is not None else job.source.name
    if result.skipped:
        return f"{head}  skipped: its {len(job.outputs)} image(s) exist"
    if not result.ok:
        return f"{head}  FAILED: {' '.join(str(result.error).split())}"
    timings = result.timings or {"stylize": result.seconds}
    spent = "  ".join(f"{name} {seconds:5.2f} s" for name, seconds in timings.items())
    return f"{head}  {spent}  -> {job.label()}"


class Progress:
    """Reports each :class:`FrameResult` as it arrives (call :meth:`report`), then :meth:`close`.

    ``bar=None`` chooses: a tqdm bar when ``stream`` is a terminal and there is
    more than one frame, else per-frame lines.  ``lines=False`` prints nothing
    per successful frame off a terminal (failures are always printed).
    """

    def __init__(self, total: int, *, stream: TextIO | None = None, bar: bool | None = None,
                 lines: bool = True, unit: str = "frame") -> None:
        self.stream = stream if stream is not None else sys.stderr
        if bar is None:
            bar = total > 1 and _isatty(self.stream)
        self.lines = lines
        self._bar = None
        self._warned: set[str] = set()
        if bar:
            from tqdm import tqdm

            sized = _columns(self.stream) > 0  # a terminal of size 0x0 (some CI ptys): assume 80 columns
            self._bar = tqdm(total=total, file=self.stream, unit=unit, dynamic_ncols=sized,
                             ncols=None if sized else 80,
                             bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} frames [{elapsed}<{remaining}, {rate_fmt}]")

    def report(self, result: FrameResult) -> None:
        """Advance the bar (printing a failure above it), or print the frame's line.

        Each distinct warning is printed once per run, as ``warning: <message>``
        (the same cause in another frame's file is not repeated).
        """
        prefix = f"{result.job.source}: "
        for message in result.warnings:
            cause = message.removeprefix(prefix)
            if cause not in self._warned:
                self._warned.add(cause)
                self.write(f"warning: {message}")
        if self._bar is not None:
            if not result.ok:
                self.write(frame_line(result))
            self._bar.update(1)
        elif self.lines or not result.ok:
            self.write(frame_line(result))

    def write(self, text: str) -> None:
        """A message that does not break the bar."""
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def _columns(stream) -> int:
    import os

    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):
        return 0
