"""C¹ Bézier surfaces on non-uniform knots (`interpolate_surface(M, grid, u_times, v_times)`): the R^d oracle (scipy's
natural cubic spline on the knots, along u then along v), C¹ in the real parameters on S² and SO(3), interpolation,
explicit uniform knots against the default, the bending energy in the real parameters, bad knots.

Oracles are independent of the core: scipy's make_interp_spline and Rotation, Gauss–Legendre quadrature of Bernstein
polynomials, one-sided finite differences, closed-form great circles (the shared ones from the uniform-grid tests).
"""

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import make_interp_spline
from scipy.spatial.transform import Rotation

from blender_manifold_bezier.core import SO3, Euclidean, Sphere, interpolate
from blender_manifold_bezier.core.surface import BezierSurface, control_points_from_node_vectors, interpolate_surface
from blender_manifold_bezier.core.surface_control import bending_energy, natural_node_vectors, optimal_node_vectors
from test_surface import great_circle_points, one_sided_derivatives, rotation_distance, sphere_distance, wxyz
from test_surface_control import _NODES, _WEIGHTS, _basis_values  # Gauss–Legendre on [0, 1], Bernstein values

pytestmark = pytest.mark.numpy_only

EVALUATIONS = ("karcher", "tensor", "casteljau")
C1_EVALUATIONS = ("karcher", "tensor")
CONTROLS = ("natural", "optimal")


# --- data ------------------------------------------------------------------------------------------------------------
def random_knots(rng, count, start=0.0, low=0.3, high=2.5):
    """count strictly increasing knots with spacings in [low, high] (ratios of neighbouring spacings up to ~8)."""
    return start + np.concatenate(([0.0], np.cumsum(rng.uniform(low, high, count - 1))))


def sphere_sheet_on(u_times, v_times, seed=0, scale=0.12, noise=0.04):
    """A latitude/longitude sheet on S² whose nodes are spread like the knots, with jitter."""
    rng = np.random.default_rng(seed)
    lat = scale * (u_times - u_times.mean())[:, None] + noise * rng.standard_normal((len(u_times), len(v_times)))
    lon = scale * (v_times - v_times.mean())[None, :] + noise * rng.standard_normal((len(u_times), len(v_times)))
    return np.stack((np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)), axis=-1)


