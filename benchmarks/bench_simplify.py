"""Benchmark: Simplify Rotations against Blender's Decimate at the same maximum angular error as played, and its time
against Fit Rotations' own run on the same clip.

    .venv/bpy-5.0/bin/python benchmarks/bench_simplify.py [--quick] [--bones 20] [--frames 2000] [--jitter 0.02]
        [--noisy-jitter 0.1] [--tolerance 0.1] [--minimax-passes N] [--write-docs]

Three clips:

1. **Synthetic capture**: an armature of --bones bones (quaternion mode) keyed on every one of --frames frames: a
   smooth random motion per bone plus per-frame jitter of about --jitter degrees, with 30 % of the keys stored as −q
   (sign flips, as raw captures and matrix conversions store them).
1b. **The same capture, noisier**: the same motion and sign flips with --noisy-jitter degrees of jitter (0.1° by
   default: 0.02° against a 0.1° tolerance is nearly noise-free, a capture's jitter is rather of the order of the
   tolerance; --noisy-jitter 0 leaves this clip out).
2. **BVH**: a small BVH file written by this script at run time (9 joints, 480 frames at 30 fps: a walk-like motion
   with jitter, a root that turns past 180° (so the imported quaternions flip sign), a held head, and feet planted
   on contacts), imported with Blender's own importer (``import_anim.bvh``, add-on io_anim_bvh, quaternions; the
   importer writes linear keys).

On each clip, each on its own copy of the action:

- ``manifold_bezier.simplify_rotations`` (--tolerance degrees, Replace) end to end: read, compute, write; the
  best of 3 timed runs.
- ``manifold_bezier.fit_rotations`` (Interpolate, every frame, its defaults) end to end, the best of 3 runs: the
  time budget is twice this.
- Blender's ``graph.decimate`` (mode 'ERROR') on a copy made sign-continuous first (per-channel tools cannot work
  across sign flips; this favours Decimate), its error parameter bisected so that its maximum angular error as
  played equals ours. Both errors are measured the same way: the rotation Blender plays (per-channel curves,
  normalized) at every frame and 4 sub-frames per frame, against what the input played before (for ours, across a
  sign flip and where its bent handles reach, the rotation spline through the keys: see docs/simplify.md).

Printed: the keys before, ours and Decimate's, their ratio (target ≥ 2), the times and the ratio ours / Fit
Rotations (target ≤ 2), and the time of each of our phases. --quick runs 10 bones × 1000 frames. With --write-docs
the tables go to docs/benchmarks/bench_simplify.md and the headlines into docs/benchmarks.md.
"""

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="manifold-bezier-bench-"))
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402
from capture import new_armature, random_rotvecs  # noqa: E402
from report import Report, num  # noqa: E402

PACKAGE = "blender_manifold_bezier"
#: Timed runs of each operator (the best counts).
RUNS = 3


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bones", type=int, default=20)
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--jitter", type=float, default=0.02, help="per-frame rotation noise, degrees")
    parser.add_argument("--noisy-jitter", type=float, default=0.1,
                        help="the jitter of a second synthetic clip, degrees (0: none)")
    parser.add_argument("--tolerance", type=float, default=0.1, help="Simplify Rotations' tolerance, degrees")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--minimax-passes", type=int, default=None,
                        help="set rotations.simplify.fitting.MINIMAX_PASSES for this run (default: leave it)")
    parser.add_argument("--quick", action="store_true", help="10 bones × 1000 frames")
    parser.add_argument("--write-docs", action="store_true")
    args = parser.parse_args()
    if args.quick:
        args.bones, args.frames = 10, 1000
    return args


# --------------------------------------------------------------------------------------------------- scenes


def reset():
    import addon_utils
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable(PACKAGE, default_set=True)
    addon_utils.enable("io_anim_bvh", default_set=True)
    bpy.context.scene.render.fps = 30


def write_keys(fcurve, frames, values):
    points = fcurve.keyframe_points
    points.add(len(frames))
    points.foreach_set("co", np.stack((frames, values), axis=1).astype(np.float32).ravel())
    fcurve.update()


