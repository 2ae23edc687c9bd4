"""Plots of one run (orbits, bearing force, mesh force and transmission error)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim.io.results import read_results  # noqa: E402
from cosim.physics.structure import SystemParameters  # noqa: E402


def _last_revolution(data: dict, params: SystemParameters) -> slice:
    n = params.steps_per_mesh_period * params.gear.teeth_pinion
    return slice(max(0, len(data["time"]) - n - 1), None)


def plot_orbits(data: dict, params: SystemParameters, out_dir: Path) -> list[Path]:
    """Orbits of bearings 1 and 3 (µm), whole run and last pinion revolution."""
    paths = []
    last = _last_revolution(data, params)
    for b in (1, 3):
        clearance = params.bearings[b - 1].clearance * 1e6
        x, y = data[f"b{b}_x"] * 1e6, data[f"b{b}_y"] * 1e6
        fig, axes = plt.subplots(1, 2, figsize=(10, 5))
        circle = np.linspace(0, 2 * np.pi, 361)
        for ax, sl, title in (
            (axes[0], slice(None), "whole run"),
            (axes[1], last, "last revolution"),
        ):
            ax.plot(
                clearance * np.cos(circle),
                clearance * np.sin(circle),
                "k--",
                lw=0.8,
                label="clearance",
            )
            ax.plot(x[sl], y[sl], lw=0.8)
            ax.plot(x[sl][-1], y[sl][-1], "ro", ms=3)
            ax.set_aspect("equal")
            ax.set_xlabel("x (µm)")
            ax.set_ylabel("y (µm)")
            ax.set_title(f"bearing {b}: {title}")
            ax.grid(alpha=0.3)
        axes[1].set_aspect("equal", adjustable="datalim")
        fig.tight_layout()
        path = Path(out_dir) / f"orbit_b{b}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_bearing_force(data: dict, params: SystemParameters, out_dir: Path, b: int = 1) -> Path:
    """Film force norm |F_b| (N) over the last pinion revolution."""
    last = _last_revolution(data, params)
    t = data["time"][last]
    norm = np.hypot(data[f"b{b}_Fx"][last], data[f"b{b}_Fy"][last])
    angle = np.degrees(params.speed * (t - t[0]))
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(angle, norm, lw=0.8)
    ax.set_xlabel("pinion rotation over the last revolution (deg)")
    ax.set_ylabel(f"|F{b}| (N)")
    ax.set_title(f"bearing {b} film force norm, last revolution")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(out_dir) / f"force_b{b}.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_mesh(data: dict, params: SystemParameters, out_dir: Path) -> Path:
    """Mesh force (N) and transmission error (µm) against time, whole run and last mesh periods."""
    t_ms = data["time"] * 1e3
    fig, axes = plt.subplots(2, 2, figsize=(12, 6), sharex="col")
    tail = slice(max(0, len(t_ms) - 4 * params.steps_per_mesh_period - 1), None)
    for col, sl, title in ((0, slice(None), "whole run"), (1, tail, "last 4 mesh periods")):
        axes[0, col].plot(t_ms[sl], data["mesh_force"][sl], lw=0.7)
        axes[0, col].set_ylabel("mesh force (N)")
        axes[0, col].set_title(title)
        axes[1, col].plot(t_ms[sl], data["transmission_error"][sl] * 1e6, lw=0.7, color="C1")
        axes[1, col].set_ylabel("transmission error (µm)")
        axes[1, col].set_xlabel("time (ms)")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(out_dir) / "mesh.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_run(out_dir: Path, params: SystemParameters) -> list[Path]:
    """All the plots of a run from its results.csv; returns the PNG paths."""
    data = read_results(Path(out_dir) / "results.csv")
    paths = plot_orbits(data, params, out_dir)
    paths.append(plot_bearing_force(data, params, out_dir))
    paths.append(plot_mesh(data, params, out_dir))
    return paths
