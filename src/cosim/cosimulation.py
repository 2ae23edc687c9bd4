"""FMU co-simulation runs: an SSP system, the master, and the run's files.

The SSP says who exchanges what (preCICE style): the structure component is
the one whose ``b1_x`` output is connected; bearing b is the component its
``b{b}_x`` feeds. The minimal bearing contract, per bearing b: the
structure's ``b{b}_x, b{b}_y, b{b}_vx, b{b}_vy`` feed four inputs of one
bearing component, and two Real outputs of that component feed the
structure's ``b{b}_Fx, b{b}_Fy``. The bearing's port names are whatever the
connections say. Optional: eight outputs feeding ``b{b}_Kxx … b{b}_Cyy``
(all or none: the FMU's own tangents), echoes feeding ``b{b}_x_eval …``
(ignored: the master knows where it evaluated), and ``structure.b{b}_omega``
feeding the bearing's speed input. The structure inputs the SSP leaves
unconnected are the master's to set. The FMUs never know about each other.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim import interrupts
from cosim.errors import CosimError, CosimWarning, InputError, RunFailed
from cosim.io.recorder import RunRecorder
from cosim.io.ssp import load_system, read_fmu_description
from cosim.master.convergence import excitation_predictor, velocity_scales
from cosim.master.coupling import make_coupling
from cosim.master.fmu_components import (
    BEARING_INPUTS,
    BEARING_OUTPUTS,
    STRUCTURE_BEARING_INPUTS,
    STRUCTURE_BEARING_OUTPUTS,
    FMUInstance,
    FMUStructure,
)
from cosim.master.jacobian import TANGENT_FIELDS, BearingPorts, bearing_component
from cosim.master.master import (
    CoSimulation,
    TimedBearings,
    coupled_static_equilibrium,
    evaluate_bearings,
    follows_its_own_time,
)
from cosim.physics.structure import SystemParameters

N_BEARINGS = 4
BEARING_KINDS = {
    "ShortJournalBearing": "nonlinear",
    "LinearJournalBearing": "linear",
    "FiniteJournalBearing": "finite",
    "RollingElementBearing": "rolling",
}
#: the project's bearing FMU of each bearing model (what ``bearing=`` swaps in)
BEARING_FMUS = {kind: fmu for fmu, kind in BEARING_KINDS.items()}
#: film theory (the structure FMU's Integer ``film_model``: 0 short, 1 finite) of each
#: bearing model: the linear bearing FMU linearises the short bearing
FILM_MODEL_OF = {"nonlinear": 0, "linear": 0, "finite": 1, "rolling": 0}
#: bearing models the monolithic engine has no model of (co-simulation only)
COSIM_ONLY = ("rolling",)
#: the project's bearing FMUs' port names (what a swapped-in FMU offers)
PROJECT_BEARING_PORTS = BearingPorts(BEARING_INPUTS, BEARING_OUTPUTS[:2], TANGENT_FIELDS)
#: parameters the master reads from the structure FMU (besides its bearing ports)
STRUCTURE_PARAMETERS = ("speed", "teeth_pinion", "teeth_gear", "steps_per_mesh_period")
STRUCTURE_MONITORS = ("mesh_force", "transmission_error", "static_mesh_force_max")


@dataclass(frozen=True)
class Roles:
    """Component names: the structure and the four bearings (bearing 1 first).

    Attributes:
        ports: per bearing, its port names (:class:`~cosim.master.jacobian.BearingPorts`).
        omega_inputs: per bearing, the input fed by ``structure.b{b}_omega``, or None.
    """

    structure: str
    bearings: tuple[str, str, str, str]
    ports: tuple[BearingPorts, ...] = ()
    omega_inputs: tuple[str | None, ...] = (None,) * N_BEARINGS


def _outputs_of(spec, name: str) -> str:
    md = spec.components[name].model_description
    names = sorted(v.name for v in md.modelVariables if v.causality == "output")
    return ", ".join(names[:12]) + (" …" if len(names) > 12 else "") if names else "none"


def _bearing_ports(spec, structure: str, b: int) -> tuple[str, BearingPorts, str | None]:
    """(component, ports, omega input) of bearing b from the connections."""
    feeds = {c.start_connector: (c.end_element, c.end_connector) for c in spec.connections
             if c.start_element == structure}  # fmt: skip
    fed_by = {c.end_connector: (c.start_element, c.start_connector) for c in spec.connections
              if c.end_element == structure}  # fmt: skip
    where = f"{spec.path}: bearing {b}"
    targets = [feeds.get(f"b{b}_{q}") for q in STRUCTURE_BEARING_OUTPUTS]
    if targets[0] is None:
        raise InputError(f"{where}: structure output b{b}_x is not connected to a bearing")
    bearing = targets[0][0]
    for q, target in zip(STRUCTURE_BEARING_OUTPUTS, targets, strict=True):
        if target is None or target[0] != bearing:
            got = "nothing" if target is None else f"{target[0]}.{target[1]}"
            raise InputError(
                f"{where} ({bearing}): structure output b{b}_{q} feeds {got}; the four "
                f"journal motions b{b}_x, b{b}_y, b{b}_vx, b{b}_vy must feed four inputs of "
                f"the same bearing component (x, y, vx, vy: m, m/s)"
            )
    motion = tuple(t[1] for t in targets)
    where = f"{where} ({bearing})"
    force = []
    for f in ("Fx", "Fy"):
        src = fed_by.get(f"b{b}_{f}")
        if src is None or src[0] != bearing:
            got = "is not connected" if src is None else f"is fed by {src[0]}.{src[1]}"
            raise InputError(
                f"{where}: structure input b{b}_{f} {got}: a bearing FMU must offer the film "
                f"force on the journal as Real outputs (Fx, Fy in N, the structure's frame) "
                f"connected {bearing}.<output> -> {structure}.b{b}_Fx and b{b}_Fy; "
                f"{bearing}'s outputs: {_outputs_of(spec, bearing)}"
            )
        force.append(src[1])
    tangent_srcs = [fed_by.get(f"b{b}_{t}") for t in TANGENT_FIELDS]
    connected = [t for t, src in zip(TANGENT_FIELDS, tangent_srcs, strict=True) if src]
    if connected and len(connected) < len(TANGENT_FIELDS):
        missing = [t for t in TANGENT_FIELDS if t not in connected]
        raise InputError(
            f"{where}: {len(connected)} of the 8 tangent inputs b{b}_Kxx … b{b}_Cyy are "
            f"connected (missing {', '.join(f'b{b}_{t}' for t in missing)}): connect all "
            "eight from the bearing's tangent outputs, or none (the master then builds the "
            "tangents itself)"
        )
    tangents = None
    if connected:
        if any(src[0] != bearing for src in tangent_srcs):
            raise InputError(f"{where}: the tangent inputs b{b}_K…/C… come from another component")
        tangents = tuple(src[1] for src in tangent_srcs)
    omega = feeds.get(f"b{b}_omega")
    if omega is not None and omega[0] != bearing:
        raise InputError(
            f"{where}: structure output b{b}_omega feeds {omega[0]}.{omega[1]}, not bearing {b}"
        )
    return bearing, BearingPorts(motion, tuple(force), tangents), omega and omega[1]


def check_structure(spec, structure: str) -> None:
    """The structure component must be the project's GearShaftStructure or offer
    its interface; InputError naming what is missing otherwise."""
    comp = spec.components[structure]
    md = comp.model_description
    variables = {v.name: v for v in md.modelVariables}
    missing = []

    def lacks(name: str, causality: str) -> bool:
        return getattr(variables.get(name), "causality", None) != causality

    for b in range(1, N_BEARINGS + 1):
        missing += [f"output b{b}_{q}" for q in STRUCTURE_BEARING_OUTPUTS
                    if lacks(f"b{b}_{q}", "output")]  # fmt: skip
        missing += [f"input b{b}_{q}" for q in STRUCTURE_BEARING_INPUTS
                    if lacks(f"b{b}_{q}", "input")]  # fmt: skip
        if f"b{b}_clearance" not in variables:
            missing.append(f"parameter b{b}_clearance")
    missing += [f"parameter {p}" for p in STRUCTURE_PARAMETERS if p not in variables]
    missing += [f"output {p}" for p in STRUCTURE_MONITORS if p not in variables]
    if md.coSimulation is not None and not md.coSimulation.canGetAndSetFMUstate:
        missing.append("capability canGetAndSetFMUstate (the master repeats each step)")
    if missing:
        raise InputError(
            f"{spec.path}: component {structure!r} ({comp.fmu.name}) is not a structure FMU "
            f"the master can drive: it lacks {len(missing)} of the ports and capabilities it "
            f"needs, e.g. {', '.join(missing[:6])}. The structure must be the project's "
            "GearShaftStructure (build/fmus/GearShaftStructure.fmu, `cosim build`) or offer "
            "its interface: per bearing b = 1..4 outputs b{b}_x, b{b}_y, b{b}_vx, b{b}_vy, "
            "inputs b{b}_Fx … b{b}_Cyy and b{b}_x_eval … b{b}_vy_eval, parameters speed, "
            "teeth_pinion, teeth_gear, steps_per_mesh_period, b{b}_clearance, outputs "
            "mesh_force, transmission_error, static_mesh_force_max, and fmi2Get/SetFMUstate"
        )


def identify_roles(spec) -> Roles:
    """Find the structure and the bearings from the connections, and check the
    minimal contract of each bearing (InputError otherwise)."""
    starts = [c for c in spec.connections if c.start_connector == "b1_x"]
    if not starts:
        raise InputError(
            f"{spec.path}: no connection from a structure output b1_x: the system needs a "
            "structure component (GearShaftStructure ports) whose outputs b{b}_x, b{b}_y, "
            "b{b}_vx, b{b}_vy feed four bearing components, b = 1..4"
        )
    structure = starts[0].start_element
    check_structure(spec, structure)
    found = [_bearing_ports(spec, structure, b) for b in range(1, N_BEARINGS + 1)]
    names = [f[0] for f in found]
    if len(set(names)) < N_BEARINGS:
        raise InputError(
            f"{spec.path}: the four bearings must be four components (one FMU instance each); "
            f"the connections give {', '.join(names)}"
        )
    return Roles(structure, tuple(names), tuple(f[1] for f in found), tuple(f[2] for f in found))


def bearing_kind(instance: FMUInstance) -> str:
    """nonlinear / linear for the project's bearing FMUs, else the model name."""
    return BEARING_KINDS.get(instance.md.modelName, instance.md.modelName)


