"""`cosim diagnose DATASET [--json FILE] [--report DIR]`: measured rig data vs the model.

Loads and checks a bench data set (exit 2 with file and row on bad data), calibrates the
paper's single-cylinder model, fits each candidate extension, names the cause (or
`none`) by held-out error and an autocorrelation-aware information criterion.
"""
from __future__ import annotations

import sys

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the `diagnose` sub-command."""
    p = subparsers.add_parser("diagnose", help="hold the single-cylinder model against measured rig data",
                              description=__doc__.splitlines()[0])
    p.add_argument("dataset", help="data set folder (experiment.yaml + run CSVs)")
    p.add_argument("--json", dest="json_file", default=None, help="write the diagnosis as JSON to FILE")
    p.add_argument("--report", dest="report_dir", default=None, help="write plots and report.md into DIR")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the diagnosis; prints the cause and the gain on stdout."""
    from cosim.diagnose.dataset import load_dataset
    from cosim.diagnose.engine import diagnose
    from cosim.diagnose.report import as_json, write_json, write_report

    ds = load_dataset(args.dataset)
    log = None if args.quiet else (lambda s: print(f"diagnose: {s}", file=sys.stderr))
    result = diagnose(ds, progress=log)
    d = write_json(result, args.json_file) if args.json_file else as_json(result)
    if args.report_dir:
        md = write_report(result, args.report_dir)
        if log:
            log(f"report: {md}")
    print(f"cause: {d['cause']}")
    print(f"held-out error (x sensor noise): baseline {d['baseline']['heldout_error']:.4g}, "
          f"extended {d['extended']['heldout_error']:.4g}, gain {d['gain']:.1%}")
    print(f"model runs: {d['model_runs']} (paper GA: 40000), wall time {d['wall_time_s']:.1f} s")
    return 0
