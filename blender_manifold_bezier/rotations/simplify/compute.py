"""Simplify Rotations, step 2: from what Blender plays now to the fewest keys that play it within the tolerance.
Numpy only: it works on the arrays the plan read (see :mod:`.summary`) and makes no bpy call.

1. **The target.** At every check time (each frame, four sub-frames between frames, each original key) the target
   is what Blender plays now, per channel, in the owner's rotation mode. Where two consecutive keys store their
   rotations in representations that are not continuous (a quaternion sign flip, an Euler wrap by 2π or a switch to
   the other Euler triple, an axis-angle axis flip), Blender's per-channel interpolation between them is not a
   motion anyone meant, and the automatic handles of the keys near the jump are bent by it (the two next to it,
   or, with Blender's Continuous Acceleration smoothing, BENT_REACH keys on either side): there the target between
   the keys is the C¹ spline on SO(3) through the keys' rotations (the core's `interpolate`), except on straight
   (linear) segments, which play their two keys only. The target channels are made continuous once (signs,
   turns), so the written curves are too.
2. **Holds and loops.** A stretch between original keys where a channel group (rotation, location) plays a
   constant is a hold: its ends become keys with flat handles and it stays exactly constant. A rotation with a
   Cycles modifier is a loop: its first and last key share one slope.
3. **Keys and handles** by :mod:`.fitting` (greedy segmentation, least-squares handles, aligned wherever that
   keeps the tolerance), all owners of one rotation mode at once.
4. **The measure**: the written keys rounded to single precision as Blender stores them, evaluated as Blender
   evaluates them (:mod:`.bezier`), against the target at every check time: the maximum and RMS angle.
"""

import numpy as np

from ...core import SO3, interpolate
from ...core.manifold import ManifoldError
from .. import modes as rotation_modes
from ..fitting import distance_to_nearest
from ..settings import FitError
from . import bezier, fitting
from .summary import ChannelKeys, OwnerResult

#: Check times per frame: the frame and this many sub-frames between it and the next.
SUBFRAMES = 4
#: Two keys closer than this (frames) would be merged by Blender, so candidate frames keep at least this apart.
KEY_SPACING = 0.01
#: Sample times closer than this are one sample (Blender reads a time this close to a key as the key).
SAME_TIME = 1e-4
#: Float32 storage: a stored value is within this relative amount of the float64 one (three roundings: the key,
#: the handle, Blender's single-precision evaluation).
_STORAGE = 6.0 * 2.0 ** -24

_SO3 = SO3()


def check_times(key_frames, subframes=SUBFRAMES):
    """(candidates, samples, candidate_index) for an owner keyed on ``key_frames`` (sorted): candidate key frames
    (the key frames and every whole frame between, at least KEY_SPACING from a key frame), the check times (the
    candidates and the sub-frames j/(subframes+1) of every frame, within the keyed range) and where each candidate
    is among the samples."""
    key_frames = np.asarray(key_frames, dtype=float)
    first, last = float(key_frames[0]), float(key_frames[-1])
    whole = np.arange(np.ceil(first - 1e-9), np.floor(last + 1e-9) + 1.0)
    candidates = np.union1d(key_frames, whole[distance_to_nearest(whole, key_frames) >= KEY_SPACING])
    step = subframes + 1
    grid = np.arange(np.ceil(first * step - 1e-9), np.floor(last * step + 1e-9) + 1.0) / step
    samples = np.union1d(candidates, grid[distance_to_nearest(grid, candidates) > SAME_TIME])
    return candidates, samples, np.searchsorted(samples, candidates)


# --------------------------------------------------------------------------------------------------- targets


