"""The master: one structure and four bearings, iterated at every Newmark step.

Per step (paper Table 1, distributed): save the structure's state; predict
the bearing-node motion; iterate — evaluate every bearing at the current
iterate, restore the structure, give it forces (and tangents), step it, take
its answer — until the interface converges; accept, or restore, halve the
step and retry; fail with a clear message after ``max_halvings``.

Convergence: with tangents (Newton) on the residual — the bearing forces at
the structure's answer against the linearised forces it used, read as the
displacement it stands for (:class:`~cosim.master.convergence.ResidualCriterion`);
once Newton is in its quadratic regime the step that applies the last
correction is accepted without a confirming evaluation
(:class:`~cosim.master.convergence.QuadraticConvergence`). A step then
usually costs two structure steps and two rounds of bearing evaluations.
Without tangents (Aitken, IQN-ILS) on the change of the interface motion,
scaled by C and C·max(|ω|, 2/h).

Where a bearing's tangents come from (its FMU's outputs, its directional
derivatives, finite differences: :mod:`cosim.master.jacobian`) the master
does not know. It only reads two things a component may say: whether its
tangents were computed at the point just evaluated (``tangents_current``;
Newton's quadratic acceptance needs that of every bearing), and, for tangents
kept from elsewhere, ``refresh()`` — called for a bearing whose kept tangents
would not let the next iteration reach the tolerance (Newton stalls on it).
"""

from __future__ import annotations

import ctypes
import math
import time
from dataclasses import dataclass, field

import numpy as np

from cosim.errors import (
    BearingContactError,
    ComponentFailure,
    ConvergenceError,
    CosimError,
    NonFiniteOutput,
)
from cosim.master.components import EVALUATION_FIELDS, BearingComponent, StructureComponent
from cosim.master.convergence import (
    Predictor,
    QuadraticConvergence,
    ResidualCriterion,
    ScaledCriterion,
    UpdateConvergence,
    velocity_scales,
)
from cosim.master.coupling import Coupling
from cosim.physics._jit import njit
from cosim.stepping import MAX_HALVINGS, StepControl

N_BEARINGS = 4
MAX_CUTS = 30  # halvings of an update that leaves a bearing's model
#: refresh kept tangents when (their relative error) · residual > this · tolerance
STALL_MARGIN = 0.1


@njit
def _linearised_forces(evals, u, u_out):
    """F − K Δq − C Δv per bearing (4, 2): the linearisation at u evaluated at u_out."""
    f = np.empty((evals.shape[0], 2))
    for b in range(evals.shape[0]):
        d = u_out[b] - u[b]
        e = evals[b]
        f[b, 0] = e[0] - (e[2] * d[0] + e[3] * d[1]) - (e[6] * d[2] + e[7] * d[3])
        f[b, 1] = e[1] - (e[4] * d[0] + e[5] * d[1]) - (e[8] * d[2] + e[9] * d[3])
    return f


@njit
def _all_finite(a) -> bool:
    """True when every value of the 2-D array a is finite (compiled: no temporaries)."""
    for v in a.ravel():
        if not math.isfinite(v):
            return False
    return True


