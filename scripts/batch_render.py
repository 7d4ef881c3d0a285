#!/usr/bin/env python3
"""Render a scene's passes once per frame and write every requested style.

Two ways to run it, with the same options:

    blender -b scene.blend --python-exit-code 1 --python scripts/batch_render.py -- \\
        --style toon,pen --frames 1-24 -o out/shot_####_{style}.png
    python scripts/batch_render.py scene.blend --style toon,pen --frames 1-24 \\
        -o out/shot_####_{style}.png          # through the bpy module

Each frame is rendered once (passes only, into a multilayer EXR) and that EXR
feeds every style.  Stylising frame N runs on a worker thread while Blender
renders frame N+1 (Cycles releases the GIL, NumPy too), so the styles cost
little on top of the render.

Exit status: 0 when every frame was written (or skipped), 1 when any frame
failed (the others still go on), 2 for a usage error (bad option, unknown
style, frames outside the scene, no camera, Workbench, unwritable folder).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import queue
import shutil
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from toon_core.batch import cli as style_cli  # noqa: E402
from toon_core.errors import ToonError  # noqa: E402
from toon_core.io.frames import output_path, parse_frames  # noqa: E402

DEFAULT_SAMPLES = 16
DEFAULT_OUTPUT = "//toon/####_{style}.png"
ENGINES = {"cycles": ("CYCLES",), "eevee": ("BLENDER_EEVEE", "BLENDER_EEVEE_NEXT")}

# Blender options that take a value: their value is not the .blend file.
_BLENDER_VALUE_OPTIONS = {
    "-P", "--python", "--python-text", "--python-expr", "--python-exit-code",
    "-o", "--render-output", "-F", "--render-format", "-x", "--use-extension",
    "-f", "--render-frame", "-s", "--frame-start", "-e", "--frame-end",
    "-j", "--frame-jump", "-E", "--engine", "-t", "--threads", "-S", "--scene",
    "--addons", "--app-template", "--log", "--log-level", "--log-file",
    "-p", "--window-geometry", "--debug-value", "--env-system-datafiles",
    "--env-system-scripts", "--env-system-extensions", "--env-system-python",
    "--gpu-backend", "--open-last",
}


class UsageError(Exception):
    """The command line or the scene cannot be used as asked (exit status 2)."""


# ---------------------------------------------------------------------------
# Command line


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="batch_render.py",
        usage=(
            "blender -b SCENE.blend --python-exit-code 1 --python scripts/batch_render.py -- [options]\n"
            "       python scripts/batch_render.py SCENE.blend [options]"
        ),
        description=(
            "Render a Blender scene's passes once per frame and write each requested style\n"
            "(toon, debug, sketch, pen) as an image; one render feeds every style.\n\n"
            "Passes converge long before a beauty render does, so frames render fast by\n"
            f"default: {DEFAULT_SAMPLES} samples and no denoising (--samples N, --denoise to change that).\n"
            "Frames need no shared state: split a range across machines (--frames 1-100 here,\n"
            "101-200 there) and rerun with --skip-existing; every image is written whole or not at all."
        ),
        epilog=(
            "Prints one line per frame (frame, render seconds, stylise seconds).  Exit status:\n"
            "0 every frame written or skipped; 1 some frame failed (the others still render);\n"
            "2 usage error (bad option, unknown style, frames outside the scene's range, no\n"
            "camera, Workbench, an output folder that cannot be written)."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("blend", nargs="?", help="the .blend file (python form only; Blender loads it itself)")
    batch = parser.add_argument_group("frames and files")
    batch.add_argument(
        "--frames", metavar="LIST",
        help="frames to render, e.g. 1-24, 1-100x2,150 (default: the scene's range)",
    )
    batch.add_argument(
        "-o", "--output", metavar="PATTERN", default=DEFAULT_OUTPUT,
        help="output images: the last run of # becomes the frame number, {style} the style "
        "name; .png or .exr; // at the start is the blend file's folder "
        f"(default: {DEFAULT_OUTPUT})",
    )
    batch.add_argument(
        "--keep-passes", metavar="DIR",
        help="also keep each frame's passes as DIR/<blend name>_####.exr (re-stylise later "
        "without rendering; with --skip-existing, kept passes of the same size are reused "
        "instead of rendering again)",
    )
    batch.add_argument(
        "--skip-existing", action="store_true",
        help="skip frames whose output images all exist (every image is written whole or "
        "not at all, so an existing one is complete)",
    )
    batch.add_argument("--bit-depth", type=int, choices=(8, 16), default=8, help="PNG bit depth (default: 8)")
    render = parser.add_argument_group("render")
    render.add_argument(
        "--samples", type=_positive_int, default=DEFAULT_SAMPLES, metavar="N",
        help=f"render samples per pixel (default: {DEFAULT_SAMPLES}: the passes converge fast; "
        "a beauty render needs far more)",
    )
    render.add_argument(
        "--denoise", action="store_true",
        help="turn Cycles denoising on (off by default: it costs seconds a frame on a CPU and "
        "changes only the Combined pass, not the light and geometry passes the styles read)",
    )
    size = render.add_mutually_exclusive_group()
    size.add_argument(
        "--resolution", type=_positive_int, nargs=2, metavar=("W", "H"),
        help="render size in pixels, at 100%% (default: the scene's size and percentage)",
    )
    size.add_argument(
        "--percent", type=_positive_int, metavar="P",
        help="render at P%% of the scene's resolution",
    )
    render.add_argument(
        "--engine", type=str.lower, choices=sorted(ENGINES),
        help="render engine (default: the scene's; Workbench has no light passes and is refused)",
    )
    render.add_argument("--scene", metavar="NAME", help="scene to render (default: the active one)")
    render.add_argument("--view-layer", metavar="NAME", help="view layer to render (default: the active one)")
    render.add_argument(
        "--serial", action="store_true",
        help="stylise each frame before rendering the next (default: overlap them)",
    )
    render.add_argument(
        "--verbose", action="store_true", help="show Blender's own render log",
    )
    style_cli.add_style_arguments(parser)
    return parser


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number of at least 1, got {value}")
    return value


def is_blender_form(argv: list[str]) -> bool:
    """True for Blender's ``blender ... --python script.py -- args`` command line."""
    head = argv[: argv.index("--")] if "--" in argv else argv
    return any(arg in ("-P", "--python") for arg in head[1:])


