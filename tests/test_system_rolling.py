"""System files with ball / roller bearings and grooved finite bearings (issue 23):
the parser's keys and refusals, Harris's load-deflection relation through a system
file, a grooved bearing against the bearing calculator, and the FMUs of
``cosim build --system`` against the monolithic engine."""

from __future__ import annotations

import copy
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.fmi.system_build import bearing_parameters
from cosim.monolithic import simulate_system
from cosim.physics.finite_bearing import finite_static_equilibrium
from cosim.physics.rolling_bearing import load_distribution_integral, rolling_force
from cosim.physics.system import SystemFileError, load_system, parse_system
from cosim.physics.system.description import tomllib
from cosim.physics.system.model import SystemModel
from cosim.system_cosim import simulate_system_ssp, system_ssp_path
from cosim.systems import PAPER

BALL = {"model": "ball", "elements": 10, "element_diameter": 0.015875,
        "pitch_diameter": 0.0975, "clearance": 12e-6}  # fmt: skip
ROLLER = {"model": "roller", "elements": 14, "element_diameter": 0.016,
          "pitch_diameter": 0.125, "roller_length": 0.016, "clearance": 10e-6}  # fmt: skip
FILM = ("diameter", "length", "clearance", "viscosity", "model")


def paper_dict() -> dict:
    return tomllib.loads(PAPER.read_text())


def with_bearing(data: dict, b: int, **keys) -> dict:
    data = copy.deepcopy(data)
    entry = {k: v for k, v in data["bearings"][b].items() if k not in FILM}
    entry.update(keys)
    data["bearings"][b] = entry
    return data


def faults(data: dict) -> list[str]:
    with pytest.raises(SystemFileError) as err:
        parse_system(data, source="my.toml")
    return err.value.messages


# --------------------------------------------------------------------- the keys


def test_ball_and_roller_keys_give_the_rolling_bearing_in_si_units():
    data = with_bearing(paper_dict(), 0, **BALL, contact_angle=10.0, cage_angle=30.0,
                        contact_damping=200.0)  # fmt: skip
    data = with_bearing(data, 3, **ROLLER)
    system = parse_system(data)
    b1, b4 = system.bearings[0], system.bearings[3]
    assert b1.rolling.kind == "ball" and b1.rolling.elements == 10
    assert b1.rolling.contact_angle == pytest.approx(math.radians(10.0), rel=1e-15)
    assert b1.cage_angle == pytest.approx(math.radians(30.0), rel=1e-15)
    assert b1.rolling.contact_damping == 200.0 and b1.clearance == 12e-6
    assert b4.rolling.kind == "roller" and b4.rolling.roller_length == 0.016
    assert b4.rolling.exponent == pytest.approx(10 / 9)


@pytest.mark.parametrize(
    ("keys", "key", "text"),
    [
        ({**BALL, "elements": 2}, "elements", "an integer in [3, 1,000]"),
        ({**BALL, "pitch_diameter": 0.01}, "pitch_diameter", "must be > element_diameter"),
        ({**BALL, "contact_angle": 90.0}, "contact_angle", "in [0, 90) degrees"),
        ({**BALL, "clearance": 0.02}, "clearance", "|clearance| < element_diameter"),
        ({**BALL, "contact_damping": -1.0}, "contact_damping", ">= 0 N s/m"),
        ({**BALL, "inner_conformity": 0.5}, "inner_conformity", "in (0.5, 1)"),
        ({**BALL, "viscosity": 0.02}, "viscosity", "not a key of a rolling-element bearing"),
        ({**BALL, "roller_length": 0.01}, "roller_length", "for model 'roller' only"),
        ({**ROLLER, "roller_length": None}, "roller_length", "is required (m, > 0)"),
    ],
)
def test_bad_rolling_bearing_data_is_refused_naming_the_table_key_and_range(keys, key, text):
    keys = {k: v for k, v in keys.items() if v is not None}
    (msg,) = faults(with_bearing(paper_dict(), 1, **keys))
    assert msg.startswith(f"my.toml: bearings[1] 'b2', key '{key}'"), msg
    assert text in msg, msg


