"""The mean square acceleration ∫‖D²γ/dt²‖² dt of a spline of geodesic De Casteljau cubics, exactly (to rounding),
and its discrete midpoint counterpart.

On a curved space (S², and SO(3) as unit quaternions on S³) every point of a De Casteljau cubic is computed in the
ambient space together with its first two derivatives in the segment parameter s (`Jet`: truncated Taylor
arithmetic, carried level by level through the six geodesics). The covariant acceleration is the part of the
ambient second derivative tangent to the sphere; the segment's integral is a Gauss–Legendre sum. The integrand is
analytic in s, so a few nodes give it to rounding (QUADRATURE_NODES, tested against a much finer rule).

Every formula here is analytic in its inputs (sums of squares instead of norms, series near 0 instead of tests
against 0, no abs or atan2), so the same code evaluated on complex inputs gives exact derivatives by the complex
step: that is how `optimal` differentiates the energy.

SO(3) with the rotation-angle metric is S³ scaled by 2 (the same geodesics and the same connection): a body
rotation vector ω at q is the S³ tangent vector q ⊗ (0, ω/2), and squared lengths are 4× the S³ ones.
"""

import functools

import numpy as np

from . import quaternion as quat
from .so3 import SO3
from .sphere import Sphere

#: Gauss–Legendre nodes per segment, by the longest leg of any control polygon (radians on the unit sphere; SO(3):
#: half the rotation angle). The integrand is analytic in s, its Taylor coefficients decaying like (leg)^k / k!;
#: each count gives the energy to about 1e-14 relative on random control polygons with legs up to its limit
#: (measured against 48 nodes; tested against 80).
QUADRATURE_NODES = ((0.01, 6), (0.05, 8), (0.2, 10), (0.4, 12), (0.8, 16), (np.inf, 24))

#: curve points per vectorized block of the quadrature.
BLOCK = 4096

#: |z| below which the power series are used (they need no division by z).
_SERIES_BELOW = 1.0
_ARCTAN_SERIES_BELOW = 0.1


class Jet:
    """f(s₀ + ε) up to ε²: the Taylor coefficients (f, f', f''/2) at s₀ of a scalar (trailing axis of length 1) or
    a vector (trailing axis d) function of s, for arrays of s₀ at once."""

    __slots__ = ("c0", "c1", "c2")

    def __init__(self, c0, c1, c2):
        self.c0, self.c1, self.c2 = c0, c1, c2

    @classmethod
    def variable(cls, s):
        """The identity s ↦ s at s₀ = s (N, 1)."""
        return cls(s, np.ones_like(s), np.zeros_like(s))

    def __add__(self, other):
        if isinstance(other, Jet):
            return Jet(self.c0 + other.c0, self.c1 + other.c1, self.c2 + other.c2)
        return Jet(self.c0 + other, self.c1, self.c2)

    __radd__ = __add__

    def __sub__(self, other):
        if isinstance(other, Jet):
            return Jet(self.c0 - other.c0, self.c1 - other.c1, self.c2 - other.c2)
        return Jet(self.c0 - other, self.c1, self.c2)

    def __rsub__(self, other):
        return Jet(other - self.c0, -self.c1, -self.c2)

    def __mul__(self, other):
        if isinstance(other, Jet):
            a, b = self, other
            return Jet(a.c0 * b.c0, a.c0 * b.c1 + a.c1 * b.c0, a.c0 * b.c2 + a.c1 * b.c1 + a.c2 * b.c0)
        return Jet(self.c0 * other, self.c1 * other, self.c2 * other)

    __rmul__ = __mul__

    def __truediv__(self, other):
        return self * other.apply(_reciprocal)

    def dot(self, other):
        """The scalar jet of the dot product over the trailing axis."""
        a, b = self, other
        return Jet(_dot(a.c0, b.c0), _dot(a.c0, b.c1) + _dot(a.c1, b.c0),
                   _dot(a.c0, b.c2) + _dot(a.c1, b.c1) + _dot(a.c2, b.c0))

    def apply(self, function):
        """function(self) for an analytic function given as z ↦ (f(z), f'(z), f''(z))."""
        f0, f1, f2 = function(self.c0)
        return Jet(f0, f1 * self.c1, f1 * self.c2 + 0.5 * f2 * self.c1 * self.c1)


def _dot(a, b):
    return np.sum(a * b, axis=-1, keepdims=True)


def _reciprocal(z):
    r = 1.0 / z
    return r, -r * r, 2.0 * r * r * r


