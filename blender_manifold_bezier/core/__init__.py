"""Manifold Bézier core: C¹ piecewise-cubic Bézier splines on R^d, S² and SO(3), in pure numpy (no bpy).

    from blender_manifold_bezier.core import Euclidean, Sphere, SO3, bezier, interpolate, fit, interpolate_surface
"""

from .bezier import bezier, weighted_mean
from .energy import acceleration_energy, midpoint_acceleration
from .manifold import Euclidean, Manifold, ManifoldError
from .sphere import Sphere
from .so3 import SO3
from .smoothing import fit
from .spline import BezierSpline, interpolate
from .surface import BezierSurface, bezier_patch, interpolate_surface

__all__ = [
    "BezierSpline",
    "BezierSurface",
    "Euclidean",
    "Manifold",
    "ManifoldError",
    "SO3",
    "Sphere",
    "acceleration_energy",
    "bezier",
    "bezier_patch",
    "fit",
    "interpolate",
    "interpolate_surface",
    "midpoint_acceleration",
    "weighted_mean",
]
