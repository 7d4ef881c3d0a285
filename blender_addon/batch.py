"""Headless batch renders: render each frame's passes once, write every requested style.

The use case behind ``scripts/batch_render.py`` (options: :mod:`.batch_options`)::

    from blender_addon import batch
    status = batch.main(["batch_render.py", "scene.blend", "--style", "toon,pen", "--frames", "1-24"])

The frame pipeline is :mod:`toon_core.batch`'s: :func:`~toon_core.batch.jobs.frame_jobs`
names and checks the outputs, :func:`~toon_core.batch.runner.run_jobs` runs
:class:`~toon_core.batch.work.StylizeWork` on each rendered frame, the
:class:`~toon_core.batch.jobs.Tally` gives the summary and the exit status.
What is here is the Blender side:

- the scene: the .blend loaded, ``--scene`` / ``--view-layer`` found, the render
  settings (engine, resolution) applied for the run and put back on every exit
  path (also after a usage error, and when :func:`main` runs inside a Blender
  session);
- the render loop: frame N's passes are rendered on this thread while a worker
  thread stylizes frame N-1 (Cycles and NumPy release the GIL);
- Ctrl-C: Cycles in the ``bpy`` module does not stop for it, so SIGINT (and
  SIGTERM) set a flag checked between frames: the frame being rendered
  finishes, nothing more is started, the frames in hand are written whole, and
  the exit status is 130.  A second Ctrl-C stops at once;
- Blender's own output (render progress, EGL warnings, "Not freed memory
  blocks") goes to /dev/null at the file-descriptor level unless ``--verbose``;
  our lines go to the real terminal;
- ``--scheduler``: each frame is a task on a Dask cluster; a worker runs this
  command for its one frame in a fresh Blender (``python -m blender_addon.batch``),
  so a crash in Blender fails that frame only.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterator, Sequence

from toon_core.batch.jobs import FAILED, INTERRUPTED, USAGE, FrameJob, FrameResult, Tally, frame_jobs, skip_existing
from toon_core.batch.progress import Progress
from toon_core.batch.runner import error_message, run_jobs
from toon_core.batch.work import StylizeWork
from toon_core.errors import ToonError
from toon_core.io.frames import output_path, parse_frames

from .batch_options import ENGINES, PROG, is_blender_form, parse_options

__all__ = ["UsageError", "command", "main", "run"]


class UsageError(Exception):
    """The command line or the scene cannot be used as asked (exit status 2)."""


def command(argv: Sequence[str] | None = None) -> None:
    """The script's entry point: :func:`main`, then exit with its status.

    Unlike :func:`main`, Blender's output stays hidden until the process has
    ended (Blender prints its memory report on exit), unless ``--verbose``.
    """
    sys.exit(main(argv, quiet_exit=True))


def main(argv: Sequence[str] | None = None, *, quiet_exit: bool = False) -> int:
    """Run the batch render command ``argv`` (``sys.argv`` by default; either form); the exit status.

    0 every frame written or skipped, 1 some frame failed, 2 usage error, 130
    interrupted.  Never raises for bad input: usage errors are one line on stderr.
    """
    argv = list(sys.argv if argv is None else argv)
    try:
        options = parse_options(argv)
    except SystemExit as stop:  # argparse: --help (0) or a usage error (2, message printed)
        return stop.code if isinstance(stop.code, int) else USAGE
    terminal = Terminal(quiet=not options.verbose)
    terminal.open()
    try:
        return run(options, blender_form=is_blender_form(argv), terminal=terminal)
    except (UsageError, ToonError) as error:
        terminal.error(f"{PROG}: error: {error}")
        return USAGE
    except Exception:  # noqa: BLE001 - a bug: show it, do not hide it with Blender's output
        terminal.error(traceback.format_exc().rstrip())
        return FAILED
    finally:
        terminal.close(keep_quiet=quiet_exit)


# ---------------------------------------------------------------------------
# The terminal: our lines on it, Blender's chatter off it


class Terminal:
    """Our output streams; with ``quiet``, file descriptors 1 and 2 point at /dev/null meanwhile.

    Blender prints from C (render progress, EGL warnings, memory reports), so
    only redirecting the descriptors keeps it off the terminal.  :attr:`out` and
    :attr:`err` write to the real stdout and stderr all the same.
    """

    def __init__(self, *, quiet: bool) -> None:
        self.quiet = quiet
        self.out = sys.stdout
        self.err = sys.stderr
        self._saved: tuple[int, int] | None = None
        self._lock = threading.Lock()

    def open(self) -> None:
        if not self.quiet:
            return
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        try:
            saved = (os.dup(1), os.dup(2))
        except OSError:  # no descriptors 1 and 2 (an embedding without them): nothing to hide
            return
        self._saved = saved
        self.out = os.fdopen(saved[0], "w", buffering=1, closefd=False, errors="replace")
        self.err = os.fdopen(saved[1], "w", buffering=1, closefd=False, errors="replace")
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        os.close(devnull)

    def line(self, text: str) -> None:
        with self._lock:
            print(text, file=self.out, flush=True)

    def error(self, text: str) -> None:
        with self._lock:
            print(text, file=self.err, flush=True)

    def close(self, *, keep_quiet: bool = False) -> None:
        """Put descriptors 1 and 2 back (unless ``keep_quiet``: the process is about to end)."""
        if self._saved is None:
            return
        for stream in (self.out, self.err, sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        if keep_quiet:
            return
        os.dup2(self._saved[0], 1)
        os.dup2(self._saved[1], 2)
        for fd in self._saved:
            os.close(fd)
        self._saved = None
        self.out, self.err = sys.stdout, sys.stderr


# ---------------------------------------------------------------------------
# Ctrl-C


class Interrupt:
    """SIGINT / SIGTERM set :attr:`requested` (checked between frames); a second one stops at once.

    Python runs signal handlers only between bytecodes, never during a render,
    so a watcher thread reads the signal's wake-up byte at once: it says that
    the batch stops after the frame being rendered, and on a second signal
    calls ``hard_stop`` and ends the process (status 130).  Inside the Blender
    program, whose own SIGINT handler cancels the render, that handler is left
    in place and the cancelled render (``render_cancel``) sets the flag.
    Handlers are installed only on the main thread and restored on exit.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, terminal: Terminal, *, hard_stop=None) -> None:
        self.requested = False
        self._terminal = terminal
        self._hard_stop = hard_stop or (lambda: None)
        self._previous: dict[int, object] = {}
        self._wakeup: tuple[socket.socket, socket.socket] | None = None
        self._previous_fd = -1
        self._watcher: threading.Thread | None = None

    def __enter__(self) -> "Interrupt":
        import bpy

        bpy.app.handlers.render_cancel.append(self._on_cancel)
        if threading.current_thread() is not threading.main_thread():
            return self
        for number in self.SIGNALS:
            if signal.getsignal(number) is None:  # a handler installed from C (the Blender program's)
                continue
            self._previous[number] = signal.signal(number, self._on_signal)
        if self._previous:
            reader, writer = socket.socketpair()
            writer.setblocking(False)
            self._wakeup = (reader, writer)
            self._previous_fd = signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)
            self._watcher = threading.Thread(target=self._watch, name="batch-interrupt", daemon=True)
            self._watcher.start()
        return self

    def __exit__(self, *exc) -> None:
        import bpy

        with contextlib.suppress(ValueError):
            bpy.app.handlers.render_cancel.remove(self._on_cancel)
        if self._wakeup is not None:
            signal.set_wakeup_fd(self._previous_fd)
            reader, writer = self._wakeup
            writer.close()  # the watcher reads end-of-file and returns
            if self._watcher is not None:
                self._watcher.join(5)
            reader.close()
            self._wakeup = None
        for number, previous in self._previous.items():
            signal.signal(number, previous)
        self._previous = {}

    def _on_signal(self, signum, frame) -> None:
        self.requested = True

    def _on_cancel(self, *args) -> None:
        self.requested = True

    def _watch(self) -> None:
        reader = self._wakeup[0]
        count = 0
        while True:
            try:
                data = reader.recv(1)
            except OSError:
                return
            if not data:
                return
            count += 1
            self.requested = True
            if count == 1:
                self._terminal.line(
                    "interrupted: stopping after the frame being rendered (press Ctrl-C again to stop now)"
                )
            else:
                self._terminal.line("interrupted again: stopping now (rerun with --skip-existing to finish)")
                with contextlib.suppress(Exception):
                    self._hard_stop()
                os._exit(INTERRUPTED)


