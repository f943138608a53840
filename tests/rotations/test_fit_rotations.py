"""manifold_bezier.fit_rotations on objects and pose bones, every rotation mode, on the installed extension.

Expected results are computed independently: key values through mathutils, the spline from the repository's core
(imported from the source tree, not the installed copy), baked keys read back through bpy_extras/action.fcurves.
"""

import dataclasses
import importlib
import math
import sys

import bpy
import mathutils
import numpy as np
import pytest

from blender_testing import ROOT, enable_extension, extension_enabled
from rotation_scenes import (
    EULER_ORDERS,
    HAS_SLOTS,
    PROPERTY,
    ROTATION_MODES,
    enter_pose_mode,
    fcurves_of,
    key_rotation,
    key_snapshot,
    keys_of,
    new_armature,
    new_object,
    quaternion_of,
    run_fit,
    select_objects,
    smooth_rotations,
    undo,
    undo_push,
)

sys.path.insert(0, str(ROOT))
from blender_manifold_bezier.core import SO3, Euclidean, clamped, fit, interpolate  # noqa: E402  (the source core)


#: Keys are float32: rotations read back from baked keys agree with the float64 spline to about 1e-6 rad.
TOLERANCE = 1e-5


def reset_scene():
    """An empty scene again, inside a test (the factory reset unregisters add-ons, so re-enable ours)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if not extension_enabled():
        enable_extension()


@pytest.fixture
def ext(factory_reset):
    """The installed extension module, with its submodules."""
    for name in ("rotations.modes", "rotations.fitting", "rotations.operators", "rotations.props", "rotations.api",
                 "rotations.settings", "reports"):
        importlib.import_module(f"{factory_reset.__name__}.{name}")
    return factory_reset


def baked_quaternions(id_data, data_path, mode):
    """(frames, unit quaternions) of the baked keys of one owner's rotation property, via mathutils."""
    fcurves = fcurves_of(id_data)
    count = 3 if mode in EULER_ORDERS else 4
    curves = [fcurves.find(data_path, index=i) for i in range(count)]
    assert all(fc is not None for fc in curves), f"missing channels of {data_path}"
    keys = [keys_of(fc) for fc in curves]
    frames = keys[0][0]
    for other_frames, _values in keys[1:]:
        assert np.array_equal(other_frames, frames)
    values = np.stack([v for _f, v in keys], axis=1)
    return frames, values, np.array([quaternion_of(mode, row) for row in values])


def angle_between(q1, q2):
    """Rotation angle between quaternion arrays (sign-insensitive; atan2 form, accurate near zero)."""
    q1 = np.asarray(q1, dtype=float)
    q2 = np.asarray(q2, dtype=float)
    q1 = q1 / np.linalg.norm(q1, axis=-1, keepdims=True)
    q2 = q2 / np.linalg.norm(q2, axis=-1, keepdims=True)
    q2 = np.where((np.sum(q1 * q2, axis=-1) < 0.0)[..., None], -q2, q2)
    return 4.0 * np.arctan2(np.linalg.norm(q1 - q2, axis=-1), np.linalg.norm(q1 + q2, axis=-1))


#: Consecutive keys closer than this (radians) are a held pose (the operator's rule, rotations.fitting).
HOLD_TOLERANCE = 1e-5


def expected_spline(quats, frames, lam=0.0, tangents="CLAMPED"):
    """The spline the operator bakes by default (clamped tangents, holds kept when interpolating), from the source
    tree's core."""
    quats = np.asarray(quats, dtype=float)
    return clamped.key_spline(SO3(), quats, np.asarray(frames, dtype=float), lam=lam, tangents=tangents,
                              hold_tolerance=0.0 if lam else HOLD_TOLERANCE)


def check_continuity(mode, values, quats):
    if mode == "QUATERNION":
        assert np.abs(np.linalg.norm(values, axis=1) - 1.0).max() < 1e-6  # unit up to float32
        assert np.einsum("ij,ij->i", values[1:], values[:-1]).min() > 0.0  # sign-continuous
    elif mode == "AXIS_ANGLE":
        assert np.abs(np.diff(values[:, 0])).max() < 0.5
        assert np.einsum("ij,ij->i", values[1:, 1:], values[:-1, 1:]).min() > 0.0
    else:
        # Each baked triple is the equivalent nearest to the previous one (mathutils' compatible Euler, which
        # weighs both Euler solutions and all 2π shifts, is the oracle), so there are no flips or 2π jumps.
        for previous, current in zip(values[:-1], values[1:]):
            compatible = mathutils.Euler(current, mode).to_quaternion().to_euler(mode, mathutils.Euler(previous, mode))
            assert np.allclose(current, compatible, atol=2e-3), (previous, current, compatible)
        assert np.abs(np.diff(values, axis=0)).max() < np.pi


