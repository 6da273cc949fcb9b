"""`cosim sensitivity STUDY.yaml [--out DIR] [--scheduler ADDRESS] [--resume] [--stage NAME] [--dry-run]`.

Global sensitivity of the ride results (and the paper's statements) to the parameters
and ranges of a study file (cosim.sensitivity.spec), on dask.distributed like `cosim
sweep`: Morris screening, Sobol' indices on the parameters that matter, and the paper
configuration fit, as the file's stages say. Writes DIR/report.md and per stage
DIR/<stage>/ (ranked tables, indices CSV/JSON, plots; the fit: fit.md, the paper
scenarios). Exit 0 when every case ran, 1 when some failed (their outputs are NaN; the
rest is analysed), 2 for a bad study file, arguments or a changed study on --resume.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from cosim.commands.options import load_runner, parse_sets
from cosim.errors import BadInput

__all__ = ["register", "run"]

DEFAULT_RUNNER = "cosim.sensitivity.runner:run_sensitivity_case"


def register(subparsers: Any) -> None:
    """Add the `sensitivity` sub-command."""
    p = subparsers.add_parser("sensitivity", help="global sensitivity study and paper-configuration fit (SALib, dask)",
                              description=__doc__.splitlines()[0])
    p.add_argument("study", type=Path, help="study file (YAML), see scenarios/sensitivity/")
    p.add_argument("--out", type=Path, default=None,
                   help="result folder (default: runs/sensitivity/<study file stem>)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="existing Dask scheduler, e.g. tcp://host:8786 (its workers are used as they are)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--resume", action="store_true", help="continue the study in --out (finished cases are kept)")
    p.add_argument("--stage", default=None, metavar="NAME", help="run the stages up to and including NAME")
    p.add_argument("--only", default=None, metavar="NAME[,NAME]",
                   help="run only these stages (comma list; e.g. a fit after the screening, without the stages between)")
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", dest="overrides",
                   help="set a dotted scenario path on every case (YAML value), e.g. master.end_time_s=6; repeatable "
                        "(part of the study: pass the same on --resume)")
    p.add_argument("--ranges", action="store_true", help="print the parameters' ranges as a markdown table, run nothing")
    p.add_argument("--dry-run", action="store_true", help="validate everything, print the plan, run nothing")
    p.add_argument("--runner", default=DEFAULT_RUNNER, metavar="MODULE:FUNCTION",
                   help="case runner (data, out_dir) -> summary dict; default: the co-simulation")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the study named by ``args``; return the exit code."""
    from cosim.sensitivity import Study, load_spec, plan, run_study

    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers {args.workers}: need at least 1")
    runner = load_runner(args.runner)
    only = [n.strip() for n in args.only.split(",") if n.strip()] if args.only else None
    if args.only is not None and not only:
        raise BadInput(f"--only {args.only!r}: name one or more stages, comma-separated")
    spec = load_spec(args.study)
    extra = parse_sets(args.overrides)
    if extra:
        owned = {p for par in spec.parameters.values() for p in par.set_paths()}
        clash = sorted(set(extra) & owned)
        if clash:
            raise BadInput(f"--set {clash}: these paths are varied by {args.study}'s parameters")
        spec = spec.model_copy(update={"set": {**spec.set, **extra}})
    kwargs: dict[str, Any] = {}
    if args.runner == DEFAULT_RUNNER:
        from cosim.sweep.runner import prepare_cases, scenario_known_keys

        kwargs = {"known_keys": scenario_known_keys, "prepare": prepare_cases}
    study = Study(spec, args.study, runner_name=args.runner, **kwargs)
    out = args.out or Path("runs") / "sensitivity" / args.study.stem
    if args.ranges:
        print("\n".join(study.ranges_markdown()))
        return 0
    if args.dry_run:
        rows = plan(study, until=args.stage, unique=True, only=only)
        for r in rows:
            uniq = (f"; {r['unique_cases']} unique (" + ", ".join(f"{t}: {n}" for t, n in r["by_track"].items())
                    + ")") if "unique_cases" in r else ""
            if "by_track_at_most" in r:
                uniq = " (" + ", ".join(f"{t}: {n}" for t, n in r["by_track_at_most"].items()) + ")"
            print(f"{r['stage']} ({r['type']}): {r['points']} points x {r['probes_per_point']} runs "
                  f"= at most {r['cases_at_most']} cases{uniq}")
        print(f"total: at most {sum(r['cases_at_most'] for r in rows)} cases (a run shared by stages counts in each)")
        return 0
    outcome = run_study(study, out, runner=runner, scheduler=args.scheduler, workers=args.workers,
                        resume=args.resume, until=args.stage, progress=not args.no_progress, only=only)
    for f in outcome.failed:
        print(f"cosim sensitivity: failed: {f}", file=sys.stderr)
    print(f"cosim sensitivity: stages {', '.join(outcome.stages)}: {outcome.ran} case(s) run, "
          f"{outcome.skipped} already done, {len(outcome.failed)} failed, {outcome.wall_time_s:.1f} s; "
          f"report in {out / 'report.md'}", file=sys.stderr)
    return 1 if outcome.failed else 0
