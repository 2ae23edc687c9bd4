"""cosim sweep / cosim run of a system file (issue 19): sweep points are runs of the file,
columns and plots per bearing and mesh named after it, the paper's file sweeps today's
numbers, and --bearing swaps every film bearing in both engines."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from cosim.cli import main
from cosim.io.results import read_results
from cosim.physics.system import parse_system
from cosim.physics.system.description import tomllib
from cosim.sweep import (
    SweepPoint,
    cluster,
    file_grid,
    load_sweep,
    load_trace,
    run_sweep,
)
from cosim.system_runs import dumps_toml, read_data, simulate_file, swap_bearings
from cosim.systems import PAPER

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples/double_reduction/double_reduction.toml"
SPRINGS = ROOT / "tests/reference/double_reduction_springs.toml"
REFERENCE = json.loads((ROOT / "tests/reference/paper_reference.json").read_text())
NAMES = ["in_a", "in_b", "mid_a", "mid_b", "out_a", "out_b"]
C_MIN = 60e-6  # the example's smallest clearance (m)


def figures(row: dict) -> dict[str, float]:
    """A sweep row's figures (the columns computed from the run)."""
    skip = {
        "speed",
        "torque",
        "unbalance",
        "periods",
        "viscosity",
        "l_over_d",
        "unbalance_scale",
        "wall_time_s",
        "coupling_iterations_mean",
        "rejected_steps",
    }
    return {k: v for k, v in row.items() if isinstance(v, float) and k not in skip}


