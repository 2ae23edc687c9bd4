"""``cosim bearing``: the short journal bearing calculator (DESIGN.md §6).

Frame: x horizontal, y vertical up; the journal spins from +x towards +y for
``--speed`` > 0; q = (x, y) is the journal centre relative to the bearing
centre; F is the film force on the journal; K_ij = −∂F_i/∂q_j,
C_ij = −∂F_i/∂q̇_j.

    cosim bearing static --diameter D --length L --clearance C --viscosity MU
                         --speed OMEGA --load W [--json] [--plot DIR]
    cosim bearing force  --diameter D --length L --clearance C --viscosity MU
                         --speed OMEGA --x X --y Y [--vx VX] [--vy VY] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from cosim.errors import InputError
from cosim.physics.bearing import (
    EPS_STATIC_MAX,
    FilmState,
    JournalBearing,
    film_force,
    static_equilibrium,
)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``cosim bearing {static,force}`` on the top-level sub-parsers."""
    parser = subparsers.add_parser(
        "bearing",
        help="short journal bearing calculator: static equilibrium, film force and tangents",
        description="Short hydrodynamic journal bearing (Ocvirk short-bearing theory, "
        "Gümbel conditions). Frame: x horizontal, y vertical up, journal spinning from +x "
        "towards +y for --speed > 0; F is the film force on the journal, "
        "K = -dF/dq, C = -dF/dq'. SI units.",
    )
    sub = parser.add_subparsers(dest="bearing_command", metavar="{static,force}")
    sub.required = True

    static = sub.add_parser(
        "static",
        help="static equilibrium under a vertical load and the 8 linear coefficients",
        description="Static equilibrium of the journal under a load W acting on it along -y "
        f"(eccentricity by dichotomy on the Ocvirk load capacity, eps < {EPS_STATIC_MAX}), "
        "and the stiffness K and damping C there.",
    )
    _geometry(static)
    static.add_argument(
        "--load",
        type=float,
        required=True,
        metavar="W",
        help="static load on the journal along -y, N",
    )
    static.add_argument("--json", action="store_true", help="print JSON on stdout")
    static.add_argument(
        "--plot",
        metavar="DIR",
        type=Path,
        help="write PNG plots (pressure field, load sweep) into DIR",
    )
    static.set_defaults(func=run_static)

    force = sub.add_parser(
        "force",
        help="film force, tangents and diagnostics at one journal state",
        description="Film force on the journal (N), K (N/m), C (N s/m), eccentricity "
        "ratio, minimum film thickness (m) and peak pressure (Pa) at a journal state.",
    )
    _geometry(force)
    force.add_argument(
        "--x",
        type=float,
        required=True,
        metavar="X",
        help="journal centre x relative to the bearing centre, m",
    )
    force.add_argument(
        "--y",
        type=float,
        required=True,
        metavar="Y",
        help="journal centre y relative to the bearing centre, m",
    )
    force.add_argument(
        "--vx",
        type=float,
        default=0.0,
        metavar="VX",
        help="journal centre velocity along x, m/s (default 0)",
    )
    force.add_argument(
        "--vy",
        type=float,
        default=0.0,
        metavar="VY",
        help="journal centre velocity along y, m/s (default 0)",
    )
    force.add_argument("--json", action="store_true", help="print JSON on stdout")
    force.set_defaults(func=run_force)
    return parser


def _geometry(p: argparse.ArgumentParser) -> None:
    p.add_argument("--diameter", type=float, required=True, metavar="D", help="journal diameter, m")
    p.add_argument(
        "--length", type=float, required=True, metavar="L", help="bearing axial length, m"
    )
    p.add_argument(
        "--clearance", type=float, required=True, metavar="C", help="radial clearance, m"
    )
    p.add_argument(
        "--viscosity", type=float, required=True, metavar="MU", help="oil dynamic viscosity, Pa s"
    )
    p.add_argument(
        "--speed",
        type=float,
        required=True,
        metavar="OMEGA",
        help="shaft speed, rad/s (> 0: from +x towards +y)",
    )


def _bearing(args: argparse.Namespace) -> JournalBearing:
    return JournalBearing(
        diameter=args.diameter,
        length=args.length,
        clearance=args.clearance,
        viscosity=args.viscosity,
    )


def _finite(name: str, value: float, unit: str) -> float:
    if not math.isfinite(value):
        raise InputError(f"--{name} must be a finite number ({unit}), got {value!r}")
    return value


