"""Speed and torque as inputs: run-ups and coast-downs in both engines (issue 22)."""

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import cli_exit

from cosim import cosimulation, monolithic
from cosim.cli import main
from cosim.errors import InputError
from cosim.io.results import read_results
from cosim.physics import dynamics
from cosim.physics.drive import SpeedProfile, read_profile_csv, speed_profile
from cosim.physics.dynamics import StructureStepper
from cosim.physics.shaft import dof
from cosim.physics.structure import GearShaftModel, SystemParameters

CLEARANCE = 110e-6  # the smallest radial clearance of the paper's bearings
EXAMPLE = Path(__file__).resolve().parents[1] / "examples/double_reduction/double_reduction.toml"


@pytest.fixture(scope="module")
def model():
    return GearShaftModel(SystemParameters())


def test_a_constant_speed_profile_gives_todays_run_bit_for_bit(tmp_path):
    p = SystemParameters()
    plain = monolithic.simulate(p, tmp_path / "plain", periods=2)
    flat = monolithic.simulate(
        p, tmp_path / "flat", periods=2, speed_profile=SpeedProfile.ramp(700.0, 700.0)
    )
    a = read_results(tmp_path / "plain" / "results.csv")
    b = read_results(tmp_path / "flat" / "results.csv")
    assert set(b) - set(a) == {"drive_speed"}
    for name, values in a.items():
        assert np.array_equal(values, b[name]), name
    assert np.all(b["drive_speed"] == 700.0)
    assert flat["dynamic_factor"] == plain["dynamic_factor"]


def test_unbalance_force_under_a_ramp_is_the_reaction_of_the_accelerated_mass_centre(
    model, monkeypatch
):
    """The wheel-node forcing the step applies, against −m·d²/dt²(e·cos θ, e·sin θ)
    of the mass centre (a central difference of the exact angle θ = ω0 t + ½ α t²):
    m·e·(ω² cos θ + α sin θ, ω² sin θ − α cos θ). The ramp is steep (α = 1e5 rad/s²,
    α/ω² ≈ 0.2) so that a wrong sign of the α term misses by 20 %."""
    p = model.params
    seen = {}
    kernel = dynamics._structure_step

    def spy(*args):
        seen[args[3]] = np.array(args[8])  # time, forcing weights
        return kernel(*args)

    monkeypatch.setattr(dynamics, "_structure_step", spy)
    stepper = StructureStepper(model)
    bearings = model.nonlinear_bearings
    stepper.start(bearings)
    h, alpha, w0 = p.time_step, 1.0e5, p.speed
    for k in range(1, 41):
        stepper.step(bearings, h, speed=w0 + alpha * k * h)
    # the physical forcing vectors, in the integrator's order (it holds their modal form)
    pair = model.static.pair
    vectors = [model.static_forcing(pair), *(v for v, _ in model.unbalance_forcing()),
               model.torque_forcing(pair)]  # fmt: skip
    forcing = np.column_stack(vectors)
    node = model.layout.pinion_wheel_node
    me = (p.pinion_shaft.mass + p.pinion_mass) * p.unbalance
    checked = 0
    for t, weights in seen.items():
        force = forcing[[dof(node, 0), dof(node, 1)]] @ weights
        theta = lambda s: w0 * s + 0.5 * alpha * s**2  # noqa: E731
        d = 1e-3 / w0  # (ω d)² = 1e-6: the difference's own error
        centre = [
            (math.cos(theta(t + d)) - 2 * math.cos(theta(t)) + math.cos(theta(t - d))) / d**2,
            (math.sin(theta(t + d)) - 2 * math.sin(theta(t)) + math.sin(theta(t - d))) / d**2,
        ]
        reaction = -me * np.array(centre)
        assert np.allclose(force, reaction, rtol=0, atol=1e-4 * np.hypot(*reaction)), t
        checked += 1
    assert checked == 40
    # the mesh turns through the same angle: φ = θ − ω0 t = ½ α t²
    t = stepper.state.time
    assert stepper._force.drive["phase"] == pytest.approx(0.5 * alpha * t**2, rel=1e-9)


def test_the_input_torque_loads_the_mesh_as_the_static_solution_at_that_torque(model):
    """A torque raised by 50 % over 20 mesh periods and held: the mean mesh force of
    the last mesh period is the quasi-static mean at 300 N·m (the structure set up
    there), to 2 % (the tooth-load transient left over)."""
    p = model.params
    stepper = StructureStepper(model)
    bearings = model.nonlinear_bearings
    stepper.start(bearings)
    spp, h = p.steps_per_mesh_period, p.time_step
    ramp, total = 20 * spp, 40 * spp
    forces = []
    for k in range(1, total + 1):
        out = stepper.step(bearings, h, torque=p.torque * (1 + 0.5 * min(k / ramp, 1.0)))
        forces.append(out.mesh_force)
    high = GearShaftModel(p.with_(torque=1.5 * p.torque))
    static, _ = high.quasi_static(np.arange(spp) * h)
    assert np.mean(forces[-spp:]) == pytest.approx(np.mean(static), rel=0.02)
    base, _ = model.quasi_static(np.arange(spp) * h)
    assert np.mean(static) / np.mean(base) == pytest.approx(1.5, rel=0.02)


