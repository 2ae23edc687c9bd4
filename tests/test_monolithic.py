"""The monolithic reference solver on the paper's case."""

import json

import numpy as np
import pytest
from helpers import static_eps

from cosim.io.results import read_results, result_columns
from cosim.monolithic import simulate
from cosim.physics.gear import MeshModel, SpurGearPair, ToothDeviations
from cosim.physics.structure import SystemParameters


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    summary = simulate(SystemParameters(), out, bearing="nonlinear", periods=32)
    return out, summary


def test_paper_case_runs_with_orbits_inside_clearance(paper_run):
    out, summary = paper_run
    assert summary["status"] == "ok"
    assert summary["steps"] == 32 * 32  # time steps taken, not rows
    # The unbalance and the mesh move every journal out of its static position (the
    # bearing calculator's ε0) but never through the wall: catches a recorder that
    # keeps the start value, or eps measured against the wrong clearance.
    for b, eps in enumerate(summary["eps_max"]):
        p = SystemParameters()
        static = static_eps(p, b)
        assert static < eps < 1.0, (b, static, eps)
    data = read_results(out / "results.csv")
    for b, clearance in ((1, 150e-6), (2, 150e-6), (3, 110e-6), (4, 110e-6)):
        radius = np.hypot(data[f"b{b}_x"], data[f"b{b}_y"])
        assert np.all(radius < clearance)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["dynamic_factor"] == pytest.approx(summary["dynamic_factor"])


def test_results_csv_has_the_documented_columns_and_one_row_per_step(paper_run):
    out, summary = paper_run
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header == result_columns()
    assert header[:7] == ["time", "b1_x", "b1_y", "b1_vx", "b1_vy", "b1_Fx", "b1_Fy"]
    assert header[-2:] == ["mesh_force", "transmission_error"]
    data = read_results(out / "results.csv")
    assert len(data["time"]) == summary["steps"] + 1  # the t = 0 row, then one per step
    dt = SystemParameters().time_step
    assert np.allclose(np.diff(data["time"]), dt, rtol=1e-9)


def test_bearing_forces_in_results_are_the_film_forces_at_the_recorded_motion(paper_run):
    from cosim.physics.bearing import film_force

    out, _ = paper_run
    data = read_results(out / "results.csv")
    p = SystemParameters()
    for k in (10, 500, len(data["time"]) - 1):
        for b in range(4):
            pre = f"b{b + 1}_"
            s = film_force(
                p.bearings[b], data[pre + "x"][k], data[pre + "y"][k], data[pre + "vx"][k],
                data[pre + "vy"][k], p.bearing_speed(b),
            )  # fmt: skip
            assert s.fx == pytest.approx(data[pre + "Fx"][k], rel=1e-8, abs=1e-6)
            assert s.fy == pytest.approx(data[pre + "Fy"][k], rel=1e-8, abs=1e-6)


def _relieved_light_load(torque, unbalance):
    """Light torque (ε0 ≈ 0.84) and linear tip relief designed for it (the
    quasi-static TE fluctuation nearly vanishes): small journal motions."""
    pair = SpurGearPair()
    load = torque / pair.base_radius_pinion
    relief = load / (MeshModel(pair).k0 * pair.face_width)
    length = pair.path_length - pair.base_pitch
    dev = ToothDeviations(relief, length, relief, length)
    return SystemParameters(torque=torque, unbalance=unbalance, deviations=dev)


def test_dynamic_factor_tends_to_one_at_low_speed_with_tip_relief_designed_for_the_load(
    tmp_path,
):
    """A limit case of R: at 50 rad/s (mesh period 4.8 ms, against the ~0.3 ms of the
    mesh mode) with linear tip relief designed for the torque the mesh is fed no
    load step at tooth entry, so the mesh force follows its quasi-static value: R
    within 5 % of 1, the quasi-static criterion of issue 13's low-speed study
    (``cosim.analysis.low_speed.AT``, written out here; measured there 1.00–1.04
    from 50 to 300 rad/s).
    Unmodified teeth at the same point take the entry shock, the jump of the mesh
    stiffness at tooth entry (exactly 2 for 1 < ε_α < 2), within the study's 15 %.
    Δt = T_mesh/128 resolves the mesh mode (the paper's T/32 does not at low speed);
    no unbalance. Catches the relief not reaching the dynamic mesh (R ≈ 2), R
    normalised by another static force, or a dynamic mesh force that is not the
    teeth's (R far from both limits)."""
    from cosim.analysis.low_speed import entry_stiffness_ratio

    base = SystemParameters(speed=50.0, torque=200.0, unbalance=0.0, steps_per_mesh_period=128)
    relief = ToothDeviations.linear_tip_relief_for(base.gear, base.torque)
    relieved = simulate(base.with_(deviations=relief), tmp_path / "relief", periods=8)
    assert relieved["status"] == "ok"
    assert abs(relieved["dynamic_factor"] - 1.0) <= 0.05, relieved["dynamic_factor"]
    plain = simulate(base, tmp_path / "plain", periods=8)
    ratio = entry_stiffness_ratio(base)
    assert ratio == pytest.approx(2.0, rel=1e-12)
    assert abs(plain["dynamic_factor"] / ratio - 1.0) <= 0.15, plain["dynamic_factor"]


def _linear_vs_nonlinear(params, tmp_path):
    simulate(params, tmp_path / "nl", bearing="nonlinear", periods=32)
    simulate(params, tmp_path / "li", bearing="linear", periods=32)
    a, b = read_results(tmp_path / "nl/results.csv"), read_results(tmp_path / "li/results.csv")
    rel = {}
    for key in ("b1_x", "b1_y", "b3_x", "b3_y"):
        motion = np.max(np.abs(a[key] - a[key][0]))
        assert motion > 5e-8  # the journals do move
        rel[key] = np.max(np.abs(a[key] - b[key])) / motion
    return rel


