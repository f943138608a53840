"""Knot placement and handles: the fewest keys whose per-channel Bézier curves play within a tolerance of a target.
Numpy only (no bpy).

A track is a target sampled at check times (every frame, sub-frames and the original keys): channel values
``target`` (M, C) in the owner's rotation mode (then location, if included), and the target rotations as unit
quaternions. Keys may only sit on candidate frames (a subset of the check times). Between two keys every channel is
a cubic Bézier whose handles sit a third of the way to the neighbouring key in time, so x(u) is linear and the
curve is a plain cubic in time; its two inner control values and, where the end key is not forced, the end key's
value are the unknowns.

**Greedy forward segmentation.** From the current key a, the end b of the segment grows by doubling (starting at the
previous segment's length) and is then bisected between the last end that fits and the first that does not; the
longest end found is kept and the next segment starts there. Each trial costs its samples, and a segment of L
frames takes O(log L) trials, so a track costs O(n log n) in its frames. All tracks advance together: every trial
step evaluates one trial segment of every unfinished track in one vectorized pass over their samples.

**Key values and handles.** Forced keys (a track's ends, holds, the keys Sparse keeps) have the target's values;
every other key's value is fitted with the segment that ends there (`FIT_END_VALUES`), drawn towards the target's
by `END_PULL`, and the next segment starts from it. In the search each segment's inner control values (and that end
value) per channel are the least-squares best ones for the segment, in closed form (a 2 × 2 or 3 × 3 system, the
same matrix for every channel), so a key's two handles need not share a slope. The check below is what keeps the
tolerance, key values included.

**Handles aligned wherever that costs no key.** After the search `_align` gives each interior key one slope per
channel for both handles (Blender's Aligned handles, C¹) where both segments next to it still play within the
tolerance. A loop (Cycles) uses one seam slope at its first and last key. Holds (constant stretches of a channel
group) are exact: the stretch is one flat segment, its ends are keys with flat handles. (Requiring C¹ during the
search, each segment inheriting its start slope, took 1.6 to 2.6 times the keys on captures: the error of each
inherited slope propagates into the next segment.)

**Minimax refits (one by default).** With ``MINIMAX_PASSES`` > 0, a trial that the least-squares fit does not
keep within the tolerance is refitted up to that many times with weights that grow where its error is largest
(Lawson's iteration towards the smallest largest error), and fits if one of them does: fewer keys, more time (see
MINIMAX_PASSES).

**The check.** A trial fits when, at every check time in it, the rotation played from its channels (normalized as
Blender does for quaternions) is within the tolerance of the target rotation, and the location (if any) within
its own tolerance; channels that are not written (locked, unkeyed) play their target.
"""

from dataclasses import dataclass, field

import numpy as np

from ...core import so3_tracks
from .. import modes as rotation_modes


@dataclass
class Problem:
    """One track to simplify.

    samples (M,): sorted check times; target (M, C): channel values to play (rotation channels first, then
    location); quats (M, 4): the target rotations (unit); candidates (n,): indices into samples where keys may be;
    fixed (C,): channels that keep their target (not written); hold (n-1, C): candidate intervals where a channel's
    group is held constant; forced (n,): candidates that must be keys; seam_slope (C,) or None: a loop's slope at its
    first and last key; tolerance (radians) and location_tolerance (scene units) as used in the search."""

    samples: np.ndarray
    target: np.ndarray
    quats: np.ndarray
    candidates: np.ndarray
    fixed: np.ndarray
    hold: np.ndarray
    forced: np.ndarray
    tolerance: float
    location_tolerance: float = float("inf")
    seam_slope: object = None


@dataclass
class Segments:
    """The keys chosen for one track: keys (k,) candidate indices; values (k, C) the keys' channel values; p1, p2
    (k-1, C) the inner control values of each segment; failed: segments that missed the tolerance (none unless a
    single step cannot meet it)."""

    keys: np.ndarray
    values: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    failed: list = field(default_factory=list)


