"""Light smoothing that stops at edges: noise goes, light never crosses silhouettes, depth jumps,
creases, object boundaries or sharp shadow edges."""

import numpy as np
import pytest

import toon_core
from toon_core.colour import luminance
from toon_core.styles.intensity import shade
from toon_core.styles.smoothing import box_stages, smooth_light
from toon_core.styles.toon import toon_bands
from toon_core.synthetic import sphere_on_floor

from toon_core.measures import hue_of, near, small_islands
from synthetic_passes import flat_passes


def smoothed(passes, radius, light=None, **options):
    return smooth_light(passes.light if light is None else light, radius, foreground=passes.foreground,
                        depth=passes.depth, normal=passes.normal, identity=passes.object_id, **options)


@pytest.mark.parametrize("radius", range(1, 14))
def test_box_stages_convolve_to_exactly_the_uniform_box(radius):
    kernel = np.ones(1)
    for stride, half in box_stages(radius):
        stage = np.zeros(2 * half * stride + 1)
        stage[::stride] = 1
        kernel = np.convolve(kernel, stage)
    assert kernel.tolist() == [1.0] * (2 * radius + 1)


def test_a_connected_surface_is_averaged_over_the_box_and_rows_never_wrap():
    rng = np.random.default_rng(5)
    light = 0.5 + 0.5 * rng.random((9, 12), dtype=np.float32)  # no step as large as a shadow edge
    passes = flat_passes(np.full((9, 12), 3.0), light=np.repeat(light[..., None], 3, axis=-1))
    out = smoothed(passes, 1, light=light)
    padded = np.pad(light, 1)
    ones = np.pad(np.ones_like(light), 1)
    sums = sum(padded[1 + dy:10 + dy, 1 + dx:13 + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1))
    counts = sum(ones[1 + dy:10 + dy, 1 + dx:13 + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1))
    np.testing.assert_allclose(out, sums / counts, rtol=1e-5)  # cut off (not wrapped) at the borders


