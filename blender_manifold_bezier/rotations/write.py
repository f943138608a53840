"""Step 3 of a bake, the only one that changes Blender data: write every computed track as keys, into the owners'
own F-curves (REPLACE) or into copies of their actions (NEW_ACTION; an owner without an action, baked from a visual
source, gets a new one), and undo the copies if writing fails.

Keys are written in bulk with ``foreach_set``; keys outside the baked range are kept exactly, every attribute, and
so is the outer handle of a key where a selected span meets the untouched animation. Locked channels are never
written. A looped track's channels all get a Cycles modifier if some had one. What each channel plays is recorded
(`TrackPlan.written`) for the report's measures (`playback`).
"""

import functools

import bpy
import numpy as np

from .. import compat
from .fitting import FRAME_TOLERANCE
from .read import read_keys
from .settings import KEY_STYLES


def write(summary, *, new_action_suffix=None):
    """Write every computed track: into the owners' own F-curves (REPLACE) or into a copy of each action, assigned
    to the owners' IDs, the original kept with a fake user (NEW_ACTION). On a failure in NEW_ACTION the copies are
    removed and the original actions reassigned."""
    settings = summary.settings
    suffix = new_action_suffix or ("smoothed" if settings.mode == "SMOOTH" else "interpolated")
    copies = {}  # original action name_full -> (original, copy)
    created = []  # new actions of owners that had none
    reassigned = []  # (id_data, original action, slot identifier)
    try:
        for owner_plan in summary.plans:
            action = owner_plan.action
            if action is None:  # nothing to copy or replace: a new action either way
                action = _assign_new(owner_plan, created, reassigned)
            elif settings.target == "NEW_ACTION":
                action = assign_copy(owner_plan, suffix, copies, reassigned)
            _action, slot = compat.action_and_slot(owner_plan.owner.id_data)
            fcurves, groups = compat.ensure_fcurves_and_groups(action, slot)
            for track, frames, channel_write in _writes(owner_plan):
                summary.keys_written += write_channel(fcurves, groups, frames, channel_write, style=settings.key_style)
                summary.channels_written += 1
                track.written[channel_write.index] = channel_write.written
    except Exception:
        if settings.target == "NEW_ACTION" or created:
            roll_back(copies, reassigned, created)
        raise
    for original, copy in copies.values():
        original.use_fake_user = True
        summary.new_actions.append((original.name, copy.name))
    return summary


def assign_copy(owner_plan, suffix, copies, reassigned):
    """The copy of the owner's action (made once per action), assigned to the owner's ID and to the IDs sharing its
    F-curves; each reassignment is recorded for `roll_back`."""
    action = owner_plan.action
    if action.name_full not in copies:
        copies[action.name_full] = (action, compat.copy_action(action, f"{action.name}.{suffix}"))
    copy = copies[action.name_full][1]
    for user, slot_identifier in [(owner_plan.owner.id_data, owner_plan.slot_identifier)] + owner_plan.sharing_ids:
        if user.animation_data.action != copy:
            reassigned.append((user, action, slot_identifier))
            compat.assign_action(user, copy, slot_identifier)
    return copy


def _assign_new(owner_plan, created, reassigned):
    """A new action for an owner that has none (a visual bake of constraints, drivers or NLA strips), named as
    Blender names the actions it creates for keys, assigned to the owner's ID."""
    id_data = owner_plan.owner.id_data
    action = bpy.data.actions.new(f"{id_data.name}Action")
    created.append(action)
    reassigned.append((id_data, None, None))
    compat.assign_action(id_data, action)
    owner_plan.action = action
    return action


def roll_back(copies, reassigned, created=()):
    """Give the IDs their original actions back and remove the copies."""
    for id_data, action, slot_identifier in reversed(reassigned):
        if action is None:
            id_data.animation_data.action = None
        else:
            compat.assign_action(id_data, action, slot_identifier)
    for _original, copy in copies.values():
        bpy.data.actions.remove(copy)
    for action in created:
        bpy.data.actions.remove(action)


