"""Compiled per-pixel kernels: one module per effect, mirroring :mod:`toon_core.styles`.

Each kernel is written as the original CUDA shaders were: a loop over the pixels of
a row (``prange`` over rows is the grid) whose body reads the neighbourhood it needs
and writes its pixel.  Each module's public functions take the same arguments and
return the same results as the NumPy reference of the same name in
:mod:`toon_core.styles` (which :func:`toon_core.backends.compiled_as` dispatches to
them); tests hold the two equal.

Only :mod:`toon_core.backends` imports these modules, and only when Numba loads.

Two decorators set the compile policy in one place:

- :func:`pixel_kernel` for the kernels themselves (parallel over rows, cached on disk,
  no GIL held, NumPy's rules for division by zero);
- :func:`device` for small helpers inlined into kernels (``_clamp``, ``_srgb_encode``, ...).
"""

from __future__ import annotations

import numba

pixel_kernel = numba.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
"""A kernel over the image: ``for row in numba.prange(height): for col in range(width): ...``."""

serial_kernel = numba.njit(cache=True, nogil=True, error_model="numpy")
"""A kernel whose work is not a grid of independent rows (a flood fill, a scan along lines)."""

device = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
"""A helper called from kernels, inlined (a CUDA ``__device__`` function)."""
