"""A demo scene for Fit Rotations (for the README pictures): the same keyed poses, Blender's curves vs ours.

    from rotation_demo_scene import build_rotation_demo_scene      # with scripts/ on sys.path, inside bpy
    objects = build_rotation_demo_scene()

Builds, in the current (preferably empty) file:

- "Arrow (Blender)" and "Arrow (Manifold Bézier)": two arrow meshes side by side with the same four keyed poses
  (large rotations, XYZ Euler, keys at frames 1, 13, 25, 49 -- non-uniform); the second is fitted with
  manifold_bezier.fit_rotations (Interpolate; it must be registered) and the first keeps Blender's per-channel curves;
- "Trail (Blender)" and "Trail (Manifold Bézier)": poly curves through the arrow tips at every frame (sub-sampled
  ``trail_step``), i.e. the path each tip sweeps, which shows the per-channel curves' detour and our smooth path;
- "Keys": small spheres at the tip positions of the keyed poses.

Returns a dict of those objects plus "frames" (first, last). Nothing is rendered here.
"""

import math

import bpy
import mathutils

POSES = ((1, (0.0, 0.0, 0.0)), (13, (math.radians(100), math.radians(20), math.radians(60))),
         (25, (math.radians(30), math.radians(-80), math.radians(170))), (49, (math.radians(-40), 0.0, math.radians(300))))
TIP = mathutils.Vector((0.0, 0.0, 1.5))


def _arrow_mesh(name):
    """A thin arrow along +Z (shaft and head), 1.5 long."""
    verts, faces = [], []
    segments = 12
    for ring, (radius, z) in enumerate(((0.05, 0.0), (0.05, 1.1), (0.16, 1.1))):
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


def _trail(name, points):
    curve = bpy.data.curves.new(name, 'CURVE')
    curve.dimensions = '3D'
    curve.bevel_depth = 0.015
    spline = curve.splines.new('POLY')
    spline.points.add(len(points) - 1)
    spline.points.foreach_set("co", [c for p in points for c in (p.x, p.y, p.z, 1.0)])
    obj = bpy.data.objects.new(name, curve)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def build_rotation_demo_scene(trail_step=0.25, spacing=2.5):
    scene = bpy.context.scene
    first, last = POSES[0][0], POSES[-1][0]
    scene.frame_start, scene.frame_end = first, last
    arrows = {}
    for index, label in enumerate(("Blender", "Manifold Bézier")):
        obj = bpy.data.objects.new(f"Arrow ({label})", _arrow_mesh(f"Arrow ({label})"))
        scene.collection.objects.link(obj)
        obj.location = (index * spacing, 0.0, 0.0)
        obj.rotation_mode = 'XYZ'
        for frame, euler in POSES:
            obj.rotation_euler = euler
            obj.keyframe_insert("rotation_euler", frame=frame)
        arrows[label] = obj

    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)
    arrows["Manifold Bézier"].select_set(True)
    bpy.context.view_layer.objects.active = arrows["Manifold Bézier"]
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window):
        result = bpy.ops.manifold_bezier.fit_rotations(mode='INTERPOLATE', step=1.0)
    if result != {'FINISHED'}:
        raise RuntimeError(f"fit_rotations returned {result}")

    out = dict(("Arrow (%s)" % label, obj) for label, obj in arrows.items())
    frames = []
    frame = float(first)
    while frame <= last + 1e-9:
        frames.append(frame)
        frame += trail_step
    for label, obj in arrows.items():
        points = []
        for frame in frames:
            scene.frame_set(int(frame), subframe=frame - int(frame))
            points.append(obj.matrix_world @ TIP)
        out[f"Trail ({label})"] = _trail(f"Trail ({label})", points)
    keys_mesh = bpy.data.meshes.new("Keys")
    keys = bpy.data.objects.new("Keys", keys_mesh)
    scene.collection.objects.link(keys)
    tips = []
    for obj in arrows.values():
        for frame, _euler in POSES:
            scene.frame_set(frame)
            tips.append(tuple(obj.matrix_world @ TIP))
    keys_mesh.from_pydata(tips, [], [])
    out["Keys"] = keys
    out["frames"] = (first, last)
    scene.frame_set(first)
    return out
