"""Euclidean cubic splines on a closed loop in Hermite form, with a holonomy at the seam: the periodic counterparts
of `hermite.natural_slopes` and `hermite.smoothing_offsets_and_slopes`, in O(n) work and memory whatever lam is.

The loop has n nodes and n segments, segment n-1 joining node n-1 back to node 0. Its steps δ_0 … δ_{n-1} are
given in one developed tangent space (`development`, the closing step included); going once around the loop, the
development comes back to node 0 turned by the holonomy H, an orthogonal matrix of that space (the identity on a
flat space). So the unknowns y_j of node j (its slope; when smoothing, its offset and slope) are those of an open
chain of nodes 0 … n whose last node is node 0 again, developed once more around the loop: y_n = H y_0.

**Solve.** Fix y_0 = z; the open chain's equations at the inner nodes 1 … n-1 (a block-tridiagonal system with
scalar blocks, the same for every column) give y_1 … y_{n-1} as a particular solution plus the responses to the
end values z and H z. Those responses do not depend on the data: 2b extra columns of one banded solve (b unknowns a
node). The equations of nodes 0 and n, which are the same node, are merged into row_0 + Hᵀ row_n (the gradient of
the smoothing objective in y_0; for interpolation, C² at the seam), and become a small system in z alone, of size
b·T per track (T the dimension of the tangent space), whose T × T blocks are flat I + β (Hᵀ - I) + γ (H - I):
the flat part is the equation on R^d, the others vanish with the holonomy's deviation from I.

**Strong smoothing.** The energy does not change when every offset moves by one constant vector, so as lam grows
the seam system loses, in the offsets, everything but a term of order 1/lam, which would be computed as the
difference of terms of order 1: lam = 1e16 would leave nothing of it. That row is written instead as what it is
exactly (the energy's gradient sums to zero over the nodes): Σ_j w_j e_j, plus the holonomy's term. So on R^d the
offsets keep their weighted mean zero to rounding for any lam, and as lam → ∞ the fit goes to the weighted mean
(a constant), smoothly, with nothing to overflow: times are measured in mean spacings, the weights relative to
the largest one, and the system is scaled by 1/lam instead of lam once lam passes 1 in those units. Beyond
`MAX_SMOOTHING` (lam in those units) the data term is kept at 1 / MAX_SMOOTHING of the energy's, which is then the
limit to rounding; with a holonomy, whose rounding would decide the fit first, beyond `CURVED_SMOOTHING` · n⁴.
"""

import numpy as np

from .banded import solve_block_tridiagonal
from .hermite import segment_stiffness

#: lam / (mean spacing³ · largest weight) beyond which the fit is solved as at this value (the limit, to rounding:
#: the data term's share is then far below a float's resolution for any loop that fits in memory).
MAX_SMOOTHING = 1e200
#: the same with a holonomy, times n⁴ (n the loop's nodes). The holonomy's rounding (about 1e-16) enters the
#: offsets' merged row, whose own size falls like 1/lam: past this, the rounding would decide the fit. Here the
#: loop's slowest mode is damped by 1 / (1 + lam (2π / n)⁴) in mean spacings, below 1e-12 of the data's spread.
CURVED_SMOOTHING = 1e10


