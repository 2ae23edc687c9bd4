"""SystemStructure: the structure of a system file (issue 19) as an FMI 2.0 CS FMU.

The FMU carries its system file in ``resources/system.toml`` (copied there by
``cosim build --system FILE``) and declares its ports from it
(:mod:`cosim.fmi.system_file`): per bearing ``<name>_x, _y, _vx, _vy`` outputs;
per film bearing (short, finite, linear) the inputs ``<name>_Fx … _Cyy``,
``<name>_x_eval … _vy_eval`` and the output ``<name>_omega``; per mesh its
force, transmission error and quasi-static force maximum; per meshed wheel
``<wheel>_x, _y``; per ``[[mounts]]`` pedestal ``<mount>_x, _y, _vx, _vy`` (its
displacement from the unloaded position and velocity). Spring bearings are part
of the structure (F = −K q − C q̇).

A bearing on a pedestal (issue 20): its ``<name>_x … _vy`` are the journal's
motion relative to the pedestal and its force input acts on the journal and,
opposite, on the pedestal (the bearing's column of the model's interface matrix
U, :class:`cosim.physics.assembly.InterfaceMap`), so the bearing FMUs are those
of a bearing on rigid ground. The pedestal DOFs are structure DOFs in the modal
basis; with mount dashpots the modal damping is a full matrix and the stepper
takes its full-matrix Newmark step (the monolithic engine's).

doStep advances :class:`cosim.physics.system.model.SystemStepper` (Newmark–Newton
in modal coordinates, the monolithic engine's stepper) with the film bearings
as their inputs' linearisation: F_in − K_in (q − q_in) − C_in (q̇ − q̇_in). The
run starts at t = 0 in the file's static equilibrium (its own bearing models)
at rest; inputs never set stay at that state's forces and tangents, so a bare
``fmpy simulate`` runs the structure on linearised bearings. Communication
steps as GearShaftStructure: H = nΔt runs n steps of Δt (the fastest mesh
period / steps_per_mesh_period), any other H ceil(H/Δt) equal steps, H below
1e-9·Δt only advances the time. A failed step leaves the state where it began.
The state can be saved, restored and serialised (fmi2Get/SetFMUstate).

The scalar parameters (speed, torque, damping_ratio, steps_per_mesh_period,
gravity) override the file's and are settable from an .ssv.

Inputs ``speed_in`` (rad/s, the driving shaft) and ``torque_in`` (N m) drive the
system as GearShaftStructure's do (docs/guide/run-ups.md): values at the end of
the next doStep, linear over it; never set, the parameters speed and torque (the
operating point the structure is built at). ``<name>_omega`` follow speed_in.

The FMU bundles the ``cosim`` package in its resources and imports that copy.
"""

import sys
from operator import itemgetter
from pathlib import Path

# The slave's folder (the FMU's resources) holds the bootstrap and the bundled cosim.
sys.path.insert(0, str(Path(__file__).resolve().parent))
from cosim_fmu_bootstrap import release, use_bundled  # noqa: E402

sys.path.pop(0)
_ADDED = use_bundled(__file__)

import numpy as np  # noqa: E402
from pythonfmu import DefaultExperiment, Fmi2Slave  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from cosim.errors import CosimError  # noqa: E402
from cosim.fmi.ports import (  # noqa: E402
    TABLE_FOLDER,
    Ports,
    state_from_bytes,
    state_to_bytes,
)
from cosim.fmi.ports import get_real as _ports_get_real  # noqa: E402
from cosim.fmi.ports import set_real as _ports_set_real  # noqa: E402
from cosim.fmi.structure_steps import StructureSteps  # noqa: E402
from cosim.fmi.system import BEARING_INPUT_FIELDS, ValuePacker  # noqa: E402
from cosim.fmi.system_file import (  # noqa: E402
    MOTION_FIELDS,
    SYSTEM_PARAMETERS,
    SYSTEM_RESOURCE,
    film_bearings,
    mesh_output_names,
    meshed_wheels,
    parameter_values,
    read_system,
    with_parameters,
)
from cosim.physics.finite_bearing_table import add_table_folder  # noqa: E402
from cosim.physics.shaft import dof  # noqa: E402
from cosim.physics.structure import affine_arrays  # noqa: E402
from cosim.physics.system.model import MixedBearings, _Affine  # noqa: E402
from cosim.stepping import STEP_MATCH  # noqa: E402