# ----------------------------------------------------------------------------------------------- conventions


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_rotation_modes_match_mathutils(ext, order):
    rm = ext.rotations.modes
    rng = np.random.default_rng(3)
    for e in rng.uniform(-4, 4, size=(50, 3)):
        ours = rm.euler_to_quaternion(e, order)
        theirs = np.array(mathutils.Euler(e, order).to_quaternion())
        assert angle_between(ours, theirs) < 1e-6
        principal = rm.quaternion_to_euler(theirs, order)
        assert angle_between(np.array(mathutils.Euler(principal, order).to_quaternion()), theirs) < 1e-6
        # mathutils' compatible Euler and ours are both the nearest equivalent to a reference.
        reference = np.asarray(e) + rng.normal(scale=0.05, size=3)
        near = rm.from_quaternions_near(theirs[None], order, reference[None])[0]
        # (mathutils is float32, and near gimbal lock the angles are ill-conditioned.)
        compatible = mathutils.Quaternion(theirs).to_euler(order, mathutils.Euler(reference, order))
        assert np.allclose(near, compatible, atol=1e-3)
    for q in rng.normal(size=(20, 4)):
        q = mathutils.Quaternion(q).normalized()
        axis, angle = q.to_axis_angle()
        assert np.allclose(rm.quaternion_to_axis_angle(np.array(q)), [angle, *axis], atol=1e-6)


# ------------------------------------------------------------------------------------------- round trips


KEY_FRAMES = (1.0, 6.0, 14.0, 20.0, 31.0)  # non-uniform


@pytest.mark.parametrize("mode", ROTATION_MODES)
def test_object_interpolation_every_mode(ext, mode):
    quats = smooth_rotations(len(KEY_FRAMES), seed=ROTATION_MODES.index(mode))
    obj = new_object("Thing", mode)
    for frame, q in zip(KEY_FRAMES, quats):
        key_rotation(obj, frame, mode, q)
    select_objects(obj)
    assert run_fit(mode='INTERPOLATE') == {'FINISHED'}

    frames, values, baked = baked_quaternions(obj, PROPERTY[mode], mode)
    assert np.array_equal(frames, np.arange(1.0, 32.0))
    # Through every key, and equal to the core's spline everywhere.
    at_keys = baked[np.searchsorted(frames, KEY_FRAMES)]
    assert angle_between(at_keys, quats).max() < TOLERANCE
    reference = expected_spline(quats, KEY_FRAMES)(frames)
    assert angle_between(baked, reference).max() < TOLERANCE
    check_continuity(mode, values, baked)
    # What Blender plays back at the keys is the baked rotation.
    bpy.context.scene.frame_set(14)
    assert angle_between(np.array(obj.matrix_world.to_quaternion()), quats[2]) < 1e-5


@pytest.mark.parametrize("mode", ROTATION_MODES)
def test_pose_bone_interpolation_every_mode(ext, mode):
    quats = smooth_rotations(len(KEY_FRAMES), seed=10 + ROTATION_MODES.index(mode))
    rig = new_armature("Rig", ("Arm.L", 'Odd "name"', "Other"))
    for name in ("Arm.L", 'Odd "name"'):
        bone = rig.pose.bones[name]
        bone.rotation_mode = mode
        for frame, q in zip(KEY_FRAMES, quats):
            key_rotation(bone, frame, mode, q)
    enter_pose_mode(rig, {"Arm.L", 'Odd "name"'})
    before_other = key_snapshot(rig)
    assert run_fit(mode='INTERPOLATE') == {'FINISHED'}
    for name in ("Arm.L", 'Odd "name"'):
        bone = rig.pose.bones[name]
        frames, values, baked = baked_quaternions(rig, bone.path_from_id(PROPERTY[mode]), mode)
        assert angle_between(baked, expected_spline(quats, KEY_FRAMES)(frames)).max() < TOLERANCE
        check_continuity(mode, values, baked)
        group = fcurves_of(rig).find(bone.path_from_id(PROPERTY[mode]), index=0).group
        assert group is not None and group.name == name
    # The unselected bone has no keys; nothing else was touched.
    assert fcurves_of(rig).find(rig.pose.bones["Other"].path_from_id(PROPERTY[mode]), index=0) is None
    assert set(key_snapshot(rig)) == set(before_other)


