"""Fit Rotations the way animators work (issue 10), on the installed extension, checked on what Blender plays:
keys off the bake grid, the report measured on the written F-curves, holds, clamped tangents, loops, locks, gimbal
lock, only the selected keys, pinned keys, a visual source, the menus, the poll and translation-ready strings.

What Blender plays is read back with ``fcurve.evaluate`` (modifiers included) and mathutils; the expected splines
come from the source tree's core."""

import importlib
import sys

import bpy
import mathutils
import numpy as np
import pytest

from blender_testing import ROOT
from clamped_oracle import one_d_clamped
from rotation_scenes import (
    EULER_ORDERS,
    PROPERTY,
    Recorder,
    angle,
    enter_pose_mode,
    fcurves_of,
    key_rotation,
    key_snapshot,
    keyed,
    keys_of,
    new_armature,
    new_object,
    played,
    quaternion_of,
    report_degrees,
    run_fit,
    select_objects,
    smooth_rotations,
    velocity_jump,
)

sys.path.insert(0, str(ROOT))
from blender_manifold_bezier.core import SO3, clamped  # noqa: E402  (the source tree's core)

_SO3 = SO3()


@pytest.fixture
def ext(factory_reset):
    for name in ("rotations.fitting", "rotations.operators", "rotations.ui", "rotations.props", "rotations.api",
                 "rotations.summary", "reports"):
        importlib.import_module(f"{factory_reset.__name__}.{name}")
    return factory_reset


def report(ext):
    return ext.reports.get("manifold_bezier.fit_rotations")


def euler_about_x(frames, angles, mode="XYZ", name="Thing"):
    obj = new_object(name, mode)
    for frame, value in zip(frames, angles):
        obj.rotation_euler = (value, 0.0, 0.0)
        obj.keyframe_insert("rotation_euler", frame=frame)
    return obj


# ------------------------------------------------------------------------------- 1. played == measured


@pytest.mark.parametrize("frames, step", [((1.0, 10.0, 20.0, 31.0), 2.0), ((1.0, 10.0, 20.0, 31.0), 3.0),
                                          ((1.0, 7.5, 13.3, 20.0), 1.0)])
def test_every_key_is_baked_and_played_exactly(ext, frames, step):
    """Keys off the step grid are baked on their own frames: Blender plays every key as keyed (issue: 0.59-1.36°
    off at frames 10 and 20 with steps 2 and 3, 0.23° at 7.5 and 13.3 with step 1)."""
    quats = smooth_rotations(len(frames), seed=int(step * 10), speed=0.8)
    obj = keyed("Thing", "XYZ", frames, quats)
    before = [keys_of(fc) for fc in sorted(fcurves_of(obj), key=lambda fc: fc.array_index)]
    select_objects(obj)
    assert run_fit(step=step) == {'FINISHED'}
    stored = np.array([keys_of(fc)[0][0] for fc in fcurves_of(obj)])
    key_frames = before[0][0]  # float32 frames, as stored
    baked = keys_of(fcurves_of(obj).find("rotation_euler", index=0))[0]
    assert set(key_frames) <= set(baked), "a key frame was not baked"
    _values, at_keys = played(obj, "rotation_euler", "XYZ", key_frames)
    assert angle(at_keys, quats).max() < 2e-6
    # The baked value on a key's frame is the key's own value, bit for bit.
    for index, (old_frames, old_values) in enumerate(before):
        new_frames, new_values = keys_of(fcurves_of(obj).find("rotation_euler", index=index))
        rows = np.searchsorted(new_frames, old_frames)
        assert np.array_equal(new_values[rows], old_values)
    assert report_degrees(report(ext))[0] < 1e-4
    assert stored.size
    # What the report calls the deviation at the keys is what is played there.
    assert report_degrees(report(ext))[0] == pytest.approx(np.degrees(angle(at_keys, quats).max()), abs=1e-4)


def _check_points(ext, frames, style):
    fitting = ext.rotations.fitting
    return fitting.between_times(frames, fitting.between_budget(style))[0]


