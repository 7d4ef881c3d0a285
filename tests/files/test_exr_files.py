"""EXR files in Blender 5.x and 4.x layouts and in a non-Blender naming, written and read back."""

import numpy as np
import OpenEXR
import pytest

import toon_core
from toon_core import PassError
from toon_core.io.exr import add_header_attributes, describe_roles, read_exr, write_passes
from toon_core.io.image_io import read_png


def channel_file(path, channels, header_extra=None):
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, **(header_extra or {})}
    OpenEXR.File(header, {k: np.ascontiguousarray(v, np.float32) for k, v in channels.items()}).write(str(path))
    return path


@pytest.mark.parametrize("layout", ["blender5", "blender4"])
@pytest.mark.parametrize("layer", ["ViewLayer", "Shot.010 Main"])
def test_blender_layouts_round_trip(tmp_path, synthetic_still_life, layout, layer):
    path = write_passes(tmp_path / "frame.exr", synthetic_still_life, layer=layer, layout=layout)
    back = toon_core.read_passes(path)
    for name in ("depth", "normal", "albedo", "light", "alpha", "object_index", "world_to_camera"):
        np.testing.assert_allclose(getattr(back, name), getattr(synthetic_still_life, name), rtol=1e-6, err_msg=name)
    with OpenEXR.File(str(path), header_only=True) as exr:
        parts = len(exr.parts)
    assert parts == (1 if layout == "blender4" else 6)
    roles = describe_roles(read_exr(path, header_only=True))  # what `toon-core info` shows, from headers alone
    assert set(roles) == {"depth", "normal", "albedo", "light", "alpha", "object_index"}
    assert roles["depth"] == [f"{layer}.Depth.Z"]


def test_blender5_direct_and_indirect_light_are_added(tmp_path):
    h, w = 2, 3
    base = "ViewLayer"
    channels = {f"{base}.Depth.Z": np.ones((h, w))}
    channels.update({f"{base}.Normal.{c}": np.full((h, w), 1.0 if c == "Z" else 0.0) for c in "XYZ"})
    channels.update({f"{base}.Diffuse Color.{c}": np.full((h, w), 0.5) for c in "RGB"})
    channels.update({f"{base}.Diffuse Direct.{c}": np.full((h, w), 0.25) for c in "RGB"})
    channels.update({f"{base}.Diffuse Indirect.{c}": np.full((h, w), 0.125) for c in "RGB"})
    passes = toon_core.read_passes(channel_file(tmp_path / "f.exr", channels))
    assert np.all(passes.light == 0.375) and passes.world_to_camera is None


def test_the_first_layer_is_read_unless_one_is_named(tmp_path):
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    parts = []
    for layer, value in (("Front", 1.0), ("Back", 2.0)):  # file order: Front's parts first
        parts.append(OpenEXR.Part(dict(header), {f"{layer}.Depth.Z": np.full((2, 2), value, np.float32)}, name=f"{layer}.Depth"))
        parts.append(OpenEXR.Part(dict(header), {f"{layer}.Normal.{c}": np.ones((2, 2), np.float32) for c in "XYZ"}, name=f"{layer}.Normal"))
        parts.append(OpenEXR.Part(dict(header), {f"{layer}.Diffuse Color.{c}": np.full((2, 2), value / 10, np.float32) for c in "RGB"}, name=f"{layer}.Diffuse Color"))
    path = tmp_path / "two_layers.exr"
    OpenEXR.File(parts).write(str(path))
    assert toon_core.read_passes(path).depth[0, 0] == 1.0
    assert toon_core.read_passes(path, layer="Back").depth[0, 0] == 2.0
    with pytest.raises(PassError, match="no view layer named 'Side'.*'Front', 'Back'"):
        toon_core.read_passes(path, layer="Side")


def test_other_renderers_through_a_pass_map(tmp_path):
    h, w = 3, 4
    channels = {"Z": np.full((h, w), 7.0), "N.X": np.zeros((h, w)), "N.Y": np.zeros((h, w)), "N.Z": np.ones((h, w)),
                "albedo.R": np.full((h, w), 0.2), "albedo.G": np.full((h, w), 0.4), "albedo.B": np.full((h, w), 0.6),
                "mask": np.ones((h, w))}
    path = channel_file(tmp_path / "arnold.exr", channels, {"worldToCamera": np.diag([1, 1, -1, 1]).astype(np.float32)})
    passes = toon_core.read_passes(path, pass_map={"depth": "Z", "normal": "N", "albedo": "albedo", "alpha": "mask"})
    assert passes.depth[0, 0] == 7.0 and passes.albedo[0, 0].tolist() == pytest.approx([0.2, 0.4, 0.6])
    assert passes.alpha is not None and passes.camera_known
    with pytest.raises(PassError, match="pass map normal='Nrm' matches nothing.*N.X"):
        toon_core.read_passes(path, pass_map={"depth": "Z", "normal": "Nrm", "albedo": "albedo"})
    with pytest.raises(PassError, match="unknown role 'specular'"):
        toon_core.read_passes(path, pass_map={"specular": "Z"})


