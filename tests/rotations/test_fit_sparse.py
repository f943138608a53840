"""Fit Rotations with Sparse keys (key_style='SPARSE') on the installed extension: the fewest keys that play the
spline within the tolerance, checked on what Blender plays (fcurve.evaluate and mathutils, at every frame and 4
sub-frames per frame) against the spline from the source tree's core; every rotation mode, Interpolate and Smooth,
sign flips, holds, a loop, a lock; the keys do not grow with the tolerance; undo and New Action; bad input cancels
and changes nothing; the panel, the command line and the script keyword."""

import importlib
import math
import sys

import bpy
import mathutils
import numpy as np
import pytest

from blender_testing import ROOT
from rotation_scenes import (
    EULER_ORDERS,
    PROPERTY,
    ROTATION_MODES,
    Recorder,
    angle,
    fcurves_of,
    key_snapshot,
    keyed,
    keys_of,
    new_object,
    played,
    run_fit,
    select_objects,
    smooth_rotations,
    undo,
    undo_push,
    velocity_jump,
)

sys.path.insert(0, str(ROOT))
from blender_manifold_bezier.core import SO3, clamped  # noqa: E402  (the source tree's core: the oracle)

_SO3 = SO3()
TOLERANCE = math.radians(0.1)
#: mathutils works in single precision: an angle measured from its quaternions is good to about 1e-6 rad.
MEASURE = 2e-6
#: The operator's rule for a held pose (rotations.fitting.HOLD_TOLERANCE).
HOLD_TOLERANCE = 1e-5


@pytest.fixture
def ext(factory_reset):
    for name in ("rotations.api", "rotations.operators", "rotations.ui", "rotations.props", "rotations.settings",
                 "rotations.summary", "reports"):
        importlib.import_module(f"{factory_reset.__name__}.{name}")
    return factory_reset


def report(ext):
    return ext.reports.get("manifold_bezier.fit_rotations")


def channel_count(mode):
    return 3 if mode in EULER_ORDERS else 4


def written_keys(obj, mode):
    """(key frames shared by every channel, values (k, channels)) of the owner's rotation F-curves."""
    keys = [keys_of(fcurves_of(obj).find(PROPERTY[mode], index=i)) for i in range(channel_count(mode))]
    for frames, _values in keys[1:]:
        assert np.array_equal(frames, keys[0][0]), "the channels of one owner must share their key frames"
    return keys[0][0], np.stack([values for _frames, values in keys], axis=1)


def check_times(frames):
    """Every frame of the keyed range, 4 sub-frames per frame, and the key frames."""
    frames = np.asarray(frames, dtype=float)
    grid = np.round(np.arange(np.ceil(frames[0] * 5), np.floor(frames[-1] * 5) + 1) / 5.0, 6)
    return np.union1d(grid, frames)


def spline_error(obj, mode, spline, times):
    """The angle (radians) between what Blender plays at ``times`` and the spline."""
    _values, quats = played(obj, PROPERTY[mode], mode, times)
    return angle(quats, spline(times))


def interpolating(quats, frames, tangents="CLAMPED", periodic=False):
    """The spline Fit Rotations interpolates with (clamped tangents, holds kept), from the source tree's core."""
    quats = np.asarray(quats, dtype=float)
    return clamped.key_spline(_SO3, quats[:-1] if periodic else quats, np.asarray(frames, dtype=float),
                              tangents=tangents, hold_tolerance=HOLD_TOLERANCE, periodic=periodic)


def smoothing(quats, frames, cutoff_period):
    """The smoothing spline of Smooth: lam = (cutoff / 2π)⁴ / h, h the mean key spacing (docs/user-guide.md)."""
    frames = np.asarray(frames, dtype=float)
    lam = (cutoff_period / (2.0 * np.pi)) ** 4 / ((frames[-1] - frames[0]) / (len(frames) - 1))
    return clamped.key_spline(_SO3, np.asarray(quats, dtype=float), frames, lam=lam, tangents="CLAMPED",
                              hold_tolerance=0.0)


