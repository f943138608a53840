"""Bézier surfaces on a manifold and C¹ composite surfaces on an M×N grid (Gousenbourger, Absil, Wirth, Jacques,
"Interpolation on manifolds using Bézier functions", §2, eq. (4), (5)), written once against `Manifold`, vectorized
over samples.

One patch has a (k+1)×(l+1) grid of control points b_rs and parameters (t1, t2) ∈ [0, 1]². Three generalizations
of the Euclidean tensor-product Bézier patch (Absil, Gousenbourger, Striewski, Wirth, SIIMS 2016), all equal to it
on R^d and all interpolating the four corner control points:

- ``"karcher"`` (averaging, eq. (4)): β = argmin_x Σ_rs B_r(t1) B_s(t2) d²(x, b_rs), the Karcher mean with product
  Bernstein weights;
- ``"tensor"`` (tensorization, a one-parameter family of curves): c_s = De Casteljau in t1 of column s, then
  De Casteljau in t2 of the c_s (it depends on the order: t1 first);
- ``"casteljau"`` (2-D geodesic De Casteljau): at each of the levels every 2×2 block of points is replaced by its
  Karcher mean with the bilinear weights (1−t1)(1−t2), t1(1−t2), (1−t1)t2, t1 t2.

The composite surface on an m×n grid of data p_ij at the knots (u_i, v_j) (strictly increasing; by default the
integers i, j) has (m−1)(n−1) bicubic patches and a (3m−2)×(3n−2) grid of control points with b_{3i,3j} = p_ij;
patch (i, j) covers [u_i, u_{i+1}]×[v_j, v_{j+1}], mapped affinely onto the patch's [0, 1]². Derivatives and C¹
are meant in these real parameters (u, v).

**Which forms are C¹.** With plain patches the composite surface is in general only C⁰ on a curved manifold: the
Euclidean C¹ condition (interface control points at the geodesic midpoints of their neighbours) does not make
manifold patches meet with a common derivative. (One exception: the plain tensorized form is C¹ across the borders
u = i, where each column of control points is a 1-D C¹ spline, but not across v = j.) The *modified* patches of
eq. (5) are C¹ across every interior
patch border on any manifold and for any control points: on each interior side the interface control points are
dropped, the index set is {−1, 1, 2, 4} (−1 and 4 being the last inner points of the neighbouring patches), and

    w_{−1} = B_0/2,  w_1 = B_1 + B_0/2,  w_2 = B_2 + B_3/2,  w_4 = B_3/2

on uniform knots (on the outer boundary of the grid the true points keep their Bernstein weights). At a border both
patches then see the same points with the same weights *and* the same weight derivatives, hence the same value and
derivative.

**Non-uniform knots.** On R^d a C¹ border between a patch of spacing h and its neighbour of spacing h' has the
dropped point b_0 = (h b_{−1} + h' b_1)/(h + h') (the three control points collinear, in the ratio h' : h of the
distances, as for curves), so the end weight is split in that ratio: w_{−1} = B_0 h/(h+h'), w_1 = B_1 + B_0 h'/(h+h')
(and w_4 = B_3 h/(h+h'), w_2 = B_2 + B_3 h'/(h+h') on the high side). At the border the two patches again see the
same points with the same weights, and the weight derivatives in t, divided by their own spacings, agree: ∓3/(h+h')
on both sides. So the construction stays C¹ in the real parameters on any manifold.

- ``evaluation="karcher"`` (default): the Karcher mean with the product weights w_r(t1) w_s(t2) — **C¹**.
- ``evaluation="tensor"``: before every 1-D De Casteljau (in t1 along the columns, then in t2 along the
  intermediate curves) the dropped end point is replaced by the point of the geodesic between its two neighbours
  that splits it in the ratio of the spacings (the midpoint on uniform knots) — **C¹**.
- ``evaluation="casteljau"``: the 2-D De Casteljau has no C¹ variant; the composite surface uses plain patches and
  is **C⁰ only** (C¹ on R^d, where it equals the others).

``BezierSurface(..., c1=False)`` gives the plain composite for "karcher" and "tensor" too, for comparison.

The control points come from three tangent vectors per node (`surface_control`): the 3×3 block around p_ij is
built so that each form interpolates p_ij exactly. With the offsets α = −h_{i−1}, 0, h_i for a = −1, 0, 1 (the knot
spacings in u; ±1 on the default knots) and β likewise in v: for "karcher" b_{3i+a,3j+b} = exp_{p_ij}(αX + βY + αβZ)
(p_ij is then the Karcher mean of the 4 diagonal neighbours and of the edge ones with the border weights: their
weighted logs cancel), for "tensor" the block is a geodesic grid: m_b = exp_{p_ij}(βY),
b_{3i+a,3j+b} = exp_{m_b}(α·P_{p_ij→m_b}(X + βZ)), so the points standing for the dropped ones, taken along the
geodesics, are the m_b and then p_ij.
"""

