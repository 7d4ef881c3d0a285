"""The Blender extension through Blender's own extension mechanism, real renders.

The extension folder (blender_addon/) is linked into the ``user_default``
repository of a temporary BLENDER_USER_RESOURCES and enabled with
``addon_utils.enable("bl_ext.user_default.toon_render")``, as Blender does.
Scenes are tiny (64x48, 4 samples) so each render takes a fraction of a second.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
import addon_utils  # noqa: E402  (ships with bpy)
import toon_core  # noqa: E402
from toon_core.io.image_io import read_png  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
ADDON_DIR = ROOT / "blender_addon"
BLEND_FILES = ROOT / "blend_files"
EXTENSION_ID = "toon_render"
MODULE = f"bl_ext.user_default.{EXTENSION_ID}"
RESULT = "Toon Result"


# --------------------------------------------------------------------------
# Fixtures


@pytest.fixture(scope="module")
def user_resources(tmp_path_factory):
    """A temporary Blender user folder whose user_default repository holds a link to blender_addon/."""
    folder = tmp_path_factory.mktemp("blender_user")
    previous = os.environ.get("BLENDER_USER_RESOURCES")
    os.environ["BLENDER_USER_RESOURCES"] = str(folder)
    try:
        repo = Path(bpy.utils.user_resource("EXTENSIONS", path="user_default", create=True))
        assert repo.is_relative_to(folder)
        (repo / EXTENSION_ID).symlink_to(ADDON_DIR, target_is_directory=True)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        _reload_repositories()
        yield folder
    finally:
        if MODULE in bpy.context.preferences.addons:
            addon_utils.disable(MODULE, default_set=True)
        if previous is None:
            os.environ.pop("BLENDER_USER_RESOURCES", None)
        else:
            os.environ["BLENDER_USER_RESOURCES"] = previous
        _reload_repositories()


def _reload_repositories():
    """Make bl_ext.user_default follow BLENDER_USER_RESOURCES, also when bpy was imported earlier.

    Blender maps repositories to bl_ext packages when preferences change;
    switching user_default off and on again is that change.
    """
    repo = next(r for r in bpy.context.preferences.extensions.repos if r.module == "user_default")
    repo.enabled = False
    repo.enabled = True
    bpy.ops.extensions.repo_refresh_all()


def _enable():
    bpy.ops.extensions.repo_refresh_all()
    module = addon_utils.enable(MODULE, default_set=True, handle_error=_raise)
    assert module is not None, f"{MODULE} did not enable"
    return module


def _raise(error):
    raise error


@pytest.fixture
def extension(user_resources):
    """Factory settings (which disable add-ons), then the extension enabled; disabled afterwards."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    module = _enable()
    yield module
    if MODULE in bpy.context.preferences.addons:
        addon_utils.disable(MODULE, default_set=True)


@pytest.fixture
def renders():
    """Counts renders of the scenes (render_pre calls) while the test runs.

    The light denoising's compositor-only render of its temporary scene is not one.
    """
    calls = []

    @bpy.app.handlers.persistent  # survives opening a sample .blend
    def count(scene, *_args):
        if scene.name != ".toon_denoise":  # render_passes.DENOISE_SCENE
            calls.append(1)

    bpy.app.handlers.render_pre.append(count)
    yield calls
    if count in bpy.app.handlers.render_pre:
        bpy.app.handlers.render_pre.remove(count)


def tiny_scene(*, passes_off: bool = True):
    """Cube, camera and sun in the current (empty) scene: Cycles, 64x48, 4 samples."""
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 4
    scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    scene.render.resolution_percentage = 100
    cube = bpy.data.objects.new("Cube", _cube_mesh())
    cube.rotation_euler = (0.3, 0.2, 0.6)
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    camera.location = (4.0, -4.0, 3.0)
    camera.rotation_euler = (math.radians(63), 0.0, math.radians(45))
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.rotation_euler = (0.6, 0.2, 0.3)
    for obj in (cube, camera, sun):
        scene.collection.objects.link(obj)
    scene.camera = camera
    if passes_off:
        assert not scene.view_layers[0].use_pass_normal
    return scene


def _cube_mesh():
    mesh = bpy.data.meshes.new("Cube")
    corners = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    mesh.from_pydata(corners, [], faces)
    mesh.update()
    return mesh


