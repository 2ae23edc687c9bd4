"""Plots of a system file's sweep (``cosim sweep FILE.toml``): per bearing and per mesh,
named after the file's bearings and meshes.

- ``R_vs_speed.png``: the dynamic factor R against the drive speed (one panel for
  the largest R and one per mesh when there are several);
- ``forces_vs_speed.png``: one panel per bearing, the peak-to-peak |F| over the
  last revolution of the slowest shaft (N);
- ``orbits_T<torque>_x<scale>.png``: one row per bearing, one column per bearing
  model, the orbits over the last revolution of the bearing's own shaft, one colour
  per speed; a film bearing's clearance circle dashed.

Curves: one colour per torque and unbalance scale, the line style per bearing
model (solid: as in the file; dotted: every film bearing short; dashed: linear;
dash-dotted: finite). A sweep with both engines gets each set per engine
(``_cosim``, ``_monolithic``). Failed points are gaps in the curves.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim.analysis.sweep_plots import curve, select  # noqa: E402
from cosim.sweep import AS_FILE, bearing_columns, load_trace  # noqa: E402

STYLE = {AS_FILE: "-", "nonlinear": ":", "linear": "--", "finite": "-."}
MODEL_LABEL = {
    AS_FILE: "as in the file",
    "nonlinear": "short",
    "linear": "linear",
    "finite": "finite",
}


def _cases(rows: Sequence[dict]) -> list[tuple[float, float]]:
    return sorted({(r["torque"], r["unbalance_scale"]) for r in rows})


def _curves(ax, rows: Sequence[dict], quantity: str) -> None:
    """One curve per (torque, unbalance scale) × bearing model of ``quantity`` vs speed."""
    for i, (t, x) in enumerate(_cases(rows)):
        for model, style in STYLE.items():
            sub = select(rows, torque=t, unbalance_scale=x, bearing=model)
            if not sub or quantity not in sub[0]:
                continue
            speed, value, failed = curve(sub, quantity)
            ax.plot(
                speed,
                value,
                style,
                color=f"C{i}",
                lw=1.2,
                marker="." if len(speed) < 30 else None,
                label=f"C = {t:g} N·m, unbalance × {x:g}, {MODEL_LABEL[model]}",
            )
            if failed.size:
                ax.plot(failed, np.zeros(failed.size), "x", color=f"C{i}", ms=5, clip_on=False)
    ax.set_xlabel("drive speed ω (rad/s)")
    ax.grid(alpha=0.3)


def _panels(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return math.ceil(n / cols), cols


def _figure_of_panels(titles: Sequence[str], size=(5.0, 3.6)):
    rows, cols = _panels(len(titles))
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(size[0] * cols, size[1] * rows + 1.2),
        squeeze=False,
        layout="constrained",
    )
    for ax in axes.flat[len(titles) :]:
        ax.set_visible(False)
    return fig, list(axes.flat[: len(titles)])


def _legend(fig, ax) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=8)


def plot_system_sweep(out_dir: Path, rows: Sequence[dict]) -> list[Path]:
    """The plots of a system file's sweep rows (:func:`cosim.sweep.load_sweep`); the file
    (the rows' ``system``) gives the bearing names and clearances. Returns the PNG paths."""
    from cosim.physics.system import load_system

    out_dir = Path(out_dir)
    rows = [r for r in rows if r.get("system")]
    if not rows:
        return []
    system = load_system(rows[0]["system"])
    names = [b.name for b in system.bearings]
    columns = bearing_columns(names)
    meshes = [m.name for m in system.meshes]
    engines = sorted({r["engine"] for r in rows})
    paths = []
    for engine in engines:
        er = select(rows, engine=engine)
        tag = "" if len(engines) == 1 else f"_{engine}"
        what = f"{system.name} ({engine})"
        # R: the largest, and per mesh when there are several
        quantities = ["dynamic_factor"] + (
            [f"dynamic_factor_{m}" for m in meshes] if len(meshes) > 1 else []
        )
        titles = ["R (largest of the meshes)" if len(meshes) > 1 else f"R, mesh {meshes[0]}"]
        titles += [f"R, mesh {m}" for m in meshes] if len(meshes) > 1 else []
        fig, axes = _figure_of_panels(titles)
        for ax, q, title in zip(axes, quantities, titles, strict=True):
            _curves(ax, er, q)
            ax.set_title(title, fontsize=10)
            ax.set_ylabel("dynamic tooth load factor R")
        _legend(fig, axes[0])
        fig.suptitle(f"dynamic factor vs speed, {what}")
        paths.append(_save(fig, out_dir / f"R_vs_speed{tag}.png"))
        fig, axes = _figure_of_panels([f"bearing {n}" for n in names])
        for ax, name, col in zip(axes, names, columns, strict=True):
            _curves(ax, er, f"bearing_force_p2p_gear_rev_{col}")
            ax.set_title(f"bearing {name}", fontsize=10)
            ax.set_ylabel("peak-to-peak |F| (N)")
        _legend(fig, axes[0])
        fig.suptitle(f"bearing forces vs speed (last revolution of the slowest shaft), {what}")
        paths.append(_save(fig, out_dir / f"forces_vs_speed{tag}.png"))
        for t, x in _cases(er):
            path = out_dir / f"orbits_T{t:g}_x{x:g}{tag}.png"
            paths.append(
                _orbits(
                    out_dir,
                    select(er, torque=t, unbalance_scale=x),
                    system,
                    path,
                    f"orbits, C = {t:g} N·m, unbalance × {x:g}, {what}",
                )
            )
    return [p for p in paths if p is not None]


def _orbits(out_dir: Path, rows: Sequence[dict], system, path: Path, title: str) -> Path | None:
    rows = [r for r in rows if r.get("trace") and r["status"] == "ok"]
    traces = {id(r): load_trace(out_dir, r) for r in rows}
    rows = [r for r in rows if traces[id(r)] is not None]
    if not rows:
        return None
    models = [m for m in STYLE if any(r["bearing"] == m for r in rows)]
    speeds = sorted({r["speed"] for r in rows})
    cmap = plt.get_cmap("viridis")
    norm = matplotlib.colors.Normalize(min(speeds), max(speeds) + 1e-9)
    n = len(system.bearings)
    fig, axes = plt.subplots(
        n,
        len(models),
        figsize=(4.2 * len(models) + 1.0, 3.6 * n),
        squeeze=False,
        layout="constrained",
    )
    circle = np.linspace(0, 2 * np.pi, 361)
    for i, b in enumerate(system.bearings):
        for j, model in enumerate(models):
            ax = axes[i, j]
            xs, ys = [], []
            for r in sorted(select(rows, bearing=model), key=lambda r: r["speed"]):
                tr = traces[id(r)]
                x, y = tr[f"{b.name}_x"] * 1e6, tr[f"{b.name}_y"] * 1e6
                ax.plot(x, y, lw=0.7, color=cmap(norm(r["speed"])))
                xs.append(x)
                ys.append(y)
            if b.model != "spring":  # the clearance, as a reference (the view follows the orbit)
                c = b.clearance * 1e6
                ax.plot(c * np.cos(circle), c * np.sin(circle), "k--", lw=0.6)
            if xs:  # a square view around the orbits
                x, y = np.concatenate(xs), np.concatenate(ys)
                half = 0.55 * max(np.ptp(x), np.ptp(y), 1e-3)
                cx, cy = (x.min() + x.max()) / 2, (y.min() + y.max()) / 2
                ax.set_xlim(cx - half, cx + half)
                ax.set_ylim(cy - half, cy + half)
            kind = "spring" if b.model == "spring" else f"{b.model}, C = {b.clearance * 1e6:g} µm"
            ax.set_title(f"{b.name} ({kind}), {MODEL_LABEL[model]}", fontsize=9)
            ax.set_aspect("equal")
            ax.set_xlabel("x (µm)")
            ax.set_ylabel("y (µm)")
            ax.grid(alpha=0.3)
    sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=axes, shrink=0.5, label="drive speed ω (rad/s)")
    fig.suptitle(f"{title}\n(last revolution of each bearing's shaft)")
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


__all__ = ["plot_system_sweep"]
