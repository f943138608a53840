"""``python -m blender_manifold_bezier fit-rotations``: the headless command line, run as a subprocess, and its main()
in this process (the same code, without a Blender start-up per call)."""

import os
import subprocess
import sys

import bpy
import numpy as np
import pytest

from blender_testing import ROOT
from rotation_scenes import (
    fcurves_of,
    key_rotation,
    keys_of,
    new_armature,
    new_object,
    quaternion_of,
    smooth_rotations,
)

sys.path.insert(0, str(ROOT))
from blender_manifold_bezier.core import SO3, interpolate  # noqa: E402

FRAMES = (1.0, 5.0, 12.0, 20.0)
QUATS = smooth_rotations(4, seed=3)


def run_cli(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-m", "blender_manifold_bezier", *map(str, args)],
        capture_output=True, text=True, cwd=ROOT, env=env, timeout=300,
    )


@pytest.fixture
def scene_file(factory_reset, tmp_path):
    """A .blend with an animated object (XZY), an armature with two animated bones and an unanimated empty."""
    cube = new_object("Cube", "XZY")
    for frame, q in zip(FRAMES, QUATS):
        key_rotation(cube, frame, "XZY", q)
    rig = new_armature("Rig", ("Hip", "Spine", "Still"))
    for name in ("Hip", "Spine"):
        for frame, q in zip(FRAMES, QUATS):
            key_rotation(rig.pose.bones[name], frame, "QUATERNION", q)
    new_object("Empty")
    path = tmp_path / "in.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def load_objects(path):
    """Open a .blend (the next test's factory reset replaces it again); return its objects by name."""
    bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False)
    return {obj.name: obj for obj in bpy.data.objects}


def baked(id_data, data_path, mode, count):
    curves = [fcurves_of(id_data).find(data_path, index=i) for i in range(count)]
    keys = [keys_of(fc) for fc in curves]
    values = np.stack([v for _f, v in keys], axis=1)
    return keys[0][0], np.array([quaternion_of(mode, row) for row in values])


def angle_between(q1, q2):
    return 2 * np.arccos(np.clip(np.abs(np.sum(q1 * q2, axis=1)), 0, 1))