release(__file__, _ADDED)

_MODELS: dict = {}  # (file text, parameters) -> SystemModel, shared by instances


def _picker(indices: list[int]):
    """``pick(values)``: the list of ``values[i]`` for i in ``indices``."""
    if len(indices) == 1:
        return lambda values: [values[indices[0]]]
    get = itemgetter(*indices)
    return lambda values: list(get(values))


def _system_model(text: str, values: dict):
    from cosim.physics.system.model import SystemModel

    key = (text, tuple(sorted(values.items())))
    if key not in _MODELS:
        if len(_MODELS) >= 4:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = SystemModel(with_parameters(read_system(text), values))
    return _MODELS[key]


def _block_source(out, mounts: bool = True) -> list[float]:
    """The step outputs' numbers flattened and joined, as the output block's order
    (``SystemStructure._block_of``) picks from them; without the pedestals' motion
    when not ``mounts`` (enough for the journal motion, mesh forces and TEs)."""
    values = [
        *out.position.ravel().tolist(), *out.velocity.ravel().tolist(),
        *out.mesh_force.ravel().tolist(), *out.transmission_error.ravel().tolist(),
    ]  # fmt: skip
    if mounts:
        values += [*out.mount_position.ravel().tolist(), *out.mount_velocity.ravel().tolist()]
    return values


