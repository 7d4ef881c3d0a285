"""Object and material lines: an outer line wherever the identity changes, also where depths touch."""

import dataclasses

import numpy as np
import pytest

import toon_core
from toon_core.styles import neighbours as nb
from toon_core.styles.stylize import FrameWork
from toon_core.synthetic import sphere_on_floor

from synthetic_passes import flat_passes


def contact_pairs(passes):
    """Pairs of foreground pixels on different objects whose depths nearly touch (within 4 %): the contact."""
    pairs = []
    for axis in nb.AXES:
        fg = nb.first(passes.foreground, axis) & nb.second(passes.foreground, axis)
        a, b = nb.first(passes.depth, axis), nb.second(passes.depth, axis)
        touching = np.abs(a - b) < 0.04 * np.minimum(a, b)
        different = nb.first(passes.object_id, axis) != nb.second(passes.object_id, axis)
        pairs.append((axis, fg & touching & different))
    return pairs


def share_on_outer_line(passes, ids, **params):
    """Fraction of the contact pairs with outer-line coverage of at least 0.5 on one of their pixels."""
    style = toon_core.ToonParams(inner_lines=False, **params)
    cover = FrameWork(ids).outer(style).astype(np.float32)
    inked = total = 0
    for axis, contact in contact_pairs(passes):
        on = np.maximum(nb.first(cover, axis), nb.second(cover, axis)) >= 0.5
        inked += (on & contact).sum()
        total += contact.sum()
    assert total >= 20, "the scene has a contact edge"
    return inked / total


@pytest.mark.parametrize("antialias", [True, False])
def test_a_sphere_resting_on_a_floor_keeps_a_black_outer_line_where_they_touch(antialias):
    passes = sphere_on_floor(480, 270)
    assert share_on_outer_line(passes, passes, antialias=antialias) >= 0.9
    no_ids = dataclasses.replace(passes, object_id=None, object_index=None)
    assert share_on_outer_line(passes, no_ids, antialias=antialias) < 0.8  # depths alone miss the contact
    assert share_on_outer_line(passes, passes, antialias=antialias, object_lines=False) < 0.8


def test_toon_paints_the_contact_black():
    passes = sphere_on_floor(480, 270)
    rgb = toon_core.stylize(passes, "toon", antialias=False)[..., :3]
    for axis, contact in contact_pairs(passes):
        black = np.all(nb.first(rgb, axis) == 0, -1) | np.all(nb.second(rgb, axis) == 0, -1)
        assert black[contact].mean() >= 0.9


def test_material_lines_only_when_asked():
    depth = np.full((8, 12), 3.0, np.float32)  # one flat card, two materials, one object
    material = np.zeros((8, 12), np.float32)
    material[:, 6:] = 7.0
    passes = flat_passes(depth, object_id=np.ones((8, 12), np.float32), material_id=material)
    plain = toon_core.stylize(passes, "debug", shading="flat")[..., :3]
    lined = toon_core.stylize(passes, "debug", shading="flat", material_lines=True)[..., :3]
    red = lambda rgb: np.all(rgb == (1, 0, 0), -1)
    assert not red(plain)[:, 1:-1][1:-1].any()  # only the card's own border
    assert red(lined)[2:-2, 5].all() and not red(lined)[2:-2, 2:4].any()


def two_touching_cards(index_left=1.0, index_right=2.0):
    """Two flat cards side by side at the same depth (their depths touch): only their object
    indices tell them apart.  Background around them."""
    depth = np.full((12, 20), 1e10, np.float32)
    depth[2:10, 2:18] = 4.0
    index = np.zeros((12, 20), np.float32)
    index[2:10, 2:10] = index_left
    index[2:10, 10:18] = index_right
    normal = np.zeros((12, 20, 3), np.float32)
    normal[2:10, 2:18, 2] = 1.0
    alpha = (depth < 1e9).astype(np.float32)
    light = np.ones((12, 20, 3), np.float32)
    return toon_core.Passes(depth=depth, normal=normal, albedo=np.full((12, 20, 3), 0.5, np.float32),
                            light=light, alpha=alpha, object_index=index)


@pytest.mark.parametrize("antialias", [True, False])
def test_object_index_passes_draw_the_contact_as_the_exr_path_does(tmp_path, antialias):
    passes = two_touching_cards()
    style = toon_core.ToonParams(inner_lines=False, antialias=antialias)
    cover = FrameWork(passes).outer(style).astype(np.float32)
    assert (cover[3:9, 9:11].max(axis=1) >= 0.5).all(), "a line between the two objects"
    assert not cover[3:9, 4:7].any()  # none inside a card
    read = toon_core.read_passes(toon_core.write_passes(tmp_path / "cards.exr", passes))
    assert np.array_equal(read.object_id, passes.object_id)
    assert np.array_equal(FrameWork(read).outer(style).astype(np.float32), cover)
    for name in ("toon", "debug"):
        assert np.array_equal(toon_core.stylize(passes, name, antialias=antialias),
                              toon_core.stylize(read, name, antialias=antialias))


def test_an_object_index_of_zeros_is_no_identity():
    passes = two_touching_cards(0.0, 0.0)
    assert passes.object_id is None
    style = toon_core.ToonParams(inner_lines=False, antialias=False)
    assert not FrameWork(passes).outer(style)[3:9, 9:11].any()
    given = dataclasses.replace(passes, object_id=np.ones((12, 20), np.float32))
    assert np.array_equal(given.object_id, np.ones((12, 20)))  # an object_id given wins over the index
