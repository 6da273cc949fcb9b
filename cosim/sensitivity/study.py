"""A sensitivity study's cases: which runs each design point needs, and its outputs.

A design point gives each varied parameter a value x. Each point needs a fixed set of
runs (``Probe``): the base scenario of every barrier in every ride variant (for the ride
outputs), and the points of the paper's sweeps the chosen statements read
(cosim.paper_statements.STATEMENT_NEEDS). A run's scenario is the barrier's base, then the
study's ``set``, then the probe's own settings (variant, sweep set, swept value), then the
point's parameter values. Runs with the same scenario are one case (content-addressed
ids: ``<barrier>-<sha1 of the case data>``), so points share them and a resumed study
finds them done. Execution, resume and result files are cosim.sweep's (run_sweep,
ResultStore); outputs are computed from the cases' summaries (case.json).

Output names: ``<barrier>.<variant>.<metric>`` for the ride (EF, CF_BA, CF_BD, CF_AA,
CF_PA, peak_bounce_acc in m/s2, breakdowns = number of stop episodes, cyl<i>.top_mm /
cyl<i>.bottom_mm = cylinder i's overlap with its top / bottom stop, mm, negative = the
clearance it kept), and ``<statement>.margin`` (signed distance to the statement's
criterion, > 0 agrees), ``<statement>.error`` (relative error to the paper's number, where
it gives one) and ``<statement>.<metric>`` (the numbers behind it) for the paper's
statements.
"""
from __future__ import annotations

import copy
import dataclasses
import fnmatch
import hashlib
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from cosim.errors import Problem, ScenarioError
from cosim.observers.ride import DEFAULT_SAMPLE_INTERVAL_S
from cosim.paper_statements import (
    CASE_METRIC_COLUMNS,
    STATEMENT_NEEDS,
    SWEEP_PARAMS,
    SweepData,
    compare,
)
from cosim.sensitivity.spec import EVALUATION_PREFIX, SensitivitySpec, select
from cosim.sweep import Case, get_path, load_sweep, set_path

__all__ = [
    "Probe",
    "Study",
    "RIDE_METRICS",
    "NUMERIC_STATEMENTS",
    "ride_output_names",
    "statement_output_names",
    "read_summaries",
]

RIDE_METRICS = ("EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc", "breakdowns",
                *(f"cyl{i}.{s}_mm" for i in range(1, 7) for s in ("top", "bottom")))
# statements with a number of the paper: they also have an .error output
NUMERIC_STATEMENTS = ("d15_trapezoid", "d15_step", "peak_acc_40")
# the column holding a case's probe label in sweep.csv; parameter columns are "x.<name>"
PROBE_COLUMN = "probe"


@dataclass(frozen=True)
class Probe:
    """One run a design point needs.

    label: unique name (``ride.<barrier>.<variant>`` or ``<sweep>.<barrier>.<value>``);
    barrier: the base scenario's name; sets: (dotted path, value) applied after the
    study's set; sweep: the paper sweep key (None for ride probes); value: the swept
    value (m); variant: the ride variant.
    """

    label: str
    barrier: str
    sets: tuple[tuple[str, Any], ...]
    sweep: str | None = None
    value: float | None = None
    variant: str | None = None


def ride_output_names(barrier: str, variant: str) -> list[str]:
    """The ride outputs of one barrier and variant."""
    return [f"{barrier}.{variant}.{m}" for m in RIDE_METRICS]


def statement_output_names(key: str) -> list[str]:
    """The outputs of one statement known before any run (its metrics come with the results)."""
    return [f"{key}.margin"] + ([f"{key}.error"] if key in NUMERIC_STATEMENTS else [])


def _case_hash(data: Mapping[str, Any]) -> str:
    return hashlib.sha1(json.dumps(data, sort_keys=True, default=repr).encode()).hexdigest()


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _read_text(path: Path, where: str, loc: str) -> str:
    try:
        return path.read_text()
    except OSError as exc:
        raise ScenarioError(where, [Problem(loc, f"cannot read {path}: {exc.strerror}")]) from exc