def rotation_sheet_on(u_times, v_times, seed=0):
    """Unit quaternions (w, x, y, z) of a smooth two-parameter family spread like the knots, jitter, random signs."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(u_times - u_times.mean(), v_times - v_times.mean(), indexing="ij")
    rotvec = np.stack((0.15 * u, 0.12 * v, 0.03 * u * v), axis=-1) + 0.04 * rng.standard_normal(u.shape + (3,))
    q = wxyz(Rotation.from_rotvec(rotvec.reshape(-1, 3))).reshape(u.shape + (4,))
    return q * np.where(rng.random(u.shape + (1,)) < 0.5, -1.0, 1.0)


def euclidean_distance(p, q):
    return np.linalg.norm(p - q, axis=-1)


def knots_for(m, n, seed):
    rng = np.random.default_rng(seed)
    return random_knots(rng, m, start=-1.7), random_knots(rng, n, start=4.2)


CASES = {
    "R3": (Euclidean(3), lambda u, v, seed: np.random.default_rng(seed).standard_normal((len(u), len(v), 3)),
           euclidean_distance),
    "S2": (Sphere(), sphere_sheet_on, sphere_distance),
    "SO3": (SO3(), rotation_sheet_on, rotation_distance),
}


def natural_tensor_spline(u_times, v_times, grid, u, v, order=(0, 0)):
    """scipy's natural cubic spline on the knots along u, then along v, of a grid (m, n, d), on the dense grid u × v
    (its ∂_u^a ∂_v^b for order (a, b))."""
    along_u = make_interp_spline(u_times, grid, k=3, bc_type="natural", axis=0).derivative(order[0])(u)
    return make_interp_spline(v_times, along_u, k=3, bc_type="natural", axis=1).derivative(order[1])(v)


def parameters_with_knots(knots, count=17):
    """Parameters inside the patches and on every knot (the patch interfaces and the ends)."""
    return np.sort(np.concatenate((np.linspace(knots[0], knots[-1], count), knots)))


# --- R^d: scipy's natural spline on the knots --------------------------------------------------------------------
@pytest.mark.parametrize("evaluation", EVALUATIONS)
@pytest.mark.parametrize("shape", [(2, 2), (2, 5), (3, 3), (5, 7), (8, 4)])
def test_rd_equals_scipy_natural_spline_on_the_knots_along_u_then_v(shape, evaluation):
    u_times, v_times = knots_for(*shape, seed=shape[0] + 10 * shape[1])
    grid = np.random.default_rng(1).standard_normal(shape + (3,))
    surface = interpolate_surface(Euclidean(3), grid, u_times, v_times, evaluation=evaluation)
    u, v = parameters_with_knots(u_times), parameters_with_knots(v_times)
    expected = natural_tensor_spline(u_times, v_times, grid, u, v)
    scale = max(1.0, np.abs(expected).max())
    assert np.abs(surface(u[:, None], v[None, :]) - expected).max() < 1e-12 * scale
    # Scattered points (not a dense grid), half of them on an interface in u or in v.
    rng = np.random.default_rng(2)
    pu, pv = rng.uniform(u_times[0], u_times[-1], 40), rng.uniform(v_times[0], v_times[-1], 40)
    pu[:10], pv[10:20] = rng.choice(u_times, 10), rng.choice(v_times, 10)
    expected = np.array([natural_tensor_spline(u_times, v_times, grid, [a], [b])[0, 0] for a, b in zip(pu, pv)])
    assert np.abs(surface(pu, pv) - expected).max() < 1e-12 * scale


def test_rd_in_higher_dimension_and_its_node_vectors_are_the_scipy_derivatives_on_the_knots():
    u_times, v_times = knots_for(6, 5, seed=3)
    grid = np.random.default_rng(3).standard_normal((6, 5, 5))
    surface = interpolate_surface(Euclidean(5), grid, u_times, v_times)
    u, v = parameters_with_knots(u_times, 11), parameters_with_knots(v_times, 9)
    assert np.abs(surface(u[:, None], v[None]) - natural_tensor_spline(u_times, v_times, grid, u, v)).max() < 1e-12
    vectors = natural_node_vectors(Euclidean(5), grid, u_times, v_times)
    for k, (order, factor) in enumerate((((1, 0), 3.0), ((0, 1), 3.0), ((1, 1), 9.0))):
        expected = natural_tensor_spline(u_times, v_times, grid, u_times, v_times, order) / factor
        assert np.abs(vectors[:, :, k] - expected).max() < 1e-11 * max(1.0, np.abs(expected).max())


def test_rd_control_points_of_neighbouring_patches_are_collinear_in_the_ratio_of_the_spacings():
    u_times, v_times = knots_for(4, 5, seed=4)
    surface = interpolate_surface(Euclidean(3), np.random.default_rng(4).standard_normal((4, 5, 3)), u_times, v_times)
    cps = surface.control_points
    h_u, h_v = np.diff(u_times), np.diff(v_times)
    for i in range(1, 3):  # b_{3i} = (h_i b_{3i-1} + h_{i-1} b_{3i+1}) / (h_{i-1} + h_i), in every column
        mixed = (h_u[i] * cps[3 * i - 1] + h_u[i - 1] * cps[3 * i + 1]) / (h_u[i - 1] + h_u[i])
        assert np.abs(cps[3 * i] - mixed).max() < 1e-12
    for j in range(1, 4):
        mixed = (h_v[j] * cps[:, 3 * j - 1] + h_v[j - 1] * cps[:, 3 * j + 1]) / (h_v[j - 1] + h_v[j])
        assert np.abs(cps[:, 3 * j] - mixed).max() < 1e-12


# --- every manifold ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("evaluation", EVALUATIONS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_interpolates_every_node_at_its_knots(case, evaluation, control):
    M, make, distance = CASES[case]
    u_times, v_times = knots_for(4, 5, seed=5)
    grid = make(u_times, v_times, 5)
    surface = interpolate_surface(M, grid, u_times, v_times, evaluation=evaluation, control=control)
    values = surface(u_times[:, None], v_times[None, :])
    assert distance(values, grid).max() < 1e-12
    assert distance(surface.on_grid(u_times, v_times), grid).max() < 1e-12
    assert np.array_equal(surface.u_times, u_times) and np.array_equal(surface.v_times, v_times)


def border_points(u_times, v_times, seed=6):
    """(u, v, direction) across every interior u-border and v-border: between nodes, at nodes, on the outer edge."""
    rng = np.random.default_rng(seed)
    points = []
    for u in u_times[1:-1]:
        points += [(u, rng.uniform(v_times[0], v_times[-1]), (1, 0)), (u, rng.choice(v_times), (1, 0))]
    for v in v_times[1:-1]:
        points += [(rng.uniform(u_times[0], u_times[-1]), v, (0, 1)), (rng.choice(u_times), v, (0, 1))]
    return points


C1_CASES = {"S2": (Sphere(), sphere_sheet_on), "SO3": (SO3(), rotation_sheet_on)}


@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("evaluation", C1_EVALUATIONS)
@pytest.mark.parametrize("case", sorted(C1_CASES))
def test_c1_in_the_real_parameters_across_every_border(case, evaluation, control):
    M, make = C1_CASES[case]
    u_times, v_times = knots_for(4, 5, seed=7)
    surface = interpolate_surface(M, make(u_times, v_times, 7), u_times, v_times, evaluation=evaluation,
                                  control=control)
    low, high = np.array([u_times[0], v_times[0]]), np.array([u_times[-1], v_times[-1]])
    for u, v, direction in border_points(u_times, v_times):
        # The derivative across the border, from below and from above.
        below, above = one_sided_derivatives(surface, u, v, direction)
        scale = max(1.0, np.linalg.norm(below))
        assert np.linalg.norm(below - above) < 2e-6 * scale, (u, v, direction, below, above)
        # The derivative along the border, just before it (in the patch below) and on it (the patch above).
        along = np.array(direction[::-1], dtype=float)
        sides = []
        for point in (np.array([u, v]) - 1e-9 * np.array(direction), np.array([u, v])):
            lo, hi = np.clip(point - 1e-5 * along, low, high), np.clip(point + 1e-5 * along, low, high)
            sides.append((surface(*hi) - surface(*lo)) / np.linalg.norm(hi - lo))
        assert np.linalg.norm(sides[0] - sides[1]) < 1e-5 * scale


@pytest.mark.parametrize("evaluation", C1_EVALUATIONS)
def test_equal_shares_on_non_uniform_knots_would_leave_a_kink(evaluation):
    """The same control points with the uniform C¹ weights (the dropped point split ½ : ½), reparametrized onto the
    knots patch by patch, jump in derivative across the borders: the ratio h : h' is what makes the surface C¹ (and
    the finite differences above do see a kink)."""
    M = Sphere()
    u_times, v_times = knots_for(4, 4, seed=8)
    surface = interpolate_surface(M, sphere_sheet_on(u_times, v_times, 8), u_times, v_times, evaluation=evaluation)
    halves = BezierSurface(M, surface.control_points, evaluation=evaluation)

    class OnKnots:
        def __call__(self, u, v):
            return halves(np.interp(u, u_times, np.arange(4.0)), np.interp(v, v_times, np.arange(4.0)))

    for probe in (surface, OnKnots()):
        jumps = [np.linalg.norm(np.subtract(*one_sided_derivatives(probe, u, v, d)))
                 for u, v, d in border_points(u_times, v_times)]
        if probe is surface:
            assert max(jumps) < 1e-6
        else:
            assert max(jumps) > 1e-2


@pytest.mark.parametrize("evaluation", C1_EVALUATIONS)
def test_plain_patches_on_knots_are_continuous_and_interpolating(evaluation):
    M = Sphere()
    u_times, v_times = knots_for(3, 4, seed=9)
    grid = sphere_sheet_on(u_times, v_times, 9)
    c1 = interpolate_surface(M, grid, u_times, v_times, evaluation=evaluation)
    plain = BezierSurface(M, c1.control_points, u_times, v_times, evaluation=evaluation, c1=False)
    assert sphere_distance(plain(u_times[:, None], v_times[None]), grid).max() < 1e-12
    u = u_times[1]
    assert sphere_distance(plain(u - 1e-12, 5.0), plain(u, 5.0)) < 1e-9


# --- uniform knots given explicitly ---------------------------------------------------------------------------------
@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("evaluation", EVALUATIONS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_explicit_uniform_knots_agree_with_the_default(case, evaluation, control):
    M, make, distance = CASES[case]
    m, n = 4, 5
    grid = make(np.arange(m, dtype=float), np.arange(n, dtype=float), 10)
    default = interpolate_surface(M, grid, evaluation=evaluation, control=control)
    u, v = np.linspace(0, m - 1, 13), np.linspace(0, n - 1, 17)
    expected = default(u[:, None], v[None])
    integers = interpolate_surface(M, grid, np.arange(m), list(range(n)), evaluation=evaluation, control=control)
    assert np.array_equal(integers(u[:, None], v[None]), expected)
    # Affine knots: any scale and shift per direction for the natural spline (it does not depend on the
    # parametrization's speed); the same scale in u and v for the optimal one (the bending energy weighs ∂_uu
    # against ∂_vv, so a different scale per direction changes its minimizer).
    scale_u, scale_v = (2.0, 0.5) if control == "natural" else (2.0, 2.0)
    u_times, v_times = 2.0 * np.arange(m) - 3.0, scale_v * np.arange(n) + 7.0
    scaled = interpolate_surface(M, grid, u_times, v_times, evaluation=evaluation, control=control)
    values = scaled((scale_u * u - 3.0)[:, None], (scale_v * v + 7.0)[None])
    assert distance(values, expected).max() < 1e-12


def test_anisotropic_scaling_changes_the_optimal_surface_but_not_the_natural_one():
    """The documented limit of the statement above: it is a property of the energy, not of the construction."""
    grid = np.random.default_rng(11).standard_normal((4, 4, 3))
    u = np.linspace(0, 3, 7)
    for control, changes in (("natural", False), ("optimal", True)):
        default = interpolate_surface(Euclidean(3), grid, control=control)(u[:, None], u[None])
        stretched = interpolate_surface(Euclidean(3), grid, None, 3.0 * np.arange(4), control=control)
        difference = np.abs(stretched(u[:, None], 3.0 * u[None]) - default).max()
        assert (difference > 1e-3) if changes else (difference < 1e-12)


# --- the bending energy in the real parameters ------------------------------------------------------------------------
def patch_energy(patch, h_u, h_v):
    """∫∫ ‖s_uu‖² + 2‖s_uv‖² + ‖s_vv‖² du dv of the Euclidean bicubic patch with control points (4, 4, d) over a
    rectangle h_u × h_v, by Gauss–Legendre quadrature in the patch parameters."""
    b0, b1, b2 = _basis_values(0), _basis_values(1), _basis_values(2)
    total = 0.0
    for (a1, a2), factor in (((b2, b0), 1.0 / h_u**4), ((b1, b1), 2.0 / (h_u * h_v) ** 2), ((b0, b2), 1.0 / h_v**4)):
        second = np.einsum("gr,hs,rsd->ghd", a1, a2, patch)
        total += factor * np.einsum("g,h,ghd,ghd->", _WEIGHTS, _WEIGHTS, second, second)
    return h_u * h_v * total


def euclidean_bending_energy(control_points, u_times, v_times):
    h_u, h_v = np.diff(u_times), np.diff(v_times)
    return sum(patch_energy(control_points[3 * i : 3 * i + 4, 3 * j : 3 * j + 4], h_u[i], h_v[j])
               for i in range(len(h_u)) for j in range(len(h_v)))


def scipy_natural_energy(grid, u_times, v_times):
    """The bending energy of scipy's natural spline on the knots, by Gauss–Legendre quadrature on every rectangle."""
    nodes = [(t[:-1, None] + np.outer(np.diff(t), _NODES)).reshape(-1) for t in (u_times, v_times)]
    weights = [np.outer(np.diff(t), _WEIGHTS).reshape(-1) for t in (u_times, v_times)]
    total = 0.0
    for order, factor in (((2, 0), 1.0), ((1, 1), 2.0), ((0, 2), 1.0)):
        d = natural_tensor_spline(u_times, v_times, grid, nodes[0], nodes[1], order)
        total += factor * np.einsum("i,j,ijd,ijd->", weights[0], weights[1], d, d)
    return total


