"""The paper's statements, judged on sweep results: one verdict, margin and metrics each.

Qin et al. 2021, section 5.3 (../shared/docs/domain-notes.md section 6) makes 22
statements about how EF moves with the damping pipe's diameter d and length l and the
gas chamber length L, on the trapezoid and the step. Each needs some of the paper's
sweep points (``STATEMENT_NEEDS``); given those runs' results (``SweepData``: a row per
case with EF, peak bounce acceleration, breakdowns, and the per-case metrics of
``case_metrics``) ``compare`` returns a ``Verdict`` per statement: the text beside the
paper's, whether it agrees by the stated criterion, and for studies (cosim.sensitivity)
and the paper-configuration fit the numbers behind it (``metrics``), a signed ``margin``
(> 0: agrees, < 0: disagrees, its size how far from the criterion's border, in the
criterion's own scale) and, where the paper gives a number, the relative ``error``.
``cosim compare`` (cosim.paper_comparison) renders the same verdicts into
docs/paper-comparison.md.

Units: d, l and L in metres (shown in mm / m); accelerations m/s2, rad/s2; oil flow m3/s
(shown in L/min); time s; stop overlaps m (positive: into the stop).
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "Verdict",
    "SweepData",
    "load_sweep_data",
    "compare",
    "ride_ef",
    "ride_metrics",
    "active_window",
    "case_metrics",
    "statement_keys",
    "STATEMENT_NEEDS",
    "SWEEP_PARAMS",
    "RIDE_COLUMNS",
    "CASE_METRIC_COLUMNS",
    "PAPER",
    "CRITERIA",
    "BARRIERS",
    "DIAMETER",
    "LENGTH",
    "CHAMBER",
    "fmt_num",
    "stop_sign",
]

P = "units.hydraulics.parameters."
DIAMETER, LENGTH, CHAMBER = P + "pipe_diameter", P + "pipe_length", P + "gas_chamber_length"
BARRIERS = ("trapezoid", "step")
# sweep key -> its swept path; "slack" is the chamber sweep on a track that can go slack
# (the chain), used where the paper's statement is about a slack track.
SWEEP_PARAMS = {"diameter": DIAMETER, "length": LENGTH, "chamber": CHAMBER, "slack": CHAMBER}

# The paper's numbers (section 5.3).
PAPER = {
    "ef_d15_trapezoid": 21.25,
    "ef_d15_step": 11.34,
    "length_ef_change_max": 1.0,
    "breakdown_L40_cylinder": 4,
    "breakdown_L40_peak_acc": 4.0,
    "breakdown_L40_time_s": 12.21,
    "breakdown_L110_cylinders": (5, 6),
}

# How "agrees" is decided; stated in the document beside each verdict.
CRITERIA = {
    "steep_fall": "EF(1.5 mm) >= 1.5 x min EF, and the minimum lies at 4.5..9 mm",
    "slight_rise": "EF(12 mm) >= min EF and EF(12 mm) - min EF < 25 % of EF(1.5 mm) - min EF",
    "ef_d15": "within 30 % of the paper's value",
    "flow": "peak |oil flow| (any cylinder) at 1.5 mm below half of that at 6 mm and at 12 mm",
    "d6_d12": "|EF(12 mm) - EF(6 mm)| < 20 % of EF(6 mm)",
    "length": "0 <= EF(2 m) - EF(0.1 m) < 1 on each barrier",
    "optimum": "minimum EF at 70..90 mm with higher EF at both ends of the sweep",
    "fall_50_80": "EF(80 mm) < EF(50 mm) and no rise of more than 5 % between neighbours from 50 to 80 mm",
    "sharp_sides": "EF(40 mm) > EF(50 mm) and EF(110 mm) > EF(85 mm), each by more than 10 %",
    "breakdown_40": "a top-stop (positive) breakdown at cylinder 4 on the trapezoid at L = 40 mm",
    "peak_acc_40": "peak bounce acceleration at L = 40 mm within 50 % of 4 m/s2",
    "breakdown_110": "bottom-stop (negative) breakdowns at cylinders 5 and 6 on the trapezoid at L = 110 mm",
    "step_smoother": "EF(step) < EF(trapezoid) in at least 80 % of the cases run on both barriers",
}

# Which sweep points each statement reads: key -> [(sweep, barrier, values)]; values None =
# every point of that sweep's grid, a tuple (lo, hi) = the grid's points inside [lo, hi] (m).
_D = {b: [("diameter", b, None)] for b in BARRIERS}
STATEMENT_NEEDS: dict[str, list[tuple[str, str, Any]]] = {}
for _b in BARRIERS:
    STATEMENT_NEEDS.update({
        f"d_trend_{_b}": _D[_b], f"d_rise_{_b}": _D[_b],
        f"d15_{_b}": [("diameter", _b, [0.0015])],
        f"d6_d12_{_b}": [("diameter", _b, [0.006, 0.012])],
        f"flow_{_b}": [("diameter", _b, [0.0015, 0.006, 0.012])],
    })
for _b in BARRIERS:
    STATEMENT_NEEDS[f"length_{_b}"] = [("length", _b, [0.1, 2.0])]
for _b in BARRIERS:
    STATEMENT_NEEDS.update({
        f"L_optimum_{_b}": [("chamber", _b, None)],
        f"L_fall_{_b}": [("chamber", _b, (0.05, 0.08))],
        f"L_sides_{_b}": [("chamber", _b, [0.04, 0.05, 0.085, 0.11])],
    })
STATEMENT_NEEDS.update({
    "breakdown_40": [("chamber", "trapezoid", [0.04])],
    "peak_acc_40": [("chamber", "trapezoid", [0.04])],
    # on the slack-capable track when a "slack" sweep is given, else the chamber sweep
    "breakdown_110": [("slack", "trapezoid", [0.11])],
    "step_smoother": [(s, b, None) for s in ("diameter", "length", "chamber") for b in BARRIERS],
})
del _b, _D


def statement_keys() -> list[str]:
    """The 22 statement keys, in the document's order."""
    return list(STATEMENT_NEEDS)