# ---------------------------------------------------------------------------
# The scene


def _import_bpy():
    try:
        import bpy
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
    return bpy


def load_scene(options, *, blender_form: bool):
    """(scene, view layer or None) as the options ask; opens ``options.blend`` unless it is loaded."""
    import bpy

    loaded = bpy.data.filepath
    if options.blend is None and not loaded:
        raise UsageError("no .blend file: pass one to Blender before --python")
    if options.blend is not None and not (blender_form and loaded):
        if not Path(options.blend).is_file():
            raise UsageError(f"{options.blend}: no such .blend file")
        if not loaded or Path(loaded).resolve() != Path(options.blend):
            try:
                bpy.ops.wm.open_mainfile(filepath=options.blend, load_ui=False)
            except RuntimeError as error:
                raise UsageError(f"cannot open {options.blend}: {error_message(error)}") from None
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


@contextlib.contextmanager
def render_settings(scene, options) -> Iterator[None]:
    """``--engine``, ``--resolution`` / ``--percent`` applied to ``scene``; put back on exit, whatever happens."""
    render = scene.render
    saved = {name: getattr(render, name) for name in ("engine", "resolution_x", "resolution_y",
                                                      "resolution_percentage")}
    frame = scene.frame_current
    try:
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
        yield
    finally:
        for name, value in saved.items():
            if getattr(render, name) != value:
                setattr(render, name, value)
        if scene.frame_current != frame:
            scene.frame_set(frame)


