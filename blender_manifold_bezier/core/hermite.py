"""Euclidean cubic splines in Hermite form on non-uniform knots, from consecutive differences only.

Both solvers see the data only through δ_i = d_{i+1} - d_i (they are translation invariant), which is what lets
the manifold code feed them differences developed along the data (see `development`) instead of far lifts. The
results are Hermite data: the slopes m_i of the natural spline (a tridiagonal system from C² continuity and zero
end curvature), and for smoothing the node offsets e_i = p_i - d_i with their slopes m_i. The smoothing spline is
solved in Reinsch form (second derivatives at the knots as unknowns), whose condition does not grow with lam / h³;
with three pins or more, where that form degenerates, as a block-tridiagonal system on (e_i, m_i) from the segment
stiffnesses ∫‖γ''‖² of `segment_stiffness`, which is then well conditioned (docs/math.md, section 5).
"""

import numpy as np

from .banded import solve_block_tridiagonal


def segment_stiffness(h):
    """∫‖γ''‖² of the cubic Hermite segment of length h, as (..., 4, 4) matrices on (p0, m0, p1, m1)."""
    h = np.asarray(h, dtype=float)[..., None, None]
    unit = np.array(
        [
            [12.0, 6.0, -12.0, 6.0],
            [6.0, 4.0, -6.0, 2.0],
            [-12.0, -6.0, 12.0, -6.0],
            [6.0, 2.0, -6.0, 4.0],
        ]
    )
    # Entry (a, b) scales as h^-(3 - [a is a slope] - [b is a slope]).
    order = np.array([2, 1, 2, 1])
    return unit * h ** -(order[:, None] + order[None, :] - 1)


def natural_slopes(delta, h, fixed=None, values=None):
    """Slopes m (n+1, k) of the natural cubic spline with knot spacings h (n,) and differences delta (n, k).

    fixed (n+1,) bool, values (n+1, k): slopes prescribed at some knots (m_j = values[j] where fixed[j]); the
    spline is then C² at the other knots only, with zero end curvature at a free end (a fixed slope splits it into
    independent natural splines with clamped ends)."""
    delta = np.asarray(delta, dtype=float)
    h = np.asarray(h, dtype=float)
    n = len(h)
    lower = np.zeros((n + 1, 1, 1))
    diag = np.zeros((n + 1, 1, 1))
    upper = np.zeros((n + 1, 1, 1))
    rhs = np.zeros((n + 1, 1, delta.shape[1]))
    slope = delta / h[:, None]
    diag[0], upper[0], rhs[0, 0] = 2.0, 1.0, 3.0 * slope[0]
    diag[n], lower[n], rhs[n, 0] = 2.0, 1.0, 3.0 * slope[-1]
    if n > 1:
        hl, hr = h[:-1], h[1:]  # spacing left and right of interior knot j = 1..n-1
        lower[1:n, 0, 0] = hr
        diag[1:n, 0, 0] = 2.0 * (hl + hr)
        upper[1:n, 0, 0] = hl
        rhs[1:n, 0] = 3.0 * (hr[:, None] * slope[:-1] + hl[:, None] * slope[1:])
    if fixed is not None and np.any(fixed):
        fixed = np.asarray(fixed, dtype=bool)
        lower[fixed] = upper[fixed] = 0.0
        diag[fixed] = 1.0
        rhs[fixed, 0] = np.asarray(values, dtype=float)[fixed]
    return solve_block_tridiagonal(lower, diag, upper, rhs)[:, 0]


