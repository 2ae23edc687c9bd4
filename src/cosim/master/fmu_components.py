"""FMU-backed components for the master, driven through fmpy.

Each instance moves all its values in one setReal / getReal call and counts
its FMI calls. A failing FMI call becomes a :class:`CosimError` naming the
component and the call.
"""

from __future__ import annotations

import ctypes
import hashlib
import itertools
import math
import os
import shutil
import sys
import tempfile
from collections import deque
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2FMUstate,
    fmi2Real,
    fmi2ValueReference,
)
from fmpy.fmi2 import defaultCallbacks as _fmpy_callbacks

from cosim.errors import ComponentFailure, CosimError, InputError
from cosim.io.archive import safe_extract
from cosim.io.ssp import read_fmu_description
from cosim.master.components import EVALUATION_FIELDS
from cosim.physics._jit import njit

N_BEARINGS = 4
LOG_KEPT = 8  # an FMU's last log messages kept for the error of a failing call

BEARING_INPUTS = ("x", "y", "vx", "vy")
BEARING_OUTPUTS = EVALUATION_FIELDS
STRUCTURE_BEARING_INPUTS = (*BEARING_OUTPUTS, "x_eval", "y_eval", "vx_eval", "vy_eval")
STRUCTURE_BEARING_OUTPUTS = ("x", "y", "vx", "vy")


def _log_message(env, instance, status, category, message) -> None:
    """The one FMI logger: keeps warnings and worse with the instance they came from."""
    log = _LOGS.get(env or 0)
    if log is not None and status >= 1:
        text = (message or b"").decode("utf-8", "replace")
        log.append(" ".join(text.split()))


_LOGS: dict[int, deque] = {}  # componentEnvironment key -> that instance's messages
_LOG_KEYS = itertools.count(1)
_LOGGER = fmi2CallbackLoggerTYPE(_log_message)
try:
    from fmpy.logging import addLoggerProxy as _add_logger_proxy
except (ImportError, OSError, AttributeError):  # pragma: no cover - fmpy built without it
    _add_logger_proxy = None


@njit
def _finite(values) -> bool:
    """Every value of the 1-D array finite (compiled)."""
    for v in values:
        if not math.isfinite(v):
            return False
    return True


def _checked_buffer(buffer: np.ndarray, n: int) -> np.ndarray:
    if buffer.dtype != np.float64 or buffer.size != n or not buffer.flags.c_contiguous:
        raise ValueError(f"buffer must be {n} contiguous float64 values")
    return buffer


def extraction_dir(path: Path) -> Path:
    """A folder holding the extracted FMU, shared by every run of the same file.

    The FMU is checked like any untrusted archive (:mod:`cosim.io.archive`:
    no zip slip, symlinks or zip bombs). Keyed by the FMU's SHA-256 under ``$COSIM_CACHE`` (default
    ``~/.cache/cosim/fmus``): extraction happens once per FMU content, and
    code caches inside the FMU (numba's) survive between runs. Extraction
    goes to a temporary folder renamed into place, so parallel workers do not
    see half-extracted FMUs.
    """
    try:
        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:24]
    except OSError as err:
        raise InputError(f"{path}: cannot read the FMU: {err.strerror}") from None
    root = Path(os.environ.get("COSIM_CACHE", Path.home() / ".cache" / "cosim")) / "fmus"
    target = root / f"{Path(path).stem}-{digest}"
    if (target / "modelDescription.xml").is_file():
        return target
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=root, prefix=".extract-"))
    try:
        safe_extract(Path(path), tmp, kind="FMU")
        try:
            os.rename(tmp, target)
        except OSError:  # another process won the race: use its copy
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