@pytest.mark.parametrize("style", ["AUTO_CLAMPED", "SPLINE", "LINEAR"])
def test_the_report_measures_what_blender_plays(ext, style):
    """The report's deviations are those of the written F-curves as Blender evaluates them: at the keys, and between
    the baked keys against the spline."""
    frames = (1.0, 11.0, 21.0, 31.0, 41.0)
    quats = smooth_rotations(len(frames), seed=5, speed=0.5)
    obj = keyed("Thing", "ZXY", frames, quats)
    select_objects(obj)
    assert run_fit(key_style=style, step=2.0) == {'FINISHED'}
    at_keys, between = report_degrees(report(ext))
    baked = keys_of(fcurves_of(obj).find("rotation_euler", index=0))[0]
    check = _check_points(ext, baked, style)
    spline = clamped.key_spline(_SO3, quats, np.array(frames), tangents="CLAMPED", hold_tolerance=1e-5)
    _values, between_played = played(obj, "rotation_euler", "ZXY", check)
    measured = np.degrees(angle(between_played, spline(check)).max())
    assert between == pytest.approx(measured, rel=1e-3, abs=1e-4)
    _values, keys_played = played(obj, "rotation_euler", "ZXY", frames)
    assert at_keys == pytest.approx(np.degrees(angle(keys_played, quats).max()), rel=1e-2, abs=1e-4)
    if style == "AUTO_CLAMPED":
        assert between > 0.05  # Blender's own handles drift from the spline, and the report says so
    elif style == "SPLINE":
        assert between < 0.01
        # Densely too: the spline handles follow the spline between the baked keys.
        dense = np.arange(frames[0], frames[-1], 0.1)
        _values, dense_played = played(obj, "rotation_euler", "ZXY", dense)
        assert np.degrees(angle(dense_played, spline(dense)).max()) < 0.01


def test_the_default_key_style_follows_the_spline(ext):
    assert ext.rotations.settings.FitSettings().key_style == "SPLINE"
    frames = (1.0, 6.0, 14.0, 20.0, 31.0)
    quats = smooth_rotations(len(frames), seed=9, speed=0.7)
    obj = keyed("Thing", "QUATERNION", frames, quats)
    select_objects(obj)
    assert run_fit() == {'FINISHED'}
    spline = clamped.key_spline(_SO3, quats, np.array(frames), tangents="CLAMPED", hold_tolerance=1e-5)
    dense = np.arange(1.0, 31.0, 0.05)
    _values, q = played(obj, "rotation_quaternion", "QUATERNION", dense)
    assert np.degrees(angle(q, spline(dense)).max()) < 1e-3
    assert report_degrees(report(ext))[1] < 1e-3


# --------------------------------------------------------------------------- 2. holds and overshoot


@pytest.mark.parametrize("tangents", ["CLAMPED", "NATURAL"])
def test_a_hold_stays_exactly_constant(ext, tangents):
    """Two equal keys (a held 90° pose) play exactly constant between them and nothing goes past 90° (issue: it
    overshot to 104.6°)."""
    obj = euler_about_x((1, 10, 20, 30), np.radians([0.0, 90.0, 90.0, 0.0]))
    select_objects(obj)
    assert run_fit(tangents=tangents) == {'FINISHED'}
    dense = np.arange(1.0, 30.01, 0.1)
    values, _q = played(obj, "rotation_euler", "XYZ", dense)
    held = (dense >= 10.0) & (dense <= 20.0)
    assert np.all(values[held, 0] == np.float32(np.radians(90.0)))
    assert np.abs(values[:, 1:]).max() < 1e-6
    assert np.degrees(values[:, 0]).max() <= 90.0 + 1e-4


def test_clamped_follows_the_1d_rule_on_single_axis_keys(ext):
    frames = np.array([1.0, 4.0, 6.0, 11.0, 15.0, 22.0, 25.0, 30.0])
    angles = np.array([0.0, 1.0, 1.3, 0.4, 0.4, 1.5, 0.2, 0.3]).astype(np.float32).astype(float)
    obj = euler_about_x(frames, angles)
    select_objects(obj)
    assert run_fit(step=0.5) == {'FINISHED'}
    baked_frames, x = keys_of(fcurves_of(obj).find("rotation_euler", index=0))
    assert np.abs(x - one_d_clamped(frames, angles)(baked_frames)).max() < 2e-6
    for index in (1, 2):
        assert np.abs(keys_of(fcurves_of(obj).find("rotation_euler", index=index))[1]).max() < 1e-6
    # Monotone between monotone keys, within the neighbouring keys at an extremum, as played.
    dense = np.arange(1.0, 30.0, 0.05)
    values, _q = played(obj, "rotation_euler", "XYZ", dense)
    for a, b, ya, yb in zip(frames[:-1], frames[1:], angles[:-1], angles[1:]):
        inside = values[(dense >= a) & (dense <= b), 0]
        assert inside.min() >= min(ya, yb) - 1e-6 and inside.max() <= max(ya, yb) + 1e-6


