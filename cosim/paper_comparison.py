"""Hold the sweeps against the paper: docs/paper-comparison.md and its figures.

Reads the results of the three shipped sweeps (``cosim sweep scenarios/sweeps/*.yaml``:
a folder each with sweep.csv and cases/<case>/timeseries.parquet) and, for each of the
paper's statements (Qin et al. 2021, section 5.3; ../shared/docs/domain-notes.md
section 6), puts our number or trend beside the paper's and says whether it agrees by
a criterion stated next to it. Figures like the paper's Figs. 12-16 are written next to
the markdown. Nothing in the document is typed by hand except the notes passed in
(``notes``: statement key -> explanation, e.g. why we disagree and which run shows it).

Units: pipe diameter, pipe length and gas chamber length in the sweep files are metres
(shown in mm / m); accelerations m/s2, rad/s2; oil flow m3/s (shown in L/min); time s.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "Verdict",
    "SweepData",
    "load_sweep_data",
    "compare",
    "render_markdown",
    "make_figures",
    "generate",
    "ride_ef",
    "active_window",
    "ef_sensitivity",
    "check_table",
    "oil_metrics",
    "oil_table",
    "run_settings",
    "PAPER",
    "CRITERIA",
]

P = "units.hydraulics.parameters."
DIAMETER, LENGTH, CHAMBER = P + "pipe_diameter", P + "pipe_length", P + "gas_chamber_length"
BARRIERS = ("trapezoid", "step")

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


@dataclass(frozen=True)
class Verdict:
    """One statement of the paper beside ours.

    key: short id (used for notes); section: diameter | length | chamber | barrier;
    statement: the paper's claim; paper: its number/trend; ours: ours; criterion: how
    agreement is decided; agrees: True / False / None (no data); note: why, and which run.
    """

    key: str
    section: str
    statement: str
    paper: str
    ours: str
    criterion: str
    agrees: bool | None
    note: str = ""


@dataclass
class SweepData:
    """One sweep's ok rows and where its cases' folders are.

    folder: the sweep's result folder; rows: dicts of sweep.csv (numbers as float);
    param: the swept dotted path.
    """

    folder: Path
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

    def series(self, barrier: str, value: float, columns: list[str]) -> Any:
        """The case's time series (pandas DataFrame of 'time' + columns present), or None."""
        r = self.row(barrier, value)
        if r is None:
            return None
        path = self.folder / "cases" / r["case"] / "timeseries.parquet"
        if not path.exists():
            return None
        import pandas as pd
        import pyarrow.parquet as pq

        have = set(pq.read_schema(path).names)
        cols = [c for c in ["time", *columns] if c in have]
        return pd.read_parquet(path, columns=cols)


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


def _sign(event: Mapping[str, Any]) -> int:
    """+1 top stop (positive breakdown), -1 bottom stop (negative), 0 unknown."""
    if "value" in event:
        return 1 if event["value"] > 0 else -1 if event["value"] < 0 else 0
    return {"top": 1, "bottom": -1}.get(str(event.get("stop")), 0)


def _fmt(x: float | None, nd: int = 2) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def _mm(x: float) -> str:
    return f"{x * 1e3:g} mm"


def _at(curve: list[tuple[float, float]], value: float) -> float | None:
    for x, y in curve:
        if math.isclose(x, value, rel_tol=1e-9):
            return y
    return None


def _peak_flow(data: SweepData, barrier: str, d: float) -> float | None:
    cols = [f"hydraulics.cylinder[{i}].oil_flow" for i in range(1, 7)]
    df = data.series(barrier, d, cols)
    if df is None:
        return None
    present = [c for c in cols if c in df]
    if not present:
        return None
    return float(df[present].abs().to_numpy().max())


