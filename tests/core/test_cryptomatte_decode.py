"""Cryptomatte identity: the id of the highest-coverage rank, read from Blender's layer names."""

import numpy as np
import pytest

import toon_core
from toon_core.io import cryptomatte
from toon_core.synthetic import still_life

ID_A, ID_B, ID_C = np.float32(1.5e-3), np.float32(-7.25e10), np.float32(3.0e5)


def ranked(ids, coverages):
    return [np.asarray(i, np.float32) for i in ids], [np.asarray(c, np.float32) for c in coverages]


def test_the_highest_coverage_rank_wins_and_uncovered_pixels_are_zero():
    ids, coverages = ranked(
        [[[ID_A, ID_A, 0.0]], [[ID_B, ID_B, 0.0]], [[ID_C, ID_C, 0.0]]],
        [[[0.6, 0.3, 0.0]], [[0.4, 0.25, 0.0]], [[0.0, 0.45, 0.0]]],
    )
    before = [i.copy() for i in ids]
    top = cryptomatte.top_ids(ids, coverages)
    assert top.dtype == np.float32 and top.shape == (1, 3)
    assert top[0, 0] == ID_A and top[0, 1] == ID_C and top[0, 2] == 0.0
    assert all(np.array_equal(a, b) for a, b in zip(ids, before))


def test_ties_go_to_the_lower_rank():
    ids, coverages = ranked([[[ID_A]], [[ID_B]]], [[[0.5]], [[0.5]]])
    assert cryptomatte.top_ids(ids, coverages)[0, 0] == ID_A


def test_rank_channels_follow_blenders_layers_in_order():
    names = [f"Paint.CryptoObject0{level}.{c}" for level in (1, 0) for c in "rgba"] + ["Paint.Depth.Z"]
    ranks = cryptomatte.rank_channels(names, "Paint.CryptoObject")
    assert ranks == [("Paint.CryptoObject00.r", "Paint.CryptoObject00.g"),
                     ("Paint.CryptoObject00.b", "Paint.CryptoObject00.a"),
                     ("Paint.CryptoObject01.r", "Paint.CryptoObject01.g"),
                     ("Paint.CryptoObject01.b", "Paint.CryptoObject01.a")]
    assert cryptomatte.rank_channels(names, "Paint.CryptoMaterial") == []


def test_type_names_come_from_the_header_first():
    header = {"cryptomatte/abc1234/name": "crypto_object", "cryptomatte/ffff000/name": "crypto_material"}
    assert cryptomatte.type_names(header, "object", layer="L")[0] == "crypto_object"
    assert "L.CryptoObject" in cryptomatte.type_names(header, "object", layer="L")
    with pytest.raises(ValueError):
        cryptomatte.type_names(header, "camera")


def _with_cryptomatte(tmp_path, layout):
    """A still life written as Blender would, then Cryptomatte object layers added: left half A, right half B."""
    import OpenEXR

    passes = still_life(32, 24)
    path = toon_core.write_passes(tmp_path / f"{layout}.exr", passes, layout=layout)
    h, w = passes.depth.shape
    ids0 = np.where(np.arange(w) < w // 2, ID_A, ID_B).astype(np.float32)[None].repeat(h, 0)
    ids1 = np.where(np.arange(w) < w // 2, ID_B, ID_A).astype(np.float32)[None].repeat(h, 0)
    cov0 = np.full((h, w), 0.7, np.float32)
    cov1 = np.full((h, w), 0.3, np.float32)
    crypto = {"ViewLayer.CryptoObject00.r": ids0, "ViewLayer.CryptoObject00.g": cov0,
              "ViewLayer.CryptoObject00.b": ids1, "ViewLayer.CryptoObject00.a": cov1}
    with OpenEXR.File(str(path), separate_channels=True) as exr:
        parts = [(p.name(), dict(p.header), {n: OpenEXR.Channel(c.pixels) for n, c in p.channels.items()})
                 for p in exr.parts]
    for _, header, _ in parts:
        header.pop("channels", None), header.pop("chunkCount", None), header.pop("name", None)
    if layout == "blender4":
        name, header, channels = parts[0]
        channels.update({k: OpenEXR.Channel(v) for k, v in crypto.items()})
        OpenEXR.File(header, channels).write(str(path))
    else:
        out = [OpenEXR.Part(h_, c, name=n) for n, h_, c in parts]
        out.append(OpenEXR.Part(dict(parts[0][1]), {k: OpenEXR.Channel(v) for k, v in crypto.items()},
                                name="ViewLayer.CryptoObject00"))
        OpenEXR.File(out).write(str(path))
    return path, w


@pytest.mark.parametrize("layout", ["blender5", "blender4"])
def test_read_passes_decodes_the_object_identity(tmp_path, layout):
    path, width = _with_cryptomatte(tmp_path, layout)
    passes = toon_core.read_passes(path)
    assert passes.object_id is not None and passes.object_id.dtype == np.float32
    assert np.all(passes.object_id[:, : width // 2] == ID_A)
    assert np.all(passes.object_id[:, width // 2:] == ID_B)
    assert passes.material_id is None


def test_pass_map_names_an_id_channel_or_a_cryptomatte_type(tmp_path):
    path, width = _with_cryptomatte(tmp_path, "blender5")
    by_type = toon_core.read_passes(path, pass_map={"material_id": "ViewLayer.CryptoObject"})
    assert np.all(by_type.material_id[:, : width // 2] == ID_A)
    by_channel = toon_core.read_passes(path, pass_map={"object_id": "ViewLayer.Depth.Z"})
    assert np.array_equal(by_channel.object_id, by_channel.depth)
    with pytest.raises(toon_core.PassError, match="object_id='nothing' matches nothing"):
        toon_core.read_passes(path, pass_map={"object_id": "nothing"})


def test_the_object_index_is_the_identity_only_where_pass_indices_are_set(tmp_path):
    import dataclasses

    passes = still_life(32, 24)
    unset = dataclasses.replace(passes, object_index=np.zeros_like(passes.depth), object_id=None)
    index = np.where(np.arange(32) < 16, 1.0, 2.0).astype(np.float32)[None].repeat(24, 0)
    indexed = dataclasses.replace(passes, object_index=index, object_id=None)
    assert toon_core.read_passes(toon_core.write_passes(tmp_path / "unset.exr", unset)).object_id is None
    read = toon_core.read_passes(toon_core.write_passes(tmp_path / "set.exr", indexed))
    assert np.array_equal(read.object_id, index)
