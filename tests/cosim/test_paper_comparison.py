"""The paper-comparison generator against the paper's own statements (domain-notes
section 6): synthetic sweep results built to satisfy each statement must be judged
"agrees", and results built to contradict them "disagrees"; the document and the
figures like Figs. 12-16 are written."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cosim.paper_comparison import CHAMBER, DIAMETER, LENGTH, generate
from cosim.sweep.results import csv_columns

T = np.linspace(0.0, 20.0, 401)


def _write(folder: Path, param: str, rows: list[dict], series: dict | None = None) -> None:
    folder.mkdir(parents=True)
    cols = csv_columns([param])
    with (folder / "sweep.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            case = f"{r['scenario']}__{r[param]!r}"
            w.writerow({param: repr(r[param]), "scenario": r["scenario"], "EF": repr(r["EF"]),
                        "peak_bounce_acc": repr(r.get("acc", 1.0)), "breakdowns": json.dumps(r.get("bd", [])),
                        "wall_time_s": "1.0", "status": r.get("status", "ok"), "case": case})
            if series and (r["scenario"], r[param]) in series:
                (folder / "cases" / case).mkdir(parents=True)
                pd.DataFrame({"time": T, **series[(r["scenario"], r[param])]}).to_parquet(
                    folder / "cases" / case / "timeseries.parquet")


def _flow(q_peak: float) -> dict:
    return {f"hydraulics.cylinder[{i}].oil_flow": q_peak * np.sin(T) for i in range(1, 7)} | {
        "chassis.hull.az": np.sin(3 * T), "chassis.hull.pitch_acc": np.cos(2 * T)}


def _paperlike(root: Path, *, ef15=(21.25, 11.34), flows=(1e-5, 8e-5, 9e-5), bd40=4, length_rise=0.5,
               step_factor=0.6) -> dict:
    ds = [0.0015, 0.003, 0.0045, 0.006, 0.0075, 0.009, 0.012]
    shape = {0.0015: 1.0, 0.003: 0.45, 0.0045: 0.2, 0.006: 0.0, 0.0075: 0.02, 0.009: 0.04, 0.012: 0.06}
    rows, series = [], {}
    for b, e15 in zip(("trapezoid", "step"), ef15):
        base = 6.0 if b == "trapezoid" else 6.0 * step_factor
        for d in ds:
            rows.append({"scenario": b, DIAMETER: d, "EF": base + (e15 - base) * shape[d]})
        for d, q in zip((0.0015, 0.006, 0.012), flows):
            series[(b, d)] = _flow(q)
    _write(root / "pipe-diameter", DIAMETER, rows, series)
    rows = []
    for b in ("trapezoid", "step"):
        base = 6.0 if b == "trapezoid" else 6.0 * step_factor
        for l in (0.1, 0.5, 1.0, 1.5, 2.0):
            rows.append({"scenario": b, LENGTH: l, "EF": base + length_rise * (l - 0.1) / 1.9})
    _write(root / "pipe-length", LENGTH, rows)
    rows = []
    ef_L = {0.04: 14.0, 0.05: 8.0, 0.06: 7.0, 0.07: 6.5, 0.08: 6.0, 0.085: 6.1, 0.09: 6.6, 0.1: 8.0, 0.11: 11.0}
    for b in ("trapezoid", "step"):
        for L, ef in ef_L.items():
            r = {"scenario": b, CHAMBER: L, "EF": ef if b == "trapezoid" else ef * step_factor}
            if b == "trapezoid" and L == 0.04:
                r["bd"] = [{"cylinder": bd40, "stop": "top", "value": 1, "start_s": 12.0}]
                r["acc"] = 4.2
            if b == "trapezoid" and L == 0.11:
                r["bd"] = [{"cylinder": c, "stop": "bottom", "start_s": 13.0} for c in (5, 6)]  # episode form: no value
            rows.append(r)
    es = {f"hydraulics.cylinder[{i}].end_stop": np.where((T > 12) & (T < 12.3) & (i == 4), 1, 0) for i in range(1, 7)}
    _write(root / "gas-chamber-length", CHAMBER, rows,
           {("trapezoid", 0.04): {**es, "chassis.hull.az": np.sin(T)}, ("trapezoid", 0.11): es,
            ("trapezoid", 0.085): {"chassis.hull.az": np.sin(T)}})
    return {"diameter": root / "pipe-diameter", "length": root / "pipe-length", "chamber": root / "gas-chamber-length"}


def test_results_shaped_like_the_paper_agree_everywhere(tmp_path):
    dirs = _paperlike(tmp_path / "res")
    md, verdicts = generate(dirs, out_md=tmp_path / "docs" / "paper-comparison.md",
                            notes={"d15_trapezoid": "a note that must appear"})
    bad = [(v.key, v.ours) for v in verdicts if v.agrees is not True]
    assert not bad
    text = md.read_text()
    assert "21.25" in text and "11.34" in text  # the paper's numbers stand beside ours
    assert "a note that must appear" in text
    figs = sorted(p.name for p in (tmp_path / "docs" / "paper-comparison").iterdir())
    assert figs == ["fig12-pipe-diameter.png", "fig13-oil-flow.png", "fig14-pipe-length.png",
                    "fig15-gas-chamber-length.png", "fig16-breakdowns.png"]
    assert "](paper-comparison/fig12-pipe-diameter.png)" in text


@pytest.mark.parametrize(
    ("kwargs", "disagree"),
    [
        ({"ef15": (10.0, 11.34)}, {"d15_trapezoid"}),  # 10 vs 21.25 is outside 30 %
        ({"flows": (8e-5, 8e-5, 9e-5)}, {"flow_trapezoid", "flow_step"}),
        ({"bd40": 2}, {"breakdown_40"}),
        ({"length_rise": 1.5}, {"length_trapezoid", "length_step"}),
        ({"step_factor": 1.3}, {"step_smoother"}),
    ],
)
def test_results_contradicting_a_statement_are_flagged(tmp_path, kwargs, disagree):
    dirs = _paperlike(tmp_path / "res", **kwargs)
    _, verdicts = generate(dirs, out_md=tmp_path / "pc.md", figures=False)
    got = {v.key for v in verdicts if v.agrees is False}
    assert disagree <= got
    if "step_factor" not in kwargs:
        assert got == disagree


def test_missing_sweeps_say_no_data(tmp_path):
    md, verdicts = generate({"diameter": tmp_path / "nope", "length": tmp_path / "nope2",
                             "chamber": tmp_path / "nope3"}, out_md=tmp_path / "pc.md")
    assert all(v.agrees is None for v in verdicts)
    assert "no sweep.csv" in md.read_text()


def test_check_sweeps_are_tabulated_with_every_status(tmp_path):
    dirs = _paperlike(tmp_path / "res")
    check = tmp_path / "check"
    _write(check, "master.macro_step_s", [{"scenario": "trapezoid", "master.macro_step_s": 1e-3, "EF": 30.0},
                                          {"scenario": "trapezoid", "master.macro_step_s": 1e-4, "EF": 21.0,
                                           "status": "diverged: x"}])
    md, _ = generate(dirs, out_md=tmp_path / "pc.md", figures=False, checks={"macro step at d = 1.5 mm": check})
    text = md.read_text()
    assert "### macro step at d = 1.5 mm" in text
    assert "| 0.001 | trapezoid | 30.000 |" in text and "diverged: x" in text


def test_ride_ef_of_sines_is_eight_and_active_window_finds_the_burst():
    from cosim.paper_comparison import active_window, ride_ef

    t = np.arange(0.0, 20.0 + 1e-9, 1e-3)
    # four sines over whole periods: CF = sqrt(2) each, so EF = 4 * 2 = 8 (paper 5.1 formula);
    # the accelerations given by their velocities (the metric takes velocity changes)
    df = pd.DataFrame({"time": t, "chassis.hull.vz": -np.cos(2 * np.pi * 1.0 * t) / (2 * np.pi),
                       "chassis.hull.z": np.sin(2 * np.pi * 0.5 * t),
                       "chassis.hull.pitch_rate": -np.cos(2 * np.pi * 2.0 * t) / (4 * np.pi),
                       "chassis.hull.pitch": np.sin(2 * np.pi * 0.25 * t)})
    assert ride_ef(df, window_s=(0.0, 20.0)) == pytest.approx(8.0, rel=2e-3)
    assert ride_ef(df, window_s=(0.0, 20.0), sample_s=0.01) == pytest.approx(8.0, rel=5e-3)  # slow sines survive
    burst = df.copy()
    inside = (t > 5.0) & (t < 9.0)  # a 3 Hz acceleration sin(6 pi t) there, none outside
    burst["chassis.hull.vz"] = np.where(inside, -np.cos(6 * np.pi * t) / (6 * np.pi), -1.0 / (6 * np.pi))
    t0, t1 = active_window(burst)
    assert t0 == pytest.approx(4.5, abs=0.01) and t1 == pytest.approx(9.5, abs=0.01)
    # a quiet stretch inflates CF: the burst over 19 s vs over its own 4 s, CF^2 ratio ~ 19/4
    whole = ride_ef(burst, window_s=(1.0, 20.0)) - ride_ef(df, window_s=(1.0, 20.0)) + 2.0
    assert whole == pytest.approx(2.0 * 19.0 / 4.0, rel=0.05)


def test_oil_table_reads_cavitation_forces_and_energies_from_the_series(tmp_path):
    import math

    import yaml

    from cosim.paper_comparison import oil_metrics, oil_table

    t = np.arange(0.0, 4.0 + 1e-9, 1e-3)
    v = np.where(t < 2.0, 0.1, -0.1)                      # compress for 2 s, then extend
    p_oil = np.where(t < 2.0, 5e3, 101325.0 + 1e6)        # cavitating, then 1 MPa above the tank
    series = {"time": t}
    for i in range(1, 7):
        series[f"hydraulics.cylinder[{i}].p_oil"] = p_oil
        series[f"chassis.cylinder[{i}].velocity"] = v
    folder = tmp_path / "sweep"
    _write(folder, DIAMETER, [{"scenario": "trapezoid", DIAMETER: 0.0015, "EF": 10.0}])
    case = folder / "cases" / "trapezoid__0.0015"
    case.mkdir(parents=True)
    pd.DataFrame(series).to_parquet(case / "timeseries.parquet")
    (case / "scenario.yaml").write_text(yaml.safe_dump({"units": {"hydraulics": {"parameters": {}}}}))
    (case / "summary.json").write_text(json.dumps({"ride_window_s": [1.0, 3.0]}))
    a2 = 0.25 * math.pi * (0.06**2 - 0.05**2)
    om = oil_metrics(case)
    assert om["cav_pct"] == pytest.approx(50.0, abs=0.1)             # window 1-3 s, half of it cavitating
    assert om["f_comp"] == pytest.approx((101325.0 - 5e3) * a2)      # the cavitation cap, ~83 N
    assert om["f_ext"] == pytest.approx(1e6 * a2)
    assert om["e_comp"] == pytest.approx(6 * (101325.0 - 5e3) * a2 * 0.1 * 1.0, rel=2e-3)
    assert om["e_ext"] == pytest.approx(6 * 1e6 * a2 * 0.1 * 1.0, rel=2e-3)
    lines = oil_table(folder)
    assert len(lines) == 3 and lines[2].startswith("| 0.0015 | trapezoid | 10.00 | 50.0 | 83 | 864 |")


@pytest.mark.parametrize("kwargs", [{}, {"ef15": (10.0, 11.34)}, {"flows": (8e-5, 8e-5, 9e-5)}, {"bd40": 2},
                                    {"length_rise": 1.5}, {"step_factor": 1.3}])
def test_each_verdict_margin_has_the_sign_of_its_verdict(tmp_path, kwargs):
    """The signed margins the sensitivity study and the fit use (cosim.paper_statements) are
    > = 0 where the statement agrees and <= 0 where it does not, on the same synthetic
    results the verdicts are checked on; the paper's numbers give the relative error."""
    dirs = _paperlike(tmp_path / "res", **kwargs)
    _, verdicts = generate(dirs, out_md=tmp_path / "pc.md", figures=False)
    assert len(verdicts) == 22
    for v in verdicts:
        if v.agrees is None:
            assert v.margin is None
            continue
        assert v.margin is not None, v.key
        assert (v.margin >= 0) if v.agrees else (v.margin <= 0), (v.key, v.agrees, v.margin)
    by = {v.key: v for v in verdicts}
    ef15 = kwargs.get("ef15", (21.25, 11.34))[0]
    assert by["d15_trapezoid"].error == pytest.approx((ef15 - 21.25) / 21.25)
    assert by["peak_acc_40"].error == pytest.approx((4.2 - 4.0) / 4.0)
    assert by["d15_trapezoid"].metrics["EF_d1.5"] == pytest.approx(ef15)


