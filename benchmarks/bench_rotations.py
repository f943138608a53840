"""Benchmark: smoothing noisy motion capture on SO(3) vs Blender's own Butterworth filter, end to end, in one run.

    .venv/bpy-5.0/bin/python benchmarks/bench_rotations.py [--quick] [--bones 100] [--frames 10000] [--noise 1.0]
        [--cutoff-hz 3] [--sign-flips] [--write-docs]

An armature of --bones bones (quaternion rotation mode) with a noisy key on every one of --frames frames: a smooth
random motion per bone plus per-frame jitter of about --noise degrees, written sign-continuously (as Blender's own
bake writes it) so Butterworth, which filters each channel separately, is not ruined by sign flips (--sign-flips
shows what happens when it is).

1. Blender's graph.butterworth_smooth (cutoff --cutoff-hz at the scene's 24 fps, order 4) runs on a copy of the
   action, driven headless through a Graph Editor area (the operator needs one; the bpy module has a window to
   turn into it); its time and its maximum deviation from the noisy keys are measured.
2. Our cutoff period is calibrated (bisection on a few bones, numpy only, not timed) so that our maximum deviation
   matches Butterworth's on the same bones (or given with --cutoff-period).
3. manifold_bezier.fit_rotations (SMOOTH, REPLACE, every frame) runs end to end on all bones: reading the keys,
   fitting, baking and writing them back; its time is measured.
4. --rounds times (default 5), each on fresh copies of the capture: Butterworth, the I/O floor, ours, back to back
   (this machine's timings vary by tens of percent from run to run); medians are printed, and every round.

Printed: both times and their ratio (ours / Butterworth; target ≤ 1.5), the time Blender itself needs to read every
key and write it back with updated handles (a floor for any bake written from Python), a table of our phases (read
and check, compute, write, the report's measures: the route's steps in `rotations.api`, timed by wrapping them),
and for both results the quaternion-norm range
of the keys, the maximum and RMS deviation from the noisy keys, the RMS error against the clean motion, and the mean
square angular acceleration (central differences on SO(3), rad²/frame⁴; Blender normalizes the keys when it plays
them, so the Butterworth keys are normalized for that measure). --quick runs 10 bones × 2000 frames. With
--write-docs the tables also go to docs/benchmarks/bench_rotations.md (bench_rotations_sign_flips.md with
--sign-flips).
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Isolate Blender's user directory before bpy is imported (the add-on is enabled from the source tree).
os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="manifold-bezier-bench-"))
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))  # report.py, capture.py

import numpy as np  # noqa: E402
from capture import new_armature, random_rotvecs  # noqa: E402
from report import Report, fmt, num  # noqa: E402

PACKAGE = "blender_manifold_bezier"


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bones", type=int, default=100)
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--noise", type=float, default=1.0, help="jitter, degrees (per-frame rotation noise)")
    parser.add_argument("--cutoff-hz", type=float, default=3.0, help="Butterworth cutoff frequency (Hz at 24 fps)")
    parser.add_argument("--calibration-bones", type=int, default=10)
    parser.add_argument("--cutoff-period", type=float,
                        help="our cutoff period in frames (default: calibrated to Butterworth's maximum deviation; "
                             "with --sign-flips, whose deviation is meaningless: 24 / cutoff-hz)")
    parser.add_argument("--sign-flips", action="store_true", help="also flip the sign of 30%% of the keys")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="a small run: 10 bones × 2000 frames")
    parser.add_argument("--rounds", type=int, default=5,
                        help="rounds of Butterworth and ours back to back, on fresh copies (medians are printed)")
    parser.add_argument("--profile", metavar="FILE", help="also write cProfile statistics of our last run to FILE")
    parser.add_argument("--write-docs", action="store_true",
                        help="also write the measured tables to docs/benchmarks/bench_rotations.md")
    args = parser.parse_args()
    if args.quick:
        args.bones, args.frames = 10, 2000
    return args


class Keys:
    """The key reading and writing of the rotations package that this benchmark uses, in one namespace."""

    def __init__(self, read_keys, write_channel, channel_write):
        self.read_keys = read_keys
        self.write_channel = write_channel
        self.ChannelWrite = channel_write


def build_rig(args, core, rotation_modes, compat, animation):
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    import addon_utils

    addon_utils.enable(PACKAGE, default_set=True)
    scene = bpy.context.scene
    scene.render.fps = 24
    rig, names = new_armature(args.bones)

    rng = np.random.default_rng(args.seed)
    motion = random_rotvecs(args.bones, args.frames, rng, periods=(40.0, 400.0), amplitudes=(0.05, 0.35))
    clean = core.SO3().exp(np.array([1.0, 0, 0, 0]), motion)
    jitter = rng.normal(size=(args.bones, args.frames, 3))
    jitter *= (np.radians(args.noise) / np.sqrt(3.0))
    noisy = core.SO3().exp(clean, jitter)
    noisy = np.array([rotation_modes.sign_continuous(q) for q in noisy])
    if args.sign_flips:
        noisy *= np.where(rng.random((args.bones, args.frames, 1)) < 0.3, -1.0, 1.0)
    frames = np.arange(1.0, args.frames + 1.0)

    action = bpy.data.actions.new("Mocap")
    slot = compat.assign_action(rig, action)
    fcurves, groups = compat.ensure_fcurves_and_groups(action, slot)
    for name, track in zip(names, noisy):
        pose_bone = rig.pose.bones[name]
        path = pose_bone.path_from_id("rotation_quaternion")
        for index in range(4):
            animation.write_channel(fcurves, groups, frames, animation.ChannelWrite(path, index, track[:, index],
                                                                                   group=name))
    return rig, names, frames, clean, noisy


def read_tracks(rig, action, names, compat, animation):
    """Per bone (frames, raw quaternion keys (n, 4)) of ``action`` (as assigned to the rig)."""
    _action, slot = compat.action_and_slot(rig)
    fcurves, _groups = compat.fcurves_and_groups(action, slot)
    out = []
    for name in names:
        path = rig.pose.bones[name].path_from_id("rotation_quaternion")
        keys = [animation.read_keys(fcurves.find(path, index=i)) for i in range(4)]
        frames = keys[0][0]
        out.append((frames, np.stack([values for _f, values in keys], axis=1)))
    return out


def io_floor(rig, action, compat):
    """Seconds to read every key of ``action`` and write it back unchanged with Blender's handle update: the part of
    any bake that is Blender's own work, whatever computes the values."""
    compat.assign_action(rig, action, compat.slot_identifier(rig))
    _action, slot = compat.action_and_slot(rig)
    fcurves, _groups = compat.fcurves_and_groups(action, slot)
    start = time.perf_counter()
    for fcurve in fcurves:
        points = fcurve.keyframe_points
        co = np.empty(2 * len(points), dtype=np.float32)
        points.foreach_get("co", co)
        points.foreach_set("co", co)
        points.handles_recalc()
    return time.perf_counter() - start


