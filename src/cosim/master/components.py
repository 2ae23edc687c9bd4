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

#: the ten values of one bearing evaluation, in order (N, N/m, N·s/m)
EVALUATION_FIELDS = ("Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy")


class BearingComponent(Protocol):
    name: str

    def evaluate(self, u: np.ndarray) -> np.ndarray:
        """The evaluation (10,) at the motion u = (x, y, vx, vy) (m, m/s): F (N),
        K row-major (N/m), C row-major (N·s/m), as :data:`EVALUATION_FIELDS`.
        May be a buffer that the next call overwrites."""


class StructureComponent(Protocol):
    name: str

    def get_state(self) -> object: ...

    def set_state(self, state: object) -> None: ...

    def release_state(self, state: object) -> None: ...

    def set_bearing_inputs(self, evaluations: np.ndarray, points: np.ndarray) -> None:
        """Bearing evaluations (4, 10) as :meth:`BearingComponent.evaluate`
        (zero tangents: force held constant over the step) and the motion
        (4, 4) they were evaluated at."""

    def do_step(self, t: float, h: float) -> None: ...

    def interface_outputs(self) -> np.ndarray:
        """Bearing-node motion (4, 4): x, y, vx, vy per bearing (m, m/s)."""

    def monitors(self) -> tuple[float, float]:
        """(mesh force N, transmission error m) after the last step."""


class PhysicsBearing:
    """A short bearing evaluated in-process (reference for the bearing FMU)."""

    def __init__(self, bearing: JournalBearing, speed: float, name: str = "bearing") -> None:
        self.bearing, self.speed, self.name = bearing, speed, name

    def evaluate(self, u):
        s = film_force(
            self.bearing, float(u[0]), float(u[1]), float(u[2]), float(u[3]), self.speed,
            peak_pressure=False,
        )  # fmt: skip
        return np.array([s.fx, s.fy, s.kxx, s.kxy, s.kyx, s.kyy, s.cxx, s.cxy, s.cyx, s.cyy])


class PhysicsStructure:
    """The structure stepped in-process (reference for the structure FMU)."""

    name = "structure"

    def __init__(self, model: GearShaftModel) -> None:
        self.model = model
        self.stepper = StructureStepper(model)
        self.stepper.keep_free_response = True  # (the master re-steps an instant)
        self.stepper.start(model.linear_bearings)
        self.inputs = BearingLinearisation()

    def get_state(self):
        return self.stepper.get_state()

    def set_state(self, state):
        self.stepper.set_state(state)

    def release_state(self, state):
        """Nothing to free in-process."""

    def set_bearing_inputs(self, evaluations, points):
        e = np.array(evaluations, dtype=float)
        self.inputs = BearingLinearisation(
            e[:, :2], e[:, 2:6].reshape(N_BEARINGS, 2, 2), e[:, 6:].reshape(N_BEARINGS, 2, 2),
            points[:, :2].copy(), points[:, 2:].copy(),
        )  # fmt: skip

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
    return [
        PhysicsBearing(p.bearings[b], p.bearing_speed(b), f"bearing{b + 1}")
        for b in range(N_BEARINGS)
    ]