def test_linear_bearings_are_the_first_order_limit_of_the_nonlinear_ones(tmp_path):
    """Small motions: linear ≈ non-linear, and the gap is second order (it
    doubles, relative to the motion, when the excitation doubles)."""
    small = _linear_vs_nonlinear(_relieved_light_load(50.0, 1e-6), tmp_path / "a")
    double = _linear_vs_nonlinear(_relieved_light_load(50.0, 2e-6), tmp_path / "b")
    assert max(small.values()) < 0.015
    assert 1.6 < double["b1_y"] / small["b1_y"] < 2.4


def test_large_unbalance_makes_linear_and_nonlinear_bearings_differ(paper_run, tmp_path):
    """At the paper's point (ε0 ≈ 0.92, 0.5 mm) the linear model is far off."""
    _, nl = paper_run
    li = simulate(SystemParameters(), tmp_path, bearing="linear", periods=32)
    assert abs(li["eps_max"][0] - nl["eps_max"][0]) > 0.02


def test_unknown_bearing_model_is_rejected(tmp_path):
    from cosim.errors import InputError

    with pytest.raises(InputError, match="bearing model"):
        simulate(SystemParameters(), tmp_path, bearing="magnetic", periods=1)


def test_newton_iterates_beyond_the_bearing_wall_are_damped_so_the_run_goes_on(tmp_path):
    """100 rad/s, 300 N·m: an undamped Newton iterate left the pinion film (eps >= 1)
    at step 198 although the motion itself stays inside (eps_max ≈ 0.976)."""
    params = SystemParameters(speed=100.0, torque=300.0)
    s = simulate(params, tmp_path, periods=8)
    assert s["status"] == "ok"
    # at the wall's edge, but inside: above the static ε0 of the calculator, below 1
    assert all(static_eps(params, b) < e < 1.0 for b, e in enumerate(s["eps_max"]))


def test_run_summary_computed_in_blocks_equals_the_figures_of_the_whole_csv(tmp_path):
    """The recorder digests its rows block by block (512 rows) as it writes them;
    the summary must equal the same figures computed from the whole results.csv."""
    from cosim.io.recorder import RunRecorder

    rng = np.random.default_rng(3)
    steps, window = 1300, 700  # neither a multiple of the block size
    clearances = np.array([150e-6, 150e-6, 110e-6, 110e-6])
    recorder = RunRecorder(tmp_path, steps, window, clearances, static_mesh_force_max=1000.0)
    for k in range(steps + 1):
        q = rng.normal(scale=50e-6, size=(4, 2))
        f = rng.normal(scale=2000.0, size=(4, 2))
        recorder.record(k * 1e-5, q, 0.01 * q, f, 900.0 + rng.normal(scale=100), 1e-6, k % 3)
    s = recorder.summary()
    data = read_results(tmp_path / "results.csv")
    x = np.stack([data[f"b{b}_x"] for b in range(1, 5)], axis=1)
    y = np.stack([data[f"b{b}_y"] for b in range(1, 5)], axis=1)
    norms = np.hypot(*(np.stack([data[f"b{b}_F{a}"] for b in range(1, 5)], axis=1) for a in "xy"))
    last = norms[-window:]
    assert s["steps"] == steps
    assert s["coupling_iterations_mean"] == pytest.approx(
        sum(k % 3 for k in range(steps + 1)) / steps
    )
    assert s["eps_max"] == pytest.approx((np.hypot(x, y) / clearances).max(axis=0), rel=1e-10)
    assert s["bearing_force_p2p"] == pytest.approx(np.ptp(last, axis=0), rel=1e-10)
    assert s["bearing_force_max"] == pytest.approx(last.max(axis=0), rel=1e-10)
    late = data["mesh_force"][steps // 2 :]  # rows numbered above steps // 2 (1-based)
    assert s["dynamic_factor"] == pytest.approx(late.max() / 1000.0, rel=1e-10)
    assert s["coupling_iterations_max"] == 2


def test_a_run_without_rows_or_steps_reports_null_figures_not_zero(tmp_path):
    """A failure before t = 0 has no eps or force to report, and one instant has no
    peak-to-peak: null, where a 0.0 would read as a perfectly quiet bearing."""
    from cosim.io.recorder import RunRecorder

    clearances = np.array([150e-6, 150e-6, 110e-6, 110e-6])
    empty = RunRecorder(tmp_path / "empty", 10, 5, clearances, 1000.0).summary(status="failed")
    assert empty["steps"] == 0
    for key in ("eps_max", "bearing_force_p2p", "bearing_force_max", "coupling_iterations_mean"):
        assert empty[key] is None, key
    assert json.loads((tmp_path / "empty" / "summary.json").read_text())["eps_max"] is None
    start = RunRecorder(tmp_path / "start", 10, 5, clearances, 1000.0)
    q = np.full((4, 2), 30e-6)
    start.record(0.0, q, 0 * q, np.full((4, 2), 100.0), 900.0, 0.0, 0)
    one = start.summary(status="failed")
    assert one["steps"] == 0 and one["bearing_force_p2p"] is None
    assert one["eps_max"] == pytest.approx(np.hypot(30e-6, 30e-6) / clearances)
    assert one["bearing_force_max"] == pytest.approx([np.hypot(100.0, 100.0)] * 4)
