"""Command-line values shared by the commands: --set overrides, --out folders, --runner.

Both are checked before anything runs, so a typo is an exit-2 message naming the
argument, not a traceback after minutes of work.
"""
from __future__ import annotations

import importlib
import tempfile
from pathlib import Path
from typing import Any

from cosim.bounded_yaml import load_bounded
from cosim.errors import BadInput, ScenarioError

__all__ = ["parse_sets", "writable_folder", "load_runner"]


def parse_sets(items: list[str], *, flag: str = "--set") -> dict[str, Any]:
    """{dotted path: value} of 'dotted.path=YAML value' items; BadInput naming the item.

    The value is read like a scenario value (YAML 1.2 floats, bounded size and depth).
    """
    out: dict[str, Any] = {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq or not key.strip():
            raise BadInput(f"{flag} {item!r}: write KEY=VALUE, e.g. master.end_time_s=5")
        try:
            out[key.strip()] = load_bounded(text, where=f"{flag} {item!r}")
        except ScenarioError as exc:
            why = "; ".join(p.message for p in exc.problems)
            raise BadInput(f"{flag} {item!r}: the value is not valid YAML ({why})") from None
    return out


def writable_folder(path: Path, *, flag: str = "--out") -> Path:
    """``path`` checked as a folder this process can write into; nothing is left behind.

    BadInput (exit 2) naming ``flag`` when it is a file, lies below a file, or cannot be
    created or written (a read-only or virtual file system such as /proc). Folders the
    check had to create are removed again, so a scenario refused afterwards leaves no trace.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise BadInput(f"{flag} {path}: exists and is not a folder")
    created = []
    probe = path
    while not probe.exists():
        created.append(probe)
        probe = probe.parent
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise BadInput(f"{flag} {path}: cannot write there ({exc.strerror or exc}); choose a writable folder") from None
    finally:
        for d in created:  # innermost first
            try:
                d.rmdir()
            except OSError:
                break
    return path


def load_runner(spec: str) -> Any:
    """The function MODULE:FUNCTION names (--runner); BadInput if it cannot be imported."""
    mod, _, name = spec.partition(":")
    if not mod or not name:
        raise BadInput(f"--runner {spec!r}: write MODULE:FUNCTION")
    try:
        return getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError) as exc:
        raise BadInput(f"--runner {spec!r}: {exc}") from None
