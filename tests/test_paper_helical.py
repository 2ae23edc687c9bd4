"""The paper's case, helical and mounted (issue 20, item 3): cosim.analysis.paper_helical."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers import textbook_contact_ratio

from cosim.analysis import paper_helical as ph
from cosim.analysis.paper import PaperPlan

ELEMENTS = 8  # per shaft: the section's figures move by < 0.5 % from the paper's 32 here
PLAN = PaperPlan.quick()  # 160 mesh periods: just over one gear revolution


def test_helical_variant_has_overlap_ratio_one_and_the_spur_pairs_transverse_geometry():
    """ε_β = b sin β / (π m_n) = 1 to 1e-9 and ε_α (the textbook path of contact over
    the base pitch, written out in transverse terms from the file's normal values) the
    spur pair's, at the same centre distance: the normal module and pressure angle,
    addendum, dedendum and shifts are the transverse ones converted, not copied."""
    v = ph.variant_data(elements=ELEMENTS)
    spur, hel = v["spur"]["meshes"][0], v["helical"]["meshes"][0]
    beta = math.radians(hel["helix_angle"])
    b = min(hel["face_widths"])
    assert b * math.sin(beta) / (math.pi * hel["module"]) == pytest.approx(1.0, abs=1e-9)
    assert ph.gear_pair(hel).overlap_ratio == pytest.approx(1.0, abs=1e-9)
    # the file's normal values, back to transverse by hand
    m_t = hel["module"] / math.cos(beta)
    alpha_t = math.atan(math.tan(math.radians(hel["pressure_angle"])) / math.cos(beta))
    to_t = hel["module"] / m_t
    x1, x2 = (x * to_t for x in hel["profile_shifts"])
    assert m_t == pytest.approx(spur["module"], rel=1e-12)
    assert math.degrees(alpha_t) == pytest.approx(spur["pressure_angle"], rel=1e-12)
    a = (26 + 157) * m_t / 2 + (x1 + x2) * m_t
    eps_t = textbook_contact_ratio(26, 157, m_t, alpha_t, x1, x2, hel["addendum"] * to_t, a)
    eps_spur = textbook_contact_ratio(26, 157, 4e-3, math.radians(20.0), 0.16, -0.16, 1.0, 0.366)
    assert eps_t == pytest.approx(eps_spur, rel=1e-12)
    assert ph.gear_pair(hel).contact_ratio == pytest.approx(eps_spur, rel=1e-12)
    assert ph.gear_pair(spur).contact_ratio == pytest.approx(eps_spur, rel=1e-12)
    assert ph.gear_pair(hel).centre_distance == pytest.approx(0.366, abs=1e-12)
    assert math.degrees(beta) == pytest.approx(math.degrees(math.atan(math.pi * 4e-3 / 0.04)))


def test_mounted_variants_put_each_bearing_on_a_pedestal_tuned_below_the_mesh_frequency():
    """√(k/m)/2π = 0.8 × z1 Ω / 2π and c = 2 ζ √(k m), one pedestal per bearing."""
    v = ph.variant_data(elements=ELEMENTS)["spur_mounted"]
    f_m = 26 * 700.0 / (2 * math.pi)
    assert [b["mount"] for b in v["bearings"]] == [f"h_b{i}" for i in range(1, 5)]
    for m in v["mounts"]:
        k, c = m["stiffness"][0], m["damping"][0]
        assert math.sqrt(k / m["mass"]) / (2 * math.pi) == pytest.approx(0.8 * f_m, rel=1e-12)
        assert c / (2 * math.sqrt(k * m["mass"])) == pytest.approx(0.02, rel=1e-12)


def _stiff(data: dict, k: float) -> dict:
    """Every bearing on its own 20 kg pedestal of stiffness k, no dashpot."""
    r = math.sqrt(k / 20.0) / (2 * math.pi * ph.mesh_frequency_hz(data))
    return ph.with_mounts(data, ph.MountChoice(20.0, r, 0.0), ph.mesh_frequency_hz(data))


@pytest.fixture(scope="session")
def section_runs(tmp_path_factory) -> tuple[Path, dict, dict]:
    """Short runs (160 mesh periods, 8 elements per shaft): the spur pair on film and on
    linearised bearings, the helical pair on linearised ones, the spur pair on very
    stiff pedestals (1e11, 1e12 N/m); the helical pair on film bearings (refused)."""
    out = tmp_path_factory.mktemp("paper_helical")
    v = ph.section_data(PLAN, ELEMENTS)
    runs = {n: v[n] for n in ("spur", "spur_lin", "helical_lin", "helical")}
    runs["stiff11"] = _stiff(v["spur"], 1e11)
    runs["stiff12"] = _stiff(v["spur"], 1e12)
    status = {}
    for name, data in runs.items():
        status[name] = ph.run_variant(data, out / ph.SECTION_DIR / name, PLAN.periods)
    return out, runs, status


def _measured(section_runs, name: str) -> dict:
    out, runs, _ = section_runs
    return ph.measure(out / ph.SECTION_DIR / name, runs[name])


def mesh_stiffness_fluctuation(mesh: dict) -> float:
    """(max − min) / mean of the quasi-static geometric mesh stiffness of a mesh table
    (its slices) over one mesh period, 400 pinion angles."""
    from cosim.physics.gear import MeshModel

    model = MeshModel(pair=ph.gear_pair(mesh), slices=mesh["slices"])
    angles = np.linspace(0.0, 2 * math.pi / mesh["teeth"][0], 400, endpoint=False)
    k = np.array([model.stiffness(a)[0] for a in angles])
    return float((k.max() - k.min()) / k.mean())


def test_helical_pair_at_overlap_ratio_one_has_a_lower_dynamic_factor_than_the_spur_pair(
    section_runs,
):
    """Issue 20: the spur pair's mesh stiffness jumps between one and two lines of
    contact, (max − min) / mean = 1/ε_α (0.58); at ε_β = 1 the total contact-line
    length is constant (b ε_α / cos β_b), so only the slicing is left: at most one of
    the N ε_α loaded slices, 1/(N ε_α) (N = 20 slices: 0.029). With that parametric
    excitation gone the helical pair (on the same linearised bearings) has the lower
    R and the smaller mesh-frequency force to ground."""
    _, runs, _ = section_runs
    spur_mesh, hel_mesh = runs["spur_lin"]["meshes"][0], runs["helical_lin"]["meshes"][0]
    eps_a = ph.gear_pair(spur_mesh).contact_ratio
    assert mesh_stiffness_fluctuation(spur_mesh) == pytest.approx(1 / eps_a, rel=1e-2)
    assert mesh_stiffness_fluctuation(hel_mesh) <= 1.01 / (hel_mesh["slices"] * eps_a)
    spur, hel = _measured(section_runs, "spur_lin"), _measured(section_runs, "helical_lin")
    assert hel["R"] < spur["R"]
    assert hel["ground_mesh_N"]["total"] < spur["ground_mesh_N"]["total"]


def test_very_stiff_pedestals_transmit_the_rigid_bearings_mesh_frequency_force(section_runs):
    """On a pedestal the ground gets k·x, the bearing force less the pedestal's inertia
    m·ẍ: below its resonance F_ground = F_bearing / (1 − r²), r² = m ω_m² / k. As k grows
    the mesh-frequency force to ground tends to the rigid ground's bearing force, the
    total's gap following r² / (1 − r²) (0.0709 and 0.00666 at 1e11 and 1e12 N/m, 20 kg;
    measured 0.0679 and 0.00675): within 15 % of it, and per bearing within 2 % of
    rigid at 1e12 N/m."""
    rigid = _measured(section_runs, "spur")["ground_mesh_N"]
    omega = 2 * math.pi * 26 * 700.0 / (2 * math.pi)
    for name, k in (("stiff11", 1e11), ("stiff12", 1e12)):
        g = _measured(section_runs, name)["ground_mesh_N"]
        r2 = 20.0 * omega**2 / k
        assert g["total"] / rigid["total"] - 1 == pytest.approx(r2 / (1 - r2), rel=0.15), name
    g = _measured(section_runs, "stiff12")["ground_mesh_N"]
    assert max(abs(g[b] / rigid[b] - 1) for b in rigid) < 0.02
    assert rigid["b1"] > 500.0  # a real mesh-frequency line, not noise


def test_helical_pair_on_the_papers_short_bearings_is_refused_with_the_reason(section_runs):
    """The helical pair's axial force tilts the gear (F_a r2 ≈ 380 N m): the output
    shaft's short bearing b3 cannot carry it (static ε ≥ 1); the row says so."""
    _, _, status = section_runs
    assert status["helical"]["status"] == "failed"
    assert "b3" in status["helical"]["reason"] and "eps" in status["helical"]["reason"]


