"""Benchmark every style on realistic 1920x1080 passes: compiled kernels and NumPy reference, one and two threads.

For each style (and all five in one ``stylize_many`` call) it prints the least wall time
of ``--runs`` runs in milliseconds and its ratio to ``np.copyto`` of the style's input
arrays (the floor any image-space pass must pay), on the compiled backend (Numba) with
one and two threads and on the NumPy reference.  Each configuration runs in a fresh
process (the backend and Numba's thread pool are chosen at start-up); the first call
of each style is a warm-up, so compile time is not counted (``scripts/bench_startup.py``
measures that).

The limits held (exit status 1 when one is over): every style within 5x the copy on one
thread of the compiled backend, all five within 15x, and two threads at least 1.5x faster
than one for all five together.

    .venv/bin/python scripts/bench_core.py [--runs 15] [--width 1920 --height 1080]
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # NumPy on one core, before it loads

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

STYLE_LIMIT = 5.0
ALL_STYLES_LIMIT = 15.0
TWO_THREADS_SPEEDUP = 1.5
ALL = "all five (stylize_many)"


def least_ms(function, runs: int) -> float:
    function()  # warm-up (and compilation, when the kernels are not cached yet)
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times) * 1000


def measure(width: int, height: int, runs: int, threads: int) -> dict:
    """In this process: {what: least ms}, with the copy floor under "copy"."""
    import numpy as np

    import toon_core
    from toon_core.synthetic import still_life

    used_threads = toon_core.set_threads(threads)
    with tempfile.TemporaryDirectory() as folder:  # as users get them: read from an EXR
        passes = toon_core.read_passes(toon_core.write_passes(Path(folder) / "frame.exr", still_life(width, height)))
    inputs = [a for a in (passes.depth, passes.normal, passes.albedo, passes.light, passes.alpha,
                          passes.object_id) if a is not None]
    sources = [np.array(a, order="C") for a in inputs]
    targets = [np.empty(a.shape, a.dtype) for a in inputs]

    def copy_inputs():
        for target, source in zip(targets, sources):
            np.copyto(target, source)

    def fresh():
        passes.__dict__.pop("foreground", None)  # each run pays for the foreground mask too
        return passes

    figures = {"copy": least_ms(copy_inputs, runs), "backend": toon_core.backend(), "threads": used_threads,
               "foreground": float(passes.foreground.mean()),
               "megabytes": sum(a.nbytes for a in inputs) / 1e6}
    for name in toon_core.PRESETS:
        figures[name] = least_ms(lambda name=name: toon_core.stylize(fresh(), name), runs)
    figures[ALL] = least_ms(lambda: toon_core.stylize_many(fresh(), {n: n for n in toon_core.PRESETS}), runs)
    return figures


def run_child(backend: str, threads: int, args) -> dict:
    environment = {**os.environ, "TOON_CORE_BACKEND": backend, "NUMBA_NUM_THREADS": str(max(2, threads))}
    command = [sys.executable, __file__, "--child", "--threads", str(threads), "--runs", str(args.runs),
               "--width", str(args.width), "--height", str(args.height)]
    done = subprocess.run(command, env=environment, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        sys.exit(f"the {backend} run on {threads} thread(s) failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--width", type=int, default=1920)
    parser.add_argument("--height", type=int, default=1080)
    parser.add_argument("--threads", type=int, default=1, help=argparse.SUPPRESS)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--no-numpy", action="store_true", help="skip the NumPy reference (slow)")
    args = parser.parse_args()
    if args.child:
        print(json.dumps(measure(args.width, args.height, args.runs, args.threads)))
        return 0

    configurations = [("numba", 1), ("numba", 2)] + ([] if args.no_numpy else [("numpy", 1)])
    results = {config: run_child(*config, args) for config in configurations}
    compiled_one, compiled_two = results[("numba", 1)], results[("numba", 2)]
    if compiled_one["backend"] != "numba":
        print("the compiled backend did not load (see the warning above): figures are the NumPy reference's")
    print(f"{args.width}x{args.height} still_life, foreground {compiled_one['foreground']:.0%}, "
          f"{compiled_one['megabytes']:.0f} MB of passes, least of {args.runs} runs; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}")
    print(f"np.copyto of the input arrays: {compiled_one['copy']:.1f} ms (one thread), "
          f"{compiled_two['copy']:.1f} ms (second run)")
    header = f"{'style':26s}{'numba 1 thr':>16s}{'numba 2 thr':>16s}{'2 thr gain':>11s}"
    if ("numpy", 1) in results:
        header += f"{'numpy':>16s}{'numba gain':>11s}"
    print(header)
    failed = False
    for name in [*(k for k in compiled_one if k not in ("copy", "backend", "threads", "foreground", "megabytes"))]:
        one, two = compiled_one[name], compiled_two[name]
        ratio = one / compiled_one["copy"]
        line = f"{name:26s}{one:8.1f} ms {ratio:4.1f}x{two:8.1f} ms {two / compiled_two['copy']:4.1f}x{one / two:10.2f}x"
        if ("numpy", 1) in results:
            reference = results[("numpy", 1)]
            line += f"{reference[name]:8.1f} ms {reference[name] / reference['copy']:4.1f}x{reference[name] / one:10.1f}x"
        limit = ALL_STYLES_LIMIT if name == ALL else STYLE_LIMIT
        if ratio > limit:
            line, failed = line + f"  over the {limit:g}x limit", True
        if name == ALL and one / two < TWO_THREADS_SPEEDUP:
            line, failed = line + f"  two threads under {TWO_THREADS_SPEEDUP:g}x", True
        print(line)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