def _overshoot(quats, frames, dense, played_quats):
    worst = 0.0
    for i in range(len(frames) - 1):
        inside = (dense >= frames[i]) & (dense <= frames[i + 1])
        d = _SO3.dist(quats[i], quats[i + 1])
        worst = max(worst, angle(played_quats[inside], quats[i]).max() - d,
                    angle(played_quats[inside], quats[i + 1]).max() - d)
    return worst


def test_clamped_never_overshoots_general_rotations(ext):
    """On general rotations no segment goes farther from either of its keys than the keys are from each other;
    the natural spline does, on the same keys."""
    rng = np.random.default_rng(2)  # a walk that turns back on itself (core/test_clamped.py, seed 2)
    frames = np.cumsum(rng.uniform(0.5, 3.0, 12)) * 4.0
    quats = _SO3.exp(np.array([1.0, 0, 0, 0]), np.cumsum(rng.normal(scale=0.45, size=(12, 3)), axis=0))
    dense = np.arange(frames[0], frames[-1], 0.1)
    results = {}
    for tangents in ("NATURAL", "CLAMPED"):
        obj = keyed(f"T{tangents}", "QUATERNION", frames, quats)
        select_objects(obj)
        assert run_fit(tangents=tangents) == {'FINISHED'}
        _values, q = played(obj, "rotation_quaternion", "QUATERNION", dense)
        results[tangents] = _overshoot(quats, frames, dense, q)
    assert results["CLAMPED"] < 1e-5
    assert results["NATURAL"] > 1e-3


# ---------------------------------------------------------------------------------------------- 3. loops


def _looping_object(mode="XYZ", modifier_on=(0,)):
    frames = (1.0, 7.0, 13.0, 19.0, 25.0)
    quats = smooth_rotations(4, seed=3, speed=0.6)
    quats = np.concatenate((quats, quats[:1]))  # the last key closes the loop
    obj = keyed("Loop", mode, frames, quats)
    for index in modifier_on:
        fcurves_of(obj).find(PROPERTY[mode], index=index).modifiers.new('CYCLES')
    return obj, frames, quats


def test_a_cycles_modifier_makes_a_seamless_loop(ext):
    obj, frames, quats = _looping_object()
    select_objects(obj)
    assert run_fit(step=1.0) == {'FINISHED'}
    # One period baked, the modifier kept, and every rotation channel loops.
    for index in range(3):
        fc = fcurves_of(obj).find("rotation_euler", index=index)
        assert [m.type for m in fc.modifiers] == ['CYCLES']
        baked = keys_of(fc)[0]
        assert baked[0] == frames[0] and baked[-1] == frames[-1]
    # C¹ at the seam: the velocity does not jump there more than across an interior key (issue: 13.5°/frame
    # against 2.5 at the interior keys).
    seam = velocity_jump(obj, "XYZ", frames[-1])
    interior = max(velocity_jump(obj, "XYZ", f) for f in frames[1:-1])
    assert seam < 0.01 and seam <= 2.0 * interior
    # The loop plays on past the last key as it started.
    _v, later = played(obj, "rotation_euler", "XYZ", [frames[-1] + 3.0])
    _v, early = played(obj, "rotation_euler", "XYZ", [frames[0] + 3.0])
    assert angle(later, early).max() < 1e-5
    assert any(line.startswith("Fitted as closed loops") and "Loop" in line for line in report(ext))
    spline = clamped.key_spline(_SO3, quats[:-1], np.array(frames), tangents="CLAMPED", hold_tolerance=1e-5,
                                periodic=True)
    on_frames = np.arange(frames[0], frames[-1] + 0.5)
    _v, q = played(obj, "rotation_euler", "XYZ", on_frames)
    assert np.degrees(angle(q, spline(on_frames)).max()) < 1e-4
    between = np.arange(frames[0], frames[-1], 0.25)
    _v, q = played(obj, "rotation_euler", "XYZ", between)
    assert np.degrees(angle(q, spline(between)).max()) < 0.05


