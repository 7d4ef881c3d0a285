"""Frame jobs: what to read and write for each frame, planned and checked before any work.

One :class:`FrameJob` per input frame (its source EXR and one output path per
style); :func:`plan_jobs` expands the command line's inputs and output pattern
into jobs and refuses, up front, outputs that would overwrite each other or an
input; :func:`skip_existing` drops jobs whose outputs all exist; a
:class:`Tally` counts what happened and writes the summary; the exit codes are
the constants below.  Everything here is pure (no bpy, no pixels): the
``toon-core`` command and the Blender batch renders share it.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

from ..errors import ParameterError
from ..io.atomic import name_too_long
from ..io.frames import frame_path, has_frame_placeholder, output_path, parse_frames

OK = 0  # every frame written (or skipped)
FAILED = 1  # some frame failed; the others were still processed
USAGE = 2  # a usage error: nothing was done
INTERRUPTED = 130  # stopped by Ctrl-C (SIGINT) or SIGTERM; no partial image left

IMAGE_SUFFIXES = (".png", ".exr")


@dataclass(frozen=True)
class FrameJob:
    """One frame: read ``source``, write one image per style.

    ``frame`` is the frame number (from ``--frames`` or the input's file name),
    or None for an input without one.  ``source`` is the passes EXR (for a
    batch render: where the frame's passes are rendered to first).
    ``outputs`` maps style name -> output path, in the order the styles were
    asked for.  Jobs are small and picklable: they travel to pool workers and
    Dask workers.
    """

    frame: int | None
    source: Path
    outputs: dict[str, Path]

    @property
    def name(self) -> str:
        """``frame 7`` or the source's file name: how the reports name this job."""
        return f"frame {self.frame}" if self.frame is not None else self.source.name

    def label(self) -> str:
        """The outputs in one short string: ``out/shot_0007_{toon,pen}.png``."""
        paths = {style: str(path) for style, path in self.outputs.items()}
        if len(paths) > 1:
            first, path = next(iter(paths.items()))
            at = path.rfind(first)
            prefix, suffix = path[:at], path[at + len(first):]
            if at >= 0 and all(p == f"{prefix}{style}{suffix}" for style, p in paths.items()):
                return f"{prefix}{{{','.join(paths)}}}{suffix}"
        return ", ".join(paths.values())


@dataclass(frozen=True)
class FrameResult:
    """What one job did.  ``error`` is a one-line message naming the file and the cause
    (None when every output was written); ``seconds`` the time the work took;
    ``timings`` named parts of it for the per-frame line, e.g. ``{"render": 5.1,
    "stylize": 0.4}``; ``skipped`` True for a job not run because its outputs exist;
    ``warnings`` one-line messages about the frame's passes (:class:`toon_core.ToonWarning`),
    shown once per run however many frames repeat them.
    """

    job: FrameJob
    error: str | None = None
    seconds: float = 0.0
    timings: dict[str, float] = field(default_factory=dict)
    skipped: bool = False
    warnings: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.error is None


# ----------------------------------------------------------------------------
# Planning


def plan_jobs(
    inputs: Sequence[str | os.PathLike],
    output: str | os.PathLike,
    style_names: Sequence[str],
    frames: str | None = None,
    *,
    create_folders: bool = True,
) -> list[FrameJob]:
    """Expand inputs (EXR files, or a ``#`` pattern with ``frames``) into checked jobs.

    ``output`` is a file pattern (``.png``/``.exr``) that may hold ``{style}`` and a
    run of ``#`` in its FILE name (the frame; ``#`` in folder names are plain
    characters), or a folder (an existing one, or a path ending in ``/``) that
    receives ``<input name>_<style>.png``.  Several inputs need ``#`` or a
    folder; several styles need ``{style}`` or a folder.

    Raises ParameterError (exit 2), before anything is written, when: an output
    is an input; two outputs map to one file (the message names both inputs);
    a pattern input lacks ``frames`` or ``frames`` is bad.  With
    ``create_folders`` the outputs' missing folders are made (a path through a
    file is a ParameterError saying which part is a file).
    """
    inputs = [str(item) for item in inputs]
    output = str(output)
    style_names = list(style_names)
    if frames is not None and not any(has_frame_placeholder(item) for item in inputs):
        raise ParameterError(f"--frames needs a frame pattern input such as shot_####.exr, got {', '.join(inputs)}")
    sources: list[tuple[Path, int | None]] = []
    for item in inputs:
        if has_frame_placeholder(item) and not (frames is None and os.path.isfile(item)):  # an existing file is itself
            if frames is None:
                raise ParameterError(f"input {item!r} is a frame pattern: say which frames with --frames, e.g. --frames 1-24")
            sources.extend((Path(frame_path(item, f)), f) for f in parse_frames(frames))
        else:
            sources.append((Path(item), frame_number(item)))
    if not sources:
        raise ParameterError("no input files given")

    to_folder = output.endswith(("/", os.sep)) or _is_folder(output)
    if to_folder:
        template = str(Path(output) / "{stem}_{style}.png")
    else:
        template = output
        check_output_pattern(template, style_names, several_frames=len(sources) > 1)
    jobs = []
    for source, frame in sources:
        if not to_folder and has_frame_placeholder(template) and frame is None:
            raise ParameterError(f"{source}: no frame number in the file name to fill #### in the output")
        if to_folder:  # the input's name as it is: its own {style} or # are not placeholders
            outputs = {s: Path(output) / f"{source.stem}_{s}.png" for s in style_names}
        else:
            outputs = {s: Path(output_path(template, frame, s)) for s in style_names}
        jobs.append(FrameJob(frame, source, outputs))
    check_collisions(jobs)
    if create_folders:
        make_folders(jobs)
    return jobs


def frame_jobs(
    frames: Iterable[int],
    output: str | os.PathLike,
    style_names: Sequence[str],
    source: str | os.PathLike,
    *,
    create_folders: bool = True,
) -> list[FrameJob]:
    """Jobs for frames that are rendered first (batch renders): ``source`` and ``output``
    are ``#`` patterns (``/tmp/passes_####.exr``, ``out/shot_####_{style}.png``).

    Same checks as :func:`plan_jobs`: several frames need ``#`` in the output's
    file name, several styles ``{style}``, the suffix is .png or .exr, and no two
    outputs may be one file.  Raises ParameterError.
    """
    frames = list(frames)
    output, source = str(output), str(source)
    check_output_pattern(output, style_names, several_frames=len(frames) > 1)
    jobs = [
        FrameJob(f, Path(frame_path(source, f)), {s: Path(output_path(output, f, s)) for s in style_names})
        for f in frames
    ]
    check_collisions(jobs)
    if create_folders:
        make_folders(jobs)
    return jobs


def check_output_pattern(pattern: str, style_names: Sequence[str], *, several_frames: bool) -> None:
    """ParameterError unless ``pattern`` can name every output: ``{style}`` for several
    styles, ``#`` in the file name for several frames, a .png or .exr suffix."""
    if len(style_names) > 1 and "{style}" not in pattern:
        raise ParameterError(
            f"output {pattern!r}: several styles ({', '.join(style_names)}) would write the same file; "
            f"put {{style}} in the name, e.g. {Path(pattern).stem}_{{style}}{Path(pattern).suffix or '.png'}"
        )
    if several_frames and not has_frame_placeholder(pattern):
        raise ParameterError(
            f"output {pattern!r}: several frames would write the same file; put #### (the frame) "
            "in the file name, or give an output folder"
        )
    if Path(pattern.replace("{style}", "x")).suffix.lower() not in IMAGE_SUFFIXES:
        raise ParameterError(f"output {pattern!r}: use a .png or .exr file name (or a folder)")


def check_collisions(jobs: Sequence[FrameJob]) -> None:
    """ParameterError if two outputs are one file, or an output is an input.

    Paths are compared resolved (``a/../x.png`` is ``x.png``).  The message names
    both inputs and the file they would share.
    """
    inputs = {_resolved(job.source): job for job in jobs}
    owners: dict[str, tuple[FrameJob, str]] = {}
    for job in jobs:
        for style, path in job.outputs.items():
            if (too_long := name_too_long(path)) is not None:
                raise ParameterError(f"output {too_long}")
            key = _resolved(path)
            if key in inputs:
                raise ParameterError(f"output {path} is one of the inputs: choose another output name")
            if key in owners:
                other, other_style = owners[key]
                if other is job:
                    raise ParameterError(
                        f"{job.source}: styles {other_style} and {style} would both write {path}; "
                        "put {style} in the output name"
                    )
                raise ParameterError(
                    f"{other.source} and {job.source} would both write {path}: "
                    "give the inputs different frame numbers or names, or write them to different folders"
                )
            owners[key] = (job, style)


def make_folders(jobs: Iterable[FrameJob]) -> None:
    """Create the outputs' missing folders; ParameterError naming a part that is a file."""
    for folder in sorted({path.parent for job in jobs for path in job.outputs.values()}):
        if folder.is_dir():
            continue
        existing = folder
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        if existing.exists() and not existing.is_dir():
            raise ParameterError(f"cannot write into {folder}: {existing} is a file, not a folder")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ParameterError(f"cannot create the output folder {folder}: {error.strerror or error}") from None


def skip_existing(jobs: Iterable[FrameJob]) -> tuple[list[FrameJob], list[FrameJob]]:
    """(jobs to run, jobs whose outputs all exist).  Outputs are written whole or not at
    all (atomic renames), so an existing output is a complete one.  The stale temporary
    files of killed writers in the skipped outputs' folders are removed."""
    from ..io.atomic import remove_stale_partials

    todo, done = [], []
    for job in jobs:
        (done if all(path.is_file() for path in job.outputs.values()) else todo).append(job)
    # Killed writers' temporary files beside the skipped outputs go now: no job may run to sweep them.
    remove_stale_partials({path.parent for job in done for path in job.outputs.values()})
    return todo, done


def frame_number(path: str | os.PathLike) -> int | None:
    """The last number in a file name's stem: ``shot_0007.exr`` -> 7; None if none."""
    match = re.search(r"(\d+)(?!.*\d)", Path(path).stem)
    return int(match.group(1)) if match else None


def _is_folder(path: str) -> bool:
    try:
        return Path(path).is_dir()
    except OSError:  # a name too long, a loop: not a folder (check_collisions says why)
        return False


def _resolved(path: str | os.PathLike) -> str:
    return str(Path(path).resolve())


# ----------------------------------------------------------------------------
# Counting


@dataclass
class Tally:
    """What a run did, in the order results arrived; :meth:`summary` and :meth:`exit_code`.

    ``add(result)`` files a :class:`FrameResult` as written, skipped or failed;
    ``interrupted`` is set by whoever caught Ctrl-C.
    """

    total: int = 0
    written: list[FrameResult] = field(default_factory=list)
    skipped: list[FrameResult] = field(default_factory=list)
    failed: list[FrameResult] = field(default_factory=list)
    interrupted: bool = False

    def add(self, result: FrameResult) -> None:
        if result.skipped:
            self.skipped.append(result)
        elif result.ok:
            self.written.append(result)
        else:
            self.failed.append(result)

    @property
    def images(self) -> int:
        return sum(len(result.job.outputs) for result in self.written)

    def summary(self, seconds: float | None = None) -> list[str]:
        """The closing lines (for stderr): counts, then each failure indented."""
        done = len(self.written) + len(self.skipped) + len(self.failed)
        line = (
            f"wrote {self.images} image(s) from {len(self.written)} of {self.total} input(s)"
            + (f", {len(self.skipped)} skipped (outputs exist)" if self.skipped else "")
            + (f", {len(self.failed)} failed" if self.failed else "")
            + (f" in {seconds:.1f} s" if seconds is not None else "")
        )
        lines = [line]
        if self.interrupted:
            lines.append(f"interrupted after {done} of {self.total}: rerun with --skip-existing to finish")
        if self.failed:
            lines.append(f"{len(self.failed)} input(s) failed:")
            for result in sorted(self.failed, key=_order):
                message = str(result.error)
                if str(result.job.source) not in message:
                    message = f"{result.job.source}: {message}"
                lines.append("  " + message.replace("\n", "\n    "))
        return lines

    def exit_code(self) -> int:
        if self.interrupted:
            return INTERRUPTED
        return FAILED if self.failed else OK


def _order(result: FrameResult):
    job = result.job
    return (job.frame is None, job.frame if job.frame is not None else 0, str(job.source))
