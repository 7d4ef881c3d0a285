"""Application handlers: stylize every frame an animation render writes (its light denoised first, as the panel says)."""

from __future__ import annotations

import bpy
import toon_core
from bpy.app.handlers import persistent

from . import pipeline, render_passes
from .properties import style_params


@persistent
def toon_stylize_written_frame(scene, *_args):
    """render_write: the frame's file exists; write its stylized twin beside it.

    With Denoise Light on, the frame's passes are kept and stylized when the
    animation render ends (:func:`toon_stylize_kept_frames`): the denoising
    renders, and no render may start inside a render.
    """
    settings = getattr(scene, "toon", None)
    if settings is None or not settings.stylize_animation:
        return
    try:
        if settings.denoise_light:
            pipeline.kept_frames().append(pipeline.keep_written_frame(scene))
            return
        written = pipeline.stylize_written_frame(scene, style_params(settings))
    except toon_core.ToonError as error:
        # A handler cannot report to the UI; -b -a users read the console.
        print(f"Toon Render: frame {scene.frame_current} not stylized: {error}")
    else:
        print(f"Toon Render: saved {written}")


@persistent
def toon_stylize_kept_frames(scene, *_args):
    """render_complete / render_cancel: denoise and stylize the frames the animation render kept."""
    if scene.name == render_passes.DENOISE_SCENE:  # the denoising's own render ending
        return
    kept = pipeline.kept_frames()
    while kept:
        frame = kept.pop(0)
        owner = bpy.data.scenes.get(frame.scene)
        try:
            if owner is None:
                raise toon_core.ToonError(f"the scene {frame.scene!r} is gone")
            written = pipeline.stylize_kept_frame(
                frame, style_params(owner.toon), denoise_light=owner.toon.denoise_light
            )
        except toon_core.ToonError as error:
            print(f"Toon Render: frame {frame.frame} not stylized: {error}")
            frame.passes.unlink(missing_ok=True)
        else:
            print(f"Toon Render: saved {written}")


HANDLERS = (
    ("render_write", toon_stylize_written_frame),
    ("render_complete", toon_stylize_kept_frames),
    ("render_cancel", toon_stylize_kept_frames),
)


def _remove(handler_list, function) -> None:
    # Match by name too: a reloaded module brings new function objects.
    for existing in list(handler_list):
        if existing is function or (
            getattr(existing, "__module__", None) == function.__module__
            and getattr(existing, "__qualname__", None) == function.__qualname__
        ):
            handler_list.remove(existing)


def register():
    for event, function in HANDLERS:
        handler_list = getattr(bpy.app.handlers, event)
        _remove(handler_list, function)
        handler_list.append(function)


def unregister():
    for event, function in HANDLERS:
        _remove(getattr(bpy.app.handlers, event), function)
