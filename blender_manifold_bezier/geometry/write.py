"""Writing geometry into the scene: curve objects, surface meshes, point clouds with a rotation attribute, the
Geometry Nodes group that instances an object on them, and the marker arrow instanced by default. All bulk data goes
through ``foreach_set``.

Objects written here carry their kind (the custom property read.TAG_KIND) and a link to what they were made from
(links.py), through which `ensure_object` finds them again, so that re-running updates an object instead of adding
one. A task's write step returns a `Result`: the objects it wrote and its report lines.
"""

from dataclasses import dataclass

import bpy
import numpy as np

from . import links
from .read import KIND_MARKER, TAG_KIND


@dataclass
class Result:
    """What a task did: the objects it wrote (`objects[0]` the main one), those of them it created, and the report
    lines (what the operator reports)."""

    objects: list
    created: list
    lines: list
    plan: object = None

    @property
    def object(self):
        return self.objects[0]

NODE_GROUP_NAME = "Manifold Bézier Instances"
MODIFIER_NAME = "Manifold Bézier Instances"
ROTATION_ATTRIBUTE = "rotation"


# --- finding and creating results -------------------------------------------------------------------------------------
def ensure_object(kind, sphere, source, name, data_type, collection, target=None):
    """(object, created): `target` if it is a result of this kind, else the result of this kind linked to the same
    sphere (an object or None) and source (a read.Source; links.find_output), else a new object linked to
    `collection`, tagged with its kind (the caller links it: links.write_link). data_type is 'CURVE' or 'MESH'; an
    existing object keeps its data block (and so its materials)."""
    obj = target if target is not None and target.get(TAG_KIND) == kind else links.find_output(kind, sphere, source)
    if obj is not None and obj.type == data_type:
        return obj, False
    data = bpy.data.curves.new(name, 'CURVE') if data_type == 'CURVE' else bpy.data.meshes.new(name)
    obj = bpy.data.objects.new(name, data)
    collection.objects.link(obj)
    obj[TAG_KIND] = kind
    return obj, True


def set_location(obj, location):
    """Identity rotation and scale, world translation `location` (the data are written relative to it)."""
    from mathutils import Matrix

    obj.matrix_world = Matrix.Translation([float(x) for x in location])


# --- curves -----------------------------------------------------------------------------------------------------------
def write_poly_curve(curve, points, *, cyclic, resolution=12):
    """Replace the splines of `curve` by one POLY spline through points (N, 3)."""
    curve.splines.clear()
    curve.dimensions = '3D'
    spline = curve.splines.new('POLY')
    spline.points.add(len(points) - 1)
    co = np.ones((len(points), 4), dtype=np.float32)
    co[:, :3] = points
    spline.points.foreach_set("co", co.reshape(-1))
    spline.use_cyclic_u = bool(cyclic)
    curve.resolution_u = int(resolution)
    return spline


def write_bezier_curve(curve, points, handle_left, handle_right, *, cyclic, resolution=4):
    """Replace the splines of `curve` by one BEZIER spline with FREE handles (exactly the given control points)."""
    curve.splines.clear()
    curve.dimensions = '3D'
    spline = curve.splines.new('BEZIER')
    bp = spline.bezier_points
    bp.add(len(points) - 1)
    free = bpy.types.BezierSplinePoint.bl_rna.properties["handle_left_type"].enum_items["FREE"].value
    kinds = np.full(len(points), free, dtype=np.int32)
    bp.foreach_set("handle_left_type", kinds)
    bp.foreach_set("handle_right_type", kinds)
    bp.foreach_set("co", np.asarray(points, dtype=np.float32).reshape(-1))
    bp.foreach_set("handle_left", np.asarray(handle_left, dtype=np.float32).reshape(-1))
    bp.foreach_set("handle_right", np.asarray(handle_right, dtype=np.float32).reshape(-1))
    spline.use_cyclic_u = bool(cyclic)
    spline.resolution_u = int(resolution)
    curve.resolution_u = int(resolution)
    return spline


