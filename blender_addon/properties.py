"""Scene properties, generated from toon_core's style dataclasses.

Every preset in ``toon_core.PRESETS`` gets one PropertyGroup whose properties are
the fields of the preset's dataclass (``toon_core.parameter_specs``), with the
preset's values as defaults.  A parameter added to the core therefore appears in
the panel with no edit here.  The groups hang off ``scene.toon`` as
``params_<preset>``; :func:`style_params` turns them back into the core's
validated ``StyleParams``.
"""

from __future__ import annotations

import bpy
import toon_core
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from . import pipeline, render_passes
from .registration import register_classes, unregister_classes


def _restylize_on_change(self, context):
    """Update callback: a changed parameter restylizes the last render (no new render)."""
    scene = self.id_data
    pipeline.restylize_quietly(scene, lambda: style_params(scene.toon))


def _rna_property(spec, default):
    """The bpy property for one core ``ParameterSpec``."""
    common = {"name": spec.label, "description": spec.help, "default": default,
              "update": _restylize_on_change}
    if spec.kind == "bool":
        return BoolProperty(**common)
    if spec.kind == "int":
        return IntProperty(min=int(spec.minimum), max=int(spec.maximum), **common)
    if spec.kind == "float":
        return FloatProperty(min=spec.minimum, max=spec.maximum, precision=3, step=1, **common)
    if spec.kind == "choice":
        items = [(c, c.replace("_", " ").title(), "") for c in spec.choices]
        return EnumProperty(items=items, **common)
    raise TypeError(f"toon_core parameter {spec.name!r} has unknown kind {spec.kind!r}")


def group_attribute(preset_name: str) -> str:
    """Where a preset's parameters live on ``scene.toon``."""
    return f"params_{preset_name}"


def _params_group(preset_name: str, preset: toon_core.StyleParams) -> type:
    annotations = {
        spec.name: _rna_property(spec, getattr(preset, spec.name))
        for spec in toon_core.parameter_specs(type(preset))
    }
    return type(f"TOON_PG_{preset_name}", (bpy.types.PropertyGroup,), {
        "__annotations__": annotations,
        "__doc__": f"Parameters of the {preset_name!r} style ({type(preset).__name__})",
    })


def _settings_group(param_groups: dict[str, type]) -> type:
    presets = toon_core.PRESETS
    annotations = {
        "style": EnumProperty(
            name="Style",
            description="The toon_core preset that styles the render",
            items=[(name, name.title(), (type(p).__doc__ or "").strip().split("\n")[0])
                   for name, p in presets.items()],
            update=_restylize_on_change,
        ),
        **{group_attribute(name): PointerProperty(type=cls) for name, cls in param_groups.items()},
        "save_result": BoolProperty(
            name="Save Result",
            description="Render Stylized also writes the stylized frame beside the render "
                        "output, named like the output with '_toon.png'",
            default=False,
        ),
        "stylize_animation": BoolProperty(
            name="Stylize Animation Renders",
            description="Render Animation also writes a stylized PNG beside every frame it "
                        "saves, with the same frame number (needs the passes: Set Up Passes)",
            default=False,
        ),
        "denoise_light": BoolProperty(
            name="Denoise Light",
            description="Denoise the diffuse light passes with OpenImageDenoise (the compositor's "
                        "Denoise node, guided by the albedo and normal passes) before stylizing: "
                        "clean bands at few samples",
            default=True,
        ),
        "supersample": IntProperty(
            name="Supersample",
            description="Render the passes at this many times the resolution (with the samples "
                        "divided by its square), stylize with line widths scaled to match and filter "
                        "down to the output size. At 2 the render with the light denoised costs about "
                        "1.5x and stylizing several times as much: denoising and styles work on 4x "
                        "the pixels",
            default=1,
            min=1,
            max=render_passes.MAX_SUPERSAMPLE,
        ),
        "last_supersample": IntProperty(
            name="Last Supersample",
            description="The supersampling of the last Render Stylized's passes",
            default=1,
            min=1,
            options={"HIDDEN"},
        ),
        "last_passes": StringProperty(
            name="Last Passes",
            description="Multilayer EXR of the last Render Stylized, in this session's "
                        "temporary folder; Restylize reads it instead of rendering again",
            subtype="FILE_PATH",
            options={"HIDDEN"},
        ),
    }
    return type("TOON_PG_settings", (bpy.types.PropertyGroup,), {
        "__annotations__": annotations,
        "__doc__": "Toon Render settings of a scene",
    })


def _build_classes() -> tuple[type, ...]:
    groups = {name: _params_group(name, p) for name, p in toon_core.PRESETS.items()}
    return (*groups.values(), _settings_group(groups))


# Derived once from toon_core at import: constants, not state.
classes = _build_classes()


def params_group(settings, preset_name: str | None = None):
    """The PropertyGroup holding a preset's parameters (the selected style by default)."""
    return getattr(settings, group_attribute(preset_name or settings.style))


def style_params(settings) -> toon_core.StyleParams:
    """The validated core parameters the panel currently describes."""
    preset = toon_core.PRESETS[settings.style]
    group = params_group(settings)
    return preset.replace(**{
        spec.name: getattr(group, spec.name) for spec in toon_core.parameter_specs(type(preset))
    })


def register():
    register_classes(classes)
    bpy.types.Scene.toon = PointerProperty(type=classes[-1])


def unregister():
    if hasattr(bpy.types.Scene, "toon"):
        del bpy.types.Scene.toon
    unregister_classes(classes)