import numpy as np

from .bezier import bernstein, casteljau, weighted_mean
from .manifold import ManifoldError, real_array, weighted_sum
from .surface_control import bending_energy, knot_spacings, natural_node_vectors, optimal_node_vectors
from .threads import run
from .tracks import check_times

EVALUATIONS = ("karcher", "tensor", "casteljau")
CONTROLS = ("natural", "optimal")

#: samples evaluated per vectorized block: small enough to stay in cache, large enough to amortize numpy calls.
BLOCK = 2048
#: blocks of samples each evaluation thread gets at least: `threads.workers(blocks, BLOCKS_PER_WORKER)` threads
#: evaluate `blocks` blocks.
BLOCKS_PER_WORKER = 4


# --- weights and means -------------------------------------------------------------------------------------------
def c1_weights(t, low_share, high_share):
    """The weights of eq. (5) on the index set {−1, 1, 2, 4}, (N, 4): the end weight B_0 (B_3) split between the
    two neighbours of the dropped interface point, the share low_share (high_share) on the outer one (arrays
    broadcasting against t: h/(h+h') on an interior border, ½ on uniform knots; 1 on the outer boundary of the grid
    or for plain patches, which gives the Bernstein weights of {0, 1, 2, 3})."""
    w = bernstein(3, t)
    w[:, 1] += (1.0 - low_share) * w[:, 0]
    w[:, 0] *= low_share
    w[:, 2] += (1.0 - high_share) * w[:, 3]
    w[:, 3] *= high_share
    return w


def _nearest_corner(t1, t2):
    return (t1 > 0.5).astype(int), (t2 > 0.5).astype(int)


def _chart_start(manifold, corner, logs, weights):
    """A starting point for the Karcher mean: the weighted tangent average exp_c(Σ w_k log_c b_k) in the chart of a
    corner c (N, d), logs (N, K, T) = log_c b_k — one gradient step from c. Returns it and the step size."""
    step = weighted_sum(weights, logs)
    return manifold.exp(corner, step), np.sqrt(np.einsum("nt,nt->n", step, step))


def _tensor(manifold, first_level, t1, t2, sides=None):
    """Tensorized De Casteljau from the prepared first level in t1 of every column (`Manifold.geodesic_prepare` of
    consecutive points, arrays (N, K2, K1−1, ...)): the curves in t1, then De Casteljau in t2 of their values. With
    sides (`_Axis.sides` in v, arrays (N,)), the first / last curve value on an interior border is first replaced
    by the point of the geodesic between its two neighbours that stands for the dropped one (the modified C¹
    construction, index sets {−1, 1, ...} / {..., 2, 4}; see `_interface_ends`)."""
    M = manifold
    k2 = first_level[0].shape[1]
    curves = casteljau(M, first_level, np.broadcast_to(t1[:, None], (len(t1), k2)))  # (N, K2, d)
    if sides is not None:
        curves = _interface_ends(M, curves, sides)
    if k2 == 1:
        return curves[:, 0]
    return casteljau(M, M.geodesic_prepare(curves[:, :-1], curves[:, 1:]), t2)


