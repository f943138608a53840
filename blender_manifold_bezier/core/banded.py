"""Block-tridiagonal linear systems by cyclic reduction: O(n) work in O(log n) vectorized numpy steps.

No pivoting: meant for the symmetric positive definite or strictly diagonally dominant systems of the spline
solvers, where cyclic reduction (a symmetric permutation of Gaussian elimination) is stable.
"""

import numpy as np


def solve_block_tridiagonal(lower, diag, upper, rhs):
    """Solve lower[i] x[i-1] + diag[i] x[i] + upper[i] x[i+1] = rhs[i] for i = 0..n-1.

    lower, diag, upper: (n, b, b) blocks (lower[0] and upper[n-1] are ignored); rhs: (n, b, k).
    Returns x: (n, b, k)."""
    lower = np.array(lower, dtype=float)
    diag = np.asarray(diag, dtype=float)
    upper = np.array(upper, dtype=float)
    rhs = np.asarray(rhs, dtype=float)
    lower[0] = 0.0
    upper[-1] = 0.0
    return _reduce(lower, diag, upper, rhs)


def _reduce(lower, diag, upper, rhs):
    n = len(diag)
    if n == 1:
        return _mm(_inverse(diag), rhs)
    # Eliminate the odd unknowns: each odd row gives x_odd in terms of its even neighbours.
    odd = slice(1, None, 2)
    inv_odd = _inverse(diag[odd])
    n_odd = len(inv_odd)
    # Even row j sees odd rows j-1 (for j >= 2... i.e. all even j > 0) and j+1 (for j + 1 < n).
    even_lo = lower[0::2]
    even_up = upper[0::2]
    m = len(even_lo)
    new_diag = diag[0::2].copy()
    new_rhs = rhs[0::2].copy()
    new_lower = np.zeros_like(even_lo)
    new_upper = np.zeros_like(even_up)
    # Left neighbour (odd row j-1) of even rows j = 2, 4, ...: alpha = lower_j inv(diag_{j-1}).
    alpha = _mm(even_lo[1:], inv_odd[: m - 1])
    new_diag[1:] -= _mm(alpha, upper[odd][: m - 1])
    new_rhs[1:] -= _mm(alpha, rhs[odd][: m - 1])
    new_lower[1:] = -_mm(alpha, lower[odd][: m - 1])
    # Right neighbour (odd row j+1) of even rows j = 0, 2, ... with j + 1 < n.
    k = n_odd
    beta = _mm(even_up[:k], inv_odd)
    new_diag[:k] -= _mm(beta, lower[odd])
    new_rhs[:k] -= _mm(beta, rhs[odd])
    new_upper[:k] = -_mm(beta, upper[odd])
    x_even = _reduce(new_lower, new_diag, new_upper, new_rhs)
    # Back-substitute the odd unknowns.
    right = np.zeros_like(rhs[odd])
    has_right = 2 * np.arange(n_odd) + 2 < n
    right[has_right] = _mm(upper[odd][has_right], x_even[1 : 1 + has_right.sum()])
    x_odd = _mm(inv_odd, rhs[odd] - _mm(lower[odd], x_even[:n_odd]) - right)
    x = np.empty_like(rhs)
    x[0::2] = x_even
    x[odd] = x_odd
    return x


def _mm(a, b):
    """Stacked matrix products a @ b; for blocks of size <= 2 as broadcast multiply-adds, about twice as fast as
    numpy's matmul on such tiny matrices."""
    if a.shape[-1] > 2:
        return a @ b
    out = a[..., :, 0, None] * b[..., None, 0, :]
    for k in range(1, a.shape[-1]):
        out += a[..., :, k, None] * b[..., None, k, :]
    return out


def _inverse(blocks):
    """Inverses of (m, b, b) blocks; for b <= 2 in closed form (numpy's batched inv is slow on tiny blocks), the
    2 × 2 one by LU with partial pivoting, which keeps LAPACK's accuracy on the ill-conditioned blocks of strong
    smoothing (Cramer's rule loses a digit there)."""
    b = blocks.shape[-1]
    if b == 1:
        return 1.0 / blocks
    if b > 2:
        return np.linalg.inv(blocks)
    a, c, d, e = blocks[:, 0, 0], blocks[:, 0, 1], blocks[:, 1, 0], blocks[:, 1, 1]
    swap = np.abs(d) > np.abs(a)
    a, c, d, e = np.where(swap, d, a), np.where(swap, e, c), np.where(swap, a, d), np.where(swap, c, e)
    factor = d / a
    schur = e - factor * c
    inverse = np.empty_like(blocks)
    inverse[:, 0, 0] = (1.0 + c * factor / schur) / a
    inverse[:, 0, 1] = -c / (a * schur)
    inverse[:, 1, 0] = -factor / schur
    inverse[:, 1, 1] = 1.0 / schur
    # The inverse of the row-swapped matrix, with its columns swapped back.
    return np.where(swap[:, None, None], inverse[:, :, ::-1], inverse)
