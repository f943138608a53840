"""Step 1 of a bake: read and check every owner, changing nothing.

Everything the fit needs from Blender is read here, into the arrays of a FitSummary's plans (see :mod:`.summary`):
the keys, the values Blender plays at the key frames, the reference row whose winding the baked values continue,
what Blender plays at the bake frames when they are not the key frames, and the frames of the existing keys of every
channel; and, for the animator's rules, the locks, the Cycles modifiers, the selected span and how the untouched
animation meets it, the pinned keys, the original animation where the result blends into it, and (source VISUAL)
the evaluated rotation frame by frame. Any problem (linked data, non-finite keys, nothing to fit) raises FitError
naming the owner.
"""

import math
from dataclasses import dataclass

import bpy
import numpy as np

from .. import compat
from . import fitting
from . import modes as rotation_modes
from . import sparse
from .read import Channels
from .settings import FitError
from .summary import FitSummary, OwnerPlan, TrackPlan
from .summary import Message as M

AXES = "XYZ"


@dataclass
class _Seen:
    """An owner whose F-curves were already met (several IDs can share them), with its plan if it got one."""

    owner: object
    plan: object = None


def plan(owners, settings, scene, progress=None):
    """Read and check every owner. Returns a FitSummary holding the plans; raises FitError (naming the owner) for
    linked data or non-finite keys, or when there is nothing at all to do. Changes nothing (a visual source moves
    the scene through the frames and back). ``progress(done, total)``: frames sampled, for a visual source."""
    settings.check()
    if not owners:
        raise FitError("Nothing to fit: no objects or pose bones were given")
    summary = FitSummary(settings)
    seen = {}
    for owner in owners:
        _plan_owner(owner, settings, scene, summary, seen)
    if settings.target == "REPLACE":
        _note_other_users(summary)
    if not summary.plans:
        reasons = "; ".join(f"{label}: {reason}" for label, reason in summary.skipped) or "nothing to fit"
        raise FitError(M("Nothing to fit ({reasons})", reasons=reasons))
    if settings.source == "VISUAL":
        _sample_visual(summary, scene, progress)
    return summary


def _plan_owner(owner, settings, scene, summary, seen):
    """Add the plan of one owner to ``summary`` (or a skip reason, or a note that it shares F-curves already met)."""
    id_data = owner.id_data
    action, _slot = compat.action_and_slot(id_data)
    fcurves = compat.fcurves_for_id(id_data)
    visual = settings.source == "VISUAL"
    if (action is None or fcurves is None) and not visual:
        summary.skipped.append((owner.label, "no animation"))
        return
    _check_editable(id_data, action, settings)
    entry = _meet(owner, summary, seen)
    if entry is None:
        return
    rotation = _rotation_track(fcurves, owner, settings, scene, summary)
    if rotation is None:
        return
    location = None
    if settings.include_location:
        location = _location_track(fcurves, owner, settings, scene, summary) if fcurves is not None else None
        if location is None and fcurves is None:
            summary.notes.append(M("{owner}: location is not keyed, left as it is", owner=owner.label))
    entry.plan = OwnerPlan(
        owner.label, owner.rotation_mode, owner.group_name, rotation, location,
        owner=owner, action=action, slot_identifier=compat.slot_identifier(id_data),
    )
    summary.plans.append(entry.plan)


def _meet(owner, summary, seen):
    """Record ``owner`` as met and return its entry; or, when an owner animated by the same F-curves was met before
    (4.2: same action; 4.4+: same action and slot), note it and return None: those curves are fitted once, but a new
    action must still go to this ID too."""
    channels_key = compat.channels_key(owner.id_data)
    if channels_key is None:  # no action (a visual source): its own
        channels_key = ("ID", owner.id_data.name_full)
    key = (channels_key, owner.pose_bone.name if owner.pose_bone else None)
    first = seen.get(key)
    if first is None:
        seen[key] = _Seen(owner)
        return seen[key]
    summary.notes.append(M("{owner} shares its animation with {first}: fitted once", owner=owner.label,
                           first=first.owner.label))
    id_data = owner.id_data
    if first.plan is not None and all(id_data != other for other, _slot in first.plan.sharing_ids):
        first.plan.sharing_ids.append((id_data, compat.slot_identifier(id_data)))
    return None


