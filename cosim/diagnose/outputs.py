"""Output paths of the diagnose and bench commands, checked before any computation.

A result file or folder the user names must be writable before minutes of computation
start, and nothing the user already has is overwritten without ``--force``. Files are
written atomically (a temporary file in the same folder, then renamed), so an
interrupted write never leaves half a JSON where a good one was.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from cosim.errors import BadInput

__all__ = ["check_output_file", "check_output_folder", "write_text_atomic"]


def _probe_writable(folder: Path, flag: str, target: Path) -> None:
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".cosim-probe-"):
            pass
    except OSError as exc:
        raise BadInput(f"{flag} {target}: cannot write into {folder} ({exc.strerror or exc}); "
                       "choose a writable folder") from None


def _inside(path: Path, protected: list[Path]) -> Path | None:
    rp = path.resolve()
    for p in protected:
        if rp == p.resolve():
            return p
    return None


def check_output_file(path: str | os.PathLike, *, flag: str, force: bool, protected=()) -> Path:
    """Check a result file path: parent folder exists and is writable, path is not a
    folder, an existing file only with force, never one of ``protected`` (input files).

    flag: the option's name for messages (e.g. '--json'). Returns the Path. Raises
    BadInput (exit 2) naming the path and what would be valid.
    """
    p = Path(path)
    if p.is_dir():
        raise BadInput(f"{flag} {p}: is a folder; give a file name (e.g. {p / 'diagnosis.json'})")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        what = "is a file, not a folder" if parent.exists() else "does not exist"
        raise BadInput(f"{flag} {p}: the folder {parent} {what}; create it first or choose another path")
    hit = _inside(p, list(protected))
    if hit is not None:
        raise BadInput(f"{flag} {p}: is an input file of this command; choose another path")
    if p.exists() and not force:
        raise BadInput(f"{flag} {p}: exists; pass --force to overwrite it, or choose another path")
    _probe_writable(parent, flag, p)
    return p


def check_output_folder(path: str | os.PathLike, *, flag: str, force: bool, protected=()) -> Path:
    """Check a result folder: not a file, its parent exists and is writable, an existing
    non-empty folder only with force, never a folder holding input files (``protected``).

    Returns the Path (not created here). Raises BadInput (exit 2).
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise BadInput(f"{flag} {p}: is a file; give a folder name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        what = "is a file, not a folder" if parent.exists() else "does not exist"
        raise BadInput(f"{flag} {p}: the folder {parent} {what}; create it first or choose another path")
    for q in protected:
        if Path(q).resolve().parent == p.resolve():
            raise BadInput(f"{flag} {p}: holds this command's input files; choose another folder")
    if p.is_dir() and any(p.iterdir()) and not force:
        raise BadInput(f"{flag} {p}: exists and is not empty; pass --force to write into it (files of the "
                       "same name are replaced), or choose another folder")
    _probe_writable(p if p.is_dir() else parent, flag, p)
    return p


def write_text_atomic(path: Path, text: str) -> None:
    """Write text to path through a temporary file in the same folder and a rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