class SystemStructure(StructureSteps, Fmi2Slave):
    """The structure of the system file in the resources, bearing forces external, SI."""

    _step_errors = (CosimError, np.linalg.LinAlgError)  # (a singular step matrix too)

    author = "cosim"
    description = (
        "Structure of the system file in resources/system.toml (shafts, wheels, meshes, "
        "couplings, spring bearings, mounts): Timoshenko shafts, thin-slice spur or helical "
        "meshes, pedestals, modal damping, Newmark-Newton. Film bearing forces are inputs "
        "(force + tangents + evaluation point), journal motions (relative to a bearing's "
        "pedestal), pedestal motions and shaft speeds outputs; no direct feedthrough."
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.01, step_size=1e-4)

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        # the system file: in the resources (a run; the build copies it next to the script)
        folder = Path(self.resources) if self.resources else Path(__file__).resolve().parent
        if (folder / TABLE_FOLDER).is_dir():  # the finite-bearing tables this FMU ships
            add_table_folder(folder / TABLE_FOLDER)
        self._text = (folder / SYSTEM_RESOURCE).read_text(encoding="utf-8")
        system = read_system(self._text)
        self._names = [b.name for b in system.bearings]
        self._film = film_bearings(system)
        self._springs = [i for i in range(len(self._names)) if i not in self._film]
        nf, width = len(self._film), len(BEARING_INPUT_FIELDS)
        self._par = parameter_values(system)
        self._bearings_of(system)  # the inputs' buffer and every bearing's linearisation
        self._set = np.zeros(nf * width, dtype=bool)  # set by the importer (k * width + j)
        self._all_set = np.ones(nf * width, dtype=bool)
        self._all_set.flags.writeable = False
        self._model = None
        self._stepper = None
        self._wheel_rows = None
        self._listed = (None, [])
        self._drive_in = {"speed_in": None, "torque_in": None}  # None: the parameter's value
        ports = Ports(self)
        for name, kind, unit, desc in SYSTEM_PARAMETERS:
            ports.parameter(
                name, unit, desc, self._par_getter(name), self._par_setter(name, kind), kind
            )
        for k, b in enumerate(self._film):
            for j, (field, unit, desc) in enumerate(BEARING_INPUT_FIELDS):
                ports.input(f"{self._names[b]}_{field}", unit, f"bearing {self._names[b]}: {desc}",
                            self._in_getter(k, j), self._in_setter(k, j))  # fmt: skip
        units = ("m", "m", "m/s", "m/s")
        for b, name in enumerate(self._names):
            for j, field in enumerate(MOTION_FIELDS):
                ports.output(f"{name}_{field}", units[j],
                             f"bearing {name}: journal centre {field} relative to the bearing "
                             "centre", self._block_getter(4 * b + j))  # fmt: skip
        nb = len(self._names)
        self._meshes = mesh_output_names(system)
        for m, (force, te, qs) in enumerate(self._meshes):
            mesh = system.meshes[m].name
            ports.output(force, "N", f"mesh {mesh}: total normal tooth force",
                         self._block_getter(4 * nb + 2 * m))  # fmt: skip
            ports.output(te, "m", f"mesh {mesh}: transmission error (approach along the line "
                         "of action from the static placement)",
                         self._block_getter(4 * nb + 2 * m + 1))  # fmt: skip
            ports.output(qs, "N", f"mesh {mesh}: max quasi-static mesh force over a mesh period",
                         self._static_max_getter(m))  # fmt: skip
        self._wheels = meshed_wheels(system)
        for w, wheel in enumerate(self._wheels):
            for a, axis in enumerate("xy"):
                ports.output(f"{wheel}_{axis}", "m", f"wheel {wheel}: node displacement {axis}",
                             self._wheel_getter(w, a))  # fmt: skip
        # per mount (issue 20) the pedestal's displacement and velocity, after the meshes
        self._mounts = [m.name for m in system.mounts]
        base = 4 * nb + 2 * len(self._meshes)
        for k, mount in enumerate(self._mounts):
            for j, field in enumerate(MOTION_FIELDS):
                ports.output(f"{mount}_{field}", units[j],
                             f"mount {mount}: pedestal {field} from its unloaded position",
                             self._block_getter(base + 4 * k + j))  # fmt: skip
        for b in self._film:
            name = self._names[b]
            ports.output(f"{name}_omega", "rad/s", f"bearing {name}: its shaft's speed, for the "
                         "bearing's omega", self._speed_getter(b),
                         depends=("speed_in",))  # fmt: skip
        ports.drive_inputs("driving")
        ports.initial_depends_on_inputs = False  # the start is the file's own static state
        ports.input_array(
            {f"{self._names[b]}_{f}": k * width + j for k, b in enumerate(self._film)
             for j, (f, _, _) in enumerate(BEARING_INPUT_FIELDS)},
            self._store_inputs,
        )  # fmt: skip
        block = [f"{n}_{f}" for n in self._names for f in MOTION_FIELDS]
        block += [name for force, te, _ in self._meshes for name in (force, te)]
        block += [f"{m}_{f}" for m in self._mounts for f in MOTION_FIELDS]
        ports.output_block({n: i for i, n in enumerate(block)}, self._output_list)
        # the block's values from the outputs' arrays flattened and joined (positions,
        # velocities, mesh forces, TEs, pedestal positions, velocities; _block_source)
        nm, nk = len(self._meshes), len(self._mounts)
        mounts = 4 * nb + 2 * nm
        order = [
            k for b in range(nb) for k in (2 * b, 2 * b + 1, 2 * nb + 2 * b, 2 * nb + 2 * b + 1)
        ]
        order += [k for m in range(nm) for k in (4 * nb + m, 4 * nb + nm + m)]
        order += [k for i in range(nk)
                  for k in (mounts + 2 * i, mounts + 2 * i + 1,
                            mounts + 2 * nk + 2 * i, mounts + 2 * nk + 2 * i + 1)]  # fmt: skip
        self._block_of = _picker(order)
        self._journals_of = _picker(order[: 4 * nb + 2 * nm])
        # the master's calls, served without the general plans: setReal of every film
        # bearing input in order, getReal of the journal motion, mesh forces and TEs
        refs = {v.name: v.value_reference for v in self.vars.values()}
        self._all_inputs = [refs[f"{self._names[b]}_{f}"] for b in self._film
                            for f, _, _ in BEARING_INPUT_FIELDS]  # fmt: skip
        self._journals = [refs[n] for n in block[: 4 * nb + 2 * nm]]
        self.ports = ports

    # -- variable access ---------------------------------------------------

    def _par_getter(self, name):
        return lambda: self._par[name]

    def _par_setter(self, name, kind):
        def setter(value):
            self._par = {**self._par, name: kind(value)}  # a new dict: saved states share it
            self._model = self._stepper = None

        return setter

    def _in_getter(self, k, j):
        place = int(self._place[k * len(BEARING_INPUT_FIELDS) + j])

        def getter():
            self._ensure_model()
            return float(self._inputs[place])

        return getter

    def _in_setter(self, k, j):
        flat = (k * len(BEARING_INPUT_FIELDS) + j,)
        return lambda value: self._store_inputs(flat, [value])

    def _store_inputs(self, flat_indices, values) -> None:
        """Store ``values`` at the film-bearing input indices k * width + j."""
        idx = np.asarray(flat_indices)
        self._inputs[self._place[idx]] = values
        self._mark_set(idx)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal. Every film-bearing input in order (the master's call each
        coupling iteration): one store into the linearisation's buffer; else the ports'."""
        if vrs.__class__ is list and vrs == self._all_inputs:
            self._inputs[self._place] = self._staged(values)
            self._set = self._all_set
            return
        _ports_set_real(self, vrs, values)

    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal. The journal motion, mesh forces and TEs in block order (the
        master's read each step) straight from the step's outputs; else the ports'."""
        if vrs.__class__ is list and vrs == self._journals and self._stepper is not None:
            return self._journals_of(_block_source(self._stepper.outputs, False))
        return _ports_get_real(self, vrs)

    def _output_list(self) -> list[float]:
        out = self._started().outputs
        if self._listed[0] is not out:
            self._listed = (out, self._block_of(_block_source(out)))
        return self._listed[1]

    def _block_getter(self, i):
        return lambda: self._output_list()[i]

    def _static_max_getter(self, m):
        return lambda: float(np.atleast_1d(self._ensure_model().quasi_static_mesh_force_max())[m])

    def _wheel_getter(self, w, a):
        def getter():
            stepper = self._started()
            return float(self._wheel_rows[2 * w + a] @ stepper.state.x)

        return getter

    def _speed_getter(self, b):
        def getter():
            model = self._ensure_model()
            speed, own = self._drive_in["speed_in"], model.system.drive.speed
            if speed is None or speed == own:
                return float(model.bearing_speed(b))
            return float(model.bearing_speed(b) * (speed / own))

        return getter

    # -- physics calls -----------------------------------------------------

    def _ensure_model(self):
        if self._model is None:
            try:
                self._model = _system_model(self._text, self._par)
            except CosimError as err:
                self.log(f"{self.instance_name}: {err}", Fmi2Status.error)
                raise
            place = self._place
            self._inputs[place] = np.where(self._set, self._inputs[place], self._static_inputs())
        return self._model

    def _static_inputs(self) -> np.ndarray:
        """Film-bearing inputs at the start: the file's bearing models evaluated at the
        static journal positions at rest (force, K, C, that point), as the monolithic
        run starts."""
        model = self._model
        nb = len(self._names)
        y = model.interface.T @ model.static.x
        q = np.array(y[model.map.bearing_block]).reshape(nb, 2)
        f, k, c = model.nonlinear_bearings.evaluate(q, np.zeros_like(q), 0.0)
        out = np.zeros((len(self._film), len(BEARING_INPUT_FIELDS)))
        for i, b in enumerate(self._film):
            out[i, 0:2] = f[b]
            out[i, 2:6] = np.asarray(k[b]).ravel()
            out[i, 6:10] = np.asarray(c[b]).ravel()
            out[i, 10:12] = q[b]
        return out.reshape(-1)

    def _started(self):
        if self._stepper is None:
            from cosim.physics.system.model import SystemStepper

            model = self._ensure_model()
            stepper = SystemStepper(model)
            stepper.keep_free_response = True  # (a master re-steps an instant)
            stepper.start(self._bearings)
            shapes = stepper.modal.shapes
            rows = [dof(model.wheel_nodes[w], a) for w in self._wheels for a in (0, 1)]
            self._wheel_rows = shapes[rows, :]
            self._stepper = stepper
        return self._stepper

    def _bearings_of(self, system) -> None:
        """All bearings as one affine group F = F_in − K (q − q_in) − C (v − v_in), the
        form the system stepper runs as one compiled step: the film bearings' rows
        from the inputs, the springs' from the file. One object, its arrays views of
        one buffer, ``self._inputs``, that the inputs are stored into (the compiled
        step's cached form refers to them; a saved FMU state holds a copy);
        ``self._place``: the buffer index of each film-bearing input k * width + j."""
        nb, width = len(self._names), len(BEARING_INPUT_FIELDS)
        buffer = np.zeros(nb * width)
        # F0 (nb, 2), K (nb, 2, 2), C (nb, 2, 2), q0 (nb, 2), v0 (nb, 2) in a row
        starts = (0, 2 * nb, 6 * nb, 10 * nb, 12 * nb, 14 * nb)
        shapes = ((nb, 2), (nb, 2, 2), (nb, 2, 2), (nb, 2), (nb, 2))
        spans = zip(starts[:-1], starts[1:], shapes, strict=True)
        arrays = tuple(buffer[a:b].reshape(shape) for a, b, shape in spans)
        for b in self._springs:
            arrays[1][b] = np.array(system.bearings[b].stiffness, float)
            arrays[2][b] = np.array(system.bearings[b].damping, float)
        # input (bearing k, field j) -> its place in the buffer: fields 0-1 F0,
        # 2-5 K, 6-9 C (row by row), 10-11 q0, 12-13 v0
        parts = (0, 2, 6, 10, 12, 14)
        place = np.empty((len(self._film), width), dtype=np.int64)
        for k, b in enumerate(self._film):
            for part, (j0, j1) in enumerate(zip(parts[:-1], parts[1:], strict=True)):
                size = j1 - j0
                place[k, j0:j1] = starts[part] + size * b + np.arange(size)
        self._inputs, self._place = buffer, place.reshape(-1)
        self._staged = ValuePacker(len(self._place))  # (the master's setReal, as sent)
        group = _Affine.__new__(_Affine)
        group.arrays = affine_arrays(*arrays)
        if not all(np.shares_memory(a, buffer) for a in group.arrays):
            raise AssertionError("the affine arrays must be views of the buffer")
        self._bearings = MixedBearings(nb, [(np.arange(nb), group)], self._names)

    def exit_initialization_mode(self) -> None:
        self._started()

    def do_step(self, current_time: float, step_size: float) -> bool:
        stepper = self._stepper
        if (
            stepper is not None
            and abs(step_size - stepper.dt) <= STEP_MATCH * step_size
            and self._drive_in["speed_in"] is None
            and self._drive_in["torque_in"] is None
        ):  # the master's step: one Newmark step of dt, no drive input (the general
            # path's checks and sub-step rule give the same single step)
            return self._advance(stepper, current_time, ((None, None),), stepper.dt)
        return self._do_step(current_time, step_size)

    def _do_step(self, current_time: float, step_size: float) -> bool:
        """doStep with every check and any step size or drive input."""
        stepper = self._started()
        return self._sub_steps(stepper, current_time, step_size)

    # -- FMU state ----------------------------------------------------------

    def _get_fmu_state(self) -> dict:
        return {
            "par": self._par,
            "inputs": self._inputs.copy(),  # (the buffer: film inputs at self._place)
            "set": self._set if self._set is self._all_set else self._set.copy(),
            "drive_in": self._drive_in,
            # (state, outputs and drive state are replaced by a step, never changed: kept
            # as they are, no copies on the hot path)
            "stepper": None
            if self._stepper is None
            else (self._stepper.state, self._stepper.outputs, self._stepper.drive_state),
        }

    def _set_fmu_state(self, state: dict) -> None:
        if self._model is None or (state["par"] is not self._par and state["par"] != self._par):
            self._par = state["par"]
            self._model = self._stepper = None
            self._ensure_model()
        self._inputs[:] = state["inputs"]  # (in place: the linearisation views it)
        self._set = state["set"] if state["set"] is self._all_set else state["set"].copy()
        self._drive_in = state.get("drive_in", {"speed_in": None, "torque_in": None})
        if state["stepper"] is None:
            self._stepper = None
        else:
            self._started()
            stepper = self._stepper
            stepper.state, stepper.outputs, stepper.drive_state = state["stepper"]

    _fmu_state_to_bytes = staticmethod(state_to_bytes)
    _fmu_state_from_bytes = staticmethod(state_from_bytes)
