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
forces −K q − C q̇ from the file).

:func:`system_ssp_path` builds a system file's SSP once per file content into
``$COSIM_CACHE/systems`` (``cosim run FILE.toml --engine cosim``).
"""

from __future__ import annotations

import hashlib
import os
import time
import zipfile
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
from cosim.master.convergence import (
    MultiPeriodPredictor,
    PeriodicPredictor,
    velocity_scales,
)
from cosim.master.coupling import make_coupling
from cosim.master.fmu_components import FMUInstance, StructureComponent
from cosim.master.jacobian import TANGENT_FIELDS, BearingPorts, bearing_component
from cosim.master.master import CoSimulation, evaluate_bearings
from cosim.monolithic import system_run_layout


class SystemFMUStructure(StructureComponent):
    """The SystemStructure FMU as a master component (the film bearings' interface).

    All film-bearing inputs go in one fmi2SetReal; every bearing's motion and
    every mesh's force and TE come back in one fmi2GetReal per step.
    """

    def __init__(self, instance: FMUInstance, system) -> None:
        names = [b.name for b in system.bearings]
        self.film = film_bearings(system)
        self.n_bearings, self.n_meshes = len(names), len(system.meshes)
        width = len(BEARING_INPUT_FIELDS)
        inputs = np.zeros((len(self.film), width))
        fields = [f for f, _, _ in BEARING_INPUT_FIELDS]
        send = instance.real_setter(
            instance.refs([f"{names[b]}_{f}" for b in self.film for f in fields]),
            buffer=inputs.reshape(-1),
        )
        outs = [f"{n}_{f}" for n in names for f in MOTION_FIELDS]
        outs += [n for force, te, _ in mesh_output_names(system) for n in (force, te)]
        self._bind(instance, inputs, send, instance.real_getter(instance.refs(outs), copy=False))

    def all_motion(self) -> np.ndarray:
        """Every bearing's (x, y, vx, vy), (N, 4) m, m/s."""
        return self._read()[: 4 * self.n_bearings].reshape(self.n_bearings, 4).copy()

    def interface_outputs(self) -> np.ndarray:
        """The film bearings' (x, y, vx, vy), (N_film, 4)."""
        return self.all_motion()[self.film]

    def monitors(self) -> tuple[np.ndarray, np.ndarray]:
        """Per mesh force (N) and transmission error (m)."""
        block = self._read()[4 * self.n_bearings :].reshape(self.n_meshes, 2)
        return block[:, 0].copy(), block[:, 1].copy()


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
) -> dict:
    """Co-simulate a system file's SSP; writes results.csv and summary.json.

    Args:
        ssp: the archive of ``cosim build --system``. periods: of the fastest mesh.
        speed, torque: overrides of the drive (rad/s, N m).
        coupling, tolerance, coupling_options: as :func:`cosim.cosimulation.simulate`.
    """
    from cosim.io.ssp import load_system as load_ssp
    from cosim.physics.system.model import SystemModel

    if periods < 1:
        raise InputError(f"periods = {periods} must be >= 1 mesh period")
    algo = make_coupling(coupling, **(coupling_options or {}))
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
    system = with_parameters(system, {k: v for k, v in sparams.items() if k in
                                      ("speed", "torque", "damping_ratio",
                                       "steps_per_mesh_period", "gravity")})  # fmt: skip
    model = SystemModel(system)  # the master's scales, names and the recorder's figures
    film = film_bearings(system)
    instances = []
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
        return _run(model, system, spec, sinst, instances[1:], roles, algo, out_dir, periods,
                    tolerance)  # fmt: skip
    finally:
        for inst in instances:
            inst.close()


