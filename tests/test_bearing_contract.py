"""Bring your own bearing FMU: the minimal contract end to end.

examples/user_bearing (a pythonfmu bearing written without cosim, force
only, in a hand-written SSP with its own component names) runs through
``cosim run`` with every coupling and equals the monolithic run; the same
SSP carries the project's bearing FMU made force-only (its tangents left
unconnected) and examples/c_bearing, a C bearing FMU that gives its
Jacobian through fmi2GetDirectionalDerivative. Bad systems are refused with
one paragraph naming component and port.
"""

import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from helpers import position_error
from shared_tools import tool

from cosim import cosimulation, monolithic
from cosim.cli import main
from cosim.fmi.build import ensure_built
from cosim.io.results import read_results
from cosim.io.ssp import load_system
from cosim.io.ssp_pack import paper_system_path
from cosim.master.fmu_components import FMUInstance
from cosim.master.jacobian import BearingPorts, DirectionalDerivatives
from cosim.physics.bearing import JournalBearing, film_force
from cosim.physics.structure import SystemParameters

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
import pack  # noqa: E402  (examples/pack.py: builds the example FMUs and SSP)

sys.path.pop(0)
NAMES = ("jb_pinion_in", "jb_pinion_out", "jb_wheel_in", "jb_wheel_out")
PERIODS = 4


def example_ssp(out: Path, bearing_fmu: Path, edit=None) -> Path:
    """The hand-written example system around ``bearing_fmu``."""
    return pack.pack_example(out, bearing_fmu, edit)


@pytest.fixture(scope="module")
def user_fmu(tmp_path_factory) -> Path:
    """examples/user_bearing/UserBearing.py built with pythonfmu, as its user would."""
    return pack.build_user_bearing(tmp_path_factory.mktemp("user"))


@pytest.fixture(scope="module")
def dd_fmu(tmp_path_factory) -> Path:
    """examples/c_bearing compiled here with gcc and fmpy's FMI 2.0 headers."""
    fmu = pack.build_c_bearing(tmp_path_factory.mktemp("dd"))
    if fmu is None:
        pytest.skip("no C compiler (gcc) on this machine: the C bearing FMU cannot be built")
    return fmu


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The monolithic run of the paper's case (closed-form short bearings)."""
    out = tmp_path_factory.mktemp("mono")
    monolithic.simulate(SystemParameters(), out, periods=2 * PERIODS)
    return read_results(out / "results.csv")


def cosim_run(capsys, ssp: Path, out: Path, *options) -> dict:
    """``cosim run SSP … --json``: the summary (exit status 0 asserted)."""
    argv = ["run", str(ssp), "--periods", str(PERIODS), "--out", str(out), "--json", *options]
    assert main(argv) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def test_user_bearing_force_agrees_with_the_closed_form_to_the_design_tolerance(user_fmu):
    """DESIGN §3.3: closed form and quadrature agree to 1e-8 relative. The
    example's 48-point Gauss–Legendre over the active half turn does so up to
    ε = 0.95 (1.4e-9 measured), both senses of rotation; a wrong arc, sign of
    ω or factor would be off by O(1)."""
    inst = FMUInstance(user_fmu, "user", {"clearance": 150e-6})
    try:
        refs = inst.refs(("x", "y", "vx", "vy", "omega"))
        force = inst.refs(("Fx", "Fy"))
        bearing = JournalBearing(0.07, 0.014, 150e-6, 0.02)
        rng = np.random.default_rng(7)
        for _ in range(100):
            eps, angle = rng.uniform(0, 0.95), rng.uniform(0, 2 * np.pi)
            u = (eps * 150e-6 * np.cos(angle), eps * 150e-6 * np.sin(angle),
                 *rng.normal(0, 0.01, 2), rng.choice([700.0, -115.9]))  # fmt: skip
            inst.set(refs, u)
            got, s = inst.get(force), film_force(bearing, *u)
            assert np.hypot(*(got - (s.fx, s.fy))) < 1e-8 * np.hypot(s.fx, s.fy)
    finally:
        inst.close()


