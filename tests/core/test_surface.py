"""C¹ Bézier surfaces on manifolds (core/surface.py): interpolation, C¹ across patch borders, the R³ oracle (tensor
product of scipy natural cubic splines), reproduction of the curve case on geodesics, single patches, bad input.

Oracles are independent of the core: scipy's CubicSpline and Rotation, closed-form sphere distances.
"""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from blender_manifold_bezier.core import SO3, Euclidean, ManifoldError, Sphere, bezier, interpolate
from blender_manifold_bezier.core import threads as threads_module
from blender_manifold_bezier.core.surface import BezierSurface, bezier_patch, interpolate_surface
from core_helpers import sphere_sheet

EVALUATIONS = ("karcher", "tensor", "casteljau")
C1_EVALUATIONS = ("karcher", "tensor")
CONTROLS = ("natural", "optimal")


# --- data and independent geometry ----------------------------------------------------------------------------------
def wxyz(rotation):
    return np.roll(rotation.as_quat(), 1, axis=-1)


def rotation_sheet(m, n, seed=0, flip_signs=True):
    """An m × n grid of unit quaternions (w, x, y, z): a smooth two-parameter family plus jitter, random signs."""
    rng = np.random.default_rng(seed)
    i, j = np.meshgrid(np.arange(m), np.arange(n), indexing="ij")
    rotvec = np.stack((0.35 * i, 0.3 * j, 0.08 * i * j), axis=-1) + 0.1 * rng.standard_normal((m, n, 3))
    q = wxyz(Rotation.from_rotvec(rotvec.reshape(-1, 3))).reshape(m, n, 4)
    if flip_signs:
        q = q * np.where(rng.random((m, n, 1)) < 0.5, -1.0, 1.0)
    return q


def euclidean_grid(m, n, seed=0, d=3):
    return np.random.default_rng(seed).standard_normal((m, n, d))


def sphere_distance(p, q):
    return 2.0 * np.arctan2(np.linalg.norm(p - q, axis=-1), np.linalg.norm(p + q, axis=-1))


def rotation_distance(p, q):
    """Rotation angle between quaternion arrays (sign-blind), via scipy."""
    a = Rotation.from_quat(np.roll(p.reshape(-1, 4), -1, axis=-1))
    b = Rotation.from_quat(np.roll(q.reshape(-1, 4), -1, axis=-1))
    return (a.inv() * b).magnitude().reshape(p.shape[:-1])


CASES = {
    "R3": (Euclidean(3), lambda: euclidean_grid(4, 5), lambda p, q: np.linalg.norm(p - q, axis=-1)),
    "S2": (Sphere(), lambda: sphere_sheet(4, 5), sphere_distance),
    "SO3": (SO3(), lambda: rotation_sheet(4, 5), rotation_distance),
}


def natural_bicubic(grid, u, v):
    """The tensor-product natural bicubic spline of a grid (m, n, d) on the dense grid u × v, from scipy."""
    m, n = grid.shape[:2]
    along_u = CubicSpline(np.arange(m), grid, axis=0, bc_type="natural")(u)
    return CubicSpline(np.arange(n), along_u, axis=1, bc_type="natural")(v)


def one_sided_derivatives(surface, u, v, direction, h=1e-4):
    """Second-order one-sided difference quotients from below and from above at (u, v) along `direction`."""
    du, dv = direction

    def at(k):
        return surface(u + k * h * du, v + k * h * dv)

    below = (3.0 * at(0) - 4.0 * at(-1) + at(-2)) / (2.0 * h)
    above = (-3.0 * at(0) + 4.0 * at(1) - at(2)) / (2.0 * h)
    return below, above


# --- interpolation ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("evaluation", EVALUATIONS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_interpolates_every_node(case, evaluation, control):
    M, make, distance = CASES[case]
    grid = make()
    surface = interpolate_surface(M, grid, evaluation=evaluation, control=control)
    i, j = np.meshgrid(np.arange(grid.shape[0]), np.arange(grid.shape[1]), indexing="ij")
    values = surface(i, j)
    assert values.shape == grid.shape
    assert distance(values, grid).max() < 1e-12
    assert surface.control_points.shape == (3 * grid.shape[0] - 2, 3 * grid.shape[1] - 2, grid.shape[2])
    assert distance(surface.control_points[::3, ::3], grid).max() < 1e-12


