"""One style's failure never takes the frame's other styles down; pictures are written one at a time."""

import subprocess
import sys

import numpy as np

import toon_core
from toon_core.io.exr import write_passes
from toon_core.io.image_io import read_png
from toon_core.styles.stylize import FramePictures
from toon_core.synthetic import still_life


def _without_light_or_camera(width=64, height=48):
    passes = still_life(width, height)
    return toon_core.Passes(depth=passes.depth, normal=passes.normal, albedo=passes.albedo, alpha=passes.alpha)


def test_a_style_that_cannot_be_drawn_fails_alone_and_the_others_are_written(tmp_path):
    source = write_passes(tmp_path / "frame_0001.exr", _without_light_or_camera())
    done = subprocess.run(
        [sys.executable, "-m", "toon_core", "stylize", source, "-o", tmp_path / "out_{style}.png",
         "--style", "toon,pen", "--shading", "flat", "--param", "pen.shading=headlight"],
        capture_output=True, text=True, timeout=600)
    assert done.returncode == 1, done.stderr
    assert "the pen style failed" in done.stderr and "headlight" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    toon = read_png(tmp_path / "out_toon.png")
    assert toon.shape[:2] == (48, 64)
    assert not (tmp_path / "out_pen.png").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "no temporary file left"


def test_pictures_drawn_one_at_a_time_equal_those_drawn_together():
    passes = still_life(120, 90)
    styles = {name: name for name in toon_core.PRESETS}
    together = toon_core.stylize_many(passes, styles)
    frame = FramePictures(passes, styles)
    for name in reversed(frame.names):  # any order: the shared work does not depend on it
        np.testing.assert_array_equal(frame.picture(name), together[name], err_msg=name)
