"""The GearShaftStructure FMU's parameters ⇄ :class:`~cosim.physics.structure.SystemParameters`.

One table, :data:`STRUCTURE_PARAMETERS`, names every scalar FMU parameter with
its type, unit and description; :func:`parameter_values` and
:func:`system_parameters` convert between the flat FMU values and the nested
dataclasses. :func:`gear_shaft_model` caches assembled models (assembly and
statics take ~2 s), so several structure instances or a restarted run with
the same parameters share one read-only model.
"""

from __future__ import annotations

import functools
import math
import struct
from dataclasses import replace

import numpy as np

from cosim.errors import InputError
from cosim.physics.bearing import JournalBearing
from cosim.physics.structure import FILM_MODELS, N_BEARINGS, GearShaftModel, SystemParameters

#: Codes of the Integer parameter ``film_model`` (index = code; an Integer, not a
#: String: OMSimulator's Python API cannot set String parameters from an .ssv).
FILM_MODEL_CODES = FILM_MODELS

#: (name, python type, unit, description); bearings b = 1..4 (1, 2 pinion shaft).
STRUCTURE_PARAMETERS: tuple[tuple[str, type, str | None, str], ...] = (
    ("speed", float, "rad/s", "pinion shaft speed"),
    ("torque", float, "N.m", "input torque on the pinion shaft"),
    ("unbalance", float, "m", "mass-centre eccentricity m.e of each wheel (paper eq. 12)"),
    ("damping_ratio", float, "1", "modal damping ratio on the linearised structure's modes"),
    ("output_coupling_stiffness", float, "N.m/rad",
     "torsional load coupling at the gear shaft output end"),
    ("axial_stiffness", float, "N/m", "axial stop at bearings 1 and 3"),
    ("gravity", bool, None, "include the weights of shafts and wheels"),
    ("steps_per_mesh_period", int, None, "time steps per mesh period (sets the default step)"),
    ("elements_per_shaft", int, None, "Timoshenko beam elements per shaft"),
    ("slices", int, None, "thin slices across the face width in the mesh model"),
    ("teeth_pinion", int, None, "number of pinion teeth z1"),
    ("teeth_gear", int, None, "number of gear teeth z2"),
    ("module", float, "m", "module"),
    ("pressure_angle", float, "rad", "reference pressure angle"),
    ("face_width_pinion", float, "m", "pinion face width"),
    ("face_width_gear", float, "m", "gear face width"),
    ("profile_shift_pinion", float, "1", "pinion profile shift coefficient x1"),
    ("profile_shift_gear", float, "1", "gear profile shift coefficient x2"),
    ("addendum_coefficient", float, "1", "basic rack addendum / module"),
    ("dedendum_coefficient", float, "1", "basic rack dedendum / module"),
    ("centre_distance", float, "m",
     "nominal centre distance; 0 = standard (z1+z2)m/2 + (x1+x2)m"),
    ("pinion_shaft_outer_diameter", float, "m", "pinion shaft outer diameter"),
    ("pinion_shaft_inner_diameter", float, "m", "pinion shaft inner diameter"),
    ("pinion_shaft_length", float, "m", "pinion shaft length (bearings at its ends)"),
    ("gear_shaft_outer_diameter", float, "m", "gear shaft outer diameter"),
    ("gear_shaft_inner_diameter", float, "m", "gear shaft inner diameter"),
    ("gear_shaft_length", float, "m", "gear shaft length (bearings at its ends)"),
    ("pinion_mass", float, "kg", "pinion wheel mass"),
    ("gear_mass", float, "kg", "gear wheel mass"),
    ("film_model", int, None,
     "bearing film theory of the static state, operating geometry and modal-damping basis: "
     "0 = short (closed form, ShortJournalBearing), 1 = finite (Reynolds equation table, "
     "FiniteJournalBearing)"),
) + tuple(
    (f"b{b}_{field}", float, unit,
     f"bearing {b} {text} (static state and modal-damping basis only; the dynamic "
     "bearing force comes from the inputs)")
    for b in range(1, N_BEARINGS + 1)
    for field, unit, text in (
        ("diameter", "m", "journal diameter"),
        ("length", "m", "length"),
        ("clearance", "m", "radial clearance"),
        ("viscosity", "Pa.s", "oil viscosity"),
    )
)  # fmt: skip

