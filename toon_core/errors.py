"""The exceptions toon_core raises.

Every error the core raises on bad input is a :class:`ToonError`, itself a
``ValueError``, so callers can catch one type and show its message.
"""

from __future__ import annotations


class ToonError(ValueError):
    """Base class: something about the input or the parameters is wrong."""


class PassError(ToonError):
    """A render pass is missing, unreadable, or inconsistent with the others."""


class ParameterError(ToonError):
    """A style parameter is unknown or outside its valid range."""


class ToonWarning(UserWarning):
    """Something the user should know about a result that is still written (e.g. black materials)."""
