"""What Blender plays after writing, for the report (numpy only): the written keys evaluated as Blender evaluates an
F-curve (cubic Bézier segments through the keys and their handles, or straight lines), compared with the original
keys at the key frames and with the spline between the baked keys.

So the report's deviations are those of what is played, not of the spline: a key off the bake grid, an Auto Clamped
curve drifting from the spline between its keys, float32 rounding all show. Where this add-on writes the handles
(Spline Handles, Linear) the written keys and handles are evaluated here; where Blender computes them (Auto Clamped),
`write` has Blender evaluate the written F-curves at the check points (`fitting.between_times`, `between_budget`). (F-curve modifiers
are not applied: the report says when there are any.)
"""

import numpy as np

from . import fitting
from . import modes as rotation_modes
from . import sparse


def measure(summary):
    """Fill in played_deviation and between_deviation of every written track's result."""
    for owner_plan in summary.plans:
        track = owner_plan.rotation
        if track.written is not None and track.sparse is not None:
            sparse.measure(owner_plan)
        elif track.written is not None:
            _measure_rotation(track, owner_plan.rotation_mode)
        if owner_plan.location is not None and owner_plan.location.written is not None:
            _measure_location(owner_plan.location)
    return summary


def bezier_segments(co, left, right, segment, s):
    """Values at parameter ``s`` (m,) in [0, 1] of time along segments ``segment`` (m,) of keys co (k, 2) with
    handles left, right (k, 2) (left None: collinear with the right handle, a third of the way to the previous
    key). Straight lines if both handles are None."""
    # Only the segments asked for are gathered (then in float64).
    p0, p3 = np.asarray(co)[segment].astype(float), np.asarray(co)[segment + 1].astype(float)
    if right is None:
        return p0[:, 1] + s * (p3[:, 1] - p0[:, 1])
    p1 = np.asarray(right)[segment].astype(float)
    if left is None:
        dx = p3[:, 0] - p0[:, 0]
        next_right = np.asarray(right)[segment + 1].astype(float)
        reach = np.maximum(next_right[:, 0] - p3[:, 0], 1e-12)
        slope = (next_right[:, 1] - p3[:, 1]) / reach
        p2 = np.stack((p3[:, 0] - dx / 3.0, p3[:, 1] - slope * dx / 3.0), axis=1)
    else:
        p2 = np.asarray(left)[segment + 1].astype(float)
    u = _parameter(p0[:, 0], p1[:, 0], p2[:, 0], p3[:, 0], p0[:, 0] + s * (p3[:, 0] - p0[:, 0]), s)
    v = 1.0 - u
    return v**3 * p0[:, 1] + 3.0 * v * v * u * p1[:, 1] + 3.0 * v * u * u * p2[:, 1] + u**3 * p3[:, 1]


def _parameter(x0, x1, x2, x3, x, s):
    """The Bézier parameter where the segment's x(u) = x: s itself when the handles are a third of the way (x is then
    linear in u, as for every key this add-on writes), else by bisection (x(u) increases: Blender keeps handles
    within their segment)."""
    dx = x3 - x0
    tolerance = 1e-4 * np.abs(dx) + _float32_tolerance(x3)
    linear = (np.abs(x1 - x0 - dx / 3.0) <= tolerance) & (np.abs(x3 - x2 - dx / 3.0) <= tolerance)
    if linear.all():
        return s
    low, high = np.zeros(len(x)), np.ones(len(x))
    for _ in range(50):
        middle = 0.5 * (low + high)
        v = 1.0 - middle
        value = v**3 * x0 + 3.0 * v * v * middle * x1 + 3.0 * v * middle * middle * x2 + middle**3 * x3
        below = value < x
        low, high = np.where(below, middle, low), np.where(below, high, middle)
    return np.where(linear, s, 0.5 * (low + high))


def _played(track, times_name):
    """What Blender plays for every channel of ``track`` at the bake frames ("frames") or between them
    ("between"), (m, channels): the written keys, and the locked channels as they were."""
    frames = track.frames
    count = track.key_values.shape[1]
    written = [track.written[index] for index in range(count)]
    if times_name == "frames":
        out = np.empty((len(frames), count))
    else:
        times, segment, s = track.between()
        out = np.empty((len(s), count))
        done = _midpoints(written, frames, len(s))
        if done is not None:
            out[:] = done
    for index in range(count):
        if written[index] is None:
            out[:, index] = track.locked_values[times_name][:, index] if track.locked_values is not None else np.nan
        elif times_name == "frames":
            out[:, index] = written[index]["co"][:, 1]
        elif written[index]["between"] is not None:
            out[:, index] = written[index]["between"]  # Blender's own evaluation
        elif done is None:
            w = written[index]
            out[:, index] = bezier_segments(w["co"], w["left"], w["right"], segment, s)
    return out