def synthetic_rig(args):
    """The armature of the synthetic capture; returns it."""
    import bpy

    from blender_manifold_bezier import compat, core

    reset()
    rig, names = new_armature(args.bones)
    rng = np.random.default_rng(args.seed)
    so3 = core.SO3()
    motion = random_rotvecs(args.bones, args.frames, rng, periods=(60.0, 500.0), amplitudes=(0.05, 0.4))
    clean = so3.exp(np.array([1.0, 0, 0, 0]), motion)
    noisy = so3.exp(clean, rng.normal(size=clean.shape[:-1] + (3,)) * math.radians(args.jitter) / math.sqrt(3.0))
    noisy = np.array([core.quaternion.sign_continuous(q) for q in noisy])
    noisy *= np.where(rng.random((args.bones, args.frames, 1)) < 0.3, -1.0, 1.0)
    frames = np.arange(1.0, args.frames + 1.0)
    action = bpy.data.actions.new("Capture")
    slot = compat.assign_action(rig, action)
    fcurves, groups = compat.ensure_fcurves_and_groups(action, slot)
    for name, track in zip(names, noisy):
        rig.pose.bones[name].rotation_mode = 'QUATERNION'
        path = rig.pose.bones[name].path_from_id("rotation_quaternion")
        for index in range(4):
            write_keys(compat.new_fcurve(fcurves, groups, path, index, name), frames, track[:, index])
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, args.frames
    return rig


JOINTS = (  # name, parent, offset
    ("Hips", None, (0.0, 1.0, 0.0)), ("Spine", "Hips", (0.0, 0.2, 0.0)), ("Neck", "Spine", (0.0, 0.4, 0.0)),
    ("Head", "Neck", (0.0, 0.15, 0.0)), ("LeftUpLeg", "Hips", (0.1, -0.05, 0.0)),
    ("LeftLeg", "LeftUpLeg", (0.0, -0.45, 0.0)), ("LeftFoot", "LeftLeg", (0.0, -0.45, 0.0)),
    ("RightUpLeg", "Hips", (-0.1, -0.05, 0.0)), ("RightLeg", "RightUpLeg", (0.0, -0.45, 0.0)),
)


