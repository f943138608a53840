"""method="optimal": the spline of the velocity form that minimizes the mean square acceleration exactly.

The family is the one of `spline.from_velocities`: nodes p_i, node velocities v_i, b_i± = exp_{p_i}(±Δ v_i / 3),
geodesic De Casteljau segments in real time. Interpolation minimizes E = ∫‖D²γ/dt²‖² dt over the velocities (the
nodes are the data); smoothing minimizes Φ = Σ w_i d²(p_i, d_i) + lam·E over the nodes and the velocities. E is
the true energy of the evaluated curve (`energy`, Gauss–Legendre per segment). On R^d the natural and smoothing
splines are these minimizers already; on S² and SO(3) they are the start.

The variables live in one fixed chart around the start (p̂, v̂): node i is exp_{p̂_i}(ξ_i) and its velocity the
parallel transport of u_i ∈ T_{p̂_i} along that geodesic (interpolation: ξ = 0). In the chart the objective is a
smooth function on a vector space, minimized by L-BFGS whose initial inverse Hessian is the inverse of the Euclidean
problem's Hessian in the developed tangent space (the natural / smoothing-spline matrix, block-tridiagonal, one
banded solve per iteration, shared by the tracks and the components). That matrix differs from the true Hessian by
curvature terms of the order of (segment angle)², so the iteration converges in a few steps on dense data.

Derivatives: every segment term depends on its two nodes only, so perturbing the even nodes, then the odd ones,
along each tangent axis gives every partial derivative from 2·T (interpolation) or 4·T (smoothing) evaluations of
the segment terms. They are taken by the complex step (f(x + ih e)/h, imaginary part; exact to rounding, no
difference quotient), the energy being written in analytic operations only. Cost per iteration O(n).
"""

import warnings

import numpy as np

from . import energy, hermite, threads
from . import quaternion as quat
from .banded import solve_block_tridiagonal
from .development import develop, transport_frames, undevelop
from .manifold import norm

#: the complex step: far below rounding, so f(x + ih e) = f(x) + ih f'(x) e to the last bit.
COMPLEX_STEP = 1e-30
#: L-BFGS memory (pairs of steps and gradient changes).
MEMORY = 8
#: a track stops when its L-BFGS decrement −g·d (≈ twice the remaining decrease of Φ) is below TOLERANCE · Φ: the
#: relative gradient is then about √TOLERANCE.
TOLERANCE = 1e-26
MAX_ITERATIONS = 200
#: iterations without a tenfold fall of the decrement after which a track with a decrement below √TOLERANCE · Φ
#: (or below the rounding level of Φ) counts as at its rounding floor (data on a geodesic, or not moving: Φ and its
#: gradient are rounding there).
STAGNATION = 3
#: Armijo's sufficient decrease, and the halvings tried before a track is declared at its rounding floor.
ARMIJO = 1e-4
MAX_HALVINGS = 40

#: nodes (tracks × knots) optimized together: the complex steps hold 2·B·T perturbed copies of every array.
TRACK_NODES = 20_000

METHODS = ("natural", "optimal")


def check_method(method):
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def check_evaluation(manifold, evaluation):
    if evaluation != "casteljau" and not manifold.is_flat:
        raise ValueError(f"method='optimal' minimizes the energy of the De Casteljau curve: evaluation must be "
                         f"'casteljau', got {evaluation!r}")


