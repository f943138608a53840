"""Closed loops by the cyclic solve (core/cyclic.py, core/periodic.py): the exact periodic splines on R^d, the
unrolled loop on S² and SO(3), C¹ at the seam, tracks, weights, and lam up to 1e300 at a cost independent of lam.

Oracles: scipy's periodic CubicSpline; the periodic smoothing spline in Reinsch form solved in rational arithmetic
(fractions.Fraction, exact for any lam); the unrolled loop (`periodic.closed`, the construction closed loops used
before the cyclic solve: the loop repeated on both sides, the open spline, one period kept), with the open fit's
passes (`smoothing._pass`) run to their fixed point; Karcher means by the closed forms of core_helpers; finite
differences."""

import tracemalloc
from fractions import Fraction

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from blender_manifold_bezier.core import SO3, Euclidean, Sphere, fit, interpolate, periodic, smoothing
from blender_manifold_bezier.core.clamped import clamp, key_spline
from blender_manifold_bezier.core.development import develop_points
from blender_manifold_bezier.core.spline import from_velocities
from core_helpers import (EVALUATIONS, random_times, rotation_error, so3_exp, so3_log, so3_walk,
                          sphere_exp, sphere_log, sphere_walk)
from test_periodic import _seam_jump

pytestmark = pytest.mark.numpy_only


def _loop_times(rng, n):
    return random_times(rng, n + 1, start=0.0)


# --- oracles ------------------------------------------------------------------------------------------------------
def _solve_exactly(matrix, rhs):
    """Gauss-Jordan elimination in Fractions: matrix (k, k), rhs (k, c) lists."""
    k = len(matrix)
    rows = [list(matrix[i]) + list(rhs[i]) for i in range(k)]
    for col in range(k):
        pivot = next(r for r in range(col, k) if rows[r][col] != 0)
        rows[col], rows[pivot] = rows[pivot], rows[col]
        for r in range(k):
            if r != col and rows[r][col] != 0:
                factor = rows[r][col] / rows[col][col]
                rows[r] = [a - factor * b for a, b in zip(rows[r], rows[col])]
    return [[x / rows[i][i] for x in rows[i][k:]] for i in range(k)]


def _reinsch_periodic(times, values, lam, weights=None):
    """The periodic cubic smoothing spline, min Σ w_j (p_j - y_j)² + lam ∫ γ''², in Reinsch form, exactly: with the
    knot values p and second derivatives c (periodic indices), C² reads Qᵀp = R c, and the minimizer is
    (R + lam Qᵀ W⁻¹ Q) c = Qᵀ y, p = y - lam W⁻¹ Q c (W⁻¹ = 0 for w = inf). Returns the values and slopes (float)."""
    n = len(values)
    h = [Fraction(b) - Fraction(a) for a, b in zip(times[:-1], times[1:])]
    y = [[Fraction(v) for v in row] for row in values]
    inv_w = [Fraction(1) if weights is None else (Fraction(0) if np.isinf(w) else 1 / Fraction(w))
             for w in (weights if weights is not None else [1] * n)]
    qt = [[Fraction(0)] * n for _ in range(n)]  # (Qᵀ p)_j = (p_{j+1} - p_j)/h_j - (p_j - p_{j-1})/h_{j-1}
    r = [[Fraction(0)] * n for _ in range(n)]
    for j in range(n):
        left, right = h[j - 1], h[j]
        qt[j][(j + 1) % n] += 1 / right
        qt[j][j] -= 1 / right + 1 / left
        qt[j][j - 1] += 1 / left
        r[j][j - 1] += left / 6
        r[j][j] += (left + right) / 3
        r[j][(j + 1) % n] += right / 6
    lam = Fraction(lam)
    matrix = [[r[i][k] + lam * sum(qt[i][j] * inv_w[j] * qt[k][j] for j in range(n)) for k in range(n)]
              for i in range(n)]
    rhs = [[sum(qt[i][j] * y[j][c] for j in range(n)) for c in range(len(y[0]))] for i in range(n)]
    c = _solve_exactly(matrix, rhs)
    p = [[y[j][d] - lam * inv_w[j] * sum(qt[i][j] * c[i][d] for i in range(n)) for d in range(len(y[0]))]
         for j in range(n)]
    slopes = [[(p[(j + 1) % n][d] - p[j][d]) / h[j] - h[j] * (2 * c[j][d] + c[(j + 1) % n][d]) / 6
               for d in range(len(y[0]))] for j in range(n)]
    return np.array(p, dtype=float), np.array(slopes, dtype=float)