def _check_editable(id_data, action, settings):
    if not _editable(id_data):
        raise FitError(_linked_message(id_data, "Object"))
    if action is not None and settings.target == "REPLACE" and not _editable(action):
        raise FitError(M("{linked}; use target 'New Action' to write a local copy",
                         linked=_linked_message(action, "Action")))


def _editable(id_data):
    return id_data.library is None and getattr(id_data, "is_editable", True)


def _linked_message(id_data, kind):
    library = id_data.library.filepath if id_data.library is not None else "an override"
    return M("{kind} {name!r} is linked from {library} and cannot be changed", kind=kind, name=id_data.name,
             library=library)


# ------------------------------------------------------------------------------------------------ rotation


def _rotation_track(fcurves, owner, settings, scene, summary):
    """The TrackPlan of the owner's rotation in its current mode, or None (skipped, with the reason noted)."""
    mode = owner.rotation_mode
    channels = Channels(fcurves, owner, rotation_modes.DATA_PATHS[mode], rotation_modes.CHANNEL_COUNTS[mode])
    visual = settings.source == "VISUAL"
    if not channels.keyed and not visual:
        summary.skipped.append((owner.label, M("no keys on {path}{hint}", path=channels.data_path,
                                               hint=_other_mode_hint(fcurves, owner))))
        return None
    if channels.keyed:
        _check_finite(channels, owner)
    locked = _locks(channels, owner, mode, summary)
    if locked is False:
        return None
    if visual:
        track = _visual_track(channels, owner, settings, scene, summary)
    else:
        track = _track_plan(channels, settings, scene, owner, summary, rotation=True)
    if track is None:
        return None
    track.locked = locked
    if any(fc is not None and len(fc.modifiers) for fc in channels.curves):
        if channels.has_modifiers(but=('CYCLES',) if track.periodic else ()):
            summary.notes.append(M(
                "{owner}: {path} has F-curve modifiers; the keys were fitted and the modifiers still apply on top "
                "of the baked keys", owner=owner.label, path=channels.data_path))
    # What Blender plays now: at the bake frames when they are not the key frames (the acceleration "before"),
    # and at the first bake frame, whose winding (Euler turns, quaternion sign) the baked values continue.
    if visual:
        track.reference = channels.sample(track.frames[:1])[0]
    elif track.on_keys:
        track.reference = track.key_values[0]
    else:
        track.played = channels.sample(track.frames)
        track.reference = track.played[0]
    if locked is not None:
        track.locked_values = _at_check_times(channels, track, np.flatnonzero(locked))
    return track


def _locks(channels, owner, mode, summary):
    """(channels,) bool of the channels kept as they are, None when there are none, or False when the owner is
    skipped for them: locked F-curves (``fcurve.lock``) are never written; in Euler modes the ``lock_rotation``
    axes keep their values too. A quaternion or axis-angle channel cannot be held on its own."""
    locked = channels.locked()
    reasons = {index: "F-curve locked" for index in np.flatnonzero(locked)}
    struct = owner.struct
    if mode in rotation_modes.EULER_ORDERS:
        for index, lock in enumerate(struct.lock_rotation):
            if lock and index not in reasons:
                locked[index] = True
                reasons[index] = f"lock_rotation {AXES[index]}"
    elif locked.any():
        summary.skipped.append((owner.label, M("{path}[{index}] is locked; in {mode} mode the other channels cannot "
                                               "be fitted without it", path=channels.data_path,
                                               index=int(np.flatnonzero(locked)[0]), mode=mode)))
        return False
    elif any(struct.lock_rotation):
        summary.notes.append(M("{owner}: lock_rotation is kept in Euler modes only; its {mode} rotation was "
                               "fitted whole", owner=owner.label, mode=mode))
    if not locked.any():
        return None
    if locked.all():
        summary.skipped.append((owner.label, M("every channel of {path} is locked", path=channels.data_path)))
        return False
    for index in sorted(reasons):
        summary.kept.append((owner.label, f"{channels.data_path}[{index}]", reasons[index]))
    return locked