def test_interpolate_everything_into_a_new_file(scene_file, tmp_path):
    before = scene_file.read_bytes()
    out = tmp_path / "out.blend"
    proc = run_cli("fit-rotations", scene_file, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert "Interpolated 3 rotations" in proc.stdout
    assert "Rig: Spine" in proc.stdout and "Wrote" in proc.stdout
    assert "fitting" in proc.stderr  # progress
    assert scene_file.read_bytes() == before  # the input is never touched
    objects = load_objects(out)
    expected = interpolate(SO3(), QUATS, np.array(FRAMES))
    frames, quats = baked(objects["Cube"], "rotation_euler", "XZY", 3)
    assert np.array_equal(frames, np.arange(1.0, 21.0))
    assert angle_between(quats, expected(frames)).max() < 1e-3
    rig = objects["Rig"]
    for name in ("Hip", "Spine"):
        path = rig.pose.bones[name].path_from_id("rotation_quaternion")
        frames, quats = baked(rig, path, "QUATERNION", 4)
        assert len(frames) == 20
        assert angle_between(quats, expected(frames)).max() < 1e-3


def run_main(module, capsys, *args):
    """The same command in this process (no Blender start-up): (exit status, stdout, stderr)."""
    code = module.headless.main([str(arg) for arg in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("flags", [
    ("--mode", "smooth", "--cutoff-period", "6", "--target", "NEW_ACTION"),
    ("--smooth", "6", "--target", "new_action"),  # the shorthand for --mode SMOOTH --cutoff-period 6
])
def test_smooth_selected_bones_new_action(factory_reset, scene_file, tmp_path, capsys, flags):
    out = tmp_path / "out.blend"
    code, stdout, stderr = run_main(factory_reset, capsys, "fit-rotations", scene_file, "-o", out, "--bones", "Sp*",
                                    *flags, "--step", "0.5", "-q")
    assert code == 0, stderr
    assert "Smoothed (cutoff 6 frames) 1 rotation" in stdout
    assert "fitting" not in stderr
    objects = load_objects(out)
    rig = objects["Rig"]
    assert rig.animation_data.action.name.endswith(".smoothed")
    assert bpy.data.actions[rig.animation_data.action.name.rsplit(".", 1)[0]].use_fake_user
    hip = fcurves_of(rig).find(rig.pose.bones["Hip"].path_from_id("rotation_quaternion"), index=0)
    spine = fcurves_of(rig).find(rig.pose.bones["Spine"].path_from_id("rotation_quaternion"), index=0)
    assert len(hip.keyframe_points) == 4 and len(spine.keyframe_points) == 39


@pytest.mark.parametrize("flags", [
    ("--frame-range", "CUSTOM", "--frame-start", "4", "--frame-end", "9"),
    ("--range", "4", "9"),  # the shorthand
])
def test_range_and_key_style(factory_reset, scene_file, tmp_path, capsys, flags):
    out = tmp_path / "out.blend"
    code, _stdout, stderr = run_main(factory_reset, capsys, "fit-rotations", scene_file, "-o", out, "--objects",
                                     "Cube", *flags, "--key-style", "linear", "-q")
    assert code == 0, stderr
    cube = load_objects(out)["Cube"]
    frames, _ = keys_of(fcurves_of(cube).find("rotation_euler", index=0))
    assert set(np.arange(4.0, 10.0)) <= set(frames) and 2.0 not in frames  # baked 4..9, the keys outside kept
    points = fcurves_of(cube).find("rotation_euler", index=0).keyframe_points
    assert {key.interpolation for key in points if 4.0 <= key.co[0] <= 9.0} == {'LINEAR'}


def test_never_overwrites_the_input_unless_asked(factory_reset, scene_file, capsys):
    before = scene_file.read_bytes()
    code, _stdout, stderr = run_main(factory_reset, capsys, "fit-rotations", scene_file, "-o", scene_file)
    assert code == 3
    assert "--in-place" in stderr
    assert scene_file.read_bytes() == before
    code, _stdout, stderr = run_main(factory_reset, capsys, "fit-rotations", scene_file, "--in-place", "--objects",
                                     "Cube")
    assert code == 0, stderr
    assert scene_file.read_bytes() != before


def test_bad_input_exits_non_zero_and_writes_nothing(factory_reset, scene_file, tmp_path, capsys):
    out = tmp_path / "out.blend"
    for args, code, message in (
        (("--objects", "Empty"), 1, "no animation"),
        (("--bones", "Nope"), 1, "no pose bone matches 'Nope'"),
        # Option values outside their limits are a bad command line (2), found before any file is opened.
        (("--objects", "Cube", "--step", "0"), 2, "step"),
        (("--smooth", "-3"), 2, "cutoff period"),
        (("--mode", "wobble"), 2, "invalid choice"),
    ):
        status, stdout, stderr = run_main(factory_reset, capsys, "fit-rotations", scene_file, "-o", out, *args)
        assert status == code, (args, stdout, stderr)
        assert message in stderr
        if code == 1:
            assert "nothing was written" in stderr
        assert not out.exists()


def test_file_problems(factory_reset, tmp_path, capsys):
    code, _stdout, stderr = run_main(factory_reset, capsys, "fit-rotations", tmp_path / "missing.blend", "-o",
                                     tmp_path / "out.blend")
    assert code == 3 and "no such file" in stderr
    junk = tmp_path / "junk.blend"
    junk.write_text("not a blend file")
    code, _stdout, stderr = run_main(factory_reset, capsys, "fit-rotations", junk, "-o", tmp_path / "out.blend")
    assert code == 3 and "could not open" in stderr
    code, _stdout, stderr = run_main(factory_reset, capsys, "fit-rotations", junk)
    assert code == 2  # usage: -o, --output-dir or --in-place is required


def test_help_lists_the_commands():
    proc = run_cli("--help")
    assert proc.returncode == 0
    assert "fit-rotations" in proc.stdout and "sphere-curve" in proc.stdout
    proc = run_cli("fit-rotations", "--help")
    assert proc.returncode == 0 and "--smooth PERIOD" in proc.stdout and "(PERIOD/2π)⁴/h" in proc.stdout
    for flag in ("--mode {INTERPOLATE,SMOOTH}", "--cutoff-period", "--target {REPLACE,NEW_ACTION}", "--step",
                 "--frame-range {KEYED,SCENE,CUSTOM}", "--frame-start", "--frame-end", "--include-location",
                 "--key-style {SPLINE,AUTO_CLAMPED,LINEAR,SPARSE}", "--tangents {CLAMPED,NATURAL}", "--range START END"):
        assert flag in proc.stdout, flag
