"""Parameter sweeps on Dask: speeds × torques × unbalances × bearing models
(× oil viscosities × bearing L/D).

Each point is an independent run (FMU co-simulation or the monolithic
solver) executed by a Dask worker. The client appends every finished point
to ``sweep.csv`` at once (one flushed, fsync'ed line), so a crash or Ctrl-C
loses nothing; running the same sweep again skips the points already in the
file. A point whose run fails (e.g. a journal driven into its bearing wall,
ε ≥ 1) is recorded with ``status = failed`` and its reason; the others go on.

Per point, the client can also keep

- a *trace* ``traces/<label>.npz``: the last pinion revolution of bearing 1
  (``time`` s, ``b1_x``, ``b1_y`` m, ``b1_Fx``, ``b1_Fy`` N) and the last gear
  revolution of bearing 3 (``time_b3``, ``b3_*``), what the orbit figures need;
- the run folder ``runs/<label>/`` (results.csv, summary.json) when asked.

A sweep of a *system file* (issue 19; ``SweepPoint(system=FILE.toml)``,
:func:`file_grid`) runs the file at each point, monolithically or through its FMUs,
with its film bearings swapped or not (``bearing``: ``file`` = as the file gives
them) and its wheels' unbalances scaled (``unbalance_scale``); its sweep.csv has the
key columns ``system`` and ``unbalance_scale`` and a column per bearing and per mesh
named after the file's (:func:`sweep_columns`; the paper's file keeps today's
``_1 .. _4``), its traces every bearing over the last revolution of its shaft.

Workers of an existing cluster (``scheduler=ADDRESS``) must have ``cosim``
installed; traces come back through Dask, so they need no shared file
system, but kept run folders are written where the worker runs.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import shutil
import sys
import tempfile
import time
import uuid
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import CancelledError
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.errors import BearingContactError, CosimError, InputError, SchedulerLost
from cosim.limits import MAX_RANGE_VALUES, MAX_SWEEP_POINTS, check_unbalance
from cosim.physics.structure import DEFAULT_VISCOSITY

ENGINES = ("cosim", "monolithic")
#: the sweep's bearing models: the short bearing (non-linear), its 8 coefficients at the
#: static equilibrium (linear), the finite-length bearing (Reynolds equation, its table)
BEARINGS = ("nonlinear", "linear", "finite")
#: L/D of the paper's four bearings (14/70 and 18/90 mm); other values of the sweep's
#: ``l_over_d`` are :func:`~cosim.physics.structure.l_over_d_variant` systems
PAPER_L_OVER_D = 0.2
N_BEARINGS = 4
TRACE_QUANTITIES = ("x", "y", "Fx", "Fy")
SCHEDULER_TIMEOUT = "20s"  # to connect to an existing scheduler
#: the largest L/D a sweep takes: the finite bearing's tables are validated up to 1
#: (Raimondi & Boyd), and beyond 2 a journal bearing is no longer a plain bearing
MAX_L_OVER_D = 2.0

KEY_COLUMNS = [
    "speed", "torque", "unbalance", "bearing", "engine", "periods", "viscosity", "l_over_d",
]  # fmt: skip
#: the key of a system file's point: the file (its path) and the factor on its unbalances
#: (its ``unbalance``, ``viscosity`` and ``l_over_d`` are empty: the file gives them)
FILE_KEY_COLUMNS = [*KEY_COLUMNS, "system", "unbalance_scale"]
#: a system file's ``bearing``: each bearing as the file gives it (no swap)
AS_FILE = "file"
FILE_BEARINGS = (AS_FILE, *BEARINGS)
#: the per-bearing figures of sweep.csv, one column ``<quantity>_<bearing>`` each
BEARING_QUANTITIES = (
    "bearing_force_p2p", "bearing_force_max", "bearing_force_p2p_gear_rev", "eps_max",
)  # fmt: skip
_TAIL = ["gear_rev_window", "steps", "coupling_iterations_mean", "wall_time_s", "trace",
         "run_dir", "rejected_steps", "failure_kind", "reason"]  # fmt: skip


def sweep_columns(bearings: Sequence[str] | None = None, meshes: Sequence[str] = ()) -> list[str]:
    """The sweep.csv header: the paper's (``bearings`` None: bearings 1..4), or a system
    file's with these bearing column names (:func:`bearing_columns`) and, for a file with
    several meshes, ``dynamic_factor_<mesh>`` per mesh (``dynamic_factor``: the largest)."""
    keys = KEY_COLUMNS if bearings is None else FILE_KEY_COLUMNS
    names = [str(b) for b in range(1, N_BEARINGS + 1)] if bearings is None else list(bearings)
    return (
        keys + ["status", "dynamic_factor"] + [f"dynamic_factor_{m}" for m in meshes]
        + [f"{q}_{b}" for q in BEARING_QUANTITIES[:2] for b in names]
        + [f"{BEARING_QUANTITIES[2]}_{b}" for b in names]
        + [f"{BEARING_QUANTITIES[3]}_{b}" for b in names]
        + _TAIL
    )  # fmt: skip


def bearing_columns(names: Sequence[str]) -> list[str]:
    """A system file's bearings in sweep.csv column names: their names, except that a
    file whose bearings are b1..bN in order (the paper's file) keeps today's 1..N."""
    names = list(names)
    if names == [f"b{k}" for k in range(1, len(names) + 1)]:
        return [str(k) for k in range(1, len(names) + 1)]
    return names


CSV_COLUMNS = sweep_columns()
NUMERIC_COLUMNS = {
    "speed", "torque", "unbalance", "periods", "viscosity", "l_over_d", "dynamic_factor", "steps",
    "coupling_iterations_mean", "wall_time_s", "rejected_steps",
    "gear_rev_window",
    *(f"{q}_{b}" for q in ("bearing_force_p2p", "bearing_force_max", "eps_max",
                           "bearing_force_p2p_gear_rev")
      for b in range(1, N_BEARINGS + 1)),
}  # fmt: skip


def _numeric(column: str) -> bool:
    """Whether a sweep.csv column holds numbers (a system file's per-bearing and per-mesh
    columns too)."""
    return (
        column in NUMERIC_COLUMNS
        or column == "unbalance_scale"
        or column.startswith(("dynamic_factor_", *(f"{q}_" for q in BEARING_QUANTITIES)))
    )


def _fmt(x: float) -> str:
    return f"{float(x):.10g}"


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep.

    Attributes:
        speed: pinion speed (rad/s).
        torque: input torque (N·m).
        unbalance: mass eccentricity m·e of paper eq. (12) (m).
        bearing: "nonlinear" (short bearing), "linear" (its 8 coefficients) or
            "finite" (finite-length bearing, Reynolds equation: its static state,
            operating geometry and damping basis too).
        engine: "cosim" (FMU co-simulation) or "monolithic".
        periods: mesh periods simulated (32 steps each by default).
        viscosity: oil viscosity of all four bearings (Pa·s) of the system at the
            paper's L/D. The cosim engine runs the paper's SSP system, which
            carries the default
            (:data:`~cosim.physics.structure.DEFAULT_VISCOSITY`); other values
            need the monolithic engine.
        l_over_d: L/D of all four bearings (-). At the paper's
            :data:`PAPER_L_OVER_D` the bearings are the base system's; another
            value is :func:`~cosim.physics.structure.l_over_d_variant` of it
            (L = l_over_d·D, the oil scaled from ``viscosity`` so that the finite
            bearings keep their static ε at the base's operating point, the
            paper's 700 rad/s and 200 N·m): one system for every speed, torque,
            unbalance and bearing model of the sweep. Monolithic engine only.
        system: a system file (FILE.toml) the point runs instead of the paper's
            system; then ``unbalance``, ``viscosity`` and ``l_over_d`` are None (the
            file gives them), ``bearing`` is one of :data:`FILE_BEARINGS` and
        unbalance_scale: the factor on the file's wheel unbalances (default 1).
    """

    speed: float
    torque: float
    unbalance: float | None
    bearing: str = "nonlinear"
    engine: str = "cosim"
    periods: int = 256
    viscosity: float | None = DEFAULT_VISCOSITY
    l_over_d: float | None = PAPER_L_OVER_D
    system: str | None = None
    unbalance_scale: float | None = None

    def __post_init__(self) -> None:
        if self.system is not None:
            self._check_file_point()
            return
        if self.unbalance_scale is not None:
            raise InputError("sweep point: unbalance_scale is for a system file's points")
        if self.bearing not in BEARINGS:
            raise InputError(f"bearing model {self.bearing!r} unknown: choose from {BEARINGS}")
        if self.engine not in ENGINES:
            raise InputError(f"engine {self.engine!r} unknown: choose from {ENGINES}")
        for name, value, ok, valid in (
            ("speed", self.speed, self.speed > 0, "> 0 rad/s"),
            ("torque", self.torque, self.torque > 0, "> 0 N·m"),
            ("unbalance", self.unbalance, self.unbalance >= 0, ">= 0 m"),
            ("periods", self.periods, self.periods >= 1, ">= 1 mesh period"),
            ("viscosity", self.viscosity, self.viscosity > 0, "> 0 Pa·s"),
            ("l_over_d", self.l_over_d, 0 < self.l_over_d <= MAX_L_OVER_D,
             f"in (0, {MAX_L_OVER_D:g}] (bearing length over diameter)"),
        ):  # fmt: skip
            if not (ok and math.isfinite(value)):
                raise InputError(f"sweep point: {name} = {value!r} out of range, must be {valid}")
        check_unbalance(self.unbalance, self.speed, "sweep point: unbalance")
        if self.engine == "cosim" and not math.isclose(
            self.viscosity, DEFAULT_VISCOSITY, rel_tol=1e-12
        ):
            raise InputError(
                f"sweep point: viscosity {self.viscosity:g} Pa·s with the cosim engine: it runs "
                f"the paper's SSP system at its own {DEFAULT_VISCOSITY:g} Pa·s; use the "
                "monolithic engine for other viscosities"
            )
        if self.engine == "cosim" and not _paper_l_over_d(self.l_over_d):
            raise InputError(
                f"sweep point: l_over_d {self.l_over_d:g} with the cosim engine: it runs the "
                f"paper's SSP system, whose bearings have L/D = {PAPER_L_OVER_D:g}; use the "
                "monolithic engine for the L/D variants"
            )

    def _check_file_point(self) -> None:
        """A system file's point: the file gives the unbalances, oil and bearing sizes."""
        if self.bearing not in FILE_BEARINGS:
            raise InputError(
                f"bearing model {self.bearing!r} unknown for a system file: choose from "
                f"{FILE_BEARINGS} ({AS_FILE!r}: each bearing as the file gives it)"
            )
        if self.engine not in ENGINES:
            raise InputError(f"engine {self.engine!r} unknown: choose from {ENGINES}")
        for name in ("unbalance", "viscosity", "l_over_d"):
            if getattr(self, name) is not None:
                raise InputError(
                    f"sweep point of {self.system}: {name} is the system file's (per wheel, "
                    "per bearing); vary the unbalances with unbalance_scale"
                )
        scale = 1.0 if self.unbalance_scale is None else self.unbalance_scale
        object.__setattr__(self, "unbalance_scale", float(scale))
        for name, value, ok, valid in (
            ("speed", self.speed, self.speed > 0, "> 0 rad/s"),
            ("torque", self.torque, self.torque > 0, "> 0 N·m"),
            ("periods", self.periods, self.periods >= 1, ">= 1 mesh period"),
            ("unbalance_scale", scale, scale >= 0, ">= 0 (a factor on the file's unbalances)"),
        ):  # fmt: skip
            if not (ok and math.isfinite(value)):
                raise InputError(f"sweep point: {name} = {value!r} out of range, must be {valid}")

    def key(self) -> tuple[str, ...]:
        """Identity of the point in sweep.csv (values as written there)."""
        base = (
            _fmt_or_empty(self.speed), _fmt_or_empty(self.torque), _fmt_or_empty(self.unbalance),
            self.bearing, self.engine, str(int(self.periods)), _fmt_or_empty(self.viscosity),
            _fmt_or_empty(self.l_over_d),
        )  # fmt: skip
        if self.system is None:
            return base
        return (*base, str(self.system), _fmt(self.unbalance_scale))

    def key_fields(self) -> dict[str, str]:
        """The point's sweep.csv row as far as its key goes ({key column: value})."""
        columns = KEY_COLUMNS if self.system is None else FILE_KEY_COLUMNS
        return dict(zip(columns, self.key(), strict=True))

    def label(self) -> str:
        """A file-name-safe name, e.g. ``w700_T200_u0.5mm_nonlinear_monolithic_p256_mu0.02``
        (``_ld0.5`` appended away from the paper's L/D); a system file's
        ``w700_T200_x1_file_monolithic_p256_<file stem>``."""
        if self.system is not None:
            stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in Path(self.system).stem)
            return (
                f"w{_fmt(self.speed)}_T{_fmt(self.torque)}_x{_fmt(self.unbalance_scale)}_"
                f"{self.bearing}_{self.engine}_p{int(self.periods)}_{stem}"
            )
        ld = "" if _paper_l_over_d(self.l_over_d) else f"_ld{_fmt(self.l_over_d)}"
        return (
            f"w{_fmt(self.speed)}_T{_fmt(self.torque)}_u{_fmt(self.unbalance * 1e3)}mm_"
            f"{self.bearing}_{self.engine}_p{int(self.periods)}_mu{_fmt(self.viscosity)}{ld}"
        )


