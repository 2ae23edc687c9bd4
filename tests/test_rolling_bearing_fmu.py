"""The RollingElementBearing FMU through fmpy: its outputs are
cosim.physics.rolling_bearing's at the same inputs and cage angle, the cage
follows the FMU's time and omega, the FMU state carries the cage angle; and the
FMU Compliance Checker runs it clean once."""

import math
import os
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from shared_tools import compliance_check, tool

from cosim.fmi.build import build_fmu
from cosim.physics.rolling_bearing import RollingBearing, rolling_force, static_equilibrium

NAME = "RollingElementBearing"
FORCE_PORTS = ["Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy"]
DIAGNOSTICS = ["loaded_elements", "q_max", "delta_max", "cage_angle"]


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> Path:
    return build_fmu(NAME, tmp_path_factory.mktemp("fmus")).path


class Instance:
    """An initialised instance addressed by variable names."""

    def __init__(self, path: Path, parameters: dict) -> None:
        md = read_model_description(str(path))
        self.vars = {v.name: v for v in md.modelVariables}
        self.fmu = FMU2Slave(
            guid=md.guid, unzipDirectory=extract(str(path)),
            modelIdentifier=md.coSimulation.modelIdentifier, instanceName="rolling",
        )  # fmt: skip
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for key, value in parameters.items():
            v = self.vars[key]
            if v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            else:
                self.fmu.setReal([v.valueReference], [float(value)])
        self.fmu.exitInitializationMode()

    def set(self, **values) -> None:
        self.fmu.setReal([self.vars[k].valueReference for k in values], list(values.values()))

    def get(self, names) -> list[float]:
        return self.fmu.getReal([self.vars[n].valueReference for n in names])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


