"""scripts/build_extension.py: the zips build, validate with Blender's own tool,
install with Blender's ``install-file`` code and then enable and work.

Every platform's zip is built without the compiled kernels (``--no-numba``:
llvmlite is ~60 MB per platform and Python); this machine's platform's zip is
built with numba and llvmlite (downloaded once into build/wheel-cache), and
which other platforms get them is checked on the build's plan.

The install check runs in a fresh interpreter that sees bpy and NumPy but
neither toon_core, OpenEXR nor numba (``python -S`` over a copy of
site-packages without them), so it passes only if the wheels bundled in the
zip work: the styles run compiled, with Numba's cache in the extension's user folder.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import textwrap
import tomllib
import zipfile
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "scripts" / "build_extension.py"
PLATFORMS = ("linux-x64", "windows-x64", "windows-arm64", "macos-arm64", "macos-x64")
WHEEL_PLATFORM = {  # Blender platform -> what the OpenEXR wheel file name ends with
    "linux-x64": "manylinux_2_28_x86_64.whl",
    "windows-x64": "win_amd64.whl",
    "windows-arm64": "win_arm64.whl",
    "macos-arm64": "macosx_11_0_arm64.whl",
    "macos-x64": "macosx_10_15_x86_64.whl",
}
NOT_BUNDLED = ("toon_core", "openexr", "imath", "tqdm", "fileseq", "numba", "llvmlite", "__editable__")
PURE_WHEELS = ("wheels/fileseq-3.4.0-py3-none-any.whl", "wheels/tqdm-4.70.1-py3-none-any.whl")


SCRIPTS = Path(bpy.utils.system_resource("SCRIPTS"))  # <site-packages>/bpy/<version>/scripts


def blender_ext() -> Path:
    path = SCRIPTS / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    assert path.is_file(), "bpy wheel without blender_ext.py"
    return path


def _prefix() -> str:
    manifest = tomllib.loads((ROOT / "blender_addon" / "blender_manifest.toml").read_text())
    return f"{manifest['id']}-{manifest['version']}"


@pytest.fixture(scope="module")
def zips(tmp_path_factory) -> dict[str, Path]:
    """Build every platform's zip once, with this Blender's extension tool (no numba)."""
    dist = tmp_path_factory.mktemp("dist")
    result = subprocess.run(
        [sys.executable, BUILD, "--dist", dist, "--blender-ext", blender_ext(), "--no-numba"],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return {p: dist / f"{_prefix()}-{p.replace('-', '_')}.zip" for p in PLATFORMS}


@pytest.fixture(scope="module")
def linux_zip(tmp_path_factory) -> Path:
    """The linux-x64 zip as released: with numba and llvmlite."""
    dist = tmp_path_factory.mktemp("dist_linux")
    result = subprocess.run(
        [sys.executable, BUILD, "--dist", dist, "--blender-ext", blender_ext(), "--platform", "linux-x64"],
        capture_output=True, text=True, timeout=900,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return dist / f"{_prefix()}-linux_x64.zip"


def _build_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("build_extension", BUILD)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_compiled_kernels_go_where_pypi_has_numba_wheels():
    build = _build_module()
    plan = build.planned_numba(list(PLATFORMS))
    assert ("linux-x64", "3.11") in plan and ("linux-x64", "3.13") in plan
    assert ("windows-x64", "3.11") in plan and ("macos-arm64", "3.13") in plan
    assert ("windows-arm64", "3.13") in plan and ("windows-arm64", "3.11") not in plan
    assert not any(platform == "macos-x64" for platform, _ in plan)  # no wheels: NumPy there
    assert set(build.NUMBA_PLATFORMS) <= set(build.PLATFORMS)


def test_the_linux_zip_bundles_numba_and_llvmlite_and_validates(linux_zip):
    with zipfile.ZipFile(linux_zip) as archive:
        names = archive.namelist()
        manifest = tomllib.loads(archive.read("blender_manifest.toml").decode())
    wheels = sorted(n for n in names if n.endswith(".whl"))
    for name in ("numba", "llvmlite"):
        found = [n for n in wheels if n.startswith(f"wheels/{name}-")]
        assert [n.split("-")[2] for n in found] == ["cp311", "cp313"], found
        assert all(n.endswith("x86_64.whl") and "linux" in n for n in found), found
    assert sorted(manifest["build"]["generated"]["wheels"]) == sorted(f"./{w}" for w in wheels)
    assert not any("numpy" in n.lower() for n in names)
    result = subprocess.run([sys.executable, blender_ext(), "validate", linux_zip],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_one_zip_per_platform_with_its_wheels(zips):
    addon_sources = {p.name for p in (ROOT / "blender_addon").glob("*.py")}
    for blender_platform, package in zips.items():
        assert package.is_file(), package
        with zipfile.ZipFile(package) as archive:
            names = archive.namelist()
            manifest = tomllib.loads(archive.read("blender_manifest.toml").decode())
        wheels = sorted(n for n in names if n.endswith(".whl"))
        suffix = WHEEL_PLATFORM[blender_platform]
        assert wheels == sorted([
            "wheels/toon_core-0.1.0-py3-none-any.whl",
            *PURE_WHEELS,  # toon_core's pure-Python dependencies
            *(n for n in wheels if n.startswith("wheels/openexr-")),
        ])
        openexr = sorted(n for n in wheels if n.startswith("wheels/openexr-"))
        # One OpenEXR per Python the supported Blenders use: 3.11 (4.2-5.0), 3.13 (5.1+).
        assert [n.split("-")[2] for n in openexr] == ["cp311", "cp313"], openexr
        assert all(n.endswith(suffix) for n in openexr), (blender_platform, openexr)
        assert not any("numpy" in n.lower() for n in names)  # Blender ships NumPy
        assert addon_sources <= set(names)
        assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
        assert manifest["blender_version_min"] == "4.2.0"
        # Blender's split build records this zip's own platform and wheels here.
        generated = manifest["build"]["generated"]
        assert generated["platforms"] == [blender_platform]
        assert sorted(generated["wheels"]) == sorted(f"./{w}" for w in wheels)
        assert len(manifest["tagline"]) <= 64 and not manifest["tagline"].endswith(".")


def test_every_zip_passes_blender_validate(zips):
    for package in zips.values():
        result = subprocess.run([sys.executable, blender_ext(), "validate", package],
                                capture_output=True, text=True)
        assert result.returncode == 0, result.stdout + result.stderr


def test_the_source_folder_validates_too():
    """blender_addon/ itself is a valid extension (how the tests link it)."""
    result = subprocess.run([sys.executable, blender_ext(), "validate", ROOT / "blender_addon"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


INSTALL_AND_USE = textwrap.dedent("""
    import json, sys
    zip_path, out = sys.argv[1], sys.argv[2]  # PYTHONPATH: bpy and NumPy only, no toon_core, no OpenEXR
    report = {}
    for name in ("toon_core", "OpenEXR", "tqdm", "fileseq", "numba"):
        try:
            __import__(name)
            report[name + "_before"] = "importable"
        except ImportError:
            report[name + "_before"] = "missing"

    import bpy
    from bl_pkg import bl_extension_cli  # what `blender --command extension install-file` runs
    report["installed"] = bl_extension_cli.subcmd_pkg.install_file(
        filepath=zip_path, repo_id="user_default", enable_on_install=True, no_prefs=True)
    report["enabled"] = "bl_ext.user_default.toon_render" in bpy.context.preferences.addons

    import OpenEXR, toon_core, tqdm, fileseq
    import os
    report["backend"] = toon_core.backend()
    import numba
    report["numba"], report["numba_cache"] = numba.__file__, os.environ.get("NUMBA_CACHE_DIR")
    import numpy as np
    from toon_core.colour import srgb_encode
    srgb_encode.compiled(np.full((4, 4, 3), 0.5, np.float32))  # one small kernel compiled and cached
    # The render below on the reference: compiling every style's kernels takes minutes on a loaded
    # machine, and their agreement with the reference is tests/core's business.
    os.environ["TOON_CORE_BACKEND"] = "numpy"
    report["toon_core"], report["OpenEXR"] = toon_core.__file__, OpenEXR.__file__
    report["tqdm"], report["fileseq"] = tqdm.__file__, fileseq.__file__
    from toon_core.io.frames import parse_frames
    from toon_core.batch.progress import Progress
    report["frames"] = parse_frames("1-5x2,9")

    scene = bpy.context.scene
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    bpy.ops.mesh.primitive_cube_add()
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    camera.location, camera.rotation_euler = (4, -4, 3), (1.1, 0, 0.785)
    scene.collection.objects.link(camera)
    scene.camera = camera
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 4
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 64, 48, 100
    report["setup"] = sorted(bpy.ops.toon.setup_passes())
    report["render"] = sorted(bpy.ops.toon.render_stylized())
    image = bpy.data.images["Toon Result"]
    report["size"] = list(image.size)
    report["distinct"] = len(set(round(v, 3) for v in image.pixels[:]))
    with open(out, "w") as handle:
        json.dump(report, handle)
