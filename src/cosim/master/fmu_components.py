"""FMU-backed components for the master, driven through fmpy.

Each instance moves all its values in one setReal / getReal call and counts
its FMI calls. A failing FMI call becomes a :class:`CosimError` naming the
component and the call.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

from cosim.errors import ComponentFailure, CosimError, InputError
from cosim.io.archive import safe_extract
from cosim.io.ssp import read_fmu_description

N_BEARINGS = 4


class NonFiniteOutput(CosimError):
    """A component answered NaN or Inf (e.g. a bearing outside its model's range)."""


BEARING_INPUTS = ("x", "y", "vx", "vy")
BEARING_OUTPUTS = ("Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy")
STRUCTURE_BEARING_INPUTS = (*BEARING_OUTPUTS, "x_eval", "y_eval", "vx_eval", "vy_eval")
STRUCTURE_BEARING_OUTPUTS = ("x", "y", "vx", "vy")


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
    """

    def __init__(self, path: Path, name: str, parameters: dict | None = None, start_time=0.0):
        self.name = name
        self.path = Path(path)
        self.md = read_fmu_description(self.path, f"component {name}")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.unzipdir = str(extraction_dir(self.path))
        self.calls = 0
        self.dead = False
        self._accessors: dict = {}
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        known = set(sys.path)
        try:
            self._call("instantiate")
        finally:
            # pythonfmu's wrapper puts the FMU's resources folder on sys.path
            # for good; child processes (Dask workers) would then import the
            # FMU's bundled cosim instead of the host's. The slave has been
            # imported by now, so the host's path is restored.
            sys.path[:] = [p for p in sys.path if p in known]
        self.set_start_values(parameters or {})
        self._call("setupExperiment", startTime=start_time)
        self._call("enterInitializationMode")
        self._call("exitInitializationMode")

    def _call(self, method: str, *args, **kwargs):
        if self.dead:
            raise ComponentFailure(
                f"FMU {self.name} ({self.path.name}) failed earlier and may not be called again"
            )
        self.calls += 1
        try:
            return getattr(self.fmu, method)(*args, **kwargs)
        except Exception as err:  # fmpy raises FMICallException and friends
            status = getattr(err, "status", None)
            message = f"FMU {self.name} ({self.path.name}): {method} failed: {err}"
            if status is None or status >= 3:  # fmi2Fatal (or no status at all)
                self.dead = True
                raise ComponentFailure(message) from err
            raise CosimError(message) from err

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
        """Real values of ``refs`` (one fmi2GetReal call)."""
        return self.real_getter(refs)()

    def set(self, refs: list[int], values) -> None:
        """Set the Real values of ``refs`` (one fmi2SetReal call)."""
        self.real_setter(refs)(values)

    def real_getter(self, refs: list[int]):
        """A function returning the Real values of ``refs`` as a new array.

        The value-reference and value buffers are built once (fmpy's getReal
        builds them per call, which cost more than the bearing physics).
        """
        key = ("get", tuple(refs))
        if key not in self._accessors:
            n = len(refs)
            vr = (fmi2ValueReference * n)(*refs)
            out = np.zeros(n)
            ptr = out.ctypes.data_as(ctypes.POINTER(fmi2Real))

            def get() -> np.ndarray:
                self._call("fmi2GetReal", self.fmu.component, vr, n, ptr)
                return out.copy()

            self._accessors[key] = get
        return self._accessors[key]

    def real_setter(self, refs: list[int]):
        """A function setting the Real values of ``refs`` from a sequence of floats."""
        key = ("set", tuple(refs))
        if key not in self._accessors:
            n = len(refs)
            vr = (fmi2ValueReference * n)(*refs)
            buf = np.zeros(n)
            ptr = buf.ctypes.data_as(ctypes.POINTER(fmi2Real))

            def set_(values) -> None:
                buf[:] = values
                self._call("fmi2SetReal", self.fmu.component, vr, n, ptr)

            self._accessors[key] = set_
        return self._accessors[key]

    def close(self) -> None:
        """Terminate and free the instance (the shared extraction stays).

        An instance that reported fmi2Fatal is only freed, as FMI 2.0 allows."""
        if not self.dead:
            self.fmu.terminate()
        self.fmu.freeInstance()


class FMUBearing:
    """A bearing FMU (ShortJournalBearing, LinearJournalBearing or a user's own
    with the same ports) as a master component."""

    def __init__(self, instance: FMUInstance) -> None:
        self.instance = instance
        self._set_in = instance.real_setter(instance.refs(BEARING_INPUTS))
        self._get_out = instance.real_getter(instance.refs(BEARING_OUTPUTS))

    def evaluate(self, u):
        self._set_in(u)
        out = self._get_out()
        if not np.all(np.isfinite(out)):
            bad = [n for n, v in zip(BEARING_OUTPUTS, out, strict=True) if not np.isfinite(v)]
            raise NonFiniteOutput(
                f"FMU {self.instance.name} returned non-finite {', '.join(bad)} at "
                f"(x, y, vx, vy) = {tuple(float(v) for v in u)}"
            )
        return out[:2], out[2:6].reshape(2, 2), out[6:10].reshape(2, 2)


class FMUStructure:
    """The GearShaftStructure FMU (or one with its ports) as a master component."""

    def __init__(self, instance: FMUInstance) -> None:
        self.instance = instance
        self._set_in = instance.real_setter(
            instance.refs(
                [f"b{b + 1}_{f}" for b in range(N_BEARINGS) for f in STRUCTURE_BEARING_INPUTS]
            )
        )
        self._get_out = instance.real_getter(
            instance.refs(
                [f"b{b + 1}_{f}" for b in range(N_BEARINGS) for f in STRUCTURE_BEARING_OUTPUTS]
            )
        )
        self._get_monitors = instance.real_getter(
            instance.refs(["mesh_force", "transmission_error"])
        )

    def get_state(self):
        return self.instance._call("getFMUstate")

    def set_state(self, state) -> None:
        self.instance._call("setFMUstate", state)

    def release_state(self, state) -> None:
        self.instance._call("freeFMUstate", state)

    def set_bearing_inputs(self, force, stiffness, damping, point) -> None:
        values = np.hstack(
            [force, stiffness.reshape(N_BEARINGS, 4), damping.reshape(N_BEARINGS, 4), point]
        )
        self._set_in(values.ravel())

    def do_step(self, t: float, h: float) -> None:
        ok = self.instance._call("doStep", currentCommunicationPoint=t, communicationStepSize=h)
        if ok not in (None, 0):  # fmpy returns the status (0 = fmi2OK) or raises
            raise CosimError(f"FMU {self.instance.name}: doStep at t = {t:.6g} s returned {ok}")

    def interface_outputs(self) -> np.ndarray:
        out = self._get_out().reshape(N_BEARINGS, 4)
        if not np.all(np.isfinite(out)):
            raise CosimError(f"FMU {self.instance.name} returned non-finite journal motion")
        return out

    def monitors(self) -> tuple[float, float]:
        mesh_force, te = self._get_monitors()
        return float(mesh_force), float(te)

    def static_bearing_forces(self) -> np.ndarray:
        """The bearing-force inputs at their start (static) values, (4, 2) N."""
        refs = self.instance.refs(
            [f"b{b + 1}_{f}" for b in range(N_BEARINGS) for f in ("Fx", "Fy")]
        )
        return self.instance.get(refs).reshape(N_BEARINGS, 2)
