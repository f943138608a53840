"""Splines through keys as animators key them: held poses, prescribed velocities and clamped (no-overshoot) tangents,
on any manifold of the core (R^d, S², SO(3)).

`key_spline` is the entry point: the interpolating (lam = 0) or smoothing (lam > 0) spline of `spline` and
`smoothing`, with three rules on top.

- **Holds.** Consecutive points within ``hold_tolerance`` of each other are one held pose: the later ones are set
  to the first, both ends of each held segment get velocity zero, so the spline is exactly constant there.
- **Prescribed velocities.** ``velocities=(fixed, values)`` gives the velocity at some knots (e.g. to join other
  animation C¹). When interpolating, the natural spline is solved with those slopes fixed (`hermite.natural_slopes`:
  C² elsewhere, the spline splits into natural splines with clamped ends); when smoothing they replace the fitted
  velocities, and the caller pins those points with infinite weights.
- **Clamped tangents** (`clamp`). In 1-D, Blender's Auto Clamped keys never overshoot: a curve is monotone between
  monotone keys, flat at an extremum. The same rule for a curve on a manifold: segment i, from p_i to p_{i+1}
  (d_i = d(p_i, p_{i+1}) apart), must stay in the *lens* of its keys, the points no farther than d_i from either
  key. A Bézier segment stays in a (geodesically convex) set containing its control points, so it is enough that
  the two inner control points b_i^+ = exp_{p_i}(h_i v_i / 3) and b_{i+1}^- = exp_{p_{i+1}}(-h_i v_{i+1} / 3) lie in
  the lens. Each velocity is therefore the unclamped one scaled down (never turned) by the largest factor in [0, 1]
  that puts both of its handles in the lenses of their segments. For a handle of direction â at p and a neighbour
  q = exp_p(δ), d = |δ|, c = â·δ/d, on a space of constant curvature 1/r² the handle may reach

        min(d, 2 r atan2(c sin(d/r), cos(d/r)))        (R^d: min(d, 2 c d); S²: r = 1; SO(3): r = 2)

  and nothing if c <= 0 (a handle pointing away from its neighbour). On a single-axis motion (a 1-D problem) this
  is exactly the Fritsch-Carlson box that Blender's clamping uses: the slope keeps its sign only if both secants
  have it, and is at most three times the smaller secant; zero at an extremum or a hold. Lenses of keys less than
  a quarter-turn (SO(3): 90°, S²: 90°) apart are geodesically convex, so such segments provably never overshoot;
  farther apart, only the control points are guaranteed to be in the lens.
"""

import numpy as np

from . import development, hermite
from .manifold import Euclidean, norm
from .periodic import closed
from .smoothing import fit
from .so3 import SO3
from .sphere import Sphere
from .spline import from_velocities, interpolate
from .tracks import check_data

TANGENTS = ("NATURAL", "CLAMPED")


def key_spline(manifold, points, times=None, *, lam=0.0, weights=None, tangents="NATURAL", hold_tolerance=0.0,
               velocities=None, periodic=False, evaluation="casteljau"):
    """The C¹ spline through (lam = 0) or near (lam > 0, `smoothing.fit` with ``weights``) points (..., n, d) at
    times (n,), with holds (consecutive points within ``hold_tolerance``: exactly constant), prescribed velocities
    ``(fixed (n,) bool, values (..., n, T))`` and ``tangents`` 'NATURAL' (minimum acceleration) or 'CLAMPED' (no
    overshoot, see the module). periodic=True: a closed loop as in `interpolate` (no prescribed velocities)."""
    if tangents not in TANGENTS:
        raise ValueError(f"tangents must be one of {', '.join(TANGENTS)}, got {tangents!r}")
    if periodic:
        if velocities is not None:
            raise ValueError("prescribed velocities are not supported on a closed loop")
        if not hold_tolerance > 0.0:  # the closed spline itself (one cyclic solve), clamped across the seam too
            spline = fit(manifold, points, times, lam=lam, weights=weights, periodic=True, evaluation=evaluation) \
                if lam > 0.0 else interpolate(manifold, points, times, periodic=True, evaluation=evaluation)
            return spline if tangents == "NATURAL" else _clamped_loop(manifold, spline, evaluation)

        def construct(p, t, w=None):
            return key_spline(manifold, p, t, lam=lam, weights=w, tangents=tangents, hold_tolerance=hold_tolerance,
                              evaluation=evaluation)

        return closed(construct, manifold, points, times, lam, weights=weights)
    if velocities is None and not hold_tolerance > 0.0:
        # No hold or velocity to impose: the plain spline (which checks the data itself), clamped if asked.
        spline = fit(manifold, points, times, lam=lam, weights=weights, evaluation=evaluation) if lam > 0.0 else \
            interpolate(manifold, points, times, evaluation=evaluation)
        if tangents == "NATURAL":
            return spline
        nodes = np.moveaxis(spline._nodes, 0, -2)
        steps = spline.node_steps()
        new = clamp(manifold, nodes, times if times is not None else np.arange(nodes.shape[-2], dtype=float),
                    spline._velocities, steps=steps)
        return from_velocities(manifold, spline.times, nodes, new, evaluation, norm(steps), steps)
    points, times, distances = check_data(manifold, points, times)
    held = holds(manifold, points, hold_tolerance, distances)
    if held is not None:
        points = _equalize(points, held)
    fixed, values = _fixed_velocities(manifold, points, held, velocities)
    if lam > 0.0:
        weights = _pinned(weights, len(times), fixed)
        spline = fit(manifold, points, times, lam=lam, weights=weights, evaluation=evaluation)
        nodes = np.moveaxis(spline._nodes, 0, -2)
        steps = spline.node_steps()
        if held is not None:
            nodes = _equalize(nodes, held)
            steps = np.where(held[..., None], 0.0, steps)
        new = spline._velocities
        if fixed is not None:
            new = np.where(fixed[..., None], values, new)
    elif fixed is None:  # no hold after all: the plain natural spline (SO(3): the fast path of many tracks)
        spline = interpolate(manifold, points, times, evaluation=evaluation)
        nodes, new, steps = np.moveaxis(spline._nodes, 0, -2), spline._velocities, spline.node_steps()
    else:
        nodes = points
        new, steps = _natural_velocities(manifold, points, times, fixed, values)
    if tangents == "CLAMPED":
        new = clamp(manifold, nodes, times, new, frozen=fixed, steps=steps)
    return from_velocities(manifold, times, nodes, new, evaluation, norm(steps), steps)


