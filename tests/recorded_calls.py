"""The arguments a style really passes to one of its per-pixel functions, for kernel tests.

``recorded_calls(monkeypatch, module, name, passes, style)`` stylizes ``passes`` on the
NumPy backend with ``module.name`` wrapped, and returns a copy of every call's
arguments (made before the call; arrays come back contiguous, views included:
:func:`strided_like` makes views again).
"""

import copy

import numpy as np

import toon_core
from toon_core.backends import BACKEND_VARIABLE


def recorded_calls(monkeypatch, module, name, passes, style, **overrides):
    """[(args, kwargs), ...] of each call of ``module.name`` while ``passes`` are stylized."""
    calls = []
    original = getattr(module, name)

    def recording(*args, **kwargs):
        calls.append(copy.deepcopy((args, kwargs)))  # before the call: arguments written in place are inputs
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, recording)
    monkeypatch.setenv(BACKEND_VARIABLE, "numpy")
    toon_core.stylize(passes, style, **overrides)
    monkeypatch.setattr(module, name, original)
    monkeypatch.delenv(BACKEND_VARIABLE)
    assert calls, f"{module.__name__}.{name} was not called"
    return calls


def fresh(arguments):
    """A deep copy of (args, kwargs), for a second run of a function that writes in place."""
    return copy.deepcopy(arguments)


def strided_like(image: np.ndarray, channels: int) -> np.ndarray:
    """(h, w, c) view of the first channels of an (h, w, channels) canvas holding ``image`` (for ``out=`` tests)."""
    canvas = np.full(image.shape[:2] + (channels,), np.float32(0.25))
    view = canvas[..., :image.shape[2]]
    view[...] = image
    return view
