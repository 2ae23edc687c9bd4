"""Waterfall (spectrogram against speed) of a run-up or coast-down (issue 22, item 3).

A run whose driving shaft's speed varies (``results.csv`` column ``drive_speed``,
rad/s) is cut into overlapping Hann-windowed slices; each slice gives one
amplitude spectrum, drawn at the slice's mean drive speed: frequency (Hz)
against speed (rad/s), colour = amplitude. The excitation orders are drawn
over it, f = n ω / 2π: 1× pinion (n = 1), 1× gear (n = z₁/z₂) and the mesh
order (n = z₁, the mesh frequency z₁ f_pinion) and its harmonics. Below the
map, each order's amplitude against speed (order tracking: the largest
amplitude within one frequency bin of the order line).

Amplitude scaling: a sinusoid A sin(2π f t) whose frequency sits on a bin of
the slice shows amplitude A (single-sided spectrum, 2 |X| / Σw, periodic Hann
window w); half a bin off, A × (2/π) / (1 − 1/4) ≈ 0.849 A (the window's
scalloping loss).
The window-weighted mean of each slice is removed first (bin 0 is zero).

numpy only (numpy.fft, through :mod:`cosim.analysis.spectra`), matplotlib for the
figures; nothing from scipy.
Units: time s, speeds rad/s of the driving shaft, frequencies Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.analysis.spectra import amplitude_spectrum

#: a drive speed varies when max − min exceeds this fraction of its largest magnitude
MIN_VARIATION = 1e-3
#: slices' overlap (fraction of a slice)
OVERLAP = 0.75
#: fewest slices the default slice length leaves (and fewest samples in a slice)
MIN_SLICES = 16
MIN_SEGMENT = 32
#: an order line below this many bins has no tracked amplitude
MIN_BINS = 3
#: most slices a waterfall keeps (a long run's slices overlap less)
MAX_SLICES = 400


@dataclass(frozen=True)
class OrderLine:
    """An excitation order: f = order × ω / 2π (Hz) with ω the drive speed (rad/s)."""

    label: str
    order: float


@dataclass
class Waterfall:
    """Amplitude spectra of a signal's slices: ``amplitude[i, j]`` at ``speed[i]``
    (rad/s, the slice's mean drive speed) and ``frequency[j]`` (Hz), in the
    signal's units; ``time[i]`` the slice's centre (s), ``resolution`` the bin
    width (Hz)."""

    time: np.ndarray
    speed: np.ndarray
    frequency: np.ndarray
    amplitude: np.ndarray
    resolution: float

    def order_amplitude(self, order: float, bins: int = 1) -> np.ndarray:
        """Each slice's largest amplitude within ``bins`` bins of the order line
        f = order × speed / 2π; NaN where the line is above the last bin or below
        :data:`MIN_BINS` bins (there the removed mean and the window's leakage from
        −f make the amplitude meaningless: the slice is too short for that order)."""
        out = np.full(len(self.speed), np.nan)
        for i, w in enumerate(self.speed):
            f = order * abs(w) / (2 * math.pi)
            near = np.abs(self.frequency - f) <= bins * self.resolution * (1 + 1e-9)
            if MIN_BINS * self.resolution <= f <= self.frequency[-1] and near.any():
                out[i] = self.amplitude[i, near].max()
        return out


def drive_speed_varies(speed: np.ndarray) -> bool:
    """Whether a drive-speed column (rad/s) varies (by more than :data:`MIN_VARIATION`)."""
    speed = np.asarray(speed, float)
    if speed.size < 2 or not np.all(np.isfinite(speed)):
        return False
    top = np.max(np.abs(speed))
    return bool(top > 0 and np.ptp(speed) > MIN_VARIATION * top)


def default_segment(time: np.ndarray, speed: np.ndarray, top_order: float) -> int:
    """Samples per slice: the length T at which the highest order's frequency drift
    within a slice equals one bin, n α T / 2π = 1 / T (α the mean |dω/dt|, rad/s²),
    so T = sqrt(2π / (n α)); at most 1/:data:`MIN_SLICES` of the run (so that there
    are slices to draw) and at least :data:`MIN_SEGMENT` samples."""
    time, speed = np.asarray(time, float), np.asarray(speed, float)
    n = len(time)
    dt = (time[-1] - time[0]) / (n - 1)
    alpha = abs(speed[-1] - speed[0]) / max(time[-1] - time[0], 1e-300)
    alpha = max(alpha, np.mean(np.abs(np.diff(speed))) / dt)
    best = math.sqrt(2 * math.pi / (top_order * alpha)) / dt if alpha > 0 else n
    cap = n // MIN_SLICES
    return int(max(min(best, cap), min(MIN_SEGMENT, n)))


def uniform(time: np.ndarray, *signals: np.ndarray) -> tuple[np.ndarray, ...]:
    """The samples on a uniform time grid: as given when the steps are equal (to
    1e-6 relative), else linearly interpolated at the smallest step."""
    time = np.asarray(time, float)
    steps = np.diff(time)
    if np.ptp(steps) <= 1e-6 * np.max(steps):
        return (time, *(np.asarray(s, float) for s in signals))
    dt = float(np.min(steps[steps > 0]))
    grid = time[0] + dt * np.arange(int(math.floor((time[-1] - time[0]) / dt)) + 1)
    return (grid, *(np.interp(grid, time, s) for s in signals))


def waterfall(
    time: np.ndarray,
    signal: np.ndarray,
    speed: np.ndarray,
    segment: int | None = None,
    overlap: float = OVERLAP,
    top_order: float = 1.0,
) -> Waterfall:
    """Amplitude spectra of Hann-windowed slices of ``signal`` against drive speed.

    Args:
        time: sample times (s), increasing (unequal steps are resampled).
        signal: the samples (any unit; the spectra are in the same unit).
        speed: the driving shaft's speed at each sample (rad/s).
        segment: samples per slice (default :func:`default_segment` for ``top_order``).
        overlap: fraction of a slice shared with the next, in [0, 1) (less when
            more than :data:`MAX_SLICES` slices would be needed).
        top_order: the highest order of interest (sets the default slice length).

    Returns:
        The :class:`Waterfall`: per slice the mean speed and the single-sided
        amplitude spectrum 2 |rfft(w (x − x̄))| / Σw, x̄ = Σ w x / Σ w (so bin 0 is 0).
    """
    time, signal, speed = uniform(time, signal, speed)
    n = len(time)
    if n < 4:
        raise ValueError(f"a waterfall needs at least 4 samples, got {n}")
    if not 0 <= overlap < 1:
        raise ValueError(f"overlap {overlap}: must be in [0, 1)")
    seg = default_segment(time, speed, top_order) if segment is None else int(segment)
    seg = max(4, min(seg, n))
    hop = max(1, int(round(seg * (1 - overlap))), -(-(n - seg) // (MAX_SLICES - 1)))
    starts = np.arange(0, n - seg + 1, hop)
    dt = (time[-1] - time[0]) / (n - 1)
    idx = starts[:, None] + np.arange(seg)[None, :]
    amp = amplitude_spectrum(signal[idx])  # periodic Hann, weighted mean removed: bin 0 is 0
    return Waterfall(
        time=time[idx].mean(axis=1),
        speed=speed[idx].mean(axis=1),
        frequency=np.fft.rfftfreq(seg, dt),
        amplitude=amp,
        resolution=1.0 / (seg * dt),
    )


def gear_orders(teeth_pinion: int, teeth_gear: int, harmonics: int = 1) -> list[OrderLine]:
    """1× pinion, 1× gear (z₁/z₂) and the mesh order z₁ × 1..harmonics, per unit pinion speed."""
    out = [OrderLine("1x pinion", 1.0), OrderLine("1x gear", teeth_pinion / teeth_gear)]
    for h in range(1, harmonics + 1):
        out.append(OrderLine(f"mesh {h}x ({h * teeth_pinion:g}x)", float(h * teeth_pinion)))
    return out


def system_orders(system, harmonics: int = 1) -> list[OrderLine]:
    """The orders of a system file's gear train per unit drive speed: 1× of every shaft
    the meshes reach from the driving shaft (ratio z_driving / z_driven per mesh) and
    each mesh's tooth order z_driving × (its driving shaft's ratio) × 1..harmonics."""
    ratio = {system.drive.shaft: 1.0}
    shaft_of = {w.name: w.shaft for w in system.wheels}
    meshes = list(system.meshes)
    for _ in range(len(meshes) + 1):
        for m in meshes:
            a, b = (shaft_of[w] for w in m.wheels)
            if a in ratio and b not in ratio:
                ratio[b] = ratio[a] * m.teeth[0] / m.teeth[1]
            elif b in ratio and a not in ratio:
                ratio[a] = ratio[b] * m.teeth[1] / m.teeth[0]
    out = [OrderLine(f"1x {s}", r) for s, r in ratio.items()]
    for m in meshes:
        a = shaft_of[m.wheels[0]]
        if a not in ratio:
            continue
        z = m.teeth[0] * ratio[a]
        for h in range(1, harmonics + 1):
            out.append(OrderLine(f"{m.name} {h}x ({h * z:.4g}x)", h * z))
    return out


def plot_waterfall(
    wf: Waterfall,
    orders: list[OrderLine],
    path: Path,
    title: str,
    unit: str,
    fmax: float | None = None,
    dpi: int = 110,
    tracks: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
) -> Path:
    """Draw a waterfall: the map (frequency against speed, colour = amplitude on a
    log scale over three decades) with the order lines, and each order's
    amplitude against speed below: ``tracks[label]`` = (speeds rad/s, amplitudes)
    where given, else the map's own :meth:`Waterfall.order_amplitude`. Returns
    ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    order = np.argsort(wf.speed, kind="stable")
    speed, amp = wf.speed[order], wf.amplitude[order]
    top = max(o.order for o in orders) if orders else 1.0
    if fmax is None:
        fmax = 1.15 * top * np.max(np.abs(speed)) / (2 * math.pi)
    fmax = min(fmax, wf.frequency[-1])
    keep = wf.frequency <= fmax
    freq, amp = wf.frequency[keep], amp[:, keep]
    if len(speed) > 1:
        mid = (speed[1:] + speed[:-1]) / 2
        edges = np.concatenate([[2 * speed[0] - mid[0]], mid, [2 * speed[-1] - mid[-1]]])
    else:
        edges = speed[0] * np.array([0.995, 1.005])
    fedges = np.concatenate([freq - wf.resolution / 2, [freq[-1] + wf.resolution / 2]])
    fedges[0] = max(fedges[0], 0.0)
    peak = float(np.max(amp)) if amp.size and np.max(amp) > 0 else 1.0
    fig, (ax, ax2) = plt.subplots(
        2, 1, figsize=(10, 8), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]}
    )
    mesh = ax.pcolormesh(
        edges, fedges, np.maximum(amp.T, peak * 1e-3), norm=LogNorm(peak * 1e-3, peak),
        cmap="viridis", shading="flat",
    )  # fmt: skip
    fig.colorbar(mesh, ax=[ax, ax2], label=f"amplitude ({unit})", shrink=0.8)
    w = np.linspace(edges[0], edges[-1], 50)
    styles = ["w:", "w-.", "w--", "w--", "w--"]
    for k, o in enumerate(orders):
        style = styles[min(k, len(styles) - 1)]
        ax.plot(w, o.order * np.abs(w) / (2 * math.pi), style, lw=1.0)
        f_end = o.order * abs(w[-1]) / (2 * math.pi)
        if f_end <= fmax:
            ax.annotate(o.label, (w[-1], f_end), color="w", fontsize=8, ha="right", va="bottom")
        if tracks and o.label in tracks:
            ws, a = tracks[o.label]
            ws, a = ws[np.argsort(ws)], a[np.argsort(ws)]
        else:
            ws, a = speed, wf.order_amplitude(o.order)[order]
        label = o.label if np.any(np.isfinite(a)) else f"{o.label}: too close to 0 Hz"
        ax2.plot(ws, a, lw=1.0, label=label)
    ax.set_ylim(0, fmax)
    ax.set_xlim(edges[0], edges[-1])
    ax.set_ylabel("frequency (Hz)")
    ax.set_title(f"{title}: {len(speed)} slices, bin {wf.resolution:.3g} Hz")
    ax2.set_yscale("log")
    ax2.set_xlabel("drive speed (rad/s)")
    ax2.set_ylabel(f"order amplitude ({unit})")
    ax2.grid(alpha=0.3)
    if orders:
        ax2.legend(fontsize=8, ncol=min(len(orders), 4))
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _mesh_te_column(name: str) -> str:
    return "transmission_error" if name == "mesh" else f"{name}_transmission_error"