def capture(count, poses, seed, jitter):
    """(frames 1..count, quaternions): a smooth motion through ``poses`` random poses, keyed every frame with
    ``jitter`` rad of noise (a capture)."""
    frames = np.arange(1.0, count + 1.0)
    clean = smooth_rotations(poses, seed=seed, speed=0.6)
    base = interpolating(clean, np.linspace(1.0, count, poses), tangents="NATURAL")(frames)
    return frames, _SO3.exp(base, np.random.default_rng(seed).normal(scale=jitter, size=(count, 3)))


def sparse_line(lines):
    """(keys before, keys after, max °, RMS °) from the report's Sparse line."""
    line = next(line for line in lines if line.startswith("Sparse keys: "))
    before, after = line.split(": ")[1].split(" on ")[0].split(" → ")
    maximum = float(line.split("max ")[1].split("°")[0])
    rms = float(line.split("RMS ")[1].split("°")[0])
    return int(before), int(after), maximum, rms


# ----------------------------------------------------------------------------------------------- tolerance


@pytest.mark.parametrize("mode", ROTATION_MODES)
def test_every_mode_plays_the_spline_within_the_tolerance(ext, mode):
    frames = np.array([1.0, 9.0, 17.0, 26.0, 33.0, 41.0, 50.0, 58.0, 67.0, 75.0, 84.0, 92.0])
    quats = smooth_rotations(len(frames), seed=ROTATION_MODES.index(mode), speed=0.6)
    obj = keyed("Thing", mode, frames, quats)
    select_objects(obj)
    assert run_fit(key_style='SPARSE', tolerance=TOLERANCE) == {'FINISHED'}
    times = check_times(frames)
    error = spline_error(obj, mode, interpolating(quats, frames), times)
    assert error.max() <= TOLERANCE + MEASURE, (np.degrees(error.max()), times[np.argmax(error)])
    key_frames, _values = written_keys(obj, mode)
    assert set(frames) <= set(key_frames), "an original key frame is not a key"
    assert len(key_frames) < (frames[-1] - frames[0]) / 2, "no fewer keys than a bake every other frame"
    # Whole frames, or half frames where a one-frame segment cannot keep the tolerance (near gimbal lock).
    assert np.all(2.0 * key_frames == np.round(2.0 * key_frames))
    # The report: the keys before and after, and the error as played (it agrees with the measure above).
    before, after, maximum, rms = sparse_line(report(ext))
    assert (before, after) == (len(frames) * channel_count(mode), len(key_frames) * channel_count(mode))
    assert maximum <= np.degrees(TOLERANCE) and 0.0 < rms <= maximum
    assert maximum == pytest.approx(np.degrees(error.max()), abs=2e-4)
    assert report(ext)[0].startswith("Interpolated 1 rotation: wrote") and "Sparse, tolerance 0.1°" in report(ext)[0]


def test_every_original_key_plays_as_keyed(ext):
    """In Interpolate every original key frame stays a key, off the whole frames too, with its own value."""
    frames = np.array([1.0, 7.5, 13.25, 20.0, 31.0, 44.0])
    quats = smooth_rotations(len(frames), seed=7, speed=0.7)
    obj = keyed("Thing", "XYZ", frames, quats)
    before = [keys_of(fcurves_of(obj).find("rotation_euler", index=i)) for i in range(3)]
    select_objects(obj)
    assert run_fit(key_style='SPARSE', tolerance=math.radians(0.5)) == {'FINISHED'}
    key_frames, values = written_keys(obj, "XYZ")
    stored = before[0][0]  # the key frames as stored (float32)
    rows = np.searchsorted(key_frames, stored)
    assert np.array_equal(key_frames[rows], stored)
    for index, (_old_frames, old_values) in enumerate(before):
        assert np.array_equal(values[rows, index], old_values)  # bit for bit
    _v, at_keys = played(obj, "rotation_euler", "XYZ", stored)
    assert angle(at_keys, quats).max() < MEASURE


