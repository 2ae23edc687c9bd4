"""The paper's case on journal bearings against the same shafts on rolling bearings
(issue 23 item 2): a ``cosim paper`` report section computed from runs.

Three monolithic runs of the paper's system file (``cosim.systems.PAPER``) at the plan's
reference point (its speed, torque, unbalance and viscosity, as the helical section:
:func:`cosim.analysis.paper_helical.at_point`; the plan's mesh periods): its four short
journal bearings; the same shafts on deep-groove ball bearings; on cylindrical roller
bearings. Both rolling sets are the catalogue-like bearing of each journal's bore (the
shafts do not change) — the journal bearings' static loads, about 2.05 kN per bearing,
are far below their static load ratings (:func:`sizing`: the loaded elements and the
largest contact load); the ball bearings are those of ``ssp/paper_rolling.ssp``.
:data:`SIZING` says how each was sized.

Figures per bearing: R (the dynamic tooth-load factor, summary.json), the bearing
force peak-to-peak (|F| over the last pinion revolution, summary.json) and the
amplitude of the bearing force vector at the mesh frequency,
√(|F̂x|² + |F̂y|²) over the last ``min(128, periods/2)`` mesh periods (an integer
number of them; :func:`cosim.analysis.spectra.line_amplitude`, periodic Hann
window): the force passed to a rigid housing at the mesh frequency (the outer ring
is fixed to ground; the housing gets −F).

:func:`run_rolling` runs what is missing into ``OUT/rolling/<variant>/``;
:func:`report_lines` reads those runs (never runs anything).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from cosim.analysis.spectra import line_amplitude
from cosim.physics.rolling_bearing import RollingBearing

#: variant -> how its bearings were sized (the report prints it)
SIZING = {
    "ball": (
        "deep-groove ball bearings 62xx of the journal's bore (6214-like at 70 mm, OD 125 mm; "
        "6218-like at 90 mm, OD 160 mm): pitch diameter (bore + OD)/2, ball diameter "
        "0.3 (OD − bore) rounded to 1/16 in, Z = 1 + ⌊186° / (2 asin(d/D_p))⌋ (Conrad "
        "filling angle), radial play c_r = half the middle of the normal (CN) radial "
        "clearance (24, 30 µm), Hertz contact stiffness (groove conformity 0.52), no "
        "contact damping — the bearings of ssp/paper_rolling.ssp"
    ),
    "roller": (
        "cylindrical roller bearings NU2xx of the journal's bore (NU214-like, NU218-like): "
        "pitch diameter (bore + OD)/2, roller diameter = length = 0.25 (OD − bore) rounded "
        "to the mm, Z = ⌊π D_p / (1.3 d)⌋ (cage bars between the rollers), c_r = half the "
        "middle of the CN clearance (40, 50 µm: 20, 25 µm), Palmgren's line-contact "
        "stiffness, no contact damping"
    ),
}
#: (bore, OD) m of the paper's journals: bearings b1, b2 (pinion shaft), b3, b4
HOUSINGS = {70e-3: 125e-3, 90e-3: 160e-3}
VARIANTS = ("journal", "ball", "roller")
#: N, about the paper's static bearing loads (2.05 kN at every bearing, 200 N·m)
STATIC_LOAD = 2047.0
ANALYSED_PERIODS = 128
#: fewest cycles of Z·f_cage in the analysed window for its amplitude to be given
PASS_CYCLES = 4


def rolling_bearing(kind: str, bore: float) -> RollingBearing:
    """The catalogue-like rolling bearing of a journal bore (m), see :data:`SIZING`."""
    od = HOUSINGS[round(bore, 6)]
    pitch = 0.5 * (bore + od)
    if kind == "ball":
        sixteenth = 25.4e-3 / 16
        d = round(0.3 * (od - bore) / sixteenth) * sixteenth
        z = 1 + math.floor(math.radians(186.0) / (2 * math.asin(d / pitch)))
        play = {70e-3: 12e-6, 90e-3: 15e-6}[round(bore, 6)]
        return RollingBearing("ball", z, d, pitch, clearance=play)
    d = round(0.25 * (od - bore) * 1e3) * 1e-3
    z = math.floor(math.pi * pitch / (1.3 * d))
    play = {70e-3: 20e-6, 90e-3: 25e-6}[round(bore, 6)]
    return RollingBearing("roller", z, d, pitch, clearance=play, roller_length=d)


def paper_system(variant: str, plan):
    """The paper's system file at the reference point of ``plan`` (a
    :class:`~cosim.analysis.paper.PaperPlan`: speed, torque, viscosity, unbalance, as
    the helical section's :func:`~cosim.analysis.paper_helical.at_point`) with its
    journal bearings or with the rolling bearings of ``variant`` ("ball", "roller")
    at the same stations."""
    from cosim.analysis.paper_helical import at_point, paper_data
    from cosim.physics.system import parse_system
    from cosim.systems import PAPER

    data = at_point(paper_data(), plan.speed_ref, plan.torque_ref, plan.viscosity,
                    plan.unbalance_ref)  # fmt: skip
    system = parse_system(data, source=str(PAPER), path=PAPER)
    if variant == "journal":
        return replace(system, name=f"paper_{variant}")
    bearings = []
    for b in system.bearings:
        rb = rolling_bearing(variant, b.diameter)
        bearings.append(replace(b, model=variant, rolling=rb, clearance=rb.clearance,
                                diameter=None, length=None, viscosity=None))  # fmt: skip
    return replace(system, name=f"paper_{variant}", bearings=tuple(bearings))


def run_rolling(out_dir: Path, plan) -> dict[str, dict]:
    """Run the variants missing under ``out_dir/rolling`` (monolithic; the plan's
    reference point and periods; a run at another point is run again); returns each
    variant's summary."""
    from cosim.errors import RunFailed
    from cosim.monolithic import simulate_system

    out = {}
    for variant in VARIANTS:
        folder = Path(out_dir) / "rolling" / variant
        summary = _summary(folder, plan)
        if summary is None or summary.get("status") != "ok":
            system = paper_system(variant, plan)
            try:
                summary = simulate_system(system, folder, periods=plan.periods)
            except RunFailed as err:  # its summary.json says why; the report lists it
                summary = err.summary
            folder.mkdir(parents=True, exist_ok=True)
            (folder / POINT_FILE).write_text(json.dumps(_point(plan)))
        out[variant] = summary
    return out


