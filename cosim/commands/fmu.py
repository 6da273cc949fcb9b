"""`cosim fmu build [--out DIR]`: build the hydropneumatic FMU (FMI 2.0 co-simulation)."""
from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the `fmu` command group."""
    fmu = subparsers.add_parser("fmu", help="build or inspect FMUs")
    sub = fmu.add_subparsers(dest="fmu_command", required=True)
    build = sub.add_parser("build", help="build hydropneumatic.fmu from the Python physics")
    build.add_argument("--out", type=Path, default=Path("build"),
                       help="output folder (default: ./build); writes DIR/hydropneumatic.fmu")
    build.set_defaults(func=_build)


def _build(args: argparse.Namespace) -> int:
    from fmus.build import build_fmu

    path = build_fmu(args.out)
    print(path)
    return 0
