"""The driving shaft's speed and torque as functions of time (run-ups, coast-downs).

The structure is built and started at one operating point (speed ω0, torque
τ0: its static state, operating centre distance, modal damping basis and time
step). A drive lets the pinion shaft's speed ω(t) and the input torque τ(t)
move away from it during the run:

- the rigid-body angle is θ(t) = ω0·t + φ(t) with φ = ∫(ω − ω0) dt, integrated
  with the trapezoidal rule over each step (exact for a speed linear over the
  step); the mesh contact lines are located at θ;
- the angular acceleration over a step is α = (ω_end − ω_start)/Δt;
- the unbalance force of a wheel on a shaft turning at ω_s, α_s (the gear
  shaft at ω_s = −ω·z1/z2) is the reaction of its eccentric mass centre
  e·(cos θ_s, sin θ_s):  −m·d²/dt²(e cos θ_s, e sin θ_s) =
  m·e·(ω_s² cos θ_s + α_s sin θ_s,  ω_s² sin θ_s − α_s cos θ_s);
- each bearing's film sees its shaft's speed at the end of the step;
- the input torque enters at the input end and its balancing load torque
  (τ·r_b2/r_b1) at the output coupling, both following τ(t).

At ω = ω0, τ = τ0 every term reduces bit for bit to the constant-speed
model (φ = 0, weights cos ω0 t, sin ω0 t and a zero torque change).

:class:`SpeedProfile` is a piecewise-linear speed against time: a ramp
``START:STOP`` over the run, or a CSV file (columns time, speed).
"""

from __future__ import annotations

import copy
import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.errors import InputError
from cosim.limits import MAX_SPEED


@dataclass(frozen=True)
class DriveState:
    """The drive at the end of the last step.

    Attributes:
        phase: φ = θ − ω0·t, rad (the angle gained over the nominal rotation).
        speed: ω, rad/s (pinion shaft). acceleration: α over the last step, rad/s².
        torque: τ, N·m.
    """

    phase: float
    speed: float
    acceleration: float
    torque: float


class Drive:
    """Kinematics of the driving shaft about the structure's operating point.

    Args:
        speed: ω0, the speed the structure was built at (rad/s, > 0).
        torque: τ0, N·m. ratio: gear shaft speed / pinion shaft speed (−z1/z2).
        gear_speed: the gear shaft's nominal speed ω0·ratio as the model computes it
            (rad/s), so that the nominal angle ω_g0·t is the model's own bits.
    """

    def __init__(self, speed: float, torque: float, ratio: float, gear_speed: float) -> None:
        self.speed0, self.torque0 = float(speed), float(torque)
        self.ratio, self.gear_speed0 = float(ratio), float(gear_speed)
        self._initial = DriveState(0.0, self.speed0, 0.0, self.torque0)

    def initial(self) -> DriveState:
        """At t = 0: the operating point, no phase gained, no acceleration (always
        the same object: a constant-speed step keeps it, see :meth:`step`)."""
        return self._initial

    def step(
        self, state: DriveState, dt: float, speed: float | None, torque: float | None
    ) -> DriveState:
        """The drive after a step of dt (s) to ``speed`` (rad/s) and ``torque`` (N·m),
        None: as they are. At the operating point with nothing given, ``state``
        itself (the constant-speed model's steps cost nothing here)."""
        if speed is None and torque is None and state is self._initial:
            return state
        return self.advance(
            state, dt, state.speed if speed is None else float(speed),
            state.torque if torque is None else float(torque),
        )  # fmt: skip

    def moves(self, state: DriveState) -> bool:
        """Whether ``state`` is off the operating point (the run-up terms apply)."""
        return state is not self._initial and not self.nominal(state)

    def advance(self, state: DriveState, dt: float, speed: float, torque: float) -> DriveState:
        """The drive after a step of dt (s) whose end speed is ``speed`` (rad/s) and
        end torque ``torque`` (N·m): trapezoidal phase, constant acceleration."""
        if speed == state.speed == self.speed0:
            phase, alpha = state.phase, 0.0
        else:
            phase = state.phase + 0.5 * dt * ((state.speed - self.speed0) + (speed - self.speed0))
            alpha = (speed - state.speed) / dt
        return DriveState(phase, float(speed), alpha, float(torque))

    def nominal(self, state: DriveState) -> bool:
        """Whether the drive is exactly at the operating point (the constant-speed model)."""
        return (
            state.phase == 0.0
            and state.speed == self.speed0
            and state.acceleration == 0.0
            and state.torque == self.torque0
        )

    def pinion_angle(self, t: float, state: DriveState) -> float:
        """θ at time t (s) for the drive state at t: ω0·t + φ (rad)."""
        return self.speed0 * t + state.phase

    def shaft_speeds(self, speed: float) -> tuple[float, float]:
        """(pinion, gear) shaft speeds (rad/s) for a pinion speed (rad/s)."""
        if speed == self.speed0:
            return self.speed0, self.gear_speed0
        return speed, speed * self.ratio

    def unbalance_weights(self, t: float, state: DriveState) -> list[float]:
        """Weights of the unbalance vectors (pinion x, y, gear x, y), whose amplitude
        is m·e·ω_s0²: (ω_s/ω_s0)² (cos θ_s, sin θ_s) + α_s/ω_s0² (sin θ_s, −cos θ_s)."""
        return shaft_unbalance_weights(
            t, state, self.speed0, [(self.speed0, 0.0), (self.gear_speed0, 0.0)]
        )