@dataclass
class _Trials:
    """Trial segments gathered for their fits (`_Batch.gather`). Per sample: idx (L,) into the batch's samples, seg
    (L,) the trial, basis (b0, b1, b2, b3) (L,) the Bernstein values, terms (6 + 3C, L) the products whose sums
    per trial are the normal equations (channel-major, like every per-sample array of the search). Per trial:
    starts, lengths (k,) of its samples; P0, P3 (k, C) its key values (P3 where the end is not fitted); P1, P2
    (k, C) where they are not fitted; inside, end_fixed (k, C); start_free (k,); free3 (k,) or None: the trials
    whose end value is fitted; target_end (k, C)."""

    idx: np.ndarray
    seg: np.ndarray
    basis: tuple
    terms: np.ndarray
    starts: np.ndarray
    lengths: np.ndarray
    P0: np.ndarray
    P3: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    inside: np.ndarray
    end_fixed: np.ndarray
    start_free: np.ndarray
    free3: object
    target_end: np.ndarray

    def end_terms(self, P3):
        """What the key values contribute at the samples (C, L): P0·b0 + P3·b3, with the end values ``P3`` (k, C)."""
        b0, _b1, _b2, b3 = self.basis
        return np.take(self.P0.T, self.seg, axis=1) * b0 + np.take(P3.T, self.seg, axis=1) * b3

    def subset(self, rows, samples, seg):
        """The trials ``rows`` (sorted) alone: ``samples`` their samples' positions here, ``seg`` (len(samples),)
        their index among ``rows``."""
        lengths = self.lengths[rows]
        return _Trials(self.idx[samples], seg, tuple(b[samples] for b in self.basis), self.terms[:, samples],
                       np.cumsum(lengths) - lengths, lengths, self.P0[rows], self.P3[rows], self.P1[rows],
                       self.P2[rows], self.inside[rows], self.end_fixed[rows], self.start_free[rows],
                       None if self.free3 is None else self.free3[rows], self.target_end[rows])


