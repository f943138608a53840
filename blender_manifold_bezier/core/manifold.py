"""The manifold interface every algorithm of the core is written against, and the flat space R^d.

Conventions (all methods are vectorized over leading axes, the point or tangent axis is last):
- a point is an array (..., point_dim);
- a tangent vector at p is an array (..., tangent_dim) in coordinates where the Riemannian metric is the plain
  dot product (S²: ambient vectors orthogonal to p; SO(3): body rotation vectors; R^d: themselves), so parallel
  transport acts on them by orthogonal matrices (`transport_matrix`).
"""

import numpy as np


#: relative margin below the injectivity radius within which two points count as joined by no unique geodesic: the
#: cut locus is ill-conditioned long before it is reached (1e-6 of π is about 0.0002°).
CUT_LOCUS_MARGIN = 1e-6


class ManifoldError(ValueError):
    """Input that a manifold cannot take: off the manifold, non-finite, or no unique geodesic."""


class Manifold:
    """Abstract Riemannian manifold. Subclasses implement exp, log, dist, transport_matrix and the jvps."""

    point_dim: int
    tangent_dim: int
    is_flat: bool = False
    injectivity_radius: float = np.inf
    #: tolerance on the distance of a given point from the manifold (e.g. |‖q‖ - 1| for unit vectors).
    tolerance: float = 1e-6

    # --- the interface ---------------------------------------------------------------------------------------
    def exp(self, p, v):
        raise NotImplementedError

    def log(self, p, q):
        raise NotImplementedError

    def dist(self, p, q):
        raise NotImplementedError

    def transport_matrix(self, p, q):
        """Parallel transport T_p → T_q along the minimizing geodesic, as (..., tangent_dim, tangent_dim)
        orthogonal matrices acting on tangent coordinates."""
        raise NotImplementedError

    def geodesic_jvp(self, p, dp, q, dq, t, dt):
        """(γ(p, q; t), its derivative) for ambient variations dp, dq of the endpoints and dt of t."""
        raise NotImplementedError

    def exp_jvp(self, p, v, dv):
        """(exp_p v, its ambient derivative along the tangent variation dv), p fixed."""
        raise NotImplementedError

    def weighted_log_sum(self, x, points, weights):
        """Σ_k w_k log_x b_k (N, T) for x (N, d), points (N, K, d), weights (N, K): minus the gradient of the
        weighted Karcher cost, the one primitive the means spend their time in (fused by curved spaces)."""
        return weighted_sum(weights, self.log(x[:, None, :], points))

    def mean_velocity(self, x, points, weights, dweights):
        """d/dt of the weighted Karcher mean x(t) of fixed `points` (..., K, d) whose weights (..., K) move at rate
        dweights (implicit differentiation of Σ w_k log_x b_k = 0); ambient coordinates."""
        raise NotImplementedError

    def project(self, points):
        """The nearest points on the manifold (used after checking they are within `tolerance`)."""
        return points

    # --- derived operations (override only for speed) -----------------------------------------------------------
    def geodesic(self, p, q, t):
        """γ(p, q; t) = exp_p(t log_p q); t broadcasts against the leading axes."""
        return self.exp(p, np.asarray(t, dtype=float)[..., None] * self.log(p, q))

    def geodesic_prepare(self, p, q):
        """Per-pair work of γ(p, q; ·), reused when the same pair is evaluated at many t."""
        return p, self.log(p, q)

    def geodesic_prepared(self, prepared, t):
        p, v = prepared
        return self.exp(p, np.asarray(t, dtype=float)[..., None] * v)

    def transport(self, p, q, v):
        return np.einsum("...ij,...j->...i", self.transport_matrix(p, q), v)

    def transport_matrix_back(self, p, q, v):
        """Parallel transport T_q → T_p along the geodesic, where v = log_p q is already known."""
        return self.transport_matrix(q, p)

    def transport_back(self, p, q, v, w):
        """Parallel transport of w ∈ T_q to T_p along the geodesic, where v = log_p q is already known."""
        return np.einsum("...ij,...j->...i", self.transport_matrix_back(p, q, v), w)

    def transport_along(self, p, v, w):
        """Parallel transport of w ∈ T_p to T_{exp_p v} along t ↦ exp_p(t v) (|v| below the injectivity radius)."""
        return self.transport(p, self.exp(p, v), w)

    def canonical(self, points):
        """A representation of a sequence of points (axis -2) that is continuous from one point to the next."""
        return points

    def check_points(self, points, what="points"):
        """Validated float array of points on the manifold; raises ManifoldError naming the first bad index."""
        points = real_array(points, what, copy=True)
        if points.ndim == 0 or points.shape[-1] != self.point_dim:
            raise ManifoldError(
                f"{what}: expected arrays with a last axis of length {self.point_dim} for {self!r}, "
                f"got shape {points.shape}"
            )
        bad = ~np.isfinite(points).all(axis=-1)
        if bad.any():
            raise ManifoldError(f"{what}: non-finite value at index {_first_index(bad)}")
        off = self.distance_from_manifold(points) > self.tolerance
        if off.any():
            raise ManifoldError(
                f"{what}: point at index {_first_index(off)} is off {self!r} "
                f"(by {self.distance_from_manifold(points)[off].max():.3g}, tolerance {self.tolerance:g})"
            )
        return self.project(points)

    def distance_from_manifold(self, points):
        return np.zeros(points.shape[:-1])

    def check_unique_geodesics(self, p, q, what, pair_names=None, distances=None):
        """Raise where consecutive points have no unique minimizing geodesic (at or near the cut locus).

        The message names the first bad pair as "i and i+1", or as pair_names(i) where given. Returns the distances
        d(p, q) (None on a space without a cut locus); ``distances``: the same, if the caller has them."""
        if not np.isfinite(self.injectivity_radius):
            return None
        d = self.dist(p, q) if distances is None else distances
        far = self.near_cut_locus(d)
        if far.any():
            i = _first_index(far)
            if pair_names is not None:
                pair = pair_names(i)
            else:
                pair = f"{i} and {i + 1}" if isinstance(i, int) else f"at index {i} and the next one"
            raise ManifoldError(
                f"{what} {pair} are {self.cut_locus_name} (distance {d[far].max():.6g} rad): "
                "no unique shortest path joins them; add a point in between"
            )
        return d

    def near_cut_locus(self, distances):
        """Where geodesic lengths reach the injectivity radius (within CUT_LOCUS_MARGIN): no unique geodesic."""
        return np.asarray(distances) >= self.injectivity_radius * (1.0 - CUT_LOCUS_MARGIN)

    cut_locus_name = "antipodal"