def _matrix(a) -> list[list[float]]:
    return [[float(a[0][0]), float(a[0][1])], [float(a[1][0]), float(a[1][1])]]


def _table(rows: list[tuple[str, str, str]]) -> str:
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    return "\n".join(f"  {a:<{w0}}  {b:>{w1}}  {c}".rstrip() for a, b, c in rows)


def _coefficient_rows(film: FilmState) -> list[tuple[str, str, str]]:
    rows = []
    for name, unit, vals in (
        ("K", "N/m", (film.kxx, film.kxy, film.kyx, film.kyy)),
        ("C", "N·s/m", (film.cxx, film.cxy, film.cyx, film.cyy)),
    ):
        for ij, v in zip(("xx", "xy", "yx", "yy"), vals, strict=True):
            rows.append((f"{name}{ij}", f"{v: .6e}", unit))
    return rows


def run_static(args: argparse.Namespace) -> int:
    """``cosim bearing static``; returns the exit status."""
    bearing = _bearing(args)
    omega = _finite("speed", args.speed, "rad/s")
    load = _finite("load", args.load, "N")
    plot_dir = None
    if args.plot is not None:
        from cosim.analysis.bearing_plots import ensure_directory

        plot_dir = ensure_directory(args.plot)  # fail early, before any output
    sol = static_equilibrium(bearing, (0.0, -load), omega)
    film = sol.film
    if args.json:
        out = {
            "eps": sol.eps,
            "attitude_angle": sol.attitude_angle,
            "x0": sol.x0,
            "y0": sol.y0,
            "K": _matrix(sol.K),
            "C": _matrix(sol.C),
            "F": [film.fx, film.fy],
            "h_min": film.h_min,
            "p_max": film.p_max,
        }
        print(json.dumps(out))
    else:
        print(
            f"Short journal bearing, static equilibrium (D = {bearing.diameter:g} m, "
            f"L = {bearing.length:g} m, C = {bearing.clearance:g} m, "
            f"mu = {bearing.viscosity:g} Pa·s, omega = {omega:g} rad/s, "
            f"load {load:g} N along -y)"
        )
        rows = [
            ("eps", f"{sol.eps:.6f}", "-"),
            (
                "attitude_angle",
                f"{sol.attitude_angle:.6f}",
                f"rad ({math.degrees(sol.attitude_angle):.3f} deg from the load line, ccw +)",
            ),
            ("x0", f"{sol.x0: .6e}", "m"),
            ("y0", f"{sol.y0: .6e}", "m"),
            ("h_min", f"{film.h_min: .6e}", "m"),
            ("p_max", f"{film.p_max: .6e}", "Pa"),
        ]
        print(_table(rows + _coefficient_rows(film)))
    if plot_dir is not None:
        from cosim.analysis.bearing_plots import plot_static

        paths = plot_static(bearing, sol, plot_dir)
        stream = sys.stderr if args.json else sys.stdout
        for p in paths:
            print(f"wrote {p}", file=stream)
    return 0


def run_force(args: argparse.Namespace) -> int:
    """``cosim bearing force``; returns the exit status."""
    bearing = _bearing(args)
    omega = _finite("speed", args.speed, "rad/s")
    state = [
        _finite(name, getattr(args, name), unit)
        for name, unit in (("x", "m"), ("y", "m"), ("vx", "m/s"), ("vy", "m/s"))
    ]
    film = film_force(bearing, *state, omega)
    if args.json:
        out = {
            "F": [film.fx, film.fy],
            "K": _matrix(film.K),
            "C": _matrix(film.C),
            "eps": film.eps,
            "h_min": film.h_min,
            "p_max": film.p_max,
        }
        print(json.dumps(out))
        return 0
    print(
        f"Short journal bearing, film state (D = {bearing.diameter:g} m, "
        f"L = {bearing.length:g} m, C = {bearing.clearance:g} m, "
        f"mu = {bearing.viscosity:g} Pa·s, omega = {omega:g} rad/s; "
        f"q = ({state[0]:g}, {state[1]:g}) m, q' = ({state[2]:g}, {state[3]:g}) m/s)"
    )
    rows = [
        ("Fx", f"{film.fx: .6e}", "N"),
        ("Fy", f"{film.fy: .6e}", "N"),
        ("eps", f"{film.eps:.6f}", "-"),
        ("h_min", f"{film.h_min: .6e}", "m"),
        ("p_max", f"{film.p_max: .6e}", "Pa"),
    ]
    print(_table(rows + _coefficient_rows(film)))
    return 0
