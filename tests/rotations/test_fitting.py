"""fitting: the cutoff-period smoothing control, bake frames, the angular-acceleration measure (numpy only)."""

import numpy as np
import pytest
from scipy.interpolate import make_smoothing_spline
from scipy.spatial.transform import Rotation

from blender_manifold_bezier.rotations import fitting
from blender_manifold_bezier.rotations import modes as rotation_modes
from blender_manifold_bezier.core import SO3

pytestmark = pytest.mark.numpy_only  # no bpy needed


def about_x(angle):
    angle = np.asarray(angle, dtype=float)
    return np.stack((np.cos(angle / 2), np.sin(angle / 2), 0 * angle, 0 * angle), axis=-1)


@pytest.mark.parametrize("spacing", [1.0, 0.5, 0.25])
@pytest.mark.parametrize("cutoff", [8.0, 30.0])
def test_cutoff_period_halves_that_period_at_any_key_density(spacing, cutoff):
    """A rotation oscillating with period T_c, keyed every h frames, keeps ≈ half its amplitude for every h."""
    times = np.arange(0.0, 20 * cutoff + spacing / 2, spacing)
    amplitude = 0.3
    quats = about_x(amplitude * np.sin(2 * np.pi * times / cutoff))
    result = fitting.fit_rotation_track(times, quats, times, mode="QUATERNION", cutoff_period=cutoff)
    middle = (times > 5 * cutoff) & (times < 15 * cutoff)
    angles = 2 * np.arctan2(result.values[middle, 1], result.values[middle, 0])
    assert np.abs(angles).max() / amplitude == pytest.approx(0.5, abs=0.01)
    # Slower motion (4× the period) is kept, faster (¼ of it) removed.
    for factor, low, high in ((4.0, 0.98, 1.0), (0.25, 0.0, 0.01)):
        quats = about_x(amplitude * np.sin(2 * np.pi * times / (factor * cutoff)))
        result = fitting.fit_rotation_track(times, quats, times, mode="QUATERNION", cutoff_period=cutoff)
        ratio = np.abs(2 * np.arctan2(result.values[middle, 1], result.values[middle, 0])).max() / amplitude
        assert low <= ratio <= high


def test_lam_mapping_on_r1_matches_scipy():
    times = np.arange(0.0, 100.0, 0.5)
    values = np.random.default_rng(0).normal(size=len(times))
    lam = fitting.cutoff_period_to_lam(12.0, fitting.mean_key_spacing(times))
    assert lam == pytest.approx((12.0 / (2 * np.pi)) ** 4 / 0.5)
    result = fitting.fit_vector_track(times, values[:, None], times, cutoff_period=12.0)
    reference = make_smoothing_spline(times, values, lam=lam)(times)
    assert np.allclose(result.values[:, 0], reference, atol=1e-9)


def test_interpolation_passes_through_the_keys_and_reports_zero_deviation():
    times = np.array([0.0, 3.0, 4.0, 10.0])
    quats = Rotation.from_rotvec([[0, 0, 0], [0.5, 0.1, 0], [0.7, 0.3, 0.2], [1.0, -0.4, 0.5]]).as_quat()[:, [3, 0, 1, 2]]
    result = fitting.fit_rotation_track(times, -quats, fitting.bake_frames(0, 10, 0.5), mode="XZY")
    assert result.max_deviation < 1e-12
    assert result.lam == 0.0
    back = rotation_modes.to_quaternions(result.values[::2][[0, 3, 4, 10]], "XZY")
    assert np.abs(np.abs(np.sum(back * quats, axis=1)) - 1).max() < 1e-12
    assert np.all(np.einsum("ij,ij->i", result.samples[1:], result.samples[:-1]) > 0)


def test_slopes_are_the_channel_derivatives():
    times = np.array([0.0, 5.0, 9.0, 20.0])
    quats = Rotation.from_rotvec([[0, 0, 0], [0.5, 0.1, 0], [0.7, 0.3, 0.9], [1.0, -0.4, 1.5]]).as_quat()[:, [3, 0, 1, 2]]
    frames = fitting.bake_frames(0, 20, 0.25)
    for mode in rotation_modes.ROTATION_MODES:
        result = fitting.fit_rotation_track(times, quats, frames, mode=mode, slopes=True)
        numeric = np.gradient(result.values, frames, axis=0)
        assert np.abs(result.slopes[2:-2] - numeric[2:-2]).max() < 5e-3, mode


def test_angular_acceleration_of_a_known_motion():
    """θ(t) = ½ α t² about a fixed axis has angular acceleration α everywhere, on any sampling."""
    alpha = 0.01
    rng = np.random.default_rng(1)
    times = np.cumsum(rng.uniform(0.5, 1.5, size=60))
    axis = np.array([0.6, 0.0, 0.8])
    quats = Rotation.from_rotvec(0.5 * alpha * times[:, None] ** 2 * axis).as_quat()[:, [3, 0, 1, 2]]
    acc = fitting.angular_accelerations(quats * np.where(rng.random(60) < 0.5, -1, 1)[:, None], times)
    assert np.allclose(acc, alpha * axis, atol=1e-9)
    assert fitting.mean_square_angular_acceleration(quats, times) == pytest.approx(alpha**2)
    assert np.isnan(fitting.mean_square_angular_acceleration(quats[:2], times[:2]))
    # Constant angular velocity about a moving frame: zero acceleration.
    quats = Rotation.from_rotvec(np.outer(0.05 * times, axis)).as_quat()[:, [3, 0, 1, 2]]
    assert fitting.mean_square_angular_acceleration(quats, times) < 1e-20