def set_bevel(curve, depth, resolution=4):
    curve.bevel_mode = 'ROUND'
    curve.bevel_depth = float(depth)
    curve.bevel_resolution = int(resolution)
    curve.use_fill_caps = True


# --- meshes -----------------------------------------------------------------------------------------------------------
def set_positions(mesh, vertices):
    """Write the vertex positions (V, 3) of a mesh with V vertices. Through the "position" attribute: a plain copy,
    about 50 times faster than through MeshVertex.co."""
    flat = np.ascontiguousarray(vertices, dtype=np.float32).reshape(-1)
    position = mesh.attributes.get("position")
    if position is not None and position.data_type == 'FLOAT_VECTOR' and position.domain == 'POINT':
        position.data.foreach_set("vector", flat)
    else:
        mesh.vertices.foreach_set("co", flat)


def _corner_vertices(mesh):
    """The vertex of every face corner (loop), (L,): through the ".corner_vert" attribute where Blender has it (a
    plain copy), else through MeshLoop.vertex_index."""
    corners = np.empty(len(mesh.loops), dtype=np.int32)
    attr = mesh.attributes.get(".corner_vert")
    if attr is not None and attr.data_type == 'INT' and len(attr.data) == len(corners):
        attr.data.foreach_get("value", corners)
    else:
        mesh.loops.foreach_get("vertex_index", corners)
    return corners


def _same_quads(mesh, vertex_count, quads):
    """True if `mesh` already has `vertex_count` vertices joined by exactly these quads (F, 4)."""
    if len(mesh.vertices) != vertex_count or len(mesh.polygons) != len(quads) or len(mesh.loops) != quads.size:
        return False
    return bool(np.array_equal(_corner_vertices(mesh), quads.reshape(-1)))


def _set_uvs(mesh, uvs):
    layer = mesh.uv_layers.get("UVMap") or mesh.uv_layers.new(name="UVMap")
    flat = np.ascontiguousarray(uvs, dtype=np.float32).reshape(-1)
    if hasattr(layer, "uv"):  # the UV values as a FLOAT2 collection: a plain copy
        layer.uv.foreach_set("vector", flat)
    else:
        layer.data.foreach_set("uv", flat)


def _face_attribute(mesh, name, data_type):
    attr = mesh.attributes.get(name)
    if attr is not None and (attr.domain != 'FACE' or attr.data_type != data_type):
        mesh.attributes.remove(attr)
        attr = None
    return attr if attr is not None else mesh.attributes.new(name, data_type, 'FACE')


def write_mesh(mesh, vertices, quads=None, *, uvs=None, smooth=True, face_attributes=None):
    """Replace the geometry of `mesh` by vertices (V, 3) and quads (F, 4) (none: a point cloud), with per-corner
    UVs (F·4, 2) in the layer "UVMap" and per-face attributes {name: (values (F,), 'INT' | 'FLOAT')}. A mesh that
    already has these quads (a result written again, e.g. by a live update) keeps its topology: only the vertices,
    the UVs and the attributes are written."""
    vertices = np.asarray(vertices, dtype=np.float32).reshape(-1, 3)
    if quads is not None and len(quads):
        quads = np.asarray(quads, dtype=np.int32).reshape(-1, 4)
        if _same_quads(mesh, len(vertices), quads):
            set_positions(mesh, vertices)
            if uvs is not None:
                _set_uvs(mesh, uvs)
            for name, (values, data_type) in (face_attributes or {}).items():
                dtype = np.int32 if data_type == 'INT' else np.float32
                _face_attribute(mesh, name, data_type).data.foreach_set("value", np.asarray(values, dtype=dtype))
            mesh.update()
            return mesh
    mesh.clear_geometry()
    mesh.vertices.add(len(vertices))
    set_positions(mesh, vertices)
    if quads is not None and len(quads):
        _add_faces(mesh, quads)
        if smooth:
            mesh.polygons.foreach_set("use_smooth", np.ones(len(quads), dtype=bool))
    mesh.update(calc_edges=True)
    if uvs is not None and quads is not None and len(quads):
        _set_uvs(mesh, uvs)
    for name, (values, data_type) in (face_attributes or {}).items():
        attr = mesh.attributes.new(name, data_type, 'FACE')
        dtype = np.int32 if data_type == 'INT' else np.float32
        attr.data.foreach_set("value", np.asarray(values, dtype=dtype))
    mesh.update()
    return mesh


