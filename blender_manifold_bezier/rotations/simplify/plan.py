"""Simplify Rotations, step 1: read and check every owner, changing nothing.

For each owner: its rotation F-curves in its rotation mode (and its location ones with include_location), their
keys and handles in bulk, and what Blender plays at every check time (:func:`.compute.check_times`), evaluated in
numpy as Blender does (:mod:`.bezier`) or with ``fcurve.evaluate`` where that cannot (easing interpolations,
extrapolation other than constant). Channels that are not written are noted on the plan: locked F-curves, muted
ones, unkeyed indices, and Euler axes locked with ``lock_rotation``; they play as they do now.
"""

from dataclasses import dataclass

import numpy as np

from ... import compat
from .. import modes as rotation_modes
from ..fitting import merge_frames
from ..settings import FitError
from . import bezier
from .compute import check_times
from .summary import ChannelPlan, OwnerPlan, SimplifySummary


@dataclass
class _Curve:
    """One channel as read: its F-curve (or None), its keys and why it is kept as it is ("" if written)."""

    fcurve: object
    keys: object
    kept: str
    current: float


def _interpolation_codes():
    import bpy

    items = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items
    return {items[name].value: code for name, code in
            (("CONSTANT", bezier.CONSTANT), ("LINEAR", bezier.LINEAR), ("BEZIER", bezier.BEZIER))}


def read_curve(fcurve, codes):
    """The CurveKeys of an F-curve, read in bulk (interpolations other than the three evaluated here get code -1)."""
    points = fcurve.keyframe_points
    n = len(points)
    arrays = {}
    for name in ("co", "handle_left", "handle_right"):
        buffer = np.empty(2 * n, dtype=np.float32)
        points.foreach_get(name, buffer)
        arrays[name] = buffer.astype(float).reshape(n, 2)
    raw = np.empty(n, dtype=np.int32)
    points.foreach_get("interpolation", raw)
    table = np.full(max(codes) + 2, -1, dtype=np.int64)  # Blender's codes -> ours; the last entry: the others
    table[list(codes)] = list(codes.values())
    interpolation = table[np.clip(raw, -1, len(table) - 1)]
    return bezier.CurveKeys(arrays["co"], arrays["handle_left"], arrays["handle_right"], interpolation)


def plan(owners, settings):
    """Read and check every owner. Returns a SimplifySummary holding the plans; raises FitError (naming the owner)
    for linked data or non-finite keys, or when there is nothing at all to do. Changes nothing."""
    settings.check()
    if not owners:
        raise FitError("Nothing to simplify: no objects or pose bones were given")
    summary = SimplifySummary(settings)
    codes = _interpolation_codes()
    seen = {}
    for owner in owners:
        _plan_owner(owner, settings, summary, seen, codes)
    if not summary.plans:
        reasons = "; ".join(f"{label}: {reason}" for label, reason in summary.skipped) or "nothing to simplify"
        raise FitError(f"Nothing to simplify ({reasons})")
    return summary


