"""The steps the operators, the update callbacks and the handlers share.

Render -> passes EXR -> ``toon_core.stylize`` -> the "Toon Result" image or a PNG.
Nothing is kept in module globals: the last render's passes are a multilayer
EXR in this Blender session's temporary folder (``bpy.app.tempdir``, deleted
when Blender quits), and its path is stored on the scene (``scene.toon.last_passes``).
A saved .blend reopened in a new session points to a file that is gone, so
Restylize asks for a render instead of showing a stale one.

The decoded ``toon_core.Passes`` of the last frame are kept in memory in a
:class:`PassesCache` between Restylize clicks and parameter changes: each of
them stylizes without reading the EXR again.  The cache belongs to the
WindowManager type (an attribute set by :func:`register`, deleted by
:func:`unregister`): it lives as long as the extension is enabled, is never
written to a .blend, and is keyed by the file's path, inode, size and
modification time, so passes that another render or another frame replaced
are read afresh; a new Render Stylized also drops the old frame's passes
before rendering (a 1080p frame's are ~250 MB).
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import warnings
from pathlib import Path
from typing import NamedTuple

import bpy
import numpy as np
import toon_core
from toon_core.styles import resample

from . import render_passes

RESULT_IMAGE = "Toon Result"
STYLIZED_SUFFIX = "_toon"
CACHE_ATTRIBUTE = "toon_passes_cache"
KEPT_ATTRIBUTE = "toon_kept_frames"


class NoRenderError(toon_core.ToonError):
    """Restylize was asked for before any Render Stylized in this session."""


def _session_file(scene, kind: str) -> Path:
    """A file in this session's temporary folder, one per scene and kind."""
    folder = Path(bpy.app.tempdir or tempfile.gettempdir())
    key = hashlib.sha1(scene.name.encode()).hexdigest()[:12]
    return folder / f"toon_{kind}_{key}.exr"


def last_passes(scene) -> Path | None:
    """The passes EXR of the scene's last Render Stylized, or None if there is none (any more)."""
    path = scene.toon.last_passes
    return Path(path) if path and os.path.isfile(path) else None


def render_passes_of(scene, view_layer) -> Path:
    """Render the current frame's passes and keep them as the scene's last render.

    The panel's render options apply: ``scene.toon.denoise_light`` (OpenImageDenoise
    of the diffuse light passes) and ``scene.toon.supersample`` (N x the
    resolution; remembered as ``scene.toon.last_supersample`` for stylizing).
    The render goes to a scratch file first; ``scene.toon.last_passes`` changes
    only once a complete file exists.  The user's render settings are restored
    by ``render_passes`` (also on failure).
    """
    settings = scene.toon
    scratch = _session_file(scene, "rendering")
    _cache_forget()  # the frame being replaced: its memory back before the render needs it
    render_passes.render_frame_passes(
        scene, scratch, view_layer=view_layer,
        denoise_light=settings.denoise_light, supersample=settings.supersample,
    )
    final = _session_file(scene, "passes")
    os.replace(scratch, final)
    settings.last_passes = str(final)
    settings.last_supersample = settings.supersample
    return final


class PassesCache:
    """The decoded passes of the last EXR read (one file: a frame is ~100 MB at 1080p)."""

    def __init__(self) -> None:
        self._key = None
        self._passes = None
        self.reads = 0  # files decoded so far (what the tests count)

    def forget(self) -> None:
        """Drop the passes held (a new render replaces them)."""
        self._key, self._passes = None, None

    def read(self, path) -> toon_core.Passes:
        stat = os.stat(path)
        key = (os.fspath(path), stat.st_ino, stat.st_mtime_ns, stat.st_size)  # os.replace: new inode
        if key != self._key:
            self._key, self._passes = None, None  # never keep stale passes after a failed read
            self._passes = toon_core.read_passes(path)
            self._key = key
            self.reads += 1
        return self._passes


