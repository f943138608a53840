"""Knot placement and handles: the fewest keys whose per-channel Bézier curves play within a tolerance of a target.
Numpy only (no bpy).

A track is a target sampled at check times (every frame, sub-frames and the original keys): channel values
``target`` (M, C) in the owner's rotation mode (then location, if included), and the target rotations as unit
quaternions. Keys may only sit on candidate frames (a subset of the check times). Between two keys every channel is
a cubic Bézier whose handles sit a third of the way to the neighbouring key in time, so x(u) is linear and the
curve is a plain cubic in time; its two inner control values are the unknowns.

**Greedy forward segmentation.** From the current key a, the end b of the segment grows by doubling (starting at the
previous segment's length) and is then bisected between the last end that fits and the first that does not; the
longest end found is kept and the next segment starts there. Each trial costs its samples, and a segment of L
frames takes O(log L) trials, so a track costs O(n log n) in its frames. All tracks advance together: every trial
step evaluates one trial segment of every unfinished track in one vectorized pass over their samples.

**Handles: free where they must be, aligned wherever that costs no key.** The key values are the target's. In the
search each segment's two inner control values per channel are the least-squares best ones for the segment, in
closed form (a 2 × 2 system, the same matrix for every channel), so a key's two handles need not share a slope.
Then `_align` gives each interior key one slope per channel for both handles (Blender's Aligned handles, C¹) where
both segments next to it still play within the tolerance. A loop (Cycles) uses one seam slope at its first and last
key. Holds (constant stretches of a channel group) are exact: the stretch is one flat segment, its ends are keys
with flat handles. (Requiring C¹ during the search, each segment inheriting its start slope, took 1.6 to 2.6 times
the keys on captures: the error of each inherited slope propagates into the next segment.)

**Minimax refits (off by default).** With ``MINIMAX_PASSES`` > 0, a trial that the least-squares fit does not
keep within the tolerance is refitted up to that many times with weights that grow where its error is largest
(Lawson's iteration towards the smallest largest error), and fits if one of them does: fewer keys, more time (see
MINIMAX_PASSES).

**The check.** A trial fits when, at every check time in it, the rotation played from its channels (normalized as
Blender does for quaternions) is within the tolerance of the target rotation, and the location (if any) within
its own tolerance; channels that are not written (locked, unkeyed) play their target.
"""

from dataclasses import dataclass, field

import numpy as np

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
    """The keys chosen for one track: keys (k,) candidate indices; p1, p2 (k-1, C) the inner control values of each
    segment; failed: segments that missed the tolerance (none unless a single step cannot meet it)."""

    keys: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    failed: list = field(default_factory=list)


