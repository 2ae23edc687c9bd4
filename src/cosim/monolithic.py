"""The monolithic reference solver: the whole system in one process.

Newmark (β = 1/4, γ = 1/2) with Newton–Raphson on the bearing forces and a
contact loop on the teeth (semi-smooth Newton on the unilateral slices),
condensed onto the ten interface coordinates (paper Table 1). It is the
reference the FMU co-simulation must reproduce.

A step whose Newton iteration fails is cut and retried by the step control
the co-simulation master uses (:class:`cosim.stepping.StepControl`: halved
up to 4 times); the results stay on the nominal time grid.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cosim.errors import CosimError, InputError, RunFailed
from cosim.io.recorder import RunRecorder
from cosim.physics.dynamics import StructureStepper
from cosim.physics.structure import GearShaftModel, SystemParameters
from cosim.stepping import StepControl, StepFailed

BEARING_MODELS = ("nonlinear", "linear", "finite")


def simulate(
    params: SystemParameters,
    out_dir: Path,
    bearing: str = "nonlinear",
    periods: int = 256,
    speed_profile=None,
) -> dict:
    """Run the monolithic solver; writes results.csv and summary.json in out_dir.

    Args:
        params: the system and operating point.
        out_dir: output folder.
        bearing: "nonlinear" (the film force of ``params.film_model`` at every
            iteration: the short bearing by default), "linear" (8 coefficients
            about the static equilibrium of that film model) or "finite"
            (``params`` with ``film_model="finite"``, non-linear: the
            Reynolds-equation bearing's table; the static state and the
            operating geometry then use it too).
        periods: number of mesh periods to simulate.
        speed_profile: a :class:`~cosim.physics.drive.SpeedProfile` (run-up,
            coast-down): the system is built at its speed at t = 0, steps by one
            mesh period at its top speed / steps_per_mesh_period, and the driving
            shaft follows it (a file's profile sets the run's length, a ramp's
            ``periods`` of its top speed); results.csv gets ``drive_speed``.

    Returns:
        The summary dict (also in summary.json). A failure during the run is
        recorded with ``"status": "failed"`` and the accepted steps are kept;
        the error is then raised again.
    """
    if bearing not in BEARING_MODELS:
        raise InputError(f"bearing model {bearing!r} unknown: choose one of {BEARING_MODELS}")
    if periods < 1:
        raise InputError(f"periods = {periods} must be >= 1 mesh period")
    if bearing == "finite":
        params = params.with_(film_model="finite")
    steps = periods * params.steps_per_mesh_period
    h = params.time_step
    if speed_profile is not None:
        params = params.with_(speed=speed_profile.start)
        h, steps = profile_steps(params, speed_profile, periods)
        speed_profile = speed_profile.over(steps * h)
    model = GearShaftModel(params)
    bearings = model.linear_bearings if bearing == "linear" else model.nonlinear_bearings
    if bearing == "nonlinear" and params.film_model == "finite":
        bearing = "finite"  # name the model that ran
    stepper = StructureStepper(model)
    recorder = RunRecorder(
        out_dir,
        steps,
        revolution_steps(speed_profile.speed_at(steps * h), h) if speed_profile is not None
        else params.steps_per_mesh_period * params.gear.teeth_pinion,
        np.array([b.clearance for b in params.bearings]),
        model.quasi_static_mesh_force_max(),
        drive=speed_profile is not None,
    )  # fmt: skip
    extra = {
        "engine": "monolithic", "bearing": bearing, "film_model": params.film_model,
        "periods": periods,
    }  # fmt: skip
    if speed_profile is not None:
        extra.update(profile_summary(speed_profile, h, steps))
    return _march(stepper, bearings, steps, h, recorder, extra, speed_profile)


def profile_steps(params: SystemParameters, profile, periods: int) -> tuple[float, int]:
    """(step h s, steps) of a run of ``params`` on a speed profile
    (:func:`cosim.physics.drive.run_steps`)."""
    from cosim.physics.drive import run_steps

    return run_steps(profile, params.gear.teeth_pinion, params.steps_per_mesh_period, periods)


def revolution_steps(speed: float, h: float) -> int:
    """Steps of h (s) in one pinion revolution at ``speed`` (rad/s), at least 1."""
    return max(1, round(2 * np.pi / (speed * h)))


def profile_summary(profile, h: float, steps: int) -> dict:
    """summary.json's figures of a speed profile."""
    return {
        "speed_profile": profile.source,
        "speed_start": profile.start,
        "speed_end": profile.speed_at(steps * h),
        "speed_top": profile.top,
        "time_step_s": h,
    }


