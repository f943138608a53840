"""One factorization of the cubic smoothing (or natural) spline system, shared by every right-hand side.

Tracks that share their times share the spline's matrix, so it is factored once and its two triangular solves run
for all right-hand sides at once (`hermite` instead solves each column's block-tridiagonal Hermite system by cyclic
reduction, rebuilding the matrix every call).

The system is the Reinsch form of the smoothing spline: with γ the second derivatives at the interior knots,

    (R + lam QᵀQ) γ = Qᵀ y,    offsets e = g - y = -lam Q γ,

R the tridiagonal (h_{i-1} + h_i)/3, h_i/6 matrix and Q the n × (n-2) second-difference matrix of the knots. The
matrix is symmetric positive definite and pentadiagonal; it is factored LDLᵀ (`_ldl`) and the forward and backward
substitutions are the two-term recurrences of `Recurrence`, run blocked. Only differences of y enter, so the
right-hand sides are the steps between consecutive points (on a manifold: the developed steps). lam = 0 gives the
natural spline (γ_0 = γ_{n-1} = 0). On R^d this equals `hermite.smoothing_offsets_and_slopes` / `natural_slopes`
(and scipy's make_smoothing_spline / CubicSpline(bc_type="natural")).
"""

import math

import numpy as np

#: the solve runs in float32 while 48 lam / h_min⁴ (about a third of its condition number) is at most this, else in
#: float64: the offsets e = -lam Q γ cancel more of γ's rounding as lam / h⁴ grows. Measured on SO(3) motion (1°
#: jitter, keys one frame apart, largest distance of a float32 fit to the float64 fixed point), float32 solve against
#: float64: cutoff 9.3 frames (48 lam = 227) 2.7e-7° / 2.5e-7°, 4× faster motion 5.9e-6° / 5.7e-6°; cutoff 16
#: (2018) 2.0e-6° / 6.6e-7°, 4× faster 1.6e-5° / 4.5e-6°; cutoff 30 (24 946) 4.3e-5° / 3.9e-6°, 4× faster 1.6e-4°
#: / 6.2e-6°.
F32_SOLVE_CONDITION = 2100.0