def sample_scene(name: str, tmp_path: Path):
    """One of blend_files/ made tiny, output redirected into tmp_path."""
    path = BLEND_FILES / f"{name}.blend"
    if not path.exists():
        pytest.skip(f"{path} not generated yet")
    bpy.ops.wm.open_mainfile(filepath=str(path))
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    scene.render.resolution_percentage = 100
    scene.cycles.samples = 4
    scene.render.filepath = str(tmp_path / "render" / f"{name}_####")
    return scene


def result_pixels() -> np.ndarray:
    """Toon Result as (H, W, 4), row 0 at the top (bpy pixels run bottom-up)."""
    image = bpy.data.images[RESULT]
    width, height = image.size
    pixels = np.empty(width * height * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    return pixels.reshape(height, width, 4)[::-1]


def expected_rgba(scene) -> np.ndarray:
    """What the core makes of the scene's last passes with the panel's parameters."""
    properties = importlib.import_module(f"{MODULE}.properties")
    passes = toon_core.read_passes(scene.toon.last_passes)
    return toon_core.stylize(passes, properties.style_params(scene.toon))


def assert_shows(rgba: np.ndarray) -> None:
    """Toon Result holds ``rgba`` (8-bit), the right way up."""
    shown = result_pixels()
    assert shown.shape == rgba.shape
    assert np.abs(shown - rgba).max() <= 0.5 / 255 + 1e-6


def output_settings(scene) -> dict:
    """Everything the user set for the output, the passes and the samples."""
    def plain(owner):
        return {
            p.identifier: getattr(owner, p.identifier)
            for p in owner.bl_rna.properties
            if p.type in {"BOOLEAN", "INT", "FLOAT", "STRING", "ENUM"}
            and getattr(p, "array_length", 0) == 0 and p.identifier != "rna_type"
        }

    render = scene.render
    return {
        "image_settings": plain(render.image_settings),
        "render": {k: getattr(render, k) for k in (
            "filepath", "film_transparent", "use_file_extension", "resolution_x",
            "resolution_y", "resolution_percentage", "use_sequencer", "engine")},
        "cycles": (scene.cycles.samples, scene.cycles.use_denoising),
        "passes": {k: getattr(layer, k) for layer in scene.view_layers
                   for k in dir(layer) if k.startswith("use_pass_")},
        "frame": scene.frame_current,
    }


# --------------------------------------------------------------------------
# Enabling and disabling


def _registered_classes() -> set[str]:
    found, stack = set(), [bpy.types.bpy_struct]
    while stack:
        cls = stack.pop()
        for sub in cls.__subclasses__():
            stack.append(sub)
            if getattr(sub, "is_registered", False):
                found.add(f"{sub.__module__}.{sub.__qualname__}")
    return found


def _footprint() -> dict:
    """What an add-on can leave behind: handlers, classes, ID properties, operators."""
    return {
        "handlers": {
            name: [f"{getattr(f, '__module__', '')}.{getattr(f, '__qualname__', f)}" for f in handlers]
            for name in dir(bpy.app.handlers)
            if isinstance(handlers := getattr(bpy.app.handlers, name), list)
        },
        "classes": _registered_classes(),
        "properties": {
            t.__name__: sorted(t.bl_rna.properties.keys())
            for t in (bpy.types.Scene, bpy.types.WindowManager, bpy.types.Object, bpy.types.ViewLayer)
        },
        "operators": sorted(dir(bpy.ops.toon)),
        "type_attributes": {
            t.__name__: sorted(vars(t)) for t in (bpy.types.Scene, bpy.types.WindowManager)
        },
    }


def test_enable_twice_then_disable_leaves_nothing(user_resources):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    before = _footprint()

    module = _enable()
    enabled = _footprint()
    added = enabled["classes"] - before["classes"]
    assert {c.rsplit(".", 1)[1] for c in added} >= {
        "TOON_OT_setup_passes", "TOON_OT_render_stylized", "TOON_OT_restylize",
        "TOON_PT_render", "TOON_PG_settings", *(f"TOON_PG_{p}" for p in toon_core.PRESETS)}
    assert all(c.startswith(MODULE) for c in added)
    assert "toon" in enabled["properties"]["Scene"]
    assert enabled["handlers"]["render_write"] == before["handlers"]["render_write"] + [
        f"{MODULE}.handlers.toon_stylize_written_frame"]
    assert {"setup_passes", "render_stylized", "restylize"} <= set(enabled["operators"])
    assert "toon_passes_cache" in enabled["type_attributes"]["WindowManager"]

    # Enabling again (Blender unregisters, then registers) and a second register() are harmless.
    _enable()
    assert _footprint() == enabled
    module.register()
    assert _footprint() == enabled

    addon_utils.disable(MODULE, default_set=True)
    assert MODULE not in bpy.context.preferences.addons
    assert _footprint() == before


def test_reenabled_extension_still_works(extension, renders):
    addon_utils.disable(MODULE, default_set=True)
    _enable()
    tiny_scene()
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    assert tuple(bpy.data.images[RESULT].size) == (64, 48)
    assert len(renders) == 1


# --------------------------------------------------------------------------
# Properties derived from the core's dataclasses


def test_properties_have_the_fields_of_the_core_dataclasses(extension):
    scene = tiny_scene()
    settings = scene.toon
    style_items = settings.bl_rna.properties["style"].enum_items.keys()
    assert list(style_items) == list(toon_core.PRESETS)
    # Every style class is reachable through some preset, so each has its properties.
    assert {type(p) for p in toon_core.PRESETS.values()} == set(toon_core.styles.params.STYLE_CLASSES.values())
    for name, preset in toon_core.PRESETS.items():
        group = getattr(settings, f"params_{name}")
        rna = group.bl_rna.properties
        own = [k for k in rna.keys() if k not in ("rna_type", "name")]
        fields = [f.name for f in dataclasses.fields(type(preset))]
        assert own == fields, f"{name}: properties {own} != dataclass fields {fields}"
        for spec in toon_core.parameter_specs(type(preset)):
            prop = rna[spec.name]
            value = getattr(preset, spec.name)
            expected_type = {"bool": "BOOLEAN", "int": "INT", "float": "FLOAT", "choice": "ENUM"}[spec.kind]
            assert prop.type == expected_type, spec.name
            assert prop.description == spec.help
            assert prop.name == spec.label
            if spec.kind == "choice":
                assert tuple(prop.enum_items.keys()) == spec.choices
                assert prop.default == value
            elif spec.kind in ("int", "float"):
                assert prop.hard_min == pytest.approx(spec.minimum, rel=1e-6)
                assert prop.hard_max == pytest.approx(spec.maximum, rel=1e-6)
                assert prop.default == pytest.approx(value, rel=1e-6)
            else:
                assert prop.default == value
        # The panel's values are the preset's until the user changes them.
        settings.style = name
        params = importlib.import_module(f"{MODULE}.properties").style_params(settings)
        assert type(params) is type(preset)
        for key, value in preset.as_dict().items():
            expected = value if isinstance(value, (str, bool)) else pytest.approx(value, rel=1e-6)
            assert getattr(params, key) == expected, (name, key)


def test_a_new_core_parameter_becomes_a_property_without_addon_edits(extension):
    properties = importlib.import_module(f"{MODULE}.properties")

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class WobblyParams(toon_core.ToonParams):
        style = "wobbly"
        wobble: float = dataclasses.field(
            default=0.25, metadata={"help": "How much lines wobble.", "min": 0.0, "max": 2.0, "choices": None})

    cls = properties._params_group("wobbly", WobblyParams())
    bpy.utils.register_class(cls)
    try:
        prop = cls.bl_rna.properties["wobble"]
        assert (prop.type, prop.name, prop.hard_max) == ("FLOAT", "Wobble", pytest.approx(2.0))
        assert prop.default == pytest.approx(0.25)
    finally:
        bpy.utils.unregister_class(cls)


# --------------------------------------------------------------------------
# Set Up Passes


def test_set_up_passes_enables_the_passes_on_the_active_view_layer(extension):
    scene = tiny_scene()
    layer = bpy.context.view_layer
    flags = ("use_pass_z", "use_pass_normal", "use_pass_diffuse_color", "use_pass_diffuse_direct",
             "use_pass_diffuse_indirect", "use_pass_object_index")
    assert not any(getattr(layer, f) for f in flags)
    assert bpy.ops.toon.setup_passes() == {"FINISHED"}
    assert all(getattr(layer, f) for f in flags)
    assert scene.render.film_transparent
    assert bpy.ops.toon.setup_passes() == {"FINISHED"}  # again: nothing to do, no error


# --------------------------------------------------------------------------
# Render Stylized


def test_render_stylized_fills_toon_result_and_keeps_the_output_settings(extension, renders, tmp_path):
    scene = tiny_scene()
    scene.render.filepath = str(tmp_path / "out" / "shot_####")
    scene.render.image_settings.file_format = "JPEG"
    scene.render.image_settings.quality = 77
    scene.frame_set(3)
    scene.toon.save_result = True
    before = output_settings(scene)

    assert bpy.ops.toon.render_stylized() == {"FINISHED"}

    assert len(renders) == 1
    assert output_settings(scene) == before
    image = bpy.data.images[RESULT]
    assert tuple(image.size) == (64, 48)
    assert image.colorspace_settings.name == "sRGB" and not image.is_float
    rgba = expected_rgba(scene)
    assert_shows(rgba)
    colours = np.unique(np.round(result_pixels()[..., :3] * 255).reshape(-1, 3), axis=0)
    assert len(colours) >= 3  # background, shading bands, lines: not a blank image
    # Saved beside the output, named after frame 3.
    saved = tmp_path / "out" / "shot_0003_toon.png"
    assert np.abs(read_png(saved) - rgba).max() <= 0.5 / 255 + 1e-6
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["shot_0003_toon.png"]

    # A smaller render resizes the same image.
    scene.render.resolution_percentage = 50
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    assert bpy.data.images[RESULT] == image and tuple(image.size) == (32, 24)
    assert len(renders) == 2


def test_render_stylized_on_a_sample_scene(extension, renders, tmp_path):
    scene = sample_scene("still_life", tmp_path)
    before = output_settings(scene)
    scene.toon.style = "pen"
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    assert output_settings(scene) == before
    assert len(renders) == 1
    assert_shows(expected_rgba(scene))
    assert not (tmp_path / "render").exists()  # nothing saved unless asked


def test_render_stylized_supersamples_and_denoises_as_the_panel_says(extension, renders):
    from toon_core.io.exr import read_exr
    from toon_core.styles.resample import downsample, supersampled_params

    scene = tiny_scene()
    assert scene.toon.denoise_light and scene.toon.supersample == 1  # the defaults
    scene.toon.supersample = 2
    scene.toon.params_toon.line_width = 2
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    header = read_exr(scene.toon.last_passes, header_only=True)
    assert header.size == (128, 96) and header.header["toonSupersample"] == "2"
    assert float(header.header["toonDenoiseSeconds"]) > 0
    properties = importlib.import_module(f"{MODULE}.properties")
    params = properties.style_params(scene.toon)
    expected = downsample(toon_core.stylize(toon_core.read_passes(scene.toon.last_passes),
                                            supersampled_params(params, 2)), 2)
    assert expected.shape == (48, 64, 4)
    assert_shows(expected)
    # Restylize keeps the supersampling of the passes it reuses, even after the setting changes.
    scene.toon.supersample = 1
    assert bpy.ops.toon.restylize() == {"FINISHED"}
    assert_shows(expected)
    # Denoise Light off: the light passes as rendered.
    scene.toon.denoise_light = False
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    header = read_exr(scene.toon.last_passes, header_only=True)
    assert header.size == (64, 48) and "toonDenoiseSeconds" not in header.header
    assert len(renders) == 2


@pytest.mark.parametrize("breakage", ["workbench", "no camera"])
def test_render_stylized_with_a_bad_scene_reports_and_changes_nothing(extension, renders, breakage):
    scene = tiny_scene()
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    good_passes, good_pixels = scene.toon.last_passes, result_pixels().copy()
    if breakage == "workbench":
        scene.render.engine = "BLENDER_WORKBENCH"
        message = "Workbench"
    else:
        scene.camera = None
        message = "no camera"
    before = output_settings(scene)

    with pytest.raises(RuntimeError, match=message):
        bpy.ops.toon.render_stylized()

    assert len(renders) == 1  # only the good render
    assert output_settings(scene) == before
    assert scene.toon.last_passes == good_passes
    assert np.array_equal(result_pixels(), good_pixels)


# --------------------------------------------------------------------------
# Restylize


def test_restylize_before_any_render_says_a_render_is_needed(extension, renders):
    tiny_scene()
    with pytest.raises(RuntimeError, match="needs a render"):
        bpy.ops.toon.restylize()
    assert RESULT not in bpy.data.images
    assert not renders


def test_changing_a_parameter_restylizes_without_rendering(extension, renders):
    scene = tiny_scene()
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    first = result_pixels().copy()
    assert len(renders) == 1

    scene.toon.params_toon.line_width = 3  # the update callback restylizes
    thick = result_pixels().copy()
    assert not np.array_equal(thick, first)
    assert_shows(expected_rgba(scene))
    dark = lambda rgba: int((rgba[..., :3].max(axis=-1) < 0.1).sum())  # noqa: E731
    assert dark(thick) > dark(first)  # wider lines: more ink

    scene.toon.style = "sketch"
    assert not np.array_equal(result_pixels(), thick)
    assert_shows(expected_rgba(scene))

    # The button does the same from the stored passes: overwrite the image, restylize.
    scene.toon.style = "toon"
    bpy.data.images[RESULT].pixels.foreach_set(np.zeros(64 * 48 * 4, dtype=np.float32))
    assert bpy.ops.toon.restylize() == {"FINISHED"}
    assert np.array_equal(result_pixels(), thick)
    assert len(renders) == 1


def test_restylize_reports_core_errors_with_the_core_message(extension, renders):
    scene = tiny_scene()
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    # A passes file without the passes the styles need (Combined only): the core's PassError.
    toon_core.write_image(Path(scene.toon.last_passes), np.zeros((48, 64, 4), np.float32))
    with pytest.raises(RuntimeError) as raised:
        bpy.ops.toon.restylize()
    with pytest.raises(toon_core.PassError) as core:
        toon_core.read_passes(scene.toon.last_passes)
    assert str(core.value) in str(raised.value)
    assert len(renders) == 1


def test_restylize_of_a_1080p_frame_reuses_its_passes(extension, renders):
    scene = tiny_scene()
    scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
    scene.cycles.samples = 1
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    times = []
    for width in (2, 1, 2):
        scene.toon.params_toon.line_width = width
        start = time.perf_counter()
        assert bpy.ops.toon.restylize() == {"FINISHED"}
        times.append(time.perf_counter() - start)
    assert tuple(bpy.data.images[RESULT].size) == (1920, 1080)
    assert len(renders) == 1
    # The figure is printed, not asserted (speed is the benchmarks' business: a loaded
    # machine must not fail a test); what is asserted is that no render happened.
    print(f"Restylize 1920x1080: {min(times) * 1000:.0f} ms (best of {len(times)})")


def test_restylize_keeps_the_frames_passes_in_memory_until_a_render_replaces_them(extension, renders):
    pipeline = importlib.import_module(f"{MODULE}.pipeline")
    cache = getattr(bpy.types.WindowManager, pipeline.CACHE_ATTRIBUTE)
    scene = tiny_scene()
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    reads = cache.reads
    for width in (2, 3):
        scene.toon.params_toon.line_width = width  # a live parameter change
        assert bpy.ops.toon.restylize() == {"FINISHED"}
    scene.toon.style = "pen"
    assert cache.reads == reads  # clicks and parameter changes: no EXR read again
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}  # a new render replaces them
    assert cache.reads == reads + 1
    assert bpy.ops.toon.restylize() == {"FINISHED"}
    assert cache.reads == reads + 1
    # Passes replaced behind its back (another frame's file in the same place): read afresh.
    path = Path(scene.toon.last_passes)
    replacement = path.with_name("other_frame.exr")
    replacement.write_bytes(path.read_bytes())
    os.replace(replacement, path)
    assert bpy.ops.toon.restylize() == {"FINISHED"}
    assert cache.reads == reads + 2
    assert len(renders) == 2