def test_channels_keyed_on_different_frames_use_the_union(ext):
    obj = new_object("Thing", "YZX")
    obj.rotation_euler = (0.0, 0.0, 0.0)
    for frame, x in ((1, 0.0), (9, 0.8), (25, 0.2)):
        obj.rotation_euler[0] = x
        obj.keyframe_insert("rotation_euler", index=0, frame=frame)
    for frame, z in ((4, 0.3), (17, -0.6)):
        obj.rotation_euler[2] = z
        obj.keyframe_insert("rotation_euler", index=2, frame=frame)
    union = np.array([1.0, 4.0, 9.0, 17.0, 25.0])
    # What Blender evaluates at the union frames is what the spline must pass through.
    curves = [fcurves_of(obj).find("rotation_euler", index=i) for i in range(3)]
    at_union = np.array(
        [quaternion_of("YZX", [0.0 if fc is None else fc.evaluate(f) for fc in curves]) for f in union]
    )
    select_objects(obj)
    assert run_fit(step=0.5) == {'FINISHED'}
    frames, values, baked = baked_quaternions(obj, "rotation_euler", "YZX")
    assert frames[0] == 1.0 and frames[-1] == 25.0 and len(frames) == 49
    # The Y channel, never keyed, is written too (a rotation spline mixes all channels).
    assert fcurves_of(obj).find("rotation_euler", index=1) is not None
    assert angle_between(baked[np.searchsorted(frames, union)], at_union).max() < TOLERANCE
    assert angle_between(baked, expected_spline(at_union, union)(frames)).max() < TOLERANCE


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_euler_keys_on_the_alternate_branch(ext, order):
    """Keys stored as the gimbal-equivalent triple with 2π jumps (Blender's euler_filter breaks 4 orders on these):
    the baked Euler curves are continuous and the orientation is right."""
    rm = ext.rotations.modes
    quats = smooth_rotations(8, seed=EULER_ORDERS.index(order), speed=0.3)
    obj = new_object("Thing", order)
    rng = np.random.default_rng(0)
    for i, q in enumerate(quats):
        euler = rm.quaternion_to_euler(q, order)
        if i % 2:
            euler = rm.euler_alternate(euler, order)
        euler = euler + 2 * np.pi * rng.integers(-1, 2, size=3)
        obj.rotation_euler = euler
        obj.keyframe_insert("rotation_euler", frame=1 + 4 * i)
    select_objects(obj)
    assert run_fit() == {'FINISHED'}
    frames, values, baked = baked_quaternions(obj, "rotation_euler", order)
    assert angle_between(baked[::4], quats).max() < TOLERANCE
    check_continuity(order, values, baked)


# -------------------------------------------------------------------------------------------------- smoothing


def noisy_track(n, seed=0, noise=0.02):
    """A slow rotation about a wandering axis plus per-frame jitter and random sign flips."""
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    rotvec = np.stack((0.8 * np.sin(t / 23.0), 0.5 * np.cos(t / 31.0), 0.3 * np.sin(t / 17.0 + 1.0)), axis=1)
    clean = np.array([np.array(mathutils.Quaternion(mathutils.Vector(v).normalized(), np.linalg.norm(v))) for v in rotvec])
    noisy = []
    for q in clean:
        jitter = mathutils.Quaternion(mathutils.Vector(rng.normal(size=3)).normalized(), abs(rng.normal(scale=noise)))
        r = np.array(mathutils.Quaternion(q) @ jitter)
        noisy.append(-r if rng.random() < 0.3 else r)
    return clean, np.array(noisy)


def test_smoothing_mocap_on_an_object(ext):
    clean, noisy = noisy_track(200, seed=1)
    obj = new_object("Mocap", "QUATERNION")
    for frame, q in enumerate(noisy, start=1):
        key_rotation(obj, frame, "QUATERNION", q)
    select_objects(obj)
    assert run_fit(mode='SMOOTH', cutoff_period=10.0) == {'FINISHED'}
    frames, values, baked = baked_quaternions(obj, "rotation_quaternion", "QUATERNION")
    check_continuity("QUATERNION", values, baked)
    fitting = ext.rotations.fitting
    lam = fitting.cutoff_period_to_lam(10.0, 1.0)
    assert angle_between(baked, expected_spline(noisy, frames, lam=lam)(frames)).max() < TOLERANCE
    # Closer to the clean motion than the noisy keys are, and much smoother.
    assert angle_between(baked, clean).mean() < 0.5 * angle_between(noisy, clean).mean()
    before = fitting.mean_square_angular_acceleration(noisy, frames)
    after = fitting.mean_square_angular_acceleration(baked, frames)
    assert after < 0.01 * before
    report = ext.reports.get("manifold_bezier.fit_rotations")
    assert any("Max deviation" in line for line in report)
    deviation = float(next(line for line in report if "Max deviation" in line).split(":")[1].split("°")[0])
    assert np.isclose(deviation, np.degrees(angle_between(baked, noisy).max()), rtol=1e-3, atol=1e-4)


