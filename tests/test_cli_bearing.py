"""``cosim bearing static|force``: JSON contract, negative-number spellings, user errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from helpers import saved_figures

from cosim.cli import main
from cosim.physics.bearing import JournalBearing, film_force, static_equilibrium
from cosim.physics.finite_bearing import ReynoldsGrid

GEOM = [
    "--diameter", "0.070", "--length", "0.014", "--clearance", "150e-6",
    "--viscosity", "0.02", "--speed", "700",
]  # fmt: skip
B1 = JournalBearing(0.070, 0.014, 150e-6, 0.02)


def run_in_process(capsys, argv):
    status = main(argv)
    out = capsys.readouterr()
    return status, out.out, out.err


def run_subprocess(argv):
    return subprocess.run(
        [sys.executable, "-m", "cosim.cli", *argv], capture_output=True, text=True, timeout=120
    )


def test_static_json_has_the_contract_keys_and_balances_the_load(capsys):
    status, out, err = run_in_process(
        capsys, ["bearing", "static", *GEOM, "--load", "2047", "--json"]
    )
    assert status == 0, err
    data = json.loads(out)
    for key in ("eps", "attitude_angle", "x0", "y0", "K", "C"):
        assert key in data
    assert np.shape(data["K"]) == (2, 2) and np.shape(data["C"]) == (2, 2)

    # Ocvirk: W = μωRL³/(4C²)·ε/(1−ε²)²·√(16ε² + π²(1−ε²)), solved here by bisection
    def capacity(e):
        return (
            0.02
            * 700
            * 0.035
            * 0.014**3
            / (4 * (150e-6) ** 2)
            * e
            / (1 - e * e) ** 2
            * math.sqrt(16 * e * e + math.pi**2 * (1 - e * e))
        )

    lo, hi = 0.0, 0.9999
    for _ in range(100):
        lo, hi = ((lo + hi) / 2, hi) if capacity((lo + hi) / 2) < 2047 else (lo, (lo + hi) / 2)
    assert data["eps"] == pytest.approx(lo, rel=1e-9)
    assert math.tan(data["attitude_angle"]) == pytest.approx(
        math.pi * math.sqrt(1 - data["eps"] ** 2) / (4 * data["eps"]), rel=1e-10
    )
    # the journal sits below the centre, shifted in the sense of rotation (+x for omega > 0)
    assert data["y0"] < 0 < data["x0"]
    f = film_force(B1, data["x0"], data["y0"], 0.0, 0.0, 700.0)
    np.testing.assert_allclose(f.force, [0.0, 2047.0], atol=1e-9 * 2047)
    np.testing.assert_allclose(data["K"], f.K, rtol=1e-12)
    np.testing.assert_allclose(data["C"], f.C, rtol=1e-12)


def test_static_json_negative_speed_mirrors_the_position(capsys):
    argv = ["bearing", "static", *GEOM[:-1], "-700", "--load", "500", "--json"]
    status, out, _ = run_in_process(capsys, argv)
    assert status == 0
    data = json.loads(out)
    ref = static_equilibrium(B1, (0.0, -500.0), 700.0)
    assert data["x0"] == pytest.approx(-ref.x0, rel=1e-12)
    assert data["attitude_angle"] == pytest.approx(-ref.attitude_angle, rel=1e-12)


def test_force_json_has_the_contract_keys(capsys):
    argv = ["bearing", "force", *GEOM, "--x", "4e-5", "--y", "-1.2e-04", "--vx", "0.01",
            "--vy", "-0.02", "--json"]  # fmt: skip
    status, out, err = run_in_process(capsys, argv)
    assert status == 0, err
    data = json.loads(out)
    assert set(data) >= {"F", "K", "C", "eps", "h_min", "p_max"}
    ref = film_force(B1, 4e-5, -1.2e-4, 0.01, -0.02, 700.0)
    np.testing.assert_allclose(data["F"], ref.force, rtol=1e-15)
    np.testing.assert_allclose(data["K"], ref.K, rtol=1e-15)
    np.testing.assert_allclose(data["C"], ref.C, rtol=1e-15)
    assert data["eps"] == pytest.approx(ref.eps, rel=1e-15)
    assert data["h_min"] == pytest.approx(150e-6 * (1 - ref.eps), rel=1e-12)
    assert data["p_max"] == pytest.approx(ref.p_max, rel=1e-15)


@pytest.mark.parametrize("spelling", [["--y", "-1.2e-05"], ["--y=-1.2e-05"], ["--y", "-0.000012"]])
def test_force_accepts_both_spellings_of_a_negative_value(spelling):
    argv = ["bearing", "force", *GEOM, "--x", "3e-5", *spelling, "--json"]
    proc = run_subprocess(argv)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    ref = film_force(B1, 3e-5, -1.2e-5, 0.0, 0.0, 700.0)
    np.testing.assert_allclose(data["F"], ref.force, rtol=1e-14)
    assert data["eps"] == pytest.approx(math.hypot(3e-5, 1.2e-5) / 150e-6, rel=1e-14)


def _table(out: str) -> dict[str, tuple[float, str]]:
    """{name: (number, unit)} of a readable table (header line, then
    ``  name  value  unit`` rows)."""
    rows = {}
    for line in out.splitlines()[1:]:
        name, value, unit = line.split(maxsplit=2)
        rows[name] = (float(value), unit)
    return rows


def test_readable_tables_show_the_figures_with_their_units(capsys):
    """The tables print each figure of the calculator with its SI unit (to the
    printed 7 digits, eps and the angle to 6 decimals): catches Kxy and Kyx (or any
    two rows) swapped, a value printed in another unit (µm, MPa, N/mm) or a unit
    label on the wrong row."""
    status, out, _ = run_in_process(capsys, ["bearing", "static", *GEOM, "--load", "2047"])
    assert status == 0
    table = _table(out)
    ref = static_equilibrium(B1, (0.0, -2047.0), 700.0)
    expected = {
        "eps": (ref.eps, "-"), "x0": (ref.x0, "m"), "y0": (ref.y0, "m"),
        "h_min": (ref.film.h_min, "m"), "p_max": (ref.film.p_max, "Pa"),
    }  # fmt: skip
    for ij, (i, j) in zip(("xx", "xy", "yx", "yy"), ((0, 0), (0, 1), (1, 0), (1, 1)), strict=True):
        expected[f"K{ij}"] = (ref.K[i][j], "N/m")
        expected[f"C{ij}"] = (ref.C[i][j], "N·s/m")
    assert set(table) == {*expected, "attitude_angle"}
    for name, (value, unit) in expected.items():
        assert table[name][1] == unit, name
        assert table[name][0] == pytest.approx(value, rel=1e-6, abs=1e-6 if unit == "-" else 0)
    angle, unit = table["attitude_angle"]
    assert angle == pytest.approx(ref.attitude_angle, abs=1e-6) and unit.startswith("rad (")
    assert f"{math.degrees(ref.attitude_angle):.3f} deg" in unit

    state = (1e-5, -2e-5, 0.01, -0.02)
    argv = ["bearing", "force", *GEOM, "--x", "1e-5", "--y", "-2e-5", "--vx", "0.01",
            "--vy", "-0.02"]  # fmt: skip
    status, out, _ = run_in_process(capsys, argv)
    assert status == 0
    table = _table(out)
    f = film_force(B1, *state, 700.0)
    expected = {
        "Fx": (f.fx, "N"), "Fy": (f.fy, "N"), "eps": (f.eps, "-"), "h_min": (f.h_min, "m"),
        "p_max": (f.p_max, "Pa"),
    }  # fmt: skip
    for ij, (i, j) in zip(("xx", "xy", "yx", "yy"), ((0, 0), (0, 1), (1, 0), (1, 1)), strict=True):
        expected[f"K{ij}"] = (f.K[i][j], "N/m")
        expected[f"C{ij}"] = (f.C[i][j], "N·s/m")
    assert set(table) == set(expected)
    assert abs(f.K[0][1] - f.K[1][0]) > 0.1 * abs(f.K[0][1])  # a swap would show
    for name, (value, unit) in expected.items():
        assert table[name] == (pytest.approx(value, rel=1e-6, abs=1e-6 if unit == "-" else 0),
                               unit), name  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["bearing", "static", *GEOM[:4], "--clearance", "-1", *GEOM[6:], "--load", "10"],
         "clearance"),
        (["bearing", "force", *GEOM[:6], "--viscosity", "0", *GEOM[8:], "--x", "0", "--y", "0"],
         "viscosity"),
        (["bearing", "force", *GEOM, "--x", "1e-4", "--y", "-1.2e-4"], "eps"),
        (["bearing", "static", *GEOM, "--load", "1e9"], "cannot carry"),
        (["bearing", "static", *GEOM[:-1], "0", "--load", "10"], "speed"),
        (["bearing", "force", *GEOM, "--x", "nan", "--y", "0"], "finite"),
    ],
)  # fmt: skip
def test_bad_input_exits_2_with_one_paragraph_and_no_traceback(argv, needle):
    proc = run_subprocess(argv)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert needle in proc.stderr
    assert proc.stderr.strip().count("\n") == 0  # one paragraph, one line
    assert proc.stdout == ""


def ocvirk_capacity(eps: float, omega: float = 700.0) -> float:
    """W(ε) of bearing 1 (N): μωRL³/(4C²)·ε/(1−ε²)²·√(16ε² + π²(1−ε²)) (DESIGN §3.3)."""
    factor = 0.02 * omega * 0.035 * 0.014**3 / (4 * (150e-6) ** 2)
    return factor * eps / (1 - eps**2) ** 2 * math.sqrt(16 * eps**2 + math.pi**2 * (1 - eps**2))


def short_bearing_mid_plane_pressure(eps: float, theta, omega: float = 700.0):
    """Film pressure (Pa) of bearing 1 at rest at ε, mid-plane, θ from the thickest
    film: p = 3μωL²ε sin θ / (4C²(1 + ε cos θ)³) on the active half, 0 < θ < π."""
    return (3 * 0.02 * omega * 0.014**2 * eps * np.sin(theta)
            / (4 * (150e-6) ** 2 * (1 + eps * np.cos(theta)) ** 3))  # fmt: skip


def short_bearing_peak_angle(eps: float) -> float:
    """θ of the peak pressure: cos θ = (1 − √(1 + 24ε²)) / (4ε)."""
    return math.acos((1 - math.sqrt(1 + 24 * eps**2)) / (4 * eps))


def _signed(ax, label: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(load N, |value|, sign) of a coefficient drawn by |y| on log axes: the labelled
    line where it is > 0, the unlabelled dotted one after it where < 0 (both at the
    two points around a sign change, whose sign is then 0: not told)."""
    lines = ax.lines
    i = next(k for k, line in enumerate(lines) if line.get_label() == label)
    load, pos = lines[i].get_xydata().T
    neg = lines[i + 1].get_ydata()
    sign = np.isfinite(pos).astype(float) - np.isfinite(neg)
    return load, np.where(np.isfinite(pos), pos, neg), sign