def split_blender_argv(argv: list[str]) -> tuple[str | None, str | None, list[str]]:
    """(blend file, -S scene, script args) from Blender's own command line."""
    if "--" in argv:
        cut = argv.index("--")
        head, tail = argv[1:cut], argv[cut + 1:]
    else:
        head, tail = argv[1:], []
    blend = scene = None
    i = 0
    while i < len(head):
        arg = head[i]
        if arg in _BLENDER_VALUE_OPTIONS:
            if arg in ("-S", "--scene") and i + 1 < len(head):
                scene = head[i + 1]
            i += 2
            continue
        if not arg.startswith("-"):
            blend = arg  # Blender loads the last file named
        i += 1
    return blend, scene, tail


def parse_options(argv: list[str]) -> argparse.Namespace:
    """Options from either command line form; exits with status 2 on a usage error.

    Both forms give identical namespaces for the same scene and script arguments.
    """
    parser = build_parser()
    if is_blender_form(argv):
        blend, scene, args = split_blender_argv(argv)
        options = parser.parse_args(args)
        if options.blend is not None:
            parser.error(
                f"unexpected argument {options.blend!r} after '--': give the .blend file "
                "to Blender, before --python"
            )
        options.blend = blend
        if options.scene is None:
            options.scene = scene
    else:
        options = parser.parse_args(argv[1:])
        if options.blend is None:
            parser.error("give the .blend file to render: python scripts/batch_render.py SCENE.blend ...")
    if options.blend is not None:
        options.blend = str(Path(options.blend).expanduser().resolve())
    try:
        options.style_params = style_cli.style_params_from_args(options)
    except ToonError as error:
        parser.error(str(error))
    if not options.style_params:
        parser.error("no style requested: use --style toon,debug,sketch,pen")
    if len(options.style_params) > 1 and "{style}" not in options.output:
        parser.error(
            f"several styles ({', '.join(options.style_params)}) would write the same file: "
            "put {style} in the --output pattern"
        )
    if Path(options.output.replace("{style}", "x")).suffix.lower() not in (".png", ".exr"):
        parser.error(f"--output {options.output!r}: the file name must end in .png or .exr")
    if options.frames is not None:
        try:
            parse_frames(options.frames)
        except ToonError as error:
            parser.error(str(error))
    return options


# ---------------------------------------------------------------------------
# Reporting


