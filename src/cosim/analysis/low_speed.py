"""What drives the dynamic tooth load factor R at low speed (issue 13, item 3).

R at 50–300 rad/s without unbalance, non-linear bearings, against the
damping ratio, the slices per contact line, the time step Δt = T_mesh/n and
tip relief; and the quasi-static check: with teeth relieved for the load the
mesh excitation is smooth and R must tend to its quasi-static value 1 as the
speed falls; with unmodified teeth a new pair enters the mesh at full
approach, so the mesh stiffness — and the mesh force, before the teeth can
move — jumps by the ratio of the stiffness just after to just before the
entry (``entry_stiffness_ratio``): the load step a slow mesh cannot smooth.

Each variant is a sweep (:func:`cosim.sweep.run_sweep`, resumable) in
``OUT/low_speed/<variant>/sweep.csv`` with the variant's parameters as the
sweep's ``base``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.analysis.sweep_plots import select
from cosim.physics.gear import MeshModel, ToothDeviations
from cosim.physics.structure import SystemParameters, with_viscosity
from cosim.sweep import SweepPoint, load_sweep, run_sweep

BASELINE = "baseline"


@dataclass(frozen=True)
class LowSpeedPlan:
    """The low-speed study: speeds (rad/s) × variants, at one torque (N·m), m·e = 0.

    The baseline is the paper's setting (ζ = 0.03, 20 slices, Δt = T_mesh/32,
    unmodified teeth); the ``dt<n>`` variants change the time step only. The
    damping, slices and tip-relief variants run at Δt = T/``resolved`` (a step
    that resolves the mesh mode at these speeds), so that what they change is
    measured apart from the time-step error, against ``dt<resolved>``; tip
    relief also runs at the baseline step.
    """

    speeds: tuple[float, ...] = (50.0, 75.0, 100.0, 150.0, 200.0, 250.0, 300.0)
    torque: float = 200.0
    periods: int = 256
    damping_ratios: tuple[float, ...] = (0.01, 0.1)
    slices: tuple[int, ...] = (10, 40)
    steps_per_mesh_period: tuple[int, ...] = (16, 64, 128, 256)
    resolved: int = 128
    relief: bool = True

    def variants(self, base: SystemParameters) -> dict[str, tuple[str, SystemParameters]]:
        """{name: (description, parameters)}, the baseline first."""
        n0, fine = base.steps_per_mesh_period, self.resolved
        out = {
            BASELINE: (
                f"ζ = {base.damping_ratio:g}, {base.slices} slices, Δt = T/{n0}, unmodified teeth",
                base,
            )
        }
        for n in self.steps_per_mesh_period:
            out[f"dt{n}"] = (f"Δt = T/{n}", base.with_(steps_per_mesh_period=n))
        resolved = base.with_(steps_per_mesh_period=fine)
        for z in self.damping_ratios:
            out[f"zeta{z:g}_dt{fine}"] = (f"ζ = {z:g}, Δt = T/{fine}",
                                          resolved.with_(damping_ratio=z))  # fmt: skip
        for n in self.slices:
            out[f"slices{n}_dt{fine}"] = (f"{n} slices, Δt = T/{fine}", resolved.with_(slices=n))
        if self.relief:
            relief = ToothDeviations.linear_tip_relief_for(base.gear, self.torque)
            amount = f"linear tip relief {relief.tip_relief_pinion * 1e6:.1f} µm for the torque"
            out["relief"] = (f"{amount}, Δt = T/{n0}", base.with_(deviations=relief))
            out[f"relief_dt{fine}"] = (f"{amount}, Δt = T/{fine}",
                                       resolved.with_(deviations=relief))  # fmt: skip
        return out

    def points(self, viscosity: float) -> list[SweepPoint]:
        """The sweep points of every variant (the variant is the sweep's base)."""
        return [
            SweepPoint(s, self.torque, 0.0, "nonlinear", "monolithic", self.periods, viscosity)
            for s in self.speeds
        ]


def _base(viscosity: float) -> SystemParameters:
    return with_viscosity(SystemParameters(), viscosity)


def run_low_speed(
    out_dir: Path, plan: LowSpeedPlan, viscosity: float, client, progress: bool = True
) -> dict:
    """Run every variant's sweep in ``out_dir/low_speed/<variant>/`` on ``client``.

    Returns {variant: (points, ran, failed)}.
    """
    done = {}
    for name, (_, params) in plan.variants(_base(viscosity)).items():
        outcome = run_sweep(
            plan.points(viscosity),
            Path(out_dir) / "low_speed" / name,
            traces=False,
            base=params,
            client=client,
            progress=progress,
        )
        done[name] = (outcome.total, outcome.ran, outcome.failed)
    return done


def entry_stiffness_ratio(params: SystemParameters, samples: int = 256) -> float:
    """Geometric mesh stiffness with the most lines in contact over the least,
    over one mesh period (-): the jump of the mesh force at tooth entry when
    the approach has no time to change (2 for a spur pair with 1 < ε_α < 2)."""
    mesh = MeshModel(params.gear, params.deviations, params.slices)
    period = 2 * math.pi / params.gear.teeth_pinion
    k = [mesh.stiffness(a)[0] for a in np.linspace(0, period, samples, endpoint=False)]
    return float(max(k) / min(k))


def measure_low_speed(out_dir: Path, plan: LowSpeedPlan, viscosity: float) -> dict:
    """{variant: {"description", "R": {speed: R or nan}, "failed": n}} from the stored sweeps."""
    out = {}
    for name, (desc, _) in plan.variants(_base(viscosity)).items():
        path = Path(out_dir) / "low_speed" / name / "sweep.csv"
        rows = load_sweep(path) if path.exists() else []
        r = {}
        for s in plan.speeds:
            ok = [x for x in select(rows, speed=s, viscosity=viscosity) if x["status"] == "ok"]
            r[s] = ok[0]["dynamic_factor"] if ok else math.nan
        out[name] = {
            "description": desc,
            "R": r,
            "failed": sum(1 for x in rows if x["status"] != "ok"),
        }
    return out


#: a setting "drives" R when changing it moves R by more than this fraction
DRIVES = 0.10
#: R is "at" a value (the quasi-static 1, the entry stiffness jump) within this fraction
AT = 0.05
SHOCK_SPAN = 0.15


def findings(data: dict, plan: LowSpeedPlan, entry_ratio: float) -> dict:
    """The study's conclusions as numbers and the rules applied to them.

    - ``dt_spread``: at each speed, (max − min) of R over the baseline and the
      dt variants, relative to the finest step; ``converged``: R at the finest
      Δt; ``dt_converged``: the two finest steps agree to 5 % at every speed;
    - ``zeta_spread``, ``slices_spread``: max over speed of the relative
      spread of R over those variants and ``dt<resolved>`` (the same step);
    - ``dt_drives``, ``zeta_drives``, ``slices_drives``: spread > :data:`DRIVES`;
    - ``relief_low``: R with tip relief at Δt = T/resolved at the lowest speed;
      ``quasi_static``: it is within :data:`AT` of 1;
    - ``unmodified_low``: R with unmodified teeth there, same step;
      ``entry_shock``: it is within :data:`SHOCK_SPAN` of ``entry_ratio`` (the
      stiffness jump at tooth entry) and the relieved teeth are quasi-static.
    """

    def series(name):
        return np.array([data.get(name, {}).get("R", {}).get(s, math.nan) for s in plan.speeds])

    dts = sorted(plan.steps_per_mesh_period)
    fine = f"dt{dts[-1]}" if dts else BASELINE
    second = f"dt{dts[-2]}" if len(dts) > 1 else BASELINE
    all_dt = np.array([series(n) for n in [BASELINE] + [f"dt{n}" for n in dts]])
    conv = series(fine)
    res = plan.resolved

    def spread(names):
        a = np.array([series(n) for n in names])
        return float(np.nanmax((a.max(axis=0) - a.min(axis=0)) / a[0]))

    dt_spread = (all_dt.max(axis=0) - all_dt.min(axis=0)) / conv
    out = {
        "dt_spread": dt_spread.tolist(),
        "converged": conv.tolist(),
        "dt_converged": bool(np.all(np.abs(series(second) / conv - 1) <= 0.05)),
        "zeta_spread": spread([f"dt{res}"] + [f"zeta{z:g}_dt{res}" for z in plan.damping_ratios]),
        "slices_spread": spread([f"dt{res}"] + [f"slices{n}_dt{res}" for n in plan.slices]),
        "relief_low": float(series(f"relief_dt{res}")[0]),
        "unmodified_low": float(series(f"dt{res}")[0]),
        "entry_ratio": float(entry_ratio),
    }
    out["dt_drives"] = bool(np.nanmax(dt_spread) > DRIVES)
    out["zeta_drives"] = bool(out["zeta_spread"] > DRIVES)
    out["slices_drives"] = bool(out["slices_spread"] > DRIVES)
    out["quasi_static"] = bool(abs(out["relief_low"] - 1) <= AT)
    out["entry_shock"] = bool(
        out["quasi_static"] and abs(out["unmodified_low"] / entry_ratio - 1) <= SHOCK_SPAN
    )
    return out


def report_lines(out_dir: Path, plan: LowSpeedPlan, viscosity: float) -> list[str]:
    """The report.md section of the study (empty when it has not run)."""
    if not (Path(out_dir) / "low_speed" / BASELINE / "sweep.csv").exists():
        return []
    base = _base(viscosity)
    data = measure_low_speed(out_dir, plan, viscosity)
    f = findings(data, plan, entry_stiffness_ratio(base))
    fine = plan.resolved
    L = [
        "## What drives R at low speed\n",
        f"R at {', '.join(f'{s:g}' for s in plan.speeds)} rad/s, C = {plan.torque:g} N·m, "
        "m·e = 0, non-linear bearings; each variant changes one setting of the baseline "
        f"(data: `low_speed/<variant>/sweep.csv`, {plan.periods} mesh periods per run).\n",
        "| variant | " + " | ".join(f"{s:g} rad/s" for s in plan.speeds) + " | failed |",
        "|---|" + "---|" * (len(plan.speeds) + 1),
    ]
    for d in data.values():
        cells = " | ".join(
            "—" if not np.isfinite(d["R"][s]) else f"{d['R'][s]:.3f}" for s in plan.speeds
        )
        L.append(f"| {d['description']} | {cells} | {d['failed']} |")
    L.append("")
    dt_max = float(np.nanmax(f["dt_spread"]))
    conv = "agree to 5 % at every speed" if f["dt_converged"] else "still differ by more than 5 %"
    if f["dt_drives"]:
        dt_text = (
            "it drives R: at low speed a step that is a fixed fraction of the mesh period is "
            "long against the mesh mode, the implicit step lets the mesh deflection relax "
            "within the step in which a tooth enters, and the recorded peak is too low"
        )
    else:
        dt_text = "it does not drive R"
    finest = max(plan.steps_per_mesh_period, default=base.steps_per_mesh_period)
    at = " ".join(
        f"At {s:g} rad/s R = {data[BASELINE]['R'][s]:.2f} at the paper's Δt = "
        f"T/{base.steps_per_mesh_period} and {f['converged'][i]:.2f} at T/{finest}."
        for i, s in enumerate(plan.speeds)
        if math.isclose(s, 100.0)
    )
    L.append(
        f"- **Time step.** Over the time steps tried R spreads by up to "
        f"{100 * dt_max:.0f} % of the finest-step value ({dt_text}); the two finest steps "
        f"{conv}. {at}"
    )
    for key, label, values in (
        ("zeta", "Damping ratio", plan.damping_ratios),
        ("slices", "Slices", plan.slices),
    ):
        verb = "drives R" if f[f"{key}_drives"] else "does not drive R"
        L.append(
            f"- **{label}** {', '.join(f'{v:g}' for v in values)} against the paper's value, "
            f"all at Δt = T/{fine}: R moves by up to {100 * f[f'{key}_spread']:.0f} %: it "
            f"{verb} (threshold {100 * DRIVES:.0f} %)."
        )
    qs = "reaches" if f["quasi_static"] else "does **not** reach"
    L.append(
        f"- **Quasi-static check.** With tip relief designed for the torque, R at "
        f"{plan.speeds[0]:g} rad/s (Δt = T/{fine}) is {f['relief_low']:.3f}: it {qs} the "
        f"quasi-static value 1 (within {100 * AT:.0f} %) as the speed falls. With the "
        f"paper's unmodified teeth it is {f['unmodified_low']:.3f}; the mesh stiffness "
        f"jumps by {f['entry_ratio']:.2f} at tooth entry (most over fewest lines in "
        "contact)."
    )
    if f["entry_shock"]:
        L.append(
            "- **So** R ≈ 2 at low speed is the tooth-entry shock of unmodified teeth: a "
            "pair entering at full approach takes its share of the load at once, before "
            "the wheels can move, and that load step does not shrink as the speed falls; "
            "tip relief removes it."
        )
    else:
        L.append(
            "- The unmodified teeth's R is not explained by the entry stiffness jump "
            f"alone (it is not within {100 * SHOCK_SPAN:.0f} % of it, or the relieved "
            "teeth do not reach the quasi-static value)."
        )
    L.append("")
    return L


__all__ = [
    "LowSpeedPlan",
    "run_low_speed",
    "measure_low_speed",
    "findings",
    "report_lines",
    "entry_stiffness_ratio",
]
