"""GearShaftStructure: shafts + spur gear pair + loads + Newmark, as an FMI 2.0 CS FMU.

The bearings are external: per bearing b = 1..4 the inputs give the force on
the journal and its tangents with the point they were evaluated at; doStep
advances one Newmark step of :class:`cosim.physics.dynamics.StructureStepper`
with that :class:`~cosim.physics.dynamics.BearingLinearisation` (tangents at
zero = force held constant over the step). Outputs are states (no direct
feedthrough): journal motion in each bearing, mesh force, transmission error,
wheel-node motion. The run starts at t = 0 in the static equilibrium with zero
velocity. Inputs never set by the importer stay at the static bearing forces
and tangents, i.e. a bare ``fmpy simulate`` runs the structure on linearised
bearings.

Initialization Mode, with the parameter ``equilibrium_from_inputs`` true:
once the importer sets bearing inputs, the outputs are the static
equilibrium of the structure on those (linearised) bearings, and the run
starts from the last one at exitInitializationMode. A master finds the
coupled static equilibrium by iterating bearing evaluations and these
outputs — through the FMUs, whatever the bearing FMUs are. The operating
geometry (centre distance, mesh placement) stays the structure's own, from
its bearing parameters and ``film_model``. With false (the default, for
importers that do not iterate their initialisation, e.g. libcosim) the run
starts from the static state on the structure's own bearing model.

``film_model`` (Integer: 0 = short, 1 = finite) is the film theory of the
structure's own bearing model: its static state, operating geometry, modal
damping basis and the default (unset) bearing inputs. Set it to the bearing
FMUs' theory (1 with FiniteJournalBearing) so that the co-simulation equals
the monolithic run of that model. The finite model uses the default tables
of the bearings' L/D: shipped in ``resources/finite_bearing`` for L/D 0.2 and
0.5, else from ``$COSIM_CACHE/finite_bearing``, else built at initialisation
(seconds, with a warning: building imports scipy.interpolate, which a C host
may not survive at its exit).

Communication steps: the structure keeps its own Newmark step Δt (the mesh
period / steps_per_mesh_period) whatever step H the importer takes. H = nΔt
(to a relative 1e-9) runs n Newmark steps of Δt; any other H runs
ceil(H/Δt) equal steps (one step of H when H < Δt); H below 1e-9·Δt (the
remainder an importer's accumulated time leaves at the stop time) advances
the time and leaves the state as it is. Over the sub-steps the bearing
inputs act as their linearisation: force + tangents about the evaluation
point. A failed step leaves the state where the step began.

Outputs b1_omega … b4_omega give each journal's shaft speed (the pinion
shaft's +speed for bearings 1, 2, the gear shaft's −speed·z1/z2 for 3, 4),
to connect to the bearing FMUs' omega inputs.

Inputs ``speed_in`` (rad/s) and ``torque_in`` (N·m) drive the pinion shaft
(run-ups, coast-downs, a motor model in another tool; docs/guide/run-ups.md):
each is read as its value at the END of the next doStep (the structure's step
is implicit, as the bearing inputs the master iterates are), and varies
linearly over the step from the value the previous step ended at. Never set,
they follow the parameters ``speed`` and ``torque``, which remain the operating
point the structure is built at (static state, operating centre distance,
modal damping basis, time step). b{b}_omega follow speed_in at once (direct
feedthrough), so the bearings can turn at the step's end speed.

Initialization Mode is entered once per instance: setupExperiment or
enterInitializationMode again after the run started (without fmi2Reset) is
logged as an error and the instance then refuses doStep until fmi2Reset or a
state restore. (pythonfmu 0.7 turns a Python exception into fmi2Fatal and a
refused doStep into fmi2Discard; a Python slave cannot answer fmi2Error.)

The complete state (Newmark state + inputs) can be saved and restored
(fmi2Get/SetFMUstate, serialisable), so a master can iterate a step.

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
from cosim.fmi.system import (  # noqa: E402
    BEARING_INPUT_FIELDS,
    BEARING_OUTPUT_FIELDS,
    STRUCTURE_OUTPUTS,
    STRUCTURE_PARAMETERS,
    ValuePacker,
    gear_shaft_model,
    parameter_values,
    static_bearing_inputs,
    system_parameters,
)
from cosim.physics.dynamics import StructureStepper, field_major_linearisation  # noqa: E402
from cosim.physics.finite_bearing_table import add_table_folder, find_table  # noqa: E402
from cosim.physics.structure import N_BEARINGS, SystemParameters  # noqa: E402
from cosim.stepping import STEP_MATCH  # noqa: E402

release(__file__, _ADDED)

_PAPER = SystemParameters()
_WIDTH = len(BEARING_INPUT_FIELDS)
#: the flat bearing-input indices (b * width + j) in field-major order: the forces
#: (4, 2), K (4, 2, 2), C (4, 2, 2), evaluation positions and velocities (4, 2) each
_FIELD_MAJOR = np.array(
    [b * _WIDTH + j for lo, hi in ((0, 2), (2, 6), (6, 10), (10, 12), (12, 14))
     for b in range(N_BEARINGS) for j in range(lo, hi)]
)  # fmt: skip
#: the inverse: the field-major place of each flat bearing-input index b * width + j
_SLOT = np.argsort(_FIELD_MAJOR)
#: the output block's values from (journal positions, velocities, mesh force and TE,
#: wheel motion) flattened and joined: per bearing x, y, vx, vy, then the globals
_BLOCK_ORDER = [
    *(k for b in range(N_BEARINGS) for k in (2 * b, 2 * b + 1, 8 + 2 * b, 9 + 2 * b)),
    *range(16, 22),
]
_JOURNALS = itemgetter(*_BLOCK_ORDER[:18])  # journal motion, mesh force, TE
_BLOCK = itemgetter(*_BLOCK_ORDER)


def _block_source(out) -> list[float]:
    """The outputs' numbers in the order :data:`_BLOCK_ORDER` picks from."""
    return [
        *out.position.ravel().tolist(), *out.velocity.ravel().tolist(),
        out.mesh_force, out.transmission_error, *out.wheel_motion.ravel().tolist(),
    ]  # fmt: skip