_GEAR_FIELDS = (
    "teeth_pinion", "teeth_gear", "module", "pressure_angle", "face_width_pinion",
    "face_width_gear", "profile_shift_pinion", "profile_shift_gear",
    "addendum_coefficient", "dedendum_coefficient",
)  # fmt: skip
_SCALAR_FIELDS = (
    "speed", "torque", "unbalance", "damping_ratio", "output_coupling_stiffness",
    "axial_stiffness", "gravity", "steps_per_mesh_period", "elements_per_shaft", "slices",
    "pinion_mass", "gear_mass",
)  # fmt: skip
_SHAFT_FIELDS = ("outer_diameter", "inner_diameter", "length")
_BEARING_FIELDS = ("diameter", "length", "clearance", "viscosity")


def parameter_values(params: SystemParameters | None = None) -> dict[str, float | int | bool]:
    """Flat FMU parameter values of ``params`` (default: the paper's system)."""
    p = SystemParameters() if params is None else params
    values: dict[str, float | int | bool] = {f: getattr(p, f) for f in _SCALAR_FIELDS}
    values.update({f: getattr(p.gear, f) for f in _GEAR_FIELDS})
    standard = p.gear.reference_centre_distance
    centre = p.gear.centre_distance
    values["centre_distance"] = 0.0 if math.isclose(centre, standard, rel_tol=1e-15) else centre
    for shaft in ("pinion_shaft", "gear_shaft"):
        spec = getattr(p, shaft)
        values.update({f"{shaft}_{f}": getattr(spec, f) for f in _SHAFT_FIELDS})
    for b, bearing in enumerate(p.bearings, start=1):
        values.update({f"b{b}_{f}": getattr(bearing, f) for f in _BEARING_FIELDS})
    values["film_model"] = FILM_MODEL_CODES.index(p.film_model)
    kinds = {name: kind for name, kind, _, _ in STRUCTURE_PARAMETERS}
    return {name: kinds[name](values[name]) for name, *_ in STRUCTURE_PARAMETERS}


def system_parameters(values: dict[str, float | int | bool]) -> SystemParameters:
    """The :class:`SystemParameters` of flat FMU parameter values (missing ones: defaults).

    Raises:
        InputError: a value out of range (message names the parameter).
    """
    base = SystemParameters()
    v = {**parameter_values(base), **values}
    gear = replace(
        base.gear,
        **{f: (int(v[f]) if f.startswith("teeth") else float(v[f])) for f in _GEAR_FIELDS},
        centre_distance=float(v["centre_distance"]) or None,
    )
    shafts = {
        shaft: replace(getattr(base, shaft), **{f: float(v[f"{shaft}_{f}"]) for f in _SHAFT_FIELDS})
        for shaft in ("pinion_shaft", "gear_shaft")
    }
    bearings = tuple(
        JournalBearing(*(float(v[f"b{b}_{f}"]) for f in _BEARING_FIELDS))
        for b in range(1, N_BEARINGS + 1)
    )
    kinds = {name: kind for name, kind, _, _ in STRUCTURE_PARAMETERS}
    scalars = {f: kinds[f](v[f]) for f in _SCALAR_FIELDS}
    code = v["film_model"]
    if isinstance(code, bool) or code not in range(len(FILM_MODEL_CODES)):
        raise InputError(
            f"parameter film_model = {code!r} is unknown: "
            + ", ".join(f"{i} = {name}" for i, name in enumerate(FILM_MODEL_CODES))
        )
    film = FILM_MODEL_CODES[int(code)]
    return replace(base, gear=gear, bearings=bearings, film_model=film, **shafts, **scalars)


@functools.lru_cache(maxsize=4)
def gear_shaft_model(params: SystemParameters) -> GearShaftModel:
    """The assembled model of ``params`` (cached; treat it as read-only)."""
    return GearShaftModel(params)