@dataclass
class CoSimRun:
    """The instantiated system of one run.

    Attributes:
        ports: per bearing, the port names the master uses.
        omega_sources: per bearing, where its shaft speed came from (summary).
    """

    structure: FMUInstance
    bearings: list[FMUInstance]
    clearances: np.ndarray
    speeds: np.ndarray
    params: dict
    ports: tuple[BearingPorts, ...] = ()
    omega_sources: tuple[str, ...] = ()
    parameter_mismatches: tuple[str, ...] = ()

    def close(self) -> None:
        for inst in [self.structure, *self.bearings]:
            inst.close()


def _omega(spec, roles: Roles, b: int, variables: dict, params: dict, speed: float, swapped: bool,
           overridden: bool, structure_value, own_speed: float | None = None
           ) -> tuple[dict, str]:  # fmt: skip
    """Bearing b's start values with its shaft speed, and where the speed came from.

    Connected from the structure's b{b}_omega: that output's value; bound in
    an .ssv (variable ``omega``): that value, which must be the shaft's speed
    (the structure's speed, teeth_pinion, teeth_gear); when the run overrides
    the speed, the run's speed replaces it, but the bound value must still be
    ``own_speed``, the shaft's speed at the SSP's own structure speed (a value
    that is wrong in the file is refused even when a run does not use it);
    else the master sets ``omega`` if the FMU has it.
    """
    name = roles.bearings[b]
    target = None if swapped else roles.omega_inputs[b]
    expected = own_speed if overridden else speed

    def check_bound(variable: str) -> None:
        bound = float(params[variable])
        if expected is not None and not abs(bound - expected) <= 1e-9 * abs(expected):
            raise InputError(
                f"{spec.path}: bearing {b + 1} ({name}): the parameter set binds "
                f"{name}.{variable} = {bound:.9g} rad/s, but at the SSP's own structure speed "
                f"that shaft turns at {expected:.9g} rad/s "
                f"(structure speed, teeth_pinion, teeth_gear; the gear shaft turns the other "
                f"way, so its omega is negative): fix the .ssv, or leave {variable} unbound and "
                f"the {'connection' if variable == target else 'master'} sets it"
            )

    if target is not None:
        if target in params:  # the start value the connection replaces: it must agree
            check_bound(target)
        params[target] = structure_value(f"b{b + 1}_omega")
        return params, f"connected: {roles.structure}.b{b + 1}_omega -> {name}.{target}"
    var = variables.get("omega")
    if var is None:
        return params, "none: the bearing FMU has no variable omega (its speed is its own)"
    if var.type != "Real" or var.causality not in ("input", "parameter"):
        raise InputError(
            f"{spec.path}: bearing {b + 1} ({name}): variable omega is a {var.type} "
            f"{var.causality}; the shaft speed must be a Real input or parameter (rad/s)"
        )
    if "omega" in params and not swapped:
        check_bound("omega")
        if overridden:
            params["omega"] = speed
            return params, "master: the run's speed overrides the .ssv value"
        return params, "ssv"
    params["omega"] = speed
    return params, "master"


