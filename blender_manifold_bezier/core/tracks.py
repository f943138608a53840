"""Curve data: one sequence of points (n, d), or several tracks (..., n, d) sharing their times (n,).

Shared by the curve constructions (`spline.interpolate`, `smoothing.fit`): checking the data, naming a bad pair of
points in a message, and running independent blocks of tracks on worker threads.
"""

import numpy as np

from . import threads
from .manifold import ManifoldError, real_array

#: the smallest spacing of consecutive times, relative to their size: below it the spacing is not represented to
#: about 1e-6 (float64 times carry 2.2e-16 of their size), and every spline built on it is that far off.
SPACING_PRECISION = 1e-10
#: in a failed check of the control points: a spacing below this fraction of the median spacing is named as the
#: cause (the spline must cross the step between those points in that little time).
CLOSE_SPACING = 1e-6


def check_data(manifold, points, times):
    """Validated (points, times, distances): points (..., n, d) on the manifold with at least two points a track,
    in the manifold's continuous representation (`Manifold.canonical`); times (n,) finite and strictly increasing
    (default 0..n-1); the distances (..., n-1) between consecutive points (None on a space without a cut locus).
    Raises naming the first bad value or pair (and its track)."""
    points = real_array(points, "points")
    if points.ndim < 2:
        raise ManifoldError(f"points: expected shape (n, {manifold.point_dim}) or (..., n, {manifold.point_dim}), "
                            f"got {points.shape}")
    n = points.shape[-2]
    if n < 2:
        raise ManifoldError(f"points: need at least 2 points, got {n}")
    if 0 in points.shape[:-2]:
        raise ManifoldError(f"points: shape {points.shape} holds no tracks")
    points = manifold.canonical(manifold.check_points(points, "points"))
    times = check_times(times, n)
    distances = manifold.check_unique_geodesics(points[..., :-1, :], points[..., 1:, :], "points", pair_names(points))
    return points, times, distances


def check_times(times, n, name="times", match="the points"):
    """Knots (n,) as floats, finite and strictly increasing (default 0..n-1); raises naming `name` and the first
    bad value otherwise (`match` says what the shape must agree with)."""
    if times is None:
        return np.arange(n, dtype=float)
    times = real_array(times, name)
    if times.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},) to match {match}, got {times.shape}")
    if not np.isfinite(times).all():
        raise ValueError(f"{name}: non-finite value at index {int(np.argmin(np.isfinite(times)))}")
    step = np.diff(times)
    if (step <= 0.0).any():
        i = int(np.argmax(step <= 0.0))
        raise ValueError(f"{name}: must be strictly increasing, but {name}[{i + 1}] = {times[i + 1]!r} <= "
                         f"{name}[{i}] = {times[i]!r}")
    unresolved = unresolved_spacing(times)
    if unresolved.any():
        i = int(np.argmax(unresolved))
        raise ValueError(f"{name}: {name}[{i}] = {times[i]!r} and {name}[{i + 1}] = {times[i + 1]!r} are too close "
                         f"together: their spacing {step[i]:.3g} is below {SPACING_PRECISION:g} of their size, so "
                         "float64 cannot represent it accurately; shift the times nearer 0 or space them further "
                         "apart")
    return times


def unresolved_spacing(times):
    """Per spacing of increasing times (n-1,): whether it is below SPACING_PRECISION of the times' size."""
    return np.diff(times) < SPACING_PRECISION * np.maximum(np.abs(times[:-1]), np.abs(times[1:]))


def close_times(times):
    """A sentence naming the closest pair of times when their spacing is below CLOSE_SPACING of the median spacing
    (the likely cause of a spline that cannot follow the data), else None."""
    step = np.diff(times)
    i = int(np.argmin(step))
    if step[i] >= CLOSE_SPACING * np.median(step):
        return None
    return (f"times {i} and {i + 1} ({float(times[i])!r} and {float(times[i + 1])!r}) are too close together (spacing "
            f"{step[i]:.3g}, against a median of {np.median(step):.3g}) for the motion between them: remove one of "
            "them or space them further apart")


def pair_names(points):
    """Names of a bad pair "i and i+1", with the track first when points hold several tracks (..., n, d); None for
    a single track (the default names then serve)."""
    if points.ndim == 2:
        return None
    return lambda index: f"{index[-1]} and {index[-1] + 1} of track {index[:-1] if len(index) > 2 else index[0]}"


def map_tracks(job, points):
    """job(block) -> arrays (m, n, ·) for blocks of the tracks of points (..., n, d), on worker threads (tracks are
    independent); the outputs with the tracks' leading axes restored."""
    lead = points.shape[:-2]
    outputs = threads.by_blocks(job, points.reshape((-1,) + points.shape[-2:]))
    return tuple(x.reshape(lead + x.shape[-2:]) for x in outputs)
