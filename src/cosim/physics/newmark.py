"""Newmark time integration with a low-rank non-linear interface.

The equations of motion are

    M ẍ + C ẋ + K x = F(t) + U f(y, ẏ, t),      y = Uᵀ x

with constant M, C, K (n × n) and a few interface coordinates y = Uᵀ x
(m ≪ n: here the mesh coordinates and the bearing journal positions). The
interface force f and its tangents ∂f/∂y, ∂f/∂ẏ come from a callback, so the
same integrator serves non-linear bearings, linear bearings and forces given
from outside (an FMU input).

Each step is condensed onto the interface: with A = K + a0 M + a1 C factored
once, x_{n+1} = x_free + G f where G = A⁻¹U, and Newton–Raphson solves the
m-dimensional problem  y = y_free + H f(y),  H = Uᵀ A⁻¹ U.  A step therefore
costs two n × n products plus a few m × m solves, whatever the non-linearity.

The numerics of a step — free response and interface projections of a
diagonal (modal) system, the predictor, one Newton correction with its
convergence test and the final update — are small compiled kernels
(:mod:`cosim.physics._jit`). :meth:`CondensedNewmark.step` drives them from
Python around an arbitrary force callback; a caller whose interface force is
itself a compiled kernel (the gear–shaft structure,
:mod:`cosim.physics.dynamics`) runs the same kernels in one compiled loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from cosim.errors import BearingContactError, ConvergenceError, CosimError
from cosim.physics._jit import njit

#: Halvings of a Newton step whose iterate left a bearing's film model (ε ≥ 1).
MAX_BACKTRACKS = 30

# f(y, ẏ, t) -> (f, df/dy, df/dẏ); shapes (m,), (m, m), (m, m).
InterfaceForce = Callable[
    [np.ndarray, np.ndarray, float], tuple[np.ndarray, np.ndarray, np.ndarray]
]


# --------------------------------------------------------------------------
# compiled kernels (one implementation, shared by every caller)
# --------------------------------------------------------------------------

#: keep no free response (:func:`_kept_free_response`): a solver that steps each
#: instant once (writable, as the real buffers: one compiled signature serves both)
NOTHING_KEPT = (np.zeros(0), np.zeros(0), np.zeros((0, 0)))


@njit
def _solve_dense(a, b):
    """x = a⁻¹ b by Gaussian elimination with partial pivoting (small m × m).

    Returns (x, ok); ok is False when a pivot column is exactly zero (a
    singular matrix, as LAPACK's getrf reports it).
    """
    m = b.shape[0]
    lu = a.copy()
    x = b.copy()
    for k in range(m):
        p = k
        big = abs(lu[k, k])
        for i in range(k + 1, m):
            v = abs(lu[i, k])
            if v > big:
                big = v
                p = i
        if big == 0.0:
            return x, False
        if p != k:
            for j in range(m):
                tmp = lu[k, j]
                lu[k, j] = lu[p, j]
                lu[p, j] = tmp
            tmp = x[k]
            x[k] = x[p]
            x[p] = tmp
        pivot = lu[k, k]
        for i in range(k + 1, m):
            factor = lu[i, k] / pivot
            for j in range(k + 1, m):
                lu[i, j] -= factor * lu[k, j]
            x[i] -= factor * x[k]
    for i in range(m - 1, -1, -1):
        acc = x[i]
        for j in range(i + 1, m):
            acc -= lu[i, j] * x[j]
        x[i] = acc / lu[i, i]
    return x, True


@njit
def _predict(y_n, yd_n, ya_n, dt):
    """Constant-acceleration predictor y_n + dt ẏ_n + dt²/2 ÿ_n."""
    return y_n + dt * yd_n + 0.5 * dt**2 * ya_n


@njit
def _rate(y, y_n, yd_n, ya_n, a1, a4, a5):
    """Newmark velocity at the end of the step: a1 (y − y_n) − a4 ẏ_n − a5 ÿ_n."""
    return a1 * (y - y_n) - a4 * yd_n - a5 * ya_n


@njit
def _newton_iteration(y, f, dfdy, dfdv, y_free, flex, a1, tolerance, previous):
    """One Newton correction of y = y_free + H f(y) and its convergence test.

    Args:
        y: iterate; f, dfdy, dfdv: interface force and tangents there;
        y_free: free response; flex: H; a1: Newmark a1 (ẏ = a1 y + …);
        tolerance: per-coordinate tolerances; previous: the last correction
            in tolerance units (inf at the first iteration).

    Returns:
        (y + Δy, force, size, done, ok): ``size`` = max |Δy|/tolerance;
        ``done``: the correction is below tolerance, or it is small (≤ 100
        tolerances, so the first-order force update stays exact to ~1e-9)
        and Newton, in its quadratic regime (e_k+1 ≈ e_k³/e_k-1²), predicts
        the next one below a tenth of the tolerance — which saves the
        confirming iteration. When done, ``force`` is the force at the
        corrected point to first order, f + (dfdy + a1 dfdv) Δy (the error is
        O(tolerance²); it makes y = Uᵀx_new hold exactly and saves an
        evaluation of the interface force); otherwise it is f. ``ok`` is
        False if the Newton matrix is singular.
    """
    m = y.shape[0]
    tangent = dfdy + a1 * dfdv
    residual = np.empty(m)
    newton = np.empty((m, m))
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += flex[i, j] * f[j]
        residual[i] = -(y[i] - y_free[i] - acc)
        for k in range(m):
            acc = 0.0
            for j in range(m):
                acc += flex[i, j] * tangent[j, k]
            newton[i, k] = (1.0 if i == k else 0.0) - acc
    dy, ok = _solve_dense(newton, residual)
    y_new = y + dy
    size = 0.0
    for i in range(m):
        v = abs(dy[i]) / tolerance[i]
        if v > size or v != v:  # NaN propagates, as np.max does
            size = v
        if size != size:
            break
    quadratic = size <= 100.0 and size < previous and size**3 <= 0.1 * previous**2
    done = size <= 1.0 or quadratic
    if done:
        f_new = f.copy()
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += tangent[i, j] * dy[j]
            f_new[i] += acc
        return y_new, f_new, size, done, ok
    return y_new, f, size, done, ok


@njit
def _diagonal_free_response(x, v, a, coef, solve_mass, solve_damping, forcing, weights, u):
    """Free response of a diagonal system and the interface projections.

    x_free = A⁻¹(M(a0 x + a2 v + a3 a) + C(a1 x + a4 v + a5 a)) + Σ_k A⁻¹F_k w_k.

    Args:
        x, v, a: state (n,); coef: (dt, a0, a1, a2, a3, a4, a5);
        solve_mass, solve_damping: A⁻¹M, A⁻¹C diagonals (n,); forcing:
        A⁻¹F_k (n, k); weights: (k,); u: U (n, m).

    Returns:
        (x_free (n,), p (4, m)) with p = Uᵀ[x_free, x, v, a].
    """
    a0, a1, a2, a3, a4, a5 = coef[1], coef[2], coef[3], coef[4], coef[5], coef[6]
    n, m = u.shape
    nk = weights.shape[0]
    x_free = np.empty(n)
    p = np.zeros((4, m))
    for i in range(n):
        hist_m = a0 * x[i] + a2 * v[i] + a3 * a[i]
        hist_c = a1 * x[i] + a4 * v[i] + a5 * a[i]
        xf = solve_mass[i] * hist_m + solve_damping[i] * hist_c
        for k in range(nk):
            xf += forcing[i, k] * weights[k]
        x_free[i] = xf
        for j in range(m):
            uij = u[i, j]
            p[0, j] += uij * xf
            p[1, j] += uij * x[i]
            p[2, j] += uij * v[i]
            p[3, j] += uij * a[i]
    return x_free, p


@njit
def _holds(bits, at, part):
    """Whether bits[at : at + part.size] are part's bits (so a signed zero or a NaN
    never passes for another value)."""
    got = part.view(np.int64)
    for i in range(got.shape[0]):
        if bits[at + i] != got[i]:
            return False
    return True


@njit
def _same_bits(key, coef, x, v, a, weights):
    """Whether key[1:] holds coef, x, v, a, weights bit for bit."""
    bits = key.view(np.int64)
    n, c = x.shape[0], 1 + coef.shape[0]
    return (
        _holds(bits, 1, coef)
        and _holds(bits, c, x)
        and _holds(bits, c + n, v)
        and _holds(bits, c + 2 * n, a)
        and _holds(bits, c + 3 * n, weights)
    )


@njit
def _kept_free_response(
    x, v, a, coef, solve_mass, solve_damping, forcing, weights, u, key, kept_x, kept_p
):  # fmt: skip
    """:func:`_diagonal_free_response`, kept for the last state and forcing weights.

    A co-simulation master steps one instant several times from the same state with
    other bearing inputs only (Newton on the interface): the free response is the
    same each time, bit for bit, and the kept one is returned (the caller only reads
    it). ``key`` (1 + 7 + 3n + k,): a flag (1: kept) and the bits of coef (the step's
    constants: a response kept at another step size never passes), x, v, a, weights;
    ``kept_x`` (n,), ``kept_p`` (4, m): the kept response, overwritten on a miss.
    An empty ``key`` keeps nothing (a solver that steps each instant once).
    """
    if key.shape[0] == 0:
        return _diagonal_free_response(
            x, v, a, coef, solve_mass, solve_damping, forcing, weights, u
        )
    if key[0] == 1.0 and _same_bits(key, coef, x, v, a, weights):
        return kept_x, kept_p
    x_free, p = _diagonal_free_response(
        x, v, a, coef, solve_mass, solve_damping, forcing, weights, u
    )
    n, c = x.shape[0], 1 + coef.shape[0]
    key[1:c] = coef
    key[c : c + n] = x
    key[c + n : c + 2 * n] = v
    key[c + 2 * n : c + 3 * n] = a
    key[c + 3 * n :] = weights
    key[0] = 1.0
    kept_x[:] = x_free
    kept_p[:, :] = p
    return x_free, p


@njit
def _diagonal_update(x_free, gain, f, x, v, a, coef, u):
    """End of a step: x_new = x_free + G f, its velocity, acceleration and Uᵀx_new."""
    a0, a1, a2, a3, a4, a5 = coef[1], coef[2], coef[3], coef[4], coef[5], coef[6]
    n, m = u.shape
    x_new = np.empty(n)
    v_new = np.empty(n)
    a_new = np.empty(n)
    y_new = np.zeros(m)
    for i in range(n):
        xi = x_free[i]
        for j in range(m):
            xi += gain[i, j] * f[j]
        x_new[i] = xi
        dx = xi - x[i]
        v_new[i] = a1 * dx - a4 * v[i] - a5 * a[i]
        a_new[i] = a0 * dx - a2 * v[i] - a3 * a[i]
        for j in range(m):
            y_new[j] += u[i, j] * xi
    return x_new, v_new, a_new, y_new


@dataclass(frozen=True)
class NewmarkCoefficients:
    """Newmark-β integration constants (Bathe's notation a0…a7).

    Args:
        dt: time step (s).
        beta: β; 1/4 is the unconditionally stable average acceleration rule.
        gamma: γ; 1/2 adds no numerical damping.
    """

    dt: float
    beta: float = 0.25
    gamma: float = 0.5

    @property
    def a0(self) -> float:
        return 1.0 / (self.beta * self.dt**2)

    @property
    def a1(self) -> float:
        return self.gamma / (self.beta * self.dt)

    @property
    def a2(self) -> float:
        return 1.0 / (self.beta * self.dt)

    @property
    def a3(self) -> float:
        return 1.0 / (2.0 * self.beta) - 1.0

    @property
    def a4(self) -> float:
        return self.gamma / self.beta - 1.0

    @property
    def a5(self) -> float:
        return self.dt / 2.0 * (self.gamma / self.beta - 2.0)

    def velocity(self, x_new, x, v, a):
        """Velocity at the end of the step, given the new displacement (any array shape)."""
        return self.a1 * (x_new - x) - self.a4 * v - self.a5 * a

    def acceleration(self, x_new, x, v, a):
        """Acceleration at the end of the step, given the new displacement."""
        return self.a0 * (x_new - x) - self.a2 * v - self.a3 * a


@dataclass
class NewmarkState:
    """Displacement (m, rad), velocity and acceleration vectors, and the time (s)."""

    time: float
    x: np.ndarray
    v: np.ndarray
    a: np.ndarray

    def copy(self) -> NewmarkState:
        return NewmarkState(self.time, self.x.copy(), self.v.copy(), self.a.copy())


@dataclass
class StepReport:
    """What one step did: Newton iterations and the interface solution."""

    iterations: int
    y: np.ndarray
    ydot: np.ndarray
    f: np.ndarray


class CondensedNewmark:
    """Newmark integrator condensed onto a low-rank interface (see module docstring).

    Args:
        mass, damping, stiffness: constant n × n matrices (kg, N·s/m, N/m and
            their rotational counterparts), or three 1-D arrays for a
            diagonal (modal) system, which makes a step O(n·m).
        interface: U, n × m; y = Uᵀ x are the interface coordinates.
        dt: time step (s).
        forcing: list of (vector, function of time) pairs; the external load is
            F(t) = Σ vector · function(t). A⁻¹·vector is precomputed, so only
            the scalar functions are evaluated per step.
        tolerance: Newton stops when |Δy_i| ≤ tolerance_i (array of m, in the
            interface units) for every i.
        max_iterations: Newton iterations before :class:`ConvergenceError`.
    """

    def __init__(
        self,
        mass: np.ndarray,
        damping: np.ndarray,
        stiffness: np.ndarray,
        interface: np.ndarray,
        dt: float,
        forcing: list[tuple[np.ndarray, Callable[[float], float]]],
        tolerance: np.ndarray,
        max_iterations: int = 30,
        beta: float = 0.25,
        gamma: float = 0.5,
    ) -> None:
        self.coef = NewmarkCoefficients(dt, beta, gamma)
        c = self.coef
        self.mass, self.damping, self.stiffness = mass, damping, stiffness
        self.interface = interface
        n = interface.shape[0]
        self.diagonal = np.ndim(mass) == 1
        forcing_matrix = np.column_stack([v for v, _ in forcing]) if forcing else np.zeros((n, 0))
        if self.diagonal:
            # Modal form: all three matrices diagonal, A⁻¹ is elementwise.
            inv = 1.0 / (stiffness + c.a0 * mass + c.a1 * damping)
            self._solve_mass = inv * mass
            self._solve_damping = inv * damping
            self._gain = inv[:, None] * interface
            self._forcing_vectors = inv[:, None] * forcing_matrix
        else:
            lu = scipy.linalg.lu_factor(stiffness + c.a0 * mass + c.a1 * damping)
            self._solve_mass = scipy.linalg.lu_solve(lu, mass)
            self._solve_damping = scipy.linalg.lu_solve(lu, damping)
            self._gain = scipy.linalg.lu_solve(lu, interface)  # G = A⁻¹U
            self._forcing_vectors = scipy.linalg.lu_solve(lu, forcing_matrix)
        self._flex = np.ascontiguousarray(interface.T @ self._gain)  # H = UᵀA⁻¹U
        self._forcing_raw = [np.asarray(v, float) for v, _ in forcing]
        self._forcing_functions = [fn for _, fn in forcing]
        self._weights_at: tuple[float, np.ndarray] | None = None  # last t and its weights
        self.tolerance = np.ascontiguousarray(tolerance, dtype=float)
        self.max_iterations = max_iterations
        # C-contiguous float copies for the compiled kernels
        self._u = np.ascontiguousarray(interface, dtype=float)
        self._gain = np.ascontiguousarray(self._gain, dtype=float)
        self._forcing_vectors = np.ascontiguousarray(self._forcing_vectors, dtype=float)
        if self.diagonal:
            self._solve_mass = np.ascontiguousarray(self._solve_mass, dtype=float)
            self._solve_damping = np.ascontiguousarray(self._solve_damping, dtype=float)
        self._coef = np.array([c.dt, c.a0, c.a1, c.a2, c.a3, c.a4, c.a5])
        self._kept: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def external_force(self, t: float) -> np.ndarray:
        """F(t) (N, N·m) assembled from the forcing terms."""
        out = np.zeros(self.mass.shape[0])
        for vec, fn in zip(self._forcing_raw, self._forcing_functions, strict=True):
            out += vec * fn(t)
        return out

    def initial_state(
        self, t: float, x: np.ndarray, v: np.ndarray, force: InterfaceForce, external: np.ndarray
    ) -> NewmarkState:
        """State at t with the acceleration that satisfies the equation of motion.

        Args:
            t: time (s); x, v: displacement and velocity vectors;
            force: interface force callback; external: F(t) (n,).
        """
        y, ydot = self.interface.T @ x, self.interface.T @ v
        f, _, _ = force(y, ydot, t)
        if self.diagonal:
            rhs = external + self.interface @ f - self.stiffness * x - self.damping * v
            a = rhs / self.mass
        else:
            rhs = external + self.interface @ f - self.stiffness @ x - self.damping @ v
            a = np.linalg.solve(self.mass, rhs)
        return NewmarkState(t, x.copy(), v.copy(), a)

    def diagonal_operands(self) -> tuple:
        """The constant operands of a diagonal step, in the order the compiled
        step kernels take them: (coef (dt, a0…a5), A⁻¹M, A⁻¹C, A⁻¹F (n, k),
        U, G, H, tolerance, max_iterations)."""
        if not self.diagonal:
            raise CosimError("diagonal_operands: the system is not diagonal")
        return (
            self._coef, self._solve_mass, self._solve_damping, self._forcing_vectors,
            self._u, self._gain, self._flex, self.tolerance, self.max_iterations,
        )  # fmt: skip

    def kept_free_response(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The buffers (key, x_free, Uᵀ[x_free, x, v, a]) in which the compiled step
        kernels keep the last free response (:func:`_kept_free_response`), this
        integrator's own (its operands are the response's other inputs)."""
        if self._kept is None:
            n, m = self._u.shape
            k = self._forcing_vectors.shape[1]
            key = np.zeros(1 + self._coef.size + 3 * n + k)
            self._kept = (key, np.zeros(n), np.zeros((4, m)))
        return self._kept

    def forcing_weights(self, t: float) -> np.ndarray:
        """The forcing functions' values at t, (k,) (kept for the last t: a
        co-simulation master re-steps the same instant several times)."""
        if self._weights_at is not None and self._weights_at[0] == t:
            return self._weights_at[1]
        weights = np.array([fn(t) for fn in self._forcing_functions], dtype=float)
        weights.flags.writeable = False
        self._weights_at = (t, weights)
        return weights

    def _diagonal_free(
        self, state: NewmarkState, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(x_free, Uᵀ[x_free, x, v, a]) of a diagonal system (compiled kernel)."""
        if weights is None:
            weights = self.forcing_weights(state.time + self.coef.dt)
        return _diagonal_free_response(
            _vector(state.x), _vector(state.v), _vector(state.a), self._coef,
            self._solve_mass, self._solve_damping, self._forcing_vectors, weights, self._u,
        )  # fmt: skip

    def free_response(self, state: NewmarkState, weights: np.ndarray | None = None) -> np.ndarray:
        """x_{n+1} with zero interface force: A⁻¹ (F(t+dt) + M(...) + C(...)).

        ``weights``: the forcing functions' values at t+dt (default: evaluated)."""
        if self.diagonal:
            return self._diagonal_free(state, weights)[0]
        c = self.coef
        t = state.time + c.dt
        hist_m = c.a0 * state.x + c.a2 * state.v + c.a3 * state.a
        hist_c = c.a1 * state.x + c.a4 * state.v + c.a5 * state.a
        x_free = self._solve_mass @ hist_m + self._solve_damping @ hist_c
        if self._forcing_functions:
            if weights is None:
                weights = self.forcing_weights(t)
            x_free += self._forcing_vectors @ weights
        return x_free

    def step(
        self,
        state: NewmarkState,
        force: InterfaceForce,
        y_guess: np.ndarray | None = None,
        weights: np.ndarray | None = None,
    ) -> tuple[NewmarkState, StepReport]:
        """Advance one step; returns the new state and the Newton report.

        ``weights``: the forcing functions' values at the end of the step (default:
        the functions evaluated there; a drive gives its own, cosim.physics.drive).

        Raises:
            ConvergenceError: Newton did not converge in ``max_iterations``.
            CosimError: propagated from the force callback (e.g. bearing contact).
        """
        c = self.coef
        t = state.time + c.dt
        if self.diagonal:
            x_free, proj = self._diagonal_free(state, weights)
            y_free, y_n, yd_n, ya_n = proj
        else:
            x_free = self.free_response(state, weights)
            u = self._u
            y_free, y_n, yd_n, ya_n = (
                _vector(u.T @ w) for w in (x_free, state.x, state.v, state.a)
            )
        if y_guess is None:  # constant-acceleration predictor
            y = _predict(y_n, yd_n, ya_n, c.dt)
        else:
            y = _vector(y_guess).copy()
        iteration = 0
        previous = np.inf  # last correction, in tolerance units
        valid, backtracks = y_n, 0  # last iterate the force could be evaluated at
        wall = -1  # the bearing (0-based) whose film model an iterate left, if known
        while True:
            iteration += 1
            ydot = _rate(y, y_n, yd_n, ya_n, c.a1, c.a4, c.a5)
            try:
                f, dfdy, dfdv = force(y, ydot, t)
            except BearingContactError as err:
                # An iterate outside a bearing's film model (ε ≥ 1): damp the
                # Newton step back towards the last valid iterate (line search).
                wall = getattr(err, "bearing", wall)
                backtracks += 1
                if backtracks > MAX_BACKTRACKS:
                    raise
                y, previous = valid + 0.5 * (y - valid), np.inf
                continue
            valid = y
            y, f, size, done, ok = _newton_iteration(
                y, _vector(f), _matrix(dfdy), _matrix(dfdv), y_free, self._flex, c.a1,
                self.tolerance, previous,
            )  # fmt: skip
            if not ok:
                raise np.linalg.LinAlgError("Singular matrix")
            previous = size
            if done:
                break
            if iteration >= self.max_iterations:
                raise self.convergence_error(t, size, backtracks > 0, wall)
        ydot = _rate(y, y_n, yd_n, ya_n, c.a1, c.a4, c.a5)
        if self.diagonal:
            x_new, v_new, a_new, y_new = _diagonal_update(
                x_free, self._gain, f, _vector(state.x), _vector(state.v), _vector(state.a),
                self._coef, self._u,
            )  # fmt: skip
        else:
            x_new = x_free + self._gain @ f
            v_new = c.velocity(x_new, state.x, state.v, state.a)
            a_new = c.acceleration(x_new, state.x, state.v, state.a)
            y_new = self.interface.T @ x_new
        return NewmarkState(t, x_new, v_new, a_new), StepReport(iteration, y_new, ydot, f)

    def convergence_error(
        self, t: float, size: float, wall: bool = False, wall_bearing: int = -1
    ) -> ConvergenceError:
        """The error for a step that did not converge (last correction ``size``
        tolerances); ``wall``: iterates kept leaving a bearing's film model on
        the way (``wall_bearing``, 0-based, if known)."""
        where = ""
        if wall or wall_bearing >= 0:
            which = f" bearing {wall_bearing + 1}:" if wall_bearing >= 0 else ""
            where = (
                f";{which} the journal kept reaching the bearing wall (eps >= 1): "
                "the motion is more than the film can hold at this step"
            )
        err = ConvergenceError(
            f"Newton did not converge at t = {t:.6g} s after {self.max_iterations} "
            f"iterations (last correction {size:.3g} x tolerance){where}"
        )
        err.bearing_wall = bool(where)  # read by cosim.stepping.reached_wall
        return err


def _vector(a) -> np.ndarray:
    """A C-contiguous float vector (no copy when it already is one)."""
    return np.ascontiguousarray(a, dtype=float).reshape(-1)


def _matrix(a) -> np.ndarray:
    """A C-contiguous float matrix (no copy when it already is one)."""
    return np.ascontiguousarray(a, dtype=float)


def integrate_linear(
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    force: Callable[[float], np.ndarray],
    x0: np.ndarray,
    v0: np.ndarray,
    dt: float,
    steps: int,
    beta: float = 0.25,
    gamma: float = 0.5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plain Newmark for M ẍ + C ẋ + K x = F(t); returns times (s), x and v histories.

    The reference implementation for tests and small problems; it shares the
    coefficient algebra with :class:`CondensedNewmark`.
    """
    if steps < 0 or dt <= 0:
        raise CosimError(f"need dt > 0 and steps >= 0, got dt={dt}, steps={steps}")
    c = NewmarkCoefficients(dt, beta, gamma)
    lu = scipy.linalg.lu_factor(stiffness + c.a0 * mass + c.a1 * damping)
    x, v = np.array(x0, float), np.array(v0, float)
    a = np.linalg.solve(mass, force(0.0) - damping @ v - stiffness @ x)
    xs, vs = [x.copy()], [v.copy()]
    for k in range(1, steps + 1):
        t = k * dt
        rhs = (
            force(t)
            + mass @ (c.a0 * x + c.a2 * v + c.a3 * a)
            + damping @ (c.a1 * x + c.a4 * v + c.a5 * a)
        )
        x_new = scipy.linalg.lu_solve(lu, rhs)
        v, a = c.velocity(x_new, x, v, a), c.acceleration(x_new, x, v, a)
        x = x_new
        xs.append(x.copy())
        vs.append(v.copy())
    return np.arange(steps + 1) * dt, np.array(xs), np.array(vs)