class Euclidean(Manifold):
    """R^d with the standard metric; geodesics are straight lines."""

    is_flat = True

    def __init__(self, d=3):
        if int(d) != d or d < 1:
            raise ValueError(f"Euclidean(d): d must be a positive integer, got {d!r}")
        self.point_dim = self.tangent_dim = int(d)

    def __repr__(self):
        return f"Euclidean({self.point_dim})"

    def exp(self, p, v):
        return p + v

    def log(self, p, q):
        return q - p

    def dist(self, p, q):
        return norm(q - p)

    def geodesic(self, p, q, t):
        return p + np.asarray(t, dtype=float)[..., None] * (q - p)

    def transport_matrix(self, p, q):
        shape = np.broadcast_shapes(p.shape, q.shape)[:-1]
        return np.broadcast_to(np.eye(self.point_dim), shape + (self.point_dim, self.point_dim))

    def transport(self, p, q, v):
        return np.array(v, dtype=float)

    def transport_back(self, p, q, v, w):
        return np.array(w, dtype=float)

    def transport_along(self, p, v, w):
        return np.array(w, dtype=float)

    def geodesic_jvp(self, p, dp, q, dq, t, dt):
        t = np.asarray(t, dtype=float)[..., None]
        return p + t * (q - p), dp + t * (dq - dp) + np.asarray(dt, dtype=float)[..., None] * (q - p)

    def exp_jvp(self, p, v, dv):
        return p + v, np.array(dv, dtype=float)

    def mean_velocity(self, x, points, weights, dweights):
        return np.einsum("...k,...kd->...d", dweights, points)


def real_array(values, what, copy=False):
    """values as a float array; raises ManifoldError on complex numbers (numpy's cast to float would silently drop
    their imaginary parts)."""
    array = np.asarray(values)
    if np.iscomplexobj(array):
        raise ManifoldError(f"{what}: complex numbers are not accepted (got {array.dtype}); give real coordinates")
    return np.array(array, dtype=float) if copy else np.asarray(array, dtype=float)


def norm(x, keepdims=False):
    """Euclidean norms along the last axis (as np.linalg.norm, several times faster on stacks of short vectors)."""
    out = np.sqrt(np.einsum("...i,...i->...", x, x))
    return out[..., None] if keepdims else out


def weighted_sum(weights, vectors):
    """Σ_k w_k v_k for weights (N, K) and vectors (N, K, T) (as a stack of 1 × K products: several times faster
    than the equivalent einsum)."""
    return (weights[:, None, :] @ vectors)[:, 0]


def _first_index(mask):
    index = np.argwhere(mask)[0]
    return int(index[0]) if len(index) == 1 else tuple(int(i) for i in index)