def row_key(row: dict) -> tuple[str, ...]:
    """The key of a sweep.csv row as read (:func:`read_sweep_rows`), or of a row about to be
    written: what :meth:`SweepPoint.key` gives for its point."""
    columns = FILE_KEY_COLUMNS if row.get("system") else KEY_COLUMNS
    return tuple(str(row[k]) for k in columns)


def _fmt_or_empty(x: float | None) -> str:
    return "" if x is None else _fmt(x)


def _paper_l_over_d(value: float) -> bool:
    return math.isclose(value, PAPER_L_OVER_D, rel_tol=1e-9)


def point_parameters(point: SweepPoint, base=None):
    """The system a monolithic run of ``point`` simulates.

    ``base`` (:class:`~cosim.physics.structure.SystemParameters`, None = the
    paper's system) with the point's viscosity (Pa·s) in every bearing; away
    from the paper's L/D, :func:`~cosim.physics.structure.l_over_d_variant` of
    that at the base's own operating point (so the variant's oil is the same at
    every speed and torque of a sweep); then the point's speed (rad/s), torque
    (N·m) and unbalance (m). The bearing model is the run's (``point.bearing``).
    """
    from cosim.physics.structure import SystemParameters, l_over_d_variant, with_viscosity

    params = with_viscosity(base or SystemParameters(), point.viscosity)
    ratios = [b.length / b.diameter for b in params.bearings]
    if not all(math.isclose(r, point.l_over_d, rel_tol=1e-9) for r in ratios):
        params = l_over_d_variant(params, point.l_over_d, adjust="viscosity")
    return params.with_(speed=point.speed, torque=point.torque, unbalance=point.unbalance)


