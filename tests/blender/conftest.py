"""Fixtures for the Blender tier: real renders through the ``bpy`` module.

``blender_addon`` is imported from the checkout (pyproject's pytest
``pythonpath``, or the editable install).  Where ``bpy`` cannot be imported
(a plain Python without the Blender wheel) the test files here are not
imported: each shows up as one skipped test.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BLEND_FILES = ROOT / "blend_files"

HAVE_BPY = importlib.util.find_spec("bpy") is not None
NO_BPY = "bpy is not importable in this Python (pip install bpy, or use .venv-blender45)"


class _SkippedModule(pytest.File):
    """A test file of this folder, not imported (it needs bpy): one skipped item."""

    def collect(self):
        yield _Skipped.from_parent(self, name="needs_bpy")


class _Skipped(pytest.Item):
    def runtest(self):
        pytest.skip(NO_BPY)

    def reportinfo(self):
        return self.path, None, f"{self.path.name}: {NO_BPY}"


def pytest_pycollect_makemodule(module_path, parent):
    if not HAVE_BPY:
        return _SkippedModule.from_parent(parent, path=module_path)
    return None


def pytest_report_header(config):
    if not HAVE_BPY:
        return f"tests/blender: skipped, {NO_BPY}"
    import bpy

    return f"tests/blender: Blender {bpy.app.version_string}"


def pytest_collection_modifyitems(config, items):
    here = Path(__file__).parent
    for item in items:
        if here in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.blender)


@pytest.fixture
def empty_scene():
    """Blender reset to factory settings with an empty scene; the scene."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


@pytest.fixture(scope="session")
def blend_files() -> Path:
    """The folder of sample .blend files made by scripts/make_blend_files.py."""
    return BLEND_FILES


@pytest.fixture(scope="session")
def open_blend():
    """open_blend("suzanne") opens blend_files/suzanne.blend; returns its scene."""

    def open_sample(name: str):
        import bpy

        path = BLEND_FILES / f"{name}.blend"
        if not path.exists():
            pytest.fail(f"{path} is missing: run scripts/make_blend_files.py with Blender 4.5")
        bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False)
        return bpy.context.scene

    return open_sample


@pytest.fixture
def out_dir(tmp_path) -> Path:
    """A fresh folder for render output."""
    folder = tmp_path / "out"
    folder.mkdir()
    return folder


@pytest.fixture(scope="session")
def eevee_engine() -> str:
    """EEVEE's identifier in this Blender: BLENDER_EEVEE_NEXT in 4.2-4.5, BLENDER_EEVEE from 5.0."""
    import bpy

    return "BLENDER_EEVEE" if bpy.app.version >= (5, 0, 0) else "BLENDER_EEVEE_NEXT"
