#!/usr/bin/env python3
"""Galleries of stylized renders.

    python scripts/make_gallery.py out/ -o out/gallery.png   # contact sheet of scripts/demo.py's output
    python scripts/make_gallery.py --docs docs/               # the README's gallery, before and after

The contact sheet reads ``out/<scene>/*_<style>.png`` (the middle frame of
each scene, as ``scripts/demo.py`` writes them): one row per scene, one column
per style, names drawn in a small built-in bitmap font (NumPy only).

``--docs`` renders the sample scenes (blend_files/) at 960x540 with 16 samples
through scripts/batch_render.py, twice: as the batch renders did before issue 7
(no light denoising) and as they do now, then writes into the folder:

- ``gallery.png``: every scene in every style, at the defaults;
- ``before_after_<scene>_<style>.png``: the old look (the old defaults: bands of
  albedo x light, the light's luminance box-blurred over 4 px across every edge,
  one-pixel aliased lines, no object lines, no hysteresis; the light not
  denoised) beside the new one at 960x540, and
  below them crops zoomed 4x (silhouette, crease, shadow edge, textured surface).
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from toon_core.io.image_io import read_png, write_image

REPO = Path(__file__).resolve().parent.parent
STYLES = ("toon", "debug", "sketch", "pen", "hatch")
SCENE_ORDER = ("suzanne", "still_life", "turntable")

# 5x7 capitals, digits and a little punctuation; "#" is ink.
_GLYPHS = {
    "A": [" ### ", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"],
    "B": ["#### ", "#   #", "#   #", "#### ", "#   #", "#   #", "#### "],
    "C": [" ### ", "#   #", "#    ", "#    ", "#    ", "#   #", " ### "],
    "D": ["#### ", "#   #", "#   #", "#   #", "#   #", "#   #", "#### "],
    "E": ["#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#####"],
    "F": ["#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#    "],
    "G": [" ### ", "#   #", "#    ", "# ###", "#   #", "#   #", " ####"],
    "H": ["#   #", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"],
    "I": [" ### ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "],
    "J": ["  ###", "   # ", "   # ", "   # ", "   # ", "#  # ", " ##  "],
    "K": ["#   #", "#  # ", "# #  ", "##   ", "# #  ", "#  # ", "#   #"],
    "L": ["#    ", "#    ", "#    ", "#    ", "#    ", "#    ", "#####"],
    "M": ["#   #", "## ##", "# # #", "# # #", "#   #", "#   #", "#   #"],
    "N": ["#   #", "#   #", "##  #", "# # #", "#  ##", "#   #", "#   #"],
    "O": [" ### ", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "],
    "P": ["#### ", "#   #", "#   #", "#### ", "#    ", "#    ", "#    "],
    "Q": [" ### ", "#   #", "#   #", "#   #", "# # #", "#  # ", " ## #"],
    "R": ["#### ", "#   #", "#   #", "#### ", "# #  ", "#  # ", "#   #"],
    "S": [" ####", "#    ", "#    ", " ### ", "    #", "    #", "#### "],
    "T": ["#####", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  "],
    "U": ["#   #", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "],
    "V": ["#   #", "#   #", "#   #", "#   #", "#   #", " # # ", "  #  "],
    "W": ["#   #", "#   #", "#   #", "# # #", "# # #", "# # #", " # # "],
    "X": ["#   #", "#   #", " # # ", "  #  ", " # # ", "#   #", "#   #"],
    "Y": ["#   #", "#   #", " # # ", "  #  ", "  #  ", "  #  ", "  #  "],
    "Z": ["#####", "    #", "   # ", "  #  ", " #   ", "#    ", "#####"],
    "0": [" ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### "],
    "1": ["  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "],
    "2": [" ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####"],
    "3": ["#####", "   # ", "  #  ", "   # ", "    #", "#   #", " ### "],
    "4": ["   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # "],
    "5": ["#####", "#    ", "#### ", "    #", "    #", "#   #", " ### "],
    "6": ["  ## ", " #   ", "#    ", "#### ", "#   #", "#   #", " ### "],
    "7": ["#####", "    #", "   # ", "  #  ", " #   ", " #   ", " #   "],
    "8": [" ### ", "#   #", "#   #", " ### ", "#   #", "#   #", " ### "],
    "9": [" ### ", "#   #", "#   #", " ####", "    #", "   # ", " ##  "],
    "_": ["     ", "     ", "     ", "     ", "     ", "     ", "#####"],
    "-": ["     ", "     ", "     ", "#####", "     ", "     ", "     "],
    ".": ["     ", "     ", "     ", "     ", "     ", " ##  ", " ##  "],
    ":": ["     ", " ##  ", " ##  ", "     ", " ##  ", " ##  ", "     "],
    "/": ["    #", "    #", "   # ", "  #  ", " #   ", "#    ", "#    "],
    "(": ["   # ", "  #  ", " #   ", " #   ", " #   ", "  #  ", "   # "],
    ")": [" #   ", "  #  ", "   # ", "   # ", "   # ", "  #  ", " #   "],
    " ": ["     "] * 7,
}
GLYPH_WIDTH, GLYPH_HEIGHT = 5, 7
FONT = {
    char: np.array([[c == "#" for c in row] for row in rows], dtype=bool)
    for char, rows in _GLYPHS.items()
}


def text_mask(text: str, *, scale: int = 2) -> np.ndarray:
    """(H, W) boolean ink of ``text`` in the built-in 5x7 font, one pixel of space between glyphs.

    Lower case is drawn as capitals; characters without a glyph raise ValueError.
    """
    if scale < 1:
        raise ValueError(f"scale must be at least 1, got {scale}")
    text = text.upper()
    missing = sorted({c for c in text if c not in FONT})
    if missing:
        raise ValueError(f"no glyph for {''.join(missing)!r} in the built-in font")
    if not text:
        return np.zeros((GLYPH_HEIGHT * scale, 0), dtype=bool)
    gap = np.zeros((GLYPH_HEIGHT, 1), dtype=bool)
    parts = []
    for i, char in enumerate(text):
        if i:
            parts.append(gap)
        parts.append(FONT[char])
    mask = np.concatenate(parts, axis=1)
    return np.repeat(np.repeat(mask, scale, axis=0), scale, axis=1)


def draw_text(image: np.ndarray, text: str, x: int, y: int, *, scale: int = 2, colour=(0.0, 0.0, 0.0)) -> None:
    """Draw ``text`` into the (H, W, 3+) float image with its top-left corner at (x, y); clipped at the edges."""
    mask = text_mask(text, scale=scale)
    height, width = image.shape[:2]
    y0, x0 = max(y, 0), max(x, 0)
    y1, x1 = min(y + mask.shape[0], height), min(x + mask.shape[1], width)
    if y1 <= y0 or x1 <= x0:
        return
    region = mask[y0 - y:y1 - y, x0 - x:x1 - x]
    target = image[y0:y1, x0:x1, :3]
    target[region] = np.asarray(colour, dtype=image.dtype)


def resize(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """Area-average (box filter) resize of an (H, W, C) float image to (height, width, C)."""
    rows = _box_weights(image.shape[0], height)
    cols = _box_weights(image.shape[1], width)
    return np.einsum("yi,ijc,xj->yxc", rows, image.astype(np.float32), cols, optimize=True)


def _box_weights(size_in: int, size_out: int) -> np.ndarray:
    """(size_out, size_in) weights: how much of each input pixel each output pixel covers."""
    edges = np.linspace(0.0, size_in, size_out + 1)
    starts, ends = edges[:-1, None], edges[1:, None]
    pixel = np.arange(size_in)[None, :]
    overlap = np.clip(np.minimum(ends, pixel + 1) - np.maximum(starts, pixel), 0.0, None)
    return (overlap / overlap.sum(axis=1, keepdims=True)).astype(np.float32)


def over_white(rgba: np.ndarray) -> np.ndarray:
    """Composite a display-referred RGBA image over white: (H, W, 3)."""
    alpha = rgba[..., 3:4]
    return rgba[..., :3] * alpha + (1.0 - alpha)


def contact_sheet(
    rows: dict[str, dict[str, np.ndarray]],
    *,
    columns: tuple[str, ...] = STYLES,
    cell_width: int = 240,
    scale: int = 2,
) -> np.ndarray:
    """The sheet as float32 (H, W, 4) in [0, 1]: row labels left, column labels on top.

    ``rows`` maps a row label (a scene) to {column label (a style): RGBA image}.
    Images keep their aspect ratio at ``cell_width``; a missing one stays grey.
    """
    if not rows:
        raise ValueError("contact_sheet needs at least one row of images")
    pad = 8
    text_height = GLYPH_HEIGHT * scale
    label_width = max(text_mask(label, scale=scale).shape[1] for label in rows) + 2 * pad
    cell_heights = []
    for images in rows.values():
        shapes = [img.shape for img in images.values()]
        aspect = shapes[0][0] / shapes[0][1] if shapes else 0.75
        cell_heights.append(max(1, round(cell_width * aspect)))
    header = text_height + 2 * pad
    height = header + sum(cell_heights) + pad * (len(rows) + 1)
    width = label_width + len(columns) * (cell_width + pad) + pad
    sheet = np.ones((height, width, 4), dtype=np.float32)
    for c, style in enumerate(columns):
        x = label_width + pad + c * (cell_width + pad)
        label_x = x + (cell_width - text_mask(style, scale=scale).shape[1]) // 2
        draw_text(sheet, style, label_x, pad, scale=scale)
    y = header
    for (label, images), cell_height in zip(rows.items(), cell_heights):
        y += pad
        draw_text(sheet, label, pad, y + (cell_height - text_height) // 2, scale=scale)
        for c, style in enumerate(columns):
            x = label_width + pad + c * (cell_width + pad)
            cell = sheet[y:y + cell_height, x:x + cell_width, :3]
            if style in images:
                cell[...] = resize(over_white(images[style]), cell_width, cell_height)
            else:
                cell[...] = 0.8
            # A thin frame so white backgrounds keep their edges.
            cell[[0, -1], :] = 0.6
            cell[:, [0, -1]] = 0.6
        y += cell_height
    return np.clip(sheet, 0.0, 1.0)


def find_images(folder: Path, *, styles: tuple[str, ...] = STYLES) -> dict[str, dict[str, Path]]:
    """{scene: {style: image}} from ``folder/<scene>/*_<style>.png``, the middle frame of each scene."""
    found: dict[str, dict[str, Path]] = {}
    scenes = sorted(
        (p for p in Path(folder).iterdir() if p.is_dir()),
        key=lambda p: (SCENE_ORDER.index(p.name) if p.name in SCENE_ORDER else len(SCENE_ORDER), p.name),
    )
    for scene in scenes:
        images = {}
        for style in styles:
            candidates = sorted(scene.glob(f"*_{style}.png"))
            if candidates:  # the middle frame (rounded down): the turntable's side view
                images[style] = candidates[(len(candidates) - 1) // 2]
        if images:
            found[scene.name] = images
    return found


def make_gallery(folder: Path, output: Path, *, cell_width: int = 240) -> Path:
    """Build the sheet from ``folder`` (see :func:`find_images`) and write it to ``output``."""
    found = find_images(folder)
    if not found:
        raise FileNotFoundError(f"no <scene>/*_<style>.png images under {folder}: run scripts/demo.py first")
    rows = {scene: {style: read_png(path) for style, path in images.items()} for scene, images in found.items()}
    columns = tuple(style for style in STYLES if any(style in images for images in rows.values()))
    sheet = contact_sheet(rows, columns=columns, cell_width=cell_width)
    output.parent.mkdir(parents=True, exist_ok=True)
    return write_image(output, sheet)


# --------------------------------------------------------------------------
# The README's gallery: before and after, with crops at 4x

GALLERY_SIZE = (960, 540)
GALLERY_SAMPLES = 16  # the batch default
GALLERY_FRAMES = {"turntable": 12}  # the middle frame: the turntable's side view; stills have frame 1
ZOOM = 4
CROP = (118, 68)  # source pixels of each crop (472 x 272 zoomed: two side by side in 960)

OLD_DEFAULTS = {
    "band_source": "lit_colour",  # bands of albedo x light
    "light_smoothing": 0,  # the old 4-px box blur is applied to the passes instead: old_light()
    "antialias": False,  # one-pixel lines
    "object_lines": False,
    "inner_hysteresis": 1.0,  # no hysteresis
}
OLD_SKETCH = {"layers": 20, "threshold": 0.15, "outer_lines": False, "inner_lines": False}

# Where the crops look, per scene: label -> (x, y) centre in the 960x540 picture.
CROPS = {
    "still_life": {
        "silhouette": (300, 330),
        "crease": (190, 420),
        "shadow edge": (880, 380),
        "textured surface": (480, 105),
    },
    "suzanne": {
        "silhouette": (225, 240),
        "crease": (400, 230),
        "shadow edge": (140, 385),
        "inner lines": (480, 330),
    },
    "turntable": {
        "silhouette": (200, 265),
        "crease": (315, 185),
        "shadow edge": (480, 455),
        "occlusion": (450, 350),
    },
}


def old_parameters(style: str):
    """The style as it was drawn before issue 7 (the parameters that still exist)."""
    import toon_core

    params = toon_core.PRESETS[style]
    names = {spec.name for spec in toon_core.parameter_specs(type(params))}
    changes = {k: v for k, v in OLD_DEFAULTS.items() if k in names}
    if style == "sketch":
        changes.update(OLD_SKETCH)
    return params.replace(**changes)


def old_light(passes, radius: int = 4):
    """The passes with the light the old defaults saw: its luminance box-blurred over the foreground.

    The old smoothing averaged the light's luminance over a (2r + 1)^2 box of foreground pixels,
    across silhouettes, creases and objects, and rescaled each pixel's raw light to it (so the
    hue stayed the raw light's).
    """
    from toon_core.colour import luminance

    fg = passes.foreground.astype(np.float64)
    lum = luminance(passes.light).astype(np.float64)

    def box(image):
        padded = np.pad(image, radius + 1)
        total = padded.cumsum(0).cumsum(1)
        size = 2 * radius + 1
        return (total[size:, size:] - total[:-size, size:] - total[size:, :-size] + total[:-size, :-size])[
            :image.shape[0], :image.shape[1]]

    blurred = np.divide(box(lum * fg), box(fg), out=np.zeros_like(lum), where=box(fg) > 0)
    ratio = np.divide(blurred, lum, out=np.ones_like(lum), where=lum > 0).astype(np.float32)
    return dataclasses.replace(passes, light=passes.light * ratio[..., None])


def render_sample_passes(folder: Path, *, scenes=SCENE_ORDER) -> dict[str, dict[str, Path]]:
    """{scene: {"before": exr, "after": exr}}: each sample scene rendered (or reused from ``folder``).

    before: the light passes not denoised (the batch default before issue 7);
    after: the batch defaults now.  Through scripts/batch_render.py, in this Python.
    """
    found: dict[str, dict[str, Path]] = {}
    for scene in scenes:
        blend = REPO / "blend_files" / f"{scene}.blend"
        frame = GALLERY_FRAMES.get(scene, 1)
        for kind, extra in (("before", ["--no-denoise-light"]), ("after", [])):
            target = folder / kind / f"{scene}_{frame:04d}.exr"
            if not target.exists():
                command = [sys.executable, str(REPO / "scripts" / "batch_render.py"), str(blend), "--style", "toon",
                           "--resolution", str(GALLERY_SIZE[0]), str(GALLERY_SIZE[1]), "--samples",
                           str(GALLERY_SAMPLES), "--frames", str(frame), "--keep-passes", str(folder / kind),
                           "-o", str(folder / kind / "images" / "frame_####_{style}.png"), *extra]
                made = subprocess.run(command, capture_output=True, text=True)
                if made.returncode != 0 or not target.exists():
                    raise OSError(f"rendering {blend.name} failed:\n{made.stdout}{made.stderr}")
            found.setdefault(scene, {})[kind] = target
    return found


def zoom(image: np.ndarray, centre: tuple[int, int], *, size=CROP, factor=ZOOM) -> np.ndarray:
    """The (size) crop of ``image`` around ``centre``, clamped inside, enlarged ``factor`` times (nearest)."""
    width, height = size
    x0 = int(np.clip(centre[0] - width // 2, 0, image.shape[1] - width))
    y0 = int(np.clip(centre[1] - height // 2, 0, image.shape[0] - height))
    crop = image[y0:y0 + height, x0:x0 + width]
    return np.repeat(np.repeat(crop, factor, axis=0), factor, axis=1)


def before_after_sheet(before: np.ndarray, after: np.ndarray, crops: dict[str, tuple[int, int]],
                       title: str) -> np.ndarray:
    """Before (left) and after (right): the whole pictures, and under each its crops zoomed, two a row."""
    pad, scale = 8, 2
    text = 7 * scale
    before, after = over_white(before), over_white(after)
    height, width = before.shape[:2]
    tile_width, tile_height = CROP[0] * ZOOM, CROP[1] * ZOOM
    per_row = max(1, (width + pad) // (tile_width + pad))
    crop_rows = -(-len(crops) // per_row)
    column_width = max(width, per_row * (tile_width + pad) - pad)
    sheet_height = pad + text + pad + text + pad + height + pad + crop_rows * (text + pad + tile_height + pad)
    sheet = np.ones((sheet_height, pad + 2 * (column_width + pad), 4), np.float32)
    draw_text(sheet, title, pad, pad, scale=scale)
    top = pad + text + pad
    for column, (label, picture) in enumerate((("before", before), ("after", after))):
        left = pad + column * (column_width + pad)
        draw_text(sheet, label, left, top, scale=scale)
        sheet[top + text + pad:top + text + pad + height, left:left + width, :3] = picture
        for index, (name, centre) in enumerate(crops.items()):
            row, slot = divmod(index, per_row)
            x = left + slot * (tile_width + pad)
            y = top + text + pad + height + pad + row * (text + pad + tile_height + pad)
            draw_text(sheet, f"{name} {ZOOM}x", x, y, scale=scale)
            sheet[y + text + pad:y + text + pad + tile_height, x:x + tile_width, :3] = zoom(picture, centre)
    return np.clip(sheet, 0.0, 1.0)


def make_docs(docs: Path, passes_folder: Path, *, styles=STYLES, scenes=SCENE_ORDER) -> list[Path]:
    """Render the sample scenes (or reuse ``passes_folder``) and write the gallery into ``docs``."""
    import toon_core

    styles = tuple(style for style in styles if style in toon_core.PRESETS)
    sources = render_sample_passes(passes_folder, scenes=scenes)
    docs.mkdir(parents=True, exist_ok=True)
    written, rows = [], {}
    for scene, kinds in sources.items():
        before_passes = old_light(toon_core.read_passes(kinds["before"]))
        after_passes = toon_core.read_passes(kinds["after"])
        after = toon_core.stylize_many(after_passes, {style: style for style in styles})
        before = toon_core.stylize_many(before_passes, {style: old_parameters(style) for style in styles})
        rows[scene] = after
        for style in styles:
            sheet = before_after_sheet(before[style], after[style], CROPS[scene], f"{scene} {style}")
            written.append(write_image(docs / f"before_after_{scene}_{style}.png", sheet))
    written.append(write_image(docs / "gallery.png", contact_sheet(rows, columns=styles)))
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", nargs="?", default=str(REPO / "out"), help="demo output folder (default: out/)")
    parser.add_argument("-o", "--output", help="sheet to write (default: FOLDER/gallery.png)")
    parser.add_argument("--cell-width", type=int, default=240, help="width of each picture (default: 240)")
    parser.add_argument("--docs", metavar="DIR", help="write the before/after gallery into DIR (renders the sample scenes)")
    parser.add_argument("--passes", metavar="DIR", help="with --docs: keep (and reuse) the rendered passes here")
    args = parser.parse_args(argv)
    if args.docs:
        try:
            if args.passes:
                paths = make_docs(Path(args.docs), Path(args.passes))
            else:
                with tempfile.TemporaryDirectory() as passes:
                    paths = make_docs(Path(args.docs), Path(passes))
        except (OSError, ValueError) as error:
            print(f"make_gallery.py: error: {error}", file=sys.stderr)
            return 2
        for path in paths:
            print(path)
        return 0
    folder = Path(args.folder)
    output = Path(args.output) if args.output else folder / "gallery.png"
    try:
        print(make_gallery(folder, output, cell_width=args.cell_width))
    except (OSError, ValueError) as error:
        print(f"make_gallery.py: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
