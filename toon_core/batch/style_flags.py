"""Style flags for a command line, built from the parameter dataclasses.

Used by ``toon-core stylize`` and by the batch render command
(``blender_addon``'s parser): neither writes a parameter out by hand.

    parser = argparse.ArgumentParser()
    add_style_arguments(parser)            # --style, one flag per parameter, --param
    args = parser.parse_args(["--style", "toon,pen", "--layers", "6"])
    styles = style_params_from_args(args)  # {"toon": ToonParams(...), "pen": PenParams(...)}
"""

from __future__ import annotations

import argparse
import math
import re
from typing import Any

from ..errors import ParameterError
from ..styles.params import PRESETS, STYLE_CLASSES, ParameterSpec, StyleParams, parameter_specs

__all__ = ["add_style_arguments", "all_parameter_specs", "parse_param", "style_params_from_args"]


def positive_int(text: str) -> int:
    """argparse type for a whole number of at least 1 (``--jobs``, ``--samples``, ``--resolution``)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number of at least 1, got {value}")
    return value


def all_parameter_specs() -> dict[str, ParameterSpec]:
    """Every parameter of every style, by name (the first declaration's help text wins)."""
    specs: dict[str, ParameterSpec] = {}
    for cls in STYLE_CLASSES.values():
        for spec in parameter_specs(cls):
            specs.setdefault(spec.name, spec)
    return specs


def _styles_having(name: str) -> list[str]:
    return [style for style, params in PRESETS.items() if hasattr(params, name)]


def add_style_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--style``, one flag per style parameter, and ``--param`` to ``parser``.

    Each parameter flag (``--layers 8``, ``--normal-threshold 30deg``,
    ``--no-inner-lines``) has ``default=None`` (so "not given" is visible) and
    applies to every requested style that has the parameter; ``--param
    STYLE.NAME=VALUE`` (repeatable) sets one style's parameter alone.  Read the
    result with :func:`style_params_from_args`.
    """
    parser.add_argument(
        "--style",
        default="toon",
        help=f"comma-separated styles to make, from: {', '.join(PRESETS)} (default: toon)",
    )
    group = parser.add_argument_group(
        "style parameters",
        "Each applies to every requested style that has it; defaults come from each style's preset "
        "(see 'toon-core presets'). Intensities are display-referred (sRGB) in [0, 1].",
    )
    for spec in all_parameter_specs().values():
        flag = "--" + spec.name.replace("_", "-")
        owners = _styles_having(spec.name)
        defaults = {style: getattr(PRESETS[style], spec.name) for style in owners}
        if len(set(map(str, defaults.values()))) > 1:
            suffix = " Defaults: " + ", ".join(f"{style} {value}" for style, value in defaults.items()) + "."
        else:
            suffix = "" if len(owners) == len(PRESETS) else f" [{', '.join(owners)}]"
        help_text = spec.help.replace("%", "%%") + suffix
        if spec.name == "normal_threshold":
            help_text += " Or an angle in [0, 180] degrees: 37deg."
        if spec.kind == "bool":
            group.add_argument(flag, dest=spec.name, action=argparse.BooleanOptionalAction,
                               default=None, help=help_text)
        elif spec.kind == "choice":
            group.add_argument(flag, dest=spec.name, choices=spec.choices, default=None, help=help_text)
        else:
            ranges = {(s.minimum, s.maximum) for cls in STYLE_CLASSES.values()
                      for s in parameter_specs(cls) if s.name == spec.name}
            bounds = f" Range [{spec.minimum:g}, {spec.maximum:g}]." if len(ranges) == 1 else ""
            group.add_argument(flag, dest=spec.name, type=_number_parser(spec), default=None,
                               metavar=spec.kind.upper(), help=help_text + bounds)
    group.add_argument(
        "--param", action="append", default=[], metavar="STYLE.NAME=VALUE",
        help="set one style's parameter only, e.g. --param pen.layers=60 (repeatable)",
    )


def _number_parser(spec: ParameterSpec):
    def parse(text: str):
        text = text.strip()
        if spec.name == "normal_threshold" and text.lower().endswith("deg"):
            try:
                degrees = float(text[:-3])
            except ValueError:
                raise argparse.ArgumentTypeError(f"an angle like 37deg expected, got {text!r}") from None
            if not 0.0 <= degrees <= 180.0:  # what ToonParams(normal_angle=...) refuses too
                raise argparse.ArgumentTypeError(f"the angle must be in [0, 180] degrees, got {text!r}")
            return math.cos(math.radians(degrees))
        try:
            return int(text) if spec.kind == "int" else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{spec.kind} expected, got {text!r}") from None
    parse.__name__ = spec.kind
    return parse


def style_params_from_args(args: argparse.Namespace) -> dict[str, StyleParams]:
    """The requested styles' parameters: ``{preset name: validated params}``, in ``--style`` order.

    ``args`` is a namespace from a parser given :func:`add_style_arguments`
    (attributes ``style``, ``param`` and one per parameter name; missing ones
    count as not given).  Raises ParameterError (a usage error, exit 2) for
    unknown styles, flags that no requested style has, and out-of-range values.
    """
    names = [name.strip() for name in str(args.style).split(",") if name.strip()]
    if not names:
        raise ParameterError(f"--style is empty; valid styles: {', '.join(PRESETS)}")
    unknown = [name for name in names if name not in PRESETS]
    if unknown:
        raise ParameterError(
            f"unknown style {', '.join(map(repr, unknown))}; valid styles: {', '.join(PRESETS)}"
        )
    given = {name: getattr(args, name) for name in all_parameter_specs() if getattr(args, name, None) is not None}
    for name in given:
        if not any(hasattr(PRESETS[style], name) for style in names):
            raise ParameterError(
                f"--{name.replace('_', '-')} applies to {', '.join(_styles_having(name))}, "
                f"not to {', '.join(names)}"
            )
    per_style: dict[str, dict[str, Any]] = {name: {} for name in names}
    for item in getattr(args, "param", []) or []:
        style, name, value = parse_param(item, names)
        per_style[style][name] = value
    result = {}
    for style in dict.fromkeys(names):
        base = PRESETS[style]
        changes = {k: v for k, v in given.items() if hasattr(base, k)}
        changes.update(per_style[style])
        result[style] = base.replace(**changes) if changes else base
    return result


def parse_param(item: str, styles: list[str]) -> tuple[str, str, Any]:
    """``"pen.layers=60"`` -> ``("pen", "layers", 60)``; ParameterError names what is wrong."""
    match = re.fullmatch(r"\s*(\w+)\.(\w+)\s*=\s*(.+?)\s*", item)
    if not match:
        raise ParameterError(f"--param {item!r}: write STYLE.NAME=VALUE, e.g. pen.layers=60")
    style, name, text = match.groups()
    if style not in styles:
        raise ParameterError(f"--param {item!r}: style {style!r} is not among --style {','.join(styles)}")
    specs = {spec.name: spec for spec in parameter_specs(type(PRESETS[style]))}
    if name not in specs:
        raise ParameterError(f"--param {item!r}: {style} has no parameter {name!r}; it has {', '.join(specs)}")
    spec = specs[name]
    if spec.kind == "bool":
        lowered = text.lower()
        if lowered not in ("true", "false", "1", "0", "yes", "no", "on", "off"):
            raise ParameterError(f"--param {item!r}: {name} must be true or false")
        return style, name, lowered in ("true", "1", "yes", "on")
    if spec.kind == "choice":
        return style, name, text
    try:
        return style, name, _number_parser(spec)(text)
    except argparse.ArgumentTypeError as error:
        raise ParameterError(f"--param {item!r}: {error}") from None
