"""A system file's SSP (``cosim build --system FILE.toml``) as a :class:`CoupledSystem`.

The SSP of a system file has one SystemStructure component (the file in its
resources) and one bearing FMU per film bearing; ``cosim run`` runs it with
:func:`cosim.system_cosim.simulate_system_ssp`. :class:`FileCoupledSystem`
starts it the same way — the structure's start values from the SSP, each film
bearing's component, ports and omega found from the connections
(:func:`cosim.system_cosim.bearing_roles`), the bearing FMUs' start values as
that function sets them, the run from the structure FMU's own static state,
the periodic predictor for one mesh only — and advances it with the same
master (:class:`cosim.master.master.CoSimulation`) by communication steps, as
:class:`cosim.composite.CoupledSystem` does for the paper's SSPs.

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
from cosim.fmi.system_file import film_bearings, mesh_output_names, with_parameters
from cosim.master.convergence import PeriodicPredictor, velocity_scales
from cosim.master.coupling import make_coupling
from cosim.master.fmu_components import FMUInstance
from cosim.master.jacobian import bearing_component
from cosim.master.master import CoSimulation, evaluate_bearings
from cosim.system_cosim import SystemFMUStructure, _structure_component, bearing_roles, system_of

#: the structure parameters that override the file (as simulate_system_ssp applies them)
_FILE_PARAMETERS = ("speed", "torque", "damping_ratio", "steps_per_mesh_period", "gravity")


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
    values = {k: v for k, v in sparams.items() if k in _FILE_PARAMETERS}
    return structure, with_parameters(system, values), sparams


def file_interface(spec) -> SystemInterface:
    """The composite's interface of a system SSP: every bearing of the file (a
    clearance, hence ε, for the film bearings only) and every mesh."""
    structure, system, _ = _described(spec)
    film = set(film_bearings(system))
    return SystemInterface(
        bearings=tuple(b.name for b in system.bearings),
        structure=structure,
        meshes=tuple((force, te) for force, te, _ in mesh_output_names(system)),
        film=tuple(b in film for b in range(len(system.bearings))),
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
    a spring bearing.
    """

    def __init__(self, spec, coupling: str = "newton", tolerance: float = 1e-9) -> None:
        from cosim.physics.system.model import SystemModel

        if not (tolerance > 0.0 and math.isfinite(tolerance)):
            raise InputError(f"tolerance = {tolerance!r} must be a finite number > 0")
        algo = make_coupling(coupling)
        structure_name, system, sparams = _described(spec)
        roles = bearing_roles(spec, structure_name, system)
        model = SystemModel(system)
        film = film_bearings(system)
        instances: list[FMUInstance] = []
        try:
            # the start values as cosim.system_cosim.simulate_system_ssp sets them
            sinst = FMUInstance(spec.components[structure_name].fmu, structure_name, sparams)
            instances.append(sinst)
            for (comp, _, omega), b in zip(roles, film, strict=True):
                params = dict(spec.components[comp].parameters)
                variables = {v.name for v in spec.components[comp].model_description.modelVariables}
                if omega is not None:
                    params[omega] = float(sinst.value(f"{system.bearings[b].name}_omega"))
                elif "omega" in variables:
                    params["omega"] = float(model.bearing_speed(b))
                if "static_load_x" in variables:
                    load = model.static.loads[b]
                    params["static_load_x"] = float(load[0])
                    params["static_load_y"] = float(load[1])
                params = {k: v for k, v in params.items() if k in variables}
                instances.append(FMUInstance(spec.components[comp].fmu, comp, params))
        except BaseException:
            for inst in instances:
                inst.close()
            raise
        self.run = _FileRun(instances[0], instances[1:])
        try:
            self._start_file(model, system, roles, algo, tolerance)
        except BaseException:
            self.run.close()
            raise

    def _start_file(self, model, system, roles, algo, tolerance: float) -> None:
        """As :func:`cosim.system_cosim._run` starts a run."""
        structure = SystemFMUStructure(self.run.structure, system)
        film = structure.film
        clearances = np.array([system.bearings[b].clearance for b in film])
        speeds = np.array([model.bearing_speed(b) for b in film])
        self.dt = model.time_step
        start = structure.interface_outputs()
        start[:, 2:] = 0.0
        scales = velocity_scales(clearances, speeds, self.dt)
        bearings = [
            bearing_component(inst, ports, clearances[k], scales[k], start[k])[0]
            for k, (inst, (_, ports, _)) in enumerate(zip(self.run.bearings, roles, strict=True))
        ]
        forces = evaluate_bearings(bearings, structure.interface_outputs())[:, :2]
        periodic = algo.iterative and len(system.meshes) == 1
        predictor = PeriodicPredictor(model.steps_per_mesh_period) if periodic else None
        self.structure, self.bearings = structure, bearings
        self.master = CoSimulation(
            structure, bearings, algo, clearances, speeds, tolerance, predictor=predictor
        )
        self._film = np.array(film, dtype=int)
        self._springs = [i for i, b in enumerate(system.bearings) if b.model == "spring"]
        self._k_spring = np.array(
            [system.bearings[i].stiffness for i in self._springs], float
        ).reshape(-1, 2, 2)
        self._c_spring = np.array(
            [system.bearings[i].damping for i in self._springs], float
        ).reshape(-1, 2, 2)
        self.clearances = np.full(len(system.bearings), np.nan)
        self.clearances[self._film] = clearances
        self.time = 0.0
        self.iterations = 0
        self._accept(forces)

    def _accept(self, film_forces: np.ndarray) -> None:
        """Every bearing's force as results.csv has it: the film bearings' converged
        forces, the springs' −K q − C q̇ at the structure's motion."""
        self.motion = self.structure.all_motion()
        self.mesh_force, self.transmission_error = self.structure.monitors()
        forces = np.zeros((len(self.motion), 2))
        forces[self._film] = film_forces
        if self._springs:
            q, v = self.motion[self._springs, :2], self.motion[self._springs, 2:]
            forces[self._springs] = -np.einsum("bij,bj->bi", self._k_spring, q) - np.einsum(
                "bij,bj->bi", self._c_spring, v
            )
        self.forces = forces


__all__ = ["FileCoupledSystem", "file_interface", "file_time_step"]