def test_minimal_two_by_two_grid_on_every_manifold():
    for M, grid in ((Euclidean(2), euclidean_grid(2, 2, d=2)), (Sphere(), sphere_sheet(2, 2)),
                    (SO3(), rotation_sheet(2, 2))):
        for evaluation in EVALUATIONS:
            surface = interpolate_surface(M, grid, evaluation=evaluation)
            corner = surface(1.0, 1.0)
            assert corner.shape == (M.point_dim,)
            assert np.isfinite(surface(np.linspace(0, 1, 7)[:, None], np.linspace(0, 1, 5)[None])).all()


# --- C¹ across patch borders ----------------------------------------------------------------------------------------
C1_MANIFOLDS = {
    "S2": (Sphere(), lambda: sphere_sheet(4, 5, seed=3)),
    "SO3": (SO3(), lambda: rotation_sheet(4, 5, seed=3)),
}

# (u, v, direction): across the interior u-borders u = 1, 2 and v-borders v = 1..3, between nodes and at nodes.
BORDER_POINTS = [
    (1.0, 0.37, (1, 0)), (2.0, 2.61, (1, 0)), (2.0, 3.0, (1, 0)), (1.0, 4.0, (1, 0)), (2.0, 0.0, (1, 0)),
    (0.43, 1.0, (0, 1)), (2.71, 3.0, (0, 1)), (1.0, 2.0, (0, 1)), (3.0, 1.0, (0, 1)), (0.0, 3.0, (0, 1)),
]


@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("evaluation", C1_EVALUATIONS)
@pytest.mark.parametrize("case", sorted(C1_MANIFOLDS))
def test_c1_across_every_kind_of_border(case, evaluation, control):
    M, make = C1_MANIFOLDS[case]
    surface = interpolate_surface(M, make(), evaluation=evaluation, control=control)
    for u, v, direction in BORDER_POINTS:
        below, above = one_sided_derivatives(surface, u, v, direction)
        scale = max(1.0, np.linalg.norm(below))
        assert np.linalg.norm(below - above) < 2e-6 * scale, (u, v, direction, below, above)
        # The derivative along the border, in the patch below (just before the border) and in the one above.
        along = np.array(direction[::-1], dtype=float)
        h = 1e-5
        before = np.array([u, v]) - 1e-10 * np.array(direction)
        sides = []
        for point in (before, np.array([u, v])):
            lo, hi = point - h * along, point + h * along
            lo, hi = np.clip(lo, 0.0, [3.0, 4.0]), np.clip(hi, 0.0, [3.0, 4.0])
            sides.append((surface(*hi) - surface(*lo)) / np.linalg.norm(hi - lo))
        assert np.linalg.norm(sides[0] - sides[1]) < 1e-5 * scale


def test_interior_of_patches_is_smooth_too():
    surface = interpolate_surface(Sphere(), sphere_sheet(3, 3, seed=5))
    for u, v in ((0.3, 0.6), (1.5, 1.5), (0.5, 1.2)):
        for direction in ((1, 0), (0, 1)):
            below, above = one_sided_derivatives(surface, u, v, direction)
            assert np.linalg.norm(below - above) < 1e-6


@pytest.mark.parametrize("kind", ["karcher-plain", "tensor-plain", "casteljau"])
def test_plain_patches_are_only_c0_on_a_curved_manifold(kind):
    """Documented property: without the {−1, 1, 2, 4} modification the derivative jumps across a border (so the C¹
    test above does detect a missing modification); the surface is still continuous and interpolating."""
    M = Sphere()
    grid = sphere_sheet(4, 4, seed=3, step=0.45)
    evaluation = kind.split("-")[0]
    c1_surface = interpolate_surface(M, grid, evaluation=evaluation)
    surface = BezierSurface(M, c1_surface.control_points, evaluation=evaluation, c1=False)
    assert not surface.c1
    # (The plain tensorized form is C¹ across the u-borders, whose columns meet the 1-D midpoint condition, but not
    # across the v-borders: the intermediate curves do not.)
    jumps = [np.linalg.norm(np.subtract(*one_sided_derivatives(surface, u, v, d)))
             for u, v, d in ((1.0, 1.4, (1, 0)), (1.6, 2.0, (0, 1)))]
    assert max(jumps) > 1e-4
    assert sphere_distance(surface(1.0 - 1e-12, 1.4), surface(1.0, 1.4)) < 1e-9
    assert sphere_distance(surface(1.0, 1.0), grid[1, 1]) < 1e-12


