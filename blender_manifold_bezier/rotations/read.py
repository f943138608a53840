"""Reading the rotation/location channels of objects and pose bones into arrays (the F-curves themselves come from
:mod:`..compat`): keys in bulk with ``foreach_get``, so large actions are cheap; values between keys as Blender
plays them; what the animator's rules need (locks, Cycles modifiers, selected keys, key types, the slopes and handles
of the untouched animation next to a span).
"""

import numpy as np

from .fitting import FRAME_TOLERANCE, merge_frames


def read_keys(fcurve, frames_like=None):
    """(frames, values) float64 arrays of an F-curve's keyframes, each contiguous (not views of one interleaved
    array, so that keeping the frames does not keep the values); ``frames_like``: frames already read for another
    channel, returned themselves when this channel's are the same (channels keyed together share one array)."""
    points = fcurve.keyframe_points
    buffer = np.empty(2 * len(points), dtype=np.float32)
    points.foreach_get("co", buffer)
    co = buffer.reshape(-1, 2)
    frames = co[:, 0].astype(float)
    if frames_like is not None and np.array_equal(frames, frames_like):
        frames = frames_like
    return frames, co[:, 1].astype(float)


class Channels:
    """The F-curves of one vector property of an owner (e.g. rotation_euler's x, y, z).

    curves[i] is the F-curve of index i or None; unkeyed indices take the property's current value."""

    def __init__(self, fcurves, owner, prop, count):
        self.data_path = owner.data_path(prop)
        self.curves = [None if fcurves is None else fcurves.find(self.data_path, index=i) for i in range(count)]
        self.current = owner.current_value(prop)
        self._keys = []
        frames = None
        for fc in self.curves:
            keys = None if fc is None else read_keys(fc, frames)
            self._keys.append(keys)
            if keys is not None:
                frames = keys[0]

    @property
    def keyed(self):
        return any(keys is not None and len(keys[0]) for keys in self._keys)

    def check_finite(self, what):
        for index, keys in enumerate(self._keys):
            if keys is not None and not (np.isfinite(keys[0]).all() and np.isfinite(keys[1]).all()):
                raise ValueError(f"{what}: {self.data_path}[{index}] has non-finite key values")

    def key_frames(self):
        """Union of the key frames of all indices (channels may be keyed on different frames)."""
        frames = [keys[0] for keys in self._keys if keys is not None and len(keys[0])]
        if not frames:
            return np.zeros(0)
        if all(np.array_equal(f, frames[0]) for f in frames[1:]):
            return merge_frames(frames[0])  # the usual case: every channel keyed on the same frames
        return merge_frames(np.concatenate(frames))

    def existing_frames(self, index):
        """Key frames of index ``index`` as read (None if it has no F-curve)."""
        keys = self._keys[index]
        return None if keys is None else keys[0]

    def sample(self, frames, indices=None):
        """(len(frames), count) values as Blender evaluates them: a channel's own keys where it has one at the frame
        (read exactly, no evaluation), ``fcurve.evaluate`` between its keys, the current value if unkeyed; only the
        channels ``indices`` (the others NaN) if given."""
        frames = np.asarray(frames, dtype=float)
        out = np.full((len(frames), len(self.curves)), np.nan)
        for index, (fcurve, keys) in enumerate(zip(self.curves, self._keys)):
            if indices is not None and index not in indices:
                continue
            if keys is None or not len(keys[0]):
                out[:, index] = self.current[index]
                continue
            key_frames, key_values = keys
            if np.array_equal(key_frames, frames):  # sampling a channel on its own keys (mocap): no search
                out[:, index] = key_values
                continue
            position = np.clip(np.searchsorted(key_frames, frames), 1, max(len(key_frames) - 1, 1))
            candidates = np.stack((position - 1, np.minimum(position, len(key_frames) - 1)))
            nearest = np.take_along_axis(
                candidates, np.argmin(np.abs(key_frames[candidates] - frames), axis=0)[None], axis=0
            )[0]
            exact = np.abs(key_frames[nearest] - frames) <= FRAME_TOLERANCE
            out[exact, index] = key_values[nearest[exact]]
            # Blender has no bulk evaluate; this loop only runs for frames where this channel has no key.
            missing = np.flatnonzero(~exact)
            if len(missing):
                out[missing, index] = [fcurve.evaluate(float(frame)) for frame in frames[missing]]
        return out

    # --------------------------------------------------------------------------------- the animator's rules

    def locked(self):
        """(count,) bool: channels whose F-curve is locked (``fcurve.lock``: never written)."""
        return np.array([fc is not None and fc.lock for fc in self.curves])

    def cycles(self):
        """Per channel its first unmuted Cycles modifier, or None."""
        out = []
        for fc in self.curves:
            found = None
            if fc is not None:
                found = next((m for m in fc.modifiers if m.type == 'CYCLES' and not m.mute), None)
            out.append(found)
        return out

    def has_modifiers(self, but=()):
        """Whether a channel has F-curve modifiers other than those of the types in ``but``."""
        return any(fc is not None and any(m.type not in but for m in fc.modifiers) for fc in self.curves)

    def _attribute(self, index, name, dtype, components=1):
        points = self.curves[index].keyframe_points
        buffer = np.empty(len(points) * components, dtype=dtype)
        points.foreach_get(name, buffer)
        return buffer.reshape(len(points), components) if components > 1 else buffer

    def selected_frames(self):
        """Sorted frames of the selected keys of all channels (``select_control_point``, the Graph Editor's and the
        Dope Sheet's key selection)."""
        frames = []
        for index, keys in enumerate(self._keys):
            if keys is not None and len(keys[0]):
                frames.append(keys[0][self._attribute(index, "select_control_point", bool)])
        return merge_frames(np.concatenate(frames)) if frames else np.zeros(0)

    def frames_of_type(self, value):
        """Sorted frames where some channel has a key of keyframe type ``value`` (the enum's integer value)."""
        frames = []
        for index, keys in enumerate(self._keys):
            if keys is not None and len(keys[0]):
                frames.append(keys[0][self._attribute(index, "type", np.int32) == value])
        return merge_frames(np.concatenate(frames)) if frames else np.zeros(0)

    def keyed_before(self, frame):
        return any(keys is not None and np.any(keys[0] < frame - FRAME_TOLERANCE) for keys in self._keys)

    def keyed_after(self, frame):
        return any(keys is not None and np.any(keys[0] > frame + FRAME_TOLERANCE) for keys in self._keys)

    def join(self, frame, side):
        """(slopes (count,), outer handles) of the untouched animation at ``frame``, from the ``side`` 'left'
        (incoming, the span starts there) or 'right' (outgoing, it ends there): per channel the slope (per frame)
        Blender plays just outside the frame, and the (x, y) of its key's handle on that side (None where the channel
        has no key at the frame: it is then sampled)."""
        slopes = np.zeros(len(self.curves))
        handles = []
        for index, (fcurve, keys) in enumerate(zip(self.curves, self._keys)):
            handles.append(None)
            if keys is None or not len(keys[0]):
                continue
            key_frames, key_values = keys
            at = np.flatnonzero(np.abs(key_frames - frame) <= FRAME_TOLERANCE)
            if len(at):
                key = int(at[0])
                point = fcurve.keyframe_points[key]
                handle = point.handle_left if side == "left" else point.handle_right
                handles[-1] = (float(handle[0]), float(handle[1]))
                neighbour = key - 1 if side == "left" else key + 1
                if not 0 <= neighbour < len(key_frames):
                    continue  # nothing keyed beyond: Blender extrapolates flat there
                segment = fcurve.keyframe_points[min(key, neighbour)].interpolation
                if segment == 'BEZIER':
                    dx = frame - handle[0] if side == "left" else handle[0] - frame
                    dy = key_values[key] - handle[1] if side == "left" else handle[1] - key_values[key]
                    slopes[index] = dy / dx if dx > 0.0 else 0.0
                    continue
                if segment == 'LINEAR':
                    slopes[index] = ((key_values[key] - key_values[neighbour]) / (key_frames[key] - key_frames[neighbour]))
                    continue
                if segment == 'CONSTANT':
                    continue
            # Anything else (an easing, no key at the frame): one-sided differences of what Blender plays.
            sign = -1.0 if side == "left" else 1.0
            h = 1e-2
            y0, y1, y2 = (fcurve.evaluate(frame + sign * step * h) for step in (0, 1, 2))
            slopes[index] = sign * (-3.0 * y0 + 4.0 * y1 - y2) / (2.0 * h)
        return slopes, handles
