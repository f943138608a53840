"""Scene builders for the rotation part of the demo (scripts/demo_rotations.py): sparse keyed poses and noisy capture.

    from rotation_demo_scene import build_arrows, build_capture_rigs, add_trails   # scripts/ on sys.path, inside bpy

Everything here only *builds* (keys are made with keyframe_insert, as a user or an importer would); the demo runs
manifold_bezier.fit_rotations of the installed extension on it.

- build_arrows(): "Arrow (Blender)" and "Arrow (Manifold Bézier)", two arrow meshes side by side with the same four
  keyed poses (large rotations, XYZ Euler, keys at frames 1, 13, 25, 49 -- non-uniform), and "Keys": a mesh of points at
  the arrow tips of the keyed poses.
- build_capture_rigs(labels, frames, keys): armature objects sharing one three-bone armature (BONES), each with its
  own action holding the same quaternion keys on every frame (the demo gives it noisy capture-like keys with sign
  flips).
- add_trails(): poly curves through the arrow tips at every quarter frame: the path each tip sweeps.
"""

import math

import bpy
import mathutils

POSES = ((1, (0.0, 0.0, 0.0)), (13, (math.radians(100), math.radians(20), math.radians(60))),
         (25, (math.radians(30), math.radians(-80), math.radians(170))), (49, (math.radians(-40), 0.0, math.radians(300))))
EULER_ORDER = 'XYZ'
TIP = mathutils.Vector((0.0, 0.0, 1.5))
BONES = ("Upper", "Lower", "Hand")


def link(obj):
    bpy.context.scene.collection.objects.link(obj)
    return obj


def _arrow_mesh(name):
    """A thin arrow along +Z (shaft and head), 1.5 long."""
    verts, faces = [], []
    segments = 12
    for radius, z in ((0.05, 0.0), (0.05, 1.1), (0.16, 1.1)):
        for i in range(segments):
            angle = 2 * math.pi * i / segments
            verts.append((radius * math.cos(angle), radius * math.sin(angle), z))
    verts.append((0.0, 0.0, 1.5))
    tip = len(verts) - 1
    for ring in range(2):
        for i in range(segments):
            a, b = ring * segments + i, ring * segments + (i + 1) % segments
            faces.append((a, b, b + segments, a + segments))
    for i in range(segments):
        faces.append((2 * segments + i, 2 * segments + (i + 1) % segments, tip))
    faces.append(tuple(range(segments - 1, -1, -1)))
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.update()
    return mesh


def build_arrows(spacing=2.5):
    """The two keyed arrows and the key markers; returns {"Blender": obj, "Manifold Bézier": obj, "Keys": obj}."""
    scene = bpy.context.scene
    arrows = {}
    for index, label in enumerate(("Blender", "Manifold Bézier")):
        obj = link(bpy.data.objects.new(f"Arrow ({label})", _arrow_mesh(f"Arrow ({label})")))
        obj.location = (index * spacing, 0.0, 0.0)
        obj.rotation_mode = EULER_ORDER
        for frame, euler in POSES:
            obj.rotation_euler = euler
            obj.keyframe_insert("rotation_euler", frame=frame)
        arrows[label] = obj
    tips = []
    for obj in arrows.values():
        for frame, euler in POSES:
            matrix = mathutils.Matrix.Translation(obj.location) @ mathutils.Euler(euler, EULER_ORDER).to_matrix().to_4x4()
            tips.append(tuple(matrix @ TIP))
    keys_mesh = bpy.data.meshes.new("Keys")
    keys_mesh.from_pydata(tips, [], [])
    arrows["Keys"] = link(bpy.data.objects.new("Keys", keys_mesh))
    scene.frame_set(POSES[0][0])
    return arrows


def build_capture_rigs(labels, frames, keys, location=(6.0, 0.0, 0.0), spacing=1.5):
    """One armature object per label (all sharing the armature "Capture Rig" of BONES, a chain along +Z), each keyed
    with the same quaternion keys: keys[b] is a (len(frames), 4) array of raw (w, x, y, z) values for bone BONES[b],
    keyed exactly as given (sign flips included). Returns {label: armature object}; the actions are named
    "Capture (<label>)"."""
    armature = bpy.data.armatures.new("Capture Rig")
    rigs = {}
    for index, label in enumerate(labels):
        rig = link(bpy.data.objects.new(f"Capture Rig ({label})", armature))
        rig.location = (location[0] + index * spacing, location[1], location[2])
        rigs[label] = rig
    first = rigs[labels[0]]
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj == first)
    bpy.context.view_layer.objects.active = first
    bpy.ops.object.mode_set(mode='EDIT')
    parent = None
    for index, name in enumerate(BONES):
        bone = armature.edit_bones.new(name)
        bone.head = (0.0, 0.0, 0.5 * index)
        bone.tail = (0.0, 0.0, 0.5 * (index + 1))
        if parent is not None:
            bone.parent = parent
            bone.use_connect = True
        parent = bone
    bpy.ops.object.mode_set(mode='OBJECT')
    for label, rig in rigs.items():
        for name, track in zip(BONES, keys):
            pose_bone = rig.pose.bones[name]
            pose_bone.rotation_mode = 'QUATERNION'
            for frame, q in zip(frames, track):
                pose_bone.rotation_quaternion = tuple(float(c) for c in q)
                pose_bone.keyframe_insert("rotation_quaternion", frame=float(frame), group=name)
        rig.animation_data.action.name = f"Capture ({label})"
    return rigs


def _trail(name, points, depth=0.015):
    curve = bpy.data.curves.new(name, 'CURVE')
    curve.dimensions = '3D'
    curve.bevel_depth = depth
    curve.bevel_resolution = 2
    spline = curve.splines.new('POLY')
    spline.points.add(len(points) - 1)
    spline.points.foreach_set("co", [c for p in points for c in (p.x, p.y, p.z, 1.0)])
    return link(bpy.data.objects.new(name, curve))


def add_trails(arrows, first, last, step=0.25):
    """"Trail (<label>)": a poly curve through the tip of each arrow at frames first, first + step, ..., last, as
    Blender plays the animation. Returns {label: trail object}."""
    scene = bpy.context.scene
    count = int(round((last - first) / step)) + 1
    frames = [first + step * k for k in range(count)]
    trails = {}
    for label in ("Blender", "Manifold Bézier"):
        obj = arrows[label]
        points = []
        for frame in frames:
            scene.frame_set(int(math.floor(frame)), subframe=frame - math.floor(frame))
            points.append(obj.matrix_world @ TIP)
        trails[label] = _trail(f"Trail ({label})", points)
    scene.frame_set(int(first))
    return trails