def parse_range(text: str, name: str = "--speeds") -> list[float]:
    """``START:STOP:STEP`` (STOP included when on the grid) or ``V1,V2,...``."""
    try:
        if ":" in text:
            parts = [float(v) for v in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not all(map(math.isfinite, parts)) or step <= 0 or stop < start:
                raise InputError(
                    f"{name} {text!r}: need finite START <= STOP and STEP > 0 (START:STOP:STEP)"
                )
            count = math.floor((stop - start) / step + 1e-9) + 1
            if count > MAX_RANGE_VALUES:
                raise InputError(
                    f"{name} {text!r}: {count:,} values, beyond the limit of "
                    f"{MAX_RANGE_VALUES:,} per list (each value is one or more runs)"
                )
            n = int(count)
            return [round(start + i * step, 10) for i in range(n)]
        values = [float(v) for v in text.split(",") if v.strip()]
        if len(values) > MAX_RANGE_VALUES:
            raise InputError(
                f"{name}: {len(values):,} values, beyond the limit of {MAX_RANGE_VALUES:,}"
            )
    except InputError:  # an InputError is a ValueError too: not the generic message
        raise
    except ValueError:
        raise InputError(
            f"{name} {text!r} is not START:STOP:STEP or a comma-separated list of numbers"
        ) from None
    if not values:
        raise InputError(f"{name} is empty")
    return values


def parse_list(text: str, name: str, choices: Sequence[str]) -> list[str]:
    """A comma-separated list of names, each one of ``choices``."""
    values = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in values if v not in choices]
    if bad or not values:
        raise InputError(f"{name} {text!r}: each value must be one of {', '.join(choices)}")
    return values


def grid(
    speeds: Iterable[float],
    torques: Iterable[float],
    unbalances: Iterable[float],
    bearings: Iterable[str] = BEARINGS,
    engine: str = "cosim",
    periods: int = 256,
    viscosities: Iterable[float] = (DEFAULT_VISCOSITY,),
    l_over_ds: Iterable[float] = (PAPER_L_OVER_D,),
) -> list[SweepPoint]:
    """The full factorial set of points (speeds rad/s, torques N·m, unbalances m,
    viscosities Pa·s, bearing L/D); at most :data:`~cosim.limits.MAX_SWEEP_POINTS`."""
    lists = [list(x) for x in (speeds, torques, unbalances, bearings, viscosities, l_over_ds)]
    speeds, torques, unbalances, bearings, viscosities, l_over_ds = lists
    size = math.prod(len(x) for x in lists)
    if size > MAX_SWEEP_POINTS:
        raise InputError(
            f"the sweep has {size:,} points ({' x '.join(str(len(x)) for x in lists)} speeds, "
            f"torques, unbalances, bearings, viscosities, L/D), beyond the limit of "
            f"{MAX_SWEEP_POINTS:,}: split it into several sweeps (same --out: they add up)"
        )
    return [
        SweepPoint(float(s), float(t), float(u), b, engine, periods, float(mu), float(ld))
        for ld in l_over_ds
        for mu in viscosities
        for t in torques
        for u in unbalances
        for b in bearings
        for s in speeds
    ]


