"""cosim paper: the figures and report.md on a tiny data set."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import saved_figures

import cosim.cli as cli
from cosim.analysis.low_speed import LowSpeedPlan, entry_stiffness_ratio, findings
from cosim.analysis.observations import AGREES, DIFFERS, NO_DATA, PARTLY, measure, verdicts
from cosim.analysis.paper import (
    PaperPlan,
    assess,
    choose_viscosity,
    decisive,
    orbit_counts,
    run_paper,
    write_report,
)
from cosim.physics.structure import SystemParameters
from cosim.sweep import load_sweep

FIGURES = ("fig04", "fig05", "fig05_spectrum", "fig06", "fig07", "fig08", "fig09", "fig10",
           "fig11", "fig12")  # fmt: skip


def tiny_plan() -> PaperPlan:
    low = LowSpeedPlan(speeds=(100.0,), periods=8, damping_ratios=(0.1,), slices=(10,),
                       steps_per_mesh_period=(64,), resolved=64)  # fmt: skip
    return PaperPlan(speeds=(600.0, 700.0), torques=(100.0, 200.0), orbit_speeds=(600.0, 700.0),
                     periods=30, cosim_check=False, label="tiny", study_viscosities=(0.05,),
                     study_speeds=(600.0, 700.0), low_speed=low)  # fmt: skip


@pytest.fixture(scope="module")
def tiny_paper(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("paper")
    run_paper(out, tiny_plan(), workers=2, progress=False)
    return out


def test_report_references_every_figure_and_each_exists(tiny_paper):
    """Every figure the report links is a drawn image (what they draw is checked in
    the rewrite test below, on the figures' data)."""
    import matplotlib.image as mpimg

    text = (tiny_paper / "report.md").read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert links, "no figure in the report"
    for link in links:
        image = mpimg.imread(tiny_paper / link)
        assert image[..., :3].std() > 0.05, link  # not a blank canvas
    for fig in FIGURES:
        assert any(Path(link).stem.startswith(fig) for link in links), fig
    assert "no data" not in text


def test_report_shows_the_verdicts_computed_from_its_own_data(tiny_paper):
    """The observations table is the computation on sweep.csv, not fixed text:
    recomputing the verdicts from the folder's data gives the report's cells."""
    plan = tiny_plan()
    rows = load_sweep(tiny_paper / "sweep.csv")
    found, _, _ = assess(tiny_paper, rows, plan, plan.viscosity, plan.speeds)
    text = (tiny_paper / "report.md").read_text()
    table = [line for line in text.splitlines() if re.match(r"^\| \d+ \| §", line)]
    assert len(table) == len(found) == 14
    shown = {"agrees": "agrees", "partly agrees": "partly", "differs": "**differs**",
             "no data": "no data"}  # fmt: skip
    for line, v in zip(table, found, strict=True):
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        assert cells[3] == shown[v.verdict], (line, v.verdict)
    stored = json.loads((tiny_paper / "report.json").read_text())["verdicts"]
    assert [d["verdict"] for d in stored] == [v.verdict for v in found]
    # 2 speeds x (2 torques + 2 more unbalances) x 2 models, at each of 2 viscosities
    assert len(rows) == 2 * 4 * 2 * 2
    assert {r["viscosity"] for r in rows} == {0.02, 0.05}


def _table_after(text: str, heading: str) -> list[list[str]]:
    """The cells of the first markdown table after ``heading`` (header row included)."""
    lines = text[text.index(heading) :].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        if not line.startswith("|---"):
            rows.append([c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]])
    return rows