def test_natural_energy_on_r3_is_the_energy_of_the_scipy_spline_on_the_knots():
    for shape in ((2, 2), (3, 5), (6, 4)):
        u_times, v_times = knots_for(*shape, seed=shape[1])
        grid = np.random.default_rng(shape[0]).standard_normal(shape + (3,))
        surface = interpolate_surface(Euclidean(3), grid, u_times, v_times)
        expected = scipy_natural_energy(grid, u_times, v_times)
        assert abs(surface.energy - expected) < 1e-9 * expected
        assert abs(euclidean_bending_energy(surface.control_points, u_times, v_times) - expected) < 1e-9 * expected


def test_energy_on_r3_is_exact_for_any_node_vectors_on_the_knots():
    u_times, v_times = knots_for(4, 3, seed=12)
    grid = np.random.default_rng(12).standard_normal((4, 3, 3))
    vectors = np.random.default_rng(13).standard_normal((4, 3, 3, 3))
    cps = control_points_from_node_vectors(Euclidean(3), grid, vectors, "karcher", u_times, v_times)
    expected = euclidean_bending_energy(cps, u_times, v_times)
    assert abs(bending_energy(Euclidean(3), grid, vectors, u_times, v_times) - expected) < 1e-10 * expected


def test_optimal_on_r3_minimizes_the_real_parameter_bending_energy():
    u_times, v_times = knots_for(5, 5, seed=14)
    grid = np.random.default_rng(14).standard_normal((5, 5, 3))
    optimal = interpolate_surface(Euclidean(3), grid, u_times, v_times, control="optimal")
    natural = interpolate_surface(Euclidean(3), grid, u_times, v_times)
    best = euclidean_bending_energy(optimal.control_points, u_times, v_times)
    assert abs(best - optimal.energy) < 1e-9 * best
    assert best < euclidean_bending_energy(natural.control_points, u_times, v_times) - 1e-6
    rng = np.random.default_rng(15)
    for _ in range(5):
        perturbed = optimal.node_vectors + 1e-3 * rng.standard_normal(optimal.node_vectors.shape)
        cps = control_points_from_node_vectors(Euclidean(3), grid, perturbed, "karcher", u_times, v_times)
        assert euclidean_bending_energy(cps, u_times, v_times) > best
    # The default (unit) knots give another minimizer: the knots do enter the energy.
    default = interpolate_surface(Euclidean(3), grid, control="optimal")
    assert np.abs(default.node_vectors - optimal.node_vectors).max() > 1e-3


