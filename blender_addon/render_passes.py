"""Render a scene's passes to a multilayer OpenEXR that :mod:`toon_core` reads.

Importable under ``bpy`` without enabling the extension::

    from blender_addon import render_passes
    render_passes.render_frame_passes(bpy.context.scene, "//passes/frame_0001.exr", samples=16)

The file holds every pass Blender rendered for one view layer (Blender's own
names: 5.x writes a part per pass, ``<layer>.Depth`` with ``<layer>.Depth.Z``;
4.x one part with ``<layer>.DiffCol.R`` and friends; ``toon_core.read_passes``
reads both) plus two standard OpenEXR attributes in every part's header:

``worldToCamera`` (M44f)
    World to camera, OpenEXR convention (``ImfStandardAttributes.h``): camera
    space is left-handed, +X right, +Y up, +Z the viewing direction (objects in
    front have z > 0, z is the planar depth Blender's Depth pass holds); row
    vectors: ``[x, y, z, 1] @ M``.
``worldToNDC`` (M44f)
    World to OpenEXR's Normalized Device Coordinates: ``[x, y, z, 1] @ M`` then
    divide by the fourth component.  x runs right and y *down*; (0, 0) is the
    upper-left and (1, 1) the lower-right corner of the display window, so pixel
    (row r, column c) covers ``[c/W, (c+1)/W] x [r/H, (r+1)/H]`` and OpenEXR row 0
    is the top.  The standard says to discard z; here z is 0 at the camera's
    clip start and 1 at its clip end (a D3D-style depth-buffer value), and the
    fourth component before the division is the planar depth (1 for an
    orthographic camera).  Panoramic cameras have no such matrix: for them
    ``worldToNDC`` is not meaningful (``worldToCamera`` is).

Everything the render needs (passes, transparent film, the EXR format, samples,
no denoising) is changed only for the render and then put back as it was,
also when rendering fails: see :func:`temporary_pass_settings`.

Blender 4.2 LTS and newer; the 4.x / 5.x differences are handled by
:func:`_set_multilayer_exr` and :func:`_supported_engines` only.
"""

from __future__ import annotations

import contextlib
import numbers
import os
from pathlib import Path
from typing import Iterator

import bpy
import numpy as np

from toon_core import ToonError
from toon_core.camera import openexr_matrices
from toon_core.io.atomic import atomic_path
from toon_core.io.exr import add_header_attributes
from toon_core.pass_roles import PASS_ROLES

__all__ = [
    "RenderSetupError",
    "camera_matrices",
    "check_scene",
    "enable_passes",
    "render_frame_passes",
    "save_render_result_passes",
    "temporary_pass_settings",
]


class RenderSetupError(ToonError):
    """The scene cannot be rendered into toon passes; the message says what to change."""


# View-layer property, the name the user sees, engines that render it (None: all).
PASSES: tuple[tuple[str, str, frozenset[str] | None], ...] = tuple(
    (role.view_layer_property, role.label, frozenset({"CYCLES"}) if role.cycles_only else None)
    for role in PASS_ROLES
)
"""What the styles use.  EEVEE has no Diffuse Indirect (its Diffuse Light is the
Diffuse Direct pass) and no Object Index; it skips them silently.  Cryptomatte
gives object and material identity with no setup (``toon_core.io.cryptomatte``)."""

CRYPTOMATTE_LEVELS = 2
"""Cryptomatte ranks rendered for the passes: the styles use the top rank only,
and 2 ranks are one EXR layer per kind (Blender's default 6 are three)."""

MAX_SUPERSAMPLE = 4

PASSES_CODEC = "NONE"
"""The EXR codec of the passes files (kept ones too): uncompressed.  Measured on
a 1920x1080 frame of turntable.blend (29 channels): reading it back with
``toon_core.read_passes`` took 199 ms of CPU uncompressed, 630 ms with RLE,
763 ms with ZIPS and 856 ms with ZIP (least of 5, a loaded 2-core machine);
saving it from Blender 0.15 s of CPU against 2.2 s with ZIP.  The price is
disk: about 120 bytes a pixel (240 MB a 1080p frame, ZIP's 39 MB)."""

DENOISE_SCENE = ".toon_denoise"
"""Name of the temporary scene :func:`denoise_light_passes` renders (compositor only)."""

FILM_TRANSPARENT = "Transparent Film"
"""Name :func:`enable_passes` reports for ``render.film_transparent`` (coverage in Combined's alpha)."""

_ENGINE_ADVICE = "set Render Properties ▸ Render Engine to Cycles or EEVEE"

# --------------------------------------------------------------------------
# Blender 4.x / 5.x differences


def _supported_engines() -> frozenset[str]:
    """Engine identifiers that render the passes: EEVEE is BLENDER_EEVEE_NEXT in 4.2-4.5."""
    return frozenset({"CYCLES", "BLENDER_EEVEE", "BLENDER_EEVEE_NEXT"})


