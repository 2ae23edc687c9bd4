"""Where a bearing's tangents come from: one small class per source.

The master's Newton coupling needs, per bearing and evaluation, the film
force F (N) and its tangents K = −∂F/∂q (N/m), C = −∂F/∂q̇ (N·s/m) — the
ten values of :data:`~cosim.master.components.EVALUATION_FIELDS`. A bearing
FMU may give the tangents itself, give them through the FMI 2.0 standard way,
or give only its force. Each case is a class here, with the same small
component interface the master talks to (``name``, ``evaluate(u)``,
``tangents_current``, ``bind(u, out)`` where an evaluation can skip the
copies and, where the tangents are kept between points, ``refresh()``);
which one a bearing gets is decided once, from what its FMU offers
(:func:`bearing_component`). The master and the couplings
never know which source a bearing uses.

- :class:`TangentOutputs` — the FMU's own outputs ``Kxx … Cyy`` (the
  project's FMUs): one fmi2SetReal and one fmi2GetReal per evaluation.
- :class:`DirectionalDerivatives` — ``fmi2GetDirectionalDerivative`` of the
  force outputs with respect to the motion inputs, where the FMU declares
  ``providesDirectionalDerivative``: four more calls per evaluation.
- :class:`FiniteDifferences` — neither: one-sided differences of the force,
  steps η_q·C for positions and η_v·C·max(|ω|, 2/Δt) for velocities (the
  scales of the master's convergence test), the Jacobian kept over
  evaluations and steps and re-probed only when the master reports that
  Newton stalls on it (:meth:`FiniteDifferences.refresh`). A bearing whose
  answer depends on what it was asked before is probed between
  fmi2GetFMUstate / fmi2SetFMUstate.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np
from fmpy.fmi2 import fmi2FMUstate, fmi2Real, fmi2ValueReference

from cosim.errors import CosimError, NonFiniteOutput
from cosim.master.components import EVALUATION_FIELDS

#: the eight tangent fields (N/m, N·s/m), in evaluation order
TANGENT_FIELDS = EVALUATION_FIELDS[2:]
#: relative finite-difference steps: positions η_q·C, velocities η_v·C·max(|ω|, 2/Δt).
#: The velocity scale of the convergence test is 260–1600× the film's own C·|ω|
#: at the paper's point (2/Δt ≫ |ω|), hence the smaller η_v; one-sided
#: differences of the paper's film force with these steps are off the exact
#: tangents by ≤ 3e-6 (K) and ≤ 3e-5 (C, gear shaft) relative.
FD_STEP_POSITION = 1e-7
FD_STEP_VELOCITY = 1e-9


@dataclass(frozen=True)
class BearingPorts:
    """The variables of one bearing FMU the master uses (names in that FMU).

    Attributes:
        motion: the inputs fed by the structure's x, y, vx, vy (m, m/s).
        force: the outputs feeding the structure's Fx, Fy (N).
        tangents: the eight outputs feeding Kxx … Cyy, or None (not offered).
    """

    motion: tuple[str, str, str, str]
    force: tuple[str, str]
    tangents: tuple[str, ...] | None = None


class TangentOutputs:
    """Tangents read from the FMU's own outputs (exact, the fast path).

    Args:
        instance: the bearing's :class:`~cosim.master.fmu_components.FMUInstance`.
        ports: its port names (``ports.tangents`` must be set).
    """

    source = "tangent outputs"
    tangents_current = True  # evaluated at every point

    def __init__(self, instance, ports: BearingPorts) -> None:
        self.instance, self.name = instance, instance.name
        self._motion = instance.refs(ports.motion)
        self._outputs = instance.refs([*ports.force, *ports.tangents])
        self._send = instance.real_setter(self._motion)
        self._receive = instance.real_getter(self._outputs, copy=False)

    def evaluate(self, u) -> np.ndarray:
        """The ten values (N, N/m, N·s/m) at u = (x, y, vx, vy) (m, m/s); the
        component's buffer, overwritten by the next call."""
        self._send(u)
        return self._receive()

    def bind(self, u: np.ndarray, out: np.ndarray):
        """``evaluate()`` reading u (4,) and writing out (10,), no copies."""
        send = self.instance.real_setter(self._motion, buffer=u)
        receive = self.instance.real_getter(self._outputs, buffer=out)

        def evaluate() -> None:
            send()
            receive()

        return evaluate


