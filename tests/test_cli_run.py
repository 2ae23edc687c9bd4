"""``cosim run`` and ``cosim model`` from the command line."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from helpers import (
    operating_geometry_by_hand,
    saved_figures,
    textbook_contact_ratio,
    torsional_mode_by_hand,
)

from cosim.cli import main


def test_model_json_reports_contact_ratio_and_static_bearings(capsys):
    """Every figure against a computation of its own: the contact ratio from the
    textbook formula at the reported centre distance, that distance from the
    journals' static positions (bearing calculator) plus the Timoshenko beam
    deflection, each journal's eps from the bearing calculator under its reported
    load (half the mesh force C/r_b1), the first mode from the gear train's
    inertia on the load coupling, the damped modes from the model's eigenvalues.
    Defects caught: the geometry taken at the nominal 0.366 m (the journals' ~66 µm
    shift ignored; eps_alpha 1.7206 instead of 1.7042), loads or eps of another
    bearing or speed, a wrong mode list, frequencies in rad/s."""
    from cosim.physics.bearing import static_equilibrium
    from cosim.physics.structure import GearShaftModel, SystemParameters

    assert main(["model", "--json", "--modes", "4"]) == 0
    facts = json.loads(capsys.readouterr().out)
    p = SystemParameters()
    g = p.gear
    a = facts["operating_centre_distance_m"]
    assert a == pytest.approx(operating_geometry_by_hand(p)[0], abs=1e-10)
    ratio = textbook_contact_ratio(g.teeth_pinion, g.teeth_gear, g.module, g.pressure_angle,
                                   g.profile_shift_pinion, g.profile_shift_gear,
                                   g.addendum_coefficient, a)  # fmt: skip
    assert facts["contact_ratio"] == pytest.approx(ratio, rel=1e-12)
    assert facts["operating_pressure_angle_rad"] == pytest.approx(
        math.acos((g.base_radius_pinion + g.base_radius_gear) / a), rel=1e-12
    )
    assert len(facts["bearings"]) == 4
    half = 0.5 * p.torque / g.base_radius_pinion
    for b, fact in enumerate(facts["bearings"]):
        assert fact["bearing"] == b + 1
        assert math.hypot(*fact["load_N"]) == pytest.approx(half, rel=1e-12)
        ref = static_equilibrium(p.bearings[b], fact["load_N"], p.bearing_speed(b))
        assert fact["eps"] == pytest.approx(ref.eps, rel=1e-12), b
        assert (fact["x0_m"], fact["y0_m"]) == pytest.approx((ref.x0, ref.y0), rel=1e-12), b
    modes = facts["natural_frequencies"]
    assert len(modes) == 4
    # the train turning on the soft load coupling: the coupling and the gear shaft's
    # torsion carry (nearly) all its strain energy
    assert modes[0]["hz"] == pytest.approx(torsional_mode_by_hand(p), rel=1e-3)
    assert modes[0]["type"] == "torsion"
    assert modes[0]["energy_shares"]["torsion"] == pytest.approx(1.0, abs=1e-3)
    assert all(m1["hz"] < m2["hz"] for m1, m2 in zip(modes[:-1], modes[1:], strict=True))
    freq, zeta = GearShaftModel(p).damped_modes()
    damped = facts["damped_modes"]
    assert len(damped) == 4
    np.testing.assert_allclose([m["hz"] for m in damped], freq[:4], rtol=1e-9)
    np.testing.assert_allclose([m["damping_ratio"] for m in damped], zeta[:4], rtol=1e-9)


def test_run_monolithic_writes_results_summary_and_plots(tmp_path, capsys, monkeypatch):
    """The --json summary's figures are the ones results.csv holds (recomputed here
    from the rows), and the plots draw those rows: catches a summary computed from
    other rows than those written (e.g. over the wrong window), a stale summary.json,
    a plot of another bearing, window or quantity, or a wrong unit scale (µm, ms)."""
    import matplotlib.image as mpimg

    from cosim.io.results import read_results

    figures = saved_figures(monkeypatch)
    out = tmp_path / "run"
    code = main(
        ["run", "--engine", "monolithic", "--periods", "8", "--out", str(out), "--plot", "--json"]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary == json.loads((out / "summary.json").read_text())
    assert summary["engine"] == "monolithic" and summary["bearing"] == "nonlinear"
    data = read_results(out / "results.csv")
    assert summary["steps"] == len(data["time"]) - 1 == 8 * 32
    clearances = (150e-6, 150e-6, 110e-6, 110e-6)
    window = 32 * 26  # one pinion revolution of steps, or the whole run if shorter
    for b in range(4):
        x, y = data[f"b{b + 1}_x"], data[f"b{b + 1}_y"]
        force = np.hypot(data[f"b{b + 1}_Fx"], data[f"b{b + 1}_Fy"])[-window:]
        assert summary["eps_max"][b] == pytest.approx(np.hypot(x, y).max() / clearances[b])
        assert summary["bearing_force_p2p"][b] == pytest.approx(np.ptp(force))
        assert summary["bearing_force_max"][b] == pytest.approx(force.max())
    late = data["mesh_force"][8 * 32 // 2 :]  # rows from t = T/2 on (the second half)
    r = late.max() / summary["static_mesh_force_max"]
    assert summary["dynamic_factor"] == pytest.approx(r)
    assert 1.0 < summary["coupling_iterations_mean"] <= summary["coupling_iterations_max"]
    for name in ("orbit_b1.png", "orbit_b3.png", "force_b1.png", "mesh.png"):
        assert mpimg.imread(out / name).ndim == 3, name  # a readable image
    # what the plots draw (the run is shorter than a revolution: "last revolution" = all)
    for b in (1, 3):
        whole, last = figures[f"orbit_b{b}.png"].axes
        orbit = np.column_stack([data[f"b{b}_x"], data[f"b{b}_y"]]) * 1e6
        for ax in (whole, last):
            circle, path = ax.lines[0].get_xydata(), ax.lines[1].get_xydata()
            np.testing.assert_allclose(np.hypot(*circle.T), clearances[b - 1] * 1e6, rtol=1e-12)
            np.testing.assert_allclose(path, orbit, rtol=1e-12)
    (ax,) = figures["force_b1.png"].axes
    angle, norm = ax.lines[0].get_xydata().T
    np.testing.assert_allclose(norm, np.hypot(data["b1_Fx"], data["b1_Fy"]), rtol=1e-12)
    np.testing.assert_allclose(np.radians(angle), 700.0 * data["time"], rtol=1e-9, atol=1e-12)
    mesh = figures["mesh.png"].axes  # rows: mesh force, TE; columns: whole run, last 4 periods
    np.testing.assert_allclose(mesh[0].lines[0].get_xdata(), data["time"] * 1e3, rtol=1e-12)
    np.testing.assert_allclose(mesh[0].lines[0].get_ydata(), data["mesh_force"], rtol=1e-12)
    te = mesh[2].lines[0].get_ydata()
    np.testing.assert_allclose(te, data["transmission_error"] * 1e6, rtol=1e-12)
    tail = mesh[1].lines[0].get_ydata()
    np.testing.assert_allclose(tail, data["mesh_force"][-4 * 32 - 1 :], rtol=1e-12)


def test_run_with_a_bad_parameter_exits_2_without_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", "run", "--engine", "monolithic", "--speed", "-5",
         "--out", str(tmp_path)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 2
    assert "speed" in proc.stderr and "Traceback" not in proc.stderr


def test_run_json_prints_the_failed_summary_and_exits_2(tmp_path):
    """A failed run under --json still prints its summary on stdout (status and
    reason, the steps kept), so a script reading stdout learns why; exit 2."""
    out = tmp_path / "wall"
    # 60 kN·m at 100 rad/s drives the pinion journals into the bearing wall at step 67,
    # at every step length down to dt/16 (20 kN·m, which failed at step 38 before the
    # monolithic engine cut steps, now runs)
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", "run", "--engine", "monolithic", "--speed", "100",
         "--torque", "60000", "--periods", "4", "--out", str(out), "--json"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "failed at step" in proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["status"] == "failed" and "wall" in summary["reason"]
    assert summary["failure_kind"] == "wall" and summary["rejected_steps"] >= 4
    assert summary == json.loads((out / "summary.json").read_text())
    rows = (out / "results.csv").read_text().splitlines()
    assert 0 < summary["steps"] == len(rows) - 2 < 4 * 32  # header, t = 0, the steps kept


def test_cosim_plots_use_the_systems_own_clearances_and_mismatches_are_reported(
    tmp_path, capsys, monkeypatch
):
    """A user's SSP with wider clearances (structure and bearings changed together)
    is plotted with its own clearance circles, not the paper's; a bearing FMU whose
    oil differs from the structure's copy is named in summary.json and on stderr.
    Catches `--plot` drawing the default SystemParameters for an SSP run."""
    import re
    import zipfile

    from cosim.io.ssp_pack import paper_system_path

    with zipfile.ZipFile(paper_system_path("nonlinear")) as zf:
        files = {n: zf.read(n) for n in zf.namelist()}
    paper = files["resources/paper.ssv"].decode()
    files["resources/paper.ssv"] = re.sub(
        r'("structure\.b1_clearance"><ssv:Real value=")[^"]+', r"\g<1>0.0002", paper
    ).encode()
    bearings = files["resources/bearings_nonlinear.ssv"].decode()
    bearings = re.sub(r'("bearing1\.clearance"><ssv:Real value=")[^"]+', r"\g<1>0.0002", bearings)
    bearings = re.sub(r'("bearing4\.viscosity"><ssv:Real value=")[^"]+', r"\g<1>0.03", bearings)
    files["resources/bearings_nonlinear.ssv"] = bearings.encode()
    ssp = tmp_path / "wide.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    out = tmp_path / "run"
    saved = saved_figures(monkeypatch)
    assert main(["run", str(ssp), "--periods", "1", "--out", str(out), "--plot", "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["bearing_parameter_mismatch"] == [
        "bearing4.viscosity = 0.03 Pa.s, structure.b4_viscosity = 0.02"
    ]
    assert "bearing4.viscosity" in captured.err
    circles = [
        line for ax in saved["orbit_b1.png"].axes for line in ax.lines
        if line.get_label() == "clearance"
    ]  # fmt: skip
    assert circles
    for line in circles:  # the system's 200 µm, not the paper's 150 µm
        radius = np.hypot(line.get_xdata(), line.get_ydata())
        np.testing.assert_allclose(radius, 200.0, rtol=1e-12)
