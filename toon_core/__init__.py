"""toon_core: non-photorealistic styles from render passes, in pure NumPy.

    import toon_core
    passes = toon_core.read_passes("frame_0001.exr")
    rgba = toon_core.stylize(passes, "pen", layers=60)  # float32 (H, W, 4) in [0, 1]
    toon_core.write_image("frame_0001_pen.png", rgba)

Never imports Blender: it runs on EXR files from any renderer.
"""

from .backends import backend, set_threads
from .errors import ParameterError, PassError, ToonError, ToonWarning
from .io.exr import read_passes, write_passes
from .io.image_io import write_image
from .styles.params import (
    PRESETS,
    HatchParams,
    PenParams,
    SketchParams,
    StyleParams,
    ToonParams,
    parameter_specs,
    preset,
)
from .passes import Passes
from .styles.stylize import stylize, stylize_many

__all__ = [
    "HatchParams",
    "backend",
    "set_threads",
    "PRESETS",
    "ParameterError",
    "PassError",
    "Passes",
    "PenParams",
    "SketchParams",
    "StyleParams",
    "ToonError",
    "ToonParams",
    "ToonWarning",
    "parameter_specs",
    "preset",
    "read_passes",
    "stylize",
    "stylize_many",
    "write_image",
    "write_passes",
]

__version__ = "0.1.0"
