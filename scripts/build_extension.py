"""Build the installable Blender extension zips into dist/, one per platform.

    .venv/bin/python scripts/build_extension.py [--dist DIR] [--blender-ext PATH]

Steps: build ``toon_core`` as a wheel (``pip wheel --no-deps`` of this
repository); download OpenEXR wheels from PyPI for every platform and for the
Python of every supported Blender (3.11 for Blender 4.2-5.0, 3.13 for 5.1+),
the numba and llvmlite wheels of the compiled kernels where PyPI has them
(:data:`NUMBA_PLATFORMS`; elsewhere the styles run on the NumPy reference),
and the pure-Python wheels of toon_core's other dependencies (tqdm, fileseq);
stage ``blender_addon/`` with those wheels listed in its manifest; run
Blender's own extension tool (``blender_ext.py build --split-platforms``,
found in the installed ``bpy`` wheel) and ``blender_ext.py validate`` on each
zip.  NumPy ships with Blender and is not bundled.

Downloads are kept in ``build/wheel-cache`` (ignored by git): llvmlite is
about 60 MB per platform and Python, so only the first build downloads.
``--no-numba`` builds zips without the compiled kernels (NumPy only, ~2 MB).

Install a zip: Blender ▸ Edit ▸ Preferences ▸ Get Extensions ▸ (menu) Install
from Disk, or ``blender --command extension install-file -r user_default -e <zip>``.
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ADDON = ROOT / "blender_addon"
OPENEXR_VERSION = "3.5.3"
# toon_core's pure-Python dependencies, one py3-none-any wheel each for every platform.
PURE_WHEELS = {"tqdm": "4.70.1", "fileseq": "3.4.0"}
PYTHON_VERSIONS = ("3.11", "3.13")  # Blender 4.2-5.0, Blender 5.1+

NUMBA_VERSION = "0.68.1"
LLVMLITE_VERSION = "0.50.0"
# Blender platform -> (pip --platform, the Pythons PyPI has numba and llvmlite wheels for).
# macos-x64 has none for these versions (its zip runs the NumPy reference); windows-arm64
# only for Python 3.13 (Blender 5.1+); the macOS wheels need macOS 12.
NUMBA_PLATFORMS = {
    "linux-x64": ("manylinux_2_28_x86_64", PYTHON_VERSIONS),
    "windows-x64": ("win_amd64", PYTHON_VERSIONS),
    "windows-arm64": ("win_arm64", ("3.13",)),
    "macos-arm64": ("macosx_12_0_arm64", PYTHON_VERSIONS),
}

# Blender platform -> (pip --platform, suffix of the matching wheel file names).
PLATFORMS = {
    "linux-x64": ("manylinux_2_28_x86_64", "x86_64.whl"),
    "windows-x64": ("win_amd64", "win_amd64.whl"),
    "windows-arm64": ("win_arm64", "win_arm64.whl"),
    "macos-arm64": ("macosx_11_0_arm64", "arm64.whl"),
    "macos-x64": ("macosx_10_15_x86_64", "x86_64.whl"),
}


def find_blender_ext() -> Path:
    """blender_ext.py inside an installed bpy wheel (this interpreter's, else the repo's venvs)."""
    roots = []
    spec = importlib.util.find_spec("bpy")
    if spec is not None and spec.origin:
        roots.append(Path(spec.origin).parent)
    roots += sorted(ROOT.glob(".venv*/lib/python3.*/site-packages/bpy"))
    for root in roots:
        found = sorted(root.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
        if found:
            return found[-1]
    raise SystemExit("blender_ext.py not found: install the bpy wheel (make venv) or pass --blender-ext")


def run(command: list[str]) -> str:
    result = subprocess.run([str(c) for c in command], capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"failed: {' '.join(map(str, command))}\n{result.stdout}\n{result.stderr}")
    return result.stdout


def toon_core_wheel(into: Path) -> Path:
    run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", into, ROOT])
    return max(into.glob("toon_core-*.whl"), key=lambda p: p.stat().st_mtime)


def openexr_wheel(cache: Path, platform: str, python: str, version: str) -> Path:
    """The OpenEXR wheel for one platform and Python, downloaded once into ``cache``."""
    pip_platform, suffix = PLATFORMS[platform]
    tag = "cp" + python.replace(".", "")
    family = "manylinux" if platform.startswith("linux") else pip_platform.split("_")[0]

    def cached():
        return sorted(p for p in cache.glob(f"openexr-{version}-{tag}-{tag}-*{suffix}")
                      if family in p.name)

    if not cached():
        run([sys.executable, "-m", "pip", "download", "-q", "--no-deps", "--only-binary=:all:",
             "--platform", pip_platform, "--python-version", python, "-d", cache,
             f"OpenEXR=={version}"])
    found = cached()
    if not found:
        raise SystemExit(f"no OpenEXR {version} wheel for {platform}, Python {python}")
    return found[-1]


def numba_wheels(cache: Path, platform: str, python: str) -> list[Path]:
    """numba and llvmlite for one platform and Python, downloaded once into ``cache``."""
    pip_platform, _ = NUMBA_PLATFORMS[platform]
    tag = "cp" + python.replace(".", "")
    platform_suffix = {"linux-x64": "x86_64.whl", "windows-x64": "win_amd64.whl",
                       "windows-arm64": "win_arm64.whl", "macos-arm64": "arm64.whl"}[platform]
    found = []
    for name, version in (("numba", NUMBA_VERSION), ("llvmlite", LLVMLITE_VERSION)):
        def cached():
            return sorted(p for p in cache.glob(f"{name}-{version}-{tag}-{tag}-*{platform_suffix}")
                          if ("linux" in p.name) == platform.startswith("linux")
                          and ("macosx" in p.name) == platform.startswith("macos"))

        if not cached():
            run([sys.executable, "-m", "pip", "download", "-q", "--no-deps", "--only-binary=:all:",
                 "--platform", pip_platform, "--python-version", python, "-d", cache,
                 f"{name}=={version}"])
        wheels = cached()
        if not wheels:
            raise SystemExit(f"no {name} {version} wheel for {platform}, Python {python}")
        found.append(wheels[-1])
    return found


def planned_numba(platforms: list[str]) -> list[tuple[str, str]]:
    """The (platform, Python) pairs whose zips get numba and llvmlite."""
    return [(platform, python) for platform in platforms if platform in NUMBA_PLATFORMS
            for python in NUMBA_PLATFORMS[platform][1]]


def pure_wheel(cache: Path, name: str, version: str) -> Path:
    """The py3-none-any wheel of a pure-Python package, downloaded once into ``cache``."""
    def cached():
        return sorted(p for p in cache.glob("*-py3-none-any.whl")
                      if p.name.lower().startswith(f"{name.lower()}-{version}-"))

    if not cached():
        run([sys.executable, "-m", "pip", "download", "-q", "--no-deps", "--only-binary=:all:",
             "-d", cache, f"{name}=={version}"])
    found = cached()
    if not found:
        raise SystemExit(f"no pure-Python wheel of {name} {version}")
    return found[-1]


def stage(staging: Path, wheels: list[Path], platforms: list[str]) -> Path:
    """Copy the add-on and write a manifest that lists the wheels and platforms."""
    if staging.exists():
        shutil.rmtree(staging)
    shutil.copytree(ADDON, staging, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "wheels"))
    (staging / "wheels").mkdir()
    for wheel in wheels:
        shutil.copy2(wheel, staging / "wheels" / wheel.name)
    manifest = staging / "blender_manifest.toml"
    lines = manifest.read_text().splitlines()
    first_table = next((i for i, line in enumerate(lines) if line.startswith("[")), len(lines))
    added = [
        "wheels = [",
        *(f'  "./wheels/{wheel.name}",' for wheel in wheels),
        "]",
        "platforms = [" + ", ".join(f'"{p}"' for p in platforms) + "]",
        "",
    ]
    manifest.write_text("\n".join(lines[:first_table] + added + lines[first_table:]) + "\n")
    tomllib.loads(manifest.read_text())  # fail here, not in Blender's tool
    return staging


def build(dist: Path, *, blender_ext: Path, cache: Path, platforms: list[str],
          openexr_version: str = OPENEXR_VERSION, numba: bool = True) -> list[Path]:
    """Build and validate one zip per platform in ``dist``; returns their paths."""
    build_dir = ROOT / "build" / "extension"
    build_dir.mkdir(parents=True, exist_ok=True)
    cache.mkdir(parents=True, exist_ok=True)
    dist.mkdir(parents=True, exist_ok=True)
    core_dir = build_dir / "core-wheel"
    shutil.rmtree(core_dir, ignore_errors=True)
    wheels = [toon_core_wheel(core_dir)]
    wheels += [pure_wheel(cache, name, version) for name, version in PURE_WHEELS.items()]
    wheels += [openexr_wheel(cache, platform, python, openexr_version)
               for platform in platforms for python in PYTHON_VERSIONS]
    if numba:
        wheels += [wheel for platform, python in planned_numba(platforms)
                   for wheel in numba_wheels(cache, platform, python)]
    manifest = tomllib.loads((ADDON / "blender_manifest.toml").read_text())
    staging = stage(build_dir / manifest["id"], wheels, platforms)
    prefix = f"{manifest['id']}-{manifest['version']}"
    for old in dist.glob(f"{prefix}*.zip"):
        old.unlink()
    run([sys.executable, blender_ext, "build", "--source-dir", staging,
         "--output-dir", dist, "--split-platforms"])
    zips = sorted(dist.glob(f"{prefix}-*.zip"))
    if len(zips) != len(platforms):
        raise SystemExit(f"expected {len(platforms)} zips in {dist}, found {[z.name for z in zips]}")
    for package in zips:
        run([sys.executable, blender_ext, "validate", package])
    return zips


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dist", type=Path, default=ROOT / "dist", help="output folder (default dist/)")
    parser.add_argument("--blender-ext", type=Path, help="Blender's blender_ext.py (default: from the bpy wheel)")
    parser.add_argument("--cache", type=Path, default=ROOT / "build" / "wheel-cache",
                        help="where downloaded wheels are kept between builds (default build/wheel-cache)")
    parser.add_argument("--platform", action="append", choices=sorted(PLATFORMS), dest="platforms",
                        help="build for this platform only (repeatable; default all)")
    parser.add_argument("--openexr-version", default=OPENEXR_VERSION)
    parser.add_argument("--no-numba", dest="numba", action="store_false",
                        help="leave out numba and llvmlite (the styles then run on the NumPy reference)")
    args = parser.parse_args(argv)
    zips = build(
        args.dist.resolve(),
        blender_ext=args.blender_ext or find_blender_ext(),
        cache=args.cache.resolve(),
        platforms=args.platforms or list(PLATFORMS),
        openexr_version=args.openexr_version,
        numba=args.numba,
    )
    for package in zips:
        print(f"{package}  ({package.stat().st_size / 1e6:.1f} MB, validated)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
