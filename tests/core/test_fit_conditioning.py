"""fit() keeps float64 accuracy at any strength of smoothing: within 1e-9 (relative) of the exact smoothing spline
(rational arithmetic, `smoothing_oracle`, not scipy, which loses digits too) for lam / h³ from 1e-3 to 1e16 on R^d,
with and without weights, for any spacing scale; past that range it gives the lam → ∞ limit (the least-squares line,
or with pins the natural spline through them), never NaN. The SO(3) paths reach the same limits (rotations about one
axis are R¹). Bad input: complex numbers and times too close together are refused with messages that say so."""

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from blender_manifold_bezier.core import SO3, Euclidean, ManifoldError, Sphere, fit, interpolate, interpolate_surface
from smoothing_oracle import least_squares_line, smoothing_spline

pytestmark = pytest.mark.numpy_only

N = 20
#: knots: unit spacing, non-uniform spacing, and both scaled far from 1 (only lam / h³ matters)
KNOTS = {
    "uniform": lambda rng: np.arange(N, dtype=float),
    "nonuniform": lambda rng: np.cumsum(rng.uniform(0.3, 2.0, N)),
    "micro": lambda rng: 1e-6 * np.cumsum(rng.uniform(0.3, 2.0, N)),
    "kilo": lambda rng: 1e3 * np.arange(N, dtype=float),
}
#: (knots, dimension d) pairs covered
LAYOUTS = [("uniform", 1), ("nonuniform", 2), ("micro", 3), ("kilo", 2)]
#: weights: none, positive, some zero with one pin, several pins (the Hermite form's case)
WEIGHTS = ["none", "positive", "zeros_and_a_pin", "pins"]
STRENGTHS = [1e-3, 1.0, 1e3, 1e6, 1e9, 1e12, 1e14, 1e16]  # lam / h³, h the mean spacing


def _data(knots, d, weights, seed=0):
    rng = np.random.default_rng(seed)
    times = KNOTS[knots](rng)
    u = np.linspace(0.0, 6.0, N)  # the data, in knot-free units: a trend plus a wave plus noise
    points = np.stack([0.5 * u + np.sin(u + k) for k in range(d)], axis=1) + rng.normal(scale=0.1, size=(N, d))
    w = None
    if weights != "none":
        w = rng.uniform(0.2, 5.0, N)
    if weights == "zeros_and_a_pin":
        w[[0, 4, 5, 11, N - 1]] = 0.0
        w[8] = np.inf
    if weights == "pins":
        w[[0, 9, 10, N - 1]] = np.inf
        w[3] = 0.0
    return times, points, w


def _relative_error(spline, times, values, slopes):
    """max |fit - reference| over the nodes, the velocities (times the span) and a dense sampling, relative to the
    largest reference value."""
    scale = np.abs(values).max()
    span = times[-1] - times[0]
    dense = np.linspace(times[0], times[-1], 400)
    errors = [np.abs(spline(times) - values).max(), span * np.abs(spline._velocities - slopes).max(),
              np.abs(spline(dense) - CubicHermiteSpline(times, values, slopes)(dense)).max()]
    return max(errors) / scale


@pytest.mark.parametrize("strength", STRENGTHS)
@pytest.mark.parametrize("weights", WEIGHTS)
@pytest.mark.parametrize("knots, d", LAYOUTS, ids=[f"{k}-{d}d" for k, d in LAYOUTS])
def test_fit_equals_the_exact_smoothing_spline(knots, d, weights, strength):
    times, points, w = _data(knots, d, weights)
    lam = strength * np.mean(np.diff(times)) ** 3
    values, slopes = smoothing_spline(times, points, lam, w)
    spline = fit(Euclidean(d), points, times, lam=lam, weights=w)
    assert _relative_error(spline, times, values, slopes) < 1e-9


