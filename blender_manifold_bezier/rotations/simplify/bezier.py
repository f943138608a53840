"""What Blender plays on an F-curve, in numpy: its keys' Bézier, linear and constant segments evaluated as Blender's
F-curve evaluation does, at many times at once. Numpy only (no bpy).

Blender stores keys and handles in single precision and evaluates a segment between keys ``k`` and ``k+1`` like
this (the interpolation is key k's):

- CONSTANT: key k's value; LINEAR: the straight line between the two keys;
- BEZIER: the 2-D cubic with control points (key k, its right handle, key k+1's left handle, key k+1). A handle
  that reaches past the other key in time is first shortened along itself to the segment's length (so the curve
  stays a function of time); then the cubic's x(u) = frame is solved for u in [0, 1] and y(u) is the value. When
  all four values agree the segment is flat.
- At a key (within 1e-4 frames) the key's value; before the first key and after the last one, the end values
  (constant extrapolation; other extrapolation and modifiers are the caller's business).

Other interpolations (the easing ones: SINE, BACK, ELASTIC, ...) are not evaluated here: `unsupported` names the
times that need ``fcurve.evaluate``.
"""

from dataclasses import dataclass

import numpy as np

#: Keyframe.interpolation codes used here (Blender's enum values of CONSTANT, LINEAR, BEZIER).
CONSTANT, LINEAR, BEZIER = 0, 1, 2
#: Blender reads a time this close to a key as the key itself.
ON_KEY = 1e-4


@dataclass
class CurveKeys:
    """The keys of one F-curve as arrays: co, handle_left, handle_right (n, 2) and interpolation (n,) codes."""

    co: np.ndarray
    handle_left: np.ndarray
    handle_right: np.ndarray
    interpolation: np.ndarray

    def __post_init__(self):
        self.co = np.asarray(self.co, dtype=float).reshape(-1, 2)
        self.handle_left = np.asarray(self.handle_left, dtype=float).reshape(-1, 2)
        self.handle_right = np.asarray(self.handle_right, dtype=float).reshape(-1, 2)
        self.interpolation = np.asarray(self.interpolation, dtype=np.int64).reshape(-1)

    @property
    def frames(self):
        return self.co[:, 0]

    def __len__(self):
        return len(self.co)


def _segments(frames, times):
    """Index of the segment (its first key) of each time among keys at ``frames`` (n,), clipped to [0, n-2]."""
    return np.clip(np.searchsorted(frames, times, side="right") - 1, 0, max(len(frames) - 2, 0))


def unsupported(keys, times):
    """Mask of ``times`` inside a segment whose interpolation is not CONSTANT, LINEAR or BEZIER (and not on a key)."""
    times = np.asarray(times, dtype=float)
    if len(keys) < 2 or np.isin(keys.interpolation[:-1], (CONSTANT, LINEAR, BEZIER)).all():
        return np.zeros(times.shape, dtype=bool)  # (the usual case: no segment is of another kind)
    segment = _segments(keys.frames, times)
    inside = (times > keys.frames[0] + ON_KEY) & (times < keys.frames[-1] - ON_KEY)
    other = ~np.isin(keys.interpolation[segment], (CONSTANT, LINEAR, BEZIER))
    return inside & other & ~_on_key(keys, times)


def _on_key(keys, times):
    position = np.clip(np.searchsorted(keys.frames, times), 0, len(keys) - 1)
    lower = np.maximum(position - 1, 0)
    return (np.abs(keys.frames[position] - times) <= ON_KEY) | (np.abs(keys.frames[lower] - times) <= ON_KEY)


