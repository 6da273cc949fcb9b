"""`cosim compare [--results DIR] [--out docs/paper-comparison.md] [--notes FILE]`.

Generates the comparison with the paper (cosim.paper_comparison) from the results of
the three shipped sweeps: DIR/pipe-diameter, DIR/pipe-length, DIR/gas-chamber-length
(each written by `cosim sweep scenarios/sweeps/<name>.yaml --out DIR/<name>`), or the
folders given one by one. --notes: a YAML file of statement key -> explanation (why we
disagree, which run shows it), merged into the document. --slack: the chamber sweep on
the chain track, judged for the slack-track statement (breakdown_110). --fit-set: a
configuration's fit set (docs/paper-fit-set.yaml): its statements are scored apart from
the held-out rest.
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
    checks = {}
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