class DirectionalDerivatives:
    """Tangents from fmi2GetDirectionalDerivative (FMI 2.0 §2.1.9): one call
    per motion input j gives ∂(Fx, Fy)/∂u_j; K and C are their negatives."""

    source = "directional derivatives"
    tangents_current = True

    def __init__(self, instance, ports: BearingPorts) -> None:
        self.instance, self.name = instance, instance.name
        motion, force = instance.refs(ports.motion), instance.refs(ports.force)
        self._send = instance.real_setter(motion)
        self._force = instance.real_getter(force, copy=False)
        self._out = np.zeros(len(EVALUATION_FIELDS))
        self._column = np.zeros(2)
        call = instance.raw_call("fmi2GetDirectionalDerivative")
        unknown = (fmi2ValueReference * 2)(*force)
        seed = (fmi2Real * 1)(1.0)
        column = self._column.ctypes.data_as(ctypes.POINTER(fmi2Real))
        self._derivatives = []
        for ref in motion:
            known = (fmi2ValueReference * 1)(ref)
            args = (unknown, ctypes.c_size_t(2), known, ctypes.c_size_t(1), seed, column)
            self._derivatives.append(lambda args=args: call(*args))

    def evaluate(self, u) -> np.ndarray:
        self._send(u)
        out = self._out
        out[:2] = self._force()
        for j, derivative in enumerate(self._derivatives):
            derivative()
            # K = −∂F/∂q: columns x, y → (Kxx, Kyx), (Kxy, Kyy); likewise C
            base = 2 if j < 2 else 6
            out[base + j % 2] = -self._column[0]
            out[base + 2 + j % 2] = -self._column[1]
        return out


class FiniteDifferences:
    """Tangents from one-sided finite differences of the FMU's force, kept.

    The Jacobian is probed at the first evaluation and then kept: the
    evaluations that follow return the film force at their point with the
    kept tangents (``tangents_current`` False), until the master finds that
    Newton stalls on them and calls :meth:`refresh`, which probes again at
    the last point. Positions step by η_q·C towards the bearing centre (away
    from the wall, where the film is undefined), velocities by
    η_v·C·max(|ω|, 2/Δt); a probe that cannot be answered (NaN) is taken on the
    other side.

    Args:
        instance: the bearing's FMUInstance. ports: its port names.
        clearance: radial clearance C (m). velocity_scale: C·max(|ω|, 2/Δt) (m/s).
        restore_state: save the FMU state before the probes and restore it
            after each (an FMU whose answer depends on earlier evaluations).
        steps: (η_q, η_v), dimensionless.
    """

    source = "finite differences"

    def __init__(
        self,
        instance,
        ports: BearingPorts,
        clearance: float,
        velocity_scale: float,
        restore_state: bool = False,
        steps: tuple[float, float] = (FD_STEP_POSITION, FD_STEP_VELOCITY),
    ) -> None:
        self.instance, self.name = instance, instance.name
        self.ports = ports
        self._u = np.zeros(4)
        self._f = np.zeros(2)
        self._send = instance.real_setter(instance.refs(ports.motion), buffer=self._u)
        self._receive = instance.real_getter(instance.refs(ports.force), buffer=self._f)
        q, v = steps[0] * clearance, steps[1] * velocity_scale
        self._steps = np.array([q, q, v, v])
        self.restore_state = restore_state
        self._at = np.zeros(4)  # the point of the last evaluation
        self._out = np.zeros(len(EVALUATION_FIELDS))  # F there, the kept tangents
        self.tangents_current = False
        self.probes = 0  # Jacobians probed

    def _force(self, u) -> np.ndarray:
        self._u[:] = u
        self._send()
        self._receive()
        return self._f

    def evaluate(self, u) -> np.ndarray:
        """Force at u (N) with the kept tangents; probes them the first time."""
        f = self._force(u)
        self._at[:] = u
        out = self._out
        out[:2] = f
        if not self.probes:
            self._probe()
        else:
            self.tangents_current = False
        return out

    def refresh(self) -> np.ndarray:
        """Probe the Jacobian again at the last evaluated point; returns the
        eight tangents there (N/m, N·s/m), also written into the last
        evaluation (kept for the evaluations that follow)."""
        self._probe()
        return self._out[2:].copy()

    def _probe(self) -> None:
        u0, f0 = self._at.copy(), self._out[:2].copy()
        steps = self._steps.copy()
        # positions towards the centre: a journal near the wall stays inside
        steps[:2] *= np.where(u0[:2] > 0, -1.0, 1.0)
        jac = np.empty((2, 4))
        state = self._save() if self.restore_state else None
        try:
            for j in range(4):
                for step in (steps[j], -steps[j]):
                    if state is not None:
                        self._restore(state)
                    u = u0.copy()
                    u[j] += step
                    f = self._force(u)
                    if np.isfinite(f).all():
                        jac[:, j] = (f - f0) / step
                        break
                else:
                    raise NonFiniteOutput(
                        f"bearing {self.name}: no finite force at either side of "
                        f"{self.ports.motion[j]} = {u0[j]!r} (finite-difference step "
                        f"{abs(steps[j]):.3g}): its tangents cannot be built there"
                    )
        finally:
            if state is not None:
                self._restore(state)
                self._free(state)
            else:
                self._force(u0)  # the FMU's inputs back at the evaluated point
        out = self._out
        out[2:6] = -jac[:, :2].ravel()
        out[6:] = -jac[:, 2:].ravel()
        self.tangents_current = True
        self.probes += 1

    # FMU state around the probes (raw FMI calls: the state is an opaque pointer)
    def _save(self):
        state = fmi2FMUstate()
        self.instance.raw_call("fmi2GetFMUstate")(ctypes.byref(state))
        return state

    def _restore(self, state) -> None:
        self.instance.raw_call("fmi2SetFMUstate")(state)

    def _free(self, state) -> None:
        if not self.instance.dead:
            self.instance.raw_call("fmi2FreeFMUstate")(ctypes.byref(state))


