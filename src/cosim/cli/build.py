"""``cosim build``: build the four FMUs (structure, short, linear and finite bearing) into
build/fmus."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``cosim build [--out DIR] [--no-validate]``."""
    from cosim.fmi.build import add_arguments

    p = sub.add_parser(
        "build",
        help="build the FMUs (GearShaftStructure, ShortJournalBearing, LinearJournalBearing, "
        "FiniteJournalBearing)",
        description="Build the four FMI 2.0 co-simulation FMUs (GearShaftStructure, "
        "ShortJournalBearing, LinearJournalBearing, FiniteJournalBearing) with pythonfmu, each "
        "bundling the cosim package, fix their modelDescription.xml (units, output "
        "dependencies, InitialUnknowns), patch their linux64 wrapper against pythonfmu 0.7's "
        "crash at exit and check them with fmpy validate. The SSP archives of the paper's "
        "system are packed by 'python -m cosim.io.ssp_pack' (or 'make fmus').",
    )
    add_arguments(p)
    p.add_argument(
        "--composite",
        type=Path,
        nargs="?",
        const=True,
        metavar="SYSTEM.ssp",
        help="instead, build one FMU GearTransmission.fmu in --out holding the whole SSP system "
        "(its FMUs and parameter values) and running the cosim master in each doStep; prints "
        "its path. SYSTEM may be a system file FILE.toml (or give --composite --system "
        "FILE.toml): its SSP is built first, into a temporary folder",
    )
    p.add_argument(
        "--system",
        type=Path,
        default=None,
        help="a system file FILE.toml: write OUT/<name>.ssp instead (its SystemStructure FMU "
        "carrying the file, one bearing FMU per film bearing, connections, .ssv parameters; "
        "docs/guide/system-fmus.md); the path is printed",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build all FMUs (or, with --composite, the composite FMU); returns the exit status."""
    from cosim.fmi.build import run as build_run

    composite, system = args.composite, getattr(args, "system", None)
    if composite is True:  # a bare --composite: of --system FILE.toml
        if system is None:
            from cosim.errors import InputError

            raise InputError(
                "cosim build --composite: give the system, --composite SYSTEM.ssp, "
                "--composite FILE.toml or --composite --system FILE.toml"
            )
        composite, system = system, None
    if composite is not None and system is not None:
        from cosim.errors import InputError

        raise InputError(
            "cosim build: give --composite SYSTEM.ssp (or FILE.toml) or --system FILE.toml, "
            "not both (--composite --system FILE.toml builds the composite of the file)"
        )
    if composite is not None:
        from cosim.fmi.composite_build import build_composite

        built = build_composite(composite, args.out, validate=not args.no_validate)
        print(built.path)
        return 0

    if getattr(args, "system", None) is not None:
        from cosim.fmi.system_build import build_system

        print(build_system(args.system, args.out, validate=not args.no_validate))
        return 0
    return build_run(args)
