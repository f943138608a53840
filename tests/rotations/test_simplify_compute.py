"""Simplify Rotations' numpy steps (no bpy): the F-curve evaluation, the target, holds and loops, the knot
placement and handles, measured on SO(3) with the keys stored in single precision as Blender stores them."""

import math
import subprocess
import sys

import numpy as np
import pytest

from blender_manifold_bezier.core import SO3, interpolate, quaternion
from blender_manifold_bezier.rotations import modes
from blender_manifold_bezier.rotations.simplify import bezier, compute, fitting, settings

pytestmark = pytest.mark.numpy_only

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


def test_the_numpy_steps_run_with_bpy_blocked():
    code = (
        "import sys; sys.modules['bpy'] = None; sys.modules['mathutils'] = None\n"
        "import numpy as np\n"
        "from blender_manifold_bezier.rotations.simplify import compute, fitting, bezier, settings, summary\n"
        "frames = np.arange(1.0, 41.0)\n"
        "cand, samples, ci = compute.check_times(frames)\n"
        "played = np.stack([np.sin(samples / 7.0), np.cos(samples / 5.0), 0.1 * samples / 40.0], 1)\n"
        "target, quats = compute.rotation_target('XYZ', frames, samples, played)\n"
        "p = compute.problem(samples, ci, target, quats, np.zeros(3, bool), rotation_channels=3, tolerance=1e-3)\n"
        "s = fitting.simplify([p], 'XYZ', 3)[0]\n"
        "r = compute.result(p, s, 'XYZ', 3, [('rotation_euler', i) for i in range(3)])\n"
        "assert r.max_error <= 1e-3 and len(r.key_frames) < 40, (r.max_error, len(r.key_frames))\n"
        "print('ok')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"


def test_settings_defaults_and_checks():
    s = settings.SimplifySettings()
    assert s.tolerance == pytest.approx(math.radians(0.1)) and s.target == "REPLACE"
    assert not s.include_location and s.location_tolerance == 0.001
    with pytest.raises(ValueError, match="tolerance"):
        settings.SimplifySettings(tolerance=-1.0).check()
    with pytest.raises(ValueError, match="target"):
        settings.SimplifySettings(target="ELSEWHERE").check()
    with pytest.raises(TypeError, match="the options are tolerance, include_location"):
        settings.settings_from(tolerence=0.1)


# --------------------------------------------------------------------------------------------------- bezier


def test_bezier_with_handles_at_thirds_is_a_cubic_in_time():
    co = np.array([[1.0, 0.0], [10.0, 1.0]])
    left = np.array([[-2.0, -0.3], [7.0, 1.2]])
    right = np.array([[4.0, 0.3], [13.0, 0.8]])
    keys = bezier.CurveKeys(co, left, right, [bezier.BEZIER] * 2)
    t = np.linspace(1.0, 10.0, 37)
    u = (t - 1.0) / 9.0
    assert np.allclose(bezier.evaluate(keys, t), bezier.cubic(0.0, 0.3, 1.2, 1.0, u), atol=1e-12)
    # outside: constant; on a key: its value
    assert bezier.evaluate(keys, np.array([0.0, 11.0, 10.0])).tolist() == [0.0, 1.0, 1.0]


def test_solve_time_with_float32_handles_far_from_frame_zero():
    """Keys near frame 2000 with handles at a third, stored in single precision: x(u) is a third off by about 1e-4
    of a one-frame segment, so the solve takes more than the one Newton step of exact thirds; it stops once every
    time is solved, and every solved u plays its time back."""
    f32 = bezier.as_float32
    x0 = np.arange(1990.0, 2000.0)
    x3 = x0 + 1.0
    x1, x2 = f32(x0 + 1.0 / 3.0), f32(x3 - 1.0 / 3.0)
    times = np.repeat(x0, 5) + np.tile(np.arange(5) / 5.0, len(x0))
    seg = np.repeat(np.arange(len(x0)), 5)
    u = bezier.solve_time(x0[seg], x1[seg], x2[seg], x3[seg], times)
    played = bezier.cubic(x0[seg], x1[seg], x2[seg], x3[seg], u)
    assert np.max(np.abs(played - times)) <= 1e-9


def test_bezier_handle_correction_and_other_interpolations():
    # A right handle reaching past the next key is scaled back along itself to the segment's length.
    v1, v2, v3, v4 = (np.array([p], dtype=float) for p in ([0.0, 0.0], [20.0, 4.0], [10.0, 1.0], [10.0, 1.0]))
    c2, c3 = bezier.correct_handles(v1, v2, v3, v4)
    assert np.allclose(c2, [[10.0, 2.0]]) and np.allclose(c3, v3)
    # x(u) is then monotone: the solved u plays back its time
    u = bezier.solve_time(v1[:, 0], c2[:, 0], c3[:, 0], v4[:, 0], np.array([2.5]))
    assert bezier.cubic(0.0, 10.0, 10.0, 10.0, u) == pytest.approx(2.5, abs=1e-9)
    keys = bezier.CurveKeys([[0, 0], [1, 2], [2, 3]], [[0, 0]] * 3, [[0, 0]] * 3,
                            [bezier.LINEAR, bezier.CONSTANT, bezier.LINEAR])
    assert bezier.evaluate(keys, np.array([0.5, 1.5])).tolist() == [1.0, 2.0]
    keys.interpolation[0] = 7  # an easing interpolation: left to fcurve.evaluate
    assert bezier.unsupported(keys, np.array([0.5, 1.0, 1.5])).tolist() == [True, False, False]


# --------------------------------------------------------------------------------------------------- helpers


def smooth_quaternions(frames, seed=0, jitter=0.0):
    rng = np.random.default_rng(seed)
    knots = np.linspace(frames[0], frames[-1], max(4, len(frames) // 30))
    poses = SO3().exp(np.array([1.0, 0, 0, 0]), rng.normal(scale=0.8, size=(len(knots), 3)))
    poses = modes.sign_continuous(poses)
    q = interpolate(SO3(), poses, knots)(frames)
    if jitter:
        q = SO3().exp(q, rng.normal(scale=jitter / math.sqrt(3.0), size=(len(frames), 3)))
    return q


def quaternion_problem(frames, q, tolerance=math.radians(0.1)):
    """The fitting problem of quaternion keys ``q`` at ``frames`` played linearly between them (as a BVH import)."""
    _cand, samples, ci = compute.check_times(frames)
    played = np.stack([np.interp(samples, frames, q[:, c]) for c in range(4)], axis=1)
    target, quats = compute.rotation_target("QUATERNION", frames, samples, played)
    return compute.problem(samples, ci, target, quats, np.zeros(4, bool), rotation_channels=4, tolerance=tolerance)


def simplify(mode, frames, values, tolerance, *, linear=True, cyclic=False, minimax_passes=None):
    """Keys at ``frames`` with channel ``values`` played with linear interpolation between them (as a BVH import
    is), simplified: (result, problem)."""
    _cand, samples, ci = compute.check_times(frames)
    played = np.stack([np.interp(samples, frames, values[:, c]) for c in range(values.shape[1])], axis=1)
    target, quats = compute.rotation_target(mode, frames, samples, played)
    prob = compute.problem(samples, ci, target, quats, np.zeros(values.shape[1], bool),
                           rotation_channels=values.shape[1], tolerance=tolerance, cyclic=cyclic)
    segments = fitting.simplify([prob], mode, values.shape[1], minimax_passes=minimax_passes)[0]
    names = [("rotation", i) for i in range(values.shape[1])]
    return compute.result(prob, segments, mode, values.shape[1], names), prob


# --------------------------------------------------------------------------------------------------- the method


@pytest.mark.parametrize("mode", modes.ROTATION_MODES)
def test_every_mode_within_the_tolerance_as_stored(mode):
    frames = np.arange(1.0, 301.0)
    q = smooth_quaternions(frames, seed=modes.ROTATION_MODES.index(mode), jitter=math.radians(0.01))
    values = modes.from_quaternions(q, mode)
    tolerance = math.radians(0.1)
    result, prob = simplify(mode, frames, values, tolerance)
    assert result.max_error <= tolerance
    assert result.rms_error < result.max_error
    assert len(result.key_frames) < len(frames) / 4
    # All channels share the key frames, and the measure is what the written keys play.
    for channel in result.channels:
        assert np.array_equal(channel.frames, result.key_frames)


def test_sign_flips_are_repaired_and_the_result_is_continuous():
    frames = np.arange(1.0, 201.0)
    q = smooth_quaternions(frames, seed=3)
    rng = np.random.default_rng(1)
    flipped = q * np.where(rng.random((len(q), 1)) < 0.3, -1.0, 1.0)
    result, prob = simplify("QUATERNION", frames, flipped, math.radians(0.1))
    assert result.max_error <= math.radians(0.1)
    values = np.stack([c.values for c in result.channels], axis=1)
    assert np.einsum("ij,ij->i", values[1:], values[:-1]).min() > 0.0
    # at the frames, the target is the keys' rotation
    at_frames = np.searchsorted(prob.samples, frames)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", prob.quats[at_frames], q)), 1.0)


@pytest.mark.parametrize("reach", [1, 3, 12])
def test_a_jump_makes_the_target_the_spline_within_its_reach_except_on_straight_segments(reach):
    """One sign flip between keys 20 and 21 of 40 linear keys, two segments curved (as bent handles would curve
    them). Across the flip, and on a curved segment within ``reach`` of it, the target is the rotation spline
    through the keys (the core's interpolate, an oracle independent of the target's code); everywhere else it is
    what was played, re-signed: a straight segment plays its two keys and nothing else, however near the flip."""
    frames = np.arange(1.0, 41.0)
    q = modes.sign_continuous(smooth_quaternions(frames, seed=14))
    stored = q * np.where(frames >= 21.0, -1.0, 1.0)[:, None]
    _cand, samples, _ci = compute.check_times(frames)
    segment = np.clip(np.searchsorted(frames, samples, side="right") - 1, 0, len(frames) - 2)
    u = samples - frames[segment]
    played = stored[segment] + (stored[segment + 1] - stored[segment]) * u[:, None]  # linear keys
    wobble = 1e-3 * np.sin(np.pi * u)[:, None] * np.array([0.0, 1.0, -1.0, 0.5])
    curved = np.isin(segment, [12, 26])  # 7 and 6 segments from the flip (segment 19): curved by its handles
    played = np.where(curved[:, None], played + wobble, played)
    target, quats = compute.rotation_target("QUATERNION", frames, samples, played, reach=reach)
    spline = modes.sign_continuous(interpolate(SO3(), q, frames)(samples))
    spline *= np.sign(np.einsum("ij,ij->i", spline, target))[:, None]
    distance = np.abs(segment - 19)
    as_spline = np.all(np.abs(target - spline) < 1e-12, axis=1)
    sign = np.where(frames[segment] >= 21.0, -1.0, 1.0)[:, None]
    as_played = np.all(np.abs(target - sign * played) < 1e-12, axis=1)
    on_key = np.isin(samples, frames)
    inside = ~on_key
    assert as_spline[inside & (distance == 0)].all()
    bent = inside & (distance > 0) & (distance <= reach) & curved
    assert bent.any() == (reach >= 7) and as_spline[bent].all()
    assert as_played[inside & (distance > 0) & ~bent].all()
    assert np.allclose(np.abs(np.einsum("ij,ij->i", quats[on_key], q)), 1.0)


def test_a_hold_is_two_keys_and_exactly_constant():
    frames = np.arange(1.0, 151.0)
    q = smooth_quaternions(frames, seed=4)
    q[50:90] = q[50]
    result, prob = simplify("QUATERNION", frames, q, math.radians(0.1))
    assert 51.0 in result.key_frames and 90.0 in result.key_frames
    assert not np.any((result.key_frames > 51.0) & (result.key_frames < 90.0))
    inside = (prob.samples >= 51.0) & (prob.samples <= 90.0)
    for channel in result.channels:
        held = compute.played(channel.frames, channel.values, channel.left, channel.right, prob.samples[inside])
        assert np.ptp(held) == 0.0
        k = np.searchsorted(channel.frames, 51.0)
        assert channel.left[k][1] == channel.values[k] == channel.right[k][1]  # flat handles: no overshoot


def test_a_loop_shares_its_seam_slope():
    frames = np.arange(1.0, 98.0)
    t = (frames - 1.0) / 96.0 * 2.0 * np.pi
    values = np.stack((0.6 * np.sin(t), 0.3 * np.sin(2 * t), 0.8 * np.cos(t)), axis=1)
    result, prob = simplify("XYZ", frames, values, math.radians(0.1), cyclic=True)
    assert result.max_error <= math.radians(0.1)
    for channel in result.channels:
        slope_first = (channel.right[0, 1] - channel.values[0]) / (channel.right[0, 0] - channel.frames[0])
        slope_last = (channel.values[-1] - channel.left[-1, 1]) / (channel.frames[-1] - channel.left[-1, 0])
        assert slope_first == pytest.approx(slope_last, abs=1e-12)


def test_more_tolerance_never_more_keys():
    frames = np.arange(1.0, 401.0)
    q = smooth_quaternions(frames, seed=5, jitter=math.radians(0.03))
    counts = [len(simplify("QUATERNION", frames, q, math.radians(d))[0].key_frames)
              for d in (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0)]
    assert counts == sorted(counts, reverse=True), counts


@pytest.mark.parametrize("mode", ["QUATERNION", "XYZ", "AXIS_ANGLE"])
def test_minimax_passes_take_fewer_keys_within_the_tolerance(mode):
    """Reweighted refits (fitting.MINIMAX_PASSES, one by default) keep the tolerance as stored and played, take
    fewer keys than the plain least-squares fit on a jittery capture, and still take fewer keys as the tolerance
    grows."""
    frames = np.arange(1.0, 401.0)
    q = smooth_quaternions(frames, seed=11, jitter=math.radians(0.05))
    values = modes.from_unit_quaternions(modes.sign_continuous(q), mode)
    tolerance = math.radians(0.1)
    plain, _prob = simplify(mode, frames, values, tolerance, minimax_passes=0)
    assert fitting.MINIMAX_PASSES == 1
    assert len(simplify(mode, frames, values, tolerance)[0].key_frames) == \
        len(simplify(mode, frames, values, tolerance, minimax_passes=1)[0].key_frames)
    minimax, _prob = simplify(mode, frames, values, tolerance, minimax_passes=3)
    assert minimax.max_error <= tolerance and minimax.failed_segments == 0
    assert len(minimax.key_frames) < len(plain.key_frames)
    counts = [len(simplify(mode, frames, values, math.radians(d), minimax_passes=3)[0].key_frames)
              for d in (0.1, 0.2, 0.5, 1.0)]
    assert counts == sorted(counts, reverse=True), counts


def test_minimax_passes_keep_holds_locations_and_locks():
    """With a location group (its own tolerance), a held stretch and a channel that is not written, the reweighted
    refits keep both tolerances, the hold exactly constant and the fixed channel unwritten."""
    frames = np.arange(1.0, 241.0)
    q = modes.sign_continuous(smooth_quaternions(frames, seed=12, jitter=math.radians(0.03)))
    q = np.concatenate((np.repeat(q[:1], 40, axis=0), q[:200]))  # held from frame 1 to 41
    location = np.stack([np.sin(frames / 13.0), np.cos(frames / 17.0), 0.01 * frames], axis=1)
    _cand, samples, ci = compute.check_times(frames)
    values = np.concatenate((q, location), axis=1)
    played = np.stack([np.interp(samples, frames, values[:, c]) for c in range(7)], axis=1)
    target, quats = compute.rotation_target("QUATERNION", frames, samples, played[:, :4])
    target = np.concatenate((target, played[:, 4:]), axis=1)
    fixed = np.zeros(7, dtype=bool)
    fixed[6] = True
    names = [("rotation_quaternion", i) for i in range(4)] + [("location", i) for i in range(3)]
    for passes in (0, 3):
        prob = compute.problem(samples, ci, target, quats, fixed, rotation_channels=4, tolerance=math.radians(0.1),
                               location_tolerance=1e-3)
        segments = fitting.simplify([prob], "QUATERNION", 4, minimax_passes=passes)[0]
        result = compute.result(prob, segments, "QUATERNION", 4, names)
        assert result.max_error <= math.radians(0.1) and result.max_location_error <= 1e-3
        assert result.failed_segments == 0 and {1.0, 41.0} <= set(result.key_frames)
        held = [bezier.evaluate(bezier.CurveKeys(np.stack((c.frames, c.values), axis=1), c.left,
                                                                 c.right, [2] * len(c.frames)),
                                        np.linspace(1.0, 41.0, 81)) for c in result.channels[:4]]
        assert np.ptp(held, axis=1).max() == 0.0
        assert [c.index for c in result.channels if c.data_path == "location"] == [0, 1]


def test_cost_grows_about_linearly_with_frames():
    """Doubling the frames about doubles the trial work (n log n at most): counted as trial samples."""
    work = []
    for n in (1000, 4000):
        frames = np.arange(1.0, n + 1.0)
        prob = quaternion_problem(frames, smooth_quaternions(frames, seed=6, jitter=math.radians(0.01)))
        counted = []
        original = fitting._Batch.within

        def counting(self, track, idx, seg, starts, values, *more, **options):
            counted.append(len(idx))
            return original(self, track, idx, seg, starts, values, *more, **options)

        fitting._Batch.within = counting
        try:
            fitting.simplify([prob], "QUATERNION", 4)
        finally:
            fitting._Batch.within = original
        work.append(sum(counted))
    assert work[1] / work[0] < 4 * 1.5


def test_the_user_guide_and_the_method_page_describe_simplify_rotations():
    """Each option has a row in the user guide's Simplify options (UI name, Python name, flag, default, choices);
    the command is named; docs/simplify.md exists and the benchmarks page has the benchmark's markers."""
    from blender_manifold_bezier import options

    guide = (ROOT / "docs" / "user-guide.md").read_text(encoding="utf-8")
    section = guide.split("### Simplify options", 1)[1].split("\n### ", 1)[0]
    for spec in options.specs(settings.SimplifySettings):
        rows = [line for line in section.splitlines()
                if line.startswith(f"| {spec.option.label} | `{spec.name}`, `{spec.flag}`")]
        assert rows, spec.name
        default = rows[0].split(" | ")[2]
        if spec.option.subtype == "ANGLE":
            assert default == f"{math.degrees(spec.default):g}°"
        elif spec.type is bool:
            assert default == ("on" if spec.default else "off")
        elif spec.option.choices:
            assert default == f"`{spec.default}`"
            assert all(f"`{identifier}`" in rows[0] for identifier in spec.option.identifiers)
        else:
            assert float(default) == pytest.approx(spec.default)
    assert "`simplify-rotations`" in guide
    assert (ROOT / "docs" / "simplify.md").is_file()
    page = (ROOT / "docs" / "benchmarks.md").read_text(encoding="utf-8")
    assert "<!-- begin bench_simplify -->" in page and "<!-- end bench_simplify -->" in page


def test_sparse_result_keeps_forced_keys():
    """The entry point for Fit Rotations' Sparse key style: a spline's samples in, keys out, forced keys kept."""
    frames = np.arange(1.0, 121.0)
    keyed = np.array([1.0, 17.0, 40.0, 77.0, 120.0])
    poses = smooth_quaternions(keyed, seed=8)
    spline = interpolate(SO3(), poses, keyed)
    candidates, samples, ci = compute.check_times(frames)
    target = modes.from_unit_quaternions(modes.sign_continuous(spline(samples)), "YXZ")
    forced = np.isin(candidates, keyed)
    result = compute.sparse_result(samples, ci, target, "YXZ", math.radians(0.05), forced=forced,
                                   names=[("rotation_euler", i) for i in range(3)])
    assert set(keyed) <= set(result.key_frames)
    assert result.max_error <= math.radians(0.05)
    assert len(result.key_frames) < 40
    # the forced keys keep the target's values exactly (the others' values are fitted)
    for channel, keys in enumerate(result.channels):
        at = np.isin(keys.frames, keyed)
        assert np.array_equal(keys.values[at], target[np.isin(samples, keyed), channel])


@pytest.mark.parametrize("mode", ["QUATERNION", "XYZ", "AXIS_ANGLE"])
def test_fitted_key_values_take_fewer_keys_within_the_tolerance(mode, monkeypatch):
    """Fitting the values of the keys that are not forced (fitting.FIT_END_VALUES) takes fewer keys than keeping
    the target's values on jittery captures (three clips together: on one the counts may tie), keeps the tolerance
    as stored and played (measured from the written keys and handles), keeps the first and last keys' values, and
    the key values it chose are within the tolerance of the target at their frames."""
    frames = np.arange(1.0, 601.0)
    tolerance = math.radians(0.1)
    counts = {False: 0, True: 0}
    for seed in (21, 22, 23):
        q = smooth_quaternions(frames, seed=seed, jitter=math.radians(0.05))
        values = modes.from_unit_quaternions(modes.sign_continuous(q), mode)
        for fitted in (False, True):
            monkeypatch.setattr(fitting, "FIT_END_VALUES", fitted)
            result, prob = simplify(mode, frames, values, tolerance, minimax_passes=0)
            assert result.max_error <= tolerance and result.failed_segments == 0
            counts[fitted] += len(result.key_frames)
            key_values = np.stack([c.values for c in result.channels], axis=1)
            rows = np.searchsorted(prob.samples, result.key_frames)
            at_target = np.all(key_values == prob.target[rows], axis=1)
            assert at_target[0] and at_target[-1]
            assert at_target.all() != fitted  # fitted: some keys moved off the target's values
            angle = compute.angles(modes.to_quaternions(key_values, mode), prob.quats[rows])
            assert angle.max() <= tolerance
    assert counts[True] < counts[False], counts


def test_rotation_targets_share_one_spline_and_name_a_bad_rotation():
    """Rotations keyed on the same frames get the same targets together (one spline of many tracks) as alone; a
    rotation whose keys cannot be joined (two keys a half-turn apart, with a sign flip between them) raises a
    TargetError with its own number, whatever its neighbours."""
    frames = np.arange(1.0, 61.0)
    _cand, samples, _ci = compute.check_times(frames)

    def request(q):
        played = np.stack([np.interp(samples, frames, q[:, c]) for c in range(4)], axis=1)
        return dict(mode="QUATERNION", key_frames=frames, samples=samples, played=played)

    good = []
    for seed in range(3):
        q = modes.sign_continuous(smooth_quaternions(frames, seed=30 + seed))
        q[::7] *= -1.0  # sign flips: between these keys the target is the spline through the keys
        good.append(request(q))
    together = compute.rotation_targets(good)
    for one, (target, quats) in zip(good, together):
        alone_target, alone_quats = compute.rotation_target(**one)
        assert np.array_equal(target, alone_target) and np.array_equal(quats, alone_quats)
        assert not np.array_equal(target, one["played"])  # the spline took over somewhere

    q = modes.sign_continuous(smooth_quaternions(frames, seed=40))
    q[::7] *= -1.0
    q[30] = quaternion.multiply(q[29], np.array([0.0, 1.0, 0.0, 0.0]))  # a half-turn from its neighbour
    with pytest.raises(compute.TargetError, match="cannot be joined by a rotation spline") as error:
        compute.rotation_targets([good[0], request(q), good[1]])
    assert error.value.number == 1


def test_minimax_refits_only_the_trials_near_the_tolerance(monkeypatch):
    """Refitting only the failed trials within MINIMAX_REACH of the tolerance takes the same keys here as refitting
    every failed trial, with fewer refits."""
    frames = np.arange(1.0, 601.0)
    q = smooth_quaternions(frames, seed=11, jitter=math.radians(0.05))
    values = modes.sign_continuous(q)
    tolerance = math.radians(0.1)
    refits = []
    original = fitting._Batch.solve

    def counting(trials, weights=None):
        if weights is not None:
            refits.append(len(trials.starts))
        return original(trials, weights)

    monkeypatch.setattr(fitting._Batch, "solve", staticmethod(counting))
    keys = {}
    for reach in (float("inf"), fitting.MINIMAX_REACH):
        monkeypatch.setattr(fitting, "MINIMAX_REACH", reach)
        refits.clear()
        result, _prob = simplify("QUATERNION", frames, values, tolerance, minimax_passes=1)
        assert result.max_error <= tolerance
        keys[reach] = (list(result.key_frames), sum(refits))
    (all_keys, all_refits), (near_keys, near_refits) = keys.values()
    assert near_keys == all_keys
    assert 0 < near_refits < all_refits


def test_aligning_in_pieces_changes_nothing(monkeypatch):
    """The aligned handles are found in pieces of about ALIGN_SAMPLES samples (bounded memory on long captures):
    pieces of a few keys give the same keys, values and handles, bit for bit, as one piece."""
    frames = np.arange(1.0, 401.0)
    problems = []
    for seed in (50, 51):
        q = modes.sign_continuous(smooth_quaternions(frames, seed=seed, jitter=math.radians(0.05)))
        problems.append(quaternion_problem(frames, q))
    found = {}
    for size in (10**9, 60):
        monkeypatch.setattr(fitting, "ALIGN_SAMPLES", size)
        found[size] = fitting.simplify(problems, "QUATERNION", 4)
    for whole, pieces in zip(found[10**9], found[60]):
        for name in ("keys", "values", "p1", "p2"):
            assert np.array_equal(getattr(whole, name), getattr(pieces, name))
    assert any(len(s.keys) > 10 for s in found[60])


def test_progress_follows_the_search_along_the_frames():
    """progress(done, total) moves forward as the keys advance along the tracks (candidates passed), many times on
    a long track, and ends at (total, total)."""
    frames = np.arange(1.0, 1201.0)
    prob = quaternion_problem(frames, modes.sign_continuous(smooth_quaternions(frames, seed=60,
                                                                              jitter=math.radians(0.05))))
    calls = []
    fitting.simplify([prob, prob], "QUATERNION", 4, progress=lambda done, total: calls.append((done, total)))
    total = 2 * (len(prob.candidates) - 1)
    assert calls[-1] == (total, total)
    assert all(t == total for _d, t in calls) and [d for d, _t in calls] == sorted(d for d, _t in calls)
    assert len(calls) > 20 and len(calls) <= 101
