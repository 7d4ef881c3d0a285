"""The one switch between the compiled kernels (Numba) and the NumPy reference.

Every per-pixel effect has a NumPy reference in :mod:`toon_core.styles` and, beside
it in :mod:`toon_core.kernels`, a compiled kernel of the same name and signature.
The reference is decorated with :func:`compiled_as`; a call runs the kernel when
:func:`backend` is ``"numba"``, the reference otherwise::

    @compiled_as("smoothing.smooth_light")   # toon_core/kernels/smoothing.py: smooth_light
    def smooth_light(light, radius, ...):     # the NumPy reference
        ...

    smooth_light(...)             # the backend's choice
    smooth_light.reference(...)   # always NumPy (tests hold the two equal)
    smooth_light.compiled(...)    # always the kernel (raises KernelUnavailable without Numba)

``TOON_CORE_BACKEND=numpy`` forces the reference.  Without Numba, or when a kernel
fails to compile, the reference runs and one :class:`~toon_core.ToonWarning` says
why; a frame never fails for that.  ``NUMBA_NUM_THREADS`` or :func:`set_threads`
choose the kernels' threads.  Compiled kernels are cached on disk
(``NUMBA_CACHE_DIR``, by default the user's cache folder), so only the first run
on a machine compiles.
"""

from __future__ import annotations

import functools
import importlib
import os
import threading
import warnings
from pathlib import Path
from typing import Any, Callable

from .errors import ToonError, ToonWarning

BACKEND_VARIABLE = "TOON_CORE_BACKEND"
BACKENDS = ("numba", "numpy")

_KERNEL_LOCK = threading.RLock()
"""One kernel at a time per process: each kernel already uses every thread it is given, and
Numba's default thread pool must not be entered from two Python threads at once (a batch
stylizes one frame while Blender renders the next).  Re-entrant: a kernel's wrapper may call
another compiled function (hatch's tone tables encode through the compiled sRGB)."""


class KernelUnavailable(ToonError):
    """The compiled kernels cannot run here (Numba missing or failing); the reference can."""


def backend() -> str:
    """``"numba"`` when the compiled kernels run, ``"numpy"`` when the reference does.

    ``TOON_CORE_BACKEND`` (``numba`` or ``numpy``) asks for one; ``numba`` is the default
    and falls back to ``numpy`` when Numba cannot be imported (saying why, once).
    """
    requested = os.environ.get(BACKEND_VARIABLE, "").strip().lower() or "numba"
    if requested not in BACKENDS:
        warnings.warn(f"{BACKEND_VARIABLE}={requested!r} is not one of {', '.join(BACKENDS)}; "
                      f"using the compiled kernels if they load", ToonWarning, stacklevel=2)
        requested = "numba"
    if requested == "numpy":
        return "numpy"
    return "numba" if numba_problem() is None else "numpy"


@functools.cache
def numba_problem() -> str | None:
    """Why Numba cannot be used here (a sentence), or None when it can.  Imported once."""
    os.environ.setdefault("NUMBA_CACHE_DIR", str(default_cache_folder()))
    try:
        import numba  # noqa: F401
    except Exception as error:  # ImportError, or an LLVM clash raising something else
        problem = f"Numba could not be imported ({type(error).__name__}: {error})"
        warnings.warn(f"{problem}; the styles run on the NumPy reference (slower, same pictures). "
                      f"Install numba, or set {BACKEND_VARIABLE}=numpy to silence this.", ToonWarning)
        return problem
    return None


def default_cache_folder() -> Path:
    """Where compiled kernels are kept between runs: ``$XDG_CACHE_HOME/toon_core/numba``
    (``~/.cache/...``; ``%LOCALAPPDATA%`` on Windows).  ``NUMBA_CACHE_DIR`` overrides it."""
    base = os.environ.get("XDG_CACHE_HOME") or os.environ.get("LOCALAPPDATA")
    return (Path(base) if base else Path.home() / ".cache") / "toon_core" / "numba"


def set_threads(count: int | None) -> int:
    """Let the kernels use ``count`` threads (None: every one Numba was started with); returns the number used.

    ``NUMBA_NUM_THREADS`` caps it (Numba's pool is sized once, at import)."""
    if backend() != "numba":
        return 1
    import numba

    most = numba.config.NUMBA_NUM_THREADS
    chosen = most if count is None else max(1, min(int(count), most))
    numba.set_num_threads(chosen)
    return chosen


def threads() -> int:
    """How many threads the kernels use now (1 on the NumPy backend)."""
    if backend() != "numba":
        return 1
    import numba

    return numba.get_num_threads()


def compiled_as(kernel: str) -> Callable[[Callable], Callable]:
    """Decorate a NumPy reference with the compiled kernel ``toon_core.kernels.<kernel>``
    (``"module.function"``), which takes the same arguments and returns the same result."""
    module_name, _, function_name = kernel.rpartition(".")

    def decorate(reference: Callable) -> Callable:
        failures: list[str] = []  # a kernel that failed to compile is not tried again in this process

        def compiled(*args: Any, **kwargs: Any) -> Any:
            problem = numba_problem()
            if problem is not None:
                raise KernelUnavailable(problem)
            function = getattr(importlib.import_module(f"toon_core.kernels.{module_name}"), function_name)
            with _KERNEL_LOCK:
                return function(*args, **kwargs)

        @functools.wraps(reference)
        def dispatch(*args: Any, **kwargs: Any) -> Any:
            if not failures and backend() == "numba":
                try:
                    return compiled(*args, **kwargs)
                except _compile_errors() as error:
                    failures.append(str(error))
                    warnings.warn(f"the compiled kernel {kernel} failed to compile "
                                  f"({type(error).__name__}: {str(error).splitlines()[0]}); "
                                  f"using the NumPy reference for it", ToonWarning, stacklevel=2)
            return reference(*args, **kwargs)

        dispatch.reference = reference
        dispatch.compiled = compiled
        dispatch.kernel = kernel
        return dispatch

    return decorate


def _compile_errors() -> tuple[type[BaseException], ...]:
    """The exceptions that mean a kernel could not be compiled (not a problem with the input)."""
    from numba.core.errors import NumbaError

    return (NumbaError,)