def _add_faces(mesh, faces):
    """The loops and polygons of faces (F, k) of vertex indices, every face with k corners."""
    faces = np.asarray(faces, dtype=np.int32)
    corners = faces.shape[1]
    mesh.loops.add(faces.size)
    mesh.loops.foreach_set("vertex_index", faces.reshape(-1))
    mesh.polygons.add(len(faces))
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, corners, dtype=np.int32))
    mesh.polygons.foreach_set("loop_total", np.full(len(faces), corners, dtype=np.int32))


def write_point_attribute(mesh, name, data_type, values):
    """A POINT attribute (replacing one of that name): 'QUATERNION' (V, 4) w, x, y, z; 'FLOAT_VECTOR'; 'FLOAT'."""
    old = mesh.attributes.get(name)
    if old is not None:
        mesh.attributes.remove(old)
    attr = mesh.attributes.new(name, data_type, 'POINT')
    key = "vector" if data_type == 'FLOAT_VECTOR' else "value"
    attr.data.foreach_set(key, np.asarray(values, dtype=np.float32).reshape(-1))
    return attr


def write_edges(mesh, vertices, edges):
    """Replace `mesh` by loose vertices (V, 3) joined by edges (E, 2) (a control net)."""
    mesh.clear_geometry()
    vertices = np.asarray(vertices, dtype=np.float32).reshape(-1, 3)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.reshape(-1))
    edges = np.asarray(edges, dtype=np.int32).reshape(-1, 2)
    mesh.edges.add(len(edges))
    mesh.edges.foreach_set("vertices", edges.reshape(-1))
    mesh.update()
    return mesh


def lattice_edges(rows, cols):
    """Edges (E, 2) of a rows×cols vertex lattice stored row by row."""
    index = np.arange(rows * cols).reshape(rows, cols)
    along_v = np.stack((index[:, :-1].reshape(-1), index[:, 1:].reshape(-1)), axis=1)
    along_u = np.stack((index[:-1].reshape(-1), index[1:].reshape(-1)), axis=1)
    return np.concatenate((along_u, along_v))


# --- the marker arrow ------------------------------------------------------------------------------------------------
def marker_mesh(size):
    """A small asymmetric arrow (nose +X, fin +Z) that shows an orientation at a glance."""
    mesh = bpy.data.meshes.new("Orientation Marker")
    s = float(size)
    verts = s * np.array([[1.0, 0, 0], [-0.5, 0.4, 0], [-0.5, -0.4, 0], [-0.5, 0, 0.35], [-0.5, 0, -0.1]])
    tris = np.array([[0, 1, 3], [0, 3, 2], [0, 2, 4], [0, 4, 1], [1, 4, 2], [1, 2, 3]])
    mesh.vertices.add(len(verts))
    mesh.vertices.foreach_set("co", verts.astype(np.float32).reshape(-1))
    _add_faces(mesh, tris)
    mesh.update(calc_edges=True)
    return mesh


def ensure_marker(source, size, location, collection):
    """(object, created): the marker arrow linked to this source (tagged KIND_MARKER), or a new one of the given size
    at `location`, hidden in renders, linked to `collection` (the caller links it: links.write_link)."""
    existing = links.find_output(KIND_MARKER, None, source)
    if existing is not None:
        return existing, False
    obj = bpy.data.objects.new("Orientation Marker", marker_mesh(size))
    collection.objects.link(obj)
    obj[TAG_KIND] = KIND_MARKER
    obj.hide_render = True
    obj.location = [float(x) for x in location]
    return obj, True


