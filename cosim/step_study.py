"""The step-size study: accuracy and cost of each algorithm across macro steps.

For each (algorithm, extrapolation, macro step) the scenario is run and compared with a
reference run (default: ``iterative`` at the smallest macro step). A variable-step
algorithm (``adaptive``) runs with the macro step as its largest step; ``mean_step_s``
and ``rejected_steps`` say what it took. A macro step below the chassis' physics step
shortens the physics step to it. The error is the
normalised RMS of the hull's bounce acceleration (m/s2) and pitch acceleration (rad/s2)
resampled onto a common grid (step H = the largest macro step of the study, from the
start time up to the shorter run's end) as means over each grid interval:

    a_k = (v(t_k) - v(t_k - H)) / H   from the hull's ``chassis.hull.vz`` / ``.pitch_rate``
    e_s = rms(a_run - a_ref) / rms(a_ref),   error = sqrt((e_BA^2 + e_AA^2) / 2)

Why means from the velocity: a run at macro step h reports accelerations as means over
its own steps (``hull.az`` is the integrator's dv/h), so interpolating them onto a grid
compares a 10 ms mean of one run with a 0.25 ms mean of the other: at an end-stop impact
that difference is large even between two exact runs. The velocity is continuous and
sampled at every communication point, and its difference over H is the exact mean of
the acceleration the integrator applied, the same quantity in every run. (Runs without
the velocities fall back to interpolating the accelerations.)

(a signal the reference does not excite, rms < 1e-9, is left out of the mean).

Also reported: EF and its deviation from the reference, the interface energy residual
(J, sum over ports of |running total| at the end), the master's wall time (s), and the
status: ``ok``, ``diverged`` (the run stopped: non-finite or exploding state, a unit
error; detected by the run, never a crash of the study), ``failed`` (any other error
inside the run, message kept) or ``refused`` (the combination is not possible, e.g.
iterative with a unit that cannot roll back).
"""
from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import BadInput, RunFailed, ScenarioError
from cosim.run import RunSummary, run_scenario
from cosim.scenario import ALGORITHMS, EXTRAPOLATIONS, Scenario

__all__ = [
    "SIGNALS",
    "STEPS_COLUMNS",
    "StudyResult",
    "interval_means",
    "normalised_rms_error",
    "run_study",
    "write_study",
    "largest_step_within",
]

SIGNALS = ("chassis.hull.az", "chassis.hull.pitch_acc")
# the velocity whose change over a grid interval is each signal's mean there
VELOCITIES = {"chassis.hull.az": "chassis.hull.vz", "chassis.hull.pitch_acc": "chassis.hull.pitch_rate"}
_SIGNAL_FLOOR = 1e-9
STEPS_COLUMNS = ["algorithm", "extrapolation", "macro_step_s", "error", "error_BA", "error_AA", "ef",
                 "ef_deviation", "energy_residual_J", "wall_time_s", "wall_time_per_step_us", "steps",
                 "mean_step_s", "rejected_steps", "status", "message"]


def normalised_rms_error(t_run: Sequence[float], y_run: Sequence[float], t_ref: Sequence[float],
                         y_ref: Sequence[float], grid: np.ndarray) -> float:
    """rms(run - ref) / rms(ref) on grid (both linearly interpolated onto it).

    NaN when the reference signal is numerically zero (rms below 1e-9 in its SI unit):
    a signal the run does not excite carries no accuracy information.
    """
    a = np.interp(grid, np.asarray(t_run, float), np.asarray(y_run, float))
    b = np.interp(grid, np.asarray(t_ref, float), np.asarray(y_ref, float))
    return _nrms(a, b)


def _nrms(a: np.ndarray, b: np.ndarray) -> float:
    """rms(a - b) / rms(b); NaN when b is numerically zero."""
    den = math.sqrt(float(np.mean(b * b)))
    if not math.isfinite(den) or den < _SIGNAL_FLOOR:
        return math.nan
    return math.sqrt(float(np.mean((a - b) ** 2))) / den


@dataclass
class StudyResult:
    """rows: one dict per case (STEPS_COLUMNS); reference: the reference run's summary."""

    rows: list[dict[str, Any]]
    reference: RunSummary
    reference_case: dict[str, Any]
    grid_step_s: float

    def frame(self):
        import pandas as pd

        return pd.DataFrame(self.rows, columns=STEPS_COLUMNS)