@pytest.mark.parametrize("lam, knots", [(1e20, "uniform"), (1e300, "uniform"), (1e300, "nonuniform"),
                                        (1.0, "micro"), (1e308, "kilo")])
@pytest.mark.parametrize("weights", ["none", "positive", "pins"])
def test_past_the_range_fit_is_the_limit(lam, knots, weights):
    """lam / h³ > 1e16: the least-squares line (weighted), or with two pins or more the natural spline through
    them (the exact lam = inf problem); finite, never NaN."""
    times, points, w = _data(knots, 2, weights)
    if weights == "pins":  # the natural spline through the pins (interpolation: any lam)
        pins = np.isinf(w)
        through = CubicHermiteSpline(times[pins], *smoothing_spline(times[pins], points[pins], 1.0, w[pins]))
        values, slopes = through(times), through(times, 1)
    else:
        values, slope = least_squares_line(times, points, w)
        slopes = np.broadcast_to(slope, values.shape)
    spline = fit(Euclidean(2), points, times, lam=lam, weights=w)
    assert np.isfinite(spline._velocities).all()
    assert _relative_error(spline, times, values, slopes) < 1e-9


AXIS = np.array([0.48, 0.6, 0.64])


def _about_the_axis(theta):
    """Unit quaternions of rotations by angles theta about AXIS: on them SO(3) is R¹ (the angle)."""
    return np.concatenate((np.cos(theta / 2.0)[..., None], np.sin(theta / 2.0)[..., None] * AXIS), axis=-1)


def _angles(quaternions):
    return np.unwrap(2.0 * np.arctan2(quaternions[..., 1:] @ AXIS, quaternions[..., 0]))


@pytest.mark.parametrize("weights", [None, "ones"], ids=["fast_path", "weighted_path"])
@pytest.mark.parametrize("lam", [1e3, 1e9, 1e14, 1e16, 1e20, 1e300, 1.5e308])
def test_so3_about_one_axis_is_the_exact_spline_of_the_angle(lam, weights):
    rng = np.random.default_rng(5)
    n = 30
    times = np.cumsum(rng.uniform(0.5, 1.5, n))
    theta = 0.3 * times + rng.normal(scale=0.1, size=n)  # a geodesic (constant spin) plus noise, several turns
    w = None if weights is None else np.ones(n)
    values, slopes = smoothing_spline(times, theta, lam)
    spline = fit(SO3(), _about_the_axis(theta), times, lam=lam, weights=w)
    scale = np.abs(values).max()
    assert np.abs(_angles(spline(times)) - values).max() < 1e-9 * scale
    assert np.abs(spline._velocities @ AXIS - slopes).max() * (times[-1] - times[0]) < 1e-9 * scale


@pytest.mark.parametrize("lam", [1e20, 1e300])
def test_so3_long_tracks_reach_the_least_squares_geodesic(lam):
    """Tracks of 1200 keys (float32 bulk, float64 solve) at lam / h³ past 1e16: the geodesic of the least-squares
    line of the angle, to the bulk's float32 rounding."""
    rng = np.random.default_rng(6)
    n = 1200
    times = np.arange(n, dtype=float)
    theta = np.stack([0.05 * times, -0.02 * times]) + rng.normal(scale=0.1, size=(2, n))
    spline = fit(SO3(), _about_the_axis(theta), times, lam=lam)
    line, slope = least_squares_line(times, theta.T)
    assert np.abs(_angles(spline(times)) - line.T).max() < 1e-6
    assert np.abs(spline._velocities @ AXIS - slope[:, None]).max() < 1e-8


