"""Toon Render: a Blender extension that turns render passes into toon, sketch
and pen-and-ink images with :mod:`toon_core`.

Importing this package has no side effects (scripts use ``from blender_addon
import render_passes`` without registering anything); Blender calls
:func:`register` and :func:`unregister` when the extension is enabled or
disabled.
"""


def _numba_cache_in_the_extensions_folder() -> None:
    """Compiled kernels cached in this extension's user folder (``numba_cache``), unless
    ``NUMBA_CACHE_DIR`` is set already; before the core imports Numba (lazily, on first use).

    Outside an extension (imported as ``blender_addon``) the core's default cache stays.
    """
    import os

    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    try:
        import bpy

        folder = bpy.utils.extension_path_user(__package__, path="numba_cache", create=True)
    except (ValueError, AttributeError, OSError):  # not an extension, or Blender before 4.2
        return
    os.environ["NUMBA_CACHE_DIR"] = folder


def register():
    _numba_cache_in_the_extensions_folder()
    from . import handlers, operators, panel, pipeline, properties

    # Enabling twice is harmless: each module clears what it added before adding it again.
    pipeline.register()
    properties.register()
    operators.register()
    panel.register()
    handlers.register()


def unregister():
    from . import handlers, operators, panel, pipeline, properties

    handlers.unregister()
    panel.unregister()
    operators.unregister()
    properties.unregister()
    pipeline.unregister()
