"""What Simplify Rotations does: every option declared once, as a field of `SimplifySettings`.

The operator's properties, the panel's settings, the script API's keywords and the command line's flags are all
generated from these fields by :mod:`...options`. Importing this module does not import bpy.
"""

from dataclasses import dataclass

from ... import options
from ...options import option
from ..settings import TARGET_ITEMS, FitError, tolerance_option


@dataclass
class SimplifySettings:
    """What to do. Defaults are the panel's; ``check()`` raises FitError naming a bad value."""

    tolerance: float = tolerance_option()
    include_location: bool = option(False, "Location Too",
                                    "Simplify the location channels as well, on the same key frames")
    location_tolerance: float = option(
        0.001, "Location Tolerance", "Largest distance between the location played from the new keys and the one "
        "played now (scene units)", min=1e-6, soft_max=0.1, step=0.01, precision=4, subtype='DISTANCE')
    target: str = option("REPLACE", "Result", "", choices=TARGET_ITEMS)

    def check(self):
        try:
            options.check(self)
        except ValueError as exc:
            raise FitError(str(exc)) from None


#: The option names, in declaration order.
NAMES = tuple(spec.name for spec in options.specs(SimplifySettings))


def settings_from(**values):
    """SimplifySettings from keyword values (the others keep their defaults); TypeError naming the known options
    for an unknown name."""
    unknown = sorted(set(values) - set(NAMES))
    if unknown:
        raise TypeError(f"unknown Simplify Rotations option{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; "
                        f"the options are {', '.join(NAMES)}")
    return SimplifySettings(**values)