def _set_multilayer_exr(image_settings) -> None:
    """Switch output settings to 32-bit float, uncompressed (:data:`PASSES_CODEC`), RGBA multilayer OpenEXR.

    5.x chooses the kind of file first (``media_type``; setting the format first
    raises), 4.x has only ``file_format``.
    """
    if hasattr(image_settings, "media_type"):
        image_settings.media_type = "MULTI_LAYER_IMAGE"
    image_settings.file_format = "OPEN_EXR_MULTILAYER"
    image_settings.color_depth = "32"
    image_settings.exr_codec = PASSES_CODEC
    image_settings.color_mode = "RGBA"
    # Pixels in the scene's linear space, never an override colour space.
    image_settings.color_management = "FOLLOW_SCENE"


# --------------------------------------------------------------------------
# Checks


def check_scene(scene) -> None:
    """Raise :class:`RenderSetupError` unless ``scene`` can render the passes.

    The engine must be Cycles or EEVEE (Workbench renders only Combined and
    Depth) and the scene must have a camera object.
    """
    engine = scene.render.engine
    if engine == "BLENDER_WORKBENCH":
        raise RenderSetupError(
            f"Workbench renders only Combined and Depth: {_ENGINE_ADVICE}"
        )
    if engine not in _supported_engines():
        raise RenderSetupError(
            f"The render engine {engine!r} does not write the passes the styles need: {_ENGINE_ADVICE}"
        )
    _scene_camera(scene)


def _scene_camera(scene):
    camera = scene.camera
    if camera is None:
        raise RenderSetupError(
            f"The scene {scene.name!r} has no camera: add one and set it in Scene Properties ▸ Camera"
        )
    if camera.type != "CAMERA":
        raise RenderSetupError(
            f"The scene camera {camera.name!r} is a {camera.type.lower()} object, not a camera: "
            "choose a camera object in Scene Properties ▸ Camera"
        )
    return camera


def _view_layer(scene, view_layer):
    """``view_layer`` checked to belong to ``scene``; None means the active one."""
    if view_layer is None:
        context_layer = getattr(bpy.context, "view_layer", None)
        if context_layer is not None and getattr(bpy.context, "scene", None) == scene:
            return context_layer
        return scene.view_layers[0]
    name = view_layer if isinstance(view_layer, str) else view_layer.name
    found = scene.view_layers.get(name)
    if found is None or (not isinstance(view_layer, str) and found != view_layer):
        layers = ", ".join(repr(layer.name) for layer in scene.view_layers)
        raise RenderSetupError(
            f"The scene {scene.name!r} has no view layer {name!r}: choose one of {layers}"
        )
    return found


# --------------------------------------------------------------------------
# Settings


def enable_passes(scene, view_layer=None) -> list[str]:
    """Turn on, for good, what the styles need on ``view_layer`` (default the active one).

    Depth, Normal, Diffuse Color, Diffuse Direct, plus Diffuse Indirect and
    Object Index where the engine renders them (Cycles), and Transparent Film
    (coverage in Combined's alpha).  Returns the names of what was off and is
    now on, e.g. ``["Normal", "Transparent Film"]``; empty if all was set.
    """
    layer = _view_layer(scene, view_layer)
    turned_on = []
    for attribute, name, engines in PASSES:
        if engines is not None and scene.render.engine not in engines:
            continue
        if not getattr(layer, attribute):
            setattr(layer, attribute, True)
            turned_on.append(name)
    if not scene.render.film_transparent:
        scene.render.film_transparent = True
        turned_on.append(FILM_TRANSPARENT)
    return turned_on


class _Saved:
    """Attribute values to put back, in the order they were saved."""

    def __init__(self) -> None:
        self._values: list[tuple[object, str, object]] = []

    def save(self, owner, *attributes: str) -> None:
        for attribute in attributes:
            self._values.append((owner, attribute, getattr(owner, attribute)))

    def set(self, owner, attribute: str, value) -> None:
        self.save(owner, attribute)
        setattr(owner, attribute, value)

    def restore(self) -> None:
        """Put every value back (one that fails does not stop the others), then report failures."""
        failed = []
        # Forward order: media_type before file_format before color_depth (5.x).
        for owner, attribute, value in self._values:
            try:
                if getattr(owner, attribute) != value:
                    setattr(owner, attribute, value)
            except (AttributeError, TypeError, ValueError, ReferenceError) as error:
                failed.append(f"{attribute} = {value!r} ({error})")
        if failed:
            raise RuntimeError("Could not restore the render settings: " + "; ".join(failed))


