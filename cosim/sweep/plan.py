"""Several sweeps run as one job: the cases of a sweep file, and the paper-comparison plan.

``sweep_cases(path, extra_sets, default_runner)`` expands and validates a sweep file into
its cases (what `cosim sweep` runs); ``sweep_record(path)`` the sweep file and provenance
written beside its results. A *comparison plan* (YAML, paths relative to it) names the
sweeps `cosim compare --run` runs and reads::

    description: the paper's three sweeps, the slack-track run and four checks
    sweeps:                     # statement sweeps: diameter, length, chamber, slack (those given)
      diameter: pipe-diameter.yaml
      length: pipe-length.yaml
      chamber: gas-chamber-length.yaml
      slack: gas-chamber-length-chain.yaml
    checks:                     # title -> sweep file: tables that show why we disagree
      "diameter with the stroke doubled (no end-stop hits)": checks/d-stroke.yaml
    notes: ../../docs/paper-comparison-notes.yaml
    fit_set: ../../docs/paper-fit-set.yaml   # optional: these statements scored apart

``run_plan`` runs every sweep of a plan on one dask client, all at once (the workers stay
warm across sweeps and no core waits for a sweep's last case while another's are queued),
each into RESULTS/<sweep stem> (checks: RESULTS/checks/<stem>), with `cosim sweep`'s
result store (so each folder is an ordinary sweep result, resumable on its own).
"""
from __future__ import annotations

import sys
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from cosim.bounded_yaml import read_text
from cosim.errors import BadInput

__all__ = ["sweep_cases", "sweep_record", "ComparisonPlan", "load_plan", "plan_folders", "run_plan"]

SWEEP_KEYS = ("diameter", "length", "chamber", "slack")


def sweep_cases(path: Path, extra_sets: Mapping[str, Any] | None = None, *, default_runner: bool = True):
    """The sweep file at ``path`` expanded into validated cases: (spec, cases).

    extra_sets: dotted path -> value for every case (refused where the sweep varies it);
    default_runner: the cases are co-simulations (checked as scenarios, paths made absolute).
    """
    from cosim.sweep.expand import expand, load_bases
    from cosim.sweep.spec import load_sweep

    where = str(path)
    spec = load_sweep(path)
    if extra_sets:
        clash = sorted(set(extra_sets) & set(spec.swept_paths()))
        if clash:
            raise BadInput(f"--set {clash}: these paths are swept by {where}")
        spec = spec.model_copy(update={"set": {**spec.set, **extra_sets}})
    bases, sources = load_bases(spec, path)
    known = None
    if default_runner:
        from cosim.sweep.runner import scenario_known_keys

        known = scenario_known_keys
    cases = expand(spec, bases, sources=sources, where=where, known_keys=known)
    if default_runner:
        from cosim.sweep.runner import prepare_cases

        cases = prepare_cases(cases, where=where)
    return spec, cases


def sweep_record(path: Path) -> dict[str, str]:
    """What produced a sweep's results: its file and the code version (written beside them)."""
    from cosim.sweep.results import code_version, git_provenance

    git = git_provenance(Path(__file__).resolve().parent) or "no git commit known"
    return {"sweep.yaml": Path(path).read_text(encoding="utf-8"), "provenance.txt": f"{code_version()}; {git}\n"}


