"""Fit Rotations' Spline option (AUTO, NATURAL, OPTIMAL) with Natural tangents: which spline is baked, what the
written F-curves play, and the report of both mean square angular accelerations."""

import re
import sys

import bpy
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from blender_testing import ROOT
from rotation_scenes import fcurves_of, key_snapshot, keyed, played, run_fit, select_objects, smooth_rotations

sys.path.insert(0, str(ROOT))
from blender_manifold_bezier.core import SO3, fit, interpolate  # noqa: E402  (the source tree's core)

#: Sparse, strongly curved poses, 8 frames apart: each a 150° turn about the next body axis (x, y, z, x).
FRAMES = np.array([1.0, 9.0, 17.0, 25.0, 33.0])


def _turns(angle, axes="xyzx"):
    pose, out = Rotation.identity(), [Rotation.identity().as_quat()]
    for axis in axes:
        pose = pose * Rotation.from_euler(axis, angle)
        out.append(pose.as_quat())
    return np.array(out)[:, [3, 0, 1, 2]]  # (w, x, y, z)


POSES = _turns(np.radians(150.0))
LINE = re.compile(r"Mean square angular acceleration: .*")


@pytest.fixture
def settings(factory_reset):
    return factory_reset.rotations.settings


def _line(factory_reset):
    lines = factory_reset.reports.get("manifold_bezier.fit_rotations")
    (line,) = [line for line in lines if LINE.match(line)]
    return line


def _played_quaternions(obj, frames):
    return played(obj, "rotation_quaternion", "QUATERNION", frames)[1]


def _angle(a, b):
    """The rotation angle between unit quaternions (k, 4), well conditioned near 0 (from the chord, q ~ -q)."""
    chord = np.minimum(np.linalg.norm(a - b, axis=1), np.linalg.norm(a + b, axis=1))
    return 4.0 * np.arcsin(np.clip(chord / 2.0, 0.0, 1.0))


def _mean_square_angular_acceleration(quats, step):
    """An independent estimate from played rotations `step` frames apart (scipy): the body rotation vectors between
    neighbours, their central second difference."""
    r = Rotation.from_quat(quats[:, [1, 2, 3, 0]])
    forward = (r[1:-1].inv() * r[2:]).as_rotvec()
    backward = (r[1:-1].inv() * r[:-2]).as_rotvec()
    a = (forward + backward) / step ** 2
    return float(np.mean(np.einsum("kd,kd->k", a, a)))


@pytest.mark.parametrize("spline, method", [("NATURAL", "natural"), ("OPTIMAL", "optimal"), ("AUTO", "optimal")])
def test_the_written_keys_play_the_cores_spline_of_that_kind(factory_reset, spline, method):
    obj = keyed("Thing", "QUATERNION", FRAMES, POSES)
    select_objects(obj)
    assert run_fit(tangents='NATURAL', spline=spline) == {'FINISHED'}
    frames = np.arange(1.0, 33.01, 1.0)  # the baked keys
    expected = interpolate(SO3(), POSES, FRAMES, method=method)(frames)
    assert _angle(_played_quaternions(obj, frames), expected).max() < 4e-6
    other = interpolate(SO3(), POSES, FRAMES, method="natural" if method == "optimal" else "optimal")(frames)
    assert _angle(_played_quaternions(obj, frames), other).max() > 1e-3


def test_optimal_accelerates_less_than_natural_as_played_and_as_reported(factory_reset):
    dense = np.arange(1.0, 33.001, 0.25)
    measured, lines = {}, {}
    for spline in ("NATURAL", "OPTIMAL"):
        obj = keyed(f"T{spline}", "QUATERNION", FRAMES, POSES)
        select_objects(obj)
        assert run_fit(tangents='NATURAL', spline=spline) == {'FINISHED'}
        measured[spline] = _mean_square_angular_acceleration(_played_quaternions(obj, dense), 0.25)
        lines[spline] = _line(factory_reset)
    assert measured["OPTIMAL"] < 0.99 * measured["NATURAL"]
    assert lines["NATURAL"].endswith("; natural spline (Natural)")
    natural, optimal, percent = re.search(r"optimal spline \(TOPTIMAL\): natural ([0-9.e+-]+) → optimal "
                                          r"([0-9.e+-]+) \(([0-9.]+) % lower\)",
                                          lines["OPTIMAL"]).groups()
    # The report measures the spline at the baked keys (every frame): close to the played curve's own.
    assert float(optimal) < float(natural)
    assert float(natural) == pytest.approx(measured["NATURAL"], rel=0.05)
    assert float(optimal) == pytest.approx(measured["OPTIMAL"], rel=0.05)
    assert float(percent) == pytest.approx(100.0 * (1.0 - measured["OPTIMAL"] / measured["NATURAL"]), abs=1.0)