def shaft_unbalance_weights(t: float, state: DriveState, speed0: float, shafts) -> list[float]:
    """Weights (x, y per entry) of unbalance vectors of amplitude m·e·ω_s0² on shafts
    turning at ω_s0 (rad/s, signed; a constant ratio ω_s0/ω0 to the driving shaft) with
    the unbalance at angle ``phase`` (rad) at t = 0, for the drive state at time t (s):
    θ_s = ω_s0·t + phase + (ω_s0/ω0)·φ, ω_s/ω_s0 = ω/ω0, α_s/ω_s0² = α/(ω0·ω_s0).

    Args: shafts: (ω_s0, phase) per unbalance. At the operating point the weights
    are cos(ω_s0·t + phase), sin(ω_s0·t + phase) to the bit."""
    out = []
    scale = 1.0 if state.speed == speed0 else (state.speed / speed0) ** 2
    for w0, phase in shafts:
        theta = w0 * t + phase + (w0 / speed0) * state.phase
        c, s = math.cos(theta), math.sin(theta)
        a = state.acceleration / (speed0 * w0)
        out += [scale * c + a * s, scale * s - a * c]
    return out


def sub_step_targets(
    state: DriveState, speed: float | None, torque: float | None, count: int
) -> list[tuple[float | None, float | None]]:
    """(speed rad/s, torque N·m) at the end of each of ``count`` equal sub-steps of a
    communication step whose end values are ``speed``, ``torque`` (an FMU's inputs;
    None: never set): linear from the drive's state; (None, None) when neither is set.

    Raises:
        InputError: a non-finite input.
    """
    if speed is None and torque is None:
        return [(None, None)] * count
    for name, value in (("speed_in", speed), ("torque_in", torque)):
        if value is not None and not math.isfinite(value):
            raise InputError(f"input {name} = {value!r}: it must be a finite number")
    w1 = state.speed if speed is None else speed
    t1 = state.torque if torque is None else torque
    return [
        (state.speed + (w1 - state.speed) * k / count if k < count else w1,
         state.torque + (t1 - state.torque) * k / count if k < count else t1)
        for k in range(1, count + 1)
    ]  # fmt: skip