def _diameter(data: SweepData | None, notes: Mapping[str, str]) -> list[Verdict]:
    out: list[Verdict] = []
    for b in BARRIERS:
        c = data.curve(b) if data else []
        n = notes.get
        if len(c) < 3:
            out.append(Verdict(f"d_trend_{b}", "diameter", f"EF falls steeply as d grows to ~6 mm ({b})",
                               "steep fall to ~6 mm, slight rise after", "no results", CRITERIA["steep_fall"], None,
                               n(f"d_trend_{b}", "")))
            continue
        dmin, efmin = min(c, key=lambda p: p[1])
        ef15 = _at(c, 0.0015)
        ef12 = _at(c, 0.012)
        ours = f"min EF {_fmt(efmin)} at {_mm(dmin)}; EF(1.5 mm) = {_fmt(ef15)}; EF(12 mm) = {_fmt(ef12)}"
        steep = ef15 is not None and ef15 >= 1.5 * efmin and 0.0045 - 1e-12 <= dmin <= 0.009 + 1e-12
        out.append(Verdict(f"d_trend_{b}", "diameter", f"EF falls steeply as d grows to ~6 mm ({b})",
                           "steep fall to ~6 mm", ours, CRITERIA["steep_fall"], steep, n(f"d_trend_{b}", "")))
        rise = None
        if ef15 is not None and ef12 is not None:
            rise = ef12 >= efmin and (ef12 - efmin) < 0.25 * max(ef15 - efmin, 1e-12)
        out.append(Verdict(f"d_rise_{b}", "diameter", f"above ~6 mm EF rises slightly ({b})", "slight rise",
                           f"EF(12 mm) - min EF = {_fmt(None if ef12 is None else ef12 - efmin)}",
                           CRITERIA["slight_rise"], rise, n(f"d_rise_{b}", "")))
        paper = PAPER[f"ef_d15_{b}"]
        ok = None if ef15 is None else abs(ef15 - paper) <= 0.3 * paper
        out.append(Verdict(f"d15_{b}", "diameter", f"EF at d = 1.5 mm ({b})", _fmt(paper), _fmt(ef15),
                           CRITERIA["ef_d15"], ok, n(f"d15_{b}", "")))
        e6 = _at(c, 0.006)
        ok = None if (e6 is None or ef12 is None) else abs(ef12 - e6) < 0.2 * e6
        out.append(Verdict(f"d6_d12_{b}", "diameter", f"6 and 12 mm differ little ({b})", "little difference",
                           f"EF(6 mm) = {_fmt(e6)}, EF(12 mm) = {_fmt(ef12)}", CRITERIA["d6_d12"], ok,
                           n(f"d6_d12_{b}", "")))
        q = {d: (_peak_flow(data, b, d) if data else None) for d in (0.0015, 0.006, 0.012)}
        if None in q.values():
            ok, ours = None, "no time series of oil flow"
        else:
            ok = q[0.0015] < 0.5 * q[0.006] and q[0.0015] < 0.5 * q[0.012]
            ours = ", ".join(f"{_mm(d)}: {v * 6e4:.3g} L/min" for d, v in q.items())
        out.append(Verdict(f"flow_{b}", "diameter", f"1.5 mm gives much lower oil flow than 6 and 12 mm ({b})",
                           "much lower", f"peak |Q| {ours}", CRITERIA["flow"], ok, n(f"flow_{b}", "")))
    return out


def _length(data: SweepData | None, notes: Mapping[str, str]) -> list[Verdict]:
    out = []
    for b in BARRIERS:
        c = data.curve(b) if data else []
        a, z = _at(c, 0.1), _at(c, 2.0)
        if a is None or z is None:
            ok, ours = None, "no results"
        else:
            ok = 0.0 <= z - a < PAPER["length_ef_change_max"]
            ours = f"EF(0.1 m) = {_fmt(a)}, EF(2 m) = {_fmt(z)}, change {z - a:+.3f}; " + \
                   "curve " + ", ".join(f"{x:g} m: {_fmt(y)}" for x, y in c)
        out.append(Verdict(f"length_{b}", "length", f"EF grows slightly with pipe length, by less than 1 ({b})",
                           "grows, change < 1", ours, CRITERIA["length"], ok, notes.get(f"length_{b}", "")))
    return out