class Problem:
    """The objective in the chart around a start: tracks (m,), n nodes; variables x (m, n, B, T), B = 1
    (interpolation: u) or 2 (smoothing: ξ, u).

    manifold: Sphere or SO3; times (n,); nodes (m, n, d) and velocities (m, n, T): the start, in the manifold's
    coordinates; data (m, n, d) and lam, weights (n,) for smoothing."""

    def __init__(self, manifold, times, nodes, velocities, data=None, lam=1.0, weights=None):
        self.manifold = manifold
        self.model = energy.SphereModel(manifold)
        self.spacing = np.diff(times)
        self.base = self.model.aligned(nodes)
        self.start_velocities = velocities
        self.smoothing = data is not None
        self.lam = float(lam) if self.smoothing else 1.0
        if self.smoothing:
            # Each data point as the representative nearest its node (SO(3): q ~ −q).
            sign = np.where(np.sum(self.base * data, axis=-1, keepdims=True) < 0.0, -1.0, 1.0) \
                if self.model.quaternions else 1.0
            self.data = sign * data
            self.weights = np.ones(len(times)) if weights is None else np.asarray(weights, dtype=float)
            self.pinned = np.isinf(self.weights)
            self.data_weights = np.where(self.pinned, 0.0, self.weights)
        self.frames = transport_frames(manifold, self.base)
        self.blocks = 2 if self.smoothing else 1
        self.directions = self.model.directions(self.base)  # (m, n, T, T)
        self.system = self._euclidean_system()
        # The stopping rule measures Φ against at least 1e-6 of the energy scale Σ |v|²/Δ (on a geodesic Φ is pure
        # rounding, about 1e3 ε² of that scale).
        self.floor = 1e-6 * self.lam * np.sum(np.sum(velocities[..., :-1, :] ** 2, axis=-1) / self.spacing, axis=-1)
        # The rounding level of Φ and of the decrement where nothing moves (points rounded to ε on the unit sphere
        # give accelerations rounded to about ε/Δ²): 1e6 ε² Σ 1/Δ³.
        self.noise = 1e6 * np.finfo(float).eps ** 2 * self.lam * np.sum(1.0 / self.spacing**3)
        legs = energy.longest_leg(self._control_points(*self.curve(self.start())))
        self.nodes = energy.quadrature_nodes(1.25 * legs)  # room for the iterates to move

    def start(self):
        x = np.zeros(self.base.shape[:-1] + (self.blocks, self.manifold.tangent_dim))
        x[..., -1, :] = self.start_velocities
        return x

    # --- the curve and the objective -------------------------------------------------------------------------
    def curve(self, x, tracks=slice(None)):
        """Ambient nodes and ambient velocities (..., n, D) of variables x (real or complex)."""
        base = self.base[tracks]
        velocity = self.model.ambient_tangent(base, x[..., -1, :])
        if not self.smoothing:
            return base, velocity
        offset = self.model.ambient_tangent(base, x[..., 0, :])
        return energy.sphere_exp(base, offset), energy.sphere_transport(base, offset, velocity)

    def _control_points(self, nodes, velocities):
        nodes = np.broadcast_to(nodes, velocities.shape)
        third = (self.spacing / 3.0)[:, None]
        b_plus = energy.sphere_exp(nodes[..., :-1, :], third * velocities[..., :-1, :])
        b_minus = energy.sphere_exp(nodes[..., 1:, :], -third * velocities[..., 1:, :])
        return np.stack((nodes[..., :-1, :], b_plus, b_minus, nodes[..., 1:, :]), axis=-2)

    def terms(self, x, tracks=slice(None)):
        """Segment terms lam·E_i (..., n-1) and data terms w_i d²(p_i, d_i) (..., n) (None when interpolating)."""
        nodes, velocities = self.curve(x, tracks)
        cps = self._control_points(nodes, velocities)
        segments = (self.lam * self.model.scale) * energy.sphere_segment_energies(cps, self.spacing, self.nodes)
        if not self.smoothing:
            return segments, None
        data = np.broadcast_to(self.data[tracks], nodes.shape)
        return segments, self.data_weights * self.model.scale * energy.chord_squared_angle(nodes, data)

    def value(self, x, tracks=slice(None)):
        """Φ per track (...)."""
        with np.errstate(all="ignore"):
            segments, data = self.terms(x, tracks)
            total = np.sum(segments, axis=-1) + (0.0 if data is None else np.sum(data, axis=-1))
        return np.where(np.isfinite(total), total, np.inf)

    def gradient(self, x, tracks=slice(None)):
        """(Φ, ∂Φ/∂x) per track, the derivatives by the complex step: for each parity of nodes, block and tangent
        axis (one batch of perturbed copies of x, evaluated at once), the nodes of that parity move along that
        axis, so that each segment term sees one moving node."""
        n, blocks, t = x.shape[-3:]
        directions = self.directions[tracks]  # (m, n, T, T)
        parity = np.arange(n) % 2
        steps = np.zeros((2, blocks, t) + x.shape, dtype=complex)
        for side in (0, 1):
            moving = parity == side
            for block in range(blocks):
                for axis in range(t):
                    steps[side, block, axis][:, moving, block, :] = 1j * COMPLEX_STEP * directions[:, moving, axis]
        segments, data = self.terms(x + steps, tracks)  # (2, B, T, m, n-1), (2, B, T, m, n)
        moved = np.zeros(segments.shape[:-1] + (n,))
        moved[..., :-1] += segments.imag
        moved[..., 1:] += segments.imag
        value = np.sum(segments[0, 0, 0].real, axis=-1)
        if data is not None:
            moved += data.imag
            value = value + np.sum(data[0, 0, 0].real, axis=-1)
        # Node j's derivatives are in the copies where its parity moved.
        grad = np.where(parity == 0, moved[0], moved[1]) / COMPLEX_STEP  # (B, T, m, n)
        grad = np.moveaxis(grad, (0, 1), (-2, -1))  # (m, n, B, T)
        if self.smoothing and self.pinned.any():
            grad[..., self.pinned, 0, :] = 0.0
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(value)
        value = np.where(bad, np.inf, value)
        return value, grad

    # --- the Euclidean preconditioner ------------------------------------------------------------------------
    def _euclidean_system(self):
        """The Hessian of the developed Euclidean problem, 2 (W + lam ΣK_i) on node blocks (e_i, m_i) (smoothing:
        `hermite`'s normal matrix, which it divides by lam when lam > 1) or 2 ΣK_i on the slopes (interpolation), as
        block-tridiagonal (lower, diag, upper)."""
        if self.smoothing:
            _, system = hermite._smoothing_system(self.spacing, self.lam, self.weights)
            return tuple(2.0 * max(self.lam, 1.0) * part for part in system)
        k = 2.0 * hermite.segment_stiffness(self.spacing)[:, 1::2, 1::2]  # (n-1, 2, 2) on (m0, m1)
        n = len(self.spacing) + 1
        diag, lower, upper = (np.zeros((n, 1, 1)) for _ in range(3))
        diag[:-1, 0, 0] += k[:, 0, 0]
        diag[1:, 0, 0] += k[:, 1, 1]
        upper[:-1, 0, 0] = k[:, 0, 1]
        lower[1:, 0, 0] = k[:, 1, 0]
        return lower, diag, upper

    def precondition(self, g, tracks=slice(None)):
        """H⁻¹ g for gradients g (m', n, B, T): developed, solved per component, carried back."""
        frames = self.frames[tracks]
        developed = develop(frames[..., None, :, :], g)  # (m', n, B, T)
        m, n, b, t = g.shape
        rhs = developed.transpose(1, 2, 0, 3).reshape(n, b, m * t)
        solved = solve_block_tridiagonal(*self.system, rhs).reshape(n, b, m, t).transpose(2, 0, 1, 3)
        return undevelop(frames[..., None, :, :], solved)

    # --- back to the manifold --------------------------------------------------------------------------------
    def result(self, x):
        """Nodes (m, n, d) and velocities (m, n, T) in the manifold's coordinates."""
        nodes, velocities = self.curve(x)
        nodes = nodes / norm(nodes, keepdims=True)
        if self.model.quaternions:
            return nodes, 2.0 * quat.conjugate_multiply(nodes, velocities)[..., 1:]
        return nodes, velocities - np.sum(velocities * nodes, axis=-1, keepdims=True) * nodes