@dataclass
class MasterStatistics:
    """Counters of a co-simulation run."""

    steps: int = 0
    iterations: int = 0
    iterations_max: int = 0
    rejected_steps: int = 0
    quadratic_accepts: int = 0
    update_accepts: int = 0
    tangent_refreshes: int = 0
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
            "quadratic_accepts_per_step": self.quadratic_accepts / steps,
            "update_accepts_per_step": self.update_accepts / steps,
            "tangent_refreshes_per_step": self.tangent_refreshes / steps,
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
        timed: the bearings whose answers follow their own time (a rolling
            bearing's cage, :class:`TimedBearings`), advanced over each step
            before its iterations; empty for stateless bearings.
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
        max_halvings: int = MAX_HALVINGS,
        predictor: Predictor | None = None,
        timed: TimedBearings | None = None,
    ) -> None:
        self.structure, self.bearings, self.coupling = structure, bearings, coupling
        self.timed = timed if timed is not None and timed.instances else None
        self.clearances = np.asarray(clearances, float)
        self.speeds = np.abs(np.asarray(speeds, float))
        self.tolerance = tolerance
        self.max_iterations = max_iterations or coupling.max_iterations
        self.max_halvings = max_halvings
        self.step_control = StepControl(max_halvings)
        self.predictor = predictor or Predictor(order=coupling.predictor_order)
        self.residual = ResidualCriterion(self.clearances)
        self.quadratic = QuadraticConvergence(tolerance)
        self.first_update = UpdateConvergence(tolerance)
        self._criteria: dict[float, ScaledCriterion] = {}
        self.stats = MasterStatistics()
        self.last_forces = np.zeros((len(bearings), 2))
        self.last_iterations = 0
        self._bind_bearings()
        self.predictor.reset(self.structure.interface_outputs().ravel())

    # -- one evaluation of every bearing --------------------------------------

    def _bind_bearings(self) -> None:
        """One no-argument evaluation per bearing, reading the master's row of
        motion and writing its row of outputs: the component's own ``bind``
        (an FMU's tangent outputs: no copies), else a wrapper of its ``evaluate``."""
        nb = len(self.bearings)  # (4 for the paper; any N for a system file)
        self._u_rows = np.zeros((nb, 4))
        self._eval_rows = np.zeros((nb, len(EVALUATION_FIELDS)))
        self._bound = [
            comp.bind(u, out) if hasattr(comp, "bind") else _bind_plain(comp, u, out)
            for comp, u, out in zip(self.bearings, self._u_rows, self._eval_rows, strict=True)
        ]
        self._refreshers = [getattr(comp, "refresh", None) for comp in self.bearings]
        self._kept = [b for b, r in enumerate(self._refreshers) if r is not None]
        # the bearings whose tangents may be kept from elsewhere (asked at every
        # iteration); those whose class says current and that keep nothing are not
        self._watched = [
            comp for comp, refresh in zip(self.bearings, self._refreshers, strict=True)
            if refresh is not None or getattr(type(comp), "tangents_current", None) is not True
            or "tangents_current" in getattr(comp, "__dict__", {})
        ]  # fmt: skip

    def _tangents_current(self) -> bool:
        """Every bearing's tangents were computed at the point last evaluated."""
        return all(getattr(comp, "tangents_current", True) for comp in self._watched)

    def _refresh_stalled(self, evals: np.ndarray, per_bearing: np.ndarray) -> None:
        """Re-probe the kept tangents of the bearings Newton stalls on.

        per_bearing: row 0 each bearing's residual (/ C), row 1 the relative
        error of its linearisation over the last update. With that error the
        next iteration's residual would be about error · residual; where that
        misses the tolerance, fresh tangents at the current point (evals, the
        last evaluation) are cheaper than the iterations they save.
        """
        t0 = time.perf_counter()
        for b in self._kept:
            residual, error = per_bearing[0, b], per_bearing[1, b]
            if residual > self.tolerance and error * residual > STALL_MARGIN * self.tolerance:
                evals[b, 2:] = self._refreshers[b]()
                self.stats.tangent_refreshes += 1
        self.stats.time_bearings += time.perf_counter() - t0

    def _evaluate(self, u: np.ndarray) -> np.ndarray:
        """Every bearing at its row of u (4, 4): the evaluations (4, 10)."""
        t0 = time.perf_counter()
        self._u_rows[:] = u
        for evaluate in self._bound:
            evaluate()
        evals = self._eval_rows.copy()
        self.stats.bearing_calls += len(self.bearings)
        self.stats.time_bearings += time.perf_counter() - t0
        _check_finite(self.bearings, evals, u)
        return evals

    def _structure_step(self, saved, t, h, evals, u, restore: bool) -> np.ndarray:
        if not self.coupling.uses_tangents:
            evals = evals.copy()
            evals[:, 2:] = 0.0  # force held constant over the step
        t0 = time.perf_counter()
        if restore:  # (the first try of a step starts where get_state left it)
            self.structure.set_state(saved)
        self.structure.set_bearing_inputs(evals, u)
        self.structure.do_step(t, h)
        out = self.structure.interface_outputs()
        self._out = out  # (the accepted step's, once the step is accepted: see step)
        self.stats.structure_calls += 1
        self.stats.time_structure += time.perf_counter() - t0
        return out

    def criterion(self, h: float) -> ScaledCriterion:
        """Positions scaled by C; velocities by C·max(|ω|, 2/h): in a Newmark
        step v follows q through v = 2Δq/h − v_n, so a position change of
        tolerance·C moves v by tolerance·2C/h — a stricter velocity test would
        ask for more than the structure's own precision."""
        if h not in self._criteria:
            vel = velocity_scales(self.clearances, self.speeds, h)
            scales = np.column_stack([self.clearances, self.clearances, vel, vel]).ravel()
            self._criteria[h] = ScaledCriterion(scales, self.tolerance)
        return self._criteria[h]

    def _evaluate_toward(self, u: np.ndarray, u_next: np.ndarray):
        """Evaluate the bearings at u_next; where one cannot (outside its model:
        NaN, or a journal at the wall) shorten the update u → u_next and retry.

        An accelerated or Newton iterate may overshoot the wall where a film
        model is undefined; a linear bearing has no wall and is never cut.
        Returns (the point evaluated, its evaluations).
        """
        for _ in range(MAX_CUTS):
            try:
                return u_next, self._evaluate(u_next)
            except (NonFiniteOutput, BearingContactError):
                eps = np.hypot(u_next[:, 0], u_next[:, 1]) / self.clearances
                self._clipped.add(int(np.argmax(eps)) + 1)
                u_next = u + 0.5 * (u_next - u)
        return u_next, self._evaluate(u_next)

    # -- one step -------------------------------------------------------------

    def try_step(self, t: float, h: float) -> int:
        """Advance the structure from t by h (s), iterating the interface.

        Returns the iteration count. Raises ConvergenceError (state restored)
        when the interface does not converge in ``max_iterations``.
        """
        saved = self.structure.get_state()
        timed = self.timed
        clocks = timed.get_states() if timed is not None else None
        try:
            if timed is not None:  # their answers at t + h: the end of the step
                timed.do_step(t, h)
            return self._iterate(saved, t, h)
        except ComponentFailure:
            raise  # the component is gone: nothing to restore
        except CosimError:
            # Whatever failed after a structure step (non-convergence, a bearing
            # that cannot answer, a discarded doStep), the retry starts from t.
            self.structure.set_state(saved)
            if clocks is not None:
                timed.set_states(clocks)
            raise
        finally:
            self.structure.release_state(saved)
            if clocks is not None:
                timed.release_states(clocks)

    def _iterate(self, saved, t: float, h: float) -> int:
        self._clipped: set[int] = set()
        u = self.predictor.predict(h).reshape(-1, 4)
        self.coupling.start_step()
        evals = self._evaluate(u)
        if not self.coupling.iterative:
            # the linearisation at the predicted motion: kept tangents are re-probed there
            for b in self._kept:
                if not getattr(self.bearings[b], "tangents_current", True):
                    evals[b, 2:] = self._refreshers[b]()
                    self.stats.tangent_refreshes += 1
            self._structure_step(saved, t, h, evals, u, restore=False)
            self.last_forces = evals[:, :2].copy()
            return 1
        if self.coupling.uses_tangents:
            return self._newton(saved, t, h, u, evals)
        return self._fixed_point(saved, t, h, u, evals)

    def _newton(self, saved, t: float, h: float, u: np.ndarray, evals: np.ndarray) -> int:
        """Interface-Jacobian Newton: the structure, given the bearings'
        tangents, answers with the Newton update; the bearings evaluated
        there give the residual (and the next linearisation)."""
        previous = None  # residual of the iterate the structure was linearised at
        current = self._tangents_current()  # (quadratic convergence needs exact tangents)
        for iteration in range(1, self.max_iterations + 1):
            u_out = self._structure_step(saved, t, h, evals, u, restore=iteration > 1)
            if iteration == 1 and current:  # the first update, as the criterion measures it
                update = self.criterion(h).measure((u_out - u).ravel())
            if current and (
                (previous is not None and self.quadratic.next_below(previous))
                or (iteration == 1 and self.first_update.below(update))
            ):
                # Quadratic regime: this step applied a correction whose own
                # residual is predicted far below tolerance. Accept; the film
                # forces are the linearisation at u_out (exact to that residual).
                self.last_forces = _linearised_forces(evals, u, u_out)
                if iteration == 1:
                    self.stats.update_accepts += 1
                else:
                    self.stats.quadratic_accepts += 1
                return iteration
            u_next, evals_next = self._evaluate_toward(u, u_out)
            measure = self.residual.residual(evals, u, u_next, evals_next, h)
            if previous is not None and current:
                self.quadratic.observe(previous, measure)
            if iteration == 1 and current and u_next is u_out:
                self.first_update.observe(update, measure)
            if measure <= self.tolerance and u_next is u_out:
                self.last_forces = evals_next[:, :2].copy()
                return iteration
            if self._kept:
                self._refresh_stalled(evals_next, self.residual.per_bearing)
            current = self._tangents_current()
            previous = measure if u_next is u_out else None
            u, evals = u_next, evals_next
        self._not_converged(saved, t, h, measure)

    def _fixed_point(self, saved, t: float, h: float, u: np.ndarray, evals: np.ndarray) -> int:
        """Aitken / IQN-ILS: constant forces per structure step; the coupling
        proposes the next iterate from the change of the interface motion."""
        criterion = self.criterion(h)
        scale = criterion.scales
        for iteration in range(1, self.max_iterations + 1):
            u_out = self._structure_step(saved, t, h, evals, u, restore=iteration > 1)
            measure = criterion.measure((u_out - u).ravel())
            if measure <= self.tolerance:
                self.last_forces = evals[:, :2].copy()  # those the structure was given
                return iteration
            # Scaled by the criterion (positions / C, velocities / (2C/h)):
            # unscaled, velocities would dominate Aitken's and IQN-ILS's inner products.
            proposal = self.coupling.update(u.ravel() / scale, u_out.ravel() / scale)
            u, evals = self._evaluate_toward(u, (proposal * scale).reshape(-1, 4))
        self._not_converged(saved, t, h, measure)

    def _not_converged(self, saved, t: float, h: float, measure: float):
        wall = (
            f"; iterates left the model of bearing(s) {sorted(self._clipped)} "
            "(for a film: the journal at the wall, eps -> 1)"
            if self._clipped
            else ""
        )
        raise ConvergenceError(
            f"the {self.coupling.name} coupling did not converge in {self.max_iterations} "
            f"iterations at t = {t:.6g} s, step {h:.3g} s (last residual "
            f"{measure / self.tolerance:.3g} x tolerance){wall}"
        )

    def advance(self, t: float, h: float) -> int:
        """Advance by h, halving the step on non-convergence; returns iterations.

        The step control is :class:`cosim.stepping.StepControl`, shared with
        the monolithic solver. Every accepted (sub-)step goes into the
        predictor's history with its own length, so the history's spacing
        stays true after a halving.
        """

        def accept(step: float) -> None:
            self.predictor.accept(self._out.ravel(), step)  # (its last structure step's)

        rejected = self.step_control.rejected
        try:
            return self.step_control.advance(self.try_step, t, h, accept)
        finally:
            self.stats.rejected_steps += self.step_control.rejected - rejected

    def step(self, t: float, h: float) -> np.ndarray:
        """One accepted step of the run; returns the interface motion (4, 4)."""
        t0 = time.perf_counter()
        iterations = self.advance(t, h)
        self.last_iterations = iterations
        u = self._out  # the structure's answer to the accepted iterate
        s = self.stats
        s.steps += 1
        s.iterations += iterations
        s.iterations_max = max(s.iterations_max, iterations)
        s.time_total += time.perf_counter() - t0
        return u


