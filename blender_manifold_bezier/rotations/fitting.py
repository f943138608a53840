"""One animated track, from its keys to baked samples: fit the spline (core), sample it, measure the result.

Pure numpy (no bpy): the bake's compute step (compute.py) calls these on the keys its plan read from Blender.
Times are real frames (non-uniform allowed); rotations are unit quaternions (w, x, y, z) in, channel values of a
Blender rotation mode out (`_channel_values`, the one conversion that way).

Smoothing strength is a *cutoff period* T_c in frames rather than the core's lam, so it means the same at any frame
rate and key density. The smoothing spline minimizes lam·∫‖γ''‖² + Σ_i d²(γ(t_i), q_i); with keys every h frames the
sum is ≈ (1/h)∫d², so on small motions it acts as the linear filter 1 / (1 + lam·h·ω⁴) at angular frequency
ω (rad/frame). Choosing lam = (T_c / 2π)⁴ / h puts the half-amplitude point at ω = 2π/T_c: motion with a period of
T_c frames keeps half its amplitude, slower motion is kept, faster motion (jitter) is removed, whatever h is.
"""

from dataclasses import dataclass

import numpy as np

from ..core import SO3, BezierSpline, Euclidean, clamped, fit, interpolate, quaternion, so3_tracks, threads
from . import modes as rotation_modes

#: Key frames closer than this (frames) are one sample: channels keyed "on the same frame" may differ by float32
#: rounding, and two samples that close would make the spline's velocity meaningless.
FRAME_TOLERANCE = 1e-4
#: Refuse bakes larger than this many samples per track (a typo in the step should not freeze Blender).
MAX_SAMPLES = 5_000_000

_SO3 = SO3()


def cutoff_period_to_lam(cutoff_period, key_spacing):
    """lam of the smoothing spline whose half-amplitude period is ``cutoff_period`` frames, for keys
    ``key_spacing`` frames apart: lam = (T_c / 2π)⁴ / h."""
    cutoff_period = float(cutoff_period)
    key_spacing = float(key_spacing)
    if not (np.isfinite(cutoff_period) and cutoff_period > 0.0):
        raise ValueError(f"the cutoff period must be a positive number of frames, got {cutoff_period!r}")
    if not (np.isfinite(key_spacing) and key_spacing > 0.0):
        raise ValueError(f"the key spacing must be a positive number of frames, got {key_spacing!r}")
    return (cutoff_period / (2.0 * np.pi)) ** 4 / key_spacing


def mean_key_spacing(times):
    """Average distance (frames) between consecutive keys: the h of cutoff_period_to_lam."""
    times = np.asarray(times, dtype=float)
    return float(times[-1] - times[0]) / (len(times) - 1)


def merge_frames(frames):
    """Sorted unique frames, with frames closer than FRAME_TOLERANCE to the previous kept one dropped."""
    frames = np.asarray(frames, dtype=float)
    if len(frames) > 1 and np.all(np.diff(frames) > FRAME_TOLERANCE):  # the usual case: keys in order, apart
        return frames.copy()
    frames = np.unique(frames)
    if len(frames) < 2:
        return frames
    keep = np.concatenate(([True], np.diff(frames) > FRAME_TOLERANCE))
    if keep.all():
        return frames
    # Close runs: keep the first frame of each run (a run can be longer than the tolerance only if its steps
    # are each below it, which float32 rounding never produces).
    return frames[keep]