def _open_fixed_point(manifold, lam):
    """The open smoothing spline at the fixed point of the open fit's passes (run until the nodes move by less
    than 1e-15), as a construction for the unrolled loop."""

    def construct(points, times, weights=None):
        spacing = np.diff(times)
        nodes, velocities, *_ = smoothing._pass(manifold, spacing, points, points, lam, weights)
        for _ in range(80):
            moved, velocities, *_ = smoothing._pass(manifold, spacing, points, nodes, lam, weights)
            change, nodes = np.max(manifold.dist(moved, nodes)), moved
            if change < 1e-15:
                break
        return from_velocities(manifold, times, manifold.canonical(nodes), velocities)

    return construct


def _karcher_mean(manifold, points, weights):
    """The weighted Karcher mean by its gradient iteration x <- exp_x(Σ w_i log_x p_i / Σ w_i), closed forms."""
    is_so3 = isinstance(manifold, SO3)
    log, exp = (so3_log, so3_exp) if is_so3 else (sphere_log, sphere_exp)
    x = points[0]
    for _ in range(300):
        step = sum(w * log(x, p) for w, p in zip(weights, points)) / np.sum(weights)
        x = exp(x, step)
    return x


def _distance(manifold, a, b):
    return rotation_error(a, b) if isinstance(manifold, SO3) else np.linalg.norm(a - b, axis=-1)


def _walk(manifold, rng, n, step_range=(0.2, 1.2)):
    return so3_walk(rng, n, step_range) if isinstance(manifold, SO3) else sphere_walk(rng, n, step_range)


# --- R^d: exact -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [3, 4, 11])
def test_rd_interpolation_is_scipys_periodic_spline_on_uneven_knots(n):
    rng = np.random.default_rng(n)
    times = _loop_times(rng, n)
    points = rng.standard_normal((2, n, 3))  # two tracks
    spline = interpolate(Euclidean(3), points, times, periodic=True)
    t = np.linspace(times[0], times[-1], 501)
    for track in range(2):
        reference = CubicSpline(times, np.vstack((points[track], points[track, :1])), bc_type="periodic")
        np.testing.assert_allclose(spline(t)[track], reference(t), rtol=0, atol=1e-12)
        np.testing.assert_allclose(spline.derivative(t)[track], reference(t, 1), rtol=0, atol=1e-11)