class Recurrence:
    """z_i = b_i - c1_i z_{i-1} - c2_i z_{i-2} (i = 0..N-1, z_{-1} = z_{-2} = 0) for right-hand sides of N = count ·
    block rows, for fixed coefficients (count, block): blocked, each numpy step serving one row of every block at
    once (`_solve`; `SmoothingFactor.solve_curvature` holds the rows position-major).

    Inside block k the solution is its particular solution (zero entry state) plus G_k u_k, G_k (block, 2) being the
    block's response to its entry state u_k = (z_{kB-2}, z_{kB-1}); the G_k are made once with the coefficients.
    (The triangular factors of the SPD band matrices here have decaying responses, so the blocking is stable.)"""

    def __init__(self, c1, c2, block):
        self.block = block
        self.count = len(c1) // block
        assert self.count * block == len(c1)
        self.c1 = np.asarray(c1, dtype=float).reshape(self.count, block)
        self.c2 = np.asarray(c2, dtype=float).reshape(self.count, block)
        # Blocks with the same coefficients (bit for bit) have the same response: on uniform knots all the blocks
        # inside (the factor's rows are constant there), so only the few different ones are made.
        kinds, kind = _distinct_rows(self.c1, self.c2)
        g = np.zeros((block + 2, 2, len(kinds)))  # rows 0, 1: the entry state (position-major: contiguous steps)
        g[0, 0] = g[1, 1] = 1.0
        c1, c2 = self.c1[kinds], self.c2[kinds]
        rows = block  # rows of the response made: past them it has decayed to zeros
        for t in range(block):
            np.multiply(c1[:, t], g[t + 1], out=g[t + 2])
            g[t + 2] += c2[:, t] * g[t]
            np.negative(g[t + 2], out=g[t + 2])
            if t % 8 == 7 and np.abs(g[t + 1 : t + 3]).max() < 1e-20:  # decayed past float64's rounding: zeros on
                rows = t + 1
                break
        #: whether the response reaches the block's last rows (which carry its state into the next block)
        self.spans_block = rows == block
        self._size = np.abs(g[2 : rows + 2]).max(axis=(1, 2))
        self._responses = g[2 : rows + 2]  # (rows, 2, kinds): each kind's response to each entry value
        self._kind = kind  # (count,): each block's kind
        self._typed = {}

    def _coefficients(self, dtype):
        if dtype not in self._typed:
            c1 = np.ascontiguousarray(self.c1.T.astype(dtype))[:, None, :, None]  # (block, 1, count, 1)
            c2 = np.ascontiguousarray(self.c2.T.astype(dtype))[:, None, :, None]
            response = self._responses.astype(dtype)
            # Rows beyond which every block's response is below 1% of the rounding of its entry state (responses
            # decay geometrically, about exp(-1/(√2 ℓ)) a row for a smoothing length of ℓ knots): not corrected.
            above = np.flatnonzero(self._size > 0.01 * np.finfo(dtype).eps)
            reach = int(above[-1]) + 1 if len(above) else 0
            # the last two rows of each block's response (row, entry), which carry its entry state into the next
            last = response[-2:].transpose(2, 0, 1)[self._kind].tolist() if self.spans_block else None
            g0 = np.ascontiguousarray(response[:reach, 0][:, self._kind])[:, None, :, None]  # (reach, 1, count, 1)
            g1 = np.ascontiguousarray(response[:reach, 1][:, self._kind])[:, None, :, None]
            self._typed[dtype] = (c1, c2, (g0, g1), last, reach)
        return self._typed[dtype]

    def _solve(self, z, step):
        """The recurrence, in place, on right-hand sides held position-major, z (block, L, count, T), through the
        views step(t) (L, count, T): the rows t of every block. (Position-major, each step of the recurrence reads
        one contiguous slab; in the rows' own order a step would read rows of T numbers every block·T numbers,
        slower for every T measured, 1 to 300, even with the two transpositions; with T = 1 a TLB miss a
        number.)"""
        first = step(0)
        lead, _, trail = first.shape
        c1, c2, (g0, g1), last, reach = self._coefficients(first.dtype)
        tmp = np.empty(first.shape, dtype=first.dtype)
        for t in range(1, self.block):
            np.multiply(c1[t], step(t - 1), out=tmp)
            row = step(t)
            row -= tmp
            if t >= 2:
                np.multiply(c2[t], step(t - 2), out=tmp)
                row -= tmp
        states = np.zeros((2, lead, self.count, trail), dtype=first.dtype)
        before, end = step(self.block - 2), step(self.block - 1)
        if self.spans_block:  # each block's entry state carries into the next one's
            for k in range(1, self.count):
                u0, u1 = states[0, :, k - 1], states[1, :, k - 1]
                (g00, g01), (g10, g11) = last[k - 1]
                states[0, :, k] = before[:, k - 1] + g00 * u0 + g01 * u1
                states[1, :, k] = end[:, k - 1] + g10 * u0 + g11 * u1
        else:  # the responses have decayed within their blocks: each entry state is the block before's own end
            states[0, :, 1:] = before[:, :-1]
            states[1, :, 1:] = end[:, :-1]
        for t in range(reach):
            row = step(t)
            np.multiply(g0[t], states[0], out=tmp)
            row += tmp
            np.multiply(g1[t], states[1], out=tmp)
            row += tmp


