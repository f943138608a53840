"""Step 2 of a bake: fit and sample every planned track. Numpy only: it works on the arrays the plan read (see
:mod:`.summary`) and imports nothing that imports bpy or mathutils, so it also runs without Blender.

On the way each rotation passes one conversion each way: key values -> unit quaternions (`modes.to_quaternions`,
the one normalization), and the spline's samples -> channel values (in `fitting`); the core makes the keys
sign-continuous, and the samples are made so once.

The animator's rules (`fitting.Shape`): holds and clamped tangents (`core.clamped`), closed loops, pinned keys
(weights), the velocity of the untouched animation at the ends of a selected span, locked channels, and blending
into the original animation.
"""

import re
from contextlib import contextmanager

import numpy as np

from ..core import quaternion
from . import fitting
from . import modes as rotation_modes
from . import sparse, spline_choice
from .settings import FitError

#: rotation tracks fitted per vectorized call (the progress counter moves once per call).
TRACKS_PER_CALL = 100
#: baked values closer than this to a key's own value (on an exactly interpolated key) are written as the key's
#: value itself, bit for bit: interpolation reproduces every key exactly as Blender plays it.
SNAP = 1e-5


def compute(summary, progress=None):
    """Fill in every plan's results (nothing in Blender is read or changed). ``progress(done, total)`` is called as
    owners are done. Raises FitError naming the owner (and frames) for data the core rejects (e.g. keys a half-turn
    apart).

    Rotation tracks keyed on the same frames and baked on the same frames, with no rule of their own (a whole
    armature of motion capture) are fitted together, in one vectorized call per TRACKS_PER_CALL tracks."""
    settings = summary.settings
    _convert_keys(summary.plans)
    spline_choice.choose(summary)  # each owner's spline, natural or optimal
    total = len(summary.plans)
    done = 0
    for members in _groups(summary.plans):
        for start in range(0, len(members), TRACKS_PER_CALL):
            chunk = members[start : start + TRACKS_PER_CALL]
            _fit_rotations(chunk, settings)
            for owner_plan in chunk:
                if owner_plan.location is not None:
                    _fit_location(owner_plan, settings)
            done += len(chunk)
            if progress is not None:
                progress(done, total)
    return summary


def _special(track):
    """Whether a track has a rule of its own (it is then fitted on its own)."""
    return (track.periodic or track.weights is not None or any(j is not None for j in track.joins)
            or track.locked is not None or track.blend is not None)


def _convert_keys(plans):
    """Every owner's rotation keys as unit quaternions (``track.unit_keys``), converted (and checked) before
    anything is fitted."""
    for owner_plan in plans:
        track = owner_plan.rotation
        with _naming(owner_plan):
            track.unit_keys = track.key_quaternions if track.key_quaternions is not None else \
                _to_quaternions(track.key_values, owner_plan.rotation_mode, track.key_frames)


def _groups(plans):
    """Lists of owner plans whose rotations share their key and bake frames, spline and no rule of their own."""
    groups = {}
    for number, owner_plan in enumerate(plans):
        track = owner_plan.rotation
        key = ("own", number) if _special(track) else (track.key_frames.tobytes(), track.frames.tobytes(),
                                                       owner_plan.spline)
        groups.setdefault(key, []).append(owner_plan)
    return list(groups.values())


def _to_quaternions(values, mode, frames):
    """Unit quaternions of key values; a zero quaternion key is named by its frame."""
    try:
        return rotation_modes.to_quaternions(values, mode)
    except ValueError:
        if mode == "QUATERNION":  # (the norms only on this path: converting whole captures is the usual case)
            bad = np.flatnonzero(~(np.linalg.norm(values, axis=1) >= 1e-12))
            if len(bad):
                raise ValueError(f"the key at frame {frames[bad[0]]:g} is a zero quaternion: it is not a rotation") \
                    from None
        raise


def _shape(settings, track, spline="natural"):
    fixed = None
    if any(j is not None for j in track.joins):
        fixed = np.zeros(len(track.key_frames), dtype=bool)
        fixed[0], fixed[-1] = track.joins[0] is not None, track.joins[1] is not None
    return fitting.Shape(
        cutoff_period=settings.cutoff_period if settings.mode == "SMOOTH" else None,
        tangents=settings.tangents, periodic=track.periodic, weights=track.weights, fixed=fixed,
        slopes=settings.key_style == "SPLINE", deviations=False,  # `playback` measures what is played instead
        between_budget=fitting.between_budget(settings.key_style), method=spline,
    )


