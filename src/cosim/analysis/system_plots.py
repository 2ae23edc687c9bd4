"""Plots of a system file's run: every bearing's orbit, every mesh's force and TE."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim.io.results import read_results  # noqa: E402


def _mesh_columns(name: str) -> tuple[str, str]:
    if name == "mesh":
        return "mesh_force", "transmission_error"
    return f"{name}_force", f"{name}_transmission_error"


def plot_system_run(out_dir: Path, system, tail_steps: int, dpi: int = 110) -> list[Path]:
    """orbits.png (every bearing, µm, with its clearance circle for a film bearing) and
    meshes.png (each mesh's force and TE, whole run and the last ``tail_steps``)."""
    out_dir = Path(out_dir)
    data = read_results(out_dir / "results.csv")
    bearings = system.bearings
    cols = min(3, len(bearings))
    rows = math.ceil(len(bearings) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 4 * rows), squeeze=False)
    circle = np.linspace(0, 2 * np.pi, 361)
    for ax, b in zip(axes.flat, bearings, strict=False):
        x, y = data[f"{b.name}_x"] * 1e6, data[f"{b.name}_y"] * 1e6
        if b.model in ("short", "finite", "linear"):
            c = b.clearance * 1e6
            ax.plot(c * np.cos(circle), c * np.sin(circle), "k--", lw=0.8, label="clearance")
        _orbit(ax, x, y, f"{b.name} ({b.model}, {b.shaft})")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(bearings) :]:
        ax.axis("off")
    fig.tight_layout()
    paths = [out_dir / "orbits.png"]
    fig.savefig(paths[0], dpi=dpi)
    plt.close(fig)

    t_ms = data["time"] * 1e3
    meshes = system.meshes
    fig, axes = plt.subplots(2 * len(meshes), 2, figsize=(12, 3 * 2 * len(meshes)), squeeze=False)
    tail = slice(max(0, len(t_ms) - tail_steps - 1), None)
    for m, mesh in enumerate(meshes):
        force, te = _mesh_columns(mesh.name)
        for col, sl, title in ((0, slice(None), "whole run"), (1, tail, "end of the run")):
            axes[2 * m, col].plot(t_ms[sl], data[force][sl], lw=0.7)
            axes[2 * m, col].set_ylabel(f"{mesh.name} force (N)")
            axes[2 * m, col].set_title(f"{mesh.name}: {title}")
            axes[2 * m + 1, col].plot(t_ms[sl], data[te][sl] * 1e6, lw=0.7, color="C1")
            axes[2 * m + 1, col].set_ylabel(f"{mesh.name} TE (µm)")
            axes[2 * m + 1, col].set_xlabel("time (ms)")
            for ax in axes[2 * m : 2 * m + 2, col]:
                ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out_dir / "meshes.png")
    fig.savefig(paths[1], dpi=dpi)
    plt.close(fig)
    mounts = getattr(system, "mounts", ())
    if mounts:
        paths.append(_plot_mounts(out_dir, data, mounts, t_ms, tail, dpi))
    return paths


def _orbit(ax, x, y, title: str) -> None:
    """An orbit on ``ax``: ``y`` over ``x`` (µm), its end point marked, equal axes."""
    ax.plot(x, y, lw=0.6)
    ax.plot(x[-1], y[-1], "ro", ms=3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)
    ax.set_xlabel("x (µm)")
    ax.set_ylabel("y (µm)")


def _plot_mounts(out_dir: Path, data, mounts, t_ms, tail, dpi: int) -> Path:
    """mounts.png: each pedestal's orbit (µm) and its x, y displacement over the end
    of the run (housing vibration, what a customer measures)."""
    fig, axes = plt.subplots(len(mounts), 2, figsize=(12, 4 * len(mounts)), squeeze=False)
    for k, m in enumerate(mounts):
        x, y = data[f"{m.name}_x"] * 1e6, data[f"{m.name}_y"] * 1e6
        _orbit(axes[k, 0], x, y, f"mount {m.name}: pedestal orbit")
        ax = axes[k, 1]
        ax.plot(t_ms[tail], x[tail], lw=0.7, label="x")
        ax.plot(t_ms[tail], y[tail], lw=0.7, label="y")
        ax.set_title(f"mount {m.name}: end of the run")
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("displacement (µm)")
        ax.legend()
        for ax in axes[k]:
            ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out_dir / "mounts.png"
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