def read_summaries(out_dir: Path, case_ids: Iterable[str]) -> dict[str, dict[str, Any] | None]:
    """case id -> its summary (None: not run, or not ok) from out_dir/cases/<id>/case.json."""
    out: dict[str, dict[str, Any] | None] = {}
    for cid in case_ids:
        path = out_dir / "cases" / cid / "case.json"
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError):
            out[cid] = None
            continue
        out[cid] = rec.get("summary") if rec.get("status") == "ok" else None
    return out


class Study:
    """A loaded study: its spec, base scenarios and the paper sweeps it runs.

    spec: the parsed study; path: its file (relative paths are relative to it);
    runner_name: MODULE:FUNCTION of the case runner (part of the fingerprint);
    known_keys: the hook that vouches for scenario fields a base leaves at their default
    (cosim.sweep.runner.scenario_known_keys for the co-simulation; None: every path must
    exist in the base); prepare: validates and normalises case data (the co-simulation's
    cosim.sweep.runner.prepare_cases), or None.
    """

    def __init__(self, spec: SensitivitySpec, path: str | Path, *, runner_name: str,
                 known_keys: Callable[[Mapping[str, Any], tuple[str, ...]], Iterable[str]] | None = None,
                 prepare: Callable[..., list[Case]] | None = None) -> None:
        self.spec = spec
        self.path = Path(path)
        self.where = str(path)
        self.folder = self.path.resolve().parent
        self.runner_name = runner_name
        self.known_keys = known_keys
        self.prepare = prepare
        self._texts: dict[str, str] = {}
        self.sources = {name: (self.folder / rel).resolve() for name, rel in spec.scenarios.items()}
        self.bases: dict[str, dict[str, Any]] = {}
        problems: list[Problem] = []
        for name, src in self.sources.items():
            text = _read_text(src, self.where, f"scenarios.{name}")
            self._texts[f"scenario {name}"] = text
            try:
                data = yaml.safe_load(text)
            except yaml.YAMLError as exc:
                problems.append(Problem(f"scenarios.{name}", f"{src} is not valid YAML: {exc}"))
                continue
            if not isinstance(data, dict):
                problems.append(Problem(f"scenarios.{name}", f"{src} is not a mapping"))
                continue
            self.bases[name] = data
        if problems:
            raise ScenarioError(self.where, problems)
        self.sweeps: dict[str, tuple[str, list[float], dict[str, Any], list[str]]] = {}
        for key, ps in spec.outputs.paper_sweeps().items():
            self.sweeps[key] = self._load_sweep(key, ps)
        for st in spec.stages:
            if getattr(st, "fit_set", None):
                self._texts[f"fit set {st.name}"] = _read_text(self.folder / st.fit_set, self.where,
                                                               f"stages.{st.name}.fit_set")
        self._check_paths()

    # ------------------------------------------------------------ loading
    def _load_sweep(self, key: str, ps: Any) -> tuple[str, list[float], dict[str, Any], list[str]]:
        loc = f"outputs.paper.{key}"
        file = (self.folder / ps.sweep).resolve()
        self._texts[f"sweep {key}"] = _read_text(file, self.where, loc)
        sw = load_sweep(file)
        param = SWEEP_PARAMS[key]
        if sw.grid is None or list(sw.grid) != [param]:
            raise ScenarioError(self.where, [Problem(loc, f"{file} must sweep exactly one path, {param}, as a grid "
                                                     f"(it sweeps {sw.swept_paths()})")])
        missing = sorted(set(sw.scenarios) - set(self.bases))
        if missing:
            raise ScenarioError(self.where, [Problem(loc, f"{file} runs scenarios {missing}, which the study has no "
                                                     f"base for (its barriers: {', '.join(self.bases)})")])
        grid = [float(v) for v in sw.grid[param]]
        if ps.values is not None:
            bad = [v for v in ps.values if not any(math.isclose(v, g, rel_tol=1e-9) for g in grid)]
            if bad:
                raise ScenarioError(self.where, [Problem(f"{loc}.values", f"{bad} are not in {file}'s grid {grid}")])
            grid = [float(v) for v in ps.values]
        return param, grid, {**sw.set, **ps.set}, list(sw.scenarios)

    def _check_paths(self) -> None:
        spec = self.spec
        problems: list[Problem] = []
        sweep_paths: dict[str, str] = {}
        for key, (param, _, sets, _) in self.sweeps.items():
            sweep_paths.update({param: f"outputs.paper.{key} (its grid)"})
            sweep_paths.update({p: f"outputs.paper.{key} (its set)" for p in sets})
        variant_paths = {p: f"outputs.ride.variants.{v}" for v, sets in
                         (spec.outputs.ride.variants.items() if spec.outputs.ride else []) for p in sets}
        where_set = {p: "set" for p in spec.set}
        for name, par in spec.parameters.items():
            for p in par.set_paths():
                clash = sweep_paths.get(p) or variant_paths.get(p)
                if clash:
                    problems.append(Problem(f"parameters.{name}", f"{p} is also set by {clash}: a varied "
                                            "parameter must not be overwritten by a probe"))
        every = {**where_set, **sweep_paths, **variant_paths,
                 **{p: f"parameters.{n}" for n, par in spec.parameters.items() for p in par.set_paths()}}
        for path, loc in every.items():
            if path.startswith(EVALUATION_PREFIX):
                key = path[len(EVALUATION_PREFIX):]
                from cosim.sensitivity.runner import EVALUATION_KEYS

                if key not in EVALUATION_KEYS or "." in key:
                    problems.append(Problem(loc, f"{path}: valid evaluation paths: "
                                            f"{', '.join(EVALUATION_PREFIX + k for k in EVALUATION_KEYS)}"))
                continue
            for name, base in self.bases.items():
                why = self._path_problem(base, path)
                if why:
                    problems.append(Problem(loc, f"{path} in scenario {name!r}: {why}"))
        if problems:
            raise ScenarioError(self.where, problems)

    def _path_problem(self, base: Mapping[str, Any], path: str) -> str | None:
        segs = path.split(".")
        node: Any = base
        for i, seg in enumerate(segs):
            if isinstance(node, list):
                if seg.isdigit() and int(seg) < len(node):
                    node = node[int(seg)]
                    continue
                return f"{'.'.join(segs[:i])} is a list of {len(node)}: {seg!r} must be an index 0..{len(node) - 1}"
            if not isinstance(node, Mapping):
                return f"{'.'.join(segs[:i])} is a value, nothing under it to address with {seg!r}"
            if seg in node:
                node = node[seg]
                continue
            extra = sorted(set(self.known_keys(base, tuple(segs[:i])))) if self.known_keys else []
            if seg in extra:
                return None  # a field the base leaves at its default: created when set
            choices = ", ".join(sorted({*map(str, node), *extra})) or "(none)"
            return f"no {seg!r} under {'.'.join(segs[:i]) or 'the top level'}; valid choices there: {choices}"
        return None

    # ------------------------------------------------------------ identity
    def fingerprint_parts(self) -> dict[str, str]:
        """Part name -> digest of what decides the study's cases and outputs."""
        spec = self.spec.model_dump(mode="json")
        parts = {f"{k}": _sha(json.dumps(spec[k], sort_keys=True)) for k in spec if k not in ("description", "parameters")}
        for name, par in self.spec.parameters.items():
            parts[f"parameters.{name}"] = _sha(json.dumps([par.model_dump(mode="json"), par.bounds()], sort_keys=True))
        parts.update({k: _sha(t) for k, t in self._texts.items()})
        parts["runner"] = _sha(self.runner_name)
        return parts

    def nominal(self, name: str, barrier: str | None = None) -> float | str | None:
        """The parameter's value in the base scenario (its x, or a choice's name), from the
        base or the parameter models' defaults; None if no single value gives it."""
        par = self.spec.parameters[name]
        base = self.bases[barrier or next(iter(self.bases))]

        def value(path: str) -> Any:
            if path.startswith(EVALUATION_PREFIX):
                key = path[len(EVALUATION_PREFIX):]
                w = (base.get("outputs") or {}).get("ride_window_s") or [None, None]
                m = base.get("master") or {}
                return {"window_start_s": w[0] if w[0] is not None else m.get("start_time_s", 0.0),
                        "window_end_s": w[1] if w[1] is not None else m.get("end_time_s"),
                        "output_interval_s": (base.get("outputs") or {}).get("ride_sample_s", DEFAULT_SAMPLE_INTERVAL_S)}.get(key)
            try:
                return get_path(base, path)
            except ValueError:
                pass
            head, _, field = path.rpartition(".")
            if head == "units.chassis.parameters":
                from chassis.params import ChassisParameters as M
            elif head == "units.hydraulics.parameters":
                from fmus.params import CircuitParameters as M
            else:
                return None
            f = M.model_fields.get(field)
            return None if f is None else f.default

        if par.choices is not None:
            for cname, sets in par.choices.items():
                if all(value(p) == v for p, v in sets.items()):
                    return cname
            return None
        xs = [m.invert(value(p)) for p, m in par.targets().items()]
        if not xs or any(x is None for x in xs):
            return None
        return xs[0] if all(math.isclose(x, xs[0], rel_tol=1e-6) for x in xs) else None

    def ranges_markdown(self) -> list[str]:
        """The parameters as a markdown table: name, paths, low, high, nominal, why."""
        out = ["| parameter | sets | low | high | nominal | why (range) |", "|---|---|---|---|---|---|"]
        for n, par in self.spec.parameters.items():
            lo, hi = par.bounds()
            nom = self.nominal(n)
            nom_s = "n/a" if nom is None else nom if isinstance(nom, str) else f"{nom:.4g}"
            if par.choices is not None:
                why = "choices: " + "; ".join(f"{c} = " + ", ".join(f"{v:g}" if isinstance(v, float) else str(v)
                                                                    for v in sets.values())
                                              for c, sets in par.choices.items())
                rng = ("-", "-")
            else:
                why, rng = par.why(), (f"{lo:.4g}", f"{hi:.4g}")
            paths = ", ".join(f"`{p.split('.')[-1]}`" for p in par.set_paths())
            out.append(f"| {n} | {paths} | {rng[0]} | {rng[1]} | {nom_s} | {why.replace('|', '/')} |")
        return out

    # ------------------------------------------------------------ outputs and probes
    def ride_probes(self) -> list[Probe]:
        """A probe per barrier and ride variant."""
        ride = self.spec.outputs.ride
        if ride is None:
            return []
        return [Probe(f"ride.{b}.{v}", b, tuple(sets.items()), variant=v)
                for b in self.bases for v, sets in ride.variants.items()]

    def statement_probes(self, key: str) -> list[Probe] | None:
        """The probes statement ``key`` reads, or None if the study cannot evaluate it."""
        out = []
        # the barrier comparison takes whichever of the sweeps the study runs
        needs = [n for n in STATEMENT_NEEDS[key] if key != "step_smoother" or n[0] in self.sweeps]
        for sweep, barrier, values in needs:
            if sweep == "slack" and sweep not in self.sweeps:
                sweep = "chamber"
            if sweep not in self.sweeps or barrier not in self.bases:
                return None
            param, grid, sets, barriers = self.sweeps[sweep]
            if barrier not in barriers:
                return None
            if values is None:
                vals = grid
            elif isinstance(values, tuple):
                vals = [g for g in grid if values[0] - 1e-12 <= g <= values[1] + 1e-12]
            else:
                vals = [g for g in grid if any(math.isclose(g, v, rel_tol=1e-9) for v in values)]
                if len(vals) < len(values):
                    return None
            if not vals:
                return None
            out += [Probe(f"{sweep}.{barrier}.{v!r}", barrier, (*sets.items(), (param, v)), sweep=sweep, value=v)
                    for v in vals]
        return out or None

    def statements(self) -> list[str]:
        """The statement keys this study can evaluate."""
        return [k for k in STATEMENT_NEEDS if self.statement_probes(k) is not None]

    def output_names(self) -> list[str]:
        """Every output known before the runs (statement metrics come with the results)."""
        names = [n for p in self.ride_probes() for n in ride_output_names(p.barrier, p.variant)]
        return names + [n for k in self.statements() for n in statement_output_names(k)]

    def wanted_statements(self, patterns: Sequence[str]) -> list[str]:
        """The statements some pattern asks for (by an output name or the statement's key)."""
        def named(key: str, p: str) -> bool:  # <key>.<metric> with the key written out (no wildcard in it)
            head = p.split(".", 1)[0]
            return not any(c in head for c in "*?[") and fnmatch.fnmatchcase(key, head)

        return [k for k in self.statements()
                if select(statement_output_names(k), list(patterns)) or any(named(k, p) for p in patterns)]

    def probes(self, patterns: Sequence[str]) -> list[Probe]:
        """The probes the outputs matching ``patterns`` need (each once, in a stable order)."""
        out: dict[str, Probe] = {}
        for p in self.ride_probes():
            if select(ride_output_names(p.barrier, p.variant), list(patterns)):
                out.setdefault(p.label, p)
        for k in self.wanted_statements(patterns):
            for p in self.statement_probes(k) or []:
                out.setdefault(p.label, p)
        return list(out.values())

    # ------------------------------------------------------------ cases
    def case_data(self, point: Mapping[str, float], probe: Probe) -> dict[str, Any]:
        """The scenario data (plus 'evaluation') of one probe at one design point.

        point: parameter name -> sampled x (parameters not in it keep their base value).
        """
        data = copy.deepcopy(self.bases[probe.barrier])
        for p, v in self.spec.set.items():
            set_path(data, p, copy.deepcopy(v))
        for p, v in probe.sets:
            set_path(data, p, copy.deepcopy(v))
        for name, x in point.items():
            for p, v in self.spec.parameters[name].values(float(x)).items():
                set_path(data, p, copy.deepcopy(v))
        return data

    def build_cases(self, points: Sequence[Mapping[str, float]], probes: Sequence[Probe]
                    ) -> tuple[list[Case], list[dict[str, str]]]:
        """The unique cases of these points and probes, and per point probe label -> case id.

        Raises ScenarioError (exit 2) naming the point and probe of a case that is not a
        valid scenario (with the co-simulation runner), before anything runs.
        """
        raw: dict[str, tuple[dict[str, Any], Probe, Mapping[str, float]]] = {}
        keys: list[dict[str, str]] = []
        for i, point in enumerate(points):
            row = {}
            for probe in probes:
                data = self.case_data(point, probe)
                h = _case_hash(data)
                raw.setdefault(h, (data, probe, point))
                row[probe.label] = h
            keys.append(row)
        final: dict[str, str] = {}
        cases: dict[str, Case] = {}
        todo = []
        for h, (data, probe, point) in raw.items():
            ev = data.pop("evaluation", None)
            values = {PROBE_COLUMN: probe.label, **{f"x.{n}": float(x) for n, x in point.items()}}
            todo.append((h, ev, Case(scenario=probe.barrier, values=values, data=data,
                                     source=self.sources[probe.barrier], case_id=h)))
        if self.prepare is not None and todo:
            prepared = self.prepare([c for _, _, c in todo], where=self.where)
            todo = [(h, ev, c) for (h, ev, _), c in zip(todo, prepared)]
        for h, ev, c in todo:
            data = dict(c.data)
            if ev:
                data["evaluation"] = ev
            cid = f"{c.scenario}-{_case_hash(data)[:16]}"
            final[h] = cid
            cases.setdefault(cid, dataclasses.replace(c, data=data, case_id=cid))
        return list(cases.values()), [{label: final[h] for label, h in row.items()} for row in keys]

    def columns(self) -> list[str]:
        """The sweep.csv parameter columns: the probe label, then x.<parameter>."""
        return [PROBE_COLUMN, *(f"x.{n}" for n in self.spec.parameters)]

    # ------------------------------------------------------------ outputs of a point
    def outputs(self, cases: Mapping[str, str], summaries: Mapping[str, Mapping[str, Any] | None],
                patterns: Sequence[str], probes: Sequence[Probe]) -> dict[str, float]:
        """Output name -> value at one design point (NaN where a run it needs failed).

        cases: probe label -> case id (of this point); summaries: case id -> summary.
        """
        out: dict[str, float] = {}
        for p in self.ride_probes():
            names = select(ride_output_names(p.barrier, p.variant), list(patterns))
            if not names or p.label not in cases:
                continue
            vals = _ride_values(summaries.get(cases[p.label]))
            for n in names:
                out[n] = vals.get(n.split(".", 2)[2], math.nan)
        wanted = self.wanted_statements(patterns)
        if wanted:
            verdicts = {v.key: v for v in self.verdicts(cases, summaries, probes)}
            for k in wanted:
                v = verdicts[k]
                out[f"{k}.margin"] = math.nan if v.margin is None else float(v.margin)
                if k in NUMERIC_STATEMENTS:
                    out[f"{k}.error"] = math.nan if v.error is None else float(v.error)
                for m, x in v.metrics.items():
                    out[f"{k}.{m}"] = float(x)
                out[f"{k}.agrees"] = math.nan if v.agrees is None else float(v.agrees)
        return out


    def verdicts(self, cases: Mapping[str, str], summaries: Mapping[str, Mapping[str, Any] | None],
                 probes: Sequence[Probe]) -> list[Any]:
        """cosim.paper_statements.compare on one point's paper-sweep cases (Verdict list).

        cases: probe label -> case id; summaries: case id -> summary (None: failed)."""
        by_label = {p.label: p for p in probes}
        sweeps: dict[str, SweepData] = {}
        for label, cid in cases.items():
            p = by_label.get(label)
            if p is None or p.sweep is None:
                continue
            row = _sweep_row(p, cid, summaries.get(cid))
            if row is not None:
                sweeps.setdefault(p.sweep, SweepData(folder=None, param=SWEEP_PARAMS[p.sweep])).rows.append(row)
        return compare(sweeps)