class TimedBearings:
    """Bearing FMUs whose answers follow their own time, e.g. a rolling-element
    bearing whose cage turns (:func:`follows_its_own_time` finds them).

    The structure's Newmark step is implicit: the bearing forces it needs are
    those at the end of the step. The master therefore calls fmi2DoStep(t, h)
    on these bearings *before* it iterates the step (their outputs are then
    their answers at t + h, as FMI 2.0 defines after a doStep) and saves
    their FMU states first, so a rejected step is retried from t.
    Stateless bearings are not stepped (their doStep does nothing).

    Args:
        instances: the bearings' :class:`~cosim.master.fmu_components.FMUInstance`.
    """

    def __init__(self, instances=()) -> None:
        from fmpy.fmi2 import fmi2FMUstate

        self._state_type = fmi2FMUstate
        self.instances = list(instances)
        self._calls = [
            tuple(inst.raw_call(f"fmi2{n}FMUstate") for n in ("Get", "Set", "Free"))
            + (inst.raw_call("fmi2DoStep"),)
            for inst in self.instances
        ]

    def get_states(self) -> list:
        states = []
        for get, _, _, _ in self._calls:
            state = self._state_type()
            get(ctypes.byref(state))
            states.append(state)
        return states

    def set_states(self, states: list) -> None:
        for (_, set_, _, _), state in zip(self._calls, states, strict=True):
            set_(state)

    def release_states(self, states: list) -> None:
        for inst, (_, _, free, _), state in zip(self.instances, self._calls, states, strict=True):
            if not inst.dead:
                free(ctypes.byref(state))

    def do_step(self, t: float, h: float) -> None:
        c_double = ctypes.c_double
        for _, _, _, step in self._calls:
            step(c_double(t), c_double(h), 1)