""")


@pytest.mark.skipif(
    not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")),
    reason="installs the linux-x64 zip",
)
def test_installed_zip_enables_and_works_with_its_bundled_wheels(linux_zip, tmp_path):
    site_packages = SCRIPTS.resolve().parents[2]
    assert (site_packages / "bpy").is_dir()
    bare = tmp_path / "site"  # site-packages minus what the zip must bring
    bare.mkdir()
    for entry in site_packages.iterdir():
        if not entry.name.lower().startswith(NOT_BUNDLED) and entry.suffix != ".pth":
            (bare / entry.name).symlink_to(entry)
    user = tmp_path / "user"
    user.mkdir()
    out = tmp_path / "report.json"
    result = subprocess.run(
        [sys.executable, "-S", "-c", INSTALL_AND_USE, linux_zip, out],
        capture_output=True, text=True, timeout=900, cwd=tmp_path,
        env={key: value for key, value in {**os.environ, "BLENDER_USER_RESOURCES": str(user),
                                           "PYTHONPATH": str(bare)}.items()
             if key not in ("NUMBA_CACHE_DIR", "TOON_CORE_BACKEND")},
    )
    assert result.returncode == 0 and out.exists(), result.stdout + result.stderr
    report = json.loads(out.read_text())
    assert report["toon_core_before"] == report["OpenEXR_before"] == "missing"
    assert report["tqdm_before"] == report["fileseq_before"] == report["numba_before"] == "missing"
    assert report["frames"] == [1, 3, 5, 9]
    assert report["installed"] and report["enabled"]
    local = user / "extensions" / ".local"
    assert Path(report["toon_core"]).is_relative_to(local), report["toon_core"]
    for module in ("OpenEXR", "tqdm", "fileseq", "numba"):
        assert Path(report[module]).is_relative_to(local), report[module]
    assert report["backend"] == "numba"  # the compiled kernels, from the bundled wheels
    # Numba's cache in the extension's user folder (bpy.utils.extension_path_user).
    cache = Path(report["numba_cache"])
    assert cache.name == "numba_cache" and cache.is_relative_to(user / "extensions"), cache
    assert any(cache.rglob("*.nbi")), "no compiled kernel cached there"
    assert (user / "extensions" / "user_default" / "toon_render" / "blender_manifest.toml").is_file()
    assert report["setup"] == report["render"] == ["FINISHED"]
    assert report["size"] == [64, 48]
    assert report["distinct"] > 3
