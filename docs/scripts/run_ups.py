"""Measurements of docs/guide/run-ups.md: what holding the initial operating point
costs, and how a slow and a fast run-up compare with steady runs at the same speeds.

Run: ``python docs/scripts/run_ups.py OUT_DIR`` (about 5 minutes on one core). Writes
OUT_DIR/run_ups.json and OUT_DIR/run-ups.png (the page's figure is a copy of it).

1. Operating point held: a run set up at ω1 that ramps to ω2 over its first quarter
   and stays there, against a run set up at ω2 (same time step, same number of steps):
   R over the last pinion revolution and each bearing's force peak-to-peak there.
2. Ramps 800 → 1200 rad/s (through the tooth-mode critical speed near 1000 rad/s)
   at two rates, against steady runs at 800, 900, …, 1200 rad/s: per pinion
   revolution around the instant the ramp passes each speed, the largest mesh force
   over the quasi-static one (R of that revolution) and bearing 1's force
   peak-to-peak.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from cosim.physics.dynamics import StructureStepper
from cosim.physics.structure import GearShaftModel, SystemParameters

SPP = 32  # steps per mesh period at the top speed


def step_of(speed: float, z1: int = 26) -> float:
    return 2 * math.pi / (speed * z1) / SPP


def march(model, speeds_at, h: float, steps: int) -> dict:
    """Run ``steps`` steps of h with the pinion speed speeds_at(t) at each step's end."""
    bearings = model.nonlinear_bearings
    stepper = StructureStepper(model)
    stepper.start(bearings)
    t, w, mesh, force, ecc = [], [], [], [], []
    clear = np.array([b.clearance for b in model.params.bearings])
    for k in range(1, steps + 1):
        out = stepper.step(bearings, h, speed=speeds_at(k * h))
        t.append(out.time)
        w.append(out.drive_speed)
        mesh.append(out.mesh_force)
        force.append(np.hypot(*out.bearing_force.T))
        ecc.append(np.hypot(*out.position.T) / clear)
    return {k: np.array(v) for k, v in
            dict(t=t, w=w, mesh=mesh, force=force, ecc=ecc).items()}  # fmt: skip