def _clamped_loop(manifold, spline, evaluation):
    """The closed spline with clamped tangents: node 0 (= node n) is clamped by both of its segments, the loop's
    first and last (clamping only scales down, so its scale is the smaller of the two)."""
    nodes = np.moveaxis(spline._nodes, 0, -2)
    steps = spline.node_steps()
    new = clamp(manifold, nodes, spline.times, spline._velocities, steps=steps)
    first = norm(new[..., 0, :]) <= norm(new[..., -1, :])
    new[..., 0, :] = new[..., -1, :] = np.where(first[..., None], new[..., 0, :], new[..., -1, :])
    return from_velocities(manifold, spline.times, nodes, new, evaluation, norm(steps), steps)


def holds(manifold, points, tolerance, distances=None):
    """(..., n-1) bool: segments between consecutive points closer than ``tolerance`` (a held pose), or None when
    there are none (or tolerance <= 0)."""
    if not tolerance or tolerance <= 0.0:
        return None
    if distances is None:
        distances = manifold.dist(points[..., :-1, :], points[..., 1:, :])
    held = distances <= tolerance
    return held if held.any() else None


def _equalize(points, held):
    """Each run of held segments' points set to the run's first point (so the hold is exactly constant)."""
    n = points.shape[-2]
    index = np.broadcast_to(np.arange(n), held.shape[:-1] + (n,))
    start = np.where(np.concatenate((np.zeros(held.shape[:-1] + (1,), bool), held), axis=-1), 0, index)
    first = np.maximum.accumulate(start, axis=-1)
    return np.take_along_axis(points, first[..., None], axis=-2)


def _fixed_velocities(manifold, points, held, velocities):
    """(fixed (..., n) bool, values (..., n, T)): the prescribed velocities, and zero at both ends of each held
    segment (a hold wins over a prescribed velocity); (None, None) when nothing is fixed."""
    lead, n = points.shape[:-2], points.shape[-2]
    fixed = values = None
    if velocities is not None:
        given, given_values = velocities
        fixed = np.broadcast_to(np.asarray(given, dtype=bool), lead + (n,)).copy()
        values = np.broadcast_to(np.asarray(given_values, dtype=float), lead + (n, manifold.tangent_dim)).copy()
    if held is not None:
        at_hold = np.zeros(lead + (n,), dtype=bool)
        at_hold[..., :-1] |= held
        at_hold[..., 1:] |= held
        if fixed is None:
            fixed = np.zeros(lead + (n,), dtype=bool)
            values = np.zeros(lead + (n, manifold.tangent_dim))
        fixed |= at_hold
        values[at_hold] = 0.0
    if fixed is not None and not fixed.any():
        return None, None
    return fixed, values


def _pinned(weights, n, fixed):
    """The smoothing weights with the points of fixed velocities pinned (their velocity is prescribed, so their
    position must be the data's)."""
    if fixed is None:
        return weights
    pinned = np.any(fixed.reshape(-1, n), axis=0)  # the weights are shared by the tracks
    out = np.ones(n) if weights is None else np.array(weights, dtype=float)
    out[pinned] = np.inf
    return out


