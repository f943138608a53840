"""C¹ composite cubic Bézier splines on a manifold in real time, and interpolation (MATH.md §2, §3); smoothing
(`smoothing.fit`) builds on the same development.

How the control points are found (our construction; MATH.md §3.3 lifts far data into each tangent space instead):
the data are *developed* along the broken geodesic through them — the consecutive logs δ_i = log_{d_i} d_{i+1} are
carried by parallel transport into the one tangent space T_{d_0} — and the Euclidean natural (or smoothing) spline
of those differences gives each node its velocity (and, when smoothing, its offset), which is carried back to
T_{d_i}. Then b_i^± = exp_{p_i}(±Δ v_i / 3) (the "velocity form" of MATH.md §2) makes the spline exactly C¹ in real
time on any manifold and for any knots. Only neighbours are ever lifted, so nothing wraps around however far the
data travel; on R^d this is exactly the natural (smoothing) spline, and on a great circle or a one-parameter
rotation it is exactly the 1-D spline in the angle. Cost O(n).
"""

import numpy as np

from . import hermite
from .bezier import EVALUATIONS, bernstein, casteljau, casteljau_jvp, weighted_mean
from .manifold import CUT_LOCUS_MARGIN, ManifoldError
from .periodic import closed

#: samples evaluated per vectorized block: small enough to stay in cache, large enough to amortize numpy calls.
BLOCK = 2048


class BezierSpline:
    """A C¹ piecewise-cubic Bézier spline on a manifold, parametrized by real time.

    times: (n,) knots; control_points: (n-1, 4, d), segment i is (p_i, b_i+, b_{i+1}-, p_{i+1}).
    Call it with times in [times[0], times[-1]]: scalar -> (d,), array (k,) -> (k, d).
    evaluation: "casteljau" (geodesic De Casteljau), "karcher" (Bernstein-weighted Karcher mean; same endpoints
    and endpoint velocities, hence also C¹) or "blended" (the blend of the two tangent-space cubics at the
    segment's ends with weight 3s² - 2s³, JMIV 2019; exactly C¹)."""

    def __init__(self, manifold, times, control_points, *, evaluation="casteljau"):
        if evaluation not in EVALUATIONS:
            raise ValueError(f"evaluation must be one of {EVALUATIONS}, got {evaluation!r}")
        self.manifold = manifold
        self.times = np.asarray(times, dtype=float)
        self.control_points = np.asarray(control_points, dtype=float)
        self.evaluation = evaluation
        self._spacing = np.diff(self.times)
        self._nodes = np.concatenate((self.control_points[:, 0], self.control_points[-1:, 3]))
        self._level_one = _Packed(manifold.geodesic_prepare(self.control_points[:, :-1], self.control_points[:, 1:]))
        self._tangent_cubics = None

    def __repr__(self):
        return (
            f"BezierSpline({self.manifold!r}, {len(self.times)} knots on [{self.times[0]:g}, {self.times[-1]:g}], "
            f"evaluation={self.evaluation!r})"
        )

    # --- evaluation ----------------------------------------------------------------------------------------------
    def __call__(self, t):
        return self._evaluate(t, derivative=False)

    def derivative(self, t):
        """Velocity in real time: d/dt spline(t), in ambient coordinates (same shape as spline(t))."""
        return self._evaluate(t, derivative=True)

    def _evaluate(self, t, derivative):
        t = np.asarray(t, dtype=float)
        flat = t.reshape(-1)
        if not np.isfinite(flat).all():
            raise ValueError("spline: evaluation times must be finite")
        if flat.size and (flat.min() < self.times[0] or flat.max() > self.times[-1]):
            raise ValueError(
                f"spline: evaluation times must lie in [{self.times[0]:g}, {self.times[-1]:g}], "
                f"got [{flat.min():g}, {flat.max():g}]"
            )
        out = np.empty((flat.size, self.manifold.point_dim))
        todo = np.arange(flat.size)
        if not derivative:
            # Samples on a knot are the node itself (every evaluation passes through it): no work, and exact.
            knot = np.minimum(np.searchsorted(self.times, flat), len(self.times) - 1)
            at_knot = self.times[knot] == flat
            out[at_knot] = self._nodes[knot[at_knot]]
            todo = todo[~at_knot]
        for start in range(0, todo.size, BLOCK):
            block = todo[start : start + BLOCK]
            out[block] = self._evaluate_block(flat[block], derivative)
        return out.reshape(t.shape + (self.manifold.point_dim,))

    def _locate(self, t):
        segment = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self._spacing) - 1)
        return segment, (t - self.times[segment]) / self._spacing[segment]

    def _evaluate_block(self, t, derivative):
        M = self.manifold
        segment, s = self._locate(t)
        ds = 1.0 / self._spacing[segment]
        if self.evaluation == "blended":
            return self._blended(segment, s, ds, derivative)
        if derivative:
            cps = self.control_points[segment]
            if self.evaluation == "casteljau":
                return casteljau_jvp(M, cps, s, ds)[1]
            x = self._evaluate_block(t, derivative=False)
            return M.mean_velocity(x, cps, bernstein(3, s), bernstein(3, s, order=1) * ds[:, None])
        x = casteljau(M, self._level_one.take(segment), s)  # the hot path: no gather of the control points
        if self.evaluation == "casteljau":
            return x
        return weighted_mean(M, self.control_points[segment], bernstein(3, s), x)

    def _blended(self, segment, s, ds, derivative):
        M = self.manifold
        if self._tangent_cubics is None:
            cps = self.control_points
            # Each segment's control points seen from its left node and from its right node.
            self._tangent_cubics = (M.log(cps[:, :1], cps), M.log(cps[:, 3:], cps))
        left_cubic, right_cubic = (c[segment] for c in self._tangent_cubics)
        weights = bernstein(3, s)
        v_left = np.einsum("nk,nkd->nd", weights, left_cubic)
        v_right = np.einsum("nk,nkd->nd", weights, right_cubic)
        left_node = self.control_points[segment, 0]
        right_node = self.control_points[segment, 3]
        blend = s * s * (3.0 - 2.0 * s)
        if not derivative:
            return M.geodesic(M.exp(left_node, v_left), M.exp(right_node, v_right), blend)
        dweights = bernstein(3, s, order=1) * ds[:, None]
        left, d_left = M.exp_jvp(left_node, v_left, np.einsum("nk,nkd->nd", dweights, left_cubic))
        right, d_right = M.exp_jvp(right_node, v_right, np.einsum("nk,nkd->nd", dweights, right_cubic))
        return M.geodesic_jvp(left, d_left, right, d_right, blend, 6.0 * s * (1.0 - s) * ds)[1]