def _at_check_times(channels, track, indices):
    """What Blender plays for the channels ``indices`` at the times the fit samples: the bake frames, the points
    between them and a little before and after each frame (NaN for the other channels)."""
    between = track.between()[0]
    before, after, _span = fitting.slope_offsets(track.frames, (track.key_frames[0], track.key_frames[-1]),
                                                 track.periodic)
    return {name: channels.sample(times, indices=set(int(i) for i in indices))
            for name, times in (("frames", track.frames), ("between", between), ("before", before),
                                ("after", after))}


def _location_track(fcurves, owner, settings, scene, summary):
    channels = Channels(fcurves, owner, "location", 3)
    if not channels.keyed:
        summary.notes.append(M("{owner}: location is not keyed, left as it is", owner=owner.label))
        return None
    _check_finite(channels, owner)
    track = _track_plan(channels, settings, scene, owner, summary, rotation=False)
    if track is None:
        return None
    locked = channels.locked() | np.array(owner.struct.lock_location[:], dtype=bool)
    if locked.any():
        track.locked = locked
        for index in np.flatnonzero(locked):
            why = "F-curve locked" if channels.curves[index] is not None and channels.curves[index].lock else \
                f"lock_location {AXES[index]}"
            summary.kept.append((owner.label, f"location[{index}]", why))
    return track


def _check_finite(channels, owner):
    try:
        channels.check_finite(owner.label)
    except ValueError as exc:
        raise FitError(str(exc)) from exc


def _track_plan(channels, settings, scene, owner, summary, rotation):
    """The keys and bake frames of one property, or None when there is nothing to bake (the reason noted)."""
    key_frames = channels.key_frames()
    if len(key_frames) < 2:
        summary.skipped.append(
            (owner.label, M("{path} has keys on fewer than two frames ({count})", path=channels.data_path,
                            count=len(key_frames)))
        )
        return None
    span = (float(key_frames[0]), float(key_frames[-1]))
    if settings.only_selected_keys:
        selected = channels.selected_frames()
        if len(selected) < 2:
            if len(selected):
                reason = M("only one selected key on {path} (frame {frame})", path=channels.data_path,
                           frame=f"{selected[0]:g}")
            else:
                reason = M("no selected keys on {path}", path=channels.data_path)
            summary.skipped.append((owner.label, reason))
            return None
        span = (float(selected[0]), float(selected[-1]))
    start, end = _range_for(settings, scene, span)
    if end < start:
        summary.skipped.append((owner.label, M("the chosen frame range does not overlap its keys ({path})",
                                               path=channels.data_path)))
        return None
    periodic = rotation and _looped(channels, settings, key_frames, owner, summary)
    fitted = key_frames
    if settings.only_selected_keys and not periodic:
        fitted = key_frames[(key_frames >= span[0] - fitting.FRAME_TOLERANCE)
                            & (key_frames <= span[1] + fitting.FRAME_TOLERANCE)]
    try:
        frames = fitting.bake_frames(start, end, settings.step, keys=fitted)
    except ValueError as exc:
        raise FitError(f"{owner.label}: {exc}") from exc
    if rotation and settings.key_style == "SPARSE":  # baked on the check times: the fit's values are the target
        frames = sparse.sample_times(frames, fitted)
    existing = [channels.existing_frames(index) for index in range(len(channels.curves))]
    track = TrackPlan(channels.data_path, fitted, channels.sample(fitted), frames, existing, periodic=periodic,
                      between_budget=fitting.between_budget(settings.key_style))
    if periodic:
        track.cycles_to_add = [index for index, modifier in enumerate(channels.cycles()) if modifier is None] \
            if any(modifier is not None for modifier in channels.cycles()) else []
        summary.looped.append(owner.label)
    if settings.mode == "SMOOTH" and settings.pin_key_type != "NONE":
        track.weights = _pins(channels, settings.pin_key_type, fitted)
    if settings.only_selected_keys and not periodic:
        _plan_joins(channels, track, span, (start, end))
    if settings.blend_in > 0.0 or settings.blend_out > 0.0:
        track.blend = _blend(channels, track, settings)
    return track