def natural_slopes(delta, h, holonomy=None):
    """Slopes m (..., n, T) of the closed (periodic) cubic spline with knot spacings h (n,) and developed steps
    delta (..., n, T) (the last one closing the loop), C² everywhere, the seam included: there, in the frame of
    node 0, the arriving curve is turned by holonomy (..., T, T) (None: the identity) before it is compared.
    On R^d (no holonomy) this is scipy's CubicSpline(bc_type="periodic")."""
    delta = np.asarray(delta, dtype=float)
    h = np.asarray(h, dtype=float)
    n = len(h)
    slope = _columns(delta) / h[:, None, None]  # (n, m, T)
    lower, diag, upper = (np.zeros((n + 1, 1, 1)) for _ in range(3))
    rhs = np.zeros((n + 1, 1) + slope.shape[1:])
    # C² at an inner knot j: h_j m_{j-1} + 2 (h_{j-1} + h_j) m_j + h_{j-1} m_{j+1} = 3 (h_j s_{j-1} + h_{j-1} s_j).
    lower[1:n, 0, 0] = h[1:]
    diag[1:n, 0, 0] = 2.0 * (h[:-1] + h[1:])
    upper[1:n, 0, 0] = h[:-1]
    rhs[1:n, 0] = 3.0 * (h[1:, None, None] * slope[:-1] + h[:-1, None, None] * slope[1:])
    # The curvatures leaving node 0 and arriving at node n, scaled so that row_0 + Hᵀ row_n is C² at the seam.
    diag[0, 0, 0], upper[0, 0, 0], rhs[0, 0] = 2.0 * h[-1], h[-1], 3.0 * h[-1] * slope[0]
    lower[n, 0, 0], diag[n, 0, 0], rhs[n, 0] = h[0], 2.0 * h[0], 3.0 * h[0] * slope[-1]
    return _from_columns(_solve(lower, diag, upper, rhs, _tracks(holonomy))[:, 0], delta.shape)


def smoothing_offsets_and_slopes(delta, h, lam, weights=None, holonomy=None):
    """The closed cubic smoothing spline: minimizes Σ w_j ‖e_j‖² + lam ∫‖γ''‖² over closed C¹ piecewise cubics
    with knots at the nodes, whose developed node positions are the data polygon (steps delta (..., n, T), the
    last one closing the loop) moved by the offsets e_j, the seam turned by holonomy (..., T, T) (None: the
    identity), as in `natural_slopes`.

    h (n,) knot spacings; lam > 0; weights (n,): w_j >= 0 (default 1), w_j = inf pins node j (e_j = 0).
    Returns the offsets e (..., n, T) and the slopes m (..., n, T) of nodes 0 … n-1."""
    delta = np.asarray(delta, dtype=float)
    h = np.asarray(h, dtype=float)
    n = len(h)
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    pinned = np.isinf(w)
    largest = w[~pinned].max(initial=0.0)
    scale = largest if largest > 0.0 else 1.0
    w = np.where(pinned, 0.0, w / scale)
    # Times in mean spacings, slopes per mean spacing: lam becomes lam / spacing³ (and relative to the weights).
    spacing = h.mean()
    limit = MAX_SMOOTHING if holonomy is None else CURVED_SMOOTHING * n**4
    smoothing = min(lam / scale / spacing**3, limit) if spacing**3 > 0.0 else limit
    data_weight, energy_weight = (1.0, smoothing) if smoothing <= 1.0 else (1.0 / smoothing, 1.0)
    k = segment_stiffness(h / spacing)  # (n, 4, 4) on (e_i, m_i, e_{i+1}, m_{i+1})
    lower, diag, upper = (np.zeros((n + 1, 2, 2)) for _ in range(3))
    diag[:-1] += k[:, :2, :2]
    diag[1:] += k[:, 2:, 2:]
    upper[:-1] = k[:, :2, 2:]
    lower[1:] = k[:, 2:, :2]
    # The segment sees p_{i+1} - p_i = δ_i + e_{i+1} - e_i: δ_i enters like an offset of node i+1.
    steps = _columns(delta)
    rhs = np.zeros((n + 1, 2) + steps.shape[1:])
    rhs[:-1] -= k[:, :2, 2, None, None] * steps[:, None]
    rhs[1:] -= k[:, 2:, 2, None, None] * steps[:, None]
    # Offset rows are energy_weight · K + data_weight · W (the slope rows are K alone, whatever lam).
    for a in (lower, diag, upper, rhs):
        a[:, 0] *= energy_weight
    node_weights = np.append(data_weight * w, 0.0)  # node n is node 0: its data counted once
    diag[:, 0, 0] += node_weights
    if pinned.any():
        _pin(lower, diag, upper, rhs, np.append(pinned, pinned[0]))
        translation = None  # a pinned node holds the loop in place: no offset is free
    else:
        translation = node_weights
    x = _solve(lower, diag, upper, rhs, _tracks(holonomy), translation)
    return _from_columns(x[:, 0], delta.shape), _from_columns(x[:, 1], delta.shape) / spacing