def _writes(owner_plan):
    """(track, bake frames, ChannelWrite) for every written channel of the owner's computed tracks (locked channels
    are skipped)."""
    out = []
    for track in (owner_plan.rotation, owner_plan.location):
        if track is None:
            continue
        result = track.result
        track.written = [None] * result.values.shape[1]
        check_times = track.between()[0] if track.between_budget is not None else ()
        if track.sparse is not None:  # Sparse keys: each channel gets its own keys' frames, values and handles
            for keys in track.sparse.keys.channels:
                out.append((track, keys.frames, ChannelWrite(
                    track.data_path, keys.index, keys.values, group=owner_plan.group_name,
                    existing_frames=track.existing_frames[keys.index], handles=(keys.left, keys.right, keys.aligned),
                    cycles=track.periodic and keys.index in track.cycles_to_add)))
            continue
        for index in track.written_channels:
            kept = tuple(None if handles is None else handles[index] for handles in track.kept_handles)
            out.append((
                track,
                track.frames,
                ChannelWrite(
                    track.data_path, index, result.values[:, index],
                    None if result.slopes is None else result.slopes[:, index], owner_plan.group_name,
                    track.existing_frames[index], kept_handles=kept,
                    cycles=track.periodic and index in track.cycles_to_add, check_times=check_times,
                ),
            ))
    return out


# ------------------------------------------------------------------------------------------------ one channel


class ChannelWrite:
    """Baked keys for one F-curve: ``values`` (k,) at the bake frames, and optional ``slopes`` (k,) per frame for
    handles along the spline; ``existing_frames``: the frames of the F-curve's current keys, if known."""

    def __init__(self, data_path, index, values, slopes=None, group="", existing_frames=None, kept_handles=(None, None),
                 cycles=False, check_times=(), handles=None):
        self.data_path = data_path
        self.index = index
        self.values = np.asarray(values, dtype=float)
        self.slopes = None if slopes is None else np.asarray(slopes, dtype=float)
        self.group = group
        #: the frames of the F-curve's keys if already read (saves reading them again), else None.
        self.existing_frames = existing_frames
        #: (x, y) of the outer handle to keep on the first / last baked key (a span's join), or None.
        self.kept_handles = kept_handles
        #: give the F-curve a Cycles modifier if it has none (a looped track).
        self.cycles = cycles
        #: times between the baked keys where Blender evaluates the written curve for the report (Auto Clamped).
        self.check_times = np.asarray(check_times, dtype=float)
        #: (left (k, 2), right (k, 2), aligned (k,)) the handles of Sparse keys, written as they are.
        self.handles = handles
        #: what the baked keys play, after `write_channel` (see `_written`).
        self.written = None


_KEY_ATTRIBUTE_NAMES = (
    "co", "handle_left", "handle_right", "handle_left_type", "handle_right_type", "interpolation", "easing", "type",
    "back", "amplitude", "period", "select_control_point", "select_left_handle", "select_right_handle",
)


def write_channel(fcurves, groups, frames, write, *, style="SPLINE", keep_outside=True):
    """Put the baked keys of ``write`` into its F-curve (created if missing, in its group).

    Keys of the F-curve outside [frames[0], frames[-1]] are kept exactly (every attribute) when ``keep_outside``;
    every key inside is replaced. Returns the number of keys written; ``write.written`` then holds what the baked
    keys play (co and handles)."""
    if style not in KEY_STYLES:
        raise ValueError(f"unknown key style {style!r}")
    frames = np.asarray(frames, dtype=float)
    fcurve = fcurves.find(write.data_path, index=write.index)
    if fcurve is None:
        fcurve = compat.new_fcurve(fcurves, groups, write.data_path, write.index, write.group)
    if write.cycles and not any(modifier.type == 'CYCLES' for modifier in fcurve.modifiers):
        fcurve.modifiers.new('CYCLES')
    layout = _key_attribute_layout()
    kept = _keys_outside(fcurve, frames, write.existing_frames, layout) if keep_outside else None
    new = _baked_attributes(frames, write.values, write.slopes, style, write.kept_handles, write.handles)
    points = fcurve.keyframe_points
    points.clear()
    if kept is None:
        _add_keys(points, new)
    else:
        _add_keys_between(points, new, kept, layout)
    # The keys are written in order (the bake frames and the kept keys are sorted and apart): recomputing the
    # handles is all fcurve.update() would do beyond sorting them again.
    points.handles_recalc()
    write.written = _written(fcurve, new, style, write.check_times)
    return len(frames)