def file_grid(
    system: str | Path,
    speeds: Iterable[float],
    torques: Iterable[float],
    unbalance_scales: Iterable[float] = (1.0,),
    bearings: Iterable[str] = (AS_FILE,),
    engine: str = "cosim",
    periods: int = 256,
) -> list[SweepPoint]:
    """The full factorial set of a system file's points (speeds rad/s, torques N·m,
    factors on the file's unbalances, bearing swaps :data:`FILE_BEARINGS`); the file is
    validated here (SystemFileError naming its faults) and named by its absolute path."""
    from cosim.physics.system import load_system

    load_system(system)
    system = Path(system).resolve()  # the key: the same file from any working directory
    lists = [list(x) for x in (speeds, torques, unbalance_scales, bearings)]
    speeds, torques, scales, bearings = lists
    size = math.prod(len(x) for x in lists)
    if size > MAX_SWEEP_POINTS:
        raise InputError(
            f"the sweep has {size:,} points ({' x '.join(str(len(x)) for x in lists)} speeds, "
            f"torques, unbalance scales, bearings), beyond the limit of {MAX_SWEEP_POINTS:,}: "
            "split it into several sweeps (same --out: they add up)"
        )
    return [
        SweepPoint(
            float(s), float(t), None, b, engine, periods, None, None, str(system), float(x)
        )  # fmt: skip
        for t in torques
        for x in scales
        for b in bearings
        for s in speeds
    ]


def file_layout(system: str | Path) -> tuple[list[str], list[str]]:
    """A system file's sweep.csv names: (bearing column names, mesh columns: its mesh names
    when it has several, else none)."""
    from cosim.physics.system import load_system

    desc = load_system(system)
    meshes = [m.name for m in desc.meshes]
    return bearing_columns([b.name for b in desc.bearings]), meshes if len(meshes) > 1 else []


def shaft_speeds(system, speed: float | None = None) -> dict[str, float]:
    """|speed| (rad/s) of every shaft of a system description along its gear chain, the
    driving shaft at ``speed`` (None: the file's [drive] speed)."""
    by_wheel = {w.name: w for w in system.wheels}
    speeds = {system.drive.shaft: abs(system.drive.speed if speed is None else speed)}
    for _ in system.meshes:
        for m in system.meshes:
            a, b = (by_wheel[w].shaft for w in m.wheels)
            if a in speeds and b not in speeds:
                speeds[b] = speeds[a] * m.teeth[0] / m.teeth[1]
            elif b in speeds and a not in speeds:
                speeds[a] = speeds[b] * m.teeth[1] / m.teeth[0]
    return speeds


# ---------------------------------------------------------------- worker side


def _summary_fields(summary: dict, layout: tuple[list[str], list[str]] | None = None) -> dict:
    """The sweep.csv figures of a run's summary (``layout``: a system file's
    :func:`file_layout`; None: the paper's four bearings)."""
    names, meshes = layout or ([str(b) for b in range(1, N_BEARINGS + 1)], [])
    row: dict = {"dynamic_factor": summary.get("dynamic_factor")}
    by_mesh = summary.get("dynamic_factor_by_mesh") or {}
    for m in meshes:
        row[f"dynamic_factor_{m}"] = by_mesh.get(m)
    for q in ("bearing_force_p2p", "bearing_force_max", "eps_max"):
        values = summary.get(q) or [None] * len(names)
        for b, name in enumerate(names):
            row[f"{q}_{name}"] = values[b]
    for q in ("steps", "coupling_iterations_mean", "rejected_steps", "failure_kind"):
        row[q] = summary.get(q)
    return row


def _post_process(
    results_csv: Path, params, trace: bool
) -> tuple[dict, dict[str, np.ndarray] | None]:
    """Gear-revolution peak-to-peak forces and, if asked, the trace of a finished run.

    The gear turns z2/z1 ≈ 6 times slower than the pinion, so its unbalance
    cycle (and the slowest periodicity of the mesh) spans one *gear*
    revolution: ``bearing_force_p2p_gear_rev_b`` is the peak-to-peak of |F_b|
    (N) over the last gear revolution of the run (or the whole run if shorter;
    ``gear_rev_window`` = that window in steps). The trace holds the last pinion
    revolution of bearing 1 (``time``, ``b1_*``) and the same gear-revolution
    window of bearing 3 (``time_b3``, ``b3_*``).
    """
    from cosim.io.results import read_results

    data = read_results(results_csv)
    n = len(data["time"])
    spr = params.steps_per_mesh_period * params.gear.teeth_pinion
    per_gear = round(spr * params.gear.teeth_gear / params.gear.teeth_pinion)
    window = min(per_gear, n - 1)
    gear = slice(n - window - 1, None)
    row: dict = {"gear_rev_window": window}
    for b in range(1, N_BEARINGS + 1):
        norm = np.hypot(data[f"b{b}_Fx"][gear], data[f"b{b}_Fy"][gear])
        row[f"bearing_force_p2p_gear_rev_{b}"] = float(norm.max() - norm.min())
    if not trace:
        return row, None
    pinion = slice(max(0, n - spr - 1), None)
    out = {"time": data["time"][pinion], "time_b3": data["time"][gear]}
    for q in TRACE_QUANTITIES:
        out[f"b1_{q}"] = data[f"b1_{q}"][pinion]
        out[f"b3_{q}"] = data[f"b3_{q}"][gear]
    return row, out


def revolution_steps(system, speed: float, h: float) -> dict[str, float]:
    """Time steps of ``h`` (s) in one revolution of every shaft, the driving one at
    ``speed`` (rad/s)."""
    return {k: 2 * math.pi / (w * h) for k, w in shaft_speeds(system, speed).items()}