# --- R³: the tensor-product natural bicubic spline -------------------------------------------------------------------
@pytest.mark.parametrize("evaluation", EVALUATIONS)
@pytest.mark.parametrize("shape", [(2, 2), (2, 5), (3, 3), (5, 7), (8, 4)])
def test_r3_equals_tensor_product_of_scipy_natural_splines(shape, evaluation):
    grid = euclidean_grid(*shape, seed=sum(shape))
    surface = interpolate_surface(Euclidean(3), grid, evaluation=evaluation)
    u = np.linspace(0, shape[0] - 1, 23)
    v = np.linspace(0, shape[1] - 1, 19)
    expected = natural_bicubic(grid, u, v)
    assert np.abs(surface(u[:, None], v[None, :]) - expected).max() < 1e-9
    # Scattered samples (the general broadcasting path) agree too.
    rng = np.random.default_rng(1)
    su, sv = rng.uniform(0, shape[0] - 1, 40), rng.uniform(0, shape[1] - 1, 40)
    scattered = np.array([natural_bicubic(grid, [a], [b])[0, 0] for a, b in zip(su, sv)])
    assert np.abs(surface(su, sv) - scattered).max() < 1e-9


def test_r3_plain_patches_equal_the_modified_ones():
    grid = euclidean_grid(4, 5, seed=2)
    surface = interpolate_surface(Euclidean(3), grid)
    u, v = np.linspace(0, 3, 17), np.linspace(0, 4, 13)
    for evaluation in C1_EVALUATIONS:
        plain = BezierSurface(Euclidean(3), surface.control_points, evaluation=evaluation, c1=False)
        assert np.abs(plain(u[:, None], v[None]) - surface(u[:, None], v[None])).max() < 1e-12


# --- the curve case on geodesics -------------------------------------------------------------------------------------
def great_circle_points(theta):
    return np.stack((np.cos(theta), np.sin(theta), np.zeros_like(theta)), axis=-1)


@pytest.mark.parametrize("evaluation", EVALUATIONS)
def test_constant_rows_on_a_great_circle_reproduce_the_curve(evaluation):
    theta = np.cumsum(np.random.default_rng(4).uniform(0.1, 0.4, 6))
    column = great_circle_points(theta)
    grid = np.repeat(column[:, None], 4, axis=1)
    surface = interpolate_surface(Sphere(), grid, evaluation=evaluation)
    curve = interpolate(Sphere(), column)
    u = np.linspace(0, 5, 41)
    values = surface(u[:, None], np.linspace(0, 3, 7)[None, :])
    assert np.abs(values - curve(u)[:, None]).max() < 1e-12


@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("evaluation", EVALUATIONS)
def test_grid_on_a_great_circle_is_the_bicubic_spline_of_the_angle(evaluation, control):
    rng = np.random.default_rng(6)
    i, j = np.meshgrid(np.arange(5), np.arange(4), indexing="ij")
    theta = 0.2 * i + 0.15 * j + 0.05 * rng.standard_normal((5, 4))
    surface = interpolate_surface(Sphere(), great_circle_points(theta), evaluation=evaluation, control=control)
    u, v = np.linspace(0, 4, 21), np.linspace(0, 3, 17)
    values = surface(u[:, None], v[None, :])
    assert np.abs(values[..., 2]).max() < 1e-14  # on the great circle
    angle = np.arctan2(values[..., 1], values[..., 0])
    # The same construction on R¹ (the angle): the natural bicubic spline, or the R¹ optimal surface.
    flat = interpolate_surface(Euclidean(1), theta[..., None], evaluation=evaluation, control=control)
    assert np.abs(angle - flat(u[:, None], v[None, :])[..., 0]).max() < 1e-11
    if control == "natural":
        assert np.abs(angle - natural_bicubic(theta, u, v)).max() < 1e-11