@dataclass(frozen=True)
class Verdict:
    """One statement of the paper beside ours.

    key: short id (used for notes); section: diameter | length | chamber | barrier;
    statement: the paper's claim; paper: its number/trend; ours: ours; criterion: how
    agreement is decided; agrees: True / False / None (no data); note: why, and which run;
    margin: signed distance to the criterion's border (> 0 agrees; None without data);
    error: (ours - paper) / paper where the paper gives a number, else None;
    metrics: the numbers behind the verdict (name -> value).
    """

    key: str
    section: str
    statement: str
    paper: str
    ours: str
    criterion: str
    agrees: bool | None
    note: str = ""
    margin: float | None = None
    error: float | None = None
    metrics: dict[str, float] = field(default_factory=dict)


# per-case metrics a row may carry (cosim.sensitivity's runner computes them in memory);
# a row without them has them computed from its case's timeseries.parquet
CASE_METRIC_COLUMNS = ("peak_oil_flow", "peak_bounce_acc_time_s", "top_overlap_m", "bottom_overlap_m")


@dataclass
class SweepData:
    """One sweep's ok rows and where its cases' folders are.

    folder: the sweep's result folder (None: rows only, no time series); rows: dicts of
    sweep.csv (numbers as float, breakdowns as a list) and optionally the
    CASE_METRIC_COLUMNS; param: the swept dotted path.
    """

    folder: Path | None
    param: str
    rows: list[dict[str, Any]] = field(default_factory=list)

    def curve(self, barrier: str, metric: str = "EF") -> list[tuple[float, float]]:
        """(parameter value, metric) sorted by value, ok rows of one barrier with a finite metric."""
        pts = [(r[self.param], r[metric]) for r in self.rows
               if r["scenario"] == barrier and isinstance(r.get(metric), float) and math.isfinite(r[metric])]
        return sorted(pts)

    def row(self, barrier: str, value: float) -> dict[str, Any] | None:
        """The row of ``barrier`` at parameter ``value`` (matched to 1e-9 relative)."""
        for r in self.rows:
            if r["scenario"] == barrier and math.isclose(r[self.param], value, rel_tol=1e-9):
                return r
        return None

    def case_dir(self, barrier: str, value: float) -> Path | None:
        """The case's folder, or None (no folder, no row)."""
        r = self.row(barrier, value)
        if r is None or self.folder is None:
            return None
        return self.folder / "cases" / r["case"]

    def series(self, barrier: str, value: float, columns: list[str]) -> Any:
        """The case's time series (pandas DataFrame of 'time' + columns present), or None."""
        folder = self.case_dir(barrier, value)
        if folder is None:
            return None
        path = folder / "timeseries.parquet"
        if not path.exists():
            return None
        import pandas as pd
        import pyarrow.parquet as pq

        have = set(pq.read_schema(path).names)
        cols = [c for c in ["time", *columns] if c in have]
        return pd.read_parquet(path, columns=cols)

    def case_metric(self, barrier: str, value: float, name: str) -> Any:
        """One of CASE_METRIC_COLUMNS for a case: from its row, else from its recorded
        series (computed once per row), None without either."""
        r = self.row(barrier, value)
        if r is None:
            return None
        if name not in r:
            r.update(_metrics_from_folder(self.case_dir(barrier, value)))
        return r.get(name)


