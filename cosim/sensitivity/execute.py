"""Running a sensitivity study: its stages in order, its cases on dask, resumable.

Folder (``out``): ``sensitivity.json`` (the study file's text, the digest of every part
that decides its cases, the runner), ``sweep.csv`` and ``cases/<id>/`` (cosim.sweep's
result store: a row per case as it finishes), and per stage ``<stage>/`` (see
cosim.sensitivity.report; the fit adds ``fit.json``, ``fit.md``, ``history.csv``).

Resume: a killed study run again with ``resume`` skips every case already done (status
ok in sweep.csv) and reuses each stage's stored design, so nothing finished is
recomputed. A study folder whose recorded digests differ from the study now given (spec,
base scenarios, sweep files, fit set, named ranges, runner) is refused before anything
is written, naming the parts that changed; so is an existing folder without ``resume``.
"""
from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import BadInput
from cosim.sensitivity import analysis, fit, report
from cosim.sensitivity.spec import EVALUATION_PREFIX, FitStage, MorrisStage, SobolStage, select
from cosim.sensitivity.study import Study, read_summaries
from cosim.sweep import Case, run_sweep

__all__ = ["StudyOutcome", "run_study", "plan", "STATE_FILE"]

STATE_FILE = "sensitivity.json"


@dataclass
class StudyOutcome:
    """What a study did: out_dir, the stages run, cases run now / found done / failed, wall time (s)."""

    out_dir: Path
    stages: list[str] = field(default_factory=list)
    ran: int = 0
    skipped: int = 0
    failed: list[str] = field(default_factory=list)
    wall_time_s: float = 0.0
    best: dict[str, Any] | None = None


def _say(msg: str) -> None:
    print(f"cosim sensitivity: {msg}", file=sys.stderr)


# ---------------------------------------------------------------- the folder's identity
def check_folder(study: Study, out: Path, *, resume: bool) -> None:
    """Refuse a folder holding another study, or any study without resume (BadInput)."""
    state = out / STATE_FILE
    if not state.exists():
        if (out / "sweep.csv").exists():
            raise BadInput(f"{out} holds results that are not a sensitivity study: choose another --out")
        return
    if not resume:
        raise BadInput(f"{state} exists: pass --resume to continue that study, or choose another --out")
    try:
        old = json.loads(state.read_text())["parts"]
    except (OSError, ValueError, KeyError) as exc:
        raise BadInput(f"{state} is unreadable ({exc}): choose another --out") from None
    new = study.fingerprint_parts()
    changed = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    if changed:
        raise BadInput(f"{out} holds a study made from a different study file or inputs (changed: "
                       f"{', '.join(changed)}): resume with the same files, or choose another --out")


def write_state(study: Study, out: Path) -> None:
    """sensitivity.json: the study file's text, its parts' digests and the runner."""
    from cosim.sweep.results import git_provenance

    out.mkdir(parents=True, exist_ok=True)
    state = {"study_file": str(study.path), "text": study.path.read_text(), "runner": study.runner_name,
             "parts": study.fingerprint_parts(), "provenance": git_provenance(Path(__file__).resolve().parent)}
    (out / STATE_FILE).write_text(json.dumps(state, indent=1))


# ---------------------------------------------------------------- designs
def _names(study: Study, stage: Any) -> list[str]:
    return list(getattr(stage, "parameters", None) or study.spec.parameters)


def _problem(study: Study, names: Sequence[str]) -> dict[str, Any]:
    return analysis.problem(names, [study.spec.parameters[n].bounds() for n in names])


def _stored_design(folder: Path, names: Sequence[str]) -> np.ndarray | None:
    path = folder / "design.json"
    if not path.exists():
        return None
    d = json.loads(path.read_text())
    if d.get("parameters") != list(names):
        raise BadInput(f"{path} samples {d.get('parameters')}, this stage samples {list(names)}: "
                       "choose another --out")
    return np.asarray(d["points"], dtype=float)


def _save_design(folder: Path, names: Sequence[str], X: np.ndarray, **extra: Any) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "design.json").write_text(json.dumps({"parameters": list(names), "points": X.tolist(), **extra}))