class _Packed:
    """Per-segment arrays packed side by side, so that one gather fetches all of a sample's segment data."""

    def __init__(self, arrays):
        self._shapes = [a.shape[1:] for a in arrays]
        self._sizes = np.cumsum([int(np.prod(shape)) for shape in self._shapes])[:-1]
        self._data = np.concatenate([a.reshape(len(a), -1) for a in arrays], axis=1)

    def take(self, index):
        rows = np.take(self._data, index, axis=0)
        return tuple(part.reshape((len(index),) + shape)
                     for part, shape in zip(np.split(rows, self._sizes, axis=1), self._shapes))


# --- construction ------------------------------------------------------------------------------------------------
def interpolate(manifold, points, times=None, *, periodic=False, evaluation="casteljau"):
    """The C¹ cubic spline through `points` (n, d) at `times` (n,) (default 0..n-1) minimizing mean square
    acceleration on R^d: the natural cubic spline there, its development-based counterpart on a manifold.

    periodic=True: a closed loop, C¹ at the seam too; `points` is the loop without repeating its first point and
    `times` has n+1 entries, the last one closing the loop (default 0..n); on R^d scipy's periodic cubic spline."""
    if periodic:
        return closed(lambda p, t: interpolate(manifold, p, t, evaluation=evaluation), manifold, points, times)
    points, times = _check_data(manifold, points, times)
    frames, delta = _develop(manifold, points)
    slopes = hermite.natural_slopes(delta, np.diff(times))
    return _from_velocities(manifold, times, points, _undevelop(frames, slopes), evaluation)