def _range_for(settings, scene, key_range):
    start, end = key_range
    if settings.frame_range == "SCENE":
        start, end = max(start, float(scene.frame_start)), min(end, float(scene.frame_end))
    elif settings.frame_range == "CUSTOM":
        start, end = max(start, float(settings.frame_start)), min(end, float(settings.frame_end))
    return start, end


def _looped(channels, settings, key_frames, owner, summary):
    """Whether the rotation is fitted as a closed loop: cyclic ALWAYS, or AUTO with a Cycles modifier on one of its
    F-curves (in plain repeat mode: the loop is the keyed range, repeated as it is)."""
    if settings.cyclic == "NEVER":
        return False
    modifiers = [m for m in channels.cycles() if m is not None]
    if settings.cyclic == "AUTO" and not modifiers:
        return False
    if settings.only_selected_keys:
        summary.notes.append(M("{owner}: only the selected keys are refitted, so the loop is left open",
                               owner=owner.label))
        return False
    for modifier in modifiers:
        modes = {modifier.mode_before, modifier.mode_after}
        if not modes <= {'REPEAT', 'NONE'} or modes == {'NONE'} or modifier.use_restricted_range:
            summary.notes.append(M("{owner}: its Cycles modifier does not simply repeat the keys ({before} before, "
                                   "{after} after, or a restricted range), so it was not fitted as a loop",
                                   owner=owner.label, before=modifier.mode_before.lower(),
                                   after=modifier.mode_after.lower()))
            return False
    if len(key_frames) < 4:
        summary.notes.append(M("{owner}: a loop needs keys on at least four frames (the last one closing it); "
                               "fitted open", owner=owner.label))
        return False
    return True


def _pins(channels, key_type, key_frames):
    """Smoothing weights of the keys: inf where some channel has a key of type ``key_type`` (interpolated exactly),
    1 elsewhere."""
    value = bpy.types.Keyframe.bl_rna.properties["type"].enum_items[key_type].value
    pinned = channels.frames_of_type(value)
    weights = np.ones(len(key_frames))
    if len(pinned):
        near = np.abs(key_frames[:, None] - pinned[None, :]).min(axis=1) <= fitting.FRAME_TOLERANCE
        weights[near] = np.inf
    return weights


def _plan_joins(channels, track, span, bake_range):
    """How the untouched animation meets the selected span at each end it has neighbours: its per-channel slope
    (the velocity the fit must match) and the outer handle of the key there (kept as it is)."""
    joins, handles = [None, None], [None, None]
    if bake_range[0] <= span[0] + fitting.FRAME_TOLERANCE and channels.keyed_before(span[0]):
        joins[0], handles[0] = channels.join(track.frames[0], "left")
    if bake_range[1] >= span[1] - fitting.FRAME_TOLERANCE and channels.keyed_after(span[1]):
        joins[1], handles[1] = channels.join(track.frames[-1], "right")
    track.joins, track.kept_handles = tuple(joins), tuple(handles)


