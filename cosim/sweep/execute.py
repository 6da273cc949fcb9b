"""Running a sweep's cases on dask.distributed, writing each result as it arrives.

By default a LocalCluster on this machine: worker processes (one per core, or
``workers``), one thread each, so CPU-bound cases run in parallel without sharing an
interpreter. With ``scheduler`` (``tcp://host:8786``) an existing cluster is used as it
is (its workers are not changed). Each case runs on a worker into a private temporary
folder; the files it wrote travel back with its summary, so workers need no shared
filesystem with the client (they do need the scenario's own inputs, e.g. the FMU, at
the same paths).

Failures: a case whose runner raises is recorded with ``status`` = the error (one
line; the traceback goes to the case folder's ``error.txt``) and the sweep goes on. A
worker process that dies (crash, OOM kill) has its case rescheduled by dask on another
worker (the scheduler's ``allowed-failures``); ``retries`` re-runs a task whose
infrastructure raised. A case that keeps killing workers ends as ``KilledWorker``.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import time
import traceback
import uuid
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.sweep.expand import Case
from cosim.sweep.results import ResultStore

__all__ = ["cluster_client", "CaseRunner", "SweepOutcome", "run_case", "run_sweep", "local_client"]

# runner(scenario data, output folder) -> summary mapping (EF, CF_*, peak_bounce_acc, breakdowns, ...)
CaseRunner = Callable[[dict[str, Any], Path], Mapping[str, Any]]


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep did. rows: the sweep.csv rows written now (completion order);
    skipped: case ids already done (--resume); wall_time_s: the whole sweep (s)."""

    out_dir: Path
    rows: list[dict[str, str]]
    skipped: list[str]
    wall_time_s: float

    @property
    def failed(self) -> list[dict[str, str]]:
        """The rows whose status is not ok."""
        return [r for r in self.rows if r["status"] != "ok"]


def _one_line(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}".strip()
    return " | ".join(line.strip() for line in text.splitlines() if line.strip())


def _summary_dict(summary: Any) -> dict[str, Any]:
    if hasattr(summary, "as_dict"):
        summary = summary.as_dict()
    return dict(summary) if summary is not None else {}


def run_case(case_id: str, data: dict[str, Any], runner: CaseRunner) -> dict[str, Any]:
    """Run one case (on a worker, or in process); never raises for the case's own errors.

    Returns {case_id, status ('ok' or the error), summary (dict or None), wall_time_s
    and cpu_time_s (s, around the runner call, this process), worker_pid, files
    (relative path -> bytes written by the runner)}.
    """
    tmp = Path(tempfile.mkdtemp(prefix=f"cosim-sweep-{case_id[:40]}-"))
    t0 = time.perf_counter()
    c0 = time.process_time()
    files: dict[str, bytes] = {}
    try:
        try:
            summary: dict[str, Any] | None = _summary_dict(runner(data, tmp))
            status = "ok"
            # a runner may report a failed run in its summary instead of raising
            own = summary.get("status")
            if own not in (None, "ok", "completed", "finished"):
                msg = " | ".join(str(summary.get("message") or "").split("\n")).strip()
                status = f"{own}: {msg}" if msg else str(own)
        except Exception as exc:  # a case's failure is data for the sweep, not a crash of it
            summary = None
            status = _one_line(exc)
            files["error.txt"] = traceback.format_exc().encode()
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        for p in sorted(tmp.rglob("*")):
            if p.is_file():
                files[str(p.relative_to(tmp))] = p.read_bytes()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"case_id": case_id, "status": status, "summary": summary, "wall_time_s": wall, "cpu_time_s": cpu,
            "worker_pid": os.getpid(), "files": files}