def _sobol_names(study: Study, st: SobolStage, out: Path) -> list[str]:
    if st.parameters:
        return list(st.parameters)
    path = out / st.after / "indices.json"
    if not path.exists():
        raise BadInput(f"stage {st.name!r} ranks by stage {st.after!r}, which has no results in {out}: run it first")
    idx = json.loads(path.read_text())
    names = idx["parameters"]
    ind = {o: {n: {k: (math.nan if v is None else v) for k, v in per[n].items()} for n in names}
           for o, per in idx["indices"].items()}
    ranked = analysis.rank_parameters(ind, names, select(list(ind), st.rank_by))
    return [n for n, _ in ranked[: st.top]]


def _design(study: Study, st: Any, out: Path) -> tuple[list[str], np.ndarray]:
    """The stage's parameter names and points (stored on first use, reused on resume)."""
    folder = out / st.name
    if isinstance(st, MorrisStage):
        names = _names(study, st)
        X = _stored_design(folder, names)
        if X is None:
            X = analysis.morris_design(_problem(study, names), trajectories=st.trajectories, levels=st.levels,
                                       seed=st.seed)
            _save_design(folder, names, X, method="morris")
        return names, X
    names = _sobol_names(study, st, out)
    X = _stored_design(folder, names)
    if X is None:
        X = analysis.sobol_design(_problem(study, names), samples=st.samples, seed=st.seed)
        _save_design(folder, names, X, method="sobol")
    return names, X


def _upper_bound(study: Study, st: Any) -> tuple[int, int, int]:
    """(points, runs per point, cases at most) of a stage before any result (Sobol' after
    Morris: its top; the fit: its points' runs plus the held-out runs at the best point)."""
    if isinstance(st, MorrisStage):
        pts, per = st.trajectories * (len(_names(study, st)) + 1), len(study.probes(st.outputs))
        return pts, per, pts * per
    if isinstance(st, SobolStage):
        k = len(st.parameters) if st.parameters else st.top
        pts, per = st.samples * (k + 2), len(study.probes(st.outputs))
        return pts, per, pts * per
    pts, per = st.initial + st.rounds * st.batch, len(study.probes(_fit_patterns(study, st)))
    hold = len(study.probes([f"{k}.margin" for k in study.statements()])) if st.holdout else 0
    return pts, per, pts * per + hold


def _track(data: Mapping[str, Any]) -> str:
    return str(((data.get("units") or {}).get("chassis") or {}).get("track", "band"))


def _tracks(datas: Sequence[Mapping[str, Any]], times: int = 1) -> dict[str, int]:
    out: dict[str, int] = {}
    for d in datas:
        out[_track(d)] = out.get(_track(d), 0) + times
    return out