def bake_frames(start, end, step, keys=None):
    """Frames start, start + step, ... up to end, with end itself included (the last key stays exact); with
    ``keys``, every key frame inside [start, end] too (played == measured: a key is always baked on its own
    frame), replacing the grid frames closer than a quarter step to it."""
    start, end, step = float(start), float(end), float(step)
    if not all(np.isfinite((start, end, step))):
        raise ValueError("the bake range and step must be finite")
    if step <= 0.0:
        raise ValueError(f"the bake step must be positive, got {step:g}")
    if end < start:
        raise ValueError(f"the bake range is empty: end {end:g} < start {start:g}")
    count = int(np.floor((end - start) / step + 1e-9)) + 1
    if count > MAX_SAMPLES:
        raise ValueError(
            f"baking frames {start:g}..{end:g} every {step:g} frames would write {count} keys per channel; "
            "use a larger step or a shorter range"
        )
    frames = start + step * np.arange(count)
    if end - frames[-1] > FRAME_TOLERANCE:
        frames = np.append(frames, end)
    if keys is None:
        return frames
    keys = np.asarray(keys, dtype=float)
    keys = keys[(keys >= start - FRAME_TOLERANCE) & (keys <= end + FRAME_TOLERANCE)]
    if not len(keys):
        return frames
    if len(keys) == len(frames) and np.all(np.abs(keys - frames) <= FRAME_TOLERANCE):
        return keys  # the usual case of motion capture: the grid is the keys
    grid = frames[distance_to_nearest(frames, keys) >= 0.25 * step]
    return merge_frames(np.concatenate((grid, keys)))


def distance_to_nearest(frames, keys):
    """|frame - nearest key| for each frame (any number of frames), keys sorted (at least one)."""
    if len(keys) == 1:
        return np.abs(frames - keys[0])
    position = np.clip(np.searchsorted(keys, frames), 1, len(keys) - 1)
    return np.minimum(np.abs(frames - keys[position - 1]), np.abs(frames - keys[position]))


def angular_accelerations(quats, times, steps=None):
    """Body angular accelerations (..., k-2, 3), rad/frame², by central differences on SO(3), for quaternions
    (..., k, 4) sampled at times (k,); ``steps``: their consecutive logs (..., k-1, 3), if already known.

    With ω± = log(q_k, q_k±1) (body rotation vectors to the neighbours, h± frames away), the second difference is
    2 (ω+/h+ + ω-/h-) / (h+ + h-); on uniform samples that is (ω+ + ω-)/h². One log per sample serves both
    neighbours: log(q_k, q_k-1) = -log(q_k-1, q_k) exactly. Nothing here is sign-sensitive."""
    times = np.asarray(times, dtype=float)
    if steps is None:
        quats = np.asarray(quats, dtype=float)
        if quats.shape[-2] < 3:
            return np.zeros(quats.shape[:-2] + (0, 3))
        steps = _steps_between(quats)
    elif steps.shape[-2] < 2:
        return np.zeros(steps.shape[:-2] + (0, 3))
    h = np.diff(times)[:, None]
    rates = steps / h  # ω_k / h_k, k = 0..K-2
    return 2.0 * (rates[..., 1:, :] - rates[..., :-1, :]) / (h[1:] + h[:-1])


#: numbers (tracks × samples × 3) per block of samples in `mean_square_angular_acceleration`.
ACCELERATION_BLOCK = 65536