def _natural_velocities(manifold, points, times, fixed, values):
    """Velocities (..., n, T) of the natural spline through points (..., n, d), with the fixed ones prescribed, and
    the logs between consecutive points. Tracks sharing the same fixed knots are solved together."""
    spacing = np.diff(times)
    frames, logs, delta = development.develop_points(manifold, points)
    lead = points.shape[:-2]
    if fixed is None:
        slopes = development.from_columns(hermite.natural_slopes(development.to_columns(delta), spacing), lead)
        return development.undevelop(frames, slopes), logs
    n, T = points.shape[-2], manifold.tangent_dim
    flat_fixed = fixed.reshape(-1, n)
    flat_delta = delta.reshape(-1, n - 1, T)
    flat_values = development.develop(None if frames is None else frames.reshape(-1, n, T, T),
                                      values.reshape(-1, n, T))
    slopes = np.empty(flat_values.shape)
    masks, group = np.unique(flat_fixed, axis=0, return_inverse=True)
    for g, mask in enumerate(masks):
        tracks = np.flatnonzero(group.reshape(-1) == g)
        columns = hermite.natural_slopes(development.to_columns(flat_delta[tracks]), spacing, fixed=mask,
                                         values=development.to_columns(flat_values[tracks]))
        slopes[tracks] = development.from_columns(columns, (len(tracks),))
    return development.undevelop(frames, slopes.reshape(lead + (n, T))), logs


# ------------------------------------------------------------------------------------------------ clamping


def curvature_radius(manifold):
    """r of a space of constant curvature 1/r² (inf on R^d); ValueError for a manifold the rule does not know."""
    if isinstance(manifold, Euclidean) or manifold.is_flat:
        return np.inf
    if isinstance(manifold, SO3):
        return 2.0  # the rotation-angle metric: curvature 1/4
    if isinstance(manifold, Sphere):
        return 1.0
    raise ValueError(f"clamped tangents: unknown curvature of {manifold!r}")


def lens_reach(distance, cosine, radius):
    """How far a handle may reach from a key toward a neighbour ``distance`` away, at an angle of cosine ``cosine``
    to it, staying in their lens (no farther than ``distance`` from either): see the module docstring."""
    distance = np.asarray(distance, dtype=float)
    if np.isinf(radius):
        reach = 2.0 * cosine * distance
    else:
        reach = 2.0 * radius * np.arctan2(cosine * np.sin(distance / radius), np.cos(distance / radius))
    return np.clip(reach, 0.0, distance)


def clamp(manifold, nodes, times, velocities, *, frozen=None, steps=None, at=None):
    """Velocities (..., n, T) at nodes (..., n, d) scaled down so that no segment overshoots its keys (the lens rule
    of the module docstring); ``frozen`` (..., n) bool: velocities left as they are (prescribed ones); ``steps``:
    log_{p_i} p_{i+1} (..., n-1, T) if known. ``at`` (m,) node indices: only the velocities there (..., m, T)
    (the rule is local: each node sees its two neighbours)."""
    times = np.asarray(times, dtype=float)
    n = nodes.shape[-2]
    radius = curvature_radius(manifold)
    flat = isinstance(manifold, (SO3, Euclidean))  # log_{p_{i+1}} p_i = -log_{p_i} p_{i+1} (body vectors, R^d)
    if at is None:
        v = velocities
        speed = norm(v)
        if steps is None:
            steps = manifold.log(nodes[..., :-1, :], nodes[..., 1:, :])
        back = -steps if flat else manifold.log(nodes[..., 1:, :], nodes[..., :-1, :])
        h = np.diff(times)
        limit = np.full(speed.shape, np.inf)
        limit[..., :-1] = _reach(v[..., :-1, :], speed[..., :-1], steps, h, radius, 1.0)
        limit[..., 1:] = np.minimum(limit[..., 1:], _reach(v[..., 1:, :], speed[..., 1:], back, h, radius, -1.0))
    else:
        at = np.asarray(at, dtype=int)
        v = velocities[..., at, :]
        speed = norm(v)
        limit = np.full(speed.shape, np.inf)
        for sign, where in ((1.0, at < n - 1), (-1.0, at > 0)):
            if not where.any():
                continue
            first = at[where] if sign > 0 else at[where] - 1  # the segment (first, first + 1)
            step = steps[..., first, :] if steps is not None else \
                manifold.log(nodes[..., first, :], nodes[..., first + 1, :])
            if sign < 0:
                step = -step if flat else manifold.log(nodes[..., first + 1, :], nodes[..., first, :])
            h = times[first + 1] - times[first]
            limit[..., where] = np.minimum(limit[..., where],
                                           _reach(v[..., where, :], speed[..., where], step, h, radius, sign))
    scale = np.where(speed > limit, limit / np.where(speed > 0.0, speed, 1.0), 1.0)
    if frozen is not None:
        frozen = np.asarray(frozen)
        scale = np.where(frozen if at is None else frozen[..., at], 1.0, scale)
    return v * scale[..., None]


def _reach(velocity, speed, step, h, radius, sign):
    """The largest speed for which the handle sign·h·v/3 stays in the lens of its key and the neighbour
    exp(step)."""
    distance = norm(step)
    cosine = sign * np.einsum("...i,...i->...", velocity, step) / (
        np.maximum(speed, 1e-300) * np.where(distance > 0.0, distance, 1.0))
    return 3.0 * lens_reach(distance, cosine, radius) / h
