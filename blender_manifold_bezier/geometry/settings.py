"""The options of the three geometry tasks, each declared once (see ``options.py``): the operators' properties, the
command-line flags, the script API's keywords and the defaults are all generated from these dataclasses.

- `CurveOptions`: manifold_bezier.sphere_curve;
- `SurfaceOptions`: manifold_bezier.sphere_surface;
- `OrientationOptions`: manifold_bezier.orientation_surface.

`validate` raises GeometryError for a value that is not one of its choices or outside its limits; `make` builds
options from keyword arguments (TypeError for an unknown one). Importing this module does not import bpy: the search
callbacks of the name options import it when Blender calls them.
"""

from dataclasses import dataclass

from .. import options
from ..options import option
from .read import GeometryError
from .spline_method import AUTO_MAX_POINTS


# --- search callbacks of the name options (called by Blender only) ---------------------------------------------------
def _matching(names, text):
    text = text.lower()
    return [name for name in names if text in name.lower()]


def object_names(types=None):
    """A search callback listing the objects (of the given types, e.g. {'MESH'}) whose name contains the text."""
    def search(_self, _context, text):
        import bpy

        return _matching([o.name for o in bpy.data.objects if types is None or o.type in types], text)

    return search


def source_names(_self, _context, text):
    """Search callback: the meshes and the collections."""
    import bpy

    return _matching([o.name for o in bpy.data.objects if o.type == 'MESH'] + [c.name for c in bpy.data.collections],
                     text)


def collection_names(_self, _context, text):
    """Search callback: the collections."""
    import bpy

    return _matching([c.name for c in bpy.data.collections], text)


# --- options shared by several tasks ----------------------------------------------------------------------------------
def _sphere():
    return option("", "Sphere", "The sphere mesh object (empty: the active object)", search=object_names({'MESH'}))


def _sphere_tolerance():
    return option(0.01, "Sphere Tolerance", "How far (relative to the radius) the sphere's vertices may be off the "
                  "best-fit sphere", min=1e-7, max=0.5, precision=4)


def _prefix():
    return option("", "Name Prefix", "Only objects named <prefix>_i_j (empty: any prefix)")


def _use_modifiers():
    return option(True, "Use Modifiers", "Read the meshes (the sphere, the points, the grid) with their modifiers, "
                  "as they are displayed; off: their original vertices")


def _offset(description):
    return option(0.0, "Offset", description, soft_min=-1.0, soft_max=1.0, precision=4, subtype='DISTANCE',
                  unit='LENGTH')


def _live():
    return option(False, "Live", "Keep the result in sync: update it whenever its inputs move or are edited (turn "
                  "it off on the result in the sidebar)")


CONTROLS = (
    ('NATURAL', "Natural", "Tensorized natural cubic spline (on R³ the natural bicubic spline)"),
    ('OPTIMAL', "Optimal", "Control points minimizing the bending energy (Absil et al.); slower"),
)
SURFACE_EVALUATIONS = (
    ('KARCHER', "Karcher Mean", "Weighted geodesic average of the control points (C¹, the paper's eq. (5))"),
    ('TENSOR', "Tensor", "One-parameter family of geodesic De Casteljau curves (C¹)"),
)


def _control():
    return option('NATURAL', "Control Points", "", choices=CONTROLS)


def _surface_evaluation():
    return option('KARCHER', "Evaluation", "", choices=SURFACE_EVALUATIONS)


# --- the three tasks --------------------------------------------------------------------------------------------------
@dataclass
class CurveOptions:
    """manifold_bezier.sphere_curve: a C¹ spline curve on a sphere through points."""

    sphere: str = _sphere()
    source: str = option(
        "", "Points", "A mesh (its selected vertices, all if none is selected; the sphere itself: its selected "
        "vertices) or a collection (its objects' locations); empty: the other selected objects, or the sphere's "
        "selected vertices if no other object is selected", search=source_names)
    source_type: str = option('AUTO', "Point Source", "", choices=(
        ('AUTO', "Auto", "One other selected mesh: its vertices; other selected objects: their locations; none: "
         "the sphere's own selected vertices"),
        ('VERTICES', "Vertices", "The selected vertices of the other selected mesh (or of the sphere, if no other "
         "object is selected)"),
        ('OBJECTS', "Objects", "The locations of the other selected objects"),
    ))
    order: str = option('NAME', "Order", "", choices=(
        ('NAME', "Name / Index", "Objects sorted by name, vertices in index order"),
        ('SELECTION', "Selection", "Vertices in the order they were selected in Edit mode (not for objects)"),
        ('TIME', "Time", "Sorted by the time property"),
    ))
    time_property: str = option(
        "", "Time Property", "Custom property of the point objects (or vertex attribute of the mesh) holding each "
        "point's time; empty: uniform times 0, 1, 2, ...")
    use_modifiers: bool = _use_modifiers()
    closed: bool = option(False, "Closed", "Close the loop (the first point is repeated at the end)")
    curve_type: str = option('POLY', "Curve Type", "", choices=(
        ('POLY', "Poly", "A polyline of spline samples, exactly on the sphere"),
        ('BEZIER', "Bézier", "Short Bézier pieces with free handles from the spline's velocity, within the "
         "tolerance of the sphere (editable handles)"),
    ))
    resolution: int = option(16, "Resolution", "Poly: samples per spline segment; Bézier: display resolution per "
                             "piece", min=1, soft_max=128, max=4096)
    tolerance: float = option(1e-4, "Bézier Tolerance", "Bézier pieces stay within this distance of the spline on "
                              "the sphere, relative to the radius", min=1e-9, max=0.1, precision=6)
    bevel_depth: float = option(0.01, "Thickness", "Bevel depth of the curve relative to the sphere radius (0: a "
                                "bare curve)", min=0.0, soft_max=0.1, precision=4)
    offset: float = _offset("Distance of the curve above the sphere, in scene units: it lies on the sphere of "
                            "radius + offset (e.g. its thickness, so that a tube sits on the sphere); negative: below")
    smoothing: float = option(0.0, "Smoothing", "0: interpolate the points; > 0: smoothing spline near them (λ, in "
                              "time units cubed)", min=0.0, soft_max=10.0)
    evaluation: str = option('CASTELJAU', "Evaluation", "", choices=(
        ('CASTELJAU', "De Casteljau", "Geodesic De Casteljau"),
        ('KARCHER', "Karcher Mean", "Bernstein-weighted geodesic average"),
        ('BLENDED', "Blended", "Blend of the tangent-space cubics at the segment ends"),
    ))
    spline: str = option('AUTO', "Spline", "", choices=(
        ('AUTO', "Auto", f"Optimal where it is fast: an open curve through at most {AUTO_MAX_POINTS} points, with "
         "Smoothing 0 and De Casteljau evaluation; Natural otherwise"),
        ('NATURAL', "Natural", "The natural spline: fast at any size, within a fraction of a percent of the least "
         "acceleration on dense or gentle points"),
        ('OPTIMAL', "Optimal", "The exact least mean square acceleration (De Casteljau evaluation only); iterative, "
         "much slower on many points"),
    ))
    sphere_tolerance: float = _sphere_tolerance()
    live: bool = _live()