def _interface_ends(manifold, points, sides):
    """points (N, ..., K, d), sides (low, high, low_share, high_share) arrays (N,) (`_Axis.sides`): where low,
    replace point 0 by γ(point 0, point 1; 1 − low_share); where high, point K−1 by γ(point K−2, point K−1;
    high_share) (the points at index sets {−1, 1, ...} / {..., 2, 4}; on R^d the weighted mean with the outer
    point's share, as in `c1_weights`; the geodesic midpoint on uniform knots)."""
    low, high, low_share, high_share = sides
    if not (np.any(low) or np.any(high)):
        return points
    points = np.array(points)
    shape = (len(low),) + (1,) * (points.ndim - 2)
    fraction = shape[:-1]  # the leading axes of one point column: (N, ...)
    if np.any(low):
        mid = manifold.geodesic(points[..., 0, :], points[..., 1, :], np.reshape(1.0 - low_share, fraction))
        points[..., 0, :] = np.where(np.reshape(low, shape), mid, points[..., 0, :])
    if np.any(high):
        mid = manifold.geodesic(points[..., -2, :], points[..., -1, :], np.reshape(high_share, fraction))
        points[..., -1, :] = np.where(np.reshape(high, shape), mid, points[..., -1, :])
    return points


def _casteljau_2d(manifold, points, t1, t2):
    """2-D geodesic De Casteljau: points (N, K1, K2, d); bilinear Karcher means of 2×2 blocks, level by level (then
    1-D De Casteljau in the remaining direction if the degrees differ)."""
    M = manifold
    n, d = len(t1), points.shape[-1]
    s1, s2 = t1[:, None, None], t2[:, None, None]
    while points.shape[1] > 1 and points.shape[2] > 1:
        a, b = points[:, :-1, :-1], points[:, 1:, :-1]
        c, e = points[:, :-1, 1:], points[:, 1:, 1:]
        k1, k2 = a.shape[1:3]
        weights = np.stack(
            [np.broadcast_to(w, (n, k1, k2)) for w in ((1 - s1) * (1 - s2), s1 * (1 - s2), (1 - s1) * s2, s1 * s2)],
            axis=-1,
        ).reshape(-1, 4)
        start = M.geodesic(M.geodesic(a, b, s1), M.geodesic(c, e, s1), s2)
        block = np.stack((a, b, c, e), axis=-2).reshape(-1, 4, d)
        points = weighted_mean(M, block, weights, start.reshape(-1, d)).reshape(n, k1, k2, d)
    if points.shape[1] > 1:
        line = points[:, :, 0]
        return casteljau(M, M.geodesic_prepare(line[:, :-1], line[:, 1:]), t1)
    if points.shape[2] > 1:
        line = points[:, 0, :]
        return casteljau(M, M.geodesic_prepare(line[:, :-1], line[:, 1:]), t2)
    return points[:, 0, 0]


# --- one patch ---------------------------------------------------------------------------------------------------
def bezier_patch(manifold, control_points, t1, t2, *, evaluation="karcher"):
    """One Bézier patch of any degrees on `manifold` (plain: not the modified C¹ weights of a composite surface).

    control_points: (k+1, l+1, d), k, l >= 1; t1, t2 in [0, 1] broadcasting against each other -> (..., d).
    evaluation: "karcher" (averaging, eq. (4)), "tensor" (t1 first, then t2) or "casteljau" (2-D De Casteljau)."""
    if evaluation not in EVALUATIONS:
        raise ValueError(f"bezier_patch: evaluation must be one of {EVALUATIONS}, got {evaluation!r}")
    M = manifold
    cps = M.check_points(control_points, "control_points")
    if cps.ndim != 3 or cps.shape[0] < 2 or cps.shape[1] < 2:
        raise ManifoldError(
            f"control_points: expected shape (k+1, l+1, {M.point_dim}) with k, l >= 1, got {cps.shape}"
        )
    cps[:, 0] = M.canonical(cps[:, 0])
    cps = M.canonical(cps)
    t1, t2 = np.broadcast_arrays(np.asarray(t1, dtype=float), np.asarray(t2, dtype=float))
    for name, t in (("t1", t1), ("t2", t2)):
        if not np.isfinite(t).all() or (t < 0.0).any() or (t > 1.0).any():
            raise ValueError(f"bezier_patch: {name} must be finite and within [0, 1]")
    shape = t1.shape
    f1, f2 = t1.reshape(-1), t2.reshape(-1)
    k1, k2 = cps.shape[:2]
    corners = cps[[0, -1]][:, [0, -1]]  # (2, 2, d)
    logs = M.log(corners[:, :, None, None], cps[None, None]).reshape(2, 2, k1 * k2, -1)
    columns = np.swapaxes(cps, 0, 1)  # (K2, K1, d): De Casteljau in t1 along each column
    first_level = M.geodesic_prepare(columns[:, :-1], columns[:, 1:])
    out = np.empty((f1.size, M.point_dim))
    for start in range(0, f1.size, BLOCK):
        s1, s2 = f1[start : start + BLOCK], f2[start : start + BLOCK]
        n = len(s1)
        points = np.broadcast_to(cps, (n,) + cps.shape)
        if evaluation == "karcher":
            w = (bernstein(k1 - 1, s1)[:, :, None] * bernstein(k2 - 1, s2)[:, None, :]).reshape(n, -1)
            ci, cj = _nearest_corner(s1, s2)
            x0, size0 = _chart_start(M, corners[ci, cj], logs[ci, cj], w)
            value = weighted_mean(M, points.reshape(n, k1 * k2, -1), w, x0, size0)
        elif evaluation == "tensor":
            value = _tensor(M, tuple(np.broadcast_to(a, (n,) + a.shape) for a in first_level), s1, s2)
        else:
            value = _casteljau_2d(M, points, s1, s2)
        out[start : start + n] = value
    return out.reshape(shape + (M.point_dim,))