def instantiate(
    spec,
    roles: Roles,
    speed: float | None = None,
    torque: float | None = None,
    unbalance: float | None = None,
    bearing_fmu: Path | None = None,
    film_model: int | None = None,
) -> CoSimRun:
    """Instantiate the FMUs with the SSP parameters and the run's overrides.

    The bearing speeds follow the structure's speed (pinion bearings 1, 2 at
    +speed, gear bearings 3, 4 at −speed·z1/z2): see :func:`_omega` for how
    each bearing gets its own. Linear bearings get their static load from the
    structure's static state, read through its FMU. ``bearing_fmu`` replaces
    every bearing component's FMU (the swap, with the project's port names);
    ``film_model`` (0 short, 1 finite) sets the structure's film model, where
    the structure FMU has that parameter.
    """
    comp = spec.components
    sparams = dict(comp[roles.structure].parameters)
    for key, value in (("speed", speed), ("torque", torque), ("unbalance", unbalance)):
        if value is not None:
            sparams[key] = value
    structure_variables = {v.name for v in comp[roles.structure].model_description.modelVariables}
    if film_model is not None and "film_model" in structure_variables:
        sparams["film_model"] = film_model
    # The structure stays in Initialization Mode: where it can, the master
    # finds the coupled static equilibrium through it and the bearing FMUs.
    if "equilibrium_from_inputs" in structure_variables:
        sparams["equilibrium_from_inputs"] = True
    structure = FMUInstance(comp[roles.structure].fmu, roles.structure, sparams, initialise=False)
    get = structure.value
    pinion_speed = get("speed")
    ratio = get("teeth_pinion") / get("teeth_gear")
    speeds = np.array([pinion_speed, pinion_speed, -pinion_speed * ratio, -pinion_speed * ratio])
    clearances = np.array([get(f"b{b}_clearance") for b in range(1, N_BEARINGS + 1)])
    if "unbalance" in structure_variables:
        from cosim.limits import check_unbalance

        try:
            check_unbalance(float(get("unbalance")), pinion_speed, "unbalance")
        except InputError as err:
            structure.close()
            raise InputError(f"{spec.path}: structure {roles.structure!r}: {err}") from None
    own_speeds = None  # the shafts' speeds at the SSP's own structure speed (rad/s)
    if speed is not None:
        own = comp[roles.structure].parameters.get("speed")
        if own is None:
            var = next(v for v in comp[roles.structure].model_description.modelVariables
                       if v.name == "speed")  # fmt: skip
            own = None if var.start is None else float(var.start)
        own_speeds = None if own is None else speeds * (float(own) / pinion_speed)
    static_forces = FMUStructure(structure).static_bearing_forces()
    bearings, ports, sources = [], [], []
    try:
        swap_md = None if bearing_fmu is None else read_fmu_description(bearing_fmu, "bearing FMU")
        for b, name in enumerate(roles.bearings):
            path = bearing_fmu or comp[name].fmu
            params = dict(comp[name].parameters)
            if bearing_fmu is not None:  # the swapped FMU runs at the shaft's speed
                params.pop("omega", None)
            md = swap_md or comp[name].model_description
            variables = {v.name: v for v in md.modelVariables}
            params, source = _omega(
                spec, roles, b, variables, params, speeds[b], bearing_fmu is not None,
                speed is not None, get, None if own_speeds is None else own_speeds[b],
            )  # fmt: skip
            if "static_load_x" in variables:
                params["static_load_x"], params["static_load_y"] = -static_forces[b]
            params = {k: v for k, v in params.items() if k in variables}
            bearings.append(FMUInstance(path, name, params))
            ports.append(PROJECT_BEARING_PORTS if bearing_fmu is not None else roles.ports[b])
            sources.append(source)
    except BaseException:
        structure.close()
        for inst in bearings:
            inst.close()
        raise
    try:
        mismatches = bearing_parameter_mismatches(structure, bearings, spec.path)
    except InputError:
        for inst in [structure, *bearings]:
            inst.close()
        raise
    return CoSimRun(
        structure, bearings, clearances, speeds, sparams, tuple(ports), tuple(sources), mismatches
    )


