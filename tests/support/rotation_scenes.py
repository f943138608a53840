"""Scene builders and readers for the fit_rotations tests (bpy).

Deliberately independent of the add-on's own compat and key-reading modules: keys are made with keyframe_insert (as
a user would), and read back through bpy_extras.anim_utils (slotted channelbags, 4.4+) or action.fcurves (4.2).
"""

import bpy
import mathutils
import numpy as np

HAS_SLOTS = bpy.app.version >= (4, 4, 0)
EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
ROTATION_MODES = ("QUATERNION", "AXIS_ANGLE") + EULER_ORDERS
PROPERTY = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}
PROPERTY.update({order: "rotation_euler" for order in EULER_ORDERS})


def fcurves_of(id_data):
    adt = id_data.animation_data
    if adt is None or adt.action is None:
        return None
    if not HAS_SLOTS:
        return adt.action.fcurves
    from bpy_extras import anim_utils

    channelbag = anim_utils.action_get_channelbag_for_slot(adt.action, adt.action_slot)
    return None if channelbag is None else channelbag.fcurves


def keys_of(fcurve):
    """(frames, values) of an F-curve's keys (float64 copies of the float32 data)."""
    co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
    fcurve.keyframe_points.foreach_get("co", co)
    co = co.astype(float).reshape(-1, 2)
    return co[:, 0], co[:, 1]


def key_snapshot(id_data):
    """Every attribute of every key of every F-curve of an ID, as bytes: equal snapshots mean bit-identical keys."""
    fcurves = fcurves_of(id_data)
    out = {}
    for fcurve in fcurves or ():
        points = fcurve.keyframe_points
        entry = []
        for name, dtype, size in (
            ("co", np.float32, 2), ("handle_left", np.float32, 2), ("handle_right", np.float32, 2),
            ("interpolation", np.int32, 1), ("handle_left_type", np.int32, 1), ("handle_right_type", np.int32, 1),
            ("type", np.int32, 1), ("easing", np.int32, 1),
        ):
            buffer = np.empty(len(points) * size, dtype=dtype)
            points.foreach_get(name, buffer)
            entry.append(buffer.tobytes())
        out[(fcurve.data_path, fcurve.array_index)] = (fcurve.group.name if fcurve.group else None, tuple(entry))
    return out


def values_of(struct, mode, quat):
    """Property values in rotation ``mode`` for a mathutils quaternion, via mathutils."""
    q = mathutils.Quaternion(quat)
    if mode == "QUATERNION":
        return tuple(q)
    if mode == "AXIS_ANGLE":
        axis, angle = q.to_axis_angle()
        return (angle,) + tuple(axis)
    return tuple(q.to_euler(mode))


def quaternion_of(mode, values):
    """Unit quaternion (w, x, y, z) of property values in ``mode``, via mathutils."""
    if mode == "QUATERNION":
        return np.array(mathutils.Quaternion(values).normalized())
    if mode == "AXIS_ANGLE":
        return np.array(mathutils.Quaternion(mathutils.Vector(values[1:]), values[0]))
    return np.array(mathutils.Euler(values, mode).to_quaternion())


def angle(q1, q2):
    """Rotation angles (radians) between quaternion arrays, normalized first (sign-insensitive; the atan2 form,
    accurate near zero)."""
    q1 = np.asarray(q1, float) / np.linalg.norm(q1, axis=-1, keepdims=True)
    q2 = np.asarray(q2, float) / np.linalg.norm(q2, axis=-1, keepdims=True)
    q2 = np.where((np.sum(q1 * q2, axis=-1) < 0.0)[..., None], -q2, q2)
    return 4.0 * np.arctan2(np.linalg.norm(q1 - q2, axis=-1), np.linalg.norm(q1 + q2, axis=-1))


def key_rotation(struct, frame, mode, quat):
    """Key ``struct``'s rotation at ``frame`` (keyframe_insert, as a user would)."""
    setattr(struct, PROPERTY[mode], values_of(struct, mode, quat))
    struct.keyframe_insert(PROPERTY[mode], frame=frame, group=getattr(struct, "name", ""))


def keyed(name, mode, frames, quats):
    """An object keyed at ``frames`` with the rotations ``quats``; Euler keys in a continuous winding (each the
    triple nearest the previous one, as rotating an object in Blender keys them)."""
    obj = new_object(name, mode)
    previous = None
    for frame, q in zip(frames, quats):
        if mode in EULER_ORDERS:
            euler = mathutils.Quaternion(q).to_euler(mode, previous) if previous is not None else \
                mathutils.Quaternion(q).to_euler(mode)
            obj.rotation_euler = euler
            previous = obj.rotation_euler.copy()
            obj.keyframe_insert("rotation_euler", frame=frame)
        else:
            key_rotation(obj, frame, mode, q)
    return obj


def new_object(name="Thing", mode="XYZ"):
    obj = bpy.data.objects.new(name, None)
    bpy.context.scene.collection.objects.link(obj)
    obj.rotation_mode = mode
    return obj