# --- the composite surface ---------------------------------------------------------------------------------------
class BezierSurface:
    """A composite bicubic Bézier surface on a manifold over [u_0, u_{m−1}]×[v_0, v_{n−1}] (see the module
    docstring).

    control_points: (3m−2, 3n−2, d), b_{3i,3j} the node (i, j); patch (i, j) uses rows 3i−1…3i+4 and columns
    3j−1…3j+4 (the {−1, 1, 2, 4} sets) for the C¹ forms, rows 3i…3i+3 and columns 3j…3j+3 for the plain ones.
    u_times (m,), v_times (n,): the knots, finite and strictly increasing (default 0..m−1 and 0..n−1); patch (i, j)
    covers [u_i, u_{i+1}]×[v_j, v_{j+1}], mapped affinely onto [0, 1]², and the C¹ weights split each dropped
    interface point in the ratio of the spacings on its two sides.
    evaluation: "karcher" (C¹), "tensor" (C¹) or "casteljau" (C⁰); c1=False: plain patches for all forms.

    surface(u, v): u in [u_0, u_{m−1}], v in [v_0, v_{n−1}], broadcasting -> (..., d). A dense grid given as
    u (k, 1) and v (1, l) (or surface.on_grid(u, v) with 1-D u, v) shares the work along rows where the form allows
    it ("tensor": the curves in u are computed once per u, not once per sample). Cost: linear in the number of
    samples, independent of the number of patches (plus a one-time O(patches) setup)."""

    def __init__(self, manifold, control_points, u_times=None, v_times=None, *, evaluation="karcher", c1=True,
                 what="control_points"):
        if evaluation not in EVALUATIONS:
            raise ValueError(f"evaluation must be one of {EVALUATIONS}, got {evaluation!r}")
        M = manifold
        cps = M.check_points(control_points, what)
        if cps.ndim != 3 or cps.shape[0] < 4 or cps.shape[1] < 4 or cps.shape[0] % 3 != 1 or cps.shape[1] % 3 != 1:
            raise ManifoldError(
                f"{what}: expected shape (3m-2, 3n-2, {M.point_dim}) with m, n >= 2, got {cps.shape}"
            )
        self.manifold = M
        self.control_points = cps
        self.evaluation = evaluation
        self.c1 = bool(c1) and evaluation != "casteljau"
        m, n = (cps.shape[0] + 2) // 3, (cps.shape[1] + 2) // 3
        self.shape = (m, n)
        self.u_times = check_times(u_times, m, "u_times", f"the {m} node rows")
        self.v_times = check_times(v_times, n, "v_times", f"the {n} node columns")
        self._u, self._v = _Axis(self.u_times, self.c1), _Axis(self.v_times, self.c1)
        self.nodes = cps[::3, ::3]
        d = M.point_dim
        patches = (m - 1) * (n - 1)
        sets = cps[self._u.index[:, None, :, None], self._v.index[None, :, None, :]]  # (m-1, n-1, 4, 4, d)
        self._sets = sets.reshape(patches, 16, d)
        # Each patch's corners (p, 2 (u) × 2 (v)) and its control points seen from them (the Karcher start charts).
        corners = np.stack([self.nodes[a : m - 1 + a, b : n - 1 + b] for a in (0, 1) for b in (0, 1)], axis=2)
        self._corners = corners.reshape(patches * 4, d)
        self._logs = None
        if not M.is_flat:
            logs = M.log(self._corners.reshape(patches, 4, 1, d), self._sets[:, None])  # (P, 4, 16, T)
            self._check_spread(logs, what)
            if evaluation == "karcher":
                self._logs = logs.reshape(patches * 4, 16, -1)
        self._row_level = None
        if evaluation == "tensor":
            # For every patch row i and every column l of the control grid: the 4 points of the patch's rows in
            # that column (ends replaced by the interface points on interior borders), prepared for De Casteljau
            # in u.
            columns = np.swapaxes(cps[self._u.index], 1, 2)  # (m-1, 3n-2, 4, d)
            if self.c1:
                columns = _interface_ends(M, columns, self._u.sides())
            self._row_level = M.geodesic_prepare(columns[..., :-1, :], columns[..., 1:, :])

    def __repr__(self):
        m, n = self.shape
        knots = "" if self._u.integer and self._v.integer else (
            f" on [{self.u_times[0]:g}, {self.u_times[-1]:g}]×[{self.v_times[0]:g}, {self.v_times[-1]:g}]")
        return (f"BezierSurface({self.manifold!r}, {m}×{n} nodes{knots}, evaluation={self.evaluation!r}"
                f"{'' if self.c1 or self.evaluation == 'casteljau' else ', c1=False'})")

    def _check_spread(self, logs, what):
        """The Karcher means need each patch's control points in a ball of radius below the convexity radius
        (π/2 on S² and on SO(3)); checked as: within that distance of one of the patch's corners."""
        limit = 0.5 * self.manifold.injectivity_radius
        if not np.isfinite(limit):
            return
        reach = np.sqrt(np.einsum("...t,...t->...", logs, logs)).max(axis=-1).min(axis=-1)  # (P,)
        bad = reach >= limit
        if bad.any():
            first = int(np.argmax(bad))
            i, j = divmod(first, self.shape[1] - 1)
            raise ManifoldError(
                f"{what}: the patch between nodes ({i}, {j}) and ({i + 1}, {j + 1}) is too large: its control points "
                f"reach {reach[first]:.3g} rad from its corners (the limit for a unique mean is {limit:.3g}); "
                "the data change too much between neighbouring nodes, add rows or columns in between"
            )

    # --- evaluation ----------------------------------------------------------------------------------------------
    def __call__(self, u, v):
        u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
        self._check_parameters(u, v)
        if u.ndim == 2 and v.ndim == 2 and u.shape[1] == 1 and v.shape[0] == 1:
            return self.on_grid(u[:, 0], v[0])
        u, v = np.broadcast_arrays(u, v)
        shape = u.shape
        fu, fv = u.reshape(-1), v.reshape(-1)
        out = np.empty((fu.size, self.manifold.point_dim))

        def job(start):
            block = slice(start, start + BLOCK)
            out[block] = self._evaluate_block(fu[block], fv[block])

        _run(job, range(0, fu.size, BLOCK))
        return out.reshape(shape + (self.manifold.point_dim,))

    def on_grid(self, u, v):
        """The surface on the dense grid u × v: u (k,), v (l,) -> (k, l, d); equals surface(u[:, None], v[None])."""
        u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
        if u.ndim != 1 or v.ndim != 1:
            raise ValueError(f"surface.on_grid: u and v must be 1-D, got shapes {u.shape} and {v.shape}")
        self._check_parameters(u, v)
        out = np.empty((len(u), len(v), self.manifold.point_dim))
        if self.evaluation != "tensor":
            fv = np.broadcast_to(v, (len(u), len(v)))
            fu = np.broadcast_to(u[:, None], (len(u), len(v)))
            flat = out.reshape(-1, self.manifold.point_dim)
            fu, fv = fu.reshape(-1), fv.reshape(-1)

            def job(start):
                block = slice(start, start + BLOCK)
                flat[block] = self._evaluate_block(fu[block], fv[block])

            _run(job, range(0, fu.size, BLOCK))
            return out
        rows = max(1, (4 * BLOCK) // max(len(v), 1))
        j, t2 = self._v.locate(v)

        def rows_job(start):
            block = slice(start, start + rows)
            out[block] = self._tensor_rows(u[block], j, t2)

        _run(rows_job, range(0, len(u), rows))
        return out

    def _check_parameters(self, u, v):
        for name, t, knots in (("u", u, self.u_times), ("v", v, self.v_times)):
            if not np.isfinite(t).all():
                raise ValueError(f"surface: {name} must be finite")
            if t.size and (t.min() < knots[0] or t.max() > knots[-1]):
                raise ValueError(f"surface: {name} must lie in [{knots[0]:g}, {knots[-1]:g}], "
                                 f"got [{t.min():g}, {t.max():g}]")

    def _evaluate_block(self, u, v):
        M = self.manifold
        n = self.shape[1]
        i, t1 = self._u.locate(u)
        j, t2 = self._v.locate(v)
        patch = i * (n - 1) + j
        if self.evaluation == "karcher":
            weights = (
                c1_weights(t1, self._u.low_share[i], self._u.high_share[i])[:, :, None]
                * c1_weights(t2, self._v.low_share[j], self._v.high_share[j])[:, None, :]
            ).reshape(len(u), 16)
            points = self._sets[patch]
            if M.is_flat:
                return weighted_sum(weights, points)
            chart = 4 * patch + 2 * (t1 > 0.5) + (t2 > 0.5)
            start, size = _chart_start(M, self._corners[chart], self._logs[chart], weights)
            return weighted_mean(M, points, weights, start, size)
        if self.evaluation == "tensor":
            first_level = tuple(a[i[:, None], self._v.index[j]] for a in self._row_level)  # (N, 4 cols, 3, ...)
            return _tensor(M, first_level, t1, t2, self._v.sides(j) if self.c1 else None)
        return _casteljau_2d(M, self._sets[patch].reshape(len(u), 4, 4, -1), t1, t2)

    def _tensor_rows(self, u, j, t2):
        """The tensorized form on the grid u × v for a few u (k,), with v located as (j, t2) (l,): the curves in u
        of every control-grid column once per u, then per (u, patch column) the prepared points in v, then per
        sample the De Casteljau in v."""
        M = self.manifold
        n = self.shape[1]
        i, t1 = self._u.locate(u)
        level = tuple(a[i] for a in self._row_level)  # (k, 3n-2, 3, ...)
        curves = casteljau(M, level, np.broadcast_to(t1[:, None], level[0].shape[:2]))  # (k, 3n-2, d)
        points = curves[:, self._v.index]  # (k, n-1, 4, d)
        if self.c1:
            k = len(u)
            flat = points.reshape((k * (n - 1),) + points.shape[2:])
            sides = tuple(np.broadcast_to(a, (k, n - 1)).reshape(-1) for a in self._v.sides())
            points = _interface_ends(M, flat, sides).reshape(points.shape)
        v_level = M.geodesic_prepare(points[..., :-1, :], points[..., 1:, :])  # (k, n-1, 3, ...)
        v_level = tuple(a[:, j] for a in v_level)  # (k, l, 3, ...)
        return casteljau(M, v_level, np.broadcast_to(t2, v_level[0].shape[:2]))


def _run(job, starts):
    """job(start) for every start; blocks of samples are independent, so on worker threads when there are enough."""
    run(job, starts, blocks_per_worker=BLOCKS_PER_WORKER)


class _Axis:
    """One parameter direction of a composite surface, over its knots (count,): where a parameter falls, and for each
    of the count−1 patches along it its control-point indices (the rows, or the columns) and its C¹ sides.

    index (count−1, 4): the {−1, 1, 2, 4} sets on interior borders, {0, 1, 2, 3} elsewhere; low, high (count−1,)
    booleans: which sides are interior borders (all False for plain patches); low_share, high_share (count−1,): the
    share of the end weight on the outer neighbour of a dropped interface point, h/(h+h') for the patch's spacing h
    and its neighbour's h' (½ on uniform knots), 1 where the side is not an interior border (`c1_weights`)."""

    def __init__(self, knots, c1):
        self.knots = knots
        self.spacing = np.diff(knots)
        count = len(knots)
        # On the default knots 0..count−1 a parameter is located by floor, so that their results stay bit for bit
        # those of the surfaces before knots could be given.
        self.integer = np.array_equal(knots, np.arange(count))
        first = 3 * np.arange(count - 1)
        self.low = np.zeros(count - 1, dtype=bool)
        self.high = np.zeros(count - 1, dtype=bool)
        self.low_share = np.ones(count - 1)
        self.high_share = np.ones(count - 1)
        if c1:
            self.low[1:] = True
            self.high[:-1] = True
            pair = self.spacing[:-1] + self.spacing[1:]
            self.low_share[1:] = self.spacing[1:] / pair
            self.high_share[:-1] = self.spacing[:-1] / pair
        self.index = np.stack((first - self.low, first + 1, first + 2, first + 3 + self.high), axis=-1)

    def locate(self, t):
        """Patch index along this direction and local parameter in [0, 1] of parameters t within the knots."""
        last = len(self.spacing) - 1
        if self.integer:
            k = np.clip(np.floor(t).astype(int), 0, last)
            return k, t - k
        k = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, last)
        return k, (t - self.knots[k]) / self.spacing[k]

    def sides(self, k=slice(None)):
        """(low, high, low_share, high_share) of the patches k along this direction (`_interface_ends`)."""
        return self.low[k], self.high[k], self.low_share[k], self.high_share[k]