def test_plot_writes_pngs_that_draw_the_calculator(tmp_path, capsys, monkeypatch):
    """The static plots draw the short-bearing closed forms: each (W, ε) of the sweep
    on Ocvirk's load capacity, the attitude angle on tan φ = π√(1−ε²)/(4ε), the
    coefficients those of the static solution at each load (signs included), the
    pressure map's maximum the closed-form peak pressure, the film thickness
    C − x0 cos ψ − y0 sin ψ. Catches a plot of another quantity or bearing, Kxy and
    Kyx swapped, a unit scale (MPa, µm, degrees) applied twice or not at all."""
    figures = saved_figures(monkeypatch)
    outdir = tmp_path / "plots"
    argv = ["bearing", "static", *GEOM, "--load", "2047", "--json", "--plot", str(outdir)]
    status, out, err = run_in_process(capsys, argv)
    assert status == 0, err
    data = json.loads(out)  # stdout stays pure JSON; the written files are listed on stderr
    pngs = sorted(p.name for p in outdir.glob("*.png"))
    assert pngs == ["bearing_pressure.png", "bearing_static_sweep.png"]
    for p in outdir.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    eps_ax, k_ax, c_ax, angle_ax = figures["bearing_static_sweep.png"].axes
    load, eps = next(ln for ln in eps_ax.lines if ln.get_label() == "ε").get_xydata().T
    assert eps.min() == pytest.approx(0.01, rel=1e-6) and eps.max() == pytest.approx(0.98)
    capacity = np.array([ocvirk_capacity(e) for e in eps])
    np.testing.assert_allclose(capacity, load, rtol=1e-6)
    angle = angle_ax.lines[0].get_ydata()
    np.testing.assert_allclose(
        np.tan(np.radians(angle)), np.pi * np.sqrt(1 - eps**2) / (4 * eps), rtol=1e-6
    )
    sols = [static_equilibrium(B1, (0.0, -w), 700.0) for w in load]
    for ax, key in ((k_ax, "K"), (c_ax, "C")):
        for ij, (i, j) in zip(("xx", "xy", "yx", "yy"), ((0, 0), (0, 1), (1, 0), (1, 1)),
                              strict=True):  # fmt: skip
            drawn_load, size, sign = _signed(ax, key + ij)
            np.testing.assert_allclose(drawn_load, load, rtol=1e-15)
            ref = np.array([np.asarray(getattr(s, key))[i, j] for s in sols])
            np.testing.assert_allclose(size, np.abs(ref), rtol=1e-9, err_msg=key + ij)
            told = sign != 0
            assert told.sum() >= len(load) - 2  # at most one sign change drawn
            assert np.all(sign[told] == np.sign(ref[told])), key + ij

    pressure_ax, film_ax = figures["bearing_pressure.png"].axes[:2]
    (contours,) = pressure_ax.collections
    theta = short_bearing_peak_angle(data["eps"])
    peak = short_bearing_mid_plane_pressure(data["eps"], theta)
    assert data["p_max"] == pytest.approx(peak, rel=1e-9)
    # the map samples ψ every 0.5° (z = 0 among its rows): its maximum lies between the
    # closed form at the peak and the lower of its values a quarter degree either side
    half_step = math.radians(0.25)
    lowest = short_bearing_mid_plane_pressure(data["eps"], theta + np.array([-1, 1]) * half_step)
    assert lowest.min() <= contours.zmax * 1e6 <= peak * (1 + 1e-12)
    # the film h(ψ) (the other line is the dashed minimum-film marker)
    psi, h = max(film_ax.lines, key=lambda ln: len(ln.get_xdata())).get_xydata().T
    c = 150e-6
    np.testing.assert_allclose(
        h * 1e-6,
        c - data["x0"] * np.cos(np.radians(psi)) - data["y0"] * np.sin(np.radians(psi)),
        rtol=1e-12,
    )
    assert h.min() * 1e-6 == pytest.approx(c * (1 - data["eps"]), rel=1e-4)