def _series(coefficients, z, decay, derivatives=True):
    """Σ a_k z^k (and its first two derivatives), by Horner's rule, truncated after the terms that still matter
    where |a_k| ≤ decay^k (the largest |z| decides)."""
    largest = float(np.max(np.abs(z), initial=0.0)) * decay
    terms = len(coefficients)
    if largest < 1.0:
        terms = min(terms, 4 + int(np.log(1e-18) / np.log(max(largest, 1e-300))))
    value = np.full_like(z, coefficients[terms - 1])
    if not derivatives:
        for k in range(terms - 2, -1, -1):
            value = value * z + coefficients[k]
        return value
    first = second = np.zeros_like(z)
    for k in range(terms - 2, -1, -1):
        second = second * z + 2.0 * first
        first = first * z + value
        value = value * z + coefficients[k]
    return value, first, second


_FACTORIALS = np.cumprod(np.concatenate(([1.0], np.arange(1.0, 40.0))))
_SIN_SERIES = np.array([(-1.0) ** k / _FACTORIALS[2 * k + 1] for k in range(12)])
_COS_SERIES = np.array([(-1.0) ** k / _FACTORIALS[2 * k] for k in range(12)])
_ARCTAN_SERIES = np.array([(-1.0) ** k / (2 * k + 1) for k in range(20)])


def _by_size(z, below, series, closed):
    """series(z) where Re z < below, closed(z) elsewhere (each evaluated only where some z needs it, and on safe
    values elsewhere)."""
    small = np.real(z) < below
    if small.all():
        return series(z)
    if not small.any():
        return closed(z)
    parts = series(np.where(small, z, 0.0)), closed(np.where(small, 2.0 * below, z))
    if isinstance(parts[0], tuple):
        return tuple(np.where(small, a, b) for a, b in zip(*parts))
    return np.where(small, *parts)


def _sinc_closed(z, derivatives=True):
    r = np.sqrt(z)
    s = np.sin(r) / r
    if not derivatives:
        return s
    s1 = (np.cos(r) - s) / (2.0 * z)
    return s, s1, (-0.5 * s - 3.0 * s1) / (2.0 * z)


def sinc_sqrt(z, derivatives=True):
    """S(z) = sin(√z)/√z (entire in z), with its first two derivatives unless derivatives=False."""
    return _by_size(z, _SERIES_BELOW, lambda x: _series(_SIN_SERIES, x, 0.2, derivatives),
                    lambda x: _sinc_closed(x, derivatives))


def cos_sqrt(z, derivatives=True):
    """C(z) = cos(√z) (entire in z), with its first two derivatives (C' = −S/2, C'' = −S'/2) unless
    derivatives=False."""
    value = _by_size(z, _SERIES_BELOW, lambda x: _series(_COS_SERIES, x, 0.5, False), lambda x: np.cos(np.sqrt(x)))
    if not derivatives:
        return value
    s, s1, _ = sinc_sqrt(z)
    return value, -0.5 * s, -0.5 * s1


def _arctan_ratio_closed(z):
    t = np.sqrt(z)
    a = np.arctan(t) / t
    a1 = (1.0 / (1.0 + z) - a) / (2.0 * z)
    return a, a1, (-1.0 / (1.0 + z) ** 2 - 3.0 * a1) / (2.0 * z)


def squared_angle(rho):
    """(2 atan √ρ)², the squared angle θ² of a chord with ρ = tan²(θ/2) = ‖y − x‖² / ‖y + x‖², analytic in ρ,
    and its first two derivatives."""
    a, a1, a2 = _by_size(rho, _ARCTAN_SERIES_BELOW, lambda x: _series(_ARCTAN_SERIES, x, 1.0), _arctan_ratio_closed)
    return 4.0 * rho * a * a, 4.0 * a * a + 8.0 * rho * a * a1, 16.0 * a * a1 + 8.0 * rho * (a1 * a1 + a * a2)


def chord_squared_angle(x, y):
    """d²(x, y) on the unit sphere for ambient points (..., D), analytic (complex-step safe)."""
    u, w = y - x, y + x
    return squared_angle(np.sum(u * u, axis=-1) / np.sum(w * w, axis=-1))[0]


def sphere_exp(p, v):
    """exp_p v = C(‖v‖²) p + S(‖v‖²) v on the unit sphere, ambient and analytic."""
    z = np.sum(v * v, axis=-1, keepdims=True)
    return cos_sqrt(z)[0] * p + sinc_sqrt(z)[0] * v