def _march(
    stepper, bearings, steps: int, h: float, recorder: RunRecorder, extra: dict, profile=None
) -> dict:
    """Run ``steps`` nominal steps of ``h`` (s) under a :class:`StepControl`, recording
    each; the run's summary (``extra`` added). A failed step ends the run with
    :class:`RunFailed` (a "failed" summary written), an interruption with an
    "interrupted" summary. ``profile``: the driving shaft's speed profile (a
    :class:`~cosim.physics.drive.SpeedProfile`), or None for a constant speed."""
    # A singular Newton matrix is a numerical failure like non-convergence: cut too.
    control = StepControl(retry=(CosimError, np.linalg.LinAlgError))

    def attempt(t: float, h: float) -> int:
        if profile is None:
            return stepper.step(bearings, h).iterations
        return stepper.step(bearings, h, speed=profile.speed_at(t + h)).iterations

    try:
        recorder.record_outputs(stepper.start(bearings))
        t0 = time.perf_counter()  # (the steps only, as a co-simulation's master_wall_time_s)
        for _ in range(steps):
            iterations = control.advance(attempt, stepper.state.time, h)
            stepper.outputs.iterations = iterations  # the whole nominal step's
            recorder.record_outputs(stepper.outputs)
        extra["stepping_wall_time_s"] = time.perf_counter() - t0
    except CosimError as err:
        extra.update(_control_figures(control))
        if isinstance(err, StepFailed):
            extra["failure_kind"] = "wall" if err.wall_at_every_refinement else "solver"
        reason = f"step {recorder.steps_done + 1}: {err}"  # err names the time and step
        summary = recorder.summary(status="failed", reason=reason, **extra)
        raise RunFailed(f"monolithic run failed at {reason}", summary) from err
    except BaseException:
        recorder.summary(status="interrupted", **extra)
        raise
    return recorder.summary(**extra, **_control_figures(control))


def system_run_layout(model, system, periods: int) -> tuple[int, int, np.ndarray]:
    """What a system file's run records by: its steps (``periods`` periods of the fastest
    mesh, ``model.steps_per_mesh_period`` each), the steps in one revolution of that
    mesh's pinion, and each bearing's clearance (m; NaN for a spring bearing and a
    rolling-element bearing, whose eps would mean nothing)."""
    spp = model.steps_per_mesh_period
    fastest = min(range(len(model.placements)), key=model.mesh_period)
    revolution = spp * model.placements[fastest].pair.teeth_pinion
    clearances = np.array([b.clearance if b.model in ("short", "finite", "linear") else np.nan
                           for b in system.bearings])  # fmt: skip
    return periods * spp, revolution, clearances


def system_profile_layout(model, steps: int, revolution: int, profile):
    """(h s, steps, steps per revolution, the profile over the run) of a system file's run
    on a speed profile set up at its start speed: the step is the model's at the top
    speed (the mesh periods scale with the speed), a ramp keeps ``steps``, a file's
    profile runs until its last time; the revolution is the fastest mesh's pinion's at
    the end speed."""
    h0, start = model.time_step, profile.start
    h = h0 * start / profile.top
    if not profile.is_ramp:
        steps = max(1, int(np.ceil(profile.end_time / h - 1e-9)))
    profile = profile.over(steps * h)
    revolution = max(1, round(revolution * h0 / h * start / profile.speed_at(steps * h)))
    return h, steps, revolution, profile