def test_fit_set_scores_apart_and_the_slack_sweep_judges_the_slack_statement(tmp_path):
    """--fit-set: the fit statements and the held-out rest are counted apart (and a key that
    names no statement is refused); --slack: breakdown_110 is judged on the chain sweep."""
    from cosim.errors import BadInput
    from cosim.paper_comparison import fit_scores

    dirs = _paperlike(tmp_path / "res")
    slack = tmp_path / "slack"
    _write(slack, CHAMBER, [{"scenario": "trapezoid", CHAMBER: 0.11, "EF": 11.0,
                             "bd": [{"cylinder": 3, "stop": "bottom", "start_s": 13.0}]}])
    md, verdicts = generate({**dirs, "slack": slack}, out_md=tmp_path / "pc.md", figures=False,
                            fit_set=["d15_trapezoid", "breakdown_110"])
    by = {v.key: v for v in verdicts}
    assert by["breakdown_110"].agrees is False and "chain track" in by["breakdown_110"].statement
    text = md.read_text()
    assert "**Fit set** (2 statements" in text and "1 of 2 with data agree" in text
    assert "**Held out** (20 statements): 20 of 20 with data agree" in text
    assert "yes (fit)" in text
    assert fit_scores(verdicts, ["d15_trapezoid"])[-1].startswith("**Held out** (21")
    with pytest.raises(BadInput, match="valid keys"):
        fit_scores(verdicts, ["no_such_statement"])