@pytest.mark.parametrize(
    ("grooves", "key", "text"),
    [
        ([{"angle": 90.0, "width": 200.0}], "width", "in (0, 180] degrees"),
        ([{"angle": 90.0, "pressure": -1.0}], "pressure", ">= 0 Pa"),
        ([{"width": 20.0}], "angle", "is required"),
        ([{"angle": 90.0, "pressure": 1e5, "length": 1.0}], "length", "must stop short"),
        ([{"angle": 90.0, "depth": 1.0}], None, "unknown key 'depth'"),
    ],
)
def test_bad_groove_data_is_refused_naming_the_table_key_and_range(grooves, key, text):
    data = paper_dict()
    data["bearings"][3].update(model="finite", grooves=grooves)
    (msg,) = faults(data)
    where = "my.toml: bearings[3] 'b4', grooves[0]" + (f", key '{key}'" if key else "")
    assert msg.startswith(where) and text in msg, msg


def test_grooves_on_a_short_bearing_and_overlapping_grooves_are_refused():
    data = paper_dict()
    data["bearings"][0]["grooves"] = [{"angle": 90.0}]
    (msg,) = faults(data)
    assert "key 'grooves'" in msg and "for model 'finite'" in msg
    data = paper_dict()
    data["bearings"][0].update(model="finite", grooves=[{"angle": 90.0}, {"angle": 100.0}])
    (msg,) = faults(data)
    assert "key 'grooves'" in msg and "overlap" in msg


# ------------------------------------------------------- Harris through the file

HARRIS = """
name = "harris"
[[materials]]
name = "steel"
youngs_modulus = 2.1e11
density = 7800.0
[[shafts]]
name = "rotor"
material = "steel"
sections = [{ length = 0.4, outer_diameter = 0.08, elements = 4 }]
[[wheels]]
name = "disc"
shaft = "rotor"
z = 0.2
mass = 400.0
[[bearings]]
name = "ball"
shaft = "rotor"
z = 0.0
model = "ball"
elements = 360
element_diameter = 0.012
pitch_diameter = 0.1
clearance = 4e-6
contact_angle = 15.0
contact_stiffness = 1.0e10
axial_stiffness = 1.0e8
[[bearings]]
name = "roller"
shaft = "rotor"
z = 0.4
model = "roller"
elements = 360
element_diameter = 0.012
pitch_diameter = 0.1
contact_stiffness = 5.0e8
[[couplings]]
shaft = "rotor"
z = 0.4
torsional_stiffness = 1.0e4
[drive]
shaft = "rotor"
speed = 100.0
torque = 1.0
[load]
shaft = "rotor"
z = 0.4
[solver]
gravity = true
"""


def test_a_rotor_on_two_rolling_bearings_sinks_by_harriss_load_deflection_relation():
    """A 400 kg disc at mid-span of a shaft on a ball bearing (4 um play, contact angle
    15°) and a roller bearing (none, 0°), Z = 360, under gravity: each bearing carries
    half the weight, and its journal sinks by δ_r with Harris's F_r = Z K_n cos^(n+1) α
    J_r(ε) (δ_r − c_r)^n, ε = (1 − c_r/δ_r)/2, the many-element limit (seen: 4e-6 ball,
    ε = 0.19; 1e-8 roller, ε = 0.5); a missing cos (cos^2.5 15° = 0.917), a wrong
    exponent or J_r is off by percents."""
    model = SystemModel(parse_system(tomllib.loads(HARRIS)))
    weight = 9.81 * (400.0 + 7800.0 * math.pi * 0.04**2 * 0.4)
    cases = (("ball", 1.0e10, 4e-6, 15.0), ("roller", 5.0e8, 0.0, 0.0))
    for b, (kind, k_n, c_r, alpha) in enumerate(cases):
        st = model.static.bearing_static[b]
        assert st.x0 == pytest.approx(0.0, abs=1e-15)
        delta = -st.y0
        n = 1.5 if kind == "ball" else 10 / 9
        eps = 0.5 * (1 - c_r / delta)
        k_r = k_n * math.cos(math.radians(alpha)) ** (n + 1)  # radial, per element
        harris = 360 * k_r * load_distribution_integral(eps, n) * (delta - c_r) ** n
        assert harris == pytest.approx(weight / 2, rel=1e-4), kind
    assert 0.1 < 0.5 * (1 - 4e-6 / -model.static.bearing_static[0].y0) < 0.45  # a partial zone


