"""Style parameters: presets carry the documented defaults, bad values are refused by name."""

import dataclasses
import math

import pytest

import toon_core
from toon_core import ParameterError, PenParams, SketchParams, ToonParams, parameter_specs
from toon_core.styles.params import STYLE_CLASSES


def test_presets_carry_the_documented_defaults():
    toon, debug, sketch, pen = (toon_core.PRESETS[n] for n in ("toon", "debug", "sketch", "pen"))
    assert (toon.layers, toon.normal_threshold, toon.inner_line_darkness, toon.debug) == (5, 0.8, 0.3, False)
    assert debug.debug and debug.layers == 5
    assert (sketch.layers, sketch.threshold, sketch.outer_lines, sketch.inner_lines) == (8, 0.1, True, True)
    assert (toon.band_source, toon.light_smoothing, toon.band_cleanup, sketch.band_source) == ("light", 4, 1, "light")
    assert (pen.layers, pen.white_threshold, pen.break_threshold, pen.curve) == (50, 0.8, 0.5, "square")
    assert all(p.line_width == 1 and not p.transparent for p in toon_core.PRESETS.values())


@pytest.mark.parametrize("cls", list(STYLE_CLASSES.values()))
def test_every_number_outside_its_range_is_refused_with_name_and_range(cls):
    for spec in parameter_specs(cls):
        if spec.kind not in ("int", "float"):
            continue
        with pytest.raises(ParameterError) as error:
            cls(**{spec.name: spec.minimum - 1})
        message = str(error.value)
        assert spec.name in message and f"{spec.minimum:g}" in message and f"{spec.maximum:g}" in message


@pytest.mark.parametrize("bad", [{"layers": 2.5}, {"layers": "5"}, {"outer_lines": 1}, {"shading": "sun"},
                                 {"depth_threshold": float("nan")}, {"colour_mode": "rgb"}])
def test_wrong_types_and_choices_are_refused(bad):
    with pytest.raises(ParameterError, match=next(iter(bad))):
        ToonParams(**bad)


def test_parameters_are_frozen_and_replace_validates():
    params = PenParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.layers = 3
    assert params.replace(layers=60).layers == 60 and params.layers == 50
    with pytest.raises(ParameterError, match="white_threshold"):
        params.replace(white_threshold=1.5)
    with pytest.raises(ParameterError, match="unknown parameter.*threshhold"):
        params.replace(threshhold=0.5)


def test_normal_threshold_can_be_given_as_an_angle():
    assert ToonParams(normal_angle=60).normal_threshold == pytest.approx(0.5)
    assert ToonParams(normal_angle=0).normal_threshold == pytest.approx(1.0)
    with pytest.raises(ParameterError, match="normal_angle"):
        ToonParams(normal_angle=200)


def test_preset_lookup_names_the_valid_styles():
    assert toon_core.preset("pen", layers=7).layers == 7
    with pytest.raises(ParameterError) as error:
        toon_core.preset("watercolour")
    assert all(name in str(error.value) for name in ("toon", "debug", "sketch", "pen"))


def test_sketch_has_every_toon_parameter_plus_its_threshold():
    toon_names = {s.name for s in parameter_specs(ToonParams)}
    sketch_names = {s.name for s in parameter_specs(SketchParams)}
    assert sketch_names - toon_names == {"threshold"} and toon_names <= sketch_names
    assert math.isclose(SketchParams().threshold, 0.1)


def test_line_parameters_are_fields_of_every_style():
    for cls in STYLE_CLASSES.values():
        specs = {spec.name: spec for spec in parameter_specs(cls)}
        assert specs["antialias"].default is True and specs["antialias"].kind == "bool"
        assert specs["object_lines"].default is True and specs["material_lines"].default is False
        hysteresis = specs["inner_hysteresis"]
        assert hysteresis.kind == "float" and hysteresis.minimum > 0 and hysteresis.maximum == 1.0
    with pytest.raises(ParameterError, match="inner_hysteresis"):
        ToonParams(inner_hysteresis=0.0)