def graph_editor_override():
    import bpy

    window = bpy.context.window_manager.windows[0]
    area = window.screen.areas[0]
    area.type = 'GRAPH_EDITOR'
    region = next(r for r in area.regions if r.type == 'WINDOW')
    return dict(window=window, screen=window.screen, area=area, region=region)


def measures(tracks, frames, noisy, clean, so3, fitting):
    norms = np.concatenate([np.linalg.norm(q, axis=1) for _f, q in tracks])
    max_dev, sq_dev, sq_err, accel = [], [], [], []
    for (track_frames, q), noisy_q, clean_q in zip(tracks, noisy, clean):
        assert np.array_equal(track_frames, frames), "the result is not keyed on every frame"
        unit = q / np.linalg.norm(q, axis=1, keepdims=True)
        dev = so3.dist(unit, noisy_q)
        max_dev.append(float(dev.max()))
        sq_dev.append(np.mean(dev**2))
        sq_err.append(np.mean(so3.dist(unit, clean_q) ** 2))
        accel.append(fitting.mean_square_angular_acceleration(unit, frames))
    return {
        "norm min": norms.min(),
        "norm max": norms.max(),
        "max dev °": np.degrees(max(max_dev)),
        "rms dev °": np.degrees(np.sqrt(np.mean(sq_dev))),
        "rms err vs clean °": np.degrees(np.sqrt(np.mean(sq_err))),
        "mean sq ang acc": float(np.mean(accel)),
    }, np.array(max_dev)