def answers_depend_on_history(instance, ports: BearingPorts, u: np.ndarray, probe: np.ndarray):
    """Whether the force at u changes after the FMU was asked at another point.

    Three evaluations: at u, at ``probe``, at u again. A stateless bearing
    (outputs a function of the inputs, as FMI 2.0 direct feedthrough means)
    answers the same bits twice; one that warm-starts an internal solver or
    keeps a history does not, and is probed between FMU-state saves.
    """
    send = instance.real_setter(instance.refs(ports.motion))
    receive = instance.real_getter(instance.refs(ports.force))
    send(u)
    first = receive()
    send(probe)
    receive()
    send(u)
    return not np.array_equal(first, receive())


def bearing_component(
    instance,
    ports: BearingPorts,
    clearance: float,
    velocity_scale: float,
    start: np.ndarray,
):
    """The component of one bearing FMU, with the best Jacobian source it offers.

    Tangent outputs when the SSP connects them and they are not all zero at
    the start point ``start`` (x, y, vx, vy); else directional derivatives
    when the FMU declares them; else finite differences (with FMU-state
    saves when its answers depend on earlier evaluations and it can save
    its state). Returns (component, note): the note says why, for the run's
    summary.
    """
    cs = instance.md.coSimulation
    note = ""
    instance.set(instance.refs(ports.motion), [float(v) for v in start])
    force = instance.get(instance.refs(ports.force))
    bad = [n for n, f in zip(ports.force, force, strict=True) if not np.isfinite(f)]
    if bad:
        said = instance.logged()
        raise NonFiniteOutput(
            f"bearing FMU {instance.name} ({instance.path.name}): force output "
            f"{', '.join(bad)} is {force[ports.force.index(bad[0])]} at the start point "
            f"({', '.join(ports.motion)}) = {tuple(float(v) for v in start)} m, m/s (the "
            "structure's static journal position, at rest, in the bearing's frame): a bearing "
            "FMU must give a finite film force for journal positions inside its clearance"
            + (f"; the FMU said: {said}" if said else "")
        )
    if ports.tangents is not None:
        outputs = TangentOutputs(instance, ports)
        if np.any(outputs.evaluate(start)[2:] != 0.0):
            return outputs, ""
        note = "its tangent outputs are all zero at the start point; "
    if cs is not None and cs.providesDirectionalDerivative:
        component = DirectionalDerivatives(instance, ports)
        try:
            component.evaluate(start)
        except CosimError as err:
            raise CosimError(
                f"bearing FMU {instance.name} ({instance.path.name}) declares "
                f"providesDirectionalDerivative but fmi2GetDirectionalDerivative of "
                f"{', '.join(ports.force)} fails at the start point: {err}"
            ) from None
        return component, note
    step = np.array([clearance, clearance, velocity_scale, velocity_scale]) * 1e-3
    stateful = answers_depend_on_history(instance, ports, start, start + step)
    restore = bool(stateful and cs is not None and cs.canGetAndSetFMUstate)
    if stateful:
        note += (
            "its force depends on earlier evaluations: probed between FMU-state saves; "
            if restore
            else "its force depends on earlier evaluations and it cannot save its state "
            "(canGetAndSetFMUstate): probes may disturb it; "
        )
    component = FiniteDifferences(instance, ports, clearance, velocity_scale, restore)
    return component, note


__all__ = [
    "BearingPorts",
    "DirectionalDerivatives",
    "FiniteDifferences",
    "TangentOutputs",
    "answers_depend_on_history",
    "bearing_component",
]