def _check_data(manifold, points, times):
    points = np.asarray(points, dtype=float)
    if points.ndim != 2:
        raise ManifoldError(f"points: expected shape (n, {manifold.point_dim}), got {points.shape}")
    n = len(points)
    if n < 2:
        raise ManifoldError(f"points: need at least 2 points, got {n}")
    points = manifold.canonical(manifold.check_points(points, "points"))
    if times is None:
        times = np.arange(n, dtype=float)
    times = np.asarray(times, dtype=float)
    if times.shape != (n,):
        raise ValueError(f"times: expected shape ({n},) to match the points, got {times.shape}")
    if not np.isfinite(times).all():
        raise ValueError(f"times: non-finite value at index {int(np.argmin(np.isfinite(times)))}")
    step = np.diff(times)
    if (step <= 0.0).any():
        i = int(np.argmax(step <= 0.0))
        raise ValueError(f"times: must be strictly increasing, but times[{i + 1}] = {times[i + 1]!r} <= "
                         f"times[{i}] = {times[i]!r}")
    manifold.check_unique_geodesics(points[:-1], points[1:], "points")
    return points, times


def _develop(manifold, points):
    """Frames Q_j: T_{d_j} → T_{d_0} (parallel transport back along the broken geodesic, (n, T, T) orthogonal;
    None on a flat space) and the developed differences Q_j log_{d_j} d_{j+1} (n-1, T)."""
    logs = manifold.log(points[:-1], points[1:])
    if manifold.is_flat:
        return None, logs
    steps = manifold.transport_matrix(points[1:], points[:-1])  # T_{d_{j+1}} → T_{d_j}
    frames = np.empty((len(points),) + steps.shape[1:])
    frames[0] = np.eye(steps.shape[-1])
    frames[1:] = _prefix_products(steps)
    return frames, _develop_vectors(frames[:-1], logs)


def _develop_vectors(frames, vectors):
    """Q_j v_j: tangent vectors at the nodes into the developed frame."""
    if frames is None:
        return vectors
    return np.einsum("nij,nj->ni", frames, vectors)


def _undevelop(frames, vectors):
    """Q_j^T v_j: developed vectors back into their own tangent spaces."""
    if frames is None:
        return vectors
    return np.einsum("nji,nj->ni", frames, vectors)


def _prefix_products(matrices, chunk=16):
    """A_0, A_0 A_1, A_0 A_1 A_2, ... in O(n) work: recursive doubling inside chunks (the tail padded with identity
    matrices), then each chunk multiplied by the product of all chunks before it (computed the same way)."""
    out = np.array(matrices, dtype=float)
    n, k = len(out), out.shape[-1]
    padding = (-n) % chunk
    if padding:
        out = np.concatenate((out, np.broadcast_to(np.eye(k), (padding, k, k))))
    chunks = out.reshape(-1, chunk, k, k)
    step = 1
    while step < chunk:
        chunks[:, step:] = chunks[:, :-step] @ chunks[:, step:]
        step *= 2
    if len(chunks) > 1:
        before = _prefix_products(chunks[:-1, -1], chunk)  # product of all chunks up to and including chunk c
        chunks[1:] = before[:, None] @ chunks[1:]
    return chunks.reshape(-1, k, k)[:n]


def _from_velocities(manifold, times, nodes, velocities, evaluation):
    """Control points of the velocity form: b_i+ = exp_{p_i}(Δ_i v_i / 3), b_{i+1}- = exp_{p_{i+1}}(-Δ_i v_{i+1} / 3)."""
    third = (np.diff(times) / 3.0)[:, None]
    out_leg, in_leg = third * velocities[:-1], -third * velocities[1:]
    b_plus = manifold.exp(nodes[:-1], out_leg)
    b_minus = manifold.exp(nodes[1:], in_leg)
    control_points = np.stack((nodes[:-1], b_plus, b_minus, nodes[1:]), axis=1)
    # The outer legs are measured before exp (past the injectivity radius exp would wrap them silently).
    legs = np.stack(
        (
            np.linalg.norm(out_leg, axis=-1),
            manifold.dist(b_plus, b_minus),
            np.linalg.norm(in_leg, axis=-1),
        ),
        axis=1,
    )
    too_far = legs >= manifold.injectivity_radius * (1.0 - CUT_LOCUS_MARGIN)
    if too_far.any():
        i = int(np.argwhere(too_far)[0, 0])
        raise ManifoldError(
            f"segment {i} (times {times[i]:g} to {times[i + 1]:g}): its control points are too far apart for a "
            "unique geodesic; the data move too much between these points, add points in between"
        )
    return BezierSpline(manifold, times, control_points, evaluation=evaluation)