def _pin(lower, diag, upper, rhs, pinned):
    """Pinned offsets (pinned (n+1,) bool) in place: their rows become e_j = 0 and their columns are dropped."""
    diag[pinned, 0, :] = (1.0, 0.0)
    diag[pinned, 1, 0] = 0.0
    lower[pinned, 0, :] = 0.0
    upper[pinned, 0, :] = 0.0
    rhs[pinned, 0] = 0.0
    upper[np.flatnonzero(pinned[1:]), :, 0] = 0.0  # column e_j in row j-1
    lower[np.flatnonzero(pinned[:-1]) + 1, :, 0] = 0.0  # column e_j in row j+1


def _solve(lower, diag, upper, rhs, holonomy, translation=None):
    """y_0 … y_{n-1} (n, b, m, T) of the closed chain: lower, diag, upper (n+1, b, b) are the open chain's blocks
    on nodes 0 … n (the same for every column), rhs (n+1, b, m, T), with y_n = H y_0 for the holonomy H (m, T, T)
    (None: the identity) and the equations of nodes 0 and n merged into row_0 + Hᵀ row_n.

    translation (n+1,): the data weights of the offsets (kind 0), when the rest of the offset rows annihilates a
    constant offset (K u = 0 for u: every offset 1, every slope 0); their merged row is then written as the sum
    rule Σ_j w_j e_j + ((Hᵀ - I) row_n)_e (module docstring), which stays exact however small the weights are."""
    n = len(diag) - 1
    b = diag.shape[-1]
    m, t = rhs.shape[-2:]
    eye = np.eye(b)
    # The inner equations (nodes 1 … n-1) for the data and for the responses to the end values: the right end
    # alone (y_n = unit of each kind), and both ends alone (y_0 = y_n = unit), or, for the constant offset, its
    # deviation g' from 1 (M (u + g') = data weights · u at the inner nodes, so M_inner g' = -w u).
    responses = np.zeros((n - 1, b, 2 * b))
    responses[-1, :, :b] -= upper[n - 1]
    responses[0, :, b:] -= lower[1]
    responses[-1, :, b:] -= upper[n - 1]
    if translation is not None:
        responses[:, :, b] = 0.0
        responses[:, 0, b] = -translation[1:n]
    columns = np.concatenate((rhs[1:n].reshape(n - 1, b, m * t), responses), axis=-1)
    inner = solve_block_tridiagonal(lower[1:n], diag[1:n], upper[1:n], columns)
    particular = inner[..., : m * t].reshape(n - 1, b, m, t)
    right, both = inner[..., m * t : m * t + b], inner[..., m * t + b :].copy()  # (n-1, b, b): row kind, end kind

    def row_0(first, at_0):  # the equations of node 0 (without their right-hand side) given y_0 and y_1
        return diag[0] @ at_0 + upper[0] @ first

    def row_n(last, at_n):
        return lower[n] @ last + diag[n] @ at_n

    zero = np.zeros((b, b))
    a0, an = row_0(both[0], eye), row_n(both[-1], eye)  # (row kind, end kind): both ends at the unit
    b0, bn = row_0(right[0], zero), row_n(right[-1], eye)  # the right end alone
    if translation is not None:
        # Both ends at offset 1: the whole chain is u + g'; M u is the data weights times u (K u = 0).
        a0[:, 0] = upper[0] @ both[0, :, 0] + translation[0] * eye[0]
        an[:, 0] = lower[n] @ both[-1, :, 0] + translation[n] * eye[0]
        both[:, 0, 0] += 1.0
    # The merged equations, rows c: Σ_a (flat_ca I + β_ca (Hᵀ - I) + γ_ca (H - I)) z_a = merged_c (b, m, T). The
    # flat part is the equation on a flat space; the other terms vanish with the holonomy's deviation from I.
    flat, beta, gamma = a0 + an, an - bn, b0
    g0 = np.einsum("cb,bmt->cmt", upper[0], particular[0]) - rhs[0]  # the rows at y_0 = y_n = 0
    gn = np.einsum("cb,bmt->cmt", lower[n], particular[-1]) - rhs[n]
    turn_gn = np.zeros_like(gn) if holonomy is None else np.einsum("mst,bms->bmt", holonomy, gn) - gn  # (Hᵀ-I) g_n
    merged = -(g0 + gn + turn_gn)
    if translation is not None:
        # The offset rows: Σ_j w_j e_j + ((Hᵀ - I) g_n)_e = 0, the sum over the whole chain 0 … n.
        ends = (translation[0] + translation[n]) * eye[0]  # the end values' offsets, for the offset end kind
        flat[0] = translation[1:n] @ both[:, 0, :] + ends  # Σ_j w_j e_j of "both ends at the unit"
        gamma[0] = translation[1:n] @ right[:, 0, :] + translation[n] * eye[0] - bn[0]
        merged[0] = -np.einsum("j,jmt->mt", translation[1:n], particular[:, 0]) - turn_gn[0]
    z = _seam(flat, beta, gamma, merged, holonomy)  # (b, m, T)
    turned_z = z if holonomy is None else np.einsum("mts,bms->bmt", holonomy, z)  # H z
    y = np.empty((n, b, m, t))
    y[0] = z
    y[1:] = particular + np.einsum("jca,amt->jcmt", both, z) + np.einsum("jca,amt->jcmt", right, turned_z - z)
    return y


