"""FMU co-simulation through the SSP (engine cosim) against the monolithic reference."""

import json
import zipfile

import numpy as np
import pytest
from helpers import CLEARANCES, position_error

from cosim import cosimulation, monolithic
from cosim.cli import main
from cosim.errors import InputError
from cosim.io.results import read_results
from cosim.io.ssp import load_system
from cosim.io.ssp_pack import paper_system_path
from cosim.physics.structure import SystemParameters


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Whole paper runs (256 mesh periods), the three bearing models, both engines."""
    out = tmp_path_factory.mktemp("runs")
    summaries = {}
    for bearing in ("nonlinear", "linear", "finite"):
        summaries["cosim", bearing] = cosimulation.simulate(
            None, out / f"cosim-{bearing}", bearing=bearing
        )
        summaries["mono", bearing] = monolithic.simulate(
            SystemParameters(), out / f"mono-{bearing}", bearing=bearing
        )
    data = {key: read_results(out / f"{key[0]}-{key[1]}" / "results.csv") for key in summaries}
    return summaries, data


@pytest.mark.parametrize("bearing", ["nonlinear", "linear", "finite"])
def test_newton_cosimulation_equals_the_monolithic_solver_over_the_whole_run(runs, bearing):
    """The same bound for the three bearing FMUs. For the finite one it also says
    that the structure FMU builds its static state, geometry and modal basis on
    the finite film (film_model = 1 from paper_finite.ssp): on the short model the
    journals differ from the monolithic finite run by ~1e-2 C."""
    summaries, data = runs
    cs, mono = data["cosim", bearing], data["mono", bearing]
    assert len(cs["time"]) == len(mono["time"]) == 8193
    assert position_error(cs, mono) < 1e-6
    s = summaries["cosim", bearing]
    assert s["status"] == "ok" and s["engine"] == "cosim" and s["bearing"] == bearing
    assert s["coupling_iterations_mean"] <= 3.0
    assert s["dynamic_factor"] == pytest.approx(
        summaries["mono", bearing]["dynamic_factor"], rel=1e-6
    )


def test_finite_bearing_fmus_change_the_result_as_the_monolithic_finite_model_does(runs):
    """Short vs finite film at the paper's point: a clear difference (the finite
    bearing sits deeper, ε 0.928 against 0.916) and the same one in both engines;
    the summaries name the model that ran."""
    summaries, data = runs
    gap_cosim = position_error(data["cosim", "nonlinear"], data["cosim", "finite"])
    gap_mono = position_error(data["mono", "nonlinear"], data["mono", "finite"])
    assert gap_cosim > 5e-3
    assert gap_cosim == pytest.approx(gap_mono, rel=1e-3)
    for engine in ("cosim", "mono"):
        s = summaries[engine, "finite"]
        assert s["bearing"] == "finite" and s["film_model"] == "finite", engine
    assert summaries["cosim", "nonlinear"]["film_model"] == "short"
    assert summaries["cosim", "finite"]["bearing_jacobian"] == ["tangent outputs"] * 4
    assert summaries["cosim", "finite"]["initial_force_mismatch"] < 1e-9


def test_swapping_bearing_fmus_changes_the_result_as_the_monolithic_models_do(runs):
    summaries, data = runs
    gap_cosim = position_error(data["cosim", "nonlinear"], data["cosim", "linear"])
    gap_mono = position_error(data["mono", "nonlinear"], data["mono", "linear"])
    assert gap_cosim > 1e-2  # the models differ at the paper's point ...
    assert gap_cosim == pytest.approx(gap_mono, rel=1e-3)  # ... the same way in both engines
    # The linear model lets the pinion journal cross the bearing wall there.
    assert (
        summaries["cosim", "linear"]["eps_max"][0]
        > 1.0
        > summaries["cosim", "nonlinear"]["eps_max"][0]
    )


def test_iqn_ils_through_the_fmus_converges_to_the_newton_answer(tmp_path):
    newton = cosimulation.simulate(None, tmp_path / "n", coupling="newton", periods=4)
    iqn = cosimulation.simulate(None, tmp_path / "i", coupling="iqn-ils", periods=4)
    a, b = read_results(tmp_path / "n/results.csv"), read_results(tmp_path / "i/results.csv")
    # both converged to the project's interface tolerance: equal to 1e-6 C, the bound
    # every converged coupling is held to against the monolithic run
    assert position_error(a, b) < 1e-6
    assert iqn["coupling_iterations_mean"] > newton["coupling_iterations_mean"]


def test_explicit_scheme_error_is_larger_than_newtons(runs, tmp_path):
    _, data = runs
    cosimulation.simulate(None, tmp_path, coupling="explicit", periods=8)
    explicit = read_results(tmp_path / "results.csv")
    mono = {k: v[: len(explicit["time"])] for k, v in data["mono", "nonlinear"].items()}
    newton = {k: v[: len(explicit["time"])] for k, v in data["cosim", "nonlinear"].items()}
    e_explicit = position_error(explicit, mono)
    assert e_explicit > 100 * position_error(newton, mono)
    # ...but stable (the tangents make it linearly implicit): its error stays a small
    # part of the journal motion itself, where an unstable splitting grows past it
    motion = max(np.ptp(mono[f"b{b}_{q}"]) / CLEARANCES[b - 1] for b in (1, 3) for q in "xy")
    assert e_explicit < 0.05 * motion


def test_summary_reports_coupling_statistics(runs):
    summaries, _ = runs
    s = summaries["cosim", "nonlinear"]
    keys = ("fmi_calls_per_step", "bearing_evaluations_per_step", "structure_steps_per_step",
            "rejected_steps", "time_bearings_s", "time_structure_s", "time_master_s")  # fmt: skip
    for key in keys:
        assert key in s
    # every bearing evaluation is one fmi2SetReal and one fmi2GetReal, every structure
    # step at least an input setReal and a doStep, every step a state get and free:
    # catches FMI calls counted for some components only
    floor = 2 * s["bearing_evaluations_per_step"] + 2 * s["structure_steps_per_step"] + 2
    assert floor <= s["fmi_calls_per_step"] < floor + 4
    assert s["rejected_steps"] == 0  # the paper's case needs no cut step
    # 4 bearings per evaluation round: the predictor round, then one after every
    # structure step except those accepted on Newton's quadratic prediction (from the
    # last residual, or, for the first update, from the update itself: at most seven
    # steps in eight)
    assert s["bearing_evaluations_per_step"] >= 4 * (1 + 1 / 8)
    assert 0 < s["quadratic_accepts_per_step"] < 1
    assert 0 <= s["update_accepts_per_step"] <= 7 / 8
    accepted = s["quadratic_accepts_per_step"] + s["update_accepts_per_step"]
    assert s["bearing_evaluations_per_step"] == pytest.approx(
        4 * (1 + s["structure_steps_per_step"] - accepted), rel=1e-9
    )
    assert s["initial_force_mismatch"] < 1e-9  # the FMUs start in the coupled equilibrium


def test_cli_runs_a_user_ssp_and_monolithic_reads_the_same_ssp(tmp_path, capsys):
    ssp = paper_system_path("linear")
    assert (
        main(
            [
                "run",
                str(ssp),
                "--engine",
                "cosim",
                "--periods",
                "2",
                "--out",
                str(tmp_path / "c"),
                "--json",
            ]
        )
        == 0
    )
    cs = json.loads(capsys.readouterr().out)
    assert (
        main(
            [
                "run",
                str(ssp),
                "--engine",
                "monolithic",
                "--periods",
                "2",
                "--out",
                str(tmp_path / "m"),
                "--json",
            ]
        )
        == 0
    )
    mono = json.loads(capsys.readouterr().out)
    assert cs["bearing"] == mono["bearing"] == "linear"
    assert cs["eps_max"] == pytest.approx(mono["eps_max"], rel=1e-9)


def test_system_with_part_of_a_bearings_tangents_connected_is_refused_before_starting(tmp_path):
    src = paper_system_path("nonlinear")
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(broken, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename.endswith(".ssd"):
                text = data.decode()
                start = text.index('<ssd:Connection startElement="bearing2" startConnector="Kxy"')
                end = text.index("/>", start) + 2
                data = (text[:start] + text[end:]).encode()
            zout.writestr(item, data)
    spec = load_system(broken, tmp_path / "x")
    # the tangents are optional, but all eight or none
    with pytest.raises(InputError, match=r"bearing 2 \(bearing2\): 7 of the 8 tangent inputs"):
        cosimulation.identify_roles(spec)


def test_foreign_bearings_start_in_the_coupled_static_equilibrium_found_through_the_fmus(
    tmp_path,
):
    """Bearing FMUs with thicker oil (0.03 Pa·s) than the structure's own bearing
    model (0.02 Pa·s): the master iterates the structure (in Initialization Mode)
    and the bearing FMUs to their common static equilibrium. Each shaft rests on
    two supports, so the bearing loads are statically determinate: every journal
    must sit at its isolated bearing's equilibrium under the structure's loads."""
    from cosim.physics.bearing import JournalBearing, static_equilibrium
    from cosim.physics.structure import GearShaftModel

    with zipfile.ZipFile(paper_system_path("nonlinear")) as zf:
        zf.extractall(tmp_path / "sys")
    ssv = tmp_path / "sys" / "resources" / "bearings_nonlinear.ssv"
    text = ssv.read_text()
    assert text.count('<ssv:Real value="0.02" unit="Pa.s"/>') == 4
    ssv.write_text(
        text.replace('<ssv:Real value="0.02" unit="Pa.s"/>', '<ssv:Real value="0.03" unit="Pa.s"/>')
    )
    s = cosimulation.simulate(tmp_path / "sys" / "SystemStructure.ssd", tmp_path / "out", periods=1)
    assert s["status"] == "ok"
    assert s["initial_equilibrium_iterations"] >= 2  # the structure's own guess was off
    assert s["initial_force_mismatch"] < 1e-9
    first = read_results(tmp_path / "out" / "results.csv")
    model = GearShaftModel(SystemParameters())
    for b, bearing in enumerate(model.params.bearings):
        thick = JournalBearing(bearing.diameter, bearing.length, bearing.clearance, 0.03)
        st = static_equilibrium(thick, model.static.loads[b], model.params.bearing_speed(b))
        x0, y0 = first[f"b{b + 1}_x"][0], first[f"b{b + 1}_y"][0]
        assert np.hypot(x0 - st.x0, y0 - st.y0) < 1e-6 * bearing.clearance
        own = model.static.bearing_static[b]  # with 0.02 Pa·s: clearly elsewhere
        assert np.hypot(x0 - own.x0, y0 - own.y0) > 1e-2 * bearing.clearance


def test_swapping_in_the_finite_bearing_sets_the_structures_film_model(runs, tmp_path):
    """--bearing finite on the paper's non-linear archive swaps every bearing for
    FiniteJournalBearing and sets the structure's film_model: the run is the
    paper_finite.ssp run (catches a swap that leaves the structure on its short
    static state and modal basis: the first step would then differ by ~1e-2 C)."""
    _, data = runs
    s = cosimulation.simulate(paper_system_path("nonlinear"), tmp_path, bearing="finite",
                              periods=2)  # fmt: skip
    assert s["bearing"] == "finite" and s["film_model"] == "finite"
    swapped = read_results(tmp_path / "results.csv")
    reference = {k: v[: len(swapped["time"])] for k, v in data["cosim", "finite"].items()}
    assert position_error(swapped, reference) < 1e-12
    # and back: the non-linear swap on the finite archive sets the short film model
    s = cosimulation.simulate(paper_system_path("finite"), tmp_path / "back", bearing="nonlinear",
                              periods=2)  # fmt: skip
    assert s["bearing"] == "nonlinear" and s["film_model"] == "short"
    back = read_results(tmp_path / "back" / "results.csv")
    reference = {k: v[: len(back["time"])] for k, v in data["cosim", "nonlinear"].items()}
    assert position_error(back, reference) < 1e-12


def test_monolithic_engine_reads_the_finite_archive_and_refuses_other_table_options(tmp_path):
    params, bearing = cosimulation.monolithic_setup(paper_system_path("finite"))
    assert bearing == "finite" and params.film_model == "finite"
    params, bearing = cosimulation.monolithic_setup(paper_system_path("finite"), "linear")
    assert bearing == "linear" and params.film_model == "short"  # LinearJournalBearing's theory
    with zipfile.ZipFile(paper_system_path("finite")) as zf:
        zf.extractall(tmp_path / "sys")
    ssv = tmp_path / "sys" / "resources" / "bearings_finite.ssv"
    text = ssv.read_text()
    old = '<ssv:Parameter name="bearing3.eps_max"><ssv:Real value="0.99"'
    assert old in text
    ssv.write_text(text.replace(old, old.replace("0.99", "0.95")))
    with pytest.raises(InputError, match=r"bearing3 sets eps_max = 0\.95.*--engine cosim"):
        cosimulation.monolithic_setup(tmp_path / "sys" / "SystemStructure.ssd")
    # a grooved bearing (issue 23) has no table: refused too
    grooved = text.replace(old, '<ssv:Parameter name="bearing2.grooves"><ssv:Integer value="1"/>'
                           "</ssv:Parameter>" + old)  # fmt: skip
    ssv.write_text(grooved)
    with pytest.raises(InputError, match=r"bearing2 sets grooves = 1.*--engine cosim"):
        cosimulation.monolithic_setup(tmp_path / "sys" / "SystemStructure.ssd")