def test_smoothing_strength_is_independent_of_key_density(ext):
    """A rotation oscillating with the cutoff period keeps about half its amplitude at 1 and at 2 keys per frame."""
    amplitudes = []
    for step in (1.0, 0.5):
        reset_scene()
        obj = new_object("Wave", "XYZ")
        frames = np.arange(0.0, 200.0 + step / 2, step)
        for frame in frames:
            obj.rotation_euler = (0.4 * math.sin(2 * math.pi * frame / 20.0), 0.0, 0.0)
            obj.keyframe_insert("rotation_euler", index=0, frame=frame)
        select_objects(obj)
        assert run_fit(mode='SMOOTH', cutoff_period=20.0, step=step) == {'FINISHED'}
        _frames, values = keys_of(fcurves_of(obj).find("rotation_euler", index=0))
        amplitudes.append(np.abs(values[len(values) // 4: 3 * len(values) // 4]).max() / 0.4)
    assert np.allclose(amplitudes, 0.5, atol=0.03), amplitudes


def test_location_channels_too(ext):
    obj = new_object("Mover", "QUATERNION")
    quats = smooth_rotations(4, seed=5)
    points = np.array([(0, 0, 0.5), (1, 2, 0), (3, 1, 1), (4, 4, 2)], dtype=float)
    for frame, q, p in zip((1, 5, 12, 20), quats, points):
        key_rotation(obj, frame, "QUATERNION", q)
        obj.location = p
        obj.keyframe_insert("location", frame=frame)
    select_objects(obj)
    assert run_fit(include_location=True, tangents='NATURAL') == {'FINISHED'}
    frames, loc = zip(*(keys_of(fcurves_of(obj).find("location", index=i)) for i in range(3)))
    loc = np.stack(loc, axis=1)
    expected = interpolate(Euclidean(3), points, np.array([1.0, 5.0, 12.0, 20.0]))(frames[0])
    assert np.abs(loc - expected).max() < 1e-5


@pytest.mark.parametrize("style", ["LINEAR", "SPLINE"])
def test_key_styles(ext, style):
    quats = smooth_rotations(5, seed=7, speed=0.6)
    obj = new_object("Thing", "ZXY")
    for frame, q in zip((1, 4, 9, 13, 20), quats):
        key_rotation(obj, frame, "ZXY", q)
    select_objects(obj)
    assert run_fit(key_style=style, step=2.0) == {'FINISHED'}
    curves = [fcurves_of(obj).find("rotation_euler", index=i) for i in range(3)]
    spline = expected_spline(quats, (1, 4, 9, 13, 20))
    if style == "LINEAR":
        assert all(k.interpolation == 'LINEAR' for fc in curves for k in fc.keyframe_points)
    else:
        assert all(k.handle_left_type == 'ALIGNED' for fc in curves for k in fc.keyframe_points)
        # Between the keys (every 2 frames) the per-channel Béziers follow the rotation spline closely.
        sub = np.arange(1.0, 19.0, 0.25)
        played = np.array([quaternion_of("ZXY", [fc.evaluate(f) for fc in curves]) for f in sub])
        assert angle_between(played, spline(sub)).max() < 2e-3


def test_the_smallest_step_is_accepted_and_every_key_kept(ext):
    """Blender stores float properties in single precision: a step set to its lower limit 0.02 reads back as
    0.0199999996, which must still count as 0.02 (it was refused as below the limit). Blender merges keys closer
    than 0.01 frames, so the limit is above that and every baked key stays."""
    obj = new_object("Thing", "XYZ")
    for frame, q in zip((1, 3), smooth_rotations(2, seed=3)):
        key_rotation(obj, frame, "XYZ", q)
    select_objects(obj)
    assert run_fit(step=0.02, mode='SMOOTH', cutoff_period=0.1) == {'FINISHED'}
    for index in range(3):
        frames, _values = keys_of(fcurves_of(obj).find("rotation_euler", index=index))
        assert len(frames) == 101 and np.allclose(frames, np.linspace(1.0, 3.0, 101), atol=1e-5)


# ------------------------------------------------------------------------------------- non-destructive writing


def test_replace_then_one_undo_restores_the_keys_bit_identical(ext):
    rig = new_armature("Rig", ("A", "B"))
    for name, mode in (("A", "QUATERNION"), ("B", "YXZ")):
        bone = rig.pose.bones[name]
        bone.rotation_mode = mode
        for frame, q in zip(KEY_FRAMES, smooth_rotations(5, seed=ord(name))):
            key_rotation(bone, frame, mode, q)
    rig.location = (1, 2, 3)
    rig.keyframe_insert("location", frame=3)
    enter_pose_mode(rig, {"A", "B"})
    before = key_snapshot(rig)
    undo_push()
    assert run_fit(mode='SMOOTH', target='REPLACE') == {'FINISHED'}
    assert key_snapshot(bpy.data.objects["Rig"]) != before
    assert ext.reports.get("manifold_bezier.fit_rotations")[0].startswith("Smoothed")
    undo()
    assert key_snapshot(bpy.data.objects["Rig"]) == before
    assert ext.reports.get("manifold_bezier.fit_rotations") == []  # the panel no longer shows the undone run


def _action_state(id_data):
    adt = id_data.animation_data
    slot = adt.action_slot.identifier if HAS_SLOTS and adt.action_slot else None
    return adt.action.name, slot, key_snapshot(id_data)


def test_new_action_then_one_undo_restores_the_original_assignment(ext):
    """NEW_ACTION through undo: the original action is assigned again (same slot, same keys, no fake user added),
    the copy is gone; redo brings the copy back."""
    rig = new_armature("Rig", ("A",))
    bone = rig.pose.bones["A"]
    bone.rotation_mode = "XZY"
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5, seed=8)):
        key_rotation(bone, frame, "XZY", q)
    thing = new_object("Thing", "QUATERNION")
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5, seed=9)):
        key_rotation(thing, frame, "QUATERNION", q)
    # The object, fitted as an object: its own action is copied; the rig is not selected and keeps its action.
    select_objects(thing)
    actions_before = sorted(a.name for a in bpy.data.actions)
    thing_before, rig_before = _action_state(thing), _action_state(rig)
    assert not bpy.data.actions[thing_before[0]].use_fake_user
    undo_push()
    assert run_fit(mode='SMOOTH', target='NEW_ACTION') == {'FINISHED'}
    thing = bpy.data.objects["Thing"]
    fitted = _action_state(thing)
    assert fitted[0] != thing_before[0] and fitted[2] != thing_before[2]
    assert bpy.data.actions[thing_before[0]].use_fake_user
    undo()
    thing, rig = bpy.data.objects["Thing"], bpy.data.objects["Rig"]
    assert _action_state(thing) == thing_before and _action_state(rig) == rig_before
    assert sorted(a.name for a in bpy.data.actions) == actions_before
    assert fitted[0] not in bpy.data.actions
    assert not bpy.data.actions[thing_before[0]].use_fake_user
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window):
        assert bpy.ops.ed.redo() == {'FINISHED'}
    assert _action_state(bpy.data.objects["Thing"]) == fitted
    assert bpy.data.actions[thing_before[0]].use_fake_user

    # Pose bones: the armature gets a new action; one undo gives the original back.
    undo()
    rig = bpy.data.objects["Rig"]
    enter_pose_mode(rig, {"A"})
    undo_push("pose mode")
    assert run_fit(target='NEW_ACTION') == {'FINISHED'}
    assert _action_state(bpy.data.objects["Rig"])[0] != rig_before[0]
    undo()
    assert _action_state(bpy.data.objects["Rig"]) == rig_before
    assert sorted(a.name for a in bpy.data.actions) == actions_before
    assert bpy.context.mode == 'POSE'


