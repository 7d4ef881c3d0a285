"""How long the compiled kernels take to start: the first run on a machine (compiling) and a cached one.

Runs ``import toon_core`` and one small frame in every style in a fresh process, twice
with an empty kernel cache folder (``NUMBA_CACHE_DIR``: the first compiles every kernel
and writes the cache, the second loads it), and once on the NumPy reference for
comparison.  The difference between the cached start and the NumPy one is what the
compiled backend adds to a process's start (the requirement: at most 1 s).

    .venv/bin/python scripts/bench_startup.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

CHILD = (
    "import toon_core\n"
    "from toon_core.synthetic import still_life\n"
    "passes = still_life(64, 48)\n"
    "toon_core.stylize_many(passes, {name: name for name in toon_core.PRESETS})\n"
    "print(toon_core.backend())\n"
)


def timed_run(environment: dict) -> tuple[float, str]:
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", CHILD], env=environment, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(done.stderr)
    return seconds, done.stdout.strip().splitlines()[-1]


def main() -> int:
    with tempfile.TemporaryDirectory() as cache:
        compiled = {**os.environ, "NUMBA_CACHE_DIR": cache, "TOON_CORE_BACKEND": "numba"}
        first, backend = timed_run(compiled)
        cached, _ = timed_run(compiled)
    reference, _ = timed_run({**os.environ, "TOON_CORE_BACKEND": "numpy"})
    print(f"backend {backend}: every style on a 64x48 frame in a fresh process")
    print(f"  first run (compiles every kernel): {first:6.2f} s")
    print(f"  cached run (kernels from disk):    {cached:6.2f} s")
    print(f"  NumPy reference:                   {reference:6.2f} s")
    print(f"  the cached start adds {cached - reference:+.2f} s to the NumPy one")
    return 0


if __name__ == "__main__":
    sys.exit(main())