@pytest.mark.parametrize("evaluation", EVALUATIONS)
def test_rotations_about_one_axis_are_the_bicubic_spline_of_the_angle(evaluation):
    rng = np.random.default_rng(7)
    i, j = np.meshgrid(np.arange(4), np.arange(5), indexing="ij")
    angle = 0.3 * i - 0.2 * j + 0.05 * rng.standard_normal((4, 5))
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    base = Rotation.from_rotvec([0.3, -0.2, 0.5])
    grid = wxyz(base * Rotation.from_rotvec((angle[..., None] * axis).reshape(-1, 3))).reshape(4, 5, 4)
    grid[1, 2] *= -1.0  # q ~ −q
    surface = interpolate_surface(SO3(), grid, evaluation=evaluation)
    u, v = np.linspace(0, 3, 13), np.linspace(0, 4, 11)
    values = surface(u[:, None], v[None, :])
    expected = natural_bicubic(angle, u, v)
    relative = base.inv() * Rotation.from_quat(np.roll(values.reshape(-1, 4), -1, axis=-1))
    rotvec = relative.as_rotvec().reshape(values.shape[:-1] + (3,))
    assert np.abs(rotvec - expected[..., None] * axis).max() < 1e-11


def test_tensor_form_reproduces_the_curve_on_any_constant_rows_or_columns():
    """With rows (or columns) constant, the tensorized form is the curve core's De Casteljau spline, on any data."""
    column = sphere_sheet(6, 1, seed=8, step=0.35, noise=0.15)[:, 0]
    curve = interpolate(Sphere(), column, evaluation="casteljau")
    t = np.linspace(0, 5, 31)
    rows_constant = interpolate_surface(Sphere(), np.repeat(column[:, None], 3, axis=1), evaluation="tensor")
    assert np.abs(rows_constant(t[:, None], np.array([[0.0, 0.7, 2.0]])) - curve(t)[:, None]).max() < 1e-12
    cols_constant = interpolate_surface(Sphere(), np.repeat(column[None], 3, axis=0), evaluation="tensor")
    assert np.abs(cols_constant(np.array([[0.0], [1.3], [2.0]]), t[None]) - curve(t)[None]).max() < 1e-12


# --- structure --------------------------------------------------------------------------------------------------------
def test_natural_karcher_surface_is_symmetric_under_transposing_the_grid():
    grid = sphere_sheet(4, 5, seed=9)
    surface = interpolate_surface(Sphere(), grid)
    transposed = interpolate_surface(Sphere(), np.swapaxes(grid, 0, 1))
    u, v = np.linspace(0, 3, 9), np.linspace(0, 4, 11)
    assert np.abs(surface(u[:, None], v[None]) - np.swapaxes(transposed(v[:, None], u[None]), 0, 1)).max() < 1e-12


def test_so3_signs_of_the_data_do_not_matter():
    grid = rotation_sheet(4, 4, seed=10, flip_signs=False)
    flipped = grid * np.where(np.random.default_rng(0).random((4, 4, 1)) < 0.5, -1.0, 1.0)
    u, v = np.linspace(0, 3, 10), np.linspace(0, 3, 7)
    for evaluation in EVALUATIONS:
        a = interpolate_surface(SO3(), grid, evaluation=evaluation)(u[:, None], v[None])
        b = interpolate_surface(SO3(), flipped, evaluation=evaluation)(u[:, None], v[None])
        assert rotation_distance(a, b).max() < 1e-12


def test_so3_output_is_sign_continuous():
    surface = interpolate_surface(SO3(), rotation_sheet(4, 5, seed=11))
    u, v = np.linspace(0, 3, 61), np.linspace(0, 4, 81)
    values = surface(u[:, None], v[None])
    assert (np.einsum("ijk,ijk->ij", values[1:], values[:-1]) > 0.99).all()
    assert (np.einsum("ijk,ijk->ij", values[:, 1:], values[:, :-1]) > 0.99).all()


@pytest.mark.parametrize("evaluation", EVALUATIONS)
def test_dense_grid_path_equals_pointwise_evaluation(evaluation):
    surface = interpolate_surface(Sphere(), sphere_sheet(4, 5, seed=12), evaluation=evaluation)
    u, v = np.linspace(0, 3, 15), np.linspace(0, 4, 12)
    dense = surface(u[:, None], v[None, :])
    assert np.array_equal(dense, surface.on_grid(u, v))
    uu, vv = np.broadcast_arrays(u[:, None], v[None, :])
    assert np.abs(dense - surface(uu.copy(), vv.copy())).max() < 1e-15
    assert np.abs(surface(u[3], v[5]) - dense[3, 5]).max() < 1e-15


