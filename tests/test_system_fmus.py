"""The FMUs and SSP of a system file (issue 19 items 4 and 6): cosim build --system,
the master for N bearings and M meshes, OMSimulator on the unmodified archive."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from shared_tools import tool

from cosim.fmi.build import ensure_built
from cosim.fmi.system_build import build_structure_fmu, system_ssd
from cosim.monolithic import simulate_system
from cosim.physics.system import load_system
from cosim.physics.system.model import SystemModel
from cosim.system_cosim import simulate_system_ssp, system_ssp_path

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "double_reduction" / "double_reduction.toml"
PAPER = REPO / "src" / "cosim" / "systems" / "paper.toml"
HOSTS = Path(__file__).resolve().parent / "hosts"


def _rows(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path / "results.csv", newline="") as f:
        reader = csv.reader(f)
        head = next(reader)
        return head, np.array([[float(v) for v in row] for row in reader])


@pytest.fixture(scope="module")
def example_ssp() -> Path:
    return system_ssp_path(EXAMPLE)


@pytest.fixture(scope="module")
def example() -> SystemModel:
    return SystemModel(load_system(EXAMPLE))


def test_the_example_ssp_has_one_bearing_fmu_per_film_bearing_and_keeps_springs_inside(
    example_ssp, example
):
    with zipfile.ZipFile(example_ssp) as zf:
        names = set(zf.namelist())
        ssd = zf.read("SystemStructure.ssd").decode()
    assert {"resources/SystemStructure.fmu", "resources/ShortJournalBearing.fmu",
            "resources/FiniteJournalBearing.fmu", "resources/structure.ssv",
            "resources/bearings.ssv"} <= names  # fmt: skip
    assert ssd == system_ssd(example)  # (the archive holds what the model says)
    for name, fmu in (("in_a", "Short"), ("mid_b", "Finite")):
        assert f'name="{name}" type="application/x-fmu-sharedlibrary"\n          source=' \
               f'"resources/{fmu}JournalBearing.fmu"' in ssd  # fmt: skip
    assert 'name="out_a" type=' not in ssd  # spring bearings: inside the structure


def test_the_paper_files_structure_fmu_has_todays_gear_shaft_structure_ports(tmp_path):
    """Same inputs and outputs, same names: today's SSPs and their tests keep working."""

    def ports(path):
        md = read_model_description(str(path))
        return {v.name: v.causality for v in md.modelVariables
                if v.causality in ("input", "output")}  # fmt: skip

    built = build_structure_fmu(PAPER, tmp_path)
    assert ports(built.path) == ports(ensure_built()["GearShaftStructure"])


def test_the_double_reduction_through_its_fmus_with_newton_equals_its_monolithic_run(
    example_ssp, tmp_path
):
    """8 periods of the fastest mesh: journals within 1e-6 C (C = the smallest journal
    clearance, 60 um), spring-bearing journals and TEs too; forces to 1e-5 of their
    largest value (the damping force follows the velocity, which Newmark ties to the
    position through 2/h: 1e-6 C in q is up to 1e-6 C (2/h) in v).
    (A start from the static loads instead of the film forces at the static positions
    was 7e-6 C off.)"""
    cosim = simulate_system_ssp(example_ssp, tmp_path / "cosim", coupling="newton", periods=8)
    mono = simulate_system(EXAMPLE, tmp_path / "mono", periods=8)
    head, a = _rows(tmp_path / "cosim")
    head_m, b = _rows(tmp_path / "mono")
    assert head == head_m and a.shape == b.shape == (8 * 32 + 1, len(head))
    c_min = 60e-6
    for j, name in enumerate(head):
        diff = np.max(np.abs(a[:, j] - b[:, j]))
        if name.endswith(("_x", "_y", "_transmission_error")):
            assert diff < 1e-6 * c_min, name
        elif name.endswith(("_Fx", "_Fy", "_force")):
            assert diff < 1e-5 * np.max(np.abs(b[:, j])), name
    assert cosim["coupling"] == "newton" and cosim["steps"] == mono["steps"] == 256


def test_a_system_files_ssp_is_built_once_per_content(example_ssp):
    before = example_ssp.stat().st_mtime_ns
    assert system_ssp_path(EXAMPLE) == example_ssp
    assert example_ssp.stat().st_mtime_ns == before