def revolution_figures(
    run: dict, centre: int, speed: float, h: float, static_max: float, turns: float = 1.0
):
    """R and bearing force p2p over ``turns`` pinion revolutions centred on step ``centre``."""
    n = max(1, round(turns * 2 * math.pi / (speed * h)))
    lo, hi = max(0, centre - n // 2), min(len(run["t"]), centre - n // 2 + n)
    f = run["force"][lo:hi]
    windows = per_window({k: v[lo:hi] for k, v in run.items()}, h, static_max)["R"]
    return {
        "R": float(run["mesh"][lo:hi].max() / static_max),
        "R_windows": [min(windows), max(windows)] if windows else None,
        "p2p": (f.max(axis=0) - f.min(axis=0)).tolist(),
        "force_range": [f.min(axis=0).tolist(), f.max(axis=0).tolist()],
        "eps_mean": run["ecc"][lo:hi].mean(axis=0).tolist(),
    }


GEAR_TURN = 157 / 26  # pinion revolutions in one gear revolution


def per_window(run: dict, h: float, static_max: float, periods: int = 4, z1: int = 26) -> dict:
    """R (largest mesh force / quasi-static max) of each successive window of ``periods``
    mesh periods, with its mean speed: fine enough in speed for the fastest ramp."""
    out = {"w": [], "R": []}
    k = 0
    while k < len(run["t"]):
        n = max(1, round(periods * 2 * math.pi / (run["w"][k] * z1 * h)))
        if k + n > len(run["t"]):
            break
        out["w"].append(float(run["w"][k : k + n].mean()))
        out["R"].append(float(run["mesh"][k : k + n].max() / static_max))
        k += n
    return out


def sliding_revolution(run: dict, h: float, static_max: float, every: int = 16) -> dict:
    """The largest mesh force / quasi-static max (R) and the largest bearing-1 force |F1|
    over the pinion revolution centred on every ``every``-th step, with the speed there:
    the envelope the waterfall of a run-up shows."""
    from numpy.lib.stride_tricks import sliding_window_view

    w, mesh, f1 = run["w"], run["mesh"], run["force"][:, 0]
    n = max(1, round(2 * math.pi / (float(np.min(w)) * h)))  # the longest revolution
    out = {"w": [], "R": [], "F1max": []}
    rmax = sliding_window_view(mesh, n).max(axis=1)
    fmax = sliding_window_view(f1, n).max(axis=1)
    for k in range(0, len(rmax), every):
        out["w"].append(float(w[k + n // 2]))
        out["R"].append(float(rmax[k] / static_max))
        out["F1max"].append(float(fmax[k]))
    return out


def speed_reaching(env: dict, key: str, level: float) -> float | None:
    """The first speed at which the envelope ``key`` reaches ``level`` (rad/s)."""
    for w, v in zip(env["w"], env[key], strict=True):
        if v >= level:
            return w
    return None


def held_point(w1: float, w2: float, periods: int = 512) -> dict:
    """Set up at w1, ramped to w2 over the first eighth, against set up at w2; the
    figures over the last gear revolution (the gear's 1x unbalance phase then drops
    out: both runs have turned through different angles)."""
    h = step_of(max(w1, w2))
    steps = periods * SPP
    ramp_end = steps * h / 8
    basis = GearShaftModel(SystemParameters(speed=w1))
    own = GearShaftModel(SystemParameters(speed=w2))
    static_max = own.quasi_static_mesh_force_max()

    def moved(t):
        return w1 + (w2 - w1) * min(t / ramp_end, 1.0)

    a = march(basis, moved, h, steps)
    b = march(own, lambda t: w2, h, steps)
    last = steps - max(1, round(GEAR_TURN * 2 * math.pi / (w2 * h))) // 2
    fa = revolution_figures(a, last, w2, h, static_max, GEAR_TURN)
    fb = revolution_figures(b, last, w2, h, static_max, GEAR_TURN)
    return {
        "from": w1, "to": w2, "held": fa, "own": fb,
        "R_error": fa["R"] - fb["R"],
        "p2p_error_rel": [abs(x - y) / y for x, y in zip(fa["p2p"], fb["p2p"], strict=True)],
        "eps_error": [abs(x - y) for x, y in zip(fa["eps_mean"], fb["eps_mean"], strict=True)],
    }  # fmt: skip


def ramps(start=800.0, stop=1200.0, targets=(800, 900, 1000, 1100, 1200), rates=(400, 6000, 40000)):
    """Run-ups at each rate (rad/s²) against steady runs at the target speeds, all on
    the ramp's time step (one mesh period at the top speed over 32)."""
    h = step_of(stop)
    model = GearShaftModel(SystemParameters(speed=start))
    static_max = model.quasi_static_mesh_force_max()
    steady = {}
    for w in targets:
        own = GearShaftModel(SystemParameters(speed=w))
        steps = math.ceil(256 * 2 * math.pi / (w * 26) / h)
        run = march(own, lambda t, w=w: w, h, steps)
        n = max(1, round(2 * math.pi / (w * h)))
        steady[w] = revolution_figures(run, len(run["t"]) - n // 2 - 1, w, h, static_max)
    out = {"steady": steady, "ramps": {}}
    for rate in rates:
        duration = (stop - start) / rate
        # a settled start: 64 periods at the start speed, then the ramp
        settle = 64 * SPP * step_of(start)
        steps = math.ceil((settle + duration) / h)

        def speed(t, rate=rate, settle=settle, duration=duration):
            return start + rate * min(max(t - settle, 0.0), duration)

        run = march(model, speed, h, steps)
        figures = {}
        for w in targets:
            centre = int(np.argmin(np.abs(run["w"] - w)))
            if w == start:  # the end of the settling at the start speed
                centre = int(np.searchsorted(run["t"], settle)) - 1
                centre -= max(1, round(2 * math.pi / (w * h))) // 2
            if w == stop:
                centre = len(run["t"]) - 1 - max(1, round(2 * math.pi / (w * h))) // 2
            figures[w] = revolution_figures(run, centre, w, h, static_max)
        out["ramps"][rate] = {"duration_s": duration, "steps": steps, "at": figures,
                              "envelope": sliding_revolution(run, h, static_max)}  # fmt: skip
        env = out["ramps"][rate]["envelope"]
        out["ramps"][rate]["F1max_reaches_10kN_at"] = speed_reaching(env, "F1max", 1.0e4)
        peak = int(np.argmax(env["R"]))
        out["ramps"][rate]["R_peak"] = [env["w"][peak], env["R"][peak]]
    out["static_mesh_force_max"] = static_max
    return out


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    data = {"held": [held_point(*pair) for pair in ((700, 500), (700, 900), (700, 1100),
                                                   (1100, 700))]}  # fmt: skip
    data["ramp"] = ramps()
    (out / "run_ups.json").write_text(json.dumps(data, indent=1))
    plot(data, out / "run-ups.png")


def plot(data: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ramp = data["ramp"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for rate, r in ramp["ramps"].items():
        label = f"run-up at {float(rate):g} rad/s²"
        env = r["envelope"]
        axes[0].plot(env["w"], env["R"], lw=0.8, label=label)
        axes[1].plot(env["w"], env["F1max"], lw=0.8, label=label)
    keys = sorted(ramp["steady"], key=float)
    ws = [float(k) for k in keys]
    axes[0].plot(ws, [ramp["steady"][k]["R"] for k in keys], "ko", label="steady runs")
    axes[1].plot(ws, [ramp["steady"][k]["force_range"][1][0] for k in keys], "ko",
                 label="steady runs")  # fmt: skip
    axes[0].set_ylabel("R over a pinion revolution")
    axes[1].set_ylabel("largest |F| in bearing 1\nover a pinion revolution (N)")
    axes[1].set_xlabel("pinion speed at the revolution's centre (rad/s)")
    for ax in axes:
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "run_ups_out"))