def test_smooth_plays_the_smoothing_spline_within_the_tolerance(ext):
    """Noisy keys on every frame (a capture): the keys follow the smoothing spline, not the noise, and are few."""
    frames, quats = capture(120, poses=7, seed=5, jitter=0.01)
    obj = keyed("Capture", "QUATERNION", frames, quats)
    select_objects(obj)
    assert run_fit(mode='SMOOTH', cutoff_period=8.0, key_style='SPARSE', tolerance=TOLERANCE) == {'FINISHED'}
    times = check_times(frames)
    error = spline_error(obj, "QUATERNION", smoothing(quats, frames, 8.0), times)
    assert error.max() <= TOLERANCE + MEASURE, np.degrees(error.max())
    key_frames, values = written_keys(obj, "QUATERNION")
    assert len(key_frames) < len(frames) / 3
    assert np.einsum("ij,ij->i", values[1:], values[:-1]).min() > 0.0  # sign-continuous keys
    assert report(ext)[0].startswith("Smoothed (cutoff 8 frames) 1 rotation") and "Sparse" in report(ext)[0]


def test_half_frame_keys_where_euler_channels_swing_near_gimbal_lock(ext):
    """ZXY keys passing close to gimbal lock (the Euler channels turn 5 rad/frame at frame 30): no curve between
    whole-frame keys plays that within 0.1°, so keys go on the half frames there, and only there."""
    frames = np.array([1.0, 9.0, 17.0, 26.0, 33.0, 41.0, 50.0, 58.0, 67.0, 75.0, 84.0, 92.0])
    quats = smooth_rotations(len(frames), seed=ROTATION_MODES.index("ZXY"), speed=0.6)
    obj = keyed("Gimbal", "ZXY", frames, quats)
    select_objects(obj)
    assert run_fit(key_style='SPARSE', tolerance=TOLERANCE) == {'FINISHED'}
    key_frames, _values = written_keys(obj, "ZXY")
    halves = key_frames[key_frames != np.round(key_frames)]
    assert len(halves) and np.all((halves > 26.0) & (halves < 33.0)), key_frames
    times = check_times(frames)
    assert spline_error(obj, "ZXY", interpolating(quats, frames), times).max() <= TOLERANCE + MEASURE
    assert not any("could not keep" in line for line in report(ext))


# ------------------------------------------------------------------------------- flips, holds, loops, locks


@pytest.mark.parametrize("mode", ["QUATERNION", "XYZ", "AXIS_ANGLE"])
def test_sign_flips_and_wraps_play_without_a_flip(ext, mode):
    """Keys stored in representations that do not continue each other (q and -q, an Euler triple turned by 2π, an
    axis-angle with its axis and angle negated) are one rotation each: the keys play the spline, continuously."""
    frames = np.array([1.0, 8.0, 15.0, 22.0, 30.0, 37.0])
    quats = smooth_rotations(len(frames), seed=21, speed=0.5)
    obj = new_object("Flip", mode)
    for number, (frame, q) in enumerate(zip(frames, quats)):
        q = mathutils.Quaternion(q)
        if mode == "QUATERNION":
            obj.rotation_quaternion = -q if number % 2 else q
        elif mode == "XYZ":
            euler = q.to_euler("XYZ")
            obj.rotation_euler = (euler.x + (2.0 * np.pi if number % 2 else 0.0), euler.y, euler.z)
        else:
            axis, angle_ = q.to_axis_angle()
            obj.rotation_axis_angle = (-angle_, -axis.x, -axis.y, -axis.z) if number % 2 else (angle_, *axis)
        obj.keyframe_insert(PROPERTY[mode], frame=float(frame))
    select_objects(obj)
    assert run_fit(key_style='SPARSE', tolerance=TOLERANCE) == {'FINISHED'}
    times = check_times(frames)
    assert spline_error(obj, mode, interpolating(quats, frames), times).max() <= TOLERANCE + MEASURE
    values, _q = played(obj, PROPERTY[mode], mode, times)
    if mode == "QUATERNION":
        assert np.einsum("ij,ij->i", values[1:], values[:-1]).min() > 0.0
    else:  # no channel jumps between check times 0.2 frames apart
        assert np.abs(np.diff(values, axis=0)).max() < 0.5


