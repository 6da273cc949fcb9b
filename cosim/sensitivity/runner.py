"""The co-simulation as a sensitivity study's case runner, and the evaluation choices.

``run_sensitivity_case(data, out_dir)`` runs one case (a scenario as plain data, paths
absolute, plus an optional top-level ``evaluation`` mapping) with
``cosim.run.run_scenario``, keeping only the columns the outputs need in memory (no time
series is written: a study has thousands of cases), and returns its summary: EF, the crest
factors and the peak bounce acceleration (recomputed from the series when ``evaluation``
changes the window or the output interval), the breakdowns, and the per-case metrics of
cosim.paper_statements.case_metrics (peak oil flow, when the bounce peaks, each
cylinder's overlap with its stops). Any runner with the same signature can stand in for
it (``cosim sensitivity --runner MODULE:FUNCTION``), e.g. an analytic one in tests.

``evaluation`` (how EF is computed from the same run; paper 5.1 leaves it open):
``window_start_s`` / ``window_end_s`` (s, default the scenario's outputs.ride_window_s) and
``output_interval_s`` (s: the ride metric's sample grid, cosim.observers.ride: BA and AA
as the mean accelerations over each interval; default the scenario's outputs.ride_sample_s).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["run_sensitivity_case", "EVALUATION_RANGES", "EVALUATION_KEYS"]

# Ranges of the evaluation choices the paper leaves open (issue 13): name -> (low, high, why).
EVALUATION_RANGES: dict[str, tuple[float, float, str]] = {
    "window_start_s": (0.5, 2.0, "s; reasoned: after the start transient (the hull settles within ~0.5 s) and before the first wheel meets the barrier (~2.2 s); the paper says only 'over the traverse'"),
    "window_end_s": (14.0, 20.0, "s; reasoned: from the last wheel leaving the barrier (~14 s) to the end of the 20 s run"),
    "output_interval_s": (0.0005, 0.02, "s; reasoned: the ride metric's grid from 0.5 ms (the shipped step) to 20 ms means, the span of the output intervals of plotted AMESim / MBD results; the paper states none"),
}
EVALUATION_KEYS = tuple(EVALUATION_RANGES)


def run_sensitivity_case(data: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Run one case; return its summary with the ride metrics and case metrics.

    data: the scenario as plain data (absolute paths) with an optional 'evaluation'
    mapping (see the module docstring); out_dir: unused (nothing is written: the summary
    travels back to the study).
    """
    from cosim.paper_statements import CASE_METRIC_INPUTS, RIDE_COLUMNS, case_metrics, ride_metrics
    from cosim.run import run_scenario
    from cosim.scenario import scenario_from_dict

    data = dict(data)
    ev = dict(data.pop("evaluation", None) or {})
    unknown = sorted(set(ev) - set(EVALUATION_KEYS))
    if unknown:
        raise ValueError(f"evaluation: unknown {unknown}; valid: {', '.join(EVALUATION_KEYS)}")
    scenario = scenario_from_dict(data)
    cols = list(dict.fromkeys(["time", *RIDE_COLUMNS, *CASE_METRIC_INPUTS]))
    summary = run_scenario(scenario, None, plots=False, keep_series=cols)
    out = summary.as_dict()
    series = summary.series or {}
    if summary.status != "ok" or not series.get("time"):
        return out
    w0, w1 = out.get("ride_window_s") or (None, None)
    t = series["time"]
    start = ev.get("window_start_s", w0 if w0 is not None else t[0])
    end = ev.get("window_end_s", w1 if w1 is not None else t[-1])
    if ev:
        out.update(ride_metrics(series, window_s=(float(start), float(end)),
                                sample_s=ev.get("output_interval_s", scenario.outputs.ride_sample_s)))
        out["ride_window_s"] = [float(start), float(end)]
        out["evaluation"] = ev
    hyd = ((data.get("units") or {}).get("hydraulics") or {}).get("parameters") or {}
    out.update(case_metrics(series, window_s=(float(start), float(end)), hydraulics=hyd))
    return out