def test_report_section_shows_the_runs_figures(section_runs):
    """The section's table is the measurement of its own runs: R of spur_lin is the
    run's summary R, and its b1 force to ground at f_m is the amplitude at
    z1 Ω / 2π of the run's −(b1_Fx, b1_Fy) columns over the last z2 mesh periods,
    computed here from results.csv; refused and missing runs are rows saying so, and
    the figure is drawn."""
    from cosim.analysis.spectra import line_amplitude
    from cosim.io.results import read_results

    out, _, _ = section_runs
    lines, numbers, figs = ph.report_lines(out, PLAN, ELEMENTS)
    run = out / ph.SECTION_DIR / "spur_lin"
    summary = json.loads((run / "summary.json").read_text())
    row = next(line for line in lines if line.startswith("| spur_lin |"))
    assert f"| {summary['dynamic_factor']:.3f} |" in row
    res = read_results(run / "results.csv")
    n = 157 * 32  # the last gear revolution at the file's 32 steps per mesh period
    force = -np.column_stack([res["b1_Fx"][-n:], res["b1_Fy"][-n:]])
    f_m = 26 * PLAN.speed_ref / (2 * math.pi)
    b1 = float(np.linalg.norm(line_amplitude(res["time"][-n:], force, f_m)))
    assert numbers["variants"]["spur_lin"]["ground_mesh_N"]["b1"] == pytest.approx(b1, rel=1e-9)
    assert f"| {b1:.1f} |" in row
    assert numbers["variants"]["helical"]["status"] == "failed"
    assert numbers["variants"]["spur_mounted"]["status"] == "missing"
    assert figs["helical_mounts"].is_file()
    assert ph.report_lines(out, PaperPlan(periods=30), ELEMENTS)[1] == {
        "skipped": ph.too_short(PaperPlan(periods=30))
    }