def plot_run_waterfalls(
    out_dir: Path,
    orders: list[OrderLine],
    bearing: str = "b1",
    meshes: tuple[str, ...] = ("mesh",),
    data: dict | None = None,
) -> list[Path]:
    """The waterfalls of a run's ``results.csv`` when its ``drive_speed`` varies:
    ``waterfall_<bearing>_force.png`` (film force norm |F|, N) and
    ``waterfall_<mesh>_te.png`` per mesh (transmission error, µm). Returns the PNG
    paths; none when the column is missing or the speed does not vary."""
    out_dir = Path(out_dir)
    if data is None:
        from cosim.io.results import read_results

        data = read_results(out_dir / "results.csv")
    speed = data.get("drive_speed")
    if speed is None or not drive_speed_varies(speed):
        return []
    t = data["time"]
    signals = [(np.hypot(data[f"{bearing}_Fx"], data[f"{bearing}_Fy"]), f"{bearing}_force",
                f"bearing {bearing} |F|", "N")]  # fmt: skip
    for m in meshes:
        signals.append((data[_mesh_te_column(m)] * 1e6, f"{m}_te", f"{m} transmission error",
                        "µm"))  # fmt: skip
    return [
        plot_signal_waterfall(t, x, speed, orders, out_dir / f"waterfall_{name}.png", title, unit)
        for x, name, title, unit in signals
    ]


