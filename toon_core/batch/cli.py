"""The ``toon-core`` command: stylise EXR render passes from any renderer.

    toon-core info frame_0001.exr
    toon-core stylize shot_####.exr --frames 1-24 -o out/shot_####_{style}.png --style toon,pen
    toon-core presets

Exit status: 0 when everything was written, 1 when any input failed (the
others are still processed), 2 for a usage error.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from ..errors import ParameterError, ToonError
from ..io.frames import frame_path, has_frame_placeholder, output_path, parse_frames
from ..styles.params import PRESETS, STYLE_CLASSES, ParameterSpec, StyleParams, parameter_specs

USAGE_ERROR = 2
FAILED = 1


# ----------------------------------------------------------------------------
# Style flags, derived from the parameter dataclasses (shared with scripts/batch_render.py)


def all_parameter_specs() -> dict[str, ParameterSpec]:
    """Every parameter of every style, by name (first declaration wins for help text)."""
    specs: dict[str, ParameterSpec] = {}
    for cls in STYLE_CLASSES.values():
        for spec in parameter_specs(cls):
            specs.setdefault(spec.name, spec)
    return specs


def _styles_having(name: str) -> list[str]:
    return [style for style, params in PRESETS.items() if hasattr(params, name)]


def add_style_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--style`` and one flag per style parameter to ``parser``.

    A flag applies to every requested style that has the parameter; ``--param
    STYLE.NAME=VALUE`` sets one style's parameter alone.
    """
    parser.add_argument(
        "--style",
        default="toon",
        help=f"comma-separated styles to make, from: {', '.join(PRESETS)} (default: toon)",
    )
    group = parser.add_argument_group(
        "style parameters",
        "Each applies to every requested style that has it; defaults come from each style's preset "
        "(see 'toon-core presets'). Intensities are display-referred (sRGB) in [0, 1].",
    )
    for spec in all_parameter_specs().values():
        flag = "--" + spec.name.replace("_", "-")
        owners = _styles_having(spec.name)
        defaults = {style: getattr(PRESETS[style], spec.name) for style in owners}
        if len(set(map(str, defaults.values()))) > 1:
            suffix = " Defaults: " + ", ".join(f"{style} {value}" for style, value in defaults.items()) + "."
        else:
            suffix = "" if len(owners) == len(PRESETS) else f" [{', '.join(owners)}]"
        help_text = spec.help.replace("%", "%%") + suffix
        if spec.name == "normal_threshold":
            help_text += " Or an angle: 37deg."
        if spec.kind == "bool":
            group.add_argument(flag, dest=spec.name, action=argparse.BooleanOptionalAction,
                               default=None, help=help_text)
        elif spec.kind == "choice":
            group.add_argument(flag, dest=spec.name, choices=spec.choices, default=None, help=help_text)
        else:
            ranges = {(s.minimum, s.maximum) for cls in STYLE_CLASSES.values()
                      for s in parameter_specs(cls) if s.name == spec.name}
            bounds = f" Range [{spec.minimum:g}, {spec.maximum:g}]." if len(ranges) == 1 else ""
            group.add_argument(flag, dest=spec.name, type=_number_parser(spec), default=None,
                               metavar=spec.kind.upper(), help=help_text + bounds)
    group.add_argument(
        "--param", action="append", default=[], metavar="STYLE.NAME=VALUE",
        help="set one style's parameter only, e.g. --param pen.layers=60 (repeatable)",
    )


def _number_parser(spec: ParameterSpec):
    def parse(text: str):
        text = text.strip()
        if spec.name == "normal_threshold" and text.lower().endswith("deg"):
            degrees = float(text[:-3])
            return math.cos(math.radians(degrees))
        try:
            return int(text) if spec.kind == "int" else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{spec.kind} expected, got {text!r}") from None
    parse.__name__ = spec.kind
    return parse


