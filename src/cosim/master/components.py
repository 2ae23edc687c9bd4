"""What the master needs from the coupled components, and in-process versions.

The master only talks to these two small interfaces; FMU-backed versions
(:mod:`cosim.master.fmu_components`) and the in-process versions here (used
by tests and as a reference) are interchangeable.

Interface motion of bearing b: u_b = (x, y, vx, vy) of its shaft node relative
to the bearing centre (m, m/s). Bearing answer: force F_b (N), tangents K_b
(N/m) and C_b (N·s/m), K = −∂F/∂q, C = −∂F/∂q̇.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from cosim.physics.bearing import JournalBearing, film_force
from cosim.physics.dynamics import BearingLinearisation, StructureStepper
from cosim.physics.structure import N_BEARINGS, GearShaftModel


class BearingComponent(Protocol):
    def evaluate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F (2,), K (2, 2), C (2, 2)) at the motion u = (x, y, vx, vy)."""


class StructureComponent(Protocol):
    def get_state(self) -> object: ...

    def set_state(self, state: object) -> None: ...

    def set_bearing_inputs(
        self, force: np.ndarray, stiffness: np.ndarray, damping: np.ndarray, point: np.ndarray
    ) -> None:
        """Bearing forces (4, 2), tangents (4, 2, 2) (zeros: constant force) and
        the motion they were evaluated at (4, 4)."""

    def do_step(self, t: float, h: float) -> None: ...

    def interface_outputs(self) -> np.ndarray:
        """Bearing-node motion (4, 4): x, y, vx, vy per bearing."""

    def monitors(self) -> tuple[float, float]:
        """(mesh force N, transmission error m) after the last step."""


class PhysicsBearing:
    """A short bearing evaluated in-process (reference for the bearing FMU)."""

    def __init__(self, bearing: JournalBearing, speed: float) -> None:
        self.bearing, self.speed = bearing, speed

    def evaluate(self, u):
        s = film_force(self.bearing, u[0], u[1], u[2], u[3], self.speed)
        return (
            np.array([s.fx, s.fy]),
            np.array([[s.kxx, s.kxy], [s.kyx, s.kyy]]),
            np.array([[s.cxx, s.cxy], [s.cyx, s.cyy]]),
        )


class PhysicsStructure:
    """The structure stepped in-process (reference for the structure FMU)."""

    def __init__(self, model: GearShaftModel) -> None:
        self.model = model
        self.stepper = StructureStepper(model)
        self.stepper.start(model.linear_bearings)
        self.inputs = BearingLinearisation()

    def get_state(self):
        return self.stepper.get_state()

    def set_state(self, state):
        self.stepper.set_state(state)

    def release_state(self, state):
        """Nothing to free in-process."""

    def set_bearing_inputs(self, force, stiffness, damping, point):
        self.inputs = BearingLinearisation(
            force.copy(), stiffness.copy(), damping.copy(), point[:, :2].copy(), point[:, 2:].copy()
        )

    def do_step(self, t, h):
        self.stepper.step(self.inputs, dt=h)

    def interface_outputs(self):
        out = self.stepper.outputs
        return np.hstack([out.position, out.velocity])

    def monitors(self):
        out = self.stepper.outputs
        return out.mesh_force, out.transmission_error


def physics_bearings(model: GearShaftModel) -> list[PhysicsBearing]:
    """The four bearings of a model as in-process components."""
    p = model.params
    return [PhysicsBearing(p.bearings[b], p.bearing_speed(b)) for b in range(N_BEARINGS)]
