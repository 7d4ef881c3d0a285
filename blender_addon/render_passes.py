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
import os
from pathlib import Path
from typing import Iterator

import bpy
import numpy as np

from toon_core import ToonError
from toon_core.camera import openexr_matrices
from toon_core.io.atomic import atomic_path
from toon_core.io.exr import add_header_attributes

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
PASSES: tuple[tuple[str, str, frozenset[str] | None], ...] = (
    ("use_pass_combined", "Combined", None),
    ("use_pass_z", "Depth", None),
    ("use_pass_normal", "Normal", None),
    ("use_pass_diffuse_color", "Diffuse Color", None),
    ("use_pass_diffuse_direct", "Diffuse Direct", None),
    ("use_pass_diffuse_indirect", "Diffuse Indirect", frozenset({"CYCLES"})),
    ("use_pass_object_index", "Object Index", frozenset({"CYCLES"})),
)
"""What the styles use.  EEVEE has no Diffuse Indirect (its Diffuse Light is the
Diffuse Direct pass) and no Object Index; it skips them silently."""

FILM_TRANSPARENT = "Transparent Film"
"""Name :func:`enable_passes` reports for ``render.film_transparent`` (coverage in Combined's alpha)."""

_ENGINE_ADVICE = "set Render Properties ▸ Render Engine to Cycles or EEVEE"

# --------------------------------------------------------------------------
# Blender 4.x / 5.x differences


def _supported_engines() -> frozenset[str]:
    """Engine identifiers that render the passes: EEVEE is BLENDER_EEVEE_NEXT in 4.2-4.5."""
    return frozenset({"CYCLES", "BLENDER_EEVEE", "BLENDER_EEVEE_NEXT"})


def _set_multilayer_exr(image_settings) -> None:
    """Switch output settings to 32-bit float, lossless, RGBA multilayer OpenEXR.

    5.x chooses the kind of file first (``media_type``; setting the format first
    raises), 4.x has only ``file_format``.
    """
    if hasattr(image_settings, "media_type"):
        image_settings.media_type = "MULTI_LAYER_IMAGE"
    image_settings.file_format = "OPEN_EXR_MULTILAYER"
    image_settings.color_depth = "32"
    image_settings.exr_codec = "ZIP"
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
    scene, view_layer=None, *, samples: int | None = None, denoise: bool = False
) -> Iterator[object]:
    """Set ``scene`` up to render the passes; put every setting back on exit.

    Inside: ``view_layer`` (default the active one) is the only view layer
    rendered, with the passes of :data:`PASSES`; transparent film; 32-bit
    multilayer OpenEXR output; no sequencer strips in place of the render
    and no compositing; ``samples`` render samples if given (Cycles
    ``samples``, EEVEE ``taa_render_samples``); Cycles denoising only if
    ``denoise``.  On exit, also on an exception, the passes that were
    off, the view layers' Use for Rendering, the film, the output format,
    path, depth, codec and colour mode, the sequencer and compositor, the
    samples and denoising are as the user had them.  Yields the view layer.
    """
    if samples is not None and samples < 1:
        raise ValueError(f"samples must be at least 1, got {samples}")
    layer = _view_layer(scene, view_layer)
    render = scene.render
    saved = _Saved()
    try:
        # Only this layer renders (``render(layer=...)`` does not restrict it).
        for other in scene.view_layers:
            saved.set(other, "use", other == layer)
        for attribute, _, _ in PASSES:
            saved.set(layer, attribute, True)
        saved.set(render, "film_transparent", True)
        saved.save(render, "filepath")
        saved.set(render, "use_sequencer", False)
        # The passes come straight from the render: no compositor time, and no
        # File Output nodes writing the user's files as a side effect.
        saved.set(render, "use_compositing", False)
        if render.engine == "CYCLES":
            saved.set(scene.cycles, "use_denoising", bool(denoise))
            if samples is not None:
                saved.set(scene.cycles, "samples", int(samples))
        elif samples is not None:
            saved.set(scene.eevee, "taa_render_samples", int(samples))
        with _saved_image_settings(scene):
            yield layer
    finally:
        saved.restore()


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


def render_frame_passes(
    scene,
    path: str | os.PathLike,
    *,
    frame: int | None = None,
    samples: int | None = None,
    view_layer=None,
    denoise: bool = False,
) -> Path:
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
    denoise : turn the render's denoiser on (off by default: the passes need none).

    Returns the path written.  Raises :class:`RenderSetupError` when the scene
    cannot render the passes (engine, camera); every setting is restored also
    when the render fails.
    """
    check_scene(scene)
    layer = _view_layer(scene, view_layer)
    target = _absolute(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    original_frame = (scene.frame_current, scene.frame_subframe)
    try:
        if frame is not None:
            scene.frame_set(int(frame))
        with temporary_pass_settings(scene, layer, samples=samples, denoise=denoise):
            result = bpy.ops.render.render(scene=scene.name, layer=layer.name)
            if "FINISHED" not in result:
                raise RenderSetupError(
                    f"Rendering the scene {scene.name!r} was cancelled ({', '.join(sorted(result))})"
                )
            _save_render_result(scene, target)
    finally:
        if frame is not None:
            scene.frame_set(original_frame[0], subframe=original_frame[1])
    return target


def save_render_result_passes(scene, path: str | os.PathLike) -> Path:
    """Write what was just rendered (the Render Result) as a multilayer EXR with camera matrices.

    For ``render_write`` / ``render_post`` handlers during an animation render,
    where the passes were enabled beforehand (e.g. inside
    :func:`temporary_pass_settings`).  No new render; only the output format
    is switched for the save, then restored.  Returns the path written.
    """
    target = _absolute(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    with _saved_image_settings(scene):
        _save_render_result(scene, target)
    return target


def _save_render_result(scene, target: Path) -> None:
    """Save 'Render Result' with the current (multilayer EXR) settings, then add the matrices."""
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
        add_header_attributes(partial, {"worldToCamera": world_to_camera, "worldToNDC": world_to_ndc})


def _absolute(path: str | os.PathLike) -> Path:
    return Path(bpy.path.abspath(os.fspath(path)))
