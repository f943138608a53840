"""The SO(3) fast path (`so3_tracks`, `shared_solve`): quaternion development frames, the shared factorization,
the fixed point of the passes and its stop rule, float32 accuracy, determinism and every check's message."""

import math

import numpy as np
import pytest

from blender_manifold_bezier.core import SO3, ManifoldError, fit, interpolate
from blender_manifold_bezier.core import development, hermite, shared_solve, so3_tracks, threads
from blender_manifold_bezier.core import quaternion as quat

from core_helpers import random_times, rotation_error, so3_walk

RNG = np.random.default_rng(20261216)
M = SO3()


def mocap(tracks, n, speed=1.0, seed=7, noise_deg=1.0):
    """(clean, noisy) motion-capture-like rotations (tracks, n, 4): a few slow sinusoids per rotation-vector
    component (periods of 40 to 400 keys, divided by speed), plus noise_deg of jitter; noisy is sign-continuous."""
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    motion = np.zeros((tracks, n, 3))
    for _ in range(4):
        period = rng.uniform(40.0, 400.0, size=(tracks, 1, 3)) / speed
        phase = rng.uniform(0.0, 2 * np.pi, size=(tracks, 1, 3))
        motion += rng.uniform(0.05, 0.35, size=(tracks, 1, 3)) * np.sin(2 * np.pi * t[None, :, None] / period + phase)
    clean = M.exp(np.array([1.0, 0.0, 0.0, 0.0]), motion)
    jitter = rng.normal(size=(tracks, n, 3)) * (np.radians(noise_deg) / np.sqrt(3.0))
    return clean, quat.sign_continuous(M.exp(clean, jitter))


def cutoff_lam(period, h=1.0):
    """lam for a cutoff period in keys (rotations/fitting's mapping)."""
    return (period / (2.0 * np.pi)) ** 4 / h


def nodes_of(spline):
    return np.moveaxis(spline._nodes, 0, -2)


def degrees(p, q):
    return np.degrees(rotation_error(p, q))


def fixed_point(points, times, lam):
    """The float64 fixed point of the passes (node change below 1e-10 rad): nodes and velocities."""
    nodes, velocities, *_ = so3_tracks.fit_tracks(points, times, lam, bulk=np.float64, tol=1e-13, max_passes=80)
    return nodes, velocities


def to_layout(points):
    """(M, n, 4) -> the fast path's (4, n, M) layout."""
    return np.ascontiguousarray(np.transpose(points, (2, 1, 0)))


# --- pieces -----------------------------------------------------------------------------------------------------
def test_frames_equal_the_3x3_development_frames():
    points = np.array([so3_walk(RNG, 150, step_range=(0.05, 1.5)) for _ in range(4)])
    times = random_times(RNG, 150)
    work = so3_tracks.Tracks(to_layout(points), shared_solve.SmoothingFactor(times, 0.0), np.float64, np.float64)
    work.develop(work.data, False)
    frames = quat.to_matrix(np.transpose(work.frames[:, :150], (2, 1, 0)))
    reference, _, developed = development.develop_points(M, points)
    np.testing.assert_allclose(frames, reference, rtol=0, atol=1e-13)
    np.testing.assert_allclose(np.transpose(work.steps, (2, 1, 0)), developed, rtol=0, atol=1e-13)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 17, 1000])