def select_objects(*objects):
    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)
    for obj in objects:
        obj.select_set(True)
    if objects:
        bpy.context.view_layer.objects.active = objects[0]


def new_armature(name="Rig", bone_names=("Bone",)):
    armature = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, armature)
    bpy.context.scene.collection.objects.link(obj)
    select_objects(obj)
    bpy.ops.object.mode_set(mode='EDIT')
    for i, bone_name in enumerate(bone_names):
        bone = armature.edit_bones.new(bone_name)
        bone.head = (i, 0.0, 0.0)
        bone.tail = (i, 0.0, 1.0)
    bpy.ops.object.mode_set(mode='OBJECT')
    return obj


def enter_pose_mode(armature, selected_bones):
    select_objects(armature)
    bpy.ops.object.mode_set(mode='POSE')
    for bone in armature.pose.bones:
        selected = bone.name in selected_bones
        if bpy.app.version >= (5, 0, 0):
            bone.select = selected
        else:
            bone.bone.select = selected


def smooth_rotations(n, seed=0, speed=0.35):
    """n unit quaternions of a random smooth path, consecutive ones about `speed` rad apart (never a half-turn)."""
    rng = np.random.default_rng(seed)
    q = mathutils.Quaternion(rng.normal(size=4)).normalized()
    out = [np.array(q)]
    axis = mathutils.Vector(rng.normal(size=3)).normalized()
    for _ in range(n - 1):
        axis = (axis + mathutils.Vector(rng.normal(size=3)) * 0.5).normalized()
        q = q @ mathutils.Quaternion(axis, speed * (0.7 + 0.6 * rng.random()))
        out.append(np.array(q))
    return np.array(out)


def run_fit(**kwargs):
    """bpy.ops.manifold_bezier.fit_rotations as a button click runs it: in the window context and with undo=True
    (a Python call pushes no undo step unless asked: the wrapper's second positional argument)."""
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window):
        return bpy.ops.manifold_bezier.fit_rotations('EXEC_DEFAULT', True, **kwargs)


def undo():
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window):
        return bpy.ops.ed.undo()


def undo_push(message="test setup"):
    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window):
        return bpy.ops.ed.undo_push(message=message)


def played(id_data, data_path, mode, frames):
    """(len(frames), channels) values Blender plays (fcurve.evaluate, modifiers included; the property's current
    value for an unkeyed channel) and the unit quaternions they make, via mathutils."""
    fcurves = fcurves_of(id_data)
    count = 3 if mode in EULER_ORDERS else 4
    curves = [fcurves.find(data_path, index=i) for i in range(count)]
    struct = id_data.path_resolve(data_path.rpartition(".")[0]) if "." in data_path else id_data
    current = getattr(struct, data_path.rpartition(".")[2])
    values = np.array([[curves[i].evaluate(float(f)) if curves[i] is not None else current[i] for i in range(count)]
                       for f in frames])
    return values, np.array([quaternion_of(mode, row) for row in values])


def _body_rotation_vector(a, b):
    """log(a⁻¹ b) (3,) of unit quaternions a, b (w, x, y, z): the rotation from a to b in a's frame."""
    w1, v1 = a[0], a[1:]
    w2, v2 = b[0], b[1:]
    w = w1 * w2 + v1 @ v2
    v = w1 * v2 - w2 * v1 - np.cross(v1, v2)
    if w < 0.0:
        w, v = -w, -v
    return 2.0 * np.arctan2(np.linalg.norm(v), w) * v / max(np.linalg.norm(v), 1e-300)


def velocity_jump(obj, mode, frame, h=0.02):
    """The jump (rad/frame) of the angular velocity that Blender plays across ``frame`` (one-sided differences)."""
    _v, q = played(obj, PROPERTY[mode], mode, [frame - 2 * h, frame - h, frame, frame + h, frame + 2 * h])
    return float(np.linalg.norm(_body_rotation_vector(q[2], q[3]) / h - _body_rotation_vector(q[1], q[2]) / h))


class Recorder:
    """A stand-in for a UILayout that records what is drawn: (name, args, keywords) per call."""

    def __init__(self, log):
        object.__setattr__(self, "log", log)

    def __getattr__(self, name):
        if name in ("row", "column", "box", "split", "grid_flow"):
            return lambda *a, **k: Recorder(self.log)
        return lambda *a, **k: self.log.append((name, a, k))

    def __setattr__(self, name, value):
        pass  # layout settings (use_property_split, scale_y, ...) are not recorded


def report_degrees(lines):
    """(deviation at the keys, deviation between the baked keys) in degrees, from a Fit Rotations report."""
    line = next(line for line in lines if line.startswith("Max deviation from the keys"))
    at_keys = float(line.split(":")[1].split("°")[0])
    between = float(line.split("between the baked keys ")[1].split("°")[0]) if "between the baked keys" in line \
        else float("nan")
    return at_keys, between
