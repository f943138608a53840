"""The SO(3) fit and interpolation of many tracks sharing their times: `smoothing.fit` (without weights) and
`spline.interpolate` on `SO3` come here.

The algorithm is theirs: develop the nodes into one tangent space, solve the Euclidean smoothing (natural) spline
there, undevelop, move each node by q ⊗ Exp. What differs is the formulation, chosen for many long tracks:

1. **Development frames as unit-quaternion prefix products.** With the bi-invariant metric the steps are body
   logs δ_j = Log(p_j* p_{j+1}), and parallel transport T_{p_{j+1}} → T_{p_j} (`SO3.transport_matrix_back`) is
   the rotation by δ_j / 2, i.e. by the half-step quaternion √(p_j* p_{j+1}) = (1 + w, v) / √(2 (1 + w)) for
   p_j* p_{j+1} = (w, v), w >= 0 (no trigonometry). The 3×3 frame Q_j of `development.transport_frames` is the
   rotation of F_j = H_0 ⊗ … ⊗ H_{j-1}: running products inside chunks of `CHUNK` knots, then each chunk
   multiplied by the product of the chunks before it.
2. **One shared factorization** (`shared_solve`): the tracks share the times, hence the spline's matrix, which is
   factored once; its substitutions run for every right-hand side at once.
3. **Layout.** Quaternions (4, n, m) and vectors (3, n, m): components × time × tracks, each component a
   contiguous time-major (n, m) array, so that products of quaternions are products of contiguous arrays.
   Elementwise work runs in blocks of consecutive knots of about `BLOCK_NUMBERS` numbers a component, flattened to
   1-D, with products accumulated in place so that a block's temporaries stay in cache. The results are returned
   in this layout too, as views with the tracks first (`_by_blocks`).
4. **Precision.** On long tracks (`FLOAT32_KEYS`), products of the float64 nodes (p_j* p_{j+1}, p_j* d_j) are
   float64, rounded to float32 for the logs, frames, development, undevelopment and velocities; the solve is
   float32 only while the smoothing is short (`shared_solve.solve_precision`), else float64; the update
   p ⊗ Exp(u) is p + (p ⊗ (Exp(u) - 1)), the small correction in float32 and the sum in float64, so that the nodes
   stay unit to about 1e-8. Interpolation is float64 throughout.
5. **Passes and the stop rule.** The converged fit is the fixed point of the passes (docs/math.md, section 5).
   Every track gets two passes; then each track goes on while the distance to the fixed point predicted from its
   last two node changes (`_predicted_error`) is above `TOL`, up to `MAX_PASSES`. No objective is evaluated.

The checks of `tracks.check_data` (finite, unit, unique geodesics between consecutive points) and of the fitted
nodes and control polygons (`spline.from_velocities`) are made on values the passes compute anyway; where one
fails (or a conservative bound is not met), the exact check of `tracks`, `Manifold` or `spline` runs, which raises
its message. `fit` and `interpolate` return the arrays; `spline.from_tracks` makes the spline.

Results do not depend on the thread count nor on which tracks are fitted together: every operation is elementwise
per track or runs over the knots with the same coefficients for every track.
"""

import math
import threading

import numpy as np

from . import threads
from .manifold import CUT_LOCUS_MARGIN
from .shared_solve import SmoothingFactor, solve_precision
from .so3 import SO3
from .tracks import check_data, pair_names, unresolved_spacing

#: numbers a component per block of knots in the elementwise stages (the block's temporaries stay in cache).
BLOCK_NUMBERS = 32768
#: the same on worker threads: larger blocks hold the GIL for a smaller share of the time (Python's part of each
#: numpy call), which matters more than cache misses there.
THREAD_BLOCK_NUMBERS = 131072
#: knots per chunk of the frames' running products (blocks of knots are multiples of it).
CHUNK = 32
#: keys (tracks × points) per block of tracks at most (bounds the buffers); there are at least as many blocks as
#: worker threads.
TRACK_KEYS = 1_000_000
#: keys per worker thread at least: on smaller blocks a second thread costs more than it saves (measured on 2 CPUs,
#: the fit on two threads against one: 20 tracks × 2000 keys 0.47 × the speed, 10 × 10 000 0.79 ×, 20 × 10 000
#: 0.97 ×, 50 × 10 000 1.18 ×, 2 × 100 000 1.48 ×).
THREAD_MIN_KEYS = 100_000
#: target distance (radians, the largest over a track) to the passes' fixed point. It is predicted as
#: change × ρ / (1 - ρ) from the last node change, ρ being the contraction ratio estimated as RHO_FACTORS[0] times
#: the ratio of the second pass's change to the first's (the first pass starts from the data, so this ratio
#: understates ρ by up to 8×), then RHO_FACTORS[1] times the ratio of the last two changes, within RHO_RANGE.
#: Measured on mocap-like motion (1° jitter, up to 4× mocap speed, cutoffs of 8 to 30 frames): within 3e-5° of
#: the fixed point, in 2 passes for 8-frame cutoffs at mocap speed.
TOL = 5e-7
RHO_FACTORS = (8.0, 2.0)
RHO_RANGE = (1e-3, 0.5)
#: passes at most.
MAX_PASSES = 8
#: the bulk of a fit's work (see the module docstring, 4) is float32 for tracks of at least this many keys, else
#: float64 (short tracks are fast either way, and then agree with exact constructions, e.g. the 1-D smoothing spline
#: of a fixed-axis spin, to float64 rounding). A function of the track length only, so that a track's result does
#: not depend on the tracks fitted with it.
FLOAT32_KEYS = 1000

