"""`cosim export-ssp SCENARIO --out FILE.ssp`: the scenario's system as SSP 1.0 for other FMI masters (cosim.fmi.ssp)."""
from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the `export-ssp` command."""
    p = subparsers.add_parser("export-ssp", help="export the scenario's system structure (hydraulic FMU, chassis "
                              "FMU, connections, start values) as an SSP archive")
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--out", type=Path, default=None, help="the .ssp to write (default: SCENARIO stem + .ssp)")
    p.set_defaults(func=_export)


def _export(args: argparse.Namespace) -> int:
    from cosim.scenario import load_scenario
    from cosim.fmi.ssp import export_ssp

    sc = load_scenario(args.scenario)
    out = args.out if args.out is not None else args.scenario.with_suffix(".ssp").name
    done = export_ssp(sc, Path(out))
    print(f"{done.path}\n  run it with a communication step of {done.macro_step_s:g} s from "
          f"{done.start_time_s:g} s to {done.end_time_s:g} s ({len(done.connections)} connections)")
    return 0