class _Batch:
    """Tracks concatenated: flat samples, targets and candidates, with per-track offsets."""

    def __init__(self, problems, mode, rotation_channels):
        self.mode = mode
        self.rc = rotation_channels
        self.problems = problems
        sample_offsets = np.cumsum([0] + [len(p.samples) for p in problems])
        candidate_offsets = np.cumsum([0] + [len(p.candidates) for p in problems])
        self.S = np.concatenate([p.samples for p in problems])
        # Channel-major (channels, samples): gathers and products of contiguous rows are several times cheaper than
        # of the columns of (samples, channels) arrays.
        self.YT = np.ascontiguousarray(np.concatenate([p.target for p in problems]).T)
        self.QT = np.ascontiguousarray(np.concatenate([p.quats for p in problems]).T)
        self.cs = np.concatenate([p.candidates + o for p, o in zip(problems, sample_offsets[:-1])])
        self.T = self.S[self.cs]
        self.first = candidate_offsets[:-1]
        self.last = candidate_offsets[1:] - 1
        C = len(self.YT)
        self.fixed = np.stack([p.fixed for p in problems])  # (B, C)
        self.any_fixed = bool(self.fixed.any())
        # hold[i] for the interval after candidate i (False at a track's last candidate); prefix counts per channel
        hold = np.zeros((len(self.cs), C), dtype=bool)
        forced = np.zeros(len(self.cs), dtype=bool)
        for p, o in zip(problems, candidate_offsets[:-1]):
            hold[o : o + len(p.candidates) - 1] = p.hold
            forced[o : o + len(p.candidates)] = p.forced
            forced[o] = forced[o + len(p.candidates) - 1] = True
        self.hold_after = hold
        self.hold_count = np.concatenate((np.zeros((1, C), dtype=np.int64), np.cumsum(hold, axis=0)))
        # next forced candidate strictly after each one (within its track: a track's last is forced)
        index = np.arange(len(self.cs))
        marks = np.where(forced, index, len(self.cs))
        after = np.minimum.accumulate(marks[::-1])[::-1]
        self.next_forced = np.concatenate((after[1:], [len(self.cs) - 1]))
        self.seam = np.stack([np.zeros(C) if p.seam_slope is None else p.seam_slope for p in problems])
        self.cyclic = np.array([p.seam_slope is not None for p in problems])
        # cos² of half the tolerance: |<q, Q>|² >= cos²·|q|² is "within the tolerance", with no square root or trig
        self.cos2 = np.array([np.cos(0.5 * min(p.tolerance, np.pi)) ** 2 for p in problems])
        self.loc2 = np.array([p.location_tolerance ** 2 for p in problems])

    def at(self, samples):
        """The target's channel values (k, C) at the samples (k,)."""
        return np.ascontiguousarray(np.take(self.YT, samples, axis=1).T)

    # ------------------------------------------------------------------------------------------- one pass

    def gather(self, track, a, b, start_slope, start_free, start_values=None, end_values=None, end_free=None):
        """The `_Trials` of trial segments [a, b] of ``track``: their samples, Bernstein bases and what their fits
        need. start_slope (k, C): the start slopes where the start is not free (``start_free`` (k,)); start_values,
        end_values (k, C): the values of the keys at a and b (default: the target's there); end_free (k,): the
        trials whose end value is fitted too (`_free_end`), where their start is free and no channel's end is held
        or flat."""
        sa, sb = self.cs[a], self.cs[b]
        lengths = sb - sa + 1
        starts = np.cumsum(lengths) - lengths
        seg = np.repeat(np.arange(len(a)), lengths)
        idx = np.arange(lengths.sum()) - np.repeat(starts - sa, lengths)
        ta, tb = self.T[a], self.T[b]
        span = tb - ta
        u = (np.take(self.S, idx) - np.take(ta, seg)) / np.take(span, seg)
        s = 1.0 - u
        us = 3.0 * u * s
        b0, b1, b2, b3 = s * s * s, us * s, us * u, u * u * u
        P0 = self.at(sa) if start_values is None else start_values
        P3 = self.at(sb) if end_values is None else end_values
        third = (span / 3.0)[:, None]
        inside = (self.hold_count[b] - self.hold_count[a]) == (b - a)[:, None]  # (k, C) held all along
        end_zero = self.hold_after[b]  # a hold starts at b: flat end
        end_fixed = end_zero | (self.cyclic[track] & (b == self.last[track]))[:, None]
        end_slope = np.where(end_zero, 0.0, self.seam[track])
        # One set of sums serves both a fixed end value and a fitted one: with r0 = target - P0·b0, the fixed end's
        # right-hand sides are Σ b_i r0 - P3 Σ b_i b3.
        r0 = np.take(self.YT, idx, axis=1)
        r0 -= np.take(P0.T, seg, axis=1) * b0
        C = len(r0)
        terms = np.empty((6 + 3 * C, len(idx)))
        for row, (x, y) in enumerate(((b1, b1), (b1, b2), (b2, b2), (b1, b3), (b2, b3), (b3, b3))):
            np.multiply(x, y, out=terms[row])
        for row, x in zip((6, 6 + C, 6 + 2 * C), (b1, b2, b3)):
            np.multiply(x, r0, out=terms[row : row + C])
        free3 = None
        if end_free is not None:
            free3 = end_free & start_free & ~(end_fixed | inside).any(axis=1)
        return _Trials(idx, seg, (b0, b1, b2, b3), terms, starts, lengths, P0, P3, P0 + start_slope * third,
                       P3 - end_slope * third, inside, end_fixed, start_free, free3, self.at(sb))

    @staticmethod
    def solve(trials, weights=None):
        """The least-squares control values (P1, P2, P3) (k, C) of the `_Trials` (their samples weighted by
        ``weights`` (L,) if given), and what their end values contribute at the samples (L, C) (P0·b0 + P3·b3)."""
        t = trials
        terms = t.terms if weights is None else t.terms * weights
        A = np.add.reduceat(terms, t.starts, axis=1)
        A11, A12, A22, A13, A23, A33 = (A[i][:, None] for i in range(6))
        C = t.P0.shape[1]
        h1, h2, h3 = A[6 : 6 + C].T, A[6 + C : 6 + 2 * C].T, A[6 + 2 * C :].T
        P3 = t.P3
        g1, g2 = h1 - A13 * P3, h2 - A23 * P3
        start_free, end_fixed = t.start_free[:, None], t.end_fixed
        free1 = start_free & ~end_fixed
        det = A11 * A22 - A12 * A12
        both = np.where(det > 0.0, det, 1.0)
        P1 = np.where(free1, (A22 * g1 - A12 * g2) / both, t.P1)
        P2 = np.where(free1, (A11 * g2 - A12 * g1) / both,
                      np.where(end_fixed, t.P2, (g2 - A12 * P1) / A22))
        P1 = np.where(start_free & end_fixed, (g1 - A12 * P2) / A11, P1)
        if t.free3 is not None and t.free3.any():
            P1, P2, P3 = _free_end(t.free3, (A11, A12, A22, A13, A23, A33), (h1, h2, h3), t.lengths, t.target_end,
                                   P1, P2, P3)
        P1 = np.where(t.inside, t.P0, P1)
        P2 = np.where(t.inside, t.P0, P2)
        return P1, P2, P3, t.end_terms(P3)

    def play(self, track, idx, seg, basis, P0, P1, P2, P3):
        """Channel values (C, L) the segments play at their samples (fixed channels play their target); P0 and P3
        are those ``basis`` was made with."""
        _b0, b1, b2, _b3, ends = basis
        values = ends + np.take(P1.T, seg, axis=1) * b1
        values += np.take(P2.T, seg, axis=1) * b2
        if self.any_fixed:
            values = np.where(np.take(self.fixed[track].T, seg, axis=1), np.take(self.YT, idx, axis=1), values)
        return values

    def within(self, track, idx, seg, starts, values, excess=None):
        """(k,) whether every sample of each segment is within the tolerances. ``excess``: a list that receives
        each sample's error relative to the tolerance (L,), about (angle / tolerance)² (or (distance / location
        tolerance)², whichever is larger): above 1 means outside."""
        q = _quaternions(values[: self.rc], self.mode)
        target = np.take(self.QT, idx, axis=1)
        dot = so3_tracks.dot(q, target)
        norm = so3_tracks.dot(q, q)
        cos2 = np.take(self.cos2[track], seg)
        ok = dot * dot >= cos2 * norm
        if excess is not None:
            # 1 - cos²(θ/2) = sin²(θ/2), against its value at the tolerance
            relative = np.maximum(norm - dot * dot, 0.0) / np.maximum((1.0 - cos2) * norm, 1e-300)
        if len(values) > self.rc:
            d = values[self.rc :] - np.take(self.YT[self.rc :], idx, axis=1)
            d2 = so3_tracks.dot(d, d)
            loc2 = np.take(self.loc2[track], seg)
            ok &= d2 <= loc2
            if excess is not None:
                relative = np.maximum(relative, d2 / np.maximum(loc2, 1e-300))
        if excess is not None:
            excess.append(relative)
        return np.logical_and.reduceat(ok, starts)


