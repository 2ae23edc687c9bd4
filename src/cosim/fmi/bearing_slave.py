"""The slave classes the bearing FMUs derive from: what ShortJournalBearing,
FiniteJournalBearing and LinearJournalBearing share.

:class:`BearingSlave` holds the ports (:data:`~cosim.fmi.ports.BEARING_GEOMETRY`,
:data:`~cosim.fmi.ports.BEARING_INPUTS`, :data:`~cosim.fmi.ports.BEARING_OUTPUTS`),
the parameter and input storage, the default journal position (inputs x, y that
the importer never sets follow a static equilibrium), the output cache (one
evaluation per input set), the check at exitInitializationMode and the FMU
state. :class:`FilmBearingSlave` adds the evaluation of a non-linear film model
(NaN and an error message for a non-finite input or a journal outside the
model's range). A slave script in ``fmus/`` then only names its film model:
``class ShortJournalBearing(FilmBearingSlave):`` with its description,
parameters and the physics calls of :mod:`cosim.physics`.

The master's evaluation, one setReal of x, y, vx, vy and one getReal of the ten
forces and tangents (those value-reference lists, in that order), takes a short
path: :meth:`BearingSlave.set_real` stores the four inputs at once and
:meth:`BearingSlave.get_real` asks :meth:`BearingSlave._forces`, which a film
bearing answers from its film kernel (:mod:`cosim.physics.film_kernels`) at
set, finite, plain-float inputs inside the model, building the list of all the
outputs only when another one is read. Everything else (other lists, unset x or
y, non-finite input, a state outside the model) takes the general path, with the
same numbers and messages.

pythonfmu 0.7 finds a script's slave class through the class hierarchy, so a
subclass of these serves: its builder takes the non-abstract ``Fmi2Slave``
subclass with the longest MRO among the script's names (``get_model_class``),
its C++ wrapper the class in whose MRO ``Fmi2Slave`` stands deepest
(``findClass``, since pythonfmu PR 217). The two classes here are abstract, and
each script defines one class below them.

No physics here: the numbers come from :mod:`cosim.physics`.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Callable
from math import isfinite

from pythonfmu import DefaultExperiment, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from cosim.errors import BearingContactError, CosimError
from cosim.fmi.ports import (
    BEARING_GEOMETRY,
    BEARING_INPUTS,
    BEARING_OUTPUT_NAMES,
    BEARING_OUTPUTS,
    EVAL_ECHO,
    Ports,
    bearing_output_values,
    get_real,
    invalid_output_values,
    non_finite_inputs,
    set_real,
    state_from_bytes,
    state_to_bytes,
)
from cosim.physics.bearing import JournalBearing

_MOTION = ("x", "y", "vx", "vy")  # the inputs that change every evaluation
_ALL_MOTION = (0, 1, 2, 3)  # their indices, all four in order
_INPUT_NAMES = tuple(name for name, _, _ in BEARING_INPUTS)
#: the outputs the co-simulation master reads in one getReal per evaluation
#: (cosim.master.components.EVALUATION_FIELDS): the first ten outputs
_FORCES = BEARING_OUTPUT_NAMES[:10]

#: The parameter ``static_load`` of the non-linear bearings (name, kind, unit,
#: description, default: the paper's bearing 1).
STATIC_LOAD = (
    "static_load",
    float,
    "N",
    "static load on the journal along -y; inputs x, y never set start at its equilibrium",
    2047.0,
)


class BearingSlave(Fmi2Slave):
    """A stateless, direct-feedthrough bearing FMU: journal state in, film force,
    tangents and diagnostics out, SI units.

    A subclass sets ``description`` and :attr:`PARAMETERS` and defines
    :meth:`_static_solution`, :meth:`_evaluate`, :meth:`_prepare` and
    :meth:`_parameters_changed`.
    """

    author = "cosim"
    # stateless: no step of its own (a tool that takes the largest default step
    # of a system's FMUs must not take one from here)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.01)

    #: (name, kind, unit, description, default) of the parameters declared after
    #: the geometry; kind float, int or bool (:meth:`cosim.fmi.ports.Ports.parameter`).
    PARAMETERS: tuple = ()
    #: text appended to the description of a port (port name -> text).
    NOTES: dict[str, str] = {}
    #: (name, unit, description, default) of the Real parameters declared first;
    #: a bearing that is not a plain journal bearing declares its own.
    GEOMETRY: tuple = BEARING_GEOMETRY
    #: (name, unit, description) of the outputs, the order of :meth:`_evaluate`'s list.
    OUTPUTS: tuple = BEARING_OUTPUTS

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._output_index = {name: i for i, (name, _, _) in enumerate(self.OUTPUTS)}
        self._par = {name: start for name, _, _, start in self.GEOMETRY}
        self._par.update({name: start for name, _, _, _, start in self.PARAMETERS})
        # None: never set by the importer -> follows the static equilibrium
        self._in = {"x": None, "y": None, "vx": 0.0, "vy": 0.0, "omega": 700.0}
        self._out = None  # outputs at the current inputs (BEARING_OUTPUTS order)

        notes = self.NOTES
        ports = Ports(self)
        for name, unit, desc, _ in self.GEOMETRY:
            ports.parameter(name, unit, desc, self._par_getter(name), self._par_setter(name))
        for name, kind, unit, desc, _ in self.PARAMETERS:
            ports.parameter(
                name, unit, desc, self._par_getter(name), self._par_setter(name, kind), kind
            )
        for name, unit, desc in BEARING_INPUTS:
            desc += notes.get(name, "")
            ports.input(name, unit, desc, self._in_getter(name), self._in_setter(name))
        block = {}
        for name, unit, desc in self.OUTPUTS:
            echo = EVAL_ECHO.get(name)
            depends, kind = ((echo,), "constant") if echo else self._dependency(name)
            getter = self._own_getter(name)
            if getter is None:
                getter = self._out_getter(name)
                block[name] = self._output_index[name]
            ports.output(name, unit, desc + notes.get(name, ""), getter, depends, kind)
        ports.output_block(block, self._outputs)
        ports.input_array({n: i for i, n in enumerate(_MOTION)}, self._store_motion)
        self.ports = ports
        self._fast_refs(block)

    def _fast_refs(self, block: dict[str, int]) -> None:
        """The value-reference lists of the master's evaluation (:meth:`set_real`,
        :meth:`get_real`): x, y, vx, vy set together, the ten forces and tangents
        read together. None (never equal to a list) where the fast path does not
        apply: outputs whose first ten are not the forces and tangents read from the
        output block."""
        refs = {v.name: v.value_reference for v in self.vars.values()}
        self._motion_refs = [refs[n] for n in _MOTION]
        forces = all(block.get(name) == i for i, name in enumerate(_FORCES))
        self._force_refs = [refs[n] for n in _FORCES] if forces else None

    # -- what the bearing model defines ---------------------------------------

    def _dependency(self, name: str) -> tuple[tuple[str, ...], str]:
        """(inputs, kind) output ``name`` depends on in step mode (not an echo output):
        by default every input, dependent."""
        return _INPUT_NAMES, "dependent"

    def _own_getter(self, name: str) -> Callable[[], float] | None:
        """A getter of output ``name`` outside the output block (computed only when
        read), or None: read from :meth:`_outputs`."""
        return None

    @abstractmethod
    def _static_solution(self):
        """The :class:`~cosim.physics.bearing.StaticSolution` the inputs x, y follow
        while the importer has not set them."""

    @abstractmethod
    def _evaluate(self) -> list[float]:
        """The outputs at the current inputs (BEARING_OUTPUTS order), stored in ``_out``."""

    @abstractmethod
    def _prepare(self) -> None:
        """Check the parameters and build what the evaluations need (exitInitializationMode)."""

    @abstractmethod
    def _parameters_changed(self) -> None:
        """Forget what was built from the parameters."""

    # -- variable access -------------------------------------------------------

    def _par_getter(self, name):
        return lambda: self._par[name]

    def _par_setter(self, name, kind=float):
        def setter(value):
            self._par[name] = kind(value)
            self._parameters_changed()

        return setter

    def _in_getter(self, name):
        return lambda: self._input(name)

    def _in_setter(self, name):
        def setter(value):
            self._in[name] = float(value)
            self._out = None
            if name == "omega":
                self._omega_changed()

        return setter

    def _omega_changed(self) -> None:
        """The input omega changed (the outputs are already forgotten)."""

    def _store_motion(self, indices, values) -> None:
        """x, y, vx, vy set together (the master's one setReal per evaluation)."""
        inputs = self._in
        if indices == _ALL_MOTION:
            inputs["x"], inputs["y"], inputs["vx"], inputs["vy"] = values
        else:
            for i, value in zip(indices, values, strict=True):
                inputs[_MOTION[i]] = value
        self._out = None

    def _out_getter(self, name):
        i = self._output_index[name]
        return lambda: self._outputs()[i]

    def _outputs(self) -> list[float]:
        out = self._out
        if out is None:
            return self._evaluate()
        if out.__class__ is tuple:  # the forces only, from :meth:`_forces`
            return self._complete(out)
        return out

    def _forces(self) -> list[float]:
        """The ten forces and tangents at the current inputs, ``_out`` None (a new list).

        A subclass may answer them faster and store in ``_out``, instead of the
        outputs' list, a tuple (status, the ten forces and tangents, ...) that
        :meth:`_complete` turns into that list when another output is read."""
        return self._outputs()[:10]

    def _complete(self, partial: tuple) -> list[float]:
        """The outputs' list from the tuple :meth:`_forces` stored in ``_out`` (stored)."""
        raise NotImplementedError  # pragma: no cover - only a subclass stores a tuple

    def _input(self, name: str) -> float:
        value = self._in[name]
        if value is None:
            static = self._static_solution()
            value = static.x0 if name == "x" else static.y0
        return value

    def _nan_outputs(self, message: str, bearing: JournalBearing, x, y, vx, vy) -> list[float]:
        """Log ``message`` (error) and answer NaN forces and tangents at the journal
        state (:func:`~cosim.fmi.ports.invalid_output_values`), stored in ``_out``."""
        self.log(message, Fmi2Status.error)
        self._out = invalid_output_values(bearing, x, y, vx, vy)
        return self._out

    # -- FMI calls ---------------------------------------------------------------

    def exit_initialization_mode(self) -> None:
        # reject an invalid parameter now, with its message, and build what the
        # evaluations need here rather than at the first one
        try:
            self._prepare()
        except CosimError as err:
            self.log(f"{self.instance_name}: {err}", Fmi2Status.error)
            raise

    def do_step(self, current_time: float, step_size: float) -> bool:
        return True  # stateless

    def _get_fmu_state(self) -> dict:
        return {"par": dict(self._par), "in": dict(self._in)}

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal: the master's x, y, vx, vy in one store, else
        :func:`cosim.fmi.ports.set_real` (as :meth:`_store_motion` does it)."""
        if vrs.__class__ is list and vrs == self._motion_refs:
            self._store_motion(_ALL_MOTION, values)  # (the ports' plan for that list)
            return
        set_real(self, vrs, values)

    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal: the master's ten forces and tangents from :meth:`_forces`
        or the stored outputs, else :func:`cosim.fmi.ports.get_real`."""
        if vrs.__class__ is list and vrs == self._force_refs:
            out = self._out
            if out is None:
                return self._forces()
            if out.__class__ is tuple:
                return list(out[1:11])
            return out[:10]
        return get_real(self, vrs)

    _fmu_state_to_bytes = staticmethod(state_to_bytes)
    _fmu_state_from_bytes = staticmethod(state_from_bytes)


class FilmBearingSlave(BearingSlave):
    """A bearing FMU on a non-linear film model: the outputs are the film force,
    its tangents and diagnostics at the current inputs; inputs x, y never set
    follow the static equilibrium of ``static_load`` (along −y) at the current
    omega.

    A journal outside the model's range (:class:`~cosim.errors.BearingContactError`),
    a non-finite input or, with x, y unset, a static load the film cannot carry
    answers NaN forces and tangents with an error-level message: pythonfmu turns
    an exception into fmi2Fatal, after which the importer may not call the
    instance again. A subclass defines :meth:`_film` and :meth:`_static_equilibrium`.
    """

    PARAMETERS = (STATIC_LOAD,)

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._bearing = None
        self._static = None
        #: the film kernel of :meth:`_film_kernel` (None: not made yet, False: none)
        self._kernel = None

    @abstractmethod
    def _film(self, x: float, y: float, vx: float, vy: float, omega: float) -> tuple[float, ...]:
        """The film values in FilmState order at the journal state (m, m/s, rad/s)."""

    @abstractmethod
    def _static_equilibrium(self, load: tuple[float, float], omega: float):
        """The StaticSolution of the bearing under ``load`` (N) at ``omega`` (rad/s)."""

    def _film_kernel(self):
        """``kernel(x, y, vx, vy, omega)`` -> (status, FilmState fields) of the current
        parameters (:mod:`cosim.physics.film_kernels`): the numbers of :meth:`_film`
        when status is 0; or False (no such kernel: every evaluation goes through
        :meth:`_evaluate`). Called at exitInitializationMode (after :meth:`_prepare`)
        and, after a parameter change, once an evaluation through :meth:`_film`
        succeeded (what it needs is built then)."""
        return False

    def _journal_bearing(self) -> JournalBearing:
        if self._bearing is None:
            p = self._par
            self._bearing = JournalBearing(
                p["diameter"], p["length"], p["clearance"], p["viscosity"]
            )
        return self._bearing

    def _prepare(self) -> None:
        self._journal_bearing()

    def _parameters_changed(self) -> None:
        self._bearing = self._static = self._out = self._kernel = None

    def _omega_changed(self) -> None:
        self._static = None

    def _static_solution(self):
        if self._static is None:
            load = (0.0, -self._par["static_load"])
            self._static = self._static_equilibrium(load, self._in["omega"])
        return self._static

    def _state(self) -> tuple[float, float, float, float, float]:
        i = self._in
        x, y = i["x"], i["y"]
        if x is None or y is None:
            x, y = self._input("x"), self._input("y")
        return x, y, i["vx"], i["vy"], i["omega"]

    def _evaluate(self) -> list[float]:
        try:
            x, y, vx, vy, omega = self._state()
        except CosimError as err:  # no static state to start from (load, speed)
            self.log(f"{self.instance_name}: inputs x, y unset and {err}; outputs are NaN",
                     Fmi2Status.error)  # fmt: skip
            self._out = [math.nan] * len(BEARING_OUTPUTS)
            return self._out
        try:
            if not (
                isfinite(x) and isfinite(y) and isfinite(vx) and isfinite(vy) and isfinite(omega)
            ):  # (the message only when one is not)
                bad = non_finite_inputs(self.instance_name, x=x, y=y, vx=vx, vy=vy, omega=omega)
                return self._nan_outputs(bad, self._journal_bearing(), x, y, vx, vy)
            film = self._film(x, y, vx, vy, omega)
        except BearingContactError as err:
            # outside the film model's range: say so and answer NaN rather than raise
            message = f"{self.instance_name}: {err}; outputs are NaN"
            return self._nan_outputs(message, self._journal_bearing(), x, y, vx, vy)
        except CosimError as err:
            self.log(f"{self.instance_name}: {err}", Fmi2Status.error)
            raise
        self._out = bearing_output_values(film, x, y, vx, vy)
        return self._out

    def exit_initialization_mode(self) -> None:
        super().exit_initialization_mode()
        # (its compilation or cache load here, not in the first evaluation)
        self._kernel = self._film_kernel()

    def _forces(self) -> list[float]:
        # the master's evaluation: the film kernel at set, finite, plain-float inputs
        # (any other case, and a state outside the model, through _evaluate, with
        # its messages); the outputs' list is only built when another output is read
        kernel = self._kernel
        if kernel:
            i = self._in
            x, y, vx, vy, omega = i["x"], i["y"], i["vx"], i["vy"], i["omega"]
            if (
                x.__class__ is float and y.__class__ is float and vx.__class__ is float
                and vy.__class__ is float and omega.__class__ is float
            ):  # fmt: skip
                s = x + y + vx + vy + omega
                if s - s == 0.0:  # (finite: then all are)
                    r = kernel(x, y, vx, vy, omega)
                    if r[0] == 0:
                        self._out = r
                        return list(r[1:11])
        out = self._evaluate()
        if kernel is None and out[0] == out[0]:  # (not NaN: _film answered)
            self._kernel = self._film_kernel()
        return out[:10]

    def _complete(self, partial: tuple) -> list[float]:
        i = self._in
        self._out = bearing_output_values(partial[1:], i["x"], i["y"], i["vx"], i["vy"])
        return self._out

    def _set_fmu_state(self, state: dict) -> None:
        if state["par"] != self._par:
            self._parameters_changed()
        self._par, self._in = dict(state["par"]), dict(state["in"])
        self._static = self._out = None


__all__ = ["STATIC_LOAD", "BearingSlave", "FilmBearingSlave"]
