"""The job flags shared by ``toon-core stylize`` and ``scripts/batch_render.py``, defined once.

    parser = argparse.ArgumentParser()
    add_job_arguments(parser, output_help="...", frames_help="...")
    args = parser.parse_args([...])
    args.frames, args.output, args.skip_existing, args.bit_depth, args.threads,
    args.scheduler, args.retries, args.worker_timeout      # (args.jobs with jobs=True)

Only what differs between the two commands is passed in: the help of the frames
and the output (a batch render's frames default to the scene's range, its output
to the blend file's folder), and whether ``--jobs`` exists (a batch render
overlaps each frame's stylizing with the next render instead).  Values are
checked by argparse (a usage error, exit 2): ``--scheduler`` must be an address
(:func:`toon_core.batch.farm.check_address`, without the network), ``--retries`` 0
or more, ``--threads``, ``--jobs`` and ``--worker-timeout`` positive.
"""

from __future__ import annotations

import argparse
import re
from typing import Sequence

from .farm import WORKER_TIMEOUT, address_problem
from .style_flags import positive_int

__all__ = ["add_job_arguments", "non_negative_int", "positive_seconds", "scheduler_address"]


def negative_frames_joined(argv: Sequence[str]) -> list[str]:
    """``argv`` with ``--frames -3--1`` written ``--frames=-3--1`` (argparse takes a value that starts
    with ``-`` and a digit for an option), so negative frame ranges work as written."""
    argv = list(argv)
    for at in range(len(argv) - 1, 0, -1):
        if argv[at - 1] == "--frames" and re.match(r"-\d", argv[at]):
            argv[at - 1:at + 1] = [f"--frames={argv[at]}"]
    return argv


def non_negative_int(text: str) -> int:
    """argparse type for a whole number of at least 0 (``--retries``)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected 0 or more, got {value}")
    return value


def positive_seconds(text: str) -> float:
    """argparse type for a time in seconds above 0 (``--worker-timeout 60``, ``2.5``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number of seconds above 0, got {text!r}")
    return value


def scheduler_address(text: str) -> str:
    """argparse type for ``--scheduler``: the address as Dask writes it, checked without the network."""
    normal, why = address_problem(text)
    if why is not None:
        raise argparse.ArgumentTypeError(f"{text!r}: {why}")
    return normal


def add_job_arguments(
    parser: argparse.ArgumentParser,
    *,
    frames_help: str,
    output_help: str,
    output_default: str | None = None,
    jobs: bool = False,
    scheduler_note: str = "",
) -> tuple[argparse._ArgumentGroup, argparse._ArgumentGroup]:
    """Add the job flags to ``parser``, in two groups ("frames and files", "parallel and farm").

    ``output_default`` None makes ``-o/--output`` required.  ``jobs`` adds
    ``--jobs N``.  ``scheduler_note`` is appended to ``--scheduler``'s help (what
    the workers need).
    """
    files = parser.add_argument_group("frames and files")
    files.add_argument("--frames", metavar="LIST", help=frames_help)
    files.add_argument("-o", "--output", metavar="PATTERN", required=output_default is None,
                       default=output_default, help=output_help)
    files.add_argument("--skip-existing", action="store_true",
                       help="skip frames whose output images all exist (every image is written whole or "
                            "not at all, so an existing one is complete)")
    files.add_argument("--bit-depth", type=int, choices=(8, 16), default=8, help="PNG bits per channel (default: 8)")

    parallel = parser.add_argument_group("parallel and farm")
    if jobs:
        parallel.add_argument("--jobs", type=positive_int, default=1, metavar="N",
                              help="frames processed in parallel by worker processes (default 1; capped at "
                                   "the CPU count and the number of frames)")
    parallel.add_argument("--threads", type=positive_int, default=None, metavar="N",
                          help="threads of the compiled style kernels in each process (default: the CPUs "
                               "divided among the processes that stylize, e.g. 8 CPUs and --jobs 2: 4 each; on "
                               "a Dask worker its CPUs divided by its --nthreads; capped so that processes x "
                               "threads never exceeds the CPUs; NUMBA_NUM_THREADS caps it too)")
    parallel.add_argument("--scheduler", metavar="ADDRESS", type=scheduler_address,
                          help="send the frames as tasks to a Dask cluster, e.g. tcp://HOST:8786 (needs the "
                               "farm extra; paths must be the same on every machine; a scheduler that does "
                               "not answer within 5 s is a usage error)" + (f"; {scheduler_note}" if scheduler_note else ""))
    parallel.add_argument("--retries", type=non_negative_int, default=2, metavar="N",
                          help="with --scheduler: times a failed frame is sent to the cluster again (default 2)")
    parallel.add_argument("--worker-timeout", type=positive_seconds, default=WORKER_TIMEOUT, metavar="SECONDS",
                          help="with --scheduler: how long to wait while no worker is connected (none yet, or "
                               f"all lost) before the frames not done fail (default {WORKER_TIMEOUT:g})")
    return files, parallel
