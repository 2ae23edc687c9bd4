"""Sweeps with the finite bearing and the L/D variant: the l_over_d column, the
variant's system, a tiny finite sweep through Dask, the cosim engine on
paper_finite.ssp, and sweep.csv files written before the column existed."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import cosim.cli as cli
from cosim.errors import InputError
from cosim.physics.finite_bearing import finite_static_equilibrium
from cosim.physics.structure import SystemParameters, bearing_loads, l_over_d_variant
from cosim.sweep import (
    CSV_COLUMNS,
    KEY_COLUMNS,
    PAPER_L_OVER_D,
    SweepFile,
    SweepPoint,
    load_sweep,
    point_parameters,
    read_sweep_rows,
    run_sweep,
)

#: DESIGN.md §6's sweep.csv columns and the key columns before the L/D: the contract
#: says extend, never rename
CONTRACT = ["speed", "torque", "unbalance", "bearing", "dynamic_factor",
            *(f"bearing_force_p2p_{b}" for b in range(1, 5)),
            *(f"eps_max_{b}" for b in range(1, 5))]  # fmt: skip
OLD_KEYS = ["speed", "torque", "unbalance", "bearing", "engine", "periods", "viscosity"]


def ocvirk_eps(bearing, load: float, omega: float) -> float:
    """Static ε of a short bearing from its published load-capacity closed form
    (Ocvirk 1952; Hamrock, Fundamentals of Fluid Film Lubrication, short-width
    journal bearing): W = μωRL³/(4C²) · ε/(1−ε²)² · √(16ε² + π²(1−ε²))."""
    r, length, c, mu = bearing.diameter / 2, bearing.length, bearing.clearance, bearing.viscosity

    def residual(e):
        shape = e / (1 - e * e) ** 2 * math.sqrt(16 * e * e + math.pi**2 * (1 - e * e))
        return mu * abs(omega) * r * length**3 / (4 * c * c) * shape - load

    return brentq(residual, 1e-9, 1 - 1e-12)


def test_l_over_d_extends_the_sweep_csv_columns_and_keys():
    """Defects caught: a renamed or dropped contract column; l_over_d not part of a
    point's identity (two L/D would overwrite each other); the paper points' labels
    changed (their runs/ and traces/ of earlier sweeps would no longer be found)."""
    assert all(c in CSV_COLUMNS for c in CONTRACT)
    assert KEY_COLUMNS[: len(OLD_KEYS)] == OLD_KEYS and KEY_COLUMNS[len(OLD_KEYS)] == "l_over_d"
    paper = SweepPoint(700, 200, 0.5e-3, "finite", "monolithic", 8)
    variant = SweepPoint(700, 200, 0.5e-3, "finite", "monolithic", 8, l_over_d=0.5)
    assert paper.l_over_d == PAPER_L_OVER_D == 0.2
    assert paper.key() != variant.key()
    assert dict(zip(KEY_COLUMNS, variant.key(), strict=True))["l_over_d"] == "0.5"
    assert paper.label() == "w700_T200_u0.5mm_finite_monolithic_p8_mu0.02"
    assert variant.label() == paper.label() + "_ld0.5"


def test_the_variant_is_one_system_for_the_whole_sweep():
    """Every point at L/D 0.5 runs the same bearings: L = 0.5 D, the oil of
    l_over_d_variant at the paper's 700 rad/s and 200 N·m whatever the point's speed
    and torque (defect caught: the variant rebuilt at each point's operating point,
    so the oil would change along the speed axis); at the paper's L/D the bearings
    are the base's with the point's viscosity."""
    ref = l_over_d_variant(SystemParameters(), 0.5)
    for speed, torque in ((300.0, 100.0), (1200.0, 300.0)):
        p = point_parameters(SweepPoint(speed, torque, 0.0, "nonlinear", "monolithic", 4,
                                        l_over_d=0.5))  # fmt: skip
        assert (p.speed, p.torque, p.unbalance) == (speed, torque, 0.0)
        assert p.bearings == ref.bearings
        for b in p.bearings:
            assert b.length == pytest.approx(0.5 * b.diameter, rel=1e-12)
    p = point_parameters(SweepPoint(500, 200, 0.0, "finite", "monolithic", 4, viscosity=0.05))
    assert all(b.viscosity == 0.05 for b in p.bearings)
    assert [b.length for b in p.bearings] == [b.length for b in SystemParameters().bearings]


def test_tiny_finite_sweep_through_dask_runs_both_theories_at_both_l_over_d(tmp_path, capsys):
    """``cosim sweep --bearing nonlinear,finite --l-over-d 0.2,0.5`` on two Dask workers.
    Without unbalance, over one mesh period, the journals stay at their static
    equilibrium, so each row's eps_max shows which bearing ran: the short ones at
    the ε of the short bearing's published closed form (Ocvirk) for the system's
    bearings, the finite ones at the finite bearing's static ε, equal at both L/D
    (what the variant's oil is for). Defects caught: the finite model or the variant
    written to sweep.csv but not given to the run."""
    out = tmp_path / "sw"
    argv = ["sweep", "--speeds", "700", "--torques", "200", "--bearing", "nonlinear,finite",
            "--unbalance", "0", "--periods", "1", "--engine", "monolithic", "--l-over-d",
            "0.2,0.5", "--workers", "2", "--out", str(out), "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    assert "4 points, 4 run (0 failed)" in capsys.readouterr().out
    rows = {(r["bearing"], r["l_over_d"]): r for r in load_sweep(out / "sweep.csv")}
    assert set(rows) == {(b, ld) for b in ("nonlinear", "finite") for ld in (0.2, 0.5)}
    assert {r["status"] for r in rows.values()} == {"ok"}
    for ld in (0.2, 0.5):
        params = point_parameters(SweepPoint(700, 200, 0.0, "nonlinear", "monolithic", 1,
                                             l_over_d=ld))  # fmt: skip
        loads = bearing_loads(params, params.gear, 0.0)
        for b in (1, 3):
            bearing, omega = params.bearings[b - 1], params.bearing_speed(b - 1)
            short = ocvirk_eps(bearing, float(np.hypot(*loads[b - 1])), omega)
            finite = finite_static_equilibrium(bearing, loads[b - 1], omega, model="direct").eps
            assert rows[("nonlinear", ld)][f"eps_max_{b}"] == pytest.approx(short, abs=2e-3)
            assert rows[("finite", ld)][f"eps_max_{b}"] == pytest.approx(finite, abs=2e-3)
    # the short theory overestimates the capacity, more so at the larger L/D
    gap = {ld: rows[("finite", ld)]["eps_max_1"] - rows[("nonlinear", ld)]["eps_max_1"]
           for ld in (0.2, 0.5)}  # fmt: skip
    assert 0 < gap[0.2] < gap[0.5]
    assert rows[("finite", 0.5)]["eps_max_1"] == pytest.approx(
        rows[("finite", 0.2)]["eps_max_1"], abs=3e-3
    )
    assert rows[("finite", 0.5)]["trace"].endswith("_ld0.5.npz")
    pngs = {p.name for p in out.glob("*.png")}
    assert {"R_vs_speed_torques_u0mm_ld0.2.png", "R_vs_speed_torques_u0mm_ld0.5.png"} <= pngs


def test_finite_points_through_the_fmus_equal_the_monolithic_ones(tmp_path):
    """The cosim engine runs a finite point through paper_finite.ssp
    (FiniteJournalBearing FMUs driven by fmpy) and gets the monolithic finite run's
    numbers. Defect caught: the sweep running the short-bearing SSP for "finite"."""
    points = [
        SweepPoint(700, 200, 0.5e-3, "finite", engine, 2) for engine in ("cosim", "monolithic")
    ]
    short = SweepPoint(700, 200, 0.5e-3, "nonlinear", "monolithic", 2)
    outcome = run_sweep([*points, short], tmp_path, workers=2, progress=False, traces=False)
    assert outcome.failed == 0
    rows = {(r["bearing"], r["engine"]): r for r in load_sweep(tmp_path / "sweep.csv")}
    fmu, mono = rows[("finite", "cosim")], rows[("finite", "monolithic")]
    for q in ("dynamic_factor", "eps_max_1", "eps_max_3", "bearing_force_p2p_3"):
        assert fmu[q] == pytest.approx(mono[q], rel=1e-5), q
    # and it is not the short bearing's run
    assert abs(mono["eps_max_1"] - rows[("nonlinear", "monolithic")]["eps_max_1"]) > 5e-3


def test_the_fmu_engine_refuses_the_l_over_d_variant_and_bad_values_are_refused(tmp_path, capsys):
    with pytest.raises(InputError, match="monolithic engine"):
        SweepPoint(700, 200, 0.5e-3, "finite", "cosim", 1, l_over_d=0.5)
    SweepPoint(700, 200, 0.5e-3, "finite", "cosim", 1)  # the paper's L/D: paper_finite.ssp
    for bad in (0.0, -0.5, math.nan, 5.0):
        with pytest.raises(InputError, match="l_over_d"):
            SweepPoint(700, 200, 0.5e-3, "finite", "monolithic", 1, l_over_d=bad)
    argv = ["sweep", "--speeds", "700", "--bearing", "finite", "--l-over-d", "0.5",
            "--engine", "cosim", "--out", str(tmp_path / "sw")]  # fmt: skip
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "l_over_d" in err and "monolithic" in err and "Traceback" not in err
    assert not (tmp_path / "sw" / "sweep.csv").exists()


def test_a_sweep_csv_from_before_the_l_over_d_column_is_upgraded_not_refused(tmp_path):
    """An earlier sweep's points ran the paper's bearings: the file gets l_over_d = 0.2,
    keeps every row, and those points are not run again (defects caught: a refused
    folder, an 8-minute paper sweep run twice; a lost row)."""
    path = tmp_path / "sweep.csv"
    old_columns = [c for c in CSV_COLUMNS if c != "l_over_d"]
    point = SweepPoint(700, 200, 0.5e-3, "nonlinear", "monolithic", 4)
    old_key = dict(zip(OLD_KEYS, point.key()[: len(OLD_KEYS)], strict=True))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, old_columns)
        w.writeheader()
        w.writerow({**old_key, "status": "ok", "dynamic_factor": "2.5", "reason": ""})
        w.writerow({**old_key, "speed": "800", "status": "failed", "reason": "wall"})
    # read before any sweep opens it (cosim.analysis.paper.write_report on an old folder)
    assert [r["l_over_d"] for r in load_sweep(path)] == [0.2, 0.2]
    # the rows of given points, found by their keys with the upgraded l_over_d
    assert [r["speed"] for r in load_sweep(path, keys={point.key()})] == [700.0]
    sweep = SweepFile(path)
    assert point.key() in sweep.done
    assert SweepPoint(800, 200, 0.5e-3, "nonlinear", "monolithic", 4).key() in sweep.failed
    with open(path, newline="") as f:
        assert next(csv.reader(f)) == CSV_COLUMNS
    rows = read_sweep_rows(path)
    assert [(r["speed"], r["l_over_d"], r["dynamic_factor"]) for r in rows] == [
        ("700", "0.2", "2.5"), ("800", "0.2", ""),
    ]  # fmt: skip
    assert not list(tmp_path.glob("*.tmp"))
    outcome = run_sweep([point], tmp_path, workers=1, progress=False)
    assert (outcome.ran, outcome.skipped) == (0, 1)


def test_a_static_load_beyond_the_finite_tables_range_is_a_wall_failure_of_that_point():
    """At 100 rad/s and 300 N·m the L/D 0.5 variant's gear-shaft bearings would need
    ε > 0.99 under the finite theory (the short theory, which overestimates the
    capacity, still carries it): the point fails at its static state as a limit of
    the model (failure_kind wall), not as a solver failure, and says why."""
    from cosim.sweep import run_point

    finite = run_point(SweepPoint(100, 300, 0.5e-3, "finite", "monolithic", 1, l_over_d=0.5))
    assert finite["status"] == "failed" and finite["failure_kind"] == "wall"
    assert "cannot carry a load" in finite["reason"] and "0.99" in finite["reason"]
    short = run_point(SweepPoint(100, 300, 0.5e-3, "nonlinear", "monolithic", 1, l_over_d=0.5))
    assert short["status"] == "ok"
