"""Co-simulation of a system file's SSP (issue 19): N bearings, M meshes, through the FMUs.

The SSP of ``cosim build --system FILE`` (:mod:`cosim.fmi.system_build`) has one
SystemStructure component carrying the file and one bearing FMU per film
bearing. The master here reads the file from the structure FMU, finds each
film bearing's component from the connections of ``structure.<name>_x``
(the same minimal contract as the paper's SSPs: four motion inputs, two force
outputs, optionally the eight tangents and ``<name>_omega``), and runs
:class:`cosim.master.master.CoSimulation` on them: the same couplings (newton,
aitken, iqn-ils, explicit), step control and convergence tests as the paper's
four bearings. The run starts from the structure's static state (the file's
own bearing models, which the project's bearing FMUs evaluate); results.csv
has the monolithic run's columns (per bearing and mesh name; spring bearings'
forces −K q − C q̇ from the file; per ``[[mounts]]`` pedestal its ``<mount>_x … _vy``
from the structure FMU's outputs of those names).

:func:`system_ssp_path` builds a system file's SSP once per file content into
``$COSIM_CACHE/systems`` (``cosim run FILE.toml --engine cosim``).
"""

from __future__ import annotations

import hashlib
import os
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.errors import CosimError, InputError, RunFailed
from cosim.fmi.system import BEARING_INPUT_FIELDS
from cosim.fmi.system_file import (
    MOTION_FIELDS,
    SYSTEM_FMU,
    SYSTEM_RESOURCE,
    film_bearings,
    mesh_output_names,
    read_system,
    with_parameters,
)
from cosim.io.recorder import RunRecorder
from cosim.master.convergence import excitation_predictor, velocity_scales
from cosim.master.coupling import make_coupling
from cosim.master.fmu_components import FMUInstance, StructureComponent
from cosim.master.jacobian import TANGENT_FIELDS, BearingPorts, bearing_component
from cosim.master.master import (
    CoSimulation,
    TimedBearings,
    evaluate_bearings,
    follows_its_own_time,
)
from cosim.monolithic import system_run_layout
from cosim.physics.structure import affine_arrays, affine_forces_at


def _rows_of(indices: list[int]) -> slice | np.ndarray:
    """The rows ``indices`` of an array as a slice when they are a run (indexing then
    gives a view), else as an index array."""
    first, n = (indices or [0])[0], len(indices)
    if indices == list(range(first, first + n)):
        return slice(first, first + n)
    return np.array(indices, np.intp)


class SystemFMUStructure(StructureComponent):
    """The SystemStructure FMU as a master component (the film bearings' interface).

    All film-bearing inputs go in one fmi2SetReal; every bearing's motion and
    every mesh's force and TE come back in one fmi2GetReal per step.
    """

    def __init__(self, instance: FMUInstance, system) -> None:
        names = [b.name for b in system.bearings]
        self.film = film_bearings(system)
        self.n_bearings, self.n_meshes = len(names), len(system.meshes)
        self._film_rows = _rows_of(self.film)  # (the film bearings' rows of the motion)
        width = len(BEARING_INPUT_FIELDS)
        inputs = np.zeros((len(self.film), width))
        fields = [f for f, _, _ in BEARING_INPUT_FIELDS]
        send = instance.real_setter(
            instance.refs([f"{names[b]}_{f}" for b in self.film for f in fields]),
            buffer=inputs.reshape(-1),
        )
        outs = [f"{n}_{f}" for n in names for f in MOTION_FIELDS]
        outs += [n for force, te, _ in mesh_output_names(system) for n in (force, te)]
        self.n_mounts = len(system.mounts)
        outs += [f"{m.name}_{f}" for m in system.mounts for f in MOTION_FIELDS]
        self._bind(instance, inputs, send, instance.real_getter(instance.refs(outs), copy=False))

    def all_motion(self) -> np.ndarray:
        """Every bearing's (x, y, vx, vy), (N, 4) m, m/s."""
        return self._read()[: 4 * self.n_bearings].reshape(self.n_bearings, 4).copy()

    def interface_outputs(self) -> np.ndarray:
        """The film bearings' (x, y, vx, vy), (N_film, 4)."""
        motion = self._read()[: 4 * self.n_bearings].reshape(self.n_bearings, 4)
        return motion[self._film_rows].copy()

    def monitors(self) -> tuple[np.ndarray, np.ndarray]:
        """Per mesh force (N) and transmission error (m)."""
        start = 4 * self.n_bearings
        block = self._read()[start : start + 2 * self.n_meshes].reshape(self.n_meshes, 2)
        return block[:, 0].copy(), block[:, 1].copy()

    def mount_motion(self) -> tuple[np.ndarray, np.ndarray]:
        """Each pedestal's displacement (m) and velocity (m/s), (mounts, 2) each."""
        start = 4 * self.n_bearings + 2 * self.n_meshes
        block = self._read()[start : start + 4 * self.n_mounts].reshape(self.n_mounts, 4)
        return block[:, :2].copy(), block[:, 2:].copy()