def plot_signal_waterfall(
    time: np.ndarray,
    signal: np.ndarray,
    speed: np.ndarray,
    orders: list[OrderLine],
    path: Path,
    title: str,
    unit: str,
) -> Path:
    """One signal's waterfall PNG: the map on slices sized for the highest order
    (:func:`default_segment`), each order's amplitude on slices sized for that
    order (a slice short enough for the mesh order leaves the 1× lines a few bins
    from 0 Hz, where the window's leakage from −f biases the amplitude)."""
    top = max((o.order for o in orders), default=1.0)
    tracks = {}
    for o in orders:
        wo = waterfall(time, signal, speed, top_order=o.order)
        tracks[o.label] = (wo.speed, wo.order_amplitude(o.order))
    wf = waterfall(time, signal, speed, top_order=top)
    return plot_waterfall(wf, orders, path, title, unit, tracks=tracks)


def paper_waterfalls(out_dir: Path, params) -> list[Path]:
    """:func:`plot_run_waterfalls` of a run of the paper's system (``SystemParameters``):
    bearing b1 (the pinion shaft's), the mesh, the orders of its teeth numbers."""
    g = params.gear
    return plot_run_waterfalls(out_dir, gear_orders(g.teeth_pinion, g.teeth_gear))


def system_waterfalls(out_dir: Path, system) -> list[Path]:
    """:func:`plot_run_waterfalls` of a system file's run: the first bearing on the
    driving shaft (else the first bearing), every mesh, :func:`system_orders`."""
    on_drive = [b.name for b in system.bearings if b.shaft == system.drive.shaft]
    bearing = on_drive[0] if on_drive else system.bearings[0].name
    meshes = tuple(m.name for m in system.meshes)
    return plot_run_waterfalls(out_dir, system_orders(system), bearing, meshes)


__all__ = [
    "OrderLine",
    "Waterfall",
    "waterfall",
    "drive_speed_varies",
    "default_segment",
    "uniform",
    "gear_orders",
    "system_orders",
    "plot_waterfall",
    "plot_run_waterfalls",
    "plot_signal_waterfall",
    "paper_waterfalls",
    "system_waterfalls",
]