def calibrate_cutoff(target_deviation, frames, noisy, fitting, bones):
    """Cutoff period (frames) whose maximum deviation over the first ``bones`` bones equals ``target_deviation``."""

    def deviation(cutoff):
        return max(
            fitting.fit_rotation_track(frames, q, frames, mode="QUATERNION", cutoff_period=cutoff).max_deviation
            for q in noisy[:bones]
        )

    low, high = 1.0, 4.0
    while deviation(high) < target_deviation and high < 1e4:
        low, high = high, high * 2.0
    for _ in range(8):  # the bracket is at most 2×: 8 halvings of its log give 0.3 %
        middle = np.sqrt(low * high)
        if deviation(middle) < target_deviation:
            low = middle
        else:
            high = middle
    return np.sqrt(low * high)


PHASES = {  # the route's steps in rotations.api (`fit_owners`), by name there, and their labels
    "plan": "read and check the keys (plan)",
    "compute": "compute (numpy)",
    "write": "write the keys and handles",
}


def timing_phases(api, playback):
    """Wrap the route's steps (PHASES, and playback.measure) so that their times add up in the returned dict; returns
    (times, restore)."""
    times = {}
    restores = []
    steps = [(api, name, label) for name, label in PHASES.items()]
    steps.append((playback, "measure", "measure what Blender plays (the report)"))
    for module, name, label in steps:
        original = getattr(module, name, None)
        if original is None:  # (a route without this step: not timed)
            continue

        def timed(*a, _original=original, _label=label, **k):
            start = time.perf_counter()
            try:
                return _original(*a, **k)
            finally:
                times[_label] = times.get(_label, 0.0) + time.perf_counter() - start

        setattr(module, name, timed)
        restores.append((module, name, original))

    def restore():
        for module, name, original in restores:
            setattr(module, name, original)

    return times, restore


def fresh_copy(rig, original, name, compat):
    """A copy of ``original`` named ``name``, assigned to the rig, with the scene evaluated, so that a run timed
    next pays for none of this."""
    import bpy

    action = original.copy()
    action.name = name
    compat.assign_action(rig, action, compat.slot_identifier(rig))
    bpy.context.view_layer.update()
    return action


def run_butterworth(rig, original, compat, args):
    """graph.butterworth_smooth on a fresh copy of ``original``, assigned to the rig: (the copy, seconds)."""
    import bpy

    action = fresh_copy(rig, original, "Mocap.butterworth", compat)
    with bpy.context.temp_override(**graph_editor_override()):
        bpy.ops.graph.select_all(action='SELECT')
        start = time.perf_counter()
        result = bpy.ops.graph.butterworth_smooth(cutoff_frequency=args.cutoff_hz, filter_order=4,
                                                  samples_per_frame=1, blend=1.0, blend_in_out=1)
        seconds = time.perf_counter() - start
    assert result == {'FINISHED'}, result
    return action, seconds


def run_ours(rig, original, compat, api, playback, cutoff, profile=None):
    """manifold_bezier.fit_rotations (SMOOTH, REPLACE, every frame) end to end on a fresh copy of ``original``,
    assigned to the rig: (the copy, seconds, {phase label: seconds}); with ``profile``, cProfile statistics of the
    run go to that file."""
    import bpy

    action = fresh_copy(rig, original, "Mocap.ours", compat)
    phases, restore = timing_phases(api, playback)
    profiler = None
    if profile:
        import cProfile
        profiler = cProfile.Profile()
        profiler.enable()
    start = time.perf_counter()
    try:
        result = bpy.ops.manifold_bezier.fit_rotations(mode='SMOOTH', target='REPLACE', cutoff_period=cutoff,
                                                       step=1.0, frame_range='KEYED', key_style='AUTO_CLAMPED')
        seconds = time.perf_counter() - start
    finally:
        restore()
        if profiler is not None:
            profiler.disable()
            profiler.dump_stats(profile)
    assert result == {'FINISHED'}, result
    return action, seconds, phases


