"""The master: one structure and four bearings, iterated at every Newmark step.

Per step (paper Table 1, distributed): save the structure's state; predict
the bearing-node motion; iterate — evaluate every bearing at the current
iterate, restore the structure, give it forces (and tangents), step it, take
its answer — until the interface converges; accept, or restore, halve the
step and retry; fail with a clear message after ``max_halvings``.

Convergence: with tangents (Newton) on the residual — the bearing forces at
the structure's answer against the linearised forces it used, scaled by the
bearing stiffness times the clearance — so a converged step usually costs one
structure step and two bearing evaluations; without tangents on the change
of the interface motion, scaled by C and C·|ω|.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from cosim.errors import ComponentFailure, ConvergenceError, CosimError
from cosim.master.components import BearingComponent, StructureComponent
from cosim.master.convergence import Predictor, ScaledCriterion
from cosim.master.coupling import Coupling

N_BEARINGS = 4


@dataclass
class MasterStatistics:
    """Counters of a co-simulation run."""

    steps: int = 0
    iterations: int = 0
    iterations_max: int = 0
    rejected_steps: int = 0
    bearing_calls: int = 0
    structure_calls: int = 0
    time_bearings: float = 0.0
    time_structure: float = 0.0
    time_total: float = 0.0
    explicit_error_max: float = 0.0
    history: list = field(default_factory=list)

    def as_dict(self) -> dict:
        steps = max(self.steps, 1)
        return {
            "coupling_iterations_mean": self.iterations / steps,
            "coupling_iterations_max": self.iterations_max,
            "rejected_steps": self.rejected_steps,
            "fmu_calls_per_step": (self.bearing_calls + self.structure_calls) / steps,
            "bearing_evaluations_per_step": self.bearing_calls / steps,
            "structure_steps_per_step": self.structure_calls / steps,
            "time_bearings_s": self.time_bearings,
            "time_structure_s": self.time_structure,
            "time_master_s": self.time_total - self.time_bearings - self.time_structure,
        }


class CoSimulation:
    """Couples a structure component with four bearing components.

    Args:
        structure, bearings: the components (see :mod:`cosim.master.components`).
        coupling: the coupling algorithm.
        clearances: radial clearance of each bearing (m); speeds: shaft speed
            at each bearing (rad/s) — both only scale the convergence criteria.
        tolerance: relative interface tolerance.
        max_iterations: iterations per step before the step is cut
            (default: the coupling's own).
        max_halvings: step cuts before the run fails.
    """

    def __init__(
        self,
        structure: StructureComponent,
        bearings: list[BearingComponent],
        coupling: Coupling,
        clearances: np.ndarray,
        speeds: np.ndarray,
        tolerance: float = 1e-9,
        max_iterations: int | None = None,
        max_halvings: int = 4,
        predictor: Predictor | None = None,
    ) -> None:
        self.structure, self.bearings, self.coupling = structure, bearings, coupling
        self.clearances = np.asarray(clearances, float)
        self.speeds = np.abs(np.asarray(speeds, float))
        self.tolerance = tolerance
        self.max_iterations = max_iterations or coupling.max_iterations
        self.max_halvings = max_halvings
        self.predictor = predictor or Predictor(order=coupling.predictor_order)
        self.stats = MasterStatistics()
        self.last_forces = np.zeros((N_BEARINGS, 2))
        self.last_iterations = 0
        self.predictor.reset(self.structure.interface_outputs().ravel())

    # -- one evaluation of every bearing --------------------------------------

    def _evaluate(self, u: np.ndarray):
        t0 = time.perf_counter()
        force = np.empty((N_BEARINGS, 2))
        stiff = np.empty((N_BEARINGS, 2, 2))
        damp = np.empty((N_BEARINGS, 2, 2))
        for b, comp in enumerate(self.bearings):
            force[b], stiff[b], damp[b] = comp.evaluate(u[b])
        self.stats.bearing_calls += N_BEARINGS
        self.stats.time_bearings += time.perf_counter() - t0
        return force, stiff, damp

    def _structure_step(self, saved, t, h, evals, u):
        force, stiff, damp = evals
        if not self.coupling.uses_tangents:
            stiff, damp = np.zeros_like(stiff), np.zeros_like(damp)
        t0 = time.perf_counter()
        self.structure.set_state(saved)
        self.structure.set_bearing_inputs(force, stiff, damp, u)
        self.structure.do_step(t, h)
        out = self.structure.interface_outputs()
        self.stats.structure_calls += 1
        self.stats.time_structure += time.perf_counter() - t0
        return out

    def _residual(self, evals, u, u_out, evals_out) -> float:
        """Force residual at u_out, as a fraction of (bearing stiffness × clearance)."""
        force, stiff, damp = evals
        dq, dv = u_out[:, :2] - u[:, :2], u_out[:, 2:] - u[:, 2:]
        linear = force - np.einsum("bij,bj->bi", stiff, dq) - np.einsum("bij,bj->bi", damp, dv)
        scale = np.linalg.norm(stiff, axis=(1, 2)) * self.clearances
        return float(np.max(np.linalg.norm(evals_out[0] - linear, axis=1) / scale))

    def criterion(self, h: float) -> ScaledCriterion:
        """Positions scaled by C; velocities by C·max(|ω|, 2/h): in a Newmark
        step v follows q through v = 2Δq/h − v_n, so a position change of
        tolerance·C moves v by tolerance·2C/h — a stricter velocity test would
        ask for more than the structure's own precision."""
        vel = self.clearances * np.maximum(self.speeds, 2.0 / h)
        scales = np.column_stack([self.clearances, self.clearances, vel, vel]).ravel()
        return ScaledCriterion(scales, self.tolerance)

    def _inside_clearance(self, u: np.ndarray, u_next: np.ndarray) -> np.ndarray:
        """Shorten the update u → u_next until every journal stays inside its
        clearance (ε < 0.999): an accelerated iterate may overshoot the wall
        where the film model is undefined."""
        for _ in range(30):
            eps = np.hypot(u_next[:, 0], u_next[:, 1]) / self.clearances
            if np.all(eps < 0.999):
                return u_next
            self._clipped.update(int(b) + 1 for b in np.flatnonzero(eps >= 0.999))
            u_next = u + 0.5 * (u_next - u)
        return u_next

    # -- one step -------------------------------------------------------------

    def try_step(self, t: float, h: float) -> int:
        """Advance the structure from t by h (s), iterating the interface.

        Returns the iteration count. Raises ConvergenceError (state restored)
        when the interface does not converge in ``max_iterations``.
        """
        saved = self.structure.get_state()
        try:
            return self._iterate(saved, t, h)
        finally:
            release = getattr(self.structure, "release_state", None)
            if release is not None:
                release(saved)

    def _iterate(self, saved, t: float, h: float) -> int:
        criterion = self.criterion(h)
        self._clipped: set[int] = set()
        u = self.predictor.predict(h).reshape(N_BEARINGS, 4)
        self.coupling.start_step()
        evals = self._evaluate(u)
        for iteration in range(1, self.max_iterations + 1):
            u_out = self._structure_step(saved, t, h, evals, u)
            if not self.coupling.iterative:
                self.last_forces = evals[0]
                return iteration
            if self.coupling.uses_tangents:
                u_out = self._inside_clearance(u, u_out)
                evals_out = self._evaluate(u_out)
                measure = self._residual(evals, u, u_out, evals_out) / self.tolerance
            else:
                evals_out = None
                measure = criterion.measure((u_out - u).ravel()) / self.tolerance
            if measure <= 1.0:
                # The film forces at the accepted motion where known (Newton),
                # else those the structure was given.
                self.last_forces = evals[0] if evals_out is None else evals_out[0]
                return iteration
            if self.coupling.uses_tangents:  # Newton: the answer is the update
                u_next = u_out
            else:
                # Scaled by the criterion (positions / C, velocities / (2C/h)):
                # unscaled, velocities would dominate Aitken's and IQN-ILS's
                # inner products.
                scale = criterion.scales
                proposal = self.coupling.update(u.ravel() / scale, u_out.ravel() / scale)
                u_next = (proposal * scale).reshape(N_BEARINGS, 4)
            u_next = self._inside_clearance(u, u_next)
            reuse = evals_out is not None and np.array_equal(u_next, u_out)
            evals = evals_out if reuse else self._evaluate(u_next)
            u = u_next
        self.structure.set_state(saved)
        wall = (
            f"; the structure pushed bearing(s) {sorted(self._clipped)} against the "
            "clearance (eps -> 1)"
            if self._clipped
            else ""
        )
        raise ConvergenceError(
            f"the {self.coupling.name} coupling did not converge in {self.max_iterations} "
            f"iterations at t = {t:.6g} s, step {h:.3g} s (last residual {measure:.3g} x "
            f"tolerance){wall}"
        )

    def advance(self, t: float, h: float, depth: int = 0) -> int:
        """Advance by h, halving the step on non-convergence; returns iterations."""
        try:
            return self.try_step(t, h)
        except ComponentFailure:
            raise  # the component is gone: no retry
        except CosimError as err:
            if depth >= self.max_halvings:
                raise ConvergenceError(
                    f"step from t = {t:.6g} s failed after {depth} step halvings "
                    f"(step {h:.3g} s): {err}"
                ) from err
            self.stats.rejected_steps += 1
            first = self.advance(t, h / 2, depth + 1)
            self.predictor.accept(self.structure.interface_outputs().ravel(), h / 2)
            return first + self.advance(t + h / 2, h / 2, depth + 1)

    def step(self, t: float, h: float) -> np.ndarray:
        """One accepted step of the run; returns the interface motion (4, 4)."""
        t0 = time.perf_counter()
        iterations = self.advance(t, h)
        self.last_iterations = iterations
        u = self.structure.interface_outputs()
        self.predictor.accept(u.ravel(), h)
        s = self.stats
        s.steps += 1
        s.iterations += iterations
        s.iterations_max = max(s.iterations_max, iterations)
        s.time_total += time.perf_counter() - t0
        return u
