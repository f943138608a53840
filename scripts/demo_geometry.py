"""The geometry part of the demo (scripts/demo.py): the founding paper's Figure 2, one scene per example, built with
the *installed* extension's operators by scripts/render_figure2.py, measured, rendered with Cycles (CPU), saved.

    import demo_geometry; results = demo_geometry.run(extension, out_dir, image_dir, log)

- R³: manifold_bezier.sphere_surface(space='EUCLIDEAN', control_net=True) through a 4 × 4 grid mesh;
- S²: sphere_surface on a sphere through a 4 × 4 grid, and sphere_curve (Bézier) through 5 empties;
- SO(3): orientation_surface through the orientations of a 3 × 3 grid of objects P_i_j (Geometry Nodes instances).

Measured from what the operators wrote (mesh vertices, Bézier control points, the rotation attribute, the evaluated
depsgraph), independently of the operators' own reports, which are printed too.
"""

import importlib

import bpy
import numpy as np

import render_figure2 as scenes

OPERATORS = {
    "r3": ("sphere_surface",),
    "s2": ("sphere_surface", "sphere_curve"),
    "so3": ("orientation_surface",),
}
TITLES = {
    "r3": "R³: a C¹ Bézier surface through a 4 × 4 grid (sphere_surface, space='EUCLIDEAN', control net)",
    "s2": "S²: a C¹ Bézier surface on a sphere through a 4 × 4 grid (sphere_surface), and a curve (sphere_curve)",
    "so3": "SO(3): an orientation surface through 3 × 3 key orientations (orientation_surface)",
}


def vertices(obj, world=False):
    mesh = obj.data
    co = np.empty(3 * len(mesh.vertices), dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    co = co.astype(float).reshape(-1, 3)
    if world:
        matrix = np.array(obj.matrix_world)
        co = co @ matrix[:3, :3].T + matrix[:3, 3]
    return co


def nearest_distance(points, cloud):
    """For each point, the distance to the nearest point of ``cloud``."""
    return np.min(np.linalg.norm(points[:, None, :] - cloud[None, :, :], axis=-1), axis=1)


def bezier_samples(curve_obj, per_piece=32):
    """Points (local coordinates) along every Bézier piece of the curve, evaluated from its control points."""
    t = np.linspace(0.0, 1.0, per_piece + 1)[:, None]
    out = []
    for spline in curve_obj.data.splines:
        points = spline.bezier_points
        n = len(points)
        get = lambda name: np.array([tuple(getattr(p, name)) for p in points], dtype=float)  # noqa: E731
        co, left, right = get("co"), get("handle_left"), get("handle_right")
        pieces = range(n if spline.use_cyclic_u else n - 1)
        for i in pieces:
            j = (i + 1) % n
            p0, p1, p2, p3 = co[i], right[i], left[j], co[j]
            out.append((1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t ** 2 * p2 + t ** 3 * p3)
    return np.concatenate(out)


def attribute(mesh, name, width):
    data = mesh.attributes[name].data
    buffer = np.empty(width * len(data), dtype=np.float32)
    data.foreach_get("value", buffer)
    return buffer.astype(float).reshape(-1, width)


def measure_r3():
    surface = bpy.data.objects["Bézier Surface"]
    net = bpy.data.objects["Bézier Surface Control Net"]
    data = vertices(bpy.data.objects["Data"], world=True)
    checker = np.empty(len(surface.data.polygons), dtype=np.int32)
    surface.data.attributes["patch_checker"].data.foreach_get("value", checker)
    return {
        "surface vertices / faces": [len(surface.data.vertices), len(surface.data.polygons)],
        "control net vertices (3m-2)(3n-2)": len(net.data.vertices),
        "patches (faces with patch_checker 0 / 1)": [int(np.sum(checker == 0)), int(np.sum(checker == 1))],
        "max distance from a data point to the surface's vertices": float(
            nearest_distance(data, vertices(surface, world=True)).max()),
    }


def measure_s2():
    surface = bpy.data.objects["Sphere Surface"]
    curve = bpy.data.objects["Sphere Curve"]
    radius = 1.0
    data = vertices(bpy.data.objects["Data"], world=True)
    local = vertices(surface)  # the object sits at the fitted sphere's centre, scaled only for display
    unit_data = data / np.linalg.norm(data, axis=1, keepdims=True)
    along = bezier_samples(curve)
    stops = np.array([tuple(o.location) for o in bpy.data.objects if o.name.startswith("Stop")])
    stops /= np.linalg.norm(stops, axis=1, keepdims=True)
    return {
        "surface vertices / faces": [len(surface.data.vertices), len(surface.data.polygons)],
        "max | |x| - r | over the surface's vertices (r = 1)": float(np.abs(np.linalg.norm(local, axis=1) - radius).max()),
        "max distance from a data point to the surface's vertices": float(nearest_distance(unit_data, local).max()),
        "curve Bézier points": sum(len(s.bezier_points) for s in curve.data.splines),
        "max | |x| - r | along the Bézier curve (32 samples per piece)": float(
            np.abs(np.linalg.norm(along, axis=1) - radius).max()),
        "max distance from a (projected) stop to the curve samples": float(nearest_distance(stops, along).max()),
    }


def measure_so3(core):
    SO3 = core.SO3()
    surface = bpy.data.objects["Orientation Surface"]
    mesh = surface.data
    positions = vertices(surface, world=True)
    rotations = attribute(mesh, "rotation", 4)
    keys = [o for o in bpy.data.objects if o.name.startswith("P_")]
    key_q = np.array([tuple(o.matrix_world.to_quaternion()) for o in keys])
    key_p = np.array([tuple(o.matrix_world.translation) for o in keys])
    nearest = np.argmin(np.linalg.norm(key_p[:, None] - positions[None], axis=-1), axis=1)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    instances = sum(1 for inst in depsgraph.object_instances
                    if inst.is_instance and inst.parent is not None and inst.parent.original == surface)
    return {
        "points with a QUATERNION 'rotation' attribute": len(rotations),
        "instances in the evaluated scene (Geometry Nodes)": instances,
        "quaternion norm min / max": [float(np.linalg.norm(rotations, axis=1).min()),
                                      float(np.linalg.norm(rotations, axis=1).max())],
        "max distance from a key's location to the nearest sample": float(
            np.linalg.norm(key_p - positions[nearest], axis=1).max()),
        "max angle between a key orientation and that sample (°)": float(
            np.degrees(SO3.dist(rotations[nearest], key_q).max())),
    }


def _report(reports, name):
    """The report lines of the last run of manifold_bezier.<name>."""
    return reports.get(f"manifold_bezier.{name}")


def run(extension, out_dir, image_dir, log, samples=32, size=(320, 240)):
    """Build, measure, render and save each scene. Returns the results."""
    results = {}
    for name, build in scenes.SCENES.items():
        build()  # reset() enables the installed extension again (scenes.use_extension was called)
        # (looked up after the build: enabling the extension again may have re-imported its modules)
        reports = importlib.import_module(extension.__name__ + ".reports")
        measures = {"r3": measure_r3, "s2": measure_s2, "so3": lambda: measure_so3(extension.core)}[name]()
        path = image_dir / f"render_{name}.png"
        scenes.render(path, samples, size)
        blend = out_dir / f"figure2_{name}.blend"
        scenes.save_blend(blend)
        report = [line for op in OPERATORS[name] for line in _report(reports, op)]
        results[name] = {"report": report, **measures, "files": [str(path), str(blend)]}
        log(TITLES[name], {k: v for k, v in results[name].items() if k != "files"})
    return results