def _metrics_from_folder(case_dir: Path | None) -> dict[str, Any]:
    """case_metrics of a case folder written by cosim sweep (None values where it lacks them)."""
    empty = {k: None for k in CASE_METRIC_COLUMNS}
    if case_dir is None or not (case_dir / "timeseries.parquet").exists():
        return empty
    import pandas as pd
    import pyarrow.parquet as pq
    import yaml

    path = case_dir / "timeseries.parquet"
    have = set(pq.read_schema(path).names)
    df = pd.read_parquet(path, columns=[c for c in ["time", *CASE_METRIC_INPUTS] if c in have])
    try:
        w = json.loads((case_dir / "summary.json").read_text()).get("ride_window_s")
    except (OSError, ValueError):
        w = None
    try:
        sc = yaml.safe_load((case_dir / "scenario.yaml").read_text()) or {}
        par = ((sc.get("units") or {}).get("hydraulics") or {}).get("parameters") or {}
    except (OSError, ValueError):
        par = {}
    return case_metrics(df, window_s=tuple(w) if w else (None, None), hydraulics=par)


def load_sweep_data(folder: str | Path, param: str) -> SweepData | None:
    """The ok rows of ``folder/sweep.csv`` (None if absent); numeric cells as float."""
    import csv

    folder = Path(folder)
    path = folder / "sweep.csv"
    if not path.exists():
        return None
    rows = []
    with path.open(newline="") as fh:
        for r in csv.DictReader(fh):
            if r.get("status") != "ok" or param not in r:
                continue
            out: dict[str, Any] = dict(r)
            for k in (param, "EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc", "wall_time_s"):
                try:
                    out[k] = float(r[k])
                except (TypeError, ValueError, KeyError):
                    out[k] = math.nan
            try:
                out["breakdowns"] = json.loads(r.get("breakdowns") or "[]")
            except json.JSONDecodeError:
                out["breakdowns"] = []
            rows.append(out)
    return SweepData(folder=folder, param=param, rows=rows)


# ---------------------------------------------------------------- per-case metrics
# what the ride metric reads: bounce velocity and displacement, pitch rate and angle
RIDE_COLUMNS = ("chassis.hull.vz", "chassis.hull.z", "chassis.hull.pitch_rate", "chassis.hull.pitch")
_FLOW = tuple(f"hydraulics.cylinder[{i}].oil_flow" for i in range(1, 7))
_DISP = tuple(f"chassis.cylinder[{i}].displacement" for i in range(1, 7))
# the recorded columns case_metrics reads
CASE_METRIC_INPUTS = ("chassis.hull.az", *_FLOW, *_DISP)


def stop_sign(event: Mapping[str, Any]) -> int:
    """+1 top stop (positive breakdown), -1 bottom stop (negative), 0 unknown."""
    if "value" in event:
        return 1 if event["value"] > 0 else -1 if event["value"] < 0 else 0
    return {"top": 1, "bottom": -1}.get(str(event.get("stop")), 0)