def smoothing_offsets_and_slopes(delta, h, lam, weights=None):
    """The cubic smoothing spline: minimizes Σ w_i ‖p_i - d_i‖² + lam ∫‖γ''‖² over C¹ piecewise cubics with knots
    at the data (its minimizer is the natural smoothing spline, as scipy's make_smoothing_spline(w=weights)).

    weights (n+1,): w_i >= 0 (default 1); w_i = inf pins node i to its data point (e_i = 0 exactly).

    Returns the offsets e = p - d (n+1, k) and the slopes m (n+1, k), to float64 rounding relative to the data for
    any lam / h³ (at most two pins: the Reinsch form of `_reinsch`; more: the Hermite form of `_smoothing_system`,
    whose limit problem is then the interpolation of the pins). Past lam / h³ ≈ 1e16 the result is the lam → ∞ limit
    to rounding: the (weighted) least-squares line, or with pins the natural spline through them. Raises ValueError
    where the knots or weights are too extreme for float64 (a non-finite result)."""
    delta = np.asarray(delta, dtype=float)
    h = np.asarray(h, dtype=float)
    pinned = np.zeros(len(h) + 1, dtype=bool) if weights is None else np.isinf(weights)
    if np.count_nonzero(pinned) >= 2:
        offsets, slopes = _hermite_offsets_and_slopes(delta, h, lam, weights)
    elif weights is None or np.all(weights > 0.0):
        offsets, slopes = _reinsch(delta, h, lam, None if weights is None else 1.0 / weights)
    else:
        offsets, slopes = _skipping_zero_weights(delta, h, lam, weights)
    if not (np.isfinite(offsets).all() and np.isfinite(slopes).all()):
        raise ValueError(f"smoothing: no finite solution in float64 for lam = {lam:g} with knot spacings from "
                         f"{h.min():g} to {h.max():g}: the times are too close together (or the weights too "
                         "extreme) for this lam")
    return offsets, slopes


def _hermite_offsets_and_slopes(delta, h, lam, weights=None):
    """The smoothing system in Hermite form (unknowns e_i, m_i). Its condition does not grow with lam only where
    the energy has no null space left, i.e. with at least two pinned nodes (no line but the one through them is
    free); with fewer, the lines' part of the offsets would be held by W / lam alone."""
    stiffness, system = _smoothing_system(h, lam, weights)
    # The segment sees p_{i+1} - p_i = δ_i + e_{i+1} - e_i: δ_i enters like an offset of node i+1.
    rhs = np.zeros((len(stiffness) + 1, 2, delta.shape[1]))
    rhs[:-1] -= stiffness[:, :2, 2, None] * delta[:, None, :]
    rhs[1:] -= stiffness[:, 2:, 2, None] * delta[:, None, :]
    pinned = None if weights is None else np.isinf(weights)
    if pinned is not None and pinned.any():
        rhs[pinned, 0] = 0.0  # the equation of a pinned offset reads e_j = 0
    x = solve_block_tridiagonal(*system, rhs)
    return x[:, 0], x[:, 1]