def _variant(scenario: Scenario, algorithm: str, extrapolation: str, h: float) -> Scenario:
    """The scenario at macro step h (s) with algorithm / extrapolation (its own options kept
    when it is the scenario's algorithm). A variable-step algorithm (adaptive) takes h as its
    largest step, on the scenario's base tick (or h if shorter). A step below a chassis'
    physics step shortens that to h (the chassis must divide the communication step)."""
    from cosim.algorithms.registry import ALGORITHMS as _ALG

    cur = scenario.master.algorithm
    spec = cur.model_dump(mode="json") if cur.type == algorithm else {"type": algorithm}
    over: dict[str, Any] = {"master.extrapolation": extrapolation}
    if getattr(_ALG[algorithm], "variable_step", False):
        tick = min(h, scenario.master.macro_step_s)
        spec["max_step_s"] = h
        for key in ("min_step_s", "initial_step_s"):
            if spec.get(key) is not None and spec[key] > h:
                spec[key] = None
        over["master.macro_step_s"] = tick
    else:
        tick = over["master.macro_step_s"] = h
    over["master.algorithm"] = spec
    for u in scenario.unit_instances():
        step = getattr(getattr(u.spec, "parameters", None), "physics_step_s", None)
        if u.spec.rides and step is not None and tick < step - 1e-15:
            over[f"units.{u.key}.parameters.physics_step_s"] = tick
    return scenario.with_overrides(over)


def _one(scenario: Scenario, units_factory: Callable[[Scenario], Mapping[str, Any]] | None,
         progress: bool) -> tuple[RunSummary | None, str, str]:
    try:
        s = run_scenario(scenario, None, units=units_factory(scenario) if units_factory else None,
                         progress=progress, plots=False, keep_series=["time", *SIGNALS, *VELOCITIES.values()])
    except ScenarioError:
        raise
    except BadInput as exc:  # e.g. CapabilityError: this combination cannot run
        return None, "refused", str(exc)
    if s.ok or s.status in ("interrupted", "diverged"):
        status = s.status
    else:  # a unit error (e.g. an FMU discarding the step) is how a run diverges; anything else failed
        status = "diverged" if s.stop_reason == "stopped" else "failed"
    return s, status, s.message