def _midpoints(written, frames, count):
    """The written channels halfway between consecutive keys, (k-1, channels) (NaN for unwritten channels), when
    that is all that is checked and every handle is a third of the way (a Bézier segment's midpoint is then
    (y0 + 3 y1 + 3 y2 + y3) / 8); else None."""
    present = [w for w in written if w is not None]
    if count != len(frames) - 1 or not present or present[0]["between"] is not None:
        return None
    co = np.stack([w["co"][:, 1] for w in present], axis=1).astype(float)
    out = np.full((len(frames) - 1, len(written)), np.nan)
    columns = [index for index, w in enumerate(written) if w is not None]
    if present[0]["right"] is None:  # straight lines
        out[:, columns] = 0.5 * (co[:-1] + co[1:])
        return out
    dx = np.diff(frames)[:, None]
    right = np.stack([w["right"] for w in present], axis=1).astype(float)  # (k, channels, 2)
    tolerance = _float32_tolerance(frames)
    if not np.allclose(right[:-1, :, 0] - frames[:-1, None], dx / 3.0, rtol=1e-4, atol=tolerance):
        return None
    if present[0]["left"] is None:
        reach = np.maximum(right[1:, :, 0] - frames[1:, None], 1e-12)
        left_y = co[1:] - (right[1:, :, 1] - co[1:]) / reach * (dx / 3.0)
    else:
        left = np.stack([w["left"] for w in present], axis=1).astype(float)
        if not np.allclose(frames[1:, None] - left[1:, :, 0], dx / 3.0, rtol=1e-4, atol=tolerance):
            return None
        left_y = left[1:, :, 1]
    out[:, columns] = (co[:-1] + 3.0 * right[:-1, :, 1] + 3.0 * left_y + co[1:]) / 8.0
    return out


def _float32_tolerance(frames):
    """How far a handle's frame, stored in float32, may be from where it was meant to be."""
    return 4.0 * float(np.finfo(np.float32).eps) * max(float(np.max(np.abs(frames))), 1.0)


def _key_rows(track):
    """Rows of the bake frames that are key frames, and those keys' indices."""
    if track.on_keys:
        return slice(None), slice(None)
    index = np.minimum(np.searchsorted(track.frames, track.key_frames), len(track.frames) - 1)
    on = np.abs(track.frames[index] - track.key_frames) <= fitting.FRAME_TOLERANCE
    return index[on], np.flatnonzero(on)


def _measure_rotation(track, mode):
    result = track.result
    rows, keys = _key_rows(track)
    played = _played(track, "frames")
    originals = track.unit_keys if track.unit_keys is not None else rotation_modes.to_quaternions(track.key_values,
                                                                                                  mode)
    result.played_deviation = _max_angle(_as_rotations(played[rows], mode), originals[keys])
    if result.between_samples is not None and len(result.between_samples):
        result.between_deviation = _max_angle(_as_rotations(_played(track, "between"), mode), result.between_samples)
    else:
        result.between_deviation = 0.0


def _as_rotations(values, mode):
    """Quaternions (not normalized for QUATERNION mode: `_max_angle` does it) of channel values as Blender plays
    them."""
    if mode == "QUATERNION":
        return values
    return rotation_modes.to_quaternions(values, mode)


def _measure_location(track):
    result = track.result
    written = track.written_channels
    rows, keys = _key_rows(track)
    played = _played(track, "frames")[:, written]
    result.played_deviation = float(np.max(np.linalg.norm(played[rows] - track.key_values[keys][:, written], axis=1),
                                           initial=0.0))
    if result.between_samples is not None and len(result.between_samples):
        between = _played(track, "between")[:, written]
        result.between_deviation = float(np.max(np.linalg.norm(between - result.between_samples[:, written], axis=1),
                                                initial=0.0))


def _max_angle(played, targets):
    """The largest rotation angle between quaternions ``played`` (m, 4) (normalized, as Blender does) and unit
    ``targets`` (m, 4), sign-insensitive: the pair with the smallest |cos(angle/2)| found first, its angle then
    in the atan2 form (accurate near zero)."""
    if not len(played):
        return 0.0
    dots = np.einsum("ij,ij->i", played, targets)
    squares = np.einsum("ij,ij->i", played, played)
    worst = int(np.argmin(dots * dots / squares))
    p = played[worst] / np.sqrt(squares[worst])
    q = targets[worst] * np.copysign(1.0, dots[worst])
    return 4.0 * float(np.arctan2(np.linalg.norm(p - q), np.linalg.norm(p + q)))
