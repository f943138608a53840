"""Unit-quaternion arithmetic, (w, x, y, z) order, vectorized over leading axes.

Rotation vectors (axis * angle, radians) are the tangent coordinates of SO(3) used throughout the core.
"""

import numpy as np

from .manifold import norm

# Below this angle the series forms are used: they are exact to double precision there
# (the next term is ~ angle**4 / 3840 relative).
_SMALL_ANGLE = 1e-4


def multiply(p, q):
    """Hamilton product p ⊗ q of (..., 4) arrays."""
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        (
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ),
        axis=-1,
    )


def conjugate_multiply(p, q):
    """p* ⊗ q (the rotation from p to q in p's body frame) without forming p*."""
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        (
            pw * qw + px * qx + py * qy + pz * qz,
            pw * qx - px * qw - py * qz + pz * qy,
            pw * qy + px * qz - py * qw - pz * qx,
            pw * qz - px * qy + py * qx - pz * qw,
        ),
        axis=-1,
    )


def from_rotvec(omega):
    """Exp: rotation vector (..., 3) -> unit quaternion (..., 4)."""
    omega = np.asarray(omega, dtype=float)
    theta = norm(omega)
    half = 0.5 * theta
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    # sin(θ/2)/θ, with its series 1/2 - θ²/48 near zero.
    scale = np.where(small, 0.5 - theta * theta / 48.0, np.sin(half) / safe)
    return np.concatenate((np.cos(half)[..., None], scale[..., None] * omega), axis=-1)


def to_rotvec(q):
    """Log: unit quaternion (..., 4) -> rotation vector (..., 3) of angle in [0, π].

    q and -q give the same rotation vector (the sign is folded to w >= 0)."""
    q = np.asarray(q, dtype=float)
    sign = np.where(q[..., :1] < 0.0, -1.0, 1.0)
    w = sign[..., 0] * q[..., 0]
    v = sign * q[..., 1:]
    s = norm(v)
    phi = np.arctan2(s, w)  # half angle in [0, π/2]
    # 2φ/s is accurate for every s > 0 (atan2 and the norm are); at s = 0 its limit is 2/w.
    zero = s == 0.0
    scale = np.where(zero, 2.0 / np.where(zero, w, 1.0), 2.0 * phi / np.where(zero, 1.0, s))
    return scale[..., None] * v


def rotate(q, x):
    """Rotate vectors x (..., 3) by unit quaternions q (..., 4)."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, x)
    return x + w * t + np.cross(u, t)


def _rodrigues_coefficients(omega):
    """θ², a = sin θ / θ, b = (1 - cos θ) / θ² and c = cos θ of rotation vectors (..., 3), each (...,)."""
    t2 = np.einsum("...i,...i->...", omega, omega)
    theta = np.sqrt(t2)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(theta) / safe)
    # (1 - cos θ)/θ² written as 2 (sin(θ/2)/θ)² to avoid the cancellation in 1 - cos θ.
    half_sinc = np.where(small, 0.5 - t2 / 48.0, np.sin(0.5 * theta) / safe)
    b = 2.0 * half_sinc * half_sinc
    return a, b, 1.0 - b * t2


def rotate_by_rotvec(omega, x):
    """Rotate vectors x (..., 3) by the rotation vectors omega (..., 3): c x + a ω × x + b (ω·x) ω (Rodrigues)."""
    omega = np.asarray(omega, dtype=float)
    a, b, c = _rodrigues_coefficients(omega)
    wx, wy, wz = np.moveaxis(omega, -1, 0)
    xx, xy, xz = np.moveaxis(np.asarray(x, dtype=float), -1, 0)
    along = b * (wx * xx + wy * xy + wz * xz)
    return np.stack(
        (
            c * xx + a * (wy * xz - wz * xy) + along * wx,
            c * xy + a * (wz * xx - wx * xz) + along * wy,
            c * xz + a * (wx * xy - wy * xx) + along * wz,
        ),
        axis=-1,
    )


def rotvec_to_matrix(omega):
    """Rodrigues: rotation vector (..., 3) -> rotation matrix (..., 3, 3), as R = c I + a [ω]× + b ω ωᵀ with
    a = sin θ / θ, b = (1 - cos θ) / θ² and c = cos θ (= 1 - b θ²)."""
    omega = np.asarray(omega, dtype=float)
    a, b, c = _rodrigues_coefficients(omega)
    bw = b[..., None] * omega
    out = bw[..., :, None] * omega[..., None, :]
    aw = a[..., None] * omega
    ax, ay, az = np.moveaxis(aw, -1, 0)
    out[..., 0, 0] += c
    out[..., 1, 1] += c
    out[..., 2, 2] += c
    out[..., 0, 1] -= az
    out[..., 1, 0] += az
    out[..., 0, 2] += ay
    out[..., 2, 0] -= ay
    out[..., 1, 2] -= ax
    out[..., 2, 1] += ax
    return out


def sign_continuous(q):
    """Flip signs along axis -2 so that consecutive quaternions have non-negative dot products."""
    q = np.asarray(q, dtype=float)
    if q.shape[-2] < 2:
        return q.copy()
    dots = np.einsum("...i,...i->...", q[..., 1:, :], q[..., :-1, :])
    flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=-1)
    signs = np.concatenate((np.ones(flips.shape[:-1] + (1,)), flips), axis=-1)
    return q * signs[..., None]
