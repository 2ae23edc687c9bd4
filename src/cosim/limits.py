"""Size and range limits of the command line, checked before any work starts.

Each limit is stated with the value given and the limit in the error (an
:class:`~cosim.errors.InputError`: one paragraph, exit status 2), and the
command-line help quotes it. docs/guide/robustness.md explains each choice.
"""

from __future__ import annotations

import math
from pathlib import Path

from cosim.errors import InputError

#: mesh periods of one run beyond which ``--force`` is needed: 10,000 periods are
#: 320,000 steps (at 32 steps per period), about 150 MB of results.csv and ~10 min
#: of the monolithic engine; more is a mistyped number far more often than a wish
MAX_PERIODS = 10_000
#: results.csv bytes per step (the paper's system), for the message's estimate
RESULT_BYTES_PER_STEP = 450
#: values one ``START:STOP:STEP`` range of ``cosim sweep`` may expand to
MAX_RANGE_VALUES = 10_000
#: points of one sweep (the product of every list): each is a run of seconds
MAX_SWEEP_POINTS = 10_000
#: nodes (N_THETA x N_Z) of a finite-bearing Reynolds grid: the default is 96 x 12;
#: 200,000 nodes solve in seconds, 16 million (4000,4000) exhaust the memory
MAX_GRID_NODES = 200_000
#: the coarsest balance quality grade of ISO 1940-1 (G 4000: crankshafts of rigidly
#: mounted slow marine diesel engines), e·Ω in m/s: a mass-centre eccentricity e with
#: e·Ω above it is no gear wheel (at the paper's 700 rad/s, e <= 5.7 mm = 38 clearances)
MAX_UNBALANCE_VELOCITY = 4.0
#: the largest driving-shaft speed accepted (rad/s; about 950,000 rpm): the fastest
#: geared turbomachinery pinions turn at about 6,000 rad/s; far beyond it the time step
#: (a mesh period / 32) underflows and a run fails with a message about something else
MAX_SPEED = 1.0e5
#: system-file sizes: a length in metres (no gearbox dimension comes near; the paper's
#: shafts are 0.16 m), Timoshenko elements per shaft section (the paper's 32 a shaft),
#: mesh slices (20), steps per mesh period (32), rolling elements of a bearing
MAX_LENGTH = 100.0
MAX_SECTION_ELEMENTS = 1_000
MAX_SLICES = 1_000
MAX_STEPS_PER_MESH_PERIOD = 10_000
MAX_ROLLING_ELEMENTS = 1_000
#: the largest relative interface tolerance a run accepts (1 % of the clearance)
MAX_TOLERANCE = 1e-2


def check_periods(periods: int, force: bool = False, option: str = "--periods") -> int:
    """``periods`` (mesh periods) if in [1, :data:`MAX_PERIODS`] (any >= 1 with ``force``)."""
    if periods < 1:
        raise InputError(f"{option} {periods} must be >= 1 mesh period")
    if periods > MAX_PERIODS and not force:
        steps = 32 * periods
        size = steps * RESULT_BYTES_PER_STEP
        raise InputError(
            f"{option} {periods} is beyond the limit of {MAX_PERIODS:,} mesh periods: "
            f"{steps:,} steps (at 32 per period) and about {_bytes(size)} of results.csv per "
            f"run; add --force to run it anyway"
        )
    return periods


def _bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} PB"  # pragma: no cover


def check_tolerance(tolerance: float, option: str = "--tolerance") -> float:
    """A relative interface tolerance in (0, :data:`MAX_TOLERANCE`]."""
    if not (math.isfinite(tolerance) and 0.0 < tolerance <= MAX_TOLERANCE):
        raise InputError(
            f"{option} {tolerance!r} out of range: the relative interface tolerance must be "
            f"in (0, {MAX_TOLERANCE:g}] (e.g. the default 1e-9: interface changes below "
            "1e-9 of the clearance end the coupling iterations)"
        )
    return tolerance


def max_unbalance(speed: float) -> float:
    """The largest mass-centre eccentricity (m) accepted at ``speed`` (rad/s)."""
    return MAX_UNBALANCE_VELOCITY / abs(speed) if speed else math.inf


def check_unbalance(unbalance: float, speed: float, option: str = "--unbalance") -> float:
    """An unbalance (mass-centre eccentricity, m) in [0, G 4000 / speed]; ``speed``
    (rad/s) 0 when not yet known (then only the sign is checked)."""
    top = max_unbalance(speed)
    if math.isfinite(unbalance) and 0.0 <= unbalance <= top:
        return unbalance
    if not (math.isfinite(unbalance) and unbalance >= 0.0) and math.isinf(top):
        raise InputError(f"{option} {unbalance!r} m out of range: it must be a number >= 0 m")
    raise InputError(
        f"{option} {unbalance!r} m out of range: the mass-centre eccentricity must be in "
        f"[0, {top:.3g}] m at {abs(speed):g} rad/s, i.e. e·speed <= "
        f"{MAX_UNBALANCE_VELOCITY:g} m/s (ISO 1940-1 grade G 4000, the coarsest; the "
        "paper's 0.5 mm at 700 rad/s is G 350, its bearing clearances 0.11-0.15 mm)"
    )


def check_grid(n_theta: int, n_z: int, option: str = "--grid") -> None:
    """A Reynolds grid of at most :data:`MAX_GRID_NODES` nodes."""
    nodes = n_theta * n_z
    if nodes > MAX_GRID_NODES:
        raise InputError(
            f"{option} {n_theta},{n_z}: {nodes:,} nodes, beyond the limit of "
            f"{MAX_GRID_NODES:,} (N_THETA x N_Z; the default 96,12 has 1,152)"
        )


def output_folder(path: Path, option: str = "--out") -> Path:
    """Create the output folder ``path`` (and its parents); an InputError naming it when
    it cannot be (a file of that name, no permission, a read-only or virtual file system)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{option} {path}: exists and is not a folder; choose another path")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".cosim-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise InputError(
            f"{option} {path}: cannot create or write the output folder "
            f"({err.strerror or err}); choose a writable folder"
        ) from None
    return path
