"""The run-up waterfall (issue 22, item 3): order tracking and amplitude against closed
forms, and the ``cosim run --plot`` hook on a synthetic results.csv."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.analysis import waterfall as wfm
from cosim.io.results import result_columns

ROOT = Path(__file__).resolve().parents[1]
DOUBLE = ROOT / "examples" / "double_reduction" / "double_reduction.toml"
FS = 40_000.0  # Hz


def ramp(w0: float, w1: float, duration: float, fs: float = FS):
    """t (s), ω(t) (rad/s) linear from w0 to w1, θ(t) = ∫ω dt (rad)."""
    t = np.arange(int(duration * fs)) / fs
    alpha = (w1 - w0) / duration
    return t, w0 + alpha * t, w0 * t + alpha * t**2 / 2


@pytest.mark.parametrize("order", [1.0, 26.0, 52.0])
def test_chirp_ridge_lies_on_its_order_line_at_every_speed(order):
    """A chirp sin(k θ(t)), instantaneous frequency k ω(t) / 2π, peaks within one bin
    of the k-order line in every slice (the slice drawn at its mean speed)."""
    t, w, theta = ramp(300.0, 1100.0, 2.0)
    wf = wfm.waterfall(t, np.sin(order * theta), w, top_order=order)
    assert len(wf.speed) >= 16
    ridge = wf.frequency[np.argmax(wf.amplitude, axis=1)]
    line = order * wf.speed / (2 * math.pi)
    assert np.all(np.abs(ridge - line) <= wf.resolution)
    # the slices span the ramp and sit at its speed at their centre time
    np.testing.assert_allclose(wf.speed, 300.0 + 400.0 * wf.time, rtol=1e-9)


def test_order_amplitudes_of_a_run_up_are_those_of_its_components():
    """1× pinion (amplitude 2 N) plus the mesh order 26× (0.5 N) on a 5 N mean: each
    order's tracked amplitude, on slices sized for that order, is its component's
    within the Hann window's scalloping loss (≥ 0.849) and the chirp's smear."""
    t, w, theta = ramp(300.0, 1100.0, 2.0)
    x = 5.0 + 2.0 * np.sin(theta) + 0.5 * np.sin(26 * theta + 0.3)
    for order, amp in ((1.0, 2.0), (26.0, 0.5)):
        wf = wfm.waterfall(t, x, w, top_order=order)
        tracked = wf.order_amplitude(order)
        assert np.all((tracked > 0.80 * amp) & (tracked < 1.01 * amp)), (order, tracked)
        # the mean (5 N) is removed
        assert np.all(wf.amplitude[:, 0] < 1e-12)


def test_an_order_too_close_to_0_hz_for_the_slices_has_no_tracked_amplitude():
    """Slices of 1/40 s (bin 40 Hz): the 1× line at 48–80 Hz is 1–2 bins from 0 Hz."""
    t, w, theta = ramp(300.0, 500.0, 1.0)
    wf = wfm.waterfall(t, np.sin(theta), w, segment=1000)
    assert wf.resolution == pytest.approx(40.0)
    assert np.all(np.isnan(wf.order_amplitude(1.0)))
    assert np.all(np.isfinite(wf.order_amplitude(26.0)))


def test_sinusoid_on_a_bin_shows_its_amplitude_and_half_a_bin_off_the_scalloping_loss():
    """A sin(2π f t): on bin 20 of a 256-sample slice the amplitude is A exactly; at bin
    20.5 the two neighbouring bins show A (2/π)/(1 − 1/4) (Hann's scalloping loss)."""
    n, dt, amp = 256, 1e-4, 3.7
    t = np.arange(8 * n) * dt
    speed = np.full_like(t, 500.0)
    for offset, expected in ((0.0, amp), (0.5, amp * (2 / math.pi) / 0.75)):
        f = (20 + offset) / (n * dt)
        wf = wfm.waterfall(t, amp * np.sin(2 * math.pi * f * t), speed, segment=n)
        assert wf.resolution == pytest.approx(1 / (n * dt), rel=1e-12)
        peak = wf.amplitude.max(axis=1)
        np.testing.assert_allclose(peak, expected, rtol=2e-3 if offset else 1e-9)
        if offset:
            np.testing.assert_allclose(wf.amplitude[:, 20], wf.amplitude[:, 21], rtol=1e-3)


def test_unequal_time_steps_are_resampled_onto_a_uniform_grid():
    """A run-up sampled with steps that shrink as the speed rises (a fixed number of
    steps per mesh period) gives the same ridge on the order line."""
    w0, alpha = 300.0, 400.0
    theta = np.linspace(0, 2 * 26 * math.pi * 300, 200_000) / 26  # equal angle steps
    w = np.sqrt(w0**2 + 2 * alpha * theta)  # ω² = ω0² + 2αθ
    t = (w - w0) / alpha
    wf = wfm.waterfall(t, np.sin(26 * theta), w, top_order=26.0)
    ridge = wf.frequency[np.argmax(wf.amplitude, axis=1)]
    assert np.all(np.abs(ridge - 26 * wf.speed / (2 * math.pi)) <= wf.resolution)


def test_a_long_run_keeps_at_most_max_slices():
    t, w, theta = ramp(300.0, 310.0, 10.0, fs=20_000.0)  # slow: long default slices
    wf = wfm.waterfall(t, np.sin(theta), w, segment=256)
    assert len(wf.speed) <= wfm.MAX_SLICES
    hop = (wf.time[1] - wf.time[0]) * 1.0001
    assert wf.time[0] == pytest.approx(127.5 / 20_000.0)  # still the whole run, to one hop
    assert wf.time[-1] > t[-1] - 128 / 20_000.0 - hop


def test_orders_come_from_the_teeth_numbers():
    o = {x.label: x.order for x in wfm.gear_orders(26, 157)}
    assert o == {"1x pinion": 1.0, "1x gear": 26 / 157, "mesh 1x (26x)": 26.0}
    from cosim.physics.system import load_system

    o = [x.order for x in wfm.system_orders(load_system(DOUBLE))]
    # double reduction 23/67 then 21/73: shafts 1, 23/67, 23/67·21/73; meshes 23, 21·23/67
    np.testing.assert_allclose(
        sorted(o), sorted([1.0, 23 / 67, 23 / 67 * 21 / 73, 23.0, 21 * 23 / 67]), rtol=1e-12
    )


def test_drive_speed_varies_only_beyond_rounding():
    assert not wfm.drive_speed_varies(np.full(10, 700.0))
    assert not wfm.drive_speed_varies(700.0 + 1e-6 * np.arange(10))
    assert wfm.drive_speed_varies(np.linspace(300.0, 1100.0, 10))
    assert wfm.drive_speed_varies(np.linspace(1100.0, 300.0, 10))  # a coast-down


RUN_FS, RUN_N = 10_000.0, 10_000  # the synthetic run: 1 s at 10 kHz


def synthetic_results(path: Path, columns: list[str], speed: np.ndarray) -> None:
    """results.csv of a 1 s run at ``speed`` (rad/s per sample, also written as
    ``drive_speed``): every column a small sinusoid, each bearing's Fx 1000 N +
    50 N at 1× + 20 N at 26×, each mesh's TE 10 µm + 1 µm at 26×."""
    t = np.arange(len(speed)) / RUN_FS
    theta = np.concatenate([[0.0], np.cumsum((speed[1:] + speed[:-1]) / 2 * np.diff(t))])
    cols = {c: 1e-6 * np.sin(theta + k) for k, c in enumerate(columns)}
    cols["time"] = t
    for c in columns:
        if c.endswith("_Fx"):
            cols[c] = 1000.0 + 50.0 * np.sin(theta) + 20.0 * np.sin(26 * theta)
        if c.endswith("transmission_error"):
            cols[c] = 1e-5 + 1e-6 * np.sin(26 * theta)
    cols["drive_speed"] = speed
    header = columns + ["drive_speed"]
    np.savetxt(path, np.column_stack([cols[c] for c in header]), delimiter=",",
               header=",".join(header), comments="")  # fmt: skip


def tracked(fig, label: str) -> np.ndarray:
    """The order-amplitude curve labelled ``label`` on a waterfall figure's lower panel."""
    return next(ln.get_ydata() for ln in fig.axes[1].lines if ln.get_label() == label)


def fake_run(monkeypatch, columns: list[str], speed: np.ndarray, params) -> None:
    """``cosim run``'s simulation replaced by writing the synthetic results.csv."""
    import cosim.cli.run as run_cli

    def simulate(args):
        synthetic_results(Path(args.out) / "results.csv", columns, speed)
        return {"status": "ok"}, params

    monkeypatch.setattr(run_cli, "_simulate", simulate)


@pytest.mark.parametrize("varies", [True, False])
def test_run_plot_adds_waterfalls_when_the_drive_speed_varies(tmp_path, monkeypatch, varies):
    """``cosim run --plot`` on the paper's system: waterfall_b1_force.png (|F1|, N) and
    waterfall_mesh_te.png (µm) next to the other plots for a run-up, showing the
    synthetic run's components on their order lines; none at constant speed."""
    from helpers import saved_figures

    from cosim.cli import main
    from cosim.physics.structure import SystemParameters

    speed = np.linspace(500.0, 900.0, RUN_N) if varies else np.full(RUN_N, 700.0)
    fake_run(monkeypatch, result_columns(), speed, SystemParameters())
    saved = saved_figures(monkeypatch)
    out = tmp_path / "run"
    assert main(["run", "--engine", "monolithic", "--out", str(out), "--plot", "--json"]) == 0
    assert (out / "mesh.png").is_file()
    made = sorted(p.name for p in out.glob("waterfall_*.png"))
    assert made == (["waterfall_b1_force.png", "waterfall_mesh_te.png"] if varies else [])
    if not varies:
        return
    force, te = saved["waterfall_b1_force.png"], saved["waterfall_mesh_te.png"]
    for curve, amp in ((tracked(force, "1x pinion"), 50.0),
                       (tracked(force, "mesh 1x (26x)"), 20.0),
                       (tracked(te, "mesh 1x (26x)"), 1.0)):  # fmt: skip
        assert np.all((curve > 0.8 * amp) & (curve < 1.01 * amp))
    # the map's mesh-order line is f = 26 ω / 2π over the run's speeds
    line = force.axes[0].lines[2]
    w, f = line.get_xdata(), line.get_ydata()
    np.testing.assert_allclose(f, 26 * w / (2 * math.pi), rtol=1e-12)
    assert w[0] == pytest.approx(500.0, rel=0.02) and w[-1] == pytest.approx(900.0, rel=0.02)


def test_run_plot_of_a_system_file_draws_a_waterfall_per_mesh(tmp_path, monkeypatch):
    """A system file's run-up: the driving shaft's first bearing and each mesh's TE."""
    from cosim.cli import main
    from cosim.physics.system import load_system

    system = load_system(DOUBLE)
    columns = result_columns(
        [b.name for b in system.bearings], [m.name for m in system.meshes],
        [m.name for m in system.mounts],
    )  # fmt: skip
    fake_run(monkeypatch, columns, np.linspace(150.0, 250.0, RUN_N), None)
    out = tmp_path / "run"
    code = main(["run", str(DOUBLE), "--engine", "monolithic", "--out", str(out), "--plot",
                 "--json"])  # fmt: skip
    assert code == 0
    first = next(b.name for b in system.bearings if b.shaft == system.drive.shaft)
    expected = {f"waterfall_{first}_force.png"} | {
        f"waterfall_{m.name}_te.png" for m in system.meshes
    }
    assert {p.name for p in out.glob("waterfall_*.png")} == expected
