"""Time stepping of the gear–shaft structure with a pluggable bearing model.

:class:`StructureStepper` is shared by the monolithic solver (bearing model =
the short-bearing film force) and the structure FMU (bearing model = the
forces and tangents it receives as inputs, :class:`BearingLinearisation`).
Its state — modal displacement, velocity, acceleration and time — can be
saved and restored exactly, which the co-simulation master relies on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cosim.physics.newmark import CondensedNewmark, NewmarkState
from cosim.physics.structure import (
    N_BEARINGS,
    BearingModel,
    GearShaftModel,
    ModalForm,
    interface_tolerance,
)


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

    def evaluate(self, q: np.ndarray, qdot: np.ndarray, t: float):
        """Bearing model interface: forces (4, 2) and tangents at q, q̇ (4, 2)."""
        f = self.force - np.einsum("bij,bj->bi", self.stiffness, q - self.position)
        f -= np.einsum("bij,bj->bi", self.damping, qdot - self.velocity)
        return f, self.stiffness, self.damping


@dataclass
class StepOutputs:
    """What the structure exposes after a step (structure frame, SI).

    Attributes:
        time: s. position, velocity: bearing-node journal motion (4, 2), m, m/s.
        bearing_force: the bearing forces the step used (4, 2), N.
        mesh_force: total normal tooth force, N. transmission_error: mesh
        approach along the line of action, m. wheel_motion: (ux, uy) of the
        pinion and gear nodes, (2, 2) m. iterations: Newton iterations.
    """

    time: float
    position: np.ndarray
    velocity: np.ndarray
    bearing_force: np.ndarray
    mesh_force: float
    transmission_error: float
    wheel_motion: np.ndarray
    iterations: int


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


class StructureStepper:
    """Newmark–Newton stepping of the structure (paper Table 1) from its static state.

    Args:
        model: the assembled system; the run starts at t = 0 in the static
            equilibrium with zero velocity (the unbalance then starts the motion).
    """

    def __init__(self, model: GearShaftModel) -> None:
        self.model = model
        self.dt = model.params.time_step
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

    def evaluate(self, q, qdot, t):
        """Bearing model indirection: the model given to the current call."""
        return self._bearings.evaluate(q, qdot, t)

    def _wheel_dofs(self) -> list[int]:
        lay = self.model.layout
        return [6 * lay.pinion_wheel_node, 6 * lay.pinion_wheel_node + 1,
                6 * lay.gear_wheel_node, 6 * lay.gear_wheel_node + 1]  # fmt: skip

    def start(self, bearings: BearingModel) -> StepOutputs:
        """Initial state (t = 0, static position, zero velocity) and its outputs."""
        m = self.model
        self._bearings = bearings
        x0 = m.static.x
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

    def step(self, bearings: BearingModel, dt: float | None = None) -> StepOutputs:
        """Advance one step of dt (s; default the model's) with the given bearing model."""
        if self.state is None:
            self.start(bearings)
        dt = self.dt if dt is None else dt
        if dt not in self._integrators:
            self._integrators[dt] = build_integrator(self.model, dt)[0]
        self._bearings = bearings
        self.state, rep = self._integrators[dt].step(self.state, self._force)
        f = rep.f - self.modal.interface_stiffness @ rep.y
        self.outputs = self._outputs(
            rep.y, rep.ydot, f, self._force.last["mesh_force"], rep.iterations
        )
        return self.outputs

    def _outputs(self, y, ydot, f, mesh_force, iterations) -> StepOutputs:
        wheel = (self._wheel @ self.state.x).reshape(2, 2)
        return StepOutputs(
            time=self.state.time,
            position=y[2:].reshape(N_BEARINGS, 2).copy(),
            velocity=ydot[2:].reshape(N_BEARINGS, 2).copy(),
            bearing_force=f[2:].reshape(N_BEARINGS, 2).copy(),
            mesh_force=float(mesh_force),
            transmission_error=float(y[0] - self.model.static.mesh_offset),
            wheel_motion=wheel,
            iterations=iterations,
        )

    def get_state(self) -> tuple[NewmarkState, StepOutputs | None]:
        """A copy of the complete internal state (restoring it is exact)."""
        return self.state.copy(), self.outputs

    def set_state(self, saved: tuple[NewmarkState, StepOutputs | None]) -> None:
        """Restore a state from :meth:`get_state`."""
        state, outputs = saved
        self.state, self.outputs = state.copy(), outputs