class _Batch:
    """Tracks concatenated: flat samples, targets and candidates, with per-track offsets."""

    def __init__(self, problems, mode, rotation_channels):
        self.mode = mode
        self.rc = rotation_channels
        self.problems = problems
        sample_offsets = np.cumsum([0] + [len(p.samples) for p in problems])
        candidate_offsets = np.cumsum([0] + [len(p.candidates) for p in problems])
        self.S = np.concatenate([p.samples for p in problems])
        self.Y = np.concatenate([p.target for p in problems])
        self.Q = np.concatenate([p.quats for p in problems])
        self.cs = np.concatenate([p.candidates + o for p, o in zip(problems, sample_offsets[:-1])])
        self.T = self.S[self.cs]
        self.first = candidate_offsets[:-1]
        self.last = candidate_offsets[1:] - 1
        C = self.Y.shape[1]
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

    # ------------------------------------------------------------------------------------------- one pass

    def controls(self, track, a, b, start_slope, start_free, weights=None):
        """Gathered samples and the fitted control values of trial segments [a, b] (global candidate indices) of
        ``track`` (batch indices): (idx, seg, starts, basis, P0, P1, P2, P3); basis: the four Bernstein columns
        (L, 1) at the samples, then what the end values contribute (L, C) (P0·b0 + P3·b3)."""
        sa, sb = self.cs[a], self.cs[b]
        lengths = sb - sa + 1
        starts = np.cumsum(lengths) - lengths
        seg = np.repeat(np.arange(len(a)), lengths)
        idx = np.arange(lengths.sum()) - np.repeat(starts - sa, lengths)
        ta, tb = self.T[a], self.T[b]
        span = tb - ta
        u = (self.S[idx] - ta[seg]) / span[seg]
        s = 1.0 - u
        us = 3.0 * u * s
        b0, b1, b2, b3 = s * s * s, us * s, us * u, u * u * u
        P0, P3 = self.Y[sa], self.Y[sb]
        third = (span / 3.0)[:, None]
        inside = (self.hold_count[b] - self.hold_count[a]) == (b - a)[:, None]  # (k, C) held all along
        end_zero = self.hold_after[b]  # a hold starts at b: flat end
        end_fixed = end_zero | (self.cyclic[track] & (b == self.last[track]))[:, None]
        end_slope = np.where(end_zero, 0.0, self.seam[track])
        P1 = P0 + start_slope * third
        P2 = P3 - end_slope * third
        b0, b1, b2, b3 = b0[:, None], b1[:, None], b2[:, None], b3[:, None]
        ends = P0[seg] * b0 + P3[seg] * b3
        r = self.Y[idx] - ends
        terms = np.concatenate((b1 * b1, b1 * b2, b2 * b2, b1 * r, b2 * r), axis=1)
        if weights is not None:
            terms *= weights[:, None]
        A = np.add.reduceat(terms, starts)
        A11, A12, A22 = A[:, 0:1], A[:, 1:2], A[:, 2:3]
        C = r.shape[1]
        g1, g2 = A[:, 3 : 3 + C], A[:, 3 + C :]
        free1 = start_free[:, None] & ~end_fixed
        det = A11 * A22 - A12 * A12
        both = np.where(det > 0.0, det, 1.0)
        P1 = np.where(free1, (A22 * g1 - A12 * g2) / both, P1)
        P2 = np.where(free1, (A11 * g2 - A12 * g1) / both,
                      np.where(end_fixed, P2, (g2 - A12 * P1) / A22))
        P1 = np.where(start_free[:, None] & end_fixed, (g1 - A12 * P2) / A11, P1)
        P1 = np.where(inside, P0, P1)
        P2 = np.where(inside, P0, P2)
        return idx, seg, starts, (b0, b1, b2, b3, ends), P0, P1, P2, P3

    def play(self, track, idx, seg, basis, P0, P1, P2, P3):
        """Channel values (L, C) the segments play at their samples (fixed channels play their target); P0 and P3
        are those ``basis`` was made with."""
        _b0, b1, b2, _b3, ends = basis
        values = ends + P1[seg] * b1 + P2[seg] * b2
        if self.any_fixed:
            values = np.where(self.fixed[track][seg], self.Y[idx], values)
        return values

    def within(self, track, idx, seg, starts, values, excess=None):
        """(k,) whether every sample of each segment is within the tolerances. ``excess``: a list that receives
        each sample's error relative to the tolerance (L,), about (angle / tolerance)² (or (distance / location
        tolerance)², whichever is larger): above 1 means outside."""
        q = _quaternions(values[:, : self.rc], self.mode)
        dot = np.einsum("ij,ij->i", q, self.Q[idx])
        norm = np.einsum("ij,ij->i", q, q)
        cos2 = self.cos2[track][seg]
        ok = dot * dot >= cos2 * norm
        if excess is not None:
            # 1 - cos²(θ/2) = sin²(θ/2), against its value at the tolerance
            relative = np.maximum(norm - dot * dot, 0.0) / np.maximum((1.0 - cos2) * norm, 1e-300)
        if values.shape[1] > self.rc:
            d = values[:, self.rc :] - self.Y[idx, self.rc :]
            d2 = np.einsum("ij,ij->i", d, d)
            ok &= d2 <= self.loc2[track][seg]
            if excess is not None:
                relative = np.maximum(relative, d2 / np.maximum(self.loc2[track][seg], 1e-300))
        if excess is not None:
            excess.append(relative)
        return np.logical_and.reduceat(ok, starts)


def _quaternions(values, mode):
    """Quaternions (not normalized for QUATERNION: the caller compares |<q, Q>|² with |q|²) of channel values."""
    if mode == "QUATERNION":
        return values
    if mode == "AXIS_ANGLE":
        return rotation_modes.axis_angle_to_quaternion(values)
    return rotation_modes.euler_to_quaternion(values, mode)


