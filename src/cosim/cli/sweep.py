"""``cosim sweep``: speeds × torques × unbalances × bearing models (× viscosities × L/D)
on Dask (DESIGN §6)."""

from __future__ import annotations

import argparse
from pathlib import Path

from cosim.errors import InputError
from cosim.limits import MAX_PERIODS, MAX_RANGE_VALUES, MAX_SWEEP_POINTS


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a speed/torque/unbalance/bearing/viscosity/L-over-D sweep on Dask",
        description="Run every combination of speeds, torques, unbalances, bearing models, "
        "oil viscosities and bearing L/D as independent runs on Dask; append each finished "
        "point to OUT/sweep.csv at once (re-running skips the points already there) and plot "
        "OUT/*.png. SYSTEM: a system file FILE.toml instead of the paper's system "
        "(docs/guide/running-systems.md).",
    )
    p.add_argument(
        "system",
        nargs="?",
        default=None,
        help="a system file FILE.toml (docs/guide/system-file.md): every point runs it, "
        "monolithically or through its FMUs (--engine cosim), sweep.csv has a column per "
        "bearing and mesh named after the file's; default: the paper's system",
    )
    p.add_argument(
        "--speeds",
        required=True,
        help="pinion speeds (a system file: its driving shaft's), rad/s: START:STOP:STEP or "
        "V1,V2 (at most "
        f"{MAX_RANGE_VALUES:,} values per list, {MAX_SWEEP_POINTS:,} points per sweep)",
    )
    p.add_argument(
        "--torques",
        help="input torques, N·m: T1,T2,... (default 200; a system file's own [drive] torque)",
    )
    p.add_argument(
        "--bearing",
        default=None,
        help="bearing models: nonlinear (short bearing), linear (its 8 coefficients), finite "
        "(finite-length bearing, Reynolds equation); comma-separated (default nonlinear,linear). "
        "With a system file: every film bearing swapped to it (spring bearings stay), or "
        "file (each bearing as the file gives it; the default)",
    )
    p.add_argument(
        "--unbalance",
        default=None,
        help="mass eccentricities m·e (m), M1,M2,... (default 0.5e-3); a system file gives "
        "each wheel's unbalance: vary it with --unbalance-scale",
    )
    p.add_argument(
        "--unbalance-scale",
        help="system file only: factors on every wheel's unbalance, S1,S2,... (default 1)",
    )
    p.add_argument(
        "--periods",
        type=int,
        default=256,
        help=f"mesh periods per run (default 256); beyond {MAX_PERIODS:,} needs --force",
    )
    p.add_argument("--force", action="store_true", help=f"allow --periods beyond {MAX_PERIODS:,}")
    p.add_argument(
        "--viscosity",
        help="oil viscosities of the bearings, Pa·s: MU1,MU2,... (default the model's, "
        "docs 'Model assumptions'; other values need --engine monolithic)",
    )
    p.add_argument(
        "--l-over-d",
        help="L/D of all four bearings: LD1,LD2,... (default the paper's 0.2); another value "
        "is the L/D variant of the paper's system (L = LD·D, the oil scaled so the finite "
        "bearings keep their static eccentricity at 700 rad/s and 200 N·m; docs 'Model "
        "assumptions'); needs --engine monolithic",
    )
    p.add_argument("--out", type=Path, required=True, help="sweep folder")
    p.add_argument(
        "--engine",
        choices=("cosim", "monolithic"),
        default="cosim",
        help="engine of every point (default cosim: the paper's FMU system, whose bearings "
        "carry their own dimensions and oil, hence --viscosity and --l-over-d need monolithic)",
    )
    p.add_argument(
        "--workers", type=int, default=2, help="processes of the local Dask cluster (default 2)"
    )
    p.add_argument(
        "--scheduler",
        help="address of an existing Dask scheduler (tcp://host:port); if it is lost, the "
        "unfinished points are not recorded: rerun the same command to compute them",
    )
    p.add_argument(
        "--dashboard",
        action="store_true",
        help="serve the local cluster's Dask dashboard on 127.0.0.1 (a free port, printed); "
        "default: no dashboard",
    )
    p.add_argument(
        "--keep-results",
        action="store_true",
        help="keep every point's results.csv and summary.json in OUT/runs/",
    )
    p.add_argument(
        "--traces",
        choices=("all", "none"),
        default="all",
        help="store each point's last revolution of bearings 1 and 3 (a system file: of "
        "every bearing; OUT/traces/*.npz, for the orbit plots; default all)",
    )
    p.add_argument("--retry-failed", action="store_true", help="run failed points again")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="do not write the plots")
    p.set_defaults(func=run)


