"""GearTransmission: a whole SSP system (structure + bearing FMUs) as one FMI 2.0 CS FMU.

A thin shell around :class:`cosim.composite.CoupledSystem`: the SSP archive
the FMU was built from (``cosim build --composite SYSTEM.ssp``) sits in the
resources as ``system.ssp``, with its FMUs and .ssv parameter values. At
instantiation the system is loaded through the code ``cosim run`` uses; at
exitInitializationMode its FMUs are instantiated (through fmpy, in this
process: the inner FMUs run their own code) and started in the coupled
static equilibrium; every doStep runs the project's master — the iterated
coupling at every Newmark step, with its step halving — over the
communication step, cut as the structure FMU cuts it (H = nΔt: n steps of
Δt; other H: ceil(H/Δt) equal steps; H < 1e-9·Δt: the time moves, the state
stays).

Parameters: ``tolerance`` (the master's relative interface tolerance) and
``coupling`` (Integer: 0 newton, 1 aitken, 2 iqn-ils, 3 explicit). Outputs per
bearing component NAME: NAME_x, NAME_y, NAME_vx, NAME_vy (journal motion),
NAME_Fx, NAME_Fy (film force on the journal, converged), NAME_eps
(eccentricity ratio; none for a rolling-element bearing, whose play may be 0);
mesh_force, transmission_error; coupling_iterations (of the last Newmark step).
The SSP of a system file (``cosim build --system``, a SystemStructure
component) runs as ``cosim run`` runs it
(:class:`cosim.composite_file.FileCoupledSystem`): NAME is then each of the
file's bearings (a spring or a rolling bearing: no NAME_eps; a spring's force
is −K q − C q̇), and each mesh M gives M_force and M_transmission_error (a mesh
named ``mesh``: mesh_force, transmission_error). No inputs: the structure's
inputs the SSP leaves unconnected (today none) would become inputs.

The FMU state (fmi2Get/SetFMUstate, serialisable) is the whole system's: the
inner FMUs' serialised states plus the master's memory. fmi2Reset builds a
new slave (pythonfmu 0.7): the inner FMUs of the old one are freed.
"""

import sys
from pathlib import Path

# The slave's folder (the FMU's resources) holds the bootstrap and the bundled cosim.
sys.path.insert(0, str(Path(__file__).resolve().parent))
from cosim_fmu_bootstrap import release, use_bundled  # noqa: E402

sys.path.pop(0)
_ADDED = use_bundled(__file__)

import numpy as np  # noqa: E402
from pythonfmu import DefaultExperiment, Fmi2Slave  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from cosim.composite import (  # noqa: E402
    COUPLING_CODES,
    SYSTEM_FILE,
    CoupledSystem,
    coupled_system,
    open_system,
    system_interface,
    system_time_step,
)
from cosim.errors import CosimError  # noqa: E402
from cosim.fmi.ports import Ports, state_from_bytes, state_to_bytes  # noqa: E402

release(__file__, _ADDED)

MOTION = (("x", "m", "horizontal"), ("y", "m", "vertical"), ("vx", "m/s", "horizontal"),
          ("vy", "m/s", "vertical"))  # fmt: skip


