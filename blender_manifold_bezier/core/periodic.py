"""Closed (periodic) splines: a loop of points whose spline returns to its start with the same velocity.

The loop p_0 … p_{n-1} is developed once around (`development`): p_0 … p_{n-1} and then p_0 again, so that the
frames Q_0 … Q_n carry every step, the closing one included, into the tangent space of p_0. Going around a loop of
a curved space, parallel transport does not come back to the identity: Q_n is the *holonomy* H (on S², the
rotation by the enclosed area; on R^d, the identity). The Euclidean problem in the developed space is then the
closed one whose node n, being node 0 seen once more around the loop, has its unknowns turned by H (`cyclic`): one
O(n) solve, whatever lam. Each node's slope (and offset, when smoothing) is carried back by Q_j^T, and node n gets
node 0's, so the spline is C¹ at the seam exactly (the same velocity, to the bit).

Interpolation takes one solve. Smoothing runs the passes of `smoothing.fit` (develop the current nodes, lift the
data at their own nodes, solve, move the nodes by exp) with the closed solve, until the nodes are at the passes'
fixed point (`TOL`); on R^d the first pass is exact.

`closed` serves the constructions that are not one plain solve (held keys of `clamped`, method "optimal"): it
unrolls the loop, repeating its points with times shifted by the period far enough on both sides that the ends of
the open spline no longer matter (the natural spline's weights decay by at least 0.27 per knot, the smoothing
spline's like exp(-k / (√2 ℓ)) with ℓ = (lam / h³)^¼ knots of mean spacing h), and keeps one period. Its padding
grows with lam, so it refuses beyond `MAX_PAD` knots a side.
"""

import math

import numpy as np

from . import cyclic
from .development import develop, develop_points, undevelop
from .manifold import ManifoldError, norm
from .tracks import check_data, map_tracks, pair_names

#: knots of padding of `closed` for interpolation (0.27^30 < 1e-17), plus this many smoothing lengths ℓ when
#: smoothing; and the padding (knots a side) beyond which it refuses.
PAD_KNOTS = 30
PAD_LENGTHS = 50
MAX_PAD = 100_000
#: smoothing passes at most, and the distance (radians, largest over a track) to the fixed point, predicted from
#: the last two node changes, at which a track stops.
MAX_PASSES = 30
TOL = 1e-12


def interpolate_loop(manifold, points, times):
    """The closed interpolating spline of the loop `points` (..., n, d), n >= 3, without repeating its first
    point, at `times` (n+1,) (default 0..n; times[n] closes the loop): (times, nodes (..., n+1, d), velocities
    (..., n+1, T), node distances, node steps) for `spline.from_velocities`. On R^d it is scipy's
    CubicSpline(bc_type="periodic")."""
    nodes, times, distances = _closed_loop(manifold, points, times)
    spacing = np.diff(times)

    def velocities_and_logs(block):
        frames, logs, delta = develop_points(manifold, block)
        slopes = cyclic.natural_slopes(delta, spacing, _holonomy(frames))
        return _closed(undevelop(_loop_frames(frames), slopes)), logs

    velocities, logs = map_tracks(velocities_and_logs, nodes)
    return times, nodes, velocities, distances, logs


def fit_loop(manifold, points, times, lam, weights=None):
    """The closed smoothing spline near the loop `points` (as in `interpolate_loop`): minimizes
    lam ∫‖γ''‖² dt + Σ w_i d²(γ(t_i), points_i) over the loop; lam > 0; weights (n,) checked by the caller (inf
    pins a point). Returns (times, nodes, velocities, node distances, node steps) as `interpolate_loop` does."""
    data, times, _ = _closed_loop(manifold, points, times)
    spacing = np.diff(times)
    nodes, velocities = map_tracks(lambda block: _fit_tracks(manifold, spacing, block[..., :-1, :], lam, weights),
                                   data)
    nodes = manifold.canonical(_closed(nodes))
    steps = manifold.log(nodes[..., :-1, :], nodes[..., 1:, :])
    distances = manifold.check_unique_geodesics(nodes[..., :-1, :], nodes[..., 1:, :], "fitted nodes",
                                                pair_names(nodes), norm(steps))
    return times, nodes, _closed(velocities), distances, steps


def _closed_loop(manifold, points, times):
    """The checked loop with its first point repeated at the end (..., n+1, d), in the manifold's continuous
    representation, the times (n+1,) and the distances between consecutive points (None on R^d)."""
    loop, times = _loop_and_times(manifold, points, times)
    return check_data(manifold, _closed(loop), times)


def _loop_and_times(manifold, points, times):
    """The loop (..., n, d), n >= 3, on the manifold, its closing pair joined by a unique geodesic, and its times
    (n+1,) (default 0..n), finite and strictly increasing."""
    loop = manifold.check_points(points, "points")
    if loop.ndim < 2 or loop.shape[-2] < 3:
        raise ManifoldError(f"points: a closed spline needs a loop of at least 3 points, got shape {loop.shape}")
    n = loop.shape[-2]
    times = np.arange(n + 1, dtype=float) if times is None else np.asarray(times, dtype=float)
    if times.shape != (n + 1,):
        raise ValueError(f"times: a closed spline of {n} points needs {n + 1} times (the last one closes the loop), "
                         f"got shape {times.shape}")
    if not np.isfinite(times).all() or (np.diff(times) <= 0.0).any():
        raise ValueError("times: must be finite and strictly increasing")
    manifold.check_unique_geodesics(loop[..., -1:, :], loop[..., :1, :], "points",
                                    lambda _: f"{n - 1} and 0 (closing the loop)")
    return loop, times