def _post_process_file(
    results_csv: Path, system_path: str, trace: bool, speed: float
) -> tuple[dict, dict[str, np.ndarray] | None]:
    """:func:`_post_process` of a system file's run: the peak-to-peak of every |F_b| over
    the last revolution of the slowest shaft (``bearing_force_p2p_gear_rev_<b>``, the
    paper's gear revolution), and the trace of every bearing over the last revolution of
    its own shaft (``time_<name>``, ``<name>_x`` m, ``_y``, ``_Fx`` N, ``_Fy``)."""
    from cosim.io.results import read_results
    from cosim.physics.system import load_system

    system = load_system(system_path)
    names = [b.name for b in system.bearings]
    columns = bearing_columns(names)
    data = read_results(results_csv)
    n = len(data["time"])
    h = float(data["time"][1] - data["time"][0]) if n > 1 else 1.0
    steps = revolution_steps(system, speed, h)

    def revolution(shaft: str) -> int:
        return min(round(steps[shaft]), n - 1)

    window = revolution(max(steps, key=steps.get))
    slow = slice(n - window - 1, None)
    row: dict = {"gear_rev_window": window}
    for name, column in zip(names, columns, strict=True):
        norm = np.hypot(data[f"{name}_Fx"][slow], data[f"{name}_Fy"][slow])
        row[f"bearing_force_p2p_gear_rev_{column}"] = float(norm.max() - norm.min())
    if not trace:
        return row, None
    out = {}
    for b, name in zip(system.bearings, names, strict=True):
        own = slice(n - revolution(b.shaft) - 1, None)
        out[f"time_{name}"] = data["time"][own]
        for q in TRACE_QUANTITIES:
            out[f"{name}_{q}"] = data[f"{name}_{q}"][own]
    return row, out


def run_point(
    point: SweepPoint,
    run_dir: str | None = None,
    trace: bool = False,
    base=None,
) -> dict:
    """Run one sweep point (called on a Dask worker); never raises a run failure.

    Args:
        point: the point.
        run_dir: folder to keep results.csv and summary.json in; None = a
            temporary folder removed afterwards.
        trace: return the trace (last pinion revolution of bearing 1, last gear
            revolution of bearing 3).
        base: :class:`~cosim.physics.structure.SystemParameters` the point's
            speed, torque, unbalance, viscosity (of every bearing) and L/D
            override (monolithic engine; None = the paper's system; see
            :func:`point_parameters`). The cosim engine runs the paper's SSP
            system (``paper_finite.ssp`` for the finite bearing). A system file's
            point (``point.system``) runs that file in its engine
            (:func:`cosim.system_runs.simulate_file`); ``base`` does not apply.

    Returns:
        A dict: the sweep.csv fields of the point (``status`` "ok" or
        "failed" with ``reason``), ``wall_time_s`` and, if asked and the run
        finished, ``trace_data`` (dict of arrays).
    """
    t0 = time.perf_counter()
    out = Path(run_dir) if run_dir else Path(tempfile.mkdtemp(prefix="cosim-sweep-"))
    row: dict = point.key_fields()
    layout = None
    try:
        try:
            if point.system is not None:
                from cosim.system_runs import simulate_file

                layout = file_layout(point.system)
                summary = simulate_file(
                    point.system, out, engine=point.engine,
                    bearing=None if point.bearing == AS_FILE else point.bearing,
                    periods=point.periods, speed=point.speed, torque=point.torque,
                    unbalance_scale=point.unbalance_scale,
                )  # fmt: skip
            else:
                # inside: a variant whose base bearing cannot carry its load fails the
                # point only
                params = point_parameters(point, base)
                summary = _run_paper_point(point, params, out)
            row.update(_summary_fields(summary, layout))
            row["status"] = "ok"
        except Exception as err:  # a failed point must not stop the sweep
            row["status"] = "failed"
            kind = "" if isinstance(err, CosimError) else f"{type(err).__name__}: "
            row["reason"] = " ".join(f"{kind}{err}".split())
            if isinstance(err, BearingContactError):
                # raised before any step (the run's summary, if any, says otherwise): the
                # static load needs a journal beyond the film's range, a limit of the model
                row["failure_kind"] = "wall"
            summary_file = out / "summary.json"
            if summary_file.exists():
                import json

                try:
                    row.update(_summary_fields(json.loads(summary_file.read_text()), layout))
                except ValueError:
                    pass
        if row["status"] == "ok" and (out / "results.csv").exists():
            if point.system is not None:
                extra, data = _post_process_file(
                    out / "results.csv", point.system, trace, point.speed
                )
            else:
                extra, data = _post_process(out / "results.csv", params, trace)
            row.update(extra)
            if data is not None:
                row["trace_data"] = data
    finally:
        if not run_dir:
            shutil.rmtree(out, ignore_errors=True)
    row["run_dir"] = str(run_dir) if run_dir else ""
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def _run_paper_point(point: SweepPoint, params, out: Path) -> dict:
    """The run of a point of the paper's system (no system file)."""
    if point.engine == "monolithic":
        from cosim import monolithic

        return monolithic.simulate(params, out, point.bearing, point.periods)
    from cosim import cosimulation

    return cosimulation.simulate(
        None, out, periods=point.periods, speed=point.speed, torque=point.torque,
        unbalance=point.unbalance, bearing=point.bearing,
    )  # fmt: skip


# ---------------------------------------------------------------- sweep.csv


#: columns added since the viscosity column, with the value an older file's rows get
#: (those rows ran the paper's bearings)
UPGRADES = {"l_over_d": _fmt(PAPER_L_OVER_D)}


