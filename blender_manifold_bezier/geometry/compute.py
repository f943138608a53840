"""The numpy step of the geometry tasks (no bpy): the splines and surfaces through what was read, sampled into the
arrays Blender geometry is written from.

- `sphere_curve`: points on the unit sphere → a C¹ spline on S² (natural or optimal) → POLY samples, or Bézier
  pieces;
- `surface_mesh`: a grid of points (projected onto a sphere, or in R³) → a C¹ Bézier surface → a quad mesh;
- `orientation_samples`: a grid of rotations and locations → C¹ surfaces on SO(3) and R³ → dense samples.

The pieces they are made of:

- `poly_samples`: a spline sampled at its knots plus `resolution - 1` times in between per segment.
- `bezier_pieces`: a spline on S² (or R^d) cut into short Euclidean cubic Bézier pieces, with handles from the
  spline's velocity (cubic Hermite), each segment cut finely enough that every piece stays within a tolerance of
  the spline (hence of the sphere); the deviation is measured, not assumed.
- `grid_samples`, `grid_quads`, `grid_uvs`: a surface over [0, m-1]×[0, n-1] sampled with k samples per patch side
  into a ((m-1)k+1)×((n-1)k+1) lattice of vertices, its quads, their UVs and per-face patch indices.

Degenerate input is refused before anything is fitted (`check_separation` for the points of a curve, `check_grid`
for the grid of a surface), and `digest` fingerprints what a task read, so that a live update that would write the
same result writes nothing.
"""

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from ..core import SO3, Euclidean, ManifoldError, Sphere, fit, interpolate, interpolate_surface
from .read import GeometryError
from .spline_method import mean_square_acceleration

#: Parameters inside each Bézier piece where its deviation from the spline is measured.
_PROBES = np.linspace(0.0, 1.0, 9)[1:-1]
MAX_PIECES_PER_SEGMENT = 4096


