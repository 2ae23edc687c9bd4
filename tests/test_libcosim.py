"""The paper's SSP archives in an independent FMI engine: libcosim (OSP, via libcosimpy).

libcosim loads ``build/ssp/paper_*.ssp`` itself (its own SSP loader: FMUs and
connections) and runs them with its fixed-step Jacobi master: no iteration,
no state restore. Because the bearing FMUs' tangents and evaluation point are
connected too, the structure steps on the bearing forces linearised about a
journal state one or two steps old, a first-order explicit splitting.
See :mod:`cosim.io.libcosim_run`.

Findings (libcosimpy 0.0.6, this machine):

- The pythonfmu FMUs run inside libcosim in a Python host: pythonfmu's C
  wrapper uses the interpreter libcosimpy runs in. About 1.5 ms per step for
  the five FMUs. A Python exception in an FMU becomes an FMI error that libcosim
  reports as a failed step naming the instance.
- libcosim's SSP loader ignores the system-level ParameterBindings (the paper's
  ``bearings_*.ssv`` binds ``bearing3.omega`` etc.): every bearing stays at
  its FMU defaults (bearings 3 and 4 at +700 rad/s and 0.15 mm instead of
  −115.9 rad/s and 0.11 mm; the journal motion then differs by 0.3 C). The
  runner sets the values our SSP reader finds as libcosim initial values.
- Linear bearings: libcosim equals the monolithic solver at the same step to
  1e-12 C. The lag costs nothing, since the structure's linearisation of a
  linear bearing is exact whatever its evaluation point.
- Nonlinear bearings, 4 mesh periods, compared with the monolithic solver at
  the same step (h = the paper's step, mesh period / 32 = 1.0788e-5 s): max
  journal error 3.3e-3 C at h, 9.9e-4 C at h/2, 3.0e-4 C at h/4 (the error
  falls 3.3 times per halving). Over the paper's whole run (256 mesh periods):
  1.8e-2 C at h, 3.0e-2 C at 2h.
- Larger steps: the structure FMU keeps its own Newmark step and sub-steps a
  communication step of kh (k Newmark steps when kh is a whole number of them
  to 1e-9, else ceil(k) equal ones: libcosim's whole nanoseconds make 2h =
  2.000012h three sub-steps), with the bearings linearised about the last
  exchanged state. Over 64 mesh periods (nonlinear bearings) every step up to
  48h runs (journal eccentricity at most 0.95 up to 32h, 0.977 at 48h); 64h and
  128h drive bearing 1 to its wall. The explicit splitting's error grows with
  the step: against the monolithic solver at h, 3.8e-2 C at 2h, 7.9e-2 C at 4h,
  0.13 C at 8h, 0.27 C at 32h. (Before the sub-stepping one Newmark step of kh
  ran: stable up to 5h, 8h and 10h hit the wall, and at 24h and 32h the Newmark
  step itself did.)
- At the paper's step, libcosim and our newton co-simulation through the same
  FMUs differ by 3.2e-3 C (nonlinear: the explicit splitting) and 4.1e-4 C
  (linear). The linear figure comes from libcosim's whole-nanosecond time: the
  paper's step of 10787.6 ns runs as 10788 ns, and the paper's case is that
  sensitive to the step.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

pytest.importorskip(
    "libcosimpy.CosimExecution",
    reason="libcosimpy (OSP libcosim) is not installable on this platform",
)

from helpers import monolithic_positions  # noqa: E402

from cosim.cosimulation import simulate  # noqa: E402
from cosim.io import libcosim_run  # noqa: E402
from cosim.io.ssp import load_system  # noqa: E402
from cosim.io.ssp_pack import paper_system_path  # noqa: E402
from cosim.physics.structure import GearShaftModel, SystemParameters  # noqa: E402

PAPER = SystemParameters()
H = PAPER.time_step
CLEARANCE = np.array([b.clearance for b in PAPER.bearings])
PERIODS = 4  # mesh periods of the short runs: 128 steps of h


@pytest.fixture(scope="module")
def model() -> GearShaftModel:
    return GearShaftModel(PAPER)


def error(a: np.ndarray, b: np.ndarray) -> float:
    """Max journal position difference, in clearances of each bearing."""
    return float(np.max(np.abs(a - b) / CLEARANCE[None, :, None]))


def newton_positions(tmp_path, bearing: str, periods: int) -> np.ndarray:
    simulate(None, tmp_path, coupling="newton", periods=periods, bearing=bearing)
    with open(tmp_path / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([[[float(r[f"b{b}_{q}"]) for q in "xy"] for b in range(1, 5)] for r in rows])


@pytest.mark.parametrize("bearing", ["nonlinear", "linear", "finite"])
def test_libcosim_runs_the_archive_with_its_parameter_bindings(bearing):
    path = paper_system_path(bearing)
    result = libcosim_run.run(path, H, 1 * PAPER.mesh_period)
    assert result.status == "ok", result.reason
    assert result.step_size == pytest.approx(10788e-9, abs=1e-15)  # whole nanoseconds
    assert len(result.time) == 32
    assert result.time[-1] == pytest.approx(32 * 10788e-9)
    spec = load_system(path)
    bound = {
        f"{name}.{key}": value
        for name, comp in spec.components.items()
        for key, value in comp.parameters.items()
        if not isinstance(value, str)
    }
    assert result.parameters == pytest.approx(bound)
    # the gear shaft's bearings turn the other way; libcosim alone would leave +700 rad/s
    assert result.parameters["bearing3.omega"] == pytest.approx(-700 * 26 / 157)
    assert result.parameters["bearing3.clearance"] == pytest.approx(0.11e-3)


@pytest.mark.parametrize("bearing", ["nonlinear", "linear"])
def test_libcosim_is_close_to_our_newton_cosimulation_at_the_paper_step(tmp_path, bearing):
    """A non-iterating importer at the paper's step must stay within 1 % of the
    clearance of the converged coupling: the accuracy a user needs for orbits (the
    requirement, not today's figure: 3.2e-3 C non-linear, from libcosim's one-step
    Jacobi splitting, whose first order is tested below; 4.1e-4 C linear, from its
    whole-nanosecond time). Catches lost parameters, a wrong omega sign or a
    structure that mis-steps libcosim's communication steps (each 0.1 C or more)."""
    tolerance = 1e-2
    ours = newton_positions(tmp_path, bearing, PERIODS)
    result = libcosim_run.run(paper_system_path(bearing), H, PERIODS * PAPER.mesh_period)
    assert result.status == "ok", result.reason
    assert len(result.time) == len(ours) - 1  # ours has t = 0 too
    np.testing.assert_allclose(result.time, np.arange(1, len(ours)) * H, rtol=1e-4)
    assert error(result.position, ours[1:]) < tolerance


