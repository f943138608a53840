"""fit(): the C¹ cubic smoothing spline on a manifold (MATH.md §3.4, with the construction of `spline`).

What is minimized (on R^d exactly the smoothing-spline objective, there solved in one pass):

    Φ(p, v) = Σ_i d²(p_i, d_i) + lam · Σ_i E_i,

over the nodes p_i and node velocities v_i, where E_i is ∫‖γ''‖² of segment i's control polygon seen in the tangent
space of its left node (Bézier form, MATH.md §3.1; symmetric in the two nodes, zero on geodesics, exact on R^d).

Passes: each one develops the current nodes (at first the data) into one tangent space, lifts the data at their own
nodes, and solves the Euclidean smoothing problem there (Gauss-Newton with the frames frozen). The first pass is
exact on R^d, on great circles and for rotations about a fixed axis. Later passes develop along the fitted curve
instead of the noisy data, which removes the drift a long development of noisy data accumulates; a pass is kept
only if it lowers Φ. The frozen frames make the fixed point a near-minimizer, not the minimizer, when the smoothing
window spans strongly curved motion (see the README: measured there against a geodesic).
"""

import numpy as np

from . import hermite
from .periodic import closed
from .spline import _check_data, _develop, _develop_vectors, _from_velocities, _undevelop, interpolate

#: Gauss-Newton passes at most, and the relative decrease of Φ below which no further pass is tried (later passes
#: gain far less than the previous one: measured on noisy SO(3) data, 1e-6..3e-4 for the second pass, < 1e-9 after).
MAX_PASSES = 8
RELATIVE_TOL = 1e-4


def fit(manifold, points, times=None, *, lam, periodic=False, evaluation="casteljau"):
    """The C¹ cubic smoothing spline near `points`: minimizes lam·∫‖γ''‖² dt + Σ d²(γ(t_i), points_i) (on R^d it
    equals scipy.interpolate.make_smoothing_spline(times, points, lam=lam)); lam = 0 interpolates.
    points (n, d), times (n,) strictly increasing (default 0..n-1); periodic=True: a closed loop, as in
    `interpolate` (times then has n+1 entries)."""
    lam = float(lam)
    if not np.isfinite(lam) or lam < 0.0:
        raise ValueError(f"fit: lam must be finite and >= 0, got {lam!r}")
    if lam == 0.0:
        return interpolate(manifold, points, times, periodic=periodic, evaluation=evaluation)
    if periodic:
        return closed(lambda p, t: fit(manifold, p, t, lam=lam, evaluation=evaluation), manifold, points, times, lam)
    points, times = _check_data(manifold, points, times)
    spacing = np.diff(times)
    nodes, velocities, predicted = _pass(manifold, spacing, points, points, lam)
    if not manifold.is_flat:
        value = _objective(manifold, spacing, points, nodes, velocities, lam)
        # Where the pass's linear model already predicts Φ to RELATIVE_TOL (dense keys, smoothing windows spanning
        # little curvature: light smoothing of motion capture), no further pass is tried: on noisy SO(3) data the
        # second pass gained less than this model error (1e-8 for 5e-5, 3e-6 for 2e-4, 3e-4 for 9e-4).
        passes = 0 if abs(value - predicted) <= RELATIVE_TOL * value else MAX_PASSES - 1
        for _ in range(passes):
            manifold.check_unique_geodesics(nodes[:-1], nodes[1:], "fitted nodes")
            trial_nodes, trial_velocities, _ = _pass(manifold, spacing, points, nodes, lam)
            trial_value = _objective(manifold, spacing, points, trial_nodes, trial_velocities, lam)
            if not trial_value < value:
                break
            converged = value - trial_value <= RELATIVE_TOL * value
            nodes, velocities, value = trial_nodes, trial_velocities, trial_value
            if converged:
                break
    manifold.check_unique_geodesics(nodes[:-1], nodes[1:], "fitted nodes")
    return _from_velocities(manifold, times, nodes, velocities, evaluation)


def _pass(manifold, spacing, points, nodes, lam):
    """One Gauss-Newton pass: Euclidean smoothing of the data as seen from the developed nodes. Returns the moved
    nodes, their velocities and the value of Φ that the pass's linear (developed) model predicts for them."""
    frames, delta = _develop(manifold, nodes)
    targets = _develop_vectors(frames, manifold.log(nodes, points))
    # With e = targets + e', the data term is ‖e'‖² and the steps become δ + Δtargets: the plain smoothing problem.
    steps = delta + np.diff(targets, axis=0)
    offsets, slopes = hermite.smoothing_offsets_and_slopes(steps, spacing, lam)
    predicted = np.sum(offsets * offsets) + lam * np.sum(
        _polygon_energy(steps + np.diff(offsets, axis=0), slopes[:-1], slopes[1:], spacing)
    )
    moved = manifold.canonical(manifold.exp(nodes, _undevelop(frames, targets + offsets)))
    return moved, manifold.transport(nodes, moved, _undevelop(frames, slopes)), predicted


def _objective(manifold, spacing, points, nodes, velocities, lam):
    """Φ(p, v): the data term plus lam times the control-polygon energies, each segment seen from its left node."""
    step = manifold.log(nodes[:-1], nodes[1:])
    right = manifold.transport(nodes[1:], nodes[:-1], velocities[1:])
    energy = np.sum(_polygon_energy(step, velocities[:-1], right, spacing))
    return np.sum(manifold.dist(nodes, points) ** 2) + lam * energy


def _polygon_energy(step, v_left, v_right, spacing):
    """∫‖γ''‖² of each Euclidean cubic with control points (0, h v₀/3, step − h v₁/3, step) (MATH.md §3.1)."""
    h = spacing[:, None]
    a, b = h * v_left / 3.0, h * v_right / 3.0
    u = step - b - 2.0 * a  # the control polygon's second differences
    w = a - step + 2.0 * b
    return 12.0 / spacing**3 * np.sum(u * u + u * w + w * w, axis=-1)