def test_a_hold_stays_exactly_constant(ext):
    """A held 90° pose plays exactly constant between its keys (two keys, flat handles) and nothing overshoots."""
    obj = new_object("Hold", "XYZ")
    for frame, value in zip((1, 10, 20, 30), np.radians([0.0, 90.0, 90.0, 0.0])):
        obj.rotation_euler = (value, 0.0, 0.0)
        obj.keyframe_insert("rotation_euler", frame=frame)
    select_objects(obj)
    assert run_fit(key_style='SPARSE', tolerance=TOLERANCE) == {'FINISHED'}
    dense = np.arange(1.0, 30.01, 0.05)
    values, _q = played(obj, "rotation_euler", "XYZ", dense)
    held = (dense >= 10.0) & (dense <= 20.0)
    assert np.all(values[held, 0] == np.float32(np.radians(90.0)))
    assert np.abs(values[:, 1:]).max() < 1e-6
    assert np.degrees(values[:, 0]).max() <= 90.0 + 1e-4
    key_frames, _values = written_keys(obj, "XYZ")
    assert not np.any((key_frames > 10.0) & (key_frames < 20.0)), key_frames  # the hold is one segment
    quats = np.array([mathutils.Euler((v, 0.0, 0.0)).to_quaternion() for v in np.radians([0.0, 90.0, 90.0, 0.0])])
    error = spline_error(obj, "XYZ", interpolating(quats, (1, 10, 20, 30)), check_times((1.0, 10.0, 20.0, 30.0)))
    assert error.max() <= TOLERANCE + MEASURE


def test_a_cycles_loop_stays_seamless(ext):
    frames = (1.0, 7.0, 13.0, 19.0, 25.0)
    quats = smooth_rotations(4, seed=3, speed=0.6)
    quats = np.concatenate((quats, quats[:1]))  # the last key closes the loop
    obj = keyed("Loop", "XYZ", frames, quats)
    fcurves_of(obj).find("rotation_euler", index=0).modifiers.new('CYCLES')
    select_objects(obj)
    assert run_fit(key_style='SPARSE', tolerance=TOLERANCE) == {'FINISHED'}
    for index in range(3):  # every channel loops, one period written
        fcurve = fcurves_of(obj).find("rotation_euler", index=index)
        assert [m.type for m in fcurve.modifiers] == ['CYCLES']
        assert keys_of(fcurve)[0][0] == frames[0] and keys_of(fcurve)[0][-1] == frames[-1]
    spline = interpolating(quats, frames, periodic=True)
    assert spline_error(obj, "XYZ", spline, check_times(frames)).max() <= TOLERANCE + MEASURE
    assert velocity_jump(obj, "XYZ", frames[-1]) < 0.01  # C¹ at the seam (the keys share one slope there)
    _v, later = played(obj, "rotation_euler", "XYZ", [frames[-1] + 3.0])
    _v, early = played(obj, "rotation_euler", "XYZ", [frames[0] + 3.0])
    assert angle(later, early).max() < 1e-5
    assert any(line.startswith("Fitted as closed loops") for line in report(ext))