def _stepper(model) -> StructureStepper:
    """The FMU's stepper: its bearing forces are inputs, so its outputs go without them;
    a master re-steps an instant with new inputs, so it keeps the free response."""
    stepper = StructureStepper(model)
    stepper.bearing_forces = False
    stepper.keep_free_response = True
    return stepper


class GearShaftStructure(StructureSteps, Fmi2Slave):
    """Gear-shaft structure of the paper with external bearing forces, SI units."""

    author = "cosim"
    description = (
        "Two Timoshenko shafts, spur gear pair (Velex-Maatar thin-slice mesh), torque "
        "and unbalance loads, modal damping, Newmark (beta 1/4, gamma 1/2) with Newton on "
        "the mesh contact. Bearing forces are inputs (force + tangents + evaluation point), "
        "journal motions and shaft speeds are outputs. No direct feedthrough. Keeps its own "
        "Newmark step dt = mesh period / steps_per_mesh_period: a communication step H = n dt "
        "runs n steps, any other H ceil(H/dt) equal steps, H < 1e-9 dt leaves the state; the "
        "bearing inputs act as their linearisation over the sub-steps."
    )
    default_experiment = DefaultExperiment(
        start_time=0.0, stop_time=128 * _PAPER.time_step, step_size=_PAPER.time_step
    )

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        if self.resources:  # the finite-bearing tables this FMU ships (film_model = 1)
            add_table_folder(Path(self.resources) / TABLE_FOLDER)
        self._par = parameter_values(_PAPER)
        # The effective bearing inputs, in field-major order (_FIELD_MAJOR): one buffer
        # written in place, whose views are the linearisation every step takes (the
        # compiled step's arrays as they are); a saved FMU state holds a copy.
        self._inputs = np.zeros(N_BEARINGS * _WIDTH)
        self._staged = ValuePacker(N_BEARINGS * _WIDTH)  # (the master's setReal, as sent)
        self._bearings = field_major_linearisation(self._inputs, N_BEARINGS)
        self._set = np.zeros(self._inputs.shape, dtype=bool)  # set by the importer (same order)
        self._all_set = np.ones(self._inputs.shape, dtype=bool)
        self._all_set.flags.writeable = False
        self._model = None
        self._stepper = None
        self._initialising = True  # until exitInitializationMode
        self._from_inputs = False  # parameter equilibrium_from_inputs
        self._inputs_version = 0  # counts input changes (the static state follows them)
        self._started_at = -1
        self._reinitialised = ""  # what the importer did wrong (steps refused until reset)
        self._drive_in = {"speed_in": None, "torque_in": None}  # None: the parameter's value

        ports = Ports(self)
        for name, kind, unit, desc in STRUCTURE_PARAMETERS:
            ports.parameter(
                name, unit, desc, self._par_getter(name), self._par_setter(name, kind), kind
            )
        ports.parameter(
            "equilibrium_from_inputs",
            None,
            "in Initialization Mode, the static state on the bearing inputs (for a master "
            "that iterates the coupled static equilibrium); false: on the structure's own "
            "bearing model (film_model)",
            lambda: self._from_inputs,
            self._set_from_inputs,
            bool,
        )
        for b in range(N_BEARINGS):
            for j, (field, unit, desc) in enumerate(BEARING_INPUT_FIELDS):
                ports.input(
                    f"b{b + 1}_{field}", unit, f"bearing {b + 1}: {desc}",
                    self._in_getter(b, j), self._in_setter(b, j),
                )  # fmt: skip
        for b in range(N_BEARINGS):
            for j, (field, unit, desc) in enumerate(BEARING_OUTPUT_FIELDS):
                ports.output(f"b{b + 1}_{field}", unit, f"bearing {b + 1}: {desc}",
                             self._journal_getter(b, j))  # fmt: skip
        for name, unit, desc in STRUCTURE_OUTPUTS:
            ports.output(name, unit, desc, self._global_getter(name))
        for b in range(N_BEARINGS):
            shaft = "pinion shaft: +speed" if b < 2 else "gear shaft: -speed*z1/z2"
            ports.output(
                f"b{b + 1}_omega", "rad/s",
                f"bearing {b + 1}: shaft speed of the journal ({shaft}), for the bearing's omega",
                self._speed_getter(b), depends=("speed_in",),
            )  # fmt: skip
        ports.drive_inputs("pinion")
        ports.initial_depends_on_inputs = True  # the static state follows the bearing inputs
        # The master moves all bearing inputs in one setReal and reads all
        # journal outputs in one getReal: one array store, one list.
        width = len(BEARING_INPUT_FIELDS)
        ports.input_array(
            {f"b{b + 1}_{f}": b * width + j for b in range(N_BEARINGS)
             for j, (f, _, _) in enumerate(BEARING_INPUT_FIELDS)},
            self._store_inputs,
        )  # fmt: skip
        names = [f"b{b + 1}_{f}" for b in range(N_BEARINGS) for f, _, _ in BEARING_OUTPUT_FIELDS]
        names += [name for name, _, _ in STRUCTURE_OUTPUTS[:6]]
        ports.output_block({n: i for i, n in enumerate(names)}, self._output_list)
        self._listed = (None, [])  # (StepOutputs, its values in block order)
        # the master's calls, served without the general plans: setReal of every
        # bearing input in order, getReal of the journal motion, mesh force and TE
        refs = {v.name: v.value_reference for v in self.vars.values()}
        self._all_inputs = [refs[f"b{b + 1}_{f}"] for b in range(N_BEARINGS)
                            for f, _, _ in BEARING_INPUT_FIELDS]  # fmt: skip
        self._journals = [refs[n] for n in names[:18]]
        self.ports = ports

    # -- variable access ---------------------------------------------------

    def _par_getter(self, name):
        return lambda: self._par[name]

    def _par_setter(self, name, kind):
        def setter(value):
            # a new dict (never changed in place): saved states share it
            self._par = {**self._par, name: kind(value)}
            self._model = self._stepper = None

        return setter

    def _set_from_inputs(self, value) -> None:
        self._from_inputs = bool(value)
        self._stepper = None

    def _in_getter(self, b, j):
        slot = int(_SLOT[b * len(BEARING_INPUT_FIELDS) + j])

        def getter():
            self._ensure_model()
            return float(self._inputs[slot])

        return getter

    def _in_setter(self, b, j):
        flat = (b * len(BEARING_INPUT_FIELDS) + j,)
        return lambda value: self._store_inputs(flat, [value])

    def _store_inputs(self, flat_indices, values) -> None:
        """Store ``values`` at the flat bearing-input indices b * width + j."""
        self._inputs_version += 1
        slots = _SLOT[np.asarray(flat_indices)]
        self._inputs[slots] = values
        self._mark_set(slots)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal. Every bearing input in order (the master's call each coupling
        iteration): one store into the field-major buffer; anything else: the ports'."""
        if vrs.__class__ is list and vrs == self._all_inputs:
            self._inputs[_SLOT] = self._staged(values)
            self._inputs_version += 1
            self._set = self._all_set
            return
        _ports_set_real(self, vrs, values)

    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal. The journal motion, mesh force and TE in block order (the
        master's read each step) straight from the step's outputs; else the ports'."""
        if vrs.__class__ is list and vrs == self._journals and not self._initialising:
            stepper = self._stepper
            if stepper is not None:
                return list(_JOURNALS(_block_source(stepper.outputs)))
        return _ports_get_real(self, vrs)

    def _output_list(self) -> list[float]:
        """Journal motion per bearing, mesh force, TE, wheel motion (block order)."""
        out = self._started().outputs
        if self._listed[0] is not out:
            self._listed = (out, list(_BLOCK(_block_source(out))))
        return self._listed[1]

    def _journal_getter(self, b, j):
        def getter():
            out = self._started().outputs
            return float((out.position if j < 2 else out.velocity)[b, j % 2])

        return getter

    def _speed_getter(self, b):
        def getter():
            params = self._ensure_model().params
            speed = self._drive_in["speed_in"]
            if speed is None or speed == params.speed:
                return params.bearing_speed(b)
            return speed if b < 2 else speed * params.gear_speed / params.speed

        return getter

    def _global_getter(self, name):
        def getter():
            out = self._started().outputs
            if name in ("mesh_force", "transmission_error"):
                return getattr(out, name)
            if name == "static_mesh_force_max":
                return self._model.quasi_static_mesh_force_max()
            wheel, axis = name.split("_")
            return float(out.wheel_motion[0 if wheel == "pinion" else 1, "xy".index(axis)])

        return getter

    # -- physics calls -----------------------------------------------------

    def _ensure_model(self):
        if self._model is None:
            try:
                params = system_parameters(self._par)
                self._warn_if_tables_are_built(params)
                self._model = gear_shaft_model(params)
            except CosimError as err:
                self.log(f"{self.instance_name}: {err}", Fmi2Status.error)
                raise
            defaults = static_bearing_inputs(self._model).reshape(-1)[_FIELD_MAJOR]
            self._inputs[:] = np.where(self._set, self._inputs, defaults)
        return self._model

    def _warn_if_tables_are_built(self, params: SystemParameters) -> None:
        if params.film_model != "finite":
            return
        missing = sorted({b.length / b.diameter for b in params.bearings
                          if find_table(b.length / b.diameter) is None})  # fmt: skip
        if missing:
            self.log(
                f"{self.instance_name}: film_model = 1 (finite) and no prebuilt table for "
                f"L/D = {', '.join(f'{v:.6g}' for v in missing)} (the FMU ships 0.2 and 0.5): "
                "building it now (seconds; cached in $COSIM_CACHE/finite_bearing). Building "
                "imports scipy.interpolate, whose _uarray module a C host (FMU Compliance "
                "Checker, Simulink, Dymola) may not survive at its exit",
                Fmi2Status.warning,
            )

    def _started(self) -> StructureStepper:
        follow = self._from_inputs and self._initialising
        if follow and self._started_at != self._inputs_version:
            self._stepper = None  # Initialization Mode: the static state follows the inputs
        if self._stepper is None:
            model = self._ensure_model()
            stepper = _stepper(model)
            if follow and self._set.any():  # the equilibrium on the importer's bearings
                bearings = self._bearings
                try:
                    x0 = model.static_under(bearings)
                except (CosimError, np.linalg.LinAlgError) as err:
                    self.log(
                        f"{self.instance_name}: no static equilibrium on the bearing inputs "
                        f"(forces and tangents b1..b4_*): {err}",
                        Fmi2Status.error,
                    )
                    raise
                stepper.start(bearings, x0=x0)
            else:
                stepper.start(model.linear_bearings)
            self._stepper = stepper
            self._started_at = self._inputs_version
        return self._stepper

    def setup_experiment(self, start_time, stop_time=None, tolerance=None) -> None:
        self._refuse_second_initialisation("fmi2SetupExperiment")

    def enter_initialization_mode(self) -> None:
        self._refuse_second_initialisation("fmi2EnterInitializationMode")

    def _refuse_second_initialisation(self, call: str) -> None:
        if self._initialising:
            return
        time = self._stepper.state.time if self._stepper is not None else 0.0
        self._reinitialised = (
            f"{call} after the run had started (t = {time:.9g} s) without fmi2Reset: the "
            "structure cannot start again from that state; call fmi2Reset (or restore a "
            "saved FMU state) before initialising again"
        )
        self.log(f"{self.instance_name}: {self._reinitialised}", Fmi2Status.error)

    def exit_initialization_mode(self) -> None:
        if self._reinitialised:
            return
        self._started()  # the static state of the last inputs
        self._initialising = False

    def do_step(self, current_time: float, step_size: float) -> bool:
        stepper = self._stepper
        if (
            stepper is not None
            and not self._initialising
            and not self._reinitialised
            and self._drive_in["speed_in"] is None
            and self._drive_in["torque_in"] is None
        ):
            # The master's step: one Newmark step of dt, no drive input, in time. The
            # general path's checks and sub-step rule give the same single step.
            dt = stepper.dt
            if abs(step_size - dt) <= STEP_MATCH * step_size and abs(
                current_time - stepper.state.time
            ) <= STEP_MATCH * max(step_size, dt, abs(current_time)):
                return self._advance(stepper, current_time, ((None, None),), dt)
        return self._do_step(current_time, step_size)

    def _do_step(self, current_time: float, step_size: float) -> bool:
        """doStep with every check and any step size or drive input."""
        if self._reinitialised:
            self.log(f"{self.instance_name}: doStep refused: {self._reinitialised}",
                     Fmi2Status.error)  # fmt: skip
            return False
        stepper = self._started()
        lag = current_time - stepper.state.time
        # (steps of n·Δt matched to a relative 1e-9 may drift by that much in total)
        if abs(lag) > STEP_MATCH * max(step_size, stepper.dt, abs(current_time)):
            self.log(
                f"{self.instance_name}: doStep at t = {current_time!r} s but the structure is "
                f"at t = {stepper.state.time!r} s; stepping from the structure's time",
                Fmi2Status.warning,
            )
        return self._sub_steps(stepper, current_time, step_size)

    # -- FMU state ----------------------------------------------------------

    def _get_fmu_state(self) -> dict:
        return {
            "par": self._par,
            "inputs": self._inputs.copy(),  # (field-major, as _FIELD_MAJOR)
            "set": self._set if self._set is self._all_set else self._set.copy(),
            "drive_in": self._drive_in,
            # (state, outputs and drive state are replaced by a step, never changed: kept
            # as they are, no copies on the hot path)
            "stepper": None
            if self._stepper is None
            else (self._stepper.state, self._stepper.outputs, self._stepper.drive_state),
        }

    def _set_fmu_state(self, state: dict) -> None:
        if (state["par"] is not self._par and state["par"] != self._par) or self._model is None:
            self._par = state["par"]
            self._model = self._stepper = None
            self._ensure_model()
        self._inputs[:] = state["inputs"]  # (in place: the linearisation views it)
        self._set = state["set"] if state["set"] is self._all_set else state["set"].copy()
        self._drive_in = state.get("drive_in", {"speed_in": None, "torque_in": None})
        self._started_at = -1  # (Initialization Mode: the static state follows the inputs)
        self._reinitialised = ""  # a restored state is a state the run can go on from
        if state["stepper"] is None:
            self._stepper = None
        else:
            if self._stepper is None:
                self._stepper = _stepper(self._model)
            stepper = self._stepper
            stepper.state, stepper.outputs, stepper.drive_state = state["stepper"]

    _fmu_state_to_bytes = staticmethod(state_to_bytes)
    _fmu_state_from_bytes = staticmethod(state_from_bytes)