def evaluate(keys, times):
    """Values (m,) Blender plays at ``times`` (m,) from ``keys`` (unsupported interpolations give the linear value;
    see `unsupported`)."""
    times = np.asarray(times, dtype=float)
    n = len(keys)
    if n == 0:
        return np.zeros(times.shape)
    frames, values = keys.frames, keys.co[:, 1]
    if n == 1:
        return np.full(times.shape, values[0])
    k = _segments(keys.frames, times)
    x0, y0 = frames[k], values[k]
    x3, y3 = frames[k + 1], values[k + 1]
    out = y0 + (y3 - y0) * np.clip((times - x0) / (x3 - x0), 0.0, 1.0)  # LINEAR (and the fallback)
    interpolation = keys.interpolation[k]
    out = np.where(interpolation == CONSTANT, y0, out)
    bezier = np.flatnonzero(interpolation == BEZIER)
    if len(bezier):
        kb = k[bezier]
        out[bezier] = bezier_values(
            keys.co[kb], keys.handle_right[kb], keys.handle_left[kb + 1], keys.co[kb + 1], times[bezier]
        )
    out = np.where(times <= frames[0], values[0], out)
    out = np.where(times >= frames[-1], values[-1], out)
    position = np.clip(np.searchsorted(frames, times), 0, n - 1)
    near = np.where(np.abs(frames[position] - times) <= ON_KEY, position, np.maximum(position - 1, 0))
    exact = np.abs(frames[near] - times) <= ON_KEY
    return np.where(exact, values[near], out)


#: times per block of `evaluate_many` (a block's arrays are this many times the curves' count): on a 10 000-frame
#: capture (50 000 check times, four channels) the read took 2.5 s unblocked.
EVALUATE_BLOCK = 4096


def evaluate_many(curves, times):
    """`evaluate` of several curves at the same ``times``: (m, len(curves)). Curves keyed on the same frames with
    only Bézier segments (a capture's channels, the keys written here) share one solve for the segments' times."""
    times = np.asarray(times, dtype=float)
    first = curves[0]
    same = len(first) >= 2 and all(
        len(c) == len(first) and np.array_equal(c.frames, first.frames) and np.all(c.interpolation[:-1] == BEZIER)
        for c in curves)
    if not same:
        return np.stack([evaluate(c, times) for c in curves], axis=1)
    co = np.stack([c.co for c in curves], axis=1)  # (n, m, 2)
    right = np.stack([c.handle_right for c in curves], axis=1)
    left = np.stack([c.handle_left for c in curves], axis=1)
    # in blocks of times, whose temporaries stay in cache
    return np.concatenate([_evaluate_alike(first.frames, co, right, left, times[start : start + EVALUATE_BLOCK])
                           for start in range(0, len(times), EVALUATE_BLOCK)])


def _evaluate_alike(frames, co, right, left, times):
    """`evaluate_many` of Bézier curves keyed on the same ``frames``: keys co (n, m, 2) and handles (n, m, 2)."""
    k = _segments(frames, times)
    v1, v2, v3, v4 = co[k], right[k], left[k + 1], co[k + 1]  # (t, m, 2)
    shape = v1.shape
    flat = [v.reshape(-1, 2) for v in (v1, v2, v3, v4)]
    out = bezier_values(*flat, np.repeat(times, co.shape[1])).reshape(shape[:2])
    values = co[:, :, 1]
    out = np.where((times <= frames[0])[:, None], values[0], out)
    out = np.where((times >= frames[-1])[:, None], values[-1], out)
    position = np.clip(np.searchsorted(frames, times), 0, len(frames) - 1)
    near = np.where(np.abs(frames[position] - times) <= ON_KEY, position, np.maximum(position - 1, 0))
    exact = np.abs(frames[near] - times) <= ON_KEY
    return np.where(exact[:, None], values[near], out)


def correct_handles(v1, v2, v3, v4):
    """Blender's handle correction of a Bézier segment (points (m, 2)): a handle longer in time than the segment is
    scaled back along itself to the segment's length. Returns the corrected (v2, v3)."""
    length = (v4[:, 0] - v1[:, 0])[:, None]
    h1 = v1 - v2
    h2 = v4 - v3
    len1 = np.abs(h1[:, :1])
    len2 = np.abs(h2[:, :1])
    v2 = np.where(len1 > length, v1 - h1 * (length / np.where(len1 > 0, len1, 1.0)), v2)
    v3 = np.where(len2 > length, v4 - h2 * (length / np.where(len2 > 0, len2, 1.0)), v3)
    return v2, v3