@pytest.mark.parametrize("role, channel_prefix, where", [
    ("depth", "Depth", "Passes ▸ Data ▸ Z"),
    ("normal", "Normal", "Passes ▸ Data ▸ Normal"),
    ("albedo", "Diffuse Color", "Passes ▸ Light ▸ Diffuse ▸ Color"),
])
def test_a_missing_pass_is_named_with_where_to_enable_it(tmp_path, synthetic_still_life, role, channel_prefix, where):
    full = write_passes(tmp_path / "full.exr", synthetic_still_life)
    channels = {k: v for k, v in read_exr(full).channels.items() if f".{channel_prefix}." not in k}
    path = channel_file(tmp_path / "missing.exr", channels)
    with pytest.raises(PassError) as error:
        toon_core.read_passes(path)
    message = str(error.value)
    assert f"no {role} pass" in message and where in message
    assert "ViewLayer.Combined.A" in message  # lists what the file has


def test_missing_not_exr_and_truncated_files(tmp_path, synthetic_still_life):
    with pytest.raises(PassError, match="no such file"):
        toon_core.read_passes(tmp_path / "nowhere.exr")
    text = tmp_path / "notes.exr"
    text.write_text("not an image")
    with pytest.raises(PassError, match="not an OpenEXR file"):
        toon_core.read_passes(text)
    good = write_passes(tmp_path / "good.exr", synthetic_still_life)
    truncated = tmp_path / "truncated.exr"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(PassError, match="truncated or damaged"):
        toon_core.read_passes(truncated)


def test_parts_of_different_data_windows_are_placed_in_the_display_window(tmp_path):
    """OpenEXR refuses to write parts with different display windows; their data windows may differ."""
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, "displayWindow": ((0, 0), (3, 3))}
    parts = [
        OpenEXR.Part(dict(header), {"L.Depth.Z": np.ones((4, 4), np.float32)}, name="L.Depth"),
        OpenEXR.Part(dict(header), {f"L.Normal.{c}": np.ones((2, 4), np.float32) for c in "XYZ"}, name="L.Normal"),
        OpenEXR.Part(dict(header), {f"L.Diffuse Color.{c}": np.ones((4, 4), np.float32) for c in "RGB"}, name="L.Diffuse Color"),
    ]
    OpenEXR.File(parts).write(str(tmp_path / "sizes.exr"))
    passes = toon_core.read_passes(tmp_path / "sizes.exr")
    assert passes.shape == (4, 4)
    assert np.all(passes.normal[:2] != 0) and np.all(passes.normal[2:] == 0)
    assert passes.foreground.tolist() == [[True] * 4] * 2 + [[False] * 4] * 2


def test_nan_and_inf_in_a_file_are_background(tmp_path, synthetic_still_life):
    depth = synthetic_still_life.depth.copy()
    depth[:10] = np.nan
    depth[-5:] = np.inf
    passes = toon_core.Passes(depth=depth, normal=synthetic_still_life.normal, albedo=synthetic_still_life.albedo,
                              light=synthetic_still_life.light)
    path = write_passes(tmp_path / "nan.exr", passes)
    rgba = toon_core.stylize(toon_core.read_passes(path), "toon")
    assert np.isfinite(rgba).all() and np.all(rgba[:10] == 1.0)


@pytest.mark.parametrize("layout", ["blender5", "blender4"])
def test_adding_header_attributes_keeps_every_pixel(tmp_path, synthetic_still_life, layout):
    path = write_passes(tmp_path / "f.exr", synthetic_still_life, layout=layout)
    before = read_exr(path).channels
    add_header_attributes(path, {"worldToCamera": np.eye(4), "owner": "someone"})
    matrix = np.arange(16, dtype=np.float32).reshape(4, 4)
    add_header_attributes(path, {"worldToCamera": matrix, "worldToNDC": matrix * 2})  # replaces the first
    after = read_exr(path)
    assert after.header["owner"] == "someone"
    assert list(after.channels) == list(before)
    assert all(np.array_equal(after.channels[k], v) for k, v in before.items())
    np.testing.assert_array_equal(after.header["worldToNDC"], matrix * 2)
    np.testing.assert_array_equal(toon_core.read_passes(path).world_to_camera, matrix)


def test_png_and_exr_outputs(tmp_path):
    rgba = np.zeros((3, 5, 4), np.float32)
    rgba[..., 0] = np.linspace(0, 1, 5)
    rgba[..., 3] = 1
    png = toon_core.write_image(tmp_path / "a.png", rgba)
    back = read_png(png)
    assert back.shape == (3, 5, 4) and np.abs(back - rgba).max() <= 0.5 / 255 + 1e-6
    assert np.abs(read_png(toon_core.write_image(tmp_path / "b.png", rgba, bit_depth=16)) - rgba).max() <= 0.5 / 65535
    exr = read_exr(toon_core.write_image(tmp_path / "c.exr", rgba)).channels
    assert exr["R"][0].tolist() == pytest.approx([0, 0.0508761, 0.2140411, 0.5225216, 1.0], abs=1e-5)  # sRGB decoded


def test_failed_writes_leave_nothing_behind(tmp_path):
    rgba = np.ones((2, 2, 4), np.float32)
    with pytest.raises(toon_core.ToonError, match="does not exist"):
        toon_core.write_image(tmp_path / "no_folder" / "a.png", rgba)
    with pytest.raises(toon_core.ToonError, match="png or .exr"):
        toon_core.write_image(tmp_path / "a.jpg", rgba)
    target = tmp_path / "keep.exr"
    target.write_bytes(b"previous")
    with pytest.raises(Exception):
        toon_core.write_image(target, np.full((2, 2, 4), 'x'))  # fails while encoding
    assert target.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.exr"]