def test_viscosity_study_scores_each_viscosity_on_its_own_rows(tiny_paper):
    """Each viscosity's column is the observations' verdicts recomputed here on that
    viscosity's rows only (``assess`` over the study speeds), its score the sum
    agrees 1 / partly 0.5, the best the highest score, and the static ε row the
    bearing calculator's at that viscosity. Catches verdicts measured on the rows of
    every viscosity at once (or of the figures' one), a column under the wrong
    viscosity, a best that is not the top score, or the ε of another viscosity."""
    from cosim.physics.bearing import static_equilibrium
    from cosim.physics.structure import with_viscosity

    plan = tiny_plan()
    text = (tiny_paper / "report.md").read_text()
    table = _table_after(text, "## Viscosity study")
    assert table[0] == ["observation", "μ = 0.02 Pa·s", "μ = 0.05 Pa·s"]
    study = json.loads((tiny_paper / "report.json").read_text())["viscosity_study"]
    rows = load_sweep(tiny_paper / "sweep.csv")
    shown = {AGREES: "agrees", PARTLY: "partly", DIFFERS: "**differs**"}
    scores = {}
    for column, mu in ((1, 0.02), (2, 0.05)):
        own = [r for r in rows if r["viscosity"] == mu]
        found, _, _ = assess(tiny_paper, own, plan, mu, plan.study_speeds)
        cells = [row[column] for row in table if row[0].endswith(")") and "§" in row[0]]
        assert cells == [shown.get(v.verdict, v.verdict) for v in found], mu
        scores[mu] = sum({AGREES: 1.0, PARTLY: 0.5}.get(v.verdict, 0.0) for v in found)
        assert study["viscosities"][f"{mu:g}"]["score"] == scores[mu]
        (score_row,) = [row for row in table if row[0] == "**score**"]
        assert score_row[column].startswith(f"**{scores[mu]:g}** of ")
        # static ε of bearings 1 and 3 at 700 rad/s: the calculator under half C/r_b1
        p = with_viscosity(SystemParameters(), mu)
        load = 0.5 * p.torque / p.gear.base_radius_pinion
        eps = [static_equilibrium(p.bearings[b], (0.0, -load), p.bearing_speed(b)).eps
               for b in (0, 2)]  # fmt: skip
        assert study["viscosities"][f"{mu:g}"]["static_eps_ref"] == pytest.approx(eps, rel=1e-9)
        (eps_row,) = [row for row in table if row[0].startswith("static ε, bearings 1 / 3 at 700")]
        assert eps_row[column] == f"{eps[0]:.3f} / {eps[1]:.3f}"
    top = max(scores.values())
    assert study["best"] == sorted(mu for mu, sc in scores.items() if sc == top)
    assert study["decisive"] == decisive(study["best"], study["best_on_halves"])


def test_low_speed_section_shows_the_r_of_its_sweeps(tiny_paper):
    """The section's table holds, per variant (in the plan's order) and speed, the
    dynamic_factor of that variant's low_speed/<variant>/sweep.csv: catches a table
    of another variant's or the figures' sweep, or R of a failed run shown."""
    from cosim.analysis.low_speed import _base

    plan = tiny_plan().low_speed
    text = (tiny_paper / "report.md").read_text()
    table = _table_after(text, "## What drives R at low speed")
    assert table[0] == ["variant", "100 rad/s", "failed"]
    variants = plan.variants(_base(0.02))
    assert list(variants) == ["baseline", "dt64", "zeta0.1_dt64", "slices10_dt64", "relief",
                              "relief_dt64"]  # fmt: skip
    assert len(table) == 1 + len(variants)
    for row, (name, (description, _)) in zip(table[1:], variants.items(), strict=True):
        (sweep,) = load_sweep(tiny_paper / "low_speed" / name / "sweep.csv")
        assert sweep["status"] == "ok" and sweep["speed"] == 100.0, name
        assert row == [description, f"{sweep['dynamic_factor']:.3f}", "0"], name


