"""manifold_bezier.sphere_curve: a C¹ spline on a sphere object through points, written as a curve object."""

import bpy
import numpy as np
import pytest

from geometry_scenes import (
    cube,
    empties,
    evaluated_vertices,
    ico_sphere,
    point_mesh,
    select_only,
    snapshot,
    uv_sphere,
    world_curve_points,
)

CENTRE = np.array([1.0, -2.0, 0.5])
DIRECTIONS = np.array([[1.0, 0.0, 0.2], [0.5, 0.8, 0.3], [-0.3, 0.9, -0.2], [-0.8, 0.1, 0.5], [0.0, -0.6, 0.8]])


def _points(radius, lift=1.25):
    d = DIRECTIONS / np.linalg.norm(DIRECTIONS, axis=1, keepdims=True)
    return CENTRE + radius * lift * d, d


def _curve_objects():
    return [o for o in bpy.data.objects if o.get("manifold_bezier_kind") == "sphere_curve"]


def _on_sphere(points, centre, radius):
    return np.abs(np.linalg.norm(points - centre, axis=1) - radius).max() / radius


def _passes_through(curve_points, targets, tol):
    """Every target is (within tol) one of the curve points, in increasing order along the curve."""
    dist = np.linalg.norm(curve_points[None, :, :] - targets[:, None, :], axis=-1)
    nearest = dist.argmin(axis=1)
    return dist.min(axis=1).max() < tol and (np.diff(nearest) > 0).all()


@pytest.fixture
def scene():
    """A UV sphere (radius 2 = 0.8 · scale 2.5, moved) and five empties off it."""
    sphere = uv_sphere(radius=0.8, location=CENTRE, scale=2.5)
    points, directions = _points(2.0)
    objects = empties(points)
    select_only(sphere, *objects, active=sphere)
    return sphere, objects, directions


def test_poly_curve_lies_on_the_sphere_and_passes_through_the_points(scene):
    _sphere, _objects, directions = scene
    assert bpy.ops.manifold_bezier.sphere_curve(resolution=10) == {'FINISHED'}
    (obj,) = _curve_objects()
    co, _, _ = world_curve_points(obj)
    assert obj.data.splines[0].type == 'POLY' and len(co) == 4 * 10 + 1
    assert _on_sphere(co, CENTRE, 2.0) < 1e-6
    assert _passes_through(co, CENTRE + 2.0 * directions, 1e-6 * 2.0)
    assert np.allclose(co[0], CENTRE + 2.0 * directions[0], atol=2e-6)
    assert obj.data.bevel_depth == pytest.approx(0.01 * 2.0)
    assert obj.data.dimensions == '3D'


@pytest.mark.parametrize("spline, method", [('NATURAL', "natural"), ('AUTO', "optimal")])  # AUTO: 5 points
def test_curve_matches_the_core_spline(scene, factory_reset, spline, method):
    core = factory_reset.core
    _sphere, _objects, directions = scene
    bpy.ops.manifold_bezier.sphere_curve(resolution=4, spline=spline)
    co, _, _ = world_curve_points(_curve_objects()[0])
    expected = CENTRE + 2.0 * core.interpolate(core.Sphere(), directions, method=method)(np.linspace(0.0, 4.0, 17))
    assert np.abs(co - expected).max() < 2e-6


