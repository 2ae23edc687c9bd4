"""Run an SSP system in libcosim (Open Simulation Platform), an independent FMI engine.

libcosim (through its Python wrapper ``libcosimpy``, an optional dependency)
reads the archive itself: it unpacks the ``.ssp``, loads every component's FMU
and makes the SSD's connections. Its master is a plain fixed-step Jacobi
scheme: at each communication point all FMUs step in parallel, then outputs
are copied to the connected inputs. No iteration, no state restore.

What libcosim does *not* do (libcosimpy 0.0.6): apply the SSD's system-level
``ParameterBindings`` (its ``ssp_parser`` reads ``ParameterBindings`` inside
each ``Component`` only, names relative to it). The paper's parameter sets
bind full names (``structure.speed``, ``bearing3.clearance``) at the system
level, which OMSimulator and the project's reader apply; libcosim leaves every
bearing at its FMU defaults (bearing 3 at a clearance of 0.15 mm instead of
0.11 mm; its omega now comes through the connection from the structure's
``b3_omega``). So :func:`run` takes the bound values from
:func:`cosim.io.ssp.load_system` (the same archive, our reader) and sets them
as libcosim initial values before the first step; structure, FMUs and
connections remain libcosim's.

libcosim counts time in integer nanoseconds: a step is rounded to the nearest
nanosecond, and :attr:`LibcosimResult.step_size` is the step actually run.

The pythonfmu FMUs run in it: libcosim loads their C wrapper, which finds the
Python interpreter already running in the host process (libcosimpy's) and
imports the FMU's script there; libcosim calls the FMUs from its worker
threads, and the wrapper takes the GIL for each call. The FMU script keeps a
``cosim`` package the host has already imported (else it imports its bundled
copy), so in this process the FMUs run the host's ``cosim`` code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.errors import CosimError, InputError

N_BEARINGS = 4
JOURNAL_FIELDS = ("x", "y", "vx", "vy")


@dataclass
class LibcosimResult:
    """Journal motion at every communication point after t = 0.

    Attributes:
        time: (n,) s: step k ends at k · step_size.
        journal: (n, 4, 4) — bearing, (x, y, vx, vy) in m and m/s.
        step_size: the step libcosim ran (s, a whole number of nanoseconds).
        parameters: ``"component.variable"`` → the value libcosim's FMU
            reports after initialisation, for every parameter the SSP binds
            (Real, Integer, Boolean; read back through a libcosim observer).
        status: "ok", or "failed" when a step failed (``time``/``journal``
            then hold the accepted steps and ``reason`` says why).
        reason: the failure message ("" when ok).
    """

    time: np.ndarray
    journal: np.ndarray
    step_size: float
    parameters: dict[str, float | int | bool]
    status: str = "ok"
    reason: str = ""

    @property
    def position(self) -> np.ndarray:
        """(n, 4, 2) journal positions, m."""
        return self.journal[:, :, :2]


def _last_error() -> str:
    from libcosimpy._internal import get_last_error_message

    try:
        return get_last_error_message() or "no message"
    except Exception:  # pragma: no cover - the message itself is not essential
        return "no message"


def _set_initial(execution, index: int, variable, value, label: str) -> None:
    from libcosimpy.CosimEnums import CosimVariableType

    ref = variable.reference
    kind = CosimVariableType(variable.type)
    if kind == CosimVariableType.REAL:
        ok = execution.real_initial_value(index, ref, float(value))
    elif kind == CosimVariableType.INTEGER:
        ok = execution.integer_initial_value(index, ref, int(value))
    elif kind == CosimVariableType.BOOLEAN:
        ok = execution.boolean_initial_value(index, ref, bool(value))
    else:
        ok = execution.string_initial_value(index, ref, str(value))
    if not ok:
        raise CosimError(f"libcosim: setting {label} = {value!r} failed: {_last_error()}")


def _read_back(observer, index, variables, spec) -> dict[str, float | int | bool]:
    from libcosimpy.CosimEnums import CosimVariableType

    readers = {
        CosimVariableType.REAL: observer.last_real_values,
        CosimVariableType.INTEGER: observer.last_integer_values,
        CosimVariableType.BOOLEAN: observer.last_boolean_values,
    }
    values = {}
    for name, comp in spec.components.items():
        for key in comp.parameters:
            var = variables[name][key]
            reader = readers.get(CosimVariableType(var.type))
            if reader is not None:
                values[f"{name}.{key}"] = reader(index[name], [var.reference])[0]
    return values


def run(
    system: Path | str,
    step_size: float,
    stop_time: float,
    *,
    structure: str = "structure",
    apply_parameters: bool = True,
    divergence: float | None = None,
    log_level: str | None = "warning",
) -> LibcosimResult:
    """Run ``system`` (an .ssp archive) in libcosim's fixed-step master.

    Args:
        system: the .ssp archive.
        step_size: communication step (s), rounded to whole nanoseconds.
        stop_time: end time (s); the run makes round(stop_time / step) steps.
        structure: component name of the structure (outputs ``b1_x`` … ``b4_vy``).
        apply_parameters: set the SSP's bound parameter values (read by
            :func:`cosim.io.ssp.load_system`) as libcosim initial values; False
            runs what libcosim's own loader gives (FMU defaults).
        divergence: a journal further than ``divergence`` × its clearance from
            the bearing centre ends the run with status "failed"; None (default):
            no such check (the nonlinear bearing FMU fails by itself at the wall,
            a linear bearing has no wall).
        log_level: libcosim's (process-wide) log level: trace, debug, info,
            warning, error or fatal; None leaves it as it is (libcosim's
            default prints every FMI call).

    Returns:
        :class:`LibcosimResult` (a failed step gives status "failed", not an error).

    Raises:
        InputError: bad step or stop time, an unknown component.
        CosimError: libcosim cannot load the archive or set a parameter.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    from cosim.io.ssp import load_system

    system = Path(system)
    step_ns = round(step_size * 1e9)
    if not (math.isfinite(step_size) and step_ns >= 1):
        raise InputError(f"step_size = {step_size!r} s: must be at least 1 ns")
    steps = round(stop_time / (step_ns * 1e-9))
    if not (math.isfinite(stop_time) and steps >= 1):
        raise InputError(f"stop_time = {stop_time!r} s: must be at least one step")
    if log_level is not None:
        try:
            level = CosimLogLevel[log_level.upper()]
        except KeyError:
            choices = ", ".join(m.name.lower() for m in CosimLogLevel)
            raise InputError(f"log_level {log_level!r} unknown: choose {choices}") from None
        log_output_level(level)
    spec = load_system(system)
    if structure not in spec.components:
        raise InputError(
            f"{system}: no component {structure!r}; components: {', '.join(spec.components)}"
        )

    try:
        execution = CosimExecution.from_ssp_file(str(system), step_size=step_ns)
    except AssertionError:
        raise CosimError(f"libcosim cannot load {system}: {_last_error()}") from None
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    if set(index) != set(spec.components):
        raise CosimError(
            f"libcosim loaded components {sorted(index)} from {system}, "
            f"the SSD has {sorted(spec.components)}"
        )
    variables = {
        name: {v.name.decode(): v for v in execution.slave_variables(i)}
        for name, i in index.items()
    }
    if apply_parameters:
        for name, comp in spec.components.items():
            for key, value in comp.parameters.items():
                _set_initial(execution, index[name], variables[name][key], value, f"{name}.{key}")

    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    s = index[structure]
    refs = [
        variables[structure][f"b{b + 1}_{q}"].reference
        for b in range(N_BEARINGS)
        for q in JOURNAL_FIELDS
    ]
    clearance_refs = [
        variables[structure][f"b{b + 1}_clearance"].reference for b in range(N_BEARINGS)
    ]

    journal = []
    bound: dict[str, float | int | bool] = {}
    status, reason = "ok", ""
    for k in range(1, steps + 1):
        if not execution.step(1):
            status = "failed"
            reason = f"libcosim step {k} (t = {(k - 1) * step_ns * 1e-9:.6g} s) failed: "
            reason += _last_error()
            break
        if k == 1:  # libcosim initialises the FMUs in its first step
            clearance = np.array(observer.last_real_values(s, clearance_refs))
            bound = _read_back(observer, index, variables, spec)
        values = np.array(observer.last_real_values(s, refs)).reshape(N_BEARINGS, 4)
        journal.append(values)
        t = k * step_ns * 1e-9
        if not np.all(np.isfinite(values)):
            status, reason = "failed", f"t = {t:.6g} s: non-finite journal motion"
            break
        ecc = np.hypot(values[:, 0], values[:, 1]) / clearance
        if divergence is not None and np.any(ecc > divergence):
            b = int(np.argmax(ecc))
            status = "failed"
            reason = (
                f"t = {t:.6g} s: bearing {b + 1} journal at {ecc[b]:.3g} clearances "
                "from the centre (diverged)"
            )
            break
    execution.stop()
    times = np.arange(1, len(journal) + 1) * (step_ns * 1e-9)
    return LibcosimResult(
        times, np.array(journal).reshape(-1, N_BEARINGS, 4), step_ns * 1e-9, bound, status, reason
    )