# --- construction ------------------------------------------------------------------------------------------------
def control_points_from_node_vectors(manifold, grid, node_vectors, evaluation="karcher", u_times=None, v_times=None):
    """The (3m−2, 3n−2, d) control points of the 3×3 blocks described by node vectors (m, n, 3, T) (X, Y, Z per
    node), in the form that makes `evaluation` interpolate every node (module docstring), at the knots u_times ×
    v_times (default 0..m−1 × 0..n−1). On R^d both forms give b_{3i+a,3j+b} = p_ij + αX + βY + αβZ, with
    α = −h_{i−1}, 0, h_i for a = −1, 0, 1 (h the knot spacings in u) and β likewise in v."""
    M = manifold
    x, y, z = (node_vectors[:, :, k, None, None, :] for k in range(3))
    h_u, h_v = knot_spacings(grid, u_times, v_times)
    a_ = _block_offsets(h_u)[:, None, :, None, None]  # (m, 1, 3, 1, 1)
    b_ = _block_offsets(h_v)[None, :, None, :, None]  # (1, n, 1, 3, 1)
    m, n = grid.shape[:2]
    p = grid[:, :, None, None, :]
    if evaluation == "tensor" and not M.is_flat:
        mids = M.exp(p, b_ * y)  # (m, n, 1, 3, d): m_b = exp_p(β Y)
        vectors = M.transport(np.broadcast_to(p, mids.shape), mids, x + b_ * z)
        blocks = M.exp(mids, a_ * vectors)  # (m, n, 3, 3, d)
    else:
        blocks = M.exp(p, a_ * x + b_ * y + a_ * b_ * z)
    cps = np.ascontiguousarray(blocks.transpose(0, 2, 1, 3, 4)).reshape(3 * m, 3 * n, -1)[1:-1, 1:-1]
    cps[::3, ::3] = grid
    return cps