def output_size(scene) -> tuple[int, int]:
    """(width, height) in pixels that the scene renders at (resolution x percentage)."""
    render = scene.render
    scale = render.resolution_percentage / 100.0
    return max(1, int(render.resolution_x * scale)), max(1, int(render.resolution_y * scale))


def is_animated(scene) -> bool:
    """True if anything the scene renders has keyframes, NLA strips or drivers."""
    def animated(block) -> bool:
        data = getattr(block, "animation_data", None) if block is not None else None
        return bool(data and (data.action or len(data.drivers) or len(data.nla_tracks)))

    blocks = [scene, scene.world, getattr(scene.world, "node_tree", None)]
    for obj in scene.objects:
        blocks += [obj, obj.data, getattr(obj.data, "shape_keys", None)]
        for slot in obj.material_slots:
            blocks += [slot.material, getattr(slot.material, "node_tree", None)]
    return any(animated(block) for block in blocks)


def frames_to_render(scene, options) -> tuple[list[int], str | None]:
    """The frames, and a note to print when the choice needs saying (a scene without animation)."""
    animated = is_animated(scene)
    first, last = scene.frame_start, scene.frame_end
    if options.frames is not None:
        frames = parse_frames(options.frames)
        outside = [f for f in frames if not first <= f <= last]
        if animated and outside:
            shown = ", ".join(map(str, outside[:5])) + (", ..." if len(outside) > 5 else "")
            raise UsageError(
                f"--frames {options.frames}: frame(s) {shown} outside the scene {scene.name!r}, "
                f"whose range is {first}-{last}"
            )
        return frames, None
    if not animated:
        current = scene.frame_current
        return [current], (f"scene {scene.name!r} has no animation: rendering its current frame, "
                           f"{current}, once (--frames to render others)")
    return list(range(first, last + 1, max(1, scene.frame_step))), None


def absolute(pattern: str, blend: str) -> str:
    """``//`` at the start means the .blend file's folder; ``~`` the home folder."""
    if pattern.startswith("//"):
        base = Path(blend).parent if blend else Path.cwd()
        return str(base / pattern[2:])
    return str(Path(pattern).expanduser().absolute())