def _structure_component(spec) -> str:
    found = [n for n, c in spec.components.items() if c.model_description.modelName == SYSTEM_FMU]
    if len(found) != 1:
        raise InputError(
            f"{spec.path}: a system SSP has one {SYSTEM_FMU} component (cosim build --system "
            f"FILE.toml); this one has {len(found)}"
        )
    return found[0]


def is_system_ssp(spec) -> bool:
    """Whether an SSP's structure is a SystemStructure FMU (a system file's SSP)."""
    return any(c.model_description.modelName == SYSTEM_FMU for c in spec.components.values())


def system_of(spec, structure: str):
    """The system description carried by the structure FMU, with its SSP parameters."""
    fmu = spec.components[structure].fmu
    with zipfile.ZipFile(fmu) as zf:
        text = zf.read(f"resources/{SYSTEM_RESOURCE}").decode("utf-8")
    system = read_system(text, source=f"{fmu}:resources/{SYSTEM_RESOURCE}")
    return text, system


def bearing_roles(spec, structure: str, system) -> list[tuple[str, BearingPorts, str | None]]:
    """Per film bearing (file order): (component, ports, omega input) from the connections."""
    feeds = {c.start_connector: (c.end_element, c.end_connector) for c in spec.connections
             if c.start_element == structure}  # fmt: skip
    fed_by = {c.end_connector: (c.start_element, c.start_connector) for c in spec.connections
              if c.end_element == structure}  # fmt: skip
    out = []
    for b in film_bearings(system):
        name = system.bearings[b].name
        where = f"{spec.path}: bearing {name!r}"
        targets = [feeds.get(f"{name}_{q}") for q in MOTION_FIELDS]
        if targets[0] is None:
            raise InputError(f"{where}: structure output {name}_x is not connected to a bearing")
        comp = targets[0][0]
        if any(t is None or t[0] != comp for t in targets):
            raise InputError(
                f"{where}: the structure outputs {name}_x, _y, _vx, _vy must feed four inputs "
                f"of one bearing component ({comp})"
            )
        force = [fed_by.get(f"{name}_{f}") for f in ("Fx", "Fy")]
        if any(src is None or src[0] != comp for src in force):
            raise InputError(
                f"{where}: structure inputs {name}_Fx, {name}_Fy must be fed by outputs of {comp}"
            )
        tangents = [fed_by.get(f"{name}_{t}") for t in TANGENT_FIELDS]
        if any(tangents) and not all(src and src[0] == comp for src in tangents):
            raise InputError(
                f"{where}: connect all eight tangent inputs {name}_Kxx … {name}_Cyy from {comp}, "
                "or none"
            )
        omega = feeds.get(f"{name}_omega")
        ports = BearingPorts(
            tuple(t[1] for t in targets), tuple(s[1] for s in force),
            tuple(s[1] for s in tangents) if all(tangents) else None,
        )  # fmt: skip
        out.append((comp, ports, omega[1] if omega and omega[0] == comp else None))
    return out