def _image_settings_attributes(image_settings) -> list[str]:
    """Every plain writable setting, the kind of file first (its enums depend on it)."""
    first = [name for name in ("media_type", "file_format") if hasattr(image_settings, name)]
    rest = [
        prop.identifier
        for prop in image_settings.bl_rna.properties
        if not prop.is_readonly
        and prop.type in {"BOOLEAN", "INT", "FLOAT", "STRING", "ENUM"}
        and getattr(prop, "array_length", 0) == 0
        and prop.identifier not in first
        and prop.identifier != "rna_type"
    ]
    return first + rest


@contextlib.contextmanager
def _saved_image_settings(scene) -> Iterator[None]:
    """Multilayer EXR output for the duration; every output setting restored afterwards."""
    image_settings = scene.render.image_settings
    saved = _Saved()
    saved.save(image_settings, *_image_settings_attributes(image_settings))
    try:
        _set_multilayer_exr(image_settings)
        yield
    finally:
        saved.restore()


@contextlib.contextmanager
def temporary_pass_settings(
    scene,
    view_layer=None,
    *,
    samples: int | None = None,
    denoise: bool = False,
    supersample: int = 1,
) -> Iterator[object]:
    """Set ``scene`` up to render the passes; put every setting back on exit.

    Inside: ``view_layer`` (default the active one) is the only view layer
    rendered, with the passes of :data:`PASSES` (Cryptomatte with
    :data:`CRYPTOMATTE_LEVELS` ranks); transparent film; 32-bit multilayer
    OpenEXR output; no sequencer strips in place of the render and no
    compositing (the user's compositor never runs, so its File Output nodes
    write nothing); ``samples`` render samples if given (Cycles ``samples``,
    EEVEE ``taa_render_samples``); Cycles denoising only if ``denoise``.
    ``supersample`` N > 1 multiplies the resolution by N and divides the
    samples (given or the scene's) by N squared, at least 1: the path tracing
    costs about the same, the rest of the frame (denoising, saving, the
    styles) works on N squared the pixels (measured at N = 2, 960x540: the
    render 1.2x the CPU time, with the light denoised 1.5x).  On exit, also on an exception, the passes that
    were off, the view layers' Use for Rendering, the film, the output
    format, path, depth, codec and colour mode, the resolution, the
    sequencer and compositor, the samples and denoising are as the user had
    them.  Yields the view layer.
    """
    if samples is not None and samples < 1:
        raise ValueError(f"samples must be at least 1, got {samples}")
    supersample = _checked_supersample(supersample)
    layer = _view_layer(scene, view_layer)
    render = scene.render
    saved = _Saved()
    try:
        # Only this layer renders (``render(layer=...)`` does not restrict it).
        for other in scene.view_layers:
            saved.set(other, "use", other == layer)
        for attribute, _, _ in PASSES:
            saved.set(layer, attribute, True)
        saved.set(layer, "pass_cryptomatte_depth", CRYPTOMATTE_LEVELS)
        saved.set(render, "film_transparent", True)
        saved.save(render, "filepath")
        saved.set(render, "use_sequencer", False)
        # The passes come straight from the render: no compositor time, and no
        # File Output nodes writing the user's files as a side effect.
        saved.set(render, "use_compositing", False)
        if supersample > 1:
            saved.set(render, "resolution_x", render.resolution_x * supersample)
            saved.set(render, "resolution_y", render.resolution_y * supersample)
        if render.engine == "CYCLES":
            saved.set(scene.cycles, "use_denoising", bool(denoise))
            if samples is not None or supersample > 1:
                base = scene.cycles.samples if samples is None else samples
                saved.set(scene.cycles, "samples", _supersampled_samples(base, supersample))
        elif samples is not None or supersample > 1:
            base = scene.eevee.taa_render_samples if samples is None else samples
            saved.set(scene.eevee, "taa_render_samples", _supersampled_samples(base, supersample))
        with _saved_image_settings(scene):
            yield layer
    finally:
        saved.restore()


def _checked_supersample(supersample) -> int:
    if isinstance(supersample, bool) or not isinstance(supersample, numbers.Integral) or not (
        1 <= supersample <= MAX_SUPERSAMPLE
    ):
        raise ValueError(f"supersample must be a whole number from 1 to {MAX_SUPERSAMPLE}, got {supersample!r}")
    return int(supersample)


def _supersampled_samples(samples: int, supersample: int) -> int:
    """``samples`` divided by ``supersample`` squared (rounded, at least 1): N x N pixels share the work."""
    return max(1, round(int(samples) / (supersample * supersample)))


# --------------------------------------------------------------------------
# Camera


