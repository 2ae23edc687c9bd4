"""The system file (issue 19): validation, the paper's file against today's stored
numbers, and the double-reduction example's statics, speeds and a short run."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cosim.io.results import read_results
from cosim.monolithic import simulate_system
from cosim.physics.shaft import dof
from cosim.physics.system import SystemFileError, load_system, parse_system
from cosim.physics.system.description import tomllib
from cosim.physics.system.model import SystemModel
from cosim.systems import PAPER

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = json.loads((ROOT / "tests/reference/paper_reference.json").read_text())
EXAMPLE = ROOT / "examples/double_reduction/double_reduction.toml"
sys.path.insert(0, str(ROOT / "tests/reference"))
from make_paper_reference import digest  # noqa: E402


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# ------------------------------------------------------------------ validation


def paper_dict() -> dict:
    return tomllib.loads(PAPER.read_text())


def faults(data: dict) -> list[str]:
    with pytest.raises(SystemFileError) as err:
        parse_system(data, source="my.toml")
    return err.value.messages


def test_paper_file_is_valid_and_places_the_gear_shaft_at_the_centre_distance():
    system = load_system(PAPER)
    assert [b.name for b in system.bearings] == ["b1", "b2", "b3", "b4"]
    assert system.shaft("output").position == pytest.approx((0.366, 0.0), abs=1e-15)


def test_unknown_key_names_the_file_table_and_key():
    data = paper_dict()
    data["bearings"][2]["viscosty"] = 0.02
    (msg,) = faults(data)
    assert msg.startswith("my.toml: bearings[2] 'b3'") and "unknown key 'viscosty'" in msg


def test_bearing_outside_its_shaft_gives_the_valid_range():
    data = paper_dict()
    data["bearings"][1]["z"] = 0.2
    (msg,) = faults(data)
    assert "bearings[1] 'b2', key 'z'" in msg and "[0, 0.16] m" in msg


def test_mesh_between_wheels_on_one_shaft_is_refused():
    data = paper_dict()
    data["wheels"][1]["shaft"] = "input"
    msgs = faults(data)
    assert any("meshes[0] 'mesh', key 'wheels'" in m and "both on shaft 'input'" in m for m in msgs)


def test_non_positive_section_length_is_refused():
    data = paper_dict()
    data["shafts"][0]["sections"][0]["length"] = 0.0
    msgs = faults(data)
    assert any(
        "shafts[0] 'input', sections[0], key 'length'" in m and "in (0, 100] m" in m for m in msgs
    )


def test_teeth_that_cannot_mesh_at_the_centre_distance_are_refused():
    data = paper_dict()
    data["meshes"][0]["centre_distance"] = 0.30
    (msg,) = faults(data)
    assert "meshes[0] 'mesh', key 'teeth'" in msg and "cannot mesh at centre_distance" in msg


def test_a_gear_loop_that_does_not_close_is_refused():
    data = paper_dict()
    data["shafts"].append({**data["shafts"][1], "name": "third"})
    data["wheels"] += [
        {"name": "w3", "shaft": "output", "z": 0.04, "mass": 1.0},
        {"name": "w4", "shaft": "third", "z": 0.04, "mass": 1.0},
        {"name": "w5", "shaft": "third", "z": 0.12, "mass": 1.0},
        {"name": "w6", "shaft": "input", "z": 0.12, "mass": 1.0},
    ]
    mesh = {k: v for k, v in data["meshes"][0].items() if k != "name"}
    data["meshes"] += [
        {**mesh, "name": "m2", "wheels": ["w3", "w4"], "angle": 90.0},
        {**mesh, "name": "m3", "wheels": ["w5", "w6"], "angle": 180.0},
    ]
    msgs = faults(data)
    assert any("the gear train does not close" in m for m in msgs)


def test_a_shaft_not_connected_to_the_drive_is_refused():
    data = paper_dict()
    data["shafts"].append({**data["shafts"][1], "name": "loose"})
    msgs = faults(data)
    assert any("shafts 'loose'" in m and "connects this shaft to the driving shaft" in m
               for m in msgs)  # fmt: skip


def test_a_disc_without_mass_is_refused():
    data = paper_dict()
    data["wheels"].append({"name": "hub", "shaft": "output", "z": 0.1})
    (msg,) = faults(data)
    assert "wheels[2] 'hub', key 'mass'" in msg and "disc" in msg


def test_every_fault_of_a_file_is_reported_once():
    data = paper_dict()
    data["bearings"][0]["clearance"] = -1.0
    data["solver"]["damping_ratio"] = 1.5
    data["drive"]["speed"] = 0
    msgs = faults(data)
    assert len(msgs) == 3, msgs


def test_system_check_exits_2_with_the_messages_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(PAPER.read_text().replace('model = "short"', 'model = "magnetic"', 1))
    cmd = [sys.executable, "-m", "cosim", "system", "check"]
    r = subprocess.run([*cmd, str(bad)], capture_output=True, text=True)
    assert r.returncode == 2
    assert "bearings[0] 'b1', key 'model'" in r.stderr and "Traceback" not in r.stderr
    ok = subprocess.run([*cmd, str(PAPER)], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr


# ------------------------------------------------------- the paper as a file


@pytest.fixture(scope="module")
def paper_model():
    return SystemModel(load_system(PAPER))


def test_paper_file_assembles_todays_matrices(paper_model):
    for name, a, seed in (("mass", paper_model.mass, 1), ("stiffness", paper_model.stiffness, 2)):
        ref = REFERENCE[name]
        assert rel(np.linalg.norm(a), ref["norm"]) < 1e-9
        assert rel(digest(a, seed), ref["digest"]) < 1e-9
        diag = {int(k): v for k, v in ref["diagonal"].items()}
        assert rel([a[i, i] for i in diag], list(diag.values())) < 1e-9


def test_paper_file_gives_todays_static_state_and_modes(paper_model):
    st, ref = paper_model.static, REFERENCE["static"]
    assert rel(st.pairs[0].centre_distance, ref["centre_distance"]) < 1e-9
    assert rel(st.angles[0], ref["centre_line_angle"]) < 1e-9
    assert rel(st.offsets[0], ref["mesh_offset"]) < 1e-9
    assert rel(st.loads, ref["loads"]) < 1e-9
    assert rel([[s.x0, s.y0] for s in st.bearing_static], ref["journals"]) < 1e-9
    nodes = {int(k): v for k, v in ref["x_at_nodes"].items()}
    assert rel(st.x[list(nodes)], list(nodes.values())) < 1e-9
    assert rel(paper_model.natural_frequencies[:30], REFERENCE["natural_frequencies_hz"]) < 1e-9
    f, z = paper_model.damped_modes()
    assert rel(f[:20], REFERENCE["damped_modes"]["frequency_hz"]) < 1e-9
    assert rel(z[:20], REFERENCE["damped_modes"]["damping_ratio"]) < 1e-9
    assert rel(digest(paper_model.damping, 3), REFERENCE["damping"]["digest"]) < 1e-9


@pytest.mark.parametrize("case, bearing", [("short", "nonlinear"), ("linear", "linear")])
def test_paper_file_runs_todays_monolithic_numbers(tmp_path, case, bearing):
    ref = REFERENCE["runs"][case]
    summary = simulate_system(PAPER, tmp_path, bearing=bearing, periods=REFERENCE["periods"])
    header = (tmp_path / "results.csv").read_text().split("\n", 1)[0].split(",")
    assert header == ref["columns"]  # today's names: b1_x ... mesh_force, transmission_error
    data = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)
    for row, values in ref["rows"].items():
        scale = np.maximum(np.abs(values), 1e-300)
        assert np.all(np.abs(data[int(row)] - values) <= 1e-9 * scale + 1e-300), row
    for key, value in ref["summary"].items():
        assert rel(summary[key], value) < 1e-9, key
    assert list(summary["by_bearing"]) == ["b1", "b2", "b3", "b4"]


# --------------------------------------------------------- the double reduction


@pytest.fixture(scope="module", params=[False, True], ids=["no gravity", "gravity"])
def example(request):
    system = load_system(EXAMPLE)
    if request.param:
        system = replace(system, solver=replace(system.solver, gravity=True))
    return SystemModel(system)


def test_example_shaft_speeds_follow_the_teeth(example):
    w = example.shaft_speed
    assert w["intermediate"] == pytest.approx(-1000.0 * 23 / 67, rel=1e-14)
    assert w["output"] == pytest.approx(1000.0 * 23 / 67 * 21 / 73, rel=1e-14)
    # power balance: the load torque times the output speed is the input power
    assert example.load_torque * abs(w["output"]) == pytest.approx(100.0 * 1000.0, rel=1e-12)


def test_example_static_state_balances_forces_moments_and_torques(example):
    """Each shaft in equilibrium under its bearing forces and the mesh forces along
    each stage's operating line of action (with the couple of the load's spread over
    the face width); the torques pass through the stages."""
    st = example.static
    force = example.interface_forces(example.meshes, st.offsets, example.nonlinear_bearings)
    y = example.interface.T @ st.x
    f, _, _ = force(y, np.zeros_like(y), 0.0)
    mesh_force = force.last["mesh_force"]
    fb = f[example.map.bearing_block].reshape(-1, 2)  # force of each bearing on its journal
    system = example.system
    for k, shaft in enumerate(system.shafts):
        loads, couple = [], np.zeros(2)  # (z, force (x, y)); couples about x, y
        for b, br in enumerate(system.bearings):
            if br.shaft == shaft.name:
                loads.append((br.z, fb[b]))
        for m, p in enumerate(example.placements):
            n = example._line_of_action(p, st.pairs[m], st.angles[m])
            ez_x_n = np.array([-n[1], n[0]])
            for side, node in zip((-1.0, 1.0), p.nodes, strict=True):
                if example.node_shaft[node] == k:
                    loads.append((example.node_z[node], side * mesh_force[m] * n))
                    couple += -side * f[2 * m + 1] * ez_x_n  # the load's spread over the face
        if system.solver.gravity:  # each node's weight: its share of the mass, at its z
            gy = np.zeros(example.n_dof)
            gy[1::6] = 1.0
            weight = -9.81 * (example.mass @ gy)
            first = example.shaft_nodes[k][0]
            for node in range(first, first + len(example.shaft_nodes[k][1])):
                loads.append((example.node_z[node], weight[[6 * node, 6 * node + 1]]))
                couple += weight[[6 * node + 3, 6 * node + 4]]
        net = sum(force for _, force in loads)
        moment = couple + sum(z * np.array([-fo[1], fo[0]]) for z, fo in loads)  # z e_z × F
        scale = max(mesh_force)
        assert np.all(np.abs(net) < 1e-8 * scale), (shaft.name, net)
        assert np.all(np.abs(moment) < 1e-8 * scale * 0.2), (shaft.name, moment)
    # the loads the bearings' static states were made for (lever rule; with gravity the
    # shaft as a beam on point supports under its consistent nodal weights) are the
    # bearing forces of the solved state: each shaft on two supports is determinate
    assert -fb == pytest.approx(st.loads, rel=1e-6, abs=1e-6 * max(mesh_force))
    # torques to the static Newton tolerance (1e-13 m on the approach: ~1e-8 relative)
    s1, s2 = st.pairs
    assert mesh_force[0] * s1.base_radius_pinion == pytest.approx(100.0, rel=1e-7)
    assert mesh_force[1] * s2.base_radius_pinion == pytest.approx(
        mesh_force[0] * s1.base_radius_gear, rel=1e-7
    )
    coupling = system.couplings[0]
    twist = st.x[dof(example.node_at(coupling.shaft, coupling.z), 5)]
    assert abs(coupling.torsional_stiffness * twist) < 1e-6 * example.load_torque
    # a spring bearing sits where its stiffness carries its load
    out_a = [b.name for b in system.bearings].index("out_a")
    assert y[example.map.bearing_columns(out_a)] == pytest.approx(
        np.linalg.solve(np.array(system.bearings[out_a].stiffness), -fb[out_a]), rel=1e-9
    )


def test_example_runs_monolithically_with_columns_per_bearing_and_mesh(tmp_path):
    summary = simulate_system(EXAMPLE, tmp_path, periods=4)
    assert summary["status"] == "ok" and summary["steps"] == 4 * 32
    data = read_results(tmp_path / "results.csv")
    for name in ("in_a", "in_b", "mid_a", "mid_b", "out_a", "out_b"):
        assert np.all(np.isfinite(data[f"{name}_Fx"])) and f"{name}_vy" in data
    for stage in ("stage1", "stage2"):
        assert np.all(data[f"{stage}_force"] > 0)  # the teeth stay in contact
    assert set(summary["dynamic_factor_by_mesh"]) == {"stage1", "stage2"}
    assert summary["by_bearing"]["out_a"]["eps_max"] is None  # a spring has no clearance
    assert 0 < summary["by_bearing"]["mid_b"]["eps_max"] < 1
    assert math.isfinite(summary["dynamic_factor"])


def test_mesh_stiffness_given_as_mean_is_the_models_mean_stiffness():
    data = tomllib.loads(EXAMPLE.read_text())
    data["meshes"][1]["stiffness"] = {"mean": 5.0e8}
    model = SystemModel(parse_system(copy.deepcopy(data)))
    assert model.static.pairs[1].mean_mesh_stiffness == pytest.approx(5.0e8, rel=1e-12)


def test_cli_runs_a_system_file_with_plots_and_gives_its_facts(tmp_path, capsys):
    from cosim.cli import main

    out = tmp_path / "run"
    code = main(["run", str(EXAMPLE), "--engine", "monolithic", "--periods", "2", "--out",
                 str(out), "--plot"])  # fmt: skip
    assert code == 0
    assert (out / "orbits.png").stat().st_size > 0 and (out / "meshes.png").stat().st_size > 0
    assert "R = " in capsys.readouterr().out


def test_cli_model_gives_a_system_files_facts_by_name(capsys):
    from cosim.cli import main

    shaft = ROOT / "tests/reference/stepped_shaft.toml"  # small: 186 DOF
    assert main(["model", str(shaft), "--json", "--modes", "3"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert list(facts["bearings"]) == ["b1", "b2"] and facts["meshes"] == {}
    # no mesh: both bearings unloaded, the spring at rest
    assert facts["bearings"]["b1"]["load_N"] == [0.0, 0.0]
    ross = json.loads((ROOT / "tests/reference/ross_stepped_shaft.json").read_text())
    assert facts["natural_frequencies_hz"] == pytest.approx(ross["frequencies_hz"][:3], rel=1e-7)


def test_cli_refuses_a_rolling_bearing_swap_of_a_system_file(tmp_path, capsys):
    """--bearing swaps a file's film bearings in both engines (tests/test_sweep_system.py);
    the rolling-element swap is the paper SSP's only."""
    from cosim.cli import main

    assert main(["run", str(PAPER), "--bearing", "rolling", "--out", str(tmp_path)]) == 2
    assert "nonlinear, linear, finite" in capsys.readouterr().err