def check_writable(folder: Path, what: str) -> None:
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
        raise UsageError(f"cannot write {what} to {folder}: {error.strerror or error}") from None


def passes_read_whole(path: Path, width: int, height: int) -> bool:
    """True if ``path`` is a passes EXR that reads whole (every pixel) at ``width`` x ``height``."""
    if not path.is_file():
        return False
    try:
        from toon_core import read_passes

        return tuple(read_passes(path).depth.shape) == (height, width)
    except Exception:  # noqa: BLE001 - damaged, truncated, another renderer's: render it again
        return False


# ---------------------------------------------------------------------------
# The run


def run(options, *, blender_form: bool, terminal: Terminal) -> int:
    """Render every frame the options ask for; returns the exit status."""
    bpy = _import_bpy()
    from . import render_passes

    scene, view_layer = load_scene(options, blender_form=blender_form)
    blend = bpy.data.filepath
    with render_settings(scene, options):
        try:
            render_passes.check_scene(scene)
        except ToonError as error:
            raise UsageError(f"scene {scene.name!r}: {error}") from None
        frames, note = frames_to_render(scene, options)
        styles = list(options.style_params)
        pattern = absolute(options.output, blend)
        for folder in sorted({Path(output_path(pattern, f, s)).parent for f in {frames[0], frames[-1]} for s in styles}):
            check_writable(folder, "images")
        keep = None
        if options.keep_passes is not None:
            keep = Path(absolute(options.keep_passes, blend))
            check_writable(keep, "passes")
        work_dir = Path(tempfile.mkdtemp(prefix="batch_render_"))
        try:
            # Kept passes are named after the .blend alone, as the README promises: <blend>_####.exr.
            source = keep / f"{Path(blend).stem}_####.exr" if keep is not None else work_dir / f"{Path(blend).stem}_####.exr"
            jobs = frame_jobs(frames, pattern, styles, source)
            width, height = output_size(scene)
            terminal.line(
                f"batch_render: {Path(blend).name} scene {scene.name!r}, {len(frames)} frame(s), "
                f"{width}x{height}, {scene.render.engine}, {options.samples} samples"
                f"{' denoised' if options.denoise else ''}"
                f"{', light denoised' if RenderSettings.from_options(options).denoise_light else ''}"
                f"{f', supersampled {options.supersample}x' if options.supersample > 1 else ''}"
                f", styles {', '.join(styles)}"
                + (f", on {options.scheduler}" if options.scheduler else "")
            )
            if note:
                terminal.line(f"batch_render: {note}")
            tally = Tally(total=len(jobs))
            progress = Progress(len(jobs), stream=terminal.out, bar=False)

            def report(result: FrameResult) -> None:
                tally.add(result)
                with terminal._lock:
                    progress.report(result)

            todo = jobs
            if options.skip_existing:
                todo, done = skip_existing(jobs)
                for job in done:
                    report(FrameResult(job, skipped=True))
            started = time.perf_counter()
            stylize = StylizeWork(dict(options.style_params), bit_depth=options.bit_depth,
                                  supersample=options.supersample)
            if options.scheduler is not None and options.farm_task is None:
                tally.interrupted = _run_on_farm(todo, options, blend, report, terminal)
            else:
                frame_settings = RenderSettings.from_options(options, view_layer)
                folders = {path.parent for job in todo for path in job.outputs.values()} | {Path(source).parent}
                with Interrupt(terminal, hard_stop=lambda: _remove_own_partials(folders, work_dir)) as interrupt:
                    timings: dict[int, dict[str, float]] = {}
                    rendered = _render_each(todo, scene, frame_settings, timings, interrupt,
                                            reuse=keep is not None and options.skip_existing,
                                            size=(width * options.supersample, height * options.supersample))
                    work = _RenderedFrameWork(stylize, timings, delete_passes=keep is None)
                    run_jobs(rendered, work, workers=1 if options.serial else 2, threads=True,
                             kernel_threads=options.threads, on_result=report)
                    tally.interrupted = interrupt.requested
            elapsed = time.perf_counter() - started
        finally:
            shutil.rmtree(work_dir, ignore_errors=True)
        if options.farm_task is not None:
            _write_farm_result(Path(options.farm_task), tally)
        for line in tally.summary(elapsed):
            terminal.line(f"batch_render: {line}")
        written = tally.written
        if written:
            render = sum(r.timings.get("render", 0.0) for r in written) / len(written)
            stylized = sum(r.timings.get("stylize", 0.0) for r in written) / len(written)
            how = "on the cluster" if options.scheduler else "serial" if options.serial else "overlapped"
            terminal.line(f"batch_render: {elapsed / len(written):.2f} s/frame (render {render:.2f} s, stylize "
                          f"{stylized:.2f} s, {how})")
        return tally.exit_code()