def test_a_locked_channel_is_never_written(ext):
    """A locked F-curve keeps its keys bit for bit; the other channels share their key frames and play, with it,
    what the default bake plays (within the tolerance and that bake's own distance from the spline)."""
    frames = (1.0, 8.0, 15.0, 22.0, 30.0)
    quats = smooth_rotations(5, seed=11, speed=0.5)
    objects = [keyed(name, "XYZ", frames, quats) for name in ("Sparse", "Dense")]
    for obj in objects:
        fcurves_of(obj).find("rotation_euler", index=1).lock = True
    locked_before = key_snapshot(objects[0])[("rotation_euler", 1)]
    select_objects(objects[1])
    assert run_fit() == {'FINISHED'}
    dense_between = float(next(line for line in report(ext) if line.startswith("Max deviation")).split(
        "between the baked keys ")[1].split("°")[0])
    select_objects(objects[0])
    assert run_fit(key_style='SPARSE', tolerance=TOLERANCE) == {'FINISHED'}
    assert key_snapshot(objects[0])[("rotation_euler", 1)] == locked_before
    assert any(line.startswith("Kept Sparse: rotation_euler[1]") for line in report(ext))
    frames_0 = keys_of(fcurves_of(objects[0]).find("rotation_euler", index=0))[0]
    frames_2 = keys_of(fcurves_of(objects[0]).find("rotation_euler", index=2))[0]
    assert np.array_equal(frames_0, frames_2) and len(frames_0) < 20
    times = check_times(frames)
    _v, sparse = played(objects[0], "rotation_euler", "XYZ", times)
    _v, dense = played(objects[1], "rotation_euler", "XYZ", times)
    assert angle(sparse, dense).max() <= TOLERANCE + math.radians(dense_between) + MEASURE
    assert sparse_line(report(ext))[2] <= np.degrees(TOLERANCE)


# ------------------------------------------------------------------------------------------------ key counts


def test_the_key_count_does_not_grow_with_the_tolerance(ext):
    frames, quats = capture(100, poses=9, seed=2, jitter=0.004)
    counts = []
    for number, degrees in enumerate((0.01, 0.03, 0.1, 0.3, 1.0, 3.0)):
        obj = keyed(f"T{number}", "YZX", frames, quats)
        select_objects(obj)
        assert run_fit(mode='SMOOTH', key_style='SPARSE', tolerance=math.radians(degrees)) == {'FINISHED'}
        counts.append(len(written_keys(obj, "YZX")[0]))
        assert sparse_line(report(ext))[2] <= degrees
    assert all(a >= b for a, b in zip(counts, counts[1:])), counts
    assert counts[-1] < counts[0] / 3, counts


# ------------------------------------------------------------------------------------------------ the animator


def test_only_selected_keys_keep_the_keys_and_handles_outside(ext):
    frames = np.array([1.0, 8.0, 15.0, 22.0, 30.0, 37.0, 45.0])
    quats = smooth_rotations(len(frames), seed=13, speed=0.5)
    obj = keyed("Span", "XYZ", frames, quats)
    outside = {}
    for fcurve in fcurves_of(obj):
        for key in fcurve.keyframe_points:
            key.select_control_point = 15.0 <= key.co[0] <= 37.0
        outside[fcurve.array_index] = [(tuple(k.co), tuple(k.handle_left), tuple(k.handle_right))
                                       for k in fcurve.keyframe_points if k.co[0] < 15.0 or k.co[0] > 37.0]
        outside[fcurve.array_index] += [tuple(k.handle_left) for k in fcurve.keyframe_points if k.co[0] == 15.0]
    select_objects(obj)
    assert run_fit(key_style='SPARSE', tolerance=TOLERANCE, only_selected_keys=True) == {'FINISHED'}
    for fcurve in fcurves_of(obj):
        kept = [(tuple(k.co), tuple(k.handle_left), tuple(k.handle_right))
                for k in fcurve.keyframe_points if k.co[0] < 15.0 or k.co[0] > 37.0]
        kept += [tuple(k.handle_left) for k in fcurve.keyframe_points if k.co[0] == 15.0]
        assert kept == outside[fcurve.array_index]
    key_frames, _values = written_keys(obj, "XYZ")
    assert {1.0, 8.0, 15.0, 22.0, 30.0, 37.0, 45.0} <= set(key_frames)


