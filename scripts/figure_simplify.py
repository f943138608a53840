"""The picture of docs/simplify.md: one bone of a synthetic capture, simplified by Simplify Rotations and by Blender's
Decimate at the same maximum angular error as played.

    .venv/bpy-5.0/bin/python scripts/figure_simplify.py [--out docs/images/simplify_keys.png]

The clip and the measures are the benchmark's (`benchmarks/bench_simplify.py`: a bone in quaternion mode keyed on
every frame, jitter, 30 % of the keys stored as −q; Decimate runs on a sign-continuous copy, its error margin
bisected to our maximum error). Top: the four channels as Blender plays them after each, with their keys. Bottom: the
angle between what each plays and what the capture played, at every frame and 4 sub-frames, and the tolerance.
"""

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_simplify as bench  # noqa: E402

BLUE, ORANGE, GREY = "#1f5fa8", "#e07b1a", "#9a9a9a"
FRAMES, JITTER, TOLERANCE = 300, 0.1, 0.1


def bone_keys_and_errors(rig, reference):
    """For the rig's first bone: keys (frames, values) per channel, and the angle (°) at the reference's samples."""
    from blender_manifold_bezier.rotations.simplify import bezier, compute, plan as simplify_plan

    codes = simplify_plan._interpolation_codes()
    curves = bench.rotation_curves(rig)[0]
    samples, quats = reference[0]
    keys = [simplify_plan.read_curve(fc, codes) for fc in curves]
    values = np.stack([bezier.evaluate(k, samples) for k in keys], axis=1)
    played = values / np.linalg.norm(values, axis=1, keepdims=True)
    return keys, values, np.degrees(compute.angles(played, quats))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "images" / "simplify_keys.png"))
    out = Path(parser.parse_args().out)
    import bpy

    args = argparse.Namespace(bones=1, frames=FRAMES, jitter=JITTER, seed=3)
    rig = bench.synthetic_rig(args)
    original = rig.animation_data.action
    reference = bench.targets(rig)
    dense_keys, _values, _errors = bone_keys_and_errors(rig, reference)

    ours_action = bench.use_copy(rig, original, "Capture.simplified")
    bench.select_all_bones(rig)
    assert bpy.ops.manifold_bezier.simplify_rotations(tolerance=math.radians(TOLERANCE)) == {'FINISHED'}
    ours_max = bench.played_errors(rig, reference)[0]
    ours_keys, ours_values, ours_errors = bone_keys_and_errors(rig, reference)
    bench.compat_assign(rig, original)

    continuous = bench.sign_continuous_copy(rig, original)
    continuous_reference = bench.targets(rig)
    margin = bench.decimate_matching(rig, continuous, ours_max, continuous_reference)[0]
    decimated = bench.use_copy(rig, continuous, "Capture.decimated")
    bench.select_all_bones(rig)
    with bpy.context.temp_override(**bench.graph_editor_override()):
        bpy.ops.graph.select_all(action='SELECT')
        assert bpy.ops.graph.decimate(mode='ERROR', remove_error_margin=margin) == {'FINISHED'}
    dec_keys, dec_values, dec_errors = bone_keys_and_errors(rig, continuous_reference)
    del ours_action, decimated

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    samples = reference[0][0]
    count = lambda keys: sum(len(k.frames) for k in keys)  # noqa: E731
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.2), dpi=110, height_ratios=(1.0, 1.0, 0.8), sharex=True)
    for ax, keys, values, color, name in ((axes[0], ours_keys, ours_values, BLUE, "Simplify Rotations"),
                                          (axes[1], dec_keys, dec_values, ORANGE, "Blender's Decimate")):
        for channel, label in enumerate("wxyz"):
            ax.plot(samples, values[:, channel], color=color, lw=1.1, alpha=0.35 + 0.65 * (channel == 0))
            ax.plot(keys[channel].co[:, 0], keys[channel].co[:, 1], "o", ms=3.2, color=color,
                    label=f"{name}: {count(keys)} keys" if channel == 0 else None)
        ax.set_ylabel("quaternion channels")
        ax.legend(fontsize=8, loc="upper right")
    axes[0].set_title(f"One bone of a capture: {count(dense_keys)} keys ({FRAMES} frames × 4 channels, {JITTER:g}° "
                      "jitter, sign flips)", fontsize=10)
    axes[1].text(0.01, 0.92, "(on a sign-continuous copy: per-channel tools cannot cross a flip)",
                 transform=axes[1].transAxes, fontsize=7.5, color=GREY)
    axes[2].plot(samples, ours_errors, color=BLUE, lw=1.0, label="Simplify Rotations")
    axes[2].plot(samples, dec_errors, color=ORANGE, lw=1.0, label="Decimate, at the same largest error over the clip")
    axes[2].axhline(TOLERANCE, color="black", lw=0.8, ls="--", label=f"tolerance {TOLERANCE:g}°")
    axes[2].set_ylabel("angle to the capture (°)")
    axes[2].set_xlabel("frame (every frame and 4 sub-frames checked)")
    axes[2].set_ylim(0.0, 1.25 * TOLERANCE)
    axes[2].legend(fontsize=8, loc="upper right")
    axes[2].set_xlim(samples[0], samples[-1])
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    print(f"wrote {out}: ours {count(ours_keys)} keys (max {ours_errors.max():.4f}°), Decimate {count(dec_keys)} keys "
          f"(max {dec_errors.max():.4f}°)")


if __name__ == "__main__":
    main()
