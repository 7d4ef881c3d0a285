"""Peak memory of one frame in every style together, against the decoded size of its passes.

For each size it writes a Blender-5 EXR of ``toon_core.synthetic.still_life`` (depth,
normal, diffuse colour, diffuse light, alpha in Combined), then, in a fresh process:

1. imports toon_core and stylizes a 64x64 frame in every style (the compile and the
   caches are not counted), then resets the process's peak RSS (Linux: ``clear_refs``);
2. ``read_passes``: the peak above the baseline is the reader's;
3. reads it again and stylizes it in every style and writes each PNG, with the
   ``StylizeWork`` that ``toon-core stylize`` runs per frame: the peak above the
   baseline is the frame's.

"decoded" is what ``--max-pixels`` counts: pixels x channels of the file x 4 bytes.
The goal (issue 16): the frame's peak within 3x the decoded size.

    .venv/bin/python scripts/bench_memory.py [--sizes 1920x1080,3840x2160] [--backend numba|numpy]

Peak RSS is a high-water mark of the whole process (NumPy and Numba allocations alike,
and anything else the process holds meanwhile); figures from a loaded machine vary by a
few MB.  Where ``clear_refs`` cannot be written, the baseline is taken before the warm-up
and the compile's memory is counted too (said in the output).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL = 3.0


def _status_kb(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise RuntimeError(f"no {field} in /proc/self/status")


def _reset_peak() -> bool:
    try:
        Path("/proc/self/clear_refs").write_text("5")  # resets VmHWM to the current RSS (Linux 4.0+)
        return True
    except OSError:
        return False


def child(path: str, out: str) -> None:
    """Runs in a fresh process: prints one JSON line of kB figures."""
    import gc

    import numpy as np

    before_warm_up = _status_kb("VmRSS")
    import toon_core
    from toon_core.io.exr import read_exr
    from toon_core.batch.jobs import FrameJob
    from toon_core.batch.work import StylizeWork
    from toon_core.styles.params import PRESETS
    from toon_core.synthetic import still_life

    styles = {name: params for name, params in PRESETS.items()}
    toon_core.stylize_many(still_life(64, 64), styles)  # compile, caches
    gc.collect()
    reset = _reset_peak()
    baseline = _status_kb("VmRSS") if reset else before_warm_up
    header = read_exr(path, header_only=True, max_pixels=None)
    width, height = header.size
    decoded_kb = width * height * len(header.channels) * 4 / 1024

    passes = toon_core.read_passes(path, max_pixels=None)
    read_peak = _status_kb("VmHWM") - baseline
    held = sum(getattr(passes, name).nbytes for name in ("depth", "normal", "albedo", "light", "alpha",
                                                         "object_index", "emission", "object_id", "material_id")
               if getattr(passes, name) is not None) / 1024
    del passes
    gc.collect()
    # The frame as `toon-core stylize` does it: read once, every style, write each image.
    work = StylizeWork(styles, max_pixels=None)
    job = FrameJob(1, Path(path), {name: Path(out) / f"{name}.png" for name in styles})
    started = time.perf_counter()
    result = work(job)
    seconds = time.perf_counter() - started
    if not result.ok:
        raise SystemExit(result.error)
    frame_peak = _status_kb("VmHWM") - baseline
    print(json.dumps({"width": width, "height": height, "channels": len(header.channels),
                      "decoded_kb": decoded_kb, "passes_kb": held, "read_peak_kb": read_peak,
                      "frame_peak_kb": frame_peak, "seconds": seconds, "reset": reset,
                      "backend": __import__("toon_core.backends", fromlist=["backend"]).backend(),
                      "styles": list(styles), "numpy": np.__version__}))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="1920x1080,3840x2160", help="WxH,WxH,... (default 1920x1080,3840x2160)")
    parser.add_argument("--backend", choices=("numba", "numpy"), help="TOON_CORE_BACKEND for the measured process")
    parser.add_argument("--child", nargs=2, metavar=("EXR", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(*args.child)
        return 0

    from toon_core.io.exr import write_passes
    from toon_core.synthetic import still_life

    env = dict(os.environ)
    if args.backend:
        env["TOON_CORE_BACKEND"] = args.backend
    over = False
    print("size        channels  decoded   passes held   read peak      frame peak (all styles)   time")
    with tempfile.TemporaryDirectory(prefix="bench_memory_") as folder:
        for size in args.sizes.split(","):
            width, height = map(int, size.lower().split("x"))
            path = Path(folder) / f"frame_{width}x{height}.exr"
            write_passes(path, still_life(width, height))
            out = Path(folder) / f"out_{width}x{height}"
            out.mkdir()
            done = subprocess.run([sys.executable, __file__, "--child", str(path), str(out)], env=env,
                                  capture_output=True, text=True)
            if done.returncode != 0:
                print(done.stderr, file=sys.stderr)
                return 2
            r = json.loads(done.stdout.strip().splitlines()[-1])
            mb = 1024.0
            decoded = r["decoded_kb"]
            ratio = r["frame_peak_kb"] / decoded
            over |= ratio > GOAL
            print(f"{width}x{height:<6d} {r['channels']:4d}  {decoded / mb:7.0f} MB  {r['passes_kb'] / mb:6.0f} MB"
                  f"  {r['read_peak_kb'] / mb:6.0f} MB ({r['read_peak_kb'] / decoded:.2f}x)"
                  f"  {r['frame_peak_kb'] / mb:7.0f} MB ({ratio:.2f}x)         {r['seconds']:6.1f} s")
            os.remove(path)
    print(f"backend {r['backend']}, styles {', '.join(r['styles'])}, NumPy {r['numpy']}; "
          f"peaks above the process's RSS after a warm-up{'' if r['reset'] else ' (compile included: no clear_refs)'}; "
          f"goal: frame peak <= {GOAL:.0f}x decoded")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