def simulate_system_ssp(
    ssp: Path | str,
    out_dir: Path,
    coupling: str = "newton",
    periods: int = 256,
    speed: float | None = None,
    torque: float | None = None,
    tolerance: float = 1e-9,
    coupling_options: dict | None = None,
    speed_profile=None,
) -> dict:
    """Co-simulate a system file's SSP; writes results.csv and summary.json.

    Args:
        ssp: the archive of ``cosim build --system``. periods: of the fastest mesh.
        speed, torque: overrides of the drive (rad/s, N m).
        coupling, tolerance, coupling_options: as :func:`cosim.cosimulation.simulate`.
        speed_profile: the driving shaft's :class:`~cosim.physics.drive.SpeedProfile`
            (``speed`` then None), as :func:`cosim.cosimulation.simulate`'s.
    """
    from cosim.io.ssp import load_system as load_ssp
    from cosim.physics.system.model import SystemModel

    if periods < 1:
        raise InputError(f"periods = {periods} must be >= 1 mesh period")
    algo = make_coupling(coupling, **(coupling_options or {}))
    if speed_profile is not None:
        if speed is not None:
            raise InputError("--speed and --speed-profile: give one (the profile's speed at "
                             "t = 0 is the run's operating point)")  # fmt: skip
        speed = speed_profile.start
    spec = load_ssp(ssp)
    structure_name = _structure_component(spec)
    _, system = system_of(spec, structure_name)
    sparams = dict(spec.components[structure_name].parameters)
    for key, value in (("speed", speed), ("torque", torque)):
        if value is not None:
            if not value > 0:
                raise InputError(f"{key} = {value!r} is out of range: must be > 0")
            sparams[key] = value
    roles = bearing_roles(spec, structure_name, system)
    system = with_parameters(system, {k: v for k, v in sparams.items() if k in FILE_PARAMETERS})
    model = SystemModel(system)  # the master's scales, names and the recorder's figures
    instances = instantiate_system(spec, structure_name, system, sparams, model, roles)
    try:
        return _run(model, system, spec, instances[0], instances[1:], roles, algo, out_dir,
                    periods, tolerance, speed_profile)  # fmt: skip
    finally:
        for inst in instances:
            inst.close()


def _run(
    model, system, spec, sinst, binst, roles, algo, out_dir, periods, tolerance, profile=None
) -> dict:
    h = model.time_step
    setup = system_setup(model, system, sinst, binst, roles, h)
    structure, film, bearings = setup.structure, setup.film, setup.bearings
    jacobians, timed = setup.jacobians, setup.timed
    steps, revolution, all_c = system_run_layout(model, system, periods)
    drive = None
    if profile is not None:  # a run-up: the master drives speed_in and the bearings' omega
        from cosim.cosimulation import _DriveLink
        from cosim.monolithic import system_profile_layout

        h, steps, revolution, profile = system_profile_layout(model, steps, revolution, profile)
        omegas = [f"{system.bearings[b].name}_omega" for b in film]
        drive = _DriveLink(sinst, omegas, binst, [omega for _, _, omega in roles], held=timed)
    recorder = RunRecorder(
        out_dir, steps, revolution, all_c, model.quasi_static_mesh_force_max(),
        bearing_names=model.bearing_names, mesh_names=model.mesh_names,
        mount_names=model.mount_names,
        mount_ground=[(*m.stiffness, *m.damping) for m in system.mounts],
        drive=profile is not None,
    )  # fmt: skip

    def record(t, film_forces, iterations, speed=None) -> None:
        motion = structure.all_motion()
        forces = setup.bearing_forces(motion, film_forces)
        mesh_force, te = structure.monitors()
        mounts = structure.mount_motion() if structure.n_mounts else (None, None)
        recorder.record(t, motion[:, :2], motion[:, 2:], forces, mesh_force, te, iterations,
                        *mounts, drive_speed=speed)  # fmt: skip

    kinds = sorted({system.bearings[b].model for b in film})
    extra = {
        "engine": "cosim", "bearing": ",".join(kinds), "coupling": algo.name,
        "periods": periods, "system": str(spec.path), "system_name": system.name,
        "bearing_jacobian": jacobians, "initial_equilibrium": "the structure FMU's own",
        "spring_bearings": "inside the structure FMU",
    }  # fmt: skip
    forces = evaluate_bearings(bearings, structure.interface_outputs())[:, :2]
    q0 = structure.all_motion()[:, :2]
    f_in = model.nonlinear_bearings.evaluate(q0, np.zeros_like(q0), 0.0)[0][film]
    extra["initial_force_mismatch"] = float(
        np.max(np.linalg.norm(forces - f_in, axis=1) / np.linalg.norm(f_in, axis=1))
    )
    record(0.0, forces, 0, None if profile is None else profile.start)
    if profile is not None:
        from cosim.monolithic import profile_summary

        extra.update(profile_summary(profile, h, steps))
        extra["bearing_omega_driven"] = drive.driven
    master = setup.master(algo, tolerance, constant_speed=profile is None)
    extra["bearing_stepped"] = [inst in timed for inst in binst]
    t0 = time.perf_counter()
    t = 0.0
    try:
        for k in range(steps):
            speed = None
            if drive is not None:  # the speed the step ends at (the structure is implicit)
                speed = profile.speed_at((k + 1) * h)
                drive.set_speed(speed)
            master.step(t, h)
            t = (k + 1) * h
            record(t, master.last_forces, master.last_iterations, speed)
    except CosimError as err:
        reason = f"step {recorder.steps_done + 1}, t = {t:.6g} s: {err}"
        extra.update(master.stats.as_dict())
        summary = recorder.summary(status="failed", reason=reason, **extra)
        raise RunFailed(f"co-simulation failed at {reason}", summary) from err
    except BaseException:
        recorder.summary(status="interrupted", **extra)
        raise
    stats = master.stats.as_dict()
    calls = sum(inst.calls for inst in [sinst, *binst])
    stats["fmi_calls_per_step"] = calls / max(master.stats.steps, 1)
    stats["master_wall_time_s"] = time.perf_counter() - t0
    stats["stepping_wall_time_s"] = stats["master_wall_time_s"]  # (named as monolithic's)
    extra.update(stats)
    return recorder.summary(**extra)