def unbalance_force(mass_eccentricity: float, angle: float, speed: float, accel: float):
    """The force (N) of an eccentric mass m·e (kg·m) on its shaft at angle θ (rad),
    speed ω (rad/s), angular acceleration α (rad/s²): m·e·(ω² cos θ + α sin θ,
    ω² sin θ − α cos θ), the closed form the drive's weights reproduce."""
    c, s = math.cos(angle), math.sin(angle)
    return (
        mass_eccentricity * (speed**2 * c + accel * s),
        mass_eccentricity * (speed**2 * s - accel * c),
    )


def bearings_at_speeds(bearings, speeds):
    """The bearing model ``bearings`` with its journals at ``speeds`` (rad/s, one per
    bearing): a film model (short or finite) gets the new speeds; any other model
    (linear coefficients, forces given from outside) is returned as it is — its
    coefficients stay those of the operating point."""
    from cosim.physics.structure import FilmBearings, FiniteFilmBearings

    if isinstance(bearings, FilmBearings):
        return FilmBearings(bearings.bearings, speeds)
    from cosim.physics.system.model import MixedBearings

    if isinstance(bearings, MixedBearings):
        new = copy.copy(bearings)
        new.groups = [
            (idx, bearings_at_speeds(model, np.asarray(speeds, float)[idx]))
            for idx, model in bearings.groups
        ]
        new.__dict__.pop("_kernel", None)
        return new
    if isinstance(bearings, FiniteFilmBearings):
        new = copy.copy(bearings)
        new.speeds = tuple(float(w) for w in speeds)
        params = bearings._arrays[0].copy()
        params[:, 3] = new.speeds
        new._arrays = (params, *bearings._arrays[1:])
        return new
    from cosim.physics.system.model import GroovedFilmBearings

    if isinstance(bearings, GroovedFilmBearings):  # (its warm starts stay shared)
        new = copy.copy(bearings)
        new.speeds = tuple(float(w) for w in speeds)
        return new
    return bearings


def cages_at_phase(bearings, phase: float, speed0: float):
    """``bearings`` with every rolling-element bearing's cage following the drive:
    its angle gains the cage's share of the drive's phase φ (rad) over the nominal
    speed ``speed0`` (rad/s) (:meth:`~cosim.physics.system.model.RollingBearings.at_drive`);
    models without cages are returned as they are."""
    from cosim.physics.system.model import MixedBearings, RollingBearings

    if isinstance(bearings, RollingBearings):
        return bearings.at_drive(phase, speed0)
    if isinstance(bearings, MixedBearings) and any(
        isinstance(model, RollingBearings) for _, model in bearings.groups
    ):
        new = copy.copy(bearings)
        new.groups = [(idx, cages_at_phase(model, phase, speed0)) for idx, model in bearings.groups]
        new.__dict__.pop("_kernel", None)
        return new
    return bearings


class SpeedProfile:
    """A piecewise-linear pinion speed against time, held constant beyond its ends.

    Args:
        times: s, strictly increasing, starting at 0. speeds: rad/s, in (0, MAX_SPEED].
        source: what it came from (for messages and the summary).
        is_ramp: a ``START:STOP`` ramp over the run (whose length the run sets).
    """

    def __init__(self, times, speeds, source: str = "profile", is_ramp: bool = False) -> None:
        self.times = np.asarray(times, dtype=float)
        self.speeds = np.asarray(speeds, dtype=float)
        self.source = source
        self.is_ramp = is_ramp

    @classmethod
    def ramp(cls, start: float, stop: float, duration: float = 1.0) -> SpeedProfile:
        """A linear ramp from ``start`` to ``stop`` (rad/s) over ``duration`` (s; a run
        sets it to its own length with :meth:`over`)."""
        return cls([0.0, duration], [start, stop], f"{start:g}:{stop:g}", is_ramp=True)

    def over(self, duration: float) -> SpeedProfile:
        """A ramp stretched over ``duration`` (s); any other profile as it is."""
        if not self.is_ramp:
            return self
        return SpeedProfile([0.0, duration], self.speeds, self.source, is_ramp=True)

    @property
    def start(self) -> float:
        """The speed at t = 0 (rad/s): the operating point the run is built at."""
        return float(self.speeds[0])

    @property
    def top(self) -> float:
        """The largest speed (rad/s): the run's time step follows it."""
        return float(np.max(self.speeds))

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    def speed_at(self, t: float) -> float:
        """ω(t), rad/s."""
        if len(self.times) == 1:
            return float(self.speeds[0])
        return float(np.interp(t, self.times, self.speeds))


