"""Benchmark toon_core on realistic 1920x1080 passes (foreground about 60%), one core.

Prints, for each style and for read_passes on a 1080p EXR: the median of
--runs runs in milliseconds, megapixels per second, and the ratio to
np.copyto of the input bytes (the floor any full-image pass must pay).  The
requirement is every style within 10x that copy.

Each run times the copy right before the style; the ratio printed is the least
time of the style over the least time of the copy (the least of several runs is
the figure to compare, as ``timeit`` advises), and the median is printed beside it,
and the same ratio in user CPU time (which the kernel's page reclaim on a shared
virtual machine does not inflate).  The presets are held to the limit on that CPU ratio
(the exit status is 1 when one is over); a wall-clock ratio over it is flagged; variants
(other parameters) are printed for information.

    .venv/bin/python scripts/bench_core.py [--runs 7] [--width 1920 --height 1080]
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # one core, before NumPy loads

import argparse  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import toon_core  # noqa: E402
from toon_core.synthetic import still_life  # noqa: E402

LIMIT = 10.0


def median_ms(function, runs: int) -> float:
    function()  # warm up
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1000


def paired(function, reference, runs: int) -> tuple[float, float, float, float]:
    """(least ms of ``function``, its median ms, least time over ``reference``'s least, the same in
    user CPU time), the two timed in turn on every run.

    The least of several runs is the figure to compare (as ``timeit`` advises: higher
    ones are other work getting in the way).  On this kind of virtual machine the
    kernel reclaims idle pages in bursts of a few seconds, when every run takes
    thousands of page faults and up to twice its time in system time; user CPU time
    (``getrusage``) does not see them."""
    function()
    reference()
    times, references, cpu, reference_cpu = [], [], [], []
    for _ in range(runs):
        start, start_cpu = time.perf_counter(), _user_seconds()
        reference()
        middle, middle_cpu = time.perf_counter(), _user_seconds()
        function()
        end, end_cpu = time.perf_counter(), _user_seconds()
        times.append(end - middle)
        references.append(middle - start)
        cpu.append(end_cpu - middle_cpu)
        reference_cpu.append(middle_cpu - start_cpu)
    return (min(times) * 1000, statistics.median(times) * 1000, min(times) / min(references),
            min(cpu) / max(min(reference_cpu), 1e-6))


def _user_seconds() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_utime


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=25)
    parser.add_argument("--width", type=int, default=1920)
    parser.add_argument("--height", type=int, default=1080)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as folder:  # as users get them: read from an EXR
        passes = toon_core.read_passes(toon_core.write_passes(Path(folder) / "frame.exr", still_life(args.width, args.height)))
    inputs = [a for a in (passes.depth, passes.normal, passes.albedo, passes.light, passes.alpha, passes.object_index)]
    sources = [np.array(a, order="C") for a in inputs]
    targets = [np.empty(a.shape, a.dtype) for a in inputs]
    input_bytes = sum(a.nbytes for a in inputs)

    def copy_inputs():
        for target, source in zip(targets, sources):
            np.copyto(target, source)

    copy_ms = median_ms(copy_inputs, args.runs)
    megapixels = args.width * args.height / 1e6
    print(f"{args.width}x{args.height}, foreground {passes.foreground.mean():.0%}, "
          f"{input_bytes / 1e6:.0f} MB of passes, median of {args.runs} runs, NumPy {np.__version__}")
    print(f"np.copyto of the input bytes: {copy_ms:.1f} ms")

    def bench(function):
        return paired(function, copy_inputs, args.runs)

    rows = []
    for name in toon_core.PRESETS:
        rows.append((f"stylize {name}", *bench(lambda name=name: toon_core.stylize(_fresh(passes), name))))
    for name in ("toon", "debug"):
        rows.append((f"  {name}, light_smoothing=0", *bench(
            lambda name=name: toon_core.stylize(_fresh(passes), name, light_smoothing=0))))
    rows.append(("  toon, band_source=lit_colour", *bench(
        lambda: toon_core.stylize(_fresh(passes), "toon", band_source="lit_colour"))))
    rows.append((f"stylize_many (all {len(toon_core.PRESETS)})", *bench(
        lambda: toon_core.stylize_many(_fresh(passes), {n: n for n in toon_core.PRESETS}))))
    with tempfile.TemporaryDirectory() as folder:
        path = toon_core.write_passes(Path(folder) / "frame.exr", passes)
        rows.append(("read_passes (1080p EXR)", *bench(lambda: toon_core.read_passes(path))))
        rgba = toon_core.stylize(passes, "toon")
        rows.append(("write_image (PNG)", *bench(lambda: toon_core.write_image(Path(folder) / "t.png", rgba))))

    failed = False
    print(f"{'what':30s}{'least ms':>9s}{'median':>9s}{'MP/s':>9s}{'x copy':>9s}{'x (CPU)':>9s}")
    for name, ms, median, ratio, cpu_ratio in rows:
        mark = ""
        if name.startswith("stylize ") and cpu_ratio > LIMIT:  # the presets are held to the limit
            mark, failed = f"  over the {LIMIT:g}x limit", True
        elif name.startswith("stylize ") and ratio > LIMIT:
            mark = "  over on the wall clock only (system time: see the CPU column)"
        elif name.startswith("  ") and max(ratio, cpu_ratio) > LIMIT:
            mark = f"  (a variant, not a preset: over {LIMIT:g}x)"
        print(f"{name:30s}{ms:9.1f}{median:9.1f}{megapixels / (ms / 1000):9.1f}{ratio:9.1f}{cpu_ratio:9.1f}{mark}")
    return 1 if failed else 0


def _fresh(passes: toon_core.Passes) -> toon_core.Passes:
    """The same passes without the cached foreground mask, so each run pays for everything."""
    passes.__dict__.pop("foreground", None)
    return passes


if __name__ == "__main__":
    sys.exit(main())
