"""Sweep results on disk: ``sweep.csv`` (one row per case, appended as each finishes)
and one folder per case (``cases/<case_id>/``: the case's scenario, its summary and
whatever the case runner wrote).

sweep.csv columns: one per swept parameter (named by its dotted path, value in the
scenario's units: SI), then ``scenario, EF, CF_BA, CF_BD, CF_AA, CF_PA,
peak_bounce_acc`` (m/s2), ``breakdowns`` (JSON list of the run's breakdowns: its
``breakdown_episodes`` when the summary has them, chatter at a stop merged, else its
``breakdowns`` events; each with cylinder, stop top|bottom, start_s, end_s),
``wall_time_s`` (s, the case on its worker), ``status`` (``ok`` or the error, one line)
and ``case`` (the case's folder name). Floats are written with repr, so they read
back bit-exact.
"""
from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from cosim.errors import BadInput
from cosim.sweep.expand import Case, format_value

__all__ = ["METRIC_COLUMNS", "ResultStore", "read_results", "csv_columns", "git_provenance", "code_version",
           "input_digests"]

METRIC_COLUMNS = ["scenario", "EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc", "breakdowns",
                  "wall_time_s", "status", "case"]
_NUMERIC = {"EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc", "wall_time_s"}


def csv_columns(swept_paths: list[str]) -> list[str]:
    """The sweep.csv header for these swept dotted paths."""
    clash = sorted(set(swept_paths) & set(METRIC_COLUMNS))
    if clash:
        raise BadInput(f"swept paths {clash} clash with sweep.csv's result columns")
    return [*swept_paths, *METRIC_COLUMNS]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    if isinstance(value, (list, dict, tuple)):
        return json.dumps(value, default=str, separators=(",", ":"))
    return str(value)


def _jsonable(value: Any) -> Any:
    """Summary values as JSON (numpy scalars/arrays, paths, NaN -> null)."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "tolist"):
        return _jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


def git_provenance(cwd: str | Path | None = None) -> str:
    """'commit abc1234' (+ ' with uncommitted changes') of the code in cwd, '' if git cannot tell."""
    import subprocess

    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True,
                              timeout=10, cwd=cwd).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, check=True, timeout=10, cwd=cwd).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""
    return f"commit {head}" + (" with uncommitted changes" if dirty else "")


def read_results(out_dir: str | Path) -> list[dict[str, str]]:
    """The rows of ``out_dir/sweep.csv`` as dicts of strings ([] if there is none)."""
    path = Path(out_dir) / "sweep.csv"
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


_SOURCE_DIGEST: list[str] = []


def source_digest() -> str:
    """sha256 (12 hex digits) of the Python sources of the packages that compute a case
    (cosim, fmus, chassis, paramcheck): equal exactly when the code is equal, whatever
    git says (a docs-only commit keeps it; an uncommitted edit changes it). Once per process."""
    if not _SOURCE_DIGEST:
        import hashlib

        root = Path(__file__).resolve().parents[2]
        h = hashlib.sha256()
        for pkg in ("cosim", "fmus", "chassis", "paramcheck"):
            for f in sorted((root / pkg).rglob("*.py")):
                h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
        _SOURCE_DIGEST.append(h.hexdigest()[:12])
    return _SOURCE_DIGEST[0]


def code_version() -> str:
    """'hydrocosim 0.1.0, source 1a2b3c4d5e6f': the code that computes a case (the digest of
    its sources), recorded in its case.json and compared by --resume; provenance.txt adds
    the git commit for people."""
    import importlib.metadata

    try:
        version = importlib.metadata.version("hydrocosim")
    except importlib.metadata.PackageNotFoundError:
        version = "unknown"
    return f"hydrocosim {version}, source {source_digest()}"


def input_digests(data: Any, cache: dict[str, str] | None = None) -> dict[str, str]:
    """sha256 of every existing file an absolute path string in ``data`` names (an FMU,
    a road profile): what a case reads besides its scenario. cache: path -> digest
    already computed (shared across the cases of one sweep)."""
    import hashlib

    cache = {} if cache is None else cache
    out: dict[str, str] = {}
    stack = [data]
    while stack:
        node = stack.pop()
        if isinstance(node, Mapping):
            stack.extend(node.values())
        elif isinstance(node, (list, tuple)):
            stack.extend(node)
        elif isinstance(node, str) and node.startswith("/") and len(node) < 4096 and node not in out:
            with contextlib.suppress(OSError, ValueError):
                if node not in cache and Path(node).is_file():
                    cache[node] = hashlib.sha256(Path(node).read_bytes()).hexdigest()
            if node in cache:
                out[node] = cache[node]
    return dict(sorted(out.items()))


def _differences(old: Any, new: Any, path: str = "", out: list[str] | None = None, limit: int = 8) -> list[str]:
    """Dotted paths where two plain-data trees differ, 'path: old -> new' (first ``limit``)."""
    out = [] if out is None else out
    if len(out) >= limit:
        return out
    if isinstance(old, Mapping) and isinstance(new, Mapping):
        for k in list(old) + [k for k in new if k not in old]:
            _differences(old.get(k, "<absent>"), new.get(k, "<absent>"), f"{path}.{k}" if path else str(k), out, limit)
    elif isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(old, new)):
            _differences(a, b, f"{path}.{i}" if path else str(i), out, limit)
    elif old != new and not (isinstance(old, float) and isinstance(new, float) and math.isnan(old) and math.isnan(new)):
        out.append(f"{path or '(the whole scenario)'}: {_short(old)} -> {_short(new)}")
    return out


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _as_stored(data: Any) -> Any:
    """``data`` as it reads back from a case's scenario.yaml (tuples become lists, ...)."""
    return yaml.safe_load(yaml.safe_dump(data, sort_keys=False))