def test_restylize_after_the_resolution_changed_says_the_passes_are_out_of_date(extension, renders):
    pipeline = importlib.import_module(f"{MODULE}.pipeline")
    scene = tiny_scene()
    assert bpy.ops.toon.render_stylized() == {"FINISHED"}
    with warnings.catch_warnings():
        warnings.simplefilter("error", toon_core.ToonWarning)
        pipeline.stylize_last(scene, toon_core.preset("toon"))  # the same size: nothing to say
    rendered = tuple(bpy.data.images[RESULT].size)
    scene.render.resolution_x *= 2
    with pytest.warns(toon_core.ToonWarning, match=r"from a \d+x\d+ render.*now renders at .*Render Stylized"):
        pipeline.stylize_last(scene, toon_core.preset("toon"))
    assert bpy.ops.toon.restylize() == {"FINISHED"}  # still shown, with the warning reported
    assert tuple(bpy.data.images[RESULT].size) == rendered
    assert len(renders) == 1


# --------------------------------------------------------------------------
# Animation renders


def test_animation_render_writes_one_stylized_frame_per_frame(extension, tmp_path):
    scene = sample_scene("turntable", tmp_path)
    scene.frame_start, scene.frame_end = 1, 3
    scene.render.image_settings.file_format = "PNG"
    scene.toon.stylize_animation = True
    bpy.ops.render.render(animation=True)

    out = tmp_path / "render"
    names = sorted(p.name for p in out.iterdir())
    assert names == [f"turntable_000{f}{s}.png" for f in (1, 2, 3) for s in ("", "_toon")]
    frames = [read_png(out / f"turntable_000{f}_toon.png") for f in (1, 2, 3)]
    assert all(f.shape == (48, 64, 4) for f in frames)
    assert not np.array_equal(frames[0], frames[1])  # the camera orbits: each frame its own

    # Frame 2's passes stylized by the core directly give the same picture.
    properties = importlib.import_module(f"{MODULE}.properties")
    passes = tmp_path / "frame2.exr"
    render_passes = importlib.import_module(f"{MODULE}.render_passes")
    render_passes.render_frame_passes(scene, passes, frame=2)
    expected = toon_core.stylize(toon_core.read_passes(passes), properties.style_params(scene.toon))
    assert np.abs(frames[1] - expected).max() <= 1 / 255 + 1e-6


