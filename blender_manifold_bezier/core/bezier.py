"""Bézier curves of any degree on a manifold: geodesic De Casteljau and the Bernstein-weighted Karcher mean
(MATH.md §1), each with its derivative in the curve parameter. Written once against `Manifold`."""

import warnings
from math import comb

import numpy as np

from .manifold import ManifoldError

EVALUATIONS = ("casteljau", "karcher", "blended")

KARCHER_TOL = 1e-13
KARCHER_MAX_ITER = 60


def bernstein(degree, s, order=0):
    """Bernstein weights B_k(s), k = 0..degree, as (..., degree+1), or their `order`-th derivative in s."""
    s = np.asarray(s, dtype=float)[..., None]
    k = np.arange(degree + 1)

    def basis(deg, j):
        if deg < 0:
            return np.zeros(np.broadcast_shapes(s.shape, j.shape))
        valid = (j >= 0) & (j <= deg)
        jj = np.clip(j, 0, deg)
        coef = np.array([comb(deg, int(i)) for i in np.atleast_1d(jj)]).reshape(jj.shape)
        return np.where(valid, coef * s**jj * (1.0 - s) ** (deg - jj), 0.0)

    if order == 0:
        return basis(degree, k)
    if order == 1:
        return degree * (basis(degree - 1, k - 1) - basis(degree - 1, k))
    raise ValueError("bernstein: only order 0 and 1 are provided")


def casteljau(manifold, level_one, s):
    """Geodesic De Casteljau from the prepared first level (`Manifold.geodesic_prepare` of consecutive control
    points, arrays (..., degree, ...)); s broadcasts against the leading axes. Returns (..., point_dim)."""
    s = np.asarray(s, dtype=float)
    points = manifold.geodesic_prepared(level_one, s[..., None])
    while points.shape[-2] > 1:
        points = manifold.geodesic(points[..., :-1, :], points[..., 1:, :], s[..., None])
    return points[..., 0, :]


def casteljau_jvp(manifold, control_points, s, ds):
    """Point and derivative of the De Casteljau curve when s moves at rate ds (control points fixed)."""
    s = np.asarray(s, dtype=float)[..., None]
    ds = np.broadcast_to(np.asarray(ds, dtype=float)[..., None], s.shape)
    points = control_points
    velocities = np.zeros(np.broadcast_shapes(points.shape, s.shape + (1,)))
    points = np.broadcast_to(points, velocities.shape)
    while points.shape[-2] > 1:
        points, velocities = manifold.geodesic_jvp(
            points[..., :-1, :], velocities[..., :-1, :], points[..., 1:, :], velocities[..., 1:, :], s, ds
        )
    return points[..., 0, :], velocities[..., 0, :]


def weighted_mean(manifold, points, weights, start):
    """The weighted Karcher mean argmin_x Σ w_k d²(x, b_k) (MATH.md §1b), vectorized over leading axes.

    points (..., K, d), weights (..., K) non-negative summing to 1, start (..., d). Riemannian gradient steps
    x ← exp_x(Σ w_k log_x b_k); only samples not yet converged are updated."""
    x = np.array(start, dtype=float)
    flat_x = x.reshape(-1, x.shape[-1])
    flat_b = np.broadcast_to(points, x.shape[:-1] + points.shape[-2:]).reshape((-1,) + points.shape[-2:])
    flat_w = np.broadcast_to(weights, x.shape[:-1] + weights.shape[-1:]).reshape(-1, weights.shape[-1])
    active = np.arange(len(flat_x))
    for _ in range(KARCHER_MAX_ITER):
        xa = flat_x[active]
        step = np.einsum("nk,nkd->nd", flat_w[active], manifold.log(xa[:, None, :], flat_b[active]))
        size = np.linalg.norm(step, axis=-1)
        flat_x[active] = manifold.exp(xa, step)
        active = active[size > KARCHER_TOL]
        if len(active) == 0:
            break
    else:
        warnings.warn(
            f"weighted Karcher mean: {len(active)} samples did not converge in {KARCHER_MAX_ITER} iterations",
            RuntimeWarning,
            stacklevel=2,
        )
    return flat_x.reshape(x.shape)


def bezier(manifold, control_points, s, *, evaluation="casteljau"):
    """One Bézier curve of any degree on `manifold`.

    control_points: (k+1, d), k >= 1; s in [0, 1], scalar or (m,) -> (d,) or (m, d).
    evaluation: "casteljau" (geodesic De Casteljau, Popiel–Noakes) or "karcher" (Bernstein-weighted mean)."""
    if evaluation not in ("casteljau", "karcher"):
        raise ValueError(f"bezier: evaluation must be 'casteljau' or 'karcher', got {evaluation!r}")
    cps = manifold.check_points(control_points, "control_points")
    if cps.ndim != 2 or len(cps) < 2:
        raise ManifoldError(f"control_points: expected shape (k+1, {manifold.point_dim}) with k >= 1, got {cps.shape}")
    manifold.check_unique_geodesics(cps[:-1], cps[1:], "control points")
    s = np.asarray(s, dtype=float)
    if not np.isfinite(s).all() or (s < 0.0).any() or (s > 1.0).any():
        raise ValueError("bezier: s must be finite and within [0, 1]")
    level_one = manifold.geodesic_prepare(cps[:-1], cps[1:])
    level_one = tuple(np.broadcast_to(a, s.shape + a.shape) for a in level_one)
    value = casteljau(manifold, level_one, s)
    if evaluation == "karcher":
        value = weighted_mean(manifold, cps, bernstein(len(cps) - 1, s), value)
    return value