def test_report_is_rewritten_from_the_data_without_running_again(tiny_paper, monkeypatch):
    """write_report redraws a deleted figure from the stored data, with every way of
    running a point made to fail and the stored data's bytes and times unchanged;
    the figures draw those data: Fig. 6 R of the rows per torque and model, Fig. 4
    the reference run's orbit of bearing 1 (µm), Fig. 11 the stored traces."""
    import os

    from cosim.io.results import read_results
    from cosim.sweep import load_trace

    def refuse(*args, **kwargs):
        raise AssertionError("write_report ran a simulation")

    for target in ("cosim.analysis.paper.run_sweep", "cosim.sweep.run_sweep",
                   "cosim.sweep.run_point", "cosim.monolithic.simulate",
                   "cosim.cosimulation.simulate", "cosim.analysis.low_speed.run_low_speed",
                   "cosim.analysis.low_speed.run_sweep"):  # fmt: skip
        monkeypatch.setattr(target, refuse)
    stored = [tiny_paper / "sweep.csv", *sorted(tiny_paper.glob("low_speed/*/sweep.csv")),
              *sorted(tiny_paper.glob("runs/*/results.csv"))]  # fmt: skip
    before = {p: (p.read_bytes(), os.stat(p).st_mtime_ns) for p in stored}
    figures = saved_figures(monkeypatch)
    (tiny_paper / "fig06.png").unlink()
    write_report(tiny_paper, tiny_plan())
    assert (tiny_paper / "fig06.png").is_file()
    assert {p: (p.read_bytes(), os.stat(p).st_mtime_ns) for p in stored} == before

    plan = tiny_plan()
    rows = load_sweep(tiny_paper / "sweep.csv")
    lines = {ln.get_label(): ln for ln in figures["fig06.png"].axes[0].lines}
    for torque in plan.torques:
        for bearing in ("nonlinear", "linear"):
            expected = sorted(
                (r["speed"], r["dynamic_factor"]) for r in rows
                if r["torque"] == torque and r["bearing"] == bearing and r["unbalance"] == 0.5e-3
                and r["viscosity"] == plan.viscosity and r["engine"] == "monolithic"
            )  # fmt: skip
            line = lines[f"C = {torque:g} N·m, {bearing}"]
            np.testing.assert_allclose(line.get_xydata(), expected, rtol=1e-12)
    ref = read_results(tiny_paper / "runs" / plan.reference("nonlinear").label() / "results.csv")
    whole = figures["fig04_orbit_b1.png"].axes[0].lines[1].get_xydata()
    np.testing.assert_allclose(whole, np.column_stack([ref["b1_x"], ref["b1_y"]]) * 1e6,
                               rtol=1e-12)  # fmt: skip
    orbits = figures["fig11_orbits_u0.5mm.png"].axes[0]  # bearing 1, non-linear
    traced = sorted((r for r in rows if r["trace"] and r["bearing"] == "nonlinear"
                     and r["torque"] == 200.0 and r["unbalance"] == 0.5e-3),
                    key=lambda r: r["speed"])  # fmt: skip
    assert [r["speed"] for r in traced] == [600.0, 700.0]
    for line, r in zip(orbits.lines[1:], traced, strict=True):
        trace = load_trace(tiny_paper, r)
        np.testing.assert_allclose(line.get_xydata(),
                                   np.column_stack([trace["b1_x"], trace["b1_y"]]) * 1e6,
                                   rtol=1e-12)  # fmt: skip


def test_orbit_counts_on_a_synthetic_orbit():
    params = SystemParameters()
    spr = params.steps_per_mesh_period * params.gear.teeth_pinion
    n = 5 * spr + 1
    phase = 2 * np.pi * np.arange(n) / spr  # 5 pinion revolutions
    z1 = params.gear.teeth_pinion
    data = {"b1_x": 40e-6 * np.cos(phase) + 1e-6 * np.cos(z1 * phase),
            "b1_y": -120e-6 + 10e-6 * np.sin(phase) + 1e-6 * np.sin(z1 * phase)}  # fmt: skip
    dt = params.time_step
    data["b1_vx"], data["b1_vy"] = np.gradient(data["b1_x"], dt), np.gradient(data["b1_y"], dt)
    counts = orbit_counts(data, params)
    assert counts["loops"] == pytest.approx(5.0, abs=0.01)
    assert counts["oscillations"] == z1 and counts["oscillations_x"] == z1
    assert counts["dominant_order"] == z1
    assert counts["mesh_wiggle_um"] == pytest.approx(2.0, rel=0.01)


def test_paper_cli_help_names_quick_and_the_viscosity_study(capsys):
    with pytest.raises(SystemExit):
        cli.main(["paper", "--help"])
    out = capsys.readouterr().out
    assert "--quick" in out and "--viscosity" in out


def test_paper_viscosity_study_with_the_fmu_engine_is_a_clear_error(tmp_path, capsys):
    argv = ["paper", "--out", str(tmp_path), "--engine", "cosim", "--viscosity", "0.05"]
    assert cli.main(argv) == 2
    assert "--viscosity needs --engine monolithic" in capsys.readouterr().err
    assert not (tmp_path / "sweep.csv").exists()