#: Bearing parameters both the structure (``b{b}_<name>``) and a bearing FMU may carry.
SHARED_BEARING_PARAMETERS = ("diameter", "length", "clearance", "viscosity")
#: the largest ratio (larger / smaller) between a bearing FMU's parameter and the
#: structure's copy that a run accepts (with a note): beyond a factor 2 the
#: structure's static state, ε and convergence scales describe another bearing
MAX_BEARING_MISMATCH_RATIO = 2.0


#: Boolean variable by which a bearing FMU declares that it is not a plain journal
#: bearing (false), as cosim.testing reads it
PLAIN_FLAG = "plain_bearing"


def bearing_parameter_mismatches(
    structure: FMUInstance, bearings: list[FMUInstance], system: Path | str = "system"
) -> tuple:
    """Where a bearing FMU's geometry or oil differs from the structure's copy.

    The bearing FMU's values make its film; the structure's ``b{b}_diameter …
    _viscosity`` make its static state, operating geometry and modal-damping
    basis, and the master's ε and convergence scales (m, Pa·s). A difference up
    to a factor :data:`MAX_BEARING_MISMATCH_RATIO` is allowed (the coupled static
    start follows the bearing FMUs) but is usually a user's half-made change:
    each one is reported, e.g. ``"bearing3.viscosity = 0.03 Pa.s,
    structure.b3_viscosity = 0.02"``. A larger one (or values of opposite sign)
    raises an InputError naming both values: the two copies describe two bearings.
    """
    out = []
    for b, inst in enumerate(bearings, start=1):
        if PLAIN_FLAG in inst.variables and not inst.value(PLAIN_FLAG):
            # not a journal bearing (a rolling-element bearing's "clearance" is its
            # radial play): the structure's b{b}_* film copy is no copy of its data
            continue
        for name in SHARED_BEARING_PARAMETERS:
            key = f"b{b}_{name}"
            if name not in inst.variables or key not in structure.variables:
                continue
            own, theirs = float(inst.value(name)), float(structure.value(key))
            if abs(own - theirs) > 1e-12 * max(abs(own), abs(theirs)):
                unit = inst.variables[name].unit or ""
                text = (f"{inst.name}.{name} = {own:.6g} {unit}, "
                        f"{structure.name}.{key} = {theirs:.6g}")  # fmt: skip
                small, large = sorted((abs(own), abs(theirs)))
                if own * theirs <= 0 or large > MAX_BEARING_MISMATCH_RATIO * small:
                    raise InputError(
                        f"{system}: bearing {b}: {text}: the bearing FMU's value and the "
                        f"structure's copy differ by more than a factor "
                        f"{MAX_BEARING_MISMATCH_RATIO:g}, so the structure's static state, "
                        "eccentricities and convergence scales would describe another bearing "
                        "than the film: set the same value in both (the .ssv binds "
                        f"{inst.name}.{name} and {structure.name}.{key})"
                    )
                out.append(text)
    return tuple(out)


