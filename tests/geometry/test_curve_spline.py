"""Curve on Sphere's Spline option (AUTO, NATURAL, OPTIMAL): which spline is written, what it plays, and the report
of the mean square accelerations."""

import importlib
import re

import bpy
import numpy as np
import pytest

from geometry_scenes import point_mesh, select_only, snapshot, uv_sphere, world_curve_points

CENTRE = np.array([1.0, -2.0, 0.5])
RADIUS = 2.0
#: Sparse, strongly curved stops: 90° apart, each turn a right angle (the optimum is a few percent below natural).
CORNERS = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
#: A closed loop of such stops (each 90° from the next, the last from the first too).
LOOP = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
REPORTED = re.compile(r"mean square acceleration ([0-9.e+-]+)(?: → ([0-9.e+-]+))?")


@pytest.fixture
def geometry(factory_reset):
    name = factory_reset.__name__ + ".geometry."
    return (factory_reset.core, importlib.import_module(name + "api"),
            importlib.import_module(name + "spline_method"))


def _wander(n, step=1.2, turn=0.6):
    """n unit vectors, consecutive ones `step` radians apart, turning by ±`turn` at each (alternating)."""
    p, d = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    out = [p]
    for k in range(n - 1):
        side = np.cross(p, d)
        d = np.cos(turn) * d + (1 if k % 2 else -1) * np.sin(turn) * side
        p, d = np.cos(step) * p + np.sin(step) * d, -np.sin(step) * p + np.cos(step) * d
        out.append(p)
    return np.array(out)


def _stops(directions):
    """A sphere (radius 2, moved) and a mesh with vertices above the unit `directions`, selected (the sphere active)."""
    sphere = uv_sphere(radius=0.8, location=CENTRE, scale=2.5)
    points = point_mesh(CENTRE + 1.3 * RADIUS * directions)  # its vertices in index order
    select_only(sphere, points, active=sphere)
    return sphere, points


def _curve():
    (obj,) = [o for o in bpy.data.objects if o.get("manifold_bezier_kind") == "sphere_curve"]
    return obj


def _spline_line(lines):
    (line,) = [line for line in lines if line.startswith("Spline: ")]
    return line


def _reported(lines):
    """(natural, optimal or None) mean square accelerations of the report."""
    natural, optimal = REPORTED.search(_spline_line(lines)).groups()
    return float(natural), None if optimal is None else float(optimal)


def _played(core, directions, spline, resolution):
    """The core's spline of this kind through the directions, at the POLY sample times, as written in world space."""
    expected = core.interpolate(core.Sphere(), directions, method=spline)
    t = np.linspace(0.0, len(directions) - 1.0, (len(directions) - 1) * resolution + 1)
    return CENTRE + RADIUS * expected(t)


def _mean_square_tangential_acceleration(points, step):
    """An independent estimate of the mean square acceleration of a curve on the sphere (radius RADIUS round
    CENTRE) from its samples (k, 3) `step` apart in time: central second differences, their component tangent to the
    sphere (the covariant acceleration, to O(step²)), averaged over the samples."""
    x = points - CENTRE
    a = (x[:-2] - 2.0 * x[1:-1] + x[2:]) / step ** 2
    normal = x[1:-1] / np.linalg.norm(x[1:-1], axis=1, keepdims=True)
    tangential = a - np.einsum("kd,kd->k", a, normal)[:, None] * normal
    return float(np.mean(np.einsum("kd,kd->k", tangential, tangential)))


def test_the_option_in_the_operator_the_command_line_and_the_script_api(geometry, factory_reset):
    _core, api, spline_method = geometry
    prop = bpy.ops.manifold_bezier.sphere_curve.get_rna_type().properties["spline"]
    assert prop.default == 'AUTO' and [i.identifier for i in prop.enum_items] == ['AUTO', 'NATURAL', 'OPTIMAL']
    args = factory_reset.headless.parser().parse_args(["sphere-curve", "x.blend", "--in-place", "--spline", "optimal"])
    assert args.spline == 'OPTIMAL'
    _stops(CORNERS)
    assert _spline_line(api.sphere_curve(spline="natural").lines).startswith("Spline: natural (Natural;")
    assert _spline_line(api.sphere_curve(spline="OPTIMAL").lines).startswith("Spline: optimal (Optimal)")
    assert bpy.ops.manifold_bezier.sphere_curve(spline='NATURAL') == {'FINISHED'}


@pytest.mark.parametrize("spline", ["NATURAL", "OPTIMAL"])
def test_the_curve_plays_the_cores_spline_of_that_kind(geometry, spline):
    core, api, _ = geometry
    _stops(CORNERS)
    api.sphere_curve(spline=spline, resolution=8)
    co, _, _ = world_curve_points(_curve())
    assert np.abs(co - _played(core, CORNERS, spline.lower(), 8)).max() < 2e-6 * RADIUS


def test_optimal_accelerates_less_than_natural_as_written_and_as_reported(geometry):
    _core, api, _ = geometry
    _stops(CORNERS)
    resolution = 100
    measured, reported = {}, {}
    for spline in ("NATURAL", "OPTIMAL"):
        result = api.sphere_curve(spline=spline, resolution=resolution)
        co, _, _ = world_curve_points(_curve())
        measured[spline] = _mean_square_tangential_acceleration(co, 1.0 / resolution)
        reported[spline] = _reported(result.lines)
    natural, optimal = reported["OPTIMAL"]
    assert reported["NATURAL"] == (natural, None)  # the natural run reports only its own
    # What was written: the optimum is lower, by the few percent such sparse, curved stops give.
    assert measured["OPTIMAL"] < 0.98 * measured["NATURAL"]
    # The reported numbers are those of the written curves (up to the estimate's O(step²) and float32 rounding).
    assert natural == pytest.approx(measured["NATURAL"], rel=5e-3)
    assert optimal == pytest.approx(measured["OPTIMAL"], rel=5e-3)
    percent = float(re.search(r"exact optimum, ([0-9.]+) % lower", _spline_line(api.sphere_curve(
        spline="OPTIMAL").lines)).group(1))
    assert percent == pytest.approx(100.0 * (1.0 - measured["OPTIMAL"] / measured["NATURAL"]), abs=0.15)