def test_new_action_keeps_the_original_untouched(ext):
    obj = new_object("Thing", "AXIS_ANGLE")
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5, seed=3)):
        key_rotation(obj, frame, "AXIS_ANGLE", q)
    original = obj.animation_data.action
    original_name = original.name
    before = key_snapshot(obj)
    select_objects(obj)
    assert run_fit(mode='SMOOTH', target='NEW_ACTION') == {'FINISHED'}
    new = obj.animation_data.action
    assert new.name != original_name
    original = bpy.data.actions[original_name]
    assert original.use_fake_user
    # Look at the original through a temporary user.
    probe = new_object("Probe", "AXIS_ANGLE")
    probe.animation_data_create().action = original
    if HAS_SLOTS:
        probe.animation_data.action_slot = original.slots[0]
    assert key_snapshot(probe) == before
    assert key_snapshot(obj) != before
    if HAS_SLOTS:
        assert obj.animation_data.action_slot is not None


def test_shared_action_between_objects(ext):
    """Two objects animated by one action: slots on 4.4+ (each its own motion), the same curves on 4.2."""
    a = new_object("A", "XYZ")
    b = new_object("B", "XYZ")
    qa, qb = smooth_rotations(5, seed=21), smooth_rotations(5, seed=22)
    for frame, q in zip(KEY_FRAMES, qa):
        key_rotation(a, frame, "XYZ", q)
    action = a.animation_data.action
    b.animation_data_create().action = action
    if HAS_SLOTS:
        b.animation_data.action_slot = action.slots.new(id_type='OBJECT', name="B")
        for frame, q in zip(KEY_FRAMES, qb):
            key_rotation(b, frame, "XYZ", q)
    else:
        qb = qa
    select_objects(a, b)
    assert run_fit() == {'FINISHED'}
    assert b.animation_data.action == a.animation_data.action
    for obj, quats in ((a, qa), (b, qb)):
        frames, _values, baked = baked_quaternions(obj, "rotation_euler", "XYZ")
        assert angle_between(baked, expected_spline(quats, KEY_FRAMES)(frames)).max() < TOLERANCE
    if not HAS_SLOTS:
        assert any("shares its animation" in line for line in ext.reports.get("manifold_bezier.fit_rotations"))
        # Replacing A's keys alone changes B too on 4.2 (same curves): the report says so.
        select_objects(a)
        assert run_fit(mode='SMOOTH') == {'FINISHED'}
        assert any(line.startswith("Also changed") and "B" in line for line in ext.reports.get("manifold_bezier.fit_rotations"))
        select_objects(a, b)

    # New action for B only: A keeps the shared original, B gets a copy with its own slot.
    select_objects(b)
    before_a = key_snapshot(a)
    assert run_fit(target='NEW_ACTION', mode='SMOOTH') == {'FINISHED'}
    assert a.animation_data.action == action and b.animation_data.action != action
    assert key_snapshot(a) == before_a
    if HAS_SLOTS:
        assert b.animation_data.action_slot.identifier == "OBB"