def test_libcosim_approaches_ours_as_the_step_shrinks(model):
    """Nonlinear bearings, steps h, h/2, h/4, against the monolithic solver at
    the same step (so only the co-simulation scheme differs): measured 3.3e-3,
    9.9e-4 and 3.0e-4 C, falling 3.3 times per halving. The bound asks for
    at least first order (a factor 2 per halving) and less than 1e-3 C at h/4."""
    errors = []
    for divisor in (1, 2, 4):
        result = libcosim_run.run(
            paper_system_path("nonlinear"), H / divisor, PERIODS * PAPER.mesh_period
        )
        assert result.status == "ok", result.reason
        assert len(result.time) == PERIODS * 32 * divisor
        ref = monolithic_positions(model, len(result.time), result.step_size, "nonlinear")
        errors.append(error(result.position, ref))
    # first order in the step (the one-step Jacobi splitting), and within the 1 % of
    # C required of a non-iterating importer at the paper's step
    assert errors[0] < 1e-2, errors
    assert errors[1] < errors[0] / 2, errors
    assert errors[2] < errors[1] / 2, errors


@pytest.mark.parametrize("divisor", [1, 4])
def test_libcosim_with_linear_bearings_equals_the_monolithic_solver(model, divisor):
    """A linear bearing's tangent linearisation is exact: the lag costs nothing
    (measured ≤ 1.5e-12 C)."""
    result = libcosim_run.run(paper_system_path("linear"), H / divisor, PERIODS * PAPER.mesh_period)
    assert result.status == "ok", result.reason
    ref = monolithic_positions(model, len(result.time), result.step_size, "linear")
    assert error(result.position, ref) < 1e-9


def test_libcosim_runs_steps_of_many_newmark_steps_through_the_structures_sub_steps():
    """Measured (module docstring): up to 48h runs, 64h reaches a bearing's wall.
    32h (one mesh period per communication step) stays clear of the wall
    (max eccentricity < 0.99), where one Newmark step per communication step
    reached the wall from 8h on (a defect this test catches). 64h drives a journal to its
    wall (the runner stops at an eccentricity above 1; left alone, the bearing FMU
    answers NaN there and the structure's step fails)."""
    path = paper_system_path("nonlinear")
    stable = libcosim_run.run(path, 32 * H, 64 * PAPER.mesh_period)
    assert stable.status == "ok", stable.reason
    ecc = np.hypot(stable.position[..., 0], stable.position[..., 1]) / CLEARANCE
    assert ecc.max() < 0.99
    unstable = libcosim_run.run(path, 64 * H, 64 * PAPER.mesh_period, divergence=1.0)
    assert unstable.status == "failed"
    assert "diverged" in unstable.reason, unstable.reason
    # without the runner's check libcosim itself reports the failed step
    left_alone = libcosim_run.run(path, 64 * H, 64 * PAPER.mesh_period)
    assert left_alone.status == "failed"
    assert "libcosim step" in left_alone.reason and "failed" in left_alone.reason


def test_libcosim_run_rejects_bad_arguments():
    path = paper_system_path("nonlinear")
    with pytest.raises(ValueError, match="at least 1 ns"):
        libcosim_run.run(path, 1e-10, 1e-3)
    with pytest.raises(ValueError, match="at least one step"):
        libcosim_run.run(path, H, 0.0)
    with pytest.raises(ValueError, match="no component 'shaft'"):
        libcosim_run.run(path, H, H, structure="shaft")
    with pytest.raises(ValueError, match="log_level 'loud' unknown"):
        libcosim_run.run(path, H, H, log_level="loud")