@pytest.mark.parametrize("block", [None, 30, 3])
def test_mean_square_angular_acceleration_in_blocks_matches_scipy(monkeypatch, block):
    """Measured in blocks of samples (a few, many, one sample a block), per track and with the steps given, it is
    the central second difference of scipy's body rotation vectors, at non-uniform times, whatever the signs."""
    if block is not None:
        monkeypatch.setattr(fitting, "ACCELERATION_BLOCK", block)
    rng = np.random.default_rng(7)
    times = np.cumsum(rng.uniform(0.5, 1.5, size=200))
    rotvecs = np.cumsum(rng.normal(scale=0.05, size=(3, 200, 3)), axis=1)
    quats = Rotation.from_rotvec(rotvecs.reshape(-1, 3)).as_quat()[:, [3, 0, 1, 2]].reshape(3, 200, 4)
    flipped = quats * np.where(rng.random((3, 200, 1)) < 0.3, -1.0, 1.0)
    expected = []
    for track in quats:
        r = Rotation.from_quat(track[:, [1, 2, 3, 0]])
        forward = (r[1:-1].inv() * r[2:]).as_rotvec() / np.diff(times)[1:, None]
        backward = (r[:-2].inv() * r[1:-1]).as_rotvec() / np.diff(times)[:-1, None]
        acc = 2.0 * (forward - backward) / (times[2:] - times[:-2])[:, None]
        expected.append(np.mean(np.einsum("kd,kd->k", acc, acc)))
    measured = fitting.mean_square_angular_acceleration(flipped, times)
    assert measured == pytest.approx(expected, rel=1e-9)
    steps = SO3().log(quats[:, :-1], quats[:, 1:])
    assert fitting.mean_square_angular_acceleration(None, times, steps) == pytest.approx(expected, rel=1e-9)
    assert fitting.mean_square_angular_acceleration(flipped[1], times) == pytest.approx(expected[1], rel=1e-9)


def test_bake_frames_and_merge_frames():
    assert np.array_equal(fitting.bake_frames(1, 5, 1), [1, 2, 3, 4, 5])
    assert np.array_equal(fitting.bake_frames(1, 5.5, 2), [1, 3, 5, 5.5])
    assert np.allclose(fitting.bake_frames(0, 1, 0.1), np.linspace(0, 1, 11))
    assert np.array_equal(fitting.bake_frames(3, 3, 1), [3])
    assert np.array_equal(fitting.merge_frames([5, 1, 1.00001, 3, 5]), [1, 3, 5])
    with pytest.raises(ValueError, match="step"):
        fitting.bake_frames(1, 5, 0)
    with pytest.raises(ValueError, match="empty"):
        fitting.bake_frames(5, 1, 1)
    with pytest.raises(ValueError, match="keys per channel"):
        fitting.bake_frames(0, 1e9, 1)


def test_bad_tracks_name_the_problem():
    with pytest.raises(ValueError, match="Bone: needs keys on at least two"):
        fitting.fit_rotation_track([1.0], about_x([0.0]), [1.0], mode="XYZ", what="Bone")
    with pytest.raises(ValueError, match="non-finite"):
        fitting.fit_rotation_track([1.0, np.nan], about_x([0.0, 1.0]), [1.0], mode="XYZ")
    with pytest.raises(ValueError, match="Bone: "):
        fitting.fit_rotation_track([1.0, 2.0], about_x([0.0, np.pi]), [1.0, 2.0], mode="XYZ", what="Bone")
    with pytest.raises(ValueError, match="cutoff period"):
        fitting.cutoff_period_to_lam(0.0, 1.0)


def test_core_dist_is_what_deviation_reports():
    times = np.arange(10.0)
    quats = about_x(0.1 * times + 0.05 * np.random.default_rng(2).normal(size=10))
    result = fitting.fit_rotation_track(times, quats, times, mode="QUATERNION", cutoff_period=5.0)
    assert result.max_deviation == pytest.approx(SO3().dist(result.samples, quats).max())


@pytest.mark.parametrize("cutoff", [None, 6.0])
def test_slopes_on_the_key_frames_are_the_spline_derivatives(cutoff):
    """Baked on the key frames (slopes from the nodes moved along the spline's velocity), the channel slopes are the
    derivatives of what the same spline plays, taken independently: central differences, h = 1e-5, of its values
    baked off the keys (evaluated on the segments), in every rotation mode, at the ends too (one-sided there)."""
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.6, 1.4, size=30))
    quats = Rotation.from_rotvec(np.cumsum(rng.normal(scale=0.15, size=(30, 3)), axis=0)).as_quat()[:, [3, 0, 1, 2]]
    h = 1e-5
    for mode in rotation_modes.ROTATION_MODES:
        on_keys = fitting.fit_rotation_track(times, quats, times, mode=mode, cutoff_period=cutoff, slopes=True)
        probes = np.sort(np.concatenate((times[1:] - h, times[:-1] + h)))
        off = fitting.fit_rotation_track(times, quats, probes, mode=mode, cutoff_period=cutoff,
                                         reference=on_keys.values[0])
        values = {t: v for t, v in zip(probes, off.values)}
        reference = [(values[t + h] - on_keys.values[0]) / h if i == 0 else
                     (on_keys.values[-1] - values[t - h]) / h if i == len(times) - 1 else
                     (values[t + h] - values[t - h]) / (2 * h) for i, t in enumerate(times)]
        scale = 1.0 + np.abs(on_keys.slopes).max()
        assert np.abs(on_keys.slopes - np.array(reference)).max() < 1e-4 * scale, mode