@dataclass
class SurfaceOptions:
    """manifold_bezier.sphere_surface: a C¹ Bézier surface mesh through a grid, on a sphere or in R³."""

    space: str = option('SPHERE', "Space", "", choices=(
        ('SPHERE', "Sphere", "The surface lies on a sphere object (S²)"),
        ('EUCLIDEAN', "Space (R³)", "The surface is a Euclidean bicubic spline surface in space"),
    ))
    sphere: str = _sphere()
    grid: str = option("", "Grid", "A grid mesh (quads forming an m × n lattice) or a collection of objects named "
                       "like P_i_j; empty: the selection", search=source_names)
    prefix: str = _prefix()
    use_modifiers: bool = _use_modifiers()
    samples: int = option(8, "Samples per Patch", "Vertices per patch side", min=1, soft_max=64, max=512)
    control: str = _control()
    evaluation: str = _surface_evaluation()
    offset: float = _offset("Distance of the surface above the sphere, in scene units: it lies on the sphere of "
                            "radius + offset (in space: moved along its normals); negative: below")
    control_net: bool = option(False, "Control Net", "Also write the control points as a mesh of edges")
    sphere_tolerance: float = _sphere_tolerance()
    live: bool = _live()


@dataclass
class OrientationOptions:
    """manifold_bezier.orientation_surface: instances following C¹ surfaces through a grid of orientations."""

    grid: str = option("", "Grid", "A collection of objects named like P_i_j; empty: the selected objects",
                       search=collection_names)
    prefix: str = _prefix()
    instance: str = option("", "Instance", "The object instanced at every sample (empty: the active object if it "
                           "is not in the grid, else the first grid object if it is a mesh, else a marker arrow)",
                           search=object_names())
    samples: int = option(4, "Samples per Patch", "Instances per patch side", min=1, soft_max=32, max=256)
    scale: float = option(1.0, "Instance Scale", "", min=0.0, soft_max=10.0)
    control: str = _control()
    evaluation: str = _surface_evaluation()
    live: bool = _live()


#: Each task's options, by task name.
TASK_OPTIONS = {"sphere_curve": CurveOptions, "sphere_surface": SurfaceOptions,
                "orientation_surface": OrientationOptions}

#: The options naming the inputs (objects, collections), which a result links to by identity instead (links.py).
INPUT_OPTIONS = frozenset({"sphere", "source", "grid", "instance"})


# --- building and checking options ------------------------------------------------------------------------------------
def make(cls, values, *, what):
    """Options of class `cls` from keyword `values` (choices case-insensitive); TypeError naming an unknown one."""
    specs = {spec.name: spec for spec in options.specs(cls)}
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise TypeError(f"{what}: unknown options {', '.join(unknown)} (known: {', '.join(sorted(specs))})")
    values = {name: value.upper() if specs[name].option.choices and isinstance(value, str) else value
              for name, value in values.items()}
    return cls(**values)


def stored(values):
    """The options of a run as its result keeps them (links.py): a JSON-ready dict without the options naming the
    inputs, which the result links to by identity instead."""
    return {spec.name: getattr(values, spec.name) for spec in options.specs(values)
            if spec.name not in INPUT_OPTIONS}


def restored(cls, values):
    """Options of class `cls` from a stored dict; options a later or earlier version does not know are dropped,
    missing ones keep their defaults."""
    known = {spec.name for spec in options.specs(cls)} - INPUT_OPTIONS
    return make(cls, {name: value for name, value in values.items() if name in known}, what=cls.__name__)


def validate(values):
    """GeometryError naming the option whose value is not one of its choices, of the wrong type, or outside its
    limits."""
    for spec in options.specs(values):
        value = getattr(values, spec.name)
        if spec.option.choices and value not in spec.option.identifiers:
            raise GeometryError(f"unknown {spec.option.label.lower()} {value!r} "
                                f"({', '.join(spec.option.identifiers)})")
    try:
        options.check(values)
    except ValueError as exc:
        raise GeometryError(str(exc)) from None