@pytest.mark.parametrize("lam", [0.0, 0.01, 3.0, 1e5])
@pytest.mark.parametrize("uniform", [True, False])
def test_shared_solve_equals_the_hermite_solver(n, lam, uniform):
    times = np.arange(float(n)) if uniform else random_times(RNG, n)
    steps = RNG.standard_normal((n - 1, 6))
    factor = shared_solve.SmoothingFactor(times, lam)
    offsets, slopes = shared_solve.solve_shared(factor, steps[None], np.float64)
    h = np.diff(times)
    if lam == 0.0:
        assert offsets is None
        np.testing.assert_allclose(slopes[0], hermite.natural_slopes(steps, h), rtol=0, atol=1e-12)
    else:
        ref_offsets, ref_slopes = hermite.smoothing_offsets_and_slopes(steps, h, lam)
        scale = 1.0 + np.abs(ref_slopes).max() * (1.0 + lam * 1e-4)
        np.testing.assert_allclose(offsets[0], ref_offsets, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(slopes[0], ref_slopes, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("lam", [0.0, 0.3, 2.6, cutoff_lam(8), 520.0, 3e4])
def test_uniform_knots_factor_equals_the_row_by_row_recurrence_bit_for_bit(lam):
    """On uniform knots the LDLᵀ rows settle (on a fixed point or a cycle of a few rows in the last bits), and
    `_ldl_stationary` repeats them from there: bit for bit the recurrence run over every row, at any length (at
    long smoothing lengths they do not settle, and the general factorization agrees to rounding); the blocks of the
    substitutions that repeat share one response, and the solve is unchanged."""
    n = 6000
    factor = shared_solve.SmoothingFactor(np.arange(float(n)), lam)
    r_scale, q_scale = (1.0 / lam, 1.0) if lam > 1.0 else (1.0, lam)
    size = n - 2
    a0 = np.full(size, r_scale * 2.0 / 3.0 + q_scale * (lam > 0) * 6.0)
    a1 = np.zeros(size)
    a1[1:] = r_scale / 6.0 + q_scale * (lam > 0) * -4.0
    a2 = np.zeros(size)
    a2[2:] = q_scale * (lam > 0) * 1.0
    stationary = shared_solve._ldl_stationary(a0, a1, a2)
    row_by_row = shared_solve._ldl_rows(a0, a1, a2, 1.0, 1.0, 0.0)
    if lam > 1e3:  # long smoothing lengths: the rounding keeps wandering, and the general factorization runs
        assert stationary is None
        np.testing.assert_allclose(factor.inverse_d, 1.0 / row_by_row[0] / lam, rtol=1e-13, atol=0)
    else:  # the cutoffs of motion capture (8 to 30 keys) and interpolation
        for fast, exact in zip(stationary, row_by_row):
            assert np.array_equal(fast, exact)
        np.testing.assert_array_equal(factor.inverse_d, 1.0 / stationary[0] / max(lam, 1.0))
    steps = RNG.standard_normal((1, n - 1, 2))
    _, slopes = shared_solve.solve_shared(factor, steps, np.float64)
    reference = (hermite.smoothing_offsets_and_slopes(steps[0], np.ones(n - 1), lam)[1] if lam
                 else hermite.natural_slopes(steps[0], np.ones(n - 1)))
    np.testing.assert_allclose(slopes[0], reference, rtol=0, atol=1e-9 * (1.0 + lam * 1e-3))
    # Rows that differ (non-uniform knots) or a state that does not settle soon: the general factorization.
    assert shared_solve._ldl_stationary(a0 * (1.0 + 1e-9 * RNG.random(size)), a1, a2) is None


def test_factorization_sweeps_equal_one_sweep_at_a_time():
    n = 50_000
    times = np.cumsum(RNG.uniform(0.5, 1.5, n))
    for lam in (0.0, 2.0, 1e4):
        factor = shared_solve.SmoothingFactor(times, lam)
        steps = RNG.standard_normal((1, n - 1, 2))
        _, slopes = shared_solve.solve_shared(factor, steps, np.float64)
        np.testing.assert_allclose(slopes[0], hermite.smoothing_offsets_and_slopes(steps[0], np.diff(times), lam)[1]
                                   if lam else hermite.natural_slopes(steps[0], np.diff(times)),
                                   rtol=0, atol=1e-8 * (1.0 + lam * 1e-3))


def test_float32_solve_only_for_short_smoothing():
    times = np.arange(100.0)
    assert shared_solve.solve_precision(shared_solve.SmoothingFactor(times, cutoff_lam(8)), np.float32) == np.float32
    assert shared_solve.solve_precision(shared_solve.SmoothingFactor(times, cutoff_lam(30)), np.float32) == np.float64
    assert shared_solve.solve_precision(shared_solve.SmoothingFactor(times, 1.0), np.float64) == np.float64


# --- the fit ----------------------------------------------------------------------------------------------------
CASES = {  # (speed, cutoff period in keys, uniform keys)
    "A mocap speed, 8-key cutoff": (1.0, 8.0, True),
    "B mocap speed, 30-key cutoff": (1.0, 30.0, True),
    "C 4x speed, 8-key cutoff": (4.0, 8.0, True),
    "D 4x speed, 30-key cutoff": (4.0, 30.0, True),
    "E non-uniform keys, 8-key cutoff": (1.0, 8.0, False),
    "F 2x speed, 16-key cutoff": (2.0, 16.0, True),
    "G 4x speed, 16-key cutoff (the longest with a float32 solve)": (4.0, 16.0, True),
}


@pytest.mark.parametrize("case", list(CASES))
def test_fit_is_within_1e4_degrees_of_the_fixed_point(case):
    speed, cutoff, uniform = CASES[case]
    n = 3000
    clean, noisy = mocap(10, n, speed=speed)
    times = np.arange(float(n)) if uniform else np.cumsum(np.random.default_rng(2).uniform(0.5, 1.5, n))
    lam = cutoff_lam(cutoff, np.mean(np.diff(times)))
    spline = fit(M, noisy, times, lam=lam)
    nodes = nodes_of(spline)
    reference, velocities = fixed_point(noisy, times, lam)
    if case[0] == "G":
        factor = shared_solve.SmoothingFactor(times, lam)
        assert shared_solve.solve_precision(factor, np.float32) == np.float32 and factor.condition > 2000
    assert degrees(nodes, reference).max() < 1e-4
    assert np.abs(spline._velocities - velocities).max() < 1e-5
    assert np.abs(np.linalg.norm(nodes, axis=-1) - 1.0).max() < 1e-7
    if cutoff == 8.0 and speed == 1.0:  # light smoothing: closer to the clean motion than the data are
        assert np.sqrt(np.mean(degrees(nodes, clean) ** 2)) < np.sqrt(np.mean(degrees(noisy, clean) ** 2))
    if case[0] in "AE":  # short smoothing at mocap speed: two passes suffice
        assert (so3_tracks.fit_tracks(noisy, times, lam)[3] == 2).all()


def test_one_pass_from_the_data_equals_the_core_pass():
    """The float64 pass is the core's Gauss-Newton pass (`smoothing._pass`) in another formulation."""
    from blender_manifold_bezier.core import smoothing

    _, noisy = mocap(3, 400, speed=2.0)
    times = random_times(RNG, 400)
    lam = cutoff_lam(12)
    nodes, velocities, *_ = so3_tracks.fit_tracks(noisy, times, lam, bulk=np.float64, max_passes=1)
    core_nodes, core_velocities, *_ = smoothing._pass(M, np.diff(times), noisy, noisy, lam)
    assert rotation_error(nodes, core_nodes).max() < 1e-11
    np.testing.assert_allclose(velocities, core_velocities, rtol=0, atol=1e-10)


def test_the_stop_rule_stops_each_track_on_its_own():
    """Tracks of different curvature in one call get different numbers of passes, each as many as alone."""
    _, slow = mocap(3, 2000, speed=1.0, seed=1)
    _, fast = mocap(3, 2000, speed=4.0, seed=2)
    points = np.concatenate((slow, fast))
    times = np.arange(2000.0)
    lam = cutoff_lam(30)
    nodes, _, _, passes, _ = so3_tracks.fit_tracks(points, times, lam)
    assert passes.min() < passes.max()
    for index in range(len(points)):
        alone = so3_tracks.fit_tracks(points[index : index + 1], times, lam)
        assert alone[3][0] == passes[index]
        assert np.array_equal(alone[0][0], nodes[index])


def test_interpolate_equals_the_3x3_construction():
    _, noisy = mocap(5, 3000, speed=4.0)
    times = random_times(RNG, 3000)
    spline = interpolate(M, noisy, times)
    frames, logs, delta = development.develop_points(M, noisy)
    slopes = development.from_columns(hermite.natural_slopes(development.to_columns(delta), np.diff(times)), (5,))
    np.testing.assert_allclose(spline._velocities, development.undevelop(frames, slopes), rtol=0, atol=1e-12)
    np.testing.assert_allclose(nodes_of(spline), M.canonical(noisy), rtol=0, atol=1e-15)
    np.testing.assert_allclose(spline.node_steps(), logs, rtol=0, atol=1e-14)


def test_only_large_batches_are_split_among_threads(monkeypatch):
    """Blocks of fewer than THREAD_MIN_KEYS keys are fitted on the calling thread (a second thread would cost more
    than it saves); a batch of twice that many keys is split in two."""
    monkeypatch.setattr(threads, "THREADS", 2)
    sizes = []
    original = so3_tracks._fit_block
    monkeypatch.setattr(so3_tracks, "_fit_block", lambda data, *a: sizes.append(data.shape[2]) or original(data, *a))
    _, noisy = mocap(20, 10_000)
    times = np.arange(10_000.0)
    fit(M, noisy[:8], times, lam=cutoff_lam(8))
    assert sizes == [8]
    sizes.clear()
    fit(M, noisy, times, lam=cutoff_lam(8))
    assert sizes == [10, 10]


@pytest.mark.parametrize("build", ["fit", "interpolate"])
def test_bit_identical_across_threads_and_batches(build, monkeypatch):
    _, noisy = mocap(6, 3000, speed=2.0)
    times = np.arange(3000.0)
    make = (lambda p: fit(M, p, times, lam=cutoff_lam(16))) if build == "fit" else (lambda p: interpolate(M, p, times))
    monkeypatch.setattr(threads, "THREADS", 1)
    serial = make(noisy)
    monkeypatch.setattr(threads, "THREADS", 3)
    monkeypatch.setattr(so3_tracks, "TRACK_KEYS", 5000)  # blocks of one or two tracks
    monkeypatch.setattr(so3_tracks, "THREAD_MIN_KEYS", 1)  # each on a thread
    threaded = make(noisy)
    assert np.array_equal(nodes_of(threaded), nodes_of(serial))
    assert np.array_equal(threaded._velocities, serial._velocities)
    assert np.array_equal(threaded.node_steps(), serial.node_steps())
    for index in (0, 4):
        alone = make(noisy[index])
        assert np.array_equal(nodes_of(alone), nodes_of(serial)[index])
        assert np.array_equal(alone._velocities, serial._velocities[index])


def test_sign_flips_and_leading_axes():
    _, noisy = mocap(4, 1200)
    times = np.arange(1200.0)
    lam = cutoff_lam(8)
    reference = fit(M, noisy, times, lam=lam)
    flipped = noisy * np.where(RNG.random((4, 1200, 1)) < 0.3, -1.0, 1.0)
    spline = fit(M, flipped.reshape(2, 2, 1200, 4), times, lam=lam)
    assert spline.tracks == (2, 2)
    nodes = nodes_of(spline).reshape(4, 1200, 4)
    assert degrees(nodes, nodes_of(reference)).max() < 1e-9
    assert (np.einsum("mnk,mnk->mn", nodes[:, 1:], nodes[:, :-1]) > 0.0).all()
    static = np.repeat(noisy[:, :1], 1200, axis=1)
    still = fit(M, static, times, lam=lam)
    assert degrees(nodes_of(still), static).max() < 1e-9 and np.abs(still._velocities).max() < 1e-9


def test_periodic_fit_of_a_long_loop_is_c1_at_the_seam():
    n = 1500
    _, noisy = mocap(2, n, speed=2.0)
    times = np.arange(n + 1, dtype=float)
    spline = fit(M, noisy, times, lam=cutoff_lam(8), periodic=True)
    start, end = spline(times[0]), spline(times[-1])
    assert rotation_error(start, end).max() < 1e-7
    np.testing.assert_allclose(spline.derivative(times[0]), spline.derivative(times[-1]), rtol=0, atol=1e-6)


def test_one_long_track():
    n = 100_000
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.5, 1.5, n))
    points = quat.from_rotvec(np.cumsum(rng.normal(scale=0.1, size=(n, 3)), axis=0))
    lam = cutoff_lam(8)
    spline = fit(M, points, times, lam=lam)
    nodes = nodes_of(spline)
    reference, _ = fixed_point(points[None], times, lam)
    assert degrees(nodes, reference[0]).max() < 1e-4
    assert np.abs(np.linalg.norm(nodes, axis=-1) - 1.0).max() < 1e-7