def _fit_rotations(plans, settings):
    """Fit the rotation tracks of the owner plans ``plans`` (sharing key and bake frames and shape) and measure their
    angular acceleration before and after."""
    first = plans[0].rotation
    shape = _shape(settings, first, plans[0].spline)
    keys = np.stack([p.rotation.unit_keys for p in plans])
    for index, owner_plan in enumerate(plans):  # one copy of the keys (the tracks' own are freed for the fit)
        owner_plan.rotation.unit_keys = keys[index]
    velocities = None
    if shape.fixed is not None:
        velocities = np.stack([_join_velocities(p.rotation, p.rotation_mode) for p in plans])
    try:
        results = fitting.fit_rotation_tracks(
            first.key_frames, keys, first.frames, modes=[p.rotation_mode for p in plans], shape=shape,
            references=[p.rotation.reference for p in plans], velocities=velocities,
            whats=[f"{p.label} ({p.rotation.data_path})" for p in plans],
            locks=[_lock(p.rotation) for p in plans], between=first.between(),
        )
    except ValueError as exc:
        raise FitError(_frames_named(str(exc), first.key_frames, keys)) from exc
    if shape.method == "optimal":
        spline_choice.compare(plans, keys, shape, first.key_frames, first.frames)
    for owner_plan, result in zip(plans, results):
        track = owner_plan.rotation
        track.result = result
        track._between = first.between()  # the same frames: the same check points (write and playback use them)
        if track.blend is not None:
            _blend(track, owner_plan.rotation_mode)
        _snap(track, shape)
        owner_plan.accel_after = result.acceleration
        # Baking on the key frames: what Blender plays there is the keys themselves.
        owner_plan.accel_before = (result.key_acceleration if track.on_keys
                                   else _played_acceleration(track, owner_plan.rotation_mode))
    if settings.key_style == "SPARSE":
        sparse.reduce(plans, settings)


def _join_velocities(track, mode):
    """Body angular velocities (n, 3) at the span's ends that match the untouched animation (its per-channel
    slopes there); zero where no join is asked."""
    out = np.zeros((len(track.key_frames), 3))
    for end, row in ((0, 0), (1, -1)):
        slopes = track.joins[end]
        if slopes is not None:
            out[row] = _channel_velocity(track.key_values[row], slopes, mode)
    return out


def _channel_velocity(values, slopes, mode, eps=1e-6):
    """The body angular velocity (3,) of a rotation whose channel values (channels,) in ``mode`` change at
    ``slopes`` per frame (central differences; quaternion channels are normalized as Blender plays them)."""
    before = rotation_modes.to_quaternions((values - eps * slopes)[None], mode)[0]
    after = rotation_modes.to_quaternions((values + eps * slopes)[None], mode)[0]
    if np.dot(before, after) < 0.0:
        after = -after
    return quaternion.to_rotvec(quaternion.conjugate_multiply(before, after)) / (2 * eps)


def _lock(track):
    if track.locked is None:
        return None
    values = track.locked_values
    return fitting.Lock(track.locked, values["frames"], values["between"], values["before"], values["after"])


def _blend(track, mode):
    """Ease the baked channels from the original animation (weight 0) to the fit (weight 1), channel by channel
    like Butterworth's Blend In/Out, with smoothstep weights (C¹); the slopes and the points checked between the
    keys follow."""
    result = track.result
    weights, original = track.blend["frames"]
    zone = weights < 1.0
    if not zone.any():
        return
    fitted = result.values.copy()
    w = weights[zone, None]
    result.values[zone] = (1.0 - w) * original[zone] + w * fitted[zone]
    if result.slopes is not None:
        w_before, o_before = track.blend["before"]
        w_after, o_after = track.blend["after"]
        before, after, span = fitting.slope_offsets(track.frames, (track.key_frames[0], track.key_frames[-1]),
                                                    track.periodic)
        o_slope = (o_after - o_before) / span[:, None]
        w_slope = (w_after - w_before) / span
        slopes = result.slopes
        blended = (1.0 - weights[:, None]) * o_slope + weights[:, None] * slopes + w_slope[:, None] * (
            fitted - original)
        result.slopes = np.where(zone[:, None], blended, slopes)
    w_between, o_between = track.blend["between"]
    zone_between = w_between < 1.0
    if zone_between.any():
        times = track.between()[0][zone_between]
        guess = np.stack([np.interp(times, track.frames, channel) for channel in fitted.T], axis=1)
        fit_between = rotation_modes.from_unit_quaternions_near(result.between_samples[zone_between], mode, guess)
        w = w_between[zone_between, None]
        mixed = (1.0 - w) * o_between[zone_between] + w * fit_between
        result.between_samples = result.between_samples.copy()
        result.between_samples[zone_between] = rotation_modes.to_quaternions(mixed, mode)
    result.samples = rotation_modes.to_quaternions(result.values, mode)


