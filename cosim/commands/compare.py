"""`cosim compare [--results DIR] [--out docs/paper-comparison.md] [--notes FILE]`.

Generates the comparison with the paper (cosim.paper_comparison) from the results of
the three shipped sweeps: DIR/pipe-diameter, DIR/pipe-length, DIR/gas-chamber-length
(each written by `cosim sweep scenarios/sweeps/<name>.yaml --out DIR/<name>`), or the
folders given one by one. --notes: a YAML file of statement key -> explanation (why we
disagree, which run shows it), merged into the document. --slack: the chamber sweep on
the chain track, judged for the slack-track statement (breakdown_110). --fit-set: a
configuration's fit set (docs/paper-fit-set.yaml): its statements are scored apart from
the held-out rest.

`cosim compare --run PLAN.yaml [--results DIR] [--resume]` runs the plan's sweeps first
(cosim.sweep.plan: the three paper sweeps, the slack run and the checks, all at once on one
dask cluster, each into DIR/<sweep stem>, checks into DIR/checks/<stem>), then writes the
document from them, with the plan's notes and checks:
`cosim compare --run scenarios/sweeps/paper-comparison.yaml` regenerates
docs/paper-comparison.md.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import yaml

from cosim.errors import BadInput

__all__ = ["register", "run", "load_fit_set"]

SWEEP_NAMES = {"diameter": "pipe-diameter", "length": "pipe-length", "chamber": "gas-chamber-length"}


def register(subparsers: Any) -> None:
    """Add the `compare` sub-command."""
    p = subparsers.add_parser("compare", help="generate docs/paper-comparison.md from sweep results",
                              description=__doc__.splitlines()[0])
    p.add_argument("--results", type=Path, default=Path("runs/sweeps"),
                   help="folder holding pipe-diameter/, pipe-length/, gas-chamber-length/ (default: runs/sweeps)")
    for key, name in SWEEP_NAMES.items():
        p.add_argument(f"--{key}", type=Path, default=None, help=f"the {name} sweep's folder (default: RESULTS/{name})")
    p.add_argument("--slack", type=Path, default=None,
                   help="the gas-chamber-length sweep on the chain track (slack-track statement)")
    p.add_argument("--fit-set", type=Path, default=None, metavar="FILE",
                   help="YAML with 'statements': the keys a configuration was fitted to (scored apart)")
    p.add_argument("--title", default=None, help="the document's heading")
    p.add_argument("--out", type=Path, default=Path("docs/paper-comparison.md"), help="markdown file to write")
    p.add_argument("--figures", type=Path, default=None, help="figure folder (default: next to --out, its stem)")
    p.add_argument("--notes", type=Path, default=None, help="YAML: statement key -> explanation; 'preamble' key too")
    p.add_argument("--check", action="append", default=[], metavar="TITLE=DIR",
                   help="a check sweep's folder shown as a table (runs that show why we disagree); repeatable")
    p.add_argument("--run", type=Path, default=None, metavar="PLAN",
                   help="run the comparison plan's sweeps first (YAML: sweeps, checks, notes; e.g. "
                        "scenarios/sweeps/paper-comparison.yaml), into --results")
    p.add_argument("--resume", action="store_true", help="with --run: skip the cases already done")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="with --run: an existing Dask scheduler")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="with --run: worker processes of the local cluster (default: one per core)")
    p.add_argument("--no-progress", action="store_true", help="with --run: no per-sweep report")
    p.set_defaults(func=run)


def load_fit_set(path: Path) -> list[str]:
    """The statement keys of a fit-set file (YAML: statements: [key, ...], reasons: {key: text})."""
    from cosim.paper_statements import statement_keys

    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise BadInput(f"--fit-set {path}: {exc}") from None
    keys = data.get("statements") if isinstance(data, dict) else None
    if not isinstance(keys, list) or not keys:
        raise BadInput(f"--fit-set {path}: a mapping with 'statements': a list of statement keys")
    unknown = sorted(set(map(str, keys)) - set(statement_keys()))
    if unknown:
        raise BadInput(f"--fit-set {path}: unknown statement keys {unknown}; valid: {', '.join(statement_keys())}")
    return [str(k) for k in keys]


def run(args: argparse.Namespace) -> int:
    """Write the document; return 0 (1 if no sweep had results)."""
    from cosim.paper_comparison import generate

    plan_checks: dict[str, Path] = {}
    if args.run is not None:
        dirs, plan_checks, plan_files = _run_plan(args)
        if args.notes is None:
            args.notes = plan_files.get("notes")
        if args.fit_set is None:
            args.fit_set = plan_files.get("fit_set")
    elif args.resume or args.scheduler or args.workers is not None:
        raise BadInput("--resume, --scheduler and --workers go with --run PLAN")
    else:
        dirs = {k: getattr(args, k) or args.results / name for k, name in SWEEP_NAMES.items()}
    if args.slack is not None:
        dirs["slack"] = args.slack
    fit_set = load_fit_set(args.fit_set) if args.fit_set is not None else None
    notes: dict[str, str] = {}
    if args.notes is not None:
        try:
            loaded = yaml.safe_load(args.notes.read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise BadInput(f"--notes {args.notes}: {exc}") from None
        if not isinstance(loaded, dict):
            raise BadInput(f"--notes {args.notes}: a mapping of statement key -> text")
        notes = {str(k): str(v).strip() for k, v in loaded.items()}
    preamble = notes.pop("preamble", "")
    checks = dict(plan_checks)
    for item in args.check:
        title, eq, folder = item.rpartition("=")  # titles may hold '=', folders rarely do
        if not eq or not title.strip() or not folder.strip():
            raise BadInput(f"--check {item!r}: write TITLE=DIR")
        checks[title.strip()] = Path(folder.strip())
    from cosim.sweep.results import git_provenance

    code = git_provenance()
    sources = {"document": f"generated at {code}"} if code else {}
    for key, folder in dirs.items():
        prov = Path(folder) / "provenance.txt"
        if prov.exists():
            sources[f"{key} code"] = prov.read_text().strip()
    for title, folder in checks.items():
        prov = Path(folder) / "provenance.txt"
        if prov.exists():
            sources[f"check '{title}' code"] = prov.read_text().strip()
    sources = sources or None
    path, verdicts = generate(dirs, out_md=args.out, fig_dir=args.figures, notes=notes, preamble=preamble,
                              checks=checks, sources=sources, fit_set=fit_set, title=args.title)
    unused = sorted(set(notes) - {v.key for v in verdicts})
    if unused:
        print(f"cosim compare: notes for no statement (keys: {', '.join(unused)}); valid keys: "
              f"{', '.join(v.key for v in verdicts)}", file=sys.stderr)
    with_data = [v for v in verdicts if v.agrees is not None]
    print(f"cosim compare: {sum(v.agrees is True for v in with_data)} of {len(with_data)} statements with data "
          f"agree; wrote {path}", file=sys.stderr)
    return 0 if with_data else 1


def _run_plan(args: argparse.Namespace) -> tuple[dict[str, Path], dict[str, Path], dict[str, Path]]:
    """Run the plan's sweeps (module docstring); (statement sweep folders, check title ->
    folder, the plan's notes and fit-set files by key)."""
    from cosim.commands.options import load_runner, writable_folder
    from cosim.commands.sweep import DEFAULT_RUNNER
    from cosim.sweep.plan import load_plan, plan_folders, run_plan

    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers {args.workers}: need at least 1")
    given = [k for k in SWEEP_NAMES if getattr(args, k) is not None] + (["slack"] if args.slack else [])
    if given or args.check:
        raise BadInput(f"--run takes the sweeps and checks from the plan; drop {', '.join('--' + k for k in given) or '--check'}")
    _plan, files = load_plan(args.run)
    fit_set = args.fit_set or files.get("fit_set")
    if fit_set is not None:
        load_fit_set(fit_set)  # a bad fit-set file is refused before the sweeps run, not after
    folders = plan_folders(files, args.results)
    for folder in folders.values():
        writable_folder(folder, flag="--results")
    try:
        outcomes = run_plan(files, folders, runner=load_runner(DEFAULT_RUNNER), scheduler=args.scheduler,
                            workers=args.workers, resume=args.resume, progress=not args.no_progress)
    except KeyboardInterrupt:
        print("cosim compare --run: interrupted; the cases done are kept in each sweep's folder; continue with "
              "--resume", file=sys.stderr)
        raise
    failed = {k: o.failed for k, o in outcomes.items() if o.failed}
    for k, rows in failed.items():
        for r in rows:
            print(f"cosim compare --run: {k}: {r['case']}: {r['status']}", file=sys.stderr)
    dirs = {k: folders[k] for k in ("diameter", "length", "chamber", "slack") if k in folders}
    checks = {k[len("check:"):]: f for k, f in folders.items() if k.startswith("check:")}
    return dirs, checks, {k: files[k] for k in ("notes", "fit_set") if k in files}
