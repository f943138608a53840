"""C¹ composite cubic Bézier splines on a manifold in real time, and interpolation; smoothing (`smoothing.fit`)
builds on the same development.

A spline is a chain of cubic Bézier segments, segment i being (p_i, b_i+, b_{i+1}-, p_{i+1}) over [t_i, t_{i+1}],
evaluated by geodesic De Casteljau (or a Karcher-mean or blended variant, see `BezierSpline`).

How the control points are found (our construction; Gousenbourger, Absil, Wirth and Jacques, "Interpolation on
manifolds using Bézier functions", instead lift far data into the tangent space of each node): the data are
*developed* along the broken geodesic through them (`development`: the consecutive logs δ_i = log_{d_i} d_{i+1} are
carried by parallel transport into the one tangent space T_{d_0}), and the Euclidean natural (or smoothing) spline
of those differences gives each node its velocity (and, when smoothing, its offset), which is carried back to
T_{d_i}. Then the control points next to each node lie on the geodesic through it with its velocity,
b_i^± = exp_{p_i}(±Δ v_i / 3) (Δ the spacing of the segment's knots), which makes the spline exactly C¹ in real
time on any manifold and for any knots: both segments meeting at p_i leave it with the velocity v_i. Only
neighbours are ever lifted, so nothing wraps around however far the data travel; on R^d this is exactly the
natural (smoothing) spline, and on a great circle or a one-parameter rotation it is exactly the 1-D spline in the
angle. Cost O(n).
"""

import numpy as np

from . import development, hermite, optimal, so3_tracks
from .bezier import EVALUATIONS, bernstein, casteljau, casteljau_jvp, weighted_mean
from .manifold import ManifoldError, norm
from .periodic import closed, interpolate_loop
from .tracks import check_data, close_times, map_tracks

#: samples evaluated per vectorized block: small enough to stay in cache, large enough to amortize numpy calls.
BLOCK = 2048
#: with many tracks, samples × tracks per block at most (and at least 16 samples): each sample's block holds every
#: track, so 2048 samples of 100 tracks left the cache (measured, 100 tracks × 50 000 samples: 5.6 s in blocks of
#: 2048 samples, 1.6 s in blocks of 32-64; one track: the same either way).
BLOCK_POINTS = 4096