def test_report_numbers_are_the_reference_runs_physics(tiny_paper):
    """The orbit figures of the report follow from the kinematics, not from fixed text:
    z1 = 26 mesh oscillations per pinion revolution at 700 rad/s."""
    ref = json.loads((tiny_paper / "report.json").read_text())["reference"]
    assert ref["revolutions"] == pytest.approx(30 / 26)
    assert ref["oscillations"] == 26
    assert ref["dominant_order"] == 26
    assert ref["f_mesh"] == pytest.approx(700 * 26 / (2 * np.pi), rel=1e-9)
    assert ref["f_rev"] == pytest.approx(700 / (2 * np.pi), rel=1e-12)  # exactly speed/2π
    text = (tiny_paper / "report.md").read_text()
    assert (
        f"**{ref['oscillations']}\noscillations**" in text
        or f"**{ref['oscillations']} oscillations**" in text
    )


# ------------------------------------------------ verdicts on constructed data, both ways

SPEEDS = tuple(float(s) for s in range(100, 1201, 100))
TORQUES = (100.0, 200.0, 300.0)
UNBALANCES = (0.0, 0.5e-3, 1.0e-3)


def constructed_rows(
    r_gap=0.01,
    r_torque_slope=-0.1,
    b1_gap=lambda s, t, u: 0.02,
    b3_gap=lambda s, t, u: 0.02,
    eps_linear=0.9,
    r_unbalance_slope=0.0,
    peak_speed=800.0,
):
    """Sweep rows with known answers: R_nl = 1.5 + a bump at ``peak_speed``, falling with
    torque by ``r_torque_slope`` per 100 N·m; R_lin = R_nl (1 + r_gap); p2p_lin =
    p2p_nl (1 + gap(speed, torque, unbalance)) for bearings 1 and 3."""
    rows = []
    cases = [(t, 0.5e-3) for t in TORQUES] + [(200.0, u) for u in UNBALANCES if u != 0.5e-3]
    for t, u in cases:
        for s in SPEEDS:
            r_nl = (1.5 + np.exp(-(((s - peak_speed) / 60) ** 2)) + r_torque_slope * t / 100
                    + r_unbalance_slope * (u - 0.5e-3) / 0.5e-3)  # fmt: skip
            for bearing in ("nonlinear", "linear"):
                lin = bearing == "linear"
                row = {"speed": s, "torque": t, "unbalance": u, "bearing": bearing,
                       "engine": "monolithic", "viscosity": 0.02, "status": "ok",
                       "dynamic_factor": r_nl * (1 + r_gap) if lin else r_nl}  # fmt: skip
                for b, gap in ((1, b1_gap), (3, b3_gap)):
                    p2p = 1000.0 + s
                    row[f"bearing_force_p2p_gear_rev_{b}"] = (
                        p2p * (1 + gap(s, t, u)) if lin else p2p
                    )
                for b in range(1, 5):
                    row[f"eps_max_{b}"] = eps_linear if lin else 0.9
                rows.append(row)
    return rows


def verdict_of(rows, key, reference=None, mode=None):
    obs = measure(rows, SPEEDS, TORQUES, UNBALANCES, 200.0, 0.5e-3, "monolithic", 0.02)
    found = {v.key: v for v in verdicts(obs, TORQUES, UNBALANCES, reference, mode)}
    return found[key].verdict


@pytest.mark.parametrize(("gap", "expected"), [(0.01, AGREES), (0.10, PARTLY), (0.30, DIFFERS)])
def test_linear_vs_nonlinear_tooth_load_verdict_follows_the_gap(gap, expected):
    # defect caught: a verdict that is not computed from the gap (fixed text)
    assert verdict_of(constructed_rows(r_gap=gap), "R_close") == expected
    assert verdict_of(constructed_rows(r_gap=gap), "R_close_unbalance") == expected


@pytest.mark.parametrize(("slope", "expected"), [(-0.1, AGREES), (0.1, DIFFERS)])
def test_amplification_falling_with_torque_is_detected_both_ways(slope, expected):
    assert verdict_of(constructed_rows(r_torque_slope=slope), "R_torque") == expected