# --- checks and their messages --------------------------------------------------------------------------------------
BUILDS = {
    "fit": lambda p, t: fit(M, p, t, lam=cutoff_lam(8)),
    "interpolate": lambda p, t: interpolate(M, p, t),
}


@pytest.mark.parametrize("build", list(BUILDS))
def test_input_errors_keep_their_messages(build):
    _, noisy = mocap(3, 1200)
    times = np.arange(1200.0)
    make = BUILDS[build]
    bad = noisy.copy()
    bad[2, 100, 1] = np.nan
    with pytest.raises(ManifoldError, match=r"points: non-finite value at index \(2, 100\)"):
        make(bad, times)
    bad = noisy.copy()
    bad[1, 700] *= 1.001
    with pytest.raises(ManifoldError, match=r"points: point at index \(1, 700\) is off SO3\(\) \(by 0.001"):
        make(bad, times)
    bad = noisy.copy()
    bad[2, 101] = quat.multiply(bad[2, 100], [0.0, 1.0, 0.0, 0.0])
    with pytest.raises(ManifoldError, match=r"points 100 and 101 of track 2 are a half-turn apart"):
        make(bad, times)
    with pytest.raises(ManifoldError, match=r"holds no tracks"):
        make(np.zeros((0, 5, 4)), None)
    with pytest.raises(ManifoldError, match=r"need at least 2 points"):
        make(noisy[:, :1], None)
    with pytest.raises(ValueError, match=r"times: must be strictly increasing"):
        make(noisy, np.zeros(1200))
    with pytest.raises(ValueError, match=r"times: expected shape \(1200,\)"):
        make(noisy, times[:-1])