def _reinsch(delta, h, lam, inverse_weights=None):
    """Offsets and slopes from the Reinsch form: γ (second derivatives at the interior knots) solves

        (R + lam Qᵀ W⁻¹ Q) γ = Qᵀ y,    e = -lam W⁻¹ Q γ,

    R the tridiagonal (h_{i-1} + h_i)/3, h_i/6 matrix, Q the second-difference matrix (Qᵀ y only needs the steps).
    For lam > 1 the system is divided by lam and solved for u = lam γ, so that nothing overflows. Its matrix is SPD
    and pentadiagonal and its condition stays bounded as lam / h³ grows: Qᵀ W⁻¹ Q is definite (Q has full column
    rank; with at most two pins W⁻¹ Q still has), so the large-lam system tends to the projection onto the
    least-squares line instead of becoming singular, as the Hermite form (whose energy vanishes on lines) does.
    inverse_weights (n+1,): 1/w_i (0 for a pin), None for unit weights. Solved as a block-tridiagonal system of
    2 × 2 blocks (pairs of rows)."""
    n = len(h)
    slope = delta / h[:, None]
    size = n - 1  # interior knots
    if size == 0:  # two knots: the line through them
        return np.zeros((2, delta.shape[1])), np.repeat(slope, 2, axis=0)
    inv_w = np.ones(n + 1) if inverse_weights is None else np.asarray(inverse_weights, dtype=float)
    big = lam > 1.0
    r_scale, q_scale = (1.0 / lam, 1.0) if big else (1.0, lam)
    hl, hr = h[:-1], h[1:]
    # Column j of Q (knot j = 1..n-1): 1/h_{j-1}, -1/h_{j-1} - 1/h_j, 1/h_j at knots j-1, j, j+1.
    a, c, b = 1.0 / hl, -1.0 / hl - 1.0 / hr, 1.0 / hr
    band0 = r_scale * (hl + hr) / 3.0 + q_scale * (a * a * inv_w[:-2] + c * c * inv_w[1:-1] + b * b * inv_w[2:])
    band1 = r_scale * h[1:-1] / 6.0 + q_scale * (c[:-1] * a[1:] * inv_w[1:-2] + b[:-1] * c[1:] * inv_w[2:-1])
    band2 = q_scale * b[:-2] * a[2:] * inv_w[2:-2]  # B[j, j+2]
    rhs = slope[1:] - slope[:-1]
    v = _solve_pentadiagonal(band0, band1, band2, rhs)
    gamma, u = (v / lam, v) if big else (v, lam * v)
    zero = np.zeros((1, delta.shape[1]))
    gamma = np.concatenate((zero, gamma, zero))
    u = np.concatenate((zero, u, zero))
    change = np.diff(u, axis=0) / h[:, None]  # D_i = (u_{i+1} - u_i) / h_i, so that (Q u)_i = D_i - D_{i-1}
    offsets = np.concatenate((change, zero)) - np.concatenate((zero, change))
    offsets *= -inv_w[:, None]
    secant = slope + np.diff(offsets, axis=0) / h[:, None]
    slopes = np.empty_like(offsets)
    slopes[:-1] = secant - h[:, None] / 6.0 * (2.0 * gamma[:-1] + gamma[1:])
    slopes[-1] = secant[-1] + h[-1] / 6.0 * (gamma[-2] + 2.0 * gamma[-1])
    return offsets, slopes