def bvh_text(frames=480, seed=1, jitter=0.02):
    """A BVH file: a walk-like motion (ZXY Euler channels in degrees) with jitter, a root turning past 180°, a
    head held still from frame 150 to 260, and feet planted (constant up to tiny jitter) on alternating contacts."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / 30.0
    children = {}
    for name, parent, _offset in JOINTS:
        children.setdefault(parent, []).append(name)
    lines = ["HIERARCHY"]

    def joint(name, depth):
        _n, parent, offset = next(j for j in JOINTS if j[0] == name)
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {offset[0]:.4f} {offset[1]:.4f} {offset[2]:.4f}")
        channels = "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if parent is None else \
            "3 Zrotation Xrotation Yrotation"
        lines.append(f"{pad}  CHANNELS {channels}")
        for child in children.get(name, []):
            joint(child, depth + 1)
        if name not in children:
            lines.append(f"{pad}  End Site")
            lines.append(f"{pad}  {{")
            lines.append(f"{pad}    OFFSET 0.0 -0.1 0.0")
            lines.append(f"{pad}  }}")
        lines.append(f"{pad}}}")

    joint("Hips", 0)
    columns = []
    step = 2 * np.pi * t / 1.2  # a 1.2 s stride
    walk = {
        "Hips": (3 * np.sin(step), 4 * np.sin(2 * step), 250.0 * t / t[-1]),  # the root turns by 250°
        "Spine": (5 * np.sin(step + 0.5), 3 * np.cos(2 * step), 6 * np.sin(step)),
        "Neck": (4 * np.sin(step + 1.0), 5 * np.sin(0.3 * step), 2 * np.cos(step)),
        "Head": (10 * np.sin(0.2 * step), 8 * np.cos(0.25 * step), 6 * np.sin(0.5 * step)),
        "LeftUpLeg": (2 * np.sin(step), 30 * np.sin(step), 3 * np.cos(step)),
        "LeftLeg": (1 * np.sin(step), 25 * np.clip(np.sin(step + 1.0), 0, None), 1 * np.cos(step)),
        "LeftFoot": (2 * np.sin(step), 15 * np.sin(step + 2.0), 2 * np.cos(step)),
        "RightUpLeg": (2 * np.sin(step + np.pi), 30 * np.sin(step + np.pi), 3 * np.cos(step + np.pi)),
        "RightLeg": (1 * np.sin(step + np.pi), 25 * np.clip(np.sin(step + np.pi + 1.0), 0, None), np.cos(step)),
    }
    held = slice(150, 260)
    for name, _parent, _offset in JOINTS:
        z, x, y = (np.array(c, dtype=float) for c in walk[name])
        rotation = np.stack((z, x, y), axis=1)
        rotation += rng.normal(scale=jitter, size=rotation.shape)
        if name == "Head":
            rotation[held] = rotation[held.start]  # a hold
        if name == "LeftFoot":
            planted = np.sin(step) > 0.3  # contacts: the foot stays put, up to tiny jitter
            for start in np.flatnonzero(np.diff(planted.astype(int)) == 1) + 1:
                end = start + np.argmin(planted[start:]) if not planted[start:].all() else frames
                rotation[start:end] = rotation[start] + rng.normal(scale=jitter / 4, size=(end - start, 3))
        if name == "Hips":
            position = np.stack((0.3 * np.sin(0.5 * step), 1.0 + 0.02 * np.sin(2 * step), 0.8 * t), axis=1)
            columns.append(position)
        columns.append(rotation)
    motion = np.concatenate(columns, axis=1)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    lines += [" ".join(f"{v:.5f}" for v in row) for row in motion]
    return "\n".join(lines) + "\n"


def bvh_rig(path):
    import bpy

    reset()
    path.write_text(bvh_text(), encoding="utf-8")
    result = bpy.ops.import_anim.bvh(filepath=str(path), rotate_mode='QUATERNION', update_scene_fps=False,
                                     update_scene_duration=True)
    assert result == {'FINISHED'}, result
    rig = bpy.context.view_layer.objects.active
    assert rig is not None and rig.type == 'ARMATURE'
    rig.name = "BVH"
    return rig


# --------------------------------------------------------------------------------------------------- measuring


def select_all_bones(rig):
    import bpy

    from blender_manifold_bezier import compat

    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj == rig)
    bpy.context.view_layer.objects.active = rig
    if bpy.context.mode != 'POSE':
        bpy.ops.object.mode_set(mode='POSE')
    for bone in rig.pose.bones:
        compat.pose_bone_select(bone, True)


def use_copy(rig, action, name):
    from blender_manifold_bezier import compat

    copy = compat.copy_action(action, name)
    compat.assign_action(rig, copy, compat.slot_identifier(rig))
    return copy


def rotation_curves(rig):
    """Per bone: (mode, [F-curves]) of its rotation (quaternion mode)."""
    from blender_manifold_bezier import compat

    fcurves = compat.fcurves_for_id(rig)
    out = []
    for bone in rig.pose.bones:
        path = bone.path_from_id("rotation_quaternion")
        curves = [fcurves.find(path, index=i) for i in range(4)]
        if all(fc is not None for fc in curves):
            out.append(curves)
    return out


def targets(rig):
    """Per bone: (samples, target unit quaternions): what the rig's current action plays (see the module)."""
    from blender_manifold_bezier.rotations.simplify import compute, plan as simplify_plan

    codes = simplify_plan._interpolation_codes()
    out = []
    for curves in rotation_curves(rig):
        keys = [simplify_plan.read_curve(fc, codes) for fc in curves]
        frames = keys[0].frames
        _c, samples, _i = compute.check_times(frames)
        played = np.stack([simplify_plan.bezier.evaluate(k, samples) for k in keys], axis=1)
        smoothed = any(fc.auto_smoothing != 'NONE' for fc in curves)
        _target, quats = compute.rotation_target("QUATERNION", frames, samples, played,
                                                 reach=compute.BENT_REACH if smoothed else 1)
        out.append((samples, quats))
    return out


def played_errors(rig, reference):
    """(max, RMS) angle (radians) between what the rig plays now and ``reference`` (as from `targets`), and the
    number of keys on its rotation curves."""
    from blender_manifold_bezier.rotations.simplify import bezier, compute, plan as simplify_plan

    codes = simplify_plan._interpolation_codes()
    errors, keys = [], 0
    for curves, (samples, quats) in zip(rotation_curves(rig), reference):
        values = np.stack([bezier.evaluate(simplify_plan.read_curve(fc, codes), samples) for fc in curves], axis=1)
        q = values / np.linalg.norm(values, axis=1, keepdims=True)
        errors.append(compute.angles(q, quats))
        keys += sum(len(fc.keyframe_points) for fc in curves)
    errors = np.concatenate(errors)
    return float(errors.max()), float(np.sqrt(np.mean(errors ** 2))), keys