def monolithic_setup(system: Path, bearing: str | None = None):
    """(SystemParameters, bearing model name) of an SSP system, for the monolithic engine.

    The structure parameters are the structure component's SSP values; the
    bearings must be the project's (ShortJournalBearing / LinearJournalBearing /
    FiniteJournalBearing, the latter with its default table options) unless
    ``bearing`` says which to use. The film model is the bearings' theory
    (finite for FiniteJournalBearing, short for the others, whose linear FMU
    linearises the short bearing), as the cosim engine runs it.
    """
    from cosim.fmi.ports import FINITE_TABLE_OPTIONS, GROOVE_PARAMETERS
    from cosim.fmi.system import system_parameters

    spec = load_system(system)
    roles = identify_roles(spec)
    params = system_parameters(dict(spec.components[roles.structure].parameters))
    if bearing is None:
        kinds = {
            BEARING_KINDS.get(spec.components[n].model_description.modelName)
            for n in roles.bearings
        }
        if len(kinds) != 1 or None in kinds:
            raise InputError(
                f"{system}: the monolithic engine runs the project's own bearing models only; "
                "this system has other bearing FMUs — use --engine cosim, or --bearing "
                "nonlinear|linear|finite to replace them"
            )
        bearing = kinds.pop()
        if bearing == "finite":  # the monolithic engine runs the default tables only
            # (and no grooves: grooves = 0, the groove1_* .. values then unused)
            defaults = {name: start for name, _, _, _, start in FINITE_TABLE_OPTIONS}
            defaults["grooves"] = GROOVE_PARAMETERS[0][4]
            for name in roles.bearings:
                given = spec.components[name].parameters
                off = {k: given[k] for k in defaults if k in given and given[k] != defaults[k]}
                if off:
                    sets = ", ".join(f"{k} = {v!r}" for k, v in off.items())
                    default = ", ".join(f"{k} = {v!r}" for k, v in defaults.items())
                    raise InputError(
                        f"{system}: bearing component {name} sets {sets}; the monolithic "
                        f"engine runs the finite bearing's default table ({default}): use "
                        "--engine cosim for other table options"
                    )
    if bearing in COSIM_ONLY:
        raise InputError(
            f"{system}: the monolithic engine has no {bearing}-element bearing model (its "
            "bearings are oil films): use --engine cosim"
        )
    film = "finite" if FILM_MODEL_OF[bearing] else "short"
    return params.with_(film_model=film), bearing


def structure_parameters(system: Path, film_model: str | None = None) -> SystemParameters:
    """The SystemParameters of an SSP system's structure component (its SSP values),
    with ``film_model`` ("short" / "finite") when given: what a run's plots need
    (clearances, speed, revolution window) for a user's system."""
    from cosim.fmi.system import system_parameters

    spec = load_system(system)
    params = system_parameters(dict(spec.components[identify_roles(spec).structure].parameters))
    return params if film_model is None else params.with_(film_model=film_model)