#: the structure parameters whose SSP (or run) values override the file's
FILE_PARAMETERS = ("speed", "torque", "damping_ratio", "steps_per_mesh_period", "gravity")


def instantiate_system(spec, structure_name: str, system, sparams: dict, model, roles) -> list:
    """A system SSP's FMUs with their start values: the structure (``sparams``) first,
    then per film bearing (file order) its component with the SSP's values, its
    ``omega`` from the structure's ``<name>_omega`` where connected (else the
    model's shaft speed, rad/s) and its ``static_load_x``/``_y`` (N) from the
    structure's static state where it has them. Used by ``cosim run``
    (:func:`simulate_system_ssp`) and the composite FMU
    (:class:`cosim.composite_file.FileCoupledSystem`). On failure the instances
    made so far are closed."""
    film = film_bearings(system)
    instances: list[FMUInstance] = []
    try:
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
                params["static_load_x"], params["static_load_y"] = float(load[0]), float(load[1])
            params = {k: v for k, v in params.items() if k in variables}
            instances.append(FMUInstance(spec.components[comp].fmu, comp, params))
    except BaseException:
        for inst in instances:
            inst.close()
        raise
    return instances


@dataclass
class SystemSetup:
    """The master's side of a started system SSP (:func:`system_setup`).

    Attributes:
        structure: the structure FMU as a master component.
        film: the indices (in the file) of the bearings with a bearing FMU.
        clearances: per such bearing its convergence length scale (m,
            ``SystemModel.bearing_length_scale``: a film's clearance, a rolling
            bearing's play or static deflection, as its play may be 0 or a preload).
        speeds: their shafts' speeds (rad/s).
        bearings: the master's bearing components.
        jacobians: each one's Jacobian source (summary).
        timed: the bearing FMUs the master steps (a rolling bearing's cage,
            :func:`~cosim.master.master.follows_its_own_time`).
        mesh_periods: each mesh's period in Newmark steps (the predictor's).
        revolution: the driving shaft's revolution in Newmark steps (the predictor's).
        springs, k_spring, c_spring: the spring bearings' indices, K (N/m) and
            C (N s/m), (S, 2, 2).
    """

    structure: SystemFMUStructure
    film: list[int]
    clearances: np.ndarray
    speeds: np.ndarray
    bearings: list
    jacobians: list[str]
    timed: list
    mesh_periods: list[float]
    revolution: float
    springs: list[int]
    k_spring: np.ndarray
    c_spring: np.ndarray

    def __post_init__(self) -> None:
        # the springs as the affine bearing model F = −K q − C q̇ (cosim.physics)
        n = len(self.springs)
        zeros = np.zeros((n, 2))
        # (F0 = −0: −0 − K q − C q̇ keeps the sign of an exact zero as −K q − C q̇ does)
        self._springs = affine_arrays(
            np.full((n, 2), -0.0), self.k_spring, self.c_spring, zeros, zeros
        )
        self._spring_rows = np.array(self.springs, dtype=np.int64)
        self._film_rows = _rows_of(self.film)
        self._forces = np.zeros((len(self.film) + n, 2))

    def bearing_forces(self, motion: np.ndarray, film_forces: np.ndarray) -> np.ndarray:
        """Every bearing's force (N, 2) N as results.csv has it: the film bearings'
        ``film_forces``, the springs' −K q − C q̇ at ``motion`` (N, 4) m, m/s (an array
        of this object's that the next call overwrites)."""
        forces = self._forces
        forces[self._film_rows] = film_forces
        if self.springs:
            affine_forces_at(self._springs, motion, self._spring_rows, forces)
        return forces

    def master(self, algo, tolerance: float, constant_speed: bool = True) -> CoSimulation:
        """The master of the run, with the predictor of
        :func:`~cosim.master.convergence.excitation_predictor` (the mesh and
        driving-shaft periods; on a speed profile, ``constant_speed`` False, the
        mesh periods only)."""
        predictor = None
        if algo.iterative and self.mesh_periods:
            predictor = excitation_predictor(self.mesh_periods, self.revolution, constant_speed)
        return CoSimulation(
            self.structure, self.bearings, algo, self.clearances, self.speeds, tolerance,
            predictor=predictor, timed=TimedBearings(self.timed),
        )  # fmt: skip