def graph_editor_override():
    import bpy

    window = bpy.context.window_manager.windows[0]
    area = window.screen.areas[0]
    area.type = 'GRAPH_EDITOR'
    region = next(r for r in area.regions if r.type == 'WINDOW')
    return dict(window=window, screen=window.screen, area=area, region=region)


def sign_continuous_copy(rig, action):
    """A copy of ``action`` whose quaternion keys are sign-continuous (Decimate's input)."""
    copy = use_copy(rig, action, f"{action.name}.continuous")
    for curves in rotation_curves(rig):
        points = [fc.keyframe_points for fc in curves]
        co = []
        for p in points:
            buffer = np.empty(2 * len(p), dtype=np.float32)
            p.foreach_get("co", buffer)
            co.append(buffer.reshape(-1, 2).astype(float))
        values = np.stack([c[:, 1] for c in co], axis=1)
        signs = np.cumprod(np.concatenate(([1.0], np.where(np.einsum("ij,ij->i", values[1:], values[:-1]) < 0,
                                                            -1.0, 1.0))))
        for c, p, fc, index in zip(co, points, curves, range(4)):
            c[:, 1] = values[:, index] * signs
            p.foreach_set("co", c.astype(np.float32).ravel())
            fc.update()
    return copy


def decimate(rig, source, error_margin, reference):
    """Decimate a fresh copy of ``source`` with ``error_margin``: (max, RMS, keys, seconds)."""
    import bpy

    copy = use_copy(rig, source, f"{source.name}.decimated")
    select_all_bones(rig)
    with bpy.context.temp_override(**graph_editor_override()):
        bpy.ops.graph.select_all(action='SELECT')
        start = time.perf_counter()
        result = bpy.ops.graph.decimate(mode='ERROR', remove_error_margin=error_margin)
        seconds = time.perf_counter() - start
    assert result == {'FINISHED'}, result
    worst, rms, keys = played_errors(rig, reference)
    compat_assign(rig, source)
    bpy.data.actions.remove(copy)
    return worst, rms, keys, seconds


def compat_assign(rig, action):
    from blender_manifold_bezier import compat

    compat.assign_action(rig, action, compat.slot_identifier(rig))


def decimate_matching(rig, source, target_error, reference):
    """Bisect Decimate's error margin (log scale) so its max angular error as played is at most ``target_error``
    and as close to it as 12 halvings get; returns (margin, max, RMS, keys, seconds)."""
    low, high = 1e-7, 1e-4
    while decimate(rig, source, high, reference)[0] < target_error and high < 1.0:
        low, high = high, high * 10.0
    best = (low,) + decimate(rig, source, low, reference)
    for _ in range(12):
        middle = math.sqrt(low * high)
        found = decimate(rig, source, middle, reference)
        if found[0] <= target_error:
            low, best = middle, (middle,) + found
        else:
            high = middle
    return best


