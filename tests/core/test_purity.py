"""toon_core never imports Blender: every module imports with bpy blocked."""

import pkgutil
import subprocess
import sys

import toon_core


def test_every_module_imports_without_blender():
    modules = [m.name for m in pkgutil.walk_packages(toon_core.__path__, "toon_core.") if m.name != "toon_core.__main__"]
    code = (
        "import sys\n"
        "for name in ('bpy', 'mathutils', 'bmesh', 'addon_utils'): sys.modules[name] = None\n"
        f"import importlib\nfor m in {modules!r}: importlib.import_module(m)\n"
        "assert not any(sys.modules.get(n) for n in ('bpy', 'mathutils'))\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    assert len(modules) >= 10