def simulate(
    system: Path | None,
    out_dir: Path,
    coupling: str = "newton",
    periods: int = 256,
    speed: float | None = None,
    torque: float | None = None,
    unbalance: float | None = None,
    bearing: str | None = None,
    tolerance: float = 1e-9,
    coupling_options: dict | None = None,
    speed_profile=None,
) -> dict:
    """Co-simulate an SSP system through its FMUs; writes results.csv and summary.json.

    Args:
        system: .ssp archive or .ssd file; None = the paper's system.
        out_dir: output folder.
        coupling: newton, aitken, iqn-ils or explicit.
        periods: mesh periods to simulate (steps = periods · steps_per_mesh_period).
        speed, torque, unbalance: overrides of the structure parameters (rad/s, N·m, m).
        bearing: None keeps the SSP's bearing FMUs (system None: the paper's
            system with ShortJournalBearing); "nonlinear" / "linear" / "finite"
            swaps every bearing for the project's ShortJournalBearing /
            LinearJournalBearing / FiniteJournalBearing FMU and sets the
            structure's film_model to that theory (short, short, finite); with
            system None it runs ``paper_<bearing>.ssp``.
        tolerance: relative interface tolerance of the master.
        coupling_options: keyword options of the coupling (e.g. ``{"reuse": 4}``
            for iqn-ils; see :mod:`cosim.master.coupling`).
        speed_profile: a :class:`~cosim.physics.drive.SpeedProfile` (run-up,
            coast-down): the structure is set up at its speed at t = 0 (``speed``
            must then be None), the master steps one mesh period at its top speed
            over steps_per_mesh_period and, before each step, sets the structure's
            ``speed_in`` to the profile's speed at the step's end and each bearing's
            omega input to the structure's b{b}_omega; results.csv gets drive_speed.

    Returns:
        The summary dict. A failure keeps the accepted steps on disk and
        records ``"status": "failed"``; the error is raised again.
    """
    from cosim.io.ssp_pack import paper_system_path
    from cosim.limits import check_tolerance

    if periods < 1:
        raise InputError(f"periods = {periods} must be >= 1 mesh period")
    check_tolerance(tolerance, "tolerance")
    algo = make_coupling(coupling, **(coupling_options or {}))
    if bearing is not None and bearing not in BEARING_FMUS:
        raise InputError(
            f"bearing model {bearing!r} unknown: choose one of {', '.join(BEARING_FMUS)}"
        )
    if bearing == "rolling" and system is not None:
        raise InputError(
            f"bearing model 'rolling' cannot replace the bearing FMUs of {system}: their "
            "parameters are a journal bearing's (the rolling bearing's clearance, elements and "
            "ball size are its own). Put RollingElementBearing components with their own "
            "parameters into the SSP (as build/ssp/paper_rolling.ssp does), or run "
            "--bearing rolling without SYSTEM for the paper's system on ball bearings"
        )
    spec = load_system(system if system is not None else paper_system_path(bearing or "nonlinear"))
    roles = identify_roles(spec)
    swap = film_model = None
    if bearing is not None:
        film_model = FILM_MODEL_OF[bearing]
        if system is not None:
            from cosim.fmi.build import ensure_built

            swap = ensure_built()[BEARING_FMUS[bearing]]
    if speed_profile is not None:
        if speed is not None:
            raise InputError("--speed and --speed-profile: give one (the profile's speed at "
                             "t = 0 is the run's operating point)")  # fmt: skip
        speed = speed_profile.start
    with interrupts.deferred():  # Ctrl-C / SIGTERM wait for the FMUs' code to return
        run = instantiate(spec, roles, speed, torque, unbalance, swap, film_model)
        try:
            return _run(
                run, spec, roles, algo, out_dir, periods, tolerance, speed is not None,
                speed_profile,
            )  # fmt: skip
        finally:
            run.close()


def _check_experiment(spec, h: float, speed_overridden: bool) -> None:
    """Warn about the SSP's DefaultExperiment values the run does not use.

    The master's step is one mesh period over ``steps_per_mesh_period`` at the
    pinion speed (the structure samples the mesh stiffness per period), the run
    starts at t = 0 from the static equilibrium and lasts ``periods`` mesh
    periods. A stepSize other than that step, a startTime other than 0, is
    reported (not refused: the run is well defined, and ``--speed`` changes the
    step legitimately, so with a speed override the step is not compared).
    """
    step = spec.step_size
    if step is not None and not speed_overridden and abs(step - h) > 1e-6 * h:
        warnings.warn(
            f"{spec.path}: the DefaultExperiment's stepSize {step:.6g} s is not used: the "
            f"master steps h = {h:.6g} s, one mesh period over the structure's "
            "steps_per_mesh_period at the pinion speed (the structure samples its mesh "
            "stiffness per period); set stepSize to that value or drop it",
            CosimWarning,
            stacklevel=3,
        )
    if spec.start_time != 0.0:
        warnings.warn(
            f"{spec.path}: the DefaultExperiment's startTime {spec.start_time:.6g} s is not "
            "used: a run starts at t = 0 s from the static equilibrium",
            CosimWarning,
            stacklevel=3,
        )