def _written(fcurve, new, style, check_times):
    """What the baked keys play, for the report: {"co": (k, 2) the keys, "left", "right": their handles (None for
    straight lines), "between": None} as written; or, where Blender computes the handles (Auto Clamped), the keys
    and Blender's own evaluation of the F-curve at ``check_times`` ("between")."""
    co = new["co"]
    if style == "AUTO_CLAMPED":
        evaluate = fcurve.evaluate
        return {"co": co, "left": None, "right": None,
                "between": np.array([evaluate(time) for time in check_times.tolist()])}
    return {"co": co, "left": new.get("handle_left"), "right": new.get("handle_right"), "between": None}


@functools.cache
def _key_attribute_layout():
    """(name, dtype, components) of every writable Keyframe property we copy when keeping keys (read once)."""
    properties = bpy.types.Keyframe.bl_rna.properties
    layout = []
    for name in _KEY_ATTRIBUTE_NAMES:
        prop = properties[name]
        dtype = {"FLOAT": np.float32, "ENUM": np.int32, "BOOLEAN": bool}[prop.type]
        layout.append((name, dtype, max(getattr(prop, "array_length", 0), 1)))
    return layout


def _enum_value(prop, identifier):
    return bpy.types.Keyframe.bl_rna.properties[prop].enum_items[identifier].value


def _read_attributes(points, layout):
    count = len(points)
    out = {}
    for name, dtype, components in layout:
        buffer = np.empty(count * components, dtype=dtype)
        points.foreach_get(name, buffer)
        out[name] = buffer.reshape(count, components) if components > 1 else buffer
    return out


def _keys_outside(fcurve, frames, old_frames, layout):
    """Every attribute of the F-curve's keys before and after [frames[0], frames[-1]], as ({name: array} before,
    {name: array} after); None when there are none. ``old_frames``: the keys' frames if already read."""
    points = fcurve.keyframe_points
    if not len(points):
        return None
    if old_frames is None or len(old_frames) != len(points):
        old_frames, _values = read_keys(fcurve)
    before = old_frames < frames[0] - FRAME_TOLERANCE
    after = old_frames > frames[-1] + FRAME_TOLERANCE
    if not (before.any() or after.any()):
        return None
    attributes = _read_attributes(points, layout)
    return ({name: array[before] for name, array in attributes.items()},
            {name: array[after] for name, array in attributes.items()})