class SmoothingFactor:
    """The cubic smoothing (lam > 0) or natural (lam = 0) spline on knots `times` (n,), factored once for any number
    of right-hand sides. Unknowns: γ at the interior knots 1..n-2, held in rows
    1..n-2 of a curvature buffer of `rows` rows (row 0, n-1 and the padding after it stay 0)."""

    def __init__(self, times, lam):
        times = np.asarray(times, dtype=float)
        self.lam = lam = float(lam)
        self.h = h = np.diff(times)
        self.n = n = len(times)
        self.size = size = n - 2
        self._typed = {}
        self.condition = 48.0 * lam / h.min() ** 4 if lam > 0 else 6.0 * h.max() / h.min()
        factor = None
        if size > 0 and h.max() == h.min():  # uniform knots: the rows of the matrix and soon of the factor repeat
            factor = _ldl_stationary(*_matrix(h[: STATIONARY_ROWS + 1], lam), size=size)
        self.block = _block_size(size, factor)
        self.count = max(1, -(-size // self.block))
        self.rows = 1 + self.count * self.block + 1  # γ_0, the blocks (interior + padding), a spare zero row
        self.rows = max(self.rows, n)
        if size <= 0:
            return
        d, l1, l2 = factor if factor is not None else _ldl(*_matrix(h, lam))
        total = self.count * self.block
        self.inverse_d = 1.0 / d / max(lam, 1.0)
        f1, f2 = np.zeros(total), np.zeros(total)
        f1[:size], f2[:size] = l1, l2
        self.forward = Recurrence(f1, f2, self.block)
        # Lᵀ x = y backwards over the padded rows: position i'' is unknown q = total - 1 - i'', and
        # x_q = y_q - l1_{q+1} x_{q+1} - l2_{q+2} x_{q+2}.
        b1, b2 = np.zeros(total), np.zeros(total)
        b1[total - size + 1 :] = l1[:0:-1]  # position i'' = total - 1 - q holds l1_{q+1}, for q + 1 < size
        b2[total - size + 2 :] = l2[:1:-1]
        self.backward = Recurrence(b1, b2, self.block)

    def typed(self, dtype):
        """(h, 1/h, 1/d) as (1, ·, 1) arrays of dtype."""
        if dtype not in self._typed:
            shape = lambda a: a.astype(dtype)[None, :, None]  # noqa: E731
            inv_d = shape(self.inverse_d) if self.size > 0 else None
            self._typed[dtype] = (shape(self.h), shape(1.0 / self.h), inv_d)
        return self._typed[dtype]

    def solve_curvature(self, curvature):
        """In place: curvature (L, rows, T) holding Qᵀ y at rows 1..n-2 (zeros elsewhere) -> γ at those rows."""
        if self.size <= 0:
            return curvature
        total = self.count * self.block
        # Both substitutions run on one position-major copy (see Recurrence._solve): row q = k·block + t of the
        # forward one is at [t, :, k]; the backward one, over the rows reversed (q'' = total - 1 - q, with the same
        # blocks), finds row q'' at [block - 1 - t, :, count - 1 - k]: the copy with both axes flipped.
        rows = curvature[:, 1 : 1 + total]
        blocks = rows.reshape(rows.shape[0], self.count, self.block, rows.shape[2])
        w = np.ascontiguousarray(blocks.transpose(2, 0, 1, 3))
        self.forward._solve(w, lambda t: w[t])
        w *= self._inverse_d_blocks(w.dtype)
        flipped = w[::-1, :, ::-1]
        self.backward._solve(flipped, lambda t: flipped[t])
        blocks[...] = w.transpose(1, 2, 0, 3)
        return curvature

    def _inverse_d_blocks(self, dtype):
        """1/d of rows 1..n-2 (zero on the padding rows) in the substitutions' position-major layout (block, 1,
        count, 1)."""
        key = ("blocks", np.dtype(dtype))
        if key not in self._typed:
            padded = np.zeros(self.count * self.block)
            padded[: self.size] = self.inverse_d
            self._typed[key] = np.ascontiguousarray(
                padded.reshape(self.count, self.block).T.astype(dtype))[:, None, :, None]
        return self._typed[key]


#: rows per block of the substitutions beyond the rows in which a block's response to its entry state decays.
BLOCK_MARGIN = 16


def _block_size(size, stationary=None):
    """Rows per block of the substitutions for `size` unknowns: 1.3 √size (the Python steps along a block and across
    the blocks balance), or, with the ``stationary`` factor of uniform knots (d, l1, l2), the rows its response takes
    to decay below 1e-20 (plus BLOCK_MARGIN) when that is fewer: the blocks are then independent but for one
    vectorized shift of their end states (`Recurrence._solve`), and every Python step along a block serves more
    rows."""
    block = max(8, int(math.ceil(1.3 * math.sqrt(max(size, 1)))))
    if stationary is None or size <= 0:
        return block
    l1, l2 = float(stationary[1][-1]), float(stationary[2][-1])
    z = [(1.0, 0.0), (0.0, 1.0)]  # the responses to the two entry values, (z_{t-2}, z_{t-1})
    for t in range(block):
        z = [(b, -l1 * b - l2 * a) for a, b in z]
        if max(abs(v) for pair in z for v in pair) < 1e-20:
            return max(8, -(-(t + 1 + BLOCK_MARGIN) // 8) * 8)
    return block


def _matrix(h, lam):
    """The system's pentadiagonal matrix for knot spacings h (n-1,): its diagonal a0, sub-diagonals a1 (A[i, i-1])
    and a2 (A[i, i-2]), (n-2,) each.

    For lam > 1 the matrix is (R + lam QᵀQ) / lam (the same L, D / lam): nothing overflows, and as lam / h³ grows it
    tends to QᵀQ, which is definite (the limit is the projection onto the least-squares line), so its condition stays
    bounded; 1/D then takes the 1/lam back."""
    size = len(h) - 1
    hl, hr = h[:-1], h[1:]
    r_scale, q_scale = (1.0 / lam, 1.0) if lam > 1.0 else (1.0, lam)
    a0 = r_scale * (hl + hr) / 3.0  # R
    a1 = np.zeros(size)
    a1[1:] = r_scale * h[1:-1] / 6.0
    a2 = np.zeros(size)
    if lam > 0.0:
        # Column j of Q (n × (n-2)): 1/h_{j-1}, -1/h_{j-1} - 1/h_j, 1/h_j at rows j-1, j, j+1.
        u, c, w = 1.0 / hl, -1.0 / hl - 1.0 / hr, 1.0 / hr
        a0 = a0 + q_scale * (u * u + c * c + w * w)
        a1[1:] += q_scale * (c[:-1] * u[1:] + w[:-1] * c[1:])
        a2[2:] = q_scale * w[:-2] * u[2:]
    return a0, a1, a2


def _distinct_rows(c1, c2):
    """(kinds, kind): indices of the distinct rows of the pair (c1, c2) (count, block) and, for every row, the
    position in ``kinds`` of the row equal to it. Only rows equal to the middle one are recognized as repeats (on
    uniform knots that is every row inside); the others count as distinct."""
    middle = len(c1) // 2
    same = np.all(c1 == c1[middle], axis=1) & np.all(c2 == c2[middle], axis=1)
    same[middle] = True
    kinds = np.concatenate(([middle], np.flatnonzero(~same)))
    kind = np.zeros(len(c1), dtype=int)
    kind[kinds[1:]] = np.arange(1, len(kinds))
    return kinds, kind


def _ldl_rows(a0, a1, a2, d1, d2, m1):
    """The LDLᵀ recurrence of a pentadiagonal SPD matrix (diagonal a0, sub-diagonals a1 (A[i, i-1]) and a2
    (A[i, i-2]), positions on axis 0) from the state before its first row (d_{i-1}, d_{i-2}, l1_{i-1}), for every
    column at once. Returns d, l1, l2 (same shape as a0)."""
    d, l1, l2 = np.empty_like(a0), np.empty_like(a0), np.empty_like(a0)
    for i in range(len(a0)):
        x2 = a2[i] / d2
        x1 = (a1[i] - x2 * m1 * d2) / d1
        di = a0[i] - x1 * x1 * d1 - x2 * x2 * d2
        d[i], l1[i], l2[i] = di, x1, x2
        d2, d1, m1 = d1, di, x1
    return d, l1, l2


def _ldl(a0, a1, a2):
    """LDLᵀ of the SPD pentadiagonal matrix (a0, a1, a2) (a1[0] = a2[0] = a2[1] = 0): (d, l1, l2).

    The recurrence is a contraction (the effect of its state fades like the factor's responses, within a few
    smoothing lengths), so it runs on all chunks of the knots at once (one numpy step per position in a chunk), each
    chunk starting from the previous chunk's end state of the last sweep, until those states no longer change
    (2-3 sweeps). O(n) work in O(√n) numpy steps a sweep instead of a Python step per knot. Sweep k makes chunk k
    exact, so `count` sweeps are exact whatever the contraction."""
    size = len(a0)
    chunk = max(64, int(math.ceil(2.0 * math.sqrt(size))))
    count = -(-size // chunk)
    pad = count * chunk - size
    # padding rows: an identity tail (decoupled: zero off-diagonals), dropped at the end; position-major (chunk,
    # count) so that each step of the recurrence reads contiguous rows
    shape = lambda a, fill: np.ascontiguousarray(  # noqa: E731
        np.concatenate((a, np.full(pad, fill))).reshape(count, chunk).T)
    b0, b1, b2 = shape(a0, 1.0), shape(a1, 0.0), shape(a2, 0.0)
    start = np.empty((3, count))  # (d_{i-1}, d_{i-2}, l1_{i-1}) before each chunk
    start[:2] = a0.mean()
    start[2] = 0.0
    start[:, 0] = (1.0, 1.0, 0.0)  # before row 0 (whose a1, a2 are 0): any positive d
    for _ in range(count):
        d, l1, l2 = _ldl_rows(b0, b1, b2, *start)
        if count == 1:
            break
        end = np.stack((d[-1], d[-2], l1[-1]))[:, :-1]
        scale = np.abs(end).max(axis=1, keepdims=True) + 1e-300
        moved = (np.abs(end - start[:, 1:]) / scale).max()
        start[:, 1:] = end
        if moved <= 1e-14:  # then one more sweep from these states changes nothing
            break
    return tuple(x.T.reshape(-1)[:size] for x in (d, l1, l2))


#: rows of the sequential LDLᵀ recurrence tried (in Python) before `_ldl_stationary` gives up, and the longest cycle
#: of its state it looks for.
STATIONARY_ROWS = 4096
STATIONARY_PERIOD = 8


def _ldl_stationary(a0, a1, a2, size=None):
    """`_ldl` of a matrix whose rows are all the same from row 2 on (uniform knots; rows 0 and 1 only lack their
    sub-diagonals), by the recurrence itself row by row until its state (d_i, d_i-1, l1_i) repeats bit for bit, the
    state of p rows before (in float64 it settles on a fixed point or a short cycle in the last bits): from then on
    the rows of the factor repeat with period p. The same values as running the recurrence over every row; None if
    the rows differ or the state has not repeated within STATIONARY_ROWS rows (e.g. a very long smoothing length).
    ``size``: the matrix's size when (a0, a1, a2) are only its first rows (default: their length)."""
    size = len(a0) if size is None else size
    if size < 8 or not (np.all(a0[2:] == a0[2]) and np.all(a1[2:] == a1[2]) and np.all(a2[2:] == a2[2])):
        return None
    rows = min(size, len(a0), STATIONARY_ROWS)
    d, l1, l2 = [], [], []
    d1, d2, m1 = 1.0, 1.0, 0.0  # before row 0 (whose a1, a2 are 0): any positive d, as in `_ldl`
    for i, (b0, b1, b2) in enumerate(zip(a0[:rows].tolist(), a1[:rows].tolist(), a2[:rows].tolist())):
        x2 = b2 / d2
        x1 = (b1 - x2 * m1 * d2) / d1
        di = b0 - x1 * x1 * d1 - x2 * x2 * d2
        d.append(di)
        l1.append(x1)
        l2.append(x2)
        d2, d1, m1 = d1, di, x1
        if i < 4 + STATIONARY_PERIOD:
            continue
        for period in range(1, STATIONARY_PERIOD + 1):
            if d[i - period] == di and d[i - 1 - period] == d2 and l1[i - period] == x1:
                return tuple(_periodic_fill(np.array(x), size, period) for x in (d, l1, l2))
    return None


def _periodic_fill(head, size, period):
    """head (k,) continued to `size` rows, each row after it equal to the row `period` before."""
    out = np.empty(size)
    out[: len(head)] = head
    cycle = head[len(head) - period :]
    tail = size - len(head)
    out[len(head) :] = np.tile(cycle, -(-tail // period))[:tail]
    return out


def solve_precision(factor, bulk):
    """The solve's float type: bulk while the system is well enough conditioned for it, else float64."""
    if np.dtype(bulk) == np.float64 or factor.condition <= F32_SOLVE_CONDITION:
        return np.dtype(bulk)
    return np.dtype(np.float64)


def solve_shared(factor, steps, dtype=None):
    """The smoothing (natural) spline of polygons given by their consecutive differences `steps` (L, n-1, T) (knots
    on axis 1, any number of polygons on the others): (offsets e = g - y (L, n, T), None for the natural spline;
    slopes (L, n, T)), in `dtype` (default: the steps' type). On R^d: hermite.smoothing_offsets_and_slopes /
    natural_slopes with the polygons as columns. The whole array at once; `so3_tracks` runs the same stages in blocks
    of knots."""
    dtype = np.dtype(dtype or steps.dtype)
    slope = steps.astype(dtype) * factor.typed(dtype)[1]
    lead, n1, trail = steps.shape
    curvature = np.zeros((lead, factor.rows, trail), dtype=dtype)
    curvature[:, 1 : n1] = slope[:, 1:] - slope[:, :-1]
    factor.solve_curvature(curvature)
    gamma = curvature[:, : n1 + 1]
    h, inv_h, _ = factor.typed(dtype)
    change = np.diff(gamma, axis=1) * inv_h
    offsets = None
    if factor.lam > 0.0:
        offsets = np.zeros_like(gamma)
        offsets[:, :-1] = change
        offsets[:, 1:] -= change
        offsets *= -factor.lam
        slope += np.diff(offsets, axis=1) * inv_h
    slopes = np.empty_like(gamma)
    slopes[:, :-1] = slope - h / 6.0 * (2.0 * gamma[:, :-1] + gamma[:, 1:])
    slopes[:, -1] = slope[:, -1] + h[:, -1] / 6.0 * (gamma[:, -2] + 2.0 * gamma[:, -1])
    return offsets, slopes