def _cache_forget() -> None:
    cache = getattr(bpy.types.WindowManager, CACHE_ATTRIBUTE, None)
    if cache is not None:
        cache.forget()


def read_passes(path) -> toon_core.Passes:
    """``toon_core.read_passes`` through the extension's cache (direct when not registered)."""
    cache = getattr(bpy.types.WindowManager, CACHE_ATTRIBUTE, None)
    return cache.read(path) if cache is not None else toon_core.read_passes(path)


def stylize_file(path, params: toon_core.StyleParams, *, supersample: int = 1) -> np.ndarray:
    """(H, W, 4) display-referred RGBA of the passes in ``path``, row 0 at the top.

    ``supersample`` N: the passes are N x the output size; they are stylized
    with widths in pixels scaled by N and filtered down by N.
    """
    passes = read_passes(path)
    if supersample <= 1:
        return toon_core.stylize(passes, params)
    rgba = toon_core.stylize(passes, resample.supersampled_params(params, supersample))
    return resample.downsample(rgba, supersample)


def stylize_last(scene, params: toon_core.StyleParams) -> np.ndarray:
    path = last_passes(scene)
    if path is None:
        raise NoRenderError(
            "Restylize needs a render to work from: click Render Stylized first "
            "(after that, Restylize reuses its passes without rendering again)"
        )
    rgba = stylize_file(path, params, supersample=max(1, scene.toon.last_supersample))
    percent = scene.render.resolution_percentage / 100
    width, height = int(scene.render.resolution_x * percent), int(scene.render.resolution_y * percent)
    if rgba.shape[:2] != (height, width):
        warnings.warn(toon_core.ToonWarning(
            f"these passes are from a {rgba.shape[1]}x{rgba.shape[0]} render, and the scene now renders at "
            f"{width}x{height}: click Render Stylized to render them again"))
    return rgba


def show_result(rgba: np.ndarray):
    """Put ``rgba`` into the image "Toon Result" (created or resized as needed) and return it.

    An 8-bit image in the sRGB colour space, so the display-referred values of
    the core show unchanged; bpy pixels run bottom-up, hence the row flip.
    """
    height, width = rgba.shape[:2]
    image = bpy.data.images.get(RESULT_IMAGE)
    if image is not None and (image.is_float or image.source != "GENERATED"):
        bpy.data.images.remove(image)
        image = None
    if image is None:
        image = bpy.data.images.new(RESULT_IMAGE, width, height, alpha=True, float_buffer=False)
    elif tuple(image.size) != (width, height):
        # Regenerates the buffer at the new size (scale() would be undone by the next regeneration).
        image.generated_width, image.generated_height = width, height
    # Changing the colour space regenerates a generated image: only when needed, before the pixels.
    if image.colorspace_settings.name != "sRGB":
        image.colorspace_settings.name = "sRGB"
    image.pixels.foreach_set(np.ascontiguousarray(rgba[::-1], dtype=np.float32).ravel())
    image.update()
    _show_in_image_editors(image)
    return image


def _show_in_image_editors(image) -> None:
    """Image Editors that show nothing (or this image) show the result; redraw them."""
    window_manager = bpy.context.window_manager
    for window in getattr(window_manager, "windows", ()):
        for area in window.screen.areas:
            if area.type != "IMAGE_EDITOR":
                continue
            space = area.spaces.active
            if space.image is None:
                space.image = image
            if space.image == image:
                area.tag_redraw()


def stylized_frame_path(scene, frame: int) -> Path:
    """Where a stylized frame goes: beside the frame Blender writes, ``<name>_toon.png``.

    ``//out/shot_####`` -> ``out/shot_0007_toon.png`` for frame 7; for movie
    output, ``<folder>/<name>_toon_0007.png`` in the movie's folder.
    """
    written = Path(bpy.path.abspath(scene.render.frame_path(frame=frame)))
    # Drop a file extension (".png", ".exr"), not the end of a dotted name ("shot.v2_0007").
    stem = written.stem if re.fullmatch(r"\.[A-Za-z]{2,4}", written.suffix) else written.name
    if scene.render.is_movie_format:
        return written.with_name(f"{stem}{STYLIZED_SUFFIX}_{frame:04d}.png")
    return written.with_name(f"{stem}{STYLIZED_SUFFIX}.png")