class BezierSpline:
    """A C¹ piecewise-cubic Bézier spline on a manifold, parametrized by real time; or several (tracks) sharing
    the same knots.

    times: (n,) knots; control_points: (..., n-1, 4, d), segment i is (p_i, b_i+, b_{i+1}-, p_{i+1}), leading axes
    (if any) index tracks. Call it with times in [times[0], times[-1]]: scalar -> (..., d), array (k,) -> (..., k, d).
    evaluation: "casteljau" (geodesic De Casteljau), "karcher" (Bernstein-weighted Karcher mean; same endpoints
    and endpoint velocities, hence also C¹) or "blended" (the blend of the two tangent-space cubics at the
    segment's ends with weight 3s² - 2s³, JMIV 2019; exactly C¹)."""

    def __init__(self, manifold, times, control_points, *, evaluation="casteljau"):
        if evaluation not in EVALUATIONS:
            raise ValueError(f"evaluation must be one of {EVALUATIONS}, got {evaluation!r}")
        self.manifold = manifold
        self.times = np.asarray(times, dtype=float)
        self.evaluation = evaluation
        self._spacing = np.diff(self.times)
        self._tangent_cubics = None
        self._level_one = None
        self._node_steps = None
        if control_points is None:  # `_velocity_form` fills in the nodes and velocities instead
            return
        self._control_points = np.asarray(control_points, dtype=float)
        self.tracks = self._control_points.shape[:-3]
        segments = np.moveaxis(self._control_points, -3, 0)
        self._nodes = np.concatenate((segments[:, ..., 0, :], segments[-1:, ..., 3, :]))

    @classmethod
    def _velocity_form(cls, manifold, times, nodes, velocities, evaluation, node_steps=None):
        """The spline with b_i+ = exp_{p_i}(Δ_i v_i / 3), b_{i+1}- = exp_{p_{i+1}}(-Δ_i v_{i+1} / 3) for nodes and
        velocities (..., n, d) / (..., n, T); the control points are made when first needed (sampling only on the
        knots, as a bake on the key frames does, never needs them)."""
        spline = cls(manifold, times, None, evaluation=evaluation)
        spline.tracks = nodes.shape[:-2]
        spline._velocities = velocities
        spline._node_steps = node_steps
        spline._control_points = None
        spline._nodes = np.moveaxis(nodes, -2, 0)
        return spline

    @property
    def control_points(self):
        """(..., n-1, 4, d): segment i is (p_i, b_i+, b_{i+1}-, p_{i+1})."""
        if self._control_points is None:
            nodes = np.moveaxis(self._nodes, 0, -2)
            third = (self._spacing / 3.0)[:, None]
            b_plus = self.manifold.exp(nodes[..., :-1, :], third * self._velocities[..., :-1, :])
            b_minus = self.manifold.exp(nodes[..., 1:, :], -third * self._velocities[..., 1:, :])
            self._control_points = np.stack((nodes[..., :-1, :], b_plus, b_minus, nodes[..., 1:, :]), axis=-2)
        return self._control_points

    def node_steps(self):
        """log_{p_i} p_{i+1} (..., n-1, T): the steps between consecutive knots' points (e.g. for finite-difference
        velocities and accelerations of a bake on the knots); the construction's own, when it had them."""
        if self._node_steps is None:
            nodes = np.moveaxis(self._nodes, 0, -2)
            self._node_steps = self.manifold.log(nodes[..., :-1, :], nodes[..., 1:, :])
        return self._node_steps

    @property
    def _segments(self):
        """Segment-major control points (segment, *tracks, 4, d), so that one gather per sample serves every track."""
        return np.moveaxis(self.control_points, -3, 0)

    def _prepared_level_one(self):
        if self._level_one is None:
            segments = self._segments
            self._level_one = _Packed(self.manifold.geodesic_prepare(segments[..., :-1, :], segments[..., 1:, :]))
        return self._level_one

    def __repr__(self):
        tracks = f", tracks {self.tracks}" if self.tracks else ""
        return (
            f"BezierSpline({self.manifold!r}, {len(self.times)} knots on [{self.times[0]:g}, {self.times[-1]:g}]"
            f"{tracks}, evaluation={self.evaluation!r})"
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
        out = np.empty((flat.size,) + self.tracks + (self.manifold.point_dim,))
        todo = np.arange(flat.size)
        if not derivative:
            # Samples on a knot are the node itself (every evaluation passes through it): no work, and exact.
            knot = np.minimum(np.searchsorted(self.times, flat), len(self.times) - 1)
            at_knot = self.times[knot] == flat
            out[at_knot] = self._nodes[knot[at_knot]]
            todo = todo[~at_knot]
        rows = min(BLOCK, max(16, BLOCK_POINTS // max(1, int(np.prod(self.tracks, dtype=int)))))
        for start in range(0, todo.size, rows):
            block = todo[start : start + rows]
            out[block] = self._evaluate_block(flat[block], derivative)
        out = np.moveaxis(out, 0, -2)
        return out.reshape(self.tracks + t.shape + (self.manifold.point_dim,))

    def _locate(self, t):
        segment = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self._spacing) - 1)
        s = (t - self.times[segment]) / self._spacing[segment]
        ds = 1.0 / self._spacing[segment]
        # One parameter per sample, broadcast over the tracks.
        track_axes = (1,) * len(self.tracks)
        return segment, s.reshape(s.shape + track_axes), ds.reshape(ds.shape + track_axes)

    def _evaluate_block(self, t, derivative):
        M = self.manifold
        segment, s, ds = self._locate(t)
        if self.evaluation == "blended":
            return self._blended(segment, s, ds, derivative)
        if derivative:
            cps = self._segments[segment]
            if self.evaluation == "casteljau":
                return casteljau_jvp(M, cps, s, ds)[1]
            x = self._evaluate_block(t, derivative=False)
            return M.mean_velocity(x, cps, bernstein(3, s), bernstein(3, s, order=1) * ds[..., None])
        x = casteljau(M, self._prepared_level_one().take(segment), s)  # the hot path: no gather of the control points
        if self.evaluation == "casteljau":
            return x
        return weighted_mean(M, self._segments[segment], bernstein(3, s), x)

    def _blended(self, segment, s, ds, derivative):
        M = self.manifold
        if self._tangent_cubics is None:
            cps = self._segments
            # Each segment's control points seen from its left node and from its right node.
            self._tangent_cubics = (M.log(cps[..., :1, :], cps), M.log(cps[..., 3:, :], cps))
        left_cubic, right_cubic = (c[segment] for c in self._tangent_cubics)
        weights = bernstein(3, s)
        v_left = np.einsum("...k,...kd->...d", weights, left_cubic)
        v_right = np.einsum("...k,...kd->...d", weights, right_cubic)
        left_node = self._segments[segment, ..., 0, :]
        right_node = self._segments[segment, ..., 3, :]
        blend = s * s * (3.0 - 2.0 * s)
        if not derivative:
            return M.geodesic(M.exp(left_node, v_left), M.exp(right_node, v_right), blend)
        dweights = bernstein(3, s, order=1) * ds[..., None]
        left, d_left = M.exp_jvp(left_node, v_left, np.einsum("...k,...kd->...d", dweights, left_cubic))
        right, d_right = M.exp_jvp(right_node, v_right, np.einsum("...k,...kd->...d", dweights, right_cubic))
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
def interpolate(manifold, points, times=None, *, periodic=False, evaluation="casteljau", method="natural"):
    """The C¹ cubic spline through `points` (n, d) at `times` (n,) (default 0..n-1) minimizing mean square
    acceleration on R^d: the natural cubic spline there, its development-based counterpart on a manifold.

    periodic=True: a closed loop, C¹ at the seam too; `points` is the loop without repeating its first point and
    `times` has n+1 entries, the last one closing the loop (default 0..n); on R^d scipy's periodic cubic spline.

    method="optimal": on S² and SO(3), the velocities that minimize ∫‖D²γ/dt²‖² dt of this curve exactly
    (`optimal`, started from the development construction; evaluation "casteljau" only); on R^d the same spline."""
    optimal.check_method(method)
    if method == "optimal":
        optimal.check_evaluation(manifold, evaluation)
        if manifold.is_flat:  # the natural (smoothing) spline is the minimizer there
            method = "natural"
    if periodic and method == "natural":
        times, nodes, velocities, distances, logs = interpolate_loop(manifold, points, times)
        return from_velocities(manifold, times, nodes, velocities, evaluation, distances, logs)
    if periodic:
        return closed(lambda p, t: interpolate(manifold, p, t, evaluation=evaluation, method=method), manifold,
                      points, times)
    if method == "optimal" and not manifold.is_flat:
        start = interpolate(manifold, points, times)
        nodes, velocities, _ = optimal.optimize(manifold, start.times, *optimal.start_of(start))
        return from_velocities(manifold, start.times, nodes, velocities, evaluation)
    if so3_tracks.applies(manifold):
        return from_tracks(manifold, evaluation, *so3_tracks.interpolate(manifold, points, times))
    points, times, distances = check_data(manifold, points, times)
    spacing = np.diff(times)

    def velocities_and_logs(block):
        frames, logs, delta = development.develop_points(manifold, block)
        slopes = development.from_columns(hermite.natural_slopes(development.to_columns(delta), spacing),
                                          block.shape[:-2])
        return development.undevelop(frames, slopes), logs

    velocities, logs = map_tracks(velocities_and_logs, points)
    return from_velocities(manifold, times, points, velocities, evaluation, distances, logs)


def from_tracks(manifold, evaluation, times, nodes, velocities, node_steps, check_polygons):
    """The spline of the nodes, velocities and node steps (..., n, ·) made by `so3_tracks` (checked there);
    check_polygons: whether its bound on the control polygons did not hold (then `from_velocities` checks them)."""
    if check_polygons:
        return from_velocities(manifold, times, nodes, velocities, evaluation, None, node_steps)
    return BezierSpline._velocity_form(manifold, times, nodes, velocities, evaluation, node_steps)


def from_velocities(manifold, times, nodes, velocities, evaluation="casteljau", node_distances=None,
                    node_steps=None):
    """The spline with b_i+ = exp_{p_i}(Δ_i v_i / 3), b_{i+1}- = exp_{p_{i+1}}(-Δ_i v_{i+1} / 3) (Δ_i the spacing of
    the knots `times` (n,)) for nodes p_i (..., n, d) and velocities v_i (..., n, T) in their tangent spaces, after
    checking that each segment's control points are joined by unique geodesics (raises ManifoldError naming the
    segment otherwise); C¹ in real time for any velocities. node_distances (..., n-1): d(p_i, p_{i+1}), node_steps
    (..., n-1, T): log_{p_i} p_{i+1}, if the caller has them."""
    if np.isfinite(manifold.injectivity_radius):
        third = np.diff(times) / 3.0
        # The outer legs are measured before exp (past the injectivity radius exp would wrap them silently); the
        # middle one is bounded by the triangle inequality, and measured only where that bound is not enough.
        out_leg = third * norm(velocities[..., :-1, :])
        in_leg = third * norm(velocities[..., 1:, :])
        if node_distances is None:
            node_distances = manifold.dist(nodes[..., :-1, :], nodes[..., 1:, :])
        too_far = manifold.near_cut_locus(out_leg) | manifold.near_cut_locus(in_leg)
        unsure = ~too_far & manifold.near_cut_locus(out_leg + node_distances + in_leg)
        if unsure.any():
            index = np.nonzero(unsure)
            lead, segment = index[:-1], index[-1]
            h = third[segment, None]
            b_plus = manifold.exp(nodes[lead + (segment,)], h * velocities[lead + (segment,)])
            b_minus = manifold.exp(nodes[lead + (segment + 1,)], -h * velocities[lead + (segment + 1,)])
            too_far[index] = manifold.near_cut_locus(manifold.dist(b_plus, b_minus))
        if too_far.any():
            index = np.argwhere(too_far)[0]
            i = int(index[-1])
            track = f" of track {tuple(int(j) for j in index[:-1])}" if len(index) > 1 else ""
            cause = close_times(times) or "the data move too much between these points, add points in between"
            raise ManifoldError(
                f"segment {i}{track} (times {times[i]:g} to {times[i + 1]:g}): its control points are too far apart "
                f"for a unique geodesic; {cause}"
            )
    return BezierSpline._velocity_form(manifold, times, nodes, velocities, evaluation, node_steps)
