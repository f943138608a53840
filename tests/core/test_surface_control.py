"""Control points of C¹ Bézier surfaces (core/surface_control.py): the tensorized natural spline, the bending energy,
and the energy-minimizing ("optimal") construction of Absil et al.

Oracles: scipy CubicSpline derivatives; Gauss–Legendre quadrature of the Euclidean composite surface written out
from its control points with numpy polynomials; a direct per-patch, per-corner sum for the manifold energy.
"""

from math import comb

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from blender_manifold_bezier.core import SO3, Euclidean, Sphere
from blender_manifold_bezier.core.surface import control_points_from_node_vectors, interpolate_surface
from blender_manifold_bezier.core.surface_control import (
    _TangentEnergy,
    _from_layout,
    _to_layout,
    bending_energy,
    natural_node_vectors,
    optimal_node_vectors,
)
from core_helpers import sphere_sheet


def rotation_sheet(m, n, seed=0):
    rng = np.random.default_rng(seed)
    i, j = np.meshgrid(np.arange(m), np.arange(n), indexing="ij")
    rotvec = np.stack((0.35 * i, 0.3 * j, 0.08 * i * j), axis=-1) + 0.1 * rng.standard_normal((m, n, 3))
    q = np.roll(Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_quat(), 1, axis=-1).reshape(m, n, 4)
    return q * np.where(rng.random((m, n, 1)) < 0.5, -1.0, 1.0)


def euclidean_grid(m, n, seed=0, d=3):
    return np.random.default_rng(seed).standard_normal((m, n, d))


MANIFOLDS = {
    "R3": (Euclidean(3), lambda seed: euclidean_grid(4, 5, seed)),
    "S2": (Sphere(), lambda seed: sphere_sheet(4, 5, seed)),
    "SO3": (SO3(), lambda seed: rotation_sheet(4, 5, seed)),
}


# --- independent Euclidean bending energy ---------------------------------------------------------------------------
_X = np.polynomial.Polynomial([0.0, 1.0])
_BASIS = [comb(3, k) * _X**k * (1 - _X) ** (3 - k) for k in range(4)]
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(5)
_NODES, _WEIGHTS = (_NODES + 1) / 2, _WEIGHTS / 2


def _basis_values(order):
    return np.array([[b.deriv(order)(x) for b in _BASIS] for x in _NODES])  # (gauss, 4)


def euclidean_bending_energy(control_points):
    """∫∫ ‖s_uu‖² + 2‖s_uv‖² + ‖s_vv‖² of the composite bicubic surface of a (3m−2, 3n−2, d) control grid on R^d."""
    rows, cols = control_points.shape[:2]
    b0, b1, b2 = _basis_values(0), _basis_values(1), _basis_values(2)
    total = 0.0
    for i in range(0, rows - 1, 3):
        for j in range(0, cols - 1, 3):
            patch = control_points[i : i + 4, j : j + 4]
            for (a1, a2), factor in (((b2, b0), 1.0), ((b1, b1), 2.0), ((b0, b2), 1.0)):
                second = np.einsum("gr,hs,rsd->ghd", a1, a2, patch)
                total += factor * np.einsum("g,h,ghd,ghd->", _WEIGHTS, _WEIGHTS, second, second)
    return total


def scipy_bicubic_energy(grid):
    m, n = grid.shape[:2]
    u = (np.arange(m - 1)[:, None] + _NODES).ravel()
    v = (np.arange(n - 1)[:, None] + _NODES).ravel()
    wu, wv = np.tile(_WEIGHTS, m - 1), np.tile(_WEIGHTS, n - 1)
    along_u = CubicSpline(np.arange(m), grid, axis=0, bc_type="natural")

    def derivative(nu, nv):
        return CubicSpline(np.arange(n), along_u(u, nu), axis=1, bc_type="natural")(v, nv)

    return sum(
        factor * np.einsum("i,j,ijd,ijd->", wu, wv, derivative(a, b), derivative(a, b))
        for a, b, factor in ((2, 0, 1.0), (1, 1, 2.0), (0, 2, 1.0))
    )