@pytest.mark.parametrize("coupling", ["newton", "iqn-ils", "aitken"])
def test_user_bearing_system_equals_the_monolithic_run_with_each_coupling(
    user_fmu, reference, tmp_path, capsys, coupling
):
    """The example SSP through ``cosim run``: the master builds the tangents
    (finite differences), sets omega itself and finds the coupled start. The
    user's force is within 1e-8 of the closed form, which moves a journal by
    far less than the iterative couplings' 1e-6·C bound (the project's bound
    for co-simulation against monolithic); the explicit scheme is tested below."""
    ssp = example_ssp(tmp_path / "user.ssp", user_fmu)
    s = cosim_run(capsys, ssp, tmp_path / "out", "--coupling", coupling)
    assert s["status"] == "ok" and s["bearing"] == "UserBearing"
    assert s["bearing_jacobian"] == ["finite differences"] * 4
    assert s["bearing_omega"] == ["master"] * 4
    assert s["initial_force_mismatch"] < 1e-9
    error = position_error(read_results(tmp_path / "out" / "results.csv"), reference)
    assert error < 1e-6
    if coupling == "newton":
        assert s["coupling_iterations_mean"] <= 3.0


def _structure_step(n: int):
    """An SSD edit: the structure component's Newmark step set to T_mesh/n (an
    inline component-level ParameterBinding of ``steps_per_mesh_period``)."""
    binding = (
        "<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>"
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
        ' version="1.0" name="step"><ssv:Parameters>'
        f'<ssv:Parameter name="steps_per_mesh_period"><ssv:Integer value="{n}"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
        "</ssd:ParameterBindings>"
    )

    def edit(ssd: str) -> str:  # the first component is the structure ("gearbox")
        return ssd.replace("</ssd:Connectors>", "</ssd:Connectors>" + binding, 1)

    return edit


def test_user_bearing_system_with_the_explicit_scheme_is_first_order(
    user_fmu, reference, tmp_path, capsys
):
    """The explicit scheme (one pass a step, the master's finite-difference tangents at
    the last accepted motion) on the user's bearings: against the monolithic run at
    the same step its error falls at least as a first-order scheme's when the
    structure's step is halved (1.8 of the ideal 2, measured 3.3), and it stays far
    (100×) above the Newton coupling's. Catches tangents of the wrong point or sign
    (an error that does not shrink with h, or grows), or a scheme that iterates."""
    errors = []
    for n in (32, 64):
        ssp = example_ssp(tmp_path / f"user{n}.ssp", user_fmu, _structure_step(n))
        s = cosim_run(capsys, ssp, tmp_path / f"explicit{n}", "--coupling", "explicit")
        assert s["status"] == "ok" and s["steps"] == PERIODS * n
        ref = reference
        if n != 32:
            mono = tmp_path / f"mono{n}"
            monolithic.simulate(SystemParameters(steps_per_mesh_period=n), mono, periods=PERIODS)
            ref = read_results(mono / "results.csv")
        errors.append(position_error(read_results(tmp_path / f"explicit{n}" / "results.csv"), ref))
    ssp = example_ssp(tmp_path / "user.ssp", user_fmu)
    cosim_run(capsys, ssp, tmp_path / "newton", "--coupling", "newton")
    e_newton = position_error(read_results(tmp_path / "newton" / "results.csv"), reference)
    assert errors[1] < errors[0] / 1.8, errors
    assert errors[0] > 100 * e_newton, (errors, e_newton)