_local = threading.local()


# --- quaternions (4, ...) and vectors (3, ...) -----------------------------------------------------------------------
# The products below accumulate in place into their output (no temporary per term), so that a block's temporaries
# stay in cache; faster than the plain expressions.
_QMUL = (  # (output component, ((a component, b component, sign), ...)) of a ⊗ b
    (0, ((0, 0, 1), (1, 1, -1), (2, 2, -1), (3, 3, -1))),
    (1, ((0, 1, 1), (1, 0, 1), (2, 3, 1), (3, 2, -1))),
    (2, ((0, 2, 1), (1, 3, -1), (2, 0, 1), (3, 1, 1))),
    (3, ((0, 3, 1), (1, 2, 1), (2, 1, -1), (3, 0, 1))),
)
_QCONJMUL = (  # a* ⊗ b
    (0, ((0, 0, 1), (1, 1, 1), (2, 2, 1), (3, 3, 1))),
    (1, ((0, 1, 1), (1, 0, -1), (2, 3, -1), (3, 2, 1))),
    (2, ((0, 2, 1), (1, 3, 1), (2, 0, -1), (3, 1, -1))),
    (3, ((0, 3, 1), (1, 2, -1), (2, 1, 1), (3, 0, -1))),
)


def _product(table, a, b, out):
    shape = np.broadcast_shapes(a[0].shape, b[0].shape)
    dtype = np.result_type(a[0], b[0])
    if out is None:
        out = np.empty((4,) + shape, dtype=dtype)
    aliased = np.may_share_memory(out, a) or np.may_share_memory(out, b)
    target = np.empty((4,) + shape, dtype=dtype) if aliased else out
    tmp = np.empty(shape, dtype=dtype)
    for k, terms in table:
        o = target[k]
        (i, j, _), *rest = terms
        np.multiply(a[i], b[j], out=o)
        for i, j, sign in rest:
            np.multiply(a[i], b[j], out=tmp)
            if sign > 0:
                o += tmp
            else:
                o -= tmp
    if aliased:
        out[...] = target
    return out


def qmul(a, b, out=None):
    """Hamilton products a ⊗ b of (4, ...) arrays (broadcasting; out may be a or b)."""
    return _product(_QMUL, a, b, out)


def qconjmul(a, b, out=None):
    """a* ⊗ b of (4, ...) arrays: the rotation from a to b in a's body frame."""
    return _product(_QCONJMUL, a, b, out)


def dot(a, b):
    """Σ_k a[k] b[k] over the component axis, in a fixed order (einsum's order depends on the shapes, which would
    make a track's result depend on the batch it is fitted in)."""
    out = a[0] * b[0]
    for k in range(1, len(a)):
        out += a[k] * b[k]
    return out


def fold(r):
    """r with the sign making r[0] >= 0, in place (q and -q are the same rotation)."""
    negative = r[0] < 0.0
    if negative.any():
        r *= np.where(negative, r.dtype.type(-1), r.dtype.type(1))
    return r


def log_and_half(r, want_half=True, out=(None, None)):
    """Body rotation vectors Log(r) (3, ...) of unit quaternions r (4, ...) with r[0] >= 0 (as quaternion.to_rotvec)
    and the half-step quaternions √r = (1 + w, v) / √(2 (1 + w)) (4, ...) (None unless want_half); into out."""
    w, v = r[0], r[1:]
    s = v[0] * v[0]
    s += v[1] * v[1]
    s += v[2] * v[2]
    np.sqrt(s, out=s)
    # 2φ/s with φ = atan2(s, w), accurate for every s > 0 (where s = 0, v = 0 and any finite scale will do).
    scale = np.arctan2(s, w)
    scale /= np.maximum(s, 1e-30, out=s)
    scale *= 2.0
    logs = out[0] if out[0] is not None else np.empty(v.shape, dtype=r.dtype)
    np.multiply(v, scale, out=logs)
    if not want_half:
        return logs, None
    half = out[1] if out[1] is not None else np.empty_like(r)
    hw = half[0]
    np.add(w, 1.0, out=hw)
    hw *= 0.5
    np.sqrt(hw, out=hw)
    np.divide(0.5, hw, out=scale)
    np.multiply(v, scale, out=half[1:])
    return logs, half


def rotate(q, v, conjugate=False, out=None):
    """Vectors v (3, ...) rotated by unit quaternions q (4, ...) (by q* if conjugate): v + w t + u × t, t = 2 u × v
    (by q* = (w, -u): v - w t + u × t with the same t, the two sign changes of u cancelling in u × t)."""
    w, ux, uy, uz = q
    vx, vy, vz = v
    shape = np.broadcast_shapes(w.shape, vx.shape)
    dtype = np.result_type(w, vx)
    t = np.empty((3,) + shape, dtype=dtype)
    tmp = np.empty(shape, dtype=dtype)
    for k, (a, b, c, d) in enumerate(((uy, vz, uz, vy), (uz, vx, ux, vz), (ux, vy, uy, vx))):
        np.multiply(a, b, out=t[k])
        np.multiply(c, d, out=tmp)
        t[k] -= tmp
        t[k] += t[k]
    final = None
    if out is None:
        out = np.empty((3,) + shape, dtype=dtype)
    elif np.may_share_memory(out, v):
        final, out = out, np.empty((3,) + shape, dtype=dtype)
    tx, ty, tz = t
    for k, (a, b, c, d) in enumerate(((uy, tz, uz, ty), (uz, tx, ux, tz), (ux, ty, uy, tx))):
        o = out[k]
        np.multiply(a, b, out=o)
        np.multiply(c, d, out=tmp)
        o -= tmp
        o += v[k]
        np.multiply(w, t[k], out=tmp)
        if conjugate:
            o -= tmp
        else:
            o += tmp
    if final is not None:
        final[...] = out
        return final
    return out