def camera_matrices(scene) -> tuple[np.ndarray, np.ndarray]:
    """``(world_to_camera, world_to_ndc)`` of the scene camera at the current frame, OpenEXR convention.

    Both are (4, 4) float32 for row vectors (``[x, y, z, 1] @ M``).
    ``world_to_camera`` is Blender's ``camera.matrix_world.inverted()`` (scale
    removed) with Z flipped, transposed: left-handed, +Z forward.
    ``world_to_ndc`` maps to x right and y down in [0, 1] over the whole
    image, after dividing by the fourth component; see the module docstring.
    The aspect ratio is the scene's resolution times its pixel aspect.
    """
    camera = _scene_camera(scene)
    render = scene.render
    width, height = _resolution(render)
    depsgraph = _view_layer(scene, None).depsgraph
    # During an animation render the render has its own depsgraph and the
    # scene's is still at an earlier frame: bring it to the current one.
    depsgraph.update()
    camera = camera.evaluated_get(depsgraph)
    projection = np.array(
        camera.calc_matrix_camera(
            depsgraph,
            x=width,
            y=height,
            scale_x=render.pixel_aspect_x,
            scale_y=render.pixel_aspect_y,
        )
    )
    # The algebra (scale removed, Z flipped, clip space to NDC) is toon_core's.
    return openexr_matrices(np.array(camera.matrix_world), projection)


def _resolution(render) -> tuple[int, int]:
    scale = render.resolution_percentage / 100.0
    return (
        max(1, int(render.resolution_x * scale)),
        max(1, int(render.resolution_y * scale)),
    )


# --------------------------------------------------------------------------
# Rendering and saving


class PassesPath(type(Path())):
    """The path :func:`render_frame_passes` wrote, with what the caller may report.

    A :class:`pathlib.Path` (equal to the plain path) with two attributes:
    ``denoise_seconds`` (float, the light denoising's wall time for this
    frame, 0.0 when it was off) and ``supersample`` (int).
    """

    denoise_seconds: float = 0.0
    supersample: int = 1