#: the reference point a run in ``rolling/<variant>/`` was made at (JSON)
POINT_FILE = "point.json"


def _point(plan) -> dict:
    return {"speed": plan.speed_ref, "torque": plan.torque_ref,
            "unbalance": plan.unbalance_ref, "viscosity": plan.viscosity}  # fmt: skip


def _summary(folder: Path, plan) -> dict | None:
    """The run's summary.json if it ran ``plan``'s mesh periods at its reference point
    (ok or failed)."""
    path, point = folder / "summary.json", folder / POINT_FILE
    if not (path.is_file() and point.is_file()):
        return None
    if json.loads(point.read_text()) != _point(plan):
        return None
    summary = json.loads(path.read_text())
    return summary if summary.get("periods") == plan.periods else None


def sizing(variant: str, load: float = STATIC_LOAD) -> list[dict]:
    """Per bore (m): the bearing and, under ``load`` (N, along −y), its loaded elements,
    largest contact load Q_max (N) and Stribeck's ratio Q_max Z / F_r."""
    from cosim.physics.rolling_bearing import static_equilibrium

    rows = []
    for bore in HOUSINGS:
        rb = rolling_bearing(variant, bore)
        st = static_equilibrium(rb, (0.0, -load)).state
        rows.append({"bore_mm": bore * 1e3, "od_mm": HOUSINGS[bore] * 1e3, "bearing": rb,
                     "loaded": st.loaded, "q_max_N": st.q_max,
                     "stribeck": st.q_max * rb.elements / load})  # fmt: skip
    return rows