def test_smooth_mode_optimal_is_the_cores_smoothing_optimum(factory_reset):
    obj = keyed("Thing", "QUATERNION", FRAMES, POSES)
    select_objects(obj)
    assert run_fit(mode='SMOOTH', cutoff_period=12.0, tangents='NATURAL', spline='OPTIMAL') == {'FINISHED'}
    frames = np.arange(1.0, 33.01, 1.0)
    lam = factory_reset.rotations.fitting.cutoff_period_to_lam(12.0, 8.0)
    expected = fit(SO3(), POSES, FRAMES, lam=lam, method="optimal")(frames)
    assert _angle(_played_quaternions(obj, frames), expected).max() < 4e-6
    assert "optimal spline (Thing): natural" in _line(factory_reset)


@pytest.mark.parametrize("beyond", [0, 1])
def test_auto_is_optimal_up_to_its_key_limit(factory_reset, settings, beyond):
    count = settings.AUTO_MAX_KEYS + beyond
    frames = 1.0 + 4.0 * np.arange(count)
    quats = smooth_rotations(count, seed=3, speed=0.9)
    obj = keyed("Thing", "QUATERNION", frames, quats)
    select_objects(obj)
    assert run_fit(tangents='NATURAL') == {'FINISHED'}  # AUTO is the default
    method = "natural" if beyond else "optimal"
    expected = interpolate(SO3(), quats, frames, method=method)(frames[:-1] + 2.0)
    assert _angle(_played_quaternions(obj, frames[:-1] + 2.0), expected).max() < 4e-6
    line = _line(factory_reset)
    assert ("natural spline (Auto: optimal for owners of at most" in line) == bool(beyond)
    assert ("optimal spline (Thing): natural" in line) != bool(beyond)


def test_auto_keeps_many_owners_natural_beyond_the_total(factory_reset, settings):
    """Owners of few keys each, but more keys in all than AUTO_MAX_TOTAL_KEYS: all natural, fast."""
    per_owner = settings.AUTO_MAX_KEYS
    owners = settings.AUTO_MAX_TOTAL_KEYS // per_owner + 1
    frames = 1.0 + 4.0 * np.arange(per_owner)
    objects = [keyed(f"T{k}", "QUATERNION", frames, smooth_rotations(per_owner, seed=k, speed=0.9))
               for k in range(owners)]
    select_objects(*objects)
    assert run_fit(tangents='NATURAL') == {'FINISHED'}
    assert _line(factory_reset).endswith("natural spline (Auto: optimal for owners of at most "
                                         f"{settings.AUTO_MAX_KEYS} keys, {settings.AUTO_MAX_TOTAL_KEYS} in all, "
                                         "not closed, without holds)")


def test_optimal_keeps_a_hold_and_says_so(factory_reset):
    """A held pose is kept exactly constant: that owner stays natural, the report says why."""
    held = keyed("Held", "QUATERNION", FRAMES, POSES[[0, 1, 1, 2, 3]])
    free = keyed("Free", "QUATERNION", FRAMES, POSES)
    select_objects(held, free)
    assert run_fit(tangents='NATURAL', spline='OPTIMAL') == {'FINISHED'}
    dense = np.arange(9.0, 17.01, 0.5)
    assert _angle(_played_quaternions(held, dense), np.tile(POSES[1], (len(dense), 1))).max() < 1e-6
    line = _line(factory_reset)
    assert "; optimal spline (1): natural " in line and line.endswith("; natural for 1 (holds or joined spans)")


def test_optimal_with_clamped_tangents_is_refused_and_changes_nothing(factory_reset):
    obj = keyed("Thing", "QUATERNION", FRAMES, POSES)
    select_objects(obj)
    before = key_snapshot(obj)
    # bpy.ops turns the operator's ERROR report into RuntimeError; the operator returned {'CANCELLED'}.
    with pytest.raises(RuntimeError, match="set Tangents to Natural"):
        run_fit(tangents='CLAMPED', spline='OPTIMAL')
    assert key_snapshot(obj) == before
    assert fcurves_of(obj).find("rotation_quaternion", index=0) is not None
    with pytest.raises(ValueError, match="set Tangents to Natural"):
        factory_reset.rotations.api.fit_rotations([obj], tangents="CLAMPED", spline="OPTIMAL")
    assert key_snapshot(obj) == before


def test_the_option_in_the_panel_the_operator_and_the_command_line(factory_reset):
    panel = getattr(bpy.context.scene, factory_reset.rotations.props.SCENE_PROPERTY)
    assert panel.spline == 'AUTO' and panel.bl_rna.properties["spline"].enum_items.keys() == [
        'AUTO', 'NATURAL', 'OPTIMAL']
    assert bpy.ops.manifold_bezier.fit_rotations.get_rna_type().properties["spline"].default == 'AUTO'
    args = factory_reset.headless.parser().parse_args(["fit-rotations", "x.blend", "--in-place", "--spline",
                                                       "optimal", "--tangents", "natural"])
    assert args.spline == 'OPTIMAL'
