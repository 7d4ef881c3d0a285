"""The ``toon-core`` command: stylize EXR render passes from any renderer.

    toon-core info frame_0001.exr
    toon-core stylize shot_####.exr --frames 1-24 -o out/shot_####_{style}.png --style toon,pen
    toon-core stylize shot_####.exr --frames 1-240 -o out/shot_####_{style}.png --scheduler tcp://HOST:8786
    toon-core presets

Exit status (toon_core.batch.jobs): 0 when everything was written, 1 when any
input failed (the others are still processed), 2 for a usage error, 130 when
interrupted (Ctrl-C or SIGTERM; no partial image is left).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import sys
import threading
import time
from typing import Sequence

from ..errors import ParameterError, ToonError
from ..pass_roles import PASSES_ROLES
from ..io.exr import DEFAULT_MAX_PIXELS
from ..styles.params import PRESETS, parameter_specs
from .job_flags import add_job_arguments, negative_frames_joined
from .jobs import FAILED, INTERRUPTED, OK, USAGE, FrameResult, Tally, plan_jobs, skip_existing
from .progress import Progress
from .runner import cpu_count, run_jobs, threads_per_process, worker_count
from .style_flags import add_style_arguments, all_parameter_specs, positive_int, style_params_from_args  # noqa: F401  (re-exported)
from .work import StylizeWork

USAGE_ERROR = USAGE  # older names
ROLES_SHOWN = tuple(PASSES_ROLES)


# ----------------------------------------------------------------------------
# Verbs


def cmd_stylize(args: argparse.Namespace) -> int:
    styles = style_params_from_args(args)
    pass_map = parse_pass_map(args.pass_)
    jobs = plan_jobs(args.inputs, args.output, list(styles), args.frames)
    tally = Tally(total=len(jobs))
    if args.skip_existing:
        jobs, done = skip_existing(jobs)
        for job in done:
            tally.add(FrameResult(job, skipped=True))
        if done:
            print(f"skipping {len(done)} frame(s) whose outputs all exist", file=sys.stderr)
    client = None
    if args.scheduler:
        from .farm import connect

        client = connect(args.scheduler)  # a usage error, before any work, if it is not there
    workers = worker_count(args.jobs, len(jobs))
    if client is None and workers < min(args.jobs, len(jobs)):
        print(f"--jobs {args.jobs}: using {workers} worker process(es) ({cpu_count()} CPUs)", file=sys.stderr)
    threads = args.threads
    if client is None and threads is not None and threads > threads_per_process(None, workers):
        threads = threads_per_process(None, workers)
        print(f"--threads {args.threads}: using {threads} thread(s) in each of {workers} process(es) "
              f"({cpu_count()} CPUs)", file=sys.stderr)
    work = StylizeWork(styles, layer=args.layer, pass_map=pass_map, normal_space=args.normal_space,
                       bit_depth=args.bit_depth, max_pixels=args.max_pixels)
    progress = Progress(len(jobs))

    def on_result(result: FrameResult) -> None:
        tally.add(result)
        progress.report(result)

    started = time.perf_counter()
    try:
        with _sigterm_as_interrupt():
            run_jobs(jobs, work, workers=workers, scheduler=client, retries=args.retries, kernel_threads=threads,
                     worker_timeout=args.worker_timeout, on_result=on_result, on_message=progress.write)
    except KeyboardInterrupt:
        tally.interrupted = True
    finally:
        progress.close()
        if client is not None:
            with contextlib.suppress(Exception):
                client.close()
    for line in tally.summary(time.perf_counter() - started if len(jobs) > 1 else None):
        print(line, file=sys.stderr)
    return tally.exit_code()


def parse_pass_map(items: list[str]) -> dict[str, str] | None:
    """``["depth=Z", "normal=N"]`` -> ``{"depth": "Z", "normal": "N"}``; ParameterError if malformed."""
    if not items:
        return None
    mapping = {}
    for item in items:
        role, sep, name = item.partition("=")
        if not sep or not role.strip() or not name:
            raise ParameterError(f"--pass {item!r}: write ROLE=CHANNEL, e.g. --pass depth=Z")
        mapping[role.strip()] = name
    return mapping


def cmd_info(args: argparse.Namespace) -> int:
    """Describe each file; an unreadable one is reported and the next one is described."""
    status = OK
    pass_map = parse_pass_map(args.pass_)
    for path in args.files:
        try:
            if not _describe(path, args, pass_map):
                status = FAILED
        except ToonError as error:
            print(str(error) if path in str(error) else f"{path}: {error}")
            status = FAILED
        except OSError as error:
            print(f"{path}: cannot read it: {error.strerror or error}")
            status = FAILED
    return status


def _describe(path: str, args: argparse.Namespace, pass_map) -> bool:
    from ..io.exr import blender_layers, describe_roles, read_exr, read_passes
    from ..styles.intensity import resolve_shading

    contents = read_exr(path, header_only=True, max_pixels=None)
    width, height = contents.size
    layers = list(blender_layers(contents.channels))
    roles = describe_roles(contents, layer=args.layer, pass_map=pass_map)
    print(f"{path}: {width}x{height}")
    if layers:
        print(f"  view layers: {', '.join(repr(layer) for layer in layers)}")
    print("  passes:")
    for role in ROLES_SHOWN:
        print(f"    {role:13s}{', '.join(roles[role]) if role in roles else '(missing)'}")
    matrix = contents.header.get("worldToCamera")
    if matrix is None:
        camera = "no"
    elif getattr(matrix, "shape", None) == (4, 4):
        camera = "yes (worldToCamera)"
    else:
        camera = f"no (its worldToCamera is a {type(matrix).__name__}, not a 4x4 matrix)"
    print(f"  camera known: {camera}")
    try:
        passes = read_passes(path, layer=args.layer, pass_map=pass_map, normal_space=args.normal_space,
                             max_pixels=args.max_pixels)
        shading = resolve_shading(passes, "auto")
        print(f"  styles: {', '.join(PRESETS)} (auto shading: {shading})")
    except ToonError as error:
        print("  styles: none until this is fixed:\n    " + str(error).replace("\n", "\n    "))
        return False
    return True


def cmd_presets(args: argparse.Namespace) -> int:
    for name, params in PRESETS.items():
        print(f"{name} ({type(params).__name__})")
        for spec in parameter_specs(type(params)):
            value = getattr(params, spec.name)
            print(f"  {spec.name:22s}{value!s:10s}{spec.help}")
        print()
    return OK


# ----------------------------------------------------------------------------


def _count(text: str) -> int:
    """``4G``, ``500M``, ``2e9``, ``1000000`` -> a positive integer."""
    match = re.fullmatch(r"\s*([0-9.eE+]+)\s*([kKmMgGtT]?)\s*", text)
    try:
        value = float(match[1]) * {"": 1, "k": 1e3, "m": 1e6, "g": 1e9, "t": 1e12}[match[2].lower()]
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"a number like 4G or 2000000000 expected, got {text!r}") from None
    if not 1 <= value < 1e18:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return int(value)


def add_read_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--layer", help="view layer to read (default: the first in the file)")
    parser.add_argument("--pass", dest="pass_", action="append", default=[], metavar="ROLE=NAME",
                        help="channel for a role in files from other renderers, e.g. --pass depth=Z "
                             "--pass normal=N (a prefix of .X/.Y/.Z or .R/.G/.B); roles: depth, normal, "
                             "albedo, light, alpha, object_index, emission, object_id, material_id "
                             "(object_id/material_id: an id channel, or a Cryptomatte type such as "
                             "crypto_object)")
    parser.add_argument("--normal-space", choices=("world", "camera"), default="world",
                        help="space of the normal pass (Blender: world)")
    parser.add_argument("--max-pixels", type=_count, default=DEFAULT_MAX_PIXELS, metavar="N",
                        help="largest decoded size accepted, in pixels x channels, checked from the header "
                             f"before anything is allocated (default {DEFAULT_MAX_PIXELS / 1e9:.2f}G, about "
                             f"{DEFAULT_MAX_PIXELS * 4 / 1e9:.1f} GB; e.g. 4G)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="toon-core",
        description="Toon, outline, sketch and pen-drawing images from multilayer EXR render passes.",
    )
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="{info,stylize,presets}")

    info = verbs.add_parser("info", help="show the passes an EXR holds and what it can make")
    info.add_argument("files", nargs="+", metavar="FILE.exr")
    add_read_options(info)
    info.set_defaults(run=cmd_info)

    stylize = verbs.add_parser(
        "stylize", help="write stylized images",
        description="Write one image per input frame and style. OUTPUT may hold #### (the frame) "
                    "and {style}; a folder writes <input name>_<style>.png into it (created if missing).",
    )
    stylize.add_argument("inputs", nargs="+", metavar="INPUT", help="EXR files, or a frame pattern like shot_####.exr with --frames")
    add_job_arguments(stylize, jobs=True,
                      frames_help="frames for a pattern input, e.g. 1-100, 1-100x2, 1,5,9",
                      output_help="output file pattern (.png or .exr) or folder")
    add_read_options(stylize)
    add_style_arguments(stylize)
    stylize.set_defaults(run=cmd_stylize)

    presets = verbs.add_parser("presets", help="list the presets and their parameters")
    presets.set_defaults(run=cmd_presets)
    return parser


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM (a farm manager cancelling the job) stops the run like Ctrl-C, and a Ctrl-C
    that Python would drop (raised inside a finaliser: 'Exception ignored') is raised again."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    def again(unraisable):  # a Ctrl-C that landed in a finaliser would be lost: raise it once more
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
            return
        hook(unraisable)

    previous, hook = signal.signal(signal.SIGTERM, interrupt), sys.unraisablehook
    sys.unraisablehook = again
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
        sys.unraisablehook = hook


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = negative_frames_joined(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except ParameterError as error:
        parser.exit(USAGE, f"toon-core: error: {error}\n")
    except ToonError as error:
        print(f"toon-core: {error}", file=sys.stderr)
        return FAILED
    except KeyboardInterrupt:
        print("toon-core: interrupted", file=sys.stderr)
        return INTERRUPTED
    except Exception as error:  # noqa: BLE001 - a bug: one line, the traceback on request
        if os.environ.get("TOON_CORE_DEBUG"):
            raise
        print(f"toon-core: unexpected error: {type(error).__name__}: {error} "
              "(set TOON_CORE_DEBUG=1 for the traceback, and please report it)", file=sys.stderr)
        return FAILED


if __name__ == "__main__":
    sys.exit(main())
