"""Control points of C¹ Bézier surfaces on an M×N grid, written once against `Manifold`.

Every construction here produces *node vectors*: three tangent vectors (X, Y, Z) at each grid point p_ij, stored as
an array (m, n, 3, tangent_dim). They describe the 3×3 block of control points around p_ij, offsets a, b ∈ {-1, 0, 1}
in the two grid directions, which on R^d is the bilinear block

    b_{3i+a, 3j+b} = p_ij + α·X + β·Y + α·β·Z,       X = ∂_u s / 3,  Y = ∂_v s / 3,  Z = ∂_uv s / 9

with α = −h_{i−1}, 0, h_i for a = −1, 0, 1 and β = −k_{j−1}, 0, k_j for b (h, k the knot spacings in u and v, all 1
on the default knots; the derivatives are in the real parameters). The Euclidean C¹ conditions of a composite
bicubic Bézier surface say exactly that these blocks are bilinear in (α, β).
`surface.py` turns node vectors into control points on the manifold, in the form the chosen evaluation needs.

Two constructions:

- `natural_node_vectors` (the default): the tensorized natural cubic spline. Each column (and each row) of the grid
  is *developed* along its broken geodesic as the curves are (`development`): the consecutive logs, parallel
  transported into the tangent space of the column's first point, feed the natural-spline slope solver, and the
  slopes are carried back. That gives X (columns) and Y (rows); Z is the natural-spline derivative of the X field
  along the rows (developed the same way), averaged with that of Y along the columns. On R^d this is exactly the
  tensor-product natural bicubic spline; on data lying on one geodesic it is the 1-D natural spline in arc length.
- `optimal_node_vectors` (Absil, Gousenbourger, Striewski, Wirth, SIIMS 2016): the node vectors minimizing the
  bending energy ∫∫ ‖∂₁₁‖² + 2‖∂₁₂‖² + ‖∂₂₂‖² of every patch, with the patch's 16 control points written in the
  tangent space of each of its 4 corners c as log_c(q) + P_{q→c}(α X_q + β Y_q + α β Z_q) (q the node owning the
  control point, P parallel transport) and the energies of the 4 charts averaged. The energy is quadratic in the
  node vectors; its SPD normal equations are solved matrix-free by block-Jacobi preconditioned conjugate gradients.
  On R^d it is the exact minimizer of the bending energy over C¹ bicubic interpolants. On non-uniform knots the
  energy is that of the real parameters: each patch's terms weighted by its spacings (`real_parameter_weights`).

`bending_energy` evaluates that same tangent-space energy for any node vectors (on R^d: the exact bending energy of
the Euclidean surface), so the two constructions can be compared.
"""

from math import comb

import numpy as np

from . import hermite
from .development import develop, develop_points, from_columns, to_columns, undevelop
from .manifold import ManifoldError

CG_TOL = 1e-10
CG_MAX_ITER = 1000


# --- natural (tensorized) construction -------------------------------------------------------------------------
def natural_node_vectors(manifold, grid, u_times=None, v_times=None):
    """Node vectors (m, n, 3, T) of the tensorized natural cubic spline through `grid` (m, n, d) at the knots
    u_times (m,) × v_times (n,) (default 0..m-1 × 0..n-1); the derivatives are in those real parameters."""
    h_u, h_v = knot_spacings(grid, u_times, v_times)
    # Developments along the columns (each column j as a sequence in i: frames T_{p_ij} → T_{p_0j}, in (n, m)
    # layout) and along the rows (frames T_{p_ij} → T_{p_i0}, in (m, n) layout).
    frames_u, _, developed_u = develop_points(manifold, _swap(grid))
    frames_v, _, developed_v = develop_points(manifold, grid)
    du = _swap(_natural_derivative(frames_u, developed_u, h_u))
    dv = _natural_derivative(frames_v, developed_v, h_v)
    # The mixed derivative: of the u-derivative along v and of the v-derivative along u, averaged (equal on R^d;
    # the average keeps the construction symmetric under transposing the grid).
    duv = _natural_derivative(frames_v, np.diff(develop(frames_v, du), axis=-2), h_v)
    dvu = _swap(_natural_derivative(frames_u, np.diff(develop(frames_u, _swap(dv)), axis=-2), h_u))
    return np.stack((du / 3.0, dv / 3.0, (duv + dvu) / 18.0), axis=2)


