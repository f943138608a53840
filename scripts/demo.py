#!/usr/bin/env python3
"""Headless demo of Manifold Bézier, run through the *installed* extension (scripts/demo.sh runs it in the 5.0 venv;
it runs as well with the 4.2 venv: .venv/bpy-4.2/bin/python scripts/demo.py).

1. Builds and validates the extension zip with Blender's own CLI (scripts/build_extension.py), and installs and
   enables it with the bpy module in an isolated Blender user directory (a temporary BLENDER_USER_RESOURCES, so your
   own Blender configuration is never touched). Everything below uses the installed copy,
   ``bl_ext.user_default.manifold_bezier``.
2. Core: splines through points on S² and through rotation keys on SO(3) (non-uniform times, 1.5 turns, some keys
   sign-flipped): error at the knots, drift off the manifold, the C¹ jump at interior knots from one-sided finite
   differences next to the same measure for the piecewise-geodesic polyline (C⁰ only), and smoothing (fit).
3. Rotations in Blender (scripts/demo_rotations.py): fit_rotations on an object with sparse keyed Euler poses
   (Interpolate, New Action) and on armature bones with noisy capture-like quaternion keys (Smooth, Replace), compared
   with Blender's per-channel interpolation and Butterworth filter; out/demo/rotations.blend,
   docs/images/demo_angular_speed.png (plot) and docs/images/render_rotations.png (Cycles).
4. Geometry in Blender (scripts/demo_geometry.py): the three examples of the paper's Figure 2 (R³ surface, S² surface
   and curve, SO(3) orientation surface) built with the operators, measured, rendered with Cycles on the CPU into
   docs/images/render_{r3,s2,so3}.png and saved as out/demo/figure2_{r3,s2,so3}.blend.

Blender's own console output (operator "Info:" lines, render progress) goes to out/demo/blender.log; the figures are
printed here and written to out/demo/demo.json.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import importlib
import io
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

    @contextlib.contextmanager
    def __call__(self, name):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.times[name] = time.perf_counter() - start


# --- output: our figures to the terminal, Blender's own console output to a log file ----------------------------------
class Output:
    """Redirects file descriptors 1 and 2 (where Blender's C code prints) and sys.stdout to ``log_path``; ``say``
    writes to the original stdout, and Python errors still reach the original stderr."""

    def __init__(self, log_path):
        self.log_path = log_path
        self.terminal = sys.stdout

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        self._saved = (os.dup(1), os.dup(2))
        self._log = open(self.log_path, "w", encoding="utf-8", buffering=1)
        self.terminal = io.TextIOWrapper(os.fdopen(os.dup(self._saved[0]), "wb"), encoding="utf-8",
                                         line_buffering=True)
        self._stdout, self._stderr = sys.stdout, sys.stderr
        os.dup2(self._log.fileno(), 1)
        os.dup2(self._log.fileno(), 2)
        sys.stdout = self._log
        sys.stderr = io.TextIOWrapper(os.fdopen(os.dup(self._saved[1]), "wb"), encoding="utf-8", line_buffering=True)
        return self

    def __exit__(self, *exc):
        _flush_c_stdio()
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(self._saved[0], 1)
        os.dup2(self._saved[1], 2)
        sys.stdout, sys.stderr = self._stdout, self._stderr
        for fd in self._saved:
            os.close(fd)
        self._log.close()
        self.terminal.flush()

    def say(self, text=""):
        self.terminal.write(text + "\n")


def _flush_c_stdio():
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


def _fmt(value):
    if isinstance(value, bool) or isinstance(value, (int, np.integer)):
        return str(value)
    if isinstance(value, (float, np.floating)):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return " / ".join(_fmt(v) for v in value)
    return str(value)


def make_logger(out):
    def log(title, rows):
        out.say(f"\n{title}")
        for key, value in rows.items():
            if key == "report":
                for line in value:
                    out.say(f"  | {line}")
            elif isinstance(value, dict) and value and all(isinstance(v, dict) for v in value.values()):
                if key:
                    out.say(f"  {key}:")
                _table(out, value)
            else:
                out.say(f"  {key:<72} {_fmt(value)}")

    return log


def _table(out, columns):
    """Rows of measures (keys of the inner dicts) against columns (keys of the outer dict)."""
    names = list(columns)
    rows = list(next(iter(columns.values())))
    width = max(len(r) for r in rows)
    cells = {n: [_fmt(columns[n][r]) for r in rows] for n in names}
    widths = {n: max(len(n), *(len(c) for c in cells[n])) for n in names}
    out.say("  " + " " * width + "".join(f"  {n:>{widths[n]}}" for n in names))
    for i, r in enumerate(rows):
        out.say("  " + f"{r:<{width}}" + "".join(f"  {cells[n][i]:>{widths[n]}}" for n in names))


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


# --- core: data ---------------------------------------------------------------------------------------------------
def sphere_points():
    times = np.array([0.0, 0.4, 1.0, 1.3, 2.2, 2.5, 3.6, 4.0])
    lon = np.radians([0.0, 35.0, 80.0, 110.0, 170.0, 200.0, 260.0, 300.0])
    lat = np.radians([10.0, 40.0, 25.0, -20.0, -35.0, 5.0, 50.0, 15.0])
    points = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1)
    return points, times


def about(axis, angles):
    """Rotation vectors (n, 3) of the given angles about one axis."""
    axis = np.asarray(axis, dtype=float)
    return np.asarray(angles, dtype=float)[:, None] * (axis / np.linalg.norm(axis))


def rotation_keys(quat):
    """8 keys at non-uniform frames (24 fps): 1.5 turns about a tilted axis, with a wobble, some signs flipped."""
    frames = np.array([1.0, 9.0, 14.0, 26.0, 31.0, 44.0, 52.0, 65.0])
    times = (frames - 1.0) / 24.0
    spin = np.radians([0.0, 70.0, 130.0, 230.0, 290.0, 390.0, 450.0, 540.0])  # steps of 60-100 degrees
    wobble = np.radians([0.0, 20.0, -15.0, 30.0, -10.0, 25.0, -20.0, 5.0])
    q = quat.multiply(quat.from_rotvec(about([0.2, 0.1, 1.0], spin)), quat.from_rotvec(about([1.0, 0.0, 0.0], wobble)))
    q[[2, 5]] *= -1.0  # the same rotations, as Blender may store them
    return q, times


def noisy_samples(M, clean, rng, sigma, tangent_dim):
    noise = rng.normal(scale=sigma, size=clean.shape[:-1] + (tangent_dim,))
    if tangent_dim == clean.shape[-1]:  # S²: ambient tangent vectors, project onto the tangent plane
        noise -= np.sum(noise * clean, axis=-1, keepdims=True) * clean
    return M.exp(clean, noise)


# --- core: measurements -------------------------------------------------------------------------------------------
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
    with timer(f"core {label}: interpolate"):
        spline = core.interpolate(M, points, times)
    dense = np.linspace(times[0], times[-1], 20_001)
    with timer(f"core {label}: evaluate 20001 samples"):
        samples = spline(dense)
    interior = times[1:-1]
    span = times[-1] - times[0]
    # derivative() vs a central difference at the knots (checks the velocity the spline reports)
    h = 1e-6 * span
    inner = np.clip(times, times[0] + h, times[-1] - h)
    centre = spline(inner)
    fd = (align(centre, spline(inner + h), quaternions) - align(centre, spline(inner - h), quaternions)) / (2 * h)
    velocity = spline.derivative(inner)
    return {
        "max error at the knots": float(np.max(M.dist(spline(times), points))),
        "max | |x| - 1 | over 20001 samples": float(np.max(np.abs(np.linalg.norm(samples, axis=-1) - 1.0))),
        "C¹ jump at interior knots, h = 1e-4 / 1e-6 of the span": [
            c1_jump(spline, interior, span, quaternions, step) for step in (1e-4, 1e-6)],
        "  the same for the geodesic polyline (C⁰ only)": [
            c1_jump(polyline(M, points, times), interior, span, quaternions, step) for step in (1e-4, 1e-6)],
        "|derivative() - central difference| / max speed": float(
            np.max(np.linalg.norm(velocity - fd, axis=-1)) / np.max(np.linalg.norm(velocity, axis=-1))),
        "path length (rad): spline / geodesic polyline": [
            float(np.sum(M.dist(samples[:-1], samples[1:]))), float(np.sum(M.dist(points[:-1], points[1:])))],
    }


def measure_fit(core, M, clean, noisy, times, lams, timer, label):
    rows = {"RMS noise (distance noisy to clean)": float(np.sqrt(np.mean(M.dist(noisy, clean) ** 2)))}
    to_data, to_clean = [], []
    for lam in lams:
        with timer(f"core {label}: fit lam={lam:g}"):
            spline = core.fit(M, noisy, times, lam=lam)
        at = spline(times)
        to_data.append(float(np.sqrt(np.mean(M.dist(at, noisy) ** 2))))
        to_clean.append(float(np.sqrt(np.mean(M.dist(at, clean) ** 2))))
    rows["lam"] = list(lams)
    rows["RMS distance to the noisy data"] = to_data
    rows["RMS distance to the clean curve"] = to_clean
    return rows


def core_part(core, timer):
    quat = importlib.import_module(core.__name__ + ".quaternion")
    points, times = sphere_points()
    keys, key_times = rotation_keys(quat)
    s2 = measure_interpolation(core, core.Sphere(), points, times, timer, "S2", quaternions=False)
    so3 = measure_interpolation(core, core.SO3(), keys, key_times, timer, "SO3", quaternions=True)

    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 4.0, 41)
    S2 = core.Sphere()
    clean = np.stack([np.cos(0.4 * t) * np.cos(1.2 * t), np.cos(0.4 * t) * np.sin(1.2 * t), np.sin(0.4 * t)], -1)
    s2_fit = measure_fit(core, S2, clean, noisy_samples(S2, clean, rng, 0.03, 3), t, [1e-4, 1e-3, 1e-2, 1e-1], timer,
                         "S2")
    SO3 = core.SO3()
    seconds = np.arange(0.0, 61.0) / 24.0
    clean_q = quat.multiply(quat.from_rotvec(about([0.0, 0.3, 1.0], 2.0 * seconds)),
                            quat.from_rotvec(about([1.0, 0.0, 0.0], 0.5 * np.sin(3.0 * seconds))))
    so3_fit = measure_fit(core, SO3, clean_q, noisy_samples(SO3, clean_q, rng, np.radians(2.0), 3), seconds,
                          [1e-5, 1e-4, 1e-3, 1e-2], timer, "SO3")
    return {
        "interpolation": {"S² (8 points)": s2, "SO(3) (8 keys, 2 sign-flipped)": so3},
        "S² smoothing, 41 noisy samples": s2_fit,
        "SO(3) smoothing, 61 noisy frames at 24 fps, 2° noise per axis": so3_fit,
    }


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value.relative_to(ROOT)) if value.is_relative_to(ROOT) else str(value)
    if isinstance(value, str) and value.startswith(str(ROOT) + os.sep):
        return str(Path(value).relative_to(ROOT))
    return value


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=32, help="Cycles samples per render (default 32)")
    args = parser.parse_args(argv)
    timer = Timer()
    start = time.perf_counter()
    out_dir = ROOT / "out" / "demo"
    image_dir = ROOT / "docs" / "images"
    out_dir.mkdir(parents=True, exist_ok=True)
    image_dir.mkdir(parents=True, exist_ok=True)
    results = {}
    with tempfile.TemporaryDirectory(prefix="manifold-bezier-demo-") as tmp, Output(out_dir / "blender.log") as out:
        tmp = Path(tmp)
        log = make_logger(out)
        os.environ["BLENDER_USER_RESOURCES"] = str(tmp / "blender-user")  # before bpy is imported
        with timer("build + validate the zip"):
            try:
                zip_path = build_extension(tmp / "dist", stage_dir=tmp / "stage")
            except BuildError as exc:
                raise SystemExit(f"demo: {exc}")
        with timer("import bpy"):
            import bpy
        with timer("install + enable"):
            extension = install_extension(zip_path)
        core = importlib.import_module(f"{EXTENSION_MODULE}.core")
        core_file = Path(core.__file__)
        assert core_file.is_relative_to(tmp), core_file
        assert "blender_manifold_bezier" not in sys.modules, "the demo must use the installed extension only"
        out.say(f"Manifold Bézier demo: Blender (bpy module) {bpy.app.version_string}, numpy {np.__version__}")
        out.say(f"extension {zip_path.name} ({zip_path.stat().st_size} bytes): built, validated, installed and "
                f"enabled as {extension.__name__}")
        out.say(f"  (in a temporary Blender user directory: {core_file.relative_to(tmp)}); everything below runs it")

        # 1. core
        with timer("core: S² and SO(3)"):
            results["core"] = core_part(core, timer)
        out.say("\n== Core: C¹ splines on S² and SO(3) (installed core, numpy only) ==")
        log("Interpolation, non-uniform times (S²: radians; SO(3): 1.5 turns = 3π rad; C¹ jump = max over interior "
            "knots of |forward - backward difference| / speed)", {"": results["core"]["interpolation"]})
        for title in ("S² smoothing, 41 noisy samples", "SO(3) smoothing, 61 noisy frames at 24 fps, 2° noise per axis"):
            log(f"{title} (fit, distances in radians)", results["core"][title])

        # 2. rotations
        import demo_geometry
        import demo_rotations
        import render_figure2

        render_figure2.use_extension(EXTENSION_MODULE)
        out.say("\n== Rotations in Blender: manifold_bezier.fit_rotations ==")
        with timer("rotations: scene, fits, measures, plot, render, .blend"):
            results["rotations"] = demo_rotations.run(extension, out_dir, image_dir, log, samples=args.samples)

        # 3. geometry
        out.say("\n== Geometry in Blender: Figure 2 of the paper, with the operators, rendered by Cycles (CPU) ==")
        with timer("geometry: 3 scenes, measures, renders, .blend"):
            results["geometry"] = demo_geometry.run(extension, out_dir, image_dir, log, samples=args.samples)
        assert "blender_manifold_bezier" not in sys.modules, "the demo must use the installed extension only"

        timer.times["total"] = time.perf_counter() - start
        summary = {"blender": bpy.app.version_string, "numpy": np.__version__, "extension": zip_path.name,
                   "results": results, "timings_s": timer.times}
        (out_dir / "demo.json").write_text(json.dumps(_jsonable(summary), indent=2, ensure_ascii=False) + "\n",
                                           encoding="utf-8")
        files = results["rotations"]["files"] + [f for name in ("r3", "s2", "so3")
                                                 for f in results["geometry"][name]["files"]]
        out.say("\nWritten:")
        for path in files + [str(out_dir / "demo.json"), str(out_dir / "blender.log")]:
            out.say(f"  {Path(path).relative_to(ROOT)}")
        out.say("Timings: " + ", ".join(f"{name} {seconds:.1f} s" for name, seconds in timer.times.items()
                                        if not name.startswith("core ")))


if __name__ == "__main__":
    main()