def _exp_parts(u):
    """1 - cos(θ/2) and sin(θ/2)/θ (θ = |u|) for rotation vectors u (3, ...), in u's precision: series below
    |u| = 0.5 in float32 (relative error < 2e-8), below 0.03 in float64 (< 1e-18), trigonometry above; chosen
    element by element, so that a result does not depend on the block it was computed in."""
    t2 = u[0] * u[0]
    t2 += u[1] * u[1]
    t2 += u[2] * u[2]
    omc = t2 * (1.0 / 8.0) * (1.0 - t2 * (1.0 / 48.0) * (1.0 - t2 * (1.0 / 120.0)))
    k = 0.5 * (1.0 - t2 * (1.0 / 24.0) * (1.0 - t2 * (1.0 / 80.0) * (1.0 - t2 * (1.0 / 168.0))))
    large = t2 >= (0.25 if u.dtype.itemsize < 8 else 1e-3)
    if large.any():
        theta = np.sqrt(t2[large])
        s = np.sin(0.25 * theta)
        omc[large] = 2.0 * s * s
        k[large] = np.sin(0.5 * theta) / theta
    return omc, k


_PURE = (  # p ⊗ (0, e): (output component, ((p component, e component, sign), ...))
    (0, ((1, 0, -1), (2, 1, -1), (3, 2, -1))),
    (1, ((0, 0, 1), (2, 2, 1), (3, 1, -1))),
    (2, ((0, 1, 1), (1, 2, -1), (3, 0, 1))),
    (3, ((0, 2, 1), (1, 1, 1), (2, 0, -1))),
)


def exp_update(p, u, out):
    """out = p ⊗ Exp(u) for float64 unit quaternions p (4, ...) and rotation vectors u (3, ...): the correction
    p ⊗ (Exp(u) - 1) = p ⊗ (-(1 - cos), k u) is computed in u's precision and added to p in float64, so that its
    rounding (relative to |u|) neither moves nor denormalizes p noticeably."""
    omc, k = _exp_parts(u)
    e = u * k
    q = p.astype(u.dtype)
    corr = np.empty(u.shape[1:], dtype=u.dtype)
    tmp = np.empty_like(corr)
    for c, terms in _PURE:
        np.multiply(omc, q[c], out=corr)
        np.negative(corr, out=corr)
        for i, j, sign in terms:
            np.multiply(q[i], e[j], out=tmp)
            if sign > 0:
                corr += tmp
            else:
                corr -= tmp
        np.add(p[c], corr, out=out[c])
    return out


def _half_turn_quaternion(u, sign):
    """Exp(sign · u / 2) (4, ...) in u's precision (the transport along p Exp(u) is the rotation by -u/2)."""
    half = u * (0.5 * sign)
    omc, k = _exp_parts(half)
    q = np.empty((4,) + half.shape[1:], dtype=u.dtype)
    q[0] = 1.0 - omc
    np.multiply(half, k, out=q[1:])
    return q


