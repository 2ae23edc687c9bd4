"""The SystemStructure FMU of a system file (issue 19): its ports and parameters.

A system file's structure FMU carries the file in its resources
(:data:`SYSTEM_RESOURCE`) and declares its ports from it:

* per bearing ``<name>_x, _y, _vx, _vy`` outputs (m, m/s: the journal relative to
  the bearing centre), for every bearing;
* per film bearing (short, finite, linear) the inputs ``<name>_Fx … _Cyy`` and
  ``<name>_x_eval … _vy_eval`` (:data:`cosim.fmi.system.BEARING_INPUT_FIELDS`) and
  the output ``<name>_omega`` (rad/s, that shaft's speed). Spring bearings stay
  inside the structure (constant K, C: nothing to exchange);
* per mesh :func:`mesh_output_names` (force, transmission error, quasi-static
  force maximum), and per meshed wheel ``<wheel>_x, _y`` (m);
* per ``[[mounts]]`` pedestal ``<mount>_x, _y, _vx, _vy`` outputs (m, m/s: its
  displacement from the unloaded position). A mounted bearing's ``<name>_x …``
  are the journal's motion relative to its pedestal (issue 20).

A bearing named like another's port (``a`` and ``a_x``) would clash; the
file's names are unique and such pairs are not checked.

For the paper's file (bearings b1..b4, one mesh, wheels pinion and gear) these
are today's GearShaftStructure ports. The scalar parameters
(:data:`SYSTEM_PARAMETERS`) override the file's values and are settable from an
.ssv. No physics here: :class:`cosim.physics.system.model.SystemModel` does it.
"""

from __future__ import annotations

import math
from dataclasses import replace

from cosim.errors import InputError
from cosim.physics.system.description import SystemDescription, parse_system

try:
    import tomllib
except ImportError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: the system file inside the FMU's resources folder
SYSTEM_RESOURCE = "system.toml"
#: modelName of the system structure FMU
SYSTEM_FMU = "SystemStructure"

#: (name, python type, unit, description): the FMU's scalar parameters (override the file)
SYSTEM_PARAMETERS: tuple[tuple[str, type, str | None, str], ...] = (
    ("speed", float, "rad/s", "driving shaft speed ([drive] speed), > 0"),
    ("torque", float, "N.m", "input torque ([drive] torque), > 0"),
    ("damping_ratio", float, "1", "modal damping ratio ([solver] damping_ratio), [0, 1)"),
    ("steps_per_mesh_period", int, None,
     "Newmark steps per period of the fastest mesh ([solver] steps_per_mesh_period), >= 4"),
    ("gravity", bool, None, "include the weights ([solver] gravity)"),
)  # fmt: skip

#: the per-bearing outputs of every bearing
MOTION_FIELDS = ("x", "y", "vx", "vy")


def read_system(text: str, source: str = SYSTEM_RESOURCE) -> SystemDescription:
    """The validated description of a system file's text (SystemFileError otherwise)."""
    from cosim.physics.system.description import SystemFileError

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SystemFileError([f"{source}: not a valid TOML file: {err}"]) from None
    return parse_system(data, source=source)


def parameter_values(system: SystemDescription) -> dict[str, float | int | bool]:
    """The file's values of :data:`SYSTEM_PARAMETERS`."""
    return {
        "speed": float(system.drive.speed),
        "torque": float(system.drive.torque),
        "damping_ratio": float(system.solver.damping_ratio),
        "steps_per_mesh_period": int(system.solver.steps_per_mesh_period),
        "gravity": bool(system.solver.gravity),
    }


def with_parameters(system: SystemDescription, values: dict) -> SystemDescription:
    """``system`` with the FMU parameter values (InputError naming one out of range)."""
    v = {**parameter_values(system), **values}
    for key in ("speed", "torque"):
        if not (math.isfinite(v[key]) and v[key] > 0):
            raise InputError(f"parameter {key} = {v[key]!r} is out of range: must be > 0")
    if not 0.0 <= v["damping_ratio"] < 1.0:
        raise InputError(
            f"parameter damping_ratio = {v['damping_ratio']!r} is out of range: must be in [0, 1)"
        )
    if int(v["steps_per_mesh_period"]) < 4:
        raise InputError(
            f"parameter steps_per_mesh_period = {v['steps_per_mesh_period']!r} is out of "
            "range: must be >= 4"
        )
    return replace(
        system,
        drive=replace(system.drive, speed=float(v["speed"]), torque=float(v["torque"])),
        solver=replace(
            system.solver,
            damping_ratio=float(v["damping_ratio"]),
            steps_per_mesh_period=int(v["steps_per_mesh_period"]),
            gravity=bool(v["gravity"]),
        ),
    )


def film_bearings(system: SystemDescription) -> list[int]:
    """Indices of the bearings whose force comes from a bearing FMU (all but springs)."""
    return [i for i, b in enumerate(system.bearings) if b.model != "spring"]


def mesh_output_names(system: SystemDescription) -> list[tuple[str, str, str]]:
    """Per mesh (force, transmission error, quasi-static force max) output names:
    ``<mesh>_force, <mesh>_transmission_error, <mesh>_static_force_max``; a mesh named
    ``mesh`` (the paper's) keeps today's ``mesh_force, transmission_error,
    static_mesh_force_max``, as the results.csv columns do."""
    return [
        ("mesh_force", "transmission_error", "static_mesh_force_max") if m.name == "mesh" else
        (f"{m.name}_force", f"{m.name}_transmission_error", f"{m.name}_static_force_max")
        for m in system.meshes
    ]  # fmt: skip


def meshed_wheels(system: SystemDescription) -> list[str]:
    """The wheels a mesh names, in mesh order (each once)."""
    out: list[str] = []
    for m in system.meshes:
        out += [w for w in m.wheels if w not in out]
    return out


__all__ = [
    "MOTION_FIELDS",
    "SYSTEM_FMU",
    "SYSTEM_PARAMETERS",
    "SYSTEM_RESOURCE",
    "film_bearings",
    "mesh_output_names",
    "meshed_wheels",
    "parameter_values",
    "read_system",
    "with_parameters",
]