def knot_spacings(grid, u_times=None, v_times=None):
    """The knot spacings (m-1,), (n-1,) of a grid (m, n, ·) at the knots u_times × v_times (None: unit spacing)."""
    m, n = grid.shape[:2]
    return tuple(np.ones(count - 1) if times is None else np.diff(times) for times, count in ((u_times, m),
                                                                                                (v_times, n)))


def _swap(a):
    return np.swapaxes(a, 0, 1)


def _natural_derivative(frames, developed, spacing):
    """Natural-spline slopes along axis -2 at the knot spacing (m-1,), from the developed consecutive differences
    (k, m-1, T) of k sequences; returned in each point's own tangent space, (k, m, T)."""
    slopes = hermite.natural_slopes(to_columns(developed), spacing)
    return undevelop(frames, from_columns(slopes, developed.shape[:-2]))


# --- the bending energy and the optimal construction ------------------------------------------------------------
def _bernstein_polynomials(degree=3):
    x = np.polynomial.Polynomial([0.0, 1.0])
    return [comb(degree, k) * x**k * (1 - x) ** (degree - k) for k in range(degree + 1)]


def _gram(order_a, order_b):
    """∫_0^1 B_i^(order_a) B_k^(order_b) for the cubic Bernstein basis, (4, 4)."""
    basis = _bernstein_polynomials()
    out = np.empty((4, 4))
    for i, bi in enumerate(basis):
        for k, bk in enumerate(basis):
            integral = (bi.deriv(order_a) * bk.deriv(order_b)).integ()
            out[i, k] = integral(1.0) - integral(0.0)
    return out


def patch_energy_terms():
    """The three terms of the bending energy of a bicubic Bézier patch over [0,1]² with control points b_rs ∈ R^d,
    as K (4, 4, 4, 4) with Σ K[r,s,r',s'] <b_rs, b_r's'>: ∫∫ ‖∂₁₁β‖², ∫∫ ‖∂₂₂β‖² and 2 ∫∫ ‖∂₁₂β‖²."""
    m0, m1, m2 = _gram(0, 0), _gram(1, 1), _gram(2, 2)
    return np.einsum("ik,jl->ijkl", m2, m0), np.einsum("ik,jl->ijkl", m0, m2), 2.0 * np.einsum("ik,jl->ijkl", m1, m1)


def patch_energy_matrix():
    """K (4, 4, 4, 4): the bending energy of a bicubic Bézier patch over [0,1]² with control points b_rs ∈ R^d is
    Σ K[r,s,r',s'] <b_rs, b_r's'> = ∫∫ ‖∂₁₁β‖² + 2‖∂₁₂β‖² + ‖∂₂₂β‖²."""
    uu, vv, uv = patch_energy_terms()
    return uu + vv + uv


def real_parameter_weights(h_u, h_v):
    """The weights of the three `patch_energy_terms` that give the bending energy in the real parameters of a patch
    over a rectangle h_u × h_v (u = u_i + h_u t1, v = v_j + h_v t2): ∂_uu = ∂₁₁ / h_u², ∂_uv = ∂₁₂ / (h_u h_v),
    ∂_vv = ∂₂₂ / h_v², du dv = h_u h_v dt1 dt2."""
    return h_v / h_u**3, h_u / h_v**3, 1.0 / (h_u * h_v)


# Patch layout: the 16 control points (r, s) of patch (i, j) belong to its 4 corners q = qa + 2·qb (node
# (i + qa, j + qb)), each owning a 2×2 sub-block; r = 2·qa + a', s = 2·qb + b' with a', b' ∈ {0, 1}. The offset of
# row r from its owner is OFFSET[r] knot spacings: rows 3i, 3i+1 are offsets 0, h_i of node i; rows 3i+2, 3i+3 are
# -h_i, 0 of node i+1 (h_i the patch's spacing in u, 1 on the default knots; likewise the columns in v).
_OFFSET = np.array([0.0, 1.0, -1.0, 0.0])
_CORNERS = ((0, 0), (1, 0), (0, 1), (1, 1))