def _remove_own_partials(folders, work_dir: Path) -> None:
    """Before ending at once (a second Ctrl-C): this process's temporary files, and the work folder."""
    from toon_core.io.atomic import is_partial

    mark = f".{os.getpid()}."
    for folder in folders:
        with contextlib.suppress(OSError):
            for path in Path(folder).iterdir():
                if is_partial(path) and mark in path.name:
                    with contextlib.suppress(OSError):
                        path.unlink()
    shutil.rmtree(work_dir, ignore_errors=True)


def styles_use_scene_light(params) -> bool:
    """True if any of the styles' parameters shades with the scene's light passes (shading
    ``auto`` or ``scene``); headlight and flat shading never read them, so denoising them is waste."""
    return any(getattr(p, "shading", "auto") in ("auto", "scene") for p in params)


@dataclass(frozen=True)
class RenderSettings:
    """What :func:`render_passes.render_frame_passes` is asked for each frame."""

    samples: int
    denoise: bool = False
    denoise_light: bool = True
    supersample: int = 1
    view_layer: str | None = None

    @classmethod
    def from_options(cls, options, view_layer=None) -> "RenderSettings":
        """The options' settings; the light is denoised only if some style shades with it."""
        denoise_light = options.denoise_light and styles_use_scene_light(options.style_params.values())
        return cls(samples=options.samples, denoise=options.denoise, denoise_light=denoise_light,
                   supersample=options.supersample,
                   view_layer=view_layer.name if view_layer is not None else options.view_layer)

    def keywords(self) -> dict:
        """Keyword arguments for ``render_frame_passes``."""
        return {"samples": self.samples, "view_layer": self.view_layer, "denoise": self.denoise,
                "denoise_light": self.denoise_light, "supersample": self.supersample}


def _render_each(jobs, scene, settings: RenderSettings, timings, interrupt: Interrupt, *,
                 reuse: bool, size: tuple[int, int]) -> Iterator[FrameJob | FrameResult]:
    """Render each job's passes to ``job.source`` when asked for the next job (so the
    runner stylizes the one before meanwhile); a failed render becomes a failed result."""
    from . import render_passes

    keywords = settings.keywords()
    for job in jobs:
        if interrupt.requested:
            return
        started = time.perf_counter()
        if reuse and passes_read_whole(job.source, *size):
            timings[job.frame] = {"kept passes": time.perf_counter() - started}
            yield job
            continue
        try:
            written = render_passes.render_frame_passes(scene, job.source, frame=job.frame, **keywords)
        except Exception as error:  # noqa: BLE001 - report the frame, go on with the next
            if interrupt.requested:  # the render was cancelled by Ctrl-C
                return
            yield FrameResult(job, error=f"rendering failed: {error_message(error)}",
                              seconds=time.perf_counter() - started)
            continue
        if interrupt.requested:  # Ctrl-C came during this render: stop before stylizing it
            return
        timings[job.frame] = _render_timings(written, time.perf_counter() - started)
        yield job


def _render_timings(written, seconds: float) -> dict[str, float]:
    """``{"render": s, "denoise": s}``: the light denoising's share (``render_frame_passes``
    reports it as ``denoise_seconds``) shown on its own, when there was any."""
    denoise = float(getattr(written, "denoise_seconds", 0.0) or 0.0)
    if denoise <= 0.0:
        return {"render": seconds}
    return {"render": max(0.0, seconds - denoise), "denoise": denoise}