def _chamber(data: SweepData | None, notes: Mapping[str, str]) -> list[Verdict]:
    out = []
    for b in BARRIERS:
        c = data.curve(b) if data else []
        if len(c) < 3:
            out.append(Verdict(f"L_optimum_{b}", "chamber", f"an optimum L exists near 80-85 mm ({b})",
                               "optimum near 80-85 mm", "no results", CRITERIA["optimum"], None,
                               notes.get(f"L_optimum_{b}", "")))
            continue
        lmin, efmin = min(c, key=lambda p: p[1])
        ok = 0.07 - 1e-12 <= lmin <= 0.09 + 1e-12 and c[0][1] > efmin and c[-1][1] > efmin
        curve = ", ".join(f"{_mm(x)}: {_fmt(y)}" for x, y in c)
        out.append(Verdict(f"L_optimum_{b}", "chamber", f"an optimum L exists near 80-85 mm ({b})",
                           "optimum near 80-85 mm", f"min EF {_fmt(efmin)} at {_mm(lmin)}; {curve}",
                           CRITERIA["optimum"], ok, notes.get(f"L_optimum_{b}", "")))
        seg = [(x, y) for x, y in c if 0.05 - 1e-12 <= x <= 0.08 + 1e-12]
        ok = None
        if len(seg) >= 2 and math.isclose(seg[0][0], 0.05) and math.isclose(seg[-1][0], 0.08):
            ok = seg[-1][1] < seg[0][1] and all(y2 <= 1.05 * y1 for (_, y1), (_, y2) in zip(seg, seg[1:]))
        out.append(Verdict(f"L_fall_{b}", "chamber", f"EF falls from 50 to 80 mm ({b})", "falls",
                           ", ".join(f"{_mm(x)}: {_fmt(y)}" for x, y in seg) or "no results",
                           CRITERIA["fall_50_80"], ok, notes.get(f"L_fall_{b}", "")))
        e40, e50, e85, e110 = (_at(c, v) for v in (0.04, 0.05, 0.085, 0.11))
        ok = None
        if None not in (e40, e50, e85, e110):
            ok = e40 > 1.1 * e50 and e110 > 1.1 * e85
        out.append(Verdict(f"L_sides_{b}", "chamber", f"sharp rises below 50 mm and above 85 mm ({b})", "sharp rises",
                           f"EF(40) = {_fmt(e40)}, EF(50) = {_fmt(e50)}, EF(85) = {_fmt(e85)}, EF(110) = {_fmt(e110)}",
                           CRITERIA["sharp_sides"], ok, notes.get(f"L_sides_{b}", "")))
    # Test 1 and Test 3 of the paper: the trapezoid.
    r40 = data.row("trapezoid", 0.04) if data else None
    r110 = data.row("trapezoid", 0.11) if data else None
    if r40 is None:
        out.append(Verdict("breakdown_40", "chamber", "L = 40 mm: positive breakdown at the 4th cylinder (trapezoid)",
                           "top stop, cylinder 4", "no results", CRITERIA["breakdown_40"], None,
                           notes.get("breakdown_40", "")))
        out.append(Verdict("peak_acc_40", "chamber", "L = 40 mm: peak bounce acceleration ~4 m/s2 near t = 12.21 s",
                           "4 m/s2 at 12.21 s", "no results", CRITERIA["peak_acc_40"], None,
                           notes.get("peak_acc_40", "")))
    else:
        tops = sorted({e["cylinder"] for e in r40["breakdowns"] if _sign(e) > 0})
        bottoms = sorted({e["cylinder"] for e in r40["breakdowns"] if _sign(e) < 0})
        first = min((e for e in r40["breakdowns"] if _sign(e) > 0), key=lambda e: e["start_s"], default=None)
        ours = f"top stop at cylinders {tops or 'none'}, bottom at {bottoms or 'none'}"
        if first:
            ours += f"; first top stop: cylinder {first['cylinder']} at t = {first['start_s']:.2f} s"
        out.append(Verdict("breakdown_40", "chamber", "L = 40 mm: positive breakdown at the 4th cylinder (trapezoid)",
                           "top stop, cylinder 4", ours, CRITERIA["breakdown_40"], 4 in tops,
                           notes.get("breakdown_40", "")))
        acc = r40["peak_bounce_acc"]
        df = data.series("trapezoid", 0.04, ["chassis.hull.az"])
        when = ""
        if df is not None and "chassis.hull.az" in df:
            summ = data.folder / "cases" / r40["case"] / "summary.json"
            win = json.loads(summ.read_text()).get("ride_window_s") if summ.exists() else None
            t0 = win[0] if win and win[0] is not None else float(df["time"].iloc[0])
            inside = df[df["time"] >= t0 - 1e-9]  # the peak the summary reports is the EF window's
            i = int(inside["chassis.hull.az"].abs().to_numpy().argmax())
            when = f" at t = {float(inside['time'].iloc[i]):.2f} s"
        ok = None if not math.isfinite(acc) else abs(acc - PAPER["breakdown_L40_peak_acc"]) <= 0.5 * 4.0
        out.append(Verdict("peak_acc_40", "chamber", "L = 40 mm: peak bounce acceleration ~4 m/s2 near t = 12.21 s",
                           "4 m/s2 at 12.21 s", f"{_fmt(acc)} m/s2{when}", CRITERIA["peak_acc_40"], ok,
                           notes.get("peak_acc_40", "")))
    if r110 is None:
        out.append(Verdict("breakdown_110", "chamber", "L = 110 mm: negative breakdown at the 5th and 6th wheels, "
                           "slack track (trapezoid)", "bottom stop, cylinders 5, 6", "no results",
                           CRITERIA["breakdown_110"], None, notes.get("breakdown_110", "")))
    else:
        bottoms = sorted({e["cylinder"] for e in r110["breakdowns"] if _sign(e) < 0})
        tops = sorted({e["cylinder"] for e in r110["breakdowns"] if _sign(e) > 0})
        out.append(Verdict("breakdown_110", "chamber", "L = 110 mm: negative breakdown at the 5th and 6th wheels, "
                           "slack track (trapezoid)", "bottom stop, cylinders 5, 6",
                           f"bottom stop at cylinders {bottoms or 'none'}, top at {tops or 'none'}",
                           CRITERIA["breakdown_110"], {5, 6} <= set(bottoms), notes.get("breakdown_110", "")))
    return out