@contextlib.contextmanager
def silenced_stdout():
    """Point file descriptor 1 at /dev/null for the duration (Blender prints there from C)."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class Reporter:
    """Writes our lines to the original stdout, even while Blender's is silenced."""

    def __init__(self, *, quiet_blender: bool) -> None:
        sys.stdout.flush()
        self._lock = threading.Lock()
        self._stream = sys.stdout
        try:
            if quiet_blender:
                self._stream = os.fdopen(os.dup(sys.stdout.fileno()), "w", buffering=1)
        except (OSError, ValueError):  # io.UnsupportedOperation included: stdout is not a file
            quiet_blender = False
        self._quiet = quiet_blender

    def line(self, text: str) -> None:
        with self._lock:
            print(text, file=self._stream, flush=True)

    def blender_silenced(self):
        """Blender's render log (printed on file descriptor 1) goes to /dev/null meanwhile."""
        return silenced_stdout() if self._quiet else contextlib.nullcontext()

    def close(self) -> None:
        if self._stream is not sys.stdout:
            self._stream.close()


# ---------------------------------------------------------------------------
# Stylising (on a worker thread)


@dataclass
class FrameJob:
    frame: int
    outputs: dict[str, Path]
    passes: Path | None = None  # the frame's EXR, None when rendering failed
    keep: Path | None = None  # where the EXR goes afterwards (None: delete it)
    render_seconds: float = 0.0
    error: str | None = None  # rendering failed with this message
    reused: bool = False  # passes came from --keep-passes, not from a render
    label: str = ""  # the images, for the report line


@dataclass
class Tally:
    written: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    failed: list[int] = field(default_factory=list)
    render_seconds: float = 0.0
    stylise_seconds: float = 0.0


class Stylist:
    """Turns each rendered frame into every style, in order, off the main thread."""

    def __init__(self, style_params, *, bit_depth: int, reporter: Reporter, tally: Tally, overlap: bool):
        self._params = dict(style_params)
        self._bit_depth = bit_depth
        self._report = reporter
        self._tally = tally
        self._overlap = overlap
        self._jobs: queue.Queue = queue.Queue(maxsize=1)
        self._thread = None
        if overlap:
            self._thread = threading.Thread(target=self._run, name="stylise", daemon=True)
            self._thread.start()

    def submit(self, job: FrameJob) -> None:
        if self._overlap:
            self._jobs.put(job)  # waits while a frame is already queued
        else:
            self._handle(job)

    def close(self) -> None:
        if self._thread is not None:
            self._jobs.put(None)
            self._thread.join()

    def _run(self) -> None:
        while (job := self._jobs.get()) is not None:
            self._handle(job)

    def _handle(self, job: FrameJob) -> None:
        where = _frame_label(job)
        if job.error is not None:
            self._tally.failed.append(job.frame)
            self._report.line(f"frame {job.frame:>5}  FAILED rendering: {job.error}")
            return
        started = time.perf_counter()
        try:
            import toon_core

            passes = toon_core.read_passes(job.passes)
            images = toon_core.stylize_many(passes, self._params)
            written = []
            try:
                for style, path in job.outputs.items():
                    written.append(toon_core.write_image(path, images[style], bit_depth=self._bit_depth))
            except BaseException:
                # A frame's images exist all together or not at all: --skip-existing redoes it.
                for path in written:
                    with contextlib.suppress(OSError):
                        path.unlink()
                raise
        except Exception as error:  # noqa: BLE001 - a failed frame must not stop the others
            self._tally.failed.append(job.frame)
            self._report.line(f"frame {job.frame:>5}  FAILED stylising: {_message(error)}")
            return
        finally:
            self._dispose(job)
        seconds = time.perf_counter() - started
        self._tally.written.append(job.frame)
        self._tally.stylise_seconds += seconds
        render = "passes reused" if job.reused else f"render {job.render_seconds:6.2f} s"
        self._report.line(f"frame {job.frame:>5}  {render}  stylise {seconds:5.2f} s  -> {where}")

    @staticmethod
    def _dispose(job: FrameJob) -> None:
        if job.passes is None or job.reused:
            return
        if job.keep is None:
            with contextlib.suppress(OSError):
                job.passes.unlink()


def _frame_label(job: FrameJob) -> str:
    return job.label or ", ".join(str(p) for p in job.outputs.values())


def _label(pattern: str, frame: int, styles: list[str]) -> str:
    """``out/shot_0007_{toon,pen}.png``: the frame's images in one short string."""
    if len(styles) > 1 and pattern.count("{style}") == 1:
        return output_path(pattern, frame, "{" + ",".join(styles) + "}")
    return ", ".join(output_path(pattern, frame, style) for style in styles)


def _message(error: BaseException) -> str:
    text = str(error).strip() or type(error).__name__
    if not isinstance(error, (ToonError, OSError)):
        text = f"{type(error).__name__}: {text}"
    return text.replace("\n", " ")


# ---------------------------------------------------------------------------
# Blender side


