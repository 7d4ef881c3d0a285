"""Styles are found through the registry by parameters type (MRO order), never by an isinstance chain."""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

import toon_core
from toon_core import ParameterError, StyleParams, ToonParams
from toon_core.styles import pen, sketch, toon
from toon_core.styles.params import STYLE_CLASSES
from toon_core.styles.registry import registered_types, style_entry


def test_every_style_class_has_its_own_entry():
    assert set(STYLE_CLASSES.values()) <= set(registered_types())
    for cls in STYLE_CLASSES.values():
        assert style_entry(cls()).params_type is cls
    assert style_entry(toon_core.SketchParams()).draw is sketch.draw  # not the base class's (toon) draw
    assert style_entry(toon_core.PenParams()).draw is pen.draw
    assert style_entry(ToonParams()).draw is toon.draw


@dataclass(frozen=True, kw_only=True)
class _ToonVariant(ToonParams):
    """A subclass nobody registered: drawn by its nearest registered base (ToonParams)."""

    style: ClassVar[str] = "toon-variant"


@dataclass(frozen=True, kw_only=True)
class _Unregistered(StyleParams):
    style: ClassVar[str] = "nothing"


def test_a_subclass_is_drawn_by_its_nearest_registered_base(synthetic_still_life):
    assert style_entry(_ToonVariant()).params_type is ToonParams
    variant = toon_core.stylize(synthetic_still_life, _ToonVariant(layers=3))
    plain = toon_core.stylize(synthetic_still_life, ToonParams(layers=3))
    np.testing.assert_array_equal(variant, plain)


def test_parameters_without_a_style_are_refused_by_name(synthetic_still_life):
    with pytest.raises(ParameterError, match="_Unregistered.*register_style"):
        toon_core.stylize(synthetic_still_life, _Unregistered())


def test_registering_a_type_twice_is_refused():
    from toon_core.styles.registry import register_style

    with pytest.raises(ValueError, match="already registered"):
        register_style(ToonParams, draw=toon.draw)