def _dot(a, b):
    """Per-track dot products of (m, n, B, T) arrays."""
    return np.einsum("mnbt,mnbt->m", a, b)


def minimize(problem):
    """L-BFGS in the chart, preconditioned by the Euclidean system; all tracks at once, each with its own steps.
    Returns (x, info) with info: iterations (the largest over the tracks), converged (per track), decrement."""
    x = problem.start()
    m = len(x)
    value, grad = problem.gradient(x)
    steps, changes = [], []  # L-BFGS pairs, all tracks (finished ones contribute zeros)
    active = np.ones(m, dtype=bool)
    converged = np.zeros(m, dtype=bool)
    decrement = best = np.full(m, np.inf)
    since = np.zeros(m, dtype=int)
    iterations = 0
    for iterations in range(MAX_ITERATIONS + 1):
        direction = -_two_loop(problem, grad, steps, changes)
        decrement = np.where(active, -_dot(grad, direction), decrement)
        # Rounding floor: the decrement has not fallen tenfold in STAGNATION iterations, yet is already small.
        improved = decrement < 0.1 * best
        best = np.where(improved, decrement, best)
        since = np.where(improved, 0, since + 1)
        floor = (since >= STAGNATION) & (decrement <= np.sqrt(TOLERANCE) * (value + problem.floor) + problem.noise)
        done = active & ((decrement <= TOLERANCE * (value + problem.floor)) | floor)
        converged |= done
        active &= ~done
        if not active.any() or iterations == MAX_ITERATIONS:
            break
        index = np.flatnonzero(active)
        trial_x, trial_value, trial_grad, ok = _line_search(problem, x[index], value[index], grad[index],
                                                            direction[index], decrement[index], index)
        step = np.zeros_like(x)
        change = np.zeros_like(x)
        step[index] = trial_x - x[index]
        change[index] = trial_grad - grad[index]
        x[index], value[index], grad[index] = trial_x, trial_value, trial_grad
        # A track whose line search found no decrease is at its rounding floor.
        stalled = index[~ok]
        converged[stalled] = (decrement[stalled] <= np.sqrt(TOLERANCE) * (value[stalled] + problem.floor[stalled])
                              + problem.noise)
        active[stalled] = False
        steps.append(step)
        changes.append(change)
        if len(steps) > MEMORY:
            steps.pop(0)
            changes.pop(0)
    if not converged.all():
        warnings.warn(f"method='optimal': {np.count_nonzero(~converged)} track(s) did not converge in "
                      f"{iterations} iterations", RuntimeWarning, stacklevel=3)
    return x, {"iterations": iterations, "converged": converged, "decrement": decrement / value}