def _control_figures(control: StepControl) -> dict:
    """The step control's counters for summary.json."""
    return {
        "rejected_steps": control.rejected,
        "sub_steps": control.sub_steps,
        "smallest_step_s": control.smallest if control.sub_steps else None,
    }


def steps_per_revolution(params: SystemParameters) -> int:
    """Time steps in one pinion revolution."""
    return params.steps_per_mesh_period * params.gear.teeth_pinion


def revolutions(params: SystemParameters, periods: int) -> float:
    """Pinion revolutions in a run of ``periods`` mesh periods."""
    return periods / params.gear.teeth_pinion


__all__ = ["simulate", "simulate_system", "BEARING_MODELS"]


def simulate_system(
    system,
    out_dir: Path,
    bearing: str = "nonlinear",
    periods: int = 256,
    overrides: dict | None = None,
    speed_profile=None,
) -> dict:
    """The monolithic run of a system file (issue 19): results.csv columns per bearing
    and mesh name, summary.json with the figures keyed by name.

    Args:
        system: a :class:`~cosim.physics.system.SystemDescription` or the path of its file.
        bearing: "nonlinear" (each bearing as the file gives it), "linear" (every film
            bearing on its 8 coefficients at the static state) or "finite" (every film
            bearing's theory set to the finite-length one).
        periods: periods of the fastest mesh.
        overrides: speed (rad/s), torque (N m) of the drive.
        speed_profile: a :class:`~cosim.physics.drive.SpeedProfile` of the driving
            shaft (as :func:`simulate`'s; the speed override must then be absent).
    """
    from dataclasses import replace

    from cosim.physics.system import SystemDescription, load_system
    from cosim.physics.system.model import SystemModel, SystemStepper

    if bearing not in BEARING_MODELS:
        raise InputError(f"bearing model {bearing!r} unknown: choose one of {BEARING_MODELS}")
    if periods < 1:
        raise InputError(f"periods = {periods} must be >= 1 mesh period")
    if not isinstance(system, SystemDescription):
        system = load_system(system)
    if not system.meshes:
        raise InputError(
            f"{system.path or system.name}: a system without [[meshes]] has no run yet "
            "(cosim model gives its modes)"
        )
    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    if speed_profile is not None:
        if "speed" in overrides:
            raise InputError("--speed and --speed-profile: give one (the profile's speed at "
                             "t = 0 is the run's operating point)")  # fmt: skip
        overrides["speed"] = speed_profile.start
    if overrides:
        for key, value in overrides.items():
            if not (value > 0):
                raise InputError(f"{key} = {value!r} is out of range: must be > 0")
        system = replace(system, drive=replace(system.drive, **overrides))
    model = SystemModel(system, film="finite" if bearing == "finite" else None)
    bearings = model.linear_bearings if bearing == "linear" else model.nonlinear_bearings
    stepper = SystemStepper(model)
    steps, revolution, clearances = system_run_layout(model, system, periods)
    h = model.time_step
    if speed_profile is not None:
        h, steps, revolution, speed_profile = system_profile_layout(
            model, steps, revolution, speed_profile
        )
    recorder = RunRecorder(
        out_dir, steps, revolution, clearances, model.quasi_static_mesh_force_max(),
        bearing_names=model.bearing_names, mesh_names=model.mesh_names,
        mount_names=model.mount_names,
        mount_ground=[(*m.stiffness, *m.damping) for m in system.mounts],
        drive=speed_profile is not None,
    )  # fmt: skip
    extra = {
        "engine": "monolithic", "bearing": bearing, "system": str(system.path or system.name),
        "system_name": system.name, "periods": periods,
        "film_model": "finite" if bearing == "finite" else "as in the file",
    }  # fmt: skip
    if speed_profile is not None:
        extra.update(profile_summary(speed_profile, h, steps))
    return _march(stepper, bearings, steps, h, recorder, extra, speed_profile)