def render_frame_passes(
    scene,
    path: str | os.PathLike,
    *,
    frame: int | None = None,
    samples: int | None = None,
    view_layer=None,
    denoise: bool = False,
    denoise_light: bool = True,
    supersample: int = 1,
) -> PassesPath:
    """Render one frame of ``scene`` and write its passes to the multilayer EXR ``path``.

    Parameters
    ----------
    scene : bpy.types.Scene
    path : output file; ``//`` means the .blend file's folder.  Missing
        folders are created; an existing file is replaced.
    frame : frame to render, default the current one (the current frame is
        restored afterwards).
    samples : render samples, default the scene's.
    view_layer : view layer (or its name) to render, default the active one.
    denoise : turn the render's denoiser on (it denoises Combined only; off
        by default: the styles do not use Combined's colour).
    denoise_light : denoise the diffuse light with OpenImageDenoise inside
        the render: the render's own compositor (ours for the duration, the
        user's never runs) adds Diffuse Direct and Indirect and runs one
        Denoise node on the sum, guided by the Diffuse Color and Normal passes
        (:data:`LIGHT_DENOISE_QUALITY`); the file's Diffuse Direct then holds
        the denoised sum and Diffuse Indirect 0 (header ``toonLight``; the
        styles read their sum).  On by default; Cycles only (EEVEE's light is
        not path-traced).
    supersample : N renders at N x the resolution with the samples divided by
        N squared (1 to :data:`MAX_SUPERSAMPLE`); the caller stylizes at that
        size and filters down (``toon_core.styles.resample``).

    Returns the path written, a :class:`PassesPath` whose ``denoise_seconds``
    is the time the light denoising took for this frame (also in the file's
    header as the string attribute ``toonDenoiseSeconds``) and whose
    ``supersample`` is N (the attribute ``toonSupersample``).  Raises
    :class:`RenderSetupError` when the scene cannot render the passes
    (engine, camera); every setting is restored also when the render fails.
    """
    check_scene(scene)
    supersample = _checked_supersample(supersample)
    layer = _view_layer(scene, view_layer)
    target = _absolute(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    original_frame = (scene.frame_current, scene.frame_subframe)
    # EEVEE's light passes are not path-traced: nothing to denoise.
    denoising = denoise_light and scene.render.engine == "CYCLES"
    try:
        if frame is not None:
            scene.frame_set(int(frame))
        with contextlib.ExitStack() as stack:
            stack.enter_context(
                temporary_pass_settings(scene, layer, samples=samples, denoise=denoise, supersample=supersample)
            )
            clock = None
            if denoising:
                folder = stack.enter_context(_temporary_folder())
                stack.enter_context(_render_denoises_light(scene, layer, folder))
                clock = stack.enter_context(_compositor_clock())
            result = bpy.ops.render.render(scene=scene.name, layer=layer.name)
            if "FINISHED" not in result:
                raise RenderSetupError(
                    f"Rendering the scene {scene.name!r} was cancelled ({', '.join(sorted(result))})"
                )
            seconds = _save_render_result(
                scene, target, denoised_light=(folder, layer.name, clock.seconds) if denoising else None,
                extra={"toonSupersample": str(supersample)},
            )
    finally:
        if frame is not None:
            scene.frame_set(original_frame[0], subframe=original_frame[1])
    written = PassesPath(target)
    written.denoise_seconds = seconds
    written.supersample = supersample
    return written


class _CompositorClock:
    seconds = 0.0


@contextlib.contextmanager
def _compositor_clock() -> Iterator[_CompositorClock]:
    """The wall time the render's compositor takes (``composite_pre`` to ``composite_post``)."""
    import time

    clock = _CompositorClock()
    started = []

    def pre(*_args):
        started.append(time.perf_counter())

    def post(*_args):
        if started:
            clock.seconds += time.perf_counter() - started.pop()

    handlers = bpy.app.handlers
    handlers.composite_pre.append(pre)
    handlers.composite_post.append(post)
    try:
        yield clock
    finally:
        for handler_list, function in ((handlers.composite_pre, pre), (handlers.composite_post, post)):
            with contextlib.suppress(ValueError):
                handler_list.remove(function)


def save_render_result_passes(scene, path: str | os.PathLike, *, denoise_light: bool = False) -> PassesPath:
    """Write what was just rendered (the Render Result) as a multilayer EXR with camera matrices.

    For ``render_write`` / ``render_post`` handlers during an animation render,
    where the passes were enabled beforehand (e.g. inside
    :func:`temporary_pass_settings`).  No new render of the scene; only the
    output format is switched for the save, then restored.  ``denoise_light``
    denoises the diffuse light passes in the file (:func:`denoise_light_passes`).
    Returns the path written (a :class:`PassesPath`, as :func:`render_frame_passes`).
    """
    target = _absolute(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    with _saved_image_settings(scene):
        seconds = _save_render_result(scene, target, denoise_light=denoise_light)
    written = PassesPath(target)
    written.denoise_seconds = seconds
    return written


def _save_render_result(scene, target: Path, *, denoise_light: bool = False, denoised_light=None,
                        extra=None) -> float:
    """Save 'Render Result' with the current (multilayer EXR) settings, denoise, add the matrices.

    ``denoised_light`` is ``(folder, view layer name, compositor seconds)`` when
    the render's compositor denoised the light into ``folder``
    (:func:`_render_denoises_light`): it is merged into the file.  Otherwise
    ``denoise_light`` denoises the file's light afterwards
    (:func:`denoise_light_passes`).  Returns the seconds the light denoising
    took (0.0 when off).
    """
    import time

    from toon_core.io import exr as toon_exr

    result = bpy.data.images.get("Render Result")
    if result is None or result.type != "RENDER_RESULT":
        raise RenderSetupError(
            "Nothing has been rendered yet: render a frame first (Render ▸ Render Image)"
        )
    if target.is_dir():
        raise RenderSetupError(f"Cannot write {target}: it is a folder; give a file name ending in .exr")
    world_to_camera, world_to_ndc = camera_matrices(scene)
    # Whole or not at all: a failure leaves no file without its matrices at ``target``.
    with atomic_path(target) as partial:
        try:
            result.save_render(str(partial), scene=scene)
        except RuntimeError as error:
            raise RenderSetupError(f"Could not write {target}: {error}") from None
        seconds = 0.0
        if denoised_light is not None:
            folder, layer_name, compositor_seconds = denoised_light
            started = time.perf_counter()
            layers = toon_exr.blender_layers(toon_exr.read_exr(partial, header_only=True).channels)
            _merge_denoised_light(partial, _written_file(folder, target.name), layers.get(layer_name, {}),
                                  **{LIGHT_NOTE: LIGHT_NOTE_VALUE})
            seconds = compositor_seconds + time.perf_counter() - started
        elif denoise_light:
            seconds = denoise_light_passes(partial)
        attributes = {"worldToCamera": world_to_camera, "worldToNDC": world_to_ndc, **(extra or {})}
        if denoise_light or denoised_light is not None:
            attributes["toonDenoiseSeconds"] = f"{seconds:.4f}"
        add_header_attributes(partial, attributes)
    return seconds


# --------------------------------------------------------------------------
# Denoising the diffuse light passes

LIGHT_DENOISE_QUALITY = "FAST"
"""OpenImageDenoise quality of the light denoising (HIGH, BALANCED or FAST).

Chosen by measurement (tests/blender/test_denoise.py's scene and
``scripts/bench_batch.py``): BALANCED keeps the bands of the look within the
test's bounds at 16 samples and costs about half of HIGH."""

LIGHT_DENOISE_PREFILTER = "FAST"
"""Prefilter of the guides: FAST, because Diffuse Color and Normal are first-hit
passes and clean already; ACCURATE would denoise them too (about 3x the time)."""

LIGHT_NOTE = "toonLight"
"""Header attribute of a passes EXR whose light was denoised: what its light passes hold."""

LIGHT_NOTE_VALUE = "denoised: Diffuse Direct holds direct + indirect, Diffuse Indirect is 0"


def denoise_light_passes(path: str | os.PathLike, *, layer: str | None = None) -> float:
    """Denoise the diffuse light of a passes EXR in place, with OpenImageDenoise, once.

    For frames whose render could not denoise its own light (an animation
    render's frames, :mod:`.handlers`); :func:`render_frame_passes` denoises
    inside the render instead.  Blender's compositor does it: a temporary
    scene (removed afterwards; no other scene or compositor is touched) whose
    compositor reads ``path`` with an Image node, adds Diffuse Direct and
    Diffuse Indirect (the styles use their sum, ``Passes.light``) and runs one
    Denoise node (HDR, :data:`LIGHT_DENOISE_QUALITY`) guided by Diffuse Color
    (albedo) and Normal, into a File Output node; rendering it runs the
    compositor only.  The denoised sum then replaces Diffuse Direct and
    Diffuse Indirect becomes 0 (the header says so, :data:`LIGHT_NOTE`); every
    other channel and the header are kept.  ``layer`` is the view layer in
    the file (default the first).  A file without light passes is left as it
    is.  Returns the wall time in seconds.
    """
    import time

    from toon_core.io import exr as toon_exr

    start = time.perf_counter()
    path = Path(path)
    contents = toon_exr.read_exr(path, header_only=True)
    layers = toon_exr.blender_layers(contents.channels)
    layer_name = layer if layer is not None else next(iter(layers), None)
    channels = layers.get(layer_name, {})
    lights = [name for name in _LIGHT_NAMES if f"{name}.R" in channels]
    if not lights:
        return time.perf_counter() - start
    albedo = next((name for name in _ALBEDO_NAMES if f"{name}.R" in channels), None)
    normal = "Normal" if "Normal.X" in channels else None
    with _temporary_folder() as folder:
        _run_denoise_compositor(path, layer_name, lights, albedo, normal, contents.size, folder)
        _merge_denoised_light(path, _written_file(folder, path.name), channels, **{LIGHT_NOTE: LIGHT_NOTE_VALUE})
    return time.perf_counter() - start


def _pass_names(role: str) -> tuple[str, ...]:
    from toon_core.pass_roles import ROLES_BY_NAME

    return ROLES_BY_NAME[role].blender_names


_DIRECT_NAMES = _pass_names("light_direct")
_INDIRECT_NAMES = _pass_names("light_indirect")
_LIGHT_NAMES = (*_DIRECT_NAMES, *_INDIRECT_NAMES)
_ALBEDO_NAMES = _pass_names("albedo")
_DENOISED = "Light"
"""The File Output item (and channel prefix) the denoised light is written as."""


@contextlib.contextmanager
def _temporary_folder() -> Iterator[Path]:
    import shutil
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="toon_denoise_", dir=bpy.app.tempdir or None))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _denoise_light_nodes(tree, output_of, folder: Path, lights, albedo, normal) -> None:
    """Add to ``tree``: the light passes added up -> one Denoise node -> a File Output into ``folder``.

    ``output_of(name)`` is the source node's output socket for a pass name.
    """
    light = output_of(lights[0])
    for name in lights[1:]:
        light = _add_colours(tree, light, output_of(name))
    denoiser = tree.nodes.new("CompositorNodeDenoise")
    _set_option(denoiser, "HDR", "use_hdr", True, True)  # light exceeds 1
    _set_option(denoiser, "Prefilter", "prefilter", LIGHT_DENOISE_PREFILTER.title(), LIGHT_DENOISE_PREFILTER)
    _set_option(denoiser, "Quality", "quality", LIGHT_DENOISE_QUALITY.title(), LIGHT_DENOISE_QUALITY)
    tree.links.new(light, denoiser.inputs["Image"])
    if albedo is not None:
        tree.links.new(output_of(albedo), denoiser.inputs["Albedo"])
    if normal is not None:
        tree.links.new(output_of(normal), denoiser.inputs["Normal"])
    output = tree.nodes.new("CompositorNodeOutputFile")
    _set_multilayer_exr_output(output, folder)
    tree.links.new(denoiser.outputs[0], _add_output_item(output, _DENOISED))