class SweepFile:
    """``sweep.csv``: the finished points, appended one flushed line at a time.

    Opening it repairs a last line cut by a crash (it is dropped: that point
    runs again), upgrades a file written before the columns of
    :data:`UPGRADES` existed (rewritten atomically with their values) and
    collects the keys already present.
    """

    def __init__(self, path: Path, columns: Sequence[str] | None = None) -> None:
        self.path = Path(path)
        #: the header: the paper's :data:`CSV_COLUMNS`, or a system file's (:func:`sweep_columns`)
        self.columns = list(CSV_COLUMNS if columns is None else columns)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.done: set[tuple[str, ...]] = set()
        self.failed: set[tuple[str, ...]] = set()
        if not (self.path.exists() and self.path.stat().st_size > 0):
            with open(self.path, "w", newline="", encoding="utf-8") as f:
                csv.writer(f).writerow(self.columns)
        self._repair()
        with open(self.path, encoding="utf-8", newline="") as f:
            header = next(csv.reader(f), [])
        if self.columns == CSV_COLUMNS and header == [c for c in CSV_COLUMNS if c not in UPGRADES]:
            self._upgrade()
        elif header != self.columns:
            if "system" in header or "system" in self.columns:
                raise InputError(
                    f"{self.path}: its columns are those of another system (header "
                    f"{header[:3]}... {[c for c in header if c.startswith('eps_max_')]}, this "
                    f"sweep's {[c for c in self.columns if c.startswith('eps_max_')]}): one "
                    "sweep folder holds one system's bearings; choose another --out folder"
                )
            raise InputError(
                f"{self.path}: not a sweep.csv of this version (header {header[:6]}...); "
                "choose another --out folder"
            )
        for row in read_sweep_rows(self.path):
            key = row_key(row)
            self.done.add(key)
            if row["status"] != "ok":
                self.failed.add(key)

    def _upgrade(self) -> None:
        self._rewrite([{**UPGRADES, **r} for r in read_sweep_rows(self.path)])

    def _repair(self) -> None:
        data = self.path.read_bytes()
        if not data.endswith(b"\n"):
            cut = data.rfind(b"\n") + 1
            with open(self.path, "r+b") as f:
                f.truncate(cut)

    def drop(self, keys: set[tuple[str, ...]]) -> None:
        """Remove the rows of ``keys`` (to run them again), rewriting the file atomically."""
        rows = [r for r in read_sweep_rows(self.path) if row_key(r) not in keys]
        self._rewrite(rows)
        self.done -= keys
        self.failed -= keys

    def _rewrite(self, rows: list[dict]) -> None:
        """Replace the file by these rows, atomically (a crash keeps the old file)."""
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, self.columns)
            w.writeheader()
            w.writerows(rows)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)

    def append(self, row: dict) -> None:
        """Append one point's row and flush it to disk."""
        values = []
        for col in self.columns:
            v = row.get(col)
            if v is None or (isinstance(v, float) and not math.isfinite(v)):
                values.append("")
            elif isinstance(v, float):
                values.append(_fmt(v))
            else:
                values.append(str(v))
        with open(self.path, "a", newline="", encoding="utf-8") as f:
            csv.writer(f).writerow(values)
            f.flush()
            os.fsync(f.fileno())
        self.done.add(row_key(row))