class FMUInstance:
    """One instantiated and initialised FMI 2.0 co-simulation FMU.

    Args:
        path: the .fmu file. name: instance name (used in messages).
        parameters: start values (variable name → value) set before initialisation.
        start_time: s.
        initialise: leave Initialization Mode at once; with False the
            instance stays in it until :meth:`exit_initialization`.
    """

    def __init__(
        self,
        path: Path,
        name: str,
        parameters: dict | None = None,
        start_time: float = 0.0,
        initialise: bool = True,
    ):
        self.name = name
        self.path = Path(path)
        self.md = read_fmu_description(self.path, f"component {name}")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.unzipdir = str(extraction_dir(self.path))
        self.calls = 0
        self.dead = False
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.log: deque[str] = deque(maxlen=LOG_KEPT)
        self._callbacks = self._logging_callbacks()
        known = set(sys.path)
        try:
            self._call("instantiate", callbacks=self._callbacks, loggingOn=True)
        finally:
            # pythonfmu's wrapper puts the FMU's resources folder on sys.path
            # for good; child processes (Dask workers) would then import the
            # FMU's bundled cosim instead of the host's. The slave has been
            # imported by now, so the host's path is restored.
            sys.path[:] = [p for p in sys.path if p in known]
        self.set_start_values(parameters or {})
        self._call("setupExperiment", startTime=start_time)
        self._call("enterInitializationMode")
        self.initialised = False
        if initialise:
            self.exit_initialization()

    def _logging_callbacks(self) -> fmi2CallbackFunctions:
        """fmpy's callbacks with a logger that keeps this instance's messages.

        The FMU's own words (pythonfmu logs an exception raised in the slave,
        the project's FMUs say why a step or an evaluation failed) then reach
        the error a failing call raises (:meth:`_failure`). fmpy's native
        proxy, which formats the C varargs, keeps one Python logger for the
        whole process, so one logger serves every instance and finds the
        instance's messages by the componentEnvironment it was given.
        """
        callbacks = fmi2CallbackFunctions()
        callbacks.allocateMemory = _fmpy_callbacks.allocateMemory
        callbacks.freeMemory = _fmpy_callbacks.freeMemory
        callbacks.logger = _LOGGER
        key = next(_LOG_KEYS)
        _LOGS[key] = self.log
        self._log_key = key
        callbacks.componentEnvironment = ctypes.c_void_p(key)
        if _add_logger_proxy is not None:
            _add_logger_proxy(ctypes.byref(callbacks))
        return callbacks

    def exit_initialization(self) -> None:
        """Leave Initialization Mode (fmi2ExitInitializationMode): step mode."""
        self._call("exitInitializationMode")
        self.initialised = True

    def _call(self, method: str, *args, **kwargs):
        self._check_alive()
        self.calls += 1
        try:
            return getattr(self.fmu, method)(*args, **kwargs)
        except Exception as err:  # fmpy raises FMICallException and friends
            raise self._failure(method, err) from err

    def _check_alive(self) -> None:
        if self.dead:
            raise ComponentFailure(
                f"FMU {self.name} ({self.path.name}) failed earlier and may not be called again"
            )

    def _failure(self, method: str, err: Exception) -> CosimError:
        """The error for a failed FMI call; a fatal one marks the instance dead."""
        status = getattr(err, "status", None)
        detail = str(err).rstrip(".") if isinstance(err, FMICallException) else f"{method}: {err}"
        message = f"FMU {self.name} ({self.path.name}): {detail}"
        said = self.logged()
        if said:
            message += f"; the FMU said: {said}"
        if status is None or status >= 3:  # fmi2Fatal (or no status at all)
            self.dead = True
            return ComponentFailure(message)
        return CosimError(message)

    def logged(self) -> str:
        """The FMU's log messages (warnings and worse) since the last call of this, joined."""
        said = " | ".join(self.log)
        self.log.clear()
        return said[-1200:]

    def variable(self, name: str):
        try:
            return self.variables[name]
        except KeyError:
            raise InputError(
                f"FMU {self.name} ({self.path.name}) has no variable {name!r}"
            ) from None

    def set_start_values(self, values: dict) -> None:
        """Set parameter / input start values by name, with their FMI types."""
        for key, value in values.items():
            var = self.variable(key)
            vr = [var.valueReference]
            if var.type == "Real":
                self._call("setReal", vr, [float(value)])
            elif var.type in ("Integer", "Enumeration"):
                self._call("setInteger", vr, [int(value)])
            elif var.type == "Boolean":
                self._call("setBoolean", vr, [bool(value) and str(value).lower() != "false"])
            else:
                self._call("setString", vr, [str(value)])

    def value(self, name: str) -> float | int | bool | str:
        """The current value of one variable, read with its FMI type."""
        var = self.variable(name)
        getter = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger",
                  "Boolean": "getBoolean", "String": "getString"}[var.type]  # fmt: skip
        return self._call(getter, [var.valueReference])[0]

    def refs(self, names) -> list[int]:
        return [self.variable(n).valueReference for n in names]

    def get(self, refs: list[int]) -> np.ndarray:
        """Real values of ``refs`` (one fmi2GetReal call; a new array)."""
        return self.real_getter(refs, copy=False)()

    def set(self, refs: list[int], values) -> None:
        """Set the Real values of ``refs`` (one fmi2SetReal call)."""
        self.real_setter(refs)(values)

    def raw_call(self, name: str):
        """``call(*args)``: the FMU's C function ``name`` on this instance.

        The function as fmpy loaded it from the FMU's library, without fmpy's
        Python wrapper (logging hook, argument conversion: about 0.6 µs a
        call); the instance pointer is passed first. Keeps the dead-instance
        check, the call count and the status check of :meth:`_call` — for
        the hot path; arguments must be ctypes values.
        """
        fn, component = self.fmu.dll[name], ctypes.c_void_p(self.fmu.component)

        def call(*args) -> None:
            if self.dead:
                self._check_alive()
            self.calls += 1
            status = fn(component, *args)
            if status:
                self._status(name, status)

        return call

    def _bound_call(self, name: str, vr, n: int, ptr, result=None):
        """``call()``: fmi2GetReal / fmi2SetReal(instance, vr, n, ptr) with its
        arguments bound (no argument handling per call), the checks of
        :meth:`raw_call`, returning ``result``."""
        fn, component = self.fmu.dll[name], ctypes.c_void_p(self.fmu.component)
        size = ctypes.c_size_t(n)
        by_ref = {v.valueReference: v.name for v in self.md.modelVariables}
        what = f"{name} of {', '.join(by_ref.get(r, str(r)) for r in vr)}"  # names the ports

        def call():
            if self.dead:
                self._check_alive()
            self.calls += 1
            status = fn(component, vr, size, ptr)
            if status:
                self._status(what, status)
            return result

        return call

    def _status(self, method: str, status: int) -> None:
        """Raise for an FMI status above fmi2Warning (fmpy's rule)."""
        if status > 1:
            raise self._failure(method, FMICallException(function=method, status=status))

    def real_getter(self, refs: list[int], copy: bool = True, buffer: np.ndarray | None = None):
        """A function returning the Real values of ``refs`` (one fmi2GetReal call).

        The value-reference and value buffers are built once per accessor
        (fmpy's getReal builds them per call, which cost more than the
        bearing physics): keep the accessor for repeated reads. With
        ``copy=False`` the function returns its own buffer, which the next
        call overwrites; ``buffer``: a float64 array of len(refs) values to
        read into instead (implies ``copy=False``).
        """
        n = len(refs)
        vr = (fmi2ValueReference * n)(*refs)
        out = np.zeros(n) if buffer is None else _checked_buffer(buffer, n)
        ptr = out.ctypes.data_as(ctypes.POINTER(fmi2Real))
        get = self._bound_call("fmi2GetReal", vr, n, ptr, result=out)
        return (lambda: get().copy()) if copy and buffer is None else get

    def real_setter(self, refs: list[int], buffer: np.ndarray | None = None):
        """A function setting the Real values of ``refs`` (one fmi2SetReal call).

        Called with a sequence of floats, it copies them into its buffer
        first. ``buffer``: a float64 array of len(refs) values to send
        instead (the caller fills it; the function then takes no arguments).
        """
        n = len(refs)
        vr = (fmi2ValueReference * n)(*refs)
        buf = np.zeros(n) if buffer is None else _checked_buffer(buffer, n)
        call = self._bound_call("fmi2SetReal", vr, n, buf.ctypes.data_as(ctypes.POINTER(fmi2Real)))
        if buffer is not None:
            return call

        def set_(values) -> None:
            buf[:] = values
            call()

        return set_

    def close(self) -> None:
        """Terminate and free the instance (the shared extraction stays).

        An instance that reported fmi2Fatal, or is still in Initialization
        Mode, is only freed, as FMI 2.0 allows — except a pythonfmu one that
        reported fmi2Fatal, which is left allocated: pythonfmu 0.7 releases the
        slave's Python objects when the slave raises and again when freed
        (PySlaveInstance::handle_py_exception and the destructor both call
        cleanPyObject), and the double release corrupted the interpreter's
        heap (a crash at a later garbage collection)."""
        if not self.dead and self.initialised:
            self.fmu.terminate()
        if not (self.dead and (self.md.generationTool or "").startswith("PythonFMU")):
            self.fmu.freeInstance()
        _LOGS.pop(self._log_key, None)


