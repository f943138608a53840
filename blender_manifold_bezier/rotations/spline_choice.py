"""Fit Rotations' Spline option: which owners get the optimal spline, and its comparison with the natural one.

With Natural tangents the spline through (or near) the keys is the core's natural spline or, with method="optimal",
the exact minimizer of the mean square angular acceleration (of the data term plus λ times it, when smoothing) over
the same C¹ De Casteljau splines: iterative, so much slower, and its cost grows with the keys of every owner fitted.

- NATURAL: every owner natural.
- OPTIMAL: every owner optimal, except those the optimum does not cover: a held pose (kept exactly constant, which
  the optimum would not keep) and a joined span (Only Selected Keys: velocities prescribed at its ends).
- AUTO: OPTIMAL for owners with at most AUTO_MAX_KEYS keys that are not closed loops, as long as those owners have
  at most AUTO_MAX_TOTAL_KEYS keys in all (settings.py); motion capture stays natural.

With Clamped tangents (no overshoot) the spline is the clamped one: the option does not apply (settings.check
refuses OPTIMAL there). Numpy only (no bpy).
"""

import dataclasses

from ..core import SO3, clamped, quaternion
from . import fitting
from .settings import AUTO_MAX_KEYS, AUTO_MAX_TOTAL_KEYS

_SO3 = SO3()


def _covered(owner_plan, interpolating):
    """Whether the optimum covers this owner: no joined span, and (interpolating) no held pose."""
    track = owner_plan.rotation
    if any(join is not None for join in track.joins):
        return False
    if not interpolating:
        return True  # a smoothing spline smooths holds like any data
    return clamped.holds(_SO3, track.unit_keys, fitting.HOLD_TOLERANCE) is None  # (converted by compute)


def choose(summary):
    """Set each owner plan's `spline` ("natural" or "optimal") from the settings, and the summary's
    `spline_reason`: why owners stayed natural."""
    settings = summary.settings
    plans = summary.plans
    for plan in plans:
        plan.spline = "natural"
    if settings.tangents != "NATURAL" or settings.spline == "NATURAL":
        summary.spline_reason = "clamped tangents" if settings.tangents != "NATURAL" else "Natural"
        return
    interpolating = settings.mode == "INTERPOLATE"
    if settings.spline == "OPTIMAL":
        chosen = [plan for plan in plans if _covered(plan, interpolating)]
        summary.spline_reason = "holds or joined spans"
    else:  # the sizes first: motion capture is never converted here
        small = [plan for plan in plans
                 if len(plan.rotation.key_frames) <= AUTO_MAX_KEYS and not plan.rotation.periodic]
        chosen = [plan for plan in small if _covered(plan, interpolating)]
        if sum(len(plan.rotation.key_frames) for plan in chosen) > AUTO_MAX_TOTAL_KEYS:
            chosen = []
        summary.spline_reason = (f"Auto: optimal for owners of at most {AUTO_MAX_KEYS} keys, {AUTO_MAX_TOTAL_KEYS} "
                                 "in all, not closed, without holds")
    for plan in chosen:
        plan.spline = "optimal"


def compare(plans, keys, shape, times, frames):
    """For owners fitted with the optimal spline (plans, their unit keys (m, n, 4), the shape they were fitted
    with): the mean square angular acceleration of the natural spline through the same keys at the same frames,
    as `accel_natural` (the fit's own is `accel_after`)."""
    natural = dataclasses.replace(shape, method="natural")
    lam = fitting._smoothing_lam(times, natural.cutoff_period)  # the fit's own lam and construction, natural
    spline = fitting._construct(_SO3, keys, times, natural, lam, None)
    samples = quaternion.sign_continuous(spline(frames))
    for plan, value in zip(plans, fitting.mean_square_angular_acceleration(samples, frames)):
        plan.accel_natural = float(value)