def _run(
    run: CoSimRun,
    spec,
    roles: Roles,
    algo,
    out_dir,
    periods,
    tolerance,
    speed_overridden=False,
    profile=None,
) -> dict:
    structure = FMUStructure(run.structure)
    get = run.structure.value
    steps_per_period = int(get("steps_per_mesh_period"))
    z1 = int(get("teeth_pinion"))
    h = 2 * np.pi / (abs(run.speeds[0]) * z1) / steps_per_period
    steps = periods * steps_per_period
    revolution = steps_per_period * z1
    drive = None
    if profile is not None:
        from cosim.monolithic import profile_summary, revolution_steps
        from cosim.physics.drive import run_steps

        h, steps = run_steps(profile, z1, steps_per_period, periods)
        profile = profile.over(steps * h)
        revolution = revolution_steps(profile.speed_at(steps * h), h)
        omegas = [f"b{b}_omega" for b in range(1, len(run.bearings) + 1)]
        drive = _DriveLink(run.structure, omegas, run.bearings)
    _check_experiment(spec, h, speed_overridden)
    bearings, jacobians, timed = bearing_setup(run, structure, h)
    if drive is not None:  # a rolling bearing's cage: the step's mean speed
        drive.held = [any(inst is t for t in timed) for inst in run.bearings]
    predictor = None
    if algo.iterative:
        predictor = excitation_predictor([steps_per_period], revolution, profile is None)
    recorder = RunRecorder(
        out_dir, steps, revolution, run.clearances, get("static_mesh_force_max"),
        drive=profile is not None,
    )  # fmt: skip
    kinds = sorted({bearing_kind(b) for b in run.bearings})
    extra = {
        "engine": "cosim",
        "bearing": kinds[0] if len(kinds) == 1 else ",".join(kinds),
        "coupling": algo.name,
        "periods": periods,
        "system": str(spec.path),
        "bearing_jacobian": jacobians,
        "bearing_omega": list(run.omega_sources),
        "bearing_parameter_mismatch": list(run.parameter_mismatches),
        "bearing_stepped": [inst in timed for inst in run.bearings],
    }
    if profile is not None:
        extra.update(profile_summary(profile, h, steps))
        extra["bearing_omega_driven"] = drive.driven
    if "film_model" in run.structure.variables:  # the structure's own bearing model
        from cosim.fmi.system import FILM_MODEL_CODES

        code = int(get("film_model"))
        extra["film_model"] = FILM_MODEL_CODES[code] if code < len(FILM_MODEL_CODES) else code
    if run.params.get("equilibrium_from_inputs"):
        try:
            equilibrium = coupled_static_equilibrium(structure, bearings, run.clearances)
        except CosimError as err:
            reason = f"the initial static equilibrium: {err}"
            summary = recorder.summary(status="failed", reason=reason, **extra)
            raise RunFailed(f"co-simulation failed at {reason}", summary) from err
        extra["initial_equilibrium"] = "coupled, through the FMUs"
        extra["initial_equilibrium_iterations"] = equilibrium.iterations
        extra["initial_force_mismatch"] = equilibrium.force_mismatch
        forces = equilibrium.forces
    else:  # a structure FMU without the parameter: its own static state
        structure.exit_initialization()
        extra["initial_equilibrium"] = "the structure FMU's own"
        forces = evaluate_bearings(bearings, structure.interface_outputs())[:, :2]
        f_in = structure.static_bearing_forces()
        extra["initial_force_mismatch"] = float(
            np.max(np.linalg.norm(forces - f_in, axis=1) / np.linalg.norm(f_in, axis=1))
        )
    u = structure.interface_outputs()
    mesh_force, te = structure.monitors()
    recorder.record(
        0.0, u[:, :2], u[:, 2:], forces, mesh_force, te, 0,
        drive_speed=None if profile is None else profile.start,
    )  # fmt: skip
    master = CoSimulation(
        structure, bearings, algo, run.clearances, run.speeds, tolerance, predictor=predictor,
        timed=TimedBearings(timed),
    )  # fmt: skip
    t0 = time.perf_counter()
    t = 0.0
    try:
        for k in range(steps):
            interrupts.check()  # a signal noted while FMU code ran stops here
            speed = None
            if drive is not None:  # the speed the step ends at (the structure is implicit)
                speed = profile.speed_at((k + 1) * h)
                drive.set_speed(speed)
            u = master.step(t, h)
            t = (k + 1) * h
            mesh_force, te = structure.monitors()
            recorder.record(
                t, u[:, :2], u[:, 2:], master.last_forces, mesh_force, te, master.last_iterations,
                drive_speed=speed,
            )  # fmt: skip
    except CosimError as err:
        reason = f"step {recorder.steps_done + 1}, t = {t:.6g} s: {err}"
        extra.update(master.stats.as_dict())
        summary = recorder.summary(status="failed", reason=reason, **extra)
        raise RunFailed(f"co-simulation failed at {reason}", summary) from err
    except BaseException:
        recorder.summary(status="interrupted", **extra)
        raise
    stats = master.stats.as_dict()
    calls = sum(inst.calls for inst in [run.structure, *run.bearings])
    stats["fmi_calls_per_step"] = calls / max(master.stats.steps, 1)
    stats["master_wall_time_s"] = time.perf_counter() - t0
    stats["stepping_wall_time_s"] = stats["master_wall_time_s"]  # (named as monolithic's)
    extra.update(stats)
    summary = recorder.summary(**extra)
    return summary


