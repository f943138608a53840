"""fit(): the C¹ cubic smoothing spline on a manifold (the construction of `spline`, with the Euclidean smoothing
spline in place of the natural one).

What is minimized (on R^d exactly the smoothing-spline objective, there solved in one pass):

    Φ(p, v) = Σ_i w_i d²(p_i, d_i) + lam · Σ_i E_i,

over the nodes p_i and node velocities v_i, where E_i is ∫‖γ''‖² of the Euclidean cubic Bézier segment whose control
polygon is segment i's seen in the tangent space of its left node (`_polygon_energy`; symmetric in the two nodes,
zero on geodesics, exact on R^d). The weights w_i (default 1) make some data count more than others; w_i = inf pins
node i to its data point (p_i = d_i exactly, the limit w_i → ∞), the others being smoothed as usual.

Passes: each one develops the current nodes (at first the data) into one tangent space (`development`), lifts the
data at their own nodes, and solves the Euclidean smoothing problem there (Gauss-Newton with the frames frozen). The
first pass is exact on R^d, on great circles and for rotations about a fixed axis. Later passes develop along the
fitted curve instead of the noisy data, which removes the drift a long development of noisy data accumulates.
The converged fit is the fixed point of the passes (the nodes a further pass no longer moves), not a minimizer of
Φ: with the frames frozen, Φ can rise slightly along the passes. On SO(3) without weights (`so3_tracks`) each
track's passes run until a node-change rule puts it within 5e-7 rad of that fixed point; here (other manifolds,
weights) a pass is kept only if it lowers Φ, which approximates it. The frozen frames make the fixed point a
near-minimizer, not the minimizer, when the smoothing window spans strongly curved motion (docs/math.md, section
5, says what converged means and how it is tested); method="optimal" (`optimal`) is the exact minimizer, with the
true ∫‖D²γ/dt²‖² of the evaluated curve in place of the polygon energy.
"""

import numpy as np

from . import hermite, optimal, so3_tracks
from .development import develop, develop_points, from_columns, to_columns, undevelop
from .manifold import norm
from .periodic import closed, fit_loop
from .spline import from_tracks, from_velocities, interpolate
from .tracks import check_data, map_tracks, pair_names

#: Gauss-Newton passes at most, and the relative decrease of Φ below which no further pass is tried (later passes
#: gain far less than the previous one: measured on noisy SO(3) data, 1e-6..3e-4 for the second pass, < 1e-9 after).
MAX_PASSES = 8
RELATIVE_TOL = 1e-4


