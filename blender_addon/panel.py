"""Properties ▸ Render ▸ Toon."""

from __future__ import annotations

import bpy
import toon_core

from . import pipeline
from .registration import register_classes, unregister_classes
from .properties import params_group


class TOON_PT_render(bpy.types.Panel):
    bl_label = "Toon"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"

    def draw(self, context):
        settings = context.scene.toon
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False

        layout.prop(settings, "style")
        group = params_group(settings)
        column = layout.column(align=True)
        for spec in toon_core.parameter_specs(type(toon_core.PRESETS[settings.style])):
            column.prop(group, spec.name)

        layout.separator()
        layout.operator("toon.setup_passes", icon="RENDERLAYERS")
        layout.prop(settings, "denoise_light")
        layout.prop(settings, "supersample")
        row = layout.row(align=True)
        row.operator("toon.render_stylized", icon="RENDER_STILL")
        restylize = row.row(align=True)
        restylize.enabled = pipeline.last_passes(context.scene) is not None
        restylize.operator("toon.restylize", icon="FILE_REFRESH")
        layout.prop(settings, "save_result")
        layout.prop(settings, "stylize_animation")
        kernels, why = kernels_in_use()
        row = layout.row()
        row.label(text=f"Kernels: {kernels}", icon="CHECKMARK" if why is None else "INFO")
        if why is not None:
            layout.label(text=why)


def kernels_in_use() -> tuple[str, str | None]:
    """What the panel says about the backend: ("compiled (Numba)", None) or ("NumPy", why).

    ``toon_core.backend()`` imports Numba the first time (once per session).
    """
    import os

    from toon_core import backends

    if toon_core.backend() == "numba":
        return "compiled (Numba)", None
    if os.environ.get(backends.BACKEND_VARIABLE, "").strip().lower() == "numpy":
        return "NumPy", f"{backends.BACKEND_VARIABLE}=numpy"
    return "NumPy", backends.numba_problem() or "the compiled kernels are off"


classes = (TOON_PT_render,)


def register():
    register_classes(classes)


def unregister():
    unregister_classes(classes)