def analyse(folder: Path, system) -> dict:
    """R, |F| p2p and the mesh-frequency force per bearing of one finished run, and
    each bearing's shaft speed (rad/s, signed: :meth:`SystemModel.bearing_speed`)."""
    from cosim.io.results import read_results
    from cosim.physics.system.model import SystemModel

    summary = json.loads((folder / "summary.json").read_text())
    data = read_results(folder / "results.csv")
    speed = system.drive.speed
    teeth = system.meshes[0].teeth[0]
    f_mesh = teeth * speed / (2 * math.pi)
    dt = float(data["time"][1] - data["time"][0])
    per_period = int(round(1 / (f_mesh * dt)))
    periods = min(ANALYSED_PERIODS, summary["periods"] // 2)
    n = periods * per_period
    t = data["time"][-n:]
    model = SystemModel(system)
    speeds = [model.bearing_speed(i) for i in range(len(system.bearings))]
    mesh, passing = [], []
    for b, speed_b in zip(system.bearings, speeds, strict=True):
        force = np.column_stack([data[f"{b.name}_Fx"][-n:], data[f"{b.name}_Fy"][-n:]])
        mesh.append(float(np.linalg.norm(line_amplitude(t, force, f_mesh))))
        if b.rolling is not None:
            f_pass = b.rolling.element_pass_frequency(speed_b)
            if f_pass * n * dt < PASS_CYCLES:  # not resolved apart from the mean
                passing.append(None)
                continue
            passing.append(float(np.linalg.norm(line_amplitude(t, force, f_pass))))
    return {
        "R": summary["dynamic_factor"],
        "p2p": summary["bearing_force_p2p"],
        "mesh": mesh,
        "element_pass": passing,
        "f_mesh_hz": f_mesh,
        "analysed_periods": periods,
        "wall_time_s": summary.get("wall_time_s"),
        "bearing_speed_rad_s": speeds,
    }


def report_lines(out_dir: Path, plan) -> tuple[list[str], dict]:
    """The report.md section and its numbers (empty when :func:`run_rolling` has not run)."""
    folders = {v: Path(out_dir) / "rolling" / v for v in VARIANTS}
    summaries = {v: _summary(f, plan) for v, f in folders.items()}
    if any(s is None for s in summaries.values()):
        return [], {}
    failed = {v: s.get("reason", "?") for v, s in summaries.items() if s.get("status") != "ok"}
    if failed:
        return ["## Journal bearings against rolling bearings\n", *(
            f"- the {v} run failed: {reason}" for v, reason in failed.items()), ""], {
            "failed": failed}  # fmt: skip
    systems = {v: paper_system(v, plan) for v in VARIANTS}
    numbers = {v: analyse(folders[v], systems[v]) for v in VARIANTS}
    names = [b.name for b in systems["journal"].bearings]
    j = numbers["journal"]
    L = ["## Journal bearings against rolling bearings\n"]
    L.append(
        f"The paper's case ({plan.speed_ref:g} rad/s, {plan.torque_ref:g} N·m, m·e = "
        f"{plan.unbalance_ref * 1e3:g} mm, μ = {plan.viscosity:g} Pa·s, "
        f"{plan.periods} mesh periods, monolithic system-file runs) on its short journal "
        "bearings and on rolling bearings at the same stations (the same shafts: the bore is "
        "the journal diameter). R is the dynamic tooth-load factor; |F| p2p the bearing "
        "force peak-to-peak over the last pinion revolution; F at f_mesh the amplitude of "
        f"the bearing force vector at the mesh frequency ({j['f_mesh_hz']:.1f} Hz) over the "
        f"last {j['analysed_periods']} mesh periods (periodic Hann window) — the force passed "
        "to a rigid housing at the mesh frequency.\n"
    )
    L.append("| bearings | R | bearing | \\|F\\| p2p (N) | F at f_mesh (N) | vs journal |")
    L.append("|---|---|---|---|---|---|")
    for v in VARIANTS:
        r = numbers[v]
        for b, name in enumerate(names):
            ratio = r["mesh"][b] / j["mesh"][b] if j["mesh"][b] else float("nan")
            L.append(f"| {v} | {r['R']:.3f} | {name} | {r['p2p'][b]:.0f} | {r['mesh'][b]:.1f} | "
                     f"{ratio:.2f} |")  # fmt: skip
    L.append("")
    L.append("How the rolling bearings were sized (for the same loads: the journal "
             f"bearings' static loads, about {STATIC_LOAD / 1e3:.2f} kN per bearing, at the "
             "same bores):\n")  # fmt: skip
    # each bore's shaft speed (rad/s), the runs' model's (SystemModel.bearing_speed)
    speeds = {round(b.diameter * 1e3, 6): w for b, w in
              zip(systems["journal"].bearings, j["bearing_speed_rad_s"], strict=True)}  # fmt: skip
    for v in ("ball", "roller"):
        parts = []
        for r in sizing(v):
            rb = r["bearing"]
            parts.append(
                f"bore {r['bore_mm']:g} mm: Z = {rb.elements}, d = {rb.element_diameter * 1e3:.3f}"
                f" mm, D_p = {rb.pitch_diameter * 1e3:g} mm, c_r = {rb.clearance * 1e6:g} µm; "
                f"under {STATIC_LOAD:g} N along −y (cage angle 0) {r['loaded']} elements carry "
                f"load, Q_max = "
                f"{r['q_max_N']:.0f} N (Q_max Z/F_r = {r['stribeck']:.2f}); Z·f_cage = "
                f"{rb.element_pass_frequency(speeds[round(r['bore_mm'], 6)]):.1f} Hz"
            )
        L.append(f"- **{v}**: {SIZING[v]}. " + "; ".join(parts) + ".")
    L.append("")
    for v in ("ball", "roller"):
        r = numbers[v]
        L.append(f"- {v}: force at the element-pass frequency Z·f_cage per bearing: "
                 + ", ".join("n/a" if x is None else f"{x:.1f} N" for x in r["element_pass"])
                 + f" (n/a: fewer than {PASS_CYCLES} cycles in the analysed window).")  # fmt: skip
    L.append("")
    numbers_out = {v: {k: val for k, val in r.items()} for v, r in numbers.items()}
    return L, numbers_out


__all__ = ["SIZING", "VARIANTS", "paper_system", "report_lines", "rolling_bearing", "run_rolling"]