def fit(manifold, points, times=None, *, lam, periodic=False, evaluation="casteljau", weights=None, method="natural"):
    """The C¹ cubic smoothing spline near `points`: minimizes lam·∫‖γ''‖² dt + Σ w_i d²(γ(t_i), points_i) (on R^d it
    equals scipy.interpolate.make_smoothing_spline(times, points, w=weights, lam=lam)); lam = 0 interpolates.
    points (n, d), or (..., n, d) for several tracks sharing the times (each fitted on its own, in one vectorized
    pass); times (n,) strictly increasing (default 0..n-1); periodic=True: a closed loop, as in `interpolate`
    (times then has n+1 entries). The converged fit is the fixed point of the Gauss-Newton passes (module
    docstring); SO(3) without weights goes to `so3_tracks`, whose passes run to it.

    weights (n,), shared by the tracks: w_i >= 0 (default all 1), at least two of them positive; w_i = inf
    interpolates point i exactly (the limit w_i → ∞), so pinned points stay put while the others are smoothed.

    How weights enter (for whoever restructures the solver): every pass solves the Euclidean problem
    min Σ w_i ‖e_i‖² + lam Σ_i E_i(e, m) over the developed node offsets e_i and slopes m_i (`hermite`), in Reinsch
    form with W⁻¹ = diag(1/w) (0 for a pin; points of weight 0 left out of the solve), or with three pins or more as
    the normal matrix W + lam ΣK_i on (e_i, m_i), a pinned offset's row reading e_i = 0 and its column dropped. The data term of Φ is Σ w_i d²(p_i, d_i) with pinned terms 0.

    method="optimal": on S² and SO(3), the nodes and velocities that minimize Φ = Σ w_i d²(p_i, d_i) +
    lam·∫‖D²γ/dt²‖² dt of this curve exactly (`optimal`, started from the fit above; evaluation "casteljau" only);
    on R^d the same spline."""
    optimal.check_method(method)
    if method == "optimal":
        optimal.check_evaluation(manifold, evaluation)
        if manifold.is_flat:  # the natural (smoothing) spline is the minimizer there
            method = "natural"
    lam = float(lam)
    if not np.isfinite(lam) or lam < 0.0:
        raise ValueError(f"fit: lam must be finite and >= 0, got {lam!r}")
    if lam == 0.0:
        return interpolate(manifold, points, times, periodic=periodic, evaluation=evaluation, method=method)
    if periodic and method == "natural":
        weights = None if weights is None else _check_weights(weights, np.shape(points)[-2])
        times, nodes, velocities, distances, steps = fit_loop(manifold, points, times, lam, weights)
        return from_velocities(manifold, times, nodes, velocities, evaluation, distances, steps)
    if periodic:
        if weights is None:
            return closed(lambda p, t: fit(manifold, p, t, lam=lam, evaluation=evaluation, method=method), manifold,
                          points, times, lam)
        return closed(lambda p, t, w: fit(manifold, p, t, lam=lam, evaluation=evaluation, weights=w, method=method),
                      manifold, points, times, lam, weights=_check_weights(weights, np.shape(points)[-2]))
    if method == "optimal" and not manifold.is_flat:
        start = fit(manifold, points, times, lam=lam, weights=weights)
        data, _, _ = check_data(manifold, points, times)
        weights = None if weights is None else _check_weights(weights, len(start.times))
        nodes, velocities, _ = optimal.optimize(manifold, start.times, *optimal.start_of(start), data, lam, weights)
        return from_velocities(manifold, start.times, nodes, velocities, evaluation)
    if weights is None and so3_tracks.applies(manifold):
        return from_tracks(manifold, evaluation, *so3_tracks.fit(manifold, points, times, lam))
    points, times, _ = check_data(manifold, points, times)
    weights = None if weights is None else _check_weights(weights, len(times))
    spacing = np.diff(times)
    # (Errors are raised here, on all tracks at once, so that they name the right track.)
    extra = () if weights is None else (weights,)
    nodes, velocities, step = map_tracks(lambda block: _fit_tracks(manifold, spacing, block, lam, *extra), points)
    distances = manifold.check_unique_geodesics(nodes[..., :-1, :], nodes[..., 1:, :], "fitted nodes",
                                                pair_names(nodes), norm(step))
    return from_velocities(manifold, times, nodes, velocities, evaluation, distances, step)


def _check_weights(weights, n):
    weights = np.asarray(weights, dtype=float)
    if weights.shape != (n,):
        raise ValueError(f"fit: weights must have shape ({n},), one per point, got {weights.shape}")
    if np.isnan(weights).any() or (weights < 0.0).any() or np.isneginf(weights).any():
        raise ValueError("fit: weights must be >= 0 (inf pins a point)")
    if np.count_nonzero(weights) < 2:
        raise ValueError("fit: at least two weights must be positive")
    return weights


def _weighted(weights, squares):
    """Σ_i w_i s_i over the last axis, pinned terms (w_i = inf, whose s_i is 0) counted as 0."""
    if weights is None:
        return np.sum(squares, axis=-1)
    return np.sum(np.where(np.isinf(weights), 0.0, weights) * squares, axis=-1)


def _fit_tracks(manifold, spacing, points, lam, weights=None):
    """Nodes, velocities and the logs between consecutive nodes of the fits of tracks (m, n, d)."""
    nodes, velocities, data, energy, lifted = _pass(manifold, spacing, points, points, lam, weights)
    if manifold.is_flat:
        return nodes, velocities, np.diff(nodes, axis=-2)
    # On the first pass the data term is known exactly: each node is its data point moved by its lifted offset
    # (unless an offset wrapped past the injectivity radius).
    wrapped = np.einsum("...i,...i->...", lifted, lifted) >= manifold.injectivity_radius**2
    step, value = _objective(manifold, spacing, points, nodes, velocities, lam, data=None if wrapped.any() else data,
                             weights=weights)
    return _refine(manifold, spacing, points, nodes, velocities, step, value, data + energy, lam, weights)