def test_the_bearing_force_of_a_file_rings_at_the_varying_compliance_frequency():
    """The same rotor (40 kg disc) on two 8-element bearings at 300 rad/s under
    gravity, stepped by the monolithic engine for 0.6 s: the spectrum of each
    bearing's vertical force after 0.1 s peaks at Z·f_cage, f_cage = f_s/2 (1 −
    d cos α / D_p) (21.11 Hz for the ball bearing at α = 15°, 21.01 Hz for the roller
    bearing at 0°; the model's element-pass frequency to rounding, so a missing cos
    would be 0.5 % off), within one bin (2 Hz) of the spectrum's peak; a cage at f_s/2
    would put the line 11 bins higher (190.99 Hz)."""
    from cosim.physics.system.model import SystemStepper

    data = tomllib.loads(HARRIS)
    data["wheels"][0]["mass"] = 40.0
    for b in data["bearings"]:
        b.update(elements=8, clearance=0.0)
    data["drive"]["speed"] = 300.0
    data["solver"] = {"gravity": True, "steps_per_mesh_period": 128, "damping_ratio": 0.2}
    model = SystemModel(parse_system(data))
    stepper, bearings = SystemStepper(model), model.nonlinear_bearings
    stepper.start(bearings)
    n = int(0.6 / model.time_step)
    force, time = np.zeros((n, 2)), np.zeros(n)
    for k in range(n):
        out = stepper.step(bearings)
        force[k], time[k] = out.bearing_force[:, 1], out.time
    keep = time > 0.1
    freqs = np.fft.rfftfreq(int(keep.sum()), model.time_step)
    for b, alpha in enumerate((15.0, 0.0)):
        f_pass = 8 * 300.0 / (4 * math.pi) * (1 - 0.012 * math.cos(math.radians(alpha)) / 0.1)
        assert model.system.bearings[b].rolling.element_pass_frequency(300.0) == pytest.approx(
            f_pass, rel=1e-14
        )
        y = force[keep, b] - force[keep, b].mean()
        peak = freqs[np.argmax(np.abs(np.fft.rfft(y * np.hanning(y.size))))]
        assert abs(peak - f_pass) <= freqs[1], b


# ----------------------------------------------------- grooves against the calculator


def test_a_grooved_bearing_in_a_file_carries_its_load_where_the_calculator_says():
    """The file's static journal position of a grooved finite bearing, given to
    `cosim bearing force --model finite --groove` (the calculator, its own path to
    the direct solve), gives back the bearing's static load; the groove moves the
    journal (it is in the loaded zone)."""
    data = paper_dict()
    data["bearings"][3].update(model="finite", grooves=[{"angle": 90.0, "width": 20.0}])
    model = SystemModel(parse_system(data))
    st, load = model.static.bearing_static[3], model.static.loads[3]
    b = model.system.bearings[3]
    argv = ["bearing", "force", "--model", "finite", "--diameter", repr(b.diameter),
            "--length", repr(b.length), "--clearance", repr(b.clearance), "--viscosity",
            repr(b.viscosity), "--speed", repr(model.bearing_speed(3)), "--x", repr(st.x0),
            "--y", repr(st.y0), "--groove", "90:20", "--json"]  # fmt: skip
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(argv) == 0
    calc = json.loads(out.getvalue())
    assert calc["grooves"] == [{"angle": 90.0, "width": 20.0, "pressure": 0.0, "length": 1.0}]
    assert np.array(calc["F"]) == pytest.approx(-load, rel=1e-8)
    q = np.array([[st.x0, st.y0]] * 4)
    f, k, _ = model.nonlinear_bearings.evaluate(q, np.zeros_like(q), 0.0)
    assert f[3] == pytest.approx(calc["F"], rel=1e-12)
    assert k[3] == pytest.approx(np.array(calc["K"]), rel=1e-10)
    plain = finite_static_equilibrium(model._journal(b), load, model.bearing_speed(3),
                                      model="direct")  # fmt: skip
    assert math.hypot(plain.x0 - st.x0, plain.y0 - st.y0) > 0.1 * b.clearance  # 0.12
    # the warm start of the operating-geometry passes lands where a cold start does
    cold = finite_static_equilibrium(model._journal(b), load, model.bearing_speed(3),
                                     model="direct", grooves=b.grooves)  # fmt: skip
    assert (cold.x0, cold.y0) == pytest.approx((st.x0, st.y0), abs=1e-9 * b.clearance)