def bezier_values(v1, v2, v3, v4, times):
    """Values at ``times`` (m,) of Bézier segments with control points v1..v4 (m, 2) (key, right handle, next key's
    left handle, next key), as Blender evaluates them."""
    length = v4[:, 0] - v1[:, 0]
    if np.any(np.abs(v1[:, 0] - v2[:, 0]) > length) or np.any(np.abs(v4[:, 0] - v3[:, 0]) > length):
        v2, v3 = correct_handles(v1, v2, v3, v4)
    u = solve_time(v1[:, 0], v2[:, 0], v3[:, 0], v4[:, 0], times)
    y = cubic(v1[:, 1], v2[:, 1], v3[:, 1], v4[:, 1], u)
    flat = ((np.abs(v1[:, 1] - v4[:, 1]) < _FLT_EPSILON) & (np.abs(v2[:, 1] - v3[:, 1]) < _FLT_EPSILON)
            & (np.abs(v3[:, 1] - v4[:, 1]) < _FLT_EPSILON))
    return np.where(flat, v1[:, 1], y)


_FLT_EPSILON = float(np.finfo(np.float32).eps)


def cubic(p0, p1, p2, p3, u):
    """The cubic Bézier with control values p0..p3 at parameters u (all broadcast)."""
    s = 1.0 - u
    return s * s * (s * p0 + 3.0 * u * p1) + u * u * (3.0 * s * p2 + u * p3)


def solve_time(x0, x1, x2, x3, times):
    """u in [0, 1] with x(u) = time on the cubic with control times x0..x3 (monotone after `correct_handles`):
    Newton steps from the linear guess, then bisection where they did not converge (a handle at the end of the
    segment makes x'(u) vanish there)."""
    span = x3 - x0
    span = np.where(span > 0.0, span, 1.0)
    u = np.clip((times - x0) / span, 0.0, 1.0)
    c1 = 3.0 * (x1 - x0)
    c2 = 3.0 * (x0 - 2.0 * x1 + x2)
    c3 = x3 - x0 + 3.0 * (x1 - x2)
    target = times - x0
    linear = (np.abs(c2) <= 1e-12 * span) & (np.abs(c3) <= 1e-12 * span)
    if linear.all():
        return u
    # Handles at a third up to single-precision rounding (Blender's auto handles, ours): x is linear to about 1e-7,
    # and one Newton step from the linear guess reaches the root to rounding (its error is the square of that).
    # Newton converges quadratically from there: stop as soon as every time is solved (float32 handles of keys
    # far from frame 0 are off a third by ~1e-4 of a short segment, which takes two steps instead of one).
    nearly = np.all(np.abs(c2) <= 1e-4 * span) and np.all(np.abs(c3) <= 1e-4 * span)
    solved = 1e-9 * np.maximum(span, 1.0)
    f = ((c3 * u + c2) * u + c1) * u - target
    for step_count in range(1 if nearly else 6):
        if step_count and np.all(np.abs(f) <= solved):
            break
        df = (3.0 * c3 * u + 2.0 * c2) * u + c1
        step = np.where(np.abs(df) > 1e-12 * span, f / np.where(df != 0.0, df, 1.0), 0.0)
        u = np.clip(u - step, 0.0, 1.0)
        f = ((c3 * u + c2) * u + c1) * u - target
    bad = np.flatnonzero(np.abs(f) > solved)
    if len(bad):
        lo = np.zeros(len(bad))
        hi = np.ones(len(bad))
        b1, b2, b3, bt = c1[bad], c2[bad], c3[bad], target[bad]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            above = ((b3 * mid + b2) * mid + b1) * mid > bt
            hi = np.where(above, mid, hi)
            lo = np.where(above, lo, mid)
        u[bad] = 0.5 * (lo + hi)
    return u


def as_float32(array):
    """What Blender stores of float64 values: the nearest single-precision numbers, as float64."""
    return np.asarray(array, dtype=np.float32).astype(float)