def case_metrics(df: Any, *, window_s: tuple[float | None, float | None],
                 hydraulics: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """What the statements read from one run's series besides its summary.

    df: the series (a DataFrame or a mapping of column -> array) with 'time' and the
    CASE_METRIC_INPUTS present; window_s: the run's EF window (s; its start bounds the
    peak search, as the summary's peak is the window's); hydraulics: the case's hydraulic
    parameters (gas_chamber_length, stroke, top_stop_gas_length; FMU defaults for the rest).
    Returns peak_oil_flow (m3/s, max |oil flow| of any cylinder over the run),
    peak_bounce_acc_time_s (when |bounce acceleration| peaks inside the window),
    top_overlap_m / bottom_overlap_m (per cylinder 1..6, m: how far the piston went past
    its top / bottom stop over the run, negative = the clearance it kept), None where a
    column is missing.
    """
    import numpy as np

    from fmus.params import CircuitParameters

    cols = set(df.columns) if hasattr(df, "columns") else set(df)
    t = np.asarray(df["time"], dtype=float)
    out: dict[str, Any] = {k: None for k in CASE_METRIC_COLUMNS}
    flows = [c for c in _FLOW if c in cols]
    if flows:
        out["peak_oil_flow"] = float(max(np.abs(np.asarray(df[c], dtype=float)).max() for c in flows))
    if "chassis.hull.az" in cols and len(t):
        t0 = window_s[0] if window_s and window_s[0] is not None else float(t[0])
        inside = t >= t0 - 1e-9
        az = np.abs(np.asarray(df["chassis.hull.az"], dtype=float))[inside]
        if len(az):
            out["peak_bounce_acc_time_s"] = float(t[inside][int(az.argmax())])
    if all(c in cols for c in _DISP) and len(t):
        par = {k: f.default for k, f in CircuitParameters.model_fields.items()}
        par.update(hydraulics or {})
        length, stroke = float(par["gas_chamber_length"]), float(par["stroke"])
        x_top, x_bot = length - float(par["top_stop_gas_length"]), -(stroke - length)
        xs = [np.asarray(df[c], dtype=float) for c in _DISP]
        out["top_overlap_m"] = [float(x.max() - x_top) for x in xs]
        out["bottom_overlap_m"] = [float(x_bot - x.min()) for x in xs]
    return out


def ride_metrics(df: Any, *, window_s: tuple[float, float], sample_s: float | None = None) -> dict[str, float]:
    """EF (paper 5.1) and its crest factors of a run's series over window_s = (t0, t1) (s),
    with the run's own metric (cosim.observers.ride: BA and AA as the velocity changes over
    each interval of a fixed grid, BD and PA at its points from their values at t0).

    df: columns time and RIDE_COLUMNS; sample_s: the grid's interval (s; default the
    metric's 5 ms). Returns EF, CF_BA, CF_BD, CF_AA, CF_PA and peak_bounce_acc (m/s2).
    """
    from cosim.observers.ride import DEFAULT_SAMPLE_INTERVAL_S, ride_metrics_of_series

    vz, z, w, pitch = (df[c] for c in RIDE_COLUMNS)
    m = ride_metrics_of_series(df["time"], vz, w, z, pitch,
                               sample_interval_s=sample_s or DEFAULT_SAMPLE_INTERVAL_S,
                               window_s=(window_s[0], window_s[1]))
    return {k: m[k] for k in ("EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc")}


def ride_ef(df: Any, *, window_s: tuple[float, float], sample_s: float | None = None) -> float:
    """EF of ride_metrics (paper 5.1) over window_s (s); sample_s: the metric's grid interval (s)."""
    return ride_metrics(df, window_s=window_s, sample_s=sample_s)["EF"]


def active_window(df: Any, *, settle_s: float = 1.0, fraction: float = 0.05, margin_s: float = 0.5) -> tuple[float, float]:
    """The traverse: from margin_s before the first to margin_s after the last sample
    (after settle_s) where |bounce acceleration| (the hull.vz change over each row's
    interval) exceeds ``fraction`` of its peak (s)."""
    import numpy as np

    t = np.asarray(df["time"], dtype=float)
    v = np.asarray(df["chassis.hull.vz"], dtype=float)
    with np.errstate(all="ignore"):
        a = np.concatenate(([0.0], np.abs(np.diff(v) / np.diff(t))))
    m = t >= settle_s
    if not m.any():  # a run shorter than the settling time: all of it
        return float(t[0]), float(t[-1])
    hot = np.nonzero(m & (a > fraction * a[m].max()))[0]
    if len(hot) == 0:
        return float(t[m][0]), float(t[-1])
    return max(settle_s, float(t[hot[0]]) - margin_s), min(float(t[-1]), float(t[hot[-1]]) + margin_s)


# ---------------------------------------------------------------- statements
def fmt_num(x: float | None, nd: int = 2) -> str:
    """A number as the document writes it ('n/a' for None or NaN)."""
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


_fmt = fmt_num


def _mm(x: float) -> str:
    return f"{x * 1e3:g} mm"


def _at(curve: list[tuple[float, float]], value: float) -> float | None:
    for x, y in curve:
        if math.isclose(x, value, rel_tol=1e-9):
            return y
    return None


def _ratio(a: float, b: float) -> float:
    return a / b if b != 0 else math.copysign(math.inf, a) if a else 0.0


def _in_band(x: float, lo: float, hi: float, scale: float) -> float:
    """Signed distance of x into [lo, hi] (> 0 inside), in units of scale."""
    return min(x - lo, hi - x) / scale


# Stop overlaps are judged in units of this depth (m): a wheel 1 cm short of its stop is
# as far from a breakdown as one 1 cm into it is from none.
_STOP_SCALE_M = 0.01


def _diameter(data: SweepData | None, notes: Mapping[str, str]) -> list[Verdict]:
    out: list[Verdict] = []
    for b in BARRIERS:
        c = data.curve(b) if data else []
        n = notes.get
        ef15, e6, ef12 = _at(c, 0.0015), _at(c, 0.006), _at(c, 0.012)
        if len(c) < 3:
            out.append(Verdict(f"d_trend_{b}", "diameter", f"EF falls steeply as d grows to ~6 mm ({b})",
                               "steep fall to ~6 mm, slight rise after", "no results", CRITERIA["steep_fall"], None,
                               n(f"d_trend_{b}", "")))
            out.append(Verdict(f"d_rise_{b}", "diameter", f"above ~6 mm EF rises slightly ({b})", "slight rise",
                               "no results", CRITERIA["slight_rise"], None, n(f"d_rise_{b}", "")))
        else:
            dmin, efmin = min(c, key=lambda p: p[1])
            ours = f"min EF {_fmt(efmin)} at {_mm(dmin)}; EF(1.5 mm) = {_fmt(ef15)}; EF(12 mm) = {_fmt(ef12)}"
            steep = ef15 is not None and ef15 >= 1.5 * efmin and 0.0045 - 1e-12 <= dmin <= 0.009 + 1e-12
            metrics = {"EF_min": efmin, "d_at_min_mm": dmin * 1e3}
            margin = None
            if ef15 is not None:
                metrics["EF_d1.5"] = ef15
                metrics["EF_d1.5_over_min"] = _ratio(ef15, efmin)
                margin = min(_ratio(ef15, efmin) / 1.5 - 1.0, _in_band(dmin, 0.0045, 0.009, 0.0045))
            out.append(Verdict(f"d_trend_{b}", "diameter", f"EF falls steeply as d grows to ~6 mm ({b})",
                               "steep fall to ~6 mm", ours, CRITERIA["steep_fall"], steep, n(f"d_trend_{b}", ""),
                               margin=margin, metrics=metrics))
            rise = margin = None
            metrics = {}
            if ef15 is not None and ef12 is not None:
                rise = ef12 >= efmin and (ef12 - efmin) < 0.25 * max(ef15 - efmin, 1e-12)
                margin = min(ef12 - efmin, 0.25 * max(ef15 - efmin, 1e-12) - (ef12 - efmin)) / efmin
                metrics = {"EF_d12_minus_min": ef12 - efmin}
            out.append(Verdict(f"d_rise_{b}", "diameter", f"above ~6 mm EF rises slightly ({b})", "slight rise",
                               f"EF(12 mm) - min EF = {_fmt(None if ef12 is None else ef12 - efmin)}",
                               CRITERIA["slight_rise"], rise, n(f"d_rise_{b}", ""), margin=margin, metrics=metrics))
        paper = PAPER[f"ef_d15_{b}"]
        ok = None if ef15 is None else abs(ef15 - paper) <= 0.3 * paper
        err = None if ef15 is None else (ef15 - paper) / paper
        out.append(Verdict(f"d15_{b}", "diameter", f"EF at d = 1.5 mm ({b})", _fmt(paper), _fmt(ef15),
                           CRITERIA["ef_d15"], ok, n(f"d15_{b}", ""),
                           margin=None if err is None else 0.3 - abs(err), error=err,
                           metrics={} if ef15 is None else {"EF_d1.5": ef15}))
        ok = None if (e6 is None or ef12 is None) else abs(ef12 - e6) < 0.2 * e6
        rel = None if ok is None else abs(ef12 - e6) / e6
        out.append(Verdict(f"d6_d12_{b}", "diameter", f"6 and 12 mm differ little ({b})", "little difference",
                           f"EF(6 mm) = {_fmt(e6)}, EF(12 mm) = {_fmt(ef12)}", CRITERIA["d6_d12"], ok,
                           n(f"d6_d12_{b}", ""), margin=None if rel is None else 0.2 - rel,
                           metrics={} if rel is None else {"EF_d6": e6, "EF_d12": ef12, "rel_diff": rel}))
        q = {d: (data.case_metric(b, d, "peak_oil_flow") if data else None) for d in (0.0015, 0.006, 0.012)}
        margin, metrics = None, {}
        if None in q.values():
            ok, ours = None, "no time series of oil flow"
        else:
            ok = q[0.0015] < 0.5 * q[0.006] and q[0.0015] < 0.5 * q[0.012]
            ours = ", ".join(f"{_mm(d)}: {v * 6e4:.3g} L/min" for d, v in q.items())
            ratio = _ratio(q[0.0015], min(q[0.006], q[0.012]))
            margin, metrics = 0.5 - ratio, {"flow_ratio": ratio, "peak_flow_d1.5_L_per_min": q[0.0015] * 6e4}
        out.append(Verdict(f"flow_{b}", "diameter", f"1.5 mm gives much lower oil flow than 6 and 12 mm ({b})",
                           "much lower", f"peak |Q| {ours}", CRITERIA["flow"], ok, n(f"flow_{b}", ""),
                           margin=margin, metrics=metrics))
    return out


def _length(data: SweepData | None, notes: Mapping[str, str]) -> list[Verdict]:
    out = []
    for b in BARRIERS:
        c = data.curve(b) if data else []
        a, z = _at(c, 0.1), _at(c, 2.0)
        margin, metrics = None, {}
        if a is None or z is None:
            ok, ours = None, "no results"
        else:
            ok = 0.0 <= z - a < PAPER["length_ef_change_max"]
            ours = f"EF(0.1 m) = {_fmt(a)}, EF(2 m) = {_fmt(z)}, change {z - a:+.3f}; " + \
                   "curve " + ", ".join(f"{x:g} m: {_fmt(y)}" for x, y in c)
            margin = min(z - a, PAPER["length_ef_change_max"] - (z - a))
            metrics = {"EF_change_l0.1_to_2": z - a}
        out.append(Verdict(f"length_{b}", "length", f"EF grows slightly with pipe length, by less than 1 ({b})",
                           "grows, change < 1", ours, CRITERIA["length"], ok, notes.get(f"length_{b}", ""),
                           margin=margin, metrics=metrics))
    return out


def _chamber_curves(data: SweepData | None, notes: Mapping[str, str]) -> list[Verdict]:
    out = []
    for b in BARRIERS:
        c = data.curve(b) if data else []
        if len(c) < 3:
            out.append(Verdict(f"L_optimum_{b}", "chamber", f"an optimum L exists near 80-85 mm ({b})",
                               "optimum near 80-85 mm", "no results", CRITERIA["optimum"], None,
                               notes.get(f"L_optimum_{b}", "")))
        else:
            lmin, efmin = min(c, key=lambda p: p[1])
            ok = 0.07 - 1e-12 <= lmin <= 0.09 + 1e-12 and c[0][1] > efmin and c[-1][1] > efmin
            curve = ", ".join(f"{_mm(x)}: {_fmt(y)}" for x, y in c)
            margin = min(_in_band(lmin, 0.07, 0.09, 0.01), (c[0][1] - efmin) / efmin, (c[-1][1] - efmin) / efmin)
            out.append(Verdict(f"L_optimum_{b}", "chamber", f"an optimum L exists near 80-85 mm ({b})",
                               "optimum near 80-85 mm", f"min EF {_fmt(efmin)} at {_mm(lmin)}; {curve}",
                               CRITERIA["optimum"], ok, notes.get(f"L_optimum_{b}", ""), margin=margin,
                               metrics={"L_at_min_mm": lmin * 1e3, "EF_min": efmin}))
        seg = [(x, y) for x, y in c if 0.05 - 1e-12 <= x <= 0.08 + 1e-12]
        ok = margin = None
        metrics = {}
        if len(seg) >= 2 and math.isclose(seg[0][0], 0.05) and math.isclose(seg[-1][0], 0.08):
            ok = seg[-1][1] < seg[0][1] and all(y2 <= 1.05 * y1 for (_, y1), (_, y2) in zip(seg, seg[1:]))
            worst = max(_ratio(y2, y1) for (_, y1), (_, y2) in zip(seg, seg[1:]))
            margin = min(1.0 - _ratio(seg[-1][1], seg[0][1]), 1.05 - worst)
            metrics = {"EF_L80_over_L50": _ratio(seg[-1][1], seg[0][1]), "max_neighbour_rise": worst}
        out.append(Verdict(f"L_fall_{b}", "chamber", f"EF falls from 50 to 80 mm ({b})", "falls",
                           ", ".join(f"{_mm(x)}: {_fmt(y)}" for x, y in seg) or "no results",
                           CRITERIA["fall_50_80"], ok, notes.get(f"L_fall_{b}", ""), margin=margin, metrics=metrics))
        e40, e50, e85, e110 = (_at(c, v) for v in (0.04, 0.05, 0.085, 0.11))
        ok = margin = None
        metrics = {}
        if None not in (e40, e50, e85, e110):
            ok = e40 > 1.1 * e50 and e110 > 1.1 * e85
            metrics = {"EF_L40_over_L50": _ratio(e40, e50), "EF_L110_over_L85": _ratio(e110, e85)}
            margin = min(_ratio(e40, e50) - 1.1, _ratio(e110, e85) - 1.1)
        out.append(Verdict(f"L_sides_{b}", "chamber", f"sharp rises below 50 mm and above 85 mm ({b})", "sharp rises",
                           f"EF(40) = {_fmt(e40)}, EF(50) = {_fmt(e50)}, EF(85) = {_fmt(e85)}, EF(110) = {_fmt(e110)}",
                           CRITERIA["sharp_sides"], ok, notes.get(f"L_sides_{b}", ""), margin=margin, metrics=metrics))
    return out


def _stop_margin(overlaps: Sequence[float] | None, cylinders: Sequence[int], agrees: bool) -> float:
    """Margin of 'these cylinders reach their stop': the least overlap among them in
    _STOP_SCALE_M (> 0 into the stop); without overlaps +1 / -1 by the verdict."""
    if overlaps is None:
        return 1.0 if agrees else -1.0
    return min(overlaps[c - 1] for c in cylinders) / _STOP_SCALE_M


def _breakdowns(data: SweepData | None, slack: SweepData | None, notes: Mapping[str, str]) -> list[Verdict]:
    """Test 1 (L = 40 mm) and Test 3 (L = 110 mm) of the paper: the trapezoid."""
    out = []
    r40 = data.row("trapezoid", 0.04) if data else None
    if r40 is None:
        out.append(Verdict("breakdown_40", "chamber", "L = 40 mm: positive breakdown at the 4th cylinder (trapezoid)",
                           "top stop, cylinder 4", "no results", CRITERIA["breakdown_40"], None,
                           notes.get("breakdown_40", "")))
        out.append(Verdict("peak_acc_40", "chamber", "L = 40 mm: peak bounce acceleration ~4 m/s2 near t = 12.21 s",
                           "4 m/s2 at 12.21 s", "no results", CRITERIA["peak_acc_40"], None,
                           notes.get("peak_acc_40", "")))
    else:
        tops = sorted({e["cylinder"] for e in r40["breakdowns"] if stop_sign(e) > 0})
        bottoms = sorted({e["cylinder"] for e in r40["breakdowns"] if stop_sign(e) < 0})
        first = min((e for e in r40["breakdowns"] if stop_sign(e) > 0), key=lambda e: e["start_s"], default=None)
        ours = f"top stop at cylinders {tops or 'none'}, bottom at {bottoms or 'none'}"
        if first:
            ours += f"; first top stop: cylinder {first['cylinder']} at t = {first['start_s']:.2f} s"
        top = data.case_metric("trapezoid", 0.04, "top_overlap_m")
        metrics = {"n_top_stop_cylinders": float(len(tops))}
        if top is not None:
            metrics["cyl4_top_overlap_mm"] = top[3] * 1e3
        out.append(Verdict("breakdown_40", "chamber", "L = 40 mm: positive breakdown at the 4th cylinder (trapezoid)",
                           "top stop, cylinder 4", ours, CRITERIA["breakdown_40"], 4 in tops,
                           notes.get("breakdown_40", ""), margin=_stop_margin(top, [4], 4 in tops), metrics=metrics))
        acc = r40["peak_bounce_acc"]
        when_s = data.case_metric("trapezoid", 0.04, "peak_bounce_acc_time_s")
        when = "" if when_s is None else f" at t = {when_s:.2f} s"
        ok = None if not math.isfinite(acc) else abs(acc - PAPER["breakdown_L40_peak_acc"]) <= 0.5 * 4.0
        err = None if ok is None else (acc - PAPER["breakdown_L40_peak_acc"]) / PAPER["breakdown_L40_peak_acc"]
        metrics = {} if err is None else {"peak_bounce_acc": acc}
        if when_s is not None:
            metrics["peak_time_s"] = when_s
        out.append(Verdict("peak_acc_40", "chamber", "L = 40 mm: peak bounce acceleration ~4 m/s2 near t = 12.21 s",
                           "4 m/s2 at 12.21 s", f"{_fmt(acc)} m/s2{when}", CRITERIA["peak_acc_40"], ok,
                           notes.get("peak_acc_40", ""), margin=None if err is None else 0.5 - abs(err), error=err,
                           metrics=metrics))
    src = slack if slack is not None else data
    r110 = src.row("trapezoid", 0.11) if src else None
    statement = ("L = 110 mm: negative breakdown at the 5th and 6th wheels, slack track (trapezoid"
                 + (", chain track)" if slack is not None else ")"))
    if r110 is None:
        out.append(Verdict("breakdown_110", "chamber", statement, "bottom stop, cylinders 5, 6", "no results",
                           CRITERIA["breakdown_110"], None, notes.get("breakdown_110", "")))
    else:
        bottoms = sorted({e["cylinder"] for e in r110["breakdowns"] if stop_sign(e) < 0})
        tops = sorted({e["cylinder"] for e in r110["breakdowns"] if stop_sign(e) > 0})
        agrees = {5, 6} <= set(bottoms)
        bot = src.case_metric("trapezoid", 0.11, "bottom_overlap_m")
        metrics = {"n_bottom_stop_cylinders": float(len(bottoms))}
        if bot is not None:
            metrics.update({"cyl5_bottom_overlap_mm": bot[4] * 1e3, "cyl6_bottom_overlap_mm": bot[5] * 1e3})
        out.append(Verdict("breakdown_110", "chamber", statement, "bottom stop, cylinders 5, 6",
                           f"bottom stop at cylinders {bottoms or 'none'}, top at {tops or 'none'}",
                           CRITERIA["breakdown_110"], agrees, notes.get("breakdown_110", ""),
                           margin=_stop_margin(bot, [5, 6], agrees), metrics=metrics))
    return out


def _barrier(sweeps: Mapping[str, SweepData | None], notes: Mapping[str, str]) -> list[Verdict]:
    pairs = []
    for key, data in sweeps.items():
        if data is None or key == "slack":
            continue
        t = dict(data.curve("trapezoid"))
        s = dict(data.curve("step"))
        pairs += [(t[x], s[x]) for x in t if x in s]
    if not pairs:
        return [Verdict("step_smoother", "barrier", "the step traverse is smoother than the trapezoid",
                        "EF(step) < EF(trapezoid)", "no results", CRITERIA["step_smoother"], None,
                        notes.get("step_smoother", ""))]
    smoother = sum(1 for t, s in pairs if s < t)
    frac = smoother / len(pairs)
    return [Verdict("step_smoother", "barrier", "the step traverse is smoother than the trapezoid",
                    "EF(step) < EF(trapezoid)", f"{smoother} of {len(pairs)} cases", CRITERIA["step_smoother"],
                    smoother >= 0.8 * len(pairs), notes.get("step_smoother", ""), margin=frac - 0.8,
                    metrics={"share_step_smoother": frac})]


def compare(sweeps: Mapping[str, SweepData | None], notes: Mapping[str, str] | None = None) -> list[Verdict]:
    """Every statement's verdict, in statement_keys() order.

    sweeps: 'diameter' | 'length' | 'chamber' -> data (or None); optionally 'slack': the
    chamber sweep on a track that can go slack (the chain), for breakdown_110.
    """
    notes = notes or {}
    chamber = sweeps.get("chamber")
    verdicts = [*_diameter(sweeps.get("diameter"), notes), *_length(sweeps.get("length"), notes),
                *_chamber_curves(chamber, notes), *_breakdowns(chamber, sweeps.get("slack"), notes),
                *_barrier(sweeps, notes)]
    order = {k: i for i, k in enumerate(STATEMENT_NEEDS)}
    return sorted(verdicts, key=lambda v: order[v.key])