def simplify(problems, mode, rotation_channels, *, progress=None, minimax_passes=None):
    """The keys of every track in ``problems`` (all in rotation ``mode``, with the same channels): a list of
    Segments, one per problem. ``minimax_passes``: see MINIMAX_PASSES (its value by default)."""
    passes = MINIMAX_PASSES if minimax_passes is None else int(minimax_passes)
    if not problems:
        return []
    batch = _Batch(problems, mode, rotation_channels)
    B = len(problems)
    C = batch.Y.shape[1]
    a = batch.first.copy()
    limit = batch.next_forced[a]
    length = np.ones(B, dtype=np.int64)  # the last accepted segment's length (candidates): the first trial's
    b = np.minimum(a + length, limit)
    good = np.full(B, -1)  # the longest end that fitted so far (-1: none yet)
    bad = np.full(B, -1)  # the shortest end that did not (-1: none yet)
    good_p1 = np.zeros((B, C))
    good_p2 = np.zeros((B, C))
    start_free = ~batch.cyclic.copy()
    active = np.ones(B, dtype=bool)
    # accepted segments, in the order found: (track, end key, p1, p2, failed)
    found_track, found_end, found_p1, found_p2, found_failed = [], [], [], [], []
    while active.any():
        track = np.flatnonzero(active)
        ta, tb = a[track], b[track]
        idx, seg, starts, basis, P0, P1, P2, P3 = batch.controls(track, ta, tb, batch.seam[track], start_free[track])
        values = batch.play(track, idx, seg, basis, P0, P1, P2, P3)
        if not passes:
            ok = batch.within(track, idx, seg, starts, values)
        else:
            excess = []
            ok = batch.within(track, idx, seg, starts, values, excess=excess)
            if not ok.all():
                ok, P1, P2 = _minimax(batch, track, ta, tb, batch.seam[track], start_free[track], seg, ok, P1, P2,
                                      excess[0], passes)
        # the bracket [good, bad) of every trial's track, and the trial's result kept where it fitted
        good_t = np.where(ok, tb, good[track])
        bad_t = np.where(ok, bad[track], tb)
        good_p1[track[ok]], good_p2[track[ok]] = P1[ok], P2[ok]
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
            found_track.append(finished)
            found_end.append(ends)
            found_p1.append(p1)
            found_p2.append(p2)
            found_failed.append(single[done])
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
            progress(int(B - active.sum()), B)
    return _segments(batch, problems, found_track, found_end, found_p1, found_p2, found_failed)


def _segments(batch, problems, found_track, found_end, found_p1, found_p2, found_failed):
    """Segments per problem from the accepted segments (in the order found), with aligned handles where they
    keep the tolerance."""
    B = len(problems)
    C = batch.Y.shape[1]
    track = np.concatenate(found_track)
    order = np.argsort(track, kind="stable")  # per track, in the order found (along the track)
    track = track[order]
    ends = np.concatenate(found_end)[order]
    p1 = np.concatenate(found_p1)[order].reshape(-1, C)
    p2 = np.concatenate(found_p2)[order].reshape(-1, C)
    failed = np.concatenate(found_failed)[order]
    per_track = np.bincount(track, minlength=B)
    counts = per_track + 1
    segment_start = np.cumsum(per_track) - per_track
    keys = np.empty(counts.sum(), dtype=np.int64)
    key_start = np.cumsum(counts) - counts
    keys[key_start] = batch.first
    rank = np.arange(len(track)) - segment_start[track]
    keys[key_start[track] + rank + 1] = ends
    _align(batch, keys, counts, p1, p2)
    results = []
    for i in range(B):
        k0, k1 = key_start[i], key_start[i] + counts[i]
        s0, s1 = segment_start[i], segment_start[i] + per_track[i]
        results.append(Segments(keys[k0:k1] - batch.first[i], p1[s0:s1], p2[s0:s1],
                                [int(j) for j in np.flatnonzero(failed[s0:s1])]))
    return results


#: Reweighted refits of a trial segment that the least-squares fit does not keep within the tolerance (Lawson's
#: iteration towards the fit of the smallest largest error). 0, the default, keeps the plain least squares. On the
#: benchmark's 20 × 2000 capture at a 0.1° tolerance (docs/simplify.md, section 5), 3 passes take 31 % fewer keys
#: and 2.7 times the search's time; on its BVH clip 9 % fewer at 3.6 times.
MINIMAX_PASSES = 0