def _repair(mode, keys):
    """Continuous channel values R (n, c) of the key values ``keys`` (n, c), and per key (sign, shift) with
    R = sign·keys + shift where the key was only re-signed or turned by whole turns (ok), else R is the continuous
    conversion of its rotation (not ok)."""
    n = len(keys)
    sign = np.ones(n)
    shift = np.zeros_like(keys)
    if mode == "QUATERNION":
        dots = np.einsum("ij,ij->i", keys[1:], keys[:-1])
        sign = np.cumprod(np.concatenate(([1.0], np.where(dots < 0.0, -1.0, 1.0))))
        return sign[:, None] * keys, sign, shift, np.ones(n, dtype=bool)
    continuous = rotation_modes.from_quaternions(rotation_modes.to_quaternions(keys, mode), mode, reference=keys[0])
    turns = np.zeros(keys.shape[1], dtype=bool)
    if mode == "AXIS_ANGLE":
        turns[0] = True
        flip = np.einsum("ij,ij->i", keys[:, 1:], continuous[:, 1:]) < 0.0
        sign = np.where(flip, -1.0, 1.0)
    else:
        turns[:] = True
    signed = sign[:, None] * keys
    shift = np.where(turns, rotation_modes.TAU * np.round((continuous - signed) / rotation_modes.TAU), 0.0)
    ok = np.all(np.abs(signed + shift - continuous) < 1e-4, axis=1)
    repaired = np.where(ok[:, None], signed + shift, continuous)
    return repaired, sign, shift, ok


def rotation_target(mode, key_frames, samples, played, *, reach=1):
    """The target channel values (M, c) and unit quaternions (M, 4) of a rotation played as ``played`` (M, c) at
    ``samples``, keyed on ``key_frames`` (each one of the samples). See the module's step 1. ``reach``: how many
    segments on either side of a jump its bent handles reach (1 for automatic handles computed from the two
    neighbours; BENT_REACH when Blender smooths automatic handles over the whole curve). Raises ValueError for keys
    that are no rotation (a zero quaternion) or keys a half-turn apart across a broken segment."""
    return rotation_targets([dict(mode=mode, key_frames=key_frames, samples=samples, played=played,
                                  reach=reach)])[0]


def rotation_targets(requests):
    """`rotation_target` of many rotations: ``requests``, one dict of its arguments per rotation; a list of
    (target, quats). Where the target is the spline through the keys, the rotations of one mode keyed on the same
    frames share one spline of many tracks (as Fit Rotations fits an armature). A bad rotation raises TargetError,
    a ValueError that says which request it is (``number``)."""
    parts = [_numbered(number, lambda: _Target(**request)) for number, request in enumerate(requests)]
    _spline_targets(parts)
    return [_numbered(number, part.finished) for number, part in enumerate(parts)]


def _numbered(number, make):
    """make(), its ValueError raised as the TargetError of request ``number``."""
    try:
        return make()
    except TargetError:
        raise
    except ValueError as exc:
        raise TargetError(number, str(exc)) from exc


class TargetError(ValueError):
    """A rotation whose target cannot be made: ``number`` is its request's (`rotation_targets`)."""

    def __init__(self, number, message):
        super().__init__(message)
        self.number = number


class _Target:
    """One rotation's target on its way (`rotation_targets`): the played values re-signed and turned to continue
    each other (``target`` (M, c)), the keys' continuous values (``repaired`` (n, c)), and the samples where the
    spline through the keys takes over (``inside`` (M,) or None)."""

    def __init__(self, mode, key_frames, samples, played, reach=1):
        played = np.asarray(played, dtype=float)
        self.mode, self.key_frames, self.samples = mode, np.asarray(key_frames, dtype=float), samples
        self.at_keys = np.searchsorted(samples, key_frames)
        keys = played[self.at_keys]
        self.repaired, sign, shift, ok = _repair(mode, keys)
        n = len(key_frames)
        self.segment = np.clip(np.searchsorted(key_frames, samples, side="right") - 1, 0, max(n - 2, 0))
        self.target = sign[self.segment, None] * played + shift[self.segment]
        self.inside = None
        if n >= 2:
            jump = ~(ok[:-1] & ok[1:] & (sign[:-1] == sign[1:]) & np.all(shift[:-1] == shift[1:], axis=1))
            if jump.any():
                on_key = np.zeros(len(samples), dtype=bool)
                on_key[self.at_keys] = True
                # The keys near a jump get handles bent by it: their segments are not trusted either, except
                # straight ones (a linear segment plays its two keys and nothing else).
                near = _widen(jump, reach) & (jump | ~_straight(key_frames, keys, samples, played, self.segment,
                                                                  on_key))
                inside = near[self.segment] & ~on_key
                self.inside = inside if inside.any() else None

    def key_quaternions(self):
        return rotation_modes.to_quaternions(self.repaired, self.mode)

    def take_spline(self, q):
        """Use the spline's rotations ``q`` at the samples ``inside``, as channel values each near the straight
        line between its segment's (repaired) key values."""
        times, segment = self.samples[self.inside], self.segment[self.inside]
        kf, repaired = self.key_frames, self.repaired
        u = (times - kf[segment]) / (kf[segment + 1] - kf[segment])
        near = repaired[segment] + (repaired[segment + 1] - repaired[segment]) * u[:, None]
        self.target[self.inside] = rotation_modes.from_unit_quaternions_near(q, self.mode, near)

    def finished(self):
        """(target (M, c), quats (M, 4))."""
        self.target[self.at_keys] = self.repaired
        return self.target, rotation_modes.to_quaternions(self.target, self.mode)