# --- the natural construction -----------------------------------------------------------------------------------------
def test_natural_node_vectors_on_r3_are_the_scipy_spline_derivatives():
    grid = euclidean_grid(5, 6, seed=1)
    m, n = grid.shape[:2]
    vectors = natural_node_vectors(Euclidean(3), grid)
    i, j = np.arange(m), np.arange(n)
    along_u = CubicSpline(i, grid, axis=0, bc_type="natural")
    du = along_u(i, 1)
    dv = CubicSpline(j, grid, axis=1, bc_type="natural")(j, 1)
    duv = CubicSpline(j, du, axis=1, bc_type="natural")(j, 1)
    assert np.abs(vectors[:, :, 0] - du / 3).max() < 1e-12
    assert np.abs(vectors[:, :, 1] - dv / 3).max() < 1e-12
    assert np.abs(vectors[:, :, 2] - duv / 9).max() < 1e-12


def test_natural_energy_on_r3_is_the_bending_energy_of_the_natural_bicubic_spline():
    for shape in ((2, 2), (3, 5), (6, 4)):
        grid = euclidean_grid(*shape, seed=shape[0])
        surface = interpolate_surface(Euclidean(3), grid)
        expected = scipy_bicubic_energy(grid)
        assert abs(surface.energy - expected) < 1e-9 * expected
        assert abs(euclidean_bending_energy(surface.control_points) - expected) < 1e-9 * expected


def test_node_vectors_are_tangent_on_the_sphere():
    grid = sphere_sheet(4, 5, seed=2)
    for vectors in (natural_node_vectors(Sphere(), grid), optimal_node_vectors(Sphere(), grid)[0]):
        assert np.abs(np.einsum("ijd,ijkd->ijk", grid, vectors)).max() < 1e-13


# --- the energy -------------------------------------------------------------------------------------------------------
def test_energy_on_r3_is_exact_for_any_node_vectors():
    grid = euclidean_grid(4, 3, seed=3)
    vectors = np.random.default_rng(3).standard_normal((4, 3, 3, 3))
    cps = control_points_from_node_vectors(Euclidean(3), grid, vectors)
    expected = euclidean_bending_energy(cps)
    assert abs(bending_energy(Euclidean(3), grid, vectors) - expected) < 1e-10 * expected


def direct_tangent_energy(M, grid, vectors):
    """¼ Σ_patches Σ_corners c ∫∫ ‖∂²‖² of the Euclidean patch whose control points are written in T_c as
    log_c(owner) + P_{owner→c}(a X + b Y + a b Z) — the definition, one patch and corner at a time."""
    b0, b1, b2 = _basis_values(0), _basis_values(1), _basis_values(2)
    offset = [0, 1, -1, 0]
    m, n = grid.shape[:2]
    total = 0.0
    for i in range(m - 1):
        for j in range(n - 1):
            for ci in (0, 1):
                for cj in (0, 1):
                    c = grid[i + ci, j + cj]
                    patch = np.empty((4, 4, vectors.shape[-1]))
                    for r in range(4):
                        for s in range(4):
                            q = (i + (r >= 2), j + (s >= 2))
                            a, b = offset[r], offset[s]
                            x, y, z = vectors[q]
                            local = a * x + b * y + a * b * z
                            patch[r, s] = M.log(c, grid[q]) + M.transport(grid[q], c, local)
                    for (a1, a2), factor in (((b2, b0), 1.0), ((b1, b1), 2.0), ((b0, b2), 1.0)):
                        second = np.einsum("gr,hs,rsd->ghd", a1, a2, patch)
                        total += 0.25 * factor * np.einsum("g,h,ghd,ghd->", _WEIGHTS, _WEIGHTS, second, second)
    return total