def _blend(channels, track, settings):
    """The original animation where the result eases in from it (``blend_in`` frames from the start) and out to it
    (``blend_out`` frames before the end), as {times name: (weights, original values)} at the bake frames and the
    fit's other check times; the weights are smoothstep ramps (3s² - 2s³: C¹ at both ends of the ramp)."""
    start, end = track.frames[0], track.frames[-1]
    between = track.between()[0]
    before, after, _span = fitting.slope_offsets(track.frames, (track.key_frames[0], track.key_frames[-1]),
                                                 track.periodic)
    out = {}
    for name, times in (("frames", track.frames), ("between", between), ("before", before), ("after", after)):
        weights = np.ones(len(times))
        if settings.blend_in > 0.0:
            weights = np.minimum(weights, _smoothstep((times - start) / settings.blend_in))
        if settings.blend_out > 0.0:
            weights = np.minimum(weights, _smoothstep((end - times) / settings.blend_out))
        original = np.full((len(times), len(channels.curves)), np.nan)
        zone = weights < 1.0
        if zone.any():
            original[zone] = channels.sample(times[zone])
        out[name] = (weights, original)
    return out


def _smoothstep(s):
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def _other_mode_hint(fcurves, owner):
    """Names the rotation properties that are keyed although the current rotation mode does not use them."""
    if fcurves is None:
        return ""
    keyed = sorted(
        {
            path
            for path in set(rotation_modes.DATA_PATHS.values())
            if path != rotation_modes.DATA_PATHS[owner.rotation_mode]
            and any(fcurves.find(owner.data_path(path), index=i) is not None for i in range(4))
        }
    )
    if not keyed:
        return ""
    return M(" (it has keys on {paths}, which its rotation mode {mode} does not use)", paths=", ".join(keyed),
             mode=owner.rotation_mode)


def _note_other_users(summary):
    """Replacing keys changes every ID animated by the same F-curves (4.2: the same action; 4.4+: the same action
    and slot); name the ones that were not selected."""
    fitted = {plan.owner.id_data.name_full for plan in summary.plans}
    fitted.update(id_data.name_full for plan in summary.plans for id_data, _slot in plan.sharing_ids)
    keys = {compat.channels_key(plan.owner.id_data) for plan in summary.plans} - {None}
    others = sorted(
        obj.name for obj in bpy.data.objects if obj.name_full not in fitted and compat.channels_key(obj) in keys
    )
    if others:
        summary.notes.append(M("Also changed (same animation, not selected): {names}; use 'New Action' to keep them "
                               "as they were", names=", ".join(others)))


# --------------------------------------------------------------------------------------------------- visual


def _visual_track(channels, owner, settings, scene, summary):
    """A TrackPlan whose keys are the evaluated rotation on every bake frame (filled in by `_sample_visual`)."""
    if settings.frame_range == "SCENE":
        start, end = float(scene.frame_start), float(scene.frame_end)
    elif settings.frame_range == "CUSTOM":
        start, end = float(settings.frame_start), float(settings.frame_end)
    else:
        start, end = _visual_range(channels, owner, scene)
    if end <= start:
        summary.skipped.append((owner.label, M("the frame range {start}..{end} is empty", start=f"{start:g}",
                                               end=f"{end:g}")))
        return None
    try:
        frames = fitting.bake_frames(start, end, settings.step)
    except ValueError as exc:
        raise FitError(f"{owner.label}: {exc}") from exc
    existing = [channels.existing_frames(index) for index in range(len(channels.curves))]
    count = len(channels.curves)
    track = TrackPlan(channels.data_path, frames, np.zeros((len(frames), count)), frames, existing,
                      between_budget=fitting.between_budget(settings.key_style))
    _note_visual_sources(owner, channels, summary)
    return track