def _barrier(sweeps: Mapping[str, SweepData | None], notes: Mapping[str, str]) -> list[Verdict]:
    pairs = []
    for data in sweeps.values():
        if data is None:
            continue
        t = dict(data.curve("trapezoid"))
        s = dict(data.curve("step"))
        pairs += [(t[x], s[x]) for x in t if x in s]
    if not pairs:
        return [Verdict("step_smoother", "barrier", "the step traverse is smoother than the trapezoid",
                        "EF(step) < EF(trapezoid)", "no results", CRITERIA["step_smoother"], None,
                        notes.get("step_smoother", ""))]
    smoother = sum(1 for t, s in pairs if s < t)
    return [Verdict("step_smoother", "barrier", "the step traverse is smoother than the trapezoid",
                    "EF(step) < EF(trapezoid)", f"{smoother} of {len(pairs)} cases", CRITERIA["step_smoother"],
                    smoother >= 0.8 * len(pairs), notes.get("step_smoother", ""))]


def compare(sweeps: Mapping[str, SweepData | None], notes: Mapping[str, str] | None = None) -> list[Verdict]:
    """Every statement's verdict. sweeps: 'diameter' | 'length' | 'chamber' -> data (or None)."""
    notes = notes or {}
    return [*_diameter(sweeps.get("diameter"), notes), *_length(sweeps.get("length"), notes),
            *_chamber(sweeps.get("chamber"), notes), *_barrier(sweeps, notes)]


def _mark(a: bool | None) -> str:
    return {True: "yes", False: "**no**", None: "no data"}[a]


RIDE_COLUMNS = ("chassis.hull.az", "chassis.hull.z", "chassis.hull.pitch_acc", "chassis.hull.pitch")


def ride_ef(df: Any, *, window_s: tuple[float, float], block_s: float | None = None) -> float:
    """EF (paper 5.1) of a run's series over window_s = (t0, t1) (s): CF = max|s| / rms(s)
    of BA, BD, AA, PA with BD and PA from their values at t0; block_s: average the
    signals over consecutive blocks of that length first (a coarser output rate)."""
    import numpy as np

    t = df["time"].to_numpy()
    m = (t >= window_s[0] - 1e-9) & (t <= window_s[1] + 1e-9)
    sig = [df[c].to_numpy()[m] for c in RIDE_COLUMNS]
    sig[1] = sig[1] - sig[1][0]
    sig[3] = sig[3] - sig[3][0]
    if block_s:
        dt = float(np.median(np.diff(t[m])))
        n = max(1, int(round(block_s / dt)))
        k = len(sig[0]) // n
        sig = [x[: k * n].reshape(k, n).mean(axis=1) for x in sig]
    ef = 0.0
    for x in sig:
        rms = float(np.sqrt(np.mean(x * x)))
        ef += (float(np.max(np.abs(x))) / rms) ** 2 if rms > 0 else math.nan
    return ef


def active_window(df: Any, *, settle_s: float = 1.0, fraction: float = 0.05, margin_s: float = 0.5) -> tuple[float, float]:
    """The traverse: from margin_s before the first to margin_s after the last sample
    (after settle_s) where |bounce acceleration| exceeds ``fraction`` of its peak (s)."""
    import numpy as np

    t = df["time"].to_numpy()
    a = np.abs(df["chassis.hull.az"].to_numpy())
    m = t >= settle_s
    hot = np.nonzero(m & (a > fraction * a[m].max()))[0]
    if len(hot) == 0:
        return float(t[m][0]), float(t[-1])
    return max(settle_s, float(t[hot[0]]) - margin_s), min(float(t[-1]), float(t[hot[-1]]) + margin_s)