def direct_tangent_energy(M, grid, vectors, u_times, v_times):
    """¼ Σ_patches Σ_corners c of the real-parameter energy of the Euclidean patch whose control points are written
    in T_c as log_c(owner) + P_{owner→c}(α X + β Y + α β Z) (α, β the offsets in knot spacings) — the definition,
    one patch and corner chart at a time."""
    h_u, h_v = np.diff(u_times), np.diff(v_times)
    offset, owner = np.array([0.0, 1.0, -1.0, 0.0]), np.array([0, 0, 1, 1])  # of patch row (column) r from its node
    total = 0.0
    for i in range(len(h_u)):
        for j in range(len(h_v)):
            rows, cols = i + owner[:, None], j + owner[None, :]
            alpha, beta = (offset * h_u[i])[:, None, None], (offset * h_v[j])[None, :, None]
            x, y, z = np.moveaxis(vectors[rows, cols], 2, 0)  # (4, 4, T) each: the owners' node vectors
            local = alpha * x + beta * y + alpha * beta * z
            nodes = grid[rows, cols]
            for c in grid[i : i + 2, j : j + 2].reshape(-1, grid.shape[-1]):
                chart = np.broadcast_to(c, nodes.shape)
                total += 0.25 * patch_energy(M.log(chart, nodes) + M.transport(nodes, chart, local), h_u[i], h_v[j])
    return total