def test_plot_into_an_impossible_directory_is_a_user_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = run_subprocess(["bearing", "static", *GEOM, "--load", "100", "--plot", str(blocker)])
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "plot directory" in proc.stderr


# --------------------------------------------------------------------------
# --model finite
# --------------------------------------------------------------------------


def test_static_finite_json_is_the_tables_equilibrium_and_the_direct_solves(capsys):
    # The figures are those of the physics functions (table), the film balances the
    # load, and they agree with the direct Reynolds solve's equilibrium and with the
    # Sommerfeld number of the load: catches the calculator running the short bearing
    # (eps 0.916, not 0.928) or a static search on the wrong model.
    from cosim.physics.finite_bearing import finite_static_equilibrium, sommerfeld_number
    from cosim.physics.finite_bearing_table import finite_film_force

    argv = ["bearing", "static", *GEOM, "--load", "2047", "--model", "finite", "--json"]
    status, out, err = run_in_process(capsys, argv)
    assert status == 0, err
    data = json.loads(out)
    assert set(data) >= {"eps", "attitude_angle", "x0", "y0", "K", "C", "F", "h_min", "p_max"}
    assert (data["model"], data["method"], data["film_start"]) == ("finite", "table", "free")
    ref = finite_static_equilibrium(B1, (0.0, -2047.0), 700.0)
    assert data["eps"] == pytest.approx(ref.eps, rel=1e-12)
    assert data["attitude_angle"] == pytest.approx(ref.attitude_angle, rel=1e-12)
    film = finite_film_force(B1, data["x0"], data["y0"], 0.0, 0.0, 700.0)
    np.testing.assert_allclose(film.force, [0.0, 2047.0], atol=1e-8 * 2047)
    np.testing.assert_allclose(data["K"], film.K, rtol=1e-12)
    np.testing.assert_allclose(data["C"], film.C, rtol=1e-12)
    direct = finite_static_equilibrium(B1, (0.0, -2047.0), 700.0, model="direct")
    assert data["eps"] == pytest.approx(direct.eps, abs=1e-3)
    assert data["eps"] > static_equilibrium(B1, (0.0, -2047.0), 700.0).eps + 0.005
    s_load = (0.035 / 150e-6) ** 2 * 0.02 * (700 / (2 * math.pi)) / (2047 / (0.014 * 0.070))
    s_model, phi = sommerfeld_number(0.2, data["eps"])
    assert s_model == pytest.approx(s_load, rel=5e-3)
    assert data["attitude_angle"] == pytest.approx(phi, abs=2e-3)