def style_params_from_args(args: argparse.Namespace) -> dict[str, StyleParams]:
    """The requested styles' parameters: ``{preset name: validated params}``.

    Raises ParameterError for unknown styles, flags that no requested style has,
    and out-of-range values.
    """
    names = [name.strip() for name in str(args.style).split(",") if name.strip()]
    if not names:
        raise ParameterError(f"--style is empty; valid styles: {', '.join(PRESETS)}")
    unknown = [name for name in names if name not in PRESETS]
    if unknown:
        raise ParameterError(
            f"unknown style {', '.join(map(repr, unknown))}; valid styles: {', '.join(PRESETS)}"
        )
    given = {name: getattr(args, name) for name in all_parameter_specs() if getattr(args, name, None) is not None}
    for name in given:
        if not any(hasattr(PRESETS[style], name) for style in names):
            raise ParameterError(
                f"--{name.replace('_', '-')} applies to {', '.join(_styles_having(name))}, "
                f"not to {', '.join(names)}"
            )
    per_style: dict[str, dict[str, Any]] = {name: {} for name in names}
    for item in getattr(args, "param", []) or []:
        style, name, value = _parse_param(item, names)
        per_style[style][name] = value
    result = {}
    for style in dict.fromkeys(names):
        base = PRESETS[style]
        changes = {k: v for k, v in given.items() if hasattr(base, k)}
        changes.update(per_style[style])
        result[style] = base.replace(**changes) if changes else base
    return result


def _parse_param(item: str, styles: list[str]) -> tuple[str, str, Any]:
    match = re.fullmatch(r"\s*(\w+)\.(\w+)\s*=\s*(.+?)\s*", item)
    if not match:
        raise ParameterError(f"--param {item!r}: write STYLE.NAME=VALUE, e.g. pen.layers=60")
    style, name, text = match.groups()
    if style not in styles:
        raise ParameterError(f"--param {item!r}: style {style!r} is not among --style {','.join(styles)}")
    specs = {spec.name: spec for spec in parameter_specs(type(PRESETS[style]))}
    if name not in specs:
        raise ParameterError(f"--param {item!r}: {style} has no parameter {name!r}; it has {', '.join(specs)}")
    spec = specs[name]
    if spec.kind == "bool":
        lowered = text.lower()
        if lowered not in ("true", "false", "1", "0", "yes", "no", "on", "off"):
            raise ParameterError(f"--param {item!r}: {name} must be true or false")
        return style, name, lowered in ("true", "1", "yes", "on")
    if spec.kind == "choice":
        return style, name, text
    try:
        return style, name, _number_parser(spec)(text)
    except argparse.ArgumentTypeError as error:
        raise ParameterError(f"--param {item!r}: {error}") from None


# ----------------------------------------------------------------------------
# Jobs: one input frame -> one image per style


@dataclass(frozen=True)
class FrameJob:
    source: str
    frame: int | None
    outputs: dict[str, str]  # style name -> output path


@dataclass(frozen=True)
class ReadOptions:
    layer: str | None
    pass_map: dict[str, str] | None
    normal_space: str
    bit_depth: int


def run_job(job: FrameJob, styles: dict[str, StyleParams], options: ReadOptions) -> tuple[FrameJob, str | None, float]:
    """Read one input and write every style; returns (job, error message or None, seconds)."""
    from ..io.exr import read_passes
    from ..io.image_io import write_image
    from ..styles.stylize import stylize_many

    start = time.perf_counter()
    try:
        passes = read_passes(job.source, layer=options.layer, pass_map=options.pass_map,
                             normal_space=options.normal_space)
        images = stylize_many(passes, {job.outputs[name]: params for name, params in styles.items()})
        for path, image in images.items():
            write_image(path, image, bit_depth=options.bit_depth)
    except ToonError as error:
        return job, str(error), time.perf_counter() - start
    except (OSError, MemoryError) as error:
        return job, f"{job.source}: {error}", time.perf_counter() - start
    return job, None, time.perf_counter() - start