@pytest.mark.parametrize("manifold, points", [
    (Euclidean(2), np.array([[0.0, 1.0], [1.0, 2.0], [2.0, 0.5], [3.0, 1.0 + 1e-3j]])),
    (Sphere(), np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0j]])),
    (SO3(), np.array([[1.0, 0.0, 0.0, 0.0], [np.cos(0.4), np.sin(0.4), 0.0, 0.0], [0.5, 0.5, 0.5, 0.5 + 0j]])),
], ids=["euclidean", "sphere", "so3"])
@pytest.mark.parametrize("construct", ["interpolate", "fit", "fit_weights", "periodic"])
def test_complex_points_are_refused(manifold, points, construct):
    calls = {
        "interpolate": lambda: interpolate(manifold, points),
        "fit": lambda: fit(manifold, points, lam=1.0),
        "fit_weights": lambda: fit(manifold, points, lam=1.0, weights=np.ones(len(points))),
        "periodic": lambda: interpolate(manifold, points, periodic=True),
    }
    with pytest.raises(ValueError, match="complex numbers"):
        calls[construct]()


def test_complex_times_and_surface_grids_are_refused():
    points = np.array([[0.0, 1.0], [1.0, 2.0], [2.0, 0.5]])
    with pytest.raises(ValueError, match="times: complex numbers"):
        fit(Euclidean(2), points, np.array([0.0, 1.0, 2.0 + 0j]), lam=1.0)
    with pytest.raises(ValueError, match="times: complex numbers"):
        interpolate(SO3(), _about_the_axis(np.array([0.0, 0.1, 0.3])), np.array([0.0, 1.0, 2.0 + 0j]))
    grid = np.zeros((3, 3, 2)) + 0j
    grid[..., 0] = np.arange(3)[:, None]
    grid[..., 1] = np.arange(3)[None, :]
    grid[1, 1, 0] += 1e-3j
    with pytest.raises(ValueError, match="grid: complex numbers"):
        interpolate_surface(Euclidean(2), grid)


@pytest.mark.parametrize("manifold", [Euclidean(2), Sphere(), SO3()], ids=["euclidean", "sphere", "so3"])
@pytest.mark.parametrize("times", [1.0 + 1e-12 * np.arange(6), 1e6 + 1e-6 * np.arange(6)], ids=["1e-12", "1e-6"])
@pytest.mark.parametrize("construct", ["interpolate", "fit"])
def test_times_too_close_to_be_represented_are_refused(manifold, times, construct):
    points = {2: np.stack((np.arange(6.0), np.sin(np.arange(6.0))), axis=1),
              3: Sphere().exp(np.array([0.0, 0.0, 1.0]), 0.1 * np.stack((np.arange(6.0), np.ones(6), np.zeros(6)), 1)),
              4: _about_the_axis(0.1 * np.arange(6.0))}[manifold.point_dim]
    with pytest.raises(ValueError, match=r"times\[0\] = 1.* and times\[1\] = .* are too close together"):
        if construct == "fit":
            fit(manifold, points, times, lam=1.0)
        else:
            interpolate(manifold, points, times)


@pytest.mark.parametrize("manifold", [Sphere(), SO3()], ids=["sphere", "so3"])
@pytest.mark.parametrize("gap", [1e-12, 1e-8])
def test_a_tiny_spacing_is_named_when_the_spline_cannot_follow(manifold, gap):
    """Representable times, but two of them so close that the spline through the motion between them swings past
    the cut locus: the message names those times as too close together, not the data as moving too much."""
    times = np.array([0.0, gap, 1.0, 2.0, 3.0, 4.0])
    steps = np.zeros((6, 3))
    steps[:, 0] = 0.2 * np.arange(6)
    steps[:, 1] = 0.1 * (np.arange(6) % 2)
    base = np.array([0.0, 0.0, 1.0]) if manifold.point_dim == 3 else np.array([1.0, 0.0, 0.0, 0.0])
    points = manifold.exp(base, steps if manifold.point_dim == 4 else steps[:, [0, 1, 2]] * [1, 1, 0])
    with pytest.raises(ManifoldError) as error:
        interpolate(manifold, points, times)
    message = str(error.value)
    assert f"times 0 and 1 (0.0 and {gap!r})" in message and "too close together" in message
    assert "data move too much" not in message