def test_cyclic_never_and_always(ext):
    obj, frames, _quats = _looping_object()
    select_objects(obj)
    assert run_fit(cyclic='NEVER') == {'FINISHED'}
    assert not any(line.startswith("Fitted as closed loops") for line in report(ext))
    assert velocity_jump(obj, "XYZ", frames[-1]) > 0.03  # open: the Cycles modifier shows the seam
    plain, frames, _quats = _looping_object(modifier_on=())
    plain.name = "Plain"
    select_objects(plain)
    assert run_fit(cyclic='ALWAYS') == {'FINISHED'}
    assert any(line.startswith("Fitted as closed loops") for line in report(ext))
    # No modifier is added where there was none; the loop closes C¹ on its own frames.
    assert all(len(fc.modifiers) == 0 for fc in fcurves_of(plain))
    first = keys_of(fcurves_of(plain).find("rotation_euler", index=0))[1]
    assert first[0] == first[-1]


# ---------------------------------------------------------------------------------------------- 4. locks


def test_locked_fcurves_are_never_written(ext):
    frames = (1.0, 8.0, 15.0, 22.0)
    quats = smooth_rotations(4, seed=11, speed=0.5)
    obj = keyed("Thing", "YZX", frames, quats)
    locked = fcurves_of(obj).find("rotation_euler", index=1)
    locked.lock = True
    before = key_snapshot(obj)
    select_objects(obj)
    assert run_fit() == {'FINISHED'}
    after = key_snapshot(obj)
    assert after[("rotation_euler", 1)] == before[("rotation_euler", 1)]
    assert after[("rotation_euler", 0)] != before[("rotation_euler", 0)]
    _v, q = played(obj, "rotation_euler", "YZX", frames)
    assert angle(q, quats).max() < 2e-6
    assert any(line == "Kept Thing: rotation_euler[1] (F-curve locked), not written" for line in report(ext))


def test_lock_rotation_axes_keep_their_keyed_values(ext):
    """A bone's lock_rotation Y axis keeps its keyed values; the free angles give the rotation nearest to the
    spline, so the keys themselves are met exactly."""
    rig = new_armature("Rig", ("Arm",))
    bone = rig.pose.bones["Arm"]
    bone.rotation_mode = "XZY"
    frames = (1.0, 9.0, 17.0, 25.0)
    eulers = np.array([(0.1, 0.3, -0.2), (0.6, 0.3, 0.4), (-0.2, 0.3, 0.9), (0.4, 0.3, 0.1)])
    for frame, e in zip(frames, eulers):
        bone.rotation_euler = e
        bone.keyframe_insert("rotation_euler", frame=frame)
    bone.lock_rotation[1] = True
    path = bone.path_from_id("rotation_euler")
    before = key_snapshot(rig)
    enter_pose_mode(rig, {"Arm"})
    assert run_fit(step=0.5) == {'FINISHED'}
    after = key_snapshot(rig)
    assert after[(path, 1)] == before[(path, 1)]
    assert after[(path, 0)] != before[(path, 0)]
    quats = np.array([quaternion_of("XZY", e) for e in eulers])
    _v, at_keys = played(rig, path, "XZY", frames)
    assert angle(at_keys, quats).max() < 2e-6
    # Between the keys: nearest to the spline with Y as keyed (no other x, z gets closer).
    spline = clamped.key_spline(_SO3, quats, np.array(frames), tangents="CLAMPED", hold_tolerance=1e-5)
    for frame in (4.5, 12.0, 20.5):
        values, q = played(rig, path, "XZY", [frame])
        target = spline(np.array([frame]))
        best = angle(q, target)[0]
        for dx, dz in ((1e-3, 0), (-1e-3, 0), (0, 1e-3), (0, -1e-3)):
            other = quaternion_of("XZY", values[0] + np.array([dx, 0.0, dz]))
            assert angle(other[None], target)[0] >= best - 1e-7
    assert any("rotation_euler[1] (lock_rotation Y)" in line for line in report(ext))


def test_a_locked_quaternion_channel_skips_the_owner(ext):
    obj = keyed("Quat", "QUATERNION", (1.0, 5.0, 9.0), smooth_rotations(3, seed=2))
    other = keyed("Other", "QUATERNION", (1.0, 5.0, 9.0), smooth_rotations(3, seed=3))
    fcurves_of(obj).find("rotation_quaternion", index=2).lock = True
    before = key_snapshot(obj)
    select_objects(obj, other)
    assert run_fit() == {'FINISHED'}
    assert key_snapshot(obj) == before
    assert any(line.startswith("Skipped Quat: rotation_quaternion[2] is locked") for line in report(ext))


