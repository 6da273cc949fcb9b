"""`cosim fmu build [--out DIR] [--example NAME]`: build the hydropneumatic FMU (FMI 2.0
co-simulation), or an example vendor FMU from its C source (fmus.examples, needs gcc);
`cosim fmu inspect FILE.fmu`: capabilities, variables, suggested mapping (cosim.fmi.inspect)."""
from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the `fmu` command group."""
    fmu = subparsers.add_parser("fmu", help="build or inspect FMUs")
    sub = fmu.add_subparsers(dest="fmu_command", required=True)
    from fmus.examples import EXAMPLES

    build = sub.add_parser("build", help="build hydropneumatic.fmu from the Python physics (or an example vendor FMU)")
    build.add_argument("--out", type=Path, default=Path("build"),
                       help="output folder (default: ./build); writes DIR/hydropneumatic.fmu (or the example's file)")
    build.add_argument("--example", choices=sorted(EXAMPLES),
                       help="build this example vendor FMU from C instead (one-strut: DIR/one_strut.fmu, "
                            "the FMU of scenarios/per-cylinder.yaml; needs gcc)")
    build.set_defaults(func=_build)
    inspect = sub.add_parser("inspect", help="FMI version, capabilities, variables and a suggested mapping "
                             "onto the chassis ports (YAML for a scenario)")
    inspect.add_argument("fmu", type=Path, help="the .fmu file")
    inspect.set_defaults(func=_inspect)


def _build(args: argparse.Namespace) -> int:
    from cosim.errors import RunFailed
    from fmus.build import FMUBuildError, build_fmu
    from fmus.examples import build_example

    try:
        path = build_example(args.example, args.out) if args.example else build_fmu(args.out)
    except FMUBuildError as exc:
        raise RunFailed(str(exc)) from None
    print(path)
    return 0


def _inspect(args: argparse.Namespace) -> int:
    from cosim.fmi.inspect import inspect_fmu, render_report

    print(render_report(inspect_fmu(args.fmu)), end="")
    return 0
