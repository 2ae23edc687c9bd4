"""``cosim run``: one run of the paper's system (DESIGN §6)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from cosim.errors import InputError
from cosim.limits import MAX_PERIODS, MAX_TOLERANCE, MAX_UNBALANCE_VELOCITY
from cosim.master.coupling import COUPLINGS


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="simulate the gear-shaft-bearing system",
        description="Simulate the paper's system and write results.csv and summary.json.",
    )
    p.add_argument(
        "system",
        nargs="?",
        default=None,
        help="SSP system file (the paper's, or a system file's from cosim build --system), "
        "or a system file FILE.toml (docs/guide/system-file.md; --engine cosim builds and "
        "caches its SSP, docs/guide/system-fmus.md); default: the paper's",
    )
    p.add_argument("--engine", choices=("cosim", "monolithic"), default="cosim")
    p.add_argument(
        "--bearing",
        choices=("nonlinear", "linear", "finite", "rolling"),
        default=None,
        help="bearing model; swaps every bearing FMU of SYSTEM and sets the structure's "
        "film_model (default: the SSP's own; nonlinear for the paper's system). finite: the "
        "finite-length (Reynolds, Swift-Stieber) bearing, FiniteJournalBearing.fmu with "
        "--engine cosim (the paper's system: paper_finite.ssp). rolling: the paper's system "
        "on deep-groove ball bearings (paper_rolling.ssp; without SYSTEM, --engine cosim only). "
        "A system file FILE.toml: every film bearing becomes short (nonlinear), finite or "
        "linear (the short film's coefficients) in both engines; spring bearings stay",
    )
    p.add_argument("--speed", type=float, help="pinion speed, rad/s (default 700 or the SSP's)")
    p.add_argument(
        "--speed-profile",
        metavar="START:STOP|FILE.csv",
        help="run-up or coast-down of the pinion shaft: START:STOP rad/s, a linear ramp over "
        "the run (--periods mesh periods at the top speed), or a CSV file with columns time "
        "(s, from 0), speed (rad/s), linear between its rows, the run ending at its last time. "
        "The system is set up at the speed at t = 0; the step is one mesh period at the top "
        "speed / 32; results.csv gets drive_speed (docs/guide/run-ups.md)",
    )
    p.add_argument("--torque", type=float, help="input torque, N·m (default 200 or the SSP's)")
    p.add_argument(
        "--unbalance",
        type=float,
        help="mass eccentricity m·e, m (default 0.5e-3 or the SSP's); at most "
        f"{MAX_UNBALANCE_VELOCITY:g} m/s / speed (ISO 1940 G 4000: 5.7 mm at 700 rad/s)",
    )
    p.add_argument(
        "--unbalance-scale",
        type=float,
        help="system file only: factor on every wheel's unbalance (default 1), as cosim "
        "sweep FILE.toml --unbalance-scale",
    )
    p.add_argument(
        "--periods",
        type=int,
        default=256,
        help=f"mesh periods (32 steps each; default 256); beyond {MAX_PERIODS:,} needs --force",
    )
    p.add_argument("--force", action="store_true", help=f"allow --periods beyond {MAX_PERIODS:,}")
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--coupling", choices=tuple(COUPLINGS), default="newton")
    p.add_argument(
        "--tolerance",
        type=float,
        default=1e-9,
        help=f"relative interface tolerance (cosim), in (0, {MAX_TOLERANCE:g}]; default 1e-9",
    )
    p.add_argument("--plot", action="store_true", help="also write PNG plots in the output folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def check_arguments(args: argparse.Namespace) -> None:
    """The checks that need no model: limits, the output folder (created)."""
    from cosim import limits

    limits.check_periods(args.periods, args.force)
    limits.check_tolerance(args.tolerance)
    for name in ("speed", "torque", "unbalance"):
        value = getattr(args, name)
        if value is not None and not math.isfinite(value):
            raise InputError(f"--{name} must be a finite number, got {value!r}")
    if args.speed is not None and not 0 < args.speed <= limits.MAX_SPEED:
        raise InputError(f"--speed {args.speed!r} rad/s out of range: must be in "
                         f"(0, {limits.MAX_SPEED:g}] rad/s")  # fmt: skip
    scale = getattr(args, "unbalance_scale", None)
    if scale is not None:
        if not (math.isfinite(scale) and scale >= 0):
            raise InputError(f"--unbalance-scale {scale!r} out of range: must be >= 0")
        if args.system is None or not str(args.system).endswith(".toml"):
            raise InputError(
                "--unbalance-scale is for a system file FILE.toml (its wheels' unbalances); "
                "the paper's system and SSPs take --unbalance (m)"
            )
    if args.unbalance is not None:  # at the run's speed once known (the SSP's, the model's)
        limits.check_unbalance(args.unbalance, args.speed or 0.0)
    if getattr(args, "speed_profile", None) is not None:
        from cosim.physics.drive import speed_profile

        if args.speed is not None:
            raise InputError(
                "--speed and --speed-profile: give one (the profile's speed at t = 0 is the "
                "run's operating point)"
            )
        args.profile = speed_profile(args.speed_profile)
        top = args.profile.top
        if args.unbalance is not None:
            limits.check_unbalance(args.unbalance, top)
    else:
        args.profile = None
    limits.output_folder(args.out)


def run(args: argparse.Namespace) -> int:
    from cosim.errors import RunFailed

    check_arguments(args)
    try:
        summary, params = _simulate(args)
    except RunFailed as err:
        if args.json:  # the failed run's summary too (status, reason); exit 2 follows
            _print_json(err.summary)
        raise
    if args.plot and params is None and str(args.system).endswith(".toml"):
        from cosim.analysis.system_plots import plot_system_run
        from cosim.analysis.waterfall import system_waterfalls
        from cosim.physics.system import load_system

        system = load_system(args.system)
        plot_system_run(args.out, system, 4 * 32)
        system_waterfalls(args.out, system)  # a run-up's (drive_speed varies), else none
    elif args.plot and _is_system_ssp(args.system):
        from cosim.analysis.system_plots import plot_system_run
        from cosim.analysis.waterfall import system_waterfalls
        from cosim.io.ssp import load_system as load_ssp
        from cosim.system_cosim import _structure_component, system_of

        spec = load_ssp(args.system)
        system = system_of(spec, _structure_component(spec))[1]
        plot_system_run(args.out, system, 4 * 32)
        system_waterfalls(args.out, system)
    elif args.plot:
        from cosim.analysis.run_plots import plot_run
        from cosim.analysis.waterfall import paper_waterfalls

        plot_run(args.out, params)
        paper_waterfalls(args.out, params)
    if args.json:
        _print_json(summary)
    else:
        r = summary["dynamic_factor"]
        eps = max(e for e in summary["eps_max"] if e is not None) if any(
            e is not None for e in summary["eps_max"]) else float("nan")  # fmt: skip
        print(
            f"{summary['engine']} / {summary['bearing']}: {summary['steps']} steps in "
            f"{summary['wall_time_s']:.2f} s, R = {r:.4f}, "
            f"eps_max = {eps:.4f}, coupling iterations/step "
            f"{summary['coupling_iterations_mean']:.2f}; results in {args.out}"
        )
    return 0


def _print_json(summary: dict) -> None:
    json.dump(summary, sys.stdout, indent=2)
    print()


def _overrides(args: argparse.Namespace) -> dict:
    return {
        k: v
        for k, v in (("speed", args.speed), ("torque", args.torque), ("unbalance", args.unbalance))
        if v is not None
    }


def _simulate(args: argparse.Namespace):
    """(summary, SystemParameters: the run's, or None for a co-simulation without --plot)."""
    from dataclasses import replace

    from cosim import cosimulation, monolithic
    from cosim.errors import InputError
    from cosim.physics.structure import SystemParameters

    overrides = _overrides(args)
    if args.system is not None and str(args.system).endswith(".toml"):
        return _simulate_file(args, overrides), None
    if args.engine == "monolithic" and _is_system_ssp(args.system):
        return _simulate_system_ssp_monolithic(args, overrides), None
    if args.engine == "cosim" and _is_system_ssp(args.system):
        from cosim.errors import InputError
        from cosim.system_cosim import simulate_system_ssp

        if args.bearing is not None or "unbalance" in overrides:
            raise InputError(
                f"{args.system}: a system file's SSP runs its own bearing FMUs and wheel "
                "unbalances: --bearing and --unbalance do not apply (cosim run FILE.toml "
                "--bearing ... swaps the file's film bearings and builds that SSP)"
            )
        summary = simulate_system_ssp(
            args.system, args.out, coupling=args.coupling, periods=args.periods,
            tolerance=args.tolerance, speed_profile=args.profile, **overrides,
        )  # fmt: skip
        return summary, None
    if args.engine == "cosim":
        summary = cosimulation.simulate(
            args.system, args.out, coupling=args.coupling, periods=args.periods,
            bearing=args.bearing, tolerance=args.tolerance, speed_profile=args.profile,
            **overrides,
        )  # fmt: skip
        if args.plot:  # plots on the system's own structure parameters (clearances, speed)
            film = summary.get("film_model")
            params = cosimulation.structure_parameters(
                Path(summary["system"]), film if film in ("short", "finite") else None
            )
            params = replace(params, **overrides)
        else:
            params = None
        for mismatch in summary.get("bearing_parameter_mismatch", []):
            print(
                f"cosim run: note: {mismatch} (the bearing FMU's film uses its own; the "
                "structure's static state and scales use the structure's)",
                file=sys.stderr,
            )
    else:
        if args.system is not None:
            params, bearing = cosimulation.monolithic_setup(args.system, args.bearing)
        else:
            params, bearing = SystemParameters(), args.bearing or "nonlinear"
            if bearing in cosimulation.COSIM_ONLY:
                raise InputError(
                    f"--bearing {bearing}: the monolithic engine has no {bearing}-element "
                    "bearing model (its bearings are oil films): use --engine cosim"
                )
        params = replace(params, **overrides)
        from cosim.limits import check_unbalance

        profile = args.profile
        check_unbalance(params.unbalance, params.speed if profile is None else profile.top)
        summary = monolithic.simulate(
            params, args.out, bearing=bearing, periods=args.periods, speed_profile=profile
        )
    if args.profile is not None and params is not None:  # set up at the profile's start
        params = replace(params, speed=args.profile.start)
    return summary, params


def _simulate_system_ssp_monolithic(args: argparse.Namespace, overrides: dict) -> dict:
    """The monolithic run of a system file's SSP: the file its structure FMU carries, with
    the structure's SSP parameters (as for the paper's SSP, the bearing FMUs' own
    parameters do not enter the monolithic engine)."""
    from cosim import monolithic
    from cosim.errors import InputError
    from cosim.fmi.system_file import SYSTEM_PARAMETERS, with_parameters
    from cosim.io.ssp import load_system as load_ssp
    from cosim.system_cosim import _structure_component, system_of

    if args.bearing is not None or "unbalance" in overrides:
        raise InputError(
            f"{args.system}: a system file's SSP runs the bearings and wheel unbalances of its "
            "file: --bearing and --unbalance do not apply (cosim run FILE.toml --bearing ... "
            "swaps the file's film bearings)"
        )
    spec = load_ssp(args.system)
    name = _structure_component(spec)
    _, system = system_of(spec, name)
    known = {p for p, *_ in SYSTEM_PARAMETERS}
    values = {k: v for k, v in spec.components[name].parameters.items() if k in known}
    return monolithic.simulate_system(
        with_parameters(system, values), args.out, periods=args.periods, overrides=overrides
    )


def _is_system_ssp(system) -> bool:
    """Whether ``system`` is the SSP of a system file (a SystemStructure component)."""
    if system is None or not str(system).endswith(".ssp") or not Path(system).is_file():
        return False
    import zipfile

    try:
        with zipfile.ZipFile(system) as zf:
            return "resources/SystemStructure.fmu" in zf.namelist()
    except zipfile.BadZipFile:
        return False


def _simulate_file(args: argparse.Namespace, overrides: dict) -> dict:
    """A run of a system file (issue 19), monolithic or through its FMUs; ``--bearing``
    swaps every film bearing's model in both (:mod:`cosim.system_runs`)."""
    from cosim.errors import InputError
    from cosim.system_runs import SWAPS, read_data, simulate_file, spring_bearings

    if "unbalance" in overrides:
        raise InputError("--unbalance: a system file gives each wheel's unbalance (kg m)")
    if args.bearing is not None:
        if args.bearing not in SWAPS:
            raise InputError(
                f"--bearing {args.bearing}: a system file's bearings swap to "
                f"{', '.join(SWAPS)} (the rolling-element swap is the paper SSP's only)"
            )
        springs = spring_bearings(read_data(args.system))
        if springs:
            print(
                f"cosim run: note: --bearing {args.bearing} swaps the film bearings; the "
                f"spring bearings {', '.join(springs)} keep their K and C",
                file=sys.stderr,
            )
    return simulate_file(
        args.system, args.out, engine=args.engine, bearing=args.bearing, periods=args.periods,
        coupling=args.coupling, tolerance=args.tolerance,
        unbalance_scale=1.0 if args.unbalance_scale is None else args.unbalance_scale,
        speed_profile=getattr(args, "profile", None), **overrides,
    )  # fmt: skip