@pytest.mark.parametrize("build", list(BUILDS))
def test_control_polygons_too_far_apart(build):
    """A step of 2.9 rad in a tenth of a key next to keys ten apart: the legs of the long segment pass a half-turn;
    the fast path's bound fails, the exact check runs and raises its message, naming the track."""
    t = np.array([0.0, 10.0, 10.1, 20.1, 30.1, 40.1])
    jump = quat.from_rotvec(np.outer([0.0, 0.5, 3.4, 3.9, 4.4, 4.9], [0.0, 0.0, 1.0]))
    calm = quat.from_rotvec(np.outer(np.arange(6) * 0.01, [1.0, 0.0, 0.0]))
    make = (lambda p, t: fit(M, p, t, lam=1e-4)) if build == "fit" else BUILDS[build]
    with pytest.raises(ManifoldError, match=r"segment 0 of track \(1,\) \(times 0 to 10\): its control points are too "
                                            r"far apart for a unique geodesic"):
        make(np.stack((calm, jump)), t)


def test_a_conservative_bound_falls_back_to_the_exact_check():
    """Steps of 2 rad a key about one axis: the fast path's bound on the control polygons is not met, the exact
    check runs and passes (the control points lie on the axis's geodesic)."""
    t = np.arange(40.0)
    points = quat.from_rotvec(np.outer(np.arange(40) * 2.0, [0.0, 0.0, 1.0]))
    velocities = interpolate(M, points, t)._velocities
    np.testing.assert_allclose(velocities, np.tile([0.0, 0.0, 2.0], (40, 1)), rtol=0, atol=1e-12)
    dots = np.full((39, 1), math.cos(1.0))
    assert not so3_tracks._control_polygons_safe(to_layout(velocities[None]), np.diff(t), dots)


def test_fitted_nodes_a_half_turn_apart_are_reported():
    nodes = np.array([quat.from_rotvec(np.outer(np.arange(6) * 0.3, [1.0, 0.0, 0.0])) for _ in range(2)])
    nodes[1, 3] = quat.multiply(nodes[1, 2], [0.0, 0.0, 1.0, 0.0])
    layout = to_layout(nodes)
    _, failed = so3_tracks.final_checks(layout, np.zeros((3, 6, 2)), np.ones(5))
    assert "fitted nodes: unique geodesics" in failed
    with pytest.raises(ManifoldError, match=r"fitted nodes 2 and 3 of track 1 are a half-turn apart"):
        so3_tracks._checked(M, nodes, np.arange(6.0), (2,), nodes, np.zeros((2, 6, 3)), np.zeros((2, 5, 3)), failed)
