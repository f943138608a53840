"""Synthetic motion capture for the benchmarks: smooth random rotations, and an armature to key them on."""

import numpy as np


def random_rotvecs(n, frames, rng, periods, amplitudes):
    """n tracks × frames smooth rotation vectors: per component, 4 sinusoids with periods (frames) and amplitudes
    (radians) drawn uniformly from the ranges ``periods`` and ``amplitudes`` and a random phase."""
    t = np.arange(frames, dtype=float)
    out = np.zeros((n, frames, 3))
    for _ in range(4):
        period = rng.uniform(*periods, size=(n, 1, 3))
        phase = rng.uniform(0.0, 2 * np.pi, size=(n, 1, 3))
        amplitude = rng.uniform(*amplitudes, size=(n, 1, 3))
        out += amplitude * np.sin(2 * np.pi * t[None, :, None] / period + phase)
    return out


def new_armature(bones):
    """An armature object "Rig" in the scene, active and selected, in Object mode, with bones "Bone.000", ... on a
    grid 10 wide; returns (rig, bone names)."""
    import bpy

    armature = bpy.data.armatures.new("Rig")
    rig = bpy.data.objects.new("Rig", armature)
    bpy.context.scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    rig.select_set(True)
    bpy.ops.object.mode_set(mode='EDIT')
    names = [f"Bone.{i:03d}" for i in range(bones)]
    for i, name in enumerate(names):
        bone = armature.edit_bones.new(name)
        bone.head, bone.tail = (i % 10, i // 10, 0.0), (i % 10, i // 10, 1.0)
    bpy.ops.object.mode_set(mode='OBJECT')
    return rig, names
