"""rotations.settings: every Fit Rotations option declared once (numpy only; the Blender properties generated from it
are compared in test_fit_rotations.py, the command-line flags in test_fit_rotations_cli.py)."""

import math

import pytest

from blender_manifold_bezier import options
from blender_manifold_bezier.rotations.settings import NAMES, FitError, FitSettings, settings_from

pytestmark = pytest.mark.numpy_only  # no bpy needed


def test_the_options_and_their_defaults():
    assert NAMES == ("mode", "cutoff_period", "target", "step", "frame_range", "frame_start", "frame_end",
                     "include_location", "key_style", "tolerance", "tangents", "spline", "cyclic", "only_selected_keys", "blend_in",
                     "blend_out", "pin_key_type", "source")
    assert FitSettings() == FitSettings(mode="INTERPOLATE", target="REPLACE", cutoff_period=8.0, step=1.0,
                                        frame_range="KEYED", frame_start=1.0, frame_end=250.0,
                                        include_location=False, key_style="SPLINE", tolerance=math.radians(0.1),
                                        tangents="CLAMPED", spline="AUTO",
                                        cyclic="AUTO", only_selected_keys=False, blend_in=0.0, blend_out=0.0,
                                        pin_key_type="NONE", source="KEYS")
    specs = {spec.name: spec for spec in options.specs(FitSettings)}
    assert specs["mode"].option.identifiers == ("INTERPOLATE", "SMOOTH")
    assert specs["target"].option.identifiers == ("REPLACE", "NEW_ACTION")
    assert specs["frame_range"].option.identifiers == ("KEYED", "SCENE", "CUSTOM")
    assert specs["key_style"].option.identifiers == ("SPLINE", "AUTO_CLAMPED", "LINEAR", "SPARSE")
    assert specs["tangents"].option.identifiers == ("CLAMPED", "NATURAL")
    assert specs["spline"].option.identifiers == ("AUTO", "NATURAL", "OPTIMAL")
    assert specs["cyclic"].option.identifiers == ("AUTO", "ALWAYS", "NEVER")
    assert specs["pin_key_type"].option.identifiers == ("NONE", "KEYFRAME", "BREAKDOWN", "MOVING_HOLD", "EXTREME",
                                                        "JITTER", "GENERATED")
    assert specs["source"].option.identifiers == ("KEYS", "VISUAL")
    assert (specs["blend_in"].option.min, specs["blend_out"].option.min) == (0.0, 0.0)
    cutoff = specs["cutoff_period"].option
    assert (cutoff.label, cutoff.min, cutoff.soft_min, cutoff.soft_max, cutoff.step, cutoff.precision) == (
        "Cutoff Period", 0.1, 1.0, 200.0, 50, 1)
    assert "(period / 2π)⁴ / h" in cutoff.description
    step = specs["step"].option
    assert (step.label, step.min, step.soft_max, step.step, step.precision) == ("Step", 0.02, 10.0, 10, 2)
    assert [specs[name].option.label for name in NAMES] == [
        "Mode", "Cutoff Period", "Result", "Step", "Range", "Start", "End", "Location Too", "Keys", "Tolerance",
        "Tangents", "Spline",
        "Cyclic", "Only Selected Keys", "Blend In", "Blend Out", "Pin Keys", "Source"]


@pytest.mark.parametrize("changes, message", [
    ({"step": 0.0}, "the step must be a positive number of frames, got 0.0"),
    ({"step": math.nan}, "the step must be a positive number of frames"),
    ({"mode": "SMOOTH", "cutoff_period": -3.0}, "the cutoff period must be a positive number of frames, got -3.0"),
    ({"mode": "SMOOTHER"}, "mode must be one of INTERPOLATE, SMOOTH, got 'SMOOTHER'"),
    ({"key_style": "BEZIER"}, "key_style must be one of SPLINE, AUTO_CLAMPED, LINEAR, SPARSE"),
    ({"key_style": "SPARSE", "tolerance": 0.0}, "the tolerance must be a positive angle, got 0.0"),
    ({"key_style": "SPARSE", "tolerance": 1.0}, "tolerance must be at most 0.785398"),
    ({"key_style": "SPARSE", "include_location": True}, "Sparse keys are fitted within an angle"),
    ({"key_style": "SPARSE", "source": "VISUAL"}, "Sparse keys need the rotation keys as the source"),
    ({"tangents": "AUTO"}, "tangents must be one of CLAMPED, NATURAL"),
    ({"spline": "BEST"}, "spline must be one of AUTO, NATURAL, OPTIMAL"),
    ({"spline": "OPTIMAL"}, "the optimal spline is the one of least acceleration, which may overshoot the keys: set "
     "Tangents to Natural"),
    ({"blend_in": -1.0}, "blend_in must be at least 0"),
    ({"step": 0.01}, "step must be at least 0.02"),
    ({"include_location": 1}, "include_location must be True or False"),
    ({"frame_start": math.inf}, "frame_start must be finite"),
])
def test_check_names_the_bad_option(changes, message):
    FitSettings().check()
    FitSettings(mode="SMOOTH", cutoff_period=0.5, step=0.25, frame_range="CUSTOM", key_style="SPLINE").check()
    with pytest.raises(FitError, match=message.replace("(", r"\(").replace(")", r"\)")):
        FitSettings(**changes).check()


def test_fit_error_is_a_value_error():
    assert issubclass(FitError, ValueError)


def test_settings_from_keywords():
    assert settings_from(mode="SMOOTH", step=2.0) == FitSettings(mode="SMOOTH", step=2.0)
    with pytest.raises(TypeError, match="unknown Fit Rotations option cutoff; the options are mode, cutoff_period"):
        settings_from(cutoff=3.0)