class _DriveLink:
    """The master's side of a speed profile: the structure's ``speed_in`` and each
    bearing's omega input, fed from the structure's omega outputs (set by the master
    before each step: the bearings then turn at the step's end speed).

    A bearing FMU whose omega acts over the whole next step (a rolling bearing's cage
    advances by ω_cage·h at the omega it holds, the FMI zero-order hold) gets the mean
    of the step's start and end speeds instead: its cage angle then gains the
    trapezoid of the speed, which is exact on a linear ramp and what the monolithic
    engine integrates.

    Args:
        structure: the structure FMU instance. omega_outputs: per bearing instance, the
            structure output that gives its shaft speed. bearings: the bearing instances.
        inputs: per bearing, its speed input's name (None: ``omega``).
        held: the bearing instances whose omega acts over the step (the master's
            timed bearings, :class:`~cosim.master.master.TimedBearings`).
    """

    def __init__(self, structure, omega_outputs, bearings, inputs=None, held=()) -> None:
        self.structure = structure
        if "speed_in" not in structure.variables:
            raise InputError(
                f"structure FMU {structure.path.name} has no input speed_in: rebuild it "
                "(cosim build) for --speed-profile"
            )
        self.speed_ref = structure.refs(["speed_in"])
        self.omega_refs = structure.refs(list(omega_outputs))
        self.targets = []
        self.driven = []
        self.held = [any(inst is h for h in held) for inst in bearings]
        self.last = [float(w) for w in structure.get(self.omega_refs)]  # at the start
        for inst, name in zip(bearings, inputs or [None] * len(bearings), strict=True):
            name = name or "omega"
            var = inst.variables.get(name)
            # a linear bearing keeps its coefficients of the operating point (as the
            # monolithic engine's does): re-linearising at each omega is another model
            if var is not None and var.causality == "input" and bearing_kind(inst) != "linear":
                self.targets.append((inst, inst.refs([name])))
                self.driven.append(True)
            else:  # its speed is its own (a parameter, or none at all)
                self.targets.append(None)
                self.driven.append(False)

    def set_speed(self, speed: float) -> None:
        """The driving shaft's speed (rad/s) at the end of the next step."""
        self.structure.set(self.speed_ref, [speed])
        omegas = [float(w) for w in self.structure.get(self.omega_refs)]
        for target, omega, last, held in zip(
            self.targets, omegas, self.last, self.held, strict=True
        ):
            if target is not None:
                target[0].set(target[1], [0.5 * (last + omega) if held else omega])
        self.last = omegas


def bearing_setup(run: CoSimRun, structure: FMUStructure, h: float) -> tuple[list, list, list]:
    """The master's bearing components of a run, each one's Jacobian source (from
    what its FMU offers, decided at the structure's own static journal positions,
    at rest) and the bearing FMUs whose force follows their own time (a rolling
    bearing's cage: the master steps them, :class:`~cosim.master.master.TimedBearings`);
    ``h`` the Newmark step (s). Used by ``cosim run`` and the composite FMU
    (:class:`cosim.composite.CoupledSystem`)."""
    start = structure.interface_outputs()
    start[:, 2:] = 0.0
    bearings, jacobians = [], []
    scales = velocity_scales(run.clearances, run.speeds, h)
    timed = []  # bearings whose force follows their own time (a rolling bearing's cage)
    for b, (inst, ports) in enumerate(zip(run.bearings, run.ports, strict=True)):
        comp, note = bearing_component(inst, ports, run.clearances[b], scales[b], start[b])
        bearings.append(comp)
        jacobians.append(note + comp.source)
        if follows_its_own_time(inst, inst.refs(ports.motion), inst.refs(ports.force), start[b], h):
            timed.append(inst)
    return bearings, jacobians, timed