def run_steps(
    profile: SpeedProfile, teeth_pinion: int, steps_per_mesh_period: int, periods: int
) -> tuple[float, int]:
    """(step h s, steps) of a run on a speed profile: h is one mesh period at the
    profile's top speed over ``steps_per_mesh_period`` (the step is fixed, so the
    slower parts of the run have more steps per mesh period); a ramp runs
    ``periods`` such periods, a file's profile until its last time."""
    h = 2 * math.pi / (profile.top * teeth_pinion) / steps_per_mesh_period
    if profile.is_ramp:
        return h, periods * steps_per_mesh_period
    return h, max(1, math.ceil(profile.end_time / h - 1e-9))


def _check_speed(value: float, where: str) -> None:
    if not (math.isfinite(value) and 0 < value <= MAX_SPEED):
        raise InputError(
            f"{where}: speed {value!r} rad/s out of range: must be in (0, {MAX_SPEED:g}] "
            "rad/s (the film bearings carry no load at rest)"
        )


def parse_ramp(text: str) -> tuple[float, float] | None:
    """(start, stop) rad/s of a ``START:STOP`` text, or None if it is not of that form."""
    parts = text.split(":")
    if len(parts) != 2:
        return None
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        return None
    for value in (start, stop):
        _check_speed(value, f"--speed-profile {text}")
    return start, stop


def read_profile_csv(path: Path) -> SpeedProfile:
    """A speed profile from a CSV file: a header ``time,speed`` (s, rad/s), then rows.

    The first time must be 0, the times strictly increasing, the speeds in
    (0, MAX_SPEED] rad/s; at least one row.

    Raises:
        InputError: naming the file, the line and the reason.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: cannot read the speed profile: {err}") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip().lower() for c in rows[0]] != ["time", "speed"]:
        raise InputError(
            f"{path}, line 1: a speed profile starts with the header 'time,speed' "
            "(s, rad/s), got " + (repr(",".join(rows[0])) if rows else "an empty file")
        )
    times: list[float] = []
    speeds: list[float] = []
    for number, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        where = f"{path}, line {number}"
        if len(row) != 2:
            raise InputError(f"{where}: expected 2 values (time, speed), got {len(row)}")
        try:
            t, w = float(row[0]), float(row[1])
        except ValueError:
            raise InputError(f"{where}: not a number: {','.join(row)!r}") from None
        if not math.isfinite(t):
            raise InputError(f"{where}: time {t!r} s is not finite")
        if not times and t != 0.0:
            raise InputError(f"{where}: the first time must be 0 s (the run starts there), "
                             f"got {t!r}")  # fmt: skip
        if times and not t > times[-1]:
            raise InputError(f"{where}: time {t!r} s must be after the previous one "
                             f"({times[-1]!r} s)")  # fmt: skip
        _check_speed(w, where)
        times.append(t)
        speeds.append(w)
    if not times:
        raise InputError(f"{path}: the speed profile has no rows after its header")
    return SpeedProfile(times, speeds, str(path))


def speed_profile(text: str) -> SpeedProfile:
    """The profile of a ``--speed-profile`` value: ``START:STOP`` (a linear ramp over
    the run: stretch it with :meth:`SpeedProfile.over`) or a CSV file (time, speed)."""
    ramp = parse_ramp(text)
    if ramp is not None:
        return SpeedProfile.ramp(*ramp)
    path = Path(text)
    if not path.is_file():
        raise InputError(
            f"--speed-profile {text}: neither START:STOP (rad/s, a linear ramp over the "
            "run) nor an existing CSV file (columns time, speed)"
        )
    return read_profile_csv(path)
