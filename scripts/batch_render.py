#!/usr/bin/env python3
"""Render a scene's passes once per frame and write every requested style.

Two ways to run it, with the same options:

    blender -b scene.blend --python-exit-code 1 --python scripts/batch_render.py -- \\
        --style toon,pen --frames 1-24 -o out/shot_####_{style}.png
    .venv/bin/python scripts/batch_render.py scene.blend --style toon,pen --frames 1-24 \\
        -o out/shot_####_{style}.png          # through the bpy module

``--help`` lists every option.  The work is in ``blender_addon.batch`` (the
Blender side: scene, render settings, render loop) and ``toon_core.batch`` (the
frame pipeline); this file is only the entry point.

Exit status: 0 every frame written (or skipped), 1 some frame failed (the
others still go on), 2 usage error, 130 interrupted (Ctrl-C).
"""

import sys
from pathlib import Path

# Blender's own Python (blender -b --python) has not installed this checkout: let it find the packages.
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from blender_addon import batch  # noqa: E402

if __name__ == "__main__":
    batch.command()