# --------------------------------------------------------------------------------------------- 7. gimbal


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_keys_at_exactly_90_degrees_play_without_a_spike(ext, order):
    """Middle angle keyed at exactly ±90° (float32: cos 90° is 4.4e-8): no one-frame spike at those keys (issue:
    1.2-2.7 rad), in all six orders, and the keys play as keyed."""
    i, j, k = ("XYZ".index(axis) for axis in order)
    frames = (1.0, 10.0, 20.0, 30.0, 40.0)
    eulers = np.zeros((5, 3))
    eulers[:, i] = (0.2, 0.5, -0.3, 0.1, 0.3)
    eulers[:, k] = (0.1, -0.4, 0.6, 0.2, 0.0)
    eulers[:, j] = (0.3, np.pi / 2, 0.5, -np.pi / 2, 0.2)
    obj = new_object("Gimbal", order)
    for frame, e in zip(frames, eulers):
        obj.rotation_euler = e
        obj.keyframe_insert("rotation_euler", frame=frame)
    select_objects(obj)
    assert run_fit(key_style='LINEAR') == {'FINISHED'}
    values = np.stack([keys_of(fcurves_of(obj).find("rotation_euler", index=c))[1] for c in range(3)], axis=1)
    for key_frame in (10, 30):
        row = key_frame - 1
        spike = (np.abs(values[row] - values[row - 1]) + np.abs(values[row + 1] - values[row])
                 - np.abs(values[row + 1] - values[row - 1]))
        assert spike.max() < 0.1, (key_frame, values[row - 1:row + 2])
    quats = np.array([quaternion_of(order, e.astype(np.float32)) for e in eulers])
    _v, at_keys = played(obj, "rotation_euler", order, frames)
    assert angle(at_keys, quats).max() < 1e-5


# ------------------------------------------------------------------------------ 5. selection and pins


def _span_scene():
    frames = np.arange(1.0, 42.0, 4.0)
    obj = keyed("Thing", "XYZ", frames, smooth_rotations(len(frames), seed=21, speed=0.35))
    for fc in fcurves_of(obj):
        for point in fc.keyframe_points:
            point.select_control_point = 13.0 <= point.co[0] <= 25.0
            point.select_left_handle = point.select_right_handle = False
    return obj, frames


def test_only_selected_keys_replace_their_span_and_join_c1(ext):
    obj, frames = _span_scene()
    before = {(fc.data_path, fc.array_index): keys_of(fc) for fc in fcurves_of(obj)}
    outside = np.r_[np.arange(1.0, 12.95, 0.1), np.arange(25.05, 41.0, 0.1)]
    values_before, _q = played(obj, "rotation_euler", "XYZ", outside)
    slopes_before = [_one_sided_slopes(obj, 13.0, -1), _one_sided_slopes(obj, 25.0, 1)]
    select_objects(obj)
    assert run_fit(only_selected_keys=True) == {'FINISHED'}
    for fc in fcurves_of(obj):
        old_frames, old_values = before[(fc.data_path, fc.array_index)]
        new_frames, new_values = keys_of(fc)
        keep = (old_frames < 13.0) | (old_frames > 25.0)
        kept = (new_frames < 13.0) | (new_frames > 25.0)
        assert np.array_equal(new_frames[kept], old_frames[keep]) and np.array_equal(new_values[kept], old_values[keep])
        inside = new_frames[~kept]
        assert np.array_equal(inside, np.arange(13.0, 25.5, 1.0))  # the span, baked every frame
        # The keys at the span's ends keep their values.
        for end in (13.0, 25.0):
            assert new_values[new_frames == end][0] == old_values[old_frames == end][0]
    # Outside nothing changes, as played.
    values_after, _q = played(obj, "rotation_euler", "XYZ", outside)
    assert np.abs(values_after - values_before).max() < 1e-6
    # C¹ at the ends: the fit starts with the untouched animation's velocity.
    assert np.abs(_one_sided_slopes(obj, 13.0, 1) - slopes_before[0]).max() < 2e-3
    assert np.abs(_one_sided_slopes(obj, 25.0, -1) - slopes_before[1]).max() < 2e-3


def _one_sided_slopes(obj, frame, side, h=1e-3):
    values, _q = played(obj, "rotation_euler", "XYZ", [frame, frame + side * h])
    return (values[1] - values[0]) / (side * h)