def phase_rows(phases, our_time, floor_time, butter_time):
    """Rows (phase, seconds, share of ours, × Butterworth) of our run's phases, the rest and the I/O floor."""
    rows = [[label, seconds, seconds / our_time, seconds / butter_time] for label, seconds in phases.items()]
    rest = our_time - sum(phases.values())
    rows.append(["the rest (operator, undo, bookkeeping)", rest, rest / our_time, rest / butter_time])
    rows.append(["Fit Rotations end to end", our_time, 1.0, our_time / butter_time])
    rows.append(["floor: Blender reading every key and writing it back with handles", floor_time,
                 floor_time / our_time, floor_time / butter_time])
    return rows


def main():
    args = parse_args()
    import bpy

    from blender_manifold_bezier import compat, core
    from blender_manifold_bezier.rotations import api, fitting, playback, read, write
    from blender_manifold_bezier.rotations import modes as rotation_modes

    animation = Keys(read.read_keys, write.write_channel, write.ChannelWrite)

    print(f"Blender {bpy.app.version_string}, numpy {np.__version__}; {args.bones} bones × {args.frames} frames, "
          f"jitter {args.noise:g}°{', sign flips' if args.sign_flips else ''}")
    start = time.perf_counter()
    rig, names, frames, clean, noisy = build_rig(args, core, rotation_modes, compat, animation)
    print(f"built the scene in {time.perf_counter() - start:.2f} s")
    so3 = core.SO3()
    original = rig.animation_data.action
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode='POSE')
    for pose_bone in rig.pose.bones:
        compat.pose_bone_select(pose_bone, True)

    # Butterworth's deviation (first round) calibrates our cutoff: on the first few bones against Butterworth's
    # maximum deviation on the same bones, so both final maxima (over all bones) are the same statistic.
    butter_action, butter_time = run_butterworth(rig, original, compat, args)
    butter, butter_bone_deviation = measures(read_tracks(rig, butter_action, names, compat, animation), frames,
                                             noisy, clean, so3, fitting)
    bones = min(args.calibration_bones, args.bones)
    if args.cutoff_period is not None:
        cutoff, how = args.cutoff_period, "given"
    elif args.sign_flips:
        cutoff, how = 24.0 / args.cutoff_hz, "Butterworth's period, as flipped keys make its deviation meaningless"
    else:
        cutoff = calibrate_cutoff(butter_bone_deviation[:bones].max(), frames, noisy, fitting, bones)
        how = "calibrated to the same max deviation"

    # Rounds, each on fresh copies of the capture: Butterworth (after the first), the I/O floor, ours.
    rounds = []
    for number in range(args.rounds):
        if number:
            bpy.data.actions.remove(butter_action)
            butter_action, butter_time = run_butterworth(rig, original, compat, args)
        floor_action = original.copy()
        floor_time = io_floor(rig, floor_action, compat)
        bpy.data.actions.remove(floor_action)
        if number:
            bpy.data.actions.remove(ours_action)
        ours_action, our_time, phases = run_ours(rig, original, compat, api, playback, cutoff,
                                                 args.profile if number == args.rounds - 1 else None)
        rounds.append({"butter": butter_time, "ours": our_time, "floor": floor_time, "phases": phases})
        print(f"round {number + 1}: ours {our_time:.3f} s, Butterworth {butter_time:.3f} s, ratio "
              f"{our_time / butter_time:.2f}, floor {floor_time:.3f} s; ours: "
              + ", ".join(f"{label.split(' (')[0]} {seconds:.3f}" for label, seconds in phases.items()), flush=True)
    butter_time, our_time, floor_time = (float(np.median([r[key] for r in rounds]))
                                         for key in ("butter", "ours", "floor"))
    phases = {label: float(np.median([r["phases"].get(label, 0.0) for r in rounds])) for label in rounds[0]["phases"]}
    ratio = float(np.median([r["ours"] / r["butter"] for r in rounds]))
    ours, _ours_bone_deviation = measures(read_tracks(rig, ours_action, names, compat, animation), frames, noisy, clean,
                                          so3, fitting)
    keys = args.bones * 4 * args.frames

    print()
    print(f"Butterworth cutoff {args.cutoff_hz:g} Hz (= {24 / args.cutoff_hz:.3g}-frame period at 24 fps); "
          f"ours: cutoff period {cutoff:.3g} frames ({how})")
    print(f"{'':22}{'ours':>14}{'Butterworth':>14}")
    print(f"{'time (s)':22}{our_time:14.3f}{butter_time:14.3f}")
    for name in ours:
        fmt = "{:14.6f}" if name.startswith("norm") else "{:14.4g}"
        print(f"{name:22}" + fmt.format(ours[name]) + fmt.format(butter[name]))
    print()
    print(f"ratio ours / Butterworth: {ratio:.2f} (target ≤ 1.5; the median of {len(rounds)} rounds' ratios); "
          f"{keys / our_time / 1e6:.2f} M keys/s")
    print(f"Blender's own part of any bake (read every key, write it back, update handles): {floor_time:.3f} s = "
          f"{floor_time / butter_time:.2f} × Butterworth's whole run; ours beyond it: {our_time - floor_time:.3f} s")
    print(f"\n{'phase':68}{'s':>8}{'share':>8}{'× Butterworth':>15}")
    for label, seconds, share, relative in phase_rows(phases, our_time, floor_time, butter_time):
        print(f"{label:68}{seconds:8.3f}{share:8.2f}{relative:15.2f}")
    print(f"norms exactly 1: ours {ours['norm min']:.9f}..{ours['norm max']:.9f}, "
          f"Butterworth {butter['norm min']:.6f}..{butter['norm max']:.6f}")
    verdict = "lower" if ours["mean sq ang acc"] < butter["mean sq ang acc"] else "NOT lower"
    print(f"angular acceleration: ours {verdict} than Butterworth "
          f"({ours['mean sq ang acc']:.3e} vs {butter['mean sq ang acc']:.3e}) at max deviation "
          f"{ours['max dev °']:.3g}° vs {butter['max dev °']:.3g}°")
    if args.write_docs:
        write_docs(args, bpy.app.version_string, cutoff, how, rounds, ratio, ours, butter, keys,
                   phases)