def follows_its_own_time(instance, motion_refs, force_refs, u: np.ndarray, h: float) -> bool:
    """Whether a bearing FMU's force at fixed inputs u changes over a doStep(0, h).

    The project's journal bearings are stateless (doStep does nothing); a
    rolling-element bearing's cage turns, and its force with it. Probed
    between FMU-state saves (the FMU is left as it was); an FMU that cannot
    save its state is taken as stateless (never stepped, as before).
    """
    cs = instance.md.coSimulation
    if cs is None or not cs.canGetAndSetFMUstate:
        return False
    timed = TimedBearings([instance])
    send = instance.real_setter(motion_refs)
    receive = instance.real_getter(force_refs)
    states = timed.get_states()
    try:
        send([float(v) for v in u])
        before = receive()
        timed.do_step(0.0, h)
        after = receive()
    finally:
        timed.set_states(states)
        timed.release_states(states)
    return not np.array_equal(before, after)


@dataclass
class StaticEquilibrium:
    """The coupled static equilibrium found through the components.

    Attributes:
        iterations: Newton iterations (bearing rounds after the first).
        residual: the last force residual / (‖K‖ C) (dimensionless).
        force_mismatch: max_b |F_b(q0) − F_in,b| / |F_in,b| at the start: the
            bearings' forces at the start positions against those the
            structure's static state was computed with.
        forces: the bearings' film forces at the start positions q0, (4, 2) N.
    """

    iterations: int
    residual: float
    force_mismatch: float
    forces: np.ndarray


