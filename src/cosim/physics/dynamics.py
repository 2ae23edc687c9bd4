"""Time stepping of the gear–shaft structure with a pluggable bearing model.

:class:`StructureStepper` is shared by the monolithic solver (bearing model =
the short or finite bearing's film force) and the structure FMU (bearing model = the
forces and tangents it receives as inputs, :class:`BearingLinearisation`).
Its state — modal displacement, velocity, acceleration and time — can be
saved and restored exactly, which the co-simulation master relies on.

When the bearing model is one of the known kinds (short or finite film force,
or affine, see :meth:`~cosim.physics.structure.BearingModel`'s ``kernel_form``), a step runs
as one compiled kernel, :func:`_structure_step`: the same predictor, Newton
correction, convergence test and update kernels as
:meth:`CondensedNewmark.step <cosim.physics.newmark.CondensedNewmark.step>`,
around the same interface-force kernels as the force callback, so both give
the same numbers. Any other bearing model goes through the callback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cosim.physics._jit import njit
from cosim.physics.bearing import _FILM_OK
from cosim.physics.drive import Drive, DriveState, bearings_at_speeds
from cosim.physics.newmark import (
    MAX_BACKTRACKS,
    NOTHING_KEPT,
    CondensedNewmark,
    NewmarkState,
    StepReport,
    _diagonal_update,
    _kept_free_response,
    _newton_iteration,
    _predict,
    _rate,
    _vector,
)
from cosim.physics.structure import (
    BEARINGS_AFFINE,
    BEARINGS_FILM,
    BEARINGS_FINITE,
    N_BEARINGS,
    BearingModel,
    GearShaftModel,
    ModalForm,
    _structure_force,
    affine_arrays,
    evaluate_affine,
    interface_tolerance,
)

# status of _structure_step
_STEP_OK = 0
_STEP_BEARING = 1  # a bearing's film force failed (contact, non-finite)
_STEP_SINGULAR = 2  # singular Newton matrix
_STEP_NOT_CONVERGED = 3


@dataclass
class BearingLinearisation:
    """Bearing forces given from outside, linearised about the point they were evaluated at.

    F(q, q̇) = F_in − K_in (q − q_in) − C_in (q̇ − q̇_in). Zero tangents mean
    "force held constant over the step".

    Attributes (all per bearing, first axis = bearing 0..3):
        force: (4, 2) N; stiffness, damping: (4, 2, 2) N/m, N·s/m;
        position: (4, 2) m; velocity: (4, 2) m/s.
    """

    force: np.ndarray = field(default_factory=lambda: np.zeros((N_BEARINGS, 2)))
    stiffness: np.ndarray = field(default_factory=lambda: np.zeros((N_BEARINGS, 2, 2)))
    damping: np.ndarray = field(default_factory=lambda: np.zeros((N_BEARINGS, 2, 2)))
    position: np.ndarray = field(default_factory=lambda: np.zeros((N_BEARINGS, 2)))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros((N_BEARINGS, 2)))

    def kernel_form(self):
        """(BEARINGS_AFFINE, affine arrays) for a compiled step: the five arrays as they
        are when :func:`field_major_linearisation` made them (and they are still these
        objects), else converted."""
        kept = self.__dict__.get("_kernel")
        if (
            kept is not None
            and kept[0] is self.force
            and kept[1] is self.stiffness
            and kept[2] is self.damping
            and kept[3] is self.position
            and kept[4] is self.velocity
        ):  # (spelled out: a generator over the five costs more than the check)
            return BEARINGS_AFFINE, kept
        given = (self.force, self.stiffness, self.damping, self.position, self.velocity)
        return BEARINGS_AFFINE, affine_arrays(*given)

    def evaluate(self, q: np.ndarray, qdot: np.ndarray, t: float):
        """Bearing model interface: forces (nb, 2) and tangents at q, q̇ (nb, 2)."""
        f, _, _ = evaluate_affine(self.kernel_form()[1], q, qdot)
        return f, self.stiffness, self.damping


def field_major_linearisation(values: np.ndarray, n: int) -> BearingLinearisation:
    """A :class:`BearingLinearisation` of ``n`` bearings viewing one C-contiguous float
    array of 14 n values in field-major order: F (n, 2) N, K (n, 2, 2) N/m, C (n, 2, 2)
    N·s/m, q (n, 2) m, v (n, 2) m/s (a structure FMU's inputs). The views are the
    compiled step's arrays as they are (no conversion per step)."""
    if values.dtype != np.float64 or not values.flags.c_contiguous or values.size != 14 * n:
        raise ValueError(f"values must be {14 * n} contiguous float64 numbers")
    lin = BearingLinearisation(
        force=values[0 : 2 * n].reshape(n, 2),
        stiffness=values[2 * n : 6 * n].reshape(n, 2, 2),
        damping=values[6 * n : 10 * n].reshape(n, 2, 2),
        position=values[10 * n : 12 * n].reshape(n, 2),
        velocity=values[12 * n :].reshape(n, 2),
    )
    lin.__dict__["_kernel"] = (lin.force, lin.stiffness, lin.damping, lin.position, lin.velocity)
    return lin


@dataclass
class StepOutputs:
    """What the structure exposes after a step (structure frame, SI).

    Attributes:
        time: s. position, velocity: bearing-node journal motion (4, 2), m, m/s.
        bearing_force: the bearing forces the step used (4, 2), N (None from a
            stepper told not to compute them, ``StructureStepper.bearing_forces``).
        mesh_force: total normal tooth force, N. transmission_error: mesh
        approach along the line of action, m. wheel_motion: (ux, uy) of the
        pinion and gear nodes, (2, 2) m. iterations: Newton iterations.
        drive_speed: the driving (pinion) shaft's speed at that time, rad/s.
    """

    time: float
    position: np.ndarray
    velocity: np.ndarray
    bearing_force: np.ndarray | None
    mesh_force: float
    transmission_error: float
    wheel_motion: np.ndarray
    iterations: int
    drive_speed: float = math.nan


def build_integrator(
    model: GearShaftModel, dt: float | None = None
) -> tuple[CondensedNewmark, ModalForm]:
    """The condensed Newmark integrator of the structure, in modal coordinates.

    Args:
        model: the assembled system. dt: time step (s), default params.time_step.

    Returns the integrator (its state vectors are modal coordinates η) and the
    modal form (x = Φ η; pass its ``interface_stiffness`` as the ``shift`` of
    :meth:`GearShaftModel.interface_forces`).
    """
    p = model.params
    modal = model.modal_form()
    forcing = [(model.static_forcing(model.static.pair), lambda t: 1.0)]
    forcing += model.unbalance_forcing()
    # a drive's torque change (N·m) from the operating point's (cosim.physics.drive)
    forcing.append((model.torque_forcing(model.static.pair), lambda t: 0.0))
    integrator = CondensedNewmark(
        np.ones_like(modal.stiffness),
        modal.damping,
        modal.stiffness,
        modal.interface,
        p.time_step if dt is None else dt,
        [(modal.shapes.T @ vec, fn) for vec, fn in forcing],
        interface_tolerance(p),
    )
    return integrator, modal


@njit
def _structure_step(
    x, v, a, t, coef, solve_mass, solve_damping, forcing, weights, u, gain, flex, tolerance,
    max_iterations, z, e, wz, slices, mesh_offset, shift, has_shift, kind, film, f0, k, c, q0, v0,
    finite, tables, ranges, which, key, kept_x, kept_p,
):  # fmt: skip
    """One condensed Newmark step of the structure with a known bearing kind (compiled).

    The loop of :meth:`CondensedNewmark.step` (constant-acceleration
    predictor, Newton with its convergence test and first-order force update)
    around :func:`cosim.physics.structure._structure_force`.

    Returns (status, failing bearing, iterations, last correction in
    tolerances, mesh force N, y, ẏ, f, x_new, v_new, a_new, Uᵀx_new); on a
    failure (status ≠ _STEP_OK) y and ẏ are the failing iterate and the state
    arrays are the old ones. key, kept_x, kept_p: the free response kept for a
    re-step of the same instant (:func:`cosim.physics.newmark._kept_free_response`).
    """
    x_free, p = _kept_free_response(
        x, v, a, coef, solve_mass, solve_damping, forcing, weights, u, key, kept_x, kept_p
    )
    y_free = p[0].copy()
    y_n = p[1].copy()
    yd_n = p[2].copy()
    ya_n = p[3].copy()
    a1, a4, a5 = coef[2], coef[5], coef[6]
    y = _predict(y_n, yd_n, ya_n, coef[0])
    valid = y_n.copy()  # last iterate the bearings could evaluate
    wall = -1  # last bearing whose film model an iterate left
    iteration = 0
    backtracks = 0
    previous = np.inf
    while True:
        iteration += 1
        ydot = _rate(y, y_n, yd_n, ya_n, a1, a4, a5)
        f, dfdy, dfdv, mesh_force, status, b = _structure_force(
            y, ydot, z, e, wz, slices, mesh_offset, shift, has_shift, kind, film, f0, k, c, q0, v0,
            finite, tables, ranges, which,
        )  # fmt: skip
        if status != _FILM_OK:
            # An iterate outside a bearing's film model (ε ≥ 1): damp the
            # Newton step back towards the last valid iterate (line search).
            wall = b
            backtracks += 1
            if backtracks > MAX_BACKTRACKS:
                return _STEP_BEARING, b, iteration, np.nan, mesh_force, y, ydot, f, x, v, a, y
            y = valid + 0.5 * (y - valid)
            previous = np.inf
            continue
        valid = y.copy()
        y_next, f, size, done, ok = _newton_iteration(
            y, f, dfdy, dfdv, y_free, flex, a1, tolerance, previous
        )
        if not ok:
            return _STEP_SINGULAR, -1, iteration, np.nan, mesh_force, y, ydot, f, x, v, a, y
        y = y_next
        previous = size
        if done:
            break
        if iteration >= max_iterations:
            return _STEP_NOT_CONVERGED, wall, iteration, size, mesh_force, y, ydot, f, x, v, a, y
    ydot = _rate(y, y_n, yd_n, ya_n, a1, a4, a5)
    x_new, v_new, a_new, y_new = _diagonal_update(x_free, gain, f, x, v, a, coef, u)
    return _STEP_OK, -1, iteration, size, mesh_force, y, ydot, f, x_new, v_new, a_new, y_new


class StructureStepper:
    """Newmark–Newton stepping of the structure (paper Table 1) from its static state.

    Args:
        model: the assembled system; the run starts at t = 0 in the static
            equilibrium with zero velocity (the unbalance then starts the motion).

    The driving shaft's speed and the input torque may change from step to step
    (``step(..., speed=, torque=)``, :mod:`cosim.physics.drive`); the static state,
    operating geometry and modal damping basis stay those of ``model.params``.
    """

    def __init__(self, model: GearShaftModel) -> None:
        self.model = model
        p = model.params
        self.dt = p.time_step
        self.drive = Drive(p.speed, p.torque, p.gear_speed / p.speed, p.gear_speed)
        self.drive_state: DriveState = self.drive.initial()
        self._at_speed: tuple = (None, None, None)  # (bearings, speed, model at that speed)
        self.integrator, self.modal = build_integrator(model)
        self._integrators = {self.dt: self.integrator}
        self._wheel = self.modal.shapes[self._wheel_dofs(), :]
        self.state: NewmarkState | None = None
        self.outputs: StepOutputs | None = None
        # One force callback for the whole run (its contact-point cache then
        # survives restore-and-retry); the bearing model is swapped per call.
        self._bearings: BearingModel | None = None
        m = model
        self._force = m.interface_forces(
            m.mesh, m.static.mesh_offset, self, self.modal.interface_stiffness
        )
        self._plain_force = m.interface_forces(m.mesh, m.static.mesh_offset, self)
        #: run steps with a known bearing kind as one compiled kernel (else
        #: through the force callback: the same numbers, slower)
        self.use_kernel = True
        #: keep a step's free response for a re-step of the same instant from the same
        #: state (a co-simulation master's Newton iterations; the same numbers)
        self.keep_free_response = False
        #: compute the outputs' bearing forces (False: ``bearing_force`` is None; a
        #: structure FMU, whose bearing forces are its inputs, has no use for them)
        self.bearing_forces = True
        self._no_film = np.zeros((N_BEARINGS, 5))
        self._no_affine = affine_arrays(
            np.zeros((N_BEARINGS, 2)), np.zeros((N_BEARINGS, 2, 2)), np.zeros((N_BEARINGS, 2, 2)),
            np.zeros((N_BEARINGS, 2)), np.zeros((N_BEARINGS, 2)),
        )  # fmt: skip
        # placeholder finite-bearing arrays: same dtypes and ranks (one compiled signature)
        self._no_finite = (
            np.zeros((N_BEARINGS, 4)), np.zeros((1, 3, 4, 2, 2)), np.zeros((1, 2)),
            np.zeros(N_BEARINGS, dtype=np.int64),
        )  # fmt: skip

    def evaluate(self, q, qdot, t):
        """Bearing model indirection: the model given to the current call."""
        return self._bearings.evaluate(q, qdot, t)

    def _wheel_dofs(self) -> list[int]:
        lay = self.model.layout
        return [6 * lay.pinion_wheel_node, 6 * lay.pinion_wheel_node + 1,
                6 * lay.gear_wheel_node, 6 * lay.gear_wheel_node + 1]  # fmt: skip

    def start(self, bearings: BearingModel, x0: np.ndarray | None = None) -> StepOutputs:
        """Initial state (t = 0, static position, zero velocity) and its outputs.

        Args:
            bearings: the bearing model of the initial acceleration.
            x0: the static DOF vector to start from (m, rad); default the
                model's own static state (:meth:`GearShaftModel.static_under`
                gives it for other bearings).
        """
        m = self.model
        self._bearings = bearings
        self.drive_state = self.drive.initial()
        self._force.drive["phase"] = 0.0
        x0 = m.static.x if x0 is None else x0
        eta0 = self.modal.to_modal(m.mass, x0)
        self.state = self.integrator.initial_state(
            0.0, eta0, np.zeros_like(eta0), self._force, self.integrator.external_force(0.0)
        )
        y = m.interface.T @ x0
        f, _, _ = self._plain_force(y, np.zeros_like(y), 0.0)
        self.outputs = self._outputs(
            y, np.zeros_like(y), f, self._plain_force.last["mesh_force"], 0
        )
        return self.outputs

    def step(
        self,
        bearings: BearingModel,
        dt: float | None = None,
        speed: float | None = None,
        torque: float | None = None,
    ) -> StepOutputs:
        """Advance one step of dt (s; default the model's) with the given bearing model.

        Args:
            speed: the driving shaft's speed at the end of the step (rad/s; default:
                the current one). Over the step it changes linearly: the angle gains
                the trapezoidal integral, the unbalance forces follow ω² and α, a
                film bearing model turns at the new speed (linear coefficients and
                forces given from outside stay as they are).
            torque: the input torque at the end of the step (N·m; default the current).
        """
        if self.state is None:
            self.start(bearings)
        dt = self.dt if dt is None else dt
        if dt not in self._integrators:
            self._integrators[dt] = build_integrator(self.model, dt)[0]
        integrator = self._integrators[dt]
        drive = self.drive.step(self.drive_state, dt, speed, torque)
        weights = None
        if self.drive.moves(drive):
            t = self.state.time + dt
            weights = np.array(
                [1.0, *self.drive.unbalance_weights(t, drive), drive.torque - self.drive.torque0]
            )
            weights.flags.writeable = False  # (as forcing_weights': one compiled signature)
            bearings = self._bearings_at(bearings, drive.speed)
        self._force.drive["phase"] = drive.phase
        self._bearings = bearings
        form = getattr(bearings, "kernel_form", None) if self.use_kernel else None
        if form is not None and integrator.diagonal:
            self.state, rep = self._kernel_step(integrator, bearings, *form(), weights=weights)
        else:
            self.state, rep = integrator.step(self.state, self._force, weights=weights)
        self.drive_state = drive
        f = rep.f - self.modal.interface_stiffness @ rep.y if self.bearing_forces else None
        self.outputs = self._outputs(
            rep.y, rep.ydot, f, self._force.last["mesh_force"], rep.iterations
        )
        return self.outputs

    def _bearings_at(self, bearings: BearingModel, speed: float) -> BearingModel:
        """``bearings`` with film journals at the shafts' speeds for pinion speed ``speed``
        (bearings 1, 2 on the pinion shaft, 3, 4 on the gear shaft)."""
        if self._at_speed[0] is bearings and self._at_speed[1] == speed:
            return self._at_speed[2]
        w_p, w_g = self.drive.shaft_speeds(speed)
        moved = bearings_at_speeds(bearings, [w_p if b < 2 else w_g for b in range(N_BEARINGS)])
        self._at_speed = (bearings, speed, moved)
        return moved

    def _kernel_step(
        self, integrator: CondensedNewmark, bearings: BearingModel, kind: int, data, weights=None
    ) -> tuple[NewmarkState, StepReport]:
        """integrator.step(state, self._force) as one compiled kernel (same numbers)."""
        film, affine, finite = self._no_film, self._no_affine, self._no_finite
        if kind == BEARINGS_FILM:
            film = data
        elif kind == BEARINGS_AFFINE:
            affine = data
        elif kind == BEARINGS_FINITE:
            finite = data
        else:
            raise ValueError(f"unknown bearing kernel kind {kind!r}")
        state = self.state
        coef, s_mass, s_damp, forcing, u, gain, flex, tol, max_it = integrator.diagonal_operands()
        t = state.time + integrator.coef.dt
        pts = self._force.points_at(t)
        force = self._force
        r = _structure_step(
            _vector(state.x), _vector(state.v), _vector(state.a), t, coef, s_mass, s_damp,
            forcing, integrator.forcing_weights(t) if weights is None else weights, u, gain,
            flex, tol, max_it,
            pts.z, pts.e, pts._wz, pts.slices, force.mesh_offset, force.shift, force.has_shift,
            kind, film, *affine, *finite,
            *(integrator.kept_free_response() if self.keep_free_response else NOTHING_KEPT),
        )  # fmt: skip
        status, b, iterations, size, mesh_force, y, ydot, f, x_new, v_new, a_new, y_new = r
        force.last["mesh_force"] = mesh_force
        if status == _STEP_BEARING:
            # the callback path raises the bearing model's own error there
            bearings.evaluate(y[2:].reshape(N_BEARINGS, 2), ydot[2:].reshape(N_BEARINGS, 2), t)
            raise AssertionError(f"bearing {b}: the compiled step failed, evaluate did not")
        if status == _STEP_SINGULAR:
            raise np.linalg.LinAlgError("Singular matrix")
        if status == _STEP_NOT_CONVERGED:
            raise integrator.convergence_error(t, size, b >= 0, b)
        return NewmarkState(t, x_new, v_new, a_new), StepReport(iterations, y_new, ydot, f)

    def _outputs(self, y, ydot, f, mesh_force, iterations) -> StepOutputs:
        # y, ydot and f are the step's own new arrays: views of them are safe
        wheel = (self._wheel @ self.state.x).reshape(2, 2)
        return StepOutputs(
            time=self.state.time,
            position=y[2:].reshape(N_BEARINGS, 2),
            velocity=ydot[2:].reshape(N_BEARINGS, 2),
            bearing_force=None if f is None else f[2:].reshape(N_BEARINGS, 2),
            mesh_force=float(mesh_force),
            transmission_error=float(y[0] - self.model.static.mesh_offset),
            wheel_motion=wheel,
            iterations=iterations,
            drive_speed=self.drive_state.speed,
        )

    def get_state(self) -> tuple[NewmarkState, StepOutputs | None, DriveState]:
        """A copy of the complete internal state (restoring it is exact)."""
        return self.state.copy(), self.outputs, self.drive_state

    def set_state(self, saved: tuple[NewmarkState, StepOutputs | None, DriveState]) -> None:
        """Restore a state from :meth:`get_state`."""
        state, outputs, drive = saved
        self.state, self.outputs, self.drive_state = state.copy(), outputs, drive