def local_client(workers: int | None = None, **cluster_kwargs: Any):
    """A dask Client on a new LocalCluster: ``workers`` processes (default: one per
    core), one thread each, no dashboard unless asked. Close it when done."""
    from dask.distributed import Client, LocalCluster

    n = workers or os.cpu_count() or 1
    kwargs: dict[str, Any] = {"processes": True, "threads_per_worker": 1, "dashboard_address": None}
    kwargs.update(cluster_kwargs)
    cluster = LocalCluster(n_workers=n, **kwargs)
    return Client(cluster)


@contextmanager
def cluster_client(client: Any = None, scheduler: str | None = None, workers: int | None = None):
    """The dask client to run on: ``client`` as given, else one on the cluster at
    ``scheduler``, else a new LocalCluster of ``workers`` processes; what it made is closed
    on exit (the cluster too, unless it was an existing scheduler's)."""
    if client is not None:
        yield client
        return
    from dask.distributed import Client

    made = Client(scheduler) if scheduler else local_client(workers)
    try:
        yield made
    finally:
        cluster = getattr(made, "cluster", None)
        made.close()
        if cluster is not None and not scheduler:
            cluster.close()


def run_sweep(
    cases: Sequence[Case],
    out_dir: str | Path,
    *,
    swept_paths: list[str],
    runner: CaseRunner,
    client: Any = None,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = True,
    retries: int = 2,
    on_row: Callable[[dict[str, str]], None] | None = None,
    record: Mapping[str, str] | None = None,
    partial: bool = False,
) -> SweepOutcome:
    """Run ``cases`` on dask and write ``out_dir/sweep.csv`` and ``out_dir/cases/*``.

    swept_paths: the parameter columns; runner: the case runner (picklable: a module
    level function); client: an existing dask Client (tests, notebooks), else
    ``scheduler`` (address of an existing cluster) or a new LocalCluster of
    ``workers`` processes; resume: skip cases already done in out_dir; progress: a
    tqdm bar on stderr; retries: dask retries of a task whose infrastructure raised;
    on_row: called with each row as it is written; record: file name -> text written
    into out_dir once the folder is checked (the sweep file, its provenance). On resume
    the cases already done must have the definitions of ``cases`` (ResultStore), else
    BadInput before anything is written; partial: ``cases`` are a part of the store
    (ResultStore's partial, for a study's stages sharing one folder).
    """
    from dask.distributed import as_completed
    from tqdm import tqdm

    t0 = time.perf_counter()
    store = ResultStore(out_dir, swept_paths, resume=resume, cases=list(cases), record=record, partial=partial)
    todo = [c for c in cases if c.case_id not in store.done]
    skipped = [c.case_id for c in cases if c.case_id in store.done]
    rows: list[dict[str, str]] = []
    if not todo:
        return SweepOutcome(Path(out_dir), rows, skipped, time.perf_counter() - t0)

    with cluster_client(client, scheduler, workers) as client:
        token = uuid.uuid4().hex[:8]
        by_key: dict[str, Case] = {}
        futures = []
        for case in todo:
            key = f"case-{case.case_id}-{token}"
            by_key[key] = case
            futures.append(
                client.submit(run_case, case.case_id, case.data, runner, key=key, pure=False, retries=retries)
            )
        with tqdm(total=len(todo), desc="sweep", unit="case", disable=not progress) as bar:
            for fut in as_completed(futures):
                case = by_key[fut.key]
                try:
                    result = fut.result()
                except Exception as exc:  # KilledWorker, lost scheduler: record and go on
                    result = {"case_id": case.case_id, "status": _one_line(exc), "summary": None,
                              "wall_time_s": float("nan"), "files": {"error.txt": traceback.format_exc().encode()}}
                fut.release()
                row = store.write(case, result)
                rows.append(row)
                if on_row is not None:
                    on_row(row)
                bar.update(1)
                bar.set_postfix_str(f"last: {case.case_id} {'ok' if row['status'] == 'ok' else 'FAILED'}")
    return SweepOutcome(Path(out_dir), rows, skipped, time.perf_counter() - t0)
