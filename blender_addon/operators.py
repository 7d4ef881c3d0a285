"""Operators: thin adapters that read the panel, call the core, report its errors."""

from __future__ import annotations

import warnings

import bpy
import toon_core

from . import pipeline, render_passes
from .registration import register_classes, unregister_classes
from .properties import style_params


def _cancel(operator, error: Exception) -> set[str]:
    operator.report({"ERROR"}, str(error))
    return {"CANCELLED"}


def _stylize_last(operator, scene, params):
    """``pipeline.stylize_last``, each distinct ToonWarning shown as a warning report."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", toon_core.ToonWarning)
        rgba = pipeline.stylize_last(scene, params)
    for message in dict.fromkeys(str(w.message) for w in caught if issubclass(w.category, toon_core.ToonWarning)):
        operator.report({"WARNING"}, message)
    return rgba


class TOON_OT_setup_passes(bpy.types.Operator):
    """Enable the render passes the Toon styles need on the active view layer"""

    bl_idname = "toon.setup_passes"
    bl_label = "Set Up Passes"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            turned_on = render_passes.enable_passes(context.scene, context.view_layer)
        except toon_core.ToonError as error:
            return _cancel(self, error)
        self.report({"INFO"}, f"Enabled: {', '.join(turned_on)}" if turned_on
                    else "The passes were already enabled")
        return {"FINISHED"}


class TOON_OT_render_stylized(bpy.types.Operator):
    """Render the current frame and show it stylized in the image "Toon Result\""""

    bl_idname = "toon.render_stylized"
    bl_label = "Render Stylized"

    def execute(self, context):
        scene = context.scene
        try:
            params = style_params(scene.toon)
            pipeline.render_passes_of(scene, context.view_layer)
            rgba = _stylize_last(self, scene, params)
            pipeline.show_result(rgba)
            saved = pipeline.save_result(scene, rgba) if scene.toon.save_result else None
        except toon_core.ToonError as error:
            return _cancel(self, error)
        self.report({"INFO"}, f"Stylized into {pipeline.RESULT_IMAGE!r}"
                    + (f", saved {saved}" if saved else ""))
        return {"FINISHED"}


class TOON_OT_restylize(bpy.types.Operator):
    """Apply the current parameters to the passes of the last Render Stylized, without rendering"""

    bl_idname = "toon.restylize"
    bl_label = "Restylize"

    def execute(self, context):
        scene = context.scene
        try:
            pipeline.show_result(_stylize_last(self, scene, style_params(scene.toon)))
        except toon_core.ToonError as error:
            return _cancel(self, error)
        return {"FINISHED"}


classes = (TOON_OT_setup_passes, TOON_OT_render_stylized, TOON_OT_restylize)


def register():
    register_classes(classes)


def unregister():
    unregister_classes(classes)