def same_figures(a: dict, b: dict, rel: float) -> None:
    fa, fb = figures(a), figures(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        if math.isnan(fb[k]):
            assert math.isnan(fa[k]), k
        else:
            assert fa[k] == pytest.approx(fb[k], rel=rel, abs=1e-300), k


@pytest.fixture(scope="module")
def client():
    with cluster(workers=1) as c:
        yield c


@pytest.fixture(scope="module")
def example_sweep(client, tmp_path_factory):
    """Two monolithic points and one through the FMUs of the example, 2 periods."""
    out = tmp_path_factory.mktemp("example_sweep")
    points = file_grid(EXAMPLE, [600.0, 900.0], [100.0], engine="monolithic", periods=2)
    points += file_grid(EXAMPLE, [600.0], [100.0], [2.0], engine="monolithic", periods=2)
    points += file_grid(EXAMPLE, [900.0], [100.0], engine="cosim", periods=2)
    outcome = run_sweep(points, out, client=client, progress=False, keep_results=True)
    assert outcome.failed == 0, [r["reason"] for r in load_sweep(out / "sweep.csv")]
    rows = load_sweep(out / "sweep.csv")
    return out, {(r["engine"], r["speed"]): r for r in rows if r["unbalance_scale"] == 1.0}, rows


def test_a_system_file_sweep_equals_runs_of_the_file_at_its_points(example_sweep, tmp_path):
    """Each monolithic point is `cosim run FILE --speed W` (its summary to 1e-12; sweep.csv
    keeps 10 digits), with columns per bearing and per mesh named after the file's; a
    second run skips them."""
    out, rows, every = example_sweep
    header = (out / "sweep.csv").read_text().split("\n", 1)[0].split(",")
    assert [c[len("eps_max_") :] for c in header if c.startswith("eps_max_")] == NAMES
    assert {"dynamic_factor_stage1", "dynamic_factor_stage2", "system"} <= set(header)
    for speed in (600.0, 900.0):
        # one BLAS thread, as the sweep's workers (more threads sum in another order: 1e-12)
        with threadpool_limits(limits=1):
            assert (
                main(
                    [
                        "run",
                        str(EXAMPLE),
                        "--engine",
                        "monolithic",
                        "--speed",
                        str(speed),
                        "--periods",
                        "2",
                        "--out",
                        str(tmp_path / f"w{speed:g}"),
                    ]
                )
                == 0
            )
        run = json.loads((tmp_path / f"w{speed:g}" / "summary.json").read_text())
        row = rows[("monolithic", speed)]
        kept = json.loads((Path(row["run_dir"]) / "summary.json").read_text())
        for key in ("dynamic_factor", "bearing_force_p2p", "bearing_force_max"):
            assert kept[key] == pytest.approx(run[key], rel=1e-12), key
        assert row["dynamic_factor"] == pytest.approx(run["dynamic_factor"], rel=1e-9)
        for mesh, r in run["dynamic_factor_by_mesh"].items():
            assert row[f"dynamic_factor_{mesh}"] == pytest.approx(r, rel=1e-9)
        for name, f in run["by_bearing"].items():
            assert row[f"bearing_force_p2p_{name}"] == pytest.approx(
                f["bearing_force_p2p"], rel=1e-9
            )
            assert row[f"bearing_force_max_{name}"] == pytest.approx(
                f["bearing_force_max"], rel=1e-9
            )
            if f["eps_max"] is None:  # a spring bearing has no clearance
                assert math.isnan(row[f"eps_max_{name}"])
            else:
                assert row[f"eps_max_{name}"] == pytest.approx(f["eps_max"], rel=1e-9)
    # the unbalances scaled: `cosim run FILE --unbalance-scale 2`
    (scaled,) = [r for r in every if r["unbalance_scale"] == 2.0]
    with threadpool_limits(limits=1):
        assert (
            main(
                ["run", str(EXAMPLE), "--engine", "monolithic", "--speed", "600",
                 "--unbalance-scale", "2", "--periods", "2", "--out", str(tmp_path / "x2")]
            )
            == 0
        )  # fmt: skip
    run = json.loads((tmp_path / "x2" / "summary.json").read_text())
    kept = json.loads((Path(scaled["run_dir"]) / "summary.json").read_text())
    assert kept["bearing_force_p2p"] == pytest.approx(run["bearing_force_p2p"], rel=1e-12)
    assert run["unbalance_scale"] == 2.0
    once = json.loads((tmp_path / "w600" / "summary.json").read_text())["bearing_force_p2p"]
    assert kept["bearing_force_p2p"] != pytest.approx(once, rel=1e-3)
    points = file_grid(EXAMPLE, [600.0, 900.0], [100.0], engine="monolithic", periods=2)
    assert run_sweep(points, out, workers=1, progress=False).skipped == 2


def test_a_system_files_ssp_runs_monolithically_as_its_file(example_sweep, tmp_path):
    """`cosim run FILE.ssp --engine monolithic` runs the file its structure FMU carries
    (it was refused with a message about GearShaftStructure ports): the sweep's monolithic
    point of the file at 900 rad/s, to 1e-12."""
    from cosim.system_cosim import system_ssp_path

    _, rows, _ = example_sweep
    with threadpool_limits(limits=1):
        assert (
            main(
                ["run", str(system_ssp_path(EXAMPLE)), "--engine", "monolithic", "--speed",
                 "900", "--periods", "2", "--out", str(tmp_path)]
            )
            == 0
        )  # fmt: skip
    run = json.loads((tmp_path / "summary.json").read_text())
    kept = json.loads((Path(rows[("monolithic", 900.0)]["run_dir"]) / "summary.json").read_text())
    for key in ("dynamic_factor", "bearing_force_p2p", "bearing_force_max"):
        assert run[key] == pytest.approx(kept[key], rel=1e-12), key


def test_a_system_file_sweep_through_its_fmus_equals_the_monolithic_one(example_sweep):
    """The FMU point (Newton coupling) within 1e-6 C of the monolithic one (ε = |q|/C),
    forces to 1e-5 relative; both traces hold every bearing by its name."""
    out, rows, _ = example_sweep
    fmu, mono = rows[("cosim", 900.0)], rows[("monolithic", 900.0)]
    for name in NAMES[:4]:  # the film bearings
        assert abs(fmu[f"eps_max_{name}"] - mono[f"eps_max_{name}"]) < 1e-6, name
    for name in NAMES:
        for q in ("bearing_force_max", "bearing_force_p2p_gear_rev"):
            assert fmu[f"{q}_{name}"] == pytest.approx(mono[f"{q}_{name}"], rel=1e-5), name
    assert fmu["dynamic_factor"] == pytest.approx(mono["dynamic_factor"], rel=1e-6)
    a, b = load_trace(out, fmu), load_trace(out, mono)
    for name in NAMES:
        assert np.max(np.abs(a[f"{name}_x"] - b[f"{name}_x"])) < 1e-6 * C_MIN, name


@pytest.mark.parametrize("speed", [600.0, 1000.0])
def test_the_slow_window_is_one_revolution_of_the_output_shaft_at_the_points_speed(speed):
    """The double reduction's output turns 23/67 · 21/73 times the drive's speed: one of
    its revolutions is 32 · 67 · 73 / 21 steps of a 32-step stage-1 mesh period at any
    drive speed (defect caught: the window taken at the file's 1000 rad/s)."""
    from cosim.physics.system import load_system
    from cosim.sweep import revolution_steps

    h = 2 * math.pi / (speed * 23 * 32)
    steps = revolution_steps(load_system(EXAMPLE), speed, h)
    assert steps["input"] == pytest.approx(23 * 32, rel=1e-12)
    assert steps["output"] == pytest.approx(32 * 67 * 73 / 21, rel=1e-12)


def test_a_system_file_sweep_plots_every_bearing_by_its_name(example_sweep):
    from cosim.analysis.sweep_plots import plot_sweep

    out, _, _ = example_sweep
    names = sorted(p.name for p in plot_sweep(out))
    assert names == sorted(
        [
            "R_vs_speed_cosim.png",
            "R_vs_speed_monolithic.png",
            "forces_vs_speed_cosim.png",
            "forces_vs_speed_monolithic.png",
            "orbits_T100_x1_cosim.png",
            "orbits_T100_x1_monolithic.png",
            "orbits_T100_x2_monolithic.png",
        ]
    )


def test_the_paper_file_sweeps_todays_stored_paper_numbers(client, tmp_path):
    """paper.toml at the paper's point (8 periods, short and linear bearings) gives the
    stored figures of today's code (tests/reference/paper_reference.json) to 1e-9;
    over points of the quick paper grid (100 and 1200 rad/s, the torques 100 and 300,
    m·e 0 and 1 mm as unbalance x 0 and x 2) every figure equals today's paper sweep."""
    points = file_grid(
        PAPER,
        [700.0],
        [200.0],
        bearings=["file", "linear"],
        engine="monolithic",
        periods=REFERENCE["periods"],
    )
    grid_file = [
        SweepPoint(100.0, 100.0, None, "file", "monolithic", 2, None, None, str(PAPER), 0.0),
        SweepPoint(1200.0, 300.0, None, "file", "monolithic", 2, None, None, str(PAPER), 2.0),
    ]
    grid_paper = [
        SweepPoint(100.0, 100.0, 0.0, "nonlinear", "monolithic", 2),
        SweepPoint(1200.0, 300.0, 1e-3, "nonlinear", "monolithic", 2),
    ]
    assert (
        run_sweep(points + grid_file, tmp_path / "file", client=client, progress=False).failed == 0
    )
    assert run_sweep(grid_paper, tmp_path / "paper", client=client, progress=False).failed == 0
    rows = load_sweep(tmp_path / "file" / "sweep.csv")
    for case, bearing in (("short", "file"), ("linear", "linear")):
        (row,) = [r for r in rows if r["bearing"] == bearing and r["speed"] == 700.0]
        ref = REFERENCE["runs"][case]["summary"]
        assert row["dynamic_factor"] == pytest.approx(ref["dynamic_factor"], rel=1e-9)
        for q in ("bearing_force_p2p", "bearing_force_max", "eps_max"):
            got = [row[f"{q}_{b}"] for b in range(1, 5)]
            assert got == pytest.approx(ref[q], rel=1e-9), (case, q)
    today = {r["speed"]: r for r in load_sweep(tmp_path / "paper" / "sweep.csv")}
    for row in rows:
        if row["periods"] == 2:
            same_figures(row, today[row["speed"]], 1e-9)


def test_a_bearing_swap_runs_the_same_through_the_fmus_as_monolithically(tmp_path, capsys):
    """`cosim run FILE --bearing linear`: every film bearing on the short film's 8
    coefficients in both engines (journals within 1e-6 C); the springs stay, and say so."""
    for engine in ("cosim", "monolithic"):
        assert (
            main(
                [
                    "run",
                    str(EXAMPLE),
                    "--bearing",
                    "linear",
                    "--engine",
                    engine,
                    "--periods",
                    "2",
                    "--out",
                    str(tmp_path / engine),
                ]
            )
            == 0
        )
        assert "spring bearings out_a, out_b keep their K and C" in capsys.readouterr().err
    a, b = (read_results(tmp_path / e / "results.csv") for e in ("cosim", "monolithic"))
    for name in NAMES:
        for q in ("x", "y"):
            assert np.max(np.abs(a[f"{name}_{q}"] - b[f"{name}_{q}"])) < 1e-6 * C_MIN, name
    # and it is the swap, not the file's own bearings
    as_file = simulate_file(EXAMPLE, tmp_path / "file", periods=2)
    swapped = json.loads((tmp_path / "monolithic" / "summary.json").read_text())
    assert swapped["bearing"] == "linear" and as_file["bearing_swap"] is None
    assert abs(swapped["eps_max"][2] - as_file["eps_max"][2]) > 1e-3  # mid_a: finite → linear


def test_a_swap_replaces_every_film_bearing_and_keeps_the_springs():
    data = read_data(EXAMPLE)
    for bearing, model in (("nonlinear", "short"), ("finite", "finite"), ("linear", "linear")):
        swapped = parse_system(swap_bearings(data, bearing), source="t.toml")
        assert [b.model for b in swapped.bearings] == [model] * 4 + ["spring"] * 2
        assert all(b.film == "short" for b in swapped.bearings[:4])
    assert tomllib.loads(dumps_toml(data)) == data  # what the FMU engine's variant carries


def test_a_swap_of_a_file_without_film_bearings_is_refused(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                str(SPRINGS),
                "--bearing",
                "finite",
                "--engine",
                "monolithic",
                "--out",
                str(tmp_path / "r"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "no film bearing" in err and "b1" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "option, value",
    [
        ("--unbalance", "1e-3"),
        ("--viscosity", "0.03"),
        ("--l-over-d", "0.5"),
        ("--bearing", "rolling"),
    ],
)
def test_a_system_file_sweep_refuses_what_the_file_gives(tmp_path, capsys, option, value):
    assert (
        main(
            ["sweep", str(EXAMPLE), "--speeds", "700", option, value, "--out", str(tmp_path / "s")]
        )
        == 2
    )
    assert "Traceback" not in capsys.readouterr().err
