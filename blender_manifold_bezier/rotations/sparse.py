"""Fit Rotations' Sparse key style: the fewest Bézier keys that play the fitted spline within the tolerance.

Numpy only. The method is Simplify Rotations' (`simplify.compute.sparse_results`, docs/simplify.md); only the target
differs: here it is the spline Fit Rotations fits (interpolating or smoothing, with its holds, loops, locks, pins and
blends), not what Blender played before.

1. `check_times`: the plan bakes a Sparse rotation on the check times instead of the step's frames (every frame of
   the bake range, 4 sub-frames per frame and every original key frame in it), so the fit's baked values are the
   target itself: continuous channel values in the owner's rotation mode, locked channels as they play.
2. `reduce`: the keys, on whole frames and the original key frames, shared by the channels, with handles per
   channel. In Interpolate every original key frame in the range stays a key (when smoothing, the pinned ones);
   holds, which the fit keeps exactly constant, become one flat segment; a loop shares one slope at its seam;
   locked channels are not written. Where a selected span joins the untouched animation, the end keys keep their
   outer handles (that side is not ours to change).
3. `measure`, after writing: what the written keys play (single precision, evaluated as Blender evaluates them)
   against the target at every check time, the maximum and RMS angle, and the keys before and after.
"""

from dataclasses import dataclass

import numpy as np

from . import fitting
from . import modes as rotation_modes
from .settings import FitError
from .simplify import bezier
from .simplify.compute import KEY_SPACING, angles, played_channels, sparse_results
from .simplify.compute import check_times as simplify_check_times


@dataclass
class SparseKeys:
    """What the Sparse step found for one rotation track: ``keys`` (a simplify OwnerResult: the keys per written
    channel), the check times of the tolerance (M,) and their rows among the bake's samples; after writing (`measure`),
    the angle between what is played and the target there, max and RMS (radians), and the keys on the written
    channels before and after."""

    keys: object
    samples: np.ndarray
    rows: np.ndarray
    max_error: float = float("nan")
    rms_error: float = float("nan")
    keys_before: int = 0
    keys_after: int = 0


#: Check times per frame besides the frame itself: the 4 of the tolerance (j/5), and where whole-frame keys cannot
#: keep it (Euler channels swinging near gimbal lock) the finer ones (j/10) that check the half-frame keys added there.
SUBFRAMES, FINE_SUBFRAMES = 4, 9


def _anchors(frames, key_frames):
    """The range's ends and the key frames inside it."""
    frames = np.asarray(frames, dtype=float)
    key_frames = np.asarray(key_frames, dtype=float)
    inside = key_frames[(key_frames > frames[0] + fitting.FRAME_TOLERANCE)
                        & (key_frames < frames[-1] - fitting.FRAME_TOLERANCE)]
    return np.concatenate(([frames[0]], inside, [frames[-1]]))


def check_times(frames, key_frames, subframes=SUBFRAMES):
    """(candidates, samples, candidate_index) of a rotation baked on ``frames`` (the step's bake frames, or the
    `sample_times`, which give the same again) with keys on ``key_frames``: the check times of Simplify Rotations
    for the range's ends and the key frames inside it (the step plays no part)."""
    return simplify_check_times(_anchors(frames, key_frames), subframes)


def sample_times(frames, key_frames):
    """The frames a Sparse rotation is baked on: its check times, at the finer sub-frames (which include the
    tolerance's own: j/10 for even j is j/5, the same float)."""
    return check_times(frames, key_frames, FINE_SUBFRAMES)[1]


def _forced(candidates, track, settings):
    """(n,) bool: the candidates that must be keys: the original key frames in Interpolate, the pinned ones when
    smoothing."""
    if settings.mode == "SMOOTH":
        if track.weights is None:
            return None
        keys = track.key_frames[np.isinf(track.weights)]
    else:
        keys = track.key_frames
    if not len(keys):
        return None
    return fitting.distance_to_nearest(candidates, keys) <= fitting.FRAME_TOLERANCE


def _rows(all_times, times):
    """Where each of ``times`` is among ``all_times`` (every one of them is)."""
    rows = np.minimum(np.searchsorted(all_times, times), len(all_times) - 1)
    if not np.allclose(all_times[rows], times, rtol=0.0, atol=1e-9):
        raise FitError("the Sparse keys need the rotation baked on their check times")
    return rows


def reduce(owner_plans, settings):
    """Find the Sparse keys of the owners' computed rotation tracks (``track.sparse``), on whole frames and the key
    frames, all owners searched together; for an owner where a one-frame segment cannot keep the tolerance, again
    with half frames allowed between the keys around it, checked at every tenth of a frame there."""
    inputs = []
    for owner_plan in owner_plans:
        track = owner_plan.rotation
        candidates, samples, candidate_index = check_times(track.frames, track.key_frames)
        rows = _rows(track.frames, samples)
        inputs.append((owner_plan, samples, candidates, candidate_index, rows))
    found = _sparse([(owner_plan, samples, candidates, candidate_index, owner_plan.rotation.result.values[rows])
                     for owner_plan, samples, candidates, candidate_index, rows in inputs], settings)
    for (owner_plan, samples, candidates, _index, rows), keys in zip(inputs, found):
        track = owner_plan.rotation
        if keys.failed_segments:
            keys = _with_half_frames(owner_plan, settings, keys, samples, candidates, rows)
        for channel in keys.channels:
            _keep_outer_handles(channel, track.kept_handles)
        track.sparse = SparseKeys(keys, samples, rows)