def test_only_selected_keys_from_the_dope_sheet(ext):
    """Keys selected with the Dope Sheet's own tools (select right of the current frame) are the span."""
    frames = np.arange(1.0, 30.0, 4.0)
    obj = keyed("Thing", "QUATERNION", frames, smooth_rotations(len(frames), seed=8, speed=0.3))
    select_objects(obj)
    window = bpy.context.window_manager.windows[0]
    area = window.screen.areas[0]
    area.type = 'DOPESHEET_EDITOR'
    region = next(r for r in area.regions if r.type == 'WINDOW')
    bpy.context.scene.frame_set(16)
    with bpy.context.temp_override(window=window, area=area, region=region):
        assert bpy.ops.action.select_all(action='DESELECT') == {'FINISHED'}
        assert bpy.ops.action.select_leftright(mode='RIGHT', extend=False) == {'FINISHED'}
    before = {(fc.data_path, fc.array_index): keys_of(fc) for fc in fcurves_of(obj)}
    assert run_fit(only_selected_keys=True) == {'FINISHED'}
    for fc in fcurves_of(obj):
        old_frames, old_values = before[(fc.data_path, fc.array_index)]
        new_frames, new_values = keys_of(fc)
        assert np.array_equal(new_frames[new_frames < 17.0], old_frames[old_frames < 17.0])
        assert np.array_equal(new_values[new_frames < 17.0], old_values[old_frames < 17.0])
        assert np.array_equal(new_frames[new_frames >= 17.0], np.arange(17.0, 29.5, 1.0))


def test_an_owner_without_selected_keys_is_skipped(ext):
    obj, _frames = _span_scene()
    other = keyed("Other", "XYZ", (1.0, 5.0, 9.0), smooth_rotations(3, seed=1))
    for fc in fcurves_of(other):
        for point in fc.keyframe_points:
            point.select_control_point = False
    select_objects(obj, other)
    before = key_snapshot(other)
    assert run_fit(only_selected_keys=True) == {'FINISHED'}
    assert key_snapshot(other) == before
    assert any(line.startswith("Skipped Other: no selected keys") for line in report(ext))


def test_blend_in_and_out_ease_from_the_original(ext):
    obj, _frames = _span_scene()
    fine = np.arange(13.0, 25.01, 0.5)
    original, _q = played(obj, "rotation_euler", "XYZ", fine)
    select_objects(obj)
    assert run_fit(only_selected_keys=True, mode='SMOOTH', cutoff_period=12.0, step=0.5) == {'FINISHED'}
    smoothed, _q = played(obj, "rotation_euler", "XYZ", fine)
    obj2, _frames = _span_scene()
    obj2.name = "Blended"
    select_objects(obj2)
    assert run_fit(only_selected_keys=True, mode='SMOOTH', cutoff_period=12.0, step=0.5, blend_in=4.0,
                   blend_out=4.0) == {'FINISHED'}
    blended, _q = played(obj2, "rotation_euler", "XYZ", fine)
    s = np.clip(np.minimum(fine - 13.0, 25.0 - fine) / 4.0, 0.0, 1.0)
    weight = s * s * (3 - 2 * s)
    expected = (1 - weight[:, None]) * original + weight[:, None] * smoothed
    assert np.abs(blended - expected).max() < 1e-4
    assert np.abs(blended[0] - original[0]).max() < 1e-6 and np.abs(blended[-1] - original[-1]).max() < 1e-6
    assert np.abs(smoothed - original).max() > 1e-3  # the smoothing did something to blend


def test_pinned_key_types_are_interpolated_when_smoothing(ext):
    rng = np.random.default_rng(2)
    frames = np.arange(1.0, 61.0)
    clean = smooth_rotations(60, seed=6, speed=0.05)
    noisy = np.array([np.array(mathutils.Quaternion(q) @ mathutils.Quaternion(
        mathutils.Vector(rng.normal(size=3)).normalized(), 0.03)) for q in clean])
    obj = keyed("Mocap", "QUATERNION", frames, noisy)
    pinned = [9, 30, 31, 50]
    for fc in fcurves_of(obj):
        for index in pinned:
            fc.keyframe_points[index].type = 'EXTREME'
    select_objects(obj)
    assert run_fit(mode='SMOOTH', cutoff_period=10.0, pin_key_type='EXTREME') == {'FINISHED'}
    _v, q = played(obj, "rotation_quaternion", "QUATERNION", frames)
    deviation = angle(q, noisy)
    assert deviation[pinned].max() < 2e-6
    assert np.delete(deviation, pinned).max() > 5e-3


