"""Application handlers: stylise every frame an animation render writes."""

from __future__ import annotations

import bpy
import toon_core
from bpy.app.handlers import persistent

from . import pipeline
from .properties import style_params


@persistent
def toon_stylize_written_frame(scene, *_args):
    """render_write: the frame's file exists; write its stylised twin beside it."""
    settings = getattr(scene, "toon", None)
    if settings is None or not settings.stylize_animation:
        return
    try:
        written = pipeline.stylize_written_frame(scene, style_params(settings))
    except toon_core.ToonError as error:
        # A handler cannot report to the UI; -b -a users read the console.
        print(f"Toon Render: frame {scene.frame_current} not stylised: {error}")
    else:
        print(f"Toon Render: saved {written}")


HANDLERS = (("render_write", toon_stylize_written_frame),)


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