def system_setup(model, system, sinst, binst, roles, h: float) -> SystemSetup:
    """The structure component, the bearing components (Jacobian sources decided at
    the structure's static journal positions, at rest), their scales and the
    bearings the master steps, of the instances of :func:`instantiate_system`;
    ``h`` the Newmark step (s)."""
    structure = SystemFMUStructure(sinst, system)
    film = structure.film
    # convergence scales: a film's clearance, a rolling bearing's play or deflection
    clearances = np.array([model.bearing_length_scale(b) for b in film])
    speeds = np.array([model.bearing_speed(b) for b in film])
    start = structure.interface_outputs()
    start[:, 2:] = 0.0
    scales = velocity_scales(clearances, speeds, h)
    bearings, jacobians = [], []
    timed = []  # bearings whose force follows their own time (a rolling bearing's cage)
    for k, (inst, (_, ports, _)) in enumerate(zip(binst, roles, strict=True)):
        comp, note = bearing_component(inst, ports, clearances[k], scales[k], start[k])
        bearings.append(comp)
        jacobians.append(note + comp.source)
        if follows_its_own_time(inst, inst.refs(ports.motion), inst.refs(ports.force), start[k], h):
            timed.append(inst)
    springs = [i for i, b in enumerate(system.bearings) if b.model == "spring"]
    k_spring = np.array([system.bearings[i].stiffness for i in springs], float).reshape(-1, 2, 2)
    c_spring = np.array([system.bearings[i].damping for i in springs], float).reshape(-1, 2, 2)
    mesh_periods = [model.mesh_period(m) / h for m in range(len(system.meshes))]
    revolution = 2 * np.pi / (abs(system.drive.speed) * h)
    return SystemSetup(structure, film, clearances, speeds, bearings, jacobians, timed,
                       mesh_periods, revolution, springs, k_spring, c_spring)  # fmt: skip


def system_ssp_path(system_file: Path | str) -> Path:
    """The SSP of a system file, built once per content and project source into
    ``$COSIM_CACHE/systems/<name>-<file digest>-<source digest>/<name>.ssp`` (default
    ``~/.cache/cosim``; the source digest, :func:`cosim.fmi.build.source_digest`, keeps
    another checkout's or version's FMUs out)."""
    from cosim.fmi.build import _newest_source, source_digest
    from cosim.fmi.system_build import build_system
    from cosim.io.ssp_pack import _lock
    from cosim.physics.system import load_system

    system_file = Path(system_file)
    system = load_system(system_file)
    digest = hashlib.sha256(system_file.read_bytes()).hexdigest()[:20]
    root = Path(os.environ.get("COSIM_CACHE", Path.home() / ".cache" / "cosim")) / "systems"
    folder = root / f"{system.name}-{digest}-{source_digest()}"
    out = folder / f"{system.name}.ssp"
    with _lock(root / ".lock"):
        if not out.is_file() or out.stat().st_mtime < _newest_source():
            build_system(system_file, folder)
    return out


__all__ = [
    "FILE_PARAMETERS",
    "SystemFMUStructure",
    "SystemSetup",
    "instantiate_system",
    "is_system_ssp",
    "simulate_system_ssp",
    "system_setup",
    "system_ssp_path",
]
