"""`cosim check SCENARIO [--set KEY=VALUE ...]`: validate a scenario completely without running it.

Loads the file (bounded YAML, the schema, the sections against each other), builds every
unit (FMU files and their binaries, mappings, parameters, capabilities; nothing is
instantiated or stepped) and checks every reference into their variables: connections,
events, held inputs, every input accounted for, recorded outputs. Prints a one-screen
summary of the system it would run. Exit 0 valid, 2 with every problem and its line.
"""
from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `check` sub-command."""
    p = subparsers.add_parser("check", help="validate a scenario (schema, units, references) without running it",
                              description=__doc__.splitlines()[0])
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value by dotted path (VALUE is YAML); repeatable")
    p.set_defaults(func=_check)


def _check(args: argparse.Namespace) -> int:
    from cosim.errors import BadInput
    from cosim.scenario import assemble, compress_names, load_scenario, parse_value

    sc = load_scenario(args.scenario)
    over = {}
    for item in args.set:
        key, eq, text = item.partition("=")
        if not eq or not key.strip():
            raise BadInput(f"--set {item!r}: write KEY=VALUE, e.g. master.end_time_s=5")
        over[key.strip()] = parse_value(text, f"--set {item!r}")
    if over:
        sc = sc.with_overrides(over)
    asm = assemble(sc)
    try:
        res = asm.resolved
        units = ", ".join(f"{n} ({u.spec.type})" for n, u in zip(asm.units, sc.unit_instances()))
        lines = [f"{args.scenario}: ok",
                 f"  units: {units}",
                 f"  connections: {len(res.connections)}; events: {len(res.events)}; held: "
                 f"{', '.join(compress_names(res.held)) or 'none'}",
                 f"  recorded: {len(res.recorded)} columns; {sc.master.n_steps} macro steps of "
                 f"{sc.master.macro_step_s:g} s ({sc.master.algorithm.type})"]
        if asm.substeps:
            lines.append("  sub-steps: " + ", ".join(f"{k} x{v}" for k, v in asm.substeps.items()))
        print("\n".join(lines))
    finally:
        asm.terminate()
    return 0