def test_a_grooved_short_bearing_run_as_short_is_refused(capsys, tmp_path):
    data = paper_dict()
    data["bearings"][3].update(model="linear", film="short")
    data["bearings"][3]["grooves"] = [{"angle": 60.0}]
    (msg,) = faults(data)
    assert "key 'grooves'" in msg


# ------------------------------------------------------------------ the FMUs


def small_file_text() -> str:
    """The paper's system, 8 elements per shaft, 8 steps per mesh period: b1 a ball
    bearing with contact damping, b2 one with its cage at 10 deg, b3 a roller bearing,
    b4 a finite film with an ambient groove at 90 deg."""
    text = PAPER.read_text().replace("elements = 32", "elements = 8")
    text = text.replace('name = "paper"', 'name = "rolling_small"')
    text = text.replace("steps_per_mesh_period = 32", "steps_per_mesh_period = 8")
    head, rest = text.split("[[bearings]]", 1)
    tail = rest[rest.index("[[meshes]]") :]

    def table(name, shaft, z, keys):
        rows = [f'name = "{name}"', f'shaft = "{shaft}"', f"z = {z}"]
        rows += [f"{k} = {json.dumps(v)}" for k, v in keys.items()]
        return "[[bearings]]\n" + "\n".join(rows) + "\n\n"

    bearings = (
        table("b1", "input", 0.0, {**BALL, "contact_damping": 200.0, "axial_stiffness": 1e8})
        + table("b2", "input", 0.16, {**BALL, "cage_angle": 10.0})
        + table("b3", "output", 0.0, {**ROLLER, "axial_stiffness": 1e8})
        + table(
            "b4",
            "output",
            0.16,
            {
                "model": "finite",
                "diameter": 0.09,
                "length": 0.018,
                "clearance": 110e-6,
                "viscosity": 0.02,
            },
        ).replace("\n\n", "\ngrooves = [ { angle = 90.0, width = 20.0 } ]\n\n")  # fmt: skip
    )
    return head + bearings + tail


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("rolling") / "rolling_small.toml"
    path.write_text(small_file_text())
    return path


@pytest.fixture(scope="module")
def small_model(small) -> SystemModel:
    return SystemModel(load_system(small))


def test_build_maps_ball_roller_and_grooves_to_their_fmu_parameters(small_model):
    par = bearing_parameters(small_model)
    assert par["b1"]["kind"] == 0 and par["b3"]["kind"] == 1
    assert par["b1"]["elements"] == 10 and par["b3"]["roller_length"] == 0.016
    assert par["b1"]["contact_damping"] == 200.0 and par["b1"]["clearance"] == 12e-6
    assert par["b2"]["cage_angle_start"] == pytest.approx(math.radians(10.0), rel=1e-15)
    assert par["b2"]["omega"] == 700.0
    assert par["b3"]["omega"] == pytest.approx(-700.0 * 26 / 157, rel=1e-14)
    assert par["b4"]["grooves"] == 1
    assert par["b4"]["groove1_angle"] == pytest.approx(math.pi / 2, rel=1e-15)
    assert par["b4"]["groove1_width"] == pytest.approx(math.radians(20.0), rel=1e-15)
    assert par["b4"]["groove1_length"] == 1.0