def _run(model, system, spec, sinst, binst, roles, algo, out_dir, periods, tolerance) -> dict:
    structure = SystemFMUStructure(sinst, system)
    film = structure.film
    clearances = np.array([system.bearings[b].clearance for b in film])
    speeds = np.array([model.bearing_speed(b) for b in film])
    spp = model.steps_per_mesh_period
    h = model.time_step
    start = structure.interface_outputs()
    start[:, 2:] = 0.0
    scales = velocity_scales(clearances, speeds, h)
    bearings, jacobians = [], []
    for k, (inst, (_, ports, _)) in enumerate(zip(binst, roles, strict=True)):
        comp, note = bearing_component(inst, ports, clearances[k], scales[k], start[k])
        bearings.append(comp)
        jacobians.append(note + comp.source)
    steps, revolution, all_c = system_run_layout(model, system, periods)
    recorder = RunRecorder(
        out_dir, steps, revolution, all_c, model.quasi_static_mesh_force_max(),
        bearing_names=model.bearing_names, mesh_names=model.mesh_names,
    )  # fmt: skip
    springs = [i for i, b in enumerate(system.bearings) if b.model == "spring"]
    k_spring = np.array([system.bearings[i].stiffness for i in springs], float).reshape(-1, 2, 2)
    c_spring = np.array([system.bearings[i].damping for i in springs], float).reshape(-1, 2, 2)

    def record(t, film_forces, iterations) -> None:
        motion = structure.all_motion()
        forces = np.zeros((structure.n_bearings, 2))
        forces[film] = film_forces
        if springs:
            q, v = motion[springs, :2], motion[springs, 2:]
            forces[springs] = -np.einsum("bij,bj->bi", k_spring, q) - np.einsum(
                "bij,bj->bi", c_spring, v
            )
        mesh_force, te = structure.monitors()
        recorder.record(t, motion[:, :2], motion[:, 2:], forces, mesh_force, te, iterations)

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
    record(0.0, forces, 0)
    # One mesh: the motion repeats with the mesh period, the periodic predictor's
    # guess. Several: it does not (stage periods are incommensurate, and no whole
    # number of steps); the multi-period extrapolation removes each stage's period
    # (the example: 2.0 instead of 2.7 iterations a step; the periodic predictor of
    # the fastest mesh alone took 3.06, the quadratic extrapolation 2.68).
    predictor = None
    if algo.iterative and len(system.meshes) == 1:
        predictor = PeriodicPredictor(spp)
    elif algo.iterative and len(system.meshes) > 1:
        predictor = MultiPeriodPredictor(
            [model.mesh_period(m) / h for m in range(len(system.meshes))]
        )
    master = CoSimulation(structure, bearings, algo, clearances, speeds, tolerance,
                          predictor=predictor)  # fmt: skip
    t0 = time.perf_counter()
    t = 0.0
    try:
        for k in range(steps):
            master.step(t, h)
            t = (k + 1) * h
            record(t, master.last_forces, master.last_iterations)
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
    extra.update(stats)
    return recorder.summary(**extra)


def system_ssp_path(system_file: Path | str) -> Path:
    """The SSP of a system file, built once per content (and project source) into
    ``$COSIM_CACHE/systems/<name>-<digest>/<name>.ssp`` (default ``~/.cache/cosim``)."""
    from cosim.fmi.build import _newest_source
    from cosim.fmi.system_build import build_system
    from cosim.io.ssp_pack import _lock
    from cosim.physics.system import load_system

    system_file = Path(system_file)
    system = load_system(system_file)
    digest = hashlib.sha256(system_file.read_bytes()).hexdigest()[:20]
    root = Path(os.environ.get("COSIM_CACHE", Path.home() / ".cache" / "cosim")) / "systems"
    folder = root / f"{system.name}-{digest}"
    out = folder / f"{system.name}.ssp"
    with _lock(root / ".lock"):
        if not out.is_file() or out.stat().st_mtime < _newest_source():
            build_system(system_file, folder)
    return out


__all__ = ["SystemFMUStructure", "is_system_ssp", "simulate_system_ssp", "system_ssp_path"]