def _minimax(batch, track, ta, tb, slope, start_free, seg, ok, P1, P2, excess, passes):
    """Refit the trials that failed with weights that grow where the error is largest (Lawson's iteration: each
    sample's weight times its error relative to the segment's largest, plus a floor), up to ``passes`` times,
    keeping the first fit that plays within the tolerance (checked as any trial is). ``excess``: the samples'
    errors relative to the tolerance, squared (`_Batch.within`). Returns (ok, P1, P2) updated."""
    ok, P1, P2 = ok.copy(), P1.copy(), P2.copy()
    error = np.sqrt(excess)  # about angle / tolerance
    weights = np.ones(len(seg))
    todo = np.flatnonzero(~ok)
    for _ in range(passes):
        samples = np.flatnonzero(np.isin(seg, todo))
        e = error[samples]
        local = np.searchsorted(todo, seg[samples])  # the trial of each sample, among those left
        peak = np.zeros(len(todo))
        np.maximum.at(peak, local, e)
        w = weights[samples] * (e / np.maximum(peak[local], 1e-300) + 0.05)
        w /= np.maximum(np.bincount(local, w) / np.bincount(local), 1e-300)[local]
        weights[samples] = w
        t = track[todo]
        idx, sseg, sstarts, basis, Q0, Q1, Q2, Q3 = batch.controls(t, ta[todo], tb[todo], slope[todo],
                                                                   start_free[todo], weights=w)
        more = []
        fit = batch.within(t, idx, sseg, sstarts, batch.play(t, idx, sseg, basis, Q0, Q1, Q2, Q3), more)
        done = todo[fit]
        ok[done] = True
        P1[done], P2[done] = Q1[fit], Q2[fit]
        error[samples] = np.sqrt(more[0])
        todo = todo[~fit]
        if not len(todo):
            break
    return ok, P1, P2


def _align(batch, keys, counts, p1, p2, passes=1):
    """Make interior keys C¹ (one slope per channel for both handles) where both segments next to the key still
    play within the tolerance: the shared slope is the least-squares best one for the two segments together, the
    segments' far handles kept. Keys of even and odd rank are done in turn, so no segment has both ends changed at
    once. ``keys`` (K,), concatenated over tracks (``counts`` per track); p1, p2 (K - tracks, C), changed in
    place."""
    track_of_key = np.repeat(np.arange(len(counts)), counts)
    key_start = np.cumsum(counts) - counts
    rank = np.arange(len(keys)) - key_start[track_of_key]
    interior = (rank > 0) & (rank < counts[track_of_key] - 1)
    # segment s of track i joins keys k and k+1; the segment arriving at key k is k - i - 1, leaving it k - i
    for _ in range(passes):
        for parity in (0, 1):
            k = np.flatnonzero(interior & (rank % 2 == parity))
            if not len(k):
                continue
            track = track_of_key[k]
            left, right = k - track - 1, k - track
            _align_keys(batch, track, keys[k - 1], keys[k], keys[k + 1], p1, p2, left, right)


def _align_keys(batch, track, ka, kb, kc, p1, p2, left, right):
    """Try one shared slope at keys kb (global candidates) between segments [ka, kb] (index ``left``) and [kb, kc]
    (``right``)."""
    zero = np.zeros((len(track), batch.Y.shape[1]))
    free = np.ones(len(track), dtype=bool)
    # the two segments' samples and Bernstein bases (their control values are replaced below)
    idx_l, seg_l, starts_l, basis_l, P0_l, _a, _b, P3_l = batch.controls(track, ka, kb, zero, free)
    idx_r, seg_r, starts_r, basis_r, P0_r, _c, _d, P3_r = batch.controls(track, kb, kc, zero, free)
    third_l = ((batch.T[kb] - batch.T[ka]) / 3.0)[:, None]
    third_r = ((batch.T[kc] - batch.T[kb]) / 3.0)[:, None]
    # left: P2 = P3 - m·third_l; right: P1 = P0 + m·third_r. Residuals without the m terms:
    b0, b1, b2, b3, _ends = basis_l
    r_l = batch.Y[idx_l] - P0_l[seg_l] * b0 - p1[left][seg_l] * b1 - P3_l[seg_l] * (b2 + b3)
    c0, c1, c2, c3, _ends = basis_r
    r_r = batch.Y[idx_r] - P0_r[seg_r] * (c0 + c1) - p2[right][seg_r] * c2 - P3_r[seg_r] * c3
    num = (np.add.reduceat(-b2 * r_l, starts_l) * third_l + np.add.reduceat(c1 * r_r, starts_r) * third_r)
    den = (np.add.reduceat(b2 * b2, starts_l) * third_l ** 2 + np.add.reduceat(c1 * c1, starts_r) * third_r ** 2)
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