@pytest.mark.parametrize("lam", [0.01, 1.0, 100.0, 1e8, 1e16, 1e20, 1e300])
@pytest.mark.parametrize("n, weighted", [(3, False), (7, False), (7, True)])
def test_rd_smoothing_is_the_exact_periodic_smoothing_spline(n, weighted, lam):
    rng = np.random.default_rng(n + 10 * weighted)
    times = np.round(_loop_times(rng, n), 3)
    values = np.round(rng.standard_normal((n, 2)), 3)
    weights = None
    if weighted:
        weights = np.round(rng.uniform(0.2, 3.0, n), 2)
        weights[2] = np.inf  # pinned
    spline = fit(Euclidean(2), values, times, lam=lam, periodic=True, weights=weights)
    nodes, slopes = _reinsch_periodic(times, values, lam, weights)
    scale = np.abs(values).max()
    np.testing.assert_allclose(spline(times[:-1]), nodes, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(spline.derivative(times[:-1]), slopes, rtol=0,
                               atol=1e-9 * scale / np.diff(times).min())


@pytest.mark.parametrize("lam", [1e16, 1e20, 1e300])
def test_rd_strong_smoothing_is_the_weighted_mean(lam):
    rng = np.random.default_rng(7)
    n = 9
    times = _loop_times(rng, n)
    values = rng.standard_normal((n, 3)) + 5.0
    weights = rng.uniform(0.0, 2.0, n)
    weights[4] = 0.0
    spline = fit(Euclidean(3), values, times, lam=lam, periodic=True, weights=weights)
    mean = weights @ values / weights.sum()
    t = np.linspace(times[0], times[-1], 101)
    np.testing.assert_allclose(spline(t), np.broadcast_to(mean, (101, 3)), rtol=0, atol=1e-12)
    assert np.abs(spline.derivative(t)).max() < 1e-12


# --- S², SO(3): the unrolled loop ------------------------------------------------------------------------------
@pytest.mark.parametrize("manifold", [Sphere(), SO3()], ids=["S2", "SO3"])
@pytest.mark.parametrize("n", [3, 8])
def test_interpolation_is_the_unrolled_loop(manifold, n):
    rng = np.random.default_rng(20 + n)
    times = _loop_times(rng, n)
    points = np.stack([_walk(manifold, rng, n) for _ in range(3)])  # three tracks
    spline = interpolate(manifold, points, times, periodic=True)
    unrolled = periodic.closed(lambda p, t: interpolate(manifold, p, t), manifold, points, times)
    t = np.linspace(times[0], times[-1], 401)
    assert _distance(manifold, spline(t), unrolled(t)).max() < 1e-12
    velocity, unrolled_velocity = spline.derivative(t), unrolled.derivative(t)
    if isinstance(manifold, SO3):  # the velocity of the same representative
        velocity = velocity * np.sign(np.sum(spline(t) * unrolled(t), axis=-1))[..., None]
    assert np.abs(velocity - unrolled_velocity).max() < 1e-11


@pytest.mark.parametrize("manifold", [Sphere(), SO3()], ids=["S2", "SO3"])
@pytest.mark.parametrize("lam, weighted", [(0.3, False), (5.0, False), (2.0, True)])
def test_smoothing_is_the_unrolled_loop_at_the_fixed_point(manifold, lam, weighted):
    """The unrolled open fit run to the fixed point of its passes, one period kept: the same spline to 1e-9."""
    rng = np.random.default_rng(int(10 * lam) + weighted)
    n = 7
    times = _loop_times(rng, n)
    points = _walk(manifold, rng, n)
    weights = None
    if weighted:
        weights = rng.uniform(0.5, 2.0, n)
        weights[1] = np.inf
    spline = fit(manifold, points, times, lam=lam, periodic=True, weights=weights)
    unrolled = periodic.closed(_open_fixed_point(manifold, lam), manifold, points, times, lam, weights=weights)
    t = np.linspace(times[0], times[-1], 401)
    assert _distance(manifold, spline(t), unrolled(t)).max() < 1e-9
    if weighted:  # the pinned point is interpolated
        assert _distance(manifold, spline(times[1]), points[1]) < 1e-12


@pytest.mark.parametrize("manifold", [Sphere(), SO3()], ids=["S2", "SO3"])
@pytest.mark.parametrize("lam", [0.0, 1.0, 1e16])
def test_the_seam_is_c1_by_finite_differences(manifold, lam):
    rng = np.random.default_rng(30)
    n = 5
    times = _loop_times(rng, n)
    points = _walk(manifold, rng, n)
    for evaluation in EVALUATIONS:
        spline = fit(manifold, points, times, lam=lam, periodic=True, evaluation=evaluation)
        jump, gap = _seam_jump(spline, isinstance(manifold, SO3))  # one-sided differences across the seam
        assert jump < 1e-6 and gap < 1e-12


@pytest.mark.parametrize("manifold", [Sphere(), SO3()], ids=["S2", "SO3"])
def test_tracks_are_fitted_as_if_alone(manifold):
    rng = np.random.default_rng(40)
    n = 6
    times = _loop_times(rng, n)
    points = np.stack([np.stack([_walk(manifold, rng, n) for _ in range(3)]) for _ in range(2)])  # (2, 3, n, d)
    weights = rng.uniform(0.5, 2.0, n)
    together = fit(manifold, points, times, lam=2.0, periodic=True, weights=weights)
    t = np.linspace(times[0], times[-1], 97)
    samples = together(t)
    for i in range(2):
        for j in range(3):
            alone = fit(manifold, points[i, j], times, lam=2.0, periodic=True, weights=weights)
            assert _distance(manifold, samples[i, j], alone(t)).max() < 1e-13


@pytest.mark.parametrize("manifold", [Sphere(), SO3()], ids=["S2", "SO3"])
@pytest.mark.parametrize("lam", [1e16, 1e20, 1e300])
def test_strong_smoothing_is_the_weighted_karcher_mean(manifold, lam):
    """As lam grows the closed fit tends to a constant curve at the (weighted) Karcher mean of the loop."""
    rng = np.random.default_rng(50)
    n = 4
    points = _walk(manifold, rng, n, (0.3, 0.6))
    weights = rng.uniform(0.5, 2.0, n)
    spline = fit(manifold, points, None, lam=lam, periodic=True, weights=weights)
    t = np.linspace(0.0, n, 41)
    mean = _karcher_mean(manifold, points, weights)
    assert _distance(manifold, spline(t), mean).max() < 1e-9
    assert np.abs(spline.derivative(t)).max() < 1e-9


@pytest.mark.parametrize("manifold", [Euclidean(3), Sphere()], ids=["R3", "S2"])
def test_memory_does_not_grow_with_lam(manifold):
    """The peak of the memory a fit allocates (tracemalloc: numpy's buffers included) at lam = 1e300 is that at
    lam = 1: nothing is sized by lam (the unrolled loop needed 0.87 GB for lam = 1e16 on 4 points)."""
    rng = np.random.default_rng(60)
    points = sphere_walk(rng, 4)

    def peak(lam):
        tracemalloc.start()
        fit(manifold, points, None, lam=lam, periodic=True)(np.linspace(0.0, 4.0, 9))
        size = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return size

    peak(1.0)  # imports and caches
    reference = peak(1.0)
    for lam in (1e16, 1e20, 1e300):
        assert peak(lam) < 1.5 * reference + 100_000


def test_the_unrolled_construction_refuses_a_padding_beyond_its_limit():
    """`periodic.closed` (held keys, method "optimal") still unrolls: it names the problem instead of allocating."""
    points = sphere_walk(np.random.default_rng(70), 4)
    with pytest.raises(ValueError, match="too strong for this construction"):
        periodic.closed(lambda p, t: interpolate(Sphere(), p, t), Sphere(), points, None, 1e20)


def test_the_holonomy_of_a_loop_on_the_sphere_is_the_rotation_by_its_area():
    """Gauss-Bonnet: transport around the octant triangle (area π/2) turns T_{d_0} by π/2 about d_0; the
    development once around the loop, as closed loops use it, ends with that rotation."""
    loop = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    frames, _, _ = develop_points(Sphere(), loop)
    holonomy = frames[-1]
    tangent = np.array([0.0, 1.0, 0.0])
    turned = holonomy @ tangent
    assert np.isclose(turned @ loop[0], 0.0, atol=1e-15)
    assert np.isclose(np.arccos(np.clip(turned @ tangent, -1.0, 1.0)), np.pi / 2, atol=1e-12)


@pytest.mark.parametrize("lam", [0.0, 2.0])
def test_clamped_loops_are_the_unrolled_clamped_loops(lam):
    """Clamped tangents on a closed loop (no holds): the closed spline clamped across the seam, as the unrolled
    loop clamps its middle period."""
    rng = np.random.default_rng(80)
    n = 7
    times = _loop_times(rng, n)
    points = so3_walk(rng, n, (0.3, 1.5))
    spline = key_spline(SO3(), points, times, lam=lam, tangents="CLAMPED", periodic=True)
    open_clamped = lambda p, t: key_spline(SO3(), p, t, lam=lam, tangents="CLAMPED")  # noqa: E731
    unrolled = periodic.closed(open_clamped if lam == 0.0 else _clamped_fixed_point(lam), SO3(), points, times, lam)
    t = np.linspace(times[0], times[-1], 301)
    assert rotation_error(spline(t), unrolled(t)).max() < (1e-12 if lam == 0.0 else 1e-9)
    natural = key_spline(SO3(), points, times, lam=lam, periodic=True)
    assert rotation_error(spline(t), natural(t)).max() > 1e-3  # some tangents were clamped


def _clamped_fixed_point(lam):
    """The open fit at its passes' fixed point, then clamped: the unrolled oracle of a clamped closed fit."""
    def construct(points, times):
        spline = _open_fixed_point(SO3(), lam)(points, times)
        nodes = np.moveaxis(spline._nodes, 0, -2)
        velocities = clamp(SO3(), nodes, times, spline._velocities, steps=spline.node_steps())
        return from_velocities(SO3(), times, nodes, velocities)

    return construct