def _snap(track, shape):
    """Write exactly interpolated keys with their own values, bit for bit, where the bake is within SNAP of them; and
    the keys where a selected span joins the untouched animation always (the same rotation: the bake may have
    reached it in another Euler winding, but the untouched side must see its own key)."""
    result = track.result
    exact = np.ones(len(track.key_frames), dtype=bool) if shape.cutoff_period is None else (
        np.isinf(shape.weights) if shape.weights is not None else np.zeros(len(track.key_frames), dtype=bool))
    for end, row in ((0, 0), (1, -1)):
        if track.joins[end] is not None and track.key_quaternions is None and len(result.values):
            result.values[row] = track.key_values[row]
    if not exact.any() or track.key_quaternions is not None:
        return
    index = np.searchsorted(result.frames, track.key_frames)
    index = np.minimum(index, len(result.frames) - 1)
    on_grid = exact & (np.abs(result.frames[index] - track.key_frames) <= fitting.FRAME_TOLERANCE)
    rows, keys = index[on_grid], track.key_values[on_grid]
    close = np.all(np.abs(result.values[rows] - keys) <= SNAP, axis=1)
    if close.any():
        result.values[rows[close]] = keys[close]


def _fit_location(owner_plan, settings):
    track = owner_plan.location
    shape = _shape(settings, track)
    velocities = None
    if shape.fixed is not None:  # each channel joins the untouched animation with its own slope
        velocities = np.zeros((len(track.key_frames), track.key_values.shape[1]))
        for end, row in ((0, 0), (1, -1)):
            if track.joins[end] is not None:
                velocities[row] = track.joins[end]
    with _naming(owner_plan):
        track.result = fitting.fit_vector_track(track.key_frames, track.key_values, track.frames, shape=shape,
                                                what=f"{owner_plan.label} ({track.data_path})",
                                                velocities=velocities)
    if track.blend is not None:
        weights, original = track.blend["frames"]
        zone = weights < 1.0
        w = weights[zone, None]
        track.result.values[zone] = (1.0 - w) * original[zone] + w * track.result.values[zone]
    _snap(track, shape)


def _played_acceleration(track, mode):
    """Mean square angular acceleration of the motion as Blender plays it now at the bake frames (per-channel curves,
    normalized); NaN if it passes through a zero quaternion or was not read (a visual source)."""
    values = track.played
    if values is None or (mode == "QUATERNION" and not np.all(np.linalg.norm(values, axis=1) > 1e-12)):
        return float("nan")
    return fitting.mean_square_angular_acceleration(rotation_modes.to_quaternions(values, mode), track.frames)


def _frames_named(message, frames, keys):
    """The core's message with key indices replaced by frames: a pair of keys a half-turn apart, or a segment whose
    control points are too far apart."""
    match = re.search(r"points (\d+) and (\d+)", message)
    if match and "half-turn" in message:
        i, j = int(match.group(1)), int(match.group(2))
        if j < len(frames):
            prefix = message[:match.start()].rstrip(": ")
            return (f"{prefix}: the keys at frames {frames[i]:g} and {frames[j]:g} are a half-turn apart, so the "
                    "rotation between them is ambiguous; add a key in between")
    match = re.search(r"segment (\d+)(?: of track \(?[\d, ]*\)?)? \(times ([-\d.e+]+) to ([-\d.e+]+)\)", message)
    if match:
        prefix = message[:match.start()].rstrip(": ")
        return (f"{prefix}: between frames {match.group(2)} and {match.group(3)} the rotation turns too far for the "
                "spline (its control points would be a half-turn apart); add a key in between")
    return message


@contextmanager
def _naming(owner_plan):
    """Turn a ValueError raised inside into a FitError that starts with the owner's label."""
    label = owner_plan.label
    try:
        yield
    except ValueError as exc:
        message = str(exc)
        raise FitError(message if message.startswith(label) else f"{label}: {message}") from exc