def run_study(
    scenario: Scenario,
    *,
    macro_steps: Sequence[float],
    algorithms: Sequence[str],
    extrapolations: Sequence[str] = ("constant",),
    reference: tuple[str, str, float] | None = None,
    units_factory: Callable[[Scenario], Mapping[str, Any]] | None = None,
    progress: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> StudyResult:
    """Run every case and compare it with the reference.

    macro_steps: steps (s, > 0); algorithms: names in ALGORITHMS; extrapolations: names in
    EXTRAPOLATIONS; reference: (algorithm, extrapolation, macro step) or None for
    ('iterative', first extrapolation, smallest step); units_factory: builds fresh units
    for a scenario (tests); on_row: called with each finished row.
    Raises BadInput for bad arguments, RunFailed if the reference run does not finish.
    """
    steps = sorted({float(h) for h in macro_steps})
    if not steps or any(not (math.isfinite(h) and h > 0) for h in steps):
        raise BadInput(f"--macro-steps must be positive numbers of seconds, got {list(macro_steps)}")
    for a in algorithms:
        if a not in ALGORITHMS:
            raise BadInput(f"--algorithms: unknown algorithm {a!r}; valid: {', '.join(ALGORITHMS)}")
    for e in extrapolations:
        if e not in EXTRAPOLATIONS:
            raise BadInput(f"--extrapolations: unknown extrapolation {e!r}; valid: {', '.join(EXTRAPOLATIONS)}")
    span = scenario.master.end_time_s - scenario.master.start_time_s
    if steps[-1] > span:
        raise BadInput(f"--macro-steps: {steps[-1]} s is longer than the scenario's run ({span} s)")
    ref_case = reference or ("iterative", extrapolations[0], steps[0])
    ref_sc = _variant(scenario, *ref_case)
    ref, ref_status, ref_msg = _one(ref_sc, units_factory, progress)
    if ref_status == "refused":
        raise BadInput(f"reference run {ref_case[0]}/{ref_case[1]} at {ref_case[2]:g} s cannot run: {ref_msg}; "
                       "pick another with --reference ALGORITHM[/EXTRAPOLATION][@STEP]")
    if ref is None or ref_status != "ok":
        raise RunFailed(f"reference run {ref_case[0]}/{ref_case[1]} at {ref_case[2]:g} s did not finish "
                        f"({ref_status}): {ref_msg}")
    grid_h = steps[-1]
    rows = []
    for alg in algorithms:
        for ex in extrapolations:
            for h in steps:
                if (alg, ex, h) == tuple(ref_case):
                    s, status, msg = ref, "ok", ""
                else:
                    try:
                        variant = _variant(scenario, alg, ex, h)
                    except ScenarioError as exc:  # e.g. adaptive gauss-seidel with linear extrapolation
                        s, status, msg = None, "refused", "; ".join(p.message for p in exc.problems) or str(exc)
                    else:
                        s, status, msg = _one(variant, units_factory, progress)
                row = _row(alg, ex, h, s, status, msg, ref, scenario, grid_h)
                rows.append(row)
                if on_row is not None:
                    on_row(row)
    return StudyResult(rows=rows, reference=ref, reference_case={"algorithm": ref_case[0],
                       "extrapolation": ref_case[1], "macro_step_s": ref_case[2]}, grid_step_s=grid_h)


def _row(alg: str, ex: str, h: float, s: RunSummary | None, status: str, msg: str, ref: RunSummary,
         scenario: Scenario, grid_h: float) -> dict[str, Any]:
    row: dict[str, Any] = {c: math.nan for c in STEPS_COLUMNS}
    row.update(algorithm=alg, extrapolation=ex, macro_step_s=h, status=status, message=msg.splitlines()[0] if msg else "")
    if s is None:
        row["steps"] = 0
        return row
    state = s.master.get("algorithm_state") or {}
    row.update(ef=s.EF, energy_residual_J=s.energy_residual_J, wall_time_s=s.wall_time_s, steps=s.steps,
               wall_time_per_step_us=1e6 * s.wall_time_s / s.steps if s.steps else math.nan,
               mean_step_s=s.simulated_time_s / s.steps if s.steps else math.nan,
               rejected_steps=state.get("rejected", 0))
    if status != "ok":
        return row
    row["ef_deviation"] = s.EF - ref.EF
    t0 = scenario.master.start_time_s
    t_end = min(s.series["time"][-1], ref.series["time"][-1])
    grid = t0 + grid_h * np.arange(int(math.floor((t_end - t0) / grid_h + 1e-9)) + 1)
    errs = [_signal_error(s, ref, c, grid) for c in SIGNALS]
    row["error_BA"], row["error_AA"] = errs
    finite = [e for e in errs if math.isfinite(e)]
    row["error"] = math.sqrt(sum(e * e for e in finite) / len(finite)) if finite else math.nan
    return row


def interval_means(t: Sequence[float], v: Sequence[float], grid: np.ndarray) -> np.ndarray:
    """Means of dv/dt over each interval of ``grid`` (len(grid) - 1 values): differences of v
    interpolated linearly at the grid points, over the interval lengths."""
    vg = np.interp(grid, np.asarray(t, float), np.asarray(v, float))
    return np.diff(vg) / np.diff(grid)


def _signal_error(s: RunSummary, ref: RunSummary, c: str, grid: np.ndarray) -> float:
    vel = VELOCITIES.get(c)
    if vel in s.series and vel in ref.series and len(grid) >= 2:
        return _nrms(interval_means(s.series["time"], s.series[vel], grid),
                     interval_means(ref.series["time"], ref.series[vel], grid))
    return normalised_rms_error(s.series["time"], s.series[c], ref.series["time"], ref.series[c], grid)


def largest_step_within(rows: Sequence[Mapping[str, Any]], target_error: float) -> dict[tuple[str, str], float]:
    """Per (algorithm, extrapolation): the largest macro step whose run is ok with error <= target
    and every smaller step also within it (NaN if none)."""
    out: dict[tuple[str, str], float] = {}
    keys = list(dict.fromkeys((r["algorithm"], r["extrapolation"]) for r in rows))
    for k in keys:
        best = math.nan
        for r in sorted((r for r in rows if (r["algorithm"], r["extrapolation"]) == k), key=lambda r: r["macro_step_s"]):
            if r["status"] == "ok" and r["error"] <= target_error:
                best = r["macro_step_s"]
            else:
                break
        out[k] = best
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def write_study(result: StudyResult, out_dir: Path, *, target_error: float = 0.1) -> dict[str, Path]:
    """Write steps.csv, steps.md (markdown table), reference.json and the two plots."""
    out_dir.mkdir(parents=True, exist_ok=True)
    df = result.frame()
    files = {"csv": out_dir / "steps.csv", "markdown": out_dir / "steps.md", "reference": out_dir / "reference.json"}
    df.to_csv(files["csv"], index=False)
    cols = ["algorithm", "extrapolation", "macro_step_s", "error", "ef", "ef_deviation", "energy_residual_J",
            "wall_time_s", "steps", "mean_step_s", "status"]
    lines = [f"# Step-size study: {result.reference.scenario}", "",
             f"Reference: {result.reference_case['algorithm']} / {result.reference_case['extrapolation']} at "
             f"{result.reference_case['macro_step_s']:g} s (EF {_fmt(result.reference.EF)}). Error: normalised RMS of "
             f"bounce and pitch acceleration, means over {result.grid_step_s:g} s intervals (from the hull "
             "velocities).", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in result.rows:
        lines.append("| " + " | ".join(_fmt(r[c]) for c in cols) + " |")
    best = largest_step_within(result.rows, target_error)
    lines += ["", f"Largest macro step with error <= {target_error:g} (all smaller steps too):", "",
              "| algorithm | extrapolation | macro_step_s |", "|---|---|---|"]
    lines += [f"| {a} | {e} | {_fmt(h)} |" for (a, e), h in best.items()]
    base = best.get(("jacobi", "constant"))
    if base is not None and math.isfinite(base):
        top = max((h for h in best.values() if math.isfinite(h)), default=math.nan)
        lines += ["", f"Best / jacobi-constant step ratio at this error: {top / base:.3g}"]
    files["markdown"].write_text("\n".join(lines) + "\n", encoding="utf-8")
    files["reference"].write_text(json.dumps({"case": result.reference_case, "summary": result.reference.as_dict()},
                                             indent=2) + "\n", encoding="utf-8")
    from cosim.plots import plot_steps

    for p in plot_steps(df, out_dir):
        files[p.stem] = p
    return files
