"""method="optimal": the velocity-form spline minimizing ∫‖D²γ/dt²‖² dt (interpolate) or Σ w d² + lam·∫‖D²γ/dt²‖²
(fit) exactly. On R^d it is the natural / smoothing spline (scipy); on S² and SO(3) its gradient, computed here by
finite differences of an objective assembled from the public interface, vanishes; scipy's optimizer cannot lower
it; it is below "natural"; the quadrature energy agrees with the discrete midpoint acceleration; tracks and closed
loops work; on a great circle or about one axis it is the natural spline."""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import CubicSpline, make_interp_spline, make_smoothing_spline
from scipy.optimize import minimize

from blender_manifold_bezier.core import (SO3, Euclidean, Sphere, acceleration_energy, fit, interpolate,
                                          midpoint_acceleration)
from blender_manifold_bezier.core.spline import from_velocities
from core_helpers import great_circle_frame, quat_from_axis_angle, random_times, so3_walk, sphere_walk

pytestmark = pytest.mark.numpy_only

MANIFOLDS = {"sphere": Sphere(), "so3": SO3()}
#: the quadrature of the objective here: the default rule of acceleration_energy (checked against 80 nodes below).
REFERENCE_NODES = None
#: the S² curve of ManoptExamples (artificial_S2_composite_Bezier_curve), at t = 0 … 3.
T2 = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def walk(name, rng, n, step=(0.3, 0.8)):
    return sphere_walk(rng, n, step) if name == "sphere" else so3_walk(rng, n, step)


def knots(rng, n, uniform):
    return np.arange(n, dtype=float) if uniform else random_times(rng, n)