@pytest.mark.parametrize("case", sorted(C1_CASES))
def test_manifold_energy_on_knots_is_the_sum_over_patches_and_corner_charts(case):
    M, make = C1_CASES[case]
    u_times, v_times = knots_for(3, 4, seed=16)
    grid = make(u_times, v_times, 16)
    grid = grid if case != "SO3" else grid * np.sign(grid[..., :1])  # one hemisphere: the oracle logs plainly
    natural = natural_node_vectors(M, grid, u_times, v_times)
    delta = 0.05 * np.random.default_rng(16).standard_normal(natural.shape)
    for vectors in (natural, natural + delta):
        if case == "S2":  # keep the perturbation tangent
            vectors = vectors - np.einsum("ijd,ijkd->ijk", grid, vectors)[..., None] * grid[:, :, None]
        expected = direct_tangent_energy(M, grid, vectors, u_times, v_times)
        assert abs(bending_energy(M, grid, vectors, u_times, v_times) - expected) < 1e-10 * expected


@pytest.mark.parametrize("case", sorted(C1_CASES))
def test_optimal_on_knots_is_a_minimizer_of_the_tangent_energy_and_below_natural(case):
    M, make = C1_CASES[case]
    u_times, v_times = knots_for(4, 5, seed=17)
    grid = make(u_times, v_times, 17)
    optimal = interpolate_surface(M, grid, u_times, v_times, control="optimal")
    natural = interpolate_surface(M, grid, u_times, v_times)
    assert optimal.energy <= natural.energy
    rng = np.random.default_rng(17)
    for _ in range(4):
        delta = 1e-3 * rng.standard_normal(optimal.node_vectors.shape)
        if case == "S2":
            delta -= np.einsum("ijd,ijkd->ijk", optimal.grid, delta)[..., None] * optimal.grid[:, :, None]
        assert bending_energy(M, optimal.grid, optimal.node_vectors + delta, u_times, v_times) > optimal.energy
    # From any start, the same minimizer.
    again, _ = optimal_node_vectors(M, optimal.grid, start=np.zeros_like(optimal.node_vectors), u_times=u_times,
                                    v_times=v_times)
    assert np.abs(again - optimal.node_vectors).max() < 1e-7


