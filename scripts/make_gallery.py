#!/usr/bin/env python3
"""A contact sheet of stylised renders: one row per scene, one column per style.

    python scripts/make_gallery.py out/ -o out/gallery.png

reads ``out/<scene>/*_<style>.png`` (the middle frame of each scene, as
``scripts/demo.py`` writes them) and writes the sheet with the scene and style
names drawn in a small built-in bitmap font (NumPy only, no font files).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from toon_core.io.image_io import read_png, write_image  # noqa: E402

STYLES = ("toon", "debug", "sketch", "pen")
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
    sheet = contact_sheet(rows, cell_width=cell_width)
    output.parent.mkdir(parents=True, exist_ok=True)
    return write_image(output, sheet)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", nargs="?", default=str(REPO / "out"), help="demo output folder (default: out/)")
    parser.add_argument("-o", "--output", help="sheet to write (default: FOLDER/gallery.png)")
    parser.add_argument("--cell-width", type=int, default=240, help="width of each picture (default: 240)")
    args = parser.parse_args(argv)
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