def test_broadcasting_shapes():
    surface = interpolate_surface(Sphere(), sphere_sheet(3, 4))
    assert surface(1.5, 2.0).shape == (3,)
    assert surface(np.zeros(5), 1.0).shape == (5, 3)
    assert surface(np.zeros((2, 3)), np.ones(3)).shape == (2, 3, 3)
    assert surface(np.zeros((0,)), np.zeros((0,))).shape == (0, 3)


def test_threads_give_identical_results(monkeypatch):
    surface = interpolate_surface(Sphere(), sphere_sheet(5, 5, seed=13))
    u = np.linspace(0, 4, 140)
    monkeypatch.setattr(threads_module, "THREADS", 1)
    serial = surface(u[:, None], u[None, :])
    monkeypatch.setattr(threads_module, "THREADS", 3)
    assert np.array_equal(surface(u[:, None], u[None, :]), serial)


@pytest.mark.parametrize("M", [Sphere(), SO3()], ids=repr)
def test_fused_weighted_log_sum_equals_the_generic_sum_of_logs(M):
    """Sphere and SO3 fuse Σ w_k log_x b_k (the Karcher means' inner loop); the generic Manifold version sums logs."""
    from blender_manifold_bezier.core.manifold import Manifold

    rng = np.random.default_rng(14)
    x = M.project(rng.standard_normal((50, M.point_dim)))
    points = M.project(x[:, None, :] + 0.4 * rng.standard_normal((50, 6, M.point_dim)))
    if isinstance(M, SO3):
        points[:, ::2] *= -1.0  # q ~ -q
    weights = rng.random((50, 6))
    weights /= weights.sum(axis=1, keepdims=True)
    generic = Manifold.weighted_log_sum(M, x, points, weights)
    assert np.abs(M.weighted_log_sum(x, points, weights) - generic).max() < 1e-14


# --- one patch --------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("evaluation", EVALUATIONS)
def test_one_patch_on_rd_is_the_tensor_bezier_patch(evaluation):
    from math import comb

    rng = np.random.default_rng(15)
    for shape in ((4, 4), (3, 4), (2, 5)):
        cps = rng.standard_normal(shape + (3,))
        t1, t2 = rng.random(20), rng.random(20)

        def basis(k, t):
            return np.array([[comb(k, r) * s**r * (1 - s) ** (k - r) for r in range(k + 1)] for s in t])

        expected = np.einsum("nr,ns,rsd->nd", basis(shape[0] - 1, t1), basis(shape[1] - 1, t2), cps)
        assert np.abs(bezier_patch(Euclidean(3), cps, t1, t2, evaluation=evaluation) - expected).max() < 1e-13


def test_one_patch_on_the_sphere():
    cps = sphere_sheet(4, 4, seed=16, step=0.3)
    t = np.linspace(0, 1, 7)
    values = {e: bezier_patch(Sphere(), cps, t[:, None], t[None, :], evaluation=e) for e in EVALUATIONS}
    for e, value in values.items():
        assert np.abs(np.linalg.norm(value, axis=-1) - 1.0).max() < 1e-14
        for (a, b), corner in (((0, 0), cps[0, 0]), ((-1, 0), cps[-1, 0]), ((0, -1), cps[0, -1]),
                               ((-1, -1), cps[-1, -1])):
            assert sphere_distance(value[a, b], corner) < 1e-14, e
        # The boundary curves are the 1-D Bézier curves of the boundary control rows, of the same kind.
        edge = bezier(Sphere(), cps[0], t, evaluation="karcher" if e == "karcher" else "casteljau")
        assert sphere_distance(value[0, :], edge).max() < 1e-12, e
        edge = bezier(Sphere(), cps[:, -1], t, evaluation="karcher" if e == "karcher" else "casteljau")
        assert sphere_distance(value[:, -1], edge).max() < 1e-12, e
    # The three generalizations differ inside the patch on a curved manifold, and tensorization depends on the order.
    assert sphere_distance(values["karcher"], values["tensor"]).max() > 1e-6
    assert sphere_distance(values["karcher"], values["casteljau"]).max() > 1e-6
    swapped = bezier_patch(Sphere(), np.swapaxes(cps, 0, 1), t[None, :], t[:, None], evaluation="tensor")
    assert sphere_distance(swapped, values["tensor"]).max() > 1e-6
    swapped = bezier_patch(Sphere(), np.swapaxes(cps, 0, 1), t[None, :], t[:, None], evaluation="karcher")
    assert sphere_distance(swapped, values["karcher"]).max() < 1e-14