def _refine(manifold, spacing, points, nodes, velocities, step, value, predicted, lam, weights=None):
    """Further passes, track by track, for the tracks (m, n, d) whose first pass the linear model did not predict.
    Returns the nodes, velocities and the logs between consecutive nodes."""
    # Where the pass's linear model already predicts Φ to RELATIVE_TOL (dense keys, smoothing windows spanning
    # little curvature: light smoothing of motion capture), no further pass is tried: on noisy SO(3) data the
    # second pass gained less than this model error (1e-8 for 5e-5, 3e-6 for 2e-4, 3e-4 for 9e-4).
    active = np.flatnonzero(np.abs(value - predicted) > RELATIVE_TOL * value)
    nodes, velocities, step = nodes.copy(), velocities.copy(), step.copy()
    for _ in range(MAX_PASSES - 1):
        # A track whose nodes came to a cut locus is not refined further (fit then reports it).
        active = active[_joined(manifold, nodes[active])]
        if not len(active):
            break
        trial_nodes, trial_velocities, *_ = _pass(manifold, spacing, points[active], nodes[active], lam, weights)
        trial_step, trial_value = _objective(manifold, spacing, points[active], trial_nodes, trial_velocities, lam,
                                             weights=weights)
        better = trial_value < value[active]
        kept = active[better]
        converged = value[kept] - trial_value[better] <= RELATIVE_TOL * value[kept]
        nodes[kept], velocities[kept] = trial_nodes[better], trial_velocities[better]
        step[kept], value[kept] = trial_step[better], trial_value[better]
        active = kept[~converged]
    return nodes, velocities, step


def _joined(manifold, nodes):
    """Per track (m,): whether all its consecutive nodes are joined by unique geodesics."""
    if not np.isfinite(manifold.injectivity_radius):
        return np.ones(len(nodes), dtype=bool)
    return ~np.any(manifold.near_cut_locus(manifold.dist(nodes[..., :-1, :], nodes[..., 1:, :])), axis=-1)


def _pass(manifold, spacing, points, nodes, lam, weights=None):
    """One Gauss-Newton pass: Euclidean smoothing of the data as seen from the developed nodes. Returns the moved
    nodes, their velocities and, per track, the data term and lam times the energy that the pass's linear
    (developed) model predicts for them, and the lifted offsets."""
    frames, _logs, delta = develop_points(manifold, nodes)
    first = nodes is points
    # On the first pass the nodes are the data: their own lifts are zero.
    targets = 0.0 if first else develop(frames, manifold.log(nodes, points))
    # With e = targets + e', the data term is ‖e'‖² and the steps become δ + Δtargets: the plain smoothing problem.
    steps = delta if first else delta + np.diff(targets, axis=-2)
    offsets, slopes = (from_columns(x, nodes.shape[:-2]) for x in
                       hermite.smoothing_offsets_and_slopes(to_columns(steps), spacing, lam, weights))
    if weights is None:
        data = np.einsum("...ni,...ni->...", offsets, offsets)
    else:
        data = _weighted(weights, np.einsum("...ni,...ni->...n", offsets, offsets))
    energy = lam * np.sum(
        _polygon_energy(steps + np.diff(offsets, axis=-2), slopes[..., :-1, :], slopes[..., 1:, :], spacing), axis=-1
    )
    lifted = undevelop(frames, targets + offsets)
    moved = manifold.canonical(manifold.exp(nodes, lifted))
    return moved, manifold.transport_along(nodes, lifted, undevelop(frames, slopes)), data, energy, lifted


def _objective(manifold, spacing, points, nodes, velocities, lam, data=None, weights=None):
    """The logs between consecutive nodes and Φ(p, v) per track: the (weighted) data term (computed unless given)
    plus lam times the control-polygon energies, each segment seen from its left node."""
    step = manifold.log(nodes[..., :-1, :], nodes[..., 1:, :])
    right = manifold.transport_back(nodes[..., :-1, :], nodes[..., 1:, :], step, velocities[..., 1:, :])
    energy = np.sum(_polygon_energy(step, velocities[..., :-1, :], right, spacing), axis=-1)
    if data is None:
        data = _weighted(weights, manifold.dist(nodes, points) ** 2)
    return step, data + lam * energy


def _polygon_energy(step, v_left, v_right, spacing):
    """∫‖γ''‖² of each Euclidean cubic with control points (0, h v₀/3, step − h v₁/3, step): for a cubic Bézier
    segment of duration h with second differences u, w of its control polygon, 12 (‖u‖² + u·w + ‖w‖²) / h³ (γ'' is
    linear in time, from 6u/h² to 6w/h²)."""
    h = spacing[:, None]
    a, b = h * v_left / 3.0, h * v_right / 3.0
    u = step - b - 2.0 * a  # the control polygon's second differences
    w = a - step + 2.0 * b
    dots = np.einsum("...i,...i->...", u, u)
    dots += np.einsum("...i,...i->...", u, w)
    dots += np.einsum("...i,...i->...", w, w)
    return 12.0 / spacing**3 * dots