def _plan_owner(owner, settings, summary, seen, codes):
    id_data = owner.id_data
    action, _slot = compat.action_and_slot(id_data)
    fcurves = compat.fcurves_for_id(id_data)
    if action is None or fcurves is None:
        summary.skipped.append((owner.label, "no animation"))
        return
    _check_editable(id_data, action, settings)
    key = (compat.channels_key(id_data), owner.pose_bone.name if owner.pose_bone else None)
    if key in seen:
        first = seen[key]
        summary.notes.append(f"{owner.label} shares its animation with {first.label}: simplified once")
        if all(id_data != other for other, _slot in first.sharing_ids) and first.owner.id_data != id_data:
            first.sharing_ids.append((id_data, compat.slot_identifier(id_data)))
        return
    mode = owner.rotation_mode
    prop = rotation_modes.DATA_PATHS[mode]
    rotation = _curves(fcurves, owner, prop, rotation_modes.CHANNEL_COUNTS[mode], codes)
    data_path = owner.data_path(prop)
    if not any(curve.keys is not None and len(curve.keys) for curve in rotation):
        summary.skipped.append((owner.label, f"no keys on {data_path}"))
        return
    if mode in rotation_modes.EULER_ORDERS:
        for index, locked in enumerate(owner.struct.lock_rotation):
            if locked and not rotation[index].kept:
                rotation[index].kept = "lock_rotation"
    location = None
    if settings.include_location:
        location = _curves(fcurves, owner, "location", 3, codes)
        if not any(curve.keys is not None and len(curve.keys) for curve in location):
            summary.notes.append(f"{owner.label}: location is not keyed, left as it is")
            location = None
    curves = rotation + (location or [])
    for curve in curves:
        keys = curve.keys
        if keys is not None and not all(np.isfinite(a).all() for a in (keys.co, keys.handle_left, keys.handle_right)):
            raise FitError(f"{owner.label}: {curve.fcurve.data_path}[{curve.fcurve.array_index}] has non-finite keys")
    written = [curve for curve in curves if not curve.kept]
    stepped = [curve for curve in written
               if len(curve.keys) > 1 and np.any(curve.keys.interpolation[:-1] == bezier.CONSTANT)]
    if stepped:
        summary.skipped.append((owner.label, f"{stepped[0].fcurve.data_path} has constant (stepped) keys, which "
                                             "smooth Bézier keys cannot play"))
        return
    frames = [curve.keys.frames for curve in curves if curve.keys is not None and len(curve.keys)]
    key_frames = merge_frames(np.concatenate(frames))
    if len(key_frames) < 2:
        summary.skipped.append((owner.label, f"{data_path} has keys on fewer than two frames"))
        return
    if not any(not curve.kept for curve in rotation):
        summary.skipped.append((owner.label, f"every channel of {data_path} is kept as it is ("
                                             f"{', '.join(sorted({curve.kept for curve in rotation}))})"))
        return
    _candidates, samples, _index = check_times(key_frames)
    modified = [curve.fcurve for curve in curves if curve.fcurve is not None
                and any(m.type != 'CYCLES' for m in curve.fcurve.modifiers)]
    if modified:
        summary.notes.append(f"{owner.label}: {modified[0].data_path} has F-curve modifiers; the keys were "
                             "simplified and the modifiers still apply on top")
    cyclic = any(curve.fcurve is not None and any(m.type == 'CYCLES' for m in curve.fcurve.modifiers)
                 for curve in rotation)
    channels = [ChannelPlan(owner.data_path(name), index, 0 if curve.keys is None else len(curve.keys), curve.kept)
                for name, group in ((prop, rotation), ("location", location or []))
                for index, curve in enumerate(group)]
    kept = sorted({f"{c.data_path}[{c.index}] ({c.kept})" for c in channels if c.kept and c.keys_before})
    if kept:
        summary.notes.append(f"{owner.label}: kept as they are: {', '.join(kept)}")
    plan = OwnerPlan(
        owner.label, mode, owner.group_name, key_frames, samples,
        _played_all(rotation, samples), channels,
        location=None if location is None else _played_all(location, samples),
        cyclic=cyclic, owner=owner, action=action, slot_identifier=compat.slot_identifier(id_data),
        smoothed_handles=any(curve.fcurve is not None and curve.fcurve.auto_smoothing != 'NONE' for curve in rotation),
    )
    seen[key] = plan
    summary.plans.append(plan)


def _curves(fcurves, owner, prop, count, codes):
    data_path = owner.data_path(prop)
    current = owner.current_value(prop)
    out = []
    for index in range(count):
        fcurve = fcurves.find(data_path, index=index)
        if fcurve is None or not len(fcurve.keyframe_points):
            out.append(_Curve(fcurve, None, "not keyed", float(current[index])))
            continue
        kept = "locked" if fcurve.lock else ("muted" if fcurve.mute else "")
        out.append(_Curve(fcurve, read_curve(fcurve, codes), kept, float(current[index])))
    return out


def _played_all(curves, samples):
    """(M, len(curves)): what Blender plays on each channel at ``samples`` (channels keyed alike in one pass)."""
    plain = [curve.keys is not None and curve.kept != "muted" and curve.fcurve.extrapolation == 'CONSTANT'
             and not bezier.unsupported(curve.keys, samples).any() for curve in curves]
    if all(plain):
        return bezier.evaluate_many([curve.keys for curve in curves], samples)
    return np.stack([_played(curve, samples) for curve in curves], axis=1)


def _played(curve, samples):
    """What Blender plays on one channel at ``samples``."""
    if curve.keys is None or curve.kept == "muted":
        return np.full(len(samples), curve.current)
    values = bezier.evaluate(curve.keys, samples)
    slow = bezier.unsupported(curve.keys, samples)
    if curve.fcurve.extrapolation != 'CONSTANT':
        slow |= (samples < curve.keys.frames[0]) | (samples > curve.keys.frames[-1])
    for index in np.flatnonzero(slow):
        values[index] = curve.fcurve.evaluate(float(samples[index]))
    return values


def _check_editable(id_data, action, settings):
    if id_data.library is not None or not getattr(id_data, "is_editable", True):
        raise FitError(_linked_message(id_data, "Object"))
    if settings.target == "REPLACE" and (action.library is not None or not getattr(action, "is_editable", True)):
        raise FitError(_linked_message(action, "Action") + "; use target 'New Action' to write a local copy")


def _linked_message(id_data, kind):
    library = id_data.library.filepath if id_data.library is not None else "an override"
    return f"{kind} {id_data.name!r} is linked from {library} and cannot be changed"