def segment_times(times, pieces):
    """Sample times: each segment [t_i, t_{i+1}] cut into pieces[i] equal parts, knots included, (N + 1,)."""
    times = np.asarray(times, dtype=float)
    pieces = np.broadcast_to(np.asarray(pieces, dtype=np.int64), (len(times) - 1,))
    segment = np.repeat(np.arange(len(pieces)), pieces)
    offset = np.arange(len(segment)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    fraction = offset / pieces[segment]
    start = times[segment] + fraction * np.diff(times)[segment]
    return np.append(start, times[-1])


def poly_samples(spline, resolution):
    """(points (N, d), times (N,)): the spline at its knots and `resolution - 1` equally spaced times between."""
    t = segment_times(spline.times, max(int(resolution), 1))
    return spline(t), t


@dataclass
class BezierPieces:
    points: np.ndarray  # (N, d) the piece end points (spline knots among them)
    handle_left: np.ndarray  # (N, d)
    handle_right: np.ndarray  # (N, d)
    times: np.ndarray  # (N,)
    pieces: np.ndarray  # (segments,) pieces per spline segment
    error: float  # max measured distance between the Bézier pieces and the spline


def _hermite(p0, v0, p1, v1, h, s):
    """Cubic Bézier (p0, p0 + h v0 / 3, p1 - h v1 / 3, p1) at parameters s (k,) for pieces (P, d) -> (P, k, d)."""
    b1 = p0 + h[:, None] * v0 / 3.0
    b2 = p1 - h[:, None] * v1 / 3.0
    s = s[None, :, None]
    r = 1.0 - s
    return (r ** 3 * p0[:, None] + 3 * r * r * s * b1[:, None] + 3 * r * s * s * b2[:, None]
            + s ** 3 * p1[:, None])


def bezier_pieces(spline, tolerance, *, min_pieces=1):
    """Cut every spline segment into 2^k >= min_pieces equal pieces until each piece's cubic Hermite Bézier (end
    points and velocities of the spline) is within `tolerance` of the spline at 7 probes per piece.

    The pieces lie inside one spline segment each, where the spline is smooth, so the error falls like h⁴."""
    n_segments = len(spline.times) - 1
    pieces = np.full(n_segments, max(int(min_pieces), 1), dtype=np.int64)
    todo = np.ones(n_segments, dtype=bool)
    errors = np.zeros(n_segments)
    while True:
        t = segment_times(spline.times, pieces)
        p, v = spline(t), spline.derivative(t)
        h = np.diff(t)
        cubic = _hermite(p[:-1], v[:-1], p[1:], v[1:], h, _PROBES)
        exact = spline((t[:-1, None] + h[:, None] * _PROBES[None, :]).reshape(-1)).reshape(cubic.shape)
        dev = np.linalg.norm(cubic - exact, axis=-1).max(axis=-1)  # per piece
        segment = np.repeat(np.arange(n_segments), pieces)
        errors = np.zeros(n_segments)
        np.maximum.at(errors, segment, dev)
        todo = errors > tolerance
        if not todo.any() or (pieces[todo] >= MAX_PIECES_PER_SEGMENT).all():
            break
        pieces = np.where(todo & (pieces < MAX_PIECES_PER_SEGMENT), 2 * pieces, pieces)
    h_left = np.concatenate(([0.0], h))
    h_right = np.concatenate((h, [0.0]))
    return BezierPieces(
        points=p,
        handle_left=p - h_left[:, None] * v / 3.0,
        handle_right=p + h_right[:, None] * v / 3.0,
        times=t,
        pieces=pieces,
        error=float(errors.max()),
    )


def bezier_deviation(points, handle_left, handle_right, reference, samples=16):
    """Max over the Bézier curve (points (N, d) with handles, consecutive points joined) of `reference(x)`, a
    distance function of sample positions (K, d) -> (K,); e.g. the distance from the sphere."""
    s = np.linspace(0.0, 1.0, samples + 1)[1:-1][None, :, None]
    r = 1.0 - s
    p0, b1, b2, p1 = points[:-1, None], handle_right[:-1, None], handle_left[1:, None], points[1:, None]
    x = r ** 3 * p0 + 3 * r * r * s * b1 + 3 * r * s * s * b2 + s ** 3 * p1
    return float(np.max(reference(x.reshape(-1, x.shape[-1]))))


def grid_parameters(m, n, samples):
    """Sample parameters u (M,), v (N,) with `samples` steps per patch side: M = (m-1)·samples + 1."""
    k = max(int(samples), 1)
    return np.linspace(0.0, m - 1.0, (m - 1) * k + 1), np.linspace(0.0, n - 1.0, (n - 1) * k + 1)


def grid_samples(surface, m, n, samples):
    """The surface on the sample lattice: (values (M, N, d), u (M,), v (N,))."""
    u, v = grid_parameters(m, n, samples)
    return surface(u[:, None], v[None, :]), u, v


def grid_quads(rows, cols, flip=False):
    """Quads (F, 4) of a rows×cols vertex lattice stored row by row, (i, j) -> i·cols + j; counter-clockwise in
    (u, v) (normal along ∂u × ∂v) unless flip."""
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    a = (i * cols + j).reshape(-1)
    quads = np.stack((a, a + cols, a + cols + 1, a + 1), axis=1)
    return quads[:, ::-1] if flip else quads


def grid_uvs(u, v, quads):
    """Per-corner UVs (F·4, 2): (u / u_max, v / v_max) of each quad corner."""
    uu, vv = np.meshgrid(u / u[-1], v / v[-1], indexing="ij")
    uv = np.stack((uu.reshape(-1), vv.reshape(-1)), axis=1)
    return uv[quads.reshape(-1)]


def patch_indices(u, v, n):
    """Per-quad patch index i·(n-1) + j (F,) and its checkerboard parity (i + j) % 2."""
    uc = np.floor(0.5 * (u[:-1] + u[1:])).astype(np.int64)
    vc = np.floor(0.5 * (v[:-1] + v[1:])).astype(np.int64)
    pi, pj = np.meshgrid(uc, vc, indexing="ij")
    return (pi * (n - 1) + pj).reshape(-1), ((pi + pj) % 2).reshape(-1)


def outward(points, quads, centre):
    """True if the quads' normals mostly point away from `centre` (for a mesh on a sphere)."""
    a, b, d = points[quads[:, 0]], points[quads[:, 1]], points[quads[:, 3]]
    normal = np.cross(b - a, d - a)
    return float(np.einsum("fd,fd->", normal, a - centre)) >= 0.0


# --- degenerate input ------------------------------------------------------------------------------------------------
#: Points closer than this (relative to the radius, or to the size of a grid in space) coincide: single precision
#: cannot tell them apart.
COINCIDENT = 1e-6
#: Consecutive points closer than this fraction of the median spacing of the points are nearly coincident: an
#: interpolating spline makes a small loop or a kink there.
NEARLY = 1e-3


def _near(spacing, scale):
    """The distance under which neighbours count as (nearly) coincident, for these spacings (k,)."""
    spacing = np.asarray(spacing, dtype=float)
    return max(COINCIDENT * scale, NEARLY * float(np.median(spacing)) if spacing.size else 0.0)


def check_separation(unit, labels, *, closed, radius, smoothing=0.0):
    """Points on the unit sphere (n, 3), consecutive ones apart (the last and the first too when closed): a
    GeometryError naming the first pair that coincides or nearly does (see COINCIDENT, NEARLY), with what to do. A
    smoothing spline may pass near repeated points: only points that all coincide are refused then."""
    unit = np.asarray(unit, dtype=float)
    if smoothing > 0:
        if np.linalg.norm(unit - unit[0], axis=-1).max() <= COINCIDENT:
            raise GeometryError(f"all {len(unit)} points project onto the same spot of the sphere; a curve needs "
                                "points apart (move some of them, or choose other points)")
        return
    ends = np.concatenate((unit, unit[:1])) if closed else unit
    gaps = np.linalg.norm(np.diff(ends, axis=0), axis=-1)
    near = _near(gaps, 1.0)
    if (gaps > near).all():
        return
    k = int(np.argmax(gaps <= near))
    a, b = k, (k + 1) % len(unit)
    names = f"points {a} and {b} ({labels[a]} and {labels[b]})"
    if gaps[k] <= COINCIDENT:
        what = "coincide on the sphere"
    else:
        what = (f"nearly coincide: they are {fmt(gaps[k] * radius)} apart on the sphere, under {NEARLY:g} × the "
                f"median spacing of the points ({fmt(np.median(gaps) * radius)})")
    raise GeometryError(f"{names} {what}; the curve would loop or kink there: remove one of them or move them apart "
                        "(or use Smoothing above 0 to pass near repeated points)")


def check_grid(points, label, *, on_sphere):
    """A grid (m, n, 3) of points (on the unit sphere if `on_sphere`, else in space) that spans an area: a
    GeometryError when its points all lie on a line (on a sphere: on one great circle) or coincide, or when two
    neighbouring rows or columns coincide (label(i, j) names a grid point)."""
    p = np.asarray(points, dtype=float)
    m, n = p.shape[:2]
    flat = p.reshape(-1, 3)
    scale = 1.0 if on_sphere else float(np.linalg.norm(flat.max(axis=0) - flat.min(axis=0)))
    if scale <= 0.0 or np.linalg.norm(flat - flat[0], axis=-1).max() <= COINCIDENT * scale:
        where = "project onto the same spot of the sphere" if on_sphere else "coincide"
        raise GeometryError(f"all {m * n} grid points {where}: the surface would have no area; move them apart, or "
                            "choose another grid")
    spread = np.linalg.svd(flat if on_sphere else flat - flat.mean(axis=0), compute_uv=False)
    flat_rank = spread[2] if on_sphere else spread[1]
    if flat_rank <= COINCIDENT * spread[0]:
        where = "one great circle of the sphere" if on_sphere else "one line"
        raise GeometryError(f"the {m} × {n} grid points lie on {where}: the surface would have no area; move some of "
                            "them off it")
    for axis, word in ((0, "rows"), (1, "columns")):
        step = np.linalg.norm(np.diff(p, axis=axis), axis=-1)  # (m-1, n) or (m, n-1)
        widest = step.max(axis=1 - axis)  # the largest gap between neighbouring rows (columns)
        near = _near(step, scale)
        if (widest > near).all():
            continue
        k = int(np.argmax(widest <= near))
        first, second = (label(k, 0), label(k + 1, 0)) if axis == 0 else (label(0, k), label(0, k + 1))
        raise GeometryError(f"{word} {k} and {k + 1} of the grid coincide (from {first} and {second} on): the "
                            f"patches between them would have no area; remove one of them or move them apart")


def digest(options, *arrays):
    """A fingerprint of a task's options (a dict; `live` left out: it does not change the result) and of the arrays
    it read: equal fingerprints, equal results."""
    h = hashlib.blake2b(digest_size=16)
    options = {name: value for name, value in options.items() if name != "live"}
    h.update(json.dumps(options, sort_keys=True, default=str).encode())
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=float))
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def check_offset(radius, offset, what):
    """The radius + offset the result lies at; GeometryError when the offset puts it at or below the centre."""
    if not radius + offset > 0.0:
        raise GeometryError(f"an offset of {fmt(offset)} puts the {what} at or below the centre of the sphere (radius "
                            f"{fmt(radius)}): choose an offset above {fmt(-radius)}")
    return radius + offset