#: Whether the values of keys that are not forced are fitted (each with the segment that ends there) rather than
#: the target's: on the benchmark's clips 4 % (0.02° capture), 2.5 % (0.1°) and 6 % (BVH) fewer keys, the search
#: taking about 1.3 times as long.
FIT_END_VALUES = True
#: How strongly a fitted end value is drawn towards the target's value at that key: the weight of the penalty
#: |P3 - target|² per sample of the segment. Without it the least squares leave the end up to the tolerance away, and
#: the next segment starts there with less room (on the benchmark's 0.02° capture 6 % more keys than fixed end values;
#: with 0.1, 4 % fewer; 0.05 to 0.2 gave about the same).
END_PULL = 0.1


def _free_end(free, sums, rhs, lengths, target_end, P1, P2, P3):
    """The trials ``free`` (k,) refitted with their end value P3 as a third unknown per channel (the same 3 × 3
    matrix for every channel, solved by its adjugate): least squares on the segment's samples plus END_PULL ×
    samples × |P3 - target_end|². A trial whose matrix is singular keeps its fixed-end fit. Returns P1, P2, P3."""
    A11, A12, A22, A13, A23, A33 = (x[free, 0] for x in sums)
    pull = END_PULL * lengths[free]
    A33 = A33 + pull
    h1, h2, h3 = rhs[0][free], rhs[1][free], rhs[2][free] + pull[:, None] * target_end[free]
    c11, c12, c13 = A22 * A33 - A23 * A23, A13 * A23 - A12 * A33, A12 * A23 - A13 * A22
    c22, c23, c33 = A11 * A33 - A13 * A13, A12 * A13 - A11 * A23, A11 * A22 - A12 * A12
    det = A11 * c11 + A12 * c12 + A13 * c13
    ok = det > 1e-12 * np.abs(A11 * A22 * A33)
    inv = 1.0 / np.where(ok, det, 1.0)
    rows = np.flatnonzero(free)[ok]
    P1, P2, P3 = P1.copy(), P2.copy(), P3.copy()
    for out, (ca, cb, cc) in ((P1, (c11, c12, c13)), (P2, (c12, c22, c23)), (P3, (c13, c23, c33))):
        out[rows] = ((ca[:, None] * h1 + cb[:, None] * h2 + cc[:, None] * h3) * inv[:, None])[ok]
    return P1, P2, P3