def _bind_plain(comp: BearingComponent, u: np.ndarray, out: np.ndarray):
    def evaluate() -> None:
        out[:] = comp.evaluate(u)

    return evaluate


def _check_finite(bearings, evals: np.ndarray, u: np.ndarray) -> None:
    """Raise NonFiniteOutput naming the first bearing with non-finite outputs and which."""
    if _all_finite(evals):
        return
    b = int(np.flatnonzero(~np.isfinite(evals).all(axis=1))[0])
    bad = [n for n, v in zip(EVALUATION_FIELDS, evals[b], strict=True) if not np.isfinite(v)]
    instance = getattr(bearings[b], "instance", None)
    said = instance.logged() if instance is not None else ""
    raise NonFiniteOutput(
        f"bearing {b + 1} ({bearings[b].name}) returned non-finite "
        f"{', '.join(bad)} at (x, y, vx, vy) = {tuple(float(v) for v in u[b])}"
        + (f"; the FMU said: {said}" if said else "")
    )


def evaluate_bearings(bearings: list[BearingComponent], u: np.ndarray) -> np.ndarray:
    """Every bearing at its row of u (4, 4): the evaluations (4, 10), checked finite."""
    evals = np.array([comp.evaluate(u[b]) for b, comp in enumerate(bearings)])
    _check_finite(bearings, evals, u)
    return evals