def install_sigterm_handler() -> None:
    """Turn SIGTERM into KeyboardInterrupt so the Dask cluster is shut down cleanly
    (cosim.cli.main installs it for every command; kept for callers of this module)."""
    from cosim.cli import install_sigterm_handler as install

    install()  # (the previous handlers are cosim.cli.main's to restore)


def run(args: argparse.Namespace) -> int:
    from cosim.analysis.sweep_plots import plot_sweep
    from cosim.limits import check_periods, output_folder
    from cosim.physics.structure import DEFAULT_VISCOSITY
    from cosim.sweep import BEARINGS, PAPER_L_OVER_D, grid, parse_list, parse_range, run_sweep

    speeds = parse_range(args.speeds, "--speeds")
    torques = parse_range(args.torques or _default_torque(args.system), "--torques")
    check_periods(args.periods, args.force)
    if args.system is not None:
        points = _file_points(args, speeds, torques)
    else:
        if args.unbalance_scale is not None:
            raise InputError("--unbalance-scale is for a system file's sweep (cosim sweep "
                             "FILE.toml); the paper's system takes --unbalance (m)")  # fmt: skip
        unbalances = parse_range(args.unbalance or "0.5e-3", "--unbalance")
        bearings = parse_list(args.bearing or "nonlinear,linear", "--bearing", BEARINGS)
        viscosities = (
            parse_range(args.viscosity, "--viscosity") if args.viscosity else [DEFAULT_VISCOSITY]
        )
        l_over_ds = parse_range(args.l_over_d, "--l-over-d") if args.l_over_d else [PAPER_L_OVER_D]
        points = grid(
            speeds, torques, unbalances, bearings, args.engine, args.periods, viscosities,
            l_over_ds,
        )  # fmt: skip
    output_folder(args.out)
    install_sigterm_handler()
    outcome = run_sweep(
        points, args.out, workers=args.workers, scheduler=args.scheduler,
        keep_results=args.keep_results, traces=args.traces == "all",
        retry_failed=args.retry_failed, progress=not args.no_progress,
        dashboard=args.dashboard,
    )  # fmt: skip
    plots = [] if args.no_plots else plot_sweep(args.out)
    print(
        f"sweep: {outcome.total} points, {outcome.ran} run ({outcome.failed} failed), "
        f"{outcome.skipped} already in {args.out / 'sweep.csv'}; "
        f"{outcome.wall_time_s:.1f} s; {len(plots)} plots in {args.out}"
    )
    return 0


def _default_torque(system) -> str:
    """The torque of a sweep without --torques: 200 N·m, or a system file's [drive] torque."""
    if system is None or not str(system).endswith(".toml"):
        return "200"
    from cosim.physics.system import load_system

    return repr(load_system(system).drive.torque)


def _file_points(args: argparse.Namespace, speeds, torques) -> list:
    """The points of a system file's sweep (``cosim sweep FILE.toml``)."""
    from cosim.sweep import FILE_BEARINGS, file_grid, parse_list, parse_range

    system = str(args.system)
    if not system.endswith(".toml"):
        raise InputError(
            f"{system}: cosim sweep takes a system file FILE.toml (docs/guide/system-file.md); "
            "without it the paper's system (its SSPs with --engine cosim)"
        )
    for option, value, why in (
        ("--unbalance", args.unbalance, "the file gives each wheel's unbalance (kg m): "
         "vary it with --unbalance-scale"),
        ("--viscosity", args.viscosity, "the file gives each bearing's oil"),
        ("--l-over-d", args.l_over_d, "the file gives each bearing's length and diameter"),
    ):  # fmt: skip
        if value is not None:
            raise InputError(f"{option} with the system file {system}: {why}")
    scales = parse_range(args.unbalance_scale or "1", "--unbalance-scale")
    if any(x < 0 for x in scales):
        raise InputError(f"--unbalance-scale {args.unbalance_scale!r}: factors must be >= 0")
    bearings = parse_list(args.bearing or "file", "--bearing", FILE_BEARINGS)
    return file_grid(system, speeds, torques, scales, bearings, args.engine, args.periods)
