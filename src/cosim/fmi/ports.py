"""Port helpers shared by the pythonfmu slave scripts in ``fmus/``.

pythonfmu 0.7 writes neither units nor ModelStructure dependencies. The slave
scripts therefore declare their variables through :class:`Ports`, which

* registers pythonfmu variables whose XML carries a ``unit`` attribute and a
  round-trip exact start value (:class:`UnitReal`; pythonfmu itself writes 16
  significant digits, which loses the last bit);
* records, for every output, the inputs it depends on and the kind of the
  dependency; :mod:`cosim.fmi.build` reads that record to rewrite the
  ModelStructure of the built FMU.

It also holds the bearing port table (the three bearing FMUs have the same
ports; :mod:`cosim.fmi.bearing_slave` declares them) and the FMU state
(de)serialisation. No physics here: the
numbers come from :mod:`cosim.physics`.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu.enums import Fmi2Causality, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, ScalarVariable

_MAX_PLANS = 64  # cached getReal / setReal value-reference lists per slave

#: SI base-unit exponents of every unit the FMUs use (FMI 2.0 <BaseUnit>).
UNIT_BASE: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "Pa.s": {"kg": 1, "m": -1, "s": -1},
}


class UnitReal(Real):
    """A pythonfmu Real with a ``unit`` and an exactly round-tripping start value."""

    def __init__(self, name: str, unit: str, start: float | None = None, **kwargs) -> None:
        if unit not in UNIT_BASE:
            raise ValueError(f"unit {unit!r} of {name} is not in UNIT_BASE")
        super().__init__(name, start=start, **kwargs)
        self.unit = unit

    def to_xml(self) -> Element:
        element = ScalarVariable.to_xml(self)
        attrib = {"unit": self.unit}
        if self.start is not None:
            attrib["start"] = repr(float(self.start))
        SubElement(element, "Real", attrib)
        return element


@dataclass(frozen=True)
class OutputDependency:
    """The inputs (names) an output depends on in step mode and the kind of each."""

    inputs: tuple[str, ...]
    kind: str


class Ports:
    """Declares the variables of one slave and records units and dependencies.

    Args:
        slave: the pythonfmu ``Fmi2Slave`` instance the variables belong to.
    """

    def __init__(self, slave) -> None:
        self._slave = slave
        self.outputs: dict[str, OutputDependency] = {}
        self.parameters: list[str] = []
        self.inputs: list[str] = []
        #: whether the outputs depend on the inputs in Initialization Mode
        self.initial_depends_on_inputs = True
        #: value reference → getter / setter of the Real variables (fast access)
        self.real_getters: dict[int, Callable[[], float]] = {}
        self.real_setters: dict[int, Callable[[float], None]] = {}
        #: outputs read from one list (see :meth:`output_block`): vr → position
        self.block_positions: dict[int, int] = {}
        self.block_values: Callable[[], list[float]] | None = None
        #: inputs stored in one array (see :meth:`input_array`): vr → flat index
        self.array_indices: dict[int, int] = {}
        self.array_store: Callable[[object, list[float]], None] | None = None
        self._get_plans: dict[tuple, list[int] | None] = {}
        self._set_plans: dict[tuple, np.ndarray | None] = {}

    def _register(self, var: ScalarVariable) -> None:
        self._slave.register_variable(var, nested=False)
        if isinstance(var, Real):
            self.real_getters[var.value_reference] = var.getter
            if var.setter is not None:
                self.real_setters[var.value_reference] = var.setter

    def parameter(
        self,
        name: str,
        unit: str | None,
        description: str,
        getter: Callable[[], object],
        setter: Callable[[object], None],
        kind: type = float,
    ) -> None:
        """A fixed parameter (set before exitInitializationMode). kind: float, int or bool."""
        common = dict(
            causality=Fmi2Causality.parameter,
            variability=Fmi2Variability.fixed,
            description=description,
            getter=getter,
            setter=setter,
        )
        if kind is float:
            var = UnitReal(name, unit or "1", **common)
        elif kind is int:
            var = Integer(name, **common)
        elif kind is bool:
            var = Boolean(name, **common)
        else:  # pragma: no cover - programming error
            raise TypeError(f"parameter kind {kind!r}")
        self._register(var)
        self.parameters.append(name)

    def drive_inputs(self, shaft: str) -> None:
        """The structure FMUs' continuous inputs ``speed_in`` (rad/s) and ``torque_in``
        (N.m), values at the end of the next doStep (``cosim.physics.drive``). They are
        kept in the slave's ``_drive_in`` dict (replaced on each set, so a saved FMU
        state can hold it as it is; None: never set) and read back as the parameters
        ``speed`` and ``torque`` in ``_par`` until set.

        Args:
            shaft: how the descriptions name the driving shaft ("pinion", "driving").
        """
        slave = self._slave

        def getter(name, parameter):
            def get():
                value = slave._drive_in[name]
                return float(slave._par[parameter] if value is None else value)

            return get

        def setter(name):
            def set_(value):
                slave._drive_in = {**slave._drive_in, name: float(value)}

            return set_

        for name, unit, parameter, desc in (
            ("speed_in", "rad/s", "speed", f"{shaft} shaft speed at the end of the next doStep"),
            ("torque_in", "N.m", "torque", "input torque at the end of the next doStep"),
        ):
            self.input(
                name, unit, f"{desc} (linear over the step; never set: the parameter "
                f"{parameter}, the operating point the structure is built at)",
                getter(name, parameter), setter(name),
            )  # fmt: skip

    def input(
        self,
        name: str,
        unit: str,
        description: str,
        getter: Callable[[], float],
        setter: Callable[[float], None],
    ) -> None:
        """A continuous Real input."""
        self._register(
            UnitReal(
                name,
                unit,
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous,
                description=description,
                getter=getter,
                setter=setter,
            )
        )
        self.inputs.append(name)

    def output(
        self,
        name: str,
        unit: str,
        description: str,
        getter: Callable[[], float],
        depends: Iterable[str] = (),
        kind: str = "dependent",
    ) -> None:
        """A continuous Real output depending (in step mode) on the inputs ``depends``."""
        self._register(
            UnitReal(
                name,
                unit,
                causality=Fmi2Causality.output,
                variability=Fmi2Variability.continuous,
                description=description,
                getter=getter,
            )
        )
        self.outputs[name] = OutputDependency(tuple(depends), kind)

    def output_block(self, positions: dict[str, int], values: Callable[[], list[float]]) -> None:
        """Declare outputs (name → position) whose values are ``values()[position]``.

        A getReal of block outputs only then calls ``values()`` once (the slave
        caches it per input set) instead of one getter per variable.
        """
        refs = {v.name: v.value_reference for v in self._slave.vars.values()}
        self.block_positions = {refs[n]: i for n, i in positions.items()}
        self.block_values = values

    def input_array(
        self, indices: dict[str, int], store: Callable[[object, list[float]], None]
    ) -> None:
        """Declare inputs (name → flat index) that live in one array of the slave.

        A setReal of such inputs then calls ``store(flat_indices, values)``
        once instead of one setter per variable; ``flat_indices`` is an int
        array, or a tuple of ints for up to 8 inputs.
        """
        refs = {v.name: v.value_reference for v in self._slave.vars.values()}
        self.array_indices = {refs[n]: i for n, i in indices.items()}
        self.array_store = store

    def get_plan(self, vrs: list[int]) -> list[int] | slice | None:
        """Block positions of ``vrs`` if all are block outputs, else None (cached): a
        slice when they are consecutive positions in order (one list slice to read)."""
        return _plan(self._get_plans, vrs, self.block_positions, _positions)

    def set_plan(self, vrs: list[int]) -> np.ndarray | tuple[int, ...] | None:
        """Flat array indices of ``vrs`` if all are array inputs, else None (cached):
        an int array, or a tuple for up to 8 (a short tuple iterates faster)."""
        return _plan(
            self._set_plans, vrs, self.array_indices,
            lambda idx: tuple(idx) if len(idx) <= 8 else np.array(idx),
        )  # fmt: skip


def _positions(idx: list[int]) -> list[int] | slice:
    """``idx``, or the slice it spans when it is a run of consecutive positions."""
    if idx and idx == list(range(idx[0], idx[0] + len(idx))):
        return slice(idx[0], idx[0] + len(idx))
    return idx


def _plan(cache: dict, vrs: list[int], index: dict[int, int], make):
    """``make([index[vr] for vr in vrs])`` if every vr is in ``index``, else None;
    remembered per value-reference list (up to _MAX_PLANS lists)."""
    last = cache.get(None)
    if last is not None and vrs.__class__ is list and last[0] == vrs:  # (no hashing)
        return last[1]
    key = tuple(vrs)
    plan = cache.get(key, False)
    if plan is False:
        plan = make([index[vr] for vr in key]) if all(vr in index for vr in key) else None
        if len(cache) < _MAX_PLANS:
            cache[key] = plan
    cache[None] = (list(key), plan)  # (a list: a list never equals a tuple)
    return plan


def get_real(slave, vrs: list[int]) -> list[float]:
    """Fast ``Fmi2Slave.get_real`` for slaves declared through :class:`Ports`.

    pythonfmu's version type-checks and converts every value; the Ports getters
    return floats already, and a read of block outputs (:meth:`Ports.output_block`)
    is one list lookup per value. Use as ``get_real = get_real`` in the class body.
    """
    ports = slave.ports
    plan = ports.get_plan(vrs) if ports.block_values is not None else None
    if plan is not None:
        values = ports.block_values()
        if plan.__class__ is slice:
            return values[plan]  # (a new list: the slave's own stays as it is)
        return [values[i] for i in plan]
    getters = ports.real_getters
    try:
        return [getters[vr]() for vr in vrs]
    except KeyError as err:
        raise TypeError(f"valueReference {err.args[0]} is not a Real variable") from None


def set_real(slave, vrs: list[int], values: list[float]) -> None:
    """Fast ``Fmi2Slave.set_real`` for slaves declared through :class:`Ports`
    (array inputs, :meth:`Ports.input_array`, in one store)."""
    ports = slave.ports
    plan = ports.set_plan(vrs) if ports.array_store is not None else None
    if plan is not None:
        ports.array_store(plan, values)
        return
    setters = ports.real_setters
    try:
        for vr, value in zip(vrs, values, strict=True):
            setters[vr](value)
    except KeyError as err:
        raise TypeError(f"valueReference {err.args[0]} is not a settable Real") from None


# --------------------------------------------------------------------------
# the bearing FMUs' ports (shared by the short, finite and linear bearing)
# --------------------------------------------------------------------------

#: (name, unit, description) of the bearing inputs; frame of DESIGN §6.
BEARING_INPUTS = (
    ("x", "m", "journal centre x relative to the bearing centre (x horizontal)"),
    ("y", "m", "journal centre y relative to the bearing centre (y vertical up)"),
    ("vx", "m/s", "journal centre velocity along x"),
    ("vy", "m/s", "journal centre velocity along y"),
    ("omega", "rad/s", "shaft speed, > 0 spins the journal from +x towards +y"),
)

#: (name, unit, description) of the bearing outputs.
BEARING_OUTPUTS = (
    ("Fx", "N", "film force on the journal, x"),
    ("Fy", "N", "film force on the journal, y"),
    ("Kxx", "N/m", "stiffness Kxx = -dFx/dx"),
    ("Kxy", "N/m", "stiffness Kxy = -dFx/dy"),
    ("Kyx", "N/m", "stiffness Kyx = -dFy/dx"),
    ("Kyy", "N/m", "stiffness Kyy = -dFy/dy"),
    ("Cxx", "N.s/m", "damping Cxx = -dFx/dvx"),
    ("Cxy", "N.s/m", "damping Cxy = -dFx/dvy"),
    ("Cyx", "N.s/m", "damping Cyx = -dFy/dvx"),
    ("Cyy", "N.s/m", "damping Cyy = -dFy/dvy"),
    ("eps", "1", "eccentricity ratio |q|/C"),
    ("attitude_angle", "rad", "angle from the load line (-F) to the journal centre, "
     "counter-clockwise positive"),
    ("h_min", "m", "minimum film thickness C (1 - eps)"),
    ("p_max", "Pa", "peak film pressure (mid-plane)"),
    ("x_eval", "m", "the input x the outputs were evaluated at"),
    ("y_eval", "m", "the input y the outputs were evaluated at"),
    ("vx_eval", "m/s", "the input vx the outputs were evaluated at"),
    ("vy_eval", "m/s", "the input vy the outputs were evaluated at"),
)  # fmt: skip

#: (name, unit, description) of the bearing geometry parameters (paper bearing 1).
BEARING_GEOMETRY = (
    ("diameter", "m", "journal diameter D", 0.070),
    ("length", "m", "bearing length L", 0.014),
    ("clearance", "m", "radial clearance C", 150e-6),
    ("viscosity", "Pa.s", "dynamic viscosity of the oil", 0.02),
)

#: Resources subfolder of the prebuilt finite-bearing tables an FMU ships
#: (:func:`cosim.physics.finite_bearing_table.add_table_folder`).
TABLE_FOLDER = "finite_bearing"

#: Finite-bearing film-start codes of the Integer parameter ``film_start`` (index =
#: code). An Integer, not a String: OMSimulator's Python API cannot set String
#: parameters from an .ssv (it hands a str to a ctypes char* argument).
FILM_START_CODES = ("free", "max_film")

#: (name, kind, unit, description, default) of the finite bearing's table options.
FINITE_TABLE_OPTIONS = (
    ("film_start", int, None, "where the pressurised film starts: 0 = free (a plain bearing, "
     "p = 0 at the ends only), 1 = max_film (p = 0 along the maximum film, Raimondi & Boyd)",
     0),
    ("eps_max", float, "1", "largest eccentricity ratio of the table, in (0, 0.995]; beyond "
     "it the outputs are NaN", 0.99),
    ("grid_theta", int, None, "Reynolds grid of the table's direct solves: nodes around "
     "(even, >= 8)", 96),
    ("grid_z", int, None, "Reynolds grid of the table's direct solves: nodes over the half "
     "length (>= 2)", 12),
)  # fmt: skip

#: Largest number of axial grooves the FiniteJournalBearing FMU takes (parameters
#: groove1_* .. groove4_*; ``grooves`` says how many are used).
MAX_GROOVES = 4

#: (name, kind, unit, description, default) of the finite bearing's groove parameters:
#: ``grooves`` and, per groove k, its angle, width, supply pressure and axial length
#: (cosim.physics.finite_bearing.Groove; a grooved bearing is solved directly).
GROOVE_PARAMETERS = (
    ("grooves", int, None, f"number of axial oil-feed grooves used, 0..{MAX_GROOVES} (groove1_* "
     "first); a grooved bearing is solved directly on the grid grid_theta x grid_z "
     "(ms per evaluation; no table)", 0),
) + tuple(
    item
    for k in range(1, MAX_GROOVES + 1)
    for item in (
        (f"groove{k}_angle", float, "rad", f"groove {k}: centre angle from +x towards +y",
         0.5 * math.pi * (k - 1)),
        (f"groove{k}_width", float, "rad", f"groove {k}: angular width, in (0, pi]",
         math.radians(20.0)),
        (f"groove{k}_pressure", float, "Pa", f"groove {k}: supply pressure (gauge), >= 0", 0.0),
        (f"groove{k}_length", float, "1", f"groove {k}: axial length over the bearing length, "
         "in (0, 1] (< 1 if supplied); 0 = the default: 1 (through the ends) for an ambient "
         "groove, 0.8 for a supplied one", 0.0),
    )
)  # fmt: skip

#: the echo outputs and the input each one repeats.
EVAL_ECHO = {"x_eval": "x", "y_eval": "y", "vx_eval": "vx", "vy_eval": "vy"}


def attitude_angle(fx: float, fy: float, x: float, y: float) -> float:
    """Angle (rad) from the load line to the journal centre, counter-clockwise positive.

    The load on the journal is W = −F (N); q = (x, y) (m). At a static
    equilibrium this is :attr:`cosim.physics.bearing.StaticSolution.attitude_angle`.
    Returns 0 when F or q vanishes (the angle is undefined there).
    """
    wx, wy = -fx, -fy
    if (wx == 0.0 and wy == 0.0) or (x == 0.0 and y == 0.0):
        return 0.0
    return math.atan2(wx * y - wy * x, wx * x + wy * y)


#: the bearing outputs in :data:`BEARING_OUTPUTS` order.
BEARING_OUTPUT_NAMES = tuple(name for name, _, _ in BEARING_OUTPUTS)
#: position of each bearing output in the lists below
BEARING_OUTPUT_INDEX = {name: i for i, name in enumerate(BEARING_OUTPUT_NAMES)}


def bearing_output_values(film, x: float, y: float, vx: float, vy: float) -> list[float]:
    """The bearing outputs (:data:`BEARING_OUTPUTS` order) at (x, y, vx, vy).

    Args:
        film: the FilmState fields in order (a FilmState, or the tuple of
            :func:`cosim.physics.bearing.film_values`): N, N/m, N·s/m, -, m, Pa.
        x, y (m), vx, vy (m/s): the state it was evaluated at.
    """
    fx, fy, kxx, kxy, kyx, kyy, cxx, cxy, cyx, cyy, eps, h_min, p_max = film
    return [
        fx, fy, kxx, kxy, kyx, kyy, cxx, cxy, cyx, cyy,
        eps, attitude_angle(fx, fy, x, y), h_min, p_max, x, y, vx, vy,
    ]  # fmt: skip


def invalid_output_values(bearing, x: float, y: float, vx: float, vy: float) -> list[float]:
    """Bearing outputs for a journal state outside the film model (ε ≥ 1): NaN
    forces and tangents, the true ε and h_min = C(1 − ε) (≤ 0), the inputs echoed."""
    eps = math.hypot(x, y) / bearing.clearance
    nan = math.nan
    return [nan] * 10 + [eps, nan, bearing.clearance * (1.0 - eps), nan, x, y, vx, vy]


def non_finite_inputs(instance: str, **inputs: float) -> str:
    """The log message for bearing inputs that are not finite ("" when all are).

    An importer that feeds NaN (often: the FMU upstream failed and the importer
    went on) gets told which input and that the outputs are NaN until the
    inputs are finite again; the instance stays usable.
    """
    bad = [f"{name} = {value!r}" for name, value in inputs.items() if not math.isfinite(value)]
    if not bad:
        return ""
    return (
        f"{instance}: input {', '.join(bad)} is not finite: the importer set a non-finite "
        "value (did the FMU feeding it fail?); the outputs are NaN until the inputs are "
        "finite again"
    )


# --------------------------------------------------------------------------
# FMU state serialisation
# --------------------------------------------------------------------------


def state_to_bytes(state: object) -> bytes:
    """Serialise an FMU state (dicts, floats, numpy arrays, cosim dataclasses)."""
    return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)


def state_from_bytes(data: bytes) -> object:
    """Inverse of :func:`state_to_bytes`. Only load states this FMU serialised:
    unpickling runs code named in the data."""
    return pickle.loads(data)  # noqa: S301 - the importer hands back our own bytes


__all__ = [
    "BEARING_GEOMETRY",
    "BEARING_INPUTS",
    "BEARING_OUTPUTS",
    "EVAL_ECHO",
    "FILM_START_CODES",
    "FINITE_TABLE_OPTIONS",
    "GROOVE_PARAMETERS",
    "MAX_GROOVES",
    "OutputDependency",
    "Ports",
    "TABLE_FOLDER",
    "UNIT_BASE",
    "UnitReal",
    "attitude_angle",
    "bearing_output_values",
    "get_real",
    "set_real",
    "state_from_bytes",
    "state_to_bytes",
]