def coupled_static_equilibrium(
    structure,
    bearings: list[BearingComponent],
    clearances: np.ndarray,
    tolerance: float = 1e-12,
    max_iterations: int = 50,
) -> StaticEquilibrium:
    """Newton on the journal positions at rest, through the components.

    The structure must be in Initialization Mode (its outputs are its static
    state on the bearing inputs). Each iteration evaluates every bearing at
    the journal positions (zero velocity), gives the structure the forces
    and stiffnesses and reads its static positions, until the bearing forces
    there equal the linearised forces the structure used. The structure then
    leaves Initialization Mode with the last, exact forces: the run starts in
    equilibrium with any bearing FMU, not just the structure's own model.

    Args:
        structure: an FMU structure component in Initialization Mode.
        bearings: the bearing components. clearances: per bearing (m).
        tolerance: on the residual / (‖K‖ C). max_iterations: before failing.
    """
    criterion = ResidualCriterion(clearances)
    u = structure.interface_outputs()
    u[:, 2:] = 0.0
    evals = evaluate_bearings(bearings, u)
    residual = math.inf
    iteration = 0
    while iteration < max_iterations:
        iteration += 1
        structure.set_bearing_inputs(evals, u)
        u_next = structure.interface_outputs()
        u_next[:, 2:] = 0.0
        evals_next = evaluate_bearings(bearings, u_next)
        residual = criterion.residual(evals, u, u_next, evals_next, math.inf)
        u, evals = u_next, evals_next
        if residual <= tolerance:
            break
        for b, comp in enumerate(bearings):  # kept tangents that would stall Newton
            r, error = criterion.per_bearing[:, b]
            if hasattr(comp, "refresh") and r > tolerance and error * r > STALL_MARGIN * tolerance:
                evals[b, 2:] = comp.refresh()
    if residual > tolerance:
        raise ConvergenceError(
            f"the coupled static equilibrium did not converge in {max_iterations} iterations "
            f"(last force residual {residual:.3g} of K·C, tolerance {tolerance:g})"
        )
    # The forces at the converged positions, exactly: the structure's static
    # state moves by the residual's order squared.
    structure.set_bearing_inputs(evals, u)
    u0 = structure.interface_outputs()
    u0[:, 2:] = 0.0
    start = evaluate_bearings(bearings, u0)
    mismatch = np.linalg.norm(start[:, :2] - evals[:, :2], axis=1) / np.linalg.norm(
        evals[:, :2], axis=1
    )
    structure.exit_initialization()
    return StaticEquilibrium(iteration, residual, float(mismatch.max()), start[:, :2])
