"""The per-frame work of ``toon-core stylize``: read one EXR, write every style.

:class:`StylizeWork` is the picklable callable that :func:`toon_core.batch.runner.run_jobs`
runs for each :class:`~toon_core.batch.jobs.FrameJob`, in this process, in pool
workers or on Dask workers.  A batch render uses it after rendering a frame's
passes to ``job.source``.
"""

from __future__ import annotations

import contextlib
import time
import warnings
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import ToonError, ToonWarning
from ..io.exr import DEFAULT_MAX_PIXELS
from ..styles.params import StyleParams
from .jobs import FrameJob, FrameResult
from .tasks import error_message


@dataclass(frozen=True)
class StylizeWork:
    """``work(job)``: read ``job.source`` once, stylize it in every style, write each output.

    styles : style name -> parameters, e.g. from
        :func:`toon_core.batch.style_flags.style_params_from_args`; the keys are
        those of ``job.outputs``.
    layer, pass_map, normal_space : as :func:`toon_core.read_passes`.
    bit_depth : PNG bits per channel (8 or 16).
    max_pixels : largest decoded size accepted, in pixels x channels (checked
        from the header before anything is allocated).
    supersample : N > 1 for passes rendered at N x the output size: stylized
        there with widths in pixels scaled by N, then filtered down
        (:mod:`toon_core.styles.resample`).

    Returns a FrameResult (``timings={"stylize": seconds}``, the frame's
    :class:`~toon_core.ToonWarning` messages in ``warnings``).  The pictures are drawn
    and written one at a time (the frame's shared work kept between them), so one
    canvas is held at a time.  A style that fails leaves the others to be written, and
    the frame then fails with a ToonError naming each failed style.  If writing an
    output fails (or the run is stopped), the ones already written for that frame are
    removed again, so ``--skip-existing`` redoes the frame.  Exceptions propagate (the
    runner turns them into a failed result).
    """

    styles: Mapping[str, StyleParams]
    layer: str | None = None
    pass_map: Mapping[str, str] | None = None
    normal_space: str = "world"
    bit_depth: int = 8
    max_pixels: int = DEFAULT_MAX_PIXELS
    supersample: int = 1

    def __call__(self, job: FrameJob) -> FrameResult:
        from ..io.image_io import write_image

        started = time.perf_counter()
        numeric: list[str] = []  # NumPy's floating-point complaints: counted, not printed with source lines
        written, failed = [], []
        with warnings.catch_warnings(record=True) as caught, np.errstate(all="call", call=lambda kind, flag: numeric.append(kind)):
            warnings.simplefilter("always", ToonWarning)
            frame = self._frame(job)
            try:
                for style, path in job.outputs.items():
                    try:  # one style's failure leaves the frame's other styles to be drawn and written
                        image = self._picture(frame, style)
                    except Exception as error:  # noqa: BLE001 - reported below, with the style's name
                        failed.append(f"the {style} style failed ({error_message(error)})")
                        continue
                    written.append(write_image(path, image, bit_depth=self.bit_depth))
                    del image  # one picture held at a time
            except BaseException:  # a write failed or the run was stopped: none of the frame's images stay
                for path in written:
                    with contextlib.suppress(OSError):
                        path.unlink()
                raise
            if numeric:
                warnings.warn(ToonWarning(
                    f"{job.source}: {', '.join(dict.fromkeys(numeric))} met while stylizing; the passes may hold "
                    "bad values (zero or negative depth, NaN), the image may be wrong there"))
        if failed:
            kept = f"; its other styles were written" if written else ""
            raise ToonError(f"{job.source}: {'; '.join(failed)}{kept}")
        seconds = time.perf_counter() - started
        messages = tuple(dict.fromkeys(
            " ".join(str(w.message).split()) for w in caught if issubclass(w.category, ToonWarning)))
        for other in (w for w in caught if not issubclass(w.category, ToonWarning)):
            warnings.showwarning(other.message, other.category, other.filename, other.lineno)
        return FrameResult(job, seconds=seconds, timings={"stylize": seconds}, warnings=messages)

    def _frame(self, job: FrameJob):
        """The frame's :class:`~toon_core.styles.stylize.FramePictures` for every style of ``job.outputs``."""
        from ..io.exr import read_passes
        from ..styles.stylize import FramePictures

        passes = read_passes(job.source, layer=self.layer, pass_map=dict(self.pass_map) if self.pass_map else None,
                             normal_space=self.normal_space, max_pixels=self.max_pixels)
        if self.supersample > 1:
            from ..styles.resample import supersampled_params

            return FramePictures(passes, {style: supersampled_params(self.styles[style], self.supersample)
                                          for style in job.outputs})
        return FramePictures(passes, {style: self.styles[style] for style in job.outputs})

    def _picture(self, frame, style: str):
        """One style's picture of ``frame``, filtered down when supersampled."""
        if self.supersample > 1:
            from ..styles.resample import downsample

            return downsample(frame.picture(style), self.supersample)
        return frame.picture(style)