def plan(study: Study, *, until: str | None = None, unique: bool = False,
         only: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Per stage: points, runs per point, the case count's upper bound; with ``unique``
    also the unique cases of the stages whose design is known now (Morris, Sobol' with
    its parameters named) and their count per track (this validates each case)."""
    rows = []
    for st in _stages(study, until, only):
        pts, per, most = _upper_bound(study, st)
        row: dict[str, Any] = {"stage": st.name, "type": st.type, "points": pts, "probes_per_point": per,
                               "cases_at_most": most}
        fixed_design = isinstance(st, MorrisStage) or (isinstance(st, SobolStage) and st.parameters)
        if unique and fixed_design:
            names = _names(study, st)
            prob = _problem(study, names)
            X = (analysis.morris_design(prob, trajectories=st.trajectories, levels=st.levels, seed=st.seed)
                 if isinstance(st, MorrisStage) else analysis.sobol_design(prob, samples=st.samples, seed=st.seed))
            cases, _ = study.build_cases(_point_dicts(names, X), study.probes(st.outputs))
            row.update({"unique_cases": len(cases), "by_track": _tracks([c.data for c in cases])})
        elif unique:  # its design waits for results: the upper bound, split by the probes' tracks
            pats = _fit_patterns(study, st) if isinstance(st, FitStage) else st.outputs
            row["by_track_at_most"] = _tracks([study.case_data({}, p) for p in study.probes(pats)], times=pts)
            if isinstance(st, FitStage) and st.holdout:
                hold = _tracks([study.case_data({}, p) for p in study.probes(
                    [f"{k}.margin" for k in study.statements()])])
                for t, n in hold.items():
                    row["by_track_at_most"][t] = row["by_track_at_most"].get(t, 0) + n
        rows.append(row)
    return rows


def _stages(study: Study, until: str | None, only: Sequence[str] | None = None) -> list[Any]:
    names = [s.name for s in study.spec.stages]
    if until is not None and until not in names:
        raise BadInput(f"--stage {until!r}: the study's stages are {', '.join(names)}")
    unknown = [n for n in (only or ()) if n not in names]
    if unknown:
        raise BadInput(f"--only {', '.join(unknown)}: the study's stages are {', '.join(names)}")
    stop = names.index(until) + 1 if until else len(names)
    chosen = [st for st in study.spec.stages[:stop] if only is None or st.name in only]
    for st in chosen:
        if not isinstance(st, FitStage) and not study.probes(st.outputs):
            known = study.output_names()
            raise BadInput(f"{study.where}: stage {st.name!r}: outputs {st.outputs} match no output of this study; "
                           f"its outputs are e.g. {', '.join(known[:6])}{' ...' if len(known) > 6 else ''} "
                           "and <statement>.<metric>")
    return chosen


# ---------------------------------------------------------------- running cases
class _Runner:
    """Runs cases through cosim.sweep and reads their summaries back."""

    def __init__(self, study: Study, out: Path, runner: Callable[..., Any], client: Any, progress: bool,
                 outcome: StudyOutcome) -> None:
        self.study, self.out, self.runner, self.client, self.progress = study, out, runner, client, progress
        self.outcome = outcome

    def run(self, cases: Sequence[Case]) -> dict[str, dict[str, Any] | None]:
        if cases:
            res = run_sweep(cases, self.out, swept_paths=self.study.columns(), runner=self.runner,
                            client=self.client, resume=True, progress=self.progress, partial=True)
            self.outcome.ran += len(res.rows)
            self.outcome.skipped += len(res.skipped)
            self.outcome.failed += [f"{r['case']}: {r['status']}" for r in res.failed]
        return read_summaries(self.out, [c.case_id for c in cases])


def _analysed(outputs: Sequence[Mapping[str, float]], patterns: Sequence[str]) -> list[str]:
    names: dict[str, None] = {}
    for o in outputs:
        names.update(dict.fromkeys(o))
    return [n for n in select(list(names), list(patterns)) if not n.endswith(".agrees")]


def _point_dicts(names: Sequence[str], X: np.ndarray) -> list[dict[str, float]]:
    return [dict(zip(names, map(float, row))) for row in X]


def _screen(study: Study, st: Any, out: Path, run: _Runner) -> None:
    """A Morris or Sobol' stage: design, runs, outputs, indices, report, plots."""
    names, X = _design(study, st, out)
    probes = study.probes(st.outputs)
    cases, keys = study.build_cases(_point_dicts(names, X), probes)
    _say(f"stage {st.name} ({st.type}): {len(X)} points x {len(probes)} runs = {len(cases)} unique case(s)")
    summaries = run.run(cases)
    outputs = [study.outputs(k, summaries, st.outputs, probes) for k in keys]
    folder = out / st.name
    report.write_outputs(folder / "outputs.csv", names, X, outputs)
    (folder / "cases.json").write_text(json.dumps(keys))
    prob = _problem(study, names)
    indices: dict[str, Any] = {}
    for o in _analysed(outputs, st.outputs):
        Y = np.array([p.get(o, math.nan) for p in outputs], dtype=float)
        if isinstance(st, MorrisStage):
            indices[o] = analysis.morris_indices(prob, X, Y, levels=st.levels, seed=st.seed)
        else:
            indices[o] = analysis.sobol_indices(prob, Y, seed=st.seed)
    report.write_indices(folder, st.type, names, indices)
    ranges = [f"- `{n}`: {study.spec.parameters[n].bounds()[0]:g} .. {study.spec.parameters[n].bounds()[1]:g}"
              for n in names]
    how = (f"Morris, {st.trajectories} trajectories, {st.levels} levels, seed {st.seed}; mu* per full range"
           if isinstance(st, MorrisStage) else f"Sobol', N = {st.samples}, seed {st.seed}")
    intro = [f"Study `{study.path}`, stage `{st.name}`: {how}; {len(X)} points x {len(probes)} runs "
             f"({len(cases)} unique cases). Parameters and ranges:", "", *ranges]
    (folder / "report.md").write_text(report.ranked_markdown(f"Sensitivity: {st.name}", st.type, names, indices,
                                                             intro=intro))
    try:
        report.plot_indices(folder, st.type, names, indices)
    except Exception as exc:  # noqa: BLE001 - plots must not lose computed indices
        _say(f"stage {st.name}: plots not written: {type(exc).__name__}: {exc}")


# ---------------------------------------------------------------- the fit
def _fit_set(study: Study, st: FitStage) -> tuple[list[str], dict[str, str]]:
    import yaml

    path = study.folder / st.fit_set
    loc = f"{study.where}: stages.{st.name}.fit_set ({path})"
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise BadInput(f"{loc}: {exc}") from None
    keys = [str(k) for k in (data.get("statements") or [])] if isinstance(data, dict) else []
    if not keys or len(keys) > 8:
        raise BadInput(f"{loc}: 'statements' must list 1..8 of the paper's statements (got {len(keys)})")
    can = study.statements()
    bad = [k for k in keys if k not in can]
    if bad:
        raise BadInput(f"{loc}: {bad} cannot be evaluated by this study (its paper sweeps allow: {', '.join(can)})")
    return keys, {str(k): str(v) for k, v in (data.get("reasons") or {}).items()}


def _fit_patterns(study: Study, st: FitStage) -> list[str]:
    keys, _ = _fit_set(study, st)
    return fit.fit_targets(keys)


def _fit(study: Study, st: FitStage, out: Path, run: _Runner) -> dict[str, Any]:
    """The fit stage: Latin hypercube, surrogate rounds, the best point, its scenarios."""
    keys, reasons = _fit_set(study, st)
    targets = fit.fit_targets(keys)
    names = [n for n in _names(study, st) if n not in st.fixed]
    fixed = {n: study.spec.parameters[n].x_of(v) for n, v in st.fixed.items()}
    lo = np.array([study.spec.parameters[n].bounds()[0] for n in names])
    hi = np.array([study.spec.parameters[n].bounds()[1] for n in names])
    probes = study.probes(targets)
    folder = out / st.name
    folder.mkdir(parents=True, exist_ok=True)
    hist_path = folder / "history.json"
    stored = json.loads(hist_path.read_text()) if hist_path.exists() else {"parameters": names, "rounds": []}
    if stored.get("parameters") != names:
        raise BadInput(f"{hist_path} fits {stored.get('parameters')}, this stage fits {names}: choose another --out")
    U_all: list[np.ndarray] = []
    outs: list[dict[str, float]] = []
    origin: list[str] = []

    def evaluate(U: np.ndarray, tag: str) -> None:
        pts = [{**dict(zip(names, map(float, lo + u * (hi - lo)))), **fixed} for u in U]
        cases, keys_ = study.build_cases(pts, probes)
        summ = run.run(cases)
        for u, k in zip(U, keys_):
            U_all.append(np.asarray(u, dtype=float))
            outs.append(study.outputs(k, summ, targets, probes))
            origin.append(tag)

    rounds = [np.asarray(r["points"], dtype=float) for r in stored["rounds"]]
    if not rounds:
        rounds.append(fit.latin_hypercube(st.initial, len(names), st.seed))
        stored["rounds"].append({"tag": "initial", "points": rounds[0].tolist()})
        hist_path.write_text(json.dumps(stored))
    _say(f"stage {st.name} (fit): {len(keys)} statements, {len(names)} parameters, {len(probes)} runs per point")
    for i, U in enumerate(rounds):
        evaluate(U, stored["rounds"][i]["tag"])
    for r in range(len(rounds) - 1, st.rounds):
        J = np.array([fit.objective(o, keys, st.margin) for o in outs])
        ok = np.isfinite(J)
        if ok.sum() < 2:
            _say(f"stage {st.name}: fewer than 2 points with every fit statement evaluated; no surrogate round")
            break
        Z = np.array([[o[t] for t in targets] for o, good in zip(outs, ok) if good])
        U_new, pred = fit.propose(np.array(U_all)[ok], Z, targets, batch=st.batch, seed=st.seed + 1000 * (r + 1),
                                  margin_target=st.margin)
        stored["rounds"].append({"tag": f"round {r + 1}", "points": U_new.tolist(), "predicted": pred.tolist()})
        hist_path.write_text(json.dumps(stored))
        evaluate(U_new, f"round {r + 1}")
    J = np.array([fit.objective(o, keys, st.margin) for o in outs])
    X = np.array([lo + u * (hi - lo) for u in U_all])
    extra = [{"origin": g, "objective": j} for g, j in zip(origin, J)]
    report.write_outputs(folder / "outputs.csv", names, X, outs, extra=extra)
    if not np.isfinite(J).any():
        raise BadInput(f"stage {st.name}: no point had every fit statement evaluated (all runs failed?)")
    best = int(np.nanargmin(J))
    best_point = {**dict(zip(names, map(float, X[best]))), **fixed}
    result: dict[str, Any] = {
        "fit_set": keys, "reasons": reasons, "parameters": names, "fixed": st.fixed,
        "best": {"point": best_point, "objective": float(J[best]), "origin": origin[best],
                 # within 1 % of its range from an end: the fit wanted to go further
                 "at_bound": [n for n, u in zip(names, U_all[best]) if u <= 0.01 or u >= 0.99],
                 "outputs": {t: outs[best].get(t) for t in targets}},
        "points_run": len(outs),
        "reach": _reach(outs, keys),
    }
    if st.holdout:
        all_probes = study.probes([f"{k}.margin" for k in study.statements()])
        cases, keys_ = study.build_cases([best_point], all_probes)
        summ = run.run(cases)
        verdicts = study.verdicts(keys_[0], summ, all_probes)
        result["verdicts"] = [{"key": v.key, "agrees": v.agrees, "ours": v.ours, "margin": v.margin,
                               "fit": v.key in keys} for v in verdicts]
        from cosim.paper_comparison import fit_scores

        result["scores"] = fit_scores(verdicts, keys)
    if st.write:
        result["written"] = [str(p) for p in write_paper_scenarios(study, st, best_point, keys)]
    (folder / "fit.json").write_text(json.dumps(result, indent=1, default=str))
    (folder / "fit.md").write_text(_fit_markdown(study, st, result))
    return result


def _fit_markdown(study: Study, st: FitStage, res: Mapping[str, Any]) -> str:
    lines = [f"# Paper configuration: stage `{st.name}` of `{study.path}`", "",
             f"Fit set (chosen before fitting, `{st.fit_set}`):", ""]
    lines += [f"- `{k}`: {res['reasons'].get(k, '')}" for k in res["fit_set"]]
    b = res["best"]
    lines += ["", f"Best of {res['points_run']} points run: objective {b['objective']:.4g} ({b['origin']}).", "",
              "| parameter | value | range | at a bound |", "|---|---|---|---|"]
    for n, x in b["point"].items():
        par = study.spec.parameters[n]
        shown = par.choice(x) if par.choices is not None else f"{x:.6g}"
        lo, hi = par.bounds()
        lines.append(f"| {n} | {shown} | {lo:g} .. {hi:g} | {'yes' if n in b['at_bound'] else ''} |")
    lines.append("")
    lines.append("'at a bound': within 1 % of the range from an end (the fit would have gone further).")
    if res.get("reach"):
        lines += ["", f"Can an admissible choice meet each fit statement? Over all {res['points_run']} points run:", "",
                  "| fit statement | points agreeing | best margin (> 0 agrees) | smallest relative error to the paper |",
                  "|---|---|---|---|"]
        for k, r in res["reach"].items():
            m = "n/a" if r["best_margin"] is None else f"{r['best_margin']:.3g}"
            e = "n/a" if r["smallest_abs_error"] is None else f"{100 * r['smallest_abs_error']:.0f} %"
            lines.append(f"| {k} | {r['agreeing_points']} of {r['points']} | {m} | {e} |")
    if res.get("scores"):
        lines += ["", *res["scores"], "", "| statement | agrees | ours | fit set |", "|---|---|---|---|"]
        for v in res["verdicts"]:
            mark = {True: "yes", False: "**no**", None: "no data"}[v["agrees"]]
            lines.append(f"| {v['key']} | {mark} | {v['ours'].replace('|', '/')} | {'fit' if v['fit'] else ''} |")
    if res.get("written"):
        lines += ["", "Written: " + ", ".join(f"`{p}`" for p in res["written"])]
    return "\n".join(lines) + "\n"


_SWEEP_FILES = {"diameter": "pipe-diameter", "length": "pipe-length", "chamber": "gas-chamber-length",
                "slack": "gas-chamber-length-slack"}


def _reach(outs: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Per fit statement, over every point run: how many agreed, the best margin and the
    smallest relative error to the paper's number (where it gives one): whether any
    admissible choice reaches it."""
    out = {}
    for k in keys:
        agree = [o.get(f"{k}.agrees") for o in outs]
        margins = [m for o in outs if isinstance(m := o.get(f"{k}.margin"), (int, float)) and math.isfinite(m)]
        errors = [abs(e) for o in outs if isinstance(e := o.get(f"{k}.error"), (int, float)) and math.isfinite(e)]
        out[k] = {"agreeing_points": sum(a in (1, 1.0, True) for a in agree), "points": len(outs),
                  "best_margin": max(margins) if margins else None,
                  "smallest_abs_error": min(errors) if errors else None}
    return out


def write_paper_scenarios(study: Study, st: FitStage, point: Mapping[str, float], keys: Sequence[str]) -> list[Path]:
    """The fitted configuration as scenario files (one per barrier) and the paper's sweeps on
    them (sweeps/<name>.yaml), into the stage's ``write`` folder; returns the files."""
    import yaml

    from cosim.sweep import set_path

    folder = (study.folder / st.write).resolve()
    mine = "# Paper configuration fitted by `cosim sensitivity"
    for b in study.bases:
        old = folder / f"{b}.yaml"
        if old.exists() and not old.read_text().startswith(mine):
            raise BadInput(f"stage {st.name}: {old} exists and was not written by a fit: it is kept; "
                           "choose another 'write' folder")
        if old.exists():
            _say(f"stage {st.name}: replacing the earlier fit's {old}")
    (folder / "sweeps").mkdir(parents=True, exist_ok=True)
    values: dict[str, Any] = {}
    for n, x in point.items():
        values.update(study.spec.parameters[n].values(float(x)))
    ev = {p[len(EVALUATION_PREFIX):]: v for p, v in values.items() if p.startswith(EVALUATION_PREFIX)}
    header = [f"{mine} {study.path}` (stage {st.name}):",
              f"# the unstated choices inside their ranges that best meet the fit set {list(keys)}",
              f"# ({st.fit_set}). Nominal scenarios stay in scenarios/; see {st.name}/fit.md of the study.",
              "# Fitted values: " + ", ".join(
                  f"{n}={study.spec.parameters[n].choice(float(x))}" if study.spec.parameters[n].choices is not None
                  else f"{n}={x:.6g}" for n, x in point.items())]
    written = []
    for b, base in study.bases.items():
        data = json.loads(json.dumps(base))
        for p, v in study.spec.set.items():
            set_path(data, p, v)
        for p, v in values.items():
            if not p.startswith(EVALUATION_PREFIX):
                set_path(data, p, v)
        if "output_interval_s" in ev:  # the ride metric's grid
            set_path(data, "outputs.ride_sample_s", ev["output_interval_s"])
        if "window_start_s" in ev or "window_end_s" in ev:
            w = list((data.get("outputs") or {}).get("ride_window_s") or [None, None])
            set_path(data, "outputs.ride_window_s", [ev.get("window_start_s", w[0]), ev.get("window_end_s", w[1])])
        data["name"] = f"paper-{b}"
        path = folder / f"{b}.yaml"
        path.write_text("\n".join(header) + "\n" + yaml.safe_dump(data, sort_keys=False))
        written.append(path)
    for key, (param, grid, sets, barriers) in study.sweeps.items():
        spec = {"description": f"the paper's {_SWEEP_FILES[key]} sweep on the paper configuration ({st.name})",
                "scenarios": {b: f"../{b}.yaml" for b in barriers if b in study.bases},
                "set": sets, "grid": {param: grid}}
        path = folder / "sweeps" / f"{_SWEEP_FILES[key]}.yaml"
        path.write_text(f"# Written by cosim sensitivity (stage {st.name}); run with cosim sweep.\n"
                        + yaml.safe_dump(spec, sort_keys=False))
        written.append(path)
    if not study.sweeps:
        return written
    # the comparison plan of these sweeps: cosim compare --run <folder>/paper-comparison.yaml
    import os

    plan = {"description": f"the paper's sweeps on the paper configuration ({st.name})",
            "sweeps": {key: f"sweeps/{_SWEEP_FILES[key]}.yaml" for key in study.sweeps},
            "fit_set": os.path.relpath((study.folder / st.fit_set).resolve(), folder)}
    path = folder / "paper-comparison.yaml"
    path.write_text(f"# Written by cosim sensitivity (stage {st.name}): cosim compare --run {path.name}\n"
                    + yaml.safe_dump(plan, sort_keys=False))
    written.append(path)
    return written


# ---------------------------------------------------------------- the whole study
def run_study(study: Study, out: str | Path, *, runner: Callable[..., Any], client: Any = None,
              scheduler: str | None = None, workers: int | None = None, resume: bool = False,
              until: str | None = None, progress: bool = True, only: Sequence[str] | None = None) -> StudyOutcome:
    """Run the study's stages (up to ``until``; only those named in ``only``, if given: a
    Sobol' stage's ``after`` must have run before) into ``out``; see the module docstring.

    runner: the case runner (data, out_dir) -> summary (a module-level function);
    client: an existing dask Client, else ``scheduler`` (address) or a LocalCluster of
    ``workers`` processes; resume: continue the study in ``out``; progress: tqdm bars.
    """
    t0 = time.perf_counter()
    out = Path(out)
    stages = _stages(study, until, only)
    check_folder(study, out, resume=resume)
    total = sum(r["cases_at_most"] for r in plan(study, until=until, only=only))
    if total > study.spec.limits.max_cases:
        raise BadInput(f"{study.where}: the study may run up to {total} cases, above limits.max_cases = "
                       f"{study.spec.limits.max_cases}; raise the limit or shrink the design")
    write_state(study, out)
    outcome = StudyOutcome(out_dir=out)
    from cosim.sweep.execute import cluster_client

    with cluster_client(client, scheduler, workers) as client:
        run = _Runner(study, out, runner, client, progress, outcome)
        for st in stages:
            if isinstance(st, FitStage):
                outcome.best = _fit(study, st, out, run)
            else:
                _screen(study, st, out, run)
            outcome.stages.append(st.name)
    _write_index(study, out, outcome.stages)
    outcome.wall_time_s = time.perf_counter() - t0
    return outcome


def _write_index(study: Study, out: Path, stages: Sequence[str]) -> None:
    lines = [f"# Sensitivity study `{study.path}`", "", study.spec.description, "",
             "| stage | type | report |", "|---|---|---|"]
    kinds = {s.name: s.type for s in study.spec.stages}
    # every stage with results in the folder, this run's and earlier runs' (--only, --stage)
    have = [s.name for s in study.spec.stages if s.name in stages or (out / s.name).is_dir()]
    for s in have:
        rep = "fit.md" if kinds[s] == "fit" else "report.md"
        lines.append(f"| {s} | {kinds[s]} | [{s}/{rep}]({s}/{rep}) |")
    lines += ["", "## Parameters", "", "| parameter | low | high | why |", "|---|---|---|---|"]
    for n, par in study.spec.parameters.items():
        lo, hi = par.bounds()
        why = par.why() if par.choices is None else "choices: " + ", ".join(par.choices)
        lines.append(f"| {n} | {lo:g} | {hi:g} | {why} |")
    (out / "report.md").write_text("\n".join(lines) + "\n")