def save_result(scene, rgba: np.ndarray) -> Path:
    """Write the stylized current frame beside the render output (folders created as Blender does)."""
    path = stylized_frame_path(scene, scene.frame_current)
    _make_folder(path.parent)
    return toon_core.write_image(path, rgba)


def _make_folder(folder: Path) -> None:
    """Create ``folder`` (and its parents); a ToonError saying why it cannot be, not an OSError."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        blocker = next((p for p in (folder, *folder.parents) if p.exists() and not p.is_dir()), None)
        why = f"{blocker} is a file, not a folder" if blocker else (error.strerror or str(error))
        raise toon_core.ToonError(f"cannot save the stylized image: cannot create the folder {folder} ({why}); "
                                  "change the output path (Output Properties ▸ Output)") from None


def stylize_written_frame(scene, params: toon_core.StyleParams) -> Path:
    """During an animation render: stylize the frame just written, save it beside the output."""
    scratch = render_passes.save_render_result_passes(scene, _session_file(scene, "frame"))
    try:
        rgba = toon_core.stylize(toon_core.read_passes(scratch), params)  # once: no caching
    finally:
        scratch.unlink(missing_ok=True)
    return save_result(scene, rgba)


class KeptFrame(NamedTuple):
    """A frame of an animation render whose stylizing waits for the render to end."""

    scene: str
    frame: int
    passes: Path
    target: Path


def keep_written_frame(scene) -> KeptFrame:
    """During an animation render: save the frame's passes for :func:`stylize_kept_frame` later.

    The light denoising renders a compositor-only scene, and no render can
    start inside a render (it would end the animation), so frames whose light
    is denoised are stylized once the animation render is complete.
    """
    frame = scene.frame_current
    passes = render_passes.save_render_result_passes(scene, _session_file(scene, f"frame_{frame:06d}"))
    return KeptFrame(scene.name, frame, passes, stylized_frame_path(scene, frame))


def stylize_kept_frame(kept: KeptFrame, params: toon_core.StyleParams, *, denoise_light: bool = True) -> Path:
    """Denoise a kept frame's light (if asked), stylize it, save it where its frame goes; the passes go."""
    try:
        if denoise_light:
            render_passes.denoise_light_passes(kept.passes)
        rgba = toon_core.stylize(toon_core.read_passes(kept.passes), params)
    finally:
        kept.passes.unlink(missing_ok=True)
    _make_folder(kept.target.parent)
    return toon_core.write_image(kept.target, rgba)


def kept_frames() -> list[KeptFrame]:
    """The frames waiting for their animation render to end (empty when the extension is off)."""
    return getattr(bpy.types.WindowManager, KEPT_ATTRIBUTE, [])


def restylize_quietly(scene, params_of) -> None:
    """Restylize the last render if there is one; for property update callbacks.

    Update callbacks cannot report to the user, so a core error is printed and
    the image keeps its previous state; the Restylize button reports it.
    """
    if last_passes(scene) is None:
        return
    try:
        show_result(stylize_last(scene, params_of()))
    except toon_core.ToonError as error:
        print(f"Toon Render: could not restylize: {error}")


def register():
    setattr(bpy.types.WindowManager, CACHE_ATTRIBUTE, PassesCache())
    setattr(bpy.types.WindowManager, KEPT_ATTRIBUTE, [])


def unregister():
    for attribute in (CACHE_ATTRIBUTE, KEPT_ATTRIBUTE):
        if attribute in vars(bpy.types.WindowManager):
            delattr(bpy.types.WindowManager, attribute)
