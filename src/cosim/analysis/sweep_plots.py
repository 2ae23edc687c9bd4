"""Plots of a sweep (sweep.csv and its traces): the paper's Figs. 6–12.

Curves against pinion speed use one colour per varied value (torque or
unbalance), solid lines for the non-linear (short) bearing model, dashed for
the linear one and dash-dotted for the finite-length bearing. Failed points (a
journal at its bearing wall, ε ≥ 1) are gaps in the curves and are marked by an
``x`` on the bottom axis.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.transforms import blended_transform_factory  # noqa: E402

from cosim.sweep import load_sweep, load_trace  # noqa: E402

STYLE = {"nonlinear": "-", "linear": "--", "finite": "-."}
#: the bearing models in the order they are drawn
MODELS = tuple(STYLE)
QUANTITIES = {
    "dynamic_factor": "dynamic tooth load factor R",
    "bearing_force_p2p_1": "peak-to-peak |F1| (N)",
    "bearing_force_p2p_2": "peak-to-peak |F2| (N)",
    "bearing_force_p2p_3": "peak-to-peak |F3| (N)",
    "bearing_force_p2p_4": "peak-to-peak |F4| (N)",
    **{f"bearing_force_p2p_gear_rev_{b}": f"peak-to-peak |F{b}| over the last gear revolution (N)"
       for b in range(1, 5)},
}  # fmt: skip
VARY_LABEL = {"torque": "C = {:g} N·m", "unbalance": "m·e = {:g} mm"}


def _vary_value(name: str, v: float) -> float:
    return v * 1e3 if name == "unbalance" else v


def same(a: float, b: float) -> bool:
    """Two sweep values (speeds, torques, L/D ...) equal: sweep.csv keeps 10 significant
    digits, so they are compared with a relative tolerance of 1e-9."""
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-15)


def select(rows: Sequence[dict], **fixed) -> list[dict]:
    """Rows whose fields equal ``fixed`` (floats compared with a tolerance)."""
    out = []
    for r in rows:
        ok = True
        for k, v in fixed.items():
            if isinstance(v, str):
                ok &= r[k] == v
            else:
                ok &= same(r[k], float(v))
        if ok:
            out.append(r)
    return out


def at_speeds(rows: Sequence[dict], speeds: Sequence[float]) -> list[dict]:
    """The rows at one of ``speeds`` (rad/s, compared as :func:`same`)."""
    return [r for r in rows if any(same(r["speed"], s) for s in speeds)]


def curve(rows: Sequence[dict], quantity: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(speeds rad/s, values with NaN at failed points, speeds of failed points)."""
    rows = sorted(rows, key=lambda r: r["speed"])
    speed = np.array([r["speed"] for r in rows])
    value = np.array([r[quantity] if r["status"] == "ok" else np.nan for r in rows])
    failed = np.array([r["speed"] for r in rows if r["status"] != "ok"])
    return speed, value, failed