def _rows(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path / "results.csv", newline="") as f:
        reader = csv.reader(f)
        head = next(reader)
        return head, np.array([[float(v) for v in row] for row in reader])


def test_rolling_and_grooved_bearings_through_their_fmus_equal_the_monolithic_run(
    small, small_model, tmp_path
):
    """One mesh period (8 steps): the RollingElementBearing FMUs (their cage angle
    their own state, advanced by the master's doStep) and the grooved
    FiniteJournalBearing FMU against the monolithic engine (cage angle θ_0 + ω_cage t,
    the same rolling_force): journals within 1e-6 C (C = 10 um, the smallest play),
    forces within 1e-6 of their largest value (seen 1e-10), 3e-5 for the film's (its
    damping force follows the velocity; seen 1.05e-5 at 8 steps per mesh period, 3e-8
    at 32)."""
    cosim = simulate_system_ssp(system_ssp_path(small), tmp_path / "cosim", periods=1)
    mono = simulate_system(small, tmp_path / "mono", periods=1)
    head, a = _rows(tmp_path / "cosim")
    head_m, b = _rows(tmp_path / "mono")
    assert head == head_m and a.shape == b.shape == (9, len(head))
    for j, name in enumerate(head):
        diff = np.max(np.abs(a[:, j] - b[:, j]))
        if name.endswith(("_x", "_y", "_transmission_error")):
            assert diff < 1e-6 * 10e-6, name
        elif name.endswith(("_Fx", "_Fy", "_force")):
            film = name.startswith("b4_")  # C v: 1e-6 C in q is 1e-6 C (2/h) in v
            assert diff < (3e-5 if film else 1e-6) * np.max(np.abs(b[:, j])), name
    assert cosim["bearing_stepped"] == [True, True, True, False]
    # the recorded ball force is rolling_force at the recorded journal state and cage
    rb = small_model.system.bearings[1].rolling
    t, x, y, vx, vy = (a[-1, head.index(c)] for c in ("time", "b2_x", "b2_y", "b2_vx", "b2_vy"))
    st = rolling_force(rb, x, y, vx, vy, math.radians(10.0) + rb.cage_speed(700.0) * t)
    assert a[-1, head.index("b2_Fy")] == pytest.approx(st.fy, rel=1e-9)
    assert mono["eps_max"][0] is None  # no eccentricity ratio for a rolling bearing