def test_a_journal_through_its_wall_is_named_after_the_file(example):
    from cosim.errors import BearingContactError

    names = [b.name for b in example.system.bearings]
    q = np.array([[s.x0, s.y0] for s in example.static.bearing_static])
    i = names.index("mid_b")
    q[i] = (1.1 * example.system.bearings[i].clearance, 0.0)
    with pytest.raises(BearingContactError, match=r"^bearing 'mid_b': (?!bearing \d)") as err:
        example.nonlinear_bearings.evaluate(q, np.zeros_like(q), 0.0)
    assert err.value.bearing == i


def test_linear_bearings_in_the_file_run_todays_linear_bearing_numbers(tmp_path):
    """model = "linear" per bearing is the --bearing linear run (8 coefficients at the
    static state); the static solve then runs on the affine forces, so the start
    differs at the Newton tolerance (1e-10 C)."""
    data = paper_dict()
    for bearing in data["bearings"]:
        bearing["model"] = "linear"
    summary = simulate_system(parse_system(data), tmp_path, periods=REFERENCE["periods"])
    ref = REFERENCE["runs"]["linear"]
    got = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)
    rows = np.array([ref["rows"][k] for k in ref["rows"]])
    scale = np.abs(rows).max(axis=0)
    for k, values in ref["rows"].items():
        assert np.all(np.abs(got[int(k)] - values) <= 1e-8 * scale), k
    assert summary["dynamic_factor"] == pytest.approx(ref["summary"]["dynamic_factor"], rel=1e-9)