def test_project_bearing_without_its_tangents_runs_newton_on_built_ones(reference, tmp_path):
    """The project's ShortJournalBearing in the example SSP: its tangent
    outputs exist but are not connected, so the master builds its own. The
    answer is the monolithic one (1e-6·C) in at most 3 iterations a step (the
    issue's goal); a Jacobian kept too long, or one built with the wrong
    sign, would show as more iterations or halved steps."""
    fmu = ensure_built()["ShortJournalBearing"]
    s = cosimulation.simulate(
        example_ssp(tmp_path / "sjb.ssp", fmu), tmp_path / "out", periods=2 * PERIODS
    )
    assert s["bearing_jacobian"] == ["finite differences"] * 4
    assert s["coupling_iterations_mean"] <= 3.0 and s["rejected_steps"] == 0
    assert position_error(read_results(tmp_path / "out" / "results.csv"), reference) < 1e-6


def test_c_bearing_gives_its_jacobian_through_directional_derivatives(dd_fmu):
    """fmi2GetDirectionalDerivative of a C FMU (not pythonfmu, whose wrapper
    does not implement it) read by the master's source: the tangents agree
    with the closed-form ones to the quadrature's accuracy (1e-7 measured;
    a swapped column or a sign slip is O(1))."""
    inst = FMUInstance(dd_fmu, "dd", {"omega": -115.9})
    try:
        source = DirectionalDerivatives(inst, BearingPorts(("x", "y", "vx", "vy"), ("Fx", "Fy")))
        bearing = JournalBearing(0.07, 0.014, 150e-6, 0.02)
        rng = np.random.default_rng(11)
        for _ in range(50):
            eps, angle = rng.uniform(0, 0.95), rng.uniform(0, 2 * np.pi)
            u = np.array([eps * 150e-6 * np.cos(angle), eps * 150e-6 * np.sin(angle),
                          *rng.normal(0, 0.01, 2)])  # fmt: skip
            got = source.evaluate(u)
            s = film_force(bearing, *u, -115.9)
            k = np.array([s.kxx, s.kxy, s.kyx, s.kyy])
            c = np.array([s.cxx, s.cxy, s.cyx, s.cyy])
            assert np.abs(got[2:6] - k).max() < 1e-6 * np.abs(k).max()
            assert np.abs(got[6:] - c).max() < 1e-6 * np.abs(c).max()
    finally:
        inst.close()


def test_c_bearing_passes_the_fmu_compliance_checker(dd_fmu, tmp_path):
    """The Modelica Association's FMU Compliance Checker accepts the C FMU."""
    FMU_CHECK = tool("fmuCheck.linux64")
    log = tmp_path / "log.txt"
    proc = subprocess.run(
        [str(FMU_CHECK), "-h", "1e-4", "-s", "0.01", "-o", str(tmp_path / "out.csv"),
         "-e", str(log), str(dd_fmu)],
        capture_output=True, text=True,
    )  # fmt: skip
    text = log.read_text()
    assert proc.returncode == 0 and "[ERROR]" not in text and "[FATAL]" not in text, text[-2000:]


def test_c_bearing_system_runs_newton_on_directional_derivatives(dd_fmu, reference, tmp_path):
    s = cosimulation.simulate(
        example_ssp(tmp_path / "dd.ssp", dd_fmu), tmp_path / "out", periods=2 * PERIODS
    )
    assert s["bearing_jacobian"] == ["directional derivatives"] * 4
    assert s["coupling_iterations_mean"] <= 3.0 and s["rejected_steps"] == 0
    assert position_error(read_results(tmp_path / "out" / "results.csv"), reference) < 1e-6


# -- omega -------------------------------------------------------------------------


def _paper_archive(tmp_path: Path, name: str, edit) -> Path:
    """The paper's nonlinear archive with ``edit(files)`` applied to its members."""
    with zipfile.ZipFile(paper_system_path("nonlinear")) as zf:
        files = {n: zf.read(n) for n in zf.namelist()}
    edit(files)
    out = tmp_path / name
    with zipfile.ZipFile(out, "w") as zf:
        for member, data in files.items():
            zf.writestr(member, data)
    return out