def _add_colours(tree, a, b):
    """A node adding colour sockets ``a`` and ``b`` (unclamped); returns its output socket."""
    if "ShaderNodeMix" in _compositor_node_types():  # 5.x: the Mix node of every tree
        node = tree.nodes.new("ShaderNodeMix")
        node.data_type, node.blend_type, node.clamp_result = "RGBA", "ADD", False
        _socket(node.inputs, "Factor_Float").default_value = 1.0
        tree.links.new(a, _socket(node.inputs, "A_Color"))
        tree.links.new(b, _socket(node.inputs, "B_Color"))
        return _socket(node.outputs, "Result_Color")
    node = tree.nodes.new("CompositorNodeMixRGB")  # 4.x
    node.blend_type, node.use_clamp = "ADD", False
    node.inputs[0].default_value = 1.0
    tree.links.new(a, node.inputs[1])
    tree.links.new(b, node.inputs[2])
    return node.outputs[0]


def _compositor_node_types() -> set[str]:
    """4.x still has CompositorNodeMixRGB; 5.x replaced it by the shared Mix node."""
    return set() if hasattr(bpy.types, "CompositorNodeMixRGB") else {"ShaderNodeMix"}


def _socket(sockets, identifier: str):
    return next(socket for socket in sockets if socket.identifier == identifier)


