#!/usr/bin/env python3
"""Render every sample scene in every style into out/, with a contact sheet.

    python scripts/demo.py                 # what `make demo` runs
    python scripts/demo.py --update-docs   # also refresh docs/gallery.png (the README's picture)

Each scene of blend_files/ goes through the batch render command
(``blender_addon.batch``, what scripts/batch_render.py runs):
out/<scene>/<scene>_####_<style>.png, a few frames of the turntable, one of
each still.  Then scripts/make_gallery.py makes out/gallery.png, one row per
scene and one column per style.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

from blender_addon import batch
from toon_core import PRESETS

REPO = Path(__file__).resolve().parent.parent
BLEND_FILES = REPO / "blend_files"
STYLES = tuple(PRESETS)  # every style: toon, debug, sketch, pen, hatch
SCENE_ORDER = ("suzanne", "still_life", "turntable")
DOCS_GALLERY = REPO / "docs" / "gallery.png"
FRAMES = {"turntable": "1-24x6"}  # four frames of the turntable; a still renders its one frame
DOCS_LIMIT = 500_000  # bytes: the committed picture stays small


def scenes() -> list[Path]:
    found = sorted(BLEND_FILES.glob("*.blend"),
                   key=lambda p: (SCENE_ORDER.index(p.stem) if p.stem in SCENE_ORDER else 99, p.stem))
    if not found:
        raise SystemExit(f"demo.py: no .blend files in {BLEND_FILES}: run scripts/make_blend_files.py")
    return found


def render_scene(blend: Path, out: Path, *, samples: int | None) -> tuple[int, list[Path]]:
    folder = out / blend.stem
    pattern = folder / f"{blend.stem}_####_{{style}}.png"
    command = ["batch_render.py", str(blend), "--style", ",".join(STYLES), "-o", str(pattern)]
    if blend.stem in FRAMES:
        command += ["--frames", FRAMES[blend.stem]]
    if samples is not None:
        command += ["--samples", str(samples)]
    status = batch.main(command)
    images = sorted(folder.glob("*.png")) if folder.is_dir() else []
    return status, images


def make_gallery(out: Path) -> Path | None:
    """scripts/make_gallery.py on ``out``: the contact sheet's path, or None if it failed."""
    sheet = out / "gallery.png"
    made = subprocess.run([sys.executable, str(REPO / "scripts" / "make_gallery.py"), str(out), "-o", str(sheet)],
                          stdout=subprocess.DEVNULL)
    return sheet if made.returncode == 0 and sheet.is_file() else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(REPO / "out"), help="output folder (default: out/)")
    parser.add_argument("--samples", type=int, help="render samples (default: batch_render.py's)")
    parser.add_argument("--update-docs", action="store_true", help=f"also write {DOCS_GALLERY.relative_to(REPO)}")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    failed = []
    written: dict[str, list[Path]] = {}
    for blend in scenes():
        print(f"\n== {blend.stem}", flush=True)
        status, images = render_scene(blend, out, samples=args.samples)
        written[blend.stem] = images
        if status != 0:
            failed.append(blend.stem)
    gallery = make_gallery(out)
    print(f"\nRendered in {time.perf_counter() - started:.0f} s:")
    for scene, images in written.items():
        folder = out / scene
        print(f"  {folder}/  {len(images)} images ({', '.join(p.name for p in images[:4])}{', ...' if len(images) > 4 else ''})")
    if gallery is None:
        print("demo.py: the contact sheet could not be made (see scripts/make_gallery.py's error above)",
              file=sys.stderr)
        return 1
    print(f"  contact sheet: {gallery}")
    if args.update_docs:
        DOCS_GALLERY.parent.mkdir(exist_ok=True)
        shutil.copyfile(gallery, DOCS_GALLERY)
        size = DOCS_GALLERY.stat().st_size
        print(f"  updated {DOCS_GALLERY} ({size // 1000} KB)")
        if size > DOCS_LIMIT:
            print(f"demo.py: {DOCS_GALLERY} is {size // 1000} KB, over the {DOCS_LIMIT // 1000} KB limit", file=sys.stderr)
            return 1
    if failed:
        print(f"demo.py: rendering failed for {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