def test_bezier_curve_stays_within_tolerance_of_the_sphere(scene):
    _sphere, _objects, directions = scene
    tolerance = 1e-4
    assert bpy.ops.manifold_bezier.sphere_curve(curve_type='BEZIER', tolerance=tolerance, resolution=8) == {'FINISHED'}
    (obj,) = _curve_objects()
    spline = obj.data.splines[0]
    assert spline.type == 'BEZIER'
    assert {p.handle_left_type for p in spline.bezier_points} == {'FREE'}
    assert {p.handle_right_type for p in spline.bezier_points} == {'FREE'}
    co, left, right = world_curve_points(obj)
    assert _on_sphere(co, CENTRE, 2.0) < 1e-6
    assert _passes_through(co, CENTRE + 2.0 * directions, 2e-6)
    # Handles point along the curve (tangent to the sphere at their point).
    radial = (co - CENTRE) / 2.0
    assert np.abs(np.einsum("nd,nd->n", right - co, radial)).max() < 1e-6
    # Blender's own tessellation of the Bézier curve (without bevel) stays within the tolerance of the sphere.
    obj.data.bevel_depth = 0.0
    tessellated = evaluated_vertices(obj)
    assert len(tessellated) == (len(co) - 1) * 8 + 1
    assert _on_sphere(tessellated, CENTRE, 2.0) < tolerance
    # ... and a finer tolerance gives more, shorter pieces (Blender tessellates in float32 by forward differences,
    # which alone costs about 1e-6 of the radius).
    bpy.ops.manifold_bezier.sphere_curve(curve_type='BEZIER', tolerance=1e-5, resolution=8)
    (obj,) = _curve_objects()
    assert len(obj.data.splines[0].bezier_points) > len(co)
    obj.data.bevel_depth = 0.0
    assert _on_sphere(evaluated_vertices(obj), CENTRE, 2.0) < 1e-5


@pytest.mark.parametrize("curve_type", ["POLY", "BEZIER"])
def test_closed_loop(scene, curve_type):
    _sphere, _objects, directions = scene
    assert bpy.ops.manifold_bezier.sphere_curve(curve_type=curve_type, closed=True, resolution=6) == {'FINISHED'}
    (obj,) = _curve_objects()
    spline = obj.data.splines[0]
    assert spline.use_cyclic_u
    co, left, right = world_curve_points(obj)
    if curve_type == 'POLY':
        assert len(co) == 5 * 6  # 5 segments (back to the first point), the repeated point dropped
    assert np.linalg.norm(co - co[0], axis=1)[1:].min() > 1e-3  # the first point appears once
    assert _passes_through(co, CENTRE + 2.0 * directions, 2e-6)
    if curve_type == 'BEZIER':
        # The loop is a periodic spline, C¹ at the seam too: the first point's two handles are aligned with it.
        incoming, outgoing = co[0] - left[0], right[0] - co[0]
        cosine = incoming @ outgoing / (np.linalg.norm(incoming) * np.linalg.norm(outgoing))
        assert cosine > 1 - 1e-9
    else:
        # No corner at the seam: the turn there is like the turns between its neighbouring samples.
        def turn(a, b, c):
            u, w = b - a, c - b
            return np.arccos(np.clip(u @ w / (np.linalg.norm(u) * np.linalg.norm(w)), -1.0, 1.0))
        seam = turn(co[-1], co[0], co[1])
        around = max(turn(co[-2], co[-1], co[0]), turn(co[0], co[1], co[2]))
        assert seam < 2.0 * around
    obj.data.bevel_depth = 0.0
    assert _on_sphere(evaluated_vertices(obj), CENTRE, 2.0) < 1e-4


def test_ico_sphere_and_selected_vertices_in_index_order():
    sphere = ico_sphere(radius=3.0, location=(0.0, 0.0, 1.0))
    d = DIRECTIONS / np.linalg.norm(DIRECTIONS, axis=1, keepdims=True)
    mesh = point_mesh(np.array([0.0, 0.0, 1.0]) + 2.0 * d, selected={0, 2, 3})
    select_only(sphere, mesh, active=sphere)
    assert bpy.ops.manifold_bezier.sphere_curve(resolution=5) == {'FINISHED'}
    (obj,) = _curve_objects()
    co, _, _ = world_curve_points(obj)
    assert len(co) == 2 * 5 + 1
    assert _on_sphere(co, (0.0, 0.0, 1.0), 3.0) < 1e-6
    expected = np.array([0.0, 0.0, 1.0]) + 3.0 * d[[0, 2, 3]]
    assert np.abs(co[[0, 5, 10]] - expected).max() < 1e-5


