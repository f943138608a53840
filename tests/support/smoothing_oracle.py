"""An exact oracle for the cubic smoothing spline (rational arithmetic, no code under test): the minimizer of
Σ w_i (g(t_i) - y_i)² + lam ∫ g''² over natural cubic splines with knots t, on non-uniform knots, with weights
(w_i = 0 ignores a point, w_i = inf interpolates it), and its limit lam → ∞.

It solves the Reinsch optimality conditions in their saddle-point form, for the values g at the knots and
u = lam γ (γ: the second derivatives at the interior knots, zero at the ends):

    W (g - y) + Q u = 0,    Qᵀ g - R u / lam = 0,

R the tridiagonal (h_{i-1} + h_i)/3, h_i/6 matrix and Q the second-difference matrix of the knots (the first rows
are the data term's gradient, the second say that γ are the second derivatives of the spline through g). A pinned
point's row reads g_i = y_i instead. Every float enters as the exact rational it represents, and the linear system
is solved by Gaussian elimination in `fractions.Fraction`, so the result is exact (to one rounding when converted
back to float); lam = inf drops R / lam (the limit problem)."""

import math
from fractions import Fraction

import numpy as np


def smoothing_spline(times, values, lam, weights=None):
    """Exact values g (n, k) and slopes g' (n, k) at the knots of the smoothing spline of values (n,) or (n, k)."""
    values = np.asarray(values, dtype=float)
    columns = values.reshape(len(values), -1)
    results = [_one_column(times, columns[:, j], lam, weights) for j in range(columns.shape[1])]
    g = np.array([[float(x) for x in r[0]] for r in results]).T
    slopes = np.array([[float(x) for x in r[1]] for r in results]).T
    return g.reshape(values.shape), slopes.reshape(values.shape)


def least_squares_line(times, values, weights=None):
    """Exact values (n, k) and slope (k,) of the weighted least-squares line of values (n,) or (n, k) (pinned
    points, w = inf, are not supported here)."""
    values = np.asarray(values, dtype=float)
    columns = values.reshape(len(values), -1)
    t = [Fraction(x) for x in np.asarray(times, dtype=float)]
    w = [Fraction(1)] * len(t) if weights is None else [Fraction(x) for x in np.asarray(weights, dtype=float)]
    sw = sum(w)
    mean_t = sum(wi * ti for wi, ti in zip(w, t)) / sw
    stt = sum(wi * (ti - mean_t) ** 2 for wi, ti in zip(w, t))
    lines, slopes = [], []
    for j in range(columns.shape[1]):
        y = [Fraction(x) for x in columns[:, j]]
        mean_y = sum(wi * yi for wi, yi in zip(w, y)) / sw
        slope = sum(wi * (ti - mean_t) * (yi - mean_y) for wi, ti, yi in zip(w, t, y)) / stt
        lines.append([float(mean_y + slope * (ti - mean_t)) for ti in t])
        slopes.append(float(slope))
    return np.array(lines).T.reshape(values.shape), np.array(slopes)


def _one_column(times, values, lam, weights):
    t = [Fraction(x) for x in np.asarray(times, dtype=float)]
    y = [Fraction(x) for x in values]
    n = len(t)
    h = [t[i + 1] - t[i] for i in range(n - 1)]
    inv_lam = Fraction(0) if math.isinf(lam) else 1 / Fraction(lam)
    w = [None if weights is not None and math.isinf(x) else Fraction(1 if weights is None else x)
         for x in (np.ones(n) if weights is None else np.asarray(weights, dtype=float))]
    # Unknowns: g_0..g_{n-1} at 0..n-1, u_1..u_{n-2} at n..2n-3. Rows: one per g_i, then one per u_j.
    q = {}  # (i, j) -> Q[i, j] for knot i, interior knot j
    for j in range(1, n - 1):
        q[j - 1, j] = 1 / h[j - 1]
        q[j, j] = -1 / h[j - 1] - 1 / h[j]
        q[j + 1, j] = 1 / h[j]
    u = lambda j: n + j - 1  # noqa: E731
    rows = []
    for i in range(n):
        if w[i] is None:  # pinned
            rows.append(({i: Fraction(1)}, y[i]))
            continue
        row = {i: w[i]} if w[i] else {}
        for j in range(max(1, i - 1), min(n - 2, i + 1) + 1):
            row[u(j)] = q[i, j]
        rows.append((row, w[i] * y[i]))
    for j in range(1, n - 1):
        row = {i: q[i, j] for i in (j - 1, j, j + 1)}
        row[u(j)] = -(h[j - 1] + h[j]) / 3 * inv_lam
        if j > 1:
            row[u(j - 1)] = -h[j - 1] / 6 * inv_lam
        if j < n - 2:
            row[u(j + 1)] = -h[j] / 6 * inv_lam
        rows.append(({k: v for k, v in row.items() if v}, Fraction(0)))
    x = _solve(rows, 2 * n - 2)
    g = x[:n]
    gamma = [Fraction(0)] + [x[u(j)] * inv_lam for j in range(1, n - 1)] + [Fraction(0)]
    slopes = [(g[i + 1] - g[i]) / h[i] - h[i] * (2 * gamma[i] + gamma[i + 1]) / 6 for i in range(n - 1)]
    slopes.append((g[-1] - g[-2]) / h[-1] + h[-1] * (gamma[-2] + 2 * gamma[-1]) / 6)
    return g, slopes


def _solve(rows, size):
    """Gauss-Jordan elimination on sparse rows ({column: Fraction}, rhs), exact; raises if singular."""
    rows = [(dict(r), b) for r, b in rows]
    pivots = {}
    remaining = list(range(len(rows)))
    for column in range(size):
        pick = next((r for r in remaining if rows[r][0].get(column)), None)
        if pick is None:
            raise ZeroDivisionError("singular system")
        remaining.remove(pick)
        prow, pb = rows[pick]
        scale = prow[column]
        for r in remaining:
            factor = rows[r][0].get(column)
            if factor:
                row, b = rows[r]
                factor = factor / scale
                for k, v in prow.items():
                    value = row.get(k, 0) - factor * v
                    if value:
                        row[k] = value
                    else:
                        row.pop(k, None)
                rows[r] = (row, b - factor * pb)
        pivots[column] = pick
    x = [Fraction(0)] * size
    for column in reversed(range(size)):
        row, b = rows[pivots[column]]
        x[column] = (b - sum(v * x[k] for k, v in row.items() if k != column)) / row[column]
    return x
