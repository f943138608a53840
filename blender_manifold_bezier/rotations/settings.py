"""What Fit Rotations does: every option declared once, as a field of `FitSettings`.

The scene's settings (the sidebar panel), the operator's properties (the redo panel), the script API's keywords and
the command line's flags are all generated from these fields by :mod:`..options`. Importing this module does not
import bpy.
"""

import math
from dataclasses import dataclass

from .. import options
from ..options import option


class FitError(ValueError):
    """A problem that cancels the whole operation (nothing has been changed)."""


CUTOFF_DESCRIPTION = (
    "Smoothing strength as a period in frames: motion that repeats every this many frames keeps half its "
    "amplitude, slower motion is kept and faster jitter removed. It means the same at any key density "
    "(the smoothing spline's lam = (period / 2π)⁴ / h for keys h frames apart)"
)

MODE_ITEMS = (
    ("INTERPOLATE", "Interpolate",
     "A C¹ spline on rotations through every key: true, smooth rotation between keyed poses"),
    ("SMOOTH", "Smooth",
     "A smoothing spline near the keys: removes jitter (e.g. motion capture) but stays faithful"),
)
TARGET_ITEMS = (
    ("REPLACE", "Replace Keys", "Replace the rotation keys in place (one undo step restores them)"),
    ("NEW_ACTION", "New Action",
     "Write a copy of the action and assign it; the original action is kept unchanged, with a fake user"),
)
FRAME_RANGE_ITEMS = (
    ("KEYED", "Keyed", "From the first to the last key of each rotation"),
    ("SCENE", "Scene", "The scene's frame range (within the keys)"),
    ("CUSTOM", "Custom", "The frames below (within the keys)"),
)
#: How baked keys are interpolated: Bézier keys whose aligned handles follow the spline's velocity (what is played
#: then follows the spline between the baked keys too: the default), Blender's auto-clamped Bézier keys, straight
#: lines, or the fewest Bézier keys that play the spline within the tolerance (`sparse`).
KEY_STYLE_ITEMS = (
    ("SPLINE", "Spline Handles",
     "Bézier keys with aligned handles along the spline's velocity, so the curves also follow the spline "
     "between baked keys"),
    ("AUTO_CLAMPED", "Auto Clamped",
     "Bézier keys with Blender's auto-clamped handles (between baked keys they drift from the spline)"),
    ("LINEAR", "Linear", "Straight lines between the baked keys"),
    ("SPARSE", "Sparse",
     "The fewest Bézier keys (shared by the channels, handles per channel) that play the spline within the "
     "tolerance at every frame and 4 sub-frames per frame; in Interpolate every original key stays a key"),
)
KEY_STYLES = tuple(identifier for identifier, _name, _description in KEY_STYLE_ITEMS)
TANGENT_ITEMS = (
    ("CLAMPED", "Clamped",
     "Never overshoots the keys, like Blender's Auto Clamped: monotone between monotone keys, still at an "
     "extremum and at a hold"),
    ("NATURAL", "Natural", "The smoothest spline (least acceleration); it may overshoot the keys"),
)
#: AUTO's limits (spline_choice.py): owners with at most this many keys, and at most this many keys in all.
AUTO_MAX_KEYS = 20
AUTO_MAX_TOTAL_KEYS = 60
SPLINE_ITEMS = (
    ("AUTO", "Auto",
     f"Natural tangents: the optimal spline for owners with at most {AUTO_MAX_KEYS} keys ({AUTO_MAX_TOTAL_KEYS} in "
     "all), not closed and without holds; the natural spline otherwise (motion capture stays natural)"),
    ("NATURAL", "Natural", "The natural spline: fast at any size, within a fraction of a percent of the least "
     "acceleration on dense keys"),
    ("OPTIMAL", "Optimal", "Natural tangents: the exact least mean square angular acceleration through (or near) "
     "the keys; iterative, much slower on many keys (owners with holds or joined spans stay natural)"),
)
CYCLIC_ITEMS = (
    ("AUTO", "Auto", "A closed loop when the rotation F-curves have a Cycles modifier"),
    ("ALWAYS", "Always", "A closed loop: the last key closes it, C¹ at the seam"),
    ("NEVER", "Never", "An open curve, even with a Cycles modifier"),
)
#: Blender's keyframe types (Keyframe.type), for pinning keys of one type.
KEYFRAME_TYPES = ("KEYFRAME", "BREAKDOWN", "MOVING_HOLD", "EXTREME", "JITTER", "GENERATED")
PIN_ITEMS = (("NONE", "None", "No key is pinned: all are smoothed"),) + tuple(
    (identifier, identifier.replace("_", " ").title(),
     f"Smooth: keys of type {identifier.replace('_', ' ').title()} are interpolated exactly")
    for identifier in KEYFRAME_TYPES
)
SOURCE_ITEMS = (
    ("KEYS", "Keys", "The rotation keys of the active action"),
    ("VISUAL", "Visual",
     "The rotation as Blender plays it, frame by frame (constraints, drivers, NLA strips and F-curve modifiers "
     "included), like Bake Action with Visual Keying"),
)