# --- blocks --------------------------------------------------------------------------------------------------------
def _spans(count, m, multiple=1):
    """(start, stop) of consecutive blocks of `count` knots, about BLOCK_NUMBERS / m knots each (a multiple of
    `multiple`)."""
    numbers = getattr(_local, "block_numbers", BLOCK_NUMBERS)
    rows = max(multiple, (numbers // max(m, 1)) // multiple * multiple)
    return [(a, min(a + rows, count)) for a in range(0, count, rows)]


# --- development -----------------------------------------------------------------------------------------------------
def prefix_products(q, chunk=CHUNK):
    """Inclusive prefix products q_0, q_0 ⊗ q_1, … along axis 1 of q (4, n, m), n a multiple of chunk, in place:
    running products inside every chunk at once (one numpy step per position), then (`_chunk_starts`) each chunk
    multiplied by the product of all chunks before it."""
    starts = _chunk_starts(q, chunk)
    blocks = q.reshape((4, -1, chunk) + q.shape[2:])
    qmul(starts[:, :, None], blocks, out=blocks)
    return q


def _chunk_starts(q, chunk):
    """Running products inside every chunk of q (4, n, m) in place; returns the products of all chunks before each
    chunk (4, n / chunk, m) (normalized), by which the caller multiplies the chunk (see prefix_products)."""
    n = q.shape[1]
    assert n % chunk == 0
    blocks = q.reshape((4, n // chunk, chunk) + q.shape[2:])
    for j in range(1, chunk):
        qmul(blocks[:, :, j - 1], blocks[:, :, j], out=blocks[:, :, j])
    return _starts_from_chunk_ends(blocks[:, :, -1], chunk)


def _transposed_chunk_starts(local):
    """Running products inside every chunk of the half steps held chunk-transposed, local (4, chunk, count, m) (knot
    c·chunk + t at [:, t, c]; each step of the running product is then one contiguous (count · m) product), in
    place; returns the products of all chunks before each chunk (4, count, m), normalized."""
    chunk = local.shape[1]
    for t in range(1, chunk):
        qmul(_flat(local[:, t - 1]), _flat(local[:, t]), out=_flat(local[:, t]))
    return _starts_from_chunk_ends(local[:, -1], chunk)


def _starts_from_chunk_ends(ends, chunk):
    """The products of all chunks before each chunk (4, count, m), normalized, from each chunk's own product
    ``ends`` (4, count, m): identity for the first, then the prefix products of the ends (chunked again when there
    are more than ``chunk`` of them)."""
    count = ends.shape[1]
    starts = np.empty(ends.shape, dtype=ends.dtype)
    starts[:, 0] = 0.0
    starts[0, 0] = 1.0
    if count > 1:
        rows = -(-(count - 1) // chunk) * chunk
        totals = np.zeros((4, rows) + ends.shape[2:], dtype=ends.dtype)
        totals[0] = 1.0
        totals[:, : count - 1] = ends[:, :-1]
        if rows > chunk:
            prefix_products(totals, chunk)
        else:
            for j in range(1, count - 1):
                qmul(totals[:, j - 1], totals[:, j], out=totals[:, j])
        starts[:, 1:] = totals[:, : count - 1]
        starts /= np.sqrt(dot(starts, starts))
    return starts


# --- one block of tracks ----------------------------------------------------------------------------------------------
def _near_cut_locus(dots, slack=1.0):
    """Where unit quaternions with these dot products are a half-turn apart within `manifold.CUT_LOCUS_MARGIN`
    (times slack): distance 2 acos|dot| >= π (1 - margin), i.e. |dot| <= sin(π margin / 2)."""
    return np.abs(dots) <= slack * math.sin(0.5 * math.pi * CUT_LOCUS_MARGIN)


def _flat(x):
    """A block (k, L, m) of a component-major array (components contiguous) as the view (k, L·m), on which numpy
    runs its 1-D loops (faster than over rows of m)."""
    return x.reshape(x.shape[0], -1)


class Tracks:
    """Fit or interpolation of one block of m tracks sharing the factor's knots, in layout (k, n, m), with the
    buffers reused from pass to pass. Elementwise work runs on blocks of knots flattened to (k, L·m)."""

    def __init__(self, data, factor, bulk, solve_dtype):
        self.data = data  # (4, n, m) float64, checked and normalized
        self.factor = factor
        self.bulk = np.dtype(bulk)
        self.solve = np.dtype(solve_dtype)
        _, n, m = data.shape
        self.n, self.m = n, m
        self.padded = -(-n // CHUNK) * CHUNK
        self.frames = np.empty((4, self.padded, m), dtype=self.bulk)
        # the half steps, chunk-transposed for the running products (see _transposed_chunk_starts)
        self.local = np.empty((4, CHUNK, self.padded // CHUNK, m), dtype=self.bulk)
        self.steps = np.empty((3, n - 1, m), dtype=self.bulk)  # δ, then the developed steps
        self.lifts = np.empty((3, n, m), dtype=self.bulk)  # Log(p* d): the data seen from the nodes
        self.slope = np.empty((3, n - 1, m), dtype=self.solve)  # developed (y_{i+1} - y_i) / h_i
        self.curvature = np.zeros((3, factor.rows, m), dtype=self.solve)  # Qᵀ y, then γ
        self.offsets = np.empty((3, n, m), dtype=self.solve)
        h, inv_h, _ = factor.typed(self.solve)
        # Per-knot factors: scalars on uniform knots (then all elementwise work stays 1-D), else (1, ·, 1) arrays.
        self.uniform = bool(np.all(factor.h == factor.h[0]))
        self.h, self.inv_h = (h.flat[0], inv_h.flat[0]) if self.uniform else (h, inv_h)

    def _knots(self, x, a, b):
        """x (k, b-a, m) times the per-knot factor 1/h of knots a..b-1, in place."""
        if self.uniform:
            _flat(x)[...] *= self.inv_h
        else:
            x *= self.inv_h[:, a:b]
        return x

    def develop(self, nodes, with_targets, dots=None, logs=None):
        """Frames, developed steps, the data lifted at the nodes (self.lifts, with_targets) and the right-hand
        sides: developed slopes (y_{i+1} - y_i) / h_i (self.slope) and Qᵀ y (self.curvature, rows 1..n-2).
        dots (n-1, m): filled with <p_j, p_{j+1}>; logs (3, n-1, m): with the steps' logs."""
        n, m, bulk = self.n, self.m, self.bulk
        local = self.local.transpose(0, 2, 1, 3)  # (4, count, chunk, m): chunk c, position t
        spans = _spans(n, m, CHUNK)
        for a, b in spans:
            # the steps j = lo..hi-1 give the half steps of knots lo+1..hi (knot 0: the identity)
            lo, hi, top = max(a - 1, 0), b - 1, -(-b // CHUNK) * CHUNK
            x = nodes[:, lo : hi + 1]
            r = qconjmul(_flat(x[:, :-1]), _flat(x[:, 1:]))
            if dots is not None:
                dots[lo:hi] = r[0].reshape(hi - lo, m)
            r = fold(r.astype(bulk, copy=False))
            half = np.empty((4, top - a, m), dtype=bulk)
            half[:, b - a :] = 0.0
            half[0, b - a :] = 1.0
            if a == 0:
                half[:, 0] = 0.0
                half[0, 0] = 1.0
            log_and_half(r, out=(_flat(self.steps[:, lo:hi]), _flat(half[:, lo + 1 - a : hi + 1 - a])))
            local[:, a // CHUNK : top // CHUNK] = half.reshape(4, -1, CHUNK, m)
            if logs is not None:
                logs[:, lo:hi] = self.steps[:, lo:hi]
        starts = _transposed_chunk_starts(self.local)
        previous = None  # the developed target of the knot before the block
        for a, b in _spans(n, m, CHUNK):
            top = -(-b // CHUNK) * CHUNK
            f = self.frames[:, a:top]
            block = local[:, a // CHUNK : top // CHUNK]
            start = np.empty(block.shape, dtype=bulk)
            start[...] = starts[:, a // CHUNK : top // CHUNK, None]
            running = np.empty(block.shape, dtype=bulk)
            running[...] = block
            qmul(_flat(start.reshape(f.shape)), _flat(running.reshape(f.shape)), out=_flat(f))
            f = _flat(f[:, : b - a])
            norm = f[0] * f[0]
            for k in (1, 2, 3):
                norm += f[k] * f[k]
            f /= np.sqrt(norm, out=norm)
            s = min(b, n - 1)
            # δ_j lies on the axis of the half step: Q_j δ_j = Q_{j+1} δ_j.
            steps = _flat(self.steps[:, a:s])
            rotate(f[:, : steps.shape[1]], steps, out=steps)
            if with_targets:
                x, y = nodes[:, a:b], self.data[:, a:b]
                lift = _flat(self.lifts[:, a:b])
                log_and_half(fold(qconjmul(_flat(x), _flat(y)).astype(bulk, copy=False)), False, out=(lift, None))
                target = rotate(f, lift)
            # Steps j = a-1..b-2 are complete: Δ_j + t_{j+1} - t_j needs the target after them.
            if with_targets:
                lo, hi = max(a - 1, 0), b - 1
                step = np.empty((3, hi - lo, m), dtype=self.solve)
                inner = _flat(step[:, a - lo :])  # steps a..b-2
                inner[...] = _flat(self.steps[:, a : b - 1])
                inner += target[:, m:]
                inner -= target[:, :-m]
                if previous is not None:  # step a-1, in the same order and precision as the others
                    first = step[:, 0]
                    first[...] = self.steps[:, a - 1]
                    first += target[:, :m]
                    first -= previous
                previous = target[:, -m:]
            else:
                lo, hi = a, s
                step = self.steps[:, lo:hi].astype(self.solve)
            self._knots(step, lo, hi)
            self.slope[:, lo:hi] = step
            first = max(lo, 1)
            self.curvature[:, first:hi] = self.slope[:, first:hi] - self.slope[:, first - 1 : hi - 1]

    def update(self, nodes, with_targets, out, velocities=None):
        """Offsets from γ, lifts Q_jᵀ (targets + offsets), moved nodes into out (4, n, m) float64 and, if given,
        the velocities at them into velocities (3, n, m). Returns the node change per track (the largest |lift|)."""
        n, m, lam = self.n, self.m, self.factor.lam
        g = self.curvature
        change = np.zeros(m, dtype=self.bulk)
        for a, b in _spans(n, m):
            c = min(b + 1, n) if velocities is not None else b  # offsets up to c-1 (one more for the slopes)
            # D_i = (γ_{i+1} - γ_i) / h_i for i = a-1 .. c-1 (0 outside 0..n-2), e_i = -lam (D_i - D_{i-1})
            lo, hi = max(a - 1, 0), min(c, n - 1)
            d = np.zeros((3, c - a + 1, m), dtype=self.solve)
            inner = d[:, lo - (a - 1) : hi - (a - 1)]
            np.subtract(g[:, lo + 1 : hi + 1], g[:, lo:hi], out=inner)
            self._knots(inner, lo, hi)
            e = self.offsets[:, a:c]
            np.subtract(d[:, 1:], d[:, :-1], out=e)
            _flat(e)[...] *= -lam
            e = _flat(e[:, : b - a])
            f = _flat(self.frames[:, a:b])
            lifted = rotate(f, e.astype(self.bulk, copy=False), conjugate=True)
            if with_targets:
                lifted += _flat(self.lifts[:, a:b])  # Q_jᵀ (targets + offsets), the targets undeveloped exactly
            size = lifted[0] * lifted[0]
            size += lifted[1] * lifted[1]
            size += lifted[2] * lifted[2]
            np.maximum(change, size.reshape(b - a, m).max(axis=0), out=change)
            exp_update(_flat(nodes[:, a:b]), lifted, _flat(out[:, a:b]))
            if velocities is not None:
                self._velocities(a, b, lifted, out=_flat(velocities[:, a:b]))
        return np.sqrt(change.astype(float))

    def _velocities(self, a, b, lifted=None, out=None):
        """Velocities at knots a..b-1 (3, (b-a)·m): the spline's slopes (from γ, the offsets (if lifted is given)
        and the developed slopes), undeveloped and transported along the lift (`SO3.transport_along`)."""
        n, m, g = self.n, self.m, self.curvature
        s = min(b, n - 1)
        rows = slice(min(a, n - 2), n - 1) if b == n else slice(a, s)  # segments whose slopes are needed
        slope = self.slope[:, rows]
        if lifted is not None:  # (g_{i+1} - g_i) / h_i
            slope = slope + self._knots(self.offsets[:, rows.start + 1 : rows.stop + 1] - self.offsets[:, rows],
                                        rows.start, rows.stop)
        v = np.empty((3, b - a, m), dtype=self.solve)
        k = s - a
        curv = v[:, :k]
        np.add(g[:, a:s], g[:, a:s], out=curv)
        curv += g[:, a + 1 : s + 1]
        if self.uniform:
            _flat(curv)[...] *= -self.h / 6.0
        else:
            curv *= self.h[:, a:s] * (-1.0 / 6.0)
        curv += slope[:, a - rows.start : a - rows.start + k]
        if b == n:  # the last knot: the right end of the last segment
            last = self.h if self.uniform else self.h[:, -1]
            v[:, -1] = slope[:, -1] + last * (1.0 / 6.0) * (g[:, n - 2] + 2.0 * g[:, n - 1])
        v = _flat(v).astype(self.bulk, copy=False)
        if lifted is None:
            return rotate(_flat(self.frames[:, a:b]), v, conjugate=True, out=out)
        body = rotate(_flat(self.frames[:, a:b]), v, conjugate=True)
        return rotate(_half_turn_quaternion(lifted, -1.0), body, out=out)

    def velocities_after(self, with_targets, out):
        """The velocities of the last pass (3, n, m) into out, from its stored frames, offsets and lifts (when they
        were not made during the pass)."""
        n, m = self.n, self.m
        for a, b in _spans(n, m):
            lifted = rotate(_flat(self.frames[:, a:b]), _flat(self.offsets[:, a:b]).astype(self.bulk, copy=False),
                            conjugate=True)
            if with_targets:
                lifted += _flat(self.lifts[:, a:b])
            self._velocities(a, b, lifted, out=_flat(out[:, a:b]))

    def run_pass(self, nodes, with_targets, out, dots=None, velocities=None):
        self.develop(nodes, with_targets, dots)
        self.factor.solve_curvature(self.curvature)
        return self.update(nodes, with_targets, out, velocities)

    def interpolate(self, dots):
        """Natural-spline velocities (3, n, m) and the steps' logs (3, n-1, m) of the data."""
        logs = np.empty((3, self.n - 1, self.m), dtype=self.bulk)
        self.develop(self.data, False, dots, logs)
        self.factor.solve_curvature(self.curvature)
        velocities = np.empty((3, self.n, self.m), dtype=self.bulk)
        for a, b in _spans(self.n, self.m):
            self._velocities(a, b, out=_flat(velocities[:, a:b]))
        return velocities, logs


def final_checks(nodes, velocities, spacing):
    """The fitted nodes (4, n, m) made sign-continuous in place (`SO3.canonical`), the check that consecutive
    ones are joined by unique geodesics, and their steps' logs (3, n-1, m) in float64 (the spline's node steps,
    equal to the logs between its knots). Returns (logs, failed).
    With the velocities (3, n, m) and the knot spacing: a bound for spline.from_velocities' check of the control
    polygons (legs h|v|/3 and the node distance below the injectivity radius); when the bound does not hold, the
    caller runs `spline.from_velocities`' exact check ("control points" in failed)."""
    _, n, m = nodes.shape
    failed = set()
    dots = np.empty((n - 1, m))
    logs = np.empty((3, n - 1, m))
    for a, b in _spans(n - 1, m):  # (the logs fold the sign: the same after the sign flips below)
        r = qconjmul(nodes[:, a:b], nodes[:, a + 1 : b + 1])
        dots[a:b] = r[0]
        log_and_half(fold(r), False, out=(logs[:, a:b], None))
    _sign_continuous(nodes, dots)
    if _near_cut_locus(dots, 1.01).any():
        failed.add("fitted nodes: unique geodesics")
    if not _control_polygons_safe(velocities, spacing, dots):
        failed.add("control points")
    return logs, failed


def _sign_continuous(nodes, dots):
    """Flip the signs of nodes (4, n, m) in place so that consecutive ones have dots (n-1, m) >= 0."""
    if (dots < 0.0).any():
        signs = np.ones(nodes.shape[1:])
        signs[1:] = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=0)
        nodes *= signs


def _control_polygons_safe(velocities, spacing, dots):
    """Whether every control polygon's legs h|v|/3 and node distance sum clearly below the injectivity radius (then
    spline.from_velocities' check passes; otherwise the caller runs it)."""
    n, m = velocities.shape[1:]
    speed = 0.0
    for a, b in _spans(n, m):
        v = _flat(velocities[:, a:b])
        speed = max(speed, float((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).max()))
    leg = float(np.max(spacing)) / 3.0 * math.sqrt(speed)
    distance = 2.0 * math.acos(min(1.0, float(np.abs(dots).min())))
    return 2.0 * leg + distance < 0.99 * math.pi * (1.0 - CUT_LOCUS_MARGIN)


def _predicted_error(change, previous, k):
    """Predicted distance to the fixed point after pass k (>= 2) from the last two node changes per track."""
    ratio = change / np.where(previous > 0.0, previous, 1.0)
    rho = np.clip(RHO_FACTORS[0 if k == 2 else 1] * ratio, *RHO_RANGE)
    return change * rho / (1.0 - rho)


def _fit_block(data, factor, bulk, solve_dtype, tol, max_passes, first_dots):
    """The fit of one block of tracks (4, n, m) (checked, normalized). Returns nodes (4, n, m) float64,
    velocities (3, n, m), node steps' logs (3, n-1, m) or None, passes per track, failed checks.

    Every track gets two passes (the first one, from the data, has no node change to judge convergence by), then
    further passes while `_predicted_error` is above tol, up to max_passes: each track stops on its own, and the
    later passes run on the tracks still moving only. The second pass also makes the velocities as it goes (most
    tracks stop there); after a later pass they are made for the tracks that stop, from the pass's buffers."""
    n, m = data.shape[1:]
    counts = np.zeros(m, dtype=int)
    change = np.full(m, np.inf)
    previous = np.full(m, np.inf)
    nodes = np.empty_like(data)
    velocities = np.empty((3, n, m), dtype=bulk)
    active = np.arange(m)
    work = Tracks(data, factor, bulk, solve_dtype)
    current = data
    for k in range(1, max_passes + 1):
        every = len(active) == m
        moved = nodes if every else np.empty((4, n, len(active)))
        fused = k == min(2, max_passes)
        v = (velocities if every else np.empty((3, n, len(active)), dtype=bulk)) if fused else None
        step_change = work.run_pass(current, k > 1, moved, first_dots if k == 1 else None, v)
        counts[active] += 1
        previous[active], change[active] = change[active], step_change
        if k == max_passes:
            stop = np.ones(len(active), bool)
        elif k == 1:
            stop = np.zeros(len(active), bool)
        else:
            stop = _predicted_error(change[active], previous[active], k) <= tol
        if v is None and stop.any():
            v = velocities if every else np.empty((3, n, len(active)), dtype=bulk)
            work.velocities_after(k > 1, v)
        if not every:
            nodes[:, :, active] = moved
            if stop.any():
                velocities[:, :, active[stop]] = v[:, :, stop]
        if stop.all():
            break
        if not stop.any():  # every active track goes on: same buffers (the next pass updates the nodes in place)
            current = moved
            continue
        keep = ~stop
        active = active[keep]
        current = np.ascontiguousarray(moved[:, :, keep])
        work = Tracks(np.ascontiguousarray(data[:, :, active]), factor, bulk, solve_dtype)
    del work, current  # (their buffers are free for the final checks)
    logs, failed = final_checks(nodes, velocities, factor.h)
    return nodes, velocities, logs, counts, failed


def _load(points, block):
    """The tracks `block` of points (M, n, 4) as (4, n, m) float64, checked and normalized (`Manifold.check_points`
    and `project`; canonical signs are not needed: every use folds them). Returns (data, failed checks)."""
    src = points[block]
    m, n = src.shape[:2]
    out = np.empty((4, n, m))
    for a, b in _spans(n, m):
        x = out[:, a:b]
        x[...] = src[:, a:b].transpose(2, 1, 0)
        norms = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3])
        off = np.abs(norms - 1.0).max()
        if not np.isfinite(off):
            return out, {"points: finite"}
        if off > SO3.tolerance:
            return out, {"points: unit"}
        x /= norms
    return out, set()


def _tracks_of(points, times):
    """(points (M, n, 4) float64, lead shape, times (n,)) when points and times have the shapes and the times the
    values `check_data` accepts (the point values are checked during the passes); else None."""
    if np.iscomplexobj(points) or np.iscomplexobj(times):
        return None
    points = np.asarray(points, dtype=float)
    if points.ndim < 2 or points.shape[-1] != 4 or points.shape[-2] < 2 or 0 in points.shape[:-2]:
        return None
    n = points.shape[-2]
    times = np.arange(n, dtype=float) if times is None else np.asarray(times, dtype=float)
    if times.shape != (n,) or not np.isfinite(times).all() or (np.diff(times) <= 0.0).any():
        return None
    if unresolved_spacing(times).any():
        return None
    return points.reshape((-1, n, 4)), points.shape[:-2], times


def _workers(m, n):
    """Worker threads for M = m tracks of n keys: one per THREAD_MIN_KEYS keys at most."""
    return threads.workers(min(m, max(1, (m * n) // THREAD_MIN_KEYS)))


def _block_count(m, n):
    """Blocks of tracks for M = m tracks of n keys: at least one per worker thread, at most TRACK_KEYS keys each."""
    return min(m, max(_workers(m, n), math.ceil(m * n / TRACK_KEYS)))


def _run(job, m, n):
    """job(block) for slices of consecutive tracks of M = m tracks of n keys: at least one block per worker
    thread, at most TRACK_KEYS keys a block."""
    workers = _workers(m, n)
    count = _block_count(m, n)
    bounds = np.linspace(0, m, count + 1).astype(int)
    numbers = THREAD_BLOCK_NUMBERS if workers > 1 else BLOCK_NUMBERS

    def run(block):
        _local.block_numbers = numbers
        try:
            job(block)
        finally:
            del _local.block_numbers

    threads.run(run, [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])])


def _by_blocks(points, work):
    """work(data, dots) for the blocks of tracks of points (M, n, 4) (float64), on worker threads: data (4, n, m)
    the block checked and normalized (`_load`), dots (n-1, m) for work to fill with <p_j, p_{j+1}> of the data;
    work returns nodes (4, n, m), velocities (3, n, m), node steps (3, n-1, m), passes (m,), failed checks. Returns
    the nodes (M, n, 4), velocities (M, n, 3), node steps (M, n-1, 3), passes (M,) and all failed checks (with the
    data's own: finite, unit, unique geodesics).

    The outputs are views with the tracks last in memory (`_tracks_first`): the block's own arrays when one block
    holds every track (a worker thread's call), else arrays (k, n, M) that the blocks fill. Transposed copies
    (tracks first in memory) cost more than all that a bake on the key frames does with them."""
    m, n = points.shape[:2]
    passes = np.zeros(m, dtype=int)
    failed = set()
    arrays = [None, None, None]  # nodes, velocities, steps, (k, n, M)
    split = _block_count(m, n) > 1
    lock = threading.Lock()

    def job(block):
        data, bad = _load(points, block)
        if bad:
            failed.update(bad)
            return
        dots = np.empty((n - 1, data.shape[2]))
        fitted, v, logs, counts, bad = work(data, dots)
        if _near_cut_locus(dots, 1.01).any():
            bad.add("points: unique geodesics")
        failed.update(bad)
        passes[block] = counts
        for index, x in enumerate((fitted, v, logs)):
            if not split:
                arrays[index] = x
                continue
            with lock:
                if arrays[index] is None:
                    arrays[index] = np.empty(x.shape[:2] + (m,), dtype=x.dtype)
            arrays[index][:, :, block] = x

    _run(job, m, n)
    if failed & {"points: finite", "points: unit"}:  # some block was not fitted: the caller raises the check's error
        arrays = [np.zeros((4, n, m)), np.zeros((3, n, m)), np.zeros((3, n - 1, m))]
    nodes, velocities, steps = (_tracks_first(x) for x in arrays)
    return nodes, velocities, steps, passes, failed


def _tracks_first(x):
    """(k, n, m) as the view (m, n, k)."""
    return x.transpose(2, 1, 0)


def fit_tracks(points, times, lam, *, bulk=None, tol=TOL, max_passes=MAX_PASSES):
    """The fit of tracks points (M, n, 4) (float64) sharing the times (n,), lam > 0. Returns nodes (M, n, 4),
    velocities (M, n, 3), node steps (M, n-1, 3), passes per track (M,) and the names of the failed checks.
    bulk: the precision of the bulk of the work (default: see FLOAT32_KEYS); tol, max_passes: the stop rule."""
    if bulk is None:
        bulk = np.float32 if points.shape[1] >= FLOAT32_KEYS else np.float64
    factor = SmoothingFactor(times, lam)
    solve_dtype = solve_precision(factor, bulk)
    return _by_blocks(points, lambda data, dots: _fit_block(data, factor, bulk, solve_dtype, tol, max_passes, dots))


def interpolate_tracks(points, times, *, bulk=np.float64):
    """The natural-spline interpolation of tracks points (M, n, 4) sharing the times (n,): nodes (the points,
    normalized and sign-continuous) (M, n, 4), velocities (M, n, 3), node steps (M, n-1, 3), failed checks.
    In float64 by default: one pass, whose results then equal the 3×3 development's to rounding."""
    factor = SmoothingFactor(times, 0.0)
    solve_dtype = solve_precision(factor, bulk)

    def work(data, dots):
        v, logs = Tracks(data, factor, bulk, solve_dtype).interpolate(dots)
        failed = set() if _control_polygons_safe(v, factor.h, dots) else {"control points"}
        _sign_continuous(data, dots)
        return data, v, logs, 1, failed

    nodes, velocities, steps, _passes, failed = _by_blocks(points, work)
    return nodes, velocities, steps, failed


def applies(manifold):
    """Whether `manifold` is SO(3) itself (a subclass may change what this module assumes)."""
    return type(manifold) is SO3


def _checked(manifold, points, times, lead, nodes, velocities, steps, failed):
    """(times, nodes, velocities, node steps, check_polygons) with the tracks' leading axes, after the checks that
    failed here have been run again by the core, which raises its own message (the checks here are exact or
    conservative). check_polygons: whether the bound on the control polygons did not hold, so that
    `spline.from_velocities` must make its exact check."""
    if any(name.startswith("points") for name in failed):
        check_data(manifold, points.reshape(lead + points.shape[1:]), times)
    shape = lambda x: x.reshape(lead + x.shape[1:])  # noqa: E731
    nodes, velocities, steps = shape(nodes), shape(velocities), shape(steps)
    if "fitted nodes: unique geodesics" in failed:
        manifold.check_unique_geodesics(nodes[..., :-1, :], nodes[..., 1:, :], "fitted nodes", pair_names(nodes))
    return times, nodes, velocities, steps, "control points" in failed


def fit(manifold, points, times, lam):
    """`smoothing.fit(manifold, points, times, lam=lam)` for SO(3), lam > 0, open: (times, nodes, velocities,
    node steps, check_polygons) for `spline.from_tracks`, or the checks' error."""
    tracks = _tracks_of(points, times)
    if tracks is None:
        check_data(manifold, points, times)  # raises its message on the shapes or times
    points, lead, times = tracks
    nodes, velocities, steps, _, failed = fit_tracks(points, times, lam)
    return _checked(manifold, points, times, lead, nodes, velocities, steps, failed)


def interpolate(manifold, points, times):
    """`spline.interpolate(manifold, points, times)` for SO(3), open: as `fit`."""
    tracks = _tracks_of(points, times)
    if tracks is None:
        check_data(manifold, points, times)
    points, lead, times = tracks
    nodes, velocities, steps, failed = interpolate_tracks(points, times)
    return _checked(manifold, points, times, lead, nodes, velocities, steps, failed)
