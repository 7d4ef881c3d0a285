"""Style parameters: one frozen dataclass per style, validated on construction.

These classes are the single definition of every style parameter.  The command
line flags (:mod:`toon_core.cli`), the Blender add-on's properties and the
presets are all derived from them through :func:`parameter_specs`, so adding a
field here makes it appear everywhere.

Intensities and thresholds on intensity are display-referred (sRGB-encoded
luminance in [0, 1]), the scale an artist sees in a picture.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import InitVar, dataclass, field
from typing import Any, ClassVar

from ..errors import ParameterError

SHADING_MODES = ("auto", "scene", "headlight", "flat")
DEPTH_THRESHOLD_MODES = ("relative", "absolute")
COLOUR_MODES = ("value", "channels")
PEN_CURVES = ("square", "linear")
BAND_SOURCES = ("light", "lit_colour")


def _param(default: Any, help: str, *, minimum=None, maximum=None, choices=None):
    """A dataclass field carrying what the CLI and the add-on need to expose it."""
    return field(
        default=default,
        metadata={"help": help, "min": minimum, "max": maximum, "choices": choices},
    )


@dataclass(frozen=True)
class ParameterSpec:
    """How one parameter looks from the outside: enough to build a flag or a property."""

    name: str
    kind: str  # "bool", "int", "float" or "choice"
    default: Any
    help: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None

    @property
    def label(self) -> str:
        """A human label: ``normal_threshold`` -> ``Normal Threshold``."""
        return self.name.replace("_", " ").title()


@dataclass(frozen=True, kw_only=True)
class StyleParams:
    """Parameters every style shares.  Not used directly: see the subclasses."""

    style: ClassVar[str] = ""

    shading: str = _param(
        "auto",
        "Where the light comes from: scene (albedo x the diffuse light passes), "
        "headlight (Lambert with the light at the camera), flat (albedo alone), "
        "auto (scene if light passes exist, else headlight if the camera is known).",
        choices=SHADING_MODES,
    )
    line_width: int = _param(1, "Width of every line, in pixels.", minimum=1, maximum=32)
    transparent: bool = _param(False, "Transparent background instead of white.")
    outer_lines: bool = _param(True, "Draw outer lines where depth jumps and around silhouettes.")
    inner_lines: bool = _param(True, "Draw inner lines where the surface normal turns sharply.")
    depth_threshold: float = _param(
        0.02,
        "Smallest depth jump that draws an outer line: a fraction of the depth "
        "(relative mode) or scene units (absolute mode).",
        minimum=0.0,
        maximum=1e9,
    )
    depth_threshold_mode: str = _param(
        "relative", "How depth_threshold is measured.", choices=DEPTH_THRESHOLD_MODES
    )
    normal_threshold: float = _param(
        0.8,
        "Inner line where the cosine between neighbouring normals falls below "
        "this (0.8 is about 37 degrees).",
        minimum=-1.0,
        maximum=1.0,
    )
    antialias: bool = _param(
        True,
        "Anti-aliased lines, silhouettes and toon band edges: fractional coverage instead of "
        "whole pixels (off: the original's one-pixel lines and hard band steps).",
    )
    inner_hysteresis: float = _param(
        0.6,
        "Inner lines, once started where the normal turns past normal_threshold, continue "
        "through connected pixels turning at least this fraction of that angle "
        "(hysteresis, as in Canny; 1 turns it off).",
        minimum=0.05,
        maximum=1.0,
    )
    object_lines: bool = _param(
        True, "Draw outer lines where the object changes between neighbouring pixels (object_id pass)."
    )
    material_lines: bool = _param(
        False, "Draw outer lines where the material changes between neighbouring pixels (material_id pass)."
    )
    light_smoothing: int = _param(
        4,
        "Smooth the diffuse light passes over this radius in pixels before shading, "
        "to hide path-tracing noise; the smoothing stops at silhouettes, depth jumps, "
        "creases and object boundaries (scene shading only; 0 turns it off). Renders "
        "through the add-on denoise the light first; raise it for noisy renders from elsewhere.",
        minimum=0,
        maximum=16,
    )
    normal_angle: InitVar[float | None] = None

    def __post_init__(self, normal_angle: float | None) -> None:
        if normal_angle is not None:
            if not isinstance(normal_angle, (int, float)) or not 0.0 <= normal_angle <= 180.0:
                raise ParameterError(
                    f"{self.style}: normal_angle must be a number of degrees in [0, 180], "
                    f"got {normal_angle!r}"
                )
            object.__setattr__(self, "normal_threshold", math.cos(math.radians(normal_angle)))
        for spec in parameter_specs(type(self)):
            object.__setattr__(self, spec.name, _checked(self.style, spec, getattr(self, spec.name)))

    def replace(self, **changes: Any) -> "StyleParams":
        """A copy with some parameters changed (validated again)."""
        unknown = set(changes) - {s.name for s in parameter_specs(type(self))} - {"normal_angle"}
        if unknown:
            valid = ", ".join(s.name for s in parameter_specs(type(self)))
            raise ParameterError(
                f"{self.style}: unknown parameter(s) {', '.join(sorted(unknown))}; valid: {valid}"
            )
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return {spec.name: getattr(self, spec.name) for spec in parameter_specs(type(self))}


@dataclass(frozen=True, kw_only=True)
class ToonParams(StyleParams):
    """Toon: shading quantised into ``layers`` flat bands, then outer and inner lines."""

    style: ClassVar[str] = "toon"

    layers: int = _param(5, "Number of bands the intensity is quantised into.", minimum=1, maximum=256)
    colour_mode: str = _param(
        "value",
        "value: quantise the intensity and keep the hue; channels: quantise R, G "
        "and B separately (the original shader's look).",
        choices=COLOUR_MODES,
    )
    band_source: str = _param(
        "light",
        "light: the bands quantise the light (the diffuse light passes, or n.v for "
        "headlight) and the surface colour multiplies the banded light, so textures "
        "keep their detail; lit_colour: the bands quantise albedo x light (the original "
        "shader). Flat shading bands the albedo's own intensity either way.",
        choices=BAND_SOURCES,
    )
    band_cleanup: int = _param(
        1,
        "Passes of a 3x3 majority vote between two neighbouring bands of the light: removes "
        "specks and one-pixel slivers of a band and smooths ragged band edges, leaving straight "
        "edges where they are (band_source light only: texture is never cleaned; 0: the bands "
        "exactly as quantised, as the original shader drew them).",
        minimum=0,
        maximum=8,
    )
    inner_line_darkness: float = _param(
        0.3, "Inner lines are the toon colour times this.", minimum=0.0, maximum=1.0
    )
    debug: bool = _param(False, "Paint outer lines pure red and inner lines pure green.")


@dataclass(frozen=True, kw_only=True)
class SketchParams(ToonParams):
    """Sketch: black ink on white wherever the toon colour changes."""

    style: ClassVar[str] = "sketch"

    layers: int = _param(8, "Number of toon bands the sketch traces.", minimum=1, maximum=256)
    outer_lines: bool = _param(True, "Trace the toon's outer lines too.")
    inner_lines: bool = _param(True, "Trace the toon's inner lines too.")
    threshold: float = _param(
        0.1,
        "Ink where the RGB distance to a 4-neighbour exceeds this (0.1 picks up every "
        "band step of 8 bands on the sample scenes: their smallest steps are about 0.11).",
        minimum=0.0,
        maximum=2.0,
    )


@dataclass(frozen=True, kw_only=True)
class PenParams(StyleParams):
    """Pen and ink: hatching lines of one width, closer in darker areas, none near white."""

    style: ClassVar[str] = "pen"

    layers: int = _param(50, "Number of hatching bands over the whole intensity range.", minimum=1, maximum=1000)
    white_threshold: float = _param(
        0.8, "Intensities at or above this stay blank (white).", minimum=0.0, maximum=1.0
    )
    break_threshold: float = _param(
        0.5,
        "A line pixel needs a neighbour brighter by more than this fraction of "
        "its own value: lines break in highlights.",
        minimum=0.0,
        maximum=100.0,
    )
    curve: str = _param(
        "square",
        "square: lines get closer as the shade darkens; linear: even spacing (the original shader).",
        choices=PEN_CURVES,
    )
    inner_lines: bool = _param(False, "Draw inner lines where the surface normal turns sharply.")


def parameter_specs(cls: type[StyleParams]) -> tuple[ParameterSpec, ...]:
    """The public parameters of a style class, in declaration order."""
    return tuple(_spec(f) for f in dataclasses.fields(cls))


def preset(name: str, **overrides: Any) -> StyleParams:
    """The named preset, with ``overrides`` applied: ``preset("pen", layers=60)``."""
    try:
        base = PRESETS[name]
    except KeyError:
        raise ParameterError(
            f"unknown style {name!r}; valid styles: {', '.join(PRESETS)}"
        ) from None
    return base.replace(**overrides) if overrides else base


def _spec(f: dataclasses.Field) -> ParameterSpec:
    meta = f.metadata
    if meta.get("choices"):
        kind = "choice"
    else:
        kind = {bool: "bool", int: "int", float: "float"}[type(f.default)]
    return ParameterSpec(
        name=f.name,
        kind=kind,
        default=f.default,
        help=meta.get("help", ""),
        minimum=meta.get("min"),
        maximum=meta.get("max"),
        choices=meta.get("choices"),
    )


def _checked(style: str, spec: ParameterSpec, value: Any) -> Any:
    where = f"{style}: {spec.name}"
    if spec.kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{where} must be true or false, got {value!r}")
        return value
    if spec.kind == "choice":
        if value not in spec.choices:
            raise ParameterError(f"{where} must be one of {', '.join(spec.choices)}, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):  # NumPy numbers are Real too
        raise ParameterError(f"{where} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{where} must be a finite number in [{spec.minimum:g}, {spec.maximum:g}], got {value!r}")
    if spec.kind == "int":
        if value != int(value):
            raise ParameterError(f"{where} must be a whole number, got {value!r}")
        value = int(value)
    else:
        value = float(value)
    if not (spec.minimum <= value <= spec.maximum):  # also rejects NaN
        raise ParameterError(
            f"{where} must be in [{spec.minimum:g}, {spec.maximum:g}], got {value!r}"
        )
    return value


STYLE_CLASSES: dict[str, type[StyleParams]] = {
    cls.style: cls for cls in (ToonParams, SketchParams, PenParams)
}

PRESETS: dict[str, StyleParams] = {
    "toon": ToonParams(),
    "debug": ToonParams(debug=True),
    "sketch": SketchParams(),
    "pen": PenParams(),
}


HATCH_ANCHORS = ("surface", "screen")


@dataclass(frozen=True, kw_only=True)
class HatchParams(StyleParams):
    """Hatch: pen-and-ink strokes whose density follows the tone, cross-hatched in the darks."""

    style: ClassVar[str] = "hatch"

    spacing: float = _param(
        7.0,
        "Distance between parallel strokes on screen, in pixels, at line_width 1 (it scales "
        "with line_width, so wider lines make a coarser hatching of the same tone).",
        minimum=2.0, maximum=64.0,
    )
    angle: float = _param(
        45.0, "Angle of the first strokes, degrees counter-clockwise from horizontal: on screen (anchor screen), "
        "on every face seen head-on (anchor surface: the strokes are fixed on the surfaces, in the world).",
        minimum=-180.0, maximum=180.0,
    )
    white_threshold: float = _param(
        0.8, "Intensities at or above this stay blank (paper).", minimum=0.0, maximum=1.0
    )
    cross_level_1: float = _param(
        0.55, "Below this intensity a second direction of strokes crosses the first at 90 degrees.",
        minimum=0.0, maximum=1.0,
    )
    cross_level_2: float = _param(
        0.3, "Below this intensity a third direction is added, at 45 degrees to both.",
        minimum=0.0, maximum=1.0,
    )
    albedo_tone: bool = _param(
        True, "The tone is the light times the surface colour's intensity (off: the light alone)."
    )
    anchor: str = _param(
        "surface",
        "surface: strokes stay on the surfaces when the camera moves (needs the camera: "
        "worldToCamera and worldToNDC in the EXR; screen space without them); "
        "screen: strokes fixed to the picture.",
        choices=HATCH_ANCHORS,
    )
    contours: bool = _param(False, "Also draw the pen style's band contours on top.")
    ink_r: float = _param(0.0, "Ink colour, red (display-referred).", minimum=0.0, maximum=1.0)
    ink_g: float = _param(0.0, "Ink colour, green (display-referred).", minimum=0.0, maximum=1.0)
    ink_b: float = _param(0.0, "Ink colour, blue (display-referred).", minimum=0.0, maximum=1.0)
    paper_r: float = _param(1.0, "Paper colour, red (display-referred).", minimum=0.0, maximum=1.0)
    paper_g: float = _param(1.0, "Paper colour, green (display-referred).", minimum=0.0, maximum=1.0)
    paper_b: float = _param(1.0, "Paper colour, blue (display-referred).", minimum=0.0, maximum=1.0)

    @property
    def ink_colour(self) -> tuple[float, float, float]:
        return (self.ink_r, self.ink_g, self.ink_b)

    @property
    def paper_colour(self) -> tuple[float, float, float]:
        return (self.paper_r, self.paper_g, self.paper_b)


STYLE_CLASSES[HatchParams.style] = HatchParams
PRESETS["hatch"] = HatchParams()