# --- Geometry Nodes: instances on points with a rotation attribute ----------------------------------------------------
def _interface_socket(tree, name, in_out, socket_type):
    for item in tree.interface.items_tree:
        if item.item_type == 'SOCKET' and item.in_out == in_out and item.name == name:
            return item
    return tree.interface.new_socket(name, in_out=in_out, socket_type=socket_type)


def instance_node_group():
    """The node group (reused if present): Group Input (Geometry, Instance object, Scale) → Object Info (as instance,
    original transform) → Instance on Points (rotation = the named QUATERNION attribute "rotation", scale) → Output."""
    tree = bpy.data.node_groups.get(NODE_GROUP_NAME)
    if tree is not None and tree.bl_idname == 'GeometryNodeTree' and tree.get("manifold_bezier_version") == 1:
        return tree
    tree = bpy.data.node_groups.new(NODE_GROUP_NAME, 'GeometryNodeTree')
    tree["manifold_bezier_version"] = 1
    _interface_socket(tree, "Geometry", 'INPUT', 'NodeSocketGeometry')
    obj_socket = _interface_socket(tree, "Instance", 'INPUT', 'NodeSocketObject')
    obj_socket.description = "The object instanced at every point"
    scale = _interface_socket(tree, "Scale", 'INPUT', 'NodeSocketFloat')
    scale.default_value = 1.0
    scale.min_value = 0.0
    _interface_socket(tree, "Geometry", 'OUTPUT', 'NodeSocketGeometry')
    nodes, links = tree.nodes, tree.links
    group_in = nodes.new("NodeGroupInput")
    group_in.location = (-600, 0)
    info = nodes.new("GeometryNodeObjectInfo")
    info.location = (-350, -150)
    info.transform_space = 'ORIGINAL'
    info.inputs["As Instance"].default_value = True
    rotation = nodes.new("GeometryNodeInputNamedAttribute")
    rotation.location = (-350, -350)
    rotation.data_type = 'QUATERNION'
    rotation.inputs["Name"].default_value = ROTATION_ATTRIBUTE
    instance = nodes.new("GeometryNodeInstanceOnPoints")
    instance.location = (0, 0)
    group_out = nodes.new("NodeGroupOutput")
    group_out.location = (250, 0)
    links.new(group_in.outputs["Geometry"], instance.inputs["Points"])
    links.new(group_in.outputs["Instance"], info.inputs["Object"])
    links.new(info.outputs["Geometry"], instance.inputs["Instance"])
    links.new(_output(rotation, "Attribute"), instance.inputs["Rotation"])
    links.new(group_in.outputs["Scale"], instance.inputs["Scale"])
    links.new(instance.outputs["Instances"], group_out.inputs["Geometry"])
    return tree


def _output(node, name):
    """The enabled output called `name` (nodes with a data_type keep one output per type, only one enabled)."""
    for socket in node.outputs:
        if socket.name == name and socket.enabled:
            return socket
    return node.outputs[name]


def _input_identifier(tree, name):
    for item in tree.interface.items_tree:
        if item.item_type == 'SOCKET' and item.in_out == 'INPUT' and item.name == name:
            return item.identifier
    raise KeyError(name)


def ensure_instance_modifier(obj, instance_object, scale):
    """The Geometry Nodes modifier instancing `instance_object` on obj's points (added if missing)."""
    tree = instance_node_group()
    mod = obj.modifiers.get(MODIFIER_NAME)
    if mod is None or mod.type != 'NODES':
        mod = obj.modifiers.new(MODIFIER_NAME, 'NODES')
    mod.node_group = tree
    mod[_input_identifier(tree, "Instance")] = instance_object
    mod[_input_identifier(tree, "Scale")] = float(scale)
    obj.update_tag()
    return mod
