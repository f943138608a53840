"""Curve on a sphere (manifold_bezier.sphere_curve): points (the vertices of a mesh, or object locations) projected
onto a sphere object, a C¹ spline on S² through them, written as a curve object lying on the sphere (POLY samples,
or short FREE-handle Bézier pieces within a tolerance of it).

`plan` reads (the sphere, the points: read.py) and computes (compute.py) everything, raising GeometryError on bad
input with nothing changed; `apply` writes the curve (write.py), links it to its sphere and points (links.py), and
returns a Result.
"""

from dataclasses import dataclass, field

import numpy as np

from . import compute as gc
from . import links
from . import read as gr
from . import settings, spline_method
from . import write as gw
from .compute import fmt, vec
from .read import GeometryError


@dataclass
class Plan:
    options: settings.CurveOptions
    sphere_object: object
    sphere: gr.SphereFit
    points: gr.PointSet
    distances: np.ndarray  # (n,) how far each point moved onto the sphere
    curve: gc.Curve  # on the unit sphere
    radius: float  # where it lies: the sphere's radius + the offset
    name: str
    digest: str  # of what was read (compute.digest)
    lines: list = field(default_factory=list)


def plan(options, inputs):
    """The Plan, or None when what was read has the fingerprint `inputs.digest` (a live update in sync)."""
    o = options
    settings.validate(o)
    spline_method.check(o.spline, o.evaluation)
    sphere_obj, sphere = gr.sphere_input(inputs.input(o, "sphere"), inputs.active, inputs.depsgraph,
                                         o.sphere_tolerance, o.use_modifiers)
    points = gr.curve_points(inputs.input(o, "source"), inputs.selected, sphere_obj, source_type=o.source_type,
                             order=o.order, time_property=o.time_property, depsgraph=inputs.depsgraph,
                             use_modifiers=o.use_modifiers)
    n = len(points.points)
    if n < 2:
        raise GeometryError(f"a curve needs at least 2 points; {points.description} give {n}")
    if o.closed and n < 3:
        raise GeometryError(f"a closed curve needs at least 3 points; {points.description} give {n}")
    times = gr.check_times(points.times, points.labels) if points.times is not None else None
    digest = gc.digest(settings.stored(o), sphere.centre, [sphere.radius], points.points,
                       times if times is not None else [])
    if digest == inputs.digest:
        return None  # a live update of a result made from the same: nothing to do
    radius = gc.check_offset(sphere.radius, o.offset, "curve")
    unit, distances = gc.project_to_sphere(points.points, sphere.centre, sphere.radius)
    gc.check_separation(unit, points.labels, closed=o.closed, radius=sphere.radius, smoothing=o.smoothing)
    choice = dict(evaluation=o.evaluation, closed=o.closed, smoothing=o.smoothing, points=n)
    method = spline_method.method(o.spline, **choice)
    curve = gc.sphere_curve(unit, times, closed=o.closed, smoothing=o.smoothing, evaluation=o.evaluation,
                            curve_type=o.curve_type, resolution=o.resolution, tolerance=o.tolerance, method=method)
    r = sphere.radius
    if o.curve_type == 'POLY':
        shape = f"POLY, {len(curve.points)} points"
    else:
        shape = (f"BEZIER, {curve.pieces} pieces, within {fmt(curve.sphere_error * radius)} of the sphere "
                 f"({fmt(curve.spline_error * radius)} of the spline)")
    lines = [
        f"Sphere '{sphere_obj.name}': centre {vec(sphere.centre)}, radius {fmt(r)} (vertices within "
        f"{fmt(100 * sphere.error)}% of it)",
        f"{n} points ({points.description}) projected onto it: moved by up to {fmt(distances.max())} "
        f"(mean {fmt(distances.mean())})",
        shape + (", closed" if o.closed else "") + (f", {fmt(o.offset)} above it (radius {fmt(radius)})"
                                                    if o.offset else ""),
        spline_method.report(o.spline, method, natural=_scaled(curve.natural_acceleration, radius),
                             optimal=_scaled(curve.optimal_acceleration, radius), **choice),
    ]
    return Plan(options=o, sphere_object=sphere_obj, sphere=sphere, points=points, distances=distances, curve=curve,
                radius=radius, name=f"{sphere_obj.name} Curve", digest=digest, lines=lines)


def _scaled(acceleration, radius):
    """A mean square acceleration on the unit sphere as on the curve written at `radius`."""
    return None if acceleration is None else radius ** 2 * acceleration


def apply(plan, inputs):
    o, c, r = plan.options, plan.curve, plan.radius
    obj, created = gw.ensure_object(gr.KIND_CURVE, plan.sphere_object, plan.points.source, plan.name, 'CURVE',
                                    inputs.collection, target=inputs.target)
    if o.curve_type == 'POLY':
        gw.write_poly_curve(obj.data, r * c.points, cyclic=o.closed)
    else:
        gw.write_bezier_curve(obj.data, r * c.points, r * c.handle_left, r * c.handle_right, cyclic=o.closed,
                              resolution=max(2, min(int(o.resolution), 64)))
    gw.set_bevel(obj.data, o.bevel_depth * plan.sphere.radius)
    gw.set_location(obj, plan.sphere.centre)
    links.write_link(obj, "sphere_curve", plan.sphere_object, plan.points.source, o, plan.digest)
    lines = plan.lines + [f"{'Created' if created else 'Updated'} curve '{obj.name}'" + (" (live)" if o.live else "")]
    return gw.Result(objects=[obj], created=[obj] if created else [], lines=lines, plan=plan)