def _run_denoise_compositor(path: Path, layer_name, lights, albedo, normal, size, folder: Path) -> None:
    """Render a compositor-only scene: Image(path) -> light sum -> Denoise -> File Output in ``folder``."""
    width, height = size
    images_before = set(bpy.data.images)
    image = bpy.data.images.load(str(path), check_existing=False)
    scene = bpy.data.scenes.new(DENOISE_SCENE)
    group = None
    try:
        scene.render.resolution_x, scene.render.resolution_y = width, height
        scene.render.resolution_percentage = 100
        scene.render.use_compositing = True
        scene.render.use_sequencer = False
        if hasattr(scene, "compositing_node_group"):  # 5.x
            group = bpy.data.node_groups.new(".toon_denoise", "CompositorNodeTree")
            scene.compositing_node_group = group
            tree = group
        else:  # 4.x: the tree belongs to the scene (created with default nodes)
            scene.use_nodes = True
            tree = scene.node_tree
            for node in list(tree.nodes):
                tree.nodes.remove(node)
        source = tree.nodes.new("CompositorNodeImage")
        source.image = image
        if hasattr(source, "layer") and layer_name:
            with contextlib.suppress(TypeError, ValueError):
                source.layer = layer_name
        _denoise_light_nodes(tree, lambda name: _output(source, name), folder, lights, albedo, normal)
        try:
            result = bpy.ops.render.render(scene=scene.name)
        except RuntimeError as error:
            raise RenderSetupError(f"Denoising the light of {path.name} failed: {error}") from None
        if "FINISHED" not in result:
            raise RenderSetupError(f"Denoising {path.name} was cancelled ({', '.join(sorted(result))})")
    finally:
        bpy.data.scenes.remove(scene)
        if group is not None:
            bpy.data.node_groups.remove(group)
        _remove_new_images(images_before, image)


def _remove_new_images(images_before, *ours) -> None:
    for leftover in set(bpy.data.images) - images_before:  # ours, and a "Viewer Node" (4.x)
        if leftover in ours or leftover.type == "COMPOSITING":
            bpy.data.images.remove(leftover)


@contextlib.contextmanager
def _render_denoises_light(scene, layer, folder: Path) -> Iterator[None]:
    """The render's own compositor, meanwhile, denoises the light of ``layer`` into ``folder``.

    Render Layers' Diffuse Direct + Diffuse Indirect -> one Denoise node
    (guided by Diffuse Color and Normal) -> a File Output node writing a
    multilayer EXR into ``folder`` while the frame renders: no second render,
    no passes file read back.  The user's compositor never runs: 5.x renders
    a node group of ours instead of the scene's (put back on exit); in 4.x the
    tree belongs to the scene, so every node of the user's is muted meanwhile
    (a muted File Output writes nothing) and ours are removed afterwards.
    """
    render = scene.render
    saved = _Saved()
    images_before = set(bpy.data.images)
    group = None
    added = []
    try:
        saved.set(render, "use_compositing", True)
        if hasattr(scene, "compositing_node_group"):  # 5.x
            group = bpy.data.node_groups.new(".toon_light", "CompositorNodeTree")
            saved.set(scene, "compositing_node_group", group)
            tree = group
        else:  # 4.x: the scene's own tree (made, with Blender's default nodes, if it has none)
            saved.set(scene, "use_nodes", True)
            tree = scene.node_tree
            for node in tree.nodes:
                saved.set(node, "mute", True)
        before = set(tree.nodes)
        layers = tree.nodes.new("CompositorNodeRLayers")
        layers.scene = scene
        layers.layer = layer.name
        outputs = {socket.name: socket for socket in layers.outputs if socket.enabled}

        def output_of(name):
            return outputs[name]

        lights = [next(n for n in names if n in outputs) for names in (_DIRECT_NAMES, _INDIRECT_NAMES)
                  if any(n in outputs for n in names)]
        albedo = next((n for n in _ALBEDO_NAMES if n in outputs), None)
        _denoise_light_nodes(tree, output_of, folder, lights, albedo, "Normal" if "Normal" in outputs else None)
        added = [node for node in tree.nodes if node not in before]
        yield
    finally:
        if group is None:
            tree = scene.node_tree
            for node in added:
                with contextlib.suppress(ReferenceError, RuntimeError):
                    tree.nodes.remove(node)
        saved.restore()
        if group is not None:
            bpy.data.node_groups.remove(group)
        _remove_new_images(images_before)


