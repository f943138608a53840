"""Several tracks sharing their times, fitted in one call (points (..., n, d)): each track must come out exactly as
it does when fitted alone (the single-track path is the one checked against the oracles elsewhere), and errors must
name the track."""

import numpy as np
import pytest

from blender_manifold_bezier.core import SO3, Euclidean, ManifoldError, Sphere, fit, interpolate

from core_helpers import EVALUATIONS, random_times, so3_walk, sphere_walk

RNG = np.random.default_rng(20261213)


def _tracks(kind, shape, n):
    """(M, points (*shape, n, d)) of independent walks."""
    count = int(np.prod(shape))
    if kind == "so3":
        walks = [so3_walk(RNG, n, step_range=(0.05, 0.6)) for _ in range(count)]
        return SO3(), np.array(walks).reshape(shape + (n, 4))
    if kind == "sphere":
        walks = [sphere_walk(RNG, n, step_range=(0.05, 0.6)) for _ in range(count)]
        return Sphere(), np.array(walks).reshape(shape + (n, 3))
    return Euclidean(2), RNG.standard_normal(shape + (n, 2))


BUILDS = {
    "interpolate": lambda M, p, t: interpolate(M, p, t),
    "fit light": lambda M, p, t: fit(M, p, t, lam=0.05),
    # Strong smoothing of curved walks: the tracks need different numbers of refinement passes.
    "fit strong": lambda M, p, t: fit(M, p, t, lam=5.0),
    "closed": lambda M, p, t: interpolate(M, p, np.append(t, t[-1] + 1.0), periodic=True),
}


def _tolerance(kind):
    return 1e-12 if kind != "euclidean" else 1e-11


@pytest.mark.parametrize("build", list(BUILDS))
@pytest.mark.parametrize("kind", ["so3", "sphere", "euclidean"])
@pytest.mark.parametrize("shape", [(3,), (2, 2)])
def test_tracks_equal_separate_fits(kind, build, shape):
    M, points = _tracks(kind, shape, 12)
    times = random_times(RNG, 12)
    together = BUILDS[build](M, points, times)
    assert together.tracks == shape
    assert together.control_points.shape == shape + (len(together.times) - 1, 4, M.point_dim)
    flat_points = points.reshape((-1,) + points.shape[-2:])
    flat_cps = together.control_points.reshape((-1,) + together.control_points.shape[-3:])
    t = np.concatenate((times, np.linspace(times[0], times[-1], 37)))
    values = together(t)
    derivatives = together.derivative(t)
    assert values.shape == shape + (len(t), M.point_dim)
    assert derivatives.shape == values.shape
    for index, track in enumerate(flat_points):
        alone = BUILDS[build](M, track, times)
        np.testing.assert_allclose(flat_cps[index], alone.control_points, rtol=0, atol=_tolerance(kind))
        np.testing.assert_allclose(values.reshape((-1,) + values.shape[-2:])[index], alone(t), rtol=0,
                                   atol=_tolerance(kind))
        np.testing.assert_allclose(derivatives.reshape((-1,) + values.shape[-2:])[index], alone.derivative(t),
                                   rtol=0, atol=1e-10)


@pytest.mark.parametrize("evaluation", EVALUATIONS)
@pytest.mark.parametrize("kind", ["so3", "sphere"])
def test_every_evaluation_per_track(kind, evaluation):
    M, points = _tracks(kind, (3,), 9)
    times = random_times(RNG, 9)
    together = fit(M, points, times, lam=0.3, evaluation=evaluation)
    t = np.linspace(times[0], times[-1], 50)
    for index in range(3):
        alone = fit(M, points[index], times, lam=0.3, evaluation=evaluation)
        np.testing.assert_allclose(together(t)[index], alone(t), rtol=0, atol=1e-12)
        np.testing.assert_allclose(together.derivative(t)[index], alone.derivative(t), rtol=0, atol=1e-9)
        middle = 0.5 * (times[0] + times[1])  # a scalar time: (tracks, d)
        np.testing.assert_allclose(together(middle)[index], alone(middle), rtol=0, atol=1e-12)


def test_strong_smoothing_refines_only_the_tracks_that_need_it(monkeypatch):
    """A track whose first pass is already exact (a fixed-axis spin) and curved tracks that need more passes, in one
    call: the stop rule stops each track on its own (the later passes run on the curved tracks only), and each
    track equals its own fit."""
    from blender_manifold_bezier.core import so3_tracks, threads

    monkeypatch.setattr(threads, "THREADS", 1)  # one block of tracks
    M = SO3()
    n = 30
    times = np.arange(n, dtype=float)
    angle = 0.3 * times + 0.05 * RNG.standard_normal(n)
    spin = np.stack((np.cos(angle / 2), np.zeros(n), np.zeros(n), np.sin(angle / 2)), axis=1)
    curved = np.array([so3_walk(RNG, n, step_range=(0.3, 0.6)) for _ in range(2)])
    points = np.concatenate((spin[None], curved))
    passes = []
    original = so3_tracks.Tracks.run_pass
    monkeypatch.setattr(so3_tracks.Tracks, "run_pass",
                        lambda self, *a, **k: passes.append(self.m) or original(self, *a, **k))
    together = fit(M, points, times, lam=20.0)
    assert passes[:2] == [3, 3]  # every track gets two passes
    assert len(passes) > 2 and all(m < 3 for m in passes[2:]), passes
    monkeypatch.setattr(so3_tracks.Tracks, "run_pass", original)
    counts = so3_tracks.fit_tracks(points, times, 20.0)[3]
    assert counts[0] == 2 and (counts[1:] > 2).all(), counts
    for index in range(3):
        np.testing.assert_allclose(together.control_points[index], fit(M, points[index], times, lam=20.0).control_points,
                                   rtol=0, atol=1e-12)
        assert so3_tracks.fit_tracks(points[index : index + 1], times, 20.0)[3][0] == counts[index]


