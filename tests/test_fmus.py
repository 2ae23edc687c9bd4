"""The three FMUs through fmpy: validation, default experiments, exactness
against cosim.physics, state save/restore, and a hand-written Newton
co-simulation loop that reproduces the monolithic solver."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from cosim.fmi.build import FMU_FORBIDDEN_MODULES, FMU_SCRIPTS, build_all, fmus_dir
from cosim.fmi.ports import BEARING_OUTPUTS
from cosim.physics.bearing import JournalBearing, film_force, static_equilibrium
from cosim.physics.dynamics import StructureStepper
from cosim.physics.finite_bearing import ReynoldsGrid, finite_static_equilibrium
from cosim.physics.finite_bearing_table import finite_bearing_table, finite_film_force
from cosim.physics.structure import GearShaftModel, SystemParameters

SRC = Path(__file__).resolve().parents[1] / "src"
BEARING_1 = JournalBearing(diameter=0.070, length=0.014, clearance=150e-6, viscosity=0.02)
BEARING_3 = JournalBearing(diameter=0.090, length=0.018, clearance=110e-6, viscosity=0.02)
OUTPUT_NAMES = [name for name, _, _ in BEARING_OUTPUTS]
FILM_FIELDS = {"Fx": "fx", "Fy": "fy", "eps": "eps", "h_min": "h_min", "p_max": "p_max"}
FILM_FIELDS.update({f"{m}{i}{j}": f"{m.lower()}{i}{j}" for m in "KC" for i in "xy" for j in "xy"})


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """All FMUs, built (and fmpy-validated by the builder) once per session."""
    out = tmp_path_factory.mktemp("fmus")
    return {built.name: built.path for built in build_all(out)}


def set_parameters(slave, parameters: dict | None) -> None:
    for key, value in (parameters or {}).items():
        v = slave.vars[key]
        if v.type == "Integer":
            slave.fmu.setInteger([v.valueReference], [int(value)])
        else:
            slave.fmu.setReal([v.valueReference], [float(value)])


class Slave:
    """An fmpy FMU2Slave addressed by variable names, initialised with ``parameters``."""

    def __init__(self, path: Path, name: str = "instance", parameters: dict | None = None):
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.unzipdir = extract(str(path))
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self._instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        set_parameters(self, parameters)
        self.fmu.exitInitializationMode()

    def _instantiate(self) -> None:
        self.fmu.instantiate()

    def vrs(self, names):
        return [self.vars[n].valueReference for n in names]

    def set(self, names, values) -> None:
        self.fmu.setReal(self.vrs(names), [float(v) for v in values])

    def get(self, names) -> np.ndarray:
        return np.array(self.fmu.getReal(self.vrs(names)))

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def film_outputs(bearing: JournalBearing, x, y, vx, vy, omega) -> dict[str, float]:
    film = film_force(bearing, x, y, vx, vy, omega)
    return {name: getattr(film, field) for name, field in FILM_FIELDS.items()}


# --------------------------------------------------------------------------
# model description
# --------------------------------------------------------------------------


def test_every_fmu_passes_fmpy_validation(fmus):
    for name, path in fmus.items():
        assert validate_fmu(str(path)) == [], name


def test_model_structure_declares_the_true_dependencies(fmus):
    md = read_model_description(str(fmus["ShortJournalBearing"]))
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert inputs == {"x", "y", "vx", "vy", "omega"}
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps["Fx"] == inputs and deps["Kyy"] == inputs and deps["p_max"] == inputs
    assert deps["x_eval"] == {"x"} and deps["vy_eval"] == {"vy"}
    assert {u.variable.name for u in md.initialUnknowns} == set(OUTPUT_NAMES)

    md = read_model_description(str(fmus["LinearJournalBearing"]))
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps["Fx"] == {"x", "y", "vx", "vy"} and deps["Kxx"] == set()

    md = read_model_description(str(fmus["FiniteJournalBearing"]))
    short = read_model_description(str(fmus["ShortJournalBearing"]))
    ports = {(v.name, v.causality, v.unit) for v in md.modelVariables if v.causality != "parameter"}
    assert ports == {(v.name, v.causality, v.unit) for v in short.modelVariables
                     if v.causality != "parameter"}  # fmt: skip
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps["Fx"] == inputs and deps["p_max"] == inputs and deps["y_eval"] == {"y"}
    params = {v.name: v.type for v in md.modelVariables if v.causality == "parameter"}
    grooves = {"grooves": "Integer"}
    grooves.update({f"groove{k}_{q}": "Real" for k in range(1, 5)
                    for q in ("angle", "width", "pressure", "length")})  # fmt: skip
    assert params == {"diameter": "Real", "length": "Real", "clearance": "Real",
                      "viscosity": "Real", "static_load": "Real", "film_start": "Integer",
                      "eps_max": "Real", "grid_theta": "Integer", "grid_z": "Integer",
                      **grooves}  # fmt: skip

    md = read_model_description(str(fmus["GearShaftStructure"]))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    # no direct feedthrough but the journals' shaft speeds, which follow the drive input
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    assert {n: d for n, d in deps.items() if d} == {
        f"b{b}_omega": ["speed_in"] for b in range(1, 5)
    }
    names = {v.name for v in md.modelVariables}
    for b in range(1, 5):
        for port in ("Fx", "Kxy", "Cyx", "x_eval", "vy_eval", "x", "vy"):
            assert f"b{b}_{port}" in names
    assert {"mesh_force", "transmission_error", "pinion_x", "gear_y"} <= names
    p = SystemParameters()
    assert float(md.defaultExperiment.stepSize) == p.time_step


# --------------------------------------------------------------------------
# default experiments
# --------------------------------------------------------------------------


def test_bearing_simulates_a_journal_orbit(fmus):
    st = static_equilibrium(BEARING_1, (0.0, -2047.0), 700.0)
    t = np.linspace(0.0, 0.01, 101)
    r, w = 0.03 * BEARING_1.clearance, 2 * math.pi * 200.0
    signal = np.array(
        list(zip(t, st.x0 + r * np.cos(w * t), st.y0 + r * np.sin(w * t),
                 -r * w * np.sin(w * t), r * w * np.cos(w * t), strict=True)),
        dtype=[("time", float), ("x", float), ("y", float), ("vx", float), ("vy", float)],
    )  # fmt: skip
    res = simulate_fmu(str(fmus["ShortJournalBearing"]), input=signal)
    assert len(res) > 50 and res["time"][-1] == pytest.approx(0.01)
    assert np.ptp(res["Fx"]) > 10.0  # the orbit moves the force
    for row in res[::10]:
        ref = film_outputs(BEARING_1, row["x_eval"], row["y_eval"], row["vx_eval"],
                           row["vy_eval"], 700.0)  # fmt: skip
        for name, value in ref.items():
            assert row[name] == pytest.approx(value, rel=1e-12, abs=1e-300), name


def test_bearings_rest_at_their_static_equilibrium_by_default(fmus):
    res = simulate_fmu(str(fmus["ShortJournalBearing"]))
    assert res["Fy"][-1] == pytest.approx(2047.0, rel=1e-9)
    assert abs(res["Fx"][-1]) < 1e-6
    res = simulate_fmu(str(fmus["LinearJournalBearing"]), start_values={"static_load_x": 500.0})
    assert res["Fx"][-1] == pytest.approx(-500.0, rel=1e-12)
    assert res["Fy"][-1] == pytest.approx(2047.0, rel=1e-12)


def test_structure_simulates_its_default_experiment(fmus):
    """A bare `fmpy simulate` (inputs never set) runs the structure on its linearised
    bearings: the journals must follow the monolithic stepper on the same linear
    bearings step by step (to 1e-9 of the clearance), not merely stay inside it."""
    res = simulate_fmu(str(fmus["GearShaftStructure"]))
    p = SystemParameters()
    assert len(res) == 129 and res["time"][-1] == pytest.approx(128 * p.time_step)
    names = [f"b{b}_{c}" for b in range(1, 5) for c in ("x", "y")]
    q = np.array([[row[n] for n in names] for row in res])
    model = GearShaftModel(p)
    stepper = StructureStepper(model)
    ref = [stepper.start(model.linear_bearings).position.ravel()]
    ref += [stepper.step(model.linear_bearings).position.ravel() for _ in range(128)]
    np.testing.assert_allclose(q, np.array(ref), rtol=0, atol=1e-9 * 110e-6)
    assert np.ptp(q[:, 0]) > 1e-7  # the unbalance moved the journal: not a frozen output
    assert np.all(res["mesh_force"] > 0)


# --------------------------------------------------------------------------
# exactness and independence
# --------------------------------------------------------------------------


def _random_states(rng, bearing, n):
    for _ in range(n):
        eps, angle = rng.uniform(0.0, 0.95), rng.uniform(-math.pi, math.pi)
        x, y = eps * bearing.clearance * math.cos(angle), eps * bearing.clearance * math.sin(angle)
        vx, vy = rng.normal(scale=0.02, size=2)
        omega = rng.choice([-1.0, 1.0]) * rng.uniform(50.0, 1500.0)
        yield x, y, vx, vy, omega


def _check(slave, bearing, state):
    slave.set(["x", "y", "vx", "vy", "omega"], state)
    got = dict(zip(OUTPUT_NAMES, slave.get(OUTPUT_NAMES), strict=True))
    for name, value in film_outputs(bearing, *state).items():
        assert got[name] == pytest.approx(value, rel=1e-12, abs=1e-300), name
    assert [got[n] for n in ("x_eval", "y_eval", "vx_eval", "vy_eval")] == list(state[:4])


def test_bearing_fmu_equals_film_force_on_random_states(fmus):
    rng = np.random.default_rng(7)
    slave = Slave(fmus["ShortJournalBearing"])
    try:
        for state in _random_states(rng, BEARING_1, 60):
            _check(slave, BEARING_1, state)
    finally:
        slave.close()


def test_bearing_outputs_follow_every_input_change_in_any_read_pattern(fmus):
    """The master reads the ten force outputs as one block and never p_max (computed
    on demand): after each new input set, every partial read must be fresh."""
    rng = np.random.default_rng(11)
    slave = Slave(fmus["ShortJournalBearing"])
    forces = OUTPUT_NAMES[:10]
    try:
        for state in _random_states(rng, BEARING_1, 12):
            slave.set(["x", "y", "vx", "vy", "omega"], state)
            expected = film_outputs(BEARING_1, *state)
            got = slave.get(forces)
            assert got == pytest.approx([expected[n] for n in forces], rel=1e-12)
            assert slave.get(["p_max"])[0] == pytest.approx(expected["p_max"], rel=1e-12)
            slave.set(["vx"], [state[2] + 0.01])  # one input alone: outputs move
            moved = film_outputs(BEARING_1, state[0], state[1], state[2] + 0.01, *state[3:])
            assert slave.get(["Fx", "p_max"]) == pytest.approx(
                [moved["Fx"], moved["p_max"]], rel=1e-12
            )
    finally:
        slave.close()


def test_two_bearing_instances_with_different_parameters_stay_independent(fmus):
    geometry = {"diameter": 0.090, "length": 0.018, "clearance": 110e-6, "viscosity": 0.02}
    a = Slave(fmus["ShortJournalBearing"], "bearing1")
    b = Slave(fmus["ShortJournalBearing"], "bearing3", geometry)
    try:
        rng = np.random.default_rng(3)
        for sa, sb in zip(_random_states(rng, BEARING_1, 10), _random_states(rng, BEARING_3, 10),
                          strict=True):  # fmt: skip
            _check(a, BEARING_1, sa)
            _check(b, BEARING_3, sb)
        assert a.get(["clearance"])[0] == 150e-6 and b.get(["clearance"])[0] == 110e-6
    finally:
        a.close()
        b.close()


# --------------------------------------------------------------------------
# the finite-length bearing FMU
# --------------------------------------------------------------------------


def finite_outputs(bearing: JournalBearing, x, y, vx, vy, omega, table=None) -> dict[str, float]:
    film = finite_film_force(bearing, x, y, vx, vy, omega, table=table)
    return {name: getattr(film, field) for name, field in FILM_FIELDS.items()}


def test_finite_bearing_fmu_equals_the_table_film_force_on_random_states(fmus):
    """Both paper geometries, both senses of rotation, ε up to 0.95: the FMU's 14
    outputs equal finite_film_force on the default table (catches a swapped
    parameter, a table of another L/D or options, a stale cached output list)."""
    rng = np.random.default_rng(17)
    geometry = {"diameter": 0.090, "length": 0.018, "clearance": 110e-6, "viscosity": 0.02}
    one = Slave(fmus["FiniteJournalBearing"], "bearing1")
    three = Slave(fmus["FiniteJournalBearing"], "bearing3", geometry)
    try:
        for slave, bearing in ((one, BEARING_1), (three, BEARING_3)):
            for state in _random_states(rng, bearing, 40):
                slave.set(["x", "y", "vx", "vy", "omega"], state)
                got = dict(zip(OUTPUT_NAMES, slave.get(OUTPUT_NAMES), strict=True))
                for name, value in finite_outputs(bearing, *state).items():
                    assert got[name] == pytest.approx(value, rel=1e-12, abs=1e-300), name
                assert [got[n] for n in ("x_eval", "y_eval", "vx_eval", "vy_eval")] == list(
                    state[:4]
                )
        # the finite film differs from the short one at the same state (by several %)
        state = (0.0, -0.9 * BEARING_1.clearance, 0.0, 0.0, 700.0)
        one.set(["x", "y", "vx", "vy", "omega"], state)
        short = film_force(BEARING_1, *state)
        assert abs(one.get(["Fy"])[0] / short.fy - 1.0) > 0.02
    finally:
        one.close()
        three.close()


def test_finite_bearing_rests_at_its_own_static_equilibrium_by_default(fmus):
    res = simulate_fmu(str(fmus["FiniteJournalBearing"]))
    assert res["Fy"][-1] == pytest.approx(2047.0, rel=1e-9)
    assert abs(res["Fx"][-1]) < 1e-6
    st = finite_static_equilibrium(BEARING_1, (0.0, -2047.0), 700.0)
    assert res["eps"][-1] == pytest.approx(st.eps, rel=1e-12)
    # the short bearing sits elsewhere (ε 0.916): catches a short-bearing static start
    assert abs(st.eps - static_equilibrium(BEARING_1, (0.0, -2047.0), 700.0).eps) > 5e-3


def test_grooved_finite_bearing_fmu_equals_the_direct_grooved_solve(fmus):
    """Groove parameters reach the physics (catches a groove dropped, a unit slip
    deg/rad, or the table used for a grooved bearing): the outputs equal
    finite_film_force_direct with the same grooves, and the unset inputs rest at the
    grooved static equilibrium."""
    from cosim.physics.finite_bearing import Groove, finite_film_force_direct

    grid = ReynoldsGrid(48, 6)
    params = {
        "grooves": 2, "groove1_angle": math.radians(90.0), "groove1_width": math.radians(30.0),
        "groove1_pressure": 1e5, "groove2_angle": math.radians(270.0),
        "groove2_width": math.radians(10.0), "grid_theta": grid.n_theta, "grid_z": grid.n_z,
    }  # fmt: skip
    grooves = [Groove(math.radians(90.0), math.radians(30.0), 1e5),
               Groove(math.radians(270.0), math.radians(10.0))]  # fmt: skip
    slave = Slave(fmus["FiniteJournalBearing"], "grooved", params)
    try:
        st = finite_static_equilibrium(BEARING_1, (0.0, -2047.0), 700.0, model="direct",
                                       grid=grid, grooves=grooves)  # fmt: skip
        x, y, fy = slave.get(["x", "y", "Fy"])
        assert (x, y) == pytest.approx((st.x0, st.y0), rel=1e-12)
        assert fy == pytest.approx(2047.0, rel=1e-9)
        state = (1e-5, -6e-5, 0.001, 0.0, 700.0)
        slave.set(["x", "y", "vx", "vy", "omega"], state)
        film = finite_film_force_direct(BEARING_1, *state, grid=grid, grooves=grooves)
        plain = finite_film_force(BEARING_1, *state)
        got = dict(zip(OUTPUT_NAMES, slave.get(OUTPUT_NAMES), strict=True))
        for name, field in FILM_FIELDS.items():
            assert got[name] == pytest.approx(getattr(film, field), rel=1e-12, abs=1e-12), name
        # the grooves matter here (3 % of the force)
        assert math.hypot(got["Fx"] - plain.fx, got["Fy"] - plain.fy) > 0.02 * math.hypot(
            plain.fx, plain.fy
        )
    finally:
        slave.close()


def test_finite_bearing_answers_nan_beyond_its_table_and_says_so(fmus):
    """ε ≥ eps_max (0.99, the table's range) and the wall: NaN forces and tangents,
    the true ε and h_min, an error message naming the table's limit; the instance
    answers again inside the range (no fmi2Fatal)."""
    slave = LoggedSlave(fmus["FiniteJournalBearing"], "beyond")
    c = BEARING_1.clearance
    try:
        slave.set(["x", "y", "vx", "vy"], [0.0, -0.992 * c, 0.0, 0.0])
        out = dict(zip(OUTPUT_NAMES, slave.get(OUTPUT_NAMES), strict=True))
        assert all(math.isnan(out[n]) for n in OUTPUT_NAMES[:10])
        assert out["eps"] == pytest.approx(0.992, rel=1e-12)
        assert out["h_min"] == pytest.approx(0.008 * c, rel=1e-9)
        assert any("beyond the finite-bearing table" in e and "eps < 0.99" in e
                   for e in slave.errors()), slave.messages  # fmt: skip
        slave.set(["y"], [-1.01 * c])
        assert math.isnan(slave.get(["Fy"])[0])
        assert any("wall" in e for e in slave.errors()), slave.messages
        slave.set(["y"], [-0.98 * c])
        expected = finite_outputs(BEARING_1, 0.0, -0.98 * c, 0.0, 0.0, 700.0)
        assert slave.get(["Fy"])[0] == pytest.approx(expected["Fy"], rel=1e-12)
    finally:
        slave.close()


def test_finite_bearing_fmu_ships_the_paper_tables_and_starts_without_building_one(fmus, tmp_path):
    """The FMU (and the structure, for film_model = 1) carries the default tables of
    L/D 0.2 and 0.5, identical to the cache's. Run in a fresh process with an empty
    $COSIM_CACHE, the FMU evaluates both L/D without building a table (nothing
    written to the cache's finite_bearing folder, scipy.interpolate never loaded)
    and gives the numbers of those tables."""
    for name in ("FiniteJournalBearing", "GearShaftStructure"):
        with zipfile.ZipFile(fmus[name]) as zf:
            shipped = sorted(n for n in zf.namelist() if n.startswith("resources/finite_bearing/"))
        assert [Path(n).name.split("-")[1] for n in shipped] == ["LD0.2", "LD0.5"], name
    rows = []
    for ld in (0.2, 0.5):
        b = JournalBearing(0.070, ld * 0.070, 150e-6, 0.02)
        state = (1e-5, -1.3e-4, 2e-3, -1e-3, 700.0)
        rows.append([ld, finite_film_force(b, *state).fy])
    script = textwrap.dedent(f"""
        import json, sys
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        path = {str(fmus["FiniteJournalBearing"])!r}
        md = read_model_description(path)
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        out = []
        for ld, _ in {rows!r}:
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.setReal([vr["length"]], [ld * 0.070])
            fmu.exitInitializationMode()
            fmu.setReal([vr[n] for n in ("x", "y", "vx", "vy")], [1e-5, -1.3e-4, 2e-3, -1e-3])
            out.append(fmu.getReal([vr["Fy"]])[0])
            fmu.terminate()
            fmu.freeInstance()
        print(json.dumps([out, "scipy.interpolate" in sys.modules]))
    """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["COSIM_CACHE"] = str(tmp_path / "cache")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=env, cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    import json

    forces, interpolate = json.loads(done.stdout.strip().splitlines()[-1])
    assert forces == pytest.approx([fy for _, fy in rows], rel=1e-12)
    assert not interpolate
    assert not (tmp_path / "cache" / "finite_bearing").exists()


def test_finite_bearing_builds_a_table_it_does_not_ship_and_warns_about_c_hosts(
    fmus, tmp_path, monkeypatch
):
    """Options without a shipped or cached table (a coarse grid here, to keep the
    build short): the FMU builds the table at initialisation, warns that this loads
    scipy.interpolate, and answers from that table — not from the default one."""
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "cache"))
    options = {"grid_theta": 24, "grid_z": 3, "film_start": 1}
    slave = LoggedSlave(fmus["FiniteJournalBearing"], "coarse", options)
    try:
        assert any("building it now" in w and "scipy.interpolate" in w and "C host" in w
                   for w in slave.warnings()), slave.messages  # fmt: skip
        assert len(list((tmp_path / "cache" / "finite_bearing").glob("*.npz"))) == 1  # cached
        table = finite_bearing_table(0.2, grid=ReynoldsGrid(24, 3), film_start="max_film")
        state = (2e-5, -1.2e-4, 1e-3, 0.0, 700.0)
        slave.set(["x", "y", "vx", "vy", "omega"], state)
        expected = finite_outputs(BEARING_1, *state, table=table)
        default = finite_outputs(BEARING_1, *state)
        assert slave.get(["Fx", "Fy", "Kxx"]) == pytest.approx(
            [expected["Fx"], expected["Fy"], expected["Kxx"]], rel=1e-12
        )
        assert abs(expected["Fy"] / default["Fy"] - 1.0) > 1e-4  # (so the check can fail)
    finally:
        slave.close()


@pytest.mark.parametrize(
    "option, message",
    [({"film_start": 2}, "film_start = 2 is unknown: 0 = free"),
     ({"eps_max": 0.999}, "eps_max must be in (0, 0.995]"),
     ({"grid_theta": 25}, "n_theta must be an even integer >= 8")],
)  # fmt: skip
def test_finite_bearing_refuses_a_bad_table_option_at_initialisation_with_its_message(
    fmus, option, message
):
    from cosim.errors import CosimError
    from cosim.master.fmu_components import FMUInstance

    with pytest.raises(CosimError) as failed:
        FMUInstance(fmus["FiniteJournalBearing"], "bad", option)
    assert "exitInitializationMode" in str(failed.value)
    assert message in str(failed.value)


# --------------------------------------------------------------------------
# state save / restore
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name", ["ShortJournalBearing", "LinearJournalBearing", "FiniteJournalBearing"]
)
def test_bearing_state_restore_is_exact(fmus, name):
    slave = Slave(fmus[name])
    inputs = ["x", "y", "vx", "vy"]
    try:
        slave.set(inputs, [1e-5, -1.2e-4, 0.01, -0.02])
        slave.fmu.doStep(0.0, 1e-4)
        before = slave.get(OUTPUT_NAMES)
        state = slave.fmu.getFMUstate()
        blob = slave.fmu.serializeFMUstate(state)
        slave.set(inputs, [-3e-5, -0.9e-4, -0.03, 0.0])
        slave.fmu.doStep(1e-4, 1e-4)
        assert not np.array_equal(slave.get(OUTPUT_NAMES), before)
        slave.fmu.setFMUstate(state)
        assert np.array_equal(slave.get(OUTPUT_NAMES), before)
        slave.set(inputs, [0.0, 0.0, 0.0, 0.0])
        restored = slave.fmu.deSerializeFMUstate(blob)
        slave.fmu.setFMUstate(restored)
        assert np.array_equal(slave.get(OUTPUT_NAMES), before)
        slave.fmu.freeFMUstate(state)
        slave.fmu.freeFMUstate(restored)
    finally:
        slave.close()


STRUCTURE_OUT = [f"b{b}_{c}" for b in range(1, 5) for c in ("x", "y", "vx", "vy")] + [
    "mesh_force", "transmission_error", "pinion_x", "pinion_y", "gear_x", "gear_y",
]  # fmt: skip


def test_structure_state_restore_is_exact(fmus):
    slave = Slave(fmus["GearShaftStructure"])
    h = SystemParameters().time_step
    try:
        for n in range(3):
            slave.fmu.doStep(n * h, h)
        state = slave.fmu.getFMUstate()
        blob = slave.fmu.serializeFMUstate(state)
        slave.set(["b1_Fx", "b3_Kyy"], [50.0, 1e8])
        slave.fmu.doStep(3 * h, h)
        slave.fmu.doStep(4 * h, h)
        first = slave.get(STRUCTURE_OUT)
        for saved in (state, slave.fmu.deSerializeFMUstate(blob)):
            slave.fmu.setFMUstate(saved)
            slave.set(["b1_Fx", "b3_Kyy"], [50.0, 1e8])
            slave.fmu.doStep(3 * h, h)
            slave.fmu.doStep(4 * h, h)
            assert np.array_equal(slave.get(STRUCTURE_OUT), first)
            slave.fmu.freeFMUstate(saved)
    finally:
        slave.close()


def test_structure_state_restore_is_exact_on_a_speed_ramp(fmus):
    """A run-up through speed_in: the saved state holds the drive's state too (angle
    phase, speed, torque), so steps repeated from a restored state (in memory and
    serialised) give the same outputs bit for bit; the drive left at its later
    speed would change the mesh phase and the unbalance."""
    slave = Slave(fmus["GearShaftStructure"])
    h = SystemParameters().time_step
    try:
        for n in range(3):
            slave.set(["speed_in"], [700.0 + 20.0 * (n + 1)])
            slave.fmu.doStep(n * h, h)
        state = slave.fmu.getFMUstate()
        blob = slave.fmu.serializeFMUstate(state)

        def two_more_steps():
            for n in (3, 4):
                slave.set(["speed_in"], [700.0 + 20.0 * (n + 1)])
                slave.fmu.doStep(n * h, h)
            return slave.get(STRUCTURE_OUT + ["b1_omega"])

        first = two_more_steps()
        assert first[-1] == 800.0
        for saved in (state, slave.fmu.deSerializeFMUstate(blob)):
            slave.fmu.setFMUstate(saved)
            assert np.array_equal(two_more_steps(), first)
            slave.fmu.freeFMUstate(saved)
    finally:
        slave.close()


def test_structure_film_model_sets_its_static_state_geometry_and_damping_basis(fmus):
    """film_model = 1: the structure's start (journal outputs at t = 0), its default
    bearing inputs (static forces and tangents) and the steps of a few Newmark
    steps on them are those of GearShaftModel(film_model="finite") — the finite
    static eccentricities (0.928 / 0.935, the short ones 0.916 / 0.923) and its
    modal damping. Catches a parameter that only relabels the short model."""
    from cosim.fmi.system import static_bearing_inputs

    params = SystemParameters(film_model="finite")
    model = GearShaftModel(params)
    stepper = StructureStepper(model)
    stepper.start(model.linear_bearings)
    ref = [stepper.step(model.linear_bearings).position for _ in range(4)]
    slave = Slave(fmus["GearShaftStructure"], parameters={"film_model": 1})
    names = [f"b{b}_{f}" for b in range(1, 5) for f in INPUT_FIELDS]
    h = params.time_step
    try:
        start = _journal(slave)
        assert slave.get(names) == pytest.approx(static_bearing_inputs(model).ravel(), rel=1e-12)
        for k in range(4):
            slave.fmu.doStep(k * h, h)
        end = _journal(slave)
    finally:
        slave.close()
    statics = np.array([[st.x0, st.y0] for st in model.static.bearing_static])
    np.testing.assert_allclose(start, statics, rtol=0, atol=1e-12 * 150e-6)
    eps = np.hypot(*start.T) / CLEARANCES
    # the direct Reynolds solve's equilibrium under the structure's bearing loads (not
    # the table the FMU searched with: to its 1e-3 in ε), clear of the short bearing's
    loads, speeds = model.static.loads, [params.bearing_speed(b) for b in range(4)]
    direct = [finite_static_equilibrium(params.bearings[b], loads[b], speeds[b], model="direct").eps
              for b in range(4)]  # fmt: skip
    short = [static_equilibrium(params.bearings[b], loads[b], speeds[b]).eps for b in range(4)]
    np.testing.assert_allclose(eps, direct, atol=1e-3)
    assert np.all(eps - np.array(short) > 5e-3), (eps, short)
    assert np.max(np.abs(end - ref[-1]) / CLEARANCES[:, None]) < 1e-12


def test_structure_refuses_an_unknown_film_model(fmus):
    from cosim.errors import CosimError
    from cosim.master.fmu_components import FMUInstance

    with pytest.raises(CosimError, match="film_model = 2 is unknown: 0 = short, 1 = finite"):
        FMUInstance(fmus["GearShaftStructure"], "structure", {"film_model": 2})


def test_structure_takes_single_inputs_after_a_full_set(fmus):
    """The master sets all 56 bearing inputs at once; an importer may then set
    one alone (the full set switches the slave to a shared all-set mask)."""
    from cosim.master.fmu_components import STRUCTURE_BEARING_INPUTS

    slave = Slave(fmus["GearShaftStructure"])
    names = [f"b{b}_{f}" for b in range(1, 5) for f in STRUCTURE_BEARING_INPUTS]
    try:
        values = slave.get(names)
        slave.set(names, values)
        slave.set(["b2_Fy"], [-1234.5])
        slave.set(["b2_Fy", "b4_Kxx"], [-1000.0, 2e8])
        assert slave.get(["b2_Fy", "b4_Kxx", "b1_Fx"]).tolist() == [-1000.0, 2e8, values[0]]
    finally:
        slave.close()


# --------------------------------------------------------------------------
# co-simulation loop = monolithic solver
# --------------------------------------------------------------------------

STEPS = 64


def test_newton_cosimulation_through_fmpy_reproduces_the_monolithic_solver(fmus):
    params = SystemParameters()
    model = GearShaftModel(params)
    reference = StructureStepper(model)
    reference.start(model.nonlinear_bearings)
    ref = np.array([reference.step(model.nonlinear_bearings).position for _ in range(STEPS)])

    clearance = np.array([b.clearance for b in params.bearings])
    pos = [f"b{b}_{c}" for b in range(1, 5) for c in ("x", "y")]
    vel = [f"b{b}_{c}" for b in range(1, 5) for c in ("vx", "vy")]
    fields = ("Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy",
              "x_eval", "y_eval", "vx_eval", "vy_eval")  # fmt: skip
    inputs = [f"b{b}_{f}" for b in range(1, 5) for f in fields]
    slave = Slave(fmus["GearShaftStructure"])
    h, t = params.time_step, 0.0
    iterations, worst = [], 0.0
    try:
        q, v = slave.get(pos).reshape(4, 2), slave.get(vel).reshape(4, 2)
        for n in range(STEPS):
            saved = slave.fmu.getFMUstate()
            for k in range(1, 21):  # noqa: B007 - k is the iteration count
                values = []
                for b in range(4):
                    s = film_force(params.bearings[b], *q[b], *v[b], params.bearing_speed(b))
                    values += [s.fx, s.fy, s.kxx, s.kxy, s.kyx, s.kyy,
                               s.cxx, s.cxy, s.cyx, s.cyy, *q[b], *v[b]]  # fmt: skip
                slave.set(inputs, values)
                slave.fmu.doStep(t, h)
                q_new, v_new = slave.get(pos).reshape(4, 2), slave.get(vel).reshape(4, 2)
                change = np.max(np.abs(q_new - q) / clearance[:, None])
                q, v = q_new, v_new
                if change < 1e-12:
                    break
                slave.fmu.setFMUstate(saved)
            else:
                pytest.fail(f"step {n}: coupling did not converge (last change {change:.3g} C)")
            slave.fmu.freeFMUstate(saved)
            iterations.append(k)
            t += h
            error = np.max(np.abs(q - ref[n]) / clearance[:, None])
            worst = max(worst, error)
            assert error < 1e-9, f"step {n}: |q - q_monolithic| = {error:.3g} C"
    finally:
        slave.close()
    print("coupling iterations per step", iterations, "max error", worst)
    assert max(iterations) <= 8


# --------------------------------------------------------------------------
# self-contained: the FMUs run on the cosim copy in their resources
# --------------------------------------------------------------------------


def test_fmus_import_their_bundled_cosim_copy(fmus, tmp_path):
    """Without cosim installed, the FMUs run the cosim they bundle, from its copy in
    the user cache keyed by its content (one copy for all three: same sources)."""
    runs = [(str(p), 4e-4 if "Bearing" in n else 4.4e-5) for n, p in fmus.items()]
    script = textwrap.dedent(
        f"""
        import importlib.util, json, sys
        from pathlib import Path
        src = Path({str(SRC)!r}).resolve()
        sys.path[:] = [p for p in sys.path if not p or Path(p).resolve() != src]
        assert importlib.util.find_spec("cosim") is None, "cosim still importable"
        from fmpy import simulate_fmu
        files = []
        for fmu, stop in {runs!r}:
            res = simulate_fmu(fmu, stop_time=stop)
            assert len(res) >= 3
            files.append(sys.modules["cosim"].__file__)
        print(json.dumps(files), flush=True)
        """
    )
    cache = tmp_path / "cache"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["COSIM_CACHE"] = str(cache)
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    # exit 0 also says the interpreter's teardown survived the FMUs' wrapper (patched)
    assert done.returncode == 0, done.stderr[-3000:]
    import json

    files = [Path(f) for f in json.loads(done.stdout.strip().splitlines()[-1])]
    (bundle,) = (cache / "bundles").iterdir()
    ids = {zipfile.ZipFile(p).read("resources/cosim_bundle_id.txt").strip() for p in fmus.values()}
    assert ids == {bundle.name.removeprefix("cosim-").encode()}
    for f in files:
        assert not f.is_relative_to(SRC) and f.is_relative_to(bundle), f


# --------------------------------------------------------------------------
# communication steps other than the Newmark step (importers choose them)
# --------------------------------------------------------------------------

INPUT_FIELDS = ("Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy",
                "x_eval", "y_eval", "vx_eval", "vy_eval")  # fmt: skip
CLEARANCES = np.array([b.clearance for b in SystemParameters().bearings])


def _linearisation_away_from_static(model):
    """Bearing inputs linearised about a point off the static state (film forces
    and tangents of the short bearing there): (BearingLinearisation, flat inputs)."""
    from cosim.physics.dynamics import BearingLinearisation

    rng = np.random.default_rng(7)
    p = model.params
    rows = []
    for b, st in enumerate(model.static.bearing_static):
        x, y = st.x0 + 2e-6 * rng.normal(), st.y0 + 2e-6 * rng.normal()
        vx, vy = 1e-4 * rng.normal(), 1e-4 * rng.normal()
        film = film_force(p.bearings[b], x, y, vx, vy, p.bearing_speed(b))
        rows.append([film.fx, film.fy, film.kxx, film.kxy, film.kyx, film.kyy,
                     film.cxx, film.cxy, film.cyx, film.cyy, x, y, vx, vy])  # fmt: skip
    u = np.array(rows)
    lin = BearingLinearisation(
        force=u[:, 0:2], stiffness=u[:, 2:6].reshape(4, 2, 2),
        damping=u[:, 6:10].reshape(4, 2, 2), position=u[:, 10:12], velocity=u[:, 12:14],
    )  # fmt: skip
    return lin, u.ravel()


def _journal(slave) -> np.ndarray:
    return slave.get([f"b{b}_{q}" for b in range(1, 5) for q in ("x", "y")]).reshape(4, 2)


@pytest.mark.parametrize("inputs", ["unset", "linearised"])
def test_structure_keeps_its_newmark_step_whatever_the_communication_step(fmus, inputs):
    """32 steps of 2Δt equal 64 steps of Δt (to 1e-12 C: taken as one Newmark step
    of 2Δt they are 5.6e-4 C apart); a step of 1.5Δt is two Newmark steps of
    0.75Δt, as the monolithic stepper computes them, not one of 1.5Δt. Inputs left
    unset are the static linearised bearings; set ones are a linearisation about
    another point, held over the sub-steps."""
    params = SystemParameters()
    model = GearShaftModel(params)
    h = params.time_step
    lin, flat = _linearisation_away_from_static(model)
    bearings = model.linear_bearings if inputs == "unset" else lin
    names = [f"b{b}_{f}" for b in range(1, 5) for f in INPUT_FIELDS]

    def run(steps, size):
        slave = Slave(fmus["GearShaftStructure"])
        try:
            if inputs == "linearised":
                slave.set(names, flat)
            t = 0.0
            for _ in range(steps):
                slave.fmu.doStep(t, size)
                t += size
            return _journal(slave), slave.get(STRUCTURE_OUT)
        finally:
            slave.close()

    fine, fine_all = run(64, h)
    coarse, coarse_all = run(32, 2 * h)
    assert np.max(np.abs(coarse - fine) / CLEARANCES[:, None]) < 1e-12
    assert np.allclose(coarse_all, fine_all, rtol=1e-9, atol=1e-12)

    stepper = StructureStepper(model)
    stepper.start(model.linear_bearings)
    long = [stepper.step(bearings, dt=2 * h) for _ in range(32)][-1].position
    assert np.max(np.abs(long - fine) / CLEARANCES[:, None]) > 1e-9  # (so the check can fail)

    odd, _ = run(1, 1.5 * h)
    stepper.start(model.linear_bearings)
    two = [stepper.step(bearings, dt=0.75 * h) for _ in range(2)][-1].position
    stepper.start(model.linear_bearings)
    one = stepper.step(bearings, dt=1.5 * h).position
    assert np.max(np.abs(odd - two) / CLEARANCES[:, None]) < 1e-12
    assert np.max(np.abs(one - two) / CLEARANCES[:, None]) > 1e-9  # (so the check can fail)


def test_a_remainder_step_leaves_the_structure_as_it_is(fmus):
    """Importers accumulate time and end on a step of ~1e-17 s: it changes no
    output (taken as a Newmark step it doubled the mesh force, 3187 -> 6374 N), and
    the run goes on from there as if it had not been: the next step is the 41st of
    a run without the remainder, and nothing is logged (catches a remainder that
    moves the structure's clock or state, or that is answered with a warning)."""
    h = SystemParameters().time_step
    slave = LoggedSlave(fmus["GearShaftStructure"], "remainder")
    clean = Slave(fmus["GearShaftStructure"], "clean")
    try:
        t = 0.0
        for _ in range(40):
            slave.fmu.doStep(t, h)
            clean.fmu.doStep(t, h)
            t += h
        before = slave.get(STRUCTURE_OUT)
        slave.fmu.doStep(t, 1e-17)
        after = slave.get(STRUCTURE_OUT)
        assert np.allclose(after, before, rtol=1e-9, atol=0.0)
        slave.fmu.doStep(t + 1e-17, h)
        clean.fmu.doStep(t, h)
        moved = slave.get(STRUCTURE_OUT)
        np.testing.assert_allclose(moved, clean.get(STRUCTURE_OUT), rtol=1e-9)
        assert not np.allclose(moved, before, rtol=1e-6, atol=0.0)  # (a step was taken)
        assert not slave.warnings() and not slave.errors(), slave.messages
    finally:
        slave.close()
        clean.close()


def test_structure_outputs_each_journals_shaft_speed(fmus):
    slave = Slave(fmus["GearShaftStructure"], parameters={"speed": 500.0})
    try:
        omega = slave.get([f"b{b}_omega" for b in range(1, 5)])
    finally:
        slave.close()
    ratio = 26 / 157
    np.testing.assert_allclose(omega, [500.0, 500.0, -500.0 * ratio, -500.0 * ratio], rtol=1e-15)


# --------------------------------------------------------------------------
# importers that do it wrong get told, and the instance stays usable
# --------------------------------------------------------------------------


class LoggedSlave(Slave):
    """A Slave whose FMU log messages are collected in ``messages`` (status, text)."""

    def __init__(self, path: Path, name: str = "instance", parameters: dict | None = None):
        self.messages: list[tuple[int, str]] = []
        super().__init__(path, name, parameters)

    def _instantiate(self) -> None:
        from fmpy.fmi2 import (
            defaultCallbacks,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        def logger(env, instance, status, category, message):  # pythonfmu formats it itself
            self.messages.append((status, message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(logger)  # (kept alive with the instance)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._logger
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)

    def errors(self) -> list[str]:
        return [text for status, text in self.messages if status == 3]  # fmi2Error

    def warnings(self) -> list[str]:
        return [text for status, text in self.messages if status == 1]  # fmi2Warning


def test_structure_initialised_twice_without_reset_refuses_steps_until_reset(fmus):
    """The importer's second setupExperiment/enterInitializationMode (no fmi2Reset)
    is logged as an error saying so; doStep is refused (fmi2Discard: pythonfmu 0.7
    cannot return fmi2Error from Python) instead of drifting on from the old state
    with a warning. fmi2Reset or a restored state makes it usable again."""
    from fmpy.fmi1 import FMICallException

    h = SystemParameters().time_step
    slave = LoggedSlave(fmus["GearShaftStructure"], "twice")
    try:
        for k in range(3):
            slave.fmu.doStep(k * h, h)
        saved = slave.fmu.getFMUstate()
        fresh_run = slave.get(STRUCTURE_OUT)
        slave.fmu.setupExperiment(startTime=0.0)
        slave.fmu.enterInitializationMode()
        slave.fmu.exitInitializationMode()
        assert any("without fmi2Reset" in e and "twice" in e for e in slave.errors()), (
            slave.messages
        )
        with pytest.raises(FMICallException) as refused:
            slave.fmu.doStep(0.0, h)
        assert refused.value.status == 2  # fmi2Discard
        assert not [text for status, text in slave.messages if status == 1]  # no warnings
        # a restored state: the run goes on from it
        slave.fmu.setFMUstate(saved)
        slave.fmu.freeFMUstate(saved)
        slave.fmu.doStep(3 * h, h)
        # fmi2Reset: a new start
        slave.fmu.reset()
        slave.fmu.setupExperiment(startTime=0.0)
        slave.fmu.enterInitializationMode()
        slave.fmu.exitInitializationMode()
        for k in range(3):
            slave.fmu.doStep(k * h, h)
        np.testing.assert_array_equal(slave.get(STRUCTURE_OUT), fresh_run)
    finally:
        slave.close()


@pytest.mark.parametrize(
    "name", ["ShortJournalBearing", "LinearJournalBearing", "FiniteJournalBearing"]
)
def test_bearing_fed_nan_says_so_and_answers_again_when_fed_numbers(fmus, name):
    """A NaN input (an upstream FMU failed and the importer went on) gives NaN
    force outputs and an error message naming the input, not fmi2Fatal (which
    would forbid every later call on the instance)."""
    slave = LoggedSlave(fmus[name], "nanfed")
    try:
        good = slave.get(["Fx", "Fy"])
        slave.set(["x"], [math.nan])
        bad = slave.get(["Fx", "Fy", "Kxx"])
        assert np.all(np.isnan(bad))
        assert any("x = nan" in e and "not finite" in e for e in slave.errors()), slave.messages
        x0 = slave.get(["x_eval"])  # the echo of the NaN input
        assert math.isnan(x0[0])
        if name == "FiniteJournalBearing":
            st = finite_static_equilibrium(BEARING_1, (0.0, -2047.0), 700.0)
        else:
            st = static_equilibrium(BEARING_1, (0.0, -2047.0), 700.0)
        slave.set(["x"], [st.x0])
        np.testing.assert_allclose(slave.get(["Fx", "Fy"]), good, rtol=1e-9, atol=1e-6)
    finally:
        slave.close()


@pytest.mark.parametrize("script", sorted(FMU_SCRIPTS.values()))
def test_slaves_keep_scipys_uarray_out_of_the_embedded_interpreter(script):
    """Importing a slave (as pythonfmu's wrapper does) must not load the modules of
    FMU_FORBIDDEN_MODULES: scipy's _uarray made the Compliance Checker crash at exit
    (exit 139 in 3 of 3 runs) once the finite bearing's scipy.optimize/interpolate
    imports reached the structure and linear bearing FMUs. Catches such an import
    coming back at module level anywhere in what a slave imports."""
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(fmus_dir())!r})
        import {Path(script).stem}
        print(",".join(m for m in {FMU_FORBIDDEN_MODULES!r} if m in sys.modules))
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "", f"{script} imports {done.stdout.strip()}"


@pytest.mark.parametrize(
    "name, parameters",
    [("GearShaftStructure", {"film_model": 1}), ("GearShaftStructure", {}),
     ("FiniteJournalBearing", {}), ("FiniteJournalBearing", {"length": 0.035}),
     ("ShortJournalBearing", {}), ("LinearJournalBearing", {}),
     ("RollingElementBearing", {"kind": 1})],
)  # fmt: skip
def test_fmus_keep_scipys_uarray_out_while_they_initialise_and_run(fmus, name, parameters):
    """The same, for what the FMUs do after the import: initialisation (the structure's
    static state and modal basis on either film model; the finite bearing's table
    lookup and static search, at both shipped L/D), steps and every output. Catches a
    lazy scipy.optimize or scipy.interpolate import on those paths (the finite static
    search by Brent did)."""
    code = textwrap.dedent(f"""
        import sys
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        forbidden = {FMU_FORBIDDEN_MODULES!r}
        assert not [m for m in forbidden if m in sys.modules], "the host loaded them"
        path = {str(fmus[name])!r}
        md = read_model_description(path)
        var = {{v.name: v for v in md.modelVariables}}
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="run")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for key, value in {parameters!r}.items():
            v = var[key]
            (fmu.setInteger if v.type == "Integer" else fmu.setReal)([v.valueReference], [value])
        fmu.exitInitializationMode()
        outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        for k in range(3):
            fmu.doStep(k * 1e-5, 1e-5)
            fmu.getReal(outputs)
        fmu.terminate()
        fmu.freeInstance()
        print(",".join(m for m in forbidden if m in sys.modules))
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1:] in ([], [""]), done.stdout


# The SI unit each port must declare, written from the physics (DESIGN §3, §6), not
# read off the FMUs: a port's quantity from its name.
PORT_UNITS = {
    "x": "m", "y": "m", "x_eval": "m", "y_eval": "m", "h_min": "m", "pinion_x": "m",
    "pinion_y": "m", "gear_x": "m", "gear_y": "m", "transmission_error": "m",
    "vx": "m/s", "vy": "m/s", "vx_eval": "m/s", "vy_eval": "m/s",
    "Fx": "N", "Fy": "N", "mesh_force": "N", "static_mesh_force_max": "N",
    "Kxx": "N/m", "Kxy": "N/m", "Kyx": "N/m", "Kyy": "N/m",
    "Cxx": "N.s/m", "Cxy": "N.s/m", "Cyx": "N.s/m", "Cyy": "N.s/m",
    "omega": "rad/s", "attitude_angle": "rad", "eps": "1", "p_max": "Pa",
    "loaded_elements": "1", "q_max": "N", "delta_max": "m", "cage_angle": "rad",
    "speed_in": "rad/s", "torque_in": "N.m",
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(FMU_SCRIPTS))
def test_every_real_port_declares_the_si_unit_of_its_quantity(fmus, name):
    """Catches a stiffness declared in N, a damping in N/m, or a unit lost in the
    modelDescription rewrite (an importer converts, or refuses, by these units)."""
    md = read_model_description(str(fmus[name]))
    ports = [v for v in md.modelVariables if v.type == "Real" and v.causality != "parameter"]
    assert ports
    for v in ports:
        quantity = (
            v.name.split("_", 1)[1] if v.name[:1] == "b" and v.name[1:2].isdigit() else v.name
        )
        assert v.unit == PORT_UNITS[quantity], (name, v.name, v.unit)


@pytest.mark.parametrize("name", ["ShortJournalBearing", "FiniteJournalBearing"])
def test_bearing_with_no_static_start_answers_nan_and_says_why(fmus, name):
    """x, y never set and a static_load the film cannot carry: the outputs are NaN
    with the reason logged, and the instance lives on (it was an UnboundLocalError,
    i.e. fmi2Fatal, in ShortJournalBearing). Setting x, y gives numbers again."""
    slave = LoggedSlave(fmus[name], "overloaded", {"static_load": 1e9})
    try:
        assert all(math.isnan(v) for v in slave.get(["Fx", "Fy", "Kxx", "Cyy"]))
        assert any("1e+09" in e or "cannot carry" in e for e in slave.errors()), slave.messages
        state = (0.0, -0.5 * BEARING_1.clearance, 0.0, 0.0, 700.0)  # vx, vy, omega: defaults
        slave.set(["x", "y"], state[:2])
        film = finite_outputs if name == "FiniteJournalBearing" else film_outputs
        expected = film(BEARING_1, *state)
        got = dict(zip(OUTPUT_NAMES, slave.get(OUTPUT_NAMES), strict=True))
        for port in ("Fx", "Fy", "Kxx", "Cyy"):  # the film at that state, not a stale answer
            assert got[port] == pytest.approx(expected[port], rel=1e-12), port
    finally:
        slave.close()