CASES = {
    "ball": (
        {"kind": 0, "elements": 9, "clearance": 8e-6, "contact_damping": 250.0,
         "cage_angle_start": 0.3, "contact_angle": math.radians(5.0)},
        RollingBearing(kind="ball", elements=9, clearance=8e-6, contact_damping=250.0,
                       contact_angle=math.radians(5.0)),
    ),
    "roller": (
        {"kind": 1, "elements": 14, "element_diameter": 14e-3, "roller_length": 14e-3,
         "clearance": -2e-6},
        RollingBearing(kind="roller", elements=14, element_diameter=14e-3, roller_length=14e-3,
                       clearance=-2e-6),
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(CASES))
def test_fmu_outputs_equal_the_physics_as_the_cage_turns(fmu, case):
    parameters, bearing = CASES[case]
    theta0 = parameters.get("cage_angle_start", 0.0)
    inst = Instance(fmu, parameters)
    try:
        h, omega = 2e-5, 700.0
        state = dict(x=3e-6, y=-2.4e-5, vx=2e-3, vy=-1e-3)
        inst.set(omega=omega, **state)
        t = 0.0
        for k in range(6):
            if k == 3:  # the speed changes: the cage follows ∫ω_cage dt
                omega = -350.0
                inst.set(omega=omega)
            theta = theta0 + bearing.cage_speed(700.0) * min(t, 3 * h)
            theta += bearing.cage_speed(-350.0) * max(t - 3 * h, 0.0)
            st = rolling_force(bearing, *state.values(), cage_angle=theta)
            want = [st.fx, st.fy, *st.K.ravel(), *st.C.ravel(), st.loaded, st.q_max,
                    st.delta_max]  # fmt: skip
            got = inst.get(FORCE_PORTS + DIAGNOSTICS)
            np.testing.assert_allclose(got[:-1], want, rtol=1e-12, atol=1e-9)
            assert got[-1] == pytest.approx(theta, rel=1e-13, abs=1e-15)
            assert st.loaded > 0
            inst.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
    finally:
        inst.close()


def test_fmu_state_carries_the_cage_angle(fmu):
    inst = Instance(fmu, {"elements": 10})
    try:
        inst.set(x=0.0, y=-3e-5, vx=0.0, vy=0.0, omega=700.0)
        state = inst.fmu.getFMUstate()
        before = inst.get(["Fy", "cage_angle"])
        for k in range(5):
            inst.fmu.doStep(currentCommunicationPoint=k * 1e-4, communicationStepSize=1e-4)
        moved = inst.get(["Fy", "cage_angle"])
        assert moved[1] != before[1] and moved[0] != before[0]
        inst.fmu.setFMUstate(state)
        assert inst.get(["Fy", "cage_angle"]) == before
        inst.fmu.freeFMUstate(state)
    finally:
        inst.close()


def test_unset_position_starts_in_the_static_equilibrium(fmu):
    inst = Instance(fmu, {"static_load": 2047.0, "clearance": 12e-6})
    try:
        f = inst.get(["Fx", "Fy", "x_eval", "y_eval"])
        eq = static_equilibrium(RollingBearing(clearance=12e-6), (0.0, -2047.0))
        assert f[:2] == pytest.approx([0.0, 2047.0], abs=1e-6)
        assert f[2:] == pytest.approx([eq.x0, eq.y0], rel=1e-9, abs=1e-15)
    finally:
        inst.close()


def test_non_finite_input_answers_nan_and_the_instance_lives_on(fmu):
    inst = Instance(fmu, {})
    try:
        inst.set(x=math.nan, y=-2e-5)
        assert all(math.isnan(v) for v in inst.get(["Fx", "Fy", "Kxx"]))
        inst.set(x=0.0)
        assert inst.get(["Fy"])[0] > 0
    finally:
        inst.close()


def test_compliance_checker_runs_the_fmu_clean(fmu, tmp_path):
    tool("fmuCheck.linux64")  # (skips where it is absent, before the libpython check)
    libpython = Path(sysconfig.get_config_var("LIBDIR") or "") / (
        sysconfig.get_config_var("LDLIBRARY") or ""
    )
    if not libpython.is_file():
        pytest.skip(f"no shared libpython ({libpython}): a C host cannot embed this Python")
    env = dict(os.environ, LD_PRELOAD=str(libpython))
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    h = 1e-4
    header, values = compliance_check(fmu, tmp_path, h, env)
    assert values.shape[0] >= 32 and np.all(np.isfinite(values))
    # the checker holds the inputs at their start (the equilibrium under static_load
    # at the start angle): the cage turns, so the force ripples about the load
    cage = values[:, [i for i, n in enumerate(header) if n.strip('"') == "cage_angle"][0]]
    bearing = RollingBearing(clearance=12e-6)
    assert cage[-1] == pytest.approx(bearing.cage_speed(700.0) * 32 * h, rel=1e-6)


# --------------------------------------------------------------------------
# in the co-simulation: the master steps the cages
# --------------------------------------------------------------------------


def test_master_steps_only_bearings_that_follow_their_own_time(fmu):
    from cosim.fmi.build import ensure_built
    from cosim.master.fmu_components import FMUInstance
    from cosim.master.master import follows_its_own_time

    u = np.array([0.0, -2.5e-5, 0.0, 0.0])
    short = ensure_built()["ShortJournalBearing"]
    for path, expected in ((fmu, True), (short, False)):
        inst = FMUInstance(path, "probe")
        try:
            motion, force = inst.refs(["x", "y", "vx", "vy"]), inst.refs(["Fx", "Fy"])
            before = inst.get(force)
            assert follows_its_own_time(inst, motion, force, u, 1e-4) is expected
            if expected:  # left as it was: the cage back at its start
                assert inst.get(inst.refs(["cage_angle"]))[0] == 0.0
            inst.set(motion, [0.0, -2.5e-5, 0.0, 0.0])
            assert np.all(np.isfinite(before))
        finally:
            inst.close()


@pytest.fixture(scope="module")
def paper_rolling_run(tmp_path_factory) -> tuple[dict, list[dict]]:
    """cosim run (newton) of paper_rolling.ssp, one mesh period: (summary, results.csv rows)."""
    import csv as _csv

    from cosim import cosimulation
    from cosim.io.ssp_pack import paper_system_path

    out = tmp_path_factory.mktemp("paper_rolling")
    summary = cosimulation.simulate(paper_system_path("rolling"), out, periods=1)
    with open(out / "results.csv", newline="") as f:
        return summary, list(_csv.DictReader(f))


def test_cosimulation_forces_are_the_bearings_at_their_cage_angle_of_the_step_end(
    paper_rolling_run,
):
    """One mesh period of the paper's case on rolling bearings (paper_rolling.ssp):
    every recorded force equals the physics at the recorded journal state with
    θ_cage = ω_cage·t (the master steps the cages before each step's iterations,
    so the implicit step sees the force at its end). A lag of one step (the cage
    stepped after the iterations) would be off by the ripple over ω_cage·h."""
    summary, rows = paper_rolling_run
    assert summary["status"] == "ok" and summary["bearing_stepped"] == [True] * 4
    pinion = RollingBearing(elements=10, element_diameter=15.875e-3, pitch_diameter=0.0975,
                            clearance=12e-6)  # fmt: skip
    gear = RollingBearing(elements=10, element_diameter=20.6375e-3, pitch_diameter=0.125,
                          clearance=15e-6)  # fmt: skip
    speeds = {1: 700.0, 3: -700.0 * 26 / 157}
    ripple_seen = 0.0
    for b, bearing in ((1, pinion), (3, gear)):
        for row in rows[1:]:
            t = float(row["time"])
            state = [float(row[f"b{b}_{k}"]) for k in ("x", "y", "vx", "vy")]
            st = rolling_force(bearing, *state, cage_angle=bearing.cage_speed(speeds[b]) * t)
            scale = math.hypot(st.fx, st.fy)
            assert float(row[f"b{b}_Fx"]) == pytest.approx(st.fx, abs=1e-6 * scale)
            assert float(row[f"b{b}_Fy"]) == pytest.approx(st.fy, abs=1e-6 * scale)
            # the same state with the cage one step behind: a different force
            h = float(rows[2]["time"]) - float(rows[1]["time"])
            late = rolling_force(
                bearing, *state, cage_angle=bearing.cage_speed(speeds[b]) * (t - h)
            )
            ripple_seen = max(ripple_seen, abs(late.fy - st.fy) / scale)
    assert ripple_seen > 1e-4  # 100 x the tolerance above: it would catch a one-step lag


def test_the_composite_of_paper_rolling_turns_the_cages_as_cosim_run(paper_rolling_run):
    """The composite FMU's engine (CoupledSystem) on paper_rolling.ssp, 4 steps,
    against cosim run --coupling newton on it: journals within 1e-6 of the smallest
    play (12 um), forces within 1e-6 of their largest value over the period (a
    frozen cage is 1e-4 of the force off after one step: the ripple the test
    above sees). Its interface gives the rolling bearings no ε (their play may be 0)."""
    from cosim.composite import coupled_system, open_system, system_interface
    from cosim.io.ssp_pack import paper_system_path

    _, rows = paper_rolling_run
    spec = open_system(paper_system_path("rolling"))
    saved = list(sys.path)  # an in-process pythonfmu FMU leaves its resources there
    system = coupled_system(spec, "newton")
    try:
        for k in range(5):
            if k:
                system.advance(system.dt)
            assert system.time == pytest.approx(float(rows[k]["time"]), rel=1e-12, abs=1e-15)
            for b in range(4):
                for j, q in enumerate("xy"):
                    ref = float(rows[k][f"b{b + 1}_{q}"])
                    assert abs(system.motion[b, j] - ref) < 1e-6 * 12e-6, (k, b, q)
                    scale = max(abs(float(r[f"b{b + 1}_F{q}"])) for r in rows)
                    assert abs(system.forces[b, j] - float(rows[k][f"b{b + 1}_F{q}"])) < (
                        1e-6 * scale
                    ), (k, b, q)
        assert len(system.master.timed.instances) == 4
        assert np.isnan(system.clearances).all()
    finally:
        system.close()
        sys.path[:] = saved
    assert system_interface(spec).film == (False,) * 4


@pytest.mark.parametrize(
    "args, said",
    [(["--bearing", "rolling", "--engine", "monolithic"], "monolithic engine has no rolling"),
     (["SYSTEM", "--bearing", "rolling"], "cannot replace the bearing FMUs"),
     (["ROLLING", "--engine", "monolithic"], "monolithic engine has no rolling")],
)  # fmt: skip
def test_cli_refuses_rolling_bearings_where_it_has_no_model_of_them(tmp_path, capsys, args, said):
    from cosim.cli import main
    from cosim.io.ssp_pack import paper_system_path

    names = {"SYSTEM": str(paper_system_path("nonlinear")),
             "ROLLING": str(paper_system_path("rolling"))}  # fmt: skip
    argv = ["run", *[names.get(a, a) for a in args], "--periods", "1", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err
    assert not (tmp_path / "results.csv").exists()


class _StubStructure:
    """A structure that holds every journal at a fixed state and fails its first
    doStep of the full length (the master then halves the step)."""

    name = "stub"

    def __init__(self, u: np.ndarray, fail_length: float) -> None:
        self.u, self.fail_length, self.failed = u, fail_length, 0

    def get_state(self):
        return None

    def set_state(self, state):
        pass

    def release_state(self, state):
        pass

    def set_bearing_inputs(self, evaluations, points):
        pass

    def do_step(self, t, h):
        from cosim.errors import ConvergenceError

        if h == self.fail_length and not self.failed:
            self.failed += 1
            raise ConvergenceError("stub: this step fails once")

    def interface_outputs(self):
        return self.u.copy()

    def monitors(self):
        return 0.0, 0.0


def test_a_rejected_step_restarts_the_cages_from_the_step_start(fmu):
    """The master steps the cages before it iterates a step and restores them when
    the step is cut: after one step of h cut into two halves the cage is at ω_cage·h
    (without the restore it would be at 2 ω_cage·h: the failed try, then two halves)."""
    from cosim.master.coupling import make_coupling
    from cosim.master.fmu_components import FMUInstance
    from cosim.master.jacobian import BearingPorts, TangentOutputs
    from cosim.master.master import CoSimulation, TimedBearings

    ports = BearingPorts(("x", "y", "vx", "vy"), ("Fx", "Fy"), tuple(FORCE_PORTS[2:]))
    instances = [FMUInstance(fmu, f"rolling{b}") for b in range(4)]
    try:
        u = np.tile([0.0, -3e-5, 0.0, 0.0], (4, 1))
        h = 1e-4
        structure = _StubStructure(u, h)
        bearings = [TangentOutputs(inst, ports) for inst in instances]
        master = CoSimulation(
            structure, bearings, make_coupling("newton"), np.full(4, 12e-6),
            np.full(4, 700.0), timed=TimedBearings(instances),
        )  # fmt: skip
        master.step(0.0, h)
        assert structure.failed == 1 and master.stats.rejected_steps == 1
        cage = RollingBearing().cage_speed(700.0) * h
        for inst in instances:
            assert inst.get(inst.refs(["cage_angle"]))[0] == pytest.approx(cage, rel=1e-12)
    finally:
        for inst in instances:
            inst.close()