def ef_sensitivity(data: SweepData | None, values: list[float]) -> list[str]:
    """Markdown table: the same runs' EF as run, over the traverse only, and on 10 ms block
    means, per barrier and parameter value (how much the metric's definition moves it)."""
    if data is None:
        return []
    out = ["| case | EF as run (window) | EF over the traverse only (window) | EF of 10 ms means, as-run window |",
           "|---|---|---|---|"]
    for b in BARRIERS:
        for v in values:
            r = data.row(b, v)
            df = data.series(b, v, list(RIDE_COLUMNS)) if r else None
            if df is None or not all(c in df for c in RIDE_COLUMNS):
                continue
            summ = data.folder / "cases" / r["case"] / "summary.json"
            w = json.loads(summ.read_text()).get("ride_window_s") if summ.exists() else None
            w0 = (w[0] if w and w[0] is not None else float(df["time"].iloc[0]),
                  w[1] if w and w[1] is not None else float(df["time"].iloc[-1]))
            act = active_window(df)
            out.append(f"| {b}, {data.param.split('.')[-1]} = {v:g} | {_fmt(r['EF'])} ({w0[0]:g}-{w0[1]:g} s) | "
                       f"{_fmt(ride_ef(df, window_s=act))} ({act[0]:.2f}-{act[1]:.2f} s) | "
                       f"{_fmt(ride_ef(df, window_s=w0, block_s=0.01))} |")
    return out if len(out) > 2 else []


def run_settings(data: SweepData | None) -> str:
    """One line on how the sweep's first case was run (from its scenario.yaml and summary.json)."""
    import yaml

    if data is None or not data.rows:
        return ""
    folder = data.folder / "cases" / data.rows[0]["case"]
    try:
        sc = yaml.safe_load((folder / "scenario.yaml").read_text())
        summ = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return ""
    m = sc.get("master", {})
    alg = m.get("algorithm", "jacobi")
    alg = alg.get("type", alg) if isinstance(alg, dict) else alg
    ch = sc.get("units", {}).get("chassis", {})
    phys = (ch.get("parameters") or {}).get("physics_step_s", "default")
    win = summ.get("ride_window_s")
    return (f"{alg}, macro step {m.get('macro_step_s')} s, extrapolation {m.get('extrapolation', 'constant')}, "
            f"chassis physics step {phys} s, track {ch.get('track', 'band')}, "
            f"end time {m.get('end_time_s')} s, EF window {win} s")


OIL_NOTE = ("Per case, from its recorded series over its EF window: the share of time the six oil "
            "chambers sit at the cavitation pressure (mean over the cylinders); the largest oil force "
            "against compression and against extension (any cylinder; the oil's part of the strut force, "
            "-(p_oil - p_tank) A2, from its static value at tank pressure); the energy the oil takes out "
            "while the cylinders compress and while they extend (integral of that force times the "
            "cylinder velocity, all six cylinders).")


def oil_metrics(case_dir: str | Path) -> dict[str, float] | None:
    """What the damping pipes do in one case's cylinders (from its timeseries.parquet).

    Returns cav_pct (% of the EF window the oil chambers sit at the cavitation pressure,
    mean over the cylinders), f_comp / f_ext (N: largest oil force against compression /
    extension, any cylinder; the oil's part of the strut force -(p_oil - p_tank) A2),
    e_comp / e_ext (J: the energy that force takes out while the cylinders compress /
    extend, all cylinders); None without the series. Parameters (bore, rod, tank and
    cavitation pressure) from the case's scenario.yaml over the FMU's defaults.
    """
    import numpy as np
    import yaml

    case_dir = Path(case_dir)
    path = case_dir / "timeseries.parquet"
    if not path.exists():
        return None
    import pandas as pd
    import pyarrow.parquet as pq

    cols = [f"{u}.cylinder[{i}].{s}" for i in range(1, 7)
            for u, s in (("hydraulics", "p_oil"), ("chassis", "velocity"))]
    have = set(pq.read_schema(path).names)
    if "time" not in have or not all(c in have for c in cols):
        return None
    from fmus.params import CircuitParameters

    par = {k: f.default for k, f in CircuitParameters.model_fields.items()}
    try:
        sc = yaml.safe_load((case_dir / "scenario.yaml").read_text()) or {}
        par.update(((sc.get("units") or {}).get("hydraulics") or {}).get("parameters") or {})
    except (OSError, ValueError):
        pass
    try:
        w = json.loads((case_dir / "summary.json").read_text()).get("ride_window_s")
    except (OSError, ValueError):
        w = None
    df = pd.read_parquet(path, columns=["time", *cols])
    t = df["time"].to_numpy()
    t0 = w[0] if w and w[0] is not None else t[0]
    t1 = w[1] if w and w[1] is not None else t[-1]
    m = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    dt = np.gradient(t)[m]
    a2 = 0.25 * math.pi * (float(par["bore_diameter"]) ** 2 - float(par["rod_diameter"]) ** 2)
    p_tank, p_cav = float(par["tank_pressure"]), float(par["cavitation_pressure"])
    cav, f_comp, f_ext, e_comp, e_ext = [], 0.0, 0.0, 0.0, 0.0
    for i in range(1, 7):
        po = df[f"hydraulics.cylinder[{i}].p_oil"].to_numpy()[m]
        v = df[f"chassis.cylinder[{i}].velocity"].to_numpy()[m]
        f = -(po - p_tank) * a2
        cav.append(float(np.mean(po <= p_cav * (1.0 + 1e-6))))
        f_comp, f_ext = max(f_comp, float(f.max())), max(f_ext, float(-f.min()))
        pw = f * v * dt
        e_comp += float(pw[v > 0].sum())
        e_ext += float(pw[v < 0].sum())
    return {"cav_pct": 100.0 * float(np.mean(cav)), "f_comp": f_comp, "f_ext": f_ext,
            "e_comp": e_comp, "e_ext": e_ext}