def run_clip(label, rig, args):
    """Everything on one clip: a dict of figures."""
    import bpy

    from blender_manifold_bezier import reports

    original = rig.animation_data.action
    reference = targets(rig)
    _max, _rms, keys_before = played_errors(rig, reference)
    # ours and Fit Rotations, each the best of RUNS runs on a fresh copy (the first run also imports modules)
    ours_time = fit_time = float("inf")
    for _ in range(RUNS):
        ours_action = use_copy(rig, original, f"{original.name}.simplified")
        select_all_bones(rig)
        start = time.perf_counter()
        result = bpy.ops.manifold_bezier.simplify_rotations(tolerance=math.radians(args.tolerance),
                                                            target='REPLACE')
        ours_time = min(ours_time, time.perf_counter() - start)
        assert result == {'FINISHED'}, result
        ours_max, ours_rms, ours_keys = played_errors(rig, reference)
        lines = reports.get("manifold_bezier.simplify_rotations")
        compat_assign(rig, original)
        bpy.data.actions.remove(ours_action)
        fit_action = use_copy(rig, original, f"{original.name}.fitted")
        select_all_bones(rig)
        start = time.perf_counter()
        result = bpy.ops.manifold_bezier.fit_rotations()
        fit_time = min(fit_time, time.perf_counter() - start)
        assert result == {'FINISHED'}, result
        compat_assign(rig, original)
        bpy.data.actions.remove(fit_action)
    # Decimate on a sign-continuous copy, against what that copy plays
    continuous = sign_continuous_copy(rig, original)
    continuous_reference = targets(rig)
    margin, dec_max, dec_rms, dec_keys, dec_time = decimate_matching(rig, continuous, ours_max, continuous_reference)
    compat_assign(rig, original)
    phases = phase_times(rig, args)
    bones = len(reference)
    frames = len(reference[0][0]) // 5 + 1
    print(f"\n== {label}: {bones} bones × {frames} frames, {num(keys_before)} rotation keys")
    for line in lines[:2]:
        print("  " + line)
    print(f"  {'':28}{'keys':>10}{'max err °':>12}{'rms err °':>12}{'time s':>10}")
    print(f"  {'Simplify Rotations':28}{ours_keys:>10}{math.degrees(ours_max):>12.4g}{math.degrees(ours_rms):>12.3g}"
          f"{ours_time:>10.3f}")
    print(f"  {'Decimate (error ' + format(margin, '.3g') + ')':28}{dec_keys:>10}{math.degrees(dec_max):>12.4g}"
          f"{math.degrees(dec_rms):>12.3g}{dec_time:>10.3f}")
    print(f"  {'Fit Rotations (Interpolate)':28}{'':>10}{'':>12}{'':>12}{fit_time:>10.3f}")
    print(f"  keys: Decimate / ours = {dec_keys / ours_keys:.2f} (target ≥ 2); time: ours / Fit Rotations = "
          f"{ours_time / fit_time:.2f} (target ≤ 2)")
    print("  phases (s, one run): " + ", ".join(f"{name} {seconds:.3f}" for name, seconds in phases.items()))
    return dict(label=label, bones=bones, frames=frames, keys_before=keys_before, ours_keys=ours_keys,
                ours_max=ours_max, ours_rms=ours_rms, ours_time=ours_time, dec_keys=dec_keys, dec_max=dec_max,
                dec_rms=dec_rms, dec_time=dec_time, margin=margin, fit_time=fit_time, phases=phases)


def phase_times(rig, args):
    """Simplify Rotations' phases, each timed once on a fresh copy of the action through the script API's route
    (plan, compute, write): read (plan), target (the target and the fitting problems), search (the greedy
    segmentation and the aligned handles), result (the keys as played, measured), write."""
    import bpy

    from blender_manifold_bezier.rotations.owners import owners_from
    from blender_manifold_bezier.rotations.simplify import compute, fitting, plan, settings, write

    original = rig.animation_data.action
    copy = use_copy(rig, original, f"{original.name}.phases")
    owners = owners_from((), {rig: [bone.name for bone in rig.pose.bones]})
    chosen = settings.settings_from(tolerance=math.radians(args.tolerance))
    times = {}
    start = time.perf_counter()
    summary = plan.plan(owners, chosen)
    times["read"] = time.perf_counter() - start
    start = time.perf_counter()
    batches = {}
    for owner_plan, (prob, names, rotation_channels) in zip(summary.plans, compute.problems_of(summary.plans, chosen)):
        batches.setdefault((owner_plan.rotation_mode, prob.target.shape[1]), []).append(
            (owner_plan, prob, names, rotation_channels))
    times["target"] = time.perf_counter() - start
    times["search"] = times["result"] = 0.0
    for (mode, _channels), members in batches.items():
        start = time.perf_counter()
        found = fitting.simplify([m[1] for m in members], mode, members[0][3])
        times["search"] += time.perf_counter() - start
        start = time.perf_counter()
        for (owner_plan, prob, names, rotation_channels), segments in zip(members, found):
            owner_plan.result = compute.result(prob, segments, mode, rotation_channels, names)
        times["result"] += time.perf_counter() - start
    start = time.perf_counter()
    write.write(summary)
    times["write"] = time.perf_counter() - start
    compat_assign(rig, original)
    bpy.data.actions.remove(copy)
    return times