def _block_layout():
    """(coef (4q, 2, 2, 3): the offsets (a, b, ab) of each owner's 4 control points at unit spacing, and the patch
    rows and columns (r, s) of those points (16,), (16,) in owner-block order)."""
    coef = np.zeros((4, 2, 2, 3))
    rs = np.zeros((4, 2, 2, 2), dtype=int)
    for q, (qa, qb) in enumerate(_CORNERS):
        for a in range(2):
            for b in range(2):
                r, s = 2 * qa + a, 2 * qb + b
                rs[q, a, b] = r, s
                coef[q, a, b] = _OFFSET[r], _OFFSET[s], _OFFSET[r] * _OFFSET[s]
    return coef, rs[..., 0].reshape(-1), rs[..., 1].reshape(-1)


_COEF, _FLAT_R, _FLAT_S = _block_layout()
_COEF4 = _COEF.reshape(4, 4, 3)  # (owner q, its 4 points (a', b'), X/Y/Z)
_C = np.zeros((16, 12))
for _q in range(4):
    _C[4 * _q : 4 * _q + 4, 3 * _q : 3 * _q + 3] = _COEF4[_q]


class _Stiffness:
    """A patch energy matrix K (4, 4, 4, 4) in the layouts the tangent energy works in:

    by_owner  (4q', 12 (q, k), 3k'): K on the node vectors, Kc[(q, k), (q', k')] = Σ C[q a' b', k] K16[(q a' b'),
              (q' a'' b'')] C[q' a'' b'', k'] (K16 the matrix in owner-block order);
    owners    (4, 4): K summed over each owner's 4 points;
    const     (4q, 3k, 4q'): Kc summed over owner q''s 4 points (the coupling of node vectors with constant offsets);
    diagonal  (4q, 3, 3): the owner-diagonal blocks of Kc."""

    def __init__(self, k):
        k16 = k[_FLAT_R[:, None], _FLAT_S[:, None], _FLAT_R[None, :], _FLAT_S[None, :]]
        kc = _C.T @ k16 @ _C
        self.by_owner = np.ascontiguousarray(kc.reshape(12, 4, 3).transpose(1, 0, 2))
        self.owners = k16.reshape(4, 4, 4, 4).sum(axis=(1, 3))
        self.const = np.einsum("qak,qar->qkr", _COEF4, k16.reshape(4, 4, 4, 4).sum(axis=3))
        k6 = k16.reshape(4, 2, 2, 4, 2, 2)
        self.diagonal = np.stack([np.einsum("abk,abcd,cdl->kl", _COEF[q], k6[q, :, :, q], _COEF[q]) for q in range(4)])


_UNIT = _Stiffness(patch_energy_matrix())  # every patch at unit spacing (the default knots)
_TERMS = tuple(_Stiffness(k) for k in patch_energy_terms())