def normal_offset(values, offset):
    """Sampled lattice values (rows, cols, 3) moved by `offset` along the unit normals ∂u × ∂v (finite
    differences); where a normal is undefined (a pinched lattice) the point stays."""
    du = np.gradient(values, axis=0)
    dv = np.gradient(values, axis=1)
    normal = np.cross(du, dv)
    length = np.linalg.norm(normal, axis=-1, keepdims=True)
    unit = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    return values + offset * unit


# --- the three tasks --------------------------------------------------------------------------------------------------
def _core(what, call):
    """call(), with the core's ManifoldError (e.g. antipodal neighbours) as a GeometryError about `what`."""
    try:
        return call()
    except ManifoldError as exc:
        raise GeometryError(f"{what}: {exc}") from None


def project_to_sphere(points, centre, radius):
    """Radial projection of points (..., 3) onto the sphere: (unit directions (..., 3), distances moved (...))."""
    d = np.asarray(points, dtype=float) - centre
    norm = np.linalg.norm(d, axis=-1)
    at_centre = norm <= 1e-6 * radius
    if at_centre.any():
        raise GeometryError(
            f"point {int(np.argmax(at_centre))} is at the centre of the sphere; it has no projection onto it"
        )
    return d / norm[..., None], np.abs(norm - radius)