def test_static_finite_direct_meets_raimondi_and_boyd(capsys):
    # Raimondi & Boyd (1958), full bearing, L/D = 1/2, film from the maximum film:
    # eps = 0.6 at S = 0.319, attitude 48.14° (the table in test_finite_bearing). The
    # load that gives that S must put the journal at eps 0.6 (within 0.01: 2 % in S)
    # and at that attitude (3 %).
    d, length, c, mu, omega = 0.070, 0.035, 150e-6, 0.02, 700.0
    load = (0.5 * d / c) ** 2 * mu * omega / (2 * math.pi) * length * d / 0.319
    argv = ["bearing", "static", "--diameter", str(d), "--length", str(length),
            "--clearance", str(c), "--viscosity", str(mu), "--speed", str(omega),
            "--load", repr(load), "--model", "finite", "--direct", "--film-start",
            "max_film", "--json"]  # fmt: skip
    status, out, err = run_in_process(capsys, argv)
    assert status == 0, err
    data = json.loads(out)
    assert (data["method"], data["film_start"], data["grid"]) == ("direct", "max_film", [96, 12])
    assert data["eps"] == pytest.approx(0.6, abs=0.01)
    assert math.degrees(data["attitude_angle"]) == pytest.approx(48.14, rel=0.03)


def test_force_finite_json_is_the_tables_and_close_to_the_direct_solve(capsys):
    from cosim.physics.finite_bearing import finite_film_force_direct
    from cosim.physics.finite_bearing_table import finite_film_force

    state = (4e-5, -1.2e-4, 0.01, -0.02)
    argv = ["bearing", "force", *GEOM, "--x", "4e-5", "--y", "-1.2e-04", "--vx", "0.01",
            "--vy", "-0.02", "--model", "finite", "--json"]  # fmt: skip
    status, out, err = run_in_process(capsys, argv)
    assert status == 0, err
    data = json.loads(out)
    ref = finite_film_force(B1, *state, 700.0)
    np.testing.assert_allclose(data["F"], ref.force, rtol=1e-15)
    np.testing.assert_allclose(data["K"], ref.K, rtol=1e-15)
    np.testing.assert_allclose(data["C"], ref.C, rtol=1e-15)
    assert (data["eps"], data["h_min"], data["p_max"]) == (ref.eps, ref.h_min, ref.p_max)
    direct = finite_film_force_direct(B1, *state, 700.0)
    assert np.linalg.norm(np.subtract(data["F"], direct.force)) < 5e-3 * np.linalg.norm(
        direct.force
    )
    status, out, err = run_in_process(capsys, [*argv, "--direct", "--grid", "48,6"])
    assert status == 0, err
    data = json.loads(out)
    coarse = finite_film_force_direct(B1, *state, 700.0, grid=ReynoldsGrid(48, 6))
    np.testing.assert_allclose(data["F"], coarse.force, rtol=1e-15)
    assert data["grid"] == [48, 6]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--model", "nonsense"], "--model 'nonsense' is unknown"),
        (["--direct"], "--model finite only"),
        (["--model", "finite", "--grid", "96"], "--grid '96'"),
        (["--model", "finite", "--grid", "7,4", "--direct"], "n_theta"),
        (["--model", "finite", "--film-start", "groove"], "--film-start 'groove'"),
        (["--model", "finite", "--y", "-1.49e-4"], "beyond the finite-bearing table"),
        (["--model", "finite", "--y", "-1.5e-4"], "touches the bearing wall"),
    ],
)  # fmt: skip
def test_finite_bad_input_exits_2_with_one_line(capsys, extra, needle):
    argv = ["bearing", "force", *GEOM, "--x", "0", "--y", "-1e-4", *extra]
    status, out, err = run_in_process(capsys, argv)
    assert status == 2
    assert needle in err
    assert err.strip().count("\n") == 0
    assert out == ""