def _block_offsets(spacing):
    """(count, 3): the offsets −h_{i−1}, 0, h_i of node i's block along one direction from the knot spacings
    (count−1,); the spacing beyond an end (a block entry outside the control grid) is taken as the end's own."""
    return np.stack((-np.concatenate((spacing[:1], spacing)), np.zeros(len(spacing) + 1),
                     np.concatenate((spacing, spacing[-1:]))), axis=-1)


def _check_grid(manifold, grid):
    M = manifold
    grid = real_array(grid, "grid")
    if grid.ndim != 3 or grid.shape[-1] != M.point_dim:
        raise ManifoldError(f"grid: expected shape (m, n, {M.point_dim}) for {M!r}, got {grid.shape}")
    m, n = grid.shape[:2]
    if m < 2 or n < 2:
        raise ManifoldError(f"grid: need at least 2 × 2 points, got {m} × {n}")
    grid = M.check_points(grid, "grid")
    # q ~ −q on SO(3): make the first column continuous, then every row from its first point.
    grid[:, 0] = M.canonical(grid[:, 0])
    grid = M.canonical(grid)
    # Neighbours along columns, then along rows; the message names both grid points.
    M.check_unique_geodesics(grid[:-1], grid[1:], "grid: points", lambda ij: f"{ij} and {(ij[0] + 1, ij[1])}")
    M.check_unique_geodesics(grid[:, :-1], grid[:, 1:], "grid: points", lambda ij: f"{ij} and {(ij[0], ij[1] + 1)}")
    return grid