def tolerance_option(description=("Largest angle between the rotation played from the new keys and the one played "
                                   "now, at every frame and at 4 sub-frames per frame")):
    """The angular tolerance as a dataclass field: an angle (radians in Python, degrees in the UI), 0.1° by default.
    Fit Rotations' Sparse key style and Simplify Rotations declare it with this (the method is shared)."""
    return option(math.radians(0.1), "Tolerance", description, min=math.radians(1e-4), max=math.radians(45.0),
                  soft_max=math.radians(5.0), step=1, precision=3, subtype='ANGLE')


@dataclass
class FitSettings:
    """What to do. Defaults are the panel's; ``check()`` raises FitError naming a bad value."""

    mode: str = option("INTERPOLATE", "Mode", "", choices=MODE_ITEMS)
    cutoff_period: float = option(8.0, "Cutoff Period", CUTOFF_DESCRIPTION, min=0.1, soft_min=1.0, soft_max=200.0,
                                  step=50, precision=1, subtype='NONE', unit='NONE')
    target: str = option("REPLACE", "Result", "", choices=TARGET_ITEMS)
    # Blender merges keys closer than 0.01 frames into one, so a step must stay clearly above that.
    step: float = option(1.0, "Step", "Frames between baked keys (sub-frame steps allowed)", min=0.02,
                         soft_max=10.0, step=10, precision=2)
    frame_range: str = option("KEYED", "Range", "", choices=FRAME_RANGE_ITEMS)
    frame_start: float = option(1.0, "Start", "First frame to bake")
    frame_end: float = option(250.0, "End", "Last frame to bake")
    include_location: bool = option(False, "Location Too",
                                    "Fit and bake the location channels as well, with the same spline on R³")
    key_style: str = option("SPLINE", "Keys", "", choices=KEY_STYLE_ITEMS)
    tolerance: float = tolerance_option("Sparse keys only: the largest angle between the rotation played from the "
                                        "keys and the spline, at every frame and at 4 sub-frames per frame")
    tangents: str = option("CLAMPED", "Tangents", "", choices=TANGENT_ITEMS)
    spline: str = option("AUTO", "Spline", "", choices=SPLINE_ITEMS)
    cyclic: str = option("AUTO", "Cyclic", "", choices=CYCLIC_ITEMS)
    only_selected_keys: bool = option(False, "Only Selected Keys",
                                      "Replace only the span of the selected keys of each object or bone, joining "
                                      "the untouched animation on both sides smoothly")
    blend_in: float = option(0.0, "Blend In",
                             "Frames over which the result eases in from the original animation at the start",
                             min=0.0, soft_max=100.0, step=100, precision=1)
    blend_out: float = option(0.0, "Blend Out",
                              "Frames over which the result eases out to the original animation at the end",
                              min=0.0, soft_max=100.0, step=100, precision=1)
    pin_key_type: str = option("NONE", "Pin Keys", "", choices=PIN_ITEMS)
    source: str = option("KEYS", "Source", "", choices=SOURCE_ITEMS)

    def check(self):
        # The step and (when smoothing) the cutoff period are named in words first, as the reports always have.
        if _is_number(self.step) and not (math.isfinite(self.step) and self.step > 0.0):
            raise FitError(f"the step must be a positive number of frames, got {self.step!r}")
        if self.mode == "SMOOTH" and _is_number(self.cutoff_period) and not (
            math.isfinite(self.cutoff_period) and self.cutoff_period > 0.0
        ):
            raise FitError(f"the cutoff period must be a positive number of frames, got {self.cutoff_period!r}")
        if self.key_style == "SPARSE" and _is_number(self.tolerance) and not (
            math.isfinite(self.tolerance) and self.tolerance > 0.0
        ):
            raise FitError(f"the tolerance must be a positive angle, got {self.tolerance!r}")
        try:
            options.check(self)
        except ValueError as exc:
            raise FitError(str(exc)) from None
        if self.spline == "OPTIMAL" and self.tangents != "NATURAL":
            raise FitError("the optimal spline is the one of least acceleration, which may overshoot the keys: set "
                           "Tangents to Natural (or Spline to Auto or Natural, to keep Clamped tangents)")
        if self.key_style == "SPARSE" and self.include_location:
            raise FitError("Sparse keys are fitted within an angle: they cannot include the location (turn Location "
                           "Too off, or bake with Spline Handles and simplify with Simplify Rotations)")
        if self.key_style == "SPARSE" and self.source == "VISUAL":
            raise FitError("Sparse keys need the rotation keys as the source: a visual source is sampled on the "
                           "bake frames only (bake it with Spline Handles, then use Simplify Rotations)")


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


#: The option names, in declaration order.
NAMES = tuple(spec.name for spec in options.specs(FitSettings))


def settings_from(**values):
    """FitSettings from keyword values (the others keep their defaults); TypeError naming the known options for an
    unknown name."""
    unknown = sorted(set(values) - set(NAMES))
    if unknown:
        raise TypeError(f"unknown Fit Rotations option{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; "
                        f"the options are {', '.join(NAMES)}")
    return FitSettings(**values)