# --- bad input --------------------------------------------------------------------------------------------------------
def test_bad_grid_shapes():
    with pytest.raises(ValueError, match=r"grid: expected shape \(m, n, 3\).*\(4, 3\)"):
        interpolate_surface(Sphere(), sphere_sheet(4, 3)[:, :, 0])
    with pytest.raises(ValueError, match=r"grid: expected shape \(m, n, 4\)"):
        interpolate_surface(SO3(), sphere_sheet(3, 3))
    with pytest.raises(ValueError, match=r"at least 2 × 2 points, got 1 × 5"):
        interpolate_surface(Sphere(), sphere_sheet(1, 5))
    with pytest.raises(ValueError, match=r"at least 2 × 2 points, got 3 × 1"):
        interpolate_surface(Euclidean(3), euclidean_grid(3, 1))


def test_non_finite_and_off_manifold_values_name_the_grid_index():
    grid = sphere_sheet(3, 4)
    grid[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match=r"grid: non-finite value at index \(1, 2\)"):
        interpolate_surface(Sphere(), grid)
    grid = euclidean_grid(3, 3)
    grid[2, 0, 1] = np.inf
    with pytest.raises(ValueError, match=r"non-finite value at index \(2, 0\)"):
        interpolate_surface(Euclidean(3), grid)
    grid = sphere_sheet(3, 4)
    grid[0, 3] *= 1.1
    with pytest.raises(ValueError, match=r"grid: point at index \(0, 3\) is off"):
        interpolate_surface(Sphere(), grid)


def test_antipodal_neighbours_name_both_grid_indices():
    grid = sphere_sheet(3, 4)
    grid[2, 1] = -grid[1, 1]
    with pytest.raises(ValueError, match=r"grid: points \(1, 1\) and \(2, 1\) are antipodal"):
        interpolate_surface(Sphere(), grid)
    grid = sphere_sheet(3, 4)
    grid[0, 3] = -grid[0, 2]
    with pytest.raises(ValueError, match=r"grid: points \(0, 2\) and \(0, 3\) are antipodal"):
        interpolate_surface(Sphere(), grid)
    grid = rotation_sheet(3, 3, flip_signs=False)
    half_turn = wxyz(Rotation.from_quat(np.roll(grid[1, 0], -1)) * Rotation.from_rotvec([0.0, np.pi, 0.0]))
    grid[1, 1] = half_turn
    with pytest.raises(ValueError, match=r"grid: points \(1, 0\) and \(1, 1\) are a half-turn apart"):
        interpolate_surface(SO3(), grid)


def test_too_coarse_grid_is_reported_with_the_patch():
    i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    lat, lon = 0.2 * (i - 1), 1.9 * (j - 1)  # neighbours 1.9 rad apart along the rows (less than π)
    grid = np.stack((np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)), axis=-1)
    with pytest.raises(ValueError, match=r"the patch between nodes \(\d, \d\) and \(\d, \d\) is too large"):
        interpolate_surface(Sphere(), grid)


def test_bad_options_and_parameters():
    grid = sphere_sheet(3, 4)
    with pytest.raises(ValueError, match="evaluation must be one of"):
        interpolate_surface(Sphere(), grid, evaluation="blended")
    with pytest.raises(ValueError, match="control must be one of"):
        interpolate_surface(Sphere(), grid, control="best")
    surface = interpolate_surface(Sphere(), grid)
    with pytest.raises(ValueError, match=r"u must lie in \[0, 2\]"):
        surface(2.5, 1.0)
    with pytest.raises(ValueError, match=r"v must lie in \[0, 3\]"):
        surface(1.0, -0.1)
    with pytest.raises(ValueError, match="v must be finite"):
        surface(1.0, np.nan)
    with pytest.raises(ValueError, match="control_points: expected shape"):
        BezierSurface(Sphere(), sphere_sheet(5, 5))
    with pytest.raises(ValueError, match="t1 must be finite and within"):
        bezier_patch(Sphere(), sphere_sheet(4, 4), 1.5, 0.5)
    assert isinstance(ManifoldError("x"), ValueError)