def _load_scene(options: argparse.Namespace, blender_form: bool):
    import bpy

    loaded = bpy.data.filepath
    if options.blend is None and not loaded:
        raise UsageError("no .blend file: pass one to Blender before --python")
    if options.blend is not None and not (blender_form and loaded):
        if not Path(options.blend).is_file():
            raise UsageError(f"{options.blend}: no such .blend file")
        if not loaded or Path(loaded).resolve() != Path(options.blend):
            try:
                with silenced_stdout() if not options.verbose else contextlib.nullcontext():
                    bpy.ops.wm.open_mainfile(filepath=options.blend)
            except RuntimeError as error:
                raise UsageError(f"cannot open {options.blend}: {_message(error)}") from None
    if options.scene is not None:
        scene = bpy.data.scenes.get(options.scene)
        if scene is None:
            names = ", ".join(s.name for s in bpy.data.scenes)
            raise UsageError(f"no scene {options.scene!r} in {bpy.data.filepath}; scenes: {names}")
    else:
        scene = bpy.context.scene
    view_layer = None
    if options.view_layer is not None:
        view_layer = scene.view_layers.get(options.view_layer)
        if view_layer is None:
            names = ", ".join(v.name for v in scene.view_layers)
            raise UsageError(f"no view layer {options.view_layer!r} in scene {scene.name!r}; view layers: {names}")
    return scene, view_layer


def _apply_render_settings(scene, options: argparse.Namespace) -> None:
    render = scene.render
    if options.engine is not None:
        for identifier in ENGINES[options.engine]:
            try:
                render.engine = identifier
                break
            except TypeError:
                continue
        else:
            raise UsageError(f"this Blender has no {options.engine} engine")
    if options.resolution is not None:
        render.resolution_x, render.resolution_y = options.resolution
        render.resolution_percentage = 100
    elif options.percent is not None:
        render.resolution_percentage = options.percent


def _frames(scene, options: argparse.Namespace) -> list[int]:
    first, last = scene.frame_start, scene.frame_end
    if options.frames is None:
        return list(range(first, last + 1, max(1, scene.frame_step)))
    frames = parse_frames(options.frames)
    outside = [f for f in frames if not first <= f <= last]
    if outside:
        shown = ", ".join(map(str, outside[:5])) + (", ..." if len(outside) > 5 else "")
        raise UsageError(
            f"--frames {options.frames}: frame(s) {shown} outside the scene {scene.name!r}, "
            f"whose range is {first}-{last}"
        )
    return frames


def _absolute(pattern: str, blend: str) -> str:
    if pattern.startswith("//"):
        base = Path(blend).parent if blend else Path.cwd()
        return str(base / pattern[2:])
    return str(Path(pattern).expanduser())


