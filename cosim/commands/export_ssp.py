"""`cosim export-ssp SCENARIO [--out FILE.ssp] [--force]`: the scenario's system as SSP 1.0 for other FMI
masters (cosim.fmi.ssp): one component per unit, every start value and start-time event.

An existing FILE.ssp is not replaced unless --force (exit 2 otherwise). Exit codes: 0
written, 2 bad input (the scenario, what SSP cannot carry, an existing --out), 1 a
chassis FMU that could not be built.
"""
from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the `export-ssp` command."""
    p = subparsers.add_parser("export-ssp", help="export the scenario's system structure (every unit's FMU, "
                              "connections, start values) as an SSP archive")
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--out", type=Path, default=None, help="the .ssp to write (default: SCENARIO stem + .ssp)")
    p.add_argument("--force", action="store_true", help="replace --out if it exists")
    p.set_defaults(func=_export)


def _export(args: argparse.Namespace) -> int:
    from cosim.fmi.ssp import export_ssp
    from cosim.scenario import load_scenario

    sc = load_scenario(args.scenario)
    out = args.out if args.out is not None else Path(args.scenario.with_suffix(".ssp").name)
    done = export_ssp(sc, Path(out), force=args.force)
    print(f"{done.path}\n  run it with a communication step of {done.macro_step_s:g} s from "
          f"{done.start_time_s:g} s to {done.end_time_s:g} s ({len(done.connections)} connections)")
    return 0