def test_a_run_up_turns_the_rolling_cages_and_the_grooved_film_at_the_drives_speed(
    small, small_model, tmp_path
):
    """A 700 -> 900 rad/s ramp over one mesh period at 900 rad/s (8 steps): the
    monolithic engine's cages follow the drive (θ_0 + ω_cage0 t + (ω_cage0/ω0) φ with
    φ = α t²/2 of the linear ramp, the closed form checked on b2's recorded force) and
    its grooved film turns at the shaft's speed, as the FMUs do (the master drives
    their omega; a rolling FMU holds the step's mean speed, so its cage gains the
    trapezoid of the speed): journals within 1e-6 C,
    forces within 1e-6 of their largest value (3e-5 for the grooved film). Before, the
    monolithic engine held both at 700 rad/s (cage angles off by ~1e-3 rad here)."""
    from cosim.physics.drive import SpeedProfile

    profile = SpeedProfile.ramp(700.0, 900.0)
    cosim = simulate_system_ssp(
        system_ssp_path(small), tmp_path / "cosim", periods=1, speed_profile=profile
    )
    simulate_system(small, tmp_path / "mono", periods=1, speed_profile=profile)
    head, a = _rows(tmp_path / "cosim")
    head_m, b = _rows(tmp_path / "mono")
    assert head == head_m and a.shape == b.shape == (9, len(head))
    assert b[-1, head.index("drive_speed")] == pytest.approx(900.0, rel=1e-12)
    for j, name in enumerate(head):
        diff = np.max(np.abs(a[:, j] - b[:, j]))
        if name.endswith(("_x", "_y", "_transmission_error")):
            assert diff < 1e-6 * 10e-6, name
        elif name.endswith(("_Fx", "_Fy", "_force")):
            film = name.startswith("b4_")
            assert diff < (3e-5 if film else 1e-6) * np.max(np.abs(b[:, j])), name
    assert cosim["bearing_omega_driven"][:3] == [True, True, True]
    rb = small_model.system.bearings[1].rolling
    t, x, y, vx, vy = (b[-1, head.index(c)] for c in ("time", "b2_x", "b2_y", "b2_vx", "b2_vy"))
    alpha = 200.0 / t
    angle = math.radians(10.0) + rb.cage_speed(700.0) * (t + alpha * t**2 / (2 * 700.0))
    st = rolling_force(rb, x, y, vx, vy, angle)
    assert b[-1, head.index("b2_Fy")] == pytest.approx(st.fy, rel=1e-9)


def test_the_composite_of_a_rolling_system_file_turns_the_cages_as_cosim_run(small, tmp_path):
    """The composite FMU's engine (FileCoupledSystem) on the SSP of the small file,
    one mesh period (8 steps), against cosim run --coupling newton on the same SSP:
    journals within 1e-6 of the smallest play (10 um), forces within 1e-6 of their
    largest value. A composite that does not step the rolling bearings' cages (as
    before) was 2e-2 of the play off in b1_x, b1_Fx 6.4 N instead of 61.2 N. Its
    interface gives no ε to the rolling bearings (their play may be 0 or a preload),
    one to the grooved film bearing b4."""
    from cosim.composite import coupled_system, open_system, system_interface

    ssp = system_ssp_path(small)
    simulate_system_ssp(ssp, tmp_path / "run", coupling="newton", periods=1)
    head, ref = _rows(tmp_path / "run")
    names = ["b1", "b2", "b3", "b4"]
    spec = open_system(ssp)
    saved = list(sys.path)  # an in-process pythonfmu FMU leaves its resources there
    system = coupled_system(spec, "newton")
    try:
        assert system.dt == pytest.approx(ref[1, head.index("time")], rel=1e-12)
        for k in range(9):
            if k:
                system.advance(system.dt)
            assert system.time == pytest.approx(ref[k, head.index("time")], rel=1e-12)
            for i, name in enumerate(names):
                for j, q in enumerate("xy"):
                    gap = abs(system.motion[i, j] - ref[k, head.index(f"{name}_{q}")])
                    assert gap < 1e-6 * 10e-6, (k, name, q)
                    col = ref[:, head.index(f"{name}_F{q}")]
                    assert abs(system.forces[i, j] - col[k]) < 1e-6 * np.max(np.abs(col)), (
                        k, name, q,
                    )  # fmt: skip
        assert [inst in system.master.timed.instances for inst in system.run.bearings] == [
            True, True, True, False,
        ]  # fmt: skip
        assert np.isnan(system.clearances[:3]).all() and system.clearances[3] == 110e-6
    finally:
        system.close()
        sys.path[:] = saved
    interface = system_interface(spec)
    assert interface.bearings == tuple(names) and interface.film == (False, False, False, True)


def test_a_finite_swap_sweep_of_a_file_with_rolling_bearings_prepares_only_the_films(small):
    """The sweep's preparation builds finite-film tables for the L/D of the bearings
    a finite swap makes films of; a rolling bearing has no length or diameter (it
    raised TypeError there and the whole sweep died before its first point)."""
    from cosim.sweep import _prepare_files, file_grid

    _prepare_files(file_grid(small, [700.0], [200.0], bearings=["finite"], engine="monolithic"))