def _written_file(folder: Path, what: str) -> Path:
    written = sorted(folder.glob("*.exr"))
    if len(written) != 1:
        raise RenderSetupError(
            f"Denoising the light of {what}: the compositor wrote {len(written)} files instead of one"
        )
    return written[0]


def _merge_denoised_light(path: Path, denoised_file: Path, channels: dict[str, str], **attributes) -> None:
    """Rewrite the passes EXR ``path`` with the denoised light sum in Diffuse Direct and 0 in Indirect.

    ``channels`` is the view layer's ``{"DiffDir.R": full name, ...}`` (toon_core's
    ``blender_layers``); ``attributes`` are added to every part's header.
    """
    from toon_core.io import exr as toon_exr

    denoised = toon_exr.read_exr(denoised_file).channels
    replacements = {}
    direct = next((n for n in _DIRECT_NAMES if f"{n}.R" in channels), None)
    indirect = next((n for n in _INDIRECT_NAMES if f"{n}.R" in channels), None)
    for channel in "RGB":
        source = next((k for k in denoised if k.endswith(f"{_DENOISED}.{channel}")), None)
        if source is None:
            raise RenderSetupError(
                f"Denoising {path.name} wrote no {_DENOISED}.{channel} (channels: {', '.join(denoised)})"
            )
        light = denoised[source]
        if direct is None:  # only indirect light (a scene without direct light passes)
            replacements[channels[f"{indirect}.{channel}"]] = light
            continue
        replacements[channels[f"{direct}.{channel}"]] = light
        if indirect is not None:
            replacements[channels[f"{indirect}.{channel}"]] = np.zeros_like(light)
    _replace_channels(path, replacements, attributes)


def _set_option(node, socket: str, attribute: str, socket_value, attribute_value) -> None:
    """A node option that is an input socket in newer Blenders and a property in older ones."""
    if socket in node.inputs:
        node.inputs[socket].default_value = socket_value
    else:
        setattr(node, attribute, attribute_value)


def _output(node, name: str):
    socket = node.outputs.get(name)
    if socket is None:
        available = ", ".join(o.name for o in node.outputs)
        raise RenderSetupError(f"The compositor's Image node has no {name!r} output (it has {available})")
    return socket


def _set_multilayer_exr_output(node, folder: Path) -> None:
    """A File Output node writing one 32-bit uncompressed multilayer EXR into ``folder`` (5.x and 4.x names).

    Uncompressed: the file lives only until it is merged into the passes.
    """
    fmt = node.format
    if hasattr(node, "directory"):  # 5.x
        node.directory = str(folder) + os.sep
        node.file_name = "denoised"
        fmt.media_type = "MULTI_LAYER_IMAGE"
    else:  # 4.x
        node.base_path = str(folder / "denoised_")
    fmt.file_format = "OPEN_EXR_MULTILAYER"
    fmt.color_depth = "32"
    fmt.exr_codec = "NONE"
    if hasattr(node, "layer_slots"):
        node.layer_slots.clear()


def _add_output_item(node, name: str):
    """A new input of a File Output node named ``name``; returns the socket."""
    if hasattr(node, "file_output_items"):  # 5.x
        node.file_output_items.new("RGBA", name)
    else:
        node.layer_slots.new(name)
    return node.inputs[name]


def _replace_channels(path: Path, replacements: dict[str, np.ndarray], attributes=None) -> None:
    """Rewrite the EXR ``path`` with some channels' pixels replaced (parts, headers and layout kept).

    ``attributes`` (name -> string) are set in every part's header as well.
    """
    import OpenEXR

    extra = {name: str(value) for name, value in (attributes or {}).items()}  # string attributes

    with OpenEXR.File(str(path), separate_channels=True) as exr:
        parts = []
        for part in exr.parts:
            channels = {}
            for name, channel in part.channels.items():
                pixels = replacements.get(name, channel.pixels)
                channels[name] = OpenEXR.Channel(np.ascontiguousarray(pixels, dtype=channel.pixels.dtype))
            header = {key: value for key, value in part.header.items() if key not in _DERIVED_HEADER}
            header.update(extra)
            parts.append((part.name(), header, channels))
    if len(parts) == 1 and not parts[0][0]:  # a single-part file (4.x) stays one
        _, header, channels = parts[0]
        OpenEXR.File(header, channels).write(str(path))
    else:
        OpenEXR.File([OpenEXR.Part(h, c, name=n) for n, h, c in parts]).write(str(path))


_DERIVED_HEADER = frozenset({"channels", "chunkCount", "name", "version"})
"""Header entries OpenEXR computes when writing."""


def _absolute(path: str | os.PathLike) -> Path:
    return Path(bpy.path.abspath(os.fspath(path)))