# ------------------------------------------------------------------------------------- 6. visual source


def test_visual_source_bakes_a_copy_rotation_constraint(ext):
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 20
    leader = keyed("Leader", "XYZ", (1.0, 8.0, 14.0, 20.0), smooth_rotations(4, seed=13, speed=0.6))
    follower = new_object("Follower", "QUATERNION")
    constraint = follower.constraints.new('COPY_ROTATION')
    constraint.target = leader
    select_objects(follower)
    progress = []
    api = ext.rotations.api
    summary = api.fit_rotations([follower], source="VISUAL", scene=scene,
                                progress=lambda done, total: progress.append((done, total)))
    assert (20, 20) in progress  # the frames, one by one
    frames, _values = keys_of(fcurves_of(follower).find("rotation_quaternion", index=0))
    assert np.array_equal(frames, np.arange(1.0, 21.0))
    _v, baked = played(follower, "rotation_quaternion", "QUATERNION", frames)
    _v, expected = played(leader, "rotation_euler", "XYZ", frames)
    assert angle(baked, expected).max() < 2e-6
    assert any("constraints still act" in line for line in summary.lines())
    constraint.mute = True  # the keys alone play what the constraint made
    scene.frame_set(7)
    assert angle(np.array(follower.matrix_world.to_quaternion()), expected[6]) < 2e-6


def test_visual_source_reads_an_nla_strip_with_offset_and_scale(ext):
    scene = bpy.context.scene
    obj = keyed("Dancer", "ZXY", (1.0, 6.0, 11.0), smooth_rotations(3, seed=17, speed=0.5))
    action = obj.animation_data.action
    track = obj.animation_data.nla_tracks.new()
    strip = track.strips.new("Dance", 1, action)
    strip.frame_start_ui = 11.0  # offset by 10 frames
    strip.scale = 2.0  # and twice as slow: frames 11..31
    obj.animation_data.action = None
    frames = np.arange(float(strip.frame_start), float(strip.frame_end) + 0.5)
    expected = []
    for frame in frames:
        scene.frame_set(int(frame))
        expected.append(np.array(obj.matrix_world.to_quaternion()))
    select_objects(obj)
    assert run_fit(source='VISUAL') == {'FINISHED'}
    assert obj.animation_data.action is not None and obj.animation_data.action != action
    baked_frames, _values = keys_of(fcurves_of(obj).find("rotation_euler", index=0))
    assert np.array_equal(baked_frames, frames)
    _v, baked = played(obj, "rotation_euler", "ZXY", frames)
    assert angle(baked, np.array(expected)).max() < 2e-6
    # What plays now (the new action over the strip) is the same.
    scene.frame_set(20)
    assert angle(np.array(obj.matrix_world.to_quaternion()), expected[int(20 - frames[0])]) < 2e-6


# ------------------------------------------------------------------------------------------ 8. UI, strings


def _has_entry(menu_name, entry):
    menu = getattr(bpy.types, menu_name)
    return entry in getattr(menu.draw, "_draw_funcs", [])


def test_menus_once_per_editor_and_mode(ext):
    ui = ext.rotations.ui
    entry = ui._menu_entry
    assert _has_entry("GRAPH_MT_key_smoothing", entry)  # next to Blender's smoothing tools (4.2 and 5.0 have it)
    assert not _has_entry("GRAPH_MT_key", entry)
    assert _has_entry("DOPESHEET_MT_key", entry)
    # Object › Animation is also Pose › Animation: once in either mode, not again in the Pose menu itself.
    assert _has_entry("VIEW3D_MT_object_animation", entry)
    assert not _has_entry("VIEW3D_MT_pose", entry)


