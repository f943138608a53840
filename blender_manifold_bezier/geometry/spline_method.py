"""The Spline option of Curve on Sphere: which spline the curve follows, and the report line on how much it
accelerates.

- NATURAL: the core's natural (or smoothing) spline, the development construction: fast at any size, within a
  fraction of a percent of the least mean square acceleration on dense or gentle points.
- OPTIMAL: the core's method="optimal", the exact minimizer of ∫‖D²γ/dt²‖² dt (smoothing: of the data term plus λ
  times it) over the same C¹ De Casteljau splines; iterative, so much slower. It is defined for De Casteljau
  evaluation only: with another evaluation the run is refused.
- AUTO: OPTIMAL where it stays affordable (see `affordable`), NATURAL elsewhere, so a run, and a live update,
  stays well under a fifth of a second.

Numpy only (no bpy).
"""

from ..core import acceleration_energy
from .read import GeometryError

#: AUTO uses the optimal spline for an open interpolating curve through at most this many points (De Casteljau
#: evaluation): measured on strongly curved points, such a run stays under about a tenth of a second, while its cost
#: grows with the number of points and a closed or smoothing optimum costs several times an open interpolating one,
#: so those stay natural.
AUTO_MAX_POINTS = 12


def affordable(*, evaluation, closed, smoothing, points):
    """Whether AUTO computes the optimal spline for these options and this many points."""
    return evaluation == 'CASTELJAU' and not closed and not smoothing > 0 and points <= AUTO_MAX_POINTS


def check(spline, evaluation):
    """GeometryError for a choice the core cannot compute: OPTIMAL with an evaluation other than De Casteljau."""
    if spline == 'OPTIMAL' and evaluation != 'CASTELJAU':
        raise GeometryError(f"the optimal spline minimizes the acceleration of De Casteljau curves: set Evaluation to "
                            f"De Casteljau, or Spline to Natural or Auto (evaluation is {evaluation})")


def method(spline, *, evaluation, closed, smoothing, points):
    """The core's method ("natural" or "optimal") for the Spline option `spline` (AUTO, NATURAL, OPTIMAL)."""
    check(spline, evaluation)
    if spline == 'OPTIMAL' or spline == 'AUTO' and affordable(evaluation=evaluation, closed=closed,
                                                               smoothing=smoothing, points=points):
        return "optimal"
    return "natural"


def mean_square_acceleration(spline):
    """∫‖D²γ/dt²‖² dt / duration of a De Casteljau spline (on the unit sphere: a curve written at radius r
    accelerates r times as much, r² times the mean square)."""
    return float(acceleration_energy(spline)) / float(spline.times[-1] - spline.times[0])


def _number(x):
    return f"{x:.4g}"


def report(spline, used, *, evaluation, closed, smoothing, points, natural, optimal):
    """The report line: which spline was used and why, and its mean square acceleration, with the natural one's
    when the optimum was computed (natural, optimal: mean square accelerations, None when not computed)."""
    if used == "optimal":
        why = "Optimal" if spline == 'OPTIMAL' else f"Auto: {points} points, at most {AUTO_MAX_POINTS}"
        change = 100.0 * (1.0 - optimal / natural) if natural > 0.0 else 0.0
        what = "exact optimum" if not smoothing > 0 else "exact optimum of the smoothing fit"
        direction = "lower" if change >= 0.0 else "higher"
        return (f"Spline: optimal ({why}): mean square acceleration {_number(natural)} → {_number(optimal)} "
                f"({what}, {abs(change):.2g} % {direction})")
    if evaluation != 'CASTELJAU':
        name = {'KARCHER': "Karcher Mean", 'BLENDED': "Blended"}.get(evaluation, evaluation)
        return (f"Spline: natural ({name} evaluation; the mean square acceleration is measured on De "
                "Casteljau curves only)")
    if spline == 'NATURAL':
        why = "Natural"
    elif closed:
        why = "Auto: closed curve"
    elif smoothing > 0:
        why = "Auto: smoothing"
    else:
        why = f"Auto: {points} points, over {AUTO_MAX_POINTS}"
    return (f"Spline: natural ({why}; Optimal computes the exact optimum): mean square acceleration "
            f"{_number(natural)}")
