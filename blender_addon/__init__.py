"""Toon Render: a Blender extension that turns render passes into toon, sketch
and pen-and-ink images with :mod:`toon_core`.

Importing this package has no side effects (scripts use ``from blender_addon
import render_passes`` without registering anything); Blender calls
:func:`register` and :func:`unregister` when the extension is enabled or
disabled.
"""


def register():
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