def two_halves(**changes):
    """A card whose left and right halves are lit 1.0 and 0.1, split by whatever ``changes`` say."""
    height, width = 12, 20
    depth = np.full((height, width), 4.0, np.float32)
    normal = np.zeros((height, width, 3), np.float32)
    normal[..., 2] = 1
    light = np.full((height, width, 3), 1.0, np.float32)
    light[:, width // 2:] = 0.1
    extra = {}
    if "depth" in changes:
        depth[:, width // 2:] = 4.5
    if "normal" in changes:  # a 45-degree crease
        normal[:, width // 2:] = (np.sqrt(0.5), 0, np.sqrt(0.5))
    if "object_id" in changes:
        ids = np.ones((height, width), np.float32)
        ids[:, width // 2:] = 7
        extra["object_id"] = ids
    if "background" in changes:
        depth[:, width // 2 - 1] = 1e10
    return flat_passes(depth, normal=normal, light=light, **extra)


@pytest.mark.parametrize("edge", ["depth", "normal", "object_id", "background"])
def test_light_never_crosses_an_edge(edge):
    passes = two_halves(**{edge: True})
    out = smoothed(passes, 4)
    fg = passes.foreground
    np.testing.assert_allclose(out[fg], passes.light[fg], rtol=1e-6)  # each half keeps its own light


def test_with_a_shadow_ratio_a_large_step_in_the_light_stops_it_and_a_small_one_does_not():
    plain = two_halves()  # one flat surface, lit 1.0 and 0.1: a sharp shadow edge
    out = smooth_light(plain.light, 4, foreground=plain.foreground, depth=plain.depth, normal=plain.normal,
                       shadow_ratio=6.0)
    np.testing.assert_allclose(out, plain.light, rtol=1e-6)
    softer = plain.light.copy()
    softer[:, 10:] = 0.6  # a step of less than the ratio: that is smoothed
    out = smooth_light(softer, 4, foreground=plain.foreground, depth=plain.depth, normal=plain.normal,
                       shadow_ratio=6.0)
    assert 0.6 < out[0, 9, 0] < 1.0
    by_default = smooth_light(plain.light, 4, foreground=plain.foreground, depth=plain.depth, normal=plain.normal)
    assert 0.1 < by_default[0, 10, 0] < by_default[0, 9, 0] < 1.0  # off by default: the edge is softened


def test_a_steep_plane_is_smoothed_all_over():
    # the floor of the scene seen at grazing angles: inverse depth changes fast but linearly
    clean = sphere_on_floor(480, 270)
    noisy = sphere_on_floor(480, 270, noise_seed=3)
    floor = (clean.object_id == 1) & ~near(~((clean.object_id == 1)), 5)
    raw_error = np.abs(luminance(noisy.light) - luminance(clean.light))[floor]
    error = np.abs(luminance(smoothed(noisy, 4)) - luminance(smoothed(clean, 4)))[floor]
    assert error.mean() < raw_error.mean() / 4


@pytest.fixture(scope="module")
def scene():
    clean = sphere_on_floor(960, 540)
    noisy = [sphere_on_floor(960, 540, noise_seed=seed) for seed in (1, 2)]
    return clean, noisy


DEFAULT = toon_core.PRESETS["toon"].light_smoothing


CLEANUP = toon_core.PRESETS["toon"].band_cleanup


def light_bands(passes, radius, layers=5, cleanup=0):
    """The bands of the light level; ``cleanup`` passes of the toon's band cleanup (none by default)."""
    return toon_bands(shade(passes, "scene", light_smoothing=radius), layers=layers, cleanup=cleanup)


def test_noisy_bands_agree_with_the_noise_free_bands(scene):
    clean, noisy = scene
    fg = clean.foreground
    truth = light_bands(clean, DEFAULT)  # as the reference: the noise-free render, same defaults
    exact = light_bands(clean, 0)
    ids = clean.object_id
    edges = ~fg
    edges[:, 1:] |= ids[:, 1:] != ids[:, :-1]
    edges[1:] |= ids[1:] != ids[:-1]
    near_edges = near(edges, 3) & fg
    for passes in noisy:
        bands = light_bands(passes, DEFAULT)
        assert np.mean(bands[fg] == truth[fg]) >= 0.98
        assert np.mean(bands[near_edges] == truth[near_edges]) >= 0.95
        # against the unsmoothed noise-free light: the smoothing only widens shadow edges a little
        assert np.mean(bands[fg] == exact[fg]) >= 0.96
        unsmoothed = light_bands(passes, 0)
        assert np.mean(unsmoothed[fg] == exact[fg]) < 0.97  # the noise is there to remove


def test_small_band_islands_are_rare(scene):
    clean, noisy = scene
    fg = clean.foreground
    for passes in noisy:
        smoothed = small_islands(light_bands(passes, DEFAULT), fg) / fg.sum() * 1e4
        drawn = small_islands(light_bands(passes, DEFAULT, cleanup=CLEANUP), fg) / fg.sum() * 1e4
        before = small_islands(light_bands(passes, 0), fg) / fg.sum() * 1e4
        # the measure, on the toon's bands as drawn: at most 1 per 10,000 foreground pixels
        assert drawn <= 1.0 and drawn < before / 50, (drawn, before)
        assert drawn < smoothed  # the cleanup removes some of the islands the smoothing leaves


def test_pixels_next_to_silhouettes_and_contacts_keep_their_own_light():
    clean = sphere_on_floor(960, 540)
    fg = clean.foreground
    ids = clean.object_id
    edges = ~fg
    edges[:, 1:] |= ids[:, 1:] != ids[:, :-1]
    edges[:, :-1] |= ids[:, 1:] != ids[:, :-1]
    edges[1:] |= ids[1:] != ids[:-1]
    edges[:-1] |= ids[1:] != ids[:-1]
    rim = near(edges, 2) & fg  # within 2 px of a silhouette or of the sphere-floor contact
    for identity in (ids, None):  # with object ids, and from depth and normals alone
        out = smooth_light(clean.light, 4, foreground=fg, depth=clean.depth, normal=clean.normal,
                           identity=identity)
        own = luminance(clean.light)[rim]
        error = np.abs(luminance(out)[rim] - own) / np.maximum(own, 0.05)
        assert np.mean(error < 0.1) >= 0.97, identity is None


@pytest.mark.parametrize("band_source", ["light", "lit_colour"])
def test_no_coloured_speckle_in_the_shadows(scene, band_source):
    from toon_core.colour import srgb_decode

    clean, noisy = scene
    fg = clean.foreground
    options = dict(outer_lines=False, inner_lines=False, band_source=band_source, antialias=False)
    truth = hue_of(srgb_decode(toon_core.stylize(clean, "toon", **options)[..., :3]))  # same defaults
    for passes in noisy[:1]:
        hue = hue_of(srgb_decode(toon_core.stylize(passes, "toon", **options)[..., :3]))
        close = np.abs(hue - truth).max(axis=-1) <= 0.1 * truth.max(axis=-1)
        assert np.mean(close[fg]) >= 0.99
        raw = hue_of(srgb_decode(toon_core.stylize(passes, "toon", **{**options, "light_smoothing": 0})[..., :3]))
        if band_source == "lit_colour":  # the hue of the raw light speckles
            assert np.mean((np.abs(raw - truth).max(axis=-1) <= 0.1 * truth.max(axis=-1))[fg]) < 0.97


@pytest.mark.parametrize("block_rows", [None, 16])
def test_the_pairs_collected_while_smoothing_are_the_lines_candidates_and_give_the_same_lines(block_rows,
                                                                                             monkeypatch):
    monkeypatch.setenv("TOON_CORE_BACKEND", "numpy")  # the reference collects; the compiled kernel leaves it
    from toon_core.styles import neighbours as nb
    from toon_core.styles.outlines import inner_line_pairs, outer_line_pairs, weak_threshold
    from toon_core.styles.smoothing import LineCandidates

    passes = sphere_on_floor(160, 96, noise_seed=3, textured=True)
    assert passes.object_id is not None
    weak = weak_threshold(0.8, 0.6)
    found = LineCandidates(passes.shape, crease_threshold=weak, depth_threshold=0.02, identity_changes=True)
    plain = smoothed(passes, 4, light=passes.light[..., 1], block_rows=block_rows)
    collected = smoothed(passes, 4, light=passes.light[..., 1], block_rows=block_rows, candidates=found)
    assert np.array_equal(plain, collected)  # collecting changes nothing in the light
    fg, ids = passes.foreground, passes.object_id
    inverse = np.float32(1) / passes.depth
    for axis in nb.AXES:
        both = nb.first(fg, axis) & nb.second(fg, axis)
        dot = sum(nb.first(passes.normal[..., c], axis) * nb.second(passes.normal[..., c], axis) for c in range(3))
        turning = np.flatnonzero((dot < np.float32(weak)) & both)
        step = np.abs(nb.second(inverse, axis) - nb.first(inverse, axis))
        limit = np.minimum(nb.first(inverse, axis) * np.float32(0.02), nb.second(inverse, axis) * np.float32(0.02))
        steps = np.flatnonzero((step > limit) & both)
        changes = np.flatnonzero((nb.first(ids, axis) != nb.second(ids, axis)) & both)
        assert turning.size > 20 and steps.size > 20 and changes.size > 20  # the sphere's outline on the floor
        assert np.array_equal(found.pairs("creases")[axis], turning)
        assert np.array_equal(found.pairs("steps")[axis], steps)
        assert np.array_equal(found.pairs("changes")[axis], changes)
    lines = [
        (inner_line_pairs(passes.normal, fg, depth=passes.depth, threshold=0.8, continue_threshold=weak),
         inner_line_pairs(passes.normal, fg, depth=passes.depth, threshold=0.8, continue_threshold=weak,
                          candidates=found.pairs("creases"))),
        (outer_line_pairs(passes.depth, fg, threshold=0.02, identities=(ids,)),
         outer_line_pairs(passes.depth, fg, threshold=0.02, identities=(ids,), candidates=found.pairs("steps"),
                          changes=(found.pairs("changes"),))),
    ]
    for searched, given in lines:
        for axis in nb.AXES:
            assert searched[axis][0].any() or searched[axis][1].any()
            for mark_searched, mark_given in zip(searched[axis], given[axis]):
                assert np.array_equal(mark_searched, mark_given)


def test_blocks_of_rows_and_their_pieces_give_the_light_smoothed_all_at_once(monkeypatch):
    from toon_core.styles import smoothing

    # depth jumps, creases and holes every few pixels: every link's depth test reads the steps beside it
    rng = np.random.default_rng(3)
    height, width = 300, 700
    depth = (5 + rng.random((height, width)) * 0.02).astype(np.float32)
    jumps = rng.random((height, width)) < 0.05
    depth[jumps] *= rng.choice([1.02, 1.05, 1.3, 0.97], size=int(jumps.sum())).astype(np.float32)
    depth[rng.random((height, width)) < 0.02] = 1e10
    normal = np.zeros((height, width, 3), np.float32)
    normal[..., 2] = 1
    normal[rng.random((height, width)) < 0.05, 0] = 0.6
    light = rng.random((height, width, 3)).astype(np.float32)
    passes = toon_core.Passes(depth=depth, normal=normal, albedo=light, light=light)
    monkeypatch.setattr(smoothing, "BLOCK_PIXELS", width * 16)  # pieces of 16 rows
    pieces = {block_rows: smoothed(passes, 4, light=light[..., 0], block_rows=block_rows)
              for block_rows in (None, 40, 128)}
    monkeypatch.setattr(smoothing, "BLOCK_PIXELS", 1 << 30)  # one piece: all rows at once
    whole = smoothed(passes, 4, light=light[..., 0])
    assert np.count_nonzero(whole != light[..., 0] * passes.foreground) > 0.5 * passes.foreground.sum()
    for block_rows, smoothed_light in pieces.items():
        assert np.array_equal(smoothed_light, whole), block_rows
