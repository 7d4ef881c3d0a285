"""The table of styles: which function draws each parameters type, and how far it looks.

Filled once, at import, by the style modules themselves (``toon.py``, ``sketch.py``,
``pen.py``, ...), each calling :func:`register_style` for its parameters class.
:mod:`toon_core.styles.stylize` explains the contract a style's ``draw`` follows.
This module imports no style, so style modules can import it freely.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from ..errors import ParameterError


@dataclass(frozen=True)
class StyleEntry:
    """One style: how it draws.

    draw(work, params, out) : fills every pixel of ``out``, an (h, w, 4) float32
        RGBA canvas over ``work.passes``, the frame's foreground box (see
        :mod:`toon_core.styles.stylize`).
    """

    params_type: type
    draw: Callable[[Any, Any, Any], None]


_STYLES: dict[type, StyleEntry] = {}


def register_style(params_type: type, *, draw: Callable[[Any, Any, Any], None]) -> StyleEntry:
    """Declare the style drawn for ``params_type`` (a StyleParams subclass); once per type."""
    if params_type in _STYLES:
        raise ValueError(f"a style is already registered for {params_type.__name__}")
    entry = StyleEntry(params_type, draw)
    _STYLES[params_type] = entry
    return entry


def style_entry(params: Any) -> StyleEntry:
    """The entry for ``params``: its own class's, else the nearest base class's (MRO order)."""
    for cls in type(params).__mro__:
        entry = _STYLES.get(cls)
        if entry is not None:
            return entry
    raise ParameterError(
        f"no style draws {type(params).__name__}: its module must call register_style() "
        f"and be imported by toon_core/styles/stylize.py"
    )


def registered_types() -> tuple[type, ...]:
    """The parameters types that have a style, in registration order."""
    return tuple(_STYLES)