def _quaternions(values, mode):
    """Quaternions (4, L) (not normalized for QUATERNION: the caller compares |<q, Q>|² with |q|²) of channel values
    (channels, L)."""
    if mode == "QUATERNION":
        return values
    if mode == "AXIS_ANGLE":
        return rotation_modes.axis_angle_to_quaternion(values.T).T
    return rotation_modes.euler_to_quaternion(values.T, mode).T


def simplify(problems, mode, rotation_channels, *, progress=None, minimax_passes=None):
    """The keys of every track in ``problems`` (all in rotation ``mode``, with the same channels): a list of
    Segments, one per problem. ``minimax_passes``: see MINIMAX_PASSES (its value by default). ``progress(done,
    total)`` is called as the keys advance along the tracks: candidates passed, of all the tracks' candidates (at
    each whole percent)."""
    passes = MINIMAX_PASSES if minimax_passes is None else int(minimax_passes)
    if not problems:
        return []
    batch = _Batch(problems, mode, rotation_channels)
    B = len(problems)
    C = len(batch.YT)
    a = batch.first.copy()
    limit = batch.next_forced[a]
    length = np.ones(B, dtype=np.int64)  # the last accepted segment's length (candidates): the first trial's
    b = np.minimum(a + length, limit)
    good = np.full(B, -1)  # the longest end that fitted so far (-1: none yet)
    bad = np.full(B, -1)  # the shortest end that did not (-1: none yet)
    good_p1 = np.zeros((B, C))
    good_p2 = np.zeros((B, C))
    good_p3 = np.zeros((B, C))
    start_values = batch.at(batch.cs[a])  # the current key's values (fitted, unless the key is forced)
    start_free = ~batch.cyclic.copy()
    active = np.ones(B, dtype=bool)
    # accepted segments, in the order found: (track, end key, p1, p2, end value, failed)
    found_track, found_end, found_p1, found_p2, found_p3, found_failed = [], [], [], [], [], []
    total = int((batch.last - batch.first).sum())
    percent = -1
    while active.any():
        track = np.flatnonzero(active)
        ta, tb = a[track], b[track]
        # a forced key keeps the target's value; any other key's value is fitted with the segment ending there
        trials = batch.gather(track, ta, tb, batch.seam[track], start_free[track], start_values[track],
                              end_free=(tb < limit[track]) & FIT_END_VALUES)
        P1, P2, P3, ends = batch.solve(trials)
        idx, seg, starts = trials.idx, trials.seg, trials.starts
        values = batch.play(track, idx, seg, trials.basis + (ends,), trials.P0, P1, P2, P3)
        if not passes:
            ok = batch.within(track, idx, seg, starts, values)
        else:
            excess = []
            ok = batch.within(track, idx, seg, starts, values, excess=excess)
            if not ok.all():
                ok, P1, P2, P3 = _minimax(batch, track, trials, ok, (P1, P2, P3), excess[0], passes)
        # the bracket [good, bad) of every trial's track, and the trial's result kept where it fitted
        good_t = np.where(ok, tb, good[track])
        bad_t = np.where(ok, bad[track], tb)
        good_p1[track[ok]], good_p2[track[ok]], good_p3[track[ok]] = P1[ok], P2[ok], P3[ok]
        lim = limit[track]
        done = (good_t >= lim) | ((bad_t >= 0) & (bad_t - good_t <= 1))
        single = ~ok & (tb - ta <= 1)  # not even one step fits: kept as it is (reported as failed)
        done |= single
        # the next trial: doubling until a trial fails, then bisection of the bracket
        upper = np.where(bad_t >= 0, bad_t - 1, lim)
        lower = np.maximum(good_t + 1, ta + 1)
        nxt = np.where(bad_t >= 0, (np.maximum(good_t, ta) + bad_t) // 2, ta + 2 * (tb - ta))
        nxt = np.clip(nxt, lower, upper)
        good[track], bad[track] = good_t, bad_t
        b[track] = nxt
        finished = track[done]
        if len(finished):
            ends = np.where(single[done], tb[done], good_t[done])
            p1 = np.where(single[done][:, None], P1[done], good_p1[finished])
            p2 = np.where(single[done][:, None], P2[done], good_p2[finished])
            p3 = np.where(single[done][:, None], P3[done], good_p3[finished])
            found_track.append(finished)
            found_end.append(ends)
            found_p1.append(p1)
            found_p2.append(p2)
            found_p3.append(p3)
            found_failed.append(single[done])
            start_values[finished] = p3
            length[finished] = np.maximum(ends - a[finished], 1)
            a[finished] = ends
            start_free[finished] = True
            good[finished] = bad[finished] = -1
            over = ends >= batch.last[finished]
            active[finished[over]] = False
            going = finished[~over]
            limit[going] = batch.next_forced[a[going]]
            b[going] = np.minimum(a[going] + length[going], limit[going])
        if progress is not None:
            done = int((a - batch.first).sum())  # (a finished track's start is its last candidate)
            if 100 * done // max(total, 1) != percent:
                percent = 100 * done // max(total, 1)
                progress(done, total)
    return _segments(batch, problems, found_track, found_end, found_p1, found_p2, found_p3, found_failed)


def _segments(batch, problems, found_track, found_end, found_p1, found_p2, found_p3, found_failed):
    """Segments per problem from the accepted segments (in the order found), with aligned handles where they
    keep the tolerance."""
    B = len(problems)
    C = len(batch.YT)
    track = np.concatenate(found_track)
    order = np.argsort(track, kind="stable")  # per track, in the order found (along the track)
    track = track[order]
    ends = np.concatenate(found_end)[order]
    p1 = np.concatenate(found_p1)[order].reshape(-1, C)
    p2 = np.concatenate(found_p2)[order].reshape(-1, C)
    p3 = np.concatenate(found_p3)[order].reshape(-1, C)
    failed = np.concatenate(found_failed)[order]
    per_track = np.bincount(track, minlength=B)
    counts = per_track + 1
    segment_start = np.cumsum(per_track) - per_track
    keys = np.empty(counts.sum(), dtype=np.int64)
    key_start = np.cumsum(counts) - counts
    keys[key_start] = batch.first
    rank = np.arange(len(track)) - segment_start[track]
    keys[key_start[track] + rank + 1] = ends
    values = np.empty((len(keys), C))
    values[key_start] = batch.at(batch.cs[batch.first])
    values[key_start[track] + rank + 1] = p3
    _align(batch, keys, values, counts, p1, p2)
    results = []
    for i in range(B):
        k0, k1 = key_start[i], key_start[i] + counts[i]
        s0, s1 = segment_start[i], segment_start[i] + per_track[i]
        results.append(Segments(keys[k0:k1] - batch.first[i], values[k0:k1], p1[s0:s1], p2[s0:s1],
                                [int(j) for j in np.flatnonzero(failed[s0:s1])]))
    return results


#: Reweighted refits of a trial segment that the least-squares fit does not keep within the tolerance (Lawson's
#: iteration towards the fit of the smallest largest error); 0 keeps the plain least squares. With fitted end values
#: (FIT_END_VALUES), on the benchmark's clips at a 0.1° tolerance (docs/simplify.md, section 5), one pass takes
#: 3.6 % (0.02° capture), 9 % (0.1°) and 6 % (BVH) fewer keys for about 1.6 times the search's time; three passes
#: 2.2 % fewer again on the 0.02° capture for twice the time of one.
MINIMAX_PASSES = 1
#: Only the trials whose largest angle is at most this many times the tolerance are refitted: the others are too far
#: off for the reweighting to bring them in. On the benchmark's clips with one pass, refitting only those within 1.4
#: (or even 1.2) times the tolerance took the same keys as refitting every failed trial, and a quarter off the
#: search's time; with three passes 0.2 % more keys on the 0.02° capture, the same on the others.
MINIMAX_REACH = 1.4


def _minimax(batch, track, trials, ok, controls, excess, passes):
    """Refit the `_Trials` that failed with weights that grow where the error is largest (Lawson's iteration: each
    sample's weight times its error relative to the segment's largest, plus a floor), up to ``passes`` times,
    keeping the first fit that plays within the tolerance (checked as any trial is); their samples and bases are
    those already gathered. Only trials within MINIMAX_REACH of the tolerance are refitted. ``controls``: the
    trials' (P1, P2, P3); ``excess``: the samples' errors relative to the tolerance, squared (`_Batch.within`).
    Returns (ok, P1, P2, P3) updated."""
    ok = ok.copy()
    P1, P2, P3 = (x.copy() for x in controls)
    seg = trials.seg
    error = np.sqrt(excess)  # about angle / tolerance
    weights = np.ones(len(seg))
    largest = np.zeros(len(ok))
    np.maximum.at(largest, seg, excess)
    todo = np.flatnonzero(~ok & (largest <= MINIMAX_REACH ** 2))
    for _ in range(passes):
        if not len(todo):
            break
        samples = np.flatnonzero(np.isin(seg, todo))
        e = error[samples]
        local = np.searchsorted(todo, seg[samples])  # the trial of each sample, among those left
        peak = np.zeros(len(todo))
        np.maximum.at(peak, local, e)
        w = weights[samples] * (e / np.maximum(peak[local], 1e-300) + 0.05)
        w /= np.maximum(np.bincount(local, w) / np.bincount(local), 1e-300)[local]
        weights[samples] = w
        t = track[todo]
        sub = trials.subset(todo, samples, local)
        Q1, Q2, Q3, ends = batch.solve(sub, w)
        more = []
        fits = batch.within(t, sub.idx, local, sub.starts,
                            batch.play(t, sub.idx, local, sub.basis + (ends,), sub.P0, Q1, Q2, Q3), more)
        done = todo[fits]
        ok[done] = True
        P1[done], P2[done], P3[done] = Q1[fits], Q2[fits], Q3[fits]
        error[samples] = np.sqrt(more[0])
        todo = todo[~fits]
    return ok, P1, P2, P3


#: samples per vectorized piece of `_align` at most (about: pieces of keys of equal counts).
ALIGN_SAMPLES = 200_000


def _align(batch, keys, values, counts, p1, p2, passes=1):
    """Make interior keys C¹ (one slope per channel for both handles) where both segments next to the key still
    play within the tolerance: the shared slope is the least-squares best one for the two segments together, the
    segments' far handles kept. Keys of even and odd rank are done in turn, so no segment has both ends changed at
    once. ``keys`` (K,) and their ``values`` (K, C), concatenated over tracks (``counts`` per track); p1, p2
    (K - tracks, C), changed in place."""
    track_of_key = np.repeat(np.arange(len(counts)), counts)
    key_start = np.cumsum(counts) - counts
    rank = np.arange(len(keys)) - key_start[track_of_key]
    interior = (rank > 0) & (rank < counts[track_of_key] - 1)
    # segment s of track i joins keys k and k+1; the segment arriving at key k is k - i - 1, leaving it k - i
    for _ in range(passes):
        for parity in (0, 1):
            same_parity = np.flatnonzero(interior & (rank % 2 == parity))
            if not len(same_parity):
                continue
            # in pieces of about ALIGN_SAMPLES samples (every key's two segments at once would be the whole clip)
            samples = int((batch.cs[keys[same_parity + 1]] - batch.cs[keys[same_parity - 1]]).sum())
            for k in np.array_split(same_parity, samples // ALIGN_SAMPLES + 1):
                track = track_of_key[k]
                left, right = k - track - 1, k - track
                _align_keys(batch, track, (keys[k - 1], keys[k], keys[k + 1]),
                            (values[k - 1], values[k], values[k + 1]), p1, p2, left, right)


def _align_keys(batch, track, keys, values, p1, p2, left, right):
    """Try one shared slope at keys kb (global candidates) between segments [ka, kb] (index ``left``) and [kb, kc]
    (``right``), ``keys`` = (ka, kb, kc), with their ``values`` (three (k, C))."""
    ka, kb, kc = keys
    va, vb, vc = values
    zero = np.zeros((len(track), len(batch.YT)))
    free = np.ones(len(track), dtype=bool)
    # the two segments' samples and Bernstein bases (their control values are made below)
    left_trials = batch.gather(track, ka, kb, zero, free, start_values=va, end_values=vb)
    right_trials = batch.gather(track, kb, kc, zero, free, start_values=vb, end_values=vc)
    idx_l, seg_l, starts_l, P0_l, P3_l = (left_trials.idx, left_trials.seg, left_trials.starts, left_trials.P0,
                                          left_trials.P3)
    idx_r, seg_r, starts_r, P0_r, P3_r = (right_trials.idx, right_trials.seg, right_trials.starts, right_trials.P0,
                                          right_trials.P3)
    basis_l = left_trials.basis + (left_trials.end_terms(P3_l),)
    basis_r = right_trials.basis + (right_trials.end_terms(P3_r),)
    third_l = ((batch.T[kb] - batch.T[ka]) / 3.0)[:, None]
    third_r = ((batch.T[kc] - batch.T[kb]) / 3.0)[:, None]
    # left: P2 = P3 - m·third_l; right: P1 = P0 + m·third_r. Residuals without the m terms:
    b0, b1, b2, b3, _ends = basis_l
    per_sample = lambda x, seg: np.take(x.T, seg, axis=1)  # noqa: E731 (per-trial (k, C) at the samples: (C, L))
    r_l = (np.take(batch.YT, idx_l, axis=1) - per_sample(P0_l, seg_l) * b0 - per_sample(p1[left], seg_l) * b1
           - per_sample(P3_l, seg_l) * (b2 + b3))
    c0, c1, c2, c3, _ends = basis_r
    r_r = (np.take(batch.YT, idx_r, axis=1) - per_sample(P0_r, seg_r) * (c0 + c1) - per_sample(p2[right], seg_r) * c2
           - per_sample(P3_r, seg_r) * c3)
    num = (np.add.reduceat(-b2 * r_l, starts_l, axis=1).T * third_l
           + np.add.reduceat(c1 * r_r, starts_r, axis=1).T * third_r)
    den = (np.add.reduceat(b2 * b2, starts_l)[:, None] * third_l ** 2
           + np.add.reduceat(c1 * c1, starts_r)[:, None] * third_r ** 2)
    slope = num / np.where(den > 0.0, den, 1.0)
    new_p2 = P3_l - slope * third_l
    new_p1 = P0_r + slope * third_r
    # channels held at the key (flat handles) or fixed keep what they have
    keep = batch.hold_after[kb] | batch.fixed[track]
    keep |= np.concatenate((np.zeros((1, keep.shape[1]), bool), batch.hold_after[:-1]))[kb]
    new_p2 = np.where(keep, p2[left], new_p2)
    new_p1 = np.where(keep, p1[right], new_p1)
    ok_l = batch.within(track, idx_l, seg_l, starts_l,
                        batch.play(track, idx_l, seg_l, basis_l, P0_l, p1[left], new_p2, P3_l))
    ok_r = batch.within(track, idx_r, seg_r, starts_r,
                        batch.play(track, idx_r, seg_r, basis_r, P0_r, new_p1, p2[right], P3_r))
    ok = ok_l & ok_r
    p2[left[ok]] = new_p2[ok]
    p1[right[ok]] = new_p1[ok]