def _two_loop(problem, grad, steps, changes):
    q = grad.copy()
    rhos, alphas = [], []
    for s, y in zip(reversed(steps), reversed(changes)):
        sy = _dot(s, y)
        rho = np.where(sy > 0.0, 1.0 / np.where(sy > 0.0, sy, 1.0), 0.0)
        alpha = rho * _dot(s, q)
        q -= alpha[:, None, None, None] * y
        rhos.append(rho)
        alphas.append(alpha)
    r = problem.precondition(q)
    for (s, y), rho, alpha in zip(zip(steps, changes), reversed(rhos), reversed(alphas)):
        beta = rho * _dot(y, r)
        r += (alpha - beta)[:, None, None, None] * s
    return r


def _line_search(problem, x, value, grad, direction, decrement, tracks):
    """Backtracking from the full step, per track; the accepted point's value and gradient (one complex-step
    evaluation at the full step, which most iterations accept)."""
    alpha = np.ones(len(x))
    ok = np.zeros(len(x), dtype=bool)
    new_x = x.copy()
    new_value = value.copy()
    new_grad = grad.copy()
    slack = 4.0 * np.finfo(float).eps * (np.abs(value) + problem.floor[tracks])
    trial = x + direction
    trial_value, trial_grad = problem.gradient(trial, tracks)
    good = np.isfinite(trial_value) & (trial_value <= value - ARMIJO * decrement + slack)
    new_x[good], new_value[good], new_grad[good] = trial[good], trial_value[good], trial_grad[good]
    ok |= good
    for _ in range(MAX_HALVINGS):
        todo = np.flatnonzero(~ok)
        if not len(todo):
            break
        alpha[todo] *= 0.5
        trial = x[todo] + alpha[todo, None, None, None] * direction[todo]
        trial_value = problem.value(trial, tracks[todo])
        good = trial_value <= value[todo] - ARMIJO * alpha[todo] * decrement[todo] + slack[todo]
        accepted = todo[good]
        if len(accepted):
            new_x[accepted] = trial[good]
            new_value[accepted], new_grad[accepted] = problem.gradient(trial[good], tracks[accepted])
            ok[accepted] = True
    return new_x, new_value, new_grad, ok


# --- the constructions -------------------------------------------------------------------------------------------
def optimize(manifold, times, nodes, velocities, data=None, lam=1.0, weights=None):
    """The optimal nodes and velocities (..., n, ·) from a start (the natural or smoothing spline's), and the
    iteration info of `minimize` (iterations: the most any block of tracks took); data (..., n, d): the points
    being smoothed (None: interpolation). Tracks are optimized in blocks of about TRACK_NODES nodes (the complex
    steps multiply the memory), on worker threads."""
    lead, n = nodes.shape[:-2], nodes.shape[-2]

    def flat(a):
        return None if a is None else a.reshape((-1, n, a.shape[-1]))

    nodes, velocities, data = flat(nodes), flat(velocities), flat(data)

    def job(block):
        problem = Problem(manifold, times, nodes[block], velocities[block], None if data is None else data[block],
                          lam, weights)
        x, info = minimize(problem)
        return problem.result(x) + (info,)

    per_block = max(1, TRACK_NODES // n)
    results = threads.run(job, [slice(k, k + per_block) for k in range(0, len(nodes), per_block)])
    nodes, velocities = (np.concatenate([r[j] for r in results]) for j in (0, 1))
    info = {"iterations": max(r[2]["iterations"] for r in results),
            "converged": np.concatenate([r[2]["converged"] for r in results]),
            "decrement": np.concatenate([r[2]["decrement"] for r in results])}
    return nodes.reshape(lead + nodes.shape[-2:]), velocities.reshape(lead + velocities.shape[-2:]), info


def start_of(spline):
    """Nodes (..., n, d) and velocities (..., n, T) of an open spline in velocity form (as `interpolate` and `fit`
    build them)."""
    return np.moveaxis(spline._nodes, 0, -2), spline._velocities