def _solve_pentadiagonal(band0, band1, band2, rhs):
    """x (m, k) with B x = rhs for the symmetric pentadiagonal B (diagonal band0 (m,), B[j, j+1] = band1 (m-1,),
    B[j, j+2] = band2 (m-2,)), as a block-tridiagonal system of consecutive pairs of rows (padded by an identity
    row to an even size)."""
    m = len(band0)
    pairs = -(-m // 2)
    size = 2 * pairs
    full = lambda band, fill: np.concatenate((band, np.full(size - len(band), fill)))  # noqa: E731
    d0, d1, d2 = full(band0, 1.0), full(band1, 0.0), full(band2, 0.0)
    diag = np.empty((pairs, 2, 2))
    diag[:, 0, 0], diag[:, 1, 1] = d0[0::2], d0[1::2]
    diag[:, 0, 1] = diag[:, 1, 0] = d1[0::2]
    upper = np.zeros((pairs, 2, 2))  # rows 2b, 2b+1 against columns 2b+2, 2b+3
    upper[:-1, 0, 0] = d2[0:-2:2]
    upper[:-1, 1, 0] = d1[1:-1:2]
    upper[:-1, 1, 1] = d2[1:-2:2]
    lower = np.zeros_like(upper)
    lower[1:] = upper[:-1].transpose(0, 2, 1)
    b = np.zeros((size, rhs.shape[1]))
    b[:m] = rhs
    return solve_block_tridiagonal(lower, diag, upper, b.reshape(pairs, 2, -1)).reshape(size, -1)[:m]


def _skipping_zero_weights(delta, h, lam, weights):
    """The smoothing spline when some weights are 0 and at most one point is pinned: there the spline has no knot
    (its third derivative jumps by w_i (y_i - g_i) = 0), so it is the smoothing spline of the other knots (a line
    beyond the first and the last of them), evaluated at the skipped ones."""
    kept = np.flatnonzero(weights > 0.0)
    times = np.concatenate(([0.0], np.cumsum(h)))
    # The steps between kept knots, summed from the steps (only differences enter).
    level = np.concatenate((np.zeros((1, delta.shape[1])), np.cumsum(delta, axis=0)))
    sub_h = np.diff(times[kept])
    sub_delta = np.add.reduceat(delta[: kept[-1]], kept[:-1], axis=0)
    sub_offsets, sub_slopes = _reinsch(sub_delta, sub_h, lam, 1.0 / weights[kept])
    # Knot i lies on the piece from kept knot a (the last one at or before i; the first kept knot for those before
    # it) to the next kept knot b; beyond the first and the last kept knot the spline is the line of its end slope.
    piece = np.clip(np.searchsorted(kept, np.arange(len(times)), side="right") - 1, 0, len(kept) - 1)
    after = np.minimum(piece + 1, len(kept) - 1)
    a, b = kept[piece], kept[after]
    outside = (piece == len(kept) - 1) | (np.arange(len(times)) < kept[0])
    dt = (times - times[a])[:, None]
    span = np.where(outside, 1.0, times[b] - times[a])[:, None]
    s = np.where(outside[:, None], 0.0, dt / span)
    rise = level[b] - level[a] + sub_offsets[after] - sub_offsets[piece]  # g_b - g_a
    ma, mb = sub_slopes[piece], sub_slopes[after]
    # The cubic Hermite piece relative to g_a (s = 0 at the kept knots and outside, where the line dt·m_a is left).
    value = rise * (3.0 - 2.0 * s) * s * s + span * (ma * s * (1.0 - s) ** 2 + mb * s * s * (s - 1.0))
    value += np.where(outside[:, None], dt * ma, 0.0)
    slopes = 6.0 * rise * s * (1.0 - s) / span + ma * (1.0 - s) * (1.0 - 3.0 * s) + mb * s * (3.0 * s - 2.0)
    offsets = sub_offsets[piece] + value - (level - level[a])
    return offsets, slopes


def _smoothing_system(h, lam, weights=None):
    """lam·K_i per segment and the block-tridiagonal normal matrix W_e + lam ΣK_i on node unknowns (e_j, m_j), both
    divided by lam when lam > 1 (the same solution; nothing overflows).

    W_e = diag(w) on the offsets (the identity without weights). A pinned node (w_j = inf) has e_j = 0: its offset
    equation becomes e_j = 0 and the offset's column is removed from the other equations (it multiplies zero), so
    the system stays symmetric positive definite."""
    h = np.asarray(h, dtype=float)
    n = len(h)
    data_scale, k = (1.0 / lam, segment_stiffness(h)) if lam > 1.0 else (1.0, lam * segment_stiffness(h))
    # Segment i couples node i (rows 0:2) and node i+1 (rows 2:4).
    diag = np.zeros((n + 1, 2, 2))
    diag[:, 0, 0] = data_scale * (1.0 if weights is None else np.where(np.isinf(weights), 0.0, weights))
    diag[:-1] += k[:, :2, :2]
    diag[1:] += k[:, 2:, 2:]
    upper = np.zeros((n + 1, 2, 2))
    lower = np.zeros((n + 1, 2, 2))
    upper[:-1] = k[:, :2, 2:]
    lower[1:] = k[:, 2:, :2]
    if weights is not None and np.isinf(weights).any():
        pinned = np.isinf(weights)
        diag[pinned, 0, :] = (1.0, 0.0)
        diag[pinned, 1, 0] = 0.0
        lower[pinned, 0, :] = 0.0
        upper[pinned, 0, :] = 0.0
        upper[np.flatnonzero(pinned[1:]), :, 0] = 0.0  # column e_j in row j-1
        lower[np.flatnonzero(pinned[:-1]) + 1, :, 0] = 0.0  # column e_j in row j+1
    return k, (lower, diag, upper)