def test_static_finite_beyond_the_table_exits_2(capsys):
    argv = ["bearing", "static", *GEOM, "--load", "1e6", "--model", "finite"]
    status, out, err = run_in_process(capsys, argv)
    assert status == 2 and "cannot carry" in err and "0.99" in err
    assert err.strip().count("\n") == 0 and out == ""


def test_plot_finite_writes_the_pressure_field_and_the_sweep(tmp_path, capsys, monkeypatch):
    """The finite bearing's plots draw the finite bearing: each (W, ε) of the static
    sweep is the direct Reynolds solve's load capacity at that ε (the table's 5e-3
    against the direct solve, as for the force above), and the pressure map is the
    direct solve at the static position (its maximum that solve's p_max). Catches
    the short bearing's curves drawn under the finite label (W off by ~10 % at
    2047 N), or a map of another state or unit scale."""
    from cosim.physics.finite_bearing import finite_film_force_direct

    figures = saved_figures(monkeypatch)
    outdir = tmp_path / "plots"
    argv = ["bearing", "static", *GEOM, "--load", "2047", "--model", "finite", "--json",
            "--plot", str(outdir)]  # fmt: skip
    status, out, err = run_in_process(capsys, argv)
    assert status == 0, err
    data = json.loads(out)
    assert sorted(p.name for p in outdir.glob("*.png")) == [
        "bearing_pressure.png", "bearing_static_sweep.png",
    ]  # fmt: skip
    eps_ax = figures["bearing_static_sweep.png"].axes[0]
    load, eps = next(ln for ln in eps_ax.lines if ln.get_label() == "ε").get_xydata().T
    assert len(load) == 121 and eps.max() == pytest.approx(0.98, abs=1e-3)
    direct = np.array(
        [np.hypot(*finite_film_force_direct(B1, e * 150e-6, 0.0, 0.0, 0.0, 700.0).force)
         for e in eps]
    )  # fmt: skip
    np.testing.assert_allclose(load, direct, rtol=5e-3)
    (contours,) = figures["bearing_pressure.png"].axes[0].collections
    at_rest = finite_film_force_direct(B1, data["x0"], data["y0"], 0.0, 0.0, 700.0)
    assert contours.zmax * 1e6 == pytest.approx(at_rest.p_max, rel=1e-9)
    assert data["p_max"] == pytest.approx(at_rest.p_max, rel=5e-3)