class StructureComponent:
    """What the master components of the structure FMUs share: the bound FMI calls,
    the FMU-state calls, the bearing inputs sent in one fmi2SetReal and the outputs read
    once per step (a subclass's ``__init__`` calls :meth:`_bind`)."""

    def _bind(self, instance: FMUInstance, inputs: np.ndarray, send, receive) -> None:
        """``inputs``: the (N, 14) bearing-input buffer ``send`` sends; ``receive``: reads
        the output block (journal motion first)."""
        self.instance = instance
        self.name = instance.name
        self._inputs = inputs
        self._send = send
        self._receive = receive
        self._outputs: np.ndarray | None = None  # read since the last step / restore
        self._get_state = instance.raw_call("fmi2GetFMUstate")
        self._set_state = instance.raw_call("fmi2SetFMUstate")
        self._free_state = instance.raw_call("fmi2FreeFMUstate")
        self._do_step = instance.raw_call("fmi2DoStep")

    def get_state(self):
        state = fmi2FMUstate()
        self._get_state(ctypes.byref(state))
        return state

    def set_state(self, state) -> None:
        self._outputs = None
        self._set_state(state)

    def release_state(self, state) -> None:
        if not self.instance.dead:  # a dead instance is only freed (FMI 2.0)
            self._free_state(ctypes.byref(state))

    def set_bearing_inputs(self, evaluations: np.ndarray, points: np.ndarray) -> None:
        self._inputs[:, :10] = evaluations
        self._inputs[:, 10:] = points
        self._send()

    def do_step(self, t: float, h: float) -> None:
        """fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = true): the master
        restores states of t at most, never earlier."""
        self._outputs = None
        self._do_step(ctypes.c_double(t), ctypes.c_double(h), 1)

    def _read(self) -> np.ndarray:
        if self._outputs is None:
            out = self._receive()
            if not _finite(out):
                raise CosimError(f"FMU {self.instance.name} returned non-finite journal motion")
            self._outputs = out
        return self._outputs