#: samples × tracks per shared spline of `_spline_targets` at most: on short clips sharing saves numpy's per-call
#: overhead (20 tracks × 10 000 samples: 0.24 -> 0.19 s), on long ones a spline of every track leaves the cache
#: (100 × 50 000: 4.7 s one by one, 6.3 s all together).
SPLINE_POINTS = 250_000


def _spline_targets(parts):
    """The spline part of every `_Target` that has one: the C¹ SO(3) spline through its keys' rotations. Targets
    of one mode keyed on the same frames share splines of many tracks (SPLINE_POINTS), each evaluated at the union
    of its tracks' times."""
    groups = {}
    for number, part in enumerate(parts):
        if part.inside is not None:
            groups.setdefault((part.mode, part.key_frames.tobytes()), []).append(number)
    chunks = []
    for numbers in groups.values():
        size = max(1, SPLINE_POINTS // len(parts[numbers[0]].samples))
        chunks += [numbers[start : start + size] for start in range(0, len(numbers), size)]
    for numbers in chunks:
        members = [parts[number] for number in numbers]
        quats = np.stack([_numbered(number, part.key_quaternions) for number, part in zip(numbers, members)])
        try:
            spline = interpolate(_SO3, quats, members[0].key_frames)
        except (ManifoldError, ValueError):
            for number, part, track in zip(numbers, members, quats):  # which one: the error names it
                try:
                    interpolate(_SO3, track, part.key_frames)
                except (ManifoldError, ValueError) as exc:
                    raise TargetError(number, f"the keys cannot be joined by a rotation spline ({exc})") from exc
            raise
        times = np.unique(np.concatenate([part.samples[part.inside] for part in members]))
        q = spline(times)
        for row, part in enumerate(members):
            part.take_spline(q[row, np.searchsorted(times, part.samples[part.inside])])


#: Segments on either side of a jump whose handles it bends when Blender smooths automatic handles over the whole
#: curve (Continuous Acceleration, its default for new F-curves): there each handle depends on every key, the
#: influence shrinking by about 2 - sqrt(3) = 0.27 per key, so a jump of 2 (a quaternion sign flip) still moves
#: handles 10 keys away by some 1e-6, and 12 keys away by less than 1e-7.
BENT_REACH = 12


def _widen(marks, reach):
    """``marks`` (n,) and every entry within ``reach`` places of a marked one."""
    marked = np.flatnonzero(marks)
    counts = np.zeros(len(marks) + 1, dtype=np.int64)
    np.add.at(counts, np.maximum(marked - reach, 0), 1)
    np.add.at(counts, np.minimum(marked + reach + 1, len(marks)), -1)
    return np.cumsum(counts[:-1]) > 0


def _straight(key_frames, keys, samples, played, segment, on_key):
    """(n-1,) segments on which every channel plays the straight line between its two keys."""
    u = (samples - key_frames[segment]) / (key_frames[segment + 1] - key_frames[segment])
    line = keys[segment] + (keys[segment + 1] - keys[segment]) * u[:, None]
    off = np.any(np.abs(played - line) > 1e-6 * (1.0 + np.abs(line)), axis=1) & ~on_key
    curved = np.zeros(len(key_frames) - 1, dtype=bool)
    curved[segment[off]] = True
    return ~curved


# --------------------------------------------------------------------------------------------------- problems


def holds(target, candidate_index, groups):
    """(n-1, C) candidate intervals where a channel group plays a constant all along (every sample of the interval
    equal to its first, within float32 resolution); ``groups``: slices of the channels that hold together."""
    ci = candidate_index
    hold = np.zeros((len(ci) - 1, target.shape[1]), dtype=bool)
    if len(ci) < 2:
        return hold
    inner = np.arange(ci[0] + 1, ci[-1] + 1)  # the samples after each interval's first, up to its last
    interval = np.searchsorted(ci, inner, side="left") - 1
    reference = target[ci[interval]]
    exceeds = np.abs(target[inner] - reference) > 1e-7 * (1.0 + np.abs(reference))
    moving = np.logical_or.reduceat(exceeds, ci[:-1] - ci[0], axis=0)
    for group in groups:
        hold[:, group] = ~np.any(moving[:, group], axis=1, keepdims=True)
    return hold


def hold_boundaries(hold):
    """(n,) candidates where a channel's hold starts or ends."""
    padded = np.zeros((len(hold) + 2, hold.shape[1]), dtype=bool)
    padded[1:-1] = hold
    return np.any(padded[:-1] != padded[1:], axis=1)


def seam_slope(samples, target):
    """The slope (C,) shared by a loop's first and last key: the mean of the target's slopes leaving the first
    sample and arriving at the last."""
    leaving = (target[1] - target[0]) / (samples[1] - samples[0])
    arriving = (target[-1] - target[-2]) / (samples[-1] - samples[-2])
    return 0.5 * (leaving + arriving)


def search_tolerances(target, rotation_channels, tolerance, location_tolerance):
    """The tolerances the search uses: the given ones less what single-precision storage can add."""
    rotation = target[:, :rotation_channels]
    margin = 2.0 * np.sqrt(rotation_channels) * _STORAGE * (1.0 + np.abs(rotation).max()) + 1e-9
    out = max(tolerance - margin, 1e-12)
    location = target[:, rotation_channels:]
    if location.shape[1]:
        margin = np.sqrt(3.0) * _STORAGE * (1.0 + np.abs(location).max()) + 1e-12
        location_tolerance = max(location_tolerance - margin, 1e-15)
    return out, location_tolerance


def problem(samples, candidate_index, target, quats, fixed, *, rotation_channels, tolerance,
            location_tolerance=float("inf"), forced=None, cyclic=False):
    """A fitting.Problem with its holds, forced keys (hold ends, and ``forced`` (n,) if given), loop seam and
    search tolerances."""
    groups = [slice(0, rotation_channels)]
    if target.shape[1] > rotation_channels:
        groups.append(slice(rotation_channels, target.shape[1]))
    hold = holds(target, candidate_index, groups)
    must = hold_boundaries(hold)
    if forced is not None:
        must |= forced
    tol, loc_tol = search_tolerances(target, rotation_channels, tolerance, location_tolerance)
    return fitting.Problem(samples, target, quats, candidate_index, np.asarray(fixed, dtype=bool), hold, must,
                           tol, loc_tol, seam_slope(samples, target) if cyclic else None)


# --------------------------------------------------------------------------------------------------- results


def channel_keys(prob, segments, channel):
    """(frames, values, left, right, aligned) of one channel from the chosen segments."""
    keys = prob.candidates[segments.keys]
    frames = prob.samples[keys]
    values = segments.values[:, channel]
    span = np.diff(frames)
    third = span / 3.0
    p1, p2 = segments.p1[:, channel], segments.p2[:, channel]
    right = np.empty((len(frames), 2))
    left = np.empty((len(frames), 2))
    right[:-1, 0], right[:-1, 1] = frames[:-1] + third, p1
    left[1:, 0], left[1:, 1] = frames[1:] - third, p2
    left[0] = (frames[0] - third[0], 2.0 * values[0] - p1[0])
    right[-1] = (frames[-1] + third[-1], 2.0 * values[-1] - p2[-1])
    if prob.seam_slope is not None:  # a loop's ends: the seam slope on both sides
        left[0, 1] = values[0] - prob.seam_slope[channel] * third[0]
        right[-1, 1] = values[-1] + prob.seam_slope[channel] * third[-1]
    slope_left = (values - left[:, 1]) / (frames - left[:, 0])
    slope_right = (right[:, 1] - values) / (right[:, 0] - frames)
    aligned = np.abs(slope_left - slope_right) <= 1e-6 * (1.0 + np.abs(slope_left) + np.abs(slope_right))
    return frames, values, left, right, aligned


def _stored(frames, values, left, right):
    f32 = bezier.as_float32
    return bezier.CurveKeys(np.stack((f32(frames), f32(values)), axis=1), f32(left), f32(right),
                            np.full(len(frames), bezier.BEZIER))


def played(frames, values, left, right, samples):
    """What Blender plays at ``samples`` from keys written as given (stored in single precision)."""
    return bezier.evaluate(_stored(frames, values, left, right), samples)


def played_channels(channels, samples):
    """(M, len(channels)): what Blender plays from each ChannelKeys, stored in single precision."""
    return bezier.evaluate_many([_stored(c.frames, c.values, c.left, c.right) for c in channels], samples)


def angles(q1, q2):
    """Rotation angles between unit quaternion arrays (sign-insensitive, accurate near zero)."""
    q2 = np.where((np.einsum("ij,ij->i", q1, q2) < 0.0)[:, None], -q2, q2)
    return 4.0 * np.arctan2(np.linalg.norm(q1 - q2, axis=1), np.linalg.norm(q1 + q2, axis=1))


def measure(prob, values, rotation_mode, rotation_channels):
    """(max, RMS) rotation angle and (max, RMS) location distance (None without) of channel ``values`` (M, C)
    played at the problem's samples, against its target."""
    q = rotation_modes.to_quaternions(values[:, :rotation_channels], rotation_mode)
    error = angles(q, prob.quats)
    out = [float(error.max()), float(np.sqrt(np.mean(error ** 2)))]
    if values.shape[1] > rotation_channels:
        distance = np.linalg.norm(values[:, rotation_channels:] - prob.target[:, rotation_channels:], axis=1)
        out += [float(distance.max()), float(np.sqrt(np.mean(distance ** 2)))]
    else:
        out += [None, None]
    return out


def result(prob, segments, rotation_mode, rotation_channels, names):
    """The OwnerResult of one problem: the keys of every written channel (``names``: (data_path, index) per
    channel) and the errors as played."""
    channels = []
    values = prob.target.copy()
    unaligned = np.zeros(len(segments.keys), dtype=bool)
    written = []
    for channel, (data_path, index) in enumerate(names):
        if prob.fixed[channel]:
            continue
        frames, key_values, left, right, aligned = channel_keys(prob, segments, channel)
        channels.append(ChannelKeys(data_path, index, frames, key_values, left, right, aligned))
        unaligned |= ~aligned
        written.append(channel)
    if written:
        values[:, written] = played_channels(channels, prob.samples)
    max_error, rms_error, max_location, rms_location = measure(prob, values, rotation_mode, rotation_channels)
    key_frames = prob.samples[prob.candidates[segments.keys]]
    return OwnerResult(channels, key_frames, max_error, rms_error, max_location, rms_location,
                       int(unaligned.sum()), len(segments.failed), len(prob.samples))


# --------------------------------------------------------------------------------------------------- the step


def compute(summary, progress=None):
    """Fill in every plan's result (nothing in Blender is read or changed). Raises FitError naming the owner for
    keys that are no rotation. ``progress(done, total)`` is called as the search advances: candidate key frames
    passed, of every owner's."""
    settings = summary.settings
    batches = {}
    for plan, (prob, names, rotation_channels) in zip(summary.plans, problems_of(summary.plans, settings)):
        key = (plan.rotation_mode, prob.target.shape[1])
        batches.setdefault(key, []).append((plan, prob, names, rotation_channels))
    # progress counts the candidate key frames passed
    sizes = [sum(len(prob.candidates) - 1 for _plan, prob, _names, _rc in members) for members in batches.values()]
    total = sum(sizes)
    done = 0
    for ((mode, _channels), members), size in zip(batches.items(), sizes):
        rotation_channels = members[0][3]
        inner = None if progress is None else (lambda passed, _of, before=done: progress(before + passed, total))
        found = fitting.simplify([prob for _plan, prob, _names, _rc in members], mode, rotation_channels,
                                 progress=inner)
        for (plan, prob, names, _rc), segments in zip(members, found):
            plan.result = result(prob, segments, mode, rotation_channels, names)
        done += size
        if progress is not None:
            progress(done, total)
    return summary


def problems_of(plans, settings):
    """(fitting.Problem, channel names, rotation channels) of every plan; FitError naming the owner whose keys are no
    rotation."""
    try:
        targets = rotation_targets([dict(mode=plan.rotation_mode, key_frames=plan.key_frames, samples=plan.samples,
                                         played=plan.rotation, reach=BENT_REACH if plan.smoothed_handles else 1)
                                    for plan in plans])
    except TargetError as exc:
        raise FitError(f"{plans[exc.number].label}: {exc}") from exc
    return [_problem_of(plan, settings, target, quats) for plan, (target, quats) in zip(plans, targets)]


def _problem_of(plan, settings, target, quats):
    rotation_channels = target.shape[1]
    if plan.location is not None:
        target = np.concatenate((target, plan.location), axis=1)
    fixed = np.array([bool(channel.kept) for channel in plan.channels])
    # A kept channel plays its own keys: the target must not re-sign or turn it.
    changed = np.any(np.abs(target[:, :rotation_channels] - plan.rotation) > 1e-9, axis=0)
    if np.any(changed & fixed[:rotation_channels]):
        names = ", ".join(f"{plan.channels[i].data_path}[{plan.channels[i].index}]"
                          for i in np.flatnonzero(changed & fixed[:rotation_channels]))
        raise FitError(f"{plan.label}: the kept channel{'s' if len(names.split(', ')) > 1 else ''} {names} would "
                       "have to change sign or turn to play the rotation continuously")
    candidates, _samples, candidate_index = check_times(plan.key_frames)
    prob = problem(plan.samples, candidate_index, target, quats, fixed, rotation_channels=rotation_channels,
                   tolerance=settings.tolerance,
                   location_tolerance=settings.location_tolerance if plan.location is not None else float("inf"),
                   cyclic=plan.cyclic)
    names = [(channel.data_path, channel.index) for channel in plan.channels]
    return prob, names, rotation_channels


def sparse_result(samples, candidate_index, target, mode, tolerance, *, names, forced=None, fixed=None,
                  cyclic=False):
    """The fewest keys that play ``target`` within ``tolerance``, for a caller that has its own target (Fit
    Rotations' Sparse key style: its spline sampled at ``samples``, from `check_times` of its bake frames): target
    (M, c) continuous channel values in rotation ``mode`` at the samples; candidate_index (n,): where keys may be;
    forced (n,): candidates that must be keys (e.g. every original key frame in Interpolate); fixed (c,): channels
    not written; names: (data_path, index) per channel. Returns an OwnerResult (keys per channel, errors as played)."""
    return sparse_results([dict(samples=samples, candidate_index=candidate_index, target=target, mode=mode,
                                tolerance=tolerance, names=names, forced=forced, fixed=fixed, cyclic=cyclic)])[0]


def sparse_results(requests):
    """`sparse_result` for many tracks: ``requests``, one dict of its arguments per track. The tracks of one rotation
    mode and channel count are searched together (each trial step is one vectorized pass over all of them, as
    Simplify Rotations does for an armature). Returns the OwnerResults in the order of the requests."""
    groups = {}
    for number, request in enumerate(requests):
        target = np.asarray(request["target"], dtype=float)
        mode, channels = request["mode"], target.shape[1]
        fixed = request.get("fixed")
        prob = problem(request["samples"], request["candidate_index"], target,
                       rotation_modes.to_quaternions(target, mode),
                       np.zeros(channels, dtype=bool) if fixed is None else fixed, rotation_channels=channels,
                       tolerance=request["tolerance"], forced=request.get("forced"),
                       cyclic=request.get("cyclic", False))
        groups.setdefault((mode, channels), []).append((number, prob, request["names"]))
    out = [None] * len(requests)
    for (mode, channels), members in groups.items():
        segments = fitting.simplify([prob for _number, prob, _names in members], mode, channels)
        for (number, prob, names), found in zip(members, segments):
            out[number] = result(prob, found, mode, channels, names)
    return out