def _baked_attributes(frames, values, slopes, style, kept_handles=(None, None), handles=None):
    """{attribute: array} of the baked keys, for the attributes that differ from a fresh key's in ``style``;
    ``kept_handles``: (x, y) of the outer handle of the first / last key to keep (a join with untouched keys: that
    key's handles are then aligned, the inner one along the spline)."""
    count = len(frames)
    co = np.empty((count, 2), dtype=np.float32)
    co[:, 0] = frames
    co[:, 1] = values
    new = {"co": co}
    if style == "LINEAR":
        new["interpolation"] = np.full(count, _enum_value("interpolation", 'LINEAR'), dtype=np.int32)
    elif style == "SPLINE":
        # Handles a third of the way to the neighbouring keys, along the spline's per-channel velocity: the Bézier
        # segment then matches the spline's values and slopes at both keys.
        reach = np.diff(frames) / 3.0
        left = np.concatenate(([reach[0] if len(reach) else 1.0 / 3.0], reach))
        right = np.concatenate((reach, [reach[-1] if len(reach) else 1.0 / 3.0]))
        slopes = slopes if slopes is not None else np.zeros(count)
        new["handle_left"] = np.stack((frames - left, values - slopes * left), axis=1).astype(np.float32)
        new["handle_right"] = np.stack((frames + right, values + slopes * right), axis=1).astype(np.float32)
        aligned = _enum_value("handle_left_type", 'ALIGNED')
        new["handle_left_type"] = np.full(count, aligned, dtype=np.int32)
        new["handle_right_type"] = np.full(count, aligned, dtype=np.int32)
    elif style == "SPARSE":  # the handles `sparse` chose: Aligned where both share one slope, else Free
        left, right, aligned = handles
        new["handle_left"] = np.asarray(left, dtype=np.float32)
        new["handle_right"] = np.asarray(right, dtype=np.float32)
        kinds = np.where(aligned, _enum_value("handle_left_type", 'ALIGNED'),
                         _enum_value("handle_left_type", 'FREE')).astype(np.int32)
        new["handle_left_type"], new["handle_right_type"] = kinds, kinds.copy()
    if any(handle is not None for handle in kept_handles):
        _keep_outer_handles(new, frames, values, slopes, style, kept_handles)
    return new


def _keep_outer_handles(new, frames, values, slopes, style, kept_handles):
    """The first (last) key keeps its original left (right) handle; its other handle continues it along the same
    slope (the join's, which the fit matched), a third of the way to the next baked key; both aligned (free with
    linear keys, whose own handles only shape the untouched side)."""
    count = len(frames)
    for name in ("handle_left", "handle_right"):
        if name not in new:
            new[name] = new["co"].copy()
    for name in ("handle_left_type", "handle_right_type"):
        if name not in new:
            new[name] = np.full(count, _enum_value(name, 'AUTO_CLAMPED'), dtype=np.int32)
    kind = _enum_value("handle_left_type", 'FREE' if style == "LINEAR" else 'ALIGNED')
    for row, outer, inner, handle in ((0, "handle_left", "handle_right", kept_handles[0]),
                                      (count - 1, "handle_right", "handle_left", kept_handles[1])):
        if handle is None or count < 2:
            continue
        x, y = handle
        key_x, key_y = frames[row], values[row]
        slope = (key_y - y) / (key_x - x) if abs(key_x - x) > 0.0 else 0.0
        reach = (frames[1] - frames[0]) / 3.0 if row == 0 else (frames[-2] - frames[-1]) / 3.0
        new[outer][row] = (x, y)
        new[inner][row] = (key_x + reach, key_y + slope * reach)
        new["handle_left_type"][row] = kind
        new["handle_right_type"][row] = kind


def _add_keys(points, new):
    """The usual case, nothing to keep: keys added by add() are selected BEZIER/AUTO_CLAMPED keyframes, so only the
    attributes that differ from that are written."""
    points.add(len(new["co"]))
    for name, array in new.items():
        points.foreach_set(name, array.ravel())


def _add_keys_between(points, new, kept, layout):
    """The baked keys between the kept ones (``kept`` = (before, after) as from `_keys_outside`)."""
    kept_before, kept_after = kept
    n_before = len(kept_before["co"])
    count = len(new["co"])
    points.add(n_before + count + len(kept_after["co"]))
    merged = _read_attributes(points, layout)  # defaults of fresh keys
    inside = slice(n_before, n_before + count)
    for name in merged:
        if name in new:
            merged[name][inside] = new[name]
        merged[name][:n_before] = kept_before[name]
        merged[name][n_before + count:] = kept_after[name]
    if "handle_left" not in new:
        # Fresh keys' handles are garbage until update() recomputes auto handles; put them on the key.
        merged["handle_left"][inside] = new["co"]
        merged["handle_right"][inside] = new["co"]

    for name, array in merged.items():
        points.foreach_set(name, array.ravel())