def test_gear_shaft_divergence_with_speed_load_and_unbalance_both_ways():
    grows = constructed_rows(
        b1_gap=lambda s, t, u: 0.01 + 1e-5 * t,
        b3_gap=lambda s, t, u: (0.3 if s > 650 else 0.05) * t / 200 * (1 + 1000 * u),
    )
    for key in ("b3_speed", "b3_load", "b3_vs_b1", "b3_unbalance", "b1_close", "b1_load"):
        assert verdict_of(grows, key) == AGREES, key
    flat = constructed_rows(b1_gap=lambda s, t, u: 0.3 - 1e-4 * t,
                            b3_gap=lambda s, t, u: 0.02 * (2 - 1000 * u) / t)  # fmt: skip
    for key in ("b3_speed", "b3_load", "b3_vs_b1", "b3_unbalance", "b1_close", "b1_load"):
        assert verdict_of(flat, key) == DIFFERS, key


@pytest.mark.parametrize(("eps", "expected"), [(0.95, AGREES), (1.2, DIFFERS)])
def test_linear_orbits_beyond_the_clearance_are_counted(eps, expected):
    assert verdict_of(constructed_rows(eps_linear=eps), "orbits_inside") == expected


@pytest.mark.parametrize(("slope", "expected"), [(0.01, AGREES), (0.5, DIFFERS)])
def test_tooth_load_sensitivity_to_unbalance_both_ways(slope, expected):
    assert verdict_of(constructed_rows(r_unbalance_slope=slope), "R_unbalance") == expected


def test_the_r_maximum_is_placed_against_the_mesh_mode_both_ways():
    rows = constructed_rows(peak_speed=800.0)
    at_800 = 800.0 * 26 / (2 * np.pi)  # the mesh mode whose critical speed is 800 rad/s
    assert verdict_of(rows, "R_critical", mode=at_800) == AGREES
    assert verdict_of(rows, "R_critical", mode=at_800 / 2) == DIFFERS
    assert verdict_of(rows, "R_critical") == NO_DATA
    # the report passes the damped tooth mode (tests/test_tooth_mode.py): same rule,
    # and the evidence says which mode it is and why not the undamped one
    from cosim.analysis.observations import ToothMode

    tooth = ToothMode(800.0, at_800, 0.09, 0.53, at_800 * 0.8)
    assert verdict_of(rows, "R_critical", mode=tooth) == AGREES
    obs = measure(rows, SPEEDS, TORQUES, UNBALANCES, 200.0, 0.5e-3, "monolithic", 0.02)
    found = {v.key: v for v in verdicts(obs, TORQUES, UNBALANCES, None, tooth)}
    assert f"undamped {at_800 * 0.8:.0f} Hz" in found["R_critical"].evidence
    assert f"ζ = {0.09:.3f}" in found["R_critical"].evidence


@pytest.mark.parametrize(("mesh", "expected"), [(300.0, AGREES), (1300.0, DIFFERS)])
def test_once_per_revolution_dominance_of_the_bearing_force_both_ways(mesh, expected):
    ref = {"loops": 9.9, "revolutions": 9.85, "dominant_order": 26, "amp_rev": 1000.0,
           "amp_mesh": mesh}  # fmt: skip
    assert verdict_of(constructed_rows(), "spectrum", reference=ref) == expected
    assert verdict_of(constructed_rows(), "orbit", reference=ref) == AGREES
    ref.update(loops=3.0, dominant_order=52)
    assert verdict_of(constructed_rows(), "orbit", reference=ref) == DIFFERS


def test_failed_points_leave_no_data_rather_than_a_verdict():
    rows = constructed_rows()
    for r in rows:
        if r["torque"] == 300.0:
            r["status"] = "failed"
    assert verdict_of(rows, "R_close") == NO_DATA
    assert verdict_of(rows, "R_torque") == NO_DATA


def test_the_viscosity_with_the_best_score_is_chosen_and_ties_are_kept():
    assert choose_viscosity({0.01: (5.0, 14), 0.02: (7.5, 14), 0.05: (6.0, 14)}) == [0.02]
    assert choose_viscosity({0.02: (7.5, 14), 0.05: (7.5, 14)}) == [0.02, 0.05]