def test_vertices_in_selection_order():
    sphere = ico_sphere(radius=1.0)
    d = DIRECTIONS / np.linalg.norm(DIRECTIONS, axis=1, keepdims=True)
    mesh = point_mesh(d, selected={1, 3, 4}, history=[4, 1, 3])
    select_only(sphere, mesh, active=sphere)
    assert bpy.ops.manifold_bezier.sphere_curve(order='SELECTION', resolution=2) == {'FINISHED'}
    co, _, _ = world_curve_points(_curve_objects()[0])
    assert np.abs(co[[0, 2, 4]] - d[[4, 1, 3]]).max() < 1e-5
    # Without a full history the order is refused, not guessed.
    mesh2 = point_mesh(d, name="NoHistory", selected={0, 1, 2}, history=[1])
    select_only(sphere, mesh2, active=sphere)
    with pytest.raises(RuntimeError, match="the selection order of 2 of its 3 selected vertices is not recorded"):
        bpy.ops.manifold_bezier.sphere_curve(order='SELECTION')


def test_named_sphere_and_collection_source():
    sphere = uv_sphere(name="World", radius=1.5)
    d = DIRECTIONS / np.linalg.norm(DIRECTIONS, axis=1, keepdims=True)
    collection = bpy.data.collections.new("Stops")
    bpy.context.scene.collection.children.link(collection)
    for k, p in enumerate(2.0 * d[::-1]):
        obj = bpy.data.objects.new(f"Stop.{k:03d}", None)
        obj.location = p
        collection.objects.link(obj)
    select_only(active=None)
    assert bpy.ops.manifold_bezier.sphere_curve(sphere="World", source="Stops", resolution=1) == {'FINISHED'}
    co, _, _ = world_curve_points(_curve_objects()[0])
    assert np.abs(co - 1.5 * d[::-1]).max() < 1e-5  # name order Stop.000 ... Stop.004


def test_time_stamps_from_a_custom_property(factory_reset):
    core = factory_reset.core
    sphere = uv_sphere(radius=1.0)
    d = DIRECTIONS / np.linalg.norm(DIRECTIONS, axis=1, keepdims=True)
    times = np.array([0.0, 1.0, 3.0, 3.5, 6.0])
    shuffled = [2, 0, 4, 1, 3]  # names P0..P4 hold the points in this order
    objects = empties(d[shuffled], time=times[shuffled])
    select_only(sphere, *objects, active=sphere)
    # By name the times are not increasing: a clear error.
    with pytest.raises(RuntimeError, match="Times must increase along the points"):
        bpy.ops.manifold_bezier.sphere_curve(time_property="time")
    expected_t = np.concatenate([np.linspace(a, b, 4)[:-1] for a, b in zip(times[:-1], times[1:])] + [times[-1:]])
    for spline, method in (('NATURAL', "natural"), ('OPTIMAL', "optimal")):
        assert bpy.ops.manifold_bezier.sphere_curve(time_property="time", order='TIME', resolution=3,
                                                    spline=spline) == {'FINISHED'}
        co, _, _ = world_curve_points(_curve_objects()[0])
        expected = core.interpolate(core.Sphere(), d, times, method=method)(expected_t)
        assert np.abs(co - expected).max() < 2e-6


def test_rerun_updates_the_same_curve(scene):
    sphere, objects, _directions = scene
    bpy.ops.manifold_bezier.sphere_curve(resolution=4)
    (first,) = _curve_objects()
    first.data.materials.append(bpy.data.materials.new("Keep"))
    objects[2].location.z += 0.5
    bpy.ops.manifold_bezier.sphere_curve(curve_type='BEZIER')
    select_only(sphere, first, *objects, active=sphere)  # the curve itself selected: not taken as a point
    bpy.ops.manifold_bezier.sphere_curve(resolution=4)
    curves = _curve_objects()
    assert curves == [first]
    assert len(bpy.data.curves) == 1 and first.data.materials[0].name == "Keep"
    assert first.data.splines[0].type == 'POLY' and len(first.data.splines) == 1
    # Fewer of the same points: still the same curve (the curve is linked to its points, not to the point set).
    select_only(sphere, *objects[:3], active=sphere)
    bpy.ops.manifold_bezier.sphere_curve()
    assert _curve_objects() == [first]
    # Other points (none shared), or another sphere: another curve.
    others = empties(_points(2.0)[0][::-1], prefix="Q")
    select_only(sphere, *others, active=sphere)
    bpy.ops.manifold_bezier.sphere_curve()
    assert len(_curve_objects()) == 2
    globe = uv_sphere(name="Other", radius=2.0, location=CENTRE)
    select_only(globe, *objects, active=globe)
    bpy.ops.manifold_bezier.sphere_curve()
    assert len(_curve_objects()) == 3


