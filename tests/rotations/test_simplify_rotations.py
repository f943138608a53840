"""manifold_bezier.simplify_rotations on the installed extension: the tolerance holds as Blender plays the result,
measured independently (fcurve.evaluate and mathutils, at every frame and 4 sub-frames per frame) against what it
played before; every rotation mode, sign flips, Euler wraps, holds, loops, locks; fewer keys for a larger
tolerance; undo and New Action as in Fit Rotations; bad input cancels and changes nothing."""

import importlib
import math

import bpy
import mathutils
import numpy as np
import pytest

from rotation_scenes import (
    EULER_ORDERS,
    HAS_SLOTS,
    PROPERTY,
    ROTATION_MODES,
    enter_pose_mode,
    fcurves_of,
    key_snapshot,
    keys_of,
    new_armature,
    new_object,
    quaternion_of,
    select_objects,
    smooth_rotations,
    undo,
    undo_push,
)

TOLERANCE = math.radians(0.1)
#: mathutils works in single precision: an angle measured from its quaternions is good to about 1e-6 rad.
MEASURE = 2e-6
#: Check times: every frame and 4 sub-frames between frames.
STEP = 0.2


@pytest.fixture
def ext(factory_reset):
    for name in ("rotations.simplify.api", "rotations.simplify.props", "rotations.simplify.settings", "reports",
                 "options"):
        importlib.import_module(f"{factory_reset.__name__}.{name}")
    return factory_reset


def run_simplify(**kwargs):
    """The operator as a button click runs it: in the window context and with an undo step."""
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window):
        return bpy.ops.manifold_bezier.simplify_rotations('EXEC_DEFAULT', True, **kwargs)


def report(ext):
    return ext.reports.get("manifold_bezier.simplify_rotations")