class FMUStructure(StructureComponent):
    """The GearShaftStructure FMU (or one with its ports) as a master component.

    The 56 bearing inputs go in one fmi2SetReal, the 16 journal outputs and
    the two monitors come back in one fmi2GetReal, read once per step.
    """

    def __init__(self, instance: FMUInstance) -> None:
        inputs = np.zeros((N_BEARINGS, len(STRUCTURE_BEARING_INPUTS)))
        send = instance.real_setter(
            instance.refs(
                [f"b{b + 1}_{f}" for b in range(N_BEARINGS) for f in STRUCTURE_BEARING_INPUTS]
            ),
            buffer=inputs.reshape(-1),
        )
        names = [f"b{b + 1}_{f}" for b in range(N_BEARINGS) for f in STRUCTURE_BEARING_OUTPUTS]
        receive = instance.real_getter(
            instance.refs([*names, "mesh_force", "transmission_error"]), copy=False
        )
        self._bind(instance, inputs, send, receive)

    def set_bearing_inputs(self, evaluations: np.ndarray, points: np.ndarray) -> None:
        super().set_bearing_inputs(evaluations, points)
        if not self.instance.initialised:
            self._outputs = None  # Initialization Mode: the static state follows the inputs

    @property
    def initialising(self) -> bool:
        """In Initialization Mode (the outputs are the static state on the inputs)."""
        return not self.instance.initialised

    def exit_initialization(self) -> None:
        """Start the run from the static state of the last bearing inputs."""
        self._outputs = None
        self.instance.exit_initialization()

    def interface_outputs(self) -> np.ndarray:
        return self._read()[: 4 * N_BEARINGS].reshape(N_BEARINGS, 4).copy()

    def monitors(self) -> tuple[float, float]:
        out = self._read()
        return float(out[-2]), float(out[-1])

    def static_bearing_forces(self) -> np.ndarray:
        """The bearing-force inputs at their start (static) values, (4, 2) N."""
        refs = self.instance.refs(
            [f"b{b + 1}_{f}" for b in range(N_BEARINGS) for f in ("Fx", "Fy")]
        )
        return self.instance.get(refs).reshape(N_BEARINGS, 2)