# --- geodesic data and curves ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("evaluation", EVALUATIONS)
def test_grid_on_a_great_circle_is_the_natural_spline_of_the_angle_on_the_knots(evaluation):
    u_times, v_times = knots_for(5, 4, seed=18)
    theta = 0.1 * u_times[:, None] + 0.08 * v_times[None] + 0.03 * np.random.default_rng(18).standard_normal((5, 4))
    surface = interpolate_surface(Sphere(), great_circle_points(theta), u_times, v_times, evaluation=evaluation)
    u, v = parameters_with_knots(u_times, 21), parameters_with_knots(v_times, 17)
    values = surface(u[:, None], v[None, :])
    assert np.abs(values[..., 2]).max() < 1e-14
    angle = np.arctan2(values[..., 1], values[..., 0])
    assert np.abs(angle - natural_tensor_spline(u_times, v_times, theta[..., None], u, v)[..., 0]).max() < 1e-11


@pytest.mark.parametrize("evaluation", EVALUATIONS)
def test_rotations_about_one_axis_are_the_natural_spline_of_the_angle_on_the_knots(evaluation):
    u_times, v_times = knots_for(4, 5, seed=19)
    angle = 0.15 * u_times[:, None] - 0.1 * v_times[None] + 0.03 * np.random.default_rng(19).standard_normal((4, 5))
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    base = Rotation.from_rotvec([0.3, -0.2, 0.5])
    grid = wxyz(base * Rotation.from_rotvec((angle[..., None] * axis).reshape(-1, 3))).reshape(4, 5, 4)
    grid[1, 2] *= -1.0  # q ~ −q
    surface = interpolate_surface(SO3(), grid, u_times, v_times, evaluation=evaluation)
    u, v = parameters_with_knots(u_times, 13), parameters_with_knots(v_times, 11)
    values = surface(u[:, None], v[None, :])
    relative = base.inv() * Rotation.from_quat(np.roll(values.reshape(-1, 4), -1, axis=-1))
    rotvec = relative.as_rotvec().reshape(values.shape[:-1] + (3,))
    expected = natural_tensor_spline(u_times, v_times, angle[..., None], u, v)
    assert np.abs(rotvec - expected * axis).max() < 1e-11