def _num(x: Any) -> float:
    try:
        return float(x) if x is not None else math.nan
    except (TypeError, ValueError):
        return math.nan


def _ride_values(summary: Mapping[str, Any] | None) -> dict[str, float]:
    if not summary:
        return {}
    vals = {m: _num(summary.get(m)) for m in ("EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc")}
    episodes = summary.get("breakdown_episodes", summary.get("breakdowns"))
    vals["breakdowns"] = float(len(episodes)) if isinstance(episodes, list) else math.nan
    for s in ("top", "bottom"):
        ov = summary.get(f"{s}_overlap_m")
        for i in range(1, 7):
            vals[f"cyl{i}.{s}_mm"] = _num(ov[i - 1]) * 1e3 if isinstance(ov, list) and len(ov) == 6 else math.nan
    return vals


def _sweep_row(probe: Probe, case_id: str, summary: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """A cosim.paper_statements row of one ok case (None for a failed one)."""
    if not summary:
        return None
    row: dict[str, Any] = {SWEEP_PARAMS[probe.sweep]: float(probe.value), "scenario": probe.barrier, "case": case_id}
    for k in ("EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc"):
        row[k] = _num(summary.get(k))
    episodes = summary.get("breakdown_episodes", summary.get("breakdowns"))
    row["breakdowns"] = list(episodes) if isinstance(episodes, list) else []
    for k in CASE_METRIC_COLUMNS:
        row[k] = summary.get(k)
    return row

