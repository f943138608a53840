"""The unit sphere S² ⊂ R³ (points are unit 3-vectors, tangents are ambient vectors orthogonal to the point)."""

import numpy as np

from . import sphere_geometry as sg
from .manifold import Manifold, norm


class Sphere(Manifold):
    """The unit 2-sphere with the round metric (curvature 1, injectivity radius π)."""

    point_dim = tangent_dim = 3
    injectivity_radius = np.pi

    def __repr__(self):
        return "Sphere()"

    def exp(self, p, v):
        return sg.exp(p, v)

    def log(self, p, q):
        return sg.log(p, q)

    def dist(self, p, q):
        return sg.dist(p, q)

    def geodesic(self, p, q, t):
        return sg.slerp(p, q, np.asarray(t, dtype=float))

    def geodesic_prepare(self, p, q):
        return (p,) + sg.great_circle(p, q)

    def geodesic_prepared(self, prepared, t):
        return sg.along(*prepared, np.asarray(t, dtype=float))

    def transport_matrix(self, p, q):
        return sg.rotation_taking(p, *sg.great_circle(p, q))

    def transport_matrix_back(self, p, q, v):
        theta = norm(v)
        u = v / np.where(theta > 0.0, theta, 1.0)[..., None]
        return np.swapaxes(sg.rotation_taking(p, u, theta), -1, -2)

    def geodesic_jvp(self, p, dp, q, dq, t, dt):
        return sg.slerp_jvp(p, dp, q, dq, t, dt)

    def exp_jvp(self, p, v, dv):
        return sg.exp_jvp(p, v, dv)

    def weighted_log_sum(self, x, points, weights):
        return sg.weighted_log_sum(x, points, weights)

    def mean_velocity(self, x, points, weights, dweights):
        return sg.weighted_mean_velocity(x, points, weights, dweights)

    def distance_from_manifold(self, points):
        return np.abs(norm(points) - 1.0)

    def project(self, points):
        return points / norm(points, keepdims=True)