def test_paper_file_with_finite_films_runs_todays_finite_numbers(tmp_path):
    from cosim.monolithic import simulate
    from cosim.physics.structure import SystemParameters

    today = simulate(SystemParameters(), tmp_path / "today", bearing="finite", periods=2)
    mine = simulate_system(PAPER, tmp_path / "file", bearing="finite", periods=2)
    a = np.loadtxt(tmp_path / "today/results.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(tmp_path / "file/results.csv", delimiter=",", skiprows=1)
    assert np.all(np.abs(a - b) <= 1e-9 * np.abs(a).max(axis=0))
    assert mine["eps_max"] == pytest.approx(today["eps_max"], rel=1e-9)


def _started_stepper(model, bearings, **settings):
    """A SystemStepper of ``model`` with ``settings`` (its attributes), started on
    ``bearings``."""
    from cosim.physics.system.model import SystemStepper

    stepper = SystemStepper(model)
    for name, value in settings.items():
        setattr(stepper, name, value)
    stepper.start(bearings)
    return stepper


@pytest.mark.parametrize("path", [EXAMPLE, PAPER], ids=["double_reduction", "paper"])
def test_compiled_step_gives_the_force_callbacks_numbers(path):
    """The compiled system step (M meshes, short + finite + spring bearings) against
    CondensedNewmark.step around the Python force callback: the same kernels, bit for bit."""
    model = SystemModel(load_system(path))
    bearings = model.nonlinear_bearings
    runs = []
    for kernel in (False, True):
        stepper = _started_stepper(model, bearings, use_kernel=kernel)
        rows = []
        for _ in range(48):
            out = stepper.step(bearings)
            rows.append([*out.position.ravel(), *out.bearing_force.ravel(), *out.mesh_force,
                         *out.transmission_error, out.iterations])  # fmt: skip
        runs.append(np.array(rows))
    assert np.array_equal(runs[0], runs[1])


def test_a_shaft_without_an_axial_stop_is_refused_when_the_model_is_built():
    from cosim.errors import InputError

    data = paper_dict()
    del data["bearings"][2]["axial_stiffness"]  # the output shaft's only stop
    with pytest.raises(InputError, match="zero or negative eigenvalue.*axial stop"):
        SystemModel(parse_system(data, source="my.toml"))


def test_an_absurd_wheel_unbalance_is_refused_naming_the_wheel_and_its_eccentricity(tmp_path):
    """m·e over the wheel's mass is an eccentricity; beyond ISO 1940's coarsest grade
    (G 4000: e·speed <= 4 m/s) the model refuses it with the wheel's name, as the
    paper's --unbalance (a 1e308 kg m unbalance failed the first step instead). The
    paper's own unbalance passes, and --unbalance-scale names the user's file."""
    data = tomllib.loads(PAPER.read_text())
    SystemModel(parse_system(data, source="paper"))
    wheel = next(w for w in data["wheels"] if w.get("unbalance"))
    wheel["unbalance"] = 1e308
    with pytest.raises(Exception) as refused:
        SystemModel(parse_system(data, source="paper"))
    message = str(refused.value)
    assert f"[[wheels]] {wheel['name']}: unbalance 1e+308 kg m" in message
    assert "eccentricity" in message and "G 4000" in message

    done = subprocess.run(
        [sys.executable, "-m", "cosim", "run", str(EXAMPLE), "--engine", "monolithic",
         "--unbalance-scale", "1e4", "--periods", "1", "--out", str(tmp_path / "o")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert str(EXAMPLE) in done.stderr and "eccentricity" in done.stderr


@pytest.mark.parametrize(
    "where, key, value, expected",
    [
        (("shafts", 0, "sections", 0), "length", 1e308, "must be in (0, 100] m"),
        (("shafts", 0, "sections", 0), "elements", 10**9, "an integer in [1, 1,000]"),
        (("shafts", 0, "sections", 0), "element_size", 1e-300, "elements of the 0.16 m"),
        (("meshes", 0), "slices", 10**9, "an integer in [1, 1,000]"),
        (("bearings", 0), "clearance", 1e308, "100] m"),
        (("wheels", 0), "z", -1e308, "[-100, 100] m"),
    ],
)
def test_absurd_sizes_are_refused_naming_the_key_and_the_limit(where, key, value, expected):
    """Lengths beyond cosim.limits.MAX_LENGTH (100 m) and element, slice counts beyond
    their limits are refused at the key, with the range: 1e308 m sections and 10**9
    elements or slices passed `cosim system check` and then failed or ran out of memory
    in the model."""
    data = paper_dict()
    table = data
    for step in where:
        table = table[step]
    if key == "element_size":
        table.pop("elements", None)
    table[key] = value
    msgs = faults(data)
    assert any(f"key '{key}'" in m and expected in m for m in msgs), msgs


def test_a_system_restep_keeps_nothing_stale_across_step_sizes_and_speeds():
    """A master's tries of one instant on the double reduction, each from the restored
    state: the step, the step at a driven speed (its own forcing weights), a half step
    (another integrator) and the step again. With the free response kept, every try
    gives bit for bit what a stepper that keeps nothing gives."""
    model = SystemModel(load_system(EXAMPLE))
    bearings = model.nonlinear_bearings
    runs = []
    for keep in (True, False):
        stepper = _started_stepper(model, bearings, keep_free_response=keep)
        dt, speed = stepper.dt, stepper.drive.speed0
        rows = []
        for _ in range(4):
            start = (stepper.state, stepper.outputs, stepper.drive_state)
            for i, (h, w) in enumerate(((dt, None), (dt, 1.01 * speed), (dt / 2, None),
                                        (dt, None))):  # fmt: skip
                if i:
                    stepper.set_state(start)
                out = stepper.step(bearings, dt=h, speed=w)
                rows.append(np.concatenate([out.position.ravel(), stepper.state.x]))
            stepper.step(bearings)
        runs.append(np.array(rows))
    assert np.array_equal(runs[0].view(np.int64), runs[1].view(np.int64))