def plan_jobs(inputs: Sequence[str], output: str, style_names: Sequence[str], frames: str | None) -> list[FrameJob]:
    """Expand inputs (files or a ``#`` pattern with frames) into jobs with their output paths."""
    if frames is not None and not any(has_frame_placeholder(item) for item in inputs):
        raise ParameterError(f"--frames needs a frame pattern input such as shot_####.exr, got {', '.join(inputs)}")
    sources: list[tuple[str, int | None]] = []
    for item in inputs:
        if has_frame_placeholder(item):
            if frames is None:
                raise ParameterError(f"input {item!r} is a frame pattern: say which frames with --frames, e.g. --frames 1-24")
            sources.extend((frame_path(item, f), f) for f in parse_frames(frames))
        else:
            sources.append((item, _frame_number(item)))
    if not sources:
        raise ParameterError("no input files given")

    out_dir = output.endswith(("/", os.sep)) or Path(output).is_dir()
    if out_dir:
        template = str(Path(output) / "{stem}_{style}.png")
    else:
        template = output
        if len(style_names) > 1 and "{style}" not in template:
            raise ParameterError(f"several styles need {{style}} in the output name, e.g. {Path(output).stem}_{{style}}.png")
        if len(sources) > 1 and not has_frame_placeholder(template):
            raise ParameterError("several inputs need #### in the output name (the frame number) or an output folder")
        if Path(template).suffix.lower() not in (".png", ".exr"):
            raise ParameterError(f"output {output!r}: use a .png or .exr file name (or a folder)")
    input_paths = {_resolved(src) for src, _ in sources}
    jobs = []
    for source, frame in sources:
        if has_frame_placeholder(template) and frame is None:
            raise ParameterError(f"{source}: no frame number in the file name to fill #### in the output")
        outputs = {}
        for style in style_names:
            path = output_path(template.replace("{stem}", Path(source).stem), frame, style)
            if _resolved(path) in input_paths:
                raise ParameterError(f"output {path} is one of the inputs: choose another output name")
            outputs[style] = path
        jobs.append(FrameJob(source, frame, outputs))
    return jobs


def _frame_number(path: str) -> int | None:
    match = re.search(r"(\d+)(?!.*\d)", Path(path).stem)
    return int(match.group(1)) if match else None


def _resolved(path: str) -> str:
    return str(Path(path).resolve())


# ----------------------------------------------------------------------------
# Verbs


def cmd_stylize(args: argparse.Namespace) -> int:
    styles = style_params_from_args(args)
    pass_map = _pass_map(args.pass_)
    jobs = plan_jobs(args.inputs, args.output, list(styles), args.frames)
    if args.skip_existing:
        skipped = [job for job in jobs if all(Path(p).exists() for p in job.outputs.values())]
        jobs = [job for job in jobs if job not in skipped]
        if skipped:
            print(f"skipping {len(skipped)} frame(s) whose outputs all exist", file=sys.stderr)
    options = ReadOptions(args.layer, pass_map, args.normal_space, args.bit_depth)
    progress = _Progress(len(jobs), enabled=len(jobs) > 1 and sys.stderr.isatty())
    failures: list[tuple[FrameJob, str]] = []
    written = 0
    if args.jobs > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            results = pool.map(run_job, jobs, [styles] * len(jobs), [options] * len(jobs))
            for job, error, _ in results:
                written, failures = _record(job, error, written, failures, progress)
    else:
        for job in jobs:
            job, error, _ = run_job(job, styles, options)
            written, failures = _record(job, error, written, failures, progress)
    progress.done()
    print(f"wrote {written} image(s) from {len(jobs) - len(failures)} of {len(jobs)} input(s)", file=sys.stderr)
    if failures:
        print(f"{len(failures)} input(s) failed:", file=sys.stderr)
        for job, error in failures:
            message = error if job.source in error else f"{job.source}: {error}"
            print("  " + message.replace("\n", "\n    "), file=sys.stderr)
        return FAILED
    return 0


def _record(job, error, written, failures, progress):
    if error is None:
        written += len(job.outputs)
    else:
        failures = failures + [(job, error)]
    progress.step()
    return written, failures