def _with_half_frames(owner_plan, settings, keys, samples, candidates, rows):
    """The keys again, with half frames allowed between the keys around the segments that missed the tolerance and
    every tenth of a frame checked there; the first keys if that does not miss fewer."""
    track = owner_plan.rotation
    mode = owner_plan.rotation_mode
    frames = keys.key_frames
    target = track.result.values[rows]
    played = target.copy()
    written = [channel.index for channel in keys.channels]
    played[:, written] = played_channels(keys.channels, samples)
    error = angles(rotation_modes.to_quaternions(played, mode), rotation_modes.to_quaternions(target, mode))
    bad = samples[error > settings.tolerance]
    if not len(bad):
        return keys
    segment = np.unique(np.clip(np.searchsorted(frames, bad, side="right") - 1, 0, len(frames) - 2))
    starts, ends = frames[segment], frames[segment + 1]
    fine = track.frames[_inside_any(track.frames, starts, ends)]
    halves = np.concatenate([np.arange(np.floor(a) + 0.5, b, 1.0) for a, b in zip(starts, ends)])
    halves = halves[_inside_any(halves, starts, ends)
                    & (fitting.distance_to_nearest(halves, candidates) >= KEY_SPACING)]
    refined = np.union1d(samples, fine)
    more = np.union1d(candidates, halves)
    again, = _sparse([(owner_plan, refined, more, np.searchsorted(refined, more),
                       track.result.values[_rows(track.frames, refined)])], settings)
    return again if again.failed_segments <= keys.failed_segments else keys


def _inside_any(times, starts, ends):
    """Mask of ``times`` strictly inside one of the intervals (starts, ends) (sorted, disjoint)."""
    interval = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, max(len(starts) - 1, 0))
    return (times > starts[interval]) & (times < ends[interval])


def _sparse(tracks, settings):
    """The Sparse keys (OwnerResults) of (owner plan, samples, candidates, candidate_index, target) per track, in one
    batched search (`simplify.compute.sparse_results`); FitError naming the owner for data it rejects."""
    requests = []
    for owner_plan, samples, candidates, candidate_index, target in tracks:
        track = owner_plan.rotation
        requests.append(dict(
            samples=samples, candidate_index=candidate_index, target=target, mode=owner_plan.rotation_mode,
            tolerance=settings.tolerance, names=[(track.data_path, index) for index in range(target.shape[1])],
            forced=_forced(candidates, track, settings),
            fixed=None if track.locked is None else np.asarray(track.locked, dtype=bool), cyclic=track.periodic))
    try:
        return sparse_results(requests)
    except ValueError:
        for owner_plan, request in zip((t[0] for t in tracks), requests):  # (only on this error path) name the owner
            try:
                sparse_results([request])
            except ValueError as exc:
                raise FitError(f"{owner_plan.label}: {exc}") from exc
        raise


def _keep_outer_handles(channel, kept_handles):
    """The first (last) key keeps the original left (right) handle where a selected span joins the untouched
    animation; its handles are then Free."""
    for row, handles, side in ((0, kept_handles[0], channel.left), (-1, kept_handles[1], channel.right)):
        if handles is not None and handles[channel.index] is not None:
            side[row] = handles[channel.index]
            channel.aligned[row] = False


def measure(owner_plan):
    """After writing: the Sparse measures of the owner's rotation (`SparseKeys`), from the written keys (as stored,
    evaluated as Blender does) at every check time; also the report's usual ones: the deviation at the original
    keys (played_deviation), the largest angle from the spline (between_deviation) and the mean square angular
    acceleration as played."""
    track = owner_plan.rotation
    mode = owner_plan.rotation_mode
    sparse = track.sparse
    samples = sparse.samples
    target_values = track.result.values[sparse.rows]
    played = target_values.copy()  # the unwritten (locked) channels play as they did: the target's columns
    written = [index for index, w in enumerate(track.written) if w is not None]
    if written:
        curves = [bezier.CurveKeys(w["co"], w["left"], w["right"], np.full(len(w["co"]), bezier.BEZIER))
                  for w in (track.written[index] for index in written)]
        played[:, written] = bezier.evaluate_many(curves, samples)
    quats = rotation_modes.to_quaternions(played, mode)
    error = angles(quats, rotation_modes.to_quaternions(target_values, mode))
    sparse.max_error = float(error.max(initial=0.0))
    sparse.rms_error = float(np.sqrt(np.mean(error ** 2))) if len(error) else 0.0
    track.result.between_deviation = sparse.max_error
    # the original keys in the range
    keyed = fitting.distance_to_nearest(track.key_frames, samples) <= fitting.FRAME_TOLERANCE
    at_keys = np.searchsorted(samples, track.key_frames[keyed] - fitting.FRAME_TOLERANCE)
    track.result.played_deviation = float(angles(quats[at_keys], track.unit_keys[keyed]).max(initial=0.0))
    owner_plan.accel_after = fitting.mean_square_angular_acceleration(rotation_modes.sign_continuous(quats),
                                                                      samples)
    sparse.keys_before, sparse.keys_after = _key_counts(track, written, samples)


def _key_counts(track, written, samples):
    """Keys on the written channels before, and after (the keys outside the bake range are kept)."""
    before = after = 0
    for index in written:
        frames = track.existing_frames[index]
        frames = np.zeros(0) if frames is None else np.asarray(frames, dtype=float)
        before += len(frames)
        outside = (frames < samples[0] - fitting.FRAME_TOLERANCE) | (frames > samples[-1] + fitting.FRAME_TOLERANCE)
        after += int(outside.sum()) + len(track.written[index]["co"])
    return before, after
