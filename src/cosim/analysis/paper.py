"""The paper's numerical results (§3, Figs. 4–12) and a report on them.

:func:`run_paper` runs one Dask sweep that holds every point the figures
need (speeds × torques × both bearing models at m·e = 0.5 mm, plus the
unbalances 0 and 1 mm at the reference torque), keeps the full results of the
700 rad/s reference point (Figs. 4, 5) and, as a cross-check, runs that point
once through the FMU co-simulation as well. On the same cluster it runs the
low-speed study of R (:mod:`cosim.analysis.low_speed`) and, when asked, the
viscosity study: the observation-bearing points at each viscosity, every
50 rad/s. :func:`write_report` turns ``sweep.csv``, the traces and the
reference runs into figures and ``report.md``, with each observation of the
paper measured on this model and a verdict computed from the data
(:mod:`cosim.analysis.observations`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim.analysis import low_speed, paper_helical  # noqa: E402
from cosim.analysis.low_speed import LowSpeedPlan  # noqa: E402
from cosim.analysis.observations import (  # noqa: E402
    AGREES,
    CLOSE,
    DIFFERS,
    FAR,
    PARTLY,
    measure,
    pct,
    score,
    tooth_mode,
    verdicts,
)
from cosim.analysis.sweep_plots import (  # noqa: E402
    at_speeds,
    plot_orbits,
    plot_vs_speed,
    same,
    select,
)
from cosim.io.results import read_results, write_json_atomic  # noqa: E402
from cosim.physics.structure import (  # noqa: E402
    DEFAULT_VISCOSITY,
    GearShaftModel,
    SystemParameters,
    with_viscosity,
)
from cosim.sweep import (  # noqa: E402
    PAPER_L_OVER_D,
    SweepPoint,
    cluster,
    load_sweep,
    point_parameters,
    run_sweep,
)


def _speeds(start: int, stop: int, step: int) -> tuple[float, ...]:
    return tuple(float(s) for s in range(start, stop + 1, step))


@dataclass(frozen=True)
class PaperPlan:
    """What ``cosim paper`` runs (speeds rad/s, torques N·m, unbalances m, viscosities Pa·s).

    The paper (§3) uses 256 mesh periods, Δt = T_mesh/32 and ζ = 0.03; its
    Figs. 6–8 vary the torque at m·e = 0.5 mm, Figs. 9–10 the unbalance
    (0, 0.5, 1 mm) — at which torque it does not say: the reference 200 N·m
    is used. Figs. 11–12 draw orbits from 100 to 1200 rad/s (every 100 rad/s
    here) at m·e = 0.5 and 1 mm. The figures are drawn at ``viscosity``.

    ``study_viscosities``: the viscosity study — at each, the points every
    observation needs (both models; the torques at m·e = 0.5 mm and the
    unbalances at 200 N·m) at ``study_speeds`` (every 50 rad/s: the curves'
    medians and trends, not their fine detail), and the reference point with
    its full results. ``low_speed``: the low-speed study of R (None = skip).

    ``film_l_over_d``: short vs finite bearings (``cosim paper --finite``) —
    at each of these bearing L/D, the points of Figs. 6–9 (the torques at
    m·e = 0.5 mm, the unbalances at 200 N·m, the figures' speeds and viscosity)
    with the finite bearing, and with the short one where the paper's sweep
    does not have them already (another L/D than the paper's: the
    :func:`~cosim.physics.structure.l_over_d_variant` system); with
    ``cosim_check`` also the finite reference point through the FMUs.
    """

    speeds: tuple[float, ...] = _speeds(100, 1200, 10)
    torques: tuple[float, ...] = (100.0, 200.0, 300.0)
    unbalances: tuple[float, ...] = (0.0, 0.5e-3, 1.0e-3)
    torque_ref: float = 200.0
    unbalance_ref: float = 0.5e-3
    speed_ref: float = 700.0
    orbit_speeds: tuple[float, ...] = _speeds(100, 1200, 100)
    periods: int = 256
    engine: str = "monolithic"
    cosim_check: bool = True
    label: str = "full"
    viscosity: float = DEFAULT_VISCOSITY
    study_viscosities: tuple[float, ...] = ()
    study_speeds: tuple[float, ...] = _speeds(100, 1200, 50)
    low_speed: LowSpeedPlan | None = field(default_factory=LowSpeedPlan)
    film_l_over_d: tuple[float, ...] = ()

    @classmethod
    def quick(cls, engine: str = "monolithic", **changes) -> PaperPlan:
        """A coarse version: every 100 rad/s, 160 mesh periods (just over one gear
        revolution), no low-speed study."""
        speeds = _speeds(100, 1200, 100)
        return cls(
            speeds=speeds,
            orbit_speeds=speeds,
            periods=160,
            engine=engine,
            label="quick",
            study_speeds=speeds,
            low_speed=None,
            **changes,
        )

    def _curves(
        self, bearing: str, speeds, viscosity: float, l_over_d: float = PAPER_L_OVER_D
    ) -> list[SweepPoint]:
        """One bearing model's points of Figs. 6–10 at ``speeds``: the torques at
        m·e = unbalance_ref, the unbalances at torque_ref, then the reference point."""
        cases = [(t, self.unbalance_ref) for t in self.torques]
        cases += [(self.torque_ref, u) for u in self.unbalances]
        pts = [
            SweepPoint(s, t, u, bearing, self.engine, self.periods, viscosity, l_over_d)
            for t, u in cases
            for s in speeds
        ]
        pts.append(self.reference(bearing, viscosity=viscosity, l_over_d=l_over_d))
        return pts

    def _family(self, speeds, viscosity: float) -> list[SweepPoint]:
        return [p for b in ("nonlinear", "linear") for p in self._curves(b, speeds, viscosity)]

    def film_points(self, l_over_d: float, bearing: str) -> list[SweepPoint]:
        """The points of Figs. 6–9 with one bearing model at one L/D (the short-vs-finite
        comparison), the reference point included."""
        return list(dict.fromkeys(self._curves(bearing, self.speeds, self.viscosity, l_over_d)))

    def _film_comparison(self) -> list[SweepPoint]:
        pts = []
        for ld in self.film_l_over_d:
            pts += self.film_points(ld, "finite")
            if not same(ld, PAPER_L_OVER_D):  # at the paper's L/D the figures' sweep has them
                pts += self.film_points(ld, "nonlinear")
        if (
            self.film_l_over_d
            and self.cosim_check
            and self.engine != "cosim"
            and same(self.viscosity, DEFAULT_VISCOSITY)
            and any(same(ld, PAPER_L_OVER_D) for ld in self.film_l_over_d)
        ):
            pts.append(self.reference("finite", "cosim"))  # through paper_finite.ssp
        return pts

    def points(self) -> list[SweepPoint]:
        """Every sweep point of the figures, of the viscosity study and of the
        short-vs-finite comparison."""
        pts = self._family(self.speeds, self.viscosity)
        # the FMU system carries the default viscosity: the cross-check runs at it only
        if self.cosim_check and self.engine != "cosim" and same(self.viscosity, DEFAULT_VISCOSITY):
            pts.append(self.reference("nonlinear", "cosim"))
        for mu in self.study_viscosities:
            pts += self._family(self.study_speeds, mu)
        pts += self._film_comparison()
        # the figures' viscosity first, the paper's bearings before the comparison,
        # then coarse to fine: a run stopped early leaves complete coarse curves
        return sorted(
            dict.fromkeys(pts),
            key=lambda p: (
                not same(p.viscosity, self.viscosity),
                _compares_films(p.bearing, p.l_over_d),
                not self.keep(p),
                _level(p.speed),
            ),
        )

    def viscosities(self) -> list[float]:
        """The study's viscosities, the figures' one included when there is a study."""
        if not self.study_viscosities:
            return []
        return sorted({*self.study_viscosities, self.viscosity})

    def reference(
        self,
        bearing: str = "nonlinear",
        engine: str | None = None,
        viscosity: float | None = None,
        l_over_d: float = PAPER_L_OVER_D,
    ) -> SweepPoint:
        """The paper's §3-1 point: 700 rad/s, 200 N·m, 0.5 mm."""
        return SweepPoint(
            self.speed_ref,
            self.torque_ref,
            self.unbalance_ref,
            bearing,
            engine or self.engine,
            self.periods,
            self.viscosity if viscosity is None else viscosity,
            l_over_d,
        )

    def keep(self, p: SweepPoint) -> bool:
        """Keep the full results of the reference points (every viscosity)."""
        return (
            same(p.speed, self.speed_ref)
            and same(p.torque, self.torque_ref)
            and same(p.unbalance, self.unbalance_ref)
        )

    def trace(self, p: SweepPoint) -> bool:
        """Store traces for the orbit figures (reference torque, orbit speeds, the
        figures' viscosity)."""
        return (
            same(p.torque, self.torque_ref)
            and same(p.viscosity, self.viscosity)
            and any(same(p.speed, s) for s in self.orbit_speeds)
        )


def _compares_films(bearing: str, l_over_d: float) -> bool:
    """A point of the short-vs-finite comparison rather than of the paper's figures:
    a finite bearing, or any bearing away from the paper's L/D."""
    return bearing == "finite" or not same(l_over_d, PAPER_L_OVER_D)


def _level(speed: float) -> int:
    """0 on the 100 rad/s grid, 1 on the 50, 2 on the 20, 3 otherwise."""
    for level, step in enumerate((100.0, 50.0, 20.0)):
        if abs(speed / step - round(speed / step)) < 1e-9:
            return level
    return 3


def run_paper(
    out_dir: Path,
    plan: PaperPlan | None = None,
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> Path:
    """Run the paper's sweep and studies (resumable) and write the figures and ``report.md``.

    Args:
        out_dir: output folder (sweep.csv, traces/, runs/, low_speed/, fig*.png, report.md).
        plan: what to run (default :class:`PaperPlan`, the paper's settings).
        workers: local Dask worker processes.
        scheduler: an existing Dask scheduler's address instead.
        progress: tqdm progress bar.

    Returns:
        The path of report.md.
    """
    plan = plan or PaperPlan()
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    points = plan.points()  # a point the engine cannot run is refused before any cluster
    with cluster(workers, scheduler) as client:
        outcome = run_sweep(
            points,
            out_dir,
            keep_results=plan.keep,
            traces=plan.trace,
            progress=progress,
            client=client,
        )
        sweep_wall = time.perf_counter() - t0
        low = {}
        if plan.low_speed is not None:
            low = low_speed.run_low_speed(
                out_dir, plan.low_speed, plan.viscosity, client, progress=progress
            )
        helical = paper_helical.run_section(out_dir, plan, client)  # issue 20, item 3
    from cosim.analysis import paper_rolling  # issue 23: journal vs rolling bearings

    paper_rolling.run_rolling(out_dir, plan)
    wall = time.perf_counter() - t0
    info = {
        "wall_time_s": wall,
        "sweep_wall_time_s": sweep_wall,
        "points": outcome.total,
        "ran": outcome.ran,
        "skipped": outcome.skipped,
        "failed_this_call": outcome.failed,
        "low_speed": low,
        "helical_mounts": helical,
        "workers": workers if scheduler is None else scheduler,
    }
    return write_report(out_dir, plan, info)


# ---------------------------------------------------------------- reference run (Figs. 4, 5)


def _last_revolution(n: int, params: SystemParameters) -> slice:
    spr = params.steps_per_mesh_period * params.gear.teeth_pinion
    return slice(max(0, n - spr - 1), None)


def orbit_counts(data: dict, params: SystemParameters, b: int = 1) -> dict:
    """Loops of the whole orbit and mesh oscillations on the last orbit of bearing b.

    - ``loops``: net turns of the journal centre about the last revolution's
      mean position over the whole run;
    - ``oscillations``: maxima over the last revolution of the journal's y
      (and x) motion band-passed to harmonic orders z1/2 … 3·z1/2 (per pinion
      revolution), i.e. the wiggles around the mesh order z1;
    - ``dominant_order``: the strongest harmonic order ≥ z1/2 of the journal
      velocity over the last revolution (z1 = mesh);
    - ``mesh_wiggle_um``: peak-to-peak of that band-passed motion (µm, max of x, y).
    """
    x, y = data[f"b{b}_x"], data[f"b{b}_y"]
    spr = params.steps_per_mesh_period * params.gear.teeth_pinion
    z1 = params.gear.teeth_pinion
    last = slice(max(0, len(x) - spr), None)
    xm, ym = x[last].mean(), y[last].mean()
    angle = np.unwrap(np.arctan2(y - ym, x - xm))
    loops = abs(angle[-1] - angle[0]) / (2 * np.pi)
    counts, wiggle = {}, 0.0
    for q, sig in (("x", x[last]), ("y", y[last])):
        spec = np.fft.rfft(sig - sig.mean())
        orders = np.arange(spec.size)
        spec[(orders < z1 // 2) | (orders > 3 * z1 // 2)] = 0
        h = np.fft.irfft(spec, n=sig.size)
        # the band-passed signal is periodic over the window: count maxima circularly
        counts[q] = int(np.sum((h > np.roll(h, 1)) & (h >= np.roll(h, -1))))
        wiggle = max(wiggle, float(h.max() - h.min()) * 1e6)
    power = 0.0
    for q in ("vx", "vy"):
        v = data[f"b{b}_{q}"][last]
        power = power + np.abs(np.fft.rfft(v - v.mean())) ** 2
    orders = np.arange(power.size)
    band = orders >= z1 // 2
    dominant = int(orders[band][np.argmax(power[band])])
    return {"loops": float(loops), "revolutions": (len(x) - 1) / spr,
            "oscillations": counts["y"], "oscillations_x": counts["x"],
            "dominant_order": dominant, "mesh_wiggle_um": wiggle}  # fmt: skip


def force_spectrum(data: dict, params: SystemParameters, b: int = 1):
    """Amplitude spectrum of |F_b| (N) over the last whole revolutions of the run's second half.

    Returns (frequencies Hz, amplitudes N, revolutions used). Hann window,
    amplitude-corrected.
    """
    spr = params.steps_per_mesh_period * params.gear.teeth_pinion
    n_rev = max(1, (len(data["time"]) // 2) // spr)
    n = n_rev * spr
    f = np.hypot(data[f"b{b}_Fx"], data[f"b{b}_Fy"])[-n:]
    w = np.hanning(n)
    amp = 2 * np.abs(np.fft.rfft((f - f.mean()) * w)) / w.sum()
    freq = np.fft.rfftfreq(n, params.time_step)
    return freq, amp, n_rev


def _amp_at(freq: np.ndarray, amp: np.ndarray, f0: float) -> float:
    k = int(np.argmin(np.abs(freq - f0)))
    return float(amp[max(0, k - 1) : k + 2].max())


def plot_reference(run_dir: Path, params: SystemParameters, out_dir: Path) -> tuple[dict, dict]:
    """Figs. 4 (orbit of bearing 1, whole run and last orbit), 5 (|F1| over the
    last revolution) and the |F1| spectrum. Returns (figure paths, measured numbers)."""
    data = read_results(Path(run_dir) / "results.csv")
    out_dir = Path(out_dir)
    c = params.bearings[0].clearance * 1e6
    x, y = data["b1_x"] * 1e6, data["b1_y"] * 1e6
    last = _last_revolution(len(x), params)
    circle = np.linspace(0, 2 * np.pi, 361)
    figs: dict[str, Path] = {}

    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    axes[0].plot(c * np.cos(circle), c * np.sin(circle), "k--", lw=0.8, label="clearance")
    axes[0].plot(x, y, lw=0.6)
    axes[0].set_aspect("equal")
    axes[0].set_title("(a) bearing 1, whole run (transient)")
    axes[1].plot(x[last], y[last], lw=0.8)
    axes[1].plot(x[last][0], y[last][0], "go", ms=4, label="start of last revolution")
    axes[1].set_aspect("equal", adjustable="datalim")
    axes[1].set_title("(b) bearing 1, last orbit (one pinion revolution)")
    for ax in axes:
        ax.set_xlabel("x (µm)")
        ax.set_ylabel("y (µm)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Fig. 4 — ω = {params.speed:g} rad/s, C = {params.torque:g} N·m, "
                 f"m·e = {params.unbalance * 1e3:g} mm, non-linear bearings")  # fmt: skip
    fig.tight_layout()
    figs["fig04"] = out_dir / "fig04_orbit_b1.png"
    fig.savefig(figs["fig04"], dpi=120)
    plt.close(fig)

    t = data["time"][last]
    norm = np.hypot(data["b1_Fx"][last], data["b1_Fy"][last])
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.plot(np.degrees(params.speed * (t - t[0])), norm, lw=0.8)
    ax.set_xlabel("pinion rotation over the last revolution (deg)")
    ax.set_ylabel("|F1| (N)")
    ax.set_title("Fig. 5 — norm of the film force in bearing 1 over the last orbit")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    figs["fig05"] = out_dir / "fig05_force_b1.png"
    fig.savefig(figs["fig05"], dpi=120)
    plt.close(fig)

    freq, amp, n_rev = force_spectrum(data, params)
    f_rev = params.speed / (2 * np.pi)
    f_mesh = f_rev * params.gear.teeth_pinion
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.semilogy(freq, np.maximum(amp, 1e-6), lw=0.8)
    ax.axvline(f_rev, color="C1", ls="--", lw=1, label=f"once per revolution {f_rev:.1f} Hz")
    for k in (1, 2, 3):
        ax.axvline(
            k * f_mesh,
            color="C3",
            ls=":",
            lw=1,
            label=f"mesh frequency {f_mesh:.0f} Hz (and harmonics)" if k == 1 else None,
        )
    ax.set_xlim(0, 3.3 * f_mesh)
    ax.set_ylim(bottom=max(1e-3, amp.max() * 1e-4))
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("amplitude of |F1| (N)")
    ax.set_title(f"spectrum of |F1|, last {n_rev} revolutions (Hann window)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    figs["fig05_spectrum"] = out_dir / "fig05_spectrum_b1.png"
    fig.savefig(figs["fig05_spectrum"], dpi=120)
    plt.close(fig)

    return figs, reference_numbers(data, params)


def reference_numbers(data: dict, params: SystemParameters) -> dict:
    """The reference run's figures the verdicts use: :func:`orbit_counts` of
    bearing 1, and the |F1| spectrum's amplitudes at once per revolution and at
    the mesh frequency (N), with their frequencies (Hz), the mean and
    peak-to-peak of |F1| over the last revolution (N) and z1 (``mesh_order``)."""
    numbers = orbit_counts(data, params)
    freq, amp, n_rev = force_spectrum(data, params)
    f_rev = params.speed / (2 * np.pi)
    f_mesh = f_rev * params.gear.teeth_pinion
    last = _last_revolution(len(data["time"]), params)
    norm = np.hypot(data["b1_Fx"][last], data["b1_Fy"][last])
    numbers.update(
        f_rev=f_rev, f_mesh=f_mesh, amp_rev=_amp_at(freq, amp, f_rev),
        amp_mesh=_amp_at(freq, amp, f_mesh), f1_mean=float(norm.mean()),
        f1_p2p=float(norm.max() - norm.min()), spectrum_revolutions=n_rev,
        mesh_order=params.gear.teeth_pinion,
    )  # fmt: skip
    return numbers


# ---------------------------------------------------------------- sweep figures (6–12)


def plot_figures(out_dir: Path, rows: list[dict], plan: PaperPlan) -> dict[str, Path]:
    """Figs. 6–12 from the sweep rows; returns {figure id: path} (missing ones left out)."""
    out_dir = Path(out_dir)
    e, u0, t0 = plan.engine, plan.unbalance_ref, plan.torque_ref
    specs = {
        "fig06": ("dynamic_factor", "torque", dict(unbalance=u0),
                  "Fig. 6 — R vs pinion speed for several torques (m·e = 0.5 mm)"),
        "fig07": ("bearing_force_p2p_gear_rev_1", "torque", dict(unbalance=u0),
                  "Fig. 7 — peak-to-peak |F| in bearing 1 (pinion shaft), several torques"),
        "fig08": ("bearing_force_p2p_gear_rev_3", "torque", dict(unbalance=u0),
                  "Fig. 8 — peak-to-peak |F| in bearing 3 (gear shaft), several torques"),
        "fig09": ("bearing_force_p2p_gear_rev_3", "unbalance", dict(torque=t0),
                  f"Fig. 9 — peak-to-peak |F| in bearing 3, several unbalances (C = {t0:g} N·m)"),
        "fig09_b1": ("bearing_force_p2p_gear_rev_1", "unbalance", dict(torque=t0),
                     f"peak-to-peak |F| in bearing 1, several unbalances (C = {t0:g} N·m)"),
        "fig10": ("dynamic_factor", "unbalance", dict(torque=t0),
                  f"Fig. 10 — R vs pinion speed, several unbalances (C = {t0:g} N·m)"),
    }  # fmt: skip
    grid_rows = select(at_speeds(rows, plan.speeds), viscosity=plan.viscosity)
    figs: dict[str, Path] = {}
    for fid, (q, vary, fixed, title) in specs.items():
        p = plot_vs_speed(grid_rows, q, vary, out_dir / f"{fid}.png", title, engine=e, **fixed)
        if p:
            figs[fid] = p
    for fid, u in (("fig11", 0.5e-3), ("fig12", 1.0e-3)):
        p = plot_orbits(
            out_dir, select(rows, viscosity=plan.viscosity),
            out_dir / f"{fid}_orbits_u{u * 1e3:g}mm.png",
            f"{'Fig. 11' if fid == 'fig11' else 'Fig. 12'} — orbits of bearings 1 and 3, "
            f"{min(plan.orbit_speeds):g}–{max(plan.orbit_speeds):g} rad/s, m·e = {u * 1e3:g} mm, "
            f"C = {t0:g} N·m",
            speeds=plan.orbit_speeds, engine=e, torque=t0, unbalance=u,
        )  # fmt: skip
        if p:
            figs[fid] = p
    return figs


# ---------------------------------------------------------------- observations


def _cell(text: str) -> str:
    """Text for a markdown table cell (a bare | would end the cell)."""
    return text.replace("|", "\\|")


def _img(fig: Path | None, caption: str, out_dir: Path) -> str:
    if fig is None:
        return f"*({caption}: no data — the points it needs are missing or all failed)*\n"
    return f"![{caption}]({Path(fig).relative_to(out_dir).as_posix()})\n\n*{caption}*\n"


def _reference_params(plan: PaperPlan, viscosity: float) -> SystemParameters:
    base = SystemParameters().with_(
        speed=plan.speed_ref, torque=plan.torque_ref, unbalance=plan.unbalance_ref
    )
    return with_viscosity(base, viscosity)


def assess(
    out_dir: Path, rows: list[dict], plan: PaperPlan, viscosity: float, speeds
) -> tuple[list, dict, dict]:
    """The verdicts at one viscosity over ``speeds``: (verdicts, measured
    numbers, reference-run numbers or {} when its results are missing)."""
    params = _reference_params(plan, viscosity)
    obs = measure(
        rows,
        speeds,
        plan.torques,
        plan.unbalances,
        plan.torque_ref,
        plan.unbalance_ref,
        plan.engine,
        viscosity,
    )
    ref: dict = {}
    ref_dir = Path(out_dir) / "runs" / plan.reference("nonlinear", viscosity=viscosity).label()
    if (ref_dir / "results.csv").exists():
        ref = reference_numbers(read_results(ref_dir / "results.csv"), params)
    peak_speed = obs["R_peak"][0]
    mode = tooth_mode(params.with_(speed=peak_speed)) if np.isfinite(peak_speed) else None
    found = verdicts(obs, plan.torques, plan.unbalances, ref, mode, params.gear.teeth_pinion)
    return found, obs, ref


def static_eccentricities(params: SystemParameters) -> tuple[float, float]:
    """Static ε of bearings 1 (pinion shaft) and 3 (gear shaft) at params' operating point."""
    st = GearShaftModel(params).static.bearing_static
    return float(st[0].eps), float(st[2].eps)


def choose_viscosity(scores: dict[float, tuple[float, int]]) -> list[float]:
    """The viscosities with the highest agreement score (several on a tie)."""
    if not scores:
        return []
    best = max(s for s, _ in scores.values())
    return sorted(mu for mu, (s, _) in scores.items() if s == best)


def decisive(full: list[float], halves: list[list[float]]) -> bool:
    """A viscosity choice the data support: one best viscosity on the study grid
    (``full``, from :func:`choose_viscosity`) that is also among the best on each
    half of it (``halves``: every other speed), so that it does not hang on the
    sampling of the speed axis."""
    return len(full) == 1 and all(full[0] in h for h in halves)


_SHORT = {AGREES: "agrees", PARTLY: "partly", DIFFERS: "**differs**"}


def _viscosity_section(out_dir: Path, rows: list[dict], plan: PaperPlan) -> tuple[list, dict]:
    """The viscosity study's table (report lines) and its numbers for report.json."""
    found = sorted({r["viscosity"] for r in rows if r["engine"] == plan.engine})
    mus = sorted({*plan.viscosities(), *(found if len(found) > 1 else [])})
    if len(mus) < 2:
        return [], {}
    results = {mu: assess(out_dir, rows, plan, mu, plan.study_speeds)[0] for mu in mus}
    scores = {mu: score(v) for mu, v in results.items()}
    best = choose_viscosity(scores)
    halves = [plan.study_speeds[0::2], plan.study_speeds[1::2]]
    half_best = [
        choose_viscosity({mu: score(assess(out_dir, rows, plan, mu, h)[0]) for mu in mus})
        for h in halves
    ]
    supported = decisive(best, half_best)
    L = [
        "## Viscosity study: which viscosity reproduces which observation\n",
        "The paper gives no oil viscosity. Each observation of the paper is measured at each "
        f"viscosity below on the same points (both bearing models, {len(plan.study_speeds)} "
        f"speeds {min(plan.study_speeds):g}–{max(plan.study_speeds):g} rad/s, torques "
        f"{', '.join(f'{t:g}' for t in plan.torques)} N·m at m·e = "
        f"{plan.unbalance_ref * 1e3:g} mm, unbalances "
        f"{', '.join(f'{u * 1e3:g}' for u in plan.unbalances)} mm at {plan.torque_ref:g} N·m, "
        f"and the {plan.speed_ref:g} rad/s reference run) with the verdict rules of the "
        "observations table above. Score: agrees 1, partly 0.5, differs 0.\n",
    ]
    L.append("| observation | " + " | ".join(f"μ = {mu:g} Pa·s" for mu in mus) + " |")
    L.append("|---|" + "---|" * len(mus))
    eps = {mu: static_eccentricities(_reference_params(plan, mu)) for mu in mus}
    eps_low = {
        mu: static_eccentricities(_reference_params(plan, mu).with_(speed=min(plan.study_speeds)))
        for mu in mus
    }
    L.append(
        f"| static ε, bearings 1 / 3 at {plan.speed_ref:g} rad/s | "
        + " | ".join(f"{eps[mu][0]:.3f} / {eps[mu][1]:.3f}" for mu in mus)
        + " |"
    )
    L.append(
        f"| static ε, bearings 1 / 3 at {min(plan.study_speeds):g} rad/s | "
        + " | ".join(f"{eps_low[mu][0]:.3f} / {eps_low[mu][1]:.3f}" for mu in mus)
        + " |"
    )
    for i, first in enumerate(results[mus[0]]):
        L.append(
            f"| {_cell(first.claim)} ({first.source}) | "
            + " | ".join(_SHORT.get(results[mu][i].verdict, results[mu][i].verdict) for mu in mus)
            + " |"
        )
    study_rows = {
        mu: at_speeds(select(rows, viscosity=mu, engine=plan.engine), plan.study_speeds)
        for mu in mus
    }
    L.append(
        "| failed runs | "
        + " | ".join(
            f"{sum(r['status'] != 'ok' for r in study_rows[mu])} of {len(study_rows[mu])}"
            for mu in mus
        )
        + " |"
    )
    L.append(
        "| **score** | "
        + " | ".join(f"**{scores[mu][0]:g}** of {scores[mu][1]}" for mu in mus)
        + " |"
    )
    L.append("")
    names = " and ".join(f"{mu:g}" for mu in best)
    L.append(
        f"Best agreement with the paper's observations: μ = {names} Pa·s (score "
        f"{scores[best[0]][0]:g} of {scores[best[0]][1]}; all viscosities "
        f"{min(sc for sc, _ in scores.values()):g}–{max(sc for sc, _ in scores.values()):g}). "
        "On each half of the speed grid (every other speed) the best are "
        + " and ".join(f"μ = {', '.join(f'{mu:g}' for mu in h)}" for h in half_best)
        + ": "
        + (
            "the choice holds on both halves (decisive)."
            if supported
            else "the choice does **not** hold on both halves — the evidence is mixed: no "
            "viscosity in this range reproduces the paper's observations clearly better."
        )
    )
    if plan.viscosity in mus and len(plan.speeds) > len(plan.study_speeds):
        fine, _, _ = assess(out_dir, rows, plan, plan.viscosity, plan.speeds)
        coarse = results[plan.viscosity]
        flips = [a.key for a, b in zip(fine, coarse, strict=True) if a.verdict != b.verdict]
        L.append(
            f"At μ = {plan.viscosity:g} Pa·s the figures' {len(plan.speeds)}-speed grid scores "
            f"{score(fine)[0]:g} and this study's {len(plan.study_speeds)}-speed grid "
            f"{score(coarse)[0]:g}; verdicts that differ between the two grids: "
            f"{', '.join(flips) if flips else 'none'}."
        )
    L.append(
        f"\nThe model's default is {DEFAULT_VISCOSITY:g} Pa·s "
        '(documentation, "Model assumptions" '
        "says why).\n"
    )
    L.append("Evidence per viscosity:\n")
    for mu in mus:
        L.append(f"- μ = {mu:g} Pa·s: " + "; ".join(f"{v.key} {v.evidence}" for v in results[mu]))
    L.append("")
    per_mu = {
        f"{mu:g}": {
            "score": scores[mu][0],
            "with_data": scores[mu][1],
            "verdicts": {v.key: v.verdict for v in results[mu]},
            "static_eps_ref": eps[mu],
            "static_eps_low": eps_low[mu],
        }
        for mu in mus
    }
    numbers = {"viscosities": per_mu, "best": best, "best_on_halves": half_best,
               "decisive": supported}  # fmt: skip
    return L, numbers


def _film_section(out_dir: Path, rows: list[dict], plan: PaperPlan, obs: dict) -> tuple:
    """The "Short vs finite bearings" section: (report lines, numbers, figures)."""
    if not plan.film_l_over_d:
        return [], {}, {}
    from cosim.analysis import film_comparison as fc

    figs: dict[str, Path] = {}
    summaries, static, per_ld = {}, {}, {}
    lin = fc.linear_worst(obs, plan.torques, plan.unbalances)
    for ld in plan.film_l_over_d:
        figs.update(
            fc.plot_film_figures(out_dir, rows, plan.speeds, ld, plan.torque_ref,
                                 plan.unbalance_ref, plan.engine, plan.viscosity)
        )  # fmt: skip
        gaps = fc.measure_films(rows, plan.speeds, plan.torques, plan.unbalances,
                                plan.torque_ref, plan.unbalance_ref, plan.engine,
                                plan.viscosity, ld)  # fmt: skip
        summaries[ld] = fc.summarize(gaps, lin if same(ld, PAPER_L_OVER_D) else None)
        ref = point_parameters(plan.reference(l_over_d=ld))
        static[ld] = {"short": static_eccentricities(ref),
                      "finite": static_eccentricities(ref.with_(film_model="finite"))}  # fmt: skip
        mu = sorted({b.viscosity for b in ref.bearings})
        per_ld[ld] = (gaps, mu, ref.bearings)
    L = ["## Short vs finite bearings\n"]
    L.append(
        "The paper models its bearings (L/D = 0.2) with the short-bearing theory, exact only "
        "as L/D → 0. Here the same points of Figs. 6–9 run with the finite-length bearing "
        "(Reynolds equation with Swift–Stieber cavitation, the same table in both engines; "
        'documentation, "Model assumptions"), at the paper\'s L/D and at the variants with '
        "the "
        "same diameters, L = L/D·D and the oil scaled so that the finite bearings keep their "
        f"static ε at {plan.speed_ref:g} rad/s and {plan.torque_ref:g} N·m "
        "(`l_over_d_variant`; the sweep's `l_over_d` column). Gap = |x_short − x_finite| / "
        "|x_finite| per speed; per case its median over the speeds where both ran, over the "
        "lower and upper half of the range, and its max; the sign is the median of "
        f"(x_short − x_finite) / |x_finite|. Rules (`cosim.analysis.film_comparison`): the "
        f"worst case's median ≤ {100 * CLOSE:g} % negligible, ≤ {100 * FAR:g} % moderate, "
        f"beyond large; concentrated in one half of the speed range when its median there is "
        f"≥ {fc.CONCENTRATED:g}× the other's.\n"
    )
    L.append("| L/D | oil (Pa·s) | static ε 1 / 3, short | static ε 1 / 3, finite |")
    L.append("|---|---|---|---|")
    for ld, (_, mu, _) in per_ld.items():
        e = static[ld]
        L.append(
            f"| {ld:g} | {' / '.join(f'{m:.4g}' for m in mu)} | {e['short'][0]:.3f} / "
            f"{e['short'][1]:.3f} | {e['finite'][0]:.3f} / {e['finite'][1]:.3f} |"
        )
    L.append("")
    L.append("| L/D | quantity | case | median | signed | low speeds | high speeds | max | "
             "at ω (rad/s) | speeds |")  # fmt: skip
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for ld, (gaps, _, _) in per_ld.items():
        for fig in fc.FIGURES:
            for v, g in gaps[fig.fid].items():
                case = f"C = {v:g} N·m" if fig.vary == "torque" else f"m·e = {v * 1e3:g} mm"
                L.append(
                    f"| {ld:g} | {fig.what} | {case} | {pct(g['median'])} | "
                    f"{pct(g['signed'])} | {pct(g['low'])} | {pct(g['high'])} | "
                    f"{pct(g['max'])} | {g['max_speed']:g} | {g['n']} |"
                )
    L.append("")
    L.append("### Where the short-bearing assumption matters\n")
    L.append(" ".join(fc.findings(summaries, static, PAPER_L_OVER_D)) + "\n")
    cost = _film_cost(rows, plan)
    if cost:
        L.append(cost + "\n")
    check = _film_engine_check(rows, plan)
    if check:
        L.append(check + "\n")
    for ld in plan.film_l_over_d:
        for fig in (f for f in fc.FIGURES if f.plot):
            name = f"{fig.fid}_films_ld{ld:g}"
            L.append(_img(figs.get(name), f"{fig.title}, short vs finite, L/D = {ld:g}", out_dir))
    numbers = {
        f"{ld:g}": {
            "static_eps": static[ld],
            "oil": per_ld[ld][1],
            "summary": summaries[ld],
            "gaps": {
                fid: {f"{v:g}": g for v, g in cases.items()} for fid, cases in per_ld[ld][0].items()
            },
        }  # fmt: skip
        for ld in plan.film_l_over_d
    }
    return L, numbers, figs


def _film_cost(rows: list[dict], plan: PaperPlan) -> str:
    """Median run time of the finite and short points of the comparison at the paper's
    L/D (same points, same sweep), from sweep.csv."""
    grid = [r for r in select(at_speeds(rows, plan.speeds), engine=plan.engine,
                              viscosity=plan.viscosity, l_over_d=PAPER_L_OVER_D)
            if r["status"] == "ok"]  # fmt: skip
    keys = {}
    for r in grid:
        keys.setdefault((r["speed"], r["torque"], r["unbalance"]), {})[r["bearing"]] = r
    both = [k for k in keys.values() if "finite" in k and "nonlinear" in k]
    if not both:
        return ""
    short = float(np.median([k["nonlinear"]["wall_time_s"] for k in both]))
    fin = float(np.median([k["finite"]["wall_time_s"] for k in both]))
    return (
        f"Cost: over the {len(both)} points both ran at L/D = {PAPER_L_OVER_D:g}, the median "
        f"run takes {fin:.2f} s with finite bearings and {short:.2f} s with short ones "
        f"(×{fin / short:.2f}; per-run wall times in sweep.csv, on the workers of this run)."
    )


def _film_engine_check(rows: list[dict], plan: PaperPlan) -> str:
    """The finite reference point through the FMUs (paper_finite.ssp) against the
    monolithic run."""
    by = _reference_by_engine(rows, plan, "finite")
    if not {"cosim", "monolithic"} <= set(by):
        return ""
    a, b = by["cosim"], by["monolithic"]
    return (
        "The finite reference point through the FMUs (`paper_finite.ssp`, "
        f"FiniteJournalBearing): R {a['dynamic_factor']:.8f} against the monolithic "
        f"{b['dynamic_factor']:.8f} (relative difference {_rel1(a, b, 'dynamic_factor'):.1e}; "
        f"p2p F3 {_rel1(a, b, 'bearing_force_p2p_3'):.1e})."
    )


def _reference_by_engine(rows: list[dict], plan: PaperPlan, bearing: str) -> dict[str, dict]:
    """{engine: row} of the reference point's runs that succeeded with ``bearing``, at the
    figures' viscosity and the paper's L/D."""
    ref = select(rows, speed=plan.speed_ref, torque=plan.torque_ref,
                 unbalance=plan.unbalance_ref, bearing=bearing, viscosity=plan.viscosity,
                 l_over_d=PAPER_L_OVER_D)  # fmt: skip
    return {r["engine"]: r for r in ref if r["status"] == "ok"}


def _paper_rows(rows: list[dict]) -> list[dict]:
    """The rows of the paper's own figures: its bearings' L/D, short or linear films."""
    return [r for r in rows if not _compares_films(r["bearing"], r["l_over_d"])]


def _failed_summary(rows: list[dict]) -> list[str]:
    lines = []
    groups: dict[tuple, list] = {}
    for r in rows:
        if r["status"] != "ok":
            bearing = r["bearing"]
            if not same(r["l_over_d"], PAPER_L_OVER_D):
                bearing = f"{bearing} (L/D {r['l_over_d']:g})"
            key = (r["viscosity"], bearing, r["torque"], r["unbalance"])
            groups.setdefault(key, []).append(r)
    for (mu, bearing, t, u), failed in sorted(groups.items()):
        speeds = sorted(r["speed"] for r in failed)
        kinds = sorted({r.get("failure_kind") or "solver" for r in failed})
        lines.append(
            f"| {mu:g} | {bearing} | {t:g} | {u * 1e3:g} | {len(speeds)} | "
            f"{', '.join(f'{s:g}' for s in speeds)} | {', '.join(kinds)} |"
        )
    return lines


def _rel1(a: dict, b: dict, key: str) -> float:
    return abs(a[key] - b[key]) / abs(b[key])


def write_report(out_dir: Path, plan: PaperPlan, info: dict | None = None) -> Path:
    """Figures 4–12 and ``report.md`` from ``out_dir``'s sweep.csv, traces, runs/ and low_speed/."""
    out_dir = Path(out_dir)
    info = dict(info or {})
    all_rows = load_sweep(out_dir / "sweep.csv")
    rows = _paper_rows(all_rows)
    params = _reference_params(plan, plan.viscosity)
    figs: dict[str, Path] = {}
    ref_dir = out_dir / "runs" / plan.reference("nonlinear").label()
    if (ref_dir / "results.csv").exists():
        figs.update(plot_reference(ref_dir, params, out_dir)[0])
    figs.update(plot_figures(out_dir, rows, plan))
    found, obs, ref_numbers = assess(out_dir, rows, plan, plan.viscosity, plan.speeds)
    main = [
        r
        for r in select(rows, viscosity=plan.viscosity)
        if any(same(r["speed"], s) for s in plan.speeds)
        or plan.keep(SweepPoint(r["speed"], r["torque"], r["unbalance"]))
    ]
    ok = [r for r in main if r["status"] == "ok"]
    n_failed = len(main) - len(ok)
    cpu = sum(r["wall_time_s"] for r in main if np.isfinite(r["wall_time_s"]))

    L: list[str] = []
    add = L.append
    add(f"# The paper's numerical results on this model ({plan.label} run)\n")
    add(
        "Generated by `cosim paper`"
        f"{' --quick' if plan.label == 'quick' else ''} from `sweep.csv` in this folder. "
        "Paper: §3 and Figs. 4–12 of the seed paper (gear–shaft–journal-bearing "
        "interactions, linear vs non-linear bearing theories).\n"
    )
    add("## Run\n")
    by_engine = _reference_by_engine(rows, plan, "nonlinear")
    cost = {engine: r["wall_time_s"] for engine, r in by_engine.items()}
    ratio = cost["cosim"] / cost["monolithic"] if {"cosim", "monolithic"} <= set(cost) else None
    why = ""
    if plan.engine == "monolithic":
        why = (
            " — the FMU co-simulation gives the same numbers (cross-check below) but costs "
            + (f"{ratio:.1f}×" if ratio else "several times")
            + " the monolithic solver per "
            "run here, so the full sweep through FMUs would not fit the 15-minute target on "
            "2 cores"
        )
    add(f"- engine: **{plan.engine}** for the sweep{why};")
    add(
        f"- points of the figures (μ = {plan.viscosity:g} Pa·s): {len(main)} in sweep.csv, "
        f"**{len(ok)} ok, {n_failed} failed**; this call ran {info.get('ran', '?')} points of "
        f"{info.get('points', '?')} (figures, viscosity study, short vs finite), "
        f"{info.get('skipped', '?')} were already there;"
    )
    if plan.film_l_over_d:
        film_rows = [
            r
            for r in all_rows
            if _compares_films(r["bearing"], r["l_over_d"]) and same(r["viscosity"], plan.viscosity)
        ]
        n_ok = sum(r["status"] == "ok" for r in film_rows)
        add(
            f"- short vs finite bearings at L/D = "
            f"{', '.join(f'{ld:g}' for ld in plan.film_l_over_d)}: {len(film_rows)} more "
            f"points (finite bearings, and short ones away from L/D = {PAPER_L_OVER_D:g}), "
            f"**{n_ok} ok, {len(film_rows) - n_ok} failed**;"
        )
    if "wall_time_s" in info:
        add(
            f"- wall time: **{info['wall_time_s']:.0f} s** ({info['wall_time_s'] / 60:.1f} min; "
            f"sweep {info['sweep_wall_time_s']:.0f} s) with workers = {info.get('workers')}; "
            f"sum of the figures' per-point run times {cpu:.0f} s;"
        )
    add(
        f"- speeds: {min(plan.speeds):g}–{max(plan.speeds):g} rad/s, {len(plan.speeds)} values; "
        f"torques {', '.join(f'{t:g}' for t in plan.torques)} N·m at m·e = "
        f"{plan.unbalance_ref * 1e3:g} mm; unbalances "
        f"{', '.join(f'{u * 1e3:g}' for u in plan.unbalances)} mm at {plan.torque_ref:g} N·m; "
        "bearing models non-linear (short bearing, Gümbel) and linear (8 coefficients at the "
        "static equilibrium);"
    )
    add(
        f"- {plan.periods} mesh periods per run "
        f"({plan.periods / params.gear.teeth_pinion:.2f} pinion revolutions), "
        f"Δt = T_mesh/{params.steps_per_mesh_period} (a step whose Newton iteration fails is "
        f"retried in halves, down to Δt/16), ζ = {params.damping_ratio:g} "
        "on every mode, Newmark β = 1/4, γ = 1/2.\n"
    )
    e1, e3 = static_eccentricities(params)
    add("### Choices where the paper is silent\n")
    add(
        'From the documentation\'s "Model assumptions" (all are `SystemParameters` fields): '
        "viscosity "
        f"{plan.viscosity:g} Pa·s (static ε = {e1:.3f} / {e3:.3f} in bearings 1 / 3 at "
        f"{plan.speed_ref:g} rad/s and {plan.torque_ref:g} N·m); "
        "addendum 1.0 / dedendum 1.4 (Table 2's 1.4/1.0 is impossible), ε_α ≈ 1.70 at the "
        "operating centre distance; ISO 6336 mesh stiffness (mean 8.24e8 N/m), 20 slices; "
        "wheels at mid-span and bearings at the shaft ends; 32 Timoshenko elements per shaft; "
        "soft torsional load coupling (1e4 N·m/rad) at the output; unbalance (shaft + wheel "
        "mass)·e·Ω² at the wheel nodes; start from static equilibrium at rest (the transient "
        "of Fig. 4a); gravity off. Summary figures: R = max mesh force over the second half "
        "of the run / max quasi-static mesh force. Bearing-force peak-to-peak (Figs. 7–9): "
        "over the last *gear* revolution (z2/z1 = 6.04 pinion revolutions, 5024 steps), "
        "because the gear's unbalance turns at the gear speed — the run summary's "
        "last-pinion-revolution value (`bearing_force_p2p_b` in sweep.csv) sees only a sixth "
        "of that cycle and under-reads the gear-shaft bearings; the paper does not say which "
        "window it used. The torque of Figs. 9–10 is not given: "
        f"{plan.torque_ref:g} N·m is used. A run that cannot be completed is a gap in the "
        'curves, marked x on the speed axis, and listed under "Failed points" with its '
        "kind (`wall`: a journal at its bearing wall at every step length tried — the motion "
        "leaves the film, a limit of the model; `solver`: otherwise).\n"
    )

    add("## The paper's observations against this model\n")
    add(
        f"Verdicts computed from the data at μ = {plan.viscosity:g} Pa·s over the "
        f'{len(plan.speeds)} speeds: a "close" claim agrees when the median relative '
        f"difference over speed is ≤ {100 * CLOSE:g} %, partly agrees ≤ {100 * FAR:g} %, "
        f'differs beyond; "deviates significantly" means > {100 * FAR:g} %; a trend agrees '
        "when strictly monotone, partly when only the last value is beyond the first "
        "(`cosim.analysis.observations`).\n"
    )
    add("| # | source | the paper | here | evidence |\n|---|---|---|---|---|")
    for i, v in enumerate(found, 1):
        verdict = _SHORT.get(v.verdict, v.verdict)
        add(f"| {i} | {v.source} | {_cell(v.claim)} | {verdict} | {_cell(v.evidence)} |")
    s, n = score(found)
    add(f"\nScore: {s:g} of {n} (agrees 1, partly 0.5).\n")

    add("## Details\n")
    add("### Orbit and force of bearing 1 at the reference point (Figs. 4, 5)\n")
    if ref_numbers:
        n = ref_numbers
        add(
            f"Paper: 10 loops (one per pinion revolution, 256 mesh periods ≈ 9.85 revolutions) "
            f"and 26 mesh oscillations on the last orbit. Here: the run covers "
            f"{n['revolutions']:.2f} revolutions and the orbit makes **{n['loops']:.2f} loops** "
            f"around its final mean position; the last orbit shows **{n['oscillations']} "
            f"oscillations** in y ({n['oscillations_x']} in x; maxima of the motion band-passed "
            f"around the mesh order, {n['mesh_wiggle_um']:.2f} µm peak-to-peak), and the "
            f"strongest harmonic of the journal velocity above half the mesh order is order "
            f"**{n['dominant_order']}** (mesh order {params.gear.teeth_pinion}). "
            f"The force norm |F1| over the last orbit "
            f"has a mean of {n['f1_mean']:.0f} N and a peak-to-peak of {n['f1_p2p']:.0f} N; its "
            f"spectrum has {n['amp_rev']:.1f} N at once per revolution "
            f"({n['f_rev']:.1f} Hz) and {n['amp_mesh']:.1f} N at the mesh frequency "
            f"({n['f_mesh']:.0f} Hz), ratio mesh/once-per-rev = "
            f"{n['amp_mesh'] / max(n['amp_rev'], 1e-300):.2f}.\n"
        )
    else:
        add("*(reference run missing)*\n")
    for fid, cap in (
        ("fig04", "Fig. 4 — orbit of bearing 1: (a) whole run, (b) last orbit"),
        ("fig05", "Fig. 5 — |F1| over the last orbit"),
        ("fig05_spectrum", "spectrum of |F1|: once-per-revolution and mesh lines"),
    ):
        add(_img(figs.get(fid), cap, out_dir))

    add("### Dynamic tooth load factor: linear vs non-linear, torque (Fig. 6)\n")
    add("Relative difference |R_nl − R_lin| / R_nl over the speeds where both runs succeeded:\n")
    add("| torque (N·m) | median | max | low speeds | high speeds | speeds compared |")
    add("|---|---|---|---|---|---|")
    for t in plan.torques:
        g = obs["R_gap"][t]
        add(
            f"| {t:g} | {pct(g['median'])} | {pct(g['max'])} | {pct(g['low'])} | "
            f"{pct(g['high'])} | {g['n']} |"
        )
    add("")
    add("| torque (N·m) | bearing | max R | at ω (rad/s) | mean R over speed | runs ok | failed |")
    add("|---|---|---|---|---|---|---|")
    for (t, bearing), (mx, at, mean, nok, nf) in sorted(obs["R_by_torque"].items()):
        add(f"| {t:g} | {bearing} | {mx:.3f} | {at:g} | {mean:.3f} | {nok} | {nf} |")
    add("")
    add(
        _img(
            figs.get("fig06"),
            "Fig. 6 — R vs speed, torques, linear (dashed) vs non-linear",
            out_dir,
        )
    )

    add("### Bearing forces: linear vs non-linear (Figs. 7, 8, 9)\n")
    add(
        "Relative difference of the peak-to-peak film force over the last gear revolution, "
        "|Δp2p| / p2p_nl: median over all speeds, over the lower and the upper half of the "
        "speed range, and the max:\n"
    )
    add("| varied | value | bearing | median | low speeds | high speeds | max | speeds |")
    add("|---|---|---|---|---|---|---|---|")
    for (kind, v, b), g in obs["p2p_gap"].items():
        val = f"C = {v:g} N·m" if kind == "torque" else f"m·e = {v * 1e3:g} mm"
        add(
            f"| {kind} | {val} | {b} | {pct(g['median'])} | {pct(g['low'])} | "
            f"{pct(g['high'])} | {pct(g['max'])} | {g['n']} |"
        )
    add("")
    beyond, n_lin = obs["linear_through_wall"]
    add(
        f"Linear-bearing runs whose journal goes beyond its clearance (ε_max ≥ 1, no physical "
        f"meaning — the 8-coefficient model knows no wall): {beyond} of {n_lin}.\n"
    )
    for fid, cap in (
        ("fig07", "Fig. 7 — peak-to-peak |F1| vs speed, torques"),
        ("fig08", "Fig. 8 — peak-to-peak |F3| vs speed, torques"),
        ("fig09", "Fig. 9 — peak-to-peak |F3| vs speed, unbalances"),
        ("fig09_b1", "peak-to-peak |F1| vs speed, unbalances"),
    ):
        add(_img(figs.get(fid), cap, out_dir))

    add("### Tooth loads and unbalance (Fig. 10)\n")
    add(f"Relative change of R against the m·e = {plan.unbalance_ref * 1e3:g} mm curve:\n")
    add("| bearing | m·e (mm) | median | max | speeds |\n|---|---|---|---|---|")
    for (bearing, u), g in sorted(obs["R_change_u"].items()):
        add(f"| {bearing} | {u * 1e3:g} | {pct(g['median'])} | {pct(g['max'])} | {g['n']} |")
    add("\nLinear vs non-linear R for each unbalance:\n")
    add("| m·e (mm) | median | max | speeds |\n|---|---|---|---|")
    for u in plan.unbalances:
        g = obs["R_gap_u"][u]
        add(f"| {u * 1e3:g} | {pct(g['median'])} | {pct(g['max'])} | {g['n']} |")
    add("")
    add(_img(figs.get("fig10"), "Fig. 10 — R vs speed, unbalances", out_dir))

    add("### Orbits from 100 to 1200 rad/s (Figs. 11, 12)\n")
    add(
        "Orbits of bearing 1 over the last pinion revolution and of bearing 3 over the last "
        "gear revolution (the gear shaft's unbalance cycle), non-linear (left) and linear "
        "(right). Linear orbits that leave the clearance circle are clipped to the plot "
        "frame.\n"
    )
    add(_img(figs.get("fig11"), "Fig. 11 — orbits, m·e = 0.5 mm", out_dir))
    add(_img(figs.get("fig12"), "Fig. 12 — orbits, m·e = 1 mm", out_dir))

    film, film_numbers, film_figs = _film_section(out_dir, all_rows, plan, obs)
    figs.update(film_figs)
    L.extend(film)
    study, study_numbers = _viscosity_section(out_dir, rows, plan)
    L.extend(study)
    if plan.low_speed is not None:
        L.extend(low_speed.report_lines(out_dir, plan.low_speed, plan.viscosity))
    helical, helical_numbers, helical_figs = paper_helical.report_lines(out_dir, plan)
    figs.update(helical_figs)
    L.extend(helical)

    from cosim.analysis import paper_rolling  # issue 23: journal vs rolling bearings

    rolling, rolling_numbers = paper_rolling.report_lines(out_dir, plan)
    L.extend(rolling)

    add("## Engine cross-check at the reference point\n")
    if len(by_engine) > 1:
        add("| engine | R | p2p F1 (N) | p2p F3 (N) | ε_max 1 | wall time (s) |")
        add("|---|---|---|---|---|---|")
        for eng, r in sorted(by_engine.items()):
            add(
                f"| {eng} | {r['dynamic_factor']:.8f} | {r['bearing_force_p2p_1']:.4f} | "
                f"{r['bearing_force_p2p_3']:.4f} | {r['eps_max_1']:.8f} | "
                f"{r['wall_time_s']:.1f} |"
            )
        a, b = by_engine.get("cosim"), by_engine.get("monolithic")
        if a and b:
            add(
                f"\nRelative difference in R: {_rel1(a, b, 'dynamic_factor'):.1e}, in p2p F3: "
                f"{_rel1(a, b, 'bearing_force_p2p_3'):.1e}."
            )
    else:
        add("*(only one engine ran the reference point)*")
    add("")
    failed = [r for r in all_rows if r["status"] != "ok"]
    if failed:
        add("## Failed points\n")
        add("| μ (Pa·s) | bearing | torque (N·m) | m·e (mm) | failed | speeds (rad/s) | kind |")
        add("|---|---|---|---|---|---|---|")
        L.extend(_failed_summary(failed))
        reasons = sorted({r["reason"] for r in failed})
        add(f"\nReasons (first 3 of {len(reasons)}):\n")
        L.extend(f"- {r[:400]}" for r in reasons[:3])
        add("")
    report = out_dir / "report.md"
    report.write_text("\n".join(L) + "\n", encoding="utf-8")
    write_json_atomic(
        out_dir / "report.json",
        {
            "info": info,
            "reference": ref_numbers,
            "verdicts": [v.__dict__ for v in found],
            "score": [s, n],
            "viscosity_study": study_numbers,
            "short_vs_finite": film_numbers,
            "rolling_bearings": rolling_numbers,
            "helical_mounts": helical_numbers,
            "figures": {k: str(Path(v).relative_to(out_dir)) for k, v in figs.items()},
        },
    )
    return report


__all__ = [
    "PaperPlan",
    "run_paper",
    "write_report",
    "assess",
    "orbit_counts",
    "force_spectrum",
    "reference_numbers",
    "plot_reference",
    "plot_figures",
    "choose_viscosity",
    "decisive",
    "static_eccentricities",
]