def test_new_action_for_objects_sharing_the_same_curves(ext):
    """Two selected objects animated by the very same F-curves (same action; on 4.4+ the same slot) are fitted once
    and both get the new action."""
    a = new_object("A", "QUATERNION")
    b = new_object("B", "QUATERNION")
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5, seed=4)):
        key_rotation(a, frame, "QUATERNION", q)
    action = a.animation_data.action
    b.animation_data_create().action = action
    if HAS_SLOTS:
        b.animation_data.action_slot = a.animation_data.action_slot
    before = key_snapshot(a)
    select_objects(a, b)
    assert run_fit(target='NEW_ACTION') == {'FINISHED'}
    assert a.animation_data.action == b.animation_data.action != action
    if HAS_SLOTS:
        assert a.animation_data.action_slot == b.animation_data.action_slot
    assert any("shares its animation" in line for line in ext.reports.get("manifold_bezier.fit_rotations"))
    assert key_snapshot(a) == key_snapshot(b) != before


def test_partial_custom_range_keeps_outside_keys(ext):
    obj = new_object("Thing", "QUATERNION")
    frames_in = np.arange(1.0, 41.0, 3.0)
    for frame, q in zip(frames_in, smooth_rotations(len(frames_in), seed=9, speed=0.2)):
        key_rotation(obj, frame, "QUATERNION", q)
    fc = fcurves_of(obj).find("rotation_quaternion", index=1)
    fc.keyframe_points[0].interpolation = 'CONSTANT'
    fc.keyframe_points[-1].handle_left_type = 'VECTOR'
    before = {(fc.data_path, fc.array_index): keys_of(fc) for fc in fcurves_of(obj)}
    select_objects(obj)
    assert run_fit(frame_range='CUSTOM', frame_start=10.0, frame_end=20.5, step=0.5) == {'FINISHED'}
    for fc in fcurves_of(obj):
        old_frames, old_values = before[(fc.data_path, fc.array_index)]
        frames, values = keys_of(fc)
        outside = (old_frames < 10.0) | (old_frames > 20.5)
        kept = (frames < 10.0) | (frames > 20.5)
        assert np.array_equal(frames[kept], old_frames[outside])
        assert np.array_equal(values[kept], old_values[outside])
        inside = frames[~kept]
        assert inside[0] == 10.0 and inside[-1] == 20.5 and len(inside) == 22
    fc = fcurves_of(obj).find("rotation_quaternion", index=1)
    assert fc.keyframe_points[0].interpolation == 'CONSTANT'
    assert fc.keyframe_points[-1].handle_left_type == 'VECTOR'


def test_scene_settings_are_used_and_explicit_arguments_win(ext):
    obj = new_object("Thing", "QUATERNION")
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5, seed=2)):
        key_rotation(obj, frame, "QUATERNION", q)
    select_objects(obj)
    settings = getattr(bpy.context.scene, ext.rotations.props.SCENE_PROPERTY)
    settings.step = 2.0
    settings.key_style = 'LINEAR'
    assert run_fit() == {'FINISHED'}
    frames, _values = keys_of(fcurves_of(obj).find("rotation_quaternion", index=0))
    # The step grid, with every key frame (6, 14, 20) baked too.
    assert np.array_equal(frames, np.union1d(np.r_[np.arange(1.0, 31.0, 2.0), 31.0], KEY_FRAMES))
    before = frames
    assert run_fit(step=5.0) == {'FINISHED'}
    frames, _values = keys_of(fcurves_of(obj).find("rotation_quaternion", index=0))
    # The keys are now those baked every 2 frames: all of them are baked again (with the grid where no key is near).
    assert np.array_equal(frames, ext.rotations.fitting.bake_frames(1.0, 31.0, 5.0, keys=before))
    assert set(before) <= set(frames)
    fc = fcurves_of(obj).find("rotation_quaternion", index=0)
    assert fc.keyframe_points[0].interpolation == 'LINEAR'