def test_build_refuses_a_bad_system_file_with_exit_2_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(EXAMPLE.read_text().replace('name = "in_a"', 'name = "structure"'))
    done = subprocess.run(
        [sys.executable, "-m", "cosim", "build", "--system", str(bad), "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and "'structure'" in done.stderr


def test_omsimulator_runs_the_unmodified_system_ssp_as_the_explicit_coupling(
    example_ssp, example, tmp_path
):
    """OMSimulator (its own SSP loader, .ssv parameters and fixed-step master, one
    exchange per step) on 32 steps: every journal equals `cosim run --coupling
    explicit` on the same archive to 1e-9 C, and the bearings' omega came from the
    structure's <name>_omega through the connection (its CSV keeps 12 digits)."""
    folder = tool("omsimulator")
    h = example.time_step
    steps = 32
    result = tmp_path / "oms.csv"
    done = subprocess.run(
        [sys.executable, str(HOSTS / "oms_run.py"), "api", str(folder), str(example_ssp),
         repr(steps * h), repr(h), str(result)],
        capture_output=True, text=True, env=dict(os.environ), cwd=tmp_path, timeout=600,
    )  # fmt: skip
    if done.returncode == 3:
        pytest.skip(done.stderr.strip().splitlines()[-1])
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    with open(result, newline="") as f:
        theirs = list(csv.DictReader(f))[-1]
    simulate_system_ssp(example_ssp, tmp_path / "explicit", coupling="explicit", periods=1)
    with open(tmp_path / "explicit" / "results.csv", newline="") as f:
        ours = list(csv.DictReader(f))[-1]
    assert float(theirs["time"]) == pytest.approx(float(ours["time"]), rel=1e-12)
    prefix = f"{example.system.name}."
    for b in example.bearing_names:
        for q in "xy":
            got = float(theirs[f"{prefix}structure.{b}_{q}"])
            assert abs(got - float(ours[f"{b}_{q}"])) < 1e-9 * 60e-6, (b, q)
    assert float(theirs[f"{prefix}mid_a.omega"]) == pytest.approx(
        example.bearing_speed(example.bearing_names.index("mid_a")), rel=1e-10
    )


def test_the_paper_file_through_its_fmus_equals_todays_paper_ssp(tmp_path):
    """The paper's file built into an SSP (SystemStructure + four ShortJournalBearing)
    and today's paper_nonlinear.ssp (GearShaftStructure), both through the master
    with Newton, 2 mesh periods: the same columns and journals within 1e-9 C. (The
    two start from the same static state: today's found through the FMUs, the new
    one the file's own.)"""
    from cosim.cosimulation import simulate
    from cosim.fmi.system_build import build_system

    ssp = build_system(PAPER, tmp_path / "build")
    simulate_system_ssp(ssp, tmp_path / "file", periods=2)
    simulate(None, tmp_path / "today", periods=2)
    head, a = _rows(tmp_path / "file")
    head_t, b = _rows(tmp_path / "today")
    assert head == head_t
    clearance = {"b1": 150e-6, "b2": 150e-6, "b3": 110e-6, "b4": 110e-6}
    for j, name in enumerate(head):
        if name[:2] in clearance and name.endswith(("_x", "_y")):
            assert np.max(np.abs(a[:, j] - b[:, j])) < 1e-9 * clearance[name[:2]], name


def test_the_structure_fmu_imports_no_module_a_c_host_cannot_survive(example_ssp, tmp_path):
    """Built model, two steps, in a fresh interpreter: none of FMU_FORBIDDEN_MODULES
    (scipy's _uarray crashes C hosts at their exit) is loaded."""
    from cosim.fmi.build import FMU_FORBIDDEN_MODULES

    with zipfile.ZipFile(example_ssp) as zf:
        (tmp_path / "s.fmu").write_bytes(zf.read("resources/SystemStructure.fmu"))
    with zipfile.ZipFile(tmp_path / "s.fmu") as zf:
        zf.extractall(tmp_path / "s")
    resources = tmp_path / "s" / "resources"
    script = (
        "import sys; sys.path.insert(0, sys.argv[1]);"
        "import cosim_system_structure_fmu as m;"
        "s = m.SystemStructure(instance_name='t', resources=sys.argv[1]);"
        "s.exit_initialization_mode(); dt = s._started().dt;"
        "[s.do_step(k * dt, dt) for k in range(2)];"
        "print(' '.join(n for n in sys.modules if n in sys.argv[2:]))"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, str(resources), *FMU_FORBIDDEN_MODULES],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == ""


def test_a_structure_parameter_set_in_the_ssv_drives_the_run(example_ssp, tmp_path):
    """structure.speed = 900 rad/s written into the archive's structure.ssv instead of
    the file's 1000 (the bearings' omega left at the file's values: the structure's
    <name>_omega feeds them): the run equals the monolithic run at 900 rad/s to
    1e-6 C."""
    from cosim.io.ssp_pack import pack_ssp

    src = tmp_path / "src"
    with zipfile.ZipFile(example_ssp) as zf:
        zf.extractall(src)
    ssv = src / "resources" / "structure.ssv"
    text = ssv.read_text()
    assert '"structure.speed"><ssv:Real value="1000.0"/>' in text
    ssv.write_text(text.replace('value="1000.0"', 'value="900.0"', 1))
    ssp = pack_ssp(src / "SystemStructure.ssd", src / "resources", tmp_path / "fast.ssp",
                   [ssv, src / "resources" / "bearings.ssv"])  # fmt: skip
    simulate_system_ssp(ssp, tmp_path / "cosim", periods=2)
    simulate_system(EXAMPLE, tmp_path / "mono", periods=2, overrides={"speed": 900.0})
    simulate_system(EXAMPLE, tmp_path / "file_speed", periods=2)
    head, a = _rows(tmp_path / "cosim")
    _, b = _rows(tmp_path / "mono")
    assert a.shape == b.shape
    _, c = _rows(tmp_path / "file_speed")
    moved = 0.0
    for j, name in enumerate(head):
        if name.endswith(("_x", "_y")):
            assert np.max(np.abs(a[:, j] - b[:, j])) < 1e-6 * 60e-6, name
            moved = max(moved, np.max(np.abs(c[:, j] - b[:, j])) / 60e-6)
    assert moved > 1e-3  # (the file's speed would have been caught)


def _in_process_structure(folder: Path):
    """The SystemStructure slave of folder/system.toml, run in this process with the
    tests' cosim (no archive); the import leaves sys.path as it was."""
    import importlib.util

    before = list(sys.path)
    script = REPO / "fmus" / "cosim_system_structure_fmu.py"
    spec = importlib.util.spec_from_file_location("system_structure_in_process", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert sys.path == before
    slave = module.SystemStructure(instance_name="t", resources=str(folder))
    slave.exit_initialization_mode()
    return slave


def test_a_saved_structure_state_keeps_its_inputs_and_replays_the_same_step(tmp_path):
    """fmi2GetFMUstate, new inputs and a doStep, fmi2SetFMUstate: the inputs read back are
    the saved ones although the slave copies them only when written after a save, and the
    same inputs again give the same outputs to the bit (a master's coupling iteration)."""
    (tmp_path / "system.toml").write_text(EXAMPLE.read_text())
    s = _in_process_structure(tmp_path)
    ins = sorted(s.ports.array_indices, key=s.ports.array_indices.get)
    outs = sorted(s.ports.block_positions, key=s.ports.block_positions.get)
    dt = s._started().dt
    s.do_step(0.0, dt)
    saved_inputs = s.get_real(ins)
    state = s._get_fmu_state()
    new = [v * 1.001 + 1e-9 for v in saved_inputs]
    s.set_real(ins, new)
    s.do_step(dt, dt)
    first = s.get_real(outs)
    s._set_fmu_state(state)
    assert s.get_real(ins) == saved_inputs
    s.set_real(ins, new)
    s.do_step(dt, dt)
    assert s.get_real(outs) == first
    s._set_fmu_state(state)  # the state survived the stores after its restore
    assert s.get_real(ins) == saved_inputs


def test_the_structure_fmu_gives_each_film_bearing_its_inputs_and_each_spring_its_file(tmp_path):
    """A spring bearing listed between film bearings (film rows 0, 2, 3, 4 of six): the
    affine model the structure steps on has, per film bearing, exactly its inputs
    (F0, K row by row, C, q0, v0) and, per spring, the file's K and C with no force."""
    text = EXAMPLE.read_text()
    blocks = text.split("[[bearings]]")
    head, bearings, tail = blocks[0], blocks[1:], ""
    tail_at = bearings[-1].index("[[meshes]]")
    bearings[-1], tail = bearings[-1][:tail_at], bearings[-1][tail_at:]
    names = [b.split('"')[1] for b in bearings]
    order = ["in_a", "out_a", "in_b", "mid_a", "mid_b", "out_b"]
    reordered = [bearings[names.index(n)] for n in order]
    (tmp_path / "system.toml").write_text(
        head + "".join("[[bearings]]" + b for b in reordered) + tail
    )
    s = _in_process_structure(tmp_path)
    assert s._film == [0, 2, 3, 4]
    ins = sorted(s.ports.array_indices, key=s.ports.array_indices.get)
    values = np.arange(1.0, 1.0 + len(ins))  # every input its own value
    s.set_real(ins, values.tolist())
    force, stiffness, damping, position, velocity = s._bearings.groups[0][1].arrays
    rows = values.reshape(4, 14)
    for k, b in enumerate(s._film):
        np.testing.assert_array_equal(force[b], rows[k, 0:2])
        np.testing.assert_array_equal(stiffness[b], rows[k, 2:6].reshape(2, 2))
        np.testing.assert_array_equal(damping[b], rows[k, 6:10].reshape(2, 2))
        np.testing.assert_array_equal(position[b], rows[k, 10:12])
        np.testing.assert_array_equal(velocity[b], rows[k, 12:14])
    for b in (1, 5):
        np.testing.assert_array_equal(stiffness[b], [[4.0e8, 0.0], [0.0, 4.0e8]])
        np.testing.assert_array_equal(damping[b], [[2.0e3, 0.0], [0.0, 2.0e3]])
        assert not force[b].any() and not position[b].any() and not velocity[b].any()
