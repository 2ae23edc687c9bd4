"""The coupled system of an SSP as one steppable object (the composite FMU's engine).

:class:`CoupledSystem` loads an SSP system through the code ``cosim run``
uses (:func:`cosim.io.ssp.load_system`, :func:`cosim.cosimulation.identify_roles`,
:func:`cosim.cosimulation.instantiate`), starts it the way
:func:`cosim.cosimulation.simulate` does (each bearing's Jacobian source, the
coupled static equilibrium through the FMUs, the periodic predictor) and
advances it by communication steps with :class:`cosim.master.master.CoSimulation`:
the iterated coupling at every Newmark step, with its step control. A
communication step H is cut as the structure FMU cuts it
(:func:`cosim.stepping.communication_sub_steps`).

The SSP of a system file (``cosim build --system``) runs as
:class:`cosim.composite_file.FileCoupledSystem`, a subclass started as ``cosim
run`` starts such an SSP; :func:`coupled_system` picks the class.

The composite FMU (``fmus/cosim_composite_fmu.py``, ``cosim build --composite``)
is a thin shell around these classes. The state of the whole system — the inner
FMUs' serialised states and the master's own (predictor history, coupling and
convergence memory, kept bearing tangents) — can be saved and restored
(:meth:`CoupledSystem.get_state`, :meth:`CoupledSystem.set_state`).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from cosim.cosimulation import (
    PLAIN_FLAG,
    CoSimRun,
    Roles,
    bearing_setup,
    identify_roles,
    instantiate,
)
from cosim.errors import CosimError, InputError
from cosim.io.ssp import load_system
from cosim.master.convergence import excitation_predictor
from cosim.master.coupling import make_coupling
from cosim.master.fmu_components import FMUInstance, FMUStructure
from cosim.master.master import (
    CoSimulation,
    TimedBearings,
    coupled_static_equilibrium,
    evaluate_bearings,
)
from cosim.stepping import STEP_MATCH, communication_sub_steps

#: the SSP archive's name in the composite FMU's resources
SYSTEM_FILE = "system.ssp"
#: the coupling parameter's codes (Integer parameter ``coupling`` of the composite FMU)
COUPLING_CODES = ("newton", "aitken", "iqn-ils", "explicit")


@dataclass(frozen=True)
class SystemInterface:
    """What the composite FMU offers of a system.

    Attributes:
        bearings: the bearing names, in the order of the outputs (a paper SSP: its
            bearing component names, bearing 1 first; a system file's SSP: the
            file's bearing names).
        structure: the structure component's name.
        meshes: per mesh, the names of its force (N) and transmission error (m).
        film: per bearing, whether it has a film clearance (an ``_eps`` output; a
            spring or rolling-element bearing has none); None: all.
    """

    bearings: tuple[str, ...]
    structure: str
    meshes: tuple[tuple[str, str], ...] = (("mesh_force", "transmission_error"),)
    film: tuple[bool, ...] | None = None


def is_file_system(spec) -> bool:
    """Whether a loaded SSP is a system file's (a SystemStructure component)."""
    from cosim.fmi.system_file import SYSTEM_FMU

    return any(c.model_description.modelName == SYSTEM_FMU for c in spec.components.values())


def system_interface(spec) -> SystemInterface:
    """The interface of a loaded SSP system (:class:`SystemInterface`)."""
    if is_file_system(spec):
        from cosim.composite_file import file_interface

        return file_interface(spec)
    roles = identify_roles(spec)
    film = tuple(_is_plain(spec.components[name]) for name in roles.bearings)
    return SystemInterface(roles.bearings, roles.structure, film=film)


def _is_plain(component) -> bool:
    """Whether an SSP's bearing component is a plain journal bearing (a film
    clearance, hence ε): its ``plain_bearing`` value (the SSP's, else the FMU's
    start; a rolling-element bearing's is false), plain without one."""
    value = component.parameters.get(PLAIN_FLAG)
    if value is None:
        var = next((v for v in component.model_description.modelVariables
                    if v.name == PLAIN_FLAG), None)  # fmt: skip
        value = True if var is None or var.start is None else var.start
    return str(value).strip().lower() not in ("false", "0", "0.0")


@lru_cache(maxsize=1)
def _blas_controller():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def single_threaded_blas():
    """A context in which BLAS runs on one thread (restored after). The matrices of
    the set-up and of a step are a few hundred wide at most: BLAS threads only
    contend for the cores (OpenBLAS's spinning threads cost the composite's start
    about 0.1 s of CPU), as in :class:`cosim.physics.structure.GearShaftModel`."""
    return _blas_controller().limit(limits=1, user_api="blas")


def coupled_system(spec, coupling: str = "newton", tolerance: float = 1e-9) -> CoupledSystem:
    """The system of a loaded SSP, instantiated and started (BLAS on one thread): a
    :class:`CoupledSystem` (a system file's SSP:
    :class:`cosim.composite_file.FileCoupledSystem`)."""
    with single_threaded_blas():
        if is_file_system(spec):
            from cosim.composite_file import FileCoupledSystem

            return FileCoupledSystem(spec, coupling, tolerance)
        return CoupledSystem(spec, coupling, tolerance)


@dataclass(frozen=True)
class SystemOutputs:
    """The outputs of a :class:`CoupledSystem` at one time, kept after it is closed."""

    time: float
    motion: np.ndarray
    forces: np.ndarray
    mesh_force: float | np.ndarray
    transmission_error: float | np.ndarray
    iterations: int
    clearances: np.ndarray

    @property
    def eps(self) -> np.ndarray:
        """Eccentricity ratio |(x, y)|/C of each journal (N,)."""
        return np.hypot(self.motion[:, 0], self.motion[:, 1]) / self.clearances


def system_time_step(spec) -> float:
    """The structure's Newmark step Δt (s) from the system's structure parameters."""
    from cosim.fmi.system import system_parameters

    if is_file_system(spec):
        from cosim.composite_file import file_time_step

        return file_time_step(spec)

    structure = identify_roles(spec).structure
    return system_parameters(dict(spec.components[structure].parameters)).time_step


def _fmu_state_bytes(instance: FMUInstance) -> bytes | None:
    """The serialised FMU state of an instance, or None where the FMU cannot serialise."""
    cs = instance.md.coSimulation
    if not (cs.canGetAndSetFMUstate and cs.canSerializeFMUstate):
        return None
    fmu = instance.fmu
    state = fmu.getFMUstate()
    try:
        return bytes(fmu.serializeFMUstate(state))
    finally:
        fmu.freeFMUstate(state)


def _restore_fmu_state(instance: FMUInstance, data: bytes | None) -> None:
    if data is None:
        return
    fmu = instance.fmu
    state = fmu.deSerializeFMUstate(data)
    try:
        fmu.setFMUstate(state)
    finally:
        fmu.freeFMUstate(state)


def _component_memory(comp) -> dict:
    """The plain values a bearing component keeps between evaluations (kept
    tangents, the last point): numpy arrays, numbers and flags of its ``__dict__``."""
    return {
        k: v.copy() if isinstance(v, np.ndarray) else v
        for k, v in vars(comp).items()
        if isinstance(v, (np.ndarray, bool, int, float))
    }


def _restore_component_memory(comp, memory: dict) -> None:
    for k, v in memory.items():
        if isinstance(v, np.ndarray):
            getattr(comp, k)[...] = v  # in place: the arrays are bound to FMI calls
        else:
            setattr(comp, k, v)


class CoupledSystem:
    """An SSP system, instantiated and started, advanced by communication steps.

    Args:
        spec: the loaded system (:func:`cosim.io.ssp.load_system`).
        coupling: newton, aitken, iqn-ils or explicit.
        tolerance: relative interface tolerance of the master.

    Attributes:
        time: s. dt: the structure's Newmark step (s). interface: the bearing names.
        motion: journal motion per bearing (4, 4): x, y (m), vx, vy (m/s).
        forces: film force on each journal (4, 2), N. mesh_force (N),
        transmission_error (m), iterations (of the last Newmark step).
    """

    def __init__(self, spec, coupling: str = "newton", tolerance: float = 1e-9) -> None:
        if not (tolerance > 0.0 and math.isfinite(tolerance)):
            raise InputError(f"tolerance = {tolerance!r} must be a finite number > 0")
        algo = make_coupling(coupling)
        self.roles: Roles = identify_roles(spec)
        self.run: CoSimRun = instantiate(spec, self.roles)
        try:
            self._start(algo, tolerance)
        except BaseException:
            self.run.close()
            raise

    def _start(self, algo, tolerance: float) -> None:
        """As :func:`cosim.cosimulation._run` starts a run."""
        run = self.run
        structure = FMUStructure(run.structure)
        get = run.structure.value
        steps_per_period = int(get("steps_per_mesh_period"))
        z1 = int(get("teeth_pinion"))
        self.dt = 2 * np.pi / (abs(run.speeds[0]) * z1) / steps_per_period
        bearings, _, timed = bearing_setup(run, structure, self.dt)
        revolution = steps_per_period * z1
        predictor = excitation_predictor([steps_per_period], revolution) if algo.iterative else None
        if run.params.get("equilibrium_from_inputs"):
            forces = coupled_static_equilibrium(structure, bearings, run.clearances).forces
        else:  # a structure FMU without the parameter: its own static state
            structure.exit_initialization()
            forces = evaluate_bearings(bearings, structure.interface_outputs())[:, :2]
        self.structure, self.bearings = structure, bearings
        self.master = CoSimulation(
            structure, bearings, algo, run.clearances, run.speeds, tolerance, predictor=predictor,
            timed=TimedBearings(timed),
        )  # fmt: skip
        # ε's clearance: NaN for a rolling bearing (its play may be 0: no ε output)
        self.clearances = np.where(
            [inst.value(PLAIN_FLAG) if PLAIN_FLAG in inst.variables else True
             for inst in run.bearings], run.clearances, np.nan,
        )  # fmt: skip
        self.time = 0.0
        self.iterations = 0
        self._accept(forces)

    def _read_structure(self) -> None:
        self.motion = self.structure.interface_outputs()
        self.mesh_force, self.transmission_error = self.structure.monitors()

    @property
    def eps(self) -> np.ndarray:
        """Eccentricity ratio |(x, y)|/C of each journal (N,)."""
        return np.hypot(self.motion[:, 0], self.motion[:, 1]) / self.clearances

    def outputs(self) -> SystemOutputs:
        """A copy of the current outputs."""
        return SystemOutputs(
            self.time, self.motion.copy(), self.forces.copy(), self.mesh_force,
            self.transmission_error, self.iterations, self.clearances.copy(),
        )  # fmt: skip

    def advance(self, step_size: float) -> None:
        """Advance by one communication step (s), cut into Newmark steps as
        :func:`cosim.stepping.communication_sub_steps` says.

        Raises CosimError (from the master) when a Newmark step fails after
        its halvings; the steps already accepted stay.
        """
        count, h = communication_sub_steps(step_size, self.dt)
        if count == 0:
            self.time += step_size
            return
        with single_threaded_blas():
            self._advance(count, h, step_size)

    def _advance(self, count: int, h: float, step_size: float) -> None:
        start = self.time
        for k in range(count):
            t = start + k * h
            self.master.step(t, h)
            self.iterations = self.master.last_iterations
            self.time = start + (k + 1) * h if k + 1 < count else start + step_size
            self._accept(self.master.last_forces)

    def _accept(self, film_forces: np.ndarray) -> None:
        """The outputs after an accepted step: the converged forces, the structure's motion."""
        self.forces = np.array(film_forces, dtype=float)
        self._read_structure()

    # -- state ---------------------------------------------------------------

    def get_state(self) -> dict:
        """The whole system's state: picklable (bytes of the inner FMU states,
        the master's memory, this object's outputs)."""
        m = self.master
        return {
            "structure": _fmu_state_bytes(self.run.structure),
            "bearings": [_fmu_state_bytes(inst) for inst in self.run.bearings],
            "components": [_component_memory(c) for c in self.bearings],
            "master": copy.deepcopy(
                {
                    "predictor": m.predictor,
                    "coupling": m.coupling,
                    "quadratic": m.quadratic,
                    "first_update": m.first_update,
                    "step_control": m.step_control,
                    "last_forces": m.last_forces,
                    "last_iterations": m.last_iterations,
                }
            ),
            "outputs": (
                self.time,
                self.iterations,
                self.forces.copy(),
                self.motion.copy(),
                self.mesh_force,
                self.transmission_error,
            ),  # fmt: skip
        }

    def set_state(self, state: dict) -> None:
        """Restore a state of :meth:`get_state` (the state is not consumed)."""
        if state["structure"] is None:
            raise CosimError("the structure FMU cannot serialise its state: no restore")
        _restore_fmu_state(self.run.structure, state["structure"])
        self.structure._outputs = None  # (FMUStructure.set_state's cache reset)
        for inst, data in zip(self.run.bearings, state["bearings"], strict=True):
            _restore_fmu_state(inst, data)
        for comp, memory in zip(self.bearings, state["components"], strict=True):
            _restore_component_memory(comp, memory)
        saved = copy.deepcopy(state["master"])
        m = self.master
        m.predictor, m.coupling = saved["predictor"], saved["coupling"]
        m.quadratic = saved["quadratic"]
        m.first_update = saved.get("first_update", m.first_update)
        m.step_control = saved["step_control"]
        m.last_forces, m.last_iterations = saved["last_forces"], saved["last_iterations"]
        time, iterations, forces, motion, mesh_force, te = state["outputs"]
        self.time, self.iterations = time, iterations
        self.forces, self.motion = forces.copy(), motion.copy()
        self.mesh_force, self.transmission_error = mesh_force, te

    def close(self) -> None:
        """Terminate and free the inner FMUs (once)."""
        run, self.run = getattr(self, "run", None), None
        if run is not None:
            run.close()


def open_system(path: Path | str, workdir: Path | str | None = None):
    """Load an SSP system as ``cosim run`` does (:func:`cosim.io.ssp.load_system`)."""
    return load_system(Path(path), workdir)


__all__ = [
    "COUPLING_CODES",
    "CoupledSystem",
    "STEP_MATCH",
    "SYSTEM_FILE",
    "SystemInterface",
    "SystemOutputs",
    "coupled_system",
    "is_file_system",
    "single_threaded_blas",
    "open_system",
    "system_interface",
    "system_time_step",
]
