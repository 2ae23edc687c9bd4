"""The gear–shaft system on finite-length bearings: the compiled step against the
callback path, the static state against the direct Reynolds solve and the mesh
force, the short-bearing limit of whole runs, the L/D variant, the monolithic
engine and ``cosim run --bearing finite``.

References not written by this code: the direct Reynolds solve (the table's
reference), the mesh force C/r_b1 of rigid-body statics, the short-bearing
closed form as L/D → 0 (at the rate O((L/D)²) of the film force), Raimondi &
Boyd's table (in the calculator's tests, test_cli_bearing.py).
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import (
    assert_same_steps,
    compiled_steps,
    plain_python_steps,
    rel,
    step_error_messages,
)

from cosim.cli import main
from cosim.errors import BearingContactError, InputError
from cosim.io.results import read_results
from cosim.monolithic import simulate
from cosim.physics._jit import HAVE_NUMBA
from cosim.physics.bearing import static_equilibrium
from cosim.physics.dynamics import StructureStepper
from cosim.physics.finite_bearing import finite_film_force_direct, finite_static_equilibrium
from cosim.physics.finite_bearing_table import finite_film_force
from cosim.physics.structure import (
    FiniteFilmBearings,
    GearShaftModel,
    SystemParameters,
    l_over_d_variant,
)

PAPER = SystemParameters()
FINITE = PAPER.with_(film_model="finite")


@pytest.fixture(scope="module")
def model():
    return GearShaftModel(FINITE)


class TableByBearing:
    """The finite film through the table's public, per-bearing Python API: no
    kernel_form, so the stepper takes its generic callback path."""

    def __init__(self, params: SystemParameters) -> None:
        self.params = params

    def evaluate(self, q, qdot, t):
        films = [
            finite_film_force(b, *q[i], *qdot[i], self.params.bearing_speed(i))
            for i, b in enumerate(self.params.bearings)
        ]
        return (
            np.array([f.force for f in films]),
            np.array([f.K for f in films]),
            np.array([f.C for f in films]),
        )


def run_stepper(model, bearings, steps, use_kernel=True):
    stepper = StructureStepper(model)
    stepper.use_kernel = use_kernel
    outputs = [stepper.start(bearings)] + [stepper.step(bearings) for _ in range(steps)]
    return stepper.state, outputs


# --------------------------------------------------------------------------
# the compiled step
# --------------------------------------------------------------------------


def test_finite_film_bearings_evaluate_what_the_table_gives_each_bearing(model):
    # Catches a bearing given another's table, clearance or speed in the stacked
    # kernel arrays (the gear bearings turn the other way, at 26/157 of the speed),
    # or the force and pressure scales swapped.
    rng = np.random.default_rng(4)
    clearances = np.array([b.clearance for b in FINITE.bearings])[:, None]
    bearings = model.nonlinear_bearings
    assert isinstance(bearings, FiniteFilmBearings)
    for _ in range(5):
        q = rng.uniform(-0.6, 0.6, (4, 2)) * clearances
        qdot = rng.normal(size=(4, 2)) * 1e-3
        f, k, c = bearings.evaluate(q, qdot, 0.0)
        f_ref, k_ref, c_ref = TableByBearing(FINITE).evaluate(q, qdot, 0.0)
        assert np.array_equal(f, f_ref) and np.array_equal(k, k_ref) and np.array_equal(c, c_ref)


def test_compiled_finite_step_equals_the_callback_path(model):
    # The compiled step (one kernel around the table kernel) and the generic
    # callback path with the table called bearing by bearing from Python: the same
    # numbers to round-off. Catches a compiled force that is not the table's, a
    # Newton step using other tangents than the force's, a kernel kind routed to
    # the short bearing.
    assert_same_steps(
        run_stepper(model, model.nonlinear_bearings, 96),
        run_stepper(model, TableByBearing(FINITE), 96, use_kernel=False),
    )


def test_compiled_finite_step_raises_the_tables_error_beyond_its_range(model):
    # Clearances shrunk so that the journals' static positions sit at ε = 0.995:
    # beyond the table (0.99) but inside the wall. Both paths stop with the table's
    # message naming the bearing (not the wall's, not an AssertionError), and the
    # state is kept.
    p = FINITE
    tight = []
    for b, bearing in enumerate(p.bearings):
        e = float(np.hypot(*model.static.x[model.bearing_dofs[b]]))
        tight.append(replace(bearing, clearance=e / 0.995))
    bearings = FiniteFilmBearings(tight, [p.bearing_speed(b) for b in range(4)])
    messages = step_error_messages(model, bearings, BearingContactError)
    assert messages[0] == messages[1]
    assert messages[0].startswith("bearing ") and "beyond the finite-bearing table" in messages[0]


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed: nothing to compare")
def test_plain_python_finite_step_gives_the_compiled_steps(model):
    # Catches numba-only behaviour in the stacked-table kernel (the table index, the
    # sliced table), which the in-process comparison above cannot see.
    plain = plain_python_steps('film_model="finite"', steps=8, timeout=900)
    assert plain["numba"] is False
    out = compiled_steps(model, 8)
    assert out.iterations == plain["it"]
    assert np.allclose(out.position, plain["x"], rtol=1e-12, atol=0)


# --------------------------------------------------------------------------
# statics
# --------------------------------------------------------------------------


def test_static_state_on_finite_bearings_balances_the_mesh_force(model):
    # At the static state the film forces at the journals' static positions,
    # computed by the direct Reynolds solve (not the table the state was found
    # with), carry the mesh force C / r_b1 along the line of action: each shaft's
    # pair of bearings sums to it (0.5 %: the table's error against the direct
    # solve). The short bearing at the same positions does not (its ε for that load
    # is 0.916, not 0.928): catches statics solved with the short bearing.
    st = model.static
    p = model.params
    mesh = p.torque / st.pair.base_radius_pinion
    aw = st.pair.operating_pressure_angle
    chi = st.centre_line_angle
    n = np.array([math.sin(aw), math.cos(aw)])
    n = np.array([[math.cos(chi), -math.sin(chi)], [math.sin(chi), math.cos(chi)]]) @ n
    direct, short = [], []
    for b in range(4):
        dofs = model.bearing_dofs[b]
        x, y = st.x[dofs]
        direct.append(finite_film_force_direct(p.bearings[b], x, y, 0, 0, p.bearing_speed(b)))
        short.append(static_equilibrium(p.bearings[b], -direct[-1].force, p.bearing_speed(b)).eps)
    for pair, sign in (((0, 1), 1.0), ((2, 3), -1.0)):
        carried = direct[pair[0]].force + direct[pair[1]].force
        assert rel(carried, sign * mesh * n) < 5e-3, (pair, carried, sign * mesh * n)
    for b in range(4):
        assert direct[b].eps == pytest.approx(st.bearing_static[b].eps, abs=1e-6)
        assert direct[b].eps - short[b] > 0.008  # the short bearing would sit higher


def test_static_eccentricity_matches_the_direct_solves_equilibrium(model):
    # The structure's bearing statics against the direct solve's own equilibrium
    # under the same loads: ε within 1e-3, attitude within 2e-3 rad.
    p = model.params
    for b in (0, 2):
        ref = finite_static_equilibrium(
            p.bearings[b], model.static.loads[b], p.bearing_speed(b), model="direct"
        )
        got = model.static.bearing_static[b]
        assert got.eps == pytest.approx(ref.eps, abs=1e-3)
        assert got.attitude_angle == pytest.approx(ref.attitude_angle, abs=2e-3)


def test_linear_bearings_of_the_finite_model_carry_its_static_coefficients(model):
    # The 8-coefficient variant built from the finite bearing: its K and C equal
    # the direct solve's tangents at the static point (table error: measured
    # 0.1-0.3 % for K, 0.5-1.3 % for C), and its C is not the short bearing's
    # (5 % apart at this ε): catches linear bearings built from short statics.
    lin = model.linear_bearings
    p = model.params
    for b in (0, 2):
        st = model.static.bearing_static[b]
        ref = finite_film_force_direct(p.bearings[b], st.x0, st.y0, 0.0, 0.0, p.bearing_speed(b))
        short = static_equilibrium(p.bearings[b], model.static.loads[b], p.bearing_speed(b))
        assert rel(lin.k[b], ref.K) < 1e-2
        assert rel(lin.c[b], ref.C) < 3e-2
        assert rel(lin.c[b], short.C) > 3e-2


def test_film_model_must_be_known():
    with pytest.raises(InputError, match="film_model"):
        SystemParameters(film_model="long")


# --------------------------------------------------------------------------
# L/D: the short-bearing limit and the L/D = 0.5 variant
# --------------------------------------------------------------------------


def _orbit_gap(params: SystemParameters, steps: int) -> float:
    """max over the run and the bearings of |q_finite − q_short| / C."""
    runs = []
    for film in ("short", "finite"):
        m = GearShaftModel(params.with_(film_model=film))
        _, out = run_stepper(m, m.nonlinear_bearings, steps)
        runs.append(np.array([o.position for o in out]))
    clearance = np.array([b.clearance for b in params.bearings])[None, :, None]
    return float(np.max(np.abs(runs[1] - runs[0]) / clearance))


def test_finite_run_tends_to_the_short_run_as_l_over_d_tends_to_zero():
    # One pinion revolution at L/D = 0.2 (the paper's) and 0.05 (bearings shortened,
    # the viscosity raised to keep the finite static ε): the finite film force
    # differs from the short one by O((L/D)²) (test_finite_bearing), so the orbits
    # must close in at that rate, a factor 16 here (measured 10.7: pre-asymptotic
    # at ε ≈ 0.93; a first-order approach would give 4). Catches a finite run that
    # ends at another limit (wrong L/D's table, a different static state).
    steps = 26 * 32
    gap_paper = _orbit_gap(PAPER, steps)
    gap_short = _orbit_gap(l_over_d_variant(PAPER, 0.05), steps)
    # the models must differ measurably at the paper's L/D (the finite film carries
    # 3.6 % less at a given ε there), else the ratio below means nothing
    assert gap_paper > 1e-3
    assert gap_paper / gap_short > 7.0, (gap_paper, gap_short)


@pytest.mark.parametrize("adjust", ["viscosity", "clearance"])
def test_l_over_d_variant_keeps_the_static_eccentricity(adjust):
    # The L/D = 0.5 bearings carry the paper's loads at the paper's finite-bearing ε,
    # checked with the direct Reynolds solve (table error 1e-3 in ε), while the
    # short-bearing theory on the same bearings overestimates the load capacity
    # (its ε is 0.05 lower): catches a scaling law applied the wrong way (μ·W/F
    # inverted, C² instead of C).
    variant = l_over_d_variant(PAPER, 0.5, adjust)
    base = GearShaftModel(FINITE)
    for b in (0, 2):
        new, old = variant.bearings[b], PAPER.bearings[b]
        assert new.length == pytest.approx(0.5 * new.diameter, rel=1e-15)
        assert new.diameter == old.diameter
        changed = {"viscosity": new.viscosity != old.viscosity,
                   "clearance": new.clearance != old.clearance}  # fmt: skip
        assert changed == {k: k == adjust for k in changed}
        load, omega = base.static.loads[b], PAPER.bearing_speed(b)
        ref = finite_static_equilibrium(new, load, omega, model="direct")
        assert ref.eps == pytest.approx(base.static.bearing_static[b].eps, abs=1e-3)
        assert static_equilibrium(new, load, omega).eps < ref.eps - 0.03


def test_l_over_d_variant_rejects_bad_input():
    with pytest.raises(InputError, match="adjust"):
        l_over_d_variant(PAPER, 0.5, "length")
    with pytest.raises(InputError, match="l_over_d"):
        l_over_d_variant(PAPER, -1.0)


# --------------------------------------------------------------------------
# the monolithic engine and the command line
# --------------------------------------------------------------------------


def test_monolithic_finite_run_equals_the_callback_path_run(tmp_path, model):
    # monolithic.simulate(bearing="finite") writes what the generic callback path
    # with the table called from Python integrates (to the CSV's 12 digits):
    # catches an engine that runs the short bearing, or another static start.
    steps = 4 * 32
    summary = simulate(PAPER, tmp_path, bearing="finite", periods=4)
    assert summary["bearing"] == "finite" and summary["film_model"] == "finite"
    data = read_results(tmp_path / "results.csv")
    _, ref = run_stepper(model, TableByBearing(FINITE), steps, use_kernel=False)
    for b in range(4):
        for i, q in enumerate("xy"):
            got = data[f"b{b + 1}_{q}"]
            want = np.array([o.position[b, i] for o in ref])
            assert np.allclose(got, want, rtol=1e-11, atol=1e-11 * 150e-6)
            want_f = np.array([o.bearing_force[b, i] for o in ref])
            assert np.allclose(data[f"b{b + 1}_F{q}"], want_f, rtol=1e-10, atol=1e-8)
    assert np.allclose(data["mesh_force"], [o.mesh_force for o in ref], rtol=1e-11)


@functools.cache
def _static_eps(film: str) -> tuple[float, ...]:
    """Static ε of the four bearings under the lever-rule loads of the paper's
    model: the direct Reynolds solve for "finite" (not the table the runs use),
    the short bearing's closed form for "short"."""
    loads = GearShaftModel(FINITE).static.loads
    out = []
    for b in range(4):
        bearing, load, speed = PAPER.bearings[b], tuple(loads[b]), PAPER.bearing_speed(b)
        if film == "finite":
            out.append(finite_static_equilibrium(bearing, load, speed, model="direct").eps)
        else:
            out.append(static_equilibrium(bearing, load, speed).eps)
    return tuple(out)