class _TangentEnergy:
    """The tangent-space bending energy E(U) = ¼ Σ_patches Σ_corners c (x_c + r_c)ᵀ K_p (x_c + r_c) of node vectors U,
    x_c the transported node offsets and r_c = log_c(owner), written as E = ½ Uᵀ H U − bᵀ U + e₀, H = ½ Σ_c L_cᵀ K L_c.

    Per patch, H couples owner q (vector k, coordinate s) with owner q' (k', s') by Kc[q k, q' k'] · R_qq'[s, s']:
    Kc = Cᵀ K C is K on the node vectors and R_qq' = Σ_c P_{q→c}ᵀ P_{q'→c} (precomputed). Arrays keep the patch
    axis last ("structure of arrays": U is (3, T, m, n)), so every product is one large BLAS call or a handful of
    elementwise passes. On a flat space the 4 charts coincide up to a translation, which K ignores: R = 4 I.

    On knots other than the default 0..m-1 × 0..n-1, patch p over h_u × h_v has K_p = Σ of the three
    `patch_energy_terms` with its `real_parameter_weights`, and its node offsets are a h_u X + b h_v Y + ab h_u h_v Z:
    Kc_p = D_p (Σ w_p Kc) D_p with D_p = diag(h_u, h_v, h_u h_v) on each owner's (X, Y, Z)."""

    def __init__(self, manifold, grid, u_times=None, v_times=None):
        m, n = grid.shape[:2]
        self.shape = (m, n)
        self.patches = (m - 1) * (n - 1)
        h_u, h_v = knot_spacings(grid, u_times, v_times)
        if np.all(h_u == 1.0) and np.all(h_v == 1.0):
            self.terms, self.scale = ((_UNIT, None),), None
        else:
            h_u, h_v = np.repeat(h_u, n - 1), np.tile(h_v, m - 1)  # per patch
            self.terms = tuple(zip(_TERMS, real_parameter_weights(h_u, h_v)))
            self.scale = np.stack((h_u, h_v, h_u * h_v))  # (3, P): D_p
        corners = np.stack([grid[qa : m - 1 + qa, qb : n - 1 + qb] for qa, qb in _CORNERS], axis=2)
        corners = corners.reshape(self.patches, 4, -1)  # (P, 4, d)
        self.flat = manifold.is_flat
        c = corners[:, :1, None] if self.flat else corners[:, :, None]
        logs = manifold.log(c, corners[:, None, :])  # (P, charts, 4q, T): owner q seen from corner c
        self.tangent_dim = t = logs.shape[-1]
        weight = 4.0 if self.flat else 1.0
        if self.flat:
            self.pairs = None
            rotated = weight * np.broadcast_to(logs, (self.patches, 4, 4, t))  # [p, q, q'] = Σ_c log_c(q')
        else:
            transports = manifold.transport_matrix(corners[:, None, :], c)  # T_q → T_c, (P, 4c, 4q, T, T)
            a = np.ascontiguousarray(transports.transpose(0, 1, 3, 2, 4)).reshape(self.patches, 4 * t, 4 * t)
            at = np.swapaxes(a, 1, 2)  # [p, (q, s), (c, t)]
            # Σ_c P_{q→c}ᵀ log_c(q') as [p, q, q', s]
            rotated = (at @ np.swapaxes(logs, 2, 3).reshape(self.patches, 4 * t, 4)).reshape(self.patches, 4, t, 4)
            rotated = rotated.transpose(0, 1, 3, 2)
            pairs = at @ a  # [(q, s), (q', s')]
            self.pairs = np.ascontiguousarray(pairs.reshape(self.patches, 4, t, 4, t).transpose(1, 3, 2, 4, 0))
        # b = −½ Σ_c L_cᵀ K r_c, with r_c constant over each owner's 4 points.
        per_patch = -0.5 * self._weighted(lambda k: np.einsum("qkr,pqrs->qksp", k.const, rotated))  # (4q, 3k, T, P)
        self.b = self._scatter(self._scaled(per_patch))
        # e₀ = ¼ Σ_c r_cᵀ K r_c
        if self.scale is None:
            gram = np.tensordot(logs, logs, axes=([0, 1, 3], [0, 1, 3]))
            e0 = float(np.sum(_UNIT.owners * gram))
        else:
            gram = np.einsum("pcqt,pcrt->qrp", logs, logs)
            e0 = float(np.sum(self._weighted(lambda k: k.owners[..., None] * gram)))
        self.e0 = 0.25 * weight * e0

    def _weighted(self, term):
        """Σ over the energy's terms of term(stiffness), an array (..., P), times the term's per-patch weights."""
        total = None
        for stiffness, weights in self.terms:
            value = term(stiffness)
            if weights is not None:
                value = value * weights
            total = value if total is None else total + value
        return total

    def _scaled(self, per_patch):
        """D_p applied to node-vector arrays (4q, 3k, T, P) per patch corner."""
        return per_patch if self.scale is None else per_patch * self.scale[:, None, :]

    def _gather(self, u):
        """(3, T, m, n) node arrays -> (4q, 3, T, P) per patch corner."""
        m, n = self.shape
        out = np.stack([u[:, :, qa : m - 1 + qa, qb : n - 1 + qb] for qa, qb in _CORNERS])
        return out.reshape(out.shape[:3] + (self.patches,))

    def _scatter(self, per_patch):
        """(4q, 3, T, P) per patch corner -> (3, T, m, n), summed over the patches sharing a node."""
        m, n = self.shape
        per_patch = per_patch.reshape(per_patch.shape[:3] + (m - 1, n - 1))
        out = np.zeros(per_patch.shape[1:3] + (m, n))
        for q, (qa, qb) in enumerate(_CORNERS):
            out[:, :, qa : m - 1 + qa, qb : n - 1 + qb] += per_patch[q]
        return out

    def hessian(self, u):
        """H U for node vectors in (3, T, m, n) layout."""
        t, patches = self.tangent_dim, self.patches
        x = self._scaled(self._gather(u)).reshape(4, 3, t * patches)
        g = self._weighted(lambda k: (k.by_owner @ x).reshape(4, 12, t, patches))  # (4q', 12 (q, k), T, P)
        g = g.reshape(4, 4, 3, t, patches)  # (q', q, k, s', P)
        if self.pairs is None:
            return self._scatter(self._scaled(2.0 * g.sum(axis=0)))
        return self._scatter(self._scaled(0.5 * np.einsum("qrsup,rqkup->qksp", self.pairs, g)))

    def energy(self, u):
        return 0.5 * float(np.vdot(u, self.hessian(u))) - float(np.vdot(self.b, u)) + self.e0

    def block_diagonal_inverse(self):
        """The inverses (3, 3, m, n) of the (3, 3) diagonal blocks of H: the transports are orthogonal, so they are
        those of the Euclidean problem (times the identity on the tangent coordinates)."""
        m, n = self.shape
        blocks = self._weighted(lambda k: np.broadcast_to(k.diagonal[..., None], k.diagonal.shape + (self.patches,)))
        if self.scale is not None:
            blocks = blocks * self.scale[:, None] * self.scale[None, :]  # (4q, 3, 3, P)
        blocks = np.moveaxis(blocks.reshape(4, 3, 3, m - 1, n - 1), (1, 2), (3, 4))
        out = np.zeros((m, n, 3, 3))
        # Each patch contributes its per-owner block once per corner chart (4 charts), times ½ (H = ½ Σ Lᵀ K L).
        for q, (qa, qb) in enumerate(_CORNERS):
            out[qa : m - 1 + qa, qb : n - 1 + qb] += 2.0 * blocks[q]
        return np.linalg.inv(out).transpose(2, 3, 0, 1)