# ------------------------------------------------------------------------------------------------- bad input


def assert_cancelled(match, **kwargs):
    # bpy.ops turns an operator's ERROR report into RuntimeError; the operator itself returned {'CANCELLED'}.
    with pytest.raises(RuntimeError, match=match):
        run_fit(**kwargs)


def test_nothing_selected_fails_poll_with_a_clear_message(ext):
    """The button is not live with nothing suitable selected; its tooltip says why (Object and Pose mode)."""
    new_object("Thing")
    select_objects()
    assert not bpy.ops.manifold_bezier.fit_rotations.poll()
    assert_cancelled("Select the animated objects to fit")
    static = new_object("Static", "XYZ")
    select_objects(static)
    assert_cancelled("None of the selected objects is animated")
    # A constrained object is animated (for a visual source).
    static.constraints.new('COPY_ROTATION')
    assert bpy.ops.manifold_bezier.fit_rotations.poll()
    rig = new_armature("Rig", ("A",))
    enter_pose_mode(rig, set())
    assert_cancelled("Select the pose bones to fit")
    enter_pose_mode(rig, {"A"})
    assert_cancelled("None of the selected pose bones is animated")


def test_no_animation(ext):
    obj = new_object("Static", "XYZ")
    other = new_object("Other", "XYZ")
    other.keyframe_insert("location", frame=1)
    select_objects(obj, other)
    assert_cancelled("Static: no animation")
    obj.keyframe_insert("location", frame=1)
    obj.keyframe_insert("location", frame=5)
    assert_cancelled("no keys on rotation_euler")
    assert ext.reports.get("manifold_bezier.fit_rotations")[0].startswith("Cancelled")


def test_keys_on_another_rotation_mode_are_named(ext):
    obj = new_object("Thing", "QUATERNION")
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5)):
        key_rotation(obj, frame, "QUATERNION", q)
    obj.rotation_mode = 'XYZ'
    select_objects(obj)
    assert_cancelled("rotation_quaternion, which its rotation mode XYZ does not use")


def test_fewer_than_two_keys(ext):
    obj = new_object("Thing", "XYZ")
    obj.keyframe_insert("rotation_euler", frame=3)
    select_objects(obj)
    assert_cancelled("fewer than two frames")


def test_unanimated_objects_are_skipped_when_others_are_fitted(ext):
    moving = new_object("Moving", "XYZ")
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5)):
        key_rotation(moving, frame, "XYZ", q)
    static = new_object("Static", "XYZ")
    select_objects(moving, static)
    assert run_fit() == {'FINISHED'}
    assert any(line.startswith("Skipped Static") for line in ext.reports.get("manifold_bezier.fit_rotations"))


def test_non_finite_values_cancel_and_change_nothing(ext):
    good = new_object("Good", "XYZ")
    bad = new_object("Bad", "XYZ")
    for obj in (good, bad):
        for frame, q in zip(KEY_FRAMES, smooth_rotations(5)):
            key_rotation(obj, frame, "XYZ", q)
    fcurves_of(bad).find("rotation_euler", index=1).keyframe_points[2].co[1] = float("nan")
    snapshots = (key_snapshot(good), key_snapshot(bad))
    select_objects(good, bad)
    assert_cancelled("Bad: .*non-finite")
    assert (key_snapshot(good), key_snapshot(bad)) == snapshots


def test_half_turn_between_keys_cancels(ext):
    obj = new_object("Flip", "QUATERNION")
    key_rotation(obj, 1, "QUATERNION", (1.0, 0.0, 0.0, 0.0))
    key_rotation(obj, 2, "QUATERNION", (0.0, 1.0, 0.0, 0.0))  # 180° about X
    key_rotation(obj, 3, "QUATERNION", (1.0, 0.0, 0.0, 0.0))
    before = key_snapshot(obj)
    select_objects(obj)
    assert_cancelled("Flip")
    assert key_snapshot(obj) == before


def test_zero_quaternion_key_cancels(ext):
    obj = new_object("Zero", "QUATERNION")
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5)):
        key_rotation(obj, frame, "QUATERNION", q)
    for i in range(4):
        fcurves_of(obj).find("rotation_quaternion", index=i).keyframe_points[1].co[1] = 0.0
    select_objects(obj)
    assert_cancelled("zero")