@pytest.mark.parametrize("beyond, expected", [(0, "optimal"), (1, "natural")])
def test_auto_is_optimal_up_to_its_limit_and_natural_beyond(geometry, beyond, expected):
    core, api, spline_method = geometry
    n = spline_method.AUTO_MAX_POINTS + beyond
    directions = _wander(n)
    _stops(directions)
    lines = api.sphere_curve(resolution=4).lines  # AUTO is the default
    assert _spline_line(lines).startswith(f"Spline: {expected} (Auto: {n} points")
    co, _, _ = world_curve_points(_curve())
    assert np.abs(co - _played(core, directions, expected, 4)).max() < 2e-6 * RADIUS
    assert np.abs(co - _played(core, directions, "optimal" if beyond else "natural", 4)).max() > 1e-4 * RADIUS
    natural, optimal = _reported(lines)
    assert (optimal is None) == (expected == "natural")
    if optimal is not None:
        assert optimal < natural


@pytest.mark.parametrize("options, why", [
    (dict(closed=True), "Auto: closed curve"),
    (dict(smoothing=0.1), "Auto: smoothing"),
    (dict(evaluation="KARCHER"), "Karcher Mean evaluation"),
])
def test_auto_is_natural_for_closed_smoothing_or_other_evaluations(geometry, options, why):
    _core, api, _ = geometry
    _stops(LOOP)
    assert _spline_line(api.sphere_curve(**options).lines).startswith(f"Spline: natural ({why}")


def test_optimal_smoothing_and_closed_loops_are_the_cores(geometry):
    core, api, _ = geometry
    _stops(CORNERS)
    lines = api.sphere_curve(spline="OPTIMAL", smoothing=0.2, resolution=4).lines
    assert "exact optimum of the smoothing fit" in _spline_line(lines)
    co, _, _ = world_curve_points(_curve())
    expected = core.fit(core.Sphere(), CORNERS, lam=0.2, method="optimal")(np.linspace(0.0, 3.0, 13))
    assert np.abs(co - (CENTRE + RADIUS * expected)).max() < 2e-6 * RADIUS
    bpy.data.objects.remove(_curve())
    bpy.data.objects.remove(bpy.data.objects["Points"])
    points = point_mesh(CENTRE + 1.3 * RADIUS * LOOP, name="Loop")
    api.sphere_curve(points=points, spline="OPTIMAL", closed=True, resolution=4)
    co, _, _ = world_curve_points(_curve())
    loop = core.interpolate(core.Sphere(), LOOP, times=np.arange(5.0), periodic=True, method="optimal")
    assert np.abs(co - (CENTRE + RADIUS * loop(np.linspace(0.0, 4.0, 17)[:-1]))).max() < 2e-6 * RADIUS


@pytest.mark.parametrize("evaluation", ["KARCHER", "BLENDED"])
def test_optimal_with_another_evaluation_is_refused_and_changes_nothing(geometry, factory_reset, evaluation):
    _core, api, _ = geometry
    reports = importlib.import_module(factory_reset.__name__ + ".reports")
    _stops(CORNERS)
    bpy.ops.manifold_bezier.sphere_curve(resolution=3)  # an existing curve survives the refused run
    before = snapshot()
    # bpy.ops turns the operator's ERROR report into RuntimeError; the operator cancelled, as its panel report says.
    with pytest.raises(RuntimeError, match="The optimal spline minimizes the acceleration of De Casteljau curves"):
        bpy.ops.manifold_bezier.sphere_curve(spline='OPTIMAL', evaluation=evaluation)
    (line,) = reports.get("manifold_bezier.sphere_curve")
    assert line.startswith("Cancelled: The optimal spline") and evaluation in line
    with pytest.raises(api.GeometryError, match="set Evaluation to De Casteljau"):
        api.sphere_curve(spline="optimal", evaluation=evaluation)
    assert snapshot() == before


@pytest.mark.parametrize("beyond", [0, 1])
def test_a_live_update_makes_the_same_choice(geometry, factory_reset, beyond):
    """A live curve is made again with its own options: AUTO stays optimal up to the limit, natural beyond it (so a
    drag over many points stays as fast as natural)."""
    core, api, spline_method = geometry
    live = importlib.import_module(factory_reset.__name__ + ".geometry.live")
    n = spline_method.AUTO_MAX_POINTS + beyond
    directions = _wander(n)
    _sphere, points = _stops(directions)
    api.sphere_curve(resolution=4, live=True)
    moved = _wander(n, step=1.1)
    points.data.vertices.foreach_set("co", (CENTRE + 1.3 * RADIUS * moved).ravel().astype(np.float32))
    points.data.update()
    bpy.context.view_layer.update()  # the depsgraph handler notes the change
    report = live.update_pending()
    assert _spline_line(report[_curve().name].lines).startswith(
        f"Spline: {'natural' if beyond else 'optimal'} (Auto: {n} points")
    co, _, _ = world_curve_points(_curve())
    expected = _played(core, moved / np.linalg.norm(moved, axis=1, keepdims=True), "natural" if beyond else "optimal", 4)
    assert np.abs(co - expected).max() < 2e-6 * RADIUS
    if bpy.app.timers.is_registered(live.tick):
        bpy.app.timers.unregister(live.tick)
