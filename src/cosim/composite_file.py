"""A system file's SSP (``cosim build --system FILE.toml``) as a :class:`CoupledSystem`.

The SSP of a system file has one SystemStructure component (the file in its
resources) and one bearing FMU per film bearing; ``cosim run`` runs it with
:func:`cosim.system_cosim.simulate_system_ssp`. :class:`FileCoupledSystem`
starts it with that function's own set-up code —
:func:`cosim.system_cosim.instantiate_system` (the FMUs and their start
values: each bearing's omega from the structure's ``<name>_omega``) and
:func:`cosim.system_cosim.system_setup` (the bearing components, their
convergence scales, the bearing FMUs the master steps — a rolling bearing's
cage — the spring forces, the master with the predictor of the excitation
periods), the run from the structure FMU's own static state — and advances it
with the same master (:class:`cosim.master.master.CoSimulation`) by
communication steps, as :class:`cosim.composite.CoupledSystem` does for the
paper's SSPs.

Outputs: every bearing of the file (spring bearings included, their force
−K q − C q̇ from the file as in results.csv) and every mesh (force,
transmission error), named as the file and results.csv name them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.composite import CoupledSystem, SystemInterface
from cosim.errors import InputError
from cosim.fmi.system_file import mesh_output_names, with_parameters
from cosim.master.coupling import make_coupling
from cosim.master.fmu_components import FMUInstance
from cosim.master.master import evaluate_bearings
from cosim.system_cosim import (
    FILE_PARAMETERS,
    _structure_component,
    bearing_roles,
    instantiate_system,
    system_of,
    system_setup,
)


@dataclass
class _FileRun:
    """The instantiated FMUs of a system SSP (structure first)."""

    structure: FMUInstance
    bearings: list[FMUInstance]

    def close(self) -> None:
        for inst in [self.structure, *self.bearings]:
            inst.close()


def _described(spec):
    """(structure component name, the file's description with the SSP's parameters,
    the structure's start values)."""
    structure = _structure_component(spec)
    _, system = system_of(spec, structure)
    sparams = dict(spec.components[structure].parameters)
    values = {k: v for k, v in sparams.items() if k in FILE_PARAMETERS}
    return structure, with_parameters(system, values), sparams


def _has_clearance(bearing) -> bool:
    """Whether a bearing of a file has a film clearance C (hence ε = |q|/C): not a
    spring, not a rolling bearing (its play may be 0 or a preload)."""
    return bearing.model != "spring" and bearing.rolling is None


def file_interface(spec) -> SystemInterface:
    """The composite's interface of a system SSP: every bearing of the file (a
    clearance, hence ε, for the film bearings only) and every mesh."""
    structure, system, _ = _described(spec)
    return SystemInterface(
        bearings=tuple(b.name for b in system.bearings),
        structure=structure,
        meshes=tuple((force, te) for force, te, _ in mesh_output_names(system)),
        film=tuple(_has_clearance(b) for b in system.bearings),
    )


def file_time_step(spec) -> float:
    """Δt (s) of a system SSP: the fastest mesh's period / steps_per_mesh_period."""
    from cosim.physics.system.model import SystemModel

    return SystemModel(_described(spec)[1]).time_step


class FileCoupledSystem(CoupledSystem):
    """A system file's SSP, instantiated and started, advanced by communication steps.

    As :class:`cosim.composite.CoupledSystem`; here ``motion`` is (N, 4) and
    ``forces`` (N, 2) for the file's N bearings (springs included), ``mesh_force``
    and ``transmission_error`` (M,) for its M meshes, ``clearances`` (N,) NaN for
    a spring or a rolling bearing (no ε).
    """

    def __init__(self, spec, coupling: str = "newton", tolerance: float = 1e-9) -> None:
        from cosim.physics.system.model import SystemModel

        if not (tolerance > 0.0 and math.isfinite(tolerance)):
            raise InputError(f"tolerance = {tolerance!r} must be a finite number > 0")
        algo = make_coupling(coupling)
        structure_name, system, sparams = _described(spec)
        roles = bearing_roles(spec, structure_name, system)
        model = SystemModel(system)
        # the FMUs and their start values as cosim run sets them (simulate_system_ssp)
        instances = instantiate_system(spec, structure_name, system, sparams, model, roles)
        self.run = _FileRun(instances[0], instances[1:])
        try:
            self._start_file(model, system, roles, algo, tolerance)
        except BaseException:
            self.run.close()
            raise

    def _start_file(self, model, system, roles, algo, tolerance: float) -> None:
        """As :func:`cosim.system_cosim._run` starts a run (the same set-up code)."""
        self.dt = model.time_step
        setup = system_setup(model, system, self.run.structure, self.run.bearings, roles, self.dt)
        self.structure, self.bearings, self._setup = setup.structure, setup.bearings, setup
        forces = evaluate_bearings(self.bearings, self.structure.interface_outputs())[:, :2]
        self.master = setup.master(algo, tolerance)
        # ε's clearance: NaN for a spring and a rolling bearing (no ε output)
        self.clearances = np.array(
            [b.clearance if _has_clearance(b) else np.nan for b in system.bearings], float
        )
        self.time = 0.0
        self.iterations = 0
        self._accept(forces)

    def _accept(self, film_forces: np.ndarray) -> None:
        """Every bearing's force as results.csv has it: the film bearings' converged
        forces, the springs' −K q − C q̇ at the structure's motion."""
        self.motion = self.structure.all_motion()
        self.mesh_force, self.transmission_error = self.structure.monitors()
        self.forces = self._setup.bearing_forces(self.motion, film_forces).copy()


__all__ = ["FileCoupledSystem", "file_interface", "file_time_step"]