class InterpolatingSurface(BezierSurface):
    """The C¹ surface through a grid, as returned by `interpolate_surface`. Adds:

    grid          (m, n, d) the data (on SO(3) with signs aligned along the columns and rows), at the knots
                  u_times (m,) × v_times (n,);
    node_vectors  (m, n, 3, T) the tangent vectors (X, Y, Z) at each node the control points are built from (on
                  R^d ∂_u s / 3, ∂_v s / 3, ∂_uv s / 9 in the real parameters);
    control       "natural" or "optimal";
    energy        the tangent-space bending energy of the node vectors (`surface_control.bending_energy`; on R^d the
                  exact ∫∫ ‖s_uu‖² + 2‖s_uv‖² + ‖s_vv‖²), computed on first access;
    solver_info   for "optimal": conjugate-gradient iterations and relative residual."""

    def __init__(self, manifold, grid, node_vectors, u_times=None, v_times=None, *, evaluation, control,
                 solver_info=None):
        cps = control_points_from_node_vectors(manifold, grid, node_vectors, evaluation, u_times, v_times)
        super().__init__(manifold, cps, u_times, v_times, evaluation=evaluation, what="grid")
        self.grid = grid
        self.node_vectors = node_vectors
        self.control = control
        self.solver_info = solver_info or {}
        self._energy = self.solver_info.get("energy")

    @property
    def energy(self):
        if self._energy is None:
            self._energy = bending_energy(self.manifold, self.grid, self.node_vectors, self.u_times, self.v_times)
        return self._energy

    def __repr__(self):
        return super().__repr__()[:-1] + f", control={self.control!r})"


