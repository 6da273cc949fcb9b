"""`cosim steps SCENARIO --macro-steps ... --algorithms ...`: the step-size study.

For each algorithm, extrapolation and macro step: error against a reference run
(default: the smallest step with iterative) as normalised RMS of bounce and pitch
acceleration, EF deviation, energy residual, wall time, ok/diverged. Writes steps.csv,
steps.md, reference.json, error_vs_step.png and error_vs_cost.png into DIR (default:
runs/<scenario>-steps; a non-empty DIR gets a new subfolder, named on stderr).
Exit codes: 0 ok (diverged cases are results, not failures), 2 bad input, 1 the
reference run failed.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.errors import BadInput

__all__ = ["register", "parse_floats", "parse_reference"]


def parse_floats(text: str, what: str) -> list[float]:
    """'1e-4,5e-4,1e-3' -> floats; BadInput naming the option otherwise."""
    out = []
    for part in text.split(","):
        part = part.strip()
        try:
            v = float(part)
        except ValueError:
            raise BadInput(f"{what}: {part!r} is not a number (give e.g. 1e-4,1e-3,1e-2)") from None
        if not v > 0 or v != v or v == float("inf"):
            raise BadInput(f"{what}: {part} must be a positive number of seconds")
        out.append(v)
    return out


def parse_reference(text: str | None, default_ex: str) -> tuple[str, str, float | None] | None:
    """'iterative/linear@1e-4' -> ('iterative', 'linear', 1e-4); parts after the name optional."""
    if text is None:
        return None
    step = None
    if "@" in text:
        text, s = text.split("@", 1)
        step = parse_floats(s, "--reference step")[0]
    alg, _, ex = text.partition("/")
    return alg.strip(), (ex.strip() or default_ex), step


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `steps` sub-command."""
    p = subparsers.add_parser("steps", help="step-size study of the master algorithms",
                              description=__doc__.splitlines()[0])
    p.add_argument("scenario", type=Path)
    p.add_argument("--macro-steps", required=True, help="comma-separated macro steps (s), e.g. 1e-4,1e-3,1e-2")
    p.add_argument("--algorithms", default="jacobi,gauss-seidel,iterative,linear-implicit",
                   help="comma-separated: jacobi, gauss-seidel, iterative, linear-implicit")
    p.add_argument("--extrapolations", default="constant", help="comma-separated: constant, linear, quadratic")
    p.add_argument("--reference", default=None,
                   help="ALGORITHM[/EXTRAPOLATION][@STEP] (default: iterative, first extrapolation, smallest step)")
    p.add_argument("--end-time", type=float, default=None, help="override the scenario's end_time_s (s)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value by dotted path (VALUE is YAML); repeatable")
    p.add_argument("--target-error", type=float, default=0.1,
                   help="error level for the 'largest step within' table (default 0.1)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: runs/<scenario>-steps)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from cosim.scenario import load_scenario
    from cosim.run import choose_out_dir
    from cosim.step_study import run_study, write_study

    steps = parse_floats(args.macro_steps, "--macro-steps")
    algs = [a.strip() for a in args.algorithms.split(",") if a.strip()]
    exts = [e.strip() for e in args.extrapolations.split(",") if e.strip()]
    if not algs or not exts:
        raise BadInput("--algorithms and --extrapolations need at least one name each")
    from cosim.commands.options import writable_folder
    from cosim.commands.run import apply_sets

    scenario = apply_sets(load_scenario(args.scenario), args.set)
    if args.end_time is not None:
        scenario = scenario.with_overrides({"master.end_time_s": args.end_time})
    ref = parse_reference(args.reference, exts[0])
    if ref is not None and ref[2] is None:
        ref = (ref[0], ref[1], min(steps))
    default = Path("runs") / f"{scenario.display_name}-steps"
    out, note = choose_out_dir(writable_folder(args.out or default), default=default)  # before the study, not after
    if note:
        print(f"cosim steps: {note}", file=sys.stderr)

    def show(row: dict) -> None:
        err = row["error"]
        print(f"  {row['algorithm']:>12} {row['extrapolation']:>9} h={row['macro_step_s']:<8g} "
              f"error={'n/a' if err != err else format(err, '.3g'):>8} wall={row['wall_time_s']:.3g} s "
              f"{row['status']}", file=sys.stderr)

    result = run_study(scenario, macro_steps=steps, algorithms=algs, extrapolations=exts, reference=ref,
                       progress=not args.no_progress, on_row=show)
    files = write_study(result, out, target_error=args.target_error)
    print(files["markdown"].read_text())
    print(f"wrote {', '.join(str(p) for p in files.values())}")
    return 0