def mean_square_angular_acceleration(quats, times, steps=None):
    """Mean of ‖angular acceleration‖² over the interior samples, (rad/frame²)², per track of quaternions (..., k, 4)
    (a float for one track); NaN with fewer than 3 samples. ``steps`` as in `angular_accelerations`.

    In blocks of samples (`ACCELERATION_BLOCK`): on whole armatures of motion capture the arrays of all the
    accelerations at once would be tens of megabytes of fresh memory, slower to allocate than to compute."""
    times = np.asarray(times, dtype=float)
    source = np.asarray(quats, dtype=float) if steps is None else steps
    k = source.shape[-2] + (0 if steps is None else 1)  # samples
    lead = source.shape[:-2]
    if k < 3:
        out = np.full(lead, np.nan)
        return float(out) if out.ndim == 0 else out
    total = np.zeros(lead)
    rows = max(1, ACCELERATION_BLOCK // (3 * max(int(np.prod(lead)), 1)))
    for a in range(0, k - 2, rows):  # the accelerations at samples a+1 .. b
        b = min(a + rows, k - 2)
        if steps is None:
            acc = angular_accelerations(source[..., a : b + 2, :], times[a : b + 2])
        else:
            acc = angular_accelerations(None, times[a : b + 2], steps[..., a : b + 1, :])
        total += np.einsum("...ki,...ki->...", acc, acc)
    out = total / (k - 2)
    return float(out) if out.ndim == 0 else out


def _steps_between(quats):
    """The body rotation vectors log(q_k, q_k+1) (..., k-1, 3) between consecutive unit quaternions (..., k, 4), in
    the components-first layout of the core's SO(3) tracks (`so3_tracks`), whose products are a few times cheaper
    than the general `SO3.log`."""
    x = np.ascontiguousarray(np.moveaxis(quats, -1, 0))
    r = so3_tracks.fold(so3_tracks.qconjmul(x[..., :-1], x[..., 1:]))
    # (contiguous: the sums over each track then run in the same order whatever the number of tracks)
    return np.ascontiguousarray(np.moveaxis(so3_tracks.log_and_half(r, want_half=False)[0], 0, -1))


#: Consecutive keys closer than this (radians; scene units for locations) are one held pose, kept exactly constant.
HOLD_TOLERANCE = 1e-5
#: Points checked between consecutive baked keys per track, at most: 1 to 7 a segment, every segment of a track of
#: up to that many segments, else the midpoints of that many segments spread evenly (both ends included). Where
#: what is played is computed from the written keys and handles (Spline Handles, Linear)...
BETWEEN_SAMPLES = 512
#: ...and where Blender computes the handles (Auto Clamped) and so evaluates the written F-curves itself.
EVALUATED_SAMPLES = 64


def between_budget(key_style):
    """How many points between the baked keys are checked per track for a key style."""
    return EVALUATED_SAMPLES if key_style == "AUTO_CLAMPED" else BETWEEN_SAMPLES

@dataclass
class Shape:
    """How the tracks of one vectorized call are fitted (shared by all of them).

    cutoff_period: None interpolates; tangents: 'NATURAL' or 'CLAMPED' (`core.clamped`); periodic: the keys are a
    closed loop whose last key closes it; weights (n,): the smoothing weight of each key (inf: pinned, interpolated
    exactly), None: all 1; fixed (n,) bool: keys whose velocity is prescribed (per track, see
    `fit_rotation_tracks`); slopes: also the channels' slopes, for Bézier handles along the spline;
    hold_tolerance: consecutive keys closer than this are a held pose, kept exactly constant (interpolation only);
    deviations: measure the spline's own deviation from the keys (max_deviation; the bake measures what is played
    instead, in `playback`); between_budget: the `between_times` budget of the points checked between keys."""

    cutoff_period: float = None
    tangents: str = "NATURAL"
    periodic: bool = False
    weights: object = None
    fixed: object = None
    slopes: bool = False
    hold_tolerance: float = HOLD_TOLERANCE
    deviations: bool = True
    between_budget: int = None
    method: str = "natural"  # "optimal": the core's least-acceleration spline (spline_choice.py), natural tangents


@dataclass
class Lock:
    """Channels of an Euler track that keep their values (F-curve lock, lock_rotation): ``mask`` (3,) bool and
    their values (k, 3) at the bake frames, at the points between them and a little before and after each frame
    (the `between_times` and `slope_offsets` of the bake frames; entries of free channels are ignored)."""

    mask: np.ndarray
    at_frames: np.ndarray
    at_between: np.ndarray = None
    before: np.ndarray = None
    after: np.ndarray = None


@dataclass
class TrackResult:
    """A fitted track sampled for baking.

    values: (k, channels) the baked channel values; samples: (k, d) the spline's points at the frames (unit
    quaternions for rotations, sign-continuous); slopes: (k, channels) their derivative in frames (for Bézier
    handles along the spline) or None; max_deviation: largest distance between the spline and the keys inside the
    baked range (radians for rotations, scene units for locations); lam: the smoothing used (0 = interpolation);
    for rotations, acceleration and key_acceleration: the mean square angular acceleration of the samples (at the
    frames) and, when the frames are the key times, of the keys (NaN otherwise), (rad/frame²)².

    between_samples (m, d): the spline at `between_times(frames)`, where the played curves are compared with it
    after writing; played_deviation and between_deviation: what `playback` measured on the written F-curves (at
    the keys, and between the baked keys from the spline)."""

    frames: np.ndarray
    values: np.ndarray
    samples: np.ndarray
    slopes: object
    max_deviation: float
    lam: float
    acceleration: float = float("nan")
    key_acceleration: float = float("nan")
    between_samples: object = None
    played_deviation: float = float("nan")
    between_deviation: float = float("nan")


def between_times(frames, budget=None):
    """(times, segment, s): the points checked between consecutive bake frames, segment j from frames[j] to
    frames[j+1] at parameter s in (0, 1). With no ``budget``: 1 to 7 per segment, evenly spread, every segment
    (BETWEEN_SAMPLES in all when segments are few). With a budget: 1 to 7 per segment when the segments are at most
    that many, else the midpoints of ``budget`` segments spread evenly, the first and the last included."""
    frames = np.asarray(frames, dtype=float)
    segments = len(frames) - 1
    if segments < 1:
        return np.zeros(0), np.zeros(0, dtype=int), np.zeros(0)
    if budget is not None and segments > budget:
        segment = np.unique(np.round(np.linspace(0, segments - 1, budget)).astype(int))
        s = np.full(len(segment), 0.5)
    else:
        per = int(np.clip((budget or BETWEEN_SAMPLES) // segments, 1, 7))
        s = np.tile(np.arange(1, per + 1) / (per + 1), segments)
        segment = np.repeat(np.arange(segments), per)
    return frames[segment] + (frames[segment + 1] - frames[segment]) * s, segment, s


def slope_offsets(frames, domain, periodic=False):
    """(before, after, span): times a little before and after each frame for central differences, inside the
    spline's ``domain`` (t0, t1) (wrapped around it on a closed loop, else clipped), and the time between them."""
    frames = np.asarray(frames, dtype=float)
    delta = _slope_delta(frames)
    t0, t1 = domain
    before, after = frames - delta, frames + delta
    if periodic:
        period = t1 - t0
        before = np.where(before < t0, before + period, before)
        after = np.where(after > t1, after - period, after)
        return before, after, np.full(len(frames), 2.0 * delta)
    before, after = np.maximum(before, t0), np.minimum(after, t1)
    return before, after, after - before


def _slope_delta(frames):
    """The time step of `slope_offsets`' central differences."""
    return 1e-3 * max(float(np.min(np.diff(frames))) if len(frames) > 1 else 1.0, 1e-3)


def _smoothing_lam(times, cutoff_period):
    return 0.0 if cutoff_period is None else cutoff_period_to_lam(cutoff_period, mean_key_spacing(times))


def _check_track(times, points, what):
    times = np.asarray(times, dtype=float)
    points = np.asarray(points, dtype=float)
    if len(times) < 2:
        raise ValueError(f"{what}: needs keys on at least two different frames, got {len(times)}")
    if not (np.isfinite(times).all() and np.isfinite(points).all()):
        raise ValueError(f"{what}: the keys contain non-finite values")
    return times, points


def _inside(times, frames):
    return (times >= frames[0] - FRAME_TOLERANCE) & (times <= frames[-1] + FRAME_TOLERANCE)


def _construct(manifold, points, times, shape, lam, velocities, tangents=None):
    """The spline of one call: `core.clamped.key_spline` with the shape's rules (a closed loop takes its keys
    without the closing one); ``tangents`` overrides the shape's."""
    if shape.periodic:
        points = points[..., :-1, :]
    fixed = None if shape.fixed is None or velocities is None else (shape.fixed, velocities)
    if shape.method == "optimal":  # spline_choice: natural tangents, no hold, no prescribed velocity
        if lam > 0.0:
            return fit(manifold, points, times, lam=lam, weights=_loop(shape), periodic=shape.periodic,
                       method="optimal")
        return interpolate(manifold, points, times, periodic=shape.periodic, method="optimal")
    # Holds are kept when interpolating. A smoothing spline smooths them like any data (as Blender's smoothing
    # tools do): sampled motion has equal neighbours at every symmetric extremum, which must not stop it.
    return clamped.key_spline(manifold, points, times, lam=lam, weights=None if lam == 0.0 else _loop(shape),
                              tangents=tangents or shape.tangents,
                              hold_tolerance=shape.hold_tolerance if lam == 0.0 else 0.0,
                              velocities=fixed, periodic=shape.periodic)


def _loop(shape):
    if shape.weights is None or not shape.periodic:
        return shape.weights
    return shape.weights[:-1]


def fit_rotation_track(times, quats, frames, *, mode, cutoff_period=None, reference=None, slopes=False,
                       what="rotation", shape=None, velocities=None, lock=None):
    """Fit a rotation spline through (interpolation) or near (``cutoff_period`` frames, smoothing) unit quaternions
    ``quats`` (n, 4) keyed at ``times`` (n,), and sample it at ``frames`` as channel values of rotation ``mode``,
    continuous along the samples and continuing from ``reference`` (a row of values in ``mode``, e.g. the first key).
    ``shape`` (a `Shape`) overrides cutoff_period and slopes.

    ValueError (naming ``what``) for bad data: too few keys, non-finite values, keys a half-turn apart."""
    if shape is None:
        shape = Shape(cutoff_period=cutoff_period, slopes=slopes)
    return fit_rotation_tracks(times, np.asarray(quats, dtype=float)[None], frames, modes=[mode], shape=shape,
                               references=[reference], whats=[what],
                               velocities=None if velocities is None else np.asarray(velocities)[None],
                               locks=[lock])[0]


def fit_rotation_tracks(times, quats, frames, *, modes, cutoff_period=None, references=None, slopes=False,
                        whats=None, shape=None, velocities=None, locks=None, between=None):
    """`fit_rotation_track` for m tracks keyed at the same ``times`` and baked at the same ``frames``, vectorized
    over blocks of tracks that run on worker threads: quats (m, n, 4); modes, references, whats, locks (`Lock` or
    None): one per track; velocities (m, n, 3): body angular velocities at the shape's fixed keys (rad/frame).
    between: the points checked between the frames (`between_times` with the shape's budget), if known.
    Returns m TrackResults; a bad track raises ValueError naming its ``what``.

    The quaternions must be unit (as `modes.to_quaternions` makes them; the core checks it) and may have any signs
    (the core makes each track sign-continuous).

    The tracks are split into thread blocks here, once: a block is never larger than the core's own block
    (`threads.track_blocks` for the same track size), so the core fits each in one piece, and sampling, measuring
    and converting run on the worker threads too."""
    if shape is None:
        shape = Shape(cutoff_period=cutoff_period, slopes=slopes)
    quats = np.asarray(quats, dtype=float)
    count = len(quats)
    whats = list(whats) if whats is not None else ["rotation"] * count
    references = list(references) if references is not None else [None] * count
    locks = list(locks) if locks is not None else [None] * count
    times = np.asarray(times, dtype=float)
    frames = np.asarray(frames, dtype=float)
    for what, track in zip(whats, quats):
        _check_track(times, track, what)
    lam = _smoothing_lam(times, shape.cutoff_period)
    if between is None:
        between = between_times(frames, shape.between_budget)
    parts = threads.run(
        lambda block: _fit_rotation_block(times, quats[block], frames, shape, lam, modes[block], references[block],
                                          whats[block], None if velocities is None else velocities[block],
                                          locks[block], between),
        threads.track_blocks(count, quats[0].size),
    )
    return [result for part in parts for result in part]


def _fit_rotation_block(times, quats, frames, shape, lam, modes, references, whats, velocities, locks, between):
    on_keys = np.array_equal(frames, times)
    check, segment, s = between
    # Smoothing baked on the key frames and checked at a few points only (Auto Clamped keys of motion capture): the
    # bake needs the nodes alone, so the tangents are clamped only where the spline is checked.
    lazy = (on_keys and lam > 0.0 and shape.tangents == "CLAMPED" and not shape.slopes and not shape.periodic
            and shape.fixed is None and len(s) < len(frames) - 1)
    spline = _named(lambda tracks: _construct(_SO3, quats[tracks], times, shape, lam,
                                              None if velocities is None else velocities[tracks],
                                              tangents="NATURAL" if lazy else None),
                    len(quats), whats)
    # On the knots the spline is its nodes (exactly: every evaluation passes through them); taken as they are.
    baked = _nodes_of(spline) if on_keys else spline(frames)
    inside = _inside(times, frames)
    # Mocap baked on its own key frames (the usual case): the spline at the keys is already sampled.
    if shape.deviations:
        at_keys = baked if on_keys else spline(np.clip(times[inside], times[0], times[-1]))
        deviations = np.max(_SO3.dist(at_keys, quats[:, inside]), axis=-1, initial=0.0)
    else:
        deviations = np.full(len(quats), np.nan)
    # On the knots the samples are the fitted nodes, already sign-continuous (the core's canonical form).
    samples = baked if on_keys and not shape.periodic else quaternion.sign_continuous(baked)
    # On the key frames the samples are the fitted nodes, whose consecutive logs the fit has already taken.
    accelerations = mean_square_angular_acceleration(samples, frames,
                                                     spline.node_steps() if on_keys and not shape.periodic else None)
    key_accelerations = mean_square_angular_acceleration(quats, times) if on_keys else np.full(len(quats), np.nan)
    if on_keys and len(s) == len(frames) - 1 and np.all(s == 0.5):
        between_samples = _segment_midpoints(spline)  # one point mid-segment: De Casteljau by half-way points
    elif on_keys and len(s) < len(frames) - 1:
        between_samples = _on_segments(spline, segment, s, lazy)  # a few points: only their segments are prepared
    else:
        between_samples = spline(check)
    offsets = still = None
    if shape.slopes:
        if on_keys:
            offsets = _along_velocities(spline, frames)
        else:
            before, after, span = slope_offsets(frames, (times[0], times[-1]), shape.periodic)
            offsets = (spline(before), spline(after), span)
        still = _still(spline, frames)
    results = []
    for index, mode in enumerate(modes):
        track_offsets = None if offsets is None else (offsets[0][index], offsets[1][index], offsets[2])
        values, channel_slopes = _channel_values(samples[index], mode, references[index], track_offsets,
                                                 locks[index])
        if still is not None:
            channel_slopes[still[index]] = 0.0
        results.append(TrackResult(frames, values, samples[index], channel_slopes, float(deviations[index]), lam,
                                   float(accelerations[index]), float(key_accelerations[index]),
                                   between_samples[index]))
    return results


def _nodes_of(spline):
    """The spline's nodes (..., n, 4), a view (what it evaluates to on its knots)."""
    return np.moveaxis(spline._nodes, 0, -2)


def _segment_midpoints(spline):
    """The spline halfway along each segment (..., n-1, 4): geodesic De Casteljau at s = ½, where every geodesic
    point is the normalized sum of two sign-aligned unit quaternions (what `BezierSpline` evaluates there, without
    its general machinery)."""
    if getattr(spline, "_control_points", None) is not None:
        cps = spline.control_points
        p0, p1, p2, p3 = (cps[..., i, :] for i in range(4))
    else:  # a velocity-form spline: its inner control points, without forming the control polygon
        nodes = _nodes_of(spline)
        third = (np.diff(spline.times) / 3.0)[:, None]
        p0, p3 = nodes[..., :-1, :], nodes[..., 1:, :]
        p1 = _SO3.exp(p0, third * spline._velocities[..., :-1, :])
        p2 = _SO3.exp(p3, -third * spline._velocities[..., 1:, :])

    def half(a, b):
        total = a + np.copysign(1.0, np.einsum("...i,...i->...", a, b))[..., None] * b
        total *= (1.0 / np.sqrt(np.einsum("...i,...i->...", total, total)))[..., None]
        return total

    b = half(p1, p2)
    return half(half(half(p0, p1), b), half(b, half(p2, p3)))


def _on_segments(spline, segment, s, clamp=False):
    """The spline (..., m, 4) at parameter s (m,) of its knot segments ``segment`` (m,) (bake frames on the knots),
    building the control points of those segments only: the segments, laid end to end on unit knots, are a spline
    of their own (De Casteljau depends only on the control points and s). ``clamp``: the spline's tangents are to
    be clamped (`core.clamped.clamp`), here only at the ends of these segments."""
    used, local = np.unique(segment, return_inverse=True)
    if getattr(spline, "_control_points", None) is not None:
        cps = spline.control_points[..., used, :, :]
    else:
        nodes = _nodes_of(spline)
        third = (np.diff(spline.times)[used] / 3.0)[:, None]
        if clamp:
            ends = np.concatenate((used, used + 1))
            clamped_at = clamped.clamp(_SO3, nodes, spline.times, spline._velocities, at=ends,
                                       steps=spline.node_steps())
            start, end = clamped_at[..., :len(used), :], clamped_at[..., len(used):, :]
        else:
            start, end = spline._velocities[..., used, :], spline._velocities[..., used + 1, :]
        p0, p3 = nodes[..., used, :], nodes[..., used + 1, :]
        p1 = _SO3.exp(p0, third * start)
        p2 = _SO3.exp(p3, -third * end)
        cps = np.stack((p0, p1, p2, p3), axis=-2)
    pieces = BezierSpline(_SO3, np.arange(len(used) + 1, dtype=float), cps)
    return pieces(local + s)


def _along_velocities(spline, frames):
    """The offsets of `slope_offsets` on the knots (``frames`` are the spline's times): each node moved a time δ
    either way along the spline's velocity there, exp(p, ∓δ v), instead of evaluated on the segments on either side.
    The central differences are then those of the rotations the keys' tangents point to: the channels' derivatives
    to O(δ²), at the ends too (where the segments allow only a one-sided difference, wrong by O(δ)), without the
    O(δ) trace of the acceleration's jump at a C¹ knot, and with no De Casteljau per sample."""
    delta = _slope_delta(frames)
    # q ⊗ Exp(±u) = cos|u/2| q ± q ⊗ (0, sinc·u/2): one product serves both sides.
    half = (0.5 * delta) * spline._velocities
    angle = np.sqrt(np.einsum("...i,...i->...", half, half))
    sinc = np.sinc(angle / np.pi)  # sin(angle) / angle, 1 at 0
    s = half * sinc[..., None]
    nodes = _nodes_of(spline)
    # (q ⊗ (0, s) written out: quaternion.multiply's general product is 2-3 times slower on these strided views)
    w, v = nodes[..., :1], nodes[..., 1:]
    side = np.concatenate((-np.einsum("...i,...i->...", v, s)[..., None], w * s + np.cross(v, s)), axis=-1)
    middle = np.cos(angle)[..., None] * nodes
    return middle - side, middle + side, np.full(len(frames), 2.0 * delta)


def _still(spline, frames):
    """(tracks..., k) bool: the frames that are knots where the spline stands still (velocity exactly zero: a
    hold's ends, a clamped extremum), whose channel slopes are then exactly zero (central differences around them
    would leave a trace of the neighbouring segments' curvature)."""
    knot = np.minimum(np.searchsorted(spline.times, frames), len(spline.times) - 1)
    on_knot = spline.times[knot] == frames
    if getattr(spline, "_control_points", None) is not None:
        cps = spline.control_points  # (..., n-1, 4, d): node i leaves with b_i+ = p_i when it stands still
        out = np.concatenate((np.all(cps[..., :, 1, :] == cps[..., :, 0, :], axis=-1),
                              np.all(cps[..., -1:, 2, :] == cps[..., -1:, 3, :], axis=-1)), axis=-1)
    else:
        out = ~np.any(spline._velocities != 0.0, axis=-1)
    return out[..., knot] & on_knot


def _named(construct, count, whats):
    """construct(slice of tracks) for all ``count`` tracks; a ValueError is raised again naming the first bad
    track's ``what`` (found by constructing them one by one, only on this error path)."""
    try:
        return construct(slice(0, count))
    except ValueError:
        for index, what in enumerate(whats):
            try:
                construct(slice(index, index + 1))
            except ValueError as exc:
                raise ValueError(f"{what}: {exc}") from exc
        raise


def _channel_values(samples, mode, reference, offsets=None, lock=None):
    """The channel values (k, channels) in rotation ``mode`` of a fitted track's samples (k, 4) (unit and
    sign-continuous), continuing from ``reference``; with offsets = (samples a little before, a little after, the
    time between them (k,)), also the channels' slopes (k, channels) by central differences, else None. With a
    `Lock`, the locked Euler channels keep their values and the free ones are the nearest rotation to the spline."""
    values = rotation_modes.from_unit_quaternions(samples, mode, reference)
    if lock is not None:
        values = rotation_modes.euler_with_locked(samples, mode, lock.mask, lock.at_frames, values)
    if offsets is None:
        return values, None
    before, after, span = offsets
    values_before = rotation_modes.from_unit_quaternions_near(before, mode, values)
    values_after = rotation_modes.from_unit_quaternions_near(after, mode, values)
    if lock is not None:
        values_before = rotation_modes.euler_with_locked(before, mode, lock.mask, lock.before, values_before)
        values_after = rotation_modes.euler_with_locked(after, mode, lock.mask, lock.after, values_after)
    return values, (values_after - values_before) / span[:, None]


def fit_vector_track(times, points, frames, *, cutoff_period=None, slopes=False, what="location", shape=None,
                     velocities=None):
    """The same on R^d (e.g. locations): the natural (smoothing) cubic spline, sampled at ``frames``, with the
    shape's holds, tangents, loop and weights, each channel on its own; velocities (n, d): the channels' slopes at
    the shape's fixed keys."""
    if shape is None:
        shape = Shape(cutoff_period=cutoff_period, slopes=slopes, hold_tolerance=0.0)
    times, points = _check_track(times, points, what)
    frames = np.asarray(frames, dtype=float)
    lam = _smoothing_lam(times, shape.cutoff_period)
    # Each channel on its own (R¹ tracks): the natural spline is per channel anyway, and holds and clamping then
    # follow Blender's per-channel rule exactly.
    channels = np.moveaxis(points, 1, 0)[..., None]
    try:
        spline = _construct(Euclidean(1), channels, times, shape, lam,
                            None if velocities is None else np.moveaxis(np.asarray(velocities, float), 1, 0)[..., None])

        def evaluate(t):
            return np.moveaxis(spline(t)[..., 0], 0, -1)

        values = evaluate(frames)
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from exc
    inside = _inside(times, frames)
    deviation = float(np.max(np.linalg.norm(evaluate(np.clip(times[inside], times[0], times[-1])) - points[inside],
                                            axis=1), initial=0.0))
    channel_slopes = None
    if shape.slopes:
        before, after, span = slope_offsets(frames, (times[0], times[-1]), shape.periodic)
        channel_slopes = (evaluate(after) - evaluate(before)) / span[:, None]
        channel_slopes[np.moveaxis(_still(spline, frames), 0, -1)] = 0.0
    return TrackResult(frames, values, values, channel_slopes, deviation, lam,
                       between_samples=evaluate(between_times(frames, shape.between_budget)[0]))
