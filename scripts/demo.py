#!/usr/bin/env python3
"""Headless demo of Manifold Bézier, run through the *installed* extension (scripts/demo.sh runs it in the 5.0 venv).

1. Builds and validates the extension zip with Blender's own CLI (scripts/build_extension.py).
2. Installs and enables it with the bpy module, in an isolated Blender user directory (a temporary
   BLENDER_USER_RESOURCES, so your own Blender configuration is never touched).
3. Imports the core from the installed module ``bl_ext.user_default.manifold_bezier.core`` and measures:
   - S²: a spline through 8 points on the unit sphere at non-uniform times;
   - SO(3): a spline through 8 keyed rotations at non-uniform frames that spin 1.5 turns in total, with the sign of
     some quaternion keys flipped (q and -q are the same rotation);
   - smoothing (fit) of noisy samples on S² and SO(3) for a few values of lam.
   For each interpolating spline: the max error at the knots, the max |‖q‖ − 1| over dense samples, the C¹ jump at
   interior knots from one-sided finite differences (next to the same measure for the piecewise-geodesic polyline
   through the same data, which is only C⁰), and timings.
The numbers are also written to out/demo/demo.json.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EXTENSION_MODULE = "bl_ext.user_default.manifold_bezier"
sys.path.insert(0, str(ROOT / "scripts"))

from build_extension import BuildError, build_extension  # noqa: E402


class Timer:
    def __init__(self):
        self.times = {}

    def __call__(self, name):
        timer = self

        class _Block:
            def __enter__(self):
                self.start = time.perf_counter()

            def __exit__(self, *exc):
                timer.times[name] = time.perf_counter() - self.start

        return _Block()


def install_extension(zip_path):
    """Install and enable the zip in the isolated user directory; return the installed module."""
    import addon_utils
    import bpy

    # The operator returns {'FINISHED'} even when the install fails, so check the module itself.
    bpy.ops.extensions.package_install_files(filepath=str(zip_path), repo="user_default", enable_on_install=True)
    _default, enabled = addon_utils.check(EXTENSION_MODULE)
    if not enabled or EXTENSION_MODULE not in sys.modules:
        raise SystemExit(f"demo: installing {zip_path} did not enable {EXTENSION_MODULE}")
    return sys.modules[EXTENSION_MODULE]


# --- data ----------------------------------------------------------------------------------------------------------
def sphere_points():
    times = np.array([0.0, 0.4, 1.0, 1.3, 2.2, 2.5, 3.6, 4.0])
    lon = np.radians([0.0, 35.0, 80.0, 110.0, 170.0, 200.0, 260.0, 300.0])
    lat = np.radians([10.0, 40.0, 25.0, -20.0, -35.0, 5.0, 50.0, 15.0])
    points = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1)
    return points, times


def quaternion(axis, angle):
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def quat_multiply(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def rotation_keys():
    """8 keys at non-uniform frames (24 fps): 1.5 turns about a tilted axis, with a wobble, some signs flipped."""
    frames = np.array([1.0, 9.0, 14.0, 26.0, 31.0, 44.0, 52.0, 65.0])
    times = (frames - 1.0) / 24.0
    spin = np.radians([0.0, 70.0, 130.0, 230.0, 290.0, 390.0, 450.0, 540.0])  # steps of 60-100 degrees
    wobble = np.radians([0.0, 20.0, -15.0, 30.0, -10.0, 25.0, -20.0, 5.0])
    q = quat_multiply(quaternion([0.2, 0.1, 1.0], spin), quaternion([1.0, 0.0, 0.0], wobble))
    q[[2, 5]] *= -1.0  # the same rotations, as Blender may store them
    return q, times


def noisy_samples(M, clean, rng, sigma, tangent_dim):
    noise = rng.normal(scale=sigma, size=clean.shape[:-1] + (tangent_dim,))
    if tangent_dim == clean.shape[-1]:  # S²: ambient tangent vectors, project onto the tangent plane
        noise -= np.sum(noise * clean, axis=-1, keepdims=True) * clean
    return M.exp(clean, noise)


# --- measurements --------------------------------------------------------------------------------------------------
def align(reference, q, quaternions):
    """For SO(3), pick the sign of q nearest the reference (q and -q are the same rotation)."""
    if not quaternions:
        return q
    return np.where(np.sum(reference * q, axis=-1, keepdims=True) < 0.0, -q, q)


def c1_jump(curve, knots, span, quaternions, relative_step):
    """Max over interior knots of ‖forward difference − backward difference‖ / ‖velocity‖ (one-sided, step h).

    For a C¹ curve it shrinks in proportion to h; at a corner (C⁰ only) it stays put."""
    h = relative_step * span
    worst = 0.0
    for t in knots:
        centre = curve(np.array([t]))[0]
        before = align(centre, curve(np.array([t - h]))[0], quaternions)
        after = align(centre, curve(np.array([t + h]))[0], quaternions)
        left, right = (centre - before) / h, (after - centre) / h
        speed = max(np.linalg.norm(left), np.linalg.norm(right), 1e-300)
        worst = max(worst, np.linalg.norm(right - left) / speed)
    return worst


def polyline(M, points, times):
    """The piecewise-geodesic (slerp) interpolant through the same data: the C⁰ reference."""

    def curve(t):
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        s = (t - times[i]) / (times[i + 1] - times[i])
        return M.geodesic(points[i], points[i + 1], s)

    return curve


def measure_interpolation(core, M, points, times, timer, label, quaternions):
    with timer(f"{label}: interpolate"):
        spline = core.interpolate(M, points, times)
    dense = np.linspace(times[0], times[-1], 20_001)
    with timer(f"{label}: evaluate 20001 samples"):
        samples = spline(dense)
    with timer(f"{label}: derivative at 20001 samples"):
        spline.derivative(dense)
    interior = times[1:-1]
    span = times[-1] - times[0]
    at_knots = spline(times)
    # derivative() vs a central difference at the knots (checks the velocity the spline reports)
    h = 1e-6 * span
    inner = np.clip(times, times[0] + h, times[-1] - h)
    centre = spline(inner)
    fd = (align(centre, spline(inner + h), quaternions) - align(centre, spline(inner - h), quaternions)) / (2 * h)
    velocity = spline.derivative(inner)
    travelled = np.sum(M.dist(samples[:-1], samples[1:]))
    return {
        "knots": len(times),
        "max error at knots": float(np.max(M.dist(at_knots, points))),
        "max |norm - 1| (20001 samples)": float(np.max(np.abs(np.linalg.norm(samples, axis=-1) - 1.0))),
        **{
            f"C1 jump at interior knots, h = {step:g} span": c1_jump(spline, interior, span, quaternions, step)
            for step in (1e-4, 1e-6)
        },
        **{
            f"  same for the geodesic polyline (C0), h = {step:g} span": c1_jump(
                polyline(M, points, times), interior, span, quaternions, step
            )
            for step in (1e-4, 1e-6)
        },
        "max |derivative() - central difference| / max speed": float(
            np.max(np.linalg.norm(velocity - fd, axis=-1)) / np.max(np.linalg.norm(velocity, axis=-1))
        ),
        "path length along the spline (rad)": float(travelled),
        "path length of the geodesic polyline (rad)": float(np.sum(M.dist(points[:-1], points[1:]))),
    }


def measure_fit(core, M, clean, noisy, times, lams, timer, label):
    rows = []
    for lam in lams:
        with timer(f"{label}: fit lam={lam:g}"):
            spline = core.fit(M, noisy, times, lam=lam)
        at = spline(times)
        rows.append(
            {
                "lam": lam,
                "rms distance to the noisy data": float(np.sqrt(np.mean(M.dist(at, noisy) ** 2))),
                "rms distance to the clean curve": float(np.sqrt(np.mean(M.dist(at, clean) ** 2))),
            }
        )
    return {
        "samples": len(times),
        "rms noise (distance noisy to clean)": float(np.sqrt(np.mean(M.dist(noisy, clean) ** 2))),
        "fits": rows,
    }


def print_section(title, result):
    print(f"\n{title}")
    for key, value in result.items():
        if key == "fits":
            print(f"  {'lam':>8}  {'rms to data':>12}  {'rms to clean':>12}")
            for row in value:
                print(
                    f"  {row['lam']:>8g}  {row['rms distance to the noisy data']:>12.4g}"
                    f"  {row['rms distance to the clean curve']:>12.4g}"
                )
        elif isinstance(value, float):
            print(f"  {key:<55} {value:.3g}")
        else:
            print(f"  {key:<55} {value}")


def main():
    timer = Timer()
    out_dir = ROOT / "out" / "demo"
    with tempfile.TemporaryDirectory(prefix="manifold-bezier-demo-") as tmp:
        tmp = Path(tmp)
        os.environ["BLENDER_USER_RESOURCES"] = str(tmp / "blender-user")  # before bpy is imported
        with timer("build + validate zip"):
            try:
                zip_path = build_extension(tmp / "dist", stage_dir=tmp / "stage")
            except BuildError as exc:
                raise SystemExit(f"demo: {exc}")
        with timer("import bpy"):
            import bpy
        with timer("install + enable"):
            module = install_extension(zip_path)
        with timer("import installed core"):
            core = importlib.import_module(f"{EXTENSION_MODULE}.core")
        core_file = Path(core.__file__)
        assert core_file.is_relative_to(tmp), core_file
        print(f"Blender (bpy module) {bpy.app.version_string}, numpy {np.__version__}")
        print(f"extension zip: {zip_path.name} ({zip_path.stat().st_size} bytes)")
        print(f"core imported from the installed extension: {module.__name__}.core")
        print(f"  at {core_file.relative_to(tmp)} in the temporary user directory")

        results = {}
        points, times = sphere_points()
        results["S2 interpolation"] = measure_interpolation(
            core, core.Sphere(), points, times, timer, "S2", quaternions=False
        )
        keys, key_times = rotation_keys()
        results["SO3 interpolation"] = measure_interpolation(
            core, core.SO3(), keys, key_times, timer, "SO3", quaternions=True
        )
        results["SO3 interpolation"]["sign-flipped keys"] = 2

        rng = np.random.default_rng(0)
        t = np.linspace(0.0, 4.0, 41)
        S2 = core.Sphere()
        clean = np.stack([np.cos(0.4 * t) * np.cos(1.2 * t), np.cos(0.4 * t) * np.sin(1.2 * t), np.sin(0.4 * t)], -1)
        results["S2 smoothing"] = measure_fit(
            core, S2, clean, noisy_samples(S2, clean, rng, 0.03, 3), t, [1e-4, 1e-3, 1e-2, 1e-1], timer, "S2"
        )
        SO3 = core.SO3()
        frames = np.arange(0.0, 61.0)
        seconds = frames / 24.0
        clean_q = quat_multiply(
            quaternion([0.0, 0.3, 1.0], 2.0 * seconds), quaternion([1.0, 0.0, 0.0], 0.5 * np.sin(3.0 * seconds))
        )
        results["SO3 smoothing"] = measure_fit(
            core, SO3, clean_q, noisy_samples(SO3, clean_q, rng, np.radians(2.0), 3), seconds,
            [1e-5, 1e-4, 1e-3, 1e-2], timer, "SO3",
        )

    print("\nC1 jump = max over interior knots of |forward - backward difference| / speed, step h")
    print_section("S² — 8 points on the unit sphere, non-uniform times (distances in radians)", results["S2 interpolation"])
    print_section(
        "SO(3) — 8 keys at non-uniform frames spinning 1.5 turns (3π rad), 2 keys sign-flipped (angles in radians)",
        results["SO3 interpolation"],
    )
    print_section("S² smoothing — 41 noisy samples (fit)", results["S2 smoothing"])
    print_section("SO(3) smoothing — 61 noisy frames at 24 fps, noise 2° per axis (fit)", results["SO3 smoothing"])
    print("\nTimings")
    for name, seconds_taken in timer.times.items():
        print(f"  {name:<55} {seconds_taken * 1000:9.1f} ms")

    out_dir.mkdir(parents=True, exist_ok=True)
    summary = {"blender": bpy.app.version_string, "results": results, "timings_s": timer.times}
    (out_dir / "demo.json").write_text(json.dumps(summary, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    print(f"\nwritten: {(out_dir / 'demo.json').relative_to(ROOT)}")


if __name__ == "__main__":
    main()