def test_pinned_keys_stay_keys_when_smoothing(ext):
    frames = np.arange(1.0, 61.0)
    rng = np.random.default_rng(3)
    quats = _SO3.exp(smooth_rotations(60, seed=4, speed=0.05), rng.normal(scale=0.01, size=(60, 3)))
    obj = keyed("Pins", "QUATERNION", frames, quats)
    for fcurve in fcurves_of(obj):
        for key in fcurve.keyframe_points:
            if key.co[0] in (17.0, 43.0):
                key.type = 'EXTREME'
    select_objects(obj)
    assert run_fit(mode='SMOOTH', pin_key_type='EXTREME', key_style='SPARSE', tolerance=math.radians(0.5)) == \
        {'FINISHED'}
    key_frames, _values = written_keys(obj, "QUATERNION")
    assert {17.0, 43.0} <= set(key_frames) and len(key_frames) < 30
    _v, at_pins = played(obj, "rotation_quaternion", "QUATERNION", [17.0, 43.0])
    assert angle(at_pins, quats[[16, 42]]).max() < MEASURE


# ------------------------------------------------------------------------------------- undo and new action


def test_replace_then_one_undo_restores_the_keys_bit_identical(ext):
    obj = keyed("Thing", "YXZ", (1.0, 9.0, 20.0, 31.0, 40.0), smooth_rotations(5, seed=17, speed=0.6))
    select_objects(obj)
    before = key_snapshot(obj)
    undo_push()
    assert run_fit(key_style='SPARSE', tolerance=TOLERANCE) == {'FINISHED'}
    assert key_snapshot(bpy.data.objects["Thing"]) != before
    undo()
    assert key_snapshot(bpy.data.objects["Thing"]) == before
    assert report(ext) == []


def test_new_action_keeps_the_original_untouched(ext):
    obj = keyed("Thing", "AXIS_ANGLE", (1.0, 9.0, 20.0, 31.0, 40.0), smooth_rotations(5, seed=19, speed=0.6))
    original_name = obj.animation_data.action.name
    before = key_snapshot(obj)
    actions_before = sorted(a.name for a in bpy.data.actions)
    select_objects(obj)
    undo_push()
    assert run_fit(key_style='SPARSE', tolerance=TOLERANCE, target='NEW_ACTION') == {'FINISHED'}
    assert obj.animation_data.action.name == f"{original_name}.interpolated"
    assert bpy.data.actions[original_name].use_fake_user
    assert len(written_keys(obj, "AXIS_ANGLE")[0]) >= 5 and key_snapshot(obj) != before
    probe = new_object("Probe", "AXIS_ANGLE")
    probe.animation_data_create().action = bpy.data.actions[original_name]
    if bpy.app.version >= (4, 4, 0):
        probe.animation_data.action_slot = bpy.data.actions[original_name].slots[0]
    assert key_snapshot(probe) == before
    undo()
    assert bpy.data.objects["Thing"].animation_data.action.name == original_name
    assert sorted(a.name for a in bpy.data.actions) == actions_before
    assert not bpy.data.actions[original_name].use_fake_user
    assert key_snapshot(bpy.data.objects["Thing"]) == before


# ------------------------------------------------------------------------------------------------- bad input


def _state():
    return ({obj.name: key_snapshot(obj) for obj in bpy.data.objects}, sorted(a.name for a in bpy.data.actions),
            [a.use_fake_user for a in bpy.data.actions])