def test_cosimulation_follows_the_monolithic_run_up_to_1e_6_clearance(tmp_path):
    """The master sets the structure FMU's speed_in and the bearings' omega from
    b{b}_omega each step: the same run-up as the monolithic engine."""
    profile = SpeedProfile.ramp(600.0, 700.0)
    mono = monolithic.simulate(SystemParameters(), tmp_path / "m", periods=4,
                               speed_profile=profile)  # fmt: skip
    cos = cosimulation.simulate(None, tmp_path / "c", periods=4, speed_profile=profile)
    a = read_results(tmp_path / "m" / "results.csv")
    b = read_results(tmp_path / "c" / "results.csv")
    assert np.array_equal(a["drive_speed"], b["drive_speed"])
    assert a["drive_speed"][0] == 600.0 and a["drive_speed"][-1] == 700.0
    worst = max(np.max(np.abs(a[f"b{i}_{c}"] - b[f"b{i}_{c}"])) for i in range(1, 5) for c in "xy")
    assert worst < 1e-6 * CLEARANCE
    assert cos["bearing_omega_driven"] == [True] * 4
    assert mono["steps"] == cos["steps"] == 4 * 32
    # the time step follows the top speed: one mesh period at 700 rad/s over 32
    assert cos["time_step_s"] == pytest.approx(2 * math.pi / (700 * 26) / 32, rel=1e-12)


def test_structure_fmu_declares_speed_and_torque_as_continuous_inputs():
    from fmpy import read_model_description

    from cosim.fmi.build import ensure_built

    md = read_model_description(str(ensure_built()["GearShaftStructure"]))
    variables = {v.name: v for v in md.modelVariables}
    for name, start in (("speed_in", 700.0), ("torque_in", 200.0)):
        v = variables[name]
        assert (v.causality, v.variability, v.type) == ("input", "continuous", "Real")
        assert float(v.start) == start  # the parameters' values: nothing connected
    omega = next(u for u in md.outputs if u.variable.name == "b3_omega")
    assert [d.name for d in omega.dependencies] == ["speed_in"]


def test_a_file_profile_sets_the_run_length_and_is_recorded_as_drive_speed(tmp_path):
    path = tmp_path / "profile.csv"
    path.write_text("time,speed\n0,700\n0.001,650\n0.002,660\n")
    profile = read_profile_csv(path)
    monolithic.simulate(SystemParameters(), tmp_path / "run", speed_profile=profile)
    r = read_results(tmp_path / "run" / "results.csv")
    h = 2 * math.pi / (700 * 26) / 32
    assert len(r["time"]) == 1 + math.ceil(0.002 / h)
    assert np.allclose(r["drive_speed"], np.interp(r["time"], [0, 1e-3, 2e-3], [700, 650, 660]))


@pytest.mark.parametrize(
    ("text", "line", "reason"),
    [
        ("t,w\n0,700\n", 1, "header 'time,speed'"),
        ("time,speed\n0,700\n0.1,fast\n", 3, "not a number"),
        ("time,speed\n0.5,700\n", 2, "first time must be 0"),
        ("time,speed\n0,700\n0.2,710\n0.2,720\n", 4, "after the previous one"),
        ("time,speed\n0,700\n0.1,0\n", 3, "out of range"),
        ("time,speed\n0,700,1\n", 2, "expected 2 values"),
    ],
)
def test_bad_speed_profile_files_are_refused_naming_the_line(tmp_path, text, line, reason):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        read_profile_csv(path)
    assert f"{path}, line {line}" in str(err.value)
    assert reason in str(err.value)


