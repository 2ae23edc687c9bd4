"""The general doStep of the structure FMUs (GearShaftStructure, SystemStructure),
and which of their bearing inputs the importer has set.

Both slaves step a :class:`~cosim.physics.dynamics.StructureStepper` (or the system's)
on the bearing linearisation their inputs hold; the master's own call (one Newmark
step, no drive input) takes each slave's direct path, any other step size or drive
input this one: the communication step's sub-steps
(:func:`cosim.stepping.communication_sub_steps`), their drive targets, and a failed
sub-step leaving the state where the step began.
"""

from __future__ import annotations

from dataclasses import replace

from pythonfmu.enums import Fmi2Status

from cosim.errors import CosimError
from cosim.physics.drive import sub_step_targets
from cosim.stepping import communication_sub_steps


class StructureSteps:
    """Mixin of a structure slave: ``_bearings`` (the linearisation the steps take),
    ``_drive_in`` (the inputs speed_in and torque_in, None if never set), ``_set`` and
    ``_all_set`` (which bearing inputs the importer set, and the read-only all-true
    mask of that shape), ``log`` and ``instance_name`` (pythonfmu's Fmi2Slave).
    ``_step_errors``: the exceptions of a step that the slave answers with an error
    instead of raising."""

    _step_errors: tuple[type[BaseException], ...] = (CosimError,)

    def _mark_set(self, index) -> None:
        """The bearing inputs at ``index`` of ``_set`` are set by the importer (once all
        are, ``_set`` is the shared all-true mask, as a full setReal leaves it)."""
        if self._set is not self._all_set:
            self._set[index] = True
            if self._set.all():
                self._set = self._all_set

    def _drive_targets(self, stepper, count: int) -> list[tuple]:
        """(speed, torque) at the end of each of ``count`` sub-steps (cosim.physics.drive)."""
        speed, torque = self._drive_in["speed_in"], self._drive_in["torque_in"]
        return sub_step_targets(stepper.drive_state, speed, torque, count)

    def _sub_steps(self, stepper, current_time: float, step_size: float) -> bool:
        """A communication step of ``step_size`` (s) from ``current_time`` (s): its
        Newmark sub-steps to their drive targets; a remainder below the step match
        moves the time only."""
        if not step_size >= 0.0:  # (NaN too)
            self.log(f"{self.instance_name}: doStep with step size {step_size!r} s: it must be "
                     ">= 0", Fmi2Status.error)  # fmt: skip
            return False
        count, dt = communication_sub_steps(step_size, stepper.dt)
        if count == 0:  # a remainder step: the time moves on, the state stays
            stepper.state = replace(stepper.state, time=stepper.state.time + step_size)
            return True
        try:
            targets = self._drive_targets(stepper, count)
        except CosimError as err:
            self.log(f"{self.instance_name}: step at t = {current_time:.9g} s: {err}",
                     Fmi2Status.error)  # fmt: skip
            return False
        return self._advance(stepper, current_time, targets, dt)

    def _advance(self, stepper, current_time: float, targets, dt: float) -> bool:
        """Steps of ``dt`` to the drive ``targets`` (speed, torque) on the bearing inputs;
        a failed step leaves the state where the first began."""
        # A step replaces the state and outputs, never changes them in place: the
        # objects themselves are the state to go back to (no copies on the hot path).
        start = (stepper.state, stepper.outputs, stepper.drive_state)
        bearings = self._bearings
        try:
            for speed, torque in targets:
                stepper.step(bearings, dt=dt, speed=speed, torque=torque)
        except self._step_errors as err:
            stepper.set_state(start)  # the importer may retry from where the step began
            self.log(f"{self.instance_name}: step at t = {current_time:.9g} s: {err}",
                     Fmi2Status.error)  # fmt: skip
            return False
        return True


__all__ = ["StructureSteps"]