def interpolate_surface(manifold, grid, u_times=None, v_times=None, *, evaluation="karcher", control="natural"):
    """The C¹ composite bicubic Bézier surface through `grid` (m, n, d), m, n >= 2, grid[i, j] at the knots
    (u_times[i], v_times[j]).

    u_times (m,), v_times (n,): finite and strictly increasing (default 0..m−1 and 0..n−1); the surface is C¹ in
    these real parameters. evaluation: "karcher" (default; C¹), "tensor" (C¹) or "casteljau" (C⁰ only), see the
    module docstring. control: "natural" (default; the tensorized natural cubic spline, on R^d exactly the
    tensor-product natural bicubic spline on the knots) or "optimal" (the node vectors minimizing the tangent-space
    bending energy in the real parameters, Absil et al.); both take any knots. Returns a surface: surface(u, v)
    with u in [u_times[0], u_times[-1]], v in [v_times[0], v_times[-1]], broadcasting -> (..., d);
    surface.control_points is (3m−2, 3n−2, d)."""
    if evaluation not in EVALUATIONS:
        raise ValueError(f"interpolate_surface: evaluation must be one of {EVALUATIONS}, got {evaluation!r}")
    if control not in CONTROLS:
        raise ValueError(f"interpolate_surface: control must be one of {CONTROLS}, got {control!r}")
    grid = _check_grid(manifold, grid)
    m, n = grid.shape[:2]
    u_times = check_times(u_times, m, "u_times", f"the grid's {m} rows")
    v_times = check_times(v_times, n, "v_times", f"the grid's {n} columns")
    info = None
    if control == "natural":
        vectors = natural_node_vectors(manifold, grid, u_times, v_times)
    else:
        vectors, info = optimal_node_vectors(manifold, grid, u_times=u_times, v_times=v_times)
    return InterpolatingSurface(manifold, grid, vectors, u_times, v_times, evaluation=evaluation, control=control,
                                solver_info=info)