def _without_omega_connections(files: dict) -> None:
    ssd = files["SystemStructure.ssd"].decode()
    files["SystemStructure.ssd"] = re.sub(
        r'\s*<ssd:Connection startElement="structure" startConnector="b\d_omega"[^>]*/>', "", ssd
    ).encode()


def _monolithic_one_period(tmp_path: Path, speed: float) -> dict:
    out = tmp_path / f"mono{speed:g}"
    monolithic.simulate(SystemParameters(speed=speed), out, periods=1)
    return read_results(out / "results.csv")


def test_omega_connected_from_the_structure_follows_its_speed(tmp_path, capsys):
    """The paper's SSD connects structure.b{b}_omega -> bearing{b}.omega: the bearings
    run at the structure's shaft speeds, also when --speed changes them (the gear
    shaft's negative); the summary says where each omega came from. Each run equals
    the monolithic run at its speed (1e-6·C): gear-shaft bearings fed +speed, the
    pinion's speed, or the .ssv's 700 rad/s at --speed 650 would be far off."""
    paper = paper_system_path("nonlinear")
    expected = [f"connected: structure.b{b}_omega -> bearing{b}.omega" for b in range(1, 5)]
    s = cosim_run(capsys, paper, tmp_path / "a", "--periods", "1")
    assert [src.split(" (")[0] for src in s["bearing_omega"]] == expected
    s650 = cosim_run(capsys, paper, tmp_path / "b", "--periods", "1", "--speed", "650")
    assert [src.split(" (")[0] for src in s650["bearing_omega"]] == expected
    for run, speed in (("a", 700.0), ("b", 650.0)):
        ours = read_results(tmp_path / run / "results.csv")
        error = position_error(ours, _monolithic_one_period(tmp_path, speed))
        assert error < 1e-6, (speed, error)