def sphere_transport(p, xi, v):
    """Parallel transport of v ∈ T_p along t ↦ exp_p(t ξ) to exp_p ξ (ambient, analytic): the component of v along
    ξ turns with the geodesic, the rest is unchanged."""
    z = np.sum(xi * xi, axis=-1, keepdims=True)
    along = np.sum(v * xi, axis=-1, keepdims=True)
    # (cos‖ξ‖ − 1)/‖ξ‖² = −S(‖ξ‖²/4)²/2.
    return v + along * (-0.5 * sinc_sqrt(0.25 * z)[0] ** 2 * xi - sinc_sqrt(z)[0] * p)


def _geodesic(x, y, s):
    """The jet of γ(x(s), y(s); s) = x + A (y − x) + B x, with A = sin(sθ)/sin θ and
    B = 2 sin((1−s)θ/2) sin(sθ/2)/cos(θ/2) = O(θ²) (no cancellation for short chords), θ² = squared_angle."""
    u, w = y - x, y + x
    theta2 = (u.dot(u) / w.dot(w)).apply(squared_angle)
    r = 1.0 - s
    a = s * (s * s * theta2).apply(sinc_sqrt) / theta2.apply(sinc_sqrt)
    quarter = 0.25 * theta2
    b = (s * r * 0.5) * theta2 * (r * r * quarter).apply(sinc_sqrt) * (s * s * quarter).apply(sinc_sqrt) \
        / quarter.apply(cos_sqrt)
    return x + a * u + b * x


def _fixed_geodesic(x, y, s):
    """The jet of γ(x, y; s) for fixed x, y: the same A and B as `_geodesic`, differentiated in closed form
    (A' = C(s²θ²)/S(θ²), A'' = −θ²A, B' = θ²(½ − s) S((½ − s)²θ²)/C(θ²/4), B'' = −θ²(1 + B))."""
    u, w = y - x, y + x
    theta2 = squared_angle(np.sum(u * u, axis=-1, keepdims=True) / np.sum(w * w, axis=-1, keepdims=True))[0]
    r, half = 1.0 - s, 0.5 - s
    inner = s * s * theta2
    sine = 1.0 / sinc_sqrt(theta2, False)
    cosine = 1.0 / cos_sqrt(0.25 * theta2, False)
    a0 = s * sinc_sqrt(inner, False) * sine
    a1 = cos_sqrt(inner, False) * sine
    b0 = 0.5 * s * r * theta2 * sinc_sqrt(0.25 * r * r * theta2, False) * sinc_sqrt(0.25 * inner, False) * cosine
    b1 = theta2 * half * sinc_sqrt(half * half * theta2, False) * cosine
    return Jet(x + a0 * u + b0 * x, a1 * u + b1 * x, -0.5 * theta2 * (a0 * u + (1.0 + b0) * x))


def casteljau_jet(control_points, s):
    """The jet in s of the geodesic De Casteljau cubic on the unit sphere: control points (N, 4, D) in ambient
    coordinates (consecutive ones less than a quarter turn apart), s (N, 1)."""
    cps = control_points
    points = [_fixed_geodesic(cps[:, k, :], cps[:, k + 1, :], s) for k in range(cps.shape[1] - 1)]
    s = Jet.variable(s)
    while len(points) > 1:
        points = [_geodesic(a, b, s) for a, b in zip(points[:-1], points[1:])]
    return points[0]


def _acceleration_density(control_points, s):
    """‖D²β/ds²‖² on the unit sphere at s (N, 1) of the cubics (N, 4, D): the tangential part of the ambient
    second derivative, squared."""
    jet = casteljau_jet(control_points, s)
    point, second = jet.c0, 2.0 * jet.c2
    tangential = second - np.sum(point * second, axis=-1, keepdims=True) * point
    return np.sum(tangential * tangential, axis=-1)