def test_sphere_scaled_non_uniformly_is_refused():
    sphere = uv_sphere(radius=1.0, scale=(1.0, 1.0, 1.3))
    objects = empties(DIRECTIONS)
    select_only(sphere, *objects, active=sphere)
    before = snapshot()
    with pytest.raises(RuntimeError, match=r"'Globe' is not a sphere: its vertices are up to .*% of the radius"):
        bpy.ops.manifold_bezier.sphere_curve()
    assert snapshot() == before


def _bad(match, **kwargs):
    before = snapshot()
    with pytest.raises(RuntimeError, match="(?i)" + match):
        bpy.ops.manifold_bezier.sphere_curve(**kwargs)
    assert snapshot() == before


def test_bad_input_is_reported_and_changes_nothing(scene):
    sphere, objects, directions = scene
    bpy.ops.manifold_bezier.sphere_curve(resolution=3)  # an existing curve must survive every failed re-run intact
    select_only(sphere, *objects, active=sphere)
    _bad("there is no object named 'Nope'", sphere="Nope")
    _bad("there is no object or collection named 'Nope'", source="Nope")
    _bad("Blender does not record the order in which objects were selected", order='SELECTION')
    _bad("object 'P0' has no custom property 'stamp'", time_property="stamp")
    _bad("the 'Time' order needs a time property", order='TIME')
    empty = bpy.data.objects["P1"]
    select_only(empty, *objects, active=empty)
    _bad("'P1' is an empty object, not a mesh sphere")
    box = cube()
    select_only(box, *objects, active=box)
    _bad("'Cube' has only 8 vertices")
    select_only(sphere, objects[0], active=sphere)
    _bad("a curve needs at least 2 points")
    select_only(sphere, *objects[:2], active=sphere)
    _bad("a closed curve needs at least 3 points", closed=True)
    select_only(sphere, active=sphere)
    _bad("no points: select a mesh")
    select_only(*objects, active=None)
    _bad("no sphere: make the sphere the active object")


def test_degenerate_points_are_reported():
    sphere = uv_sphere(radius=1.0)
    a = empties([[0.0, 0.0, 2.0], [0.0, 0.0, -2.0], [1.0, 0.0, 0.0]])  # P0 and P1 antipodal
    select_only(sphere, *a, active=sphere)
    _bad(r"points 0 and 1 are antipodal")
    for obj in a:
        bpy.data.objects.remove(obj)
    b = empties([[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]], prefix="Q")  # Q0 at the centre
    select_only(sphere, *b, active=sphere)
    _bad("point 0 is at the centre of the sphere")


def test_flat_or_tiny_objects_are_not_spheres():
    objects = empties(DIRECTIONS)
    flat = point_mesh(np.c_[np.random.default_rng(0).normal(size=(20, 2)), np.zeros(20)], name="Flat")
    select_only(flat, *objects, active=flat)
    _bad("'Flat': the vertices are coplanar")


def test_poll_needs_object_mode():
    sphere = uv_sphere()
    select_only(sphere, active=sphere)
    assert bpy.ops.manifold_bezier.sphere_curve.poll()
    bpy.ops.object.mode_set(mode='EDIT')
    try:
        assert not bpy.ops.manifold_bezier.sphere_curve.poll()
    finally:
        bpy.ops.object.mode_set(mode='OBJECT')
