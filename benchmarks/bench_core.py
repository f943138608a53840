"""Benchmark of the SO(3) curve core against baselines measured in the same process.

    .venv/bpy-5.0/bin/python benchmarks/bench_core.py [--quick] [--write-docs]

Keys at non-uniform times, n = 10 … 100 000. Prints fit time, evaluation time for 10⁵ and 10⁶ samples, and ratios
against (a) a bare vectorized slerp of the same number of pairs, times 6 (the cost floor of one cubic De Casteljau
sample), and (b) scipy.spatial.transform.RotationSpline on the same keys and samples; and both splines' mean square
angular acceleration (central differences on SO(3)). Then smoothing (`fit`) of many tracks sharing their times: one
call per track against one call for all of them (tracks (m, n, 4)), serial and on worker threads. Last, the time
per million rotations of `fit` and `interpolate` on motion-capture-like keys, 1 M keys in one track and 100 tracks
× 10 000 keys, against baselines measured alongside: the same smoothing of the keys' rotation vectors on R³ (the
shared Euclidean problem, no manifold work) and scipy's RotationSpline. Timings are the best of several repeats.
With --write-docs the tables also go to docs/benchmarks/bench_core.md.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, RotationSpline

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))  # report.py

from blender_manifold_bezier.core import SO3, Euclidean, fit, interpolate  # noqa: E402
from blender_manifold_bezier.core import quaternion as quat  # noqa: E402
from blender_manifold_bezier.core import optimal, threads  # noqa: E402
from blender_manifold_bezier.core.energy import acceleration_energy  # noqa: E402
from blender_manifold_bezier.core.spline import from_velocities  # noqa: E402
from report import Report, fmt, num  # noqa: E402


def best_time(fn, repeats):
    return best_times([fn], repeats)[0]


def best_times(fns, repeats):
    """Best wall time of each function, the functions run interleaved so that machine noise hits all alike."""
    best = [np.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            start = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - start)
    return best


def bare_slerp(a, b, t):
    """The textbook vectorized slerp: the baseline floor (sign alignment included, as any SO(3) slerp needs)."""
    c = np.einsum("ij,ij->i", a, b)
    b = np.where(c[:, None] < 0.0, -b, b)
    c = np.abs(c)
    theta = np.arccos(np.clip(c, -1.0, 1.0))
    s = np.sin(theta)
    s = np.where(s < 1e-12, 1.0, s)
    wa = np.sin((1.0 - t) * theta) / s
    wb = np.sin(t * theta) / s
    return wa[:, None] * a + wb[:, None] * b


def random_keys(n, rng):
    times = np.cumsum(rng.uniform(0.5, 1.5, n))
    steps = rng.normal(scale=0.25, size=(n, 3))
    return times, quat.from_rotvec(np.cumsum(steps, axis=0))


def mocap_keys(tracks, n, rng):
    """Motion-capture-like rotations (tracks, n, 4) at one key a frame and their rotation vectors (tracks, n, 3): a
    few slow sinusoids per rotation-vector component (periods of 40 to 400 frames) plus 1° of jitter."""
    t = np.arange(n, dtype=float)
    rotvecs = np.zeros((tracks, n, 3))
    for _ in range(4):
        period = rng.uniform(40.0, 400.0, size=(tracks, 1, 3))
        phase = rng.uniform(0.0, 2 * np.pi, size=(tracks, 1, 3))
        rotvecs += rng.uniform(0.05, 0.35, size=(tracks, 1, 3)) * np.sin(2 * np.pi * t[None, :, None] / period + phase)
    rotvecs += rng.normal(size=rotvecs.shape) * (np.radians(1.0) / np.sqrt(3.0))
    return quat.sign_continuous(quat.from_rotvec(rotvecs)), rotvecs


def mean_square_angular_acceleration(q, h):
    M = SO3()
    acc = (M.log(q[1:-1], q[2:]) + M.log(q[1:-1], q[:-2])) / (h * h)
    return float(np.mean(np.sum(acc * acc, axis=-1)))


def scipy_quat(q):
    return Rotation.from_quat(q[:, [1, 2, 3, 0]])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes and fewer repeats (smoke run)")
    parser.add_argument("--write-docs", action="store_true",
                        help="also write the measured tables to docs/benchmarks/bench_core.md")
    args = parser.parse_args()
    repeats = 2 if args.quick else 5
    rng = np.random.default_rng(0)
    sizes = [10, 100, 1000, 10_000] + ([] if args.quick else [100_000])
    sample_counts = [10**5] + ([] if args.quick else [10**6])
    tracks, track_keys = (20, 2000) if args.quick else (100, 10_000)
    size = (f"{'--quick' if args.quick else 'default sizes'}: keys up to {num(sizes[-1])}, up to "
            f"{num(sample_counts[-1])} samples, {tracks} tracks × {num(track_keys)} keys; best of {repeats} runs")
    report = Report("bench_core", "Benchmark: the SO(3) curve core", argv=sys.argv, size=size)

    print("SO(3) Bézier core benchmark (best of %d)" % repeats)
    print(f"{'keys':>8} {'fit s':>10} {'RotSpline fit s':>16}")
    fit_times = {}
    fit_rows = []
    for n in sizes:
        times, q = random_keys(n, rng)
        fit_times[n], scipy_fit = best_times([lambda: interpolate(SO3(), q, times),
                                              lambda: RotationSpline(times, scipy_quat(q))], repeats)
        print(f"{n:>8} {fit_times[n]:>10.4f} {scipy_fit:>16.4f}")
        fit_rows.append([n, fit_times[n], scipy_fit, fit_times[n] / scipy_fit])
    growth = None
    if 100_000 in fit_times:
        growth = fit_times[100_000] / fit_times[10_000]
        print(f"fit time ratio 100000 / 10000 keys: {growth:.2f} (target <= 12)")
    report.paragraph(
        "**Building the interpolant** (`interpolate(SO3(), keys, times)`, keys at non-uniform times) against "
        "`scipy.spatial.transform.RotationSpline` on the same keys (seconds, best of the repeats)."
    )
    report.table(["keys", "interpolate s", "RotationSpline s", "ratio ours / RotationSpline"], fit_rows)
    report.headline(f"Building the interpolant of {num(sizes[-1])} keys takes **{fit_rows[-1][3]:.2f} ×** the time of "
                    "scipy's `RotationSpline`" + (f"; ten times the keys take {growth:.3g} × the time (linear)."
                                                  if growth is not None else "."))
    if growth is not None:
        report.paragraph(f"Ten times the keys (100 000 against 10 000) take {growth:.3g} × the time: the fit is "
                         "linear in the number of keys.")

    n = 10_000
    times, q = random_keys(n, rng)
    spline = interpolate(SO3(), q, times)
    reference = RotationSpline(times, scipy_quat(q))
    print(f"\nevaluation, {n} keys")
    print(f"{'samples':>8} {'casteljau s':>12} {'6 slerps s':>11} {'ratio':>6} {'RotSpline s':>12} "
          f"{'ours fit+eval / RotSpline fit+eval':>36}")
    eval_rows = []
    for m in sample_counts:
        t = np.sort(rng.uniform(times[0], times[-1], m))
        a, b = quat.from_rotvec(rng.normal(size=(m, 3))), quat.from_rotvec(rng.normal(size=(m, 3)))
        s = rng.uniform(size=m)
        slerp_time, ours, theirs = best_times([lambda: bare_slerp(a, b, s), lambda: spline(t), lambda: reference(t)],
                                              repeats)
        floor = 6.0 * slerp_time
        ours_total = fit_times[n] + ours
        theirs_total = best_time(lambda: RotationSpline(times, scipy_quat(q))(t), max(1, repeats // 2))
        print(f"{m:>8} {ours:>12.4f} {floor:>11.4f} {ours / floor:>6.2f} {theirs:>12.4f} "
              f"{ours_total / theirs_total:>36.2f}")
        eval_rows.append([m, ours, floor, ours / floor, theirs, ours_total / theirs_total])
    print("targets: casteljau / 6 slerps <= 1.0; ours fit+eval / RotationSpline fit+eval < 1")
    report.paragraph(
        f"**Evaluating** the interpolant of {num(n)} keys by geodesic De Casteljau at sorted random times, against "
        "two baselines: six bare vectorized slerps of as many random pairs (the cost floor of one cubic De Casteljau "
        "sample: 3 + 2 + 1 geodesics) and `RotationSpline`. The last column compares fit plus evaluation of both "
        "splines. Targets: at most 1 in both ratio columns."
    )
    last = eval_rows[-1]
    report.headline(f"Evaluating {num(last[0])} samples by De Casteljau takes **{last[3]:.2f} ×** the time of six bare "
                    f"slerps per sample; fit plus evaluation takes **{last[5]:.2f} ×** RotationSpline's.")
    report.table(["samples", "De Casteljau s", "6 slerps s", "ratio to 6 slerps", "RotationSpline s",
                  "fit + evaluation, ours / RotationSpline"], eval_rows)

    # Mean square angular acceleration of the two interpolants of the same keys, on a fine uniform grid.
    h = 0.01
    t = np.arange(times[0], times[-1], h)
    ours = mean_square_angular_acceleration(spline(t), h)
    theirs = mean_square_angular_acceleration(reference(t).as_quat()[:, [3, 0, 1, 2]], h)
    print(f"\nmean square angular acceleration (rad²/s⁴), {n} keys, h = {h}: ours {ours:.6g}, "
          f"RotationSpline {theirs:.6g}, ratio {ours / theirs:.4f} (target <= 1)")
    report.paragraph(
        f"**Smoothness** of the two interpolants of the same {num(n)} keys: mean square angular acceleration by central "
        f"differences on SO(3) every {h} time units. Ours: {fmt(ours, 6)}; RotationSpline: {fmt(theirs, 6)}; "
        f"ratio **{ours / theirs:.4f}** (target at most 1)."
    )

    report.headline(f"The interpolant's mean square angular acceleration is **{ours / theirs:.4f} ×** "
                    "RotationSpline's on the same keys.")

    # Many tracks sharing their times (an armature's worth of motion capture): one vectorized call.
    n = track_keys
    times = np.arange(float(n))
    q = np.stack([random_keys(n, rng)[1] for _ in range(tracks)])
    lam = (9.0 / (2 * np.pi)) ** 4  # a 9-frame cutoff period at one key a frame
    one_by_one, together = best_times([lambda: [fit(SO3(), track, times, lam=lam) for track in q],
                                       lambda: fit(SO3(), q, times, lam=lam)], max(1, repeats // 2))
    default_threads, threads.THREADS = threads.THREADS, 1
    serial = best_time(lambda: fit(SO3(), q, times, lam=lam), max(1, repeats // 2))
    threads.THREADS = default_threads
    workers = threads.workers(tracks)
    print(f"\nsmoothing {tracks} tracks x {n} keys: one call per track {one_by_one:.3f} s, one call for all "
          f"{together:.3f} s on {workers} threads ({one_by_one / together:.2f}x faster), "
          f"{serial:.3f} s on one thread ({one_by_one / serial:.2f}x)")
    report.paragraph(
        f"**Many tracks** sharing their times (an armature's worth of motion capture): smoothing (`fit`, a 9-frame "
        f"cutoff period at one key a frame) of {tracks} tracks × {num(n)} keys, one call per track against one call "
        "for all tracks (array (tracks, keys, 4)), with the default worker threads and on one thread. The baseline "
        "is one call per track."
    )
    report.headline(f"Smoothing {tracks} tracks × {num(n)} keys in one call is **{one_by_one / together:.2f} ×** faster "
                    f"than one call per track ({workers} threads).")
    report.table(["how", "threads", "seconds", "speed-up over one call per track"], [
        ["one call per track", threads.workers(1), one_by_one, 1.0],
        ["one call for all tracks", workers, together, one_by_one / together],
        ["one call for all tracks", 1, serial, one_by_one / serial],
    ])

    # Time per million rotations, fit and interpolate, against baselines of the same sizes.
    lam = (8.0 / (2 * np.pi)) ** 4  # an 8-frame cutoff period at one key a frame
    shapes = [(1, 100_000), (tracks, track_keys)] if args.quick else [(1, 1_000_000), (tracks, track_keys)]
    print(f"\nper million rotations (s), 8-frame cutoff, {threads.workers(tracks)} threads for the tracks")
    print(f"{'keys':>22} {'fit':>7} {'fit on R^3':>11} {'ratio':>6} {'interpolate':>12} {'RotSpline':>10} {'ratio':>6}")
    million_rows = []
    for m, n in shapes:
        q, rotvecs = mocap_keys(m, n, rng)
        q, rotvecs = (q[0], rotvecs[0]) if m == 1 else (q, rotvecs)
        times = np.arange(float(n))
        # RotationSpline fits one track a call; on many tracks it is timed on a tenth of them, scaled.
        sample = q if m == 1 else q[: max(1, m // 10)]
        scipy_scale = 1.0 if m == 1 else m / len(sample)
        per_track = [sample] if m == 1 else list(sample)
        ours_fit, euclidean_fit, ours_interpolate, scipy_interpolate = best_times([
            lambda: fit(SO3(), q, times, lam=lam),
            lambda: fit(Euclidean(3), rotvecs, times, lam=lam),
            lambda: interpolate(SO3(), q, times),
            lambda: [RotationSpline(times, scipy_quat(track)) for track in per_track],
        ], max(1, repeats // 2))
        scipy_interpolate *= scipy_scale
        per = 1e6 / (m * n)
        label = f"{m} track{'s' if m > 1 else ''} × {num(n)} keys"
        row = [label, ours_fit * per, euclidean_fit * per, ours_fit / euclidean_fit, ours_interpolate * per,
               scipy_interpolate * per, ours_interpolate / scipy_interpolate]
        million_rows.append(row)
        print(f"{label:>22} {row[1]:>7.3f} {row[2]:>11.3f} {row[3]:>6.2f} {row[4]:>12.3f} {row[5]:>10.3f} "
              f"{row[6]:>6.2f}")
    print("target: fit of the tracks <= 0.5 s per million rotations")
    report.paragraph(
        "**Per million rotations**: seconds of `fit(SO3(), keys, times, lam)` (an 8-frame cutoff period at one key a "
        "frame) and of `interpolate(SO3(), keys, times)` per million keys, on motion-capture-like keys (slow "
        "sinusoids plus 1° of jitter), in one long track and in many tracks sharing their times (default worker "
        "threads). Baselines in the same run: the same smoothing of the keys' rotation vectors on R³ "
        "(`fit(Euclidean(3), ...)`: the Euclidean problem alone), and scipy's `RotationSpline` (one call per "
        "track; on many tracks timed on a tenth of them and scaled). Target: the fit of the tracks at most 0.5 s "
        "per million rotations."
    )
    report.table(["keys", "fit s / M", "fit on R³ s / M", "ratio to R³", "interpolate s / M",
                  "RotationSpline s / M", "ratio to RotationSpline"], million_rows)
    report.headline(f"Smoothing {million_rows[-1][0]} takes **{million_rows[-1][1]:.3f} s per million rotations** "
                    f"({million_rows[-1][3]:.2f} × the same smoothing on R³); one track of {num(shapes[0][1])} keys "
                    f"takes {million_rows[0][1]:.3f} s per million.")
    optimal_against_natural(report, repeats)
    if args.write_docs:
        report.write()


def optimal_against_natural(report, repeats, n=10_000):
    """method="optimal" against "natural" on n SO(3) keys: motion-capture-like keys (smooth, with 1° of jitter) and a
    curved random walk (steps of 0.25 rad per component at uneven times)."""
    rng = np.random.default_rng(7)
    mocap, _ = mocap_keys(1, n, rng)
    cases = [("motion capture", np.arange(n, dtype=float), mocap[0], (8.0 / (2 * np.pi)) ** 4),
             ("curved walk", *random_keys(n, rng), 1.0)]
    print(f"\nmethod='optimal' against 'natural', {num(n)} SO(3) keys")
    print(f"{'keys':>16} {'call':>12} {'natural s':>10} {'optimal s':>10} {'ratio':>6} {'iterations':>10} "
          f"{'objective / nat.':>16}")
    rows = []
    for label, times, keys, lam in cases:
        data = quat.sign_continuous(keys)
        for call, build in (("interpolate", lambda m: interpolate(SO3(), keys, times, method=m)),
                            (f"fit lam={lam:.3g}", lambda m: fit(SO3(), keys, times, lam=lam, method=m))):
            natural_s = best_time(lambda: build("natural"), repeats)
            smoothing = () if call == "interpolate" else (data, lam)
            # What build("optimal") does, timed once (it is slow), keeping the iteration count.
            start_clock = time.perf_counter()
            natural = build("natural")
            nodes, velocities, info = optimal.optimize(SO3(), natural.times, *optimal.start_of(natural), *smoothing)
            best = from_velocities(SO3(), natural.times, nodes, velocities)
            optimal_s = time.perf_counter() - start_clock
            ratio = objective(best, *smoothing) / objective(natural, *smoothing)
            rows.append([label, call, natural_s, optimal_s, optimal_s / natural_s, info["iterations"], ratio])
            print(f"{label:>16} {call:>12} {natural_s:>10.4f} {optimal_s:>10.3f} {optimal_s / natural_s:>6.0f} "
                  f"{info['iterations']:>10} {ratio:>16.10f}")
    print("target: optimal <= 5 x natural")
    report.paragraph(
        f"**method='optimal'** (the exact minimizer of the mean square acceleration, or of the smoothing objective) "
        f"against the default 'natural' on {num(n)} SO(3) keys: motion-capture-like keys at one key a frame (an "
        "8-frame cutoff for the fit) and a curved random walk at uneven times. Iterations: L-BFGS steps from the "
        "natural spline. Last column: the objective (energy, or data + lam × energy) of 'optimal' over that of "
        "'natural'. Target: at most 5 × the time of 'natural'."
    )
    report.table(["keys", "call", "natural s", "optimal s", "ratio", "iterations", "objective / natural"], rows)
    return rows


def objective(spline, data=None, lam=1.0):
    """The objective that method="optimal" minimizes: ∫‖D²γ/dt²‖² dt, or Σ d²(p_i, d_i) + lam ∫‖D²γ/dt²‖² dt."""
    value = acceleration_energy(spline)
    if data is None:
        return value
    return lam * value + np.sum(SO3().dist(spline(spline.times), data) ** 2)


if __name__ == "__main__":
    main()