def plot_vs_speed(
    rows: Sequence[dict],
    quantity: str,
    vary: str,
    path: Path,
    title: str,
    models: Sequence[str] = MODELS,
    model_labels: dict[str, str] | None = None,
    **fixed,
) -> Path | None:
    """One quantity against pinion speed: a curve per value of ``vary`` and bearing model.

    Args:
        rows: sweep rows (:func:`cosim.sweep.load_sweep`).
        quantity: a sweep.csv column (``dynamic_factor``, ``bearing_force_p2p_3``, ...).
        vary: "torque" or "unbalance".
        path: PNG to write.
        title: figure title.
        models: the bearing models to draw (those with rows).
        model_labels: legend names of the models (default their sweep.csv names).
        fixed: other fields to select on (e.g. ``unbalance=0.5e-3``, ``engine="monolithic"``).

    Returns:
        The path, or None when no row matches.
    """
    rows = select(rows, **fixed)
    if not rows:
        return None
    values = sorted({r[vary] for r in rows})
    fig, ax = plt.subplots(figsize=(10, 6.5))
    bottom = blended_transform_factory(ax.transData, ax.transAxes)
    any_failed = False
    for i, v in enumerate(values):
        for m, bearing in enumerate(models):
            sub = select(rows, **{vary: v, "bearing": bearing})
            if not sub:
                continue
            speed, value, failed = curve(sub, quantity)
            name = (model_labels or {}).get(bearing, bearing)
            label = f"{VARY_LABEL[vary].format(_vary_value(vary, v))}, {name}"
            ax.plot(speed, value, STYLE[bearing], color=f"C{i}", lw=1.2, label=label,
                    marker="." if len(speed) < 30 else None)  # fmt: skip
            if failed.size:
                any_failed = True
                offset = 0.015 + 0.025 * (len(models) * i + m)
                ax.plot(failed, np.full(failed.size, offset), "x", color=f"C{i}", ms=5,
                        transform=bottom, clip_on=False)  # fmt: skip
    if any_failed:
        ax.plot([], [], "kx", label="failed run (journal at the wall, ε ≥ 1)")
    ax.set_xlabel("pinion speed ω (rad/s)")
    ax.set_ylabel(QUANTITIES.get(quantity, quantity))
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.13))
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_orbits(
    out_dir: Path,
    rows: Sequence[dict],
    path: Path,
    title: str,
    speeds: Sequence[float] | None = None,
    clearances_um: tuple[float, float] | None = None,
    **fixed,
) -> Path | None:
    """Orbits of bearings 1 and 3 for several speeds (Figs. 11, 12).

    Bearing 1 over the last pinion revolution, bearing 3 over the last gear
    revolution (its shaft turns z2/z1 times slower).

    A grid: bearing 1 / bearing 3 × the bearing models with traces (non-linear,
    linear, finite); one colour per speed (rad/s); the clearance circle
    dashed. Orbits in µm, absolute journal position in the bearing.

    Args:
        out_dir: the sweep folder (for the traces).
        rows: sweep rows; those of ``fixed`` with a trace are drawn.
        path: PNG to write.
        title: figure title.
        speeds: the speeds to draw (default: every traced one).
        clearances_um: radial clearances of bearings 1 and 3 (µm); default
            the paper's (150, 110).
        fixed: selection, e.g. ``torque=200, unbalance=0.5e-3``.
    """
    rows = [r for r in select(rows, **fixed) if r.get("trace") and r["status"] == "ok"]
    if speeds is not None:
        rows = at_speeds(rows, speeds)
    if not rows:
        return None
    if clearances_um is None:
        from cosim.physics.structure import SystemParameters

        bearings = SystemParameters().bearings
        clearances_um = (bearings[0].clearance * 1e6, bearings[2].clearance * 1e6)
    all_speeds = sorted({r["speed"] for r in rows})
    cmap = plt.get_cmap("viridis")
    norm = matplotlib.colors.Normalize(min(all_speeds), max(all_speeds) + 1e-9)
    models = [m for m in MODELS if any(r["bearing"] == m for r in rows)]
    if len(models) == 1 and models[0] == "nonlinear":
        models.append("linear")  # the paper's layout: an empty linear column says none ran
    fig, axes = plt.subplots(
        2, len(models), figsize=(5.5 * len(models), 10), layout="constrained", squeeze=False
    )
    circle = np.linspace(0, 2 * np.pi, 361)
    traces = {id(r): load_trace(out_dir, r) for r in rows}
    for row_i, (b, clearance) in enumerate(zip((1, 3), clearances_um, strict=True)):
        cap = 1.15 * clearance
        pts = [np.hypot(0, 0)]
        xs = [tr[f"b{b}_x"] * 1e6 for tr in traces.values() if tr is not None]
        ys = [tr[f"b{b}_y"] * 1e6 for tr in traces.values() if tr is not None]
        if xs:
            x_all, y_all = np.concatenate(xs), np.concatenate(ys)
            pts = [x_all.min(), x_all.max(), y_all.min(), y_all.max()]
        lo_x, hi_x = np.clip(pts[0], -cap, cap), np.clip(pts[1 % len(pts)], -cap, cap)
        lo_y, hi_y = np.clip(pts[2 % len(pts)], -cap, cap), np.clip(pts[-1], -cap, cap)
        half = max(hi_x - lo_x, hi_y - lo_y, 0.05 * clearance) * 0.55
        cx, cy = (lo_x + hi_x) / 2, (lo_y + hi_y) / 2
        for col, bearing in enumerate(models):
            sub = sorted(select(rows, bearing=bearing), key=lambda r: r["speed"])
            ax = axes[row_i, col]
            ax.plot(clearance * np.cos(circle), clearance * np.sin(circle), "k--", lw=0.8)
            outside = 0
            for r in sub:
                tr = traces[id(r)]
                if tr is None:
                    continue
                x, y = tr[f"b{b}_x"] * 1e6, tr[f"b{b}_y"] * 1e6
                outside += bool(np.any(np.hypot(x, y) > clearance))
                ax.plot(x, y, lw=0.7, color=cmap(norm(r["speed"])))
            ax.set_xlim(cx - half, cx + half)
            ax.set_ylim(cy - half, cy + half)
            ax.set_aspect("equal")
            ax.set_xlabel("x (µm)")
            ax.set_ylabel("y (µm)")
            note = f"\n{outside} orbits beyond the clearance (clipped)" if outside else ""
            window = "last pinion revolution" if b == 1 else "last gear revolution"
            ax.set_title(f"bearing {b}, {bearing} ({window}){note}", fontsize=9)
            ax.grid(alpha=0.3)
    sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=axes, shrink=0.6, label="pinion speed ω (rad/s)")
    fig.suptitle(title)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_sweep(out_dir: Path) -> list[Path]:
    """All the standard plots of ``out_dir/sweep.csv``; returns the PNG paths.

    Per engine and unbalance: R and the peak-to-peak forces of bearings 1 and
    3 (over the last gear revolution) against speed for every torque
    (Figs. 6–8). Per engine and torque with more than one unbalance: the
    same for every unbalance (Figs. 9, 10).
    Per engine, torque and unbalance with traces: the orbits (Figs. 11, 12).
    A sweep over several oil viscosities gets each set once per viscosity
    (names ending in ``_mu<value>``), one over several bearing L/D once per
    L/D (``_ld<value>``). Every bearing model of the sweep is drawn.

    A system file's sweep (``cosim sweep FILE.toml``) gets its plots per bearing and
    mesh instead (:func:`cosim.analysis.system_sweep_plots.plot_system_sweep`).
    """
    out_dir = Path(out_dir)
    rows = load_sweep(out_dir / "sweep.csv")
    if any(r.get("system") for r in rows):
        from cosim.analysis.system_sweep_plots import plot_system_sweep

        return plot_system_sweep(out_dir, rows)
    paths: list[Path | None] = []
    quantities = ("dynamic_factor", "bearing_force_p2p_gear_rev_1", "bearing_force_p2p_gear_rev_3")
    short = {
        "dynamic_factor": "R",
        "bearing_force_p2p_gear_rev_1": "p2p_b1",
        "bearing_force_p2p_gear_rev_3": "p2p_b3",
    }
    engines = {r["engine"] for r in rows}
    viscosities = {r["viscosity"] for r in rows}
    ratios = {r["l_over_d"] for r in rows}
    for engine, mu, ld in sorted({(r["engine"], r["viscosity"], r["l_over_d"]) for r in rows}):
        # one set of plots per engine, viscosity and L/D (named apart when there are several)
        er = select(rows, engine=engine, viscosity=mu, l_over_d=ld)
        tag = (
            ("" if len(engines) == 1 else f"_{engine}")
            + ("" if len(viscosities) == 1 else f"_mu{mu:g}")
            + ("" if len(ratios) == 1 else f"_ld{ld:g}")
        )
        if len(viscosities) > 1:
            engine = f"{engine}, μ = {mu:g} Pa·s"  # for the titles
        if len(ratios) > 1:
            engine = f"{engine}, L/D = {ld:g}"
        for u in sorted({r["unbalance"] for r in er}):
            for q in quantities:
                name = f"{short[q]}_vs_speed_torques_u{u * 1e3:g}mm{tag}.png"
                paths.append(plot_vs_speed(
                    er, q, "torque", out_dir / name,
                    f"{QUANTITIES[q]} vs speed, m·e = {u * 1e3:g} mm ({engine})", unbalance=u,
                ))  # fmt: skip
        for t in sorted({r["torque"] for r in er}):
            if len({r["unbalance"] for r in select(er, torque=t)}) < 2:
                continue
            for q in quantities:
                name = f"{short[q]}_vs_speed_unbalances_T{t:g}{tag}.png"
                paths.append(plot_vs_speed(
                    er, q, "unbalance", out_dir / name,
                    f"{QUANTITIES[q]} vs speed, C = {t:g} N·m ({engine})", torque=t,
                ))  # fmt: skip
        for t in sorted({r["torque"] for r in er}):
            for u in sorted({r["unbalance"] for r in select(er, torque=t)}):
                paths.append(plot_orbits(
                    out_dir, er, out_dir / f"orbits_T{t:g}_u{u * 1e3:g}mm{tag}.png",
                    f"orbits, C = {t:g} N·m, m·e = {u * 1e3:g} mm ({engine})",
                    torque=t, unbalance=u,
                ))  # fmt: skip
    return [p for p in paths if p is not None]


__all__ = [
    "plot_sweep",
    "plot_vs_speed",
    "plot_orbits",
    "select",
    "same",
    "at_speeds",
    "curve",
    "MODELS",
    "STYLE",
]
