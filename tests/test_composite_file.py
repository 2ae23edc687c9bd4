"""The composite FMU of a system file's SSP (issue 21 on issue 19's systems).

``cosim build --composite --system FILE.toml`` builds the file's SSP into a
temporary folder and the composite GearTransmission around it. The reference
is ``cosim run --coupling newton`` on the very archive the composite carries
(its resources/system.ssp, run by the function ``cosim run`` calls for a
system SSP); fmpy's ``simulate`` command, its FMU2Slave and OMSimulator drive
the composite.
Agreement is asked to 1e-6·C of the smallest clearance: the explicit coupling
is 1.3e-3·C off the iterated one after these two mesh periods (a test below),
a bearing at the wrong parameters or a mesh's outputs swapped far more (seen:
8e-13·C in fmpy, the precision of results.csv).
"""

from __future__ import annotations

import csv
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from shared_tools import tool

from cosim.system_cosim import simulate_system_ssp

REPO = Path(__file__).resolve().parents[1]
HOSTS = Path(__file__).resolve().parent / "hosts"
EXAMPLE = REPO / "examples" / "double_reduction" / "double_reduction.toml"
PERIODS = 2  # of the fastest mesh, 32 steps each
FILM = ["in_a", "in_b", "mid_a", "mid_b"]  # short, short, finite, finite
SPRINGS = ["out_a", "out_b"]
C_MIN = 60e-6  # m, the smallest clearance (in_a, in_b); the springs are measured in it
CLEARANCE = {"in_a": 60e-6, "in_b": 60e-6, "mid_a": 70e-6, "mid_b": 70e-6}
MESHES = ["stage1", "stage2"]


@pytest.fixture(autouse=True)
def _host_sys_path_restored():
    """As in tests/test_composite.py: an in-process FMU leaves its resources on sys.path."""
    saved = list(sys.path)
    yield
    sys.path[:] = saved