def test_a_viscosity_choice_is_decisive_only_if_it_also_wins_on_both_half_grids():
    assert decisive([0.05], [[0.05], [0.03, 0.05]])
    assert not decisive([0.05], [[0.05], [0.1]])  # the other half prefers another
    assert not decisive([0.02, 0.05], [[0.02, 0.05], [0.02, 0.05]])  # a tie decides nothing


def low_speed_data(plan, relief, unmodified, dt_factor):
    """Constructed R per variant: unmodified teeth give ``unmodified`` at the finest
    step and ``unmodified * dt_factor`` at the others; relief gives ``relief``."""
    from cosim.analysis.low_speed import _base

    data, finest = {}, f"dt{max(plan.steps_per_mesh_period)}"
    for name in plan.variants(_base(0.02)):
        if name.startswith("relief"):
            value = relief
        elif name in (finest, f"dt{plan.resolved}") or name.endswith(f"_dt{plan.resolved}"):
            value = unmodified  # the resolved steps, damping and slices variants
        else:
            value = unmodified * dt_factor
        data[name] = {"description": name, "R": {s: value for s in plan.speeds}, "failed": 0}
    return data


def test_low_speed_findings_name_the_entry_shock_only_when_the_data_show_it():
    plan = LowSpeedPlan()
    shock = findings(low_speed_data(plan, 1.01, 2.1, 0.7), plan, entry_ratio=2.0)
    assert shock["quasi_static"] and shock["entry_shock"] and shock["dt_drives"]
    assert not shock["zeta_drives"] and not shock["slices_drives"]
    no_qs = findings(low_speed_data(plan, 1.6, 2.1, 1.0), plan, entry_ratio=2.0)
    assert not no_qs["quasi_static"] and not no_qs["entry_shock"] and not no_qs["dt_drives"]
    other = findings(low_speed_data(plan, 1.0, 3.5, 1.0), plan, entry_ratio=2.0)
    assert other["quasi_static"] and not other["entry_shock"]


def test_entry_stiffness_ratio_of_a_spur_pair_with_contact_ratio_between_one_and_two():
    """Closed form: one pair in single contact, two in double contact, equal
    stiffness per unit length — the jump at entry is exactly 2."""
    assert entry_stiffness_ratio(SystemParameters()) == pytest.approx(2.0, rel=1e-12)


def test_report_compares_journal_and_rolling_bearings_from_its_own_runs(tiny_paper):
    """Issue 23: the section is there, at the plan's reference point, its R is each
    run's summary R, and its b1 force at f_mesh is the amplitude at z1 Ω_ref / 2π of
    that run's (b1_Fx, b1_Fy) columns over the last half of the run (15 of 30 mesh
    periods), computed here from results.csv."""
    from cosim.analysis.spectra import line_amplitude
    from cosim.io.results import read_results

    plan = tiny_plan()
    text = (tiny_paper / "report.md").read_text()
    assert "## Journal bearings against rolling bearings" in text
    assert f"The paper's case ({plan.speed_ref:g} rad/s, {plan.torque_ref:g} N·m" in text
    numbers = json.loads((tiny_paper / "report.json").read_text())["rolling_bearings"]
    f_mesh = 26 * plan.speed_ref / (2 * np.pi)
    for variant in ("journal", "ball", "roller"):
        run = tiny_paper / "rolling" / variant
        summary = json.loads((run / "summary.json").read_text())
        assert summary["periods"] == plan.periods
        assert f"| {variant} | {summary['dynamic_factor']:.3f} | b1 |" in text
        res = read_results(run / "results.csv")
        n = (plan.periods // 2) * 32  # the file's 32 steps per mesh period
        force = np.column_stack([res["b1_Fx"][-n:], res["b1_Fy"][-n:]])
        b1 = float(np.linalg.norm(line_amplitude(res["time"][-n:], force, f_mesh)))
        assert numbers[variant]["mesh"][0] == pytest.approx(b1, rel=1e-9), variant
        assert f"| b1 | {summary['bearing_force_p2p'][0]:.0f} | {b1:.1f} |" in text
