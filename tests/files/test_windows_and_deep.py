"""Issue 16, items 8 and 10: deep EXRs refused from the header; data windows placed in the display window.

Real files written by OpenEXR, read by the real ``toon-core`` command or ``read_passes``.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import OpenEXR
import pytest

import toon_core
from toon_core import PassError
from toon_core.io.exr import read_exr
from toon_core.io.image_io import read_png
from toon_core.synthetic import still_life

TOON_CORE = [sys.executable, "-m", "toon_core"]


def run(*args, timeout=600):  # a first Numba compile of every style can take minutes on a loaded machine
    return subprocess.run([*TOON_CORE, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def peak_of(*args) -> tuple[int, int, str]:
    """(exit status, peak RSS in kB, stderr) of the command, measured from a parent of its own."""
    measure = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
               "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); print(r.stderr)")
    measured = subprocess.run([sys.executable, "-c", measure, *TOON_CORE, *map(str, args)],
                              capture_output=True, text=True, timeout=120)
    first, stderr = measured.stdout.split("\n", 1)
    status, peak = map(int, first.split())
    return status, peak, stderr


def blender_planes(passes, layer="ViewLayer") -> dict[str, np.ndarray]:
    planes = {f"{layer}.Depth.Z": passes.depth}
    for index, c in enumerate("XYZ"):
        planes[f"{layer}.Normal.{c}"] = passes.normal[..., index]
    for index, c in enumerate("RGB"):
        planes[f"{layer}.DiffCol.{c}"] = passes.albedo[..., index]
        planes[f"{layer}.DiffDir.{c}"] = passes.light[..., index]
    return {name: np.ascontiguousarray(plane, np.float32) for name, plane in planes.items()}


def by_pass(passes) -> dict[str, dict[str, np.ndarray]]:
    """The planes grouped as Blender 5 writes them: one part per pass."""
    groups: dict[str, dict[str, np.ndarray]] = {}
    for name, plane in blender_planes(passes).items():
        groups.setdefault(name.rsplit(".", 1)[0], {})[name] = plane
    return groups


# ----------------------------------------------------------------------------
# Item 8: deep images


def write_deep(path, width, height, samples):
    """A deep scanline EXR: ``samples`` depth samples in every pixel (Z and A)."""
    z = np.empty((height, width), dtype=object)
    a = np.empty((height, width), dtype=object)
    column = np.linspace(1.0, 2.0, samples, dtype=np.float32)
    opacity = np.full(samples, 0.01, np.float32)
    for y in range(height):
        for x in range(width):
            z[y, x], a[y, x] = column, opacity
    header = {"type": OpenEXR.deepscanline, "compression": OpenEXR.ZIPS_COMPRESSION}
    OpenEXR.File(header, {"Z": z, "A": a}).write(str(path))
    return path


def test_a_deep_exr_is_refused_from_its_header_before_decoding(tmp_path):
    deep = write_deep(tmp_path / "deep_0001.exr", 64, 64, 2000)  # 8.2 M samples x 2 channels: 66 MB decoded
    assert deep.stat().st_size < 2_000_000
    status, peak_kb, stderr = peak_of("stylize", deep, "-o", tmp_path / "d.png", "--max-pixels", "100000")
    assert status == 1
    assert "Traceback" not in stderr
    assert "deep_0001.exr: it is a deep image (several samples per pixel, not read)" in stderr
    assert "--flatten" in stderr and "render a flat multilayer EXR" in stderr
    assert "dtype object" not in stderr
    # Compare with a flat file refused from its header: nothing of the samples was decoded.
    write_flat = tmp_path / "flat.exr"
    toon_core.write_passes(write_flat, still_life(64, 64))
    _, flat_kb, _ = peak_of("stylize", write_flat, "-o", tmp_path / "f.png", "--max-pixels", "1000")
    assert peak_kb < flat_kb + 30_000, (peak_kb, flat_kb)
    info = run("info", deep)
    assert info.returncode == 1 and "it is a deep image" in info.stdout


def test_a_deep_part_among_flat_parts_is_named(tmp_path):
    p = still_life(16, 12)
    flat = [OpenEXR.Part({"type": OpenEXR.scanlineimage}, planes, name=name) for name, planes in by_pass(p).items()]
    z = np.empty((12, 16), dtype=object)
    z[:] = [[np.ones(3, np.float32) for _ in range(16)] for _ in range(12)]
    deep = OpenEXR.Part({"type": OpenEXR.deepscanline, "compression": OpenEXR.ZIPS_COMPRESSION},
                        {"deep.Z": z}, name="deep")
    OpenEXR.File([*flat, deep]).write(str(tmp_path / "mixed.exr"))
    with pytest.raises(PassError, match="its part 'deep' is a deep image"):
        toon_core.read_passes(tmp_path / "mixed.exr")


# ----------------------------------------------------------------------------
# Item 10: data and display windows


def windowed_file(path, passes, data, display, *, multipart=False):
    """The passes as the data window ``data`` = ((x0, y0), (x1, y1)) of a ``display`` window."""
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "displayWindow": display, "dataWindow": data}
    planes = blender_planes(passes)
    if multipart:
        OpenEXR.File([OpenEXR.Part(dict(header), group, name=name)
                      for name, group in by_pass(passes).items()]).write(str(path))
    else:
        OpenEXR.File(header, planes).write(str(path))
    return path


@pytest.mark.parametrize("multipart", [False, True])
def test_a_data_window_is_placed_in_the_display_window(tmp_path, multipart):
    region = still_life(160, 120)
    path = windowed_file(tmp_path / "crop.exr", region, ((100, 50), (259, 169)), ((0, 0), (399, 299)),
                         multipart=multipart)
    passes = toon_core.read_passes(path)
    assert passes.shape == (300, 400)
    inside = (slice(50, 170), slice(100, 260))
    np.testing.assert_array_equal(passes.depth[inside], region.depth)
    np.testing.assert_array_equal(passes.albedo[inside], region.albedo)
    outside = np.ones((300, 400), bool)
    outside[inside] = False
    assert not passes.foreground[outside].any()
    assert np.all(passes.depth[outside] >= 1e9) and np.all(passes.normal[outside] == 0)
    np.testing.assert_array_equal(passes.foreground[inside], region.foreground)

    result = run("stylize", path, "-o", tmp_path / "out" / "crop_{style}.png", "--style", "toon,pen")
    assert result.returncode == 0, result.stderr
    whole = toon_core.stylize(region, "toon")
    placed = read_png(tmp_path / "out" / "crop_toon.png")
    assert placed.shape == (300, 400, 4)
    background = placed[0, 0]
    far = np.ones((300, 400), bool)
    far[47:173, 97:263] = False  # the silhouette's outer line may reach 3 pixels out
    assert np.all(placed[far] == background)
    # the region's own pixels, away from its border (where the placed image sees background around it)
    core = placed[60:160, 110:250]
    alone = whole[10:110, 10:150]
    assert np.mean(np.abs(core - np.round(alone * 255) / 255) < 2 / 255) > 0.99


def test_overscan_is_cut_to_the_display_window(tmp_path):
    big = still_life(120, 100)
    path = windowed_file(tmp_path / "overscan.exr", big, ((-10, -20), (109, 79)), ((0, 0), (99, 59)))
    passes = toon_core.read_passes(path)
    assert passes.shape == (60, 100)
    np.testing.assert_array_equal(passes.depth, big.depth[20:80, 10:110])
    assert read_exr(path, header_only=True).size == (100, 60)


def test_frames_with_changing_data_windows_keep_one_size(tmp_path):
    """A renderer that auto-crops: every frame has the plate's size, whatever its data window."""
    for frame, (x0, y0, w, h) in enumerate([(0, 0, 64, 48), (10, 5, 30, 20), (40, 30, 24, 18)], start=1):
        windowed_file(tmp_path / f"auto_{frame:04d}.exr", still_life(w, h), ((x0, y0), (x0 + w - 1, y0 + h - 1)),
                      ((0, 0), (63, 47)))
    result = run("stylize", tmp_path / "auto_####.exr", "--frames", "1-3", "-o", tmp_path / "o" / "a_####.png")
    assert result.returncode == 0, result.stderr
    for frame in (1, 2, 3):
        assert read_png(tmp_path / "o" / f"a_{frame:04d}.png").shape == (48, 64, 4)


def test_a_huge_display_window_counts_against_the_limit(tmp_path):
    path = windowed_file(tmp_path / "tiny_in_huge.exr", still_life(8, 8), ((0, 0), (7, 7)), ((0, 0), (99999, 99999)))
    result = run("stylize", path, "-o", tmp_path / "x.png")
    assert result.returncode == 1
    assert "declares a display window of 100000x100000 pixels x 10 channels" in result.stderr
    assert "over the limit" in result.stderr