def _sweep_rows(folder: Path) -> tuple[list[str], list[dict[str, str]]]:
    import csv

    with (folder / "sweep.csv").open(newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        header = reader.fieldnames or []
    return header[: header.index("scenario")], rows


def oil_table(folder: str | Path) -> list[str]:
    """Markdown table of oil_metrics for every ok case of a sweep folder (sorted by
    barrier, then the swept values), with its EF; [] without sweep.csv or series."""
    folder = Path(folder)
    if not (folder / "sweep.csv").exists():
        return []
    params, rows = _sweep_rows(folder)

    def key(r):
        vals = []
        for c in params:
            try:
                vals.append((0, float(r[c]), ""))
            except (TypeError, ValueError):
                vals.append((1, 0.0, str(r[c])))
        return (BARRIERS.index(r["scenario"]) if r["scenario"] in BARRIERS else len(BARRIERS), r["scenario"], vals)

    out = ["| " + " | ".join([*(c.split(".")[-1] for c in params), "scenario", "EF",
                               "chambers at p_cav (% of time)", "oil force against compression, max (N)",
                               "oil force against extension, max (N)", "oil energy in compression (J)",
                               "oil energy in extension (J)"]) + " |",
           "|" + "---|" * (len(params) + 7)]
    for r in sorted((r for r in rows if r.get("status") == "ok"), key=key):
        om = oil_metrics(folder / "cases" / r.get("case", ""))
        if om is None:
            continue
        ef = _fmt(float(r["EF"])) if r.get("EF") else "n/a"
        out.append("| " + " | ".join([*(str(r[c]) for c in params), r["scenario"], ef, f"{om['cav_pct']:.1f}",
                                       f"{om['f_comp']:.0f}", f"{om['f_ext']:.0f}", f"{om['e_comp']:.0f}",
                                       f"{om['e_ext']:.0f}"]) + " |")
    return out if len(out) > 2 else []


def check_table(folder: str | Path) -> list[str]:
    """Markdown table of a check sweep's rows (every status): its swept columns,
    scenario, EF, peak bounce acceleration, breakdown count, wall time, status."""
    import csv

    path = Path(folder) / "sweep.csv"
    if not path.exists():
        return [f"`{folder}`: no sweep.csv"]
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        header = reader.fieldnames or []
    params = header[: header.index("scenario")]
    cols = [*params, "scenario", "EF", "peak_bounce_acc", "breakdowns", "wall_time_s", "status"]
    out = ["| " + " | ".join(c.split(".")[-1] for c in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            if c == "breakdowns":
                try:
                    v = str(len(json.loads(v or "[]")))
                except json.JSONDecodeError:
                    pass
            elif c in ("EF", "peak_bounce_acc", "wall_time_s") and v:
                v = _fmt(float(v), 3 if c != "wall_time_s" else 1)
            cells.append(str(v).replace("|", "/"))
        out.append("| " + " | ".join(cells) + " |")
    return out


def render_markdown(verdicts: list[Verdict], *, figures: list[Path], doc_dir: Path,
                    sources: Mapping[str, str], preamble: str = "",
                    checks: Mapping[str, str | Path] | None = None,
                    sensitivity: list[str] | None = None, oil: list[str] | None = None) -> str:
    """The comparison document. figures: image files (linked relative to doc_dir);
    sources: sweep name -> where its results came from (folder, command); checks:
    title -> folder of a check sweep (runs that show why we disagree), shown as tables
    (its cases' oil_table below each); sensitivity: the lines of ef_sensitivity's table;
    oil: the lines of the diameter sweep's oil_table."""
    agree = sum(1 for v in verdicts if v.agrees)
    total = sum(1 for v in verdicts if v.agrees is not None)
    lines = [
        "# Our results against the paper (Qin et al. 2021, section 5.3)",
        "",
        "Generated by `cosim compare` from the sweep results; do not edit by hand (re-run it).",
        "The paper's statements are those of `../shared/docs/domain-notes.md` section 6.",
        "",
        f"**{agree} of {total} statements with data agree** by the criteria stated beside each.",
        "",
    ]
    if preamble:
        lines += [preamble.strip(), ""]
    lines += ["## Sources", ""]
    lines += [f"- {name}: {src}" for name, src in sources.items()]
    lines.append("")
    titles = {"diameter": "Pipe diameter (l = 0.5 m, L = 85 mm; Figs. 12-13)",
              "length": "Pipe length (d = 6 mm, L = 85 mm; Fig. 14)",
              "chamber": "Gas chamber length (d = 6 mm, l = 0.5 m; Figs. 15-16)",
              "barrier": "Trapezoid against step"}
    for sec, title in titles.items():
        vs = [v for v in verdicts if v.section == sec]
        if not vs:
            continue
        lines += [f"## {title}", "", "| statement | paper | ours | agrees | criterion |", "|---|---|---|---|---|"]
        for v in vs:
            cells = [v.statement, v.paper, v.ours, _mark(v.agrees), v.criterion]
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
        lines.append("")
        noted = [v for v in vs if v.note]
        for v in noted:
            lines += [f"- **{v.statement}** ({_mark(v.agrees)}): {v.note}"]
        if noted:
            lines.append("")
    if sensitivity:
        lines += ["## How much the metric's definition moves EF (same runs, re-evaluated)", "",
                  "EF recomputed here from each run's recorded series (paper 5.1 formula): over the window "
                  "the run used, over the traverse only (from 0.5 s before the first to 0.5 s after the last "
                  "sample with |bounce acceleration| above 5 % of its peak), and on 10 ms block means "
                  "(a coarser output rate, as a plotted or sampled signal would be).", "", *sensitivity, ""]
    if oil:
        lines += ["## What the pipe does in the cylinders (diameter sweep, re-evaluated)", "",
                  OIL_NOTE, "", *oil, ""]
    if checks:
        lines += ["## Checks (runs behind the explanations)", ""]
        for title, folder in checks.items():
            lines += [f"### {title}", "", f"From `{folder}`:", "", *check_table(folder), ""]
            oil_rows = oil_table(folder)
            if oil_rows:
                lines += ["In the cylinders (as in \"What the pipe does in the cylinders\"):", "", *oil_rows, ""]
    if figures:
        lines += ["## Figures", ""]
        for f in figures:
            rel = Path(f).resolve().relative_to(doc_dir.resolve()) if doc_dir.resolve() in Path(f).resolve().parents \
                else Path(f)
            lines += [f"![{Path(f).stem}]({rel.as_posix()})", ""]
    return "\n".join(lines).rstrip() + "\n"


def _plot_ts(ax, data: SweepData, barrier: str, values: list[float], col: str, scale: float, fmt) -> bool:
    drawn = False
    for v in values:
        df = data.series(barrier, v, [col])
        if df is None or col not in df:
            continue
        ax.plot(df["time"], df[col] * scale, lw=0.8, label=fmt(v))
        drawn = True
    if drawn:
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
    return drawn


def make_figures(sweeps: Mapping[str, SweepData | None], fig_dir: str | Path) -> list[Path]:
    """Figures like the paper's Figs. 12-16 into fig_dir; return the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir = Path(fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    written = []

    def ef_panel(ax, data, unit_scale, xlabel):
        for b in BARRIERS:
            c = data.curve(b)
            if c:
                ax.plot([x * unit_scale for x, _ in c], [y for _, y in c], marker="o", label=b)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("EF")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)

    def save(fig, name):
        fig.tight_layout()
        p = fig_dir / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)

    mm = lambda v: f"{v * 1e3:g} mm"  # noqa: E731
    d = sweeps.get("diameter")
    if d is not None and d.rows:
        fig, axes = plt.subplots(1, 3, figsize=(14, 4))
        ef_panel(axes[0], d, 1e3, "pipe diameter d (mm)")
        axes[0].set_title("(a) EF")
        for ax, b, t in ((axes[1], "trapezoid", "(b)"), (axes[2], "step", "(c)")):
            _plot_ts(ax, d, b, [0.0015, 0.006, 0.012], "chassis.hull.az", 1.0, lambda v: f"BA, {mm(v)}")
            ax.set_title(f"{t} bounce acceleration, {b}")
            ax.set_xlabel("t (s)")
            ax.set_ylabel("m/s2")
        save(fig, "fig12-pipe-diameter.png")
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for ax, b, t in ((axes[0], "trapezoid", "(a)"), (axes[1], "step", "(b)")):
            _plot_ts(ax, d, b, [0.0015, 0.006, 0.012], "hydraulics.cylinder[1].oil_flow", 6e4, mm)
            ax.set_title(f"{t} oil flow into cylinder 1, {b}")
            ax.set_xlabel("t (s)")
            ax.set_ylabel("L/min")
        save(fig, "fig13-oil-flow.png")
    ln = sweeps.get("length")
    if ln is not None and ln.rows:
        fig, axes = plt.subplots(1, 3, figsize=(14, 4))
        ef_panel(axes[0], ln, 1.0, "pipe length l (m)")
        axes[0].set_title("(a) EF")
        for ax, b, t in ((axes[1], "trapezoid", "(b)"), (axes[2], "step", "(c)")):
            _plot_ts(ax, ln, b, [0.1, 1.0, 2.0], "chassis.hull.pitch_acc", 1.0, lambda v: f"AA, {v:g} m")
            ax.set_title(f"{t} pitch acceleration, {b}")
            ax.set_xlabel("t (s)")
            ax.set_ylabel("rad/s2")
        save(fig, "fig14-pipe-length.png")
    ch = sweeps.get("chamber")
    if ch is not None and ch.rows:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        ef_panel(axes[0], ch, 1e3, "gas chamber length L (mm)")
        axes[0].set_title("(a) EF")
        _plot_ts(axes[1], ch, "trapezoid", [0.04, 0.085, 0.11], "chassis.hull.az", 1.0, mm)
        axes[1].set_title("(b) bounce acceleration, trapezoid")
        axes[1].set_xlabel("t (s)")
        axes[1].set_ylabel("m/s2")
        save(fig, "fig15-gas-chamber-length.png")
        fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
        any_drawn = False
        for ax, v, t in ((axes[0], 0.04, "(a) Test 1, L = 40 mm"), (axes[1], 0.11, "(b) Test 3, L = 110 mm")):
            cols = [f"hydraulics.cylinder[{i}].end_stop" for i in range(1, 7)]
            df = ch.series("trapezoid", v, cols)
            if df is not None:
                for i, c in enumerate(cols, start=1):
                    if c in df:
                        ax.step(df["time"], df[c] + 0.04 * i, where="post", lw=0.9, label=f"cylinder {i}")
                        any_drawn = True
                ax.set_yticks([-1, 0, 1], ["bottom", "free", "top"])
                ax.legend(fontsize=7, ncol=6)
                ax.grid(True, alpha=0.3)
            ax.set_title(f"{t}: end stops of each cylinder, trapezoid")
        axes[1].set_xlabel("t (s)")
        if any_drawn:
            save(fig, "fig16-breakdowns.png")
        else:
            plt.close(fig)
    return written


def generate(
    dirs: Mapping[str, str | Path],
    *,
    out_md: str | Path,
    fig_dir: str | Path | None = None,
    notes: Mapping[str, str] | None = None,
    preamble: str = "",
    sources: Mapping[str, str] | None = None,
    figures: bool = True,
    checks: Mapping[str, str | Path] | None = None,
) -> tuple[Path, list[Verdict]]:
    """Write the comparison document and figures.

    dirs: 'diameter' | 'length' | 'chamber' -> the sweep's result folder; out_md: the
    markdown file; fig_dir: figures (default: out_md's stem next to it); notes: statement
    key -> explanation; preamble: text after the summary line; sources: sweep -> how it
    was produced (default: its folder); figures: write the figures; checks: title ->
    folder of a check sweep, shown as a table.
    """
    params = {"diameter": DIAMETER, "length": LENGTH, "chamber": CHAMBER}
    sweeps = {k: load_sweep_data(v, params[k]) for k, v in dirs.items() if k in params}
    out_md = Path(out_md)
    fig_dir = Path(fig_dir) if fig_dir else out_md.with_suffix("")
    verdicts = compare(sweeps, notes)
    figs = make_figures(sweeps, fig_dir) if figures else []
    src = dict(sources or {})
    for k, v in dirs.items():
        data = sweeps.get(k)
        n = len(data.rows) if data else 0
        src.setdefault(k, f"`{v}` ({n} ok case(s))" if data else f"`{v}`: no sweep.csv")
        how = run_settings(data)
        if how:
            src[f"{k} settings"] = how
    out_md.parent.mkdir(parents=True, exist_ok=True)
    out_md.write_text(render_markdown(verdicts, figures=figs, doc_dir=out_md.parent, sources=src,
                                      preamble=preamble, checks=checks,
                                      sensitivity=ef_sensitivity(sweeps.get("diameter"), [0.0015, 0.006, 0.012]),
                                      oil=oil_table(dirs["diameter"]) if "diameter" in dirs else None))
    return out_md, verdicts
