"""Checks shared by test_interpolate.py and test_fit.py: knots, unit norm and C¹ of a spline by finite differences
(no core code is used to judge the result)."""

import numpy as np

from core_helpers import align_to, rotation_error

# One-sided second-order differences at the knots: truncation ~ h²|γ'''|/3 (measured ≤ 5e-9 relative on the random
# data of these tests, against 4e-7 with h = 1e-4), rounding ~ 10 eps/h ~ 1e-10. Central differences inside segments.
H_KNOT = 1e-5
H_INNER = 1e-5


def knot_error(spline, points, times, is_so3):
    x = spline(times)
    if is_so3:
        return rotation_error(x, points).max()
    return np.linalg.norm(x - points, axis=-1).max()


def norm_error(spline, n=400):
    t = np.linspace(spline.times[0], spline.times[-1], n)
    return np.abs(np.linalg.norm(spline(t), axis=-1) - 1.0).max()


def one_sided_velocities(spline, t, is_so3, h=H_KNOT):
    """Left and right second-order one-sided derivatives at each t (k,), ambient: (k, d) each."""
    offsets = np.array([-2 * h, -h, 0.0, h, 2 * h])
    out = []
    for ti in np.atleast_1d(t):
        x = spline(ti + offsets)
        if is_so3:
            x = align_to(x, x[2])
        left = (3 * x[2] - 4 * x[1] + x[0]) / (2 * h)
        right = (-3 * x[2] + 4 * x[3] - x[4]) / (2 * h)
        out.append((left, right))
    out = np.array(out)
    return out[:, 0], out[:, 1]


def c1_jumps(spline, is_so3, h=H_KNOT):
    """Relative velocity jumps at the interior knots (left vs right, and spline.derivative vs both)."""
    inner = spline.times[1:-1]
    if len(inner) == 0:
        return np.zeros(0), np.zeros(0)
    left, right = one_sided_velocities(spline, inner, is_so3, h)
    # The finite differences are taken on the representative spline(t) returns (q ~ -q), and the derivative is the
    # velocity of that same representative: no sign fix-up here.
    d = spline.derivative(inner)
    scale = np.maximum(1.0, np.linalg.norm(right, axis=-1))
    jump = np.linalg.norm(left - right, axis=-1) / scale
    deriv = np.maximum(np.linalg.norm(d - left, axis=-1), np.linalg.norm(d - right, axis=-1)) / scale
    return jump, deriv


def inner_derivative_error(spline, is_so3, rng, k=40, h=H_INNER):
    """max |spline.derivative(t) - central FD| / max(1, |FD|) at random t strictly inside segments."""
    times = spline.times
    seg = rng.integers(0, len(times) - 1, k)
    s = rng.uniform(0.05, 0.95, k)
    t = times[seg] + s * np.diff(times)[seg]
    worst = 0.0
    for ti in t:
        x = spline(np.array([ti - h, ti, ti + h]))
        if is_so3:
            x = align_to(x, x[1])
        fd = (x[2] - x[0]) / (2 * h)
        d = spline.derivative(ti)
        worst = max(worst, np.linalg.norm(d - fd) / max(1.0, np.linalg.norm(fd)))
    return worst