@pytest.fixture(scope="module")
def composite(tmp_path_factory) -> Path:
    """``cosim build --composite --system FILE.toml``: the path it prints."""
    out = tmp_path_factory.mktemp("composite_file")
    done = subprocess.run(
        [str(Path(sys.executable).parent / "cosim"), "build", "--composite", "--system",
         str(EXAMPLE), "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    path = Path(done.stdout.strip())
    assert path == out / "GearTransmission.fmu" and path.is_file()
    return path


def _carried_ssp(composite: Path, folder: Path) -> Path:
    """The system SSP inside the composite (resources/system.ssp)."""
    with zipfile.ZipFile(composite) as zf:
        (folder / "system.ssp").write_bytes(zf.read("resources/system.ssp"))
    return folder / "system.ssp"


def _run(composite: Path, folder: Path, coupling: str) -> dict[str, np.ndarray]:
    simulate_system_ssp(_carried_ssp(composite, folder), folder / coupling, coupling=coupling,
                        periods=PERIODS)  # fmt: skip
    return _columns(folder / coupling / "results.csv")


@pytest.fixture(scope="module")
def reference(composite, tmp_path_factory) -> dict[str, np.ndarray]:
    """cosim run --coupling newton on the composite's own system SSP: results.csv."""
    return _run(composite, tmp_path_factory.mktemp("run_file"), "newton")


def _columns(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def _time_step(reference: dict) -> float:
    return float(reference["time"][1])


def _journal_error(series: dict, reference: dict, rows: np.ndarray) -> float:
    """max over all six bearings, x and y and the rows of |Δ|/C (C_MIN for springs)."""
    worst = 0.0
    for name in FILM + SPRINGS:
        for q in "xy":
            gap = np.abs(series[f"{name}_{q}"] - reference[f"{name}_{q}"][rows])
            worst = max(worst, float(np.max(gap)) / CLEARANCE.get(name, C_MIN))
    return worst


def test_system_composite_names_outputs_after_the_files_bearings_and_meshes(composite, reference):
    md = read_model_description(str(composite))
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    for name in FILM + SPRINGS:
        assert {f"{name}_{q}" for q in ("x", "y", "vx", "vy", "Fx", "Fy")} <= outputs
    assert {f"{name}_eps" for name in FILM} <= outputs
    assert not {f"{name}_eps" for name in SPRINGS} & outputs  # (no clearance)
    for mesh in MESHES:
        assert {f"{mesh}_force", f"{mesh}_transmission_error"} <= outputs
    assert "mesh_force" not in outputs
    assert not [v for v in md.modelVariables if v.causality == "input"]
    # its default step is the run's Δt (the fastest mesh's period / 32)
    assert float(md.defaultExperiment.stepSize) == pytest.approx(_time_step(reference), rel=1e-9)


def test_fmpy_simulate_of_a_system_file_composite_equals_cosim_run_newton(
    composite, reference, tmp_path
):
    """``fmpy simulate`` at 4Δt: every journal (springs too) at every communication
    point to 1e-6·C; each mesh's force and TE, the film forces and ε at the end."""
    h = _time_step(reference)
    steps = len(reference["time"]) - 1
    out = tmp_path / "fmpy.csv"
    done = subprocess.run(
        [str(Path(sys.executable).parent / "fmpy"), "simulate", str(composite),
         "--stop-time", repr(steps * h), "--output-interval", repr(4 * h),
         "--output-file", str(out)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    series = _columns(out)
    rows = np.rint(series["time"] / h).astype(int)
    assert rows[-1] == steps and np.all(np.diff(rows) == 4)
    assert _journal_error(series, reference, rows) < 1e-6
    for mesh in MESHES:
        for q in ("force", "transmission_error"):
            name = f"{mesh}_{q}"
            assert series[name][-1] == pytest.approx(reference[name][-1], rel=1e-6), name
    for name in FILM + SPRINGS:
        for q in ("Fx", "Fy"):
            scale = np.max(np.abs(reference[f"{name}_{q}"]))
            assert abs(series[f"{name}_{q}"][-1] - reference[f"{name}_{q}"][-1]) < 1e-6 * scale
    for name in FILM:
        eps = np.hypot(reference[f"{name}_x"][-1], reference[f"{name}_y"][-1]) / CLEARANCE[name]
        assert series[f"{name}_eps"][-1] == pytest.approx(eps, rel=1e-6)


def test_fmu2slave_of_a_system_file_composite_at_4dt_equals_cosim_run_and_restores_state(
    composite, reference, tmp_path
):
    """fmpy's FMU2Slave at H = 4Δt: the journals equal cosim run's; a serialised state
    restored after more steps repeats those steps bitwise (the inner structure's and
    bearings' states and the master's memory are in it)."""
    h = _time_step(reference)
    steps = len(reference["time"]) - 1
    md = read_model_description(str(composite))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    names = [f"{n}_{q}" for n in FILM + SPRINGS for q in "xy"]
    vrs = [refs[n] for n in names]
    folder = extract(str(composite), unzipdir=str(tmp_path / "x"))
    ident = md.coSimulation.modelIdentifier
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=ident, instanceName="file")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    values, saved, half = [], None, steps // 8
    for k in range(steps // 4):
        if k == half:
            state = fmu.getFMUstate()
            saved = fmu.serializeFMUstate(state)
            fmu.freeFMUstate(state)
        fmu.doStep(4 * k * h, 4 * h)
        values.append(fmu.getReal(vrs))
    series = {n: np.array(values)[:, i] for i, n in enumerate(names)}
    assert _journal_error(series, reference, np.arange(4, steps + 1, 4)) < 1e-6
    state = fmu.deSerializeFMUstate(saved)
    fmu.setFMUstate(state)
    fmu.freeFMUstate(state)
    for k in range(half, half + 2):
        fmu.doStep(4 * k * h, 4 * h)
        assert fmu.getReal(vrs) == values[k]
    fmu.terminate()
    fmu.freeInstance()


def test_omsimulator_runs_the_system_file_composite_as_cosim_run_newton(
    composite, reference, tmp_path
):
    """OMSimulator's Python API puts the composite into an SSP of its own and runs it
    with its fixed-step master at 4Δt (one exchange per step): every journal equals
    cosim run's iterated coupling to 1e-6·C at every communication point."""
    folder = tool("omsimulator")
    h = _time_step(reference)
    steps = len(reference["time"]) - 1
    result = tmp_path / "oms.csv"
    done = subprocess.run(
        [sys.executable, str(HOSTS / "oms_fmu.py"), str(folder), str(composite),
         repr(steps * h), repr(4 * h), str(result)],
        capture_output=True, text=True, cwd=tmp_path, timeout=600,
    )  # fmt: skip
    if done.returncode == 3:
        pytest.skip(done.stderr.strip().splitlines()[-1])
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    series = {k.split(".")[-1]: v for k, v in _columns(result).items()}
    rows = np.rint(series["time"] / h).astype(int)
    assert set(rows) == set(range(0, steps + 1, 4))  # (it writes some points twice)
    assert _journal_error(series, reference, rows) < 1e-6


def test_the_explicit_coupling_of_the_system_is_far_outside_the_tolerance(
    composite, reference, tmp_path
):
    """What the 1e-6·C tests can tell apart: cosim run --coupling explicit on the same
    archive is more than 1e-4·C off the iterated run after two mesh periods."""
    explicit = _run(composite, tmp_path, "explicit")
    rows = np.arange(len(reference["time"]))
    assert _journal_error(explicit, reference, rows) > 1e-4


def test_cosim_build_composite_without_a_system_says_what_to_give(tmp_path, capsys):
    from cosim.cli import main

    assert main(["build", "--composite", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--composite --system FILE.toml" in err and "Traceback" not in err


def test_cosim_build_composite_of_a_bad_system_file_exits_2_naming_it(tmp_path, capsys):
    from cosim.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nbogus = 1\n')
    assert main(["build", "--composite", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "'bogus'" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "GearTransmission.fmu").exists()