# --- an objective independent of the optimizer: the public spline and energy, perturbed in tangent coordinates ---
def tangent_basis(M, nodes):
    """(n, T, k): k orthonormal tangent directions at each node (S²: 2 of them, ⊥ p; SO(3): the 3 axes)."""
    if isinstance(M, SO3):
        return np.broadcast_to(np.eye(3), (len(nodes), 3, 3))
    helper = np.where(np.abs(nodes[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(nodes, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return np.stack((e1, np.cross(nodes, e1)), axis=-1)


class Objective:
    """Φ(x) = lam·E + Σ w d²(p_i, d_i) of the spline with nodes exp_{p*}(ξ) and velocities the transport of v* + η,
    x = (ξ, η) in orthonormal tangent coordinates (interpolation: η only, lam = 1, no data)."""

    def __init__(self, M, spline, data=None, lam=1.0, weights=None, periodic=False):
        self.M, self.times, self.data, self.lam = M, spline.times, data, lam
        cps = spline.control_points
        self.nodes = np.concatenate((cps[:, 0], cps[-1:, 3]))
        h = np.diff(spline.times)
        out = 3.0 * M.log(cps[:, 0], cps[:, 1]) / h[:, None]
        self.velocities = np.concatenate((out, -3.0 * M.log(cps[-1:, 3], cps[-1:, 2]) / h[-1]))
        self.periodic = periodic
        if periodic:  # node n is node 0: the variables are those of the n distinct nodes
            self.nodes, self.velocities = self.nodes[:-1], self.velocities[:-1]
        self.basis = tangent_basis(M, self.nodes)
        self.blocks = 1 if data is None else 2
        self.weights = np.ones(len(self.nodes)) if weights is None else np.asarray(weights, dtype=float)
        self.size = self.blocks * len(self.nodes) * self.basis.shape[-1]

    def spline(self, x):
        x = x.reshape(self.blocks, len(self.nodes), -1)
        to_tangent = lambda c: np.einsum("ntk,nk->nt", self.basis, c)  # noqa: E731
        velocities = self.velocities + to_tangent(x[-1])
        nodes = self.nodes
        if self.data is not None:
            offsets = to_tangent(x[0])
            nodes = self.M.exp(self.nodes, offsets)
            velocities = self.M.transport_along(self.nodes, offsets, velocities)
        if self.periodic:
            nodes, velocities = np.concatenate((nodes, nodes[:1])), np.concatenate((velocities, velocities[:1]))
        return from_velocities(self.M, self.times, nodes, velocities), nodes

    def __call__(self, x):
        spline, nodes = self.spline(x)
        value = self.lam * acceleration_energy(spline, REFERENCE_NODES)
        if self.data is not None:
            pinned = np.isinf(self.weights)
            value += np.sum(np.where(pinned, 0.0, self.weights) * self.M.dist(nodes[: len(self.data)], self.data) ** 2)
        return value

    def gradient(self, h=1e-3):
        """Sixth-order central differences at x = 0."""
        stencil = ((1, 45.0), (2, -9.0), (3, 1.0))
        g = np.zeros(self.size)
        for k in range(self.size):
            e = np.zeros(self.size)
            e[k] = h
            g[k] = sum(c * (self(j * e) - self(-j * e)) for j, c in stencil) / (60.0 * h)
        return g

    def relative_gradient(self):
        """‖∂Φ/∂η‖·rms|v| / Φ and ‖∂Φ/∂ξ‖·rms(step) / Φ: the relative change of Φ per relative change of the
        variables."""
        g = self.gradient().reshape(self.blocks, -1)
        value = self(np.zeros(self.size))
        speed = np.sqrt(np.mean(np.sum(self.velocities**2, axis=-1)))
        out = [np.linalg.norm(g[-1]) * speed / value]
        if self.blocks == 2:
            out.append(np.linalg.norm(g[0]) * speed * np.mean(np.diff(self.times)) / value)
        return max(out)


# --- R^d: the natural and smoothing splines ---------------------------------------------------------------------
@pytest.mark.parametrize("uniform", [True, False])
def test_euclidean_interpolation_is_the_natural_spline(uniform):
    rng = np.random.default_rng(1)
    times = knots(rng, 9, uniform)
    points = rng.normal(size=(9, 3))
    spline = interpolate(Euclidean(3), points, times, method="optimal")
    t = np.linspace(times[0], times[-1], 301)
    assert np.abs(spline(t) - make_interp_spline(times, points, k=3, bc_type="natural")(t)).max() < 1e-12


@pytest.mark.parametrize("uniform", [True, False])
def test_euclidean_fit_is_the_smoothing_spline(uniform):
    rng = np.random.default_rng(2)
    times = knots(rng, 12, uniform)
    points = rng.normal(size=(12, 2))
    spline = fit(Euclidean(2), points, times, lam=0.3, method="optimal")
    t = np.linspace(times[0], times[-1], 301)
    expected = np.stack([make_smoothing_spline(times, points[:, j], lam=0.3)(t) for j in range(2)], axis=-1)
    assert np.abs(spline(t) - expected).max() < 1e-12


# --- S² and SO(3): the true minimizer -----------------------------------------------------------------------------
CASES = [(name, kind, uniform) for name in MANIFOLDS for kind in ("interpolate", "fit") for uniform in (True, False)]


def case(name, kind, uniform, method):
    M = MANIFOLDS[name]
    rng = np.random.default_rng([len(name), len(kind), int(uniform)])
    n = 5
    points, times = walk(name, rng, n), knots(rng, n, uniform)
    if kind == "interpolate":
        spline = interpolate(M, points, times, method=method)
        return Objective(M, spline)
    lam = 0.2
    spline = fit(M, points, times, lam=lam, method=method)
    return Objective(M, spline, M.canonical(points), lam)


@pytest.mark.parametrize("name, kind, uniform", CASES)
def test_gradient_vanishes(name, kind, uniform):
    optimal = case(name, kind, uniform, "optimal")
    natural = case(name, kind, uniform, "natural")
    assert optimal.relative_gradient() <= 1e-10
    assert natural.relative_gradient() > 1e-5  # the test can fail: the development construction is not the optimum


@pytest.mark.parametrize("name, kind, uniform", [c for c in CASES if c[2] == (c[1] == "interpolate")])
def test_scipy_cannot_lower_it(name, kind, uniform):
    optimal = case(name, kind, uniform, "optimal")
    natural = case(name, kind, uniform, "natural")
    value = optimal(np.zeros(optimal.size))
    found = minimize(optimal, np.zeros(optimal.size), method="L-BFGS-B", options={"maxiter": 20})
    assert value - found.fun <= 1e-9 * value
    # The test can fail: from the natural spline the same search finds a lower value.
    lowered = minimize(natural, np.zeros(natural.size), method="L-BFGS-B", options={"maxiter": 5})
    start = natural(np.zeros(natural.size))
    assert start - lowered.fun > 1e-6 * start
    assert start > value * (1.0 + 1e-6)


def test_manopt_s2_curve_is_five_percent_below_natural():
    natural = interpolate(Sphere(), T2)
    optimal = interpolate(Sphere(), T2, method="optimal")
    e_natural, e_optimal = (acceleration_energy(s, REFERENCE_NODES) for s in (natural, optimal))
    a_natural, a_optimal = (midpoint_acceleration(s, 151) for s in (natural, optimal))
    assert 0.05 < e_natural / e_optimal - 1.0 < 0.06
    assert 0.05 < a_natural / a_optimal - 1.0 < 0.06  # the 5.4 %, on 151 samples
    assert Objective(Sphere(), optimal).relative_gradient() <= 1e-10


def test_weights_pin_and_weigh():
    rng = np.random.default_rng(5)
    M = SO3()
    points, times = M.canonical(so3_walk(rng, 7, (0.3, 0.7))), random_times(rng, 7)
    weights = np.array([1.0, np.inf, 0.5, 2.0, 0.0, 1.0, 3.0])
    spline = fit(M, points, times, lam=0.5, weights=weights, method="optimal")
    assert M.dist(spline(times[1]), points[1]) < 1e-12
    objective = Objective(M, spline, points, 0.5, weights)
    g = objective.gradient().reshape(2, len(points), -1)
    g[0, 1] = 0.0  # the pinned node does not move
    speed = np.sqrt(np.mean(np.sum(objective.velocities**2, axis=-1)))
    assert np.linalg.norm(g) * speed / objective(np.zeros(objective.size)) <= 1e-10


# --- the energy: quadrature against the discrete midpoint acceleration -------------------------------------------
def test_quadrature_is_converged():
    rng = np.random.default_rng(7)
    for spline in (interpolate(Sphere(), T2), interpolate(SO3(), so3_walk(rng, 8, (0.5, 1.5)), random_times(rng, 8))):
        assert abs(acceleration_energy(spline) / acceleration_energy(spline, 80) - 1.0) < 1e-13


def test_euclidean_energy_is_the_integral():
    rng = np.random.default_rng(8)
    times, y = random_times(rng, 7), rng.normal(size=7)
    spline = interpolate(Euclidean(1), y[:, None], times)
    cs = CubicSpline(times, y, bc_type="natural")
    expected = sum(quad(lambda t: cs(t, 2) ** 2, a, b)[0] for a, b in zip(times[:-1], times[1:]))
    assert abs(acceleration_energy(spline) - expected) < 1e-12 * expected


@pytest.mark.parametrize("name", MANIFOLDS)
def test_midpoint_acceleration_converges_to_a_quarter_of_the_energy(name):
    """At least first order in the sample spacing Δτ (the sum leaves out half a spacing at each end, and γ'' may
    jump at the knots, each costing O(Δτ)); the optimum, whose acceleration nearly vanishes at the ends and nearly
    does not jump, comes close to second order."""
    M = MANIFOLDS[name]
    rng = np.random.default_rng(9)
    spline = interpolate(M, walk(name, rng, 5), random_times(rng, 5), method="optimal")
    energy = acceleration_energy(spline)
    errors = [abs(4.0 * midpoint_acceleration(spline, n) - energy) / energy for n in (1001, 4001, 16001)]
    assert errors[-1] < 1e-6
    assert all(a / b > 8.0 for a, b in zip(errors[:-1], errors[1:]))


# --- tracks, closed loops, errors, geodesic data ------------------------------------------------------------------
def test_tracks_are_each_alone():
    rng = np.random.default_rng(10)
    times = random_times(rng, 6)
    tracks = np.stack([so3_walk(rng, 6, (0.3, 0.8)) for _ in range(3)])
    together = fit(SO3(), tracks, times, lam=0.3, method="optimal")
    t = np.linspace(times[0], times[-1], 50)
    for k in range(3):
        alone = fit(SO3(), tracks[k], times, lam=0.3, method="optimal")
        assert np.abs(np.abs(np.sum(together(t)[k] * alone(t), axis=-1)) - 1.0).max() < 1e-12
    leading = interpolate(Sphere(), np.stack([sphere_walk(rng, 5, (0.3, 0.8)) for _ in range(4)]).reshape(2, 2, 5, 3),
                          method="optimal")
    assert leading(np.linspace(0.0, 4.0, 9)).shape == (2, 2, 9, 3)


@pytest.mark.parametrize("name", MANIFOLDS)
def test_closed_loop_is_optimal(name):
    M = MANIFOLDS[name]
    rng = np.random.default_rng(11)
    points = walk(name, rng, 5, (0.3, 0.5))
    times = random_times(rng, 6)
    optimal = interpolate(M, points, times, periodic=True, method="optimal")
    natural = interpolate(M, points, times, periodic=True)
    objective = Objective(M, optimal, periodic=True)
    assert objective.relative_gradient() <= 1e-10
    assert acceleration_energy(optimal) < acceleration_energy(natural)
    smooth = fit(M, points, times, lam=0.2, periodic=True, method="optimal")
    assert acceleration_energy(smooth) < acceleration_energy(optimal)


def test_bad_method_and_evaluation():
    with pytest.raises(ValueError, match="natural.*optimal"):
        interpolate(Sphere(), T2, method="exact")
    with pytest.raises(ValueError, match="natural.*optimal"):
        fit(SO3(), so3_walk(np.random.default_rng(0), 4), lam=1.0, method="best")
    with pytest.raises(ValueError, match="casteljau"):
        interpolate(Sphere(), T2, method="optimal", evaluation="blended")


def test_great_circle_and_one_axis_are_natural():
    rng = np.random.default_rng(12)
    times = random_times(rng, 7)
    angles = np.cumsum(rng.uniform(0.2, 0.9, 7))
    _, _, circle = great_circle_frame(rng)
    axis = rng.normal(size=3)
    rotations = np.array([quat_from_axis_angle(axis, a) for a in angles])
    t = np.linspace(times[0], times[-1], 97)
    for M, points in ((Sphere(), circle(angles)), (SO3(), rotations)):
        for build in (lambda m: interpolate(M, points, times, method=m), lambda m: fit(M, points, times, lam=0.4,
                                                                                       method=m)):
            optimal, natural = build("optimal"), build("natural")
            assert np.abs(np.abs(np.sum(optimal(t) * natural(t), axis=-1)) - 1.0).max() < 1e-12