def closed_times(times):
    """Times for a closed loop (the first point repeated at the end): one more step of the mean spacing."""
    times = np.asarray(times, dtype=float)
    step = (times[-1] - times[0]) / (len(times) - 1)
    return np.append(times, times[-1] + step)


def _off_sphere(x):
    return np.abs(np.linalg.norm(x, axis=-1) - 1.0)


@dataclass
class Curve:
    """A curve on the unit sphere, as written: POLY points, or Bézier points with their handles."""

    spline: object
    points: np.ndarray  # (N, 3); a closed curve does not repeat its first point
    handle_left: np.ndarray = None  # (N, 3), Bézier only
    handle_right: np.ndarray = None
    pieces: int = 0  # Bézier pieces
    spline_error: float = 0.0  # max distance of the Bézier pieces from the spline
    sphere_error: float = 0.0  # max distance of the curve from the sphere
    method: str = "natural"  # the core's method of the spline: "natural" or "optimal"
    #: mean square accelerations on the unit sphere (spline_method) of the natural spline and of the optimal one
    #: (None: not computed; both None with an evaluation other than De Casteljau)
    natural_acceleration: float = None
    optimal_acceleration: float = None


def sphere_curve(unit, times, *, closed, smoothing, evaluation, curve_type, resolution, tolerance,
                 method="natural"):
    """The C¹ spline on S² through unit points (n, 3) at times (n,) (None: 0, 1, 2, ...), interpolating (smoothing
    0) or smoothing, periodic if closed, as POLY samples (`resolution` per segment) or as Bézier pieces within
    `tolerance` of it. evaluation: 'CASTELJAU', 'KARCHER' or 'BLENDED'; method: the core's "natural" or "optimal"
    (De Casteljau only), whose mean square acceleration is measured together with the natural spline's."""
    if closed:  # a periodic spline: C¹ at the seam too; its times close the loop
        times = closed_times(times if times is not None else np.arange(len(unit), dtype=float))
    kw = dict(times=times, periodic=closed, evaluation=evaluation.lower())

    def construct(how):
        if smoothing > 0:
            return _core("the spline", lambda: fit(Sphere(), unit, lam=smoothing, method=how, **kw))
        return _core("the spline", lambda: interpolate(Sphere(), unit, method=how, **kw))

    natural = spline = construct("natural")
    measured = {}
    if evaluation == 'CASTELJAU':
        measured["natural_acceleration"] = mean_square_acceleration(natural)
        if method == "optimal":
            spline = construct("optimal")
            measured["optimal_acceleration"] = mean_square_acceleration(spline)
    kw = dict(spline=spline, method=method, **measured)
    if curve_type == 'POLY':
        points, _ = poly_samples(spline, resolution)
        return Curve(points=points[:-1] if closed else points, sphere_error=float(_off_sphere(points).max()), **kw)
    b = bezier_pieces(spline, tolerance)
    deviation = bezier_deviation(b.points, b.handle_left, b.handle_right, _off_sphere)
    points, left, right = b.points, b.handle_left, b.handle_right
    if closed:  # the last point is the first one again: give the first its left handle and drop the last
        left = np.concatenate((left[-1:], left[1:-1]))
        points, right = points[:-1], right[:-1]
    return Curve(points=points, handle_left=left, handle_right=right, pieces=int(b.pieces.sum()),
                 spline_error=b.error, sphere_error=deviation, **kw)