def test_tensor_form_with_constant_rows_is_the_curve_on_the_same_times():
    u_times, _ = knots_for(6, 2, seed=20)
    column = sphere_sheet_on(u_times, np.zeros(1), 20)[:, 0]
    curve = interpolate(Sphere(), column, times=u_times)
    v_times = np.array([-1.0, 0.5, 4.0])
    surface = interpolate_surface(Sphere(), np.repeat(column[:, None], 3, axis=1), u_times, v_times,
                                  evaluation="tensor")
    t = parameters_with_knots(u_times, 31)
    assert np.abs(surface(t[:, None], np.array([[-1.0, 0.2, 4.0]])) - curve(t)[:, None]).max() < 1e-12


# --- structure --------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("evaluation", EVALUATIONS)
def test_dense_grid_path_equals_pointwise_evaluation_on_knots(evaluation):
    u_times, v_times = knots_for(4, 5, seed=21)
    surface = interpolate_surface(Sphere(), sphere_sheet_on(u_times, v_times, 21), u_times, v_times,
                                  evaluation=evaluation)
    u, v = parameters_with_knots(u_times, 15), parameters_with_knots(v_times, 12)
    dense = surface(u[:, None], v[None, :])
    assert np.array_equal(dense, surface.on_grid(u, v))
    uu, vv = np.broadcast_arrays(u[:, None], v[None, :])
    assert np.abs(dense - surface(uu.copy(), vv.copy())).max() < 1e-15


def test_natural_karcher_surface_on_knots_is_symmetric_under_transposing():
    u_times, v_times = knots_for(4, 5, seed=22)
    grid = sphere_sheet_on(u_times, v_times, 22)
    surface = interpolate_surface(Sphere(), grid, u_times, v_times)
    transposed = interpolate_surface(Sphere(), np.swapaxes(grid, 0, 1), v_times, u_times)
    u, v = parameters_with_knots(u_times, 9), parameters_with_knots(v_times, 11)
    assert np.abs(surface(u[:, None], v[None]) - np.swapaxes(transposed(v[:, None], u[None]), 0, 1)).max() < 1e-12


def test_repr_names_the_knots_when_they_are_not_the_default():
    grid = sphere_sheet_on(np.arange(3.0), np.arange(3.0))
    assert " on " not in repr(interpolate_surface(Sphere(), grid))
    assert "on [0, 4]×[-1, 1]" in repr(interpolate_surface(Sphere(), grid, [0.0, 1.0, 4.0], [-1.0, 0.0, 1.0]))