def _visual_range(channels, owner, scene):
    """The frames a visual bake covers by default: the owner's rotation keys, else its NLA strips, else the scene's
    frame range."""
    frames = channels.key_frames()
    if len(frames) >= 2:
        return float(frames[0]), float(frames[-1])
    adt = owner.id_data.animation_data
    strips = [strip for track in (adt.nla_tracks if adt is not None else ()) for strip in track.strips
              if not track.mute and not strip.mute]
    if strips:
        return float(min(s.frame_start for s in strips)), float(max(s.frame_end for s in strips))
    return float(scene.frame_start), float(scene.frame_end)


def _note_visual_sources(owner, channels, summary):
    """Say what still acts on the baked keys after a visual bake, as after Blender's Bake Action: constraints
    (not cleared), drivers (they override keys), NLA strips (under the active action)."""
    struct = owner.struct
    adt = owner.id_data.animation_data
    if len(struct.constraints):
        summary.notes.append(M("{owner}: its constraints still act on top of the baked keys (as after Bake Action "
                               "without Clear Constraints); mute them to see the keys alone", owner=owner.label))
    drivers = adt.drivers if adt is not None else ()
    if any(driver.data_path == channels.data_path for driver in drivers):
        summary.notes.append(M("{owner}: {path} is driven; its drivers still override the keys", owner=owner.label,
                               path=channels.data_path))
    if adt is not None and len(adt.nla_tracks) and owner.pose_bone is None:
        summary.notes.append(M("{owner}: its NLA strips still play under the active action", owner=owner.label))


def _sample_visual(summary, scene, progress):
    """The evaluated local rotation of every visual owner on each of its bake frames, through the depsgraph (as
    Blender's Bake Action with Visual Keying reads it: constraints, drivers, NLA and F-curve modifiers included),
    as key quaternions and key values; the scene is moved through the frames and back."""
    plans = [p for p in summary.plans if p.rotation.key_quaternions is None]
    if not plans:
        return
    frames = np.unique(np.concatenate([p.rotation.frames for p in plans]))
    samples = {id(p): np.empty((len(p.rotation.frames), 4)) for p in plans}
    positions = {id(p): np.searchsorted(frames, p.rotation.frames) for p in plans}
    wanted = {id(p): np.zeros(len(frames), dtype=bool) for p in plans}
    for p in plans:
        wanted[id(p)][positions[id(p)]] = True
    back = (scene.frame_current, scene.frame_subframe)
    try:
        for number, frame in enumerate(frames):
            whole = math.floor(frame)
            scene.frame_set(int(whole), subframe=float(frame - whole))
            depsgraph = bpy.context.evaluated_depsgraph_get()
            for p in plans:
                if wanted[id(p)][number]:
                    row = np.searchsorted(p.rotation.frames, frame)
                    samples[id(p)][row] = _evaluated_rotation(p.owner, depsgraph)
            if progress is not None:
                progress(number + 1, len(frames))
    finally:
        scene.frame_set(back[0], subframe=back[1])
    for p in plans:
        track = p.rotation
        quats = rotation_modes.sign_continuous(samples[id(p)])
        track.key_quaternions = quats
        track.key_values = rotation_modes.from_unit_quaternions(quats, p.rotation_mode, track.reference)
        track.reference = track.key_values[0]


def _evaluated_rotation(owner, depsgraph):
    """The owner's evaluated rotation in its own local space (the rotation its channels would need to hold to give
    what Blender shows), as a unit quaternion (w, x, y, z)."""
    evaluated = owner.id_data.evaluated_get(depsgraph)
    if owner.pose_bone is None:
        # world = parent's world @ parent inverse @ basis: the basis that gives what is shown, constraints included.
        matrix = evaluated.matrix_world
        if evaluated.parent is not None:
            matrix = evaluated.matrix_parent_inverse.inverted_safe() @ evaluated.matrix_local
    else:
        bone = evaluated.pose.bones[owner.pose_bone.name]
        matrix = evaluated.convert_space(pose_bone=bone, matrix=bone.matrix, from_space='POSE', to_space='LOCAL')
    return np.array(matrix.to_3x3().normalized().to_quaternion())