class GearTransmission(Fmi2Slave):
    """The SSP's gear-shaft-bearing system with the iterated coupling inside, SI units."""

    author = "cosim"
    description = (
        "Gear transmission (structure FMU + one bearing FMU per bearing, from an SSP) as one "
        "co-simulation FMU: each doStep runs the cosim master, iterating the coupling at every "
        "Newmark step (Newton on the interface by default) with step halving. Communication "
        "steps H = n dt run n Newmark steps, other H ceil(H/dt) equal steps, H < 1e-9 dt "
        "leaves the state. Outputs: journal motion, film force and eccentricity per bearing, "
        "mesh force, transmission error."
    )

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._spec = open_system(Path(self.resources) / SYSTEM_FILE)
        interface = system_interface(self._spec)
        if not (Path(self.resources).parent / "modelDescription.xml").is_file():
            # building (pythonfmu reads the default experiment from this instance); an
            # importer never reads it, and a system file's Δt costs a model build
            dt = system_time_step(self._spec)
            self.default_experiment = DefaultExperiment(0.0, 128 * dt, dt)
        self._tolerance = 1e-9
        self._coupling = 0
        self._system = None
        self._final = None  # the outputs at fmi2Terminate (the inner FMUs are freed)
        self._failed = ""
        ports = Ports(self)
        ports.parameter(
            "tolerance", "1", "relative interface tolerance of the coupling (> 0)",
            lambda: self._tolerance, self._set_parameter("_tolerance"), float,
        )  # fmt: skip
        ports.parameter(
            "coupling", None, "coupling: 0 newton, 1 aitken, 2 iqn-ils, 3 explicit (one pass)",
            lambda: self._coupling, self._set_parameter("_coupling"), int,
        )  # fmt: skip
        for b, name in enumerate(interface.bearings):
            for j, (q, unit, axis) in enumerate(MOTION):
                what = "position" if j < 2 else "velocity"
                ports.output(f"{name}_{q}", unit, f"{name}: journal {what}, {axis}",
                             self._motion_getter(b, j))  # fmt: skip
            for j, q in enumerate(("Fx", "Fy")):
                ports.output(f"{name}_{q}", "N", f"{name}: film force on the journal ({q[1]})",
                             self._force_getter(b, j))  # fmt: skip
            if interface.film is None or interface.film[b]:  # (a spring, a rolling: no C)
                ports.output(f"{name}_eps", "1", f"{name}: eccentricity ratio |(x, y)|/C",
                             self._eps_getter(b))  # fmt: skip
        for m, (force, te) in enumerate(interface.meshes):
            what = "gear mesh" if len(interface.meshes) == 1 else f"mesh {force[:-6]}"
            ports.output(force, "N", f"{what}: mesh force", self._mesh_getter(m, 0))
            ports.output(te, "m", f"{what}: transmission error", self._mesh_getter(m, 1))
        ports.output("coupling_iterations", "1", "coupling iterations of the last Newmark step",
                     lambda: float(self._started().iterations))  # fmt: skip
        ports.initial_depends_on_inputs = False
        self.ports = ports

    # -- variables -----------------------------------------------------------

    def _set_parameter(self, attribute: str):
        def setter(value) -> None:
            setattr(self, attribute, value)
            self._final = None
            self._close()  # (Initialization Mode: the system starts with the new value)

        return setter

    def _motion_getter(self, b: int, j: int):
        return lambda: float(self._started().motion[b, j])

    def _force_getter(self, b: int, j: int):
        return lambda: float(self._started().forces[b, j])

    def _eps_getter(self, b: int):
        return lambda: float(self._started().eps[b])

    def _mesh_getter(self, m: int, j: int):
        def getter() -> float:
            system = self._started()
            value = system.mesh_force if j == 0 else system.transmission_error
            return float(np.atleast_1d(value)[m])

        return getter

    # -- the system ----------------------------------------------------------

    def _started(self) -> CoupledSystem:
        if self._system is None and self._final is not None:
            return self._final  # after fmi2Terminate: the last outputs stay readable
        if self._system is None:
            code = int(self._coupling)
            if not 0 <= code < len(COUPLING_CODES):
                message = f"coupling = {code}: choose 0 newton, 1 aitken, 2 iqn-ils, 3 explicit"
                self.log(f"{self.instance_name}: {message}", Fmi2Status.error)
                raise CosimError(message)
            try:
                coupling, tolerance = COUPLING_CODES[code], float(self._tolerance)
                self._system = coupled_system(self._spec, coupling, tolerance)
            except CosimError as err:
                self.log(f"{self.instance_name}: {err}", Fmi2Status.error)
                raise
        return self._system

    def _live(self, call: str) -> CoupledSystem:
        """The running system; after fmi2Terminate an error (FMI 2.0 allows only reads)."""
        system = self._started()
        if not isinstance(system, CoupledSystem):
            message = f"{call} after fmi2Terminate: call fmi2Reset first"
            self.log(f"{self.instance_name}: {message}", Fmi2Status.error)
            raise CosimError(message)
        return system

    def exit_initialization_mode(self) -> None:
        self._started()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failed:
            self.log(f"{self.instance_name}: doStep refused: {self._failed}", Fmi2Status.error)
            return False
        if not step_size >= 0.0:
            self.log(f"{self.instance_name}: doStep with step size {step_size!r} s: it must be "
                     ">= 0", Fmi2Status.error)  # fmt: skip
            return False
        if self._final is not None:
            self.log(f"{self.instance_name}: doStep after fmi2Terminate", Fmi2Status.error)
            return False
        system = self._started()
        try:
            system.advance(step_size)
        except CosimError as err:
            self._failed = f"the step at t = {current_time:.9g} s failed: {err}"
            self.log(f"{self.instance_name}: {self._failed}", Fmi2Status.error)
            return False
        return True

    def terminate(self) -> None:
        if self._system is not None:
            self._final = self._system.outputs()
        self._close()

    def _close(self) -> None:
        system, self._system = self._system, None
        if system is not None:
            system.close()

    def __del__(self) -> None:  # fmi2FreeInstance, fmi2Reset (pythonfmu 0.7 drops the slave)
        self._close()

    # -- FMU state -----------------------------------------------------------

    def _get_fmu_state(self) -> dict:
        return {"system": self._live("fmi2GetFMUstate").get_state(), "failed": self._failed}

    def _set_fmu_state(self, state: dict) -> None:
        self._live("fmi2SetFMUstate").set_state(state["system"])
        self._failed = state["failed"]

    _fmu_state_to_bytes = staticmethod(state_to_bytes)
    _fmu_state_from_bytes = staticmethod(state_from_bytes)