def main():
    args = parse_args()
    import bpy

    from blender_manifold_bezier.rotations.simplify import fitting

    if args.minimax_passes is not None:
        fitting.MINIMAX_PASSES = args.minimax_passes
    print(f"Blender {bpy.app.version_string}, numpy {np.__version__}; tolerance {args.tolerance:g}°; minimax passes "
          f"{fitting.MINIMAX_PASSES}")
    started = time.perf_counter()
    clips = [run_clip(f"synthetic capture ({args.jitter:g}° jitter, 30 % sign flips)", synthetic_rig(args), args)]
    if args.noisy_jitter:
        noisy = argparse.Namespace(**{**vars(args), "jitter": args.noisy_jitter})
        clips.append(run_clip(f"synthetic capture ({args.noisy_jitter:g}° jitter, 30 % sign flips)",
                              synthetic_rig(noisy), args))
    with tempfile.TemporaryDirectory() as folder:
        clips.append(run_clip("BVH import (walk, jitter, root past 180°, hold, contacts)",
                              bvh_rig(Path(folder) / "walk.bvh"), args))
    if args.write_docs:
        write_docs(args, bpy.app.version_string, clips, started)


def write_docs(args, blender, clips, started):
    default = (args.bones, args.frames) == (20, 2000)
    size = (f"{'default sizes' if default else ('--quick' if args.quick else 'custom')}: {args.bones} bones × "
            f"{num(args.frames)} frames ({args.jitter:g}°"
            f"{f' and {args.noisy_jitter:g}°' if args.noisy_jitter else ''} jitter, 30 % sign flips) and a "
            f"{clips[-1]['bones']}-bone, {clips[-1]['frames']}-frame BVH; tolerance {args.tolerance:g}°"
            f"{f'; minimax passes {args.minimax_passes}' if args.minimax_passes else ''}")
    report = Report("bench_simplify", "Benchmark: Simplify Rotations against Blender's Decimate", argv=sys.argv,
                    size=size)
    report.clock = started  # the run took as long as both clips, not as long as writing this page
    report.paragraph(
        "Simplify Rotations (tolerance "
        f"{args.tolerance:g}°, Replace Keys) and Fit Rotations (Interpolate, its defaults) each run end to end on "
        "their own copy of the action. Blender's `graph.decimate` (mode 'ERROR') runs on a sign-continuous copy "
        "(per-channel tools cannot work across sign flips), its error parameter bisected so that its maximum "
        "angular error as played is at most ours and as close as 12 halvings get. Both errors are the angle "
        "between the rotation Blender plays (per-channel curves, normalized) and what it played before, at every "
        f"frame and 4 sub-frames per frame. Blender {blender}. The clips and the method: see the script's "
        "docstring and [the method](../simplify.md).")
    rows = []
    for c in clips:
        rows.append([c["label"], num(c["keys_before"]), num(c["ours_keys"]), num(c["dec_keys"]),
                     c["dec_keys"] / c["ours_keys"], math.degrees(c["ours_max"]), math.degrees(c["dec_max"]),
                     math.degrees(c["ours_rms"]), math.degrees(c["dec_rms"])])
    report.table(["clip", "keys before", "keys: ours", "keys: Decimate", "Decimate / ours", "max err ° ours",
                  "max err ° Decimate", "RMS err ° ours", "RMS err ° Decimate"], rows)
    rows = [[c["label"], c["ours_time"], c["fit_time"], c["ours_time"] / c["fit_time"], c["dec_time"]]
            for c in clips]
    report.table(["clip", "Simplify Rotations (s)", "Fit Rotations (s)", "ours / Fit Rotations",
                  "Decimate, one run (s)"], rows)
    names = list(clips[0]["phases"])
    report.paragraph(
        "Simplify Rotations' phases, one run each through the script API's route: read (the plan: F-curves read "
        "and played at the check times), target (the target rotation and the fitting problems), search (the "
        "greedy segmentation and the aligned handles), result (the keys as played, measured), write; and the "
        "budget, twice Fit Rotations' time.")
    rows = [[c["label"]] + [c["phases"][name] for name in names] + [2.0 * c["fit_time"]] for c in clips]
    report.table(["clip"] + [f"{name} (s)" for name in names] + ["budget (s)"], rows)
    for c in clips:
        report.headline(
            f"{c['label']}: **{c['dec_keys'] / c['ours_keys']:.2f} ×** fewer keys than Decimate at the same "
            f"maximum angular error as played ({num(c['ours_keys'])} against {num(c['dec_keys'])}, from "
            f"{num(c['keys_before'])}; max {math.degrees(c['ours_max']):.3g}°); "
            f"**{c['ours_time'] / c['fit_time']:.2f} ×** Fit Rotations' time (the targets: ≥ 2 and ≤ 2).")
    report.write()


if __name__ == "__main__":
    main()