def test_labels_equal_the_button_text_and_are_translated_before_formatting(ext, monkeypatch):
    """The panel's button shows the operator's own label (the menus', the search's and the undo history's);
    the seconds label is a translated template, formatted after."""
    ui, operators = ext.rotations.ui, ext.rotations.operators
    settings = getattr(bpy.context.scene, ext.rotations.props.SCENE_PROPERTY)
    settings.mode = 'SMOOTH'
    calls = []
    panel = type("Fake", (), {"layout": Recorder(calls)})()
    ui.MANIFOLD_BEZIER_PT_fit_rotations_view3d.draw(panel, bpy.context)
    buttons = [(a, k) for name, a, k in calls if name == "operator"]
    assert buttons == [(("manifold_bezier.fit_rotations",), {"icon": 'FCURVE'})]
    templates = {"≈ {seconds} s at {fps} fps": "≈ {seconds} s à {fps} im/s"}
    monkeypatch.setattr(operators, "iface_", lambda text: templates.get(text, text))
    calls.clear()
    ui.MANIFOLD_BEZIER_PT_fit_rotations_view3d.draw(panel, bpy.context)
    labels = [k["text"] for name, _a, k in calls if name == "label"]
    assert "≈ 0.333 s à 24 im/s" in labels
    # The report is built the same way.
    summary = ext.rotations.summary
    note = summary.Message("{owner}: its NLA strips still play under the active action", owner="A")
    french = {"Skipped {owner}: {reason}": "Ignoré {owner} : {reason}",
              "{owner}: its NLA strips still play under the active action": "{owner} : ses pistes NLA jouent encore"}
    lines = summary.FitSummary(ext.rotations.settings.FitSettings(), skipped=[("B", "no animation")],
                               notes=[note]).lines(translate=lambda text: french.get(text, text))
    assert "Ignoré B : no animation" in lines and "A : ses pistes NLA jouent encore" in lines
    assert str(note) == "A: its NLA strips still play under the active action"  # English when not translated


def test_errors_name_frames_not_key_numbers(ext):
    obj = new_object("Flip", "QUATERNION")
    for frame, q in ((1, (1.0, 0.0, 0.0, 0.0)), (10, (0.0, 1.0, 0.0, 0.0)), (20, (1.0, 0.0, 0.0, 0.0))):
        key_rotation(obj, frame, "QUATERNION", q)
    select_objects(obj)
    with pytest.raises(RuntimeError, match="the keys at frames 1 and 10 are a half-turn apart"):
        run_fit()
    zero = new_object("Zero", "QUATERNION")
    for frame, q in zip((1, 5, 9), smooth_rotations(3)):
        key_rotation(zero, frame, "QUATERNION", q)
    for index in range(4):
        fcurves_of(zero).find("rotation_quaternion", index=index).keyframe_points[1].co[1] = 0.0
    select_objects(zero)
    with pytest.raises(RuntimeError, match="the key at frame 5 is a zero quaternion"):
        run_fit()


def test_visual_source_on_pose_bones_and_into_a_new_action(ext):
    """A bone copying another bone's rotation, baked visually in its own local space, into a new action."""
    rig = new_armature("Rig", ("Lead", "Follow"))
    lead, follow = rig.pose.bones["Lead"], rig.pose.bones["Follow"]
    lead.rotation_mode = "QUATERNION"
    follow.rotation_mode = "YXZ"
    constraint = follow.constraints.new('COPY_ROTATION')
    constraint.target, constraint.subtarget = rig, "Lead"
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 12
    frames = np.arange(1.0, 13.0)
    expected = []
    for frame, q in zip(frames, smooth_rotations(12, seed=23, speed=0.1)):
        lead.rotation_quaternion = q
        bpy.context.view_layer.update()
        expected.append(np.array(rig.convert_space(pose_bone=follow, matrix=follow.matrix, from_space='POSE',
                                                   to_space='LOCAL').to_quaternion()))
    # Animate the leader with keys now that the expected poses are known.
    for frame, q in zip(frames, smooth_rotations(12, seed=23, speed=0.1)):
        lead.rotation_quaternion = q
        lead.keyframe_insert("rotation_quaternion", frame=frame)
    follow_path = follow.path_from_id("rotation_euler")
    original = rig.animation_data.action
    enter_pose_mode(rig, {"Follow"})
    assert run_fit(source='VISUAL', frame_range='SCENE', target='NEW_ACTION') == {'FINISHED'}
    assert rig.animation_data.action != original
    _v, baked = played(rig, follow_path, "YXZ", frames)
    assert angle(baked, np.array(expected)).max() < 2e-5


def test_visual_source_for_an_object_without_any_action(ext):
    """New Action or Replace Keys alike: an owner with no action gets a new one."""
    leader = keyed("Leader", "XYZ", (1.0, 10.0), smooth_rotations(2, seed=2, speed=0.4))
    follower = new_object("Follower", "XYZ")
    follower.constraints.new('COPY_ROTATION').target = leader
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 10
    select_objects(follower)
    assert run_fit(source='VISUAL', target='NEW_ACTION') == {'FINISHED'}
    assert follower.animation_data.action is not None
    assert fcurves_of(follower).find("rotation_euler", index=0) is not None