def test_bad_input_cancels_with_a_clear_report_and_changes_nothing(ext):
    obj = keyed("Thing", "XYZ", (1.0, 9.0, 20.0, 31.0), smooth_rotations(4, seed=23, speed=0.6))
    select_objects(obj)
    before = _state()
    api = ext.rotations.api
    for kwargs, message in (
        (dict(tolerance=0.0), "the tolerance must be a positive angle, got 0.0"),
        (dict(tolerance=-0.01), "the tolerance must be a positive angle, got -0.01"),
        (dict(tolerance=math.nan), "the tolerance must be a positive angle, got nan"),
        (dict(tolerance="0.1"), "tolerance must be a number"),
        (dict(tolerance=math.radians(60.0)), "tolerance must be at most"),
        (dict(include_location=True), "Sparse keys are fitted within an angle: they cannot include the location"),
        (dict(source="VISUAL"), "Sparse keys need the rotation keys as the source"),
    ):
        with pytest.raises(api.FitError, match=message):
            api.fit_rotations([obj], key_style="SPARSE", **kwargs)
        assert _state() == before, kwargs
    # The operator: cancelled, the reason in the status bar and the panel, nothing changed.
    with pytest.raises(RuntimeError, match="cannot include the location"):
        run_fit(key_style='SPARSE', include_location=True)
    assert report(ext)[0].startswith("Cancelled: Sparse keys are fitted within an angle")
    assert _state() == before
    # Other key styles ignore the tolerance.
    assert run_fit(key_style='SPLINE', tolerance=math.radians(0.5)) == {'FINISHED'}


# ------------------------------------------------------------------------------ panel, command line, scripts


def test_the_panel_shows_the_tolerance_only_for_sparse_keys(ext):
    settings = getattr(bpy.context.scene, ext.rotations.props.SCENE_PROPERTY)
    drawn = {}
    for style in ("SPLINE", "SPARSE", "LINEAR"):
        settings.key_style = style
        log = []
        ext.rotations.operators.draw_fit_rotation_settings(Recorder(log), settings, bpy.context.scene)
        drawn[style] = [a[1] for name, a, _k in log if name == "prop"]
    assert "tolerance" in drawn["SPARSE"] and drawn["SPARSE"].index("tolerance") == \
        drawn["SPARSE"].index("key_style") + 1
    assert "tolerance" not in drawn["SPLINE"] and "tolerance" not in drawn["LINEAR"]
    # The panel's setting is the operator's default: degrees in the UI, radians in Python.
    settings.key_style, settings.tolerance = 'SPARSE', math.radians(0.25)
    obj = keyed("Thing", "XYZ", (1.0, 9.0, 20.0, 31.0), smooth_rotations(4, seed=29, speed=0.6))
    select_objects(obj)
    assert run_fit() == {'FINISHED'}
    assert "Sparse, tolerance 0.25°" in report(ext)[0]


def test_the_script_keyword(ext):
    obj = keyed("Thing", "ZYX", (1.0, 9.0, 20.0, 31.0, 40.0), smooth_rotations(5, seed=31, speed=0.6))
    summary = ext.rotations.api.fit_rotations([obj], key_style="SPARSE", tolerance=math.radians(0.05))
    lines = summary.lines()
    assert lines[0].startswith("Interpolated 1 rotation") and "tolerance 0.05°" in lines[0]
    assert sparse_line(lines)[2] <= 0.05
    assert summary.rows()[1][2] == str(len(written_keys(obj, "ZYX")[0]))


def test_the_command_line_flag(factory_reset, tmp_path, capsys):
    obj = keyed("Cube", "XZY", (1.0, 5.0, 12.0, 20.0, 33.0), smooth_rotations(5, seed=37, speed=0.6))
    del obj
    source, out = tmp_path / "in.blend", tmp_path / "out.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(source))
    code = factory_reset.headless.main(["fit-rotations", str(source), "-o", str(out), "--key-style", "sparse",
                                        "--tolerance", str(math.radians(0.02))])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "Sparse, tolerance 0.02°" in captured.out
    bpy.ops.wm.open_mainfile(filepath=str(out), load_ui=False)
    cube = bpy.data.objects["Cube"]
    assert {1.0, 5.0, 12.0, 20.0, 33.0} <= set(written_keys(cube, "XZY")[0])
    code = factory_reset.headless.main(["fit-rotations", str(source), "-o", str(tmp_path / "bad.blend"),
                                        "--key-style", "sparse", "--tolerance", "0"])
    captured = capsys.readouterr()
    assert code != 0 and "the tolerance must be a positive angle" in captured.err
    assert not (tmp_path / "bad.blend").exists()