@functools.lru_cache(maxsize=None)
def gauss_legendre(count):
    """Nodes and weights of the count-point Gauss–Legendre rule on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(count)
    return 0.5 * (x + 1.0), 0.5 * w


def quadrature_nodes(leg):
    """The Gauss–Legendre node count for control polygons whose longest leg is `leg` (QUADRATURE_NODES)."""
    return next(nodes for limit, nodes in QUADRATURE_NODES if leg <= limit)


def longest_leg(control_points):
    """The longest leg of the control polygons (..., 4, D) on the unit sphere (radians)."""
    return float(np.sqrt(np.max(chord_squared_angle(control_points[..., :-1, :], control_points[..., 1:, :]).real)))


def sphere_segment_energies(control_points, spacing, nodes):
    """Δ⁻³ ∫₀¹ ‖D²β/ds²‖² ds (the segment's ∫‖D²γ/dt²‖² dt in real time) of cubics (..., 4, D) on the unit
    sphere, with spacing Δ broadcasting against (...)."""
    lead = control_points.shape[:-2]
    cps = control_points.reshape((-1,) + control_points.shape[-2:])
    s, w = gauss_legendre(nodes)
    integral = np.empty(len(cps), dtype=cps.dtype)
    per_block = max(1, BLOCK // nodes)
    for start in range(0, len(cps), per_block):  # blocks that stay in cache
        block = cps[start : start + per_block]
        density = _acceleration_density(np.repeat(block, nodes, axis=0), np.tile(s, len(block))[:, None])
        integral[start : start + per_block] = density.reshape(len(block), nodes) @ w
    return integral.reshape(lead) / np.asarray(spacing) ** 3


class SphereModel:
    """S² or SO(3) seen as the unit sphere S^k ⊂ R^(k+1): ambient points, ambient tangent vectors of the manifold's
    tangent coordinates, and the metric factor (squared lengths of the manifold = scale × those of S^k)."""

    def __init__(self, manifold):
        if isinstance(manifold, SO3):
            self.scale = 4.0
            self.quaternions = True
        elif isinstance(manifold, Sphere):
            self.scale = 1.0
            self.quaternions = False
        else:
            raise ValueError(f"the exact acceleration energy is implemented for Sphere() and SO3(), not {manifold!r}")

    def ambient_tangent(self, p, v):
        """The S^k tangent vector at p of the manifold tangent coordinates v (SO(3): p ⊗ (0, ω/2))."""
        if not self.quaternions:
            return v
        return quat.multiply(p, np.concatenate((np.zeros_like(v[..., :1]), 0.5 * v), axis=-1))

    def directions(self, p):
        """(..., T, T): the tangent coordinates of the unit steps along each coordinate axis, made tangent at p
        (S²: the projections of e_j onto T_p; SO(3): e_j), rows indexed by the axis."""
        eye = np.eye(3)
        if self.quaternions:
            return np.broadcast_to(eye, p.shape[:-1] + (3, 3))
        return eye - p[..., :, None] * p[..., None, :]

    def aligned(self, points):
        """Points with each one's sign chosen nearest the previous one along axis -2 (SO(3): q ~ −q)."""
        return quat.sign_continuous(points) if self.quaternions else points


def acceleration_energy(spline, nodes=None):
    """∫‖D²γ/dt²‖² dt of a spline (De Casteljau evaluation), per track: (...) for a spline of tracks (...).

    R^d: the exact polynomial integral. S² and SO(3) (rotation-angle metric): Gauss–Legendre with `nodes` per
    segment (default: by the longest control-polygon leg, QUADRATURE_NODES) of the covariant acceleration computed
    exactly (module docstring)."""
    if spline.evaluation != "casteljau" and not spline.manifold.is_flat:
        raise ValueError(f"acceleration_energy: implemented for evaluation='casteljau', got {spline.evaluation!r}")
    cps = spline.control_points
    spacing = np.diff(spline.times)
    if spline.manifold.is_flat:
        u = cps[..., 2, :] - 2.0 * cps[..., 1, :] + cps[..., 0, :]
        w = cps[..., 3, :] - 2.0 * cps[..., 2, :] + cps[..., 1, :]
        dots = np.sum(u * u + u * w + w * w, axis=-1)
        return np.sum(12.0 * dots / spacing**3, axis=-1)
    model = SphereModel(spline.manifold)
    cps = model.aligned(cps)
    nodes = quadrature_nodes(longest_leg(cps)) if nodes is None else nodes
    return model.scale * np.sum(sphere_segment_energies(cps, spacing, nodes), axis=-1)


def midpoint_acceleration(spline, samples):
    """The discrete mean square acceleration Δτ⁻³ Σ_k d²(x_k, mid(x_{k−1}, x_{k+1})) of `samples` points x_k of the
    spline equally spaced in real time over its knots (mid: the geodesic midpoint), per track. On R^d each term is
    ¼‖x_{k−1} − 2x_k + x_{k+1}‖², so it tends to ¼∫‖γ''‖² dt as the samples grow (second order in Δτ)."""
    samples = int(samples)
    if samples < 3:
        raise ValueError(f"midpoint_acceleration: need at least 3 samples, got {samples}")
    M = spline.manifold
    tau = np.linspace(spline.times[0], spline.times[-1], samples)
    x = spline(tau)
    mid = M.geodesic(x[..., :-2, :], x[..., 2:, :], 0.5)
    step = tau[1] - tau[0]
    return np.sum(M.dist(x[..., 1:-1, :], mid) ** 2, axis=-1) / step**3