def static_bearing_inputs(model: GearShaftModel) -> np.ndarray:
    """(4, 14) structure bearing inputs at the static state: F = −load, K, C, q0, v = 0.

    Columns: Fx, Fy, Kxx, Kxy, Kyx, Kyy, Cxx, Cxy, Cyx, Cyy, x_eval, y_eval,
    vx_eval, vy_eval (N, N/m, N·s/m, m, m/s).
    """
    out = np.zeros((N_BEARINGS, len(BEARING_INPUT_FIELDS)))
    for b, st in enumerate(model.static.bearing_static):
        out[b, 0:2] = -model.static.loads[b]
        out[b, 2:6] = np.asarray(st.K).ravel()
        out[b, 6:10] = np.asarray(st.C).ravel()
        out[b, 10:12] = (st.x0, st.y0)
    return out


#: (suffix, unit, description) of the structure's per-bearing inputs b{b}_<suffix>.
BEARING_INPUT_FIELDS = (
    ("Fx", "N", "bearing force on the journal, x"),
    ("Fy", "N", "bearing force on the journal, y"),
    ("Kxx", "N/m", "bearing stiffness Kxx = -dFx/dx at the evaluation point"),
    ("Kxy", "N/m", "bearing stiffness Kxy = -dFx/dy at the evaluation point"),
    ("Kyx", "N/m", "bearing stiffness Kyx = -dFy/dx at the evaluation point"),
    ("Kyy", "N/m", "bearing stiffness Kyy = -dFy/dy at the evaluation point"),
    ("Cxx", "N.s/m", "bearing damping Cxx = -dFx/dvx at the evaluation point"),
    ("Cxy", "N.s/m", "bearing damping Cxy = -dFx/dvy at the evaluation point"),
    ("Cyx", "N.s/m", "bearing damping Cyx = -dFy/dvx at the evaluation point"),
    ("Cyy", "N.s/m", "bearing damping Cyy = -dFy/dvy at the evaluation point"),
    ("x_eval", "m", "journal x the force and tangents were evaluated at"),
    ("y_eval", "m", "journal y the force and tangents were evaluated at"),
    ("vx_eval", "m/s", "journal vx the force and tangents were evaluated at"),
    ("vy_eval", "m/s", "journal vy the force and tangents were evaluated at"),
)

#: (suffix, unit, description) of the structure's per-bearing outputs b{b}_<suffix>.
BEARING_OUTPUT_FIELDS = (
    ("x", "m", "journal centre x relative to the bearing centre"),
    ("y", "m", "journal centre y relative to the bearing centre"),
    ("vx", "m/s", "journal centre velocity x"),
    ("vy", "m/s", "journal centre velocity y"),
)

#: (name, unit, description) of the structure's global outputs.
STRUCTURE_OUTPUTS = (
    ("mesh_force", "N", "total normal tooth force"),
    ("transmission_error", "m", "mesh approach along the line of action from the rigid placement"),
    ("pinion_x", "m", "pinion wheel node displacement x"),
    ("pinion_y", "m", "pinion wheel node displacement y"),
    ("gear_x", "m", "gear wheel node displacement x"),
    ("gear_y", "m", "gear wheel node displacement y"),
    ("static_mesh_force_max", "N",
     "max quasi-static mesh force over a mesh period (reference of the dynamic factor R)"),
)  # fmt: skip


class ValuePacker:
    """``pack(values)``: a float64 array of ``values`` (a sequence of n numbers, as a
    setReal hands them over) packed into one buffer that the next call overwrites —
    about half the time of numpy's conversion of a list of 56. Values the packing
    refuses (not plain numbers) go through numpy's conversion instead; any other
    count than n is a ValueError (never broadcast).

    Args:
        n: the number of values.
    """

    def __init__(self, n: int) -> None:
        self.array = np.zeros(n)
        self._bytes = memoryview(self.array).cast("B")
        self._pack = struct.Struct(f"{n}d").pack_into

    def __call__(self, values):
        try:
            self._pack(self._bytes, 0, *values)
        except (struct.error, TypeError):
            array = np.asarray(values, dtype=float)
            if array.shape != self.array.shape:
                raise ValueError(f"{array.size} values for {self.array.size} inputs") from None
            return array
        return self.array


__all__ = [
    "BEARING_INPUT_FIELDS",
    "FILM_MODEL_CODES",
    "BEARING_OUTPUT_FIELDS",
    "STRUCTURE_OUTPUTS",
    "STRUCTURE_PARAMETERS",
    "ValuePacker",
    "gear_shaft_model",
    "parameter_values",
    "static_bearing_inputs",
    "system_parameters",
]