def _pass_map(items: list[str]) -> dict[str, str] | None:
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
    from ..io.exr import blender_layers, describe_roles, read_exr, read_passes
    from ..styles.intensity import resolve_shading

    status = 0
    for path in args.files:
        contents = read_exr(path, header_only=True)
        width, height = contents.size
        print(f"{path}: {width}x{height}")
        layers = list(blender_layers(contents.channels))
        if layers:
            print(f"  view layers: {', '.join(repr(l) for l in layers)}")
        roles = describe_roles(contents, layer=args.layer, pass_map=_pass_map(args.pass_))
        print("  passes:")
        for role in ("depth", "normal", "albedo", "light", "alpha", "object_index"):
            print(f"    {role:13s}{', '.join(roles[role]) if role in roles else '(missing)'}")
        camera = "worldToCamera" in contents.header
        print(f"  camera known: {'yes (worldToCamera)' if camera else 'no'}")
        try:
            passes = read_passes(path, layer=args.layer, pass_map=_pass_map(args.pass_),
                                 normal_space=args.normal_space)
            shading = resolve_shading(passes, "auto")
            print(f"  styles: {', '.join(PRESETS)} (auto shading: {shading})")
        except ToonError as error:
            print("  styles: none until this is fixed:\n    " + str(error).replace("\n", "\n    "))
            status = FAILED
    return status


def cmd_presets(args: argparse.Namespace) -> int:
    for name, params in PRESETS.items():
        print(f"{name} ({type(params).__name__})")
        for spec in parameter_specs(type(params)):
            value = getattr(params, spec.name)
            print(f"  {spec.name:22s}{value!s:10s}{spec.help}")
        print()
    return 0


# ----------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="toon-core",
        description="Toon, outline, sketch and pen-drawing images from multilayer EXR render passes.",
    )
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="{info,stylize,presets}")

    def add_read_options(p):
        p.add_argument("--layer", help="view layer to read (default: the first in the file)")
        p.add_argument("--pass", dest="pass_", action="append", default=[], metavar="ROLE=NAME",
                       help="channel for a role in files from other renderers, e.g. --pass depth=Z "
                            "--pass normal=N (a prefix of .X/.Y/.Z or .R/.G/.B); roles: depth, normal, "
                            "albedo, light, alpha, object_index")
        p.add_argument("--normal-space", choices=("world", "camera"), default="world",
                       help="space of the normal pass (Blender: world)")

    info = verbs.add_parser("info", help="show the passes an EXR holds and what it can make")
    info.add_argument("files", nargs="+", metavar="FILE.exr")
    add_read_options(info)
    info.set_defaults(run=cmd_info)

    stylize = verbs.add_parser(
        "stylize", help="write stylised images",
        description="Write one image per input frame and style. OUTPUT may hold #### (the frame) "
                    "and {style}; a folder writes <input name>_<style>.png into it.",
    )
    stylize.add_argument("inputs", nargs="+", metavar="INPUT", help="EXR files, or a frame pattern like shot_####.exr with --frames")
    stylize.add_argument("-o", "--output", required=True, help="output file pattern (.png or .exr) or folder")
    stylize.add_argument("--frames", help="frames for a pattern input, e.g. 1-100, 1-100x2, 1,5,9")
    stylize.add_argument("--jobs", type=int, default=1, metavar="N", help="frames processed in parallel (default 1)")
    stylize.add_argument("--skip-existing", action="store_true", help="skip frames whose outputs all exist")
    stylize.add_argument("--bit-depth", type=int, choices=(8, 16), default=8, help="PNG bits per channel")
    add_read_options(stylize)
    add_style_arguments(stylize)
    stylize.set_defaults(run=cmd_stylize)

    presets = verbs.add_parser("presets", help="list the presets and their parameters")
    presets.set_defaults(run=cmd_presets)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if getattr(args, "jobs", 1) < 1:
            raise ParameterError("--jobs must be at least 1")
        return args.run(args)
    except ParameterError as error:
        parser.exit(USAGE_ERROR, f"toon-core: error: {error}\n")
    except ToonError as error:
        print(f"toon-core: {error}", file=sys.stderr)
        return FAILED
    except KeyboardInterrupt:
        return 130


class _Progress:
    """A one-line progress bar on stderr (only when stderr is a terminal)."""

    def __init__(self, total: int, *, enabled: bool):
        self.total, self.count, self.enabled = total, 0, enabled
        self.start = time.perf_counter()

    def step(self) -> None:
        self.count += 1
        if self.enabled:
            filled = int(30 * self.count / max(self.total, 1))
            rate = self.count / max(time.perf_counter() - self.start, 1e-9)
            sys.stderr.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {self.count}/{self.total} frames, {rate:.1f}/s")
            sys.stderr.flush()

    def done(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


if __name__ == "__main__":
    sys.exit(main())