def test_no_tracks_is_an_error():
    for build in (lambda p: interpolate(SO3(), p), lambda p: fit(SO3(), p, lam=1.0)):
        with pytest.raises(ManifoldError, match=r"shape \(0, 5, 4\) holds no tracks"):
            build(np.zeros((0, 5, 4)))


def test_errors_name_the_track():
    M = SO3()
    points = np.array([so3_walk(RNG, 5, step_range=(0.1, 0.3)) for _ in range(3)])
    points[2, 3] = [0.0, 1.0, 0.0, 0.0]
    points[2, 4] = [0.0, 0.0, 1.0, 0.0]  # a half-turn from the previous point
    with pytest.raises(ManifoldError, match=r"points 3 and 4 of track 2 are a half-turn apart"):
        interpolate(M, points)
    bad = np.array([so3_walk(RNG, 5) for _ in range(2)])
    bad[1, 2, 0] = np.nan
    with pytest.raises(ManifoldError, match=r"non-finite value at index \(1, 2\)"):
        fit(M, bad, lam=1.0)


def test_threads_give_identical_results(monkeypatch):
    """A batch large enough to be split among worker threads gives exactly the serial result."""
    from blender_manifold_bezier.core import so3_tracks, threads

    M, points = _tracks("so3", (5,), 40)
    monkeypatch.setattr(so3_tracks, "TRACK_KEYS", 2 * 40)  # two tracks a block
    monkeypatch.setattr(so3_tracks, "THREAD_MIN_KEYS", 1)  # each block on a thread, however small
    monkeypatch.setattr(threads, "THREADS", 1)
    serial = fit(M, points, lam=2.0)
    monkeypatch.setattr(threads, "THREADS", 3)
    calls = []
    original = so3_tracks._fit_block
    monkeypatch.setattr(so3_tracks, "_fit_block", lambda data, *a: calls.append(data.shape[2]) or original(data, *a))
    threaded = fit(M, points, lam=2.0)
    assert sorted(calls) == [1, 2, 2]  # 5 tracks in 3 blocks
    assert np.array_equal(threaded.control_points, serial.control_points)
    monkeypatch.setattr(threads, "THREADS", 1)
    serial = interpolate(M, points)
    monkeypatch.setattr(threads, "THREADS", 3)
    assert np.array_equal(interpolate(M, points).control_points, serial.control_points)


@pytest.mark.parametrize("build", list(BUILDS))
@pytest.mark.parametrize("kind", ["so3", "sphere", "euclidean"])
def test_node_steps_are_the_logs_between_the_knots(kind, build):
    M, points = _tracks(kind, (2,), 10)
    times = random_times(RNG, 10)
    spline = BUILDS[build](M, points, times)
    nodes = spline(spline.times)
    np.testing.assert_allclose(spline.node_steps(), M.log(nodes[..., :-1, :], nodes[..., 1:, :]), rtol=0, atol=1e-12)


def test_evaluation_blocks_shrink_with_the_tracks_and_do_not_change_the_values(monkeypatch):
    """Many tracks are evaluated in blocks of fewer samples (BLOCK_POINTS samples × tracks at most), and the values
    are those of one block of every sample, bit for bit (each sample is evaluated on its own)."""
    from blender_manifold_bezier.core import spline as spline_module

    M, points = _tracks("so3", (12,), 40)
    times = np.arange(40.0)
    spline = interpolate(M, points, times)
    samples = np.linspace(0.0, 39.0, 1001)
    blocks = []
    original = spline_module.BezierSpline._evaluate_block

    def counting(self, t, derivative):
        blocks.append(len(t))
        return original(self, t, derivative)

    monkeypatch.setattr(spline_module.BezierSpline, "_evaluate_block", counting)
    monkeypatch.setattr(spline_module, "BLOCK_POINTS", 12 * 20)
    small = spline(samples)
    assert max(blocks) == 20
    blocks.clear()
    monkeypatch.setattr(spline_module, "BLOCK_POINTS", 10**9)
    whole = spline(samples)
    assert len(blocks) == 1  # every sample off the knots in one block
    assert np.array_equal(small, whole)