def test_omega_bound_in_the_ssv_is_used_and_checked_against_the_shaft_speed(tmp_path, capsys):
    """Without the omega connections the SSV's omega is used as it is ("ssv"); with
    the gear shaft's omega given positive (the sign users get wrong) the run is
    refused before it starts, naming the component and the sign; with --speed the
    master sets it. Both runs equal the monolithic run at their speed (1e-6·C)."""
    unconnected = _paper_archive(tmp_path, "ssv.ssp", _without_omega_connections)
    s = cosim_run(capsys, unconnected, tmp_path / "a", "--periods", "1")
    assert s["bearing_omega"] == ["ssv"] * 4
    s = cosim_run(capsys, unconnected, tmp_path / "b", "--periods", "1", "--speed", "650")
    assert s["bearing_omega"] == ["master: the run's speed overrides the .ssv value"] * 4
    for run, speed in (("a", 700.0), ("b", 650.0)):
        ours = read_results(tmp_path / run / "results.csv")
        error = position_error(ours, _monolithic_one_period(tmp_path, speed))
        assert error < 1e-6, (speed, error)

    def wrong_sign(files):
        _without_omega_connections(files)
        ssv = files["resources/bearings_nonlinear.ssv"].decode()
        files["resources/bearings_nonlinear.ssv"] = ssv.replace(
            '"bearing3.omega"><ssv:Real value="-', '"bearing3.omega"><ssv:Real value="'
        ).encode()

    wrong = _paper_archive(tmp_path, "wrong.ssp", wrong_sign)
    assert main(["run", str(wrong), "--periods", "1", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "bearing 3 (bearing3)" in err and "omega is negative" in err
    assert not (tmp_path / "c" / "results.csv").exists()


def test_omega_connected_from_the_structure_is_found_from_the_connections():
    """structure.b{b}_omega -> bearing.<input>: the role search reports the
    input (the value is then read from the structure output)."""
    spec = load_system(paper_system_path("nonlinear"))  # its SSD connects b{b}_omega
    roles = cosimulation.identify_roles(spec)
    assert roles.omega_inputs == ("omega",) * 4
    params, source = cosimulation._omega(
        spec, roles, 2, {}, {}, -115.9, False, False, lambda name: {"b3_omega": -115.9}[name]
    )
    assert params == {"omega": -115.9} and source.startswith("connected: structure.b3_omega")


# -- clear errors ---------------------------------------------------------------------


def model_description_fmu(path: Path, md: str) -> Path:
    """An FMU of only a modelDescription.xml (the checks fail before loading it)."""
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", md)
    return path


def fake_bearing_md(fx_type: str = "Real", kind: str = "CoSimulation") -> str:
    variables = "".join(
        f'<ScalarVariable name="{n}" valueReference="{i}" causality="input" '
        f'variability="continuous"><Real start="0"/></ScalarVariable>'
        for i, n in enumerate(("x", "y", "vx", "vy"))
    )
    fx = "<Integer/>" if fx_type == "Integer" else "<Real/>"
    variability = "discrete" if fx_type == "Integer" else "continuous"
    variables += (
        f'<ScalarVariable name="Fx" valueReference="4" causality="output" '
        f'variability="{variability}">{fx}</ScalarVariable>'
        '<ScalarVariable name="Fy" valueReference="5" causality="output" '
        'variability="continuous"><Real/></ScalarVariable>'
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?><fmiModelDescription fmiVersion="2.0" '
        'modelName="Fake" guid="{0}">'
        f'<{kind} modelIdentifier="Fake"/><ModelVariables>{variables}</ModelVariables>'
        '<ModelStructure><Outputs><Unknown index="5"/><Unknown index="6"/></Outputs>'
        "</ModelStructure></fmiModelDescription>"
    )


@pytest.fixture(scope="module")
def bad_systems(user_fmu, tmp_path_factory):
    """(name, SSP, expected fragments) for each contract violation."""
    d = tmp_path_factory.mktemp("bad")

    def first_journal_to(name: str):
        def edit(ssd):
            at = ssd.index('name="jb_pinion_in"')
            src = ssd.index(f"resources/{user_fmu.name}", at)
            end = src + len(f"resources/{user_fmu.name}")
            return ssd[:src] + f"resources/{name}" + ssd[end:]

        return edit

    def without_fx(ssd):
        return re.sub(r'\s*<ssd:Connection startElement="jb_wheel_in" startConnector="Fx"[^>]*/>',
                      "", ssd)  # fmt: skip

    integer = model_description_fmu(d / "IntegerForce.fmu", fake_bearing_md("Integer"))
    model_exchange = model_description_fmu(d / "MEOnly.fmu", fake_bearing_md(kind="ModelExchange"))
    cases = []
    checks = ((integer, ("jb_pinion_in", "'Fx'", "is Integer")),
              (model_exchange, ("jb_pinion_in", "Model Exchange FMU only")))  # fmt: skip
    for fmu, fragments in checks:
        ssp = example_ssp(d / f"{fmu.stem}.ssp", user_fmu, first_journal_to(fmu.name))
        with zipfile.ZipFile(ssp, "a") as zf:
            zf.write(fmu, f"resources/{fmu.name}")
        cases.append((fmu.stem, ssp, fragments))
    no_fx = example_ssp(d / "nofx.ssp", user_fmu, without_fx)
    cases.append(("no Fx", no_fx, ("bearing 3 (jb_wheel_in)", "b3_Fx is not connected", "Fx, Fy")))

    # a structure that is not the project's: the bearing FMU in its place
    def user_as_structure(ssd):
        at = ssd.index('name="gearbox"')
        src = ssd.index("resources/GearShaftStructure.fmu", at)
        return (
            ssd[:src] + "resources/Fake.fmu" + ssd[src + len("resources/GearShaftStructure.fmu") :]
        )

    fake_structure = model_description_fmu(d / "Fake.fmu", _fake_structure_md())
    ssp = example_ssp(d / "structure.ssp", user_fmu, user_as_structure)
    with zipfile.ZipFile(ssp, "a") as zf:
        zf.write(fake_structure, "resources/Fake.fmu")
    cases.append(("foreign structure", ssp,
                  ("component 'gearbox' (Fake.fmu) is not a structure FMU", "input b1_Kxx",
                   "GearShaftStructure")))  # fmt: skip
    return cases


def _fake_structure_md() -> str:
    """A structure with only the motion outputs and force inputs of the minimal SSP."""
    names = [(f"b{b}_{q}", "output") for b in range(1, 5) for q in ("x", "y", "vx", "vy")]
    names += [(f"b{b}_{f}", "input") for b in range(1, 5) for f in ("Fx", "Fy")]
    start = {"input": ' start="0"', "output": ""}
    variables = "".join(
        f'<ScalarVariable name="{n}" valueReference="{i}" causality="{c}" '
        f'variability="continuous"><Real{start[c]}/></ScalarVariable>'
        for i, (n, c) in enumerate(names)
    )
    outputs = "".join(
        f'<Unknown index="{i + 1}"/>' for i, (_, c) in enumerate(names) if c == "output"
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?><fmiModelDescription fmiVersion="2.0" '
        'modelName="Fake" guid="{0}"><CoSimulation modelIdentifier="Fake"/>'
        f"<ModelVariables>{variables}</ModelVariables>"
        f"<ModelStructure><Outputs>{outputs}</Outputs></ModelStructure></fmiModelDescription>"
    )


def test_contract_violations_are_refused_with_one_paragraph_naming_component_and_port(
    bad_systems, tmp_path, capsys
):
    failures = []
    for name, ssp, fragments in bad_systems:
        code = main(["run", str(ssp), "--periods", "1", "--out", str(tmp_path / name)])
        err = capsys.readouterr().err
        if code != 2 or "Traceback" in err or not all(f in err for f in fragments):
            failures.append(f"{name}: exit {code}, {err.strip()[-400:]!r}")
    assert not failures, "\n".join(failures)


RAISING_BEARING = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class RaisingBearing(Fmi2Slave):
    """The minimal ports; its force getter fails the way a broken solver does."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("x", "y", "vx", "vy", "omega"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("diameter", "length", "clearance", "viscosity"):
            setattr(self, name, 1.0)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Real("Fx", causality=Fmi2Causality.output, getter=self.fail))
        self.register_variable(Real("Fy", causality=Fmi2Causality.output, getter=self.fail))

        self.running = False

    def exit_initialization_mode(self):
        self.running = True

    def fail(self):
        if not self.running:  # (pythonfmu reads the outputs once when building)
            return 0.0
        self.log("Reynolds solver: no convergence in 200 sweeps", Fmi2Status.error)
        raise ValueError("film solver diverged")

    def do_step(self, current_time, step_size):
        return True
'''


def test_a_failing_bearing_fmu_shows_its_own_message_with_component_and_port(
    user_fmu, tmp_path, capsys
):
    """pythonfmu turns the slave's exception into fmi2Fatal (its own line says
    only "unknown error" for a getter); the master keeps the FMU's log and puts
    it in the one-paragraph error (before, only `fmi2GetReal failed with status
    4 (fatal)` reached the user). With one shared fmpy logger proxy, the
    messages must be routed to the instance that logged them, not the last one
    instantiated (the first journal here, of four)."""
    script = tmp_path / "raising_bearing.py"
    script.write_text(RAISING_BEARING)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script),
                    "-d", str(tmp_path)], check=True, capture_output=True)  # fmt: skip
    ssp = example_ssp(tmp_path / "raising.ssp", tmp_path / "RaisingBearing.fmu")
    assert main(["run", str(ssp), "--periods", "1", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "FMU jb_pinion_in (RaisingBearing.fmu): fmi2GetReal of Fx, Fy" in err
    assert "Reynolds solver: no convergence in 200 sweeps" in err  # the FMU's own log line