@dataclass(frozen=True)
class _RenderedFrameWork:
    """StylizeWork on a freshly rendered frame: the render's timings joined to the result's,
    the temporary passes removed afterwards."""

    stylize: StylizeWork
    timings: dict = field(hash=False)
    delete_passes: bool = True

    def __call__(self, job: FrameJob) -> FrameResult:
        before = self.timings.pop(job.frame, {})
        try:
            result = self.stylize(job)
        finally:
            if self.delete_passes:
                with contextlib.suppress(OSError):
                    job.source.unlink()
        return replace(result, timings={**before, **result.timings})


# ---------------------------------------------------------------------------
# A render farm on Dask


def _run_on_farm(jobs: list[FrameJob], options, blend: str, report, terminal: Terminal) -> bool:
    """Each job a task on the cluster at ``options.scheduler``; True if interrupted."""
    work = FarmFrameWork(
        blend=blend, args=tuple(options.script_args), cwd=str(Path.cwd()), verbose=options.verbose,
    )
    previous = signal.getsignal(signal.SIGINT)
    main_thread = threading.current_thread() is threading.main_thread()
    if main_thread:  # bpy ignores SIGINT; here Ctrl-C should cancel the cluster's tasks
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        run_jobs(jobs, work, scheduler=options.scheduler, retries=options.retries, kernel_threads=options.threads,
                 worker_timeout=options.worker_timeout, on_result=report, on_message=terminal.error)
    except KeyboardInterrupt:
        return True
    finally:
        if main_thread and previous is not None:
            signal.signal(signal.SIGINT, previous)
    return False


@dataclass(frozen=True)
class FarmFrameWork:
    """On a Dask worker: render and stylize one frame in a fresh Blender process.

    Runs ``python -m blender_addon.batch BLEND ARGS --frames N`` (the client's own
    arguments, in the client's working folder when the worker sees it) and reads
    back the frame's result.  A fresh process per frame keeps Blender on a main
    thread (it crashes opening files elsewhere) and a Blender crash from taking
    the worker down: it fails that frame only.
    """

    blend: str
    args: tuple[str, ...]
    cwd: str
    verbose: bool = False

    def __call__(self, job: FrameJob) -> FrameResult:
        started = time.perf_counter()
        handle, result_path = tempfile.mkstemp(prefix="batch_render_task_", suffix=".json")
        os.close(handle)
        try:
            command = [sys.executable, "-m", "blender_addon.batch", self.blend, *self.args,
                       "--frames", str(job.frame), "--farm-task", result_path]
            cwd = self.cwd if Path(self.cwd).is_dir() else None
            output = None if self.verbose else subprocess.DEVNULL
            done = subprocess.run(command, cwd=cwd, stdout=output, stderr=None if self.verbose else subprocess.PIPE,
                                  text=True)
            text = Path(result_path).read_text() if Path(result_path).stat().st_size else ""
        finally:
            with contextlib.suppress(OSError):
                os.unlink(result_path)
        if text:
            answer = json.loads(text)
            return FrameResult(job, error=answer.get("error"), seconds=time.perf_counter() - started,
                               timings=answer.get("timings", {}), skipped=answer.get("skipped", False))
        last = (done.stderr or "").strip().splitlines()[-1:] if done.stderr else []
        why = last[0] if last else f"exit status {done.returncode}"
        return FrameResult(job, error=f"frame {job.frame} on {socket.gethostname()}: the render process failed: {why}",
                           seconds=time.perf_counter() - started)


def _write_farm_result(path: Path, tally: Tally) -> None:
    """A farm task's answer to :class:`FarmFrameWork`: its one frame's result as JSON."""
    results = tally.failed + tally.written + tally.skipped
    if not results:  # interrupted before the frame was done
        answer = {"error": "interrupted on the worker before the frame was written"}
    else:
        result = results[0]
        answer = {"error": result.error, "timings": result.timings, "skipped": result.skipped}
    path.write_text(json.dumps(answer))


if __name__ == "__main__":  # a farm task: python -m blender_addon.batch BLEND ARGS --frames N --farm-task JSON
    command()