def _check_writable(folder: Path, what: str) -> None:
    """Create ``folder`` if needed and prove a file can be written there, or raise UsageError."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"cannot write {what} to {folder}: {existing} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".batch_render_check."):
            pass
    except OSError as error:
        reason = error.strerror or str(error)
        raise UsageError(f"cannot write {what} to {folder}: {reason}") from None


def _outputs(pattern: str, frame: int, styles) -> dict[str, Path]:
    return {style: Path(output_path(pattern, frame, style)) for style in styles}


def run(options: argparse.Namespace, *, blender_form: bool) -> int:
    """Render every frame; returns the exit status."""
    try:
        import bpy  # noqa: F401
    except ImportError:
        raise UsageError(
            f"this Python ({sys.executable}) has no bpy module: run the script with the Python that has "
            "the bpy wheel (e.g. .venv/bin/python, see 'make demo') or through Blender: "
            "blender -b SCENE.blend --python-exit-code 1 --python scripts/batch_render.py -- [options]"
        ) from None
    try:
        import OpenEXR  # noqa: F401  (toon_core reads and writes the passes with it)
    except ImportError:
        raise UsageError(
            f"the OpenEXR module is missing from this Python ({sys.executable}): install the Toon "
            "extension in this Blender (it bundles OpenEXR) or run '<python> -m pip install OpenEXR'"
        ) from None
    from blender_addon import render_passes

    scene, view_layer = _load_scene(options, blender_form)
    _apply_render_settings(scene, options)
    try:
        render_passes.check_scene(scene)
    except ToonError as error:
        raise UsageError(f"scene {scene.name!r}: {_message(error)}") from None
    frames = _frames(scene, options)

    import bpy

    blend = bpy.data.filepath
    pattern = _absolute(options.output, blend)
    styles = list(options.style_params)
    for folder in sorted({p.parent for f in frames[:1] + frames[-1:] for p in _outputs(pattern, f, styles).values()}):
        _check_writable(folder, "images")
    keep = None
    passes_stem = Path(blend).stem + ("" if scene.name == Path(blend).stem else f"_{scene.name}")
    if options.keep_passes is not None:
        keep = Path(_absolute(options.keep_passes, blend))
        _check_writable(keep, "passes")

    width = scene.render.resolution_x * scene.render.resolution_percentage // 100
    height = scene.render.resolution_y * scene.render.resolution_percentage // 100
    reporter = Reporter(quiet_blender=not options.verbose)
    reporter.line(
        f"batch_render: {Path(blend).name} scene {scene.name!r}, {len(frames)} frame(s), "
        f"{width}x{height}, {scene.render.engine}, {options.samples} samples"
        f"{' denoised' if options.denoise else ''}, styles {', '.join(styles)}"
    )
    tally = Tally()
    stylist = Stylist(
        options.style_params, bit_depth=options.bit_depth, reporter=reporter, tally=tally,
        overlap=not options.serial,
    )
    work = Path(tempfile.mkdtemp(prefix="batch_render_"))
    started = time.perf_counter()
    try:
        for frame in frames:
            outputs = _outputs(pattern, frame, styles)
            label = _label(pattern, frame, styles)
            for path in outputs.values():
                path.parent.mkdir(parents=True, exist_ok=True)
            kept = keep / f"{passes_stem}_{frame:04d}.exr" if keep is not None else None
            if options.skip_existing:
                if all(p.is_file() for p in outputs.values()):
                    tally.skipped.append(frame)
                    reporter.line(f"frame {frame:>5}  skipped: its {len(outputs)} image(s) exist")
                    continue
                if kept is not None and _passes_fit(kept, width, height):
                    stylist.submit(FrameJob(frame, outputs, passes=kept, keep=kept, reused=True, label=label))
                    continue
            job = _render(render_passes, scene, view_layer, frame, outputs, kept, work, options, reporter, tally)
            job.label = label
            stylist.submit(job)
    except KeyboardInterrupt:
        reporter.line("batch_render: interrupted")
        raise
    finally:
        stylist.close()
        shutil.rmtree(work, ignore_errors=True)
    elapsed = time.perf_counter() - started
    done = len(tally.written)
    summary = (
        f"batch_render: {done} frame(s) written, {len(tally.skipped)} skipped, "
        f"{len(tally.failed)} failed in {elapsed:.1f} s"
    )
    if done:
        summary += (
            f" ({elapsed / done:.2f} s/frame; render {tally.render_seconds / done:.2f} s, "
            f"stylise {tally.stylise_seconds / done:.2f} s, overlapped)"
            if not options.serial else f" ({elapsed / done:.2f} s/frame)"
        )
    if tally.failed:
        summary += f"; failed frames: {','.join(map(str, sorted(tally.failed)))}"
    reporter.line(summary)
    reporter.close()
    return 1 if tally.failed else 0


def _passes_fit(path: Path, width: int, height: int) -> bool:
    """True if ``path`` is a complete passes EXR of this render's size (so it can be reused)."""
    if not path.is_file():
        return False
    try:
        from toon_core.io.exr import read_exr

        return tuple(read_exr(path, header_only=True).size) == (width, height)
    except Exception:  # noqa: BLE001 - unreadable: render the frame again
        return False


def _render(render_passes, scene, view_layer, frame, outputs, kept, work, options, reporter, tally) -> FrameJob:
    """Render one frame's passes; a failure becomes a job that reports it."""
    job = FrameJob(frame, outputs, keep=kept)
    started = time.perf_counter()
    try:
        with reporter.blender_silenced():
            if kept is not None:
                from toon_core.io.atomic import atomic_path

                with atomic_path(kept) as temporary:
                    _render_to(render_passes, scene, view_layer, frame, temporary, options)
                job.passes = kept
            else:
                job.passes = _render_to(render_passes, scene, view_layer, frame, work / f"passes_{frame:04d}.exr", options)
    except Exception as error:  # noqa: BLE001 - report the frame, go on with the next
        job.error = _message(error)
        job.passes = None
    job.render_seconds = time.perf_counter() - started
    tally.render_seconds += job.render_seconds
    return job


def _render_to(render_passes, scene, view_layer, frame, path: Path, options) -> Path:
    return Path(render_passes.render_frame_passes(
        scene, path, frame=frame, samples=options.samples, view_layer=view_layer, denoise=options.denoise
    ))


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    blender_form = is_blender_form(argv)
    options = parse_options(argv)
    try:
        return run(options, blender_form=blender_form)
    except UsageError as error:
        print(f"batch_render.py: error: {error}", file=sys.stderr, flush=True)
        return 2


if __name__ == "__main__":
    sys.exit(main())
