"""Registering classes so that enabling the extension twice is harmless."""

from __future__ import annotations

import bpy


def register_classes(classes) -> None:
    """Register ``classes`` in order, replacing any that are registered already."""
    for cls in classes:
        if cls.is_registered:
            bpy.utils.unregister_class(cls)
        bpy.utils.register_class(cls)


def unregister_classes(classes) -> None:
    """Unregister ``classes`` in reverse order, skipping any that are not registered."""
    for cls in reversed(classes):
        if cls.is_registered:
            bpy.utils.unregister_class(cls)
