"""`cosim schema`: print the JSON Schema of scenario files (for editor completion)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cosim.errors import BadInput

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `schema` sub-command."""
    p = subparsers.add_parser("schema", help="print the JSON Schema of scenario YAML files",
                              description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=None, help="write to this file instead of stdout")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from cosim.scenario import scenario_json_schema

    text = json.dumps(scenario_json_schema(), indent=2) + "\n"
    if args.out is None:
        sys.stdout.write(text)
        return 0
    if args.out.exists() and args.out.is_dir():
        raise BadInput(f"--out {args.out}: is a folder; give a file name, e.g. {args.out / 'scenario.schema.json'}")
    try:
        args.out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise BadInput(f"--out {args.out}: cannot write ({exc.strerror})") from None
    print(f"wrote {args.out}", file=sys.stderr)
    return 0