def write_docs(args, blender, cutoff, how, rounds, ratio, ours, butter, keys, phases):
    butter_time, our_time, floor_time = (float(np.median([r[key] for r in rounds]))
                                         for key in ("butter", "ours", "floor"))
    name = "bench_rotations_sign_flips" if args.sign_flips else "bench_rotations"
    default = (args.bones, args.frames) == (100, 10_000)
    size = (f"{'default sizes' if default else ('--quick' if args.quick else 'custom')}: {args.bones} bones × "
            f"{num(args.frames)} frames ({num(keys)} quaternion channel keys), jitter {args.noise:g}°"
            f"{', 30 % of the keys sign-flipped' if args.sign_flips else ''}")
    report = Report(name, "Benchmark: Fit Rotations against Blender's Butterworth filter"
                    + (" (sign-flipped keys)" if args.sign_flips else ""), argv=sys.argv, size=size)
    report.paragraph(
        f"An armature of {args.bones} bones (quaternion rotation mode), each with a noisy key on every one of "
        f"{num(args.frames)} frames: a smooth random motion plus per-frame jitter of about {args.noise:g}°. "
        "Blender's own `graph.butterworth_smooth` "
        f"({args.cutoff_hz:g} Hz at 24 fps, order 4: a period of {24 / args.cutoff_hz:.3g} frames) runs on a copy of the "
        f"action; then `manifold_bezier.fit_rotations` (Smooth, Replace Keys, every frame) runs end to end (read, "
        f"fit, bake, write) with a cutoff period of {cutoff:.3g} frames: {how}. Blender {blender}."
    )
    rows = [["time (s)", our_time, butter_time, our_time / butter_time]]
    labels = {
        "norm min": "smallest quaternion norm of the keys",
        "norm max": "largest quaternion norm of the keys",
        "max dev °": "max deviation from the noisy keys (°)",
        "rms dev °": "RMS deviation from the noisy keys (°)",
        "rms err vs clean °": "RMS error against the clean motion (°)",
        "mean sq ang acc": "mean square angular acceleration (rad²/frame⁴)",
    }
    for key, label in labels.items():
        ours_value, theirs = ours[key], butter[key]
        if key.startswith("norm"):
            rows.append([label, f"{ours_value:.9f}", f"{theirs:.6f}", ""])
        else:
            rows.append([label, ours_value, theirs, ours_value / theirs])
    report.table(["", "Fit Rotations", "Butterworth (baseline)", "ratio"], rows)
    report.paragraph("Each round, in seconds (the table above gives their medians):")
    report.table(["round", "Fit Rotations", "Butterworth", "ratio", "I/O floor"],
                 [[number + 1, r["ours"], r["butter"], r["ours"] / r["butter"], r["floor"]]
                  for number, r in enumerate(rounds)])
    report.headline(f"Fit Rotations end to end takes **{ratio:.2f} ×** the time of Blender's "
                    f"Butterworth filter (the target is 1.5; the median of {len(rounds)} rounds, each running both on "
                    "fresh copies of the capture, back to back). Blender's own reading and writing of every key, which any "
                    f"bake written from Python needs, takes {floor_time / butter_time:.2f} × Butterworth's time.")
    if args.sign_flips:
        report.headline(f"With sign-flipped keys, Butterworth's quaternion norms range over "
                        f"{butter['norm min']:.3g} … {butter['norm max']:.3g} and its keys deviate up to "
                        f"{butter['max dev °']:.3g}° from the capture; Fit Rotations keeps unit quaternions and "
                        f"deviates up to {ours['max dev °']:.3g}°.")
    else:
        report.headline(
            f"At the same maximum deviation from the noisy keys ({ours['max dev °']:.3g}°), the RMS error against "
            f"the clean motion is **{ours['rms err vs clean °'] / butter['rms err vs clean °']:.2f} ×** "
            "Butterworth's and the mean square angular acceleration "
            f"**{ours['mean sq ang acc'] / butter['mean sq ang acc']:.2f} ×**. The quaternion norms of the keys are "
            f"{ours['norm min']:.9f} … {ours['norm max']:.9f} (float32 keys), Butterworth's "
            f"{butter['norm min']:.4f} … {butter['norm max']:.4f}.")
    report.paragraph(
        f"**Time.** Fit Rotations takes **{ratio:.2f} ×** Butterworth's time "
        f"({keys / our_time / 1e6:.2f} million keys a second). Reading every key and writing it back with Blender's handle "
        f"update, the part of any bake written from Python that is Blender's own work, takes {fmt(floor_time)} s "
        f"here, {floor_time / butter_time:.2f} × Butterworth's whole run; Fit Rotations spends "
        f"{fmt(our_time - floor_time)} s beyond it."
    )
    report.paragraph(
        "**Phases** of the Fit Rotations run (the route's steps in `rotations.api`, timed by wrapping them), against "
        "our whole run and Butterworth's; the floor is Blender's own reading and writing of every key."
    )
    report.table(["phase", "seconds", "share of ours", "× Butterworth"],
                 phase_rows(phases, our_time, floor_time, butter_time))
    report.write()


if __name__ == "__main__":
    main()