def test_cli_run_monolithic_finite_summary_is_the_runs(tmp_path, capsys):
    # The summary's eps_max is the run's (recomputed from results.csv), the run starts
    # at the finite static ε of the direct solve (to the table's 1e-3) and moves out
    # from there: catches a --bearing finite that runs the short bearing (its static
    # ε is 1.2e-2 lower) or a recorder that keeps the start.
    out = tmp_path / "run"
    code = main(["run", "--engine", "monolithic", "--bearing", "finite", "--periods", "4",
                 "--out", str(out), "--json"])  # fmt: skip
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["bearing"] == "finite" and summary["engine"] == "monolithic"
    data = read_results(out / "results.csv")
    for b, clearance in enumerate((150e-6, 150e-6, 110e-6, 110e-6)):
        eps = np.hypot(data[f"b{b + 1}_x"], data[f"b{b + 1}_y"]) / clearance
        assert summary["eps_max"][b] == pytest.approx(eps.max(), rel=1e-9)
        assert eps[0] == pytest.approx(_static_eps("finite")[b], abs=1e-3)
        assert abs(eps[0] - _static_eps("short")[b]) > 5e-3
        assert summary["eps_max"][b] > eps[0]


def test_cli_run_cosim_finite_runs_the_finite_bearing_fmus(tmp_path, capsys):
    # --engine cosim --bearing finite runs paper_finite.ssp (FiniteJournalBearing,
    # structure film_model = 1): its first row is the finite static state (catches the
    # short bearing FMUs or a short-model structure: 0.916 / 0.923).
    out = tmp_path / "run"
    code = main(["run", "--engine", "cosim", "--bearing", "finite", "--periods", "1",
                 "--out", str(out), "--json"])  # fmt: skip
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["bearing"] == "finite" and summary["engine"] == "cosim"
    assert summary["film_model"] == "finite"
    assert summary["system"].endswith("paper_finite.ssp")
    data = read_results(out / "results.csv")
    for b, clearance in enumerate((150e-6, 150e-6, 110e-6, 110e-6)):
        eps0 = math.hypot(data[f"b{b + 1}_x"][0], data[f"b{b + 1}_y"][0]) / clearance
        assert eps0 == pytest.approx(_static_eps("finite")[b], abs=1e-3)
        assert abs(eps0 - _static_eps("short")[b]) > 5e-3
