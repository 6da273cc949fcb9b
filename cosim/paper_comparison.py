"""Hold the sweeps against the paper: docs/paper-comparison.md and its figures.

Reads the results of the three shipped sweeps (``cosim sweep scenarios/sweeps/*.yaml``:
a folder each with sweep.csv and cases/<case>/timeseries.parquet) and, for each of the
paper's statements (Qin et al. 2021, section 5.3; ../shared/docs/domain-notes.md
section 6), puts our number or trend beside the paper's and says whether it agrees by
a criterion stated next to it. Figures like the paper's Figs. 12-16 are written next to
the markdown. Nothing in the document is typed by hand except the notes passed in
(``notes``: statement key -> explanation, e.g. why we disagree and which run shows it).

The statements themselves (verdicts, margins, the metrics behind them) are judged in
cosim.paper_statements, shared with cosim.sensitivity; this module renders them.

Units: pipe diameter, pipe length and gas chamber length in the sweep files are metres
(shown in mm / m); accelerations m/s2, rad/s2; oil flow m3/s (shown in L/min); time s.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from cosim.paper_statements import (
    BARRIERS,
    CHAMBER,
    CRITERIA,
    DIAMETER,
    LENGTH,
    PAPER,
    RIDE_COLUMNS,
    SWEEP_PARAMS,
    SweepData,
    Verdict,
    active_window,
    compare,
    load_sweep_data,
    ride_ef,
)
from cosim.paper_statements import fmt_num as _fmt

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
    "fit_scores",
    "PAPER",
    "CRITERIA",
    "CHAMBER",
    "DIAMETER",
    "LENGTH",
    "RIDE_COLUMNS",
]


def _mark(a: bool | None) -> str:
    return {True: "yes", False: "**no**", None: "no data"}[a]


def ef_sensitivity(data: SweepData | None, values: list[float]) -> list[str]:
    """Markdown table: the same runs' EF as run, over the traverse only, and on a 10 ms grid
    (instead of 5 ms), per barrier and parameter value (how much the metric's definition moves it)."""
    if data is None:
        return []
    out = ["| case | EF as run (window) | EF over the traverse only (window) | EF on a 10 ms grid, as-run window |",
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
                       f"{_fmt(ride_ef(df, window_s=w0, sample_s=0.01))} |")
    return out if len(out) > 2 else []


def run_settings(data: SweepData | None) -> str:
    """How the sweep's cases were run, per scenario (from each scenario's first case's
    scenario.yaml and summary.json): 'trapezoid: ...; step: ...'."""
    import yaml

    if data is None or not data.rows:
        return ""
    first: dict[str, str] = {}
    for r in data.rows:
        first.setdefault(r.get("scenario", ""), r["case"])
    parts = []
    for name, case in first.items():
        folder = data.folder / "cases" / case
        try:
            sc = yaml.safe_load((folder / "scenario.yaml").read_text())
            summ = json.loads((folder / "summary.json").read_text())
        except (OSError, ValueError):
            continue
        m = sc.get("master", {})
        alg = m.get("algorithm", "jacobi")
        if isinstance(alg, dict):
            opts = ", ".join(f"{k} {v}" for k, v in alg.items() if k != "type")
            alg = alg.get("type", "?") + (f" ({opts})" if opts else "")
        ch = sc.get("units", {}).get("chassis", {})
        phys = (ch.get("parameters") or {}).get("physics_step_s", "default")
        win = summ.get("ride_window_s")
        grid = (sc.get("outputs") or {}).get("ride_sample_s", "default")
        parts.append(f"{name}: {alg}, macro step {m.get('macro_step_s')} s, extrapolation "
                     f"{m.get('extrapolation', 'constant')}, chassis physics step {phys} s, track "
                     f"{ch.get('track', 'band')}, end time {m.get('end_time_s')} s, EF window {win} s on a {grid} s grid")
    return "; ".join(parts)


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


def fit_scores(verdicts: Sequence[Verdict], fit_set: Sequence[str]) -> list[str]:
    """Markdown lines scoring the fit set and the held-out statements apart.

    fit_set: the statement keys a configuration was fitted to; every other statement
    is held out. A key that names no statement is a BadInput (listing the valid keys).
    """
    from cosim.errors import BadInput

    keys = [v.key for v in verdicts]
    unknown = sorted(set(fit_set) - set(keys))
    if unknown:
        raise BadInput(f"fit set names no statement: {unknown}; valid keys: {', '.join(keys)}")

    def score(vs: list[Verdict]) -> str:
        with_data = [v for v in vs if v.agrees is not None]
        return f"{sum(1 for v in with_data if v.agrees)} of {len(with_data)} with data agree"

    fit = [v for v in verdicts if v.key in fit_set]
    held = [v for v in verdicts if v.key not in fit_set]
    return [f"**Fit set** ({len(fit)} statements of the fit set, to which the paper configuration is fitted: "
            f"{', '.join(v.key for v in fit)}): {score(fit)}.", "",
            f"**Held out** ({len(held)} statements): {score(held)}."]


def render_markdown(verdicts: list[Verdict], *, figures: list[Path], doc_dir: Path,
                    sources: Mapping[str, str], preamble: str = "",
                    checks: Mapping[str, str | Path] | None = None,
                    sensitivity: list[str] | None = None, oil: list[str] | None = None,
                    fit_set: Sequence[str] | None = None, title: str | None = None) -> str:
    """The comparison document. figures: image files (linked relative to doc_dir);
    sources: sweep name -> where its results came from (folder, command); checks:
    title -> folder of a check sweep (runs that show why we disagree), shown as tables
    (its cases' oil_table below each); sensitivity: the lines of ef_sensitivity's table;
    oil: the lines of the diameter sweep's oil_table; fit_set: statement keys a
    configuration was fitted to (scored apart from the held-out rest); title: the heading."""
    agree = sum(1 for v in verdicts if v.agrees)
    total = sum(1 for v in verdicts if v.agrees is not None)
    lines = [
        f"# {title or 'Our results against the paper (Qin et al. 2021, section 5.3)'}",
        "",
        "Generated by `cosim compare` from the sweep results; do not edit by hand (re-run it).",
        "The paper's statements are those of `../shared/docs/domain-notes.md` section 6.",
        "",
        f"**{agree} of {total} statements with data agree** by the criteria stated beside each.",
        "",
    ]
    if fit_set:
        lines += [*fit_scores(verdicts, fit_set), ""]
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
            mark = _mark(v.agrees) + (" (fit)" if fit_set and v.key in fit_set else "")
            cells = [v.statement, v.paper, v.ours, mark, v.criterion]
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
                  "sample with |bounce acceleration| above 5 % of its peak), and on a 10 ms grid instead of 5 ms "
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
    """Plot column col of each value's run; ``grid_acc:<velocity column>``: that velocity's
    changes over the ride metric's 5 ms grid (the acceleration EF is computed from)."""
    import numpy as np

    from cosim.observers.ride import DEFAULT_SAMPLE_INTERVAL_S as dt

    vel = col.partition(":")[2] if col.startswith("grid_acc:") else None
    drawn = False
    for v in values:
        name = vel or col
        df = data.series(barrier, v, [name])
        if df is None or name not in df:
            continue
        t = df["time"].to_numpy(dtype=float)
        if vel is not None:
            g = np.arange(t[0], t[-1] + 1e-12, dt)
            y = np.diff(np.interp(g, t, df[name].to_numpy(dtype=float))) / dt
            t = g[1:]
        else:
            y = df[name].to_numpy(dtype=float)
        ax.plot(t, y * scale, lw=0.8, label=fmt(v))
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
            _plot_ts(ax, d, b, [0.0015, 0.006, 0.012], "grid_acc:chassis.hull.vz", 1.0, lambda v: f"BA, {mm(v)}")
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
        _plot_ts(axes[1], ch, "trapezoid", [0.04, 0.085, 0.11], "grid_acc:chassis.hull.vz", 1.0, mm)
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
    fit_set: Sequence[str] | None = None,
    title: str | None = None,
) -> tuple[Path, list[Verdict]]:
    """Write the comparison document and figures.

    dirs: 'diameter' | 'length' | 'chamber' (| 'slack': the chamber sweep on the chain
    track, for the slack-track statement) -> the sweep's result folder; out_md: the
    markdown file; fig_dir: figures (default: out_md's stem next to it); notes: statement
    key -> explanation; preamble: text after the summary line; sources: sweep -> how it
    was produced (default: its folder); figures: write the figures; checks: title ->
    folder of a check sweep, shown as a table; fit_set: statement keys a configuration
    was fitted to (scored apart from the held-out rest); title: the document's heading.
    """
    sweeps = {k: load_sweep_data(v, SWEEP_PARAMS[k]) for k, v in dirs.items() if k in SWEEP_PARAMS}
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
                                      oil=oil_table(dirs["diameter"]) if "diameter" in dirs else None,
                                      fit_set=fit_set, title=title))
    return out_md, verdicts
