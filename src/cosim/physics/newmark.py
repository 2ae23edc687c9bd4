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
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from cosim.errors import ConvergenceError, CosimError

# f(y, ẏ, t) -> (f, df/dy, df/dẏ); shapes (m,), (m, m), (m, m).
InterfaceForce = Callable[
    [np.ndarray, np.ndarray, float], tuple[np.ndarray, np.ndarray, np.ndarray]
]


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
        self._flex = interface.T @ self._gain  # H = UᵀA⁻¹U
        self._forcing_raw = [np.asarray(v, float) for v, _ in forcing]
        self._forcing_functions = [fn for _, fn in forcing]
        self.tolerance = np.asarray(tolerance, dtype=float)
        self.max_iterations = max_iterations
        self._identity = np.eye(interface.shape[1])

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

    def free_response(self, state: NewmarkState) -> np.ndarray:
        """x_{n+1} with zero interface force: A⁻¹ (F(t+dt) + M(...) + C(...))."""
        c = self.coef
        t = state.time + c.dt
        hist_m = c.a0 * state.x + c.a2 * state.v + c.a3 * state.a
        hist_c = c.a1 * state.x + c.a4 * state.v + c.a5 * state.a
        if self.diagonal:
            x_free = self._solve_mass * hist_m + self._solve_damping * hist_c
        else:
            x_free = self._solve_mass @ hist_m + self._solve_damping @ hist_c
        if self._forcing_functions:
            weights = np.array([fn(t) for fn in self._forcing_functions])
            x_free += self._forcing_vectors @ weights
        return x_free

    def step(
        self,
        state: NewmarkState,
        force: InterfaceForce,
        y_guess: np.ndarray | None = None,
    ) -> tuple[NewmarkState, StepReport]:
        """Advance one step; returns the new state and the Newton report.

        Raises:
            ConvergenceError: Newton did not converge in ``max_iterations``.
            CosimError: propagated from the force callback (e.g. bearing contact).
        """
        c = self.coef
        t = state.time + c.dt
        x_free = self.free_response(state)
        y_free = self.interface.T @ x_free
        y_n = self.interface.T @ state.x
        yd_n = self.interface.T @ state.v
        ya_n = self.interface.T @ state.a
        if y_guess is None:  # constant-acceleration predictor
            y = y_n + c.dt * yd_n + 0.5 * c.dt**2 * ya_n
        else:
            y = y_guess.copy()
        H = self._flex
        iteration = 0
        previous = np.inf  # last correction, in tolerance units
        while True:
            iteration += 1
            ydot = c.velocity(y, y_n, yd_n, ya_n)
            f, dfdy, dfdv = force(y, ydot, t)
            residual = y - y_free - H @ f
            tangent = dfdy + c.a1 * dfdv
            dy = np.linalg.solve(self._identity - H @ tangent, -residual)
            y = y + dy
            size = float(np.max(np.abs(dy) / self.tolerance))
            # Converged: this correction is below tolerance, or it is small
            # (≤ 100 tolerances, so the first-order force update below stays
            # exact to ~1e-9) and Newton, in its quadratic regime
            # (e_k+1 ≈ e_k³/e_k-1²), predicts the next one below a tenth of the
            # tolerance — which saves the confirming iteration.
            quadratic = size <= 100.0 and size < previous and size**3 <= 0.1 * previous**2
            previous = size
            if size <= 1.0 or quadratic:
                # The force at the corrected point, to first order (the error is
                # O(tolerance²)); it makes y = Uᵀx_new hold exactly and saves an
                # evaluation of the interface force.
                f = f + tangent @ dy
                break
            if iteration >= self.max_iterations:
                worst = np.max(np.abs(dy) / self.tolerance)
                raise ConvergenceError(
                    f"Newton did not converge at t = {t:.6g} s after {self.max_iterations} "
                    f"iterations (last correction {worst:.3g} x tolerance)"
                )
        ydot = c.velocity(y, y_n, yd_n, ya_n)
        x_new = x_free + self._gain @ f
        new = NewmarkState(
            t,
            x_new,
            c.velocity(x_new, state.x, state.v, state.a),
            c.acceleration(x_new, state.x, state.v, state.a),
        )
        return new, StepReport(iteration, self.interface.T @ x_new, ydot, f)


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
