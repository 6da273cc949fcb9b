"""`cosim diagnose DATASET [--json FILE] [--report DIR] [--force]`: measured rig data vs the model.

Loads and checks a bench data set (exit 2 with file and row on bad data), calibrates the
paper's single-cylinder model, fits each candidate extension, names the cause (or
`none`) by held-out error and an autocorrelation-aware information criterion, and gives
95 % intervals of the named model's parameters (see the report for what they mean).
Output paths are checked before the computation: an existing --json file or a non-empty
--report folder is refused (exit 2) unless --force is given; input files are never
overwritten.
"""
from __future__ import annotations

import sys

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the `diagnose` sub-command."""
    p = subparsers.add_parser("diagnose", help="hold the single-cylinder model against measured rig data",
                              description=__doc__.split("\n\n", 1)[1].replace("\n", " "))
    p.add_argument("dataset", help="data set folder (experiment.yaml + run CSVs)")
    p.add_argument("--json", dest="json_file", default=None,
                   help="write the diagnosis as JSON to FILE (its folder must exist; an existing FILE needs --force)")
    p.add_argument("--report", dest="report_dir", default=None,
                   help="write plots and report.md into DIR (its parent must exist; a non-empty DIR needs --force)")
    p.add_argument("--force", action="store_true", help="replace an existing --json file / write into a non-empty --report folder")
    p.add_argument("--jobs", type=int, default=1, choices=range(1, 9), metavar="N",
                   help="processes for the candidate fits, 1-8 (default 1; the result is the same)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the diagnosis; prints the cause and the gain on stdout."""

    from cosim.diagnose.dataset import load_dataset
    from cosim.diagnose.engine import diagnose
    from cosim.diagnose.outputs import check_output_file, check_output_folder
    from cosim.diagnose.report import as_json, write_json, write_report

    ds = load_dataset(args.dataset)
    inputs = [ds.path / "experiment.yaml"] + [ds.path / r.name for r in ds.runs]
    json_path = report_dir = None
    if args.json_file:
        json_path = check_output_file(args.json_file, flag="--json", force=args.force, protected=inputs)
    if args.report_dir:
        report_dir = check_output_folder(args.report_dir, flag="--report", force=args.force, protected=inputs)
    log = None if args.quiet else (lambda s: print(f"diagnose: {s}", file=sys.stderr))
    result = diagnose(ds, progress=log, jobs=args.jobs)
    # the JSON first: the result is kept even if the plots fail
    d = write_json(result, json_path) if json_path is not None else as_json(result)
    if report_dir is not None:
        md = write_report(result, report_dir)
        if log:
            log(f"report: {md}")
    print(f"cause: {d['cause']}")
    print(f"held-out error (x sensor noise): baseline {d['baseline']['heldout_error']:.4g}, "
          f"extended {d['extended']['heldout_error']:.4g}, gain {d['gain']:.1%}")
    print(f"model runs: {d['model_runs']} (paper GA: 40000), wall time {d['wall_time_s']:.1f} s")
    if json_path is None and report_dir is None:
        print("(no --json or --report given: the intervals and evidence were not written)")
    return 0