def test_cli_refuses_a_bad_profile_with_exit_2_and_no_traceback(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text("time,speed\n0,700\n-1,710\n")
    out = ["--out", str(tmp_path / "o")]
    run = ["run", "--engine", "monolithic", "--speed-profile"]
    code, err = cli_exit(main, [*run, str(path), *out], capsys, catch=True)
    assert code == 2 and f"{path}, line 3" in err and "Traceback" not in err
    code, err = cli_exit(main, [*run, "700:nope", *out], capsys, catch=True)
    assert code == 2 and "START:STOP" in err
    code, err = cli_exit(main, [*run, "700:800", "--speed", "700", *out], capsys, catch=True)
    assert code == 2 and "give one" in err


def test_a_ramp_text_is_a_ramp_stretched_over_the_run():
    profile = speed_profile("300:900").over(2.0)
    assert profile.is_ramp and profile.start == 300.0 and profile.top == 900.0
    assert profile.speed_at(1.0) == 600.0 and profile.speed_at(3.0) == 900.0


def test_a_system_files_run_up_is_the_paper_layouts_and_a_flat_one_is_todays(tmp_path):
    """The paper's system file through the system model: the same run-up as the paper
    layout (to 1e-9 C: two assemblies of one system), and a constant profile that
    changes nothing at all."""
    from cosim.systems import PAPER as path

    ramp = SpeedProfile.ramp(600.0, 700.0)
    monolithic.simulate_system(path, tmp_path / "s", periods=2, speed_profile=ramp)
    monolithic.simulate(SystemParameters(), tmp_path / "p", periods=2, speed_profile=ramp)
    monolithic.simulate_system(path, tmp_path / "plain", periods=2)
    monolithic.simulate_system(
        path, tmp_path / "flat", periods=2, speed_profile=SpeedProfile.ramp(700.0, 700.0)
    )
    s, p = (read_results(tmp_path / n / "results.csv") for n in ("s", "p"))
    assert np.array_equal(s["drive_speed"], p["drive_speed"])
    worst = max(np.max(np.abs(s[f"b{i}_{c}"] - p[f"b{i}_{c}"])) for i in range(1, 5) for c in "xy")
    assert worst < 1e-9 * CLEARANCE
    plain, flat = (read_results(tmp_path / n / "results.csv") for n in ("plain", "flat"))
    assert all(np.array_equal(v, flat[k]) for k, v in plain.items())


def test_a_double_reduction_run_up_through_its_fmus_is_the_monolithic_one(tmp_path):
    """A system file's SSP: the master drives SystemStructure's speed_in and each film
    bearing's omega from <name>_omega (three shafts, two meshes)."""
    from cosim.system_cosim import simulate_system_ssp, system_ssp_path

    example = EXAMPLE
    ramp = SpeedProfile.ramp(1000.0, 1100.0)
    mono = monolithic.simulate_system(example, tmp_path / "m", periods=4, speed_profile=ramp)
    cos = simulate_system_ssp(system_ssp_path(example), tmp_path / "c", periods=4,
                              speed_profile=ramp)  # fmt: skip
    a, b = (read_results(tmp_path / n / "results.csv") for n in ("m", "c"))
    assert np.array_equal(a["drive_speed"], b["drive_speed"]) and a["drive_speed"][-1] == 1100.0
    names = [k for k in a if k.endswith(("_x", "_y")) and k[:-2] in mono["bearings"]]
    assert len(names) == 2 * len(mono["bearings"])
    worst = max(np.max(np.abs(a[k] - b[k])) for k in names)
    assert worst < 1e-6 * CLEARANCE
    assert all(cos["bearing_omega_driven"])


def test_a_slow_run_up_carries_the_journals_to_the_new_static_state_and_a_fast_one_lags():
    """No unbalance, 700 → 900 rad/s: at the end of the ramp the gear-shaft journals'
    mean eccentricity (over the last mesh period) against the static equilibrium at
    900 rad/s (a model set up there). Over 50 ms (4000 rad/s²) 9 % of the static
    change is left behind; over 1 ms the journals have not moved yet (94 %), the
    squeeze film and the 74 kg gear cannot follow (docs/guide/run-ups.md)."""
    p = SystemParameters(unbalance=0.0)
    model = GearShaftModel(p)
    clearance = np.array([b.clearance for b in p.bearings])

    def eps(m):
        return np.array([math.hypot(s.x0, s.y0) for s in m.static.bearing_static]) / clearance

    start, end = eps(model), eps(GearShaftModel(p.with_(speed=900.0)))
    h = 2 * math.pi / (900 * 26) / 32
    behind = {}
    for duration in (0.05, 0.001):
        stepper = StructureStepper(model)
        bearings = model.nonlinear_bearings
        stepper.start(bearings)
        steps = math.ceil(duration / h)
        last = []
        for k in range(1, steps + 1):
            out = stepper.step(bearings, h, speed=700.0 + 200.0 * min(k * h / duration, 1.0))
            if k > steps - 32:
                last.append(np.hypot(*out.position.T) / clearance)
        behind[duration] = (end[2] - np.mean(last, axis=0)[2]) / (end[2] - start[2])
    assert behind[0.05] < 0.2
    assert behind[0.001] > 0.8