def _seam(flat, beta, gamma, rhs, holonomy):
    """z (b, m, T) from Σ_a (flat_ca I + β_ca (Hᵀ - I) + γ_ca (H - I)) z_a = rhs_c (rhs (b, m, T), H (m, T, T) or
    None: the identity), rows equilibrated (the offset rows of strong smoothing are far smaller than the others)."""
    b, m, t = rhs.shape
    if holonomy is None:
        row = np.abs(flat).max(axis=1, keepdims=True)
        return np.linalg.solve(flat / row, rhs.reshape(b, m * t) / row).reshape(b, m, t)
    eye = np.eye(t)
    turned = holonomy - eye
    blocks = (flat[None, :, None, :, None] * eye[None, None, :, None, :]
              + beta[None, :, None, :, None] * np.swapaxes(turned, -1, -2)[:, None, :, None, :]
              + gamma[None, :, None, :, None] * turned[:, None, :, None, :])  # (m, c, i, a, j)
    matrix = blocks.reshape(m, b * t, b * t)
    vector = np.moveaxis(rhs, 1, 0).reshape(m, b * t)
    row = np.abs(matrix).max(axis=2)
    z = np.linalg.solve(matrix / row[..., None], (vector / row)[..., None])[..., 0]
    return np.moveaxis(z.reshape(m, b, t), 0, 1)


def _tracks(holonomy):
    """(..., T, T) -> (m, T, T), the tracks flattened (None stays None)."""
    return None if holonomy is None else np.asarray(holonomy, dtype=float).reshape((-1,) + holonomy.shape[-2:])


def _columns_shape(x):
    """(m, T) of the tracks (..., n, T) flattened."""
    return (int(np.prod(x.shape[:-2], dtype=int)), x.shape[-1])


def _columns(x):
    """(..., n, T) -> (n, m, T): sequence-major, the tracks flattened."""
    return np.moveaxis(x, -2, 0).reshape((x.shape[-2],) + _columns_shape(x))


def _from_columns(y, shape):
    """(n, m, T) -> (..., n, T) of the given shape."""
    return np.moveaxis(y.reshape((shape[-2],) + tuple(shape[:-2]) + (shape[-1],)), 0, -2)