def test_stylized_frames_are_named_after_blenders_frame_paths(extension, tmp_path):
    pipeline = importlib.import_module(f"{MODULE}.pipeline")
    scene = tiny_scene()
    render = scene.render
    render.image_settings.file_format = "PNG"
    cases = [
        ("shot_####", True, "shot_0007_toon.png"),
        ("shot_##_final", True, "shot_07_final_toon.png"),
        ("shot", True, "shot0007_toon.png"),
        ("shot.v2_####", False, "shot.v2_0007_toon.png"),
    ]
    for name, extension_on, expected in cases:
        render.filepath, render.use_file_extension = str(tmp_path / name), extension_on
        assert pipeline.stylized_frame_path(scene, 7) == tmp_path / expected, name


def test_animation_render_without_the_toggle_writes_only_the_normal_frames(extension, tmp_path):
    scene = sample_scene("turntable", tmp_path)
    scene.frame_start = scene.frame_end = 1
    scene.render.image_settings.file_format = "PNG"
    assert not scene.toon.stylize_animation
    bpy.ops.render.render(animation=True)
    assert sorted(p.name for p in (tmp_path / "render").iterdir()) == ["turntable_0001.png"]


@pytest.mark.parametrize("blocked", ["a file in the way", "a read-only place"])
def test_save_result_into_a_folder_that_cannot_be_made_reports_it(extension, renders, tmp_path, blocked):
    """Issue 16, item 18: an error report naming the folder, not an OSError traceback."""
    scene = tiny_scene()
    if blocked == "a file in the way":
        (tmp_path / "blocker").write_text("not a folder")
        folder = tmp_path / "blocker" / "out"
    else:
        folder = Path("/proc/toon_out")  # cannot be created, even by root
    scene.render.filepath = str(folder / "shot_####")
    scene.toon.save_result = True
    with pytest.raises(RuntimeError) as raised:
        bpy.ops.toon.render_stylized()
    message = str(raised.value)
    assert "Traceback" not in message and "OSError" not in message and "Errno" not in message, message
    assert f"cannot create the folder {folder}" in message
    if blocked == "a file in the way":
        assert f"{tmp_path / 'blocker'} is a file, not a folder" in message
    assert RESULT in bpy.data.images  # the stylized image is still shown
    assert len(renders) == 1