class ResultStore:
    """Writes a sweep's results as cases finish.

    out_dir: the sweep's folder; swept_paths: the parameter columns; resume: keep the
    cases already done (status ok) and drop the rows of cases that failed (they run
    again); without resume an existing sweep.csv is an error (so results are never
    silently mixed). cases: the sweep's cases; on resume every case already done must
    be one of them with the same definition: its whole scenario (set values, base
    content, swept values), the digests of the files it reads, and the code version;
    anything else is refused (BadInput naming what differs) before anything is written.
    record: files written into out_dir once those checks pass (sweep.yaml, provenance.txt).
    partial: ``cases`` are a part of what the folder holds (a content-addressed store that
    several stages of a study fill): done cases not among them are kept, not refused;
    those among them are still checked. check_only: only those checks (nothing written).
    """

    def __init__(self, out_dir: str | Path, swept_paths: list[str], *, resume: bool,
                 cases: list[Case] | None = None, record: Mapping[str, str] | None = None,
                 partial: bool = False, check_only: bool = False) -> None:
        self.partial = partial
        self.out_dir = Path(out_dir)
        self.columns = csv_columns(swept_paths)
        self.csv_path = self.out_dir / "sweep.csv"
        self.code = code_version()
        self._digests: dict[str, str] = {}  # input files hashed once per sweep
        self.done: set[str] = set()
        kept: list[dict[str, str]] | None = None
        rewrite = False
        if self.csv_path.exists():  # everything below only reads until the checks pass
            if not resume:
                raise BadInput(
                    f"{self.csv_path} exists: pass --resume to continue that sweep, or choose another --out"
                )
            with self.csv_path.open(newline="") as fh:
                reader = csv.DictReader(fh)
                header = reader.fieldnames or []
                rows = list(reader)
            if header != self.columns:
                raise BadInput(
                    f"{self.csv_path} has columns {header}, this sweep writes {self.columns}: "
                    "it is another sweep; choose another --out"
                )
            kept = [r for r in rows if r.get("status") == "ok"]
            if cases is not None:
                self._check_done(kept, cases)
            self.done = {r["case"] for r in kept}
            rewrite = len(kept) != len(rows)
        if check_only:  # the checks above only (several sweeps checked before any runs)
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        for name, text in (record or {}).items():
            (self.out_dir / name).write_text(text)
        if kept is None:
            with self.csv_path.open("w", newline="") as fh:
                csv.DictWriter(fh, fieldnames=self.columns).writeheader()
        elif rewrite:
            tmp = self.csv_path.with_suffix(".csv.tmp")
            with tmp.open("w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=self.columns)
                w.writeheader()
                w.writerows(kept)
            os.replace(tmp, self.csv_path)

    def _check_done(self, kept: list[dict[str, str]], cases: list[Case]) -> None:
        """BadInput unless every done row is a case of ``cases`` with the same definition."""
        by_id = {c.case_id: c for c in cases}
        problems: list[str] = []
        for r in kept:
            cid = r["case"]
            case = by_id.get(cid)
            folder = self.out_dir / "cases" / cid
            if case is None:
                if not self.partial:
                    problems.append(f"{cid}: done in sweep.csv but not a case of this sweep file")
                continue
            try:
                stored = yaml.safe_load((folder / "scenario.yaml").read_text(encoding="utf-8"))
                record = json.loads((folder / "case.json").read_text(encoding="utf-8"))
            except (OSError, ValueError, yaml.YAMLError) as exc:
                problems.append(f"{cid}: its folder cannot tell how it was computed ({type(exc).__name__})")
                continue
            diff = _differences(stored, _as_stored(case.data))
            if diff:
                problems.append(f"{cid}: scenario differs: " + "; ".join(diff))
            if "code" in record and record["code"] != self.code:
                problems.append(f"{cid}: computed by {record['code']}, this is {self.code}")
            if "inputs" in record:
                now = input_digests(case.data, self._digests)
                changed = sorted(k for k in {*record["inputs"], *now} if record["inputs"].get(k) != now.get(k))
                if changed:
                    problems.append(f"{cid}: input file(s) changed since: {', '.join(changed)}")
            if len(problems) >= 12:
                break
        if problems:
            lines = "\n  ".join(problems)
            raise BadInput(f"--resume {self.out_dir}: the results there are not this sweep's, nothing was "
                           f"changed:\n  {lines}\nrun the changed sweep into another --out")

    def row(self, case: Case, result: Mapping[str, Any]) -> dict[str, str]:
        """The sweep.csv row of a finished case. result: the worker's case result."""
        summary = result.get("summary") or {}
        row = {p: format_value(v) for p, v in case.values.items()}
        for col in METRIC_COLUMNS:
            row[col] = _cell(summary.get(col))
        if "breakdown_episodes" in summary:  # stop chatter merged: one entry per stay at a stop
            row["breakdowns"] = _cell(summary["breakdown_episodes"])
        row["scenario"] = case.scenario
        row["wall_time_s"] = _cell(float(result["wall_time_s"]))
        row["status"] = result["status"]
        row["case"] = case.case_id
        return row

    def write(self, case: Case, result: Mapping[str, Any]) -> dict[str, str]:
        """Write the case's folder, then append its row (flushed to disk); return the row."""
        folder = self.out_dir / "cases" / case.case_id
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        for rel, blob in (result.get("files") or {}).items():
            target = (folder / rel).resolve()
            if folder.resolve() not in target.parents:
                continue  # a runner must not write outside its case folder
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(blob)
        (folder / "scenario.yaml").write_text(yaml.safe_dump(case.data, sort_keys=False))
        row = self.row(case, result)
        record = {
            "case": case.case_id,
            "scenario": case.scenario,
            "source": str(case.source) if case.source else None,
            "values": _jsonable(case.values),
            "status": result["status"],
            "code": self.code,
            "inputs": input_digests(case.data, self._digests),
            "wall_time_s": result["wall_time_s"],
            "cpu_time_s": result.get("cpu_time_s"),
            "worker_pid": result.get("worker_pid"),
            "summary": _jsonable(result.get("summary")),
        }
        (folder / "case.json").write_text(json.dumps(record, indent=2))
        with self.csv_path.open("a", newline="") as fh:
            csv.DictWriter(fh, fieldnames=self.columns).writerow(row)
            fh.flush()
            os.fsync(fh.fileno())
        self.done.add(case.case_id)
        return row