@pytest.mark.parametrize("case", ["S2", "SO3"])
def test_manifold_energy_is_the_sum_over_patches_and_corner_charts(case):
    M, make = MANIFOLDS[case]
    grid = make(4)[:3, :4]
    grid = grid if case != "SO3" else grid * np.sign(grid[..., :1])  # any signs: logs and transports fold them
    rng = np.random.default_rng(4)
    natural = natural_node_vectors(M, grid)
    random = natural + 0.05 * rng.standard_normal(natural.shape)
    if case == "S2":
        random -= np.einsum("ijd,ijkd->ijk", grid, random)[..., None] * grid[:, :, None]
    for vectors in (natural, random):
        expected = direct_tangent_energy(M, grid, vectors)
        assert abs(bending_energy(M, grid, vectors) - expected) < 1e-10 * expected


def test_hessian_is_symmetric_positive_definite_on_the_sphere():
    grid = sphere_sheet(3, 3, seed=5)
    problem = _TangentEnergy(Sphere(), grid)
    size = 3 * 3 * 3 * 3
    columns = []
    for k in range(size):
        e = np.zeros(size)
        e[k] = 1.0
        columns.append(problem.hessian(_to_layout(e.reshape(3, 3, 3, 3))).transpose(2, 3, 0, 1).ravel())
    h = np.array(columns).T
    assert np.abs(h - h.T).max() < 1e-12 * np.abs(h).max()
    assert np.linalg.eigvalsh(h).min() > 0.0


# --- the optimal construction ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("case", sorted(MANIFOLDS))
def test_optimal_energy_is_never_above_the_tensorized_natural_one(case, seed):
    M, make = MANIFOLDS[case]
    grid = make(seed)
    natural = interpolate_surface(M, grid)
    optimal = interpolate_surface(M, grid, control="optimal")
    assert optimal.energy <= natural.energy * (1 + 1e-12)
    assert optimal.solver_info["residual"] < 1e-10
    assert abs(optimal.energy - bending_energy(M, optimal.grid, optimal.node_vectors)) < 1e-10 * optimal.energy


def test_optimal_on_r3_minimizes_the_true_bending_energy():
    grid = euclidean_grid(4, 5, seed=6)
    optimal = interpolate_surface(Euclidean(3), grid, control="optimal")
    natural = interpolate_surface(Euclidean(3), grid)
    best = euclidean_bending_energy(optimal.control_points)
    assert abs(best - optimal.energy) < 1e-10 * best
    assert best < euclidean_bending_energy(natural.control_points) - 1e-6  # strictly better than natural here
    rng = np.random.default_rng(6)
    for _ in range(5):
        perturbed = optimal.node_vectors + 1e-3 * rng.standard_normal(optimal.node_vectors.shape)
        cps = control_points_from_node_vectors(Euclidean(3), grid, perturbed)
        assert euclidean_bending_energy(cps) > best


@pytest.mark.parametrize("case", ["S2", "SO3"])
def test_optimal_is_a_minimizer_of_the_tangent_energy_on_manifolds(case):
    M, make = MANIFOLDS[case]
    grid = make(7)
    optimal = interpolate_surface(M, grid, control="optimal")
    rng = np.random.default_rng(7)
    for _ in range(5):
        delta = 1e-3 * rng.standard_normal(optimal.node_vectors.shape)
        if case == "S2":
            delta -= np.einsum("ijd,ijkd->ijk", optimal.grid, delta)[..., None] * optimal.grid[:, :, None]
        assert bending_energy(M, optimal.grid, optimal.node_vectors + delta) > optimal.energy


def test_optimal_from_any_start_converges_to_the_same_vectors():
    grid = sphere_sheet(4, 4, seed=8)
    a, info = optimal_node_vectors(Sphere(), grid)
    b, _ = optimal_node_vectors(Sphere(), grid, start=np.zeros_like(a))
    assert info["iterations"] > 0
    assert np.abs(a - b).max() < 1e-9


def test_layout_round_trip():
    u = np.random.default_rng(0).standard_normal((3, 4, 3, 2))
    assert np.array_equal(_from_layout(_to_layout(u)), u)