def _to_layout(u):
    """(m, n, 3, T) -> (3, T, m, n)."""
    return np.ascontiguousarray(np.asarray(u, dtype=float).transpose(2, 3, 0, 1))


def _from_layout(u):
    return np.ascontiguousarray(u.transpose(2, 3, 0, 1))


def bending_energy(manifold, grid, node_vectors, u_times=None, v_times=None):
    """The tangent-space bending energy of the surface with these node vectors (m, n, 3, T) at the knots u_times ×
    v_times (default 0..m-1 × 0..n-1; see the module docstring); on R^d, the exact ∫∫ ‖∂_uu s‖² + 2‖∂_uv s‖² +
    ‖∂_vv s‖² du dv of the composite bicubic surface in those real parameters."""
    return _TangentEnergy(manifold, grid, u_times, v_times).energy(_to_layout(node_vectors))


def optimal_node_vectors(manifold, grid, start=None, *, u_times=None, v_times=None, tol=CG_TOL,
                         max_iter=CG_MAX_ITER):
    """Node vectors (m, n, 3, T) minimizing the tangent-space bending energy at the knots u_times × v_times (default
    0..m-1 × 0..n-1), and a dict of solver information (iterations, relative residual, energy). Block-Jacobi
    preconditioned conjugate gradients, matrix-free, from `start` (default: the natural node vectors)."""
    problem = _TangentEnergy(manifold, grid, u_times, v_times)
    b = problem.b
    x = _to_layout(natural_node_vectors(manifold, grid, u_times, v_times) if start is None else start)
    precond = problem.block_diagonal_inverse()  # (3, 3, m, n)

    def apply_precond(r):
        return sum(precond[:, l, None] * r[l] for l in range(3))

    r = b - problem.hessian(x)
    z = apply_precond(r)
    p = z.copy()
    rz = float(np.vdot(r, z))
    norm_b = float(np.linalg.norm(b))
    scale = norm_b if norm_b > 0.0 else 1.0
    residual = float(np.linalg.norm(r)) / scale
    iterations = 0
    while residual > tol and iterations < max_iter:
        hp = problem.hessian(p)
        curvature = float(np.vdot(p, hp))
        if curvature <= 0.0:
            break
        alpha = rz / curvature
        x += alpha * p
        r -= alpha * hp
        iterations += 1
        residual = float(np.linalg.norm(r)) / scale
        z = apply_precond(r)
        rz_new = float(np.vdot(r, z))
        p = z + (rz_new / rz) * p
        rz = rz_new
    if residual > max(tol, 1e-8):
        raise ManifoldError(
            f"optimal control points: conjugate gradients did not converge ({iterations} iterations, relative "
            f"residual {residual:.3g})"
        )
    info = {"iterations": iterations, "residual": residual, "energy": problem.energy(x)}
    return _from_layout(x), info