@dataclass
class SurfaceMesh:
    """A surface sampled into a quad mesh, in the space of its object (centred on the sphere, or world space)."""

    surface: object
    vertices: np.ndarray  # (rows · cols, 3)
    rows: int
    cols: int
    quads: np.ndarray  # (F, 4)
    uvs: np.ndarray  # (4F, 2)
    patch: np.ndarray  # (F,) patch index of each face
    checker: np.ndarray  # (F,) its checkerboard parity
    control_points: np.ndarray  # (3m-2, 3n-2, 3)
    distances: np.ndarray = None  # (m, n) how far the projection moved the grid points (on a sphere)


def surface_mesh(grid, sphere, *, control, evaluation, samples, offset=0.0, label=None):
    """The C¹ Bézier surface through grid points (m, n, 3), on `sphere` (a SphereFit: the points are projected onto
    it, the mesh is centred on it and lies at radius + offset) or in R³ (sphere None; moved by `offset` along its
    normals), sampled with `samples` vertices per patch side. label(i, j) names a grid point in messages."""
    m, n = grid.shape[:2]
    label = label or (lambda i, j: f"grid point ({i}, {j})")
    choices = dict(control=control.lower(), evaluation=evaluation.lower())
    distances = None
    if sphere is not None:
        radius = check_offset(sphere.radius, offset, "surface")
        unit, distances = project_to_sphere(grid, sphere.centre, sphere.radius)
        check_grid(unit, label, on_sphere=True)
        surface = _core("the surface", lambda: interpolate_surface(Sphere(), unit, **choices))
        values, u, v = grid_samples(surface, m, n, samples)
        values = values / np.linalg.norm(values, axis=-1, keepdims=True)
        vertices, net = radius * values.reshape(-1, 3), radius * surface.control_points
    else:
        check_grid(grid, label, on_sphere=False)
        surface = _core("the surface", lambda: interpolate_surface(Euclidean(3), grid, **choices))
        values, u, v = grid_samples(surface, m, n, samples)
        if offset:
            values = normal_offset(values, offset)
        vertices, net = values.reshape(-1, 3), np.asarray(surface.control_points)
    rows, cols = len(u), len(v)
    quads = grid_quads(rows, cols)
    if sphere is not None and not outward(vertices, quads, np.zeros(3)):
        quads = grid_quads(rows, cols, flip=True)
    patch, checker = patch_indices(u, v, n)
    return SurfaceMesh(surface=surface, vertices=vertices, rows=rows, cols=cols, quads=quads,
                       uvs=grid_uvs(u, v, quads), patch=patch, checker=checker, control_points=net,
                       distances=distances)


@dataclass
class OrientationSamples:
    rotation_surface: object
    location_surface: object
    positions: np.ndarray  # (V, 3) world
    rotations: np.ndarray  # (V, 4) unit quaternions w, x, y, z
    uv: np.ndarray  # (V, 2) surface parameters
    marker_size: float  # a size for a marker, from the spacing of the grid


def orientation_samples(rotations, locations, *, control, evaluation, samples):
    """C¹ surfaces through a grid of rotations (m, n, 4) (on SO(3)) and locations (m, n, 3) (in R³), sampled with
    `samples` points per patch side."""
    m, n = locations.shape[:2]
    choices = dict(control=control.lower(), evaluation=evaluation.lower())
    rot_surface = _core("the rotation surface", lambda: interpolate_surface(SO3(), rotations, **choices))
    loc_surface = _core("the location surface", lambda: interpolate_surface(Euclidean(3), locations, **choices))
    u, v = grid_parameters(m, n, samples)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    q = rot_surface(uu, vv).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    spacing = np.concatenate((np.linalg.norm(np.diff(locations, axis=0), axis=-1).ravel(),
                              np.linalg.norm(np.diff(locations, axis=1), axis=-1).ravel()))
    return OrientationSamples(rotation_surface=rot_surface, location_surface=loc_surface,
                              positions=loc_surface(uu, vv).reshape(-1, 3), rotations=q,
                              uv=np.stack((uu.ravel(), vv.ravel()), axis=1),
                              marker_size=0.3 * float(np.median(spacing)) if (spacing > 0).any() else 1.0)


# --- numbers in report lines ------------------------------------------------------------------------------------------
def fmt(x):
    return f"{x:.4g}"


def vec(x):
    return "(" + ", ".join(fmt(float(c)) for c in x) + ")"