def read_sweep_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a sweep.csv as strings (complete lines only)."""
    with open(path, newline="", encoding="utf-8") as f:
        return [r for r in csv.DictReader(f) if r.get("reason") is not None]


def load_sweep(path: Path, keys: set[tuple[str, ...]] | None = None) -> list[dict]:
    """The rows of a sweep.csv with numbers as floats (NaN where empty); a file from
    before the columns of :data:`UPGRADES` reads as it would once upgraded.

    ``keys``: only the rows of these points (:meth:`SweepPoint.key`); None = every row.
    """
    rows = []
    for r in read_sweep_rows(Path(path)):
        row: dict = {**UPGRADES, **r}
        if keys is not None and row_key(row) not in keys:
            continue
        for k in [c for c in row if _numeric(c)] if row.get("system") else NUMERIC_COLUMNS:
            row[k] = float(row[k]) if row.get(k) else math.nan
        rows.append(row)
    return rows


def load_trace(out_dir: Path, row: dict) -> dict[str, np.ndarray] | None:
    """The stored trace of a sweep.csv row, or None."""
    name = row.get("trace") or ""
    path = Path(out_dir) / name
    if not name or not path.exists():
        return None
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _save_trace(path: Path, data: dict[str, np.ndarray]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, **data)
    os.replace(tmp, path)


# ---------------------------------------------------------------- client side


@dataclass
class SweepOutcome:
    """What a call to :func:`run_sweep` did."""

    out_dir: Path
    total: int
    ran: int = 0
    skipped: int = 0
    failed: int = 0
    wall_time_s: float = 0.0


def _as_predicate(value: bool | Callable[[SweepPoint], bool]) -> Callable[[SweepPoint], bool]:
    if callable(value):
        return value
    return lambda _p, v=bool(value): v


#: where the local cluster listens: the loopback interface only (the scheduler,
#: the workers and, with ``dashboard=True``, the dashboard on a free port)
LOCAL_HOST = "127.0.0.1"


def local_cluster_options(dashboard: bool = False) -> dict:
    """Keyword arguments of the sweep's ``distributed.LocalCluster`` (besides the
    workers): every socket on 127.0.0.1 at a free port (other clusters may run).
    The scheduler's HTTP server always runs (distributed serves /health and
    /metrics there); its dashboard pages only with ``dashboard`` (and bokeh)."""
    import logging

    one = "1"
    return dict(
        host=LOCAL_HOST,
        scheduler_port=0,
        dashboard_address=f"{LOCAL_HOST}:0",
        scheduler_kwargs={"dashboard": dashboard},
        silence_logs=logging.ERROR,
        env={"OMP_NUM_THREADS": one, "OPENBLAS_NUM_THREADS": one, "MKL_NUM_THREADS": one},
    )


@contextlib.contextmanager
def _without_fmu_resources():
    """sys.path without the resources folders of pythonfmu FMUs, while workers start.

    pythonfmu's wrapper puts an instantiated FMU's resources folder at the head of the
    host's sys.path and leaves it there; the project's FMUs carry a whole ``cosim`` in
    theirs. Worker processes start with the host's sys.path, so after an FMU ran in
    this process (a test, a user's session) they would import that copy instead of
    this one: an extraction folder's ``cosim`` has no paper SSP sources, nor a user's
    changes (seen: every cosim-engine point failing in the suite). A pythonfmu
    resources folder is recognised by the ``slavemodule.txt`` the builder writes.
    """
    saved = list(sys.path)
    sys.path[:] = [p for p in saved if not (Path(p or ".") / "slavemodule.txt").is_file()]
    try:
        yield
    finally:
        sys.path[:] = saved


class _Cluster:
    """A Dask client on a fresh LocalCluster (``workers`` processes) or an
    existing scheduler; closed on exit."""

    def __init__(self, workers: int, scheduler: str | None, dashboard: bool = False) -> None:
        self.workers, self.scheduler, self.dashboard = workers, scheduler, dashboard
        self.cluster = self.client = None

    def __enter__(self):
        from distributed import Client, LocalCluster  # a core dependency (pyproject)

        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout=SCHEDULER_TIMEOUT)
            except (OSError, TimeoutError) as err:
                raise CosimError(
                    f"cannot reach the Dask scheduler at {self.scheduler!r} ({err}); "
                    "start one (dask scheduler / LocalCluster) or drop --scheduler"
                ) from err
            except (ValueError, TypeError) as err:
                raise InputError(
                    f"--scheduler {self.scheduler!r} is not a Dask scheduler address ({err}): "
                    "give PROTOCOL://HOST:PORT, e.g. tcp://127.0.0.1:8786"
                ) from None
        else:
            if self.workers < 1:
                raise InputError(f"--workers {self.workers} must be >= 1")
            with _without_fmu_resources():
                self.cluster = LocalCluster(
                    n_workers=self.workers,
                    threads_per_worker=1,
                    processes=True,
                    **local_cluster_options(self.dashboard),
                )
            self.client = Client(self.cluster)
            if self.dashboard:
                import importlib.util

                link = self.client.dashboard_link
                if importlib.util.find_spec("bokeh") is None:
                    link += " (its pages need bokeh: pip install 'bokeh>=3.1')"
                print(f"sweep: Dask dashboard at {link}", file=sys.stderr)
        return self.client

    def __exit__(self, exc_type, *exc) -> None:
        import logging

        # After a lost scheduler the client is still trying to reconnect: closing it
        # stops that, and distributed logs the stop as errors with tracebacks; the
        # user gets SchedulerLost's paragraph instead
        quiet = exc_type is not None and issubclass(exc_type, SchedulerLost)
        logs = [logging.getLogger(n) for n in ("distributed", "distributed.client")]
        levels = [log.level for log in logs]
        if quiet:
            for log in logs:
                log.setLevel(logging.CRITICAL + 1)
        try:
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            for log, level in zip(logs, levels, strict=True):
                log.setLevel(level)


class _Borrowed:
    """A client the caller owns: used as it is, left open."""

    def __init__(self, client) -> None:
        self.client = client

    def __enter__(self):
        return self.client

    def __exit__(self, *exc) -> None:
        pass


def cluster(workers: int = 2, scheduler: str | None = None, dashboard: bool = False) -> _Cluster:
    """A context manager giving a Dask client: a fresh LocalCluster of ``workers``
    processes (on 127.0.0.1; its dashboard only with ``dashboard``), or a connection
    to ``scheduler``; closed on exit."""
    return _Cluster(workers, scheduler, dashboard)


def _prepare_tables(points: Sequence[SweepPoint], base) -> None:
    """Build (or find) the finite bearing's tables the points need, once, here: two
    workers would otherwise both build a missing one (seconds each). The finite
    bearing and every L/D variant (whose oil comes from the finite bearing) need
    the tables of the base's L/Ds and of the point's."""
    from cosim.physics.finite_bearing_table import finite_bearing_table
    from cosim.physics.structure import SystemParameters

    ratios: set[float] = set()
    for p in points:
        if p.engine == "monolithic" and (p.bearing == "finite" or not _paper_l_over_d(p.l_over_d)):
            ratios.add(round(p.l_over_d, 12))
            ratios.update(
                round(b.length / b.diameter, 12) for b in (base or SystemParameters()).bearings
            )
    for ratio in sorted(ratios):
        finite_bearing_table(ratio)


def _columns_of(points: Sequence[SweepPoint]) -> list[str]:
    """The sweep.csv header of these points: the paper's, or their system file's."""
    systems = {p.system for p in points}
    if len(systems) > 1:
        files = sorted(str(s) for s in systems if s is not None)
        raise InputError(
            f"one sweep holds one system: these points run {', '.join(files)}"
            + (" and the paper's system" if None in systems else "")
            + "; give each its own --out folder"
        )
    (system,) = systems or {None}
    return CSV_COLUMNS if system is None else sweep_columns(*file_layout(system))


def _prepare_files(points: Sequence[SweepPoint]) -> None:
    """Build (or find) what a system file's points need, once, here rather than in every
    worker: the SSP of every variant the FMU engine runs, and the finite-bearing tables of
    the finite films of the monolithic runs."""
    from cosim.physics.finite_bearing_table import finite_bearing_table
    from cosim.physics.system import load_system
    from cosim.system_runs import FILM_MODELS, variant_ssp_path

    for system, bearing, scale in sorted({(p.system, p.bearing, p.unbalance_scale)
                                          for p in points if p.engine == "cosim"}):  # fmt: skip
        variant_ssp_path(system, None if bearing == AS_FILE else bearing, scale)
    ratios = set()
    for p in points:
        if p.engine == "monolithic":
            for b in load_system(p.system).bearings:
                finite = b.model == "finite" or (b.model == "linear" and b.film == "finite")
                if b.model in FILM_MODELS and (p.bearing == "finite" or (p.bearing == AS_FILE
                                                                      and finite)):  # fmt: skip
                    ratios.add(round(b.length / b.diameter, 12))
    for ratio in sorted(ratios):
        finite_bearing_table(ratio)


def run_sweep(
    points: Sequence[SweepPoint],
    out_dir: Path,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    keep_results: bool | Callable[[SweepPoint], bool] = False,
    traces: bool | Callable[[SweepPoint], bool] = True,
    retry_failed: bool = False,
    base=None,
    progress: bool = True,
    client=None,
    dashboard: bool = False,
) -> SweepOutcome:
    """Run the points not yet in ``out_dir/sweep.csv`` on Dask.

    The data layer only: plots are :func:`cosim.analysis.sweep_plots.plot_sweep`'s
    (the CLI and :mod:`cosim.analysis.paper` compose the two).

    Args:
        points: the points (duplicates are run once).
        out_dir: the sweep folder: sweep.csv, traces/, runs/, ``*.png``.
        workers: processes of the LocalCluster started when ``scheduler`` is None.
        scheduler: address of an existing Dask scheduler (e.g. ``tcp://host:8786``).
        keep_results: keep each point's results.csv and summary.json in
            ``out_dir/runs/<label>/`` (bool, or a predicate on the point).
        traces: store the last revolution of bearings 1 and 3 (bool or predicate).
        retry_failed: run points recorded as failed again.
        base: SystemParameters overridden by each point (monolithic engine).
        progress: show a tqdm progress bar on stderr.
        client: a connected ``distributed.Client`` to run on (the caller's, kept
            open; several sweeps then share one cluster); None = start one from
            ``workers`` / ``scheduler``.
        dashboard: serve the local cluster's Dask dashboard (on 127.0.0.1, a free
            port, printed on stderr); default off.

    Returns:
        A :class:`SweepOutcome` (points run, skipped, failed).

    A KeyboardInterrupt cancels the pending points and propagates; what is
    in sweep.csv stays, and the next call runs only the rest.

    Raises:
        SchedulerLost: the connection to the scheduler was lost. The points
            finished before are in sweep.csv; the others are not recorded
            (an infrastructure failure is not a result of the point), so
            running the same sweep again computes them.
    """
    out_dir = Path(out_dir)
    unique = list(dict.fromkeys(points))
    sweep = SweepFile(out_dir / "sweep.csv", _columns_of(unique))
    if retry_failed:
        sweep.drop({p.key() for p in unique} & sweep.failed)
    todo = [p for p in unique if p.key() not in sweep.done]
    outcome = SweepOutcome(out_dir, total=len(unique), skipped=len(unique) - len(todo))
    keep, trace = _as_predicate(keep_results), _as_predicate(traces)
    t0 = time.perf_counter()
    if todo and scheduler is None:
        # build / pack the paper's FMUs and SSP once here rather than in every worker
        from cosim.io.ssp_pack import paper_system_path

        paper = [p for p in todo if p.system is None]
        for bearing in sorted({p.bearing for p in paper if p.engine == "cosim"}):
            paper_system_path(bearing)
        _prepare_tables(paper, base)
        _prepare_files([p for p in todo if p.system is not None])
    if todo:
        from tqdm.auto import tqdm

        owned = client is None
        with _Cluster(workers, scheduler, dashboard) if owned else _Borrowed(client) as client:
            from distributed import as_completed

            # Dask hands back a finished result for a key it still holds: the keys of
            # two sweeps on one cluster (same point, another base) must differ.
            call = uuid.uuid4().hex[:12]

            futures = [
                client.submit(
                    run_point,
                    p,
                    str((out_dir / "runs" / p.label()).resolve()) if keep(p) else None,
                    trace(p),
                    base,
                    pure=False,
                    key=f"cosim-point-{p.label()}-{call}",
                )  # fmt: skip
                for p in todo
            ]
            by_key = {f.key: p for f, p in zip(futures, todo, strict=True)}
            bar = tqdm(total=len(todo), desc="sweep", unit="run", disable=not progress)
            lost = 0
            try:
                for fut in as_completed(futures):
                    point = by_key[fut.key]
                    try:
                        row = fut.result()
                    except CancelledError:  # only this sweep cancels: the scheduler is gone
                        lost += 1
                        continue
                    except Exception as err:  # the worker died (KilledWorker, ...)
                        row = point.key_fields()
                        row.update(status="failed", reason=f"{type(err).__name__}: {err}")
                    data = row.pop("trace_data", None)
                    if data is not None:
                        name = f"traces/{point.label()}.npz"
                        _save_trace(out_dir / name, data)
                        row["trace"] = name
                    sweep.append(row)
                    outcome.ran += 1
                    if row["status"] != "ok":
                        outcome.failed += 1
                    bar.update()
                    bar.set_postfix(failed=outcome.failed, refresh=False)
            except BaseException:
                client.cancel(futures)
                raise
            finally:
                bar.close()
            if lost:
                where = scheduler or getattr(client, "scheduler", None) or "the local cluster"
                address = getattr(where, "address", where)
                done = outcome.ran + outcome.skipped
                raise SchedulerLost(
                    f"the connection to the Dask scheduler ({address}) was lost: {lost} of "
                    f"{outcome.total} points were not finished and are not recorded in "
                    f"{sweep.path} ({done} are, {outcome.failed} of them failed runs); start "
                    "the scheduler again (or drop --scheduler for a local cluster) and rerun "
                    "the same command: it skips the points in sweep.csv and computes the rest"
                )
    outcome.wall_time_s = time.perf_counter() - t0
    return outcome


__all__ = [
    "SweepPoint",
    "SweepOutcome",
    "SweepFile",
    "run_sweep",
    "run_point",
    "cluster",
    "grid",
    "parse_range",
    "parse_list",
    "point_parameters",
    "load_sweep",
    "load_trace",
    "file_grid",
    "file_layout",
    "sweep_columns",
    "bearing_columns",
    "FILE_KEY_COLUMNS",
    "AS_FILE",
    "read_sweep_rows",
    "row_key",
    "CSV_COLUMNS",
    "KEY_COLUMNS",
    "BEARINGS",
    "PAPER_L_OVER_D",
]