def _closed(x):
    """(..., n, ·) -> (..., n+1, ·): node 0's value repeated as node n's."""
    return np.concatenate((x, x[..., :1, :]), axis=-2)


def _holonomy(frames):
    """H = Q_n (..., T, T) from the frames Q_0 … Q_n of a loop developed once around (None on a flat space)."""
    return None if frames is None else frames[..., -1, :, :]


def _loop_frames(frames):
    """The frames Q_0 … Q_{n-1} of the loop's own nodes."""
    return None if frames is None else frames[..., :-1, :, :]


def _fit_tracks(manifold, spacing, data, lam, weights):
    """Nodes and velocities (m, n, ·) of the closed fits of the loops `data` (m, n, d): passes to the fixed point,
    each track stopping on its own."""
    nodes, velocities = _pass(manifold, spacing, data, data, lam, weights)
    if manifold.is_flat:
        return nodes, velocities
    change = np.max(manifold.dist(nodes, data), axis=-1)
    previous = np.zeros_like(change)  # no contraction ratio known yet: the first one is taken as 1/2
    active = np.arange(len(data))
    for _ in range(MAX_PASSES - 1):
        # The distance to the fixed point predicted from the last two changes (geometric, ratio at most 1/2).
        ratio = np.minimum(change[active] / np.maximum(previous[active], np.finfo(float).tiny), 0.5)
        active = active[(change[active] * ratio / (1.0 - ratio) > TOL) & _joined(manifold, nodes[active])]
        if not len(active):
            break
        moved, moved_velocities = _pass(manifold, spacing, data[active], nodes[active], lam, weights)
        previous[active] = change[active]
        change[active] = np.max(manifold.dist(moved, nodes[active]), axis=-1)
        nodes[active], velocities[active] = moved, moved_velocities
    return nodes, velocities


def _joined(manifold, nodes):
    """Per loop (m,): whether all its consecutive nodes, the closing pair included, have unique geodesics (a loop
    whose nodes came to a cut locus is not refined further; `fit` then reports it)."""
    closed = _closed(nodes)
    return ~np.any(manifold.near_cut_locus(manifold.dist(closed[..., :-1, :], closed[..., 1:, :])), axis=-1)


def _pass(manifold, spacing, data, nodes, lam, weights):
    """One Gauss-Newton pass on the loops (m, n, d): the closed Euclidean smoothing of the data as seen from the
    developed nodes. Returns the moved nodes and their velocities."""
    frames, _logs, delta = develop_points(manifold, _closed(nodes))
    holonomy, frames = _holonomy(frames), _loop_frames(frames)
    if nodes is data:  # the first pass: the nodes are the data, their own lifts are zero
        targets, steps = 0.0, delta
    else:
        # With e = targets + e', the data term is ‖e'‖² and the steps become δ + Δtargets, node n's target being
        # node 0's turned by the holonomy: the plain closed smoothing problem.
        targets = develop(frames, manifold.log(nodes, data))
        closing = targets[..., :1, :] if holonomy is None else np.einsum("...ij,...j->...i", holonomy,
                                                                         targets[..., 0, :])[..., None, :]
        steps = delta + np.diff(np.concatenate((targets, closing), axis=-2), axis=-2)
    offsets, slopes = cyclic.smoothing_offsets_and_slopes(steps, spacing, lam, weights, holonomy)
    lifted = undevelop(frames, targets + offsets)
    moved = manifold.exp(nodes, lifted)
    return moved, manifold.transport_along(nodes, lifted, undevelop(frames, slopes))


def closed(construct, manifold, points, times, lam=0.0, weights=None):
    """construct(points, times) -> open BezierSpline, applied to the unrolled loop; returns one period of it.

    points (n, d) (or (..., n, d): several loops sharing the times), n >= 3, the loop without repeating its first
    point; times (n+1,) strictly increasing, times[n] being when the loop is back at points[0] (default 0..n).
    weights (n,), one per point of the loop, if given: unrolled like the points and passed on as
    construct(points, times, weights)."""
    loop, times = _loop_and_times(manifold, points, times)
    n = loop.shape[-2]
    spacing = (times[-1] - times[0]) / n
    pad = PAD_KNOTS + math.ceil(PAD_LENGTHS * (lam / spacing**3) ** 0.25)
    if pad > MAX_PAD:
        raise ValueError(f"closed loop: lam = {lam:g} is too strong for this construction, which would repeat the "
                         f"loop over {pad} knots on each side; the plain interpolate / fit (method 'natural', no "
                         "holds) of a closed loop have no such limit")
    knots = np.arange(-pad, n + pad + 1)
    laps, index = np.divmod(knots, n)
    unrolled = (loop[..., index, :], times[index] + laps * (times[-1] - times[0]))
    if weights is not None:
        unrolled += (np.asarray(weights)[index],)
    spline = construct(*unrolled)
    return type(spline)(manifold, times, spline.control_points[..., pad : pad + n, :, :], evaluation=spline.evaluation)
