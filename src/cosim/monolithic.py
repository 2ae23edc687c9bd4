"""The monolithic reference solver: the whole system in one process.

Newmark (β = 1/4, γ = 1/2) with Newton–Raphson on the bearing forces and a
contact loop on the teeth (semi-smooth Newton on the unilateral slices),
condensed onto the ten interface coordinates (paper Table 1). It is the
reference the FMU co-simulation must reproduce.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.analysis.summary import RunRecorder
from cosim.errors import CosimError, InputError
from cosim.physics.newmark import CondensedNewmark
from cosim.physics.structure import (
    GearShaftModel,
    ModalForm,
    SystemParameters,
    interface_tolerance,
)

BEARING_MODELS = ("nonlinear", "linear")


def build_integrator(model: GearShaftModel) -> tuple[CondensedNewmark, ModalForm]:
    """The condensed Newmark integrator of the structure, in modal coordinates.

    Returns the integrator (its state vectors are modal coordinates η) and the
    modal form (x = Φ η; its ``shifted`` wraps an interface force callback).
    """
    p = model.params
    modal = model.modal_form()
    forcing = [(model.static_forcing(model.static.pair), lambda t: 1.0)]
    forcing += model.unbalance_forcing()
    integrator = CondensedNewmark(
        np.ones_like(modal.stiffness),
        modal.damping,
        modal.stiffness,
        modal.interface,
        p.time_step,
        [(modal.shapes.T @ vec, fn) for vec, fn in forcing],
        interface_tolerance(p),
    )
    return integrator, modal


def static_mesh_force_max(model: GearShaftModel) -> float:
    """Max quasi-static mesh force (N) over one mesh period, sampled at the time steps."""
    p = model.params
    times = np.arange(p.steps_per_mesh_period) * p.time_step
    forces, _ = model.quasi_static(times)
    return float(forces.max())


def simulate(
    params: SystemParameters,
    out_dir: Path,
    bearing: str = "nonlinear",
    periods: int = 256,
) -> dict:
    """Run the monolithic solver; writes results.csv and summary.json in out_dir.

    Args:
        params: the system and operating point.
        out_dir: output folder.
        bearing: "nonlinear" (short-bearing film force at every iteration) or
            "linear" (8 coefficients about the static equilibrium).
        periods: number of mesh periods to simulate.

    Returns:
        The summary dict (also in summary.json). A failure during the run is
        recorded with ``"status": "failed"`` and the accepted steps are kept;
        the error is then raised again.
    """
    if bearing not in BEARING_MODELS:
        raise InputError(f"bearing model {bearing!r} unknown: choose one of {BEARING_MODELS}")
    if periods < 1:
        raise InputError(f"periods = {periods} must be >= 1 mesh period")
    model = GearShaftModel(params)
    bearings = model.nonlinear_bearings if bearing == "nonlinear" else model.linear_bearings
    integrator, modal = build_integrator(model)
    force = model.interface_forces(model.mesh, model.static.mesh_offset, bearings)
    modal_force = modal.shifted(force)
    modal_lin = modal.interface_stiffness
    steps = periods * params.steps_per_mesh_period
    recorder = RunRecorder(
        out_dir,
        steps,
        params.steps_per_mesh_period * params.gear.teeth_pinion,
        np.array([b.clearance for b in params.bearings]),
        static_mesh_force_max(model),
    )
    offset = model.static.mesh_offset
    x0 = model.static.x
    eta0 = modal.to_modal(model.mass, x0)
    state = integrator.initial_state(
        0.0, eta0, np.zeros_like(eta0), modal_force, integrator.external_force(0.0)
    )
    y = model.interface.T @ x0
    f, _, _ = force(y, np.zeros_like(y), 0.0)
    recorder.record(0.0, y[2:], np.zeros(8), f[2:], force.last["mesh_force"], y[0] - offset, 0)
    extra = {"engine": "monolithic", "bearing": bearing, "periods": periods}
    try:
        for _ in range(steps):
            state, rep = integrator.step(state, modal_force)
            recorder.record(
                state.time, rep.y[2:], rep.ydot[2:], rep.f[2:] - (modal_lin @ rep.y)[2:],
                force.last["mesh_force"], rep.y[0] - offset, rep.iterations,
            )  # fmt: skip
    except CosimError as err:
        t = state.time + params.time_step
        reason = f"step {recorder.steps_done}, t = {t:.6g} s: {err}"
        recorder.summary(status="failed", reason=reason, **extra)
        raise CosimError(f"monolithic run failed at {reason}") from err
    except BaseException:
        recorder.summary(status="interrupted", **extra)
        raise
    return recorder.summary(**extra)


def steps_per_revolution(params: SystemParameters) -> int:
    """Time steps in one pinion revolution."""
    return params.steps_per_mesh_period * params.gear.teeth_pinion


def revolutions(params: SystemParameters, periods: int) -> float:
    """Pinion revolutions in a run of ``periods`` mesh periods."""
    return periods / params.gear.teeth_pinion


__all__ = ["simulate", "build_integrator", "static_mesh_force_max", "BEARING_MODELS"]