def dense_rotations(frames, seed=0, turns=0.6):
    """Unit quaternions of a smooth motion sampled at ``frames`` (a spline through a few random poses)."""
    from_core = importlib.import_module("blender_manifold_bezier.core")  # the source tree's core (an oracle)
    frames = np.asarray(frames, dtype=float)
    poses = smooth_rotations(max(4, int((frames[-1] - frames[0]) // 25) + 1), seed=seed, speed=turns)
    times = np.linspace(frames[0], frames[-1], len(poses))
    return from_core.interpolate(from_core.SO3(), poses, times)(np.asarray(frames, dtype=float))


def channel_values(mode, quats, continuous=True):
    """Channel values in ``mode`` via mathutils: quaternions as given, Euler compatible with the previous one
    (continuous) or principal, axis-angle as mathutils gives it."""
    out, previous = [], None
    for q in quats:
        q = mathutils.Quaternion(q)
        if mode == "QUATERNION":
            out.append(tuple(q))
        elif mode == "AXIS_ANGLE":
            axis, angle = q.to_axis_angle()
            out.append((angle, *axis))
        else:
            euler = q.to_euler(mode, previous) if (continuous and previous is not None) else q.to_euler(mode)
            previous = euler
            out.append(tuple(euler))
    return np.array(out)


def key_channels(struct, mode, frames, values, group=""):
    """Key every channel at every frame (keyframe_insert, as a user or an importer would)."""
    prop = PROPERTY[mode]
    for frame, row in zip(frames, values):
        setattr(struct, prop, row)
        struct.keyframe_insert(prop, frame=float(frame), group=group)


def curves_of(id_data, data_path, count):
    fcurves = fcurves_of(id_data)
    return [fcurves.find(data_path, index=i) for i in range(count)]


def played(id_data, data_path, mode, times):
    """Unit quaternions Blender plays at ``times``: fcurve.evaluate per channel, then mathutils."""
    curves = curves_of(id_data, data_path, 3 if mode in EULER_ORDERS else 4)
    return np.array([quaternion_of(mode, [fc.evaluate(float(t)) for fc in curves]) for t in times])


def angle_between(q1, q2):
    q2 = np.where((np.sum(q1 * q2, axis=-1) < 0.0)[..., None], -q2, q2)
    return 4.0 * np.arctan2(np.linalg.norm(q1 - q2, axis=-1), np.linalg.norm(q1 + q2, axis=-1))


def check_times(first, last):
    return np.round(np.arange(first, last + 1e-9, STEP), 6)


def key_frames_of(id_data, data_path, count):
    frames = [keys_of(fc)[0] for fc in curves_of(id_data, data_path, count)]
    for other in frames[1:]:
        assert np.array_equal(other, frames[0]), "the channels of one owner must share their key frames"
    return frames[0]


# ----------------------------------------------------------------------------------------------- tolerance


@pytest.mark.parametrize("mode", ROTATION_MODES)
def test_every_mode_plays_within_the_tolerance_at_frames_and_sub_frames(ext, mode):
    frames = np.arange(1.0, 151.0)
    quats = dense_rotations(frames, seed=ROTATION_MODES.index(mode))
    obj = new_object("Thing", mode)
    key_channels(obj, mode, frames, channel_values(mode, quats))
    count = 3 if mode in EULER_ORDERS else 4
    times = check_times(1.0, 150.0)
    before = played(obj, PROPERTY[mode], mode, times)
    keys_before = sum(len(fc.keyframe_points) for fc in curves_of(obj, PROPERTY[mode], count))
    select_objects(obj)
    assert run_simplify(tolerance=TOLERANCE) == {'FINISHED'}
    after = played(obj, PROPERTY[mode], mode, times)
    error = angle_between(before, after)
    assert error.max() <= TOLERANCE + MEASURE, (np.degrees(error.max()), times[np.argmax(error)])
    key_frames = key_frames_of(obj, PROPERTY[mode], count)
    assert len(key_frames) * count < keys_before / 4
    assert key_frames[0] == 1.0 and key_frames[-1] == 150.0
    lines = report(ext)
    assert lines[0].startswith(f"Simplified 1 rotation: {keys_before} → {len(key_frames) * count} keys")
    assert "Angular error as played: max" in lines[1]
    # The report's maximum is what Blender plays (to single precision).
    reported = float(lines[1].split("max ")[1].split("°")[0])
    assert reported == pytest.approx(np.degrees(error.max()), abs=2e-4)
    kinds = {k.handle_left_type for fc in curves_of(obj, PROPERTY[mode], count) for k in fc.keyframe_points}
    assert kinds <= {'ALIGNED', 'FREE'}


def test_pose_bones_with_sign_flips_play_within_the_tolerance(ext):
    """Quaternion keys with random sign flips (as a capture or a matrix conversion writes them): at every frame the
    result keeps the tolerance; between frames too, against the documented target (next to a flip, where Blender's
    per-channel curves spin, the rotation spline through the keys); the new keys are sign-continuous."""
    frames = np.arange(1.0, 121.0)
    rig = new_armature("Rig", ("A", "B"))
    rng = np.random.default_rng(4)
    quats = {}
    for seed, name in enumerate(("A", "B")):
        bone = rig.pose.bones[name]
        bone.rotation_mode = "QUATERNION"
        q = dense_rotations(frames, seed=10 + seed)
        quats[name] = q
        flipped = q * np.where(rng.random((len(q), 1)) < 0.3, -1.0, 1.0)
        key_channels(bone, "QUATERNION", frames, flipped, group=name)
    times = check_times(1.0, 120.0)
    core = importlib.import_module("blender_manifold_bezier.core")
    targets = {}
    for name in ("A", "B"):
        # The target between frames: what Blender played, except near a flip (the segment across it and the
        # BENT_REACH on either side, whose automatic handles Blender's Continuous Acceleration smoothing bends),
        # where it is the C¹ rotation spline through the keys.
        path = rig.pose.bones[name].path_from_id("rotation_quaternion")
        assert all(fc.auto_smoothing == 'CONT_ACCEL' for fc in curves_of(rig, path, 4))
        values = np.stack([keys_of(fc)[1] for fc in curves_of(rig, path, 4)], axis=1)
        flip = np.flatnonzero(np.einsum("ij,ij->i", values[1:], values[:-1]) < 0.0)
        near = np.abs(np.arange(len(frames) - 1)[:, None] - flip[None, :]).min(axis=1) <= BENT_REACH
        segment = np.clip(np.floor(times).astype(int) - 1, 0, len(frames) - 2)
        target = played(rig, path, "QUATERNION", times)
        spline = core.interpolate(core.SO3(), quats[name], frames)(times)
        targets[name] = np.where(near[segment][:, None], spline, target)
    enter_pose_mode(rig, {"A", "B"})
    assert run_simplify() == {'FINISHED'}
    for name in ("A", "B"):
        path = rig.pose.bones[name].path_from_id("rotation_quaternion")
        at_frames = played(rig, path, "QUATERNION", frames)
        assert angle_between(at_frames, quats[name]).max() <= TOLERANCE + MEASURE
        between = played(rig, path, "QUATERNION", times)
        assert angle_between(between, targets[name]).max() <= TOLERANCE + MEASURE
        values = np.stack([keys_of(fc)[1] for fc in curves_of(rig, path, 4)], axis=1)
        assert np.einsum("ij,ij->i", values[1:], values[:-1]).min() > 0.0


#: Segments on either side of a jump that Blender's Continuous Acceleration smoothing bends (docs/simplify.md).
BENT_REACH = 12


@pytest.mark.parametrize("smoothing", ["CONT_ACCEL", "NONE"])
def test_a_flip_bends_smoothed_handles_far_away_and_the_target_is_the_spline_there(ext, smoothing):
    """One sign flip in the middle of a dense capture. With Continuous Acceleration smoothing (Blender's default
    for new F-curves) the flip bends automatic handles several keys away: Blender plays a wobble there (measured
    with fcurve.evaluate against the rotation spline through the keys) and the result plays the spline there
    instead. Without smoothing only the segments next to the flip are bent: two keys away the result plays what
    Blender played."""
    frames = np.arange(1.0, 81.0)
    quats = dense_rotations(frames, seed=21)
    flipped = quats * np.where(frames >= 41.0, -1.0, 1.0)[:, None]  # the flip: between frames 40 and 41
    obj = new_object("Thing", "QUATERNION")
    key_channels(obj, "QUATERNION", frames, flipped)
    curves = curves_of(obj, "rotation_quaternion", 4)
    for fc in curves:
        fc.auto_smoothing = smoothing
        fc.update()
    core = importlib.import_module("blender_manifold_bezier.core")
    away = check_times(37.0, 39.0)  # 2 and 3 segments before the flip
    spline = core.interpolate(core.SO3(), quats, frames)(away)
    before = played(obj, "rotation_quaternion", "QUATERNION", away)
    wobble = angle_between(before, spline).max()
    select_objects(obj)
    assert run_simplify() == {'FINISHED'}
    after = played(obj, "rotation_quaternion", "QUATERNION", away)
    if smoothing == "CONT_ACCEL":
        assert wobble > 0.25 * TOLERANCE, wobble
        assert angle_between(after, spline).max() <= TOLERANCE + MEASURE
    else:
        assert wobble < 1e-4, wobble
        assert angle_between(after, before).max() <= TOLERANCE + MEASURE


def test_euler_wraps_are_made_continuous(ext):
    """Principal Euler values jump by 2π (and switch branch) where the motion crosses ±180°: the result keeps the
    tolerance at every frame and has no jumps."""
    frames = np.arange(1.0, 101.0)
    quats = dense_rotations(frames, seed=7, turns=1.2)
    obj = new_object("Thing", "ZXY")
    values = channel_values("ZXY", quats, continuous=False)
    assert np.abs(np.diff(values, axis=0)).max() > np.pi  # there are wraps to repair
    key_channels(obj, "ZXY", frames, values)
    select_objects(obj)
    assert run_simplify() == {'FINISHED'}
    assert angle_between(played(obj, "rotation_euler", "ZXY", frames), quats).max() <= TOLERANCE + MEASURE
    written = np.stack([keys_of(fc)[1] for fc in curves_of(obj, "rotation_euler", 3)], axis=1)
    assert np.abs(np.diff(written, axis=0)).max() < np.pi / 2


def test_a_larger_tolerance_never_gives_more_keys(ext):
    frames = np.arange(1.0, 201.0)
    quats = dense_rotations(frames, seed=3)
    rng = np.random.default_rng(0)
    jitter = np.array([np.array(mathutils.Quaternion(rng.normal(size=3) / np.linalg.norm(rng.normal(size=3)),
                                                     math.radians(0.03) * rng.random())) for _ in frames])
    noisy = np.array([np.array(mathutils.Quaternion(q) @ mathutils.Quaternion(j)) for q, j in zip(quats, jitter)])
    counts = []
    for degrees in (0.05, 0.1, 0.2, 0.5, 1.0, 2.0):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        importlib.import_module("addon_utils").enable(ext.__name__, default_set=True)
        obj = new_object("Thing", "XYZ")
        key_channels(obj, "XYZ", frames, channel_values("XYZ", noisy))
        summary = ext.rotations.simplify.api.simplify_rotations([obj], tolerance=math.radians(degrees))
        counts.append(summary.keys_after)
        assert summary.max_error()[0] <= math.radians(degrees)
    assert counts == sorted(counts, reverse=True), counts
    assert counts[-1] < counts[0]


# --------------------------------------------------------------------------------------- holds, loops, locks


def test_a_hold_stays_exactly_constant_between_two_keys(ext):
    frames = np.arange(1.0, 121.0)
    quats = dense_rotations(frames, seed=5)
    quats[40:80] = quats[40]  # a held pose from frame 41 to 80
    obj = new_object("Thing", "QUATERNION")
    key_channels(obj, "QUATERNION", frames, quats)
    select_objects(obj)
    assert run_simplify() == {'FINISHED'}
    curves = curves_of(obj, "rotation_quaternion", 4)
    key_frames = keys_of(curves[0])[0]
    assert 41.0 in key_frames and 80.0 in key_frames
    assert not np.any((key_frames > 41.0) & (key_frames < 80.0))
    for fc, value in zip(curves, quats[40]):
        held = [fc.evaluate(t) for t in np.arange(41.0, 80.0 + 1e-9, STEP)]
        assert np.ptp(held) == 0.0
        assert held[0] == pytest.approx(value, abs=1e-7)


def test_a_loop_keeps_its_seam_and_its_cycles_modifier(ext):
    frames = np.arange(1.0, 97.0)
    t = (frames - 1.0) / 96.0 * 2.0 * np.pi
    eulers = np.stack((0.6 * np.sin(t), 0.3 * np.sin(2 * t + 0.4), 0.8 * np.cos(t) - 0.8), axis=1)
    obj = new_object("Thing", "XYZ")
    key_channels(obj, "XYZ", np.append(frames, 97.0), np.vstack((eulers, eulers[:1])))
    for fc in curves_of(obj, "rotation_euler", 3):
        fc.modifiers.new('CYCLES')
    select_objects(obj)
    times = check_times(1.0, 97.0)
    before = played(obj, "rotation_euler", "XYZ", times)
    assert run_simplify() == {'FINISHED'}
    assert angle_between(before, played(obj, "rotation_euler", "XYZ", times)).max() <= TOLERANCE + MEASURE
    for fc in curves_of(obj, "rotation_euler", 3):
        assert [m.type for m in fc.modifiers] == ['CYCLES']
        first, last = fc.keyframe_points[0], fc.keyframe_points[-1]
        assert first.co[1] == pytest.approx(last.co[1], abs=1e-6)
        slope_first = (first.handle_right[1] - first.co[1]) / (first.handle_right[0] - first.co[0])
        slope_last = (last.co[1] - last.handle_left[1]) / (last.co[0] - last.handle_left[0])
        assert slope_first == pytest.approx(slope_last, abs=1e-5)
        # Played across the seam (the modifier repeats the keys): no jump in value or slope.
        h = 1e-3
        assert fc.evaluate(97.0 + h) == pytest.approx(fc.evaluate(1.0 + h), abs=1e-6)
        assert (fc.evaluate(97.0 + h) - fc.evaluate(97.0 - h)) / (2 * h) == pytest.approx(slope_first, abs=1e-3)


def test_locked_curves_and_locked_axes_are_untouched(ext):
    frames = np.arange(1.0, 101.0)
    quats = dense_rotations(frames, seed=9)
    obj = new_object("Thing", "XYZ")
    key_channels(obj, "XYZ", frames, channel_values("XYZ", quats))
    curves = curves_of(obj, "rotation_euler", 3)
    curves[1].lock = True
    obj.lock_rotation[2] = True
    before = key_snapshot(obj)
    times = check_times(1.0, 100.0)
    played_before = played(obj, "rotation_euler", "XYZ", times)
    select_objects(obj)
    assert run_simplify() == {'FINISHED'}
    after = key_snapshot(obj)
    for index in (1, 2):
        assert after[("rotation_euler", index)] == before[("rotation_euler", index)]
    assert after[("rotation_euler", 0)] != before[("rotation_euler", 0)]
    assert angle_between(played_before, played(obj, "rotation_euler", "XYZ", times)).max() <= TOLERANCE + MEASURE
    assert any("kept as they are" in line and "locked" in line and "lock_rotation" in line for line in report(ext))


def test_location_too(ext):
    frames = np.arange(1.0, 101.0)
    obj = new_object("Thing", "QUATERNION")
    quats = dense_rotations(frames, seed=2)
    for frame, q in zip(frames, quats):
        obj.rotation_quaternion = q
        obj.location = (np.sin(frame / 9.0), 0.2 * frame / 10.0, np.cos(frame / 13.0))
        obj.keyframe_insert("rotation_quaternion", frame=float(frame))
        obj.keyframe_insert("location", frame=float(frame))
    location = [fc for fc in fcurves_of(obj) if fc.data_path == "location"]
    times = check_times(1.0, 100.0)
    before = np.array([[fc.evaluate(t) for fc in location] for t in times])
    select_objects(obj)
    assert run_simplify(include_location=True, location_tolerance=1e-3) == {'FINISHED'}
    after = np.array([[fc.evaluate(t) for fc in location] for t in times])
    assert np.linalg.norm(after - before, axis=1).max() <= 1e-3 + 1e-6
    rotation_frames = keys_of(fcurves_of(obj).find("rotation_quaternion", index=0))[0]
    for fc in location:
        assert np.array_equal(keys_of(fc)[0], rotation_frames)  # one set of key frames for all the channels
    assert len(rotation_frames) < 50
    assert any(line.startswith("Location error as played: max") for line in report(ext))


# --------------------------------------------------------------------------------------- undo, new action


def _mocap_rig():
    rig = new_armature("Rig", ("A", "B"))
    frames = np.arange(1.0, 61.0)
    for seed, (name, mode) in enumerate((("A", "QUATERNION"), ("B", "YXZ"))):
        bone = rig.pose.bones[name]
        bone.rotation_mode = mode
        key_channels(bone, mode, frames, channel_values(mode, dense_rotations(frames, seed=seed)), group=name)
    return rig


def _action_state(id_data):
    adt = id_data.animation_data
    slot = adt.action_slot.identifier if HAS_SLOTS and adt.action_slot else None
    return adt.action.name, slot, key_snapshot(id_data)


def test_replace_then_one_undo_restores_the_keys_bit_identical(ext):
    rig = _mocap_rig()
    enter_pose_mode(rig, {"A", "B"})
    before = key_snapshot(rig)
    undo_push()
    assert run_simplify() == {'FINISHED'}
    assert key_snapshot(bpy.data.objects["Rig"]) != before
    assert report(ext)[0].startswith("Simplified 2 rotations")
    undo()
    assert key_snapshot(bpy.data.objects["Rig"]) == before
    assert report(ext) == []


def test_new_action_then_one_undo_restores_the_original_assignment(ext):
    rig = _mocap_rig()
    enter_pose_mode(rig, {"A"})
    actions_before = sorted(a.name for a in bpy.data.actions)
    state_before = _action_state(rig)
    undo_push()
    assert run_simplify(target='NEW_ACTION') == {'FINISHED'}
    rig = bpy.data.objects["Rig"]
    simplified = _action_state(rig)
    assert simplified[0] == f"{state_before[0]}.simplified" and simplified[2] != state_before[2]
    assert simplified[1] == state_before[1]
    original = bpy.data.actions[state_before[0]]
    assert original.use_fake_user
    # The original is untouched: look at it through a temporary user.
    probe = new_object("Probe", "QUATERNION")
    probe.animation_data_create().action = original
    if HAS_SLOTS:
        probe.animation_data.action_slot = original.slots[0]
    assert key_snapshot(probe) == state_before[2]
    assert any(line.startswith("New action") for line in report(ext))
    bpy.data.objects.remove(probe)
    undo()
    rig = bpy.data.objects["Rig"]
    assert _action_state(rig) == state_before
    assert sorted(a.name for a in bpy.data.actions) == actions_before
    assert not bpy.data.actions[state_before[0]].use_fake_user


# --------------------------------------------------------------------------------------- bad input


def test_nothing_selected_cancels(ext):
    with pytest.raises(RuntimeError, match="Nothing selected"):
        run_simplify()
    assert report(ext)[0].startswith("Cancelled: Nothing selected")


def test_bad_input_cancels_with_a_clear_report_and_changes_nothing(ext):
    frames = np.arange(1.0, 21.0)
    zero = new_object("Zero", "QUATERNION")
    values = dense_rotations(frames, seed=1)
    values[7] = 0.0
    key_channels(zero, "QUATERNION", frames, values)
    before = key_snapshot(zero)
    select_objects(zero)
    with pytest.raises(RuntimeError, match="Zero.*zero"):
        run_simplify()
    assert key_snapshot(zero) == before

    nan = new_object("NaN", "XYZ")
    key_channels(nan, "XYZ", frames, channel_values("XYZ", dense_rotations(frames, seed=2)))
    fcurves_of(nan).find("rotation_euler", index=1).keyframe_points[3].co[1] = float("nan")
    before = key_snapshot(nan)
    select_objects(nan, zero)
    with pytest.raises(RuntimeError, match="non-finite"):
        run_simplify()
    assert key_snapshot(nan) == before

    still = new_object("Still", "XYZ")
    select_objects(still)
    with pytest.raises(RuntimeError, match="Nothing to simplify.*Still: no animation"):
        run_simplify()


def test_stepped_keys_are_skipped_with_a_reason(ext):
    frames = np.arange(1.0, 21.0)
    stepped = new_object("Stepped", "XYZ")
    key_channels(stepped, "XYZ", frames, channel_values("XYZ", dense_rotations(frames, seed=1)))
    for fc in curves_of(stepped, "rotation_euler", 3):
        for point in fc.keyframe_points:
            point.interpolation = 'CONSTANT'
    smooth = new_object("Smooth", "XYZ")
    key_channels(smooth, "XYZ", frames, channel_values("XYZ", dense_rotations(frames, seed=2)))
    before = key_snapshot(stepped)
    select_objects(stepped, smooth)
    assert run_simplify() == {'FINISHED'}
    assert key_snapshot(stepped) == before
    assert any(line.startswith("Skipped Stepped:") and "constant" in line for line in report(ext))


# --------------------------------------------------------------------------------------- options and UI


def test_operator_panel_and_command_line_have_the_same_options(ext):
    options = ext.options
    settings_module = ext.rotations.simplify.settings
    specs = options.specs(settings_module.SimplifySettings)
    assert [s.name for s in specs] == ["tolerance", "include_location", "location_tolerance", "target"]
    operator = bpy.ops.manifold_bezier.simplify_rotations.get_rna_type().properties
    group = ext.rotations.simplify.props.MANIFOLD_BEZIER_PG_simplify_rotations.bl_rna.properties
    for properties, skip_save in ((operator, True), (group, False)):
        assert [p.identifier for p in properties if p.identifier not in ("rna_type", "name")] == [s.name for s in specs]
        for spec in specs:
            prop = properties[spec.name]
            assert (prop.name, prop.description, prop.is_skip_save) == (spec.option.label, spec.option.description,
                                                                         skip_save)
            assert prop.default == pytest.approx(spec.default) if spec.type is float else prop.default == spec.default
    assert operator["tolerance"].subtype == 'ANGLE'
    assert operator["tolerance"].default == pytest.approx(math.radians(0.1))
    assert operator["location_tolerance"].subtype == 'DISTANCE'
    assert [i.identifier for i in operator["target"].enum_items] == ["REPLACE", "NEW_ACTION"]
    headless = importlib.import_module(f"{ext.__name__}.headless")
    parser = headless.parser()
    args = parser.parse_args(["simplify-rotations", "in.blend", "-o", "out.blend"])
    assert options.from_arguments(settings_module.SimplifySettings, args) == settings_module.SimplifySettings()
    args = parser.parse_args(["simplify-rotations", "in.blend", "-o", "out.blend", "--tolerance-degrees", "0.5"])
    assert args.tolerance == pytest.approx(math.radians(0.5))
    for panel in ("MANIFOLD_BEZIER_PT_simplify_rotations_graph", "MANIFOLD_BEZIER_PT_simplify_rotations_view3d"):
        assert hasattr(bpy.types, panel)
    op_class = bpy.types.Operator.bl_rna_get_subclass_py("MANIFOLD_BEZIER_OT_simplify_rotations")
    assert {'REGISTER', 'UNDO'} <= op_class.bl_options


def test_scene_settings_are_used_and_explicit_arguments_win(ext):
    frames = np.arange(1.0, 101.0)
    quats = dense_rotations(frames, seed=6)
    counts = {}
    for name, explicit in (("scene", {}), ("explicit", {"tolerance": math.radians(0.05)})):
        obj = new_object(name, "QUATERNION")
        key_channels(obj, "QUATERNION", frames, quats)
        select_objects(obj)
        getattr(bpy.context.scene, ext.rotations.simplify.props.SCENE_PROPERTY).tolerance = math.radians(1.0)
        assert run_simplify(**explicit) == {'FINISHED'}
        counts[name] = len(fcurves_of(obj).find("rotation_quaternion", index=0).keyframe_points)
        assert "tolerance 1°" in report(ext)[1] if name == "scene" else "tolerance 0.05°" in report(ext)[1]
    assert counts["scene"] < counts["explicit"]