def test_the_knots_example_in_the_core_docs_does_what_it_says():
    text = (Path(__file__).resolve().parents[2] / "docs" / "core.md").read_text(encoding="utf-8")
    section = re.search(r"^## Surfaces\n(.*?)(?=^## )", text, flags=re.S | re.M).group(1)
    (block,) = re.findall(r"^```python\n(.*?)^```", section, flags=re.S | re.M)
    namespace = {}
    exec(compile(block, "docs/core.md (Surfaces)", "exec"), namespace)
    grid, on_knots = namespace["grid"], namespace["on_knots"]
    u_times, v_times = [0.0, 0.5, 1.5, 2.0, 4.0], [0, 1, 2, 4, 5, 7, 10]
    assert np.array_equal(on_knots.u_times, u_times) and np.array_equal(on_knots.v_times, v_times)
    assert sphere_distance(on_knots(1.5, 4.0), grid[2, 3]) < 1e-12
    assert sphere_distance(on_knots(np.array(u_times)[:, None], np.array(v_times)[None]), grid).max() < 1e-12
    assert on_knots(np.linspace(0, 4, 41)[:, None], np.linspace(0, 10, 61)[None, :]).shape == (41, 61, 3)


# --- bad knots --------------------------------------------------------------------------------------------------------
def test_bad_knots_are_refused_with_what_is_wrong():
    grid = sphere_sheet_on(np.arange(3.0), np.arange(4.0))
    good_u, good_v = [0.0, 1.0, 3.0], [0.0, 0.5, 1.0, 2.0]
    with pytest.raises(ValueError, match=r"u_times: expected shape \(3,\) to match the grid's 3 rows, got \(4,\)"):
        interpolate_surface(Sphere(), grid, good_v, good_v)
    with pytest.raises(ValueError, match=r"v_times: expected shape \(4,\) to match the grid's 4 columns, got \(2, 2\)"):
        interpolate_surface(Sphere(), grid, good_u, np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"u_times: non-finite value at index 1"):
        interpolate_surface(Sphere(), grid, [0.0, np.nan, 1.0], good_v)
    with pytest.raises(ValueError, match=r"v_times: non-finite value at index 3"):
        interpolate_surface(Sphere(), grid, good_u, [0.0, 1.0, 2.0, np.inf])
    with pytest.raises(ValueError, match=r"u_times: must be strictly increasing, but u_times\[2\] = 1\.0 <= "
                                         r"u_times\[1\] = 1\.0"):
        interpolate_surface(Sphere(), grid, [0.0, 1.0, 1.0], good_v)
    with pytest.raises(ValueError, match=r"v_times: must be strictly increasing, but v_times\[1\] = -1\.0"):
        interpolate_surface(Sphere(), grid, good_u, [0.0, -1.0, 1.0, 2.0])
    with pytest.raises(ValueError, match=r"u_times: expected shape \(3,\) to match the 3 node rows"):
        BezierSurface(Sphere(), interpolate_surface(Sphere(), grid).control_points, [0.0, 1.0])


def test_parameters_outside_the_knots_are_refused_naming_the_range():
    grid = sphere_sheet_on(np.arange(3.0), np.arange(4.0))
    surface = interpolate_surface(Sphere(), grid, [-1.0, 0.5, 2.0], [1.0, 2.0, 3.5, 5.0])
    with pytest.raises(ValueError, match=r"u must lie in \[-1, 2\], got \[2\.5, 2\.5\]"):
        surface(2.5, 2.0)
    with pytest.raises(ValueError, match=r"v must lie in \[1, 5\], got \[0\.5, 0\.5\]"):
        surface(0.0, 0.5)
    with pytest.raises(ValueError, match=r"v must lie in \[1, 5\]"):
        surface.on_grid(np.array([0.0]), np.array([1.0, 5.5]))
    assert surface(-1.0, 5.0).shape == (3,)  # the ends themselves are inside