class ComparisonPlan(BaseModel):
    """The sweeps of a paper comparison (module docstring); paths relative to the plan file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    description: str = ""
    sweeps: dict[Literal["diameter", "length", "chamber", "slack"], str] = Field(
        ..., description="statement sweeps: diameter, length, chamber, slack (each a sweep file; those given)")
    checks: dict[str, str] = Field(default_factory=dict, description="title -> sweep file of a check")
    notes: str | None = Field(None, description="YAML of statement key -> explanation (cosim compare --notes)")
    fit_set: str | None = Field(None, description="YAML of a fit set (cosim compare --fit-set): its statements "
                                "scored apart from the held-out rest")


def load_plan(path: Path) -> tuple[ComparisonPlan, dict[str, Path]]:
    """The plan at path and its files resolved: (plan, {'diameter': ..., 'check:<title>': ..., 'notes': ...})."""
    from cosim.errors import Problem, ScenarioError
    from cosim.sweep.spec import validate_yaml

    where = str(path)
    plan = validate_yaml(read_text(path, where=where), ComparisonPlan, where=where,
                         what="a comparison plan must be a mapping with 'sweeps' (and 'checks', 'notes')")
    base = Path(path).resolve().parent
    files = {k: (base / v).resolve() for k, v in plan.sweeps.items()}
    files.update({f"check:{t}": (base / v).resolve() for t, v in plan.checks.items()})
    if plan.notes:
        files["notes"] = (base / plan.notes).resolve()
    if plan.fit_set:
        files["fit_set"] = (base / plan.fit_set).resolve()
    problems = [] if plan.sweeps else [Problem("sweeps", "names no sweep: give diameter, length, chamber "
                                                "(and slack), each a sweep file")]
    for key, f in files.items():
        if not f.is_file():
            field = key if key in ("notes", "fit_set") else (
                f"checks.{key[6:]}" if key.startswith("check:") else f"sweeps.{key}")
            problems.append(Problem(field, f"no such file: {f}"))
    if problems:
        raise ScenarioError(where, problems)
    return plan, files


def plan_folders(files: Mapping[str, Path], results: Path) -> dict[str, Path]:
    """Each sweep's result folder: RESULTS/<stem>, checks RESULTS/checks/<stem>, slack
    RESULTS/<stem> too (its own sweep file)."""
    out = {}
    for key, f in files.items():
        if key in ("notes", "fit_set"):
            continue
        out[key] = results / "checks" / f.stem if key.startswith("check:") else results / f.stem
    seen: dict[Path, str] = {}
    for key, folder in out.items():
        if folder in seen:
            raise BadInput(f"the plan's sweeps {seen[folder]!r} and {key!r} would share {folder}: give one a "
                           "different file name")
        seen[folder] = key
    return out


def run_plan(files: Mapping[str, Path], folders: Mapping[str, Path], *, runner: Any, client: Any = None,
             scheduler: str | None = None, workers: int | None = None, resume: bool = False,
             progress: bool = True) -> dict[str, Any]:
    """Run every sweep of a plan at once on one dask client; returns key -> SweepOutcome.

    Every sweep is expanded and validated and every folder's results checked before any
    case runs (a refused one leaves nothing run; the folders must be writable, checked by
    the caller); the client is made here (LocalCluster of ``workers`` processes, or the
    cluster at ``scheduler``) unless given.
    """
    from cosim.sweep.execute import cluster_client, run_sweep
    from cosim.sweep.results import ResultStore

    prepared = {}
    for key, f in files.items():
        if key in ("notes", "fit_set"):
            continue
        spec, cases = sweep_cases(f)
        out = Path(folders[key])
        if (out / "sweep.csv").exists():
            # the store's own checks (resume: the same cases and definitions), before anything runs
            ResultStore(out, spec.swept_paths(), resume=resume, cases=list(cases), record=None, check_only=True)
        prepared[key] = (spec, cases, out)
    total = sum(len(c) for _, c, _ in prepared.values())
    print(f"cosim compare --run: {len(prepared)} sweeps, {total} case(s)", file=sys.stderr)
    # the sweeps with the longest cases (the chain track) first: they set the end
    order = sorted(prepared, key=lambda k: -sum(_cost(c) for c in prepared[k][1]))
    with cluster_client(client, scheduler, workers) as client, ThreadPoolExecutor(max_workers=len(order)) as pool:
        futs = {k: pool.submit(run_sweep, prepared[k][1], prepared[k][2], swept_paths=prepared[k][0].swept_paths(),
                               runner=runner, client=client, resume=resume, progress=False,
                               record=sweep_record(files[k]))
                for k in order}
        outcomes = {k: f.result() for k, f in futs.items()}
    if progress:
        for k in order:
            o = outcomes[k]
            print(f"cosim compare --run: {k}: {len(o.rows) - len(o.failed)} ok, {len(o.failed)} failed, "
                  f"{len(o.skipped)} already done -> {o.out_dir}", file=sys.stderr)
    return outcomes


def _cost(case: Any) -> float:
    """A case's relative cost: simulated time, five times for the chain track (its shoes)."""
    data = case.data
    end = float(((data.get("master") or {}).get("end_time_s")) or 20.0)
    track = ((data.get("units") or {}).get("chassis") or {}).get("track", "band")
    return end * (5.0 if track == "chain" else 1.0)