def test_linked_data_cancels(ext, tmp_path):
    obj = new_object("Linked", "XYZ")
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5)):
        key_rotation(obj, frame, "XYZ", q)
    library = tmp_path / "library.blend"
    bpy.data.libraries.write(str(library), {obj, obj.animation_data.action})
    reset_scene()
    with bpy.data.libraries.load(str(library), link=True) as (data_from, data_to):
        data_to.objects = ["Linked"]
    linked = data_to.objects[0]
    bpy.context.scene.collection.objects.link(linked)
    select_objects(linked)
    assert linked.library is not None
    assert_cancelled("linked from")
    # A local object using a linked action: replacing is refused, a new local action is fine.
    local = new_object("Local", "XYZ")
    local.animation_data_create().action = linked.animation_data.action
    if HAS_SLOTS:
        local.animation_data.action_slot = linked.animation_data.action.slots[0]
    select_objects(local)
    assert_cancelled("New Action")
    assert run_fit(target='NEW_ACTION') == {'FINISHED'}
    assert local.animation_data.action.library is None


def test_wrong_mode_fails_poll(ext):
    obj = bpy.data.objects.new("Mesh", bpy.data.meshes.new("Mesh"))
    bpy.context.scene.collection.objects.link(obj)
    select_objects(obj)
    bpy.ops.object.mode_set(mode='EDIT')
    assert not bpy.ops.manifold_bezier.fit_rotations.poll()
    bpy.ops.object.mode_set(mode='OBJECT')


def test_registration_panels_and_operator_options(ext):
    op = bpy.ops.manifold_bezier.fit_rotations
    rna = op.get_rna_type()
    assert {"mode", "target", "cutoff_period", "step", "frame_range", "include_location", "key_style"} <= set(
        rna.properties.keys()
    )
    assert "Smoothing strength" in rna.properties["cutoff_period"].description
    assert "(period / 2π)⁴ / h" in rna.properties["cutoff_period"].description
    op_class = bpy.types.Operator.bl_rna_get_subclass_py("MANIFOLD_BEZIER_OT_fit_rotations")
    assert {'REGISTER', 'UNDO'} <= op_class.bl_options
    for panel in ("MANIFOLD_BEZIER_PT_fit_rotations_graph", "MANIFOLD_BEZIER_PT_fit_rotations_view3d"):
        assert hasattr(bpy.types, panel)
    settings = getattr(bpy.context.scene, ext.rotations.props.SCENE_PROPERTY)
    assert settings.mode == 'INTERPOLATE' and settings.step == 1.0


def test_operator_panel_and_settings_have_the_same_options(ext):
    """The operator's properties (redo panel), the scene's PropertyGroup (sidebar panel) and FitSettings: the same
    options, in the same order, with the same names, descriptions, defaults, enum items and limits."""
    options = importlib.import_module(f"{ext.__name__}.options")
    specs = options.specs(ext.rotations.settings.FitSettings)
    operator = bpy.ops.manifold_bezier.fit_rotations.get_rna_type().properties
    group = ext.rotations.props.MANIFOLD_BEZIER_PG_fit_rotations.bl_rna.properties
    for properties, skip_save in ((operator, True), (group, False)):
        assert [p.identifier for p in properties if p.identifier not in ("rna_type", "name")] == [s.name for s in specs]
        for spec in specs:
            prop = properties[spec.name]
            o = spec.option
            assert (prop.name, prop.description, prop.is_skip_save) == (o.label, o.description, skip_save)
            if o.choices:
                assert prop.type == 'ENUM' and prop.default == spec.default
                assert tuple((i.identifier, i.name, i.description) for i in prop.enum_items) == o.choices
                continue
            assert prop.type == {bool: 'BOOLEAN', float: 'FLOAT'}[spec.type]
            assert prop.default == pytest.approx(spec.default, rel=1e-6)  # Blender stores floats in float32
            for rna_name, value in (("hard_min", o.min), ("hard_max", o.max), ("soft_min", o.soft_min),
                                    ("soft_max", o.soft_max), ("step", o.step), ("precision", o.precision)):
                if value is not None:
                    assert getattr(prop, rna_name) == pytest.approx(value, rel=1e-6), (spec.name, rna_name)
    settings = getattr(bpy.context.scene, ext.rotations.props.SCENE_PROPERTY)
    panel = options.from_source(ext.rotations.settings.FitSettings, settings)
    assert dataclasses.asdict(panel) == pytest.approx(dataclasses.asdict(ext.rotations.settings.FitSettings()),
                                                      rel=1e-6)  # the tolerance, in radians, is float32 there


def test_fcurve_modifiers_are_mentioned(ext):
    obj = new_object("Thing", "XYZ")
    for frame, q in zip(KEY_FRAMES, smooth_rotations(5)):
        key_rotation(obj, frame, "XYZ", q)
    fcurves_of(obj).find("rotation_euler", index=0).modifiers.new('NOISE')
    select_objects(obj)
    assert run_fit() == {'FINISHED'}
    assert any("modifiers" in line for line in ext.reports.get("manifold_bezier.fit_rotations"))
