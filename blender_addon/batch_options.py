"""The batch render command's options, parsed without ``bpy``.

Both command lines give the same options (the same :class:`argparse.Namespace`)::

    blender -b scene.blend --python-exit-code 1 --python scripts/batch_render.py -- --style toon,pen
    .venv/bin/python scripts/batch_render.py scene.blend --style toon,pen

The job flags (``--frames``, ``-o``, ``--skip-existing``, ``--threads``,
``--scheduler``, ...) are ``toon-core stylize``'s, from
:func:`toon_core.batch.job_flags.add_job_arguments`; the style flags
(``--layers 8``, ``--param pen.layers=60``) come from
:mod:`toon_core.batch.style_flags`, generated from the style dataclasses.
:func:`parse_options` refuses what can be refused before Blender loads the
scene (unknown styles, bad frame lists, an output pattern that cannot name every
image) with argparse's usage error, exit status 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

from toon_core.batch.job_flags import add_job_arguments, negative_frames_joined
from toon_core.batch.jobs import check_output_pattern
from toon_core.batch.style_flags import add_style_arguments, positive_int, style_params_from_args
from toon_core.errors import ToonError
from toon_core.io.frames import parse_frames

__all__ = [
    "DEFAULT_OUTPUT",
    "DEFAULT_SAMPLES",
    "ENGINES",
    "build_parser",
    "is_blender_form",
    "parse_options",
    "split_blender_argv",
]

PROG = "batch_render.py"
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


def build_parser() -> argparse.ArgumentParser:
    """The parser of the script's own arguments (after Blender's ``--``, or after the .blend)."""
    parser = argparse.ArgumentParser(
        prog=PROG,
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
            "101-200 there), or send the frames to a Dask cluster (--scheduler), and rerun with\n"
            "--skip-existing; every image is written whole or not at all."
        ),
        epilog=(
            "Prints one line per frame (frame, render seconds, stylize seconds).  Exit status:\n"
            "0 every frame written or skipped; 1 some frame failed (the others still render);\n"
            "2 usage error (bad option, unknown style, frames outside the scene's range, no\n"
            "camera, Workbench, an output folder that cannot be written); 130 interrupted\n"
            "(Ctrl-C: stops after the frame being rendered; a second Ctrl-C stops at once)."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("blend", nargs="?", help="the .blend file (python form only; Blender loads it itself)")
    files, _ = add_job_arguments(
        parser,
        frames_help="frames to render, e.g. 1-24, 1-100x2,150 (default: the scene's range; a scene "
        "without animation: its current frame)",
        output_help="output images: the last run of # in the file name becomes the frame number, "
        "{style} the style name; .png or .exr; // at the start is the blend file's folder "
        f"(default: {DEFAULT_OUTPUT})",
        output_default=DEFAULT_OUTPUT,
        scheduler_note="each frame is rendered and stylized on a worker started with 'dask worker "
        "ADDRESS --nthreads 1' where this project and bpy are installed; the .blend and the output "
        "folders on storage every worker sees at the same path",
    )
    files.add_argument(
        "--keep-passes", metavar="DIR",
        help="also keep each frame's passes as DIR/<blend name>_####.exr (restylize later "
        "without rendering; with --skip-existing, kept passes that read whole at this size "
        "are reused instead of rendering again)",
    )
    render = parser.add_argument_group("render")
    render.add_argument(
        "--samples", type=positive_int, default=DEFAULT_SAMPLES, metavar="N",
        help=f"render samples per pixel (default: {DEFAULT_SAMPLES}: the passes converge fast; "
        "a beauty render needs far more)",
    )
    render.add_argument(
        "--denoise", action="store_true",
        help="turn Cycles denoising on (off by default: it costs seconds a frame on a CPU and "
        "changes only the Combined pass, not the light and geometry passes the styles read)",
    )
    render.add_argument(
        "--no-denoise-light", dest="denoise_light", action="store_false",
        help="keep the diffuse light passes as rendered (by default they are denoised with "
        "OpenImageDenoise, guided by the albedo and normal passes)",
    )
    render.add_argument(
        "--supersample", type=positive_int, default=1, metavar="N",
        help="render the passes at N times the resolution with samples/N^2 and filter the styles "
        "down to the output size (default: 1). Not free: the light denoising and the styles work "
        "on N^2 the pixels; measured at N=2 (960x540): render 1.2x, render with the light "
        "denoised 1.5x, stylizing 2.5-9x the CPU time of N=1",
    )
    size = render.add_mutually_exclusive_group()
    size.add_argument(
        "--resolution", type=positive_int, nargs=2, metavar=("W", "H"),
        help="render size in pixels, at 100%% (default: the scene's size and percentage)",
    )
    size.add_argument(
        "--percent", type=positive_int, metavar="P",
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
        help="stylize each frame before rendering the next (default: overlap them)",
    )
    render.add_argument(
        "--verbose", action="store_true",
        help="show Blender's own output (render progress, warnings); hidden by default",
    )
    # On a Dask worker (blender_addon.batch.FarmFrameWork): render the one frame, write its result here.
    parser.add_argument("--farm-task", metavar="JSON", help=argparse.SUPPRESS)
    add_style_arguments(parser)
    return parser


def is_blender_form(argv: Sequence[str]) -> bool:
    """True for Blender's ``blender ... --python script.py -- args`` command line."""
    argv = list(argv)
    head = argv[: argv.index("--")] if "--" in argv else argv
    return any(arg in ("-P", "--python") for arg in head[1:])


def split_blender_argv(argv: Sequence[str]) -> tuple[str | None, str | None, list[str]]:
    """(blend file, ``-S`` scene, script args) from Blender's own command line."""
    argv = list(argv)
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


def parse_options(argv: Sequence[str]) -> argparse.Namespace:
    """Options from either command line form (``argv[0]`` is the program); exits with status 2
    on a usage error (argparse's ``SystemExit``).

    Both forms give identical namespaces for the same scene and script arguments.
    ``options.style_params`` holds the style name -> parameters to make.
    """
    argv = negative_frames_joined(argv)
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
        args = argv[1:]
        options = parser.parse_args(args)
        if options.blend is None:
            parser.error("give the .blend file to render: python scripts/batch_render.py SCENE.blend ...")
        args = list(args)
        args.remove(options.blend)
    options.script_args = list(args)  # for a farm task: the same command for one frame
    if options.blend is not None:
        options.blend = str(Path(options.blend).expanduser().resolve())
    try:
        options.style_params = style_params_from_args(options)
        if not options.style_params:
            parser.error("no style requested: use --style toon,debug,sketch,pen")
        frames = parse_frames(options.frames) if options.frames is not None else None
        check_output_pattern(options.output, list(options.style_params),
                             several_frames=frames is not None and len(frames) > 1)
    except ToonError as error:
        parser.error(str(error))
    return options
