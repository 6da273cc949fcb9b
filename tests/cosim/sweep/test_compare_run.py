"""`cosim compare --run PLAN`: the plan's sweeps run as one job on one cluster (the real
co-simulation runner on 0.1 s cases of the shipped scenarios), then the document from
them. Checked against: each sweep run alone by `cosim sweep` (the same rows, EF equal),
the folders' refusal and resume rules of `cosim sweep`, and plan files with mistakes."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from cosim import cli
from cosim.sweep import read_results

ROOT = Path(__file__).resolve().parents[3]
SHORT = {"master.end_time_s": 0.1, "outputs.ride_window_s": [0.0, None]}


def _sweep(path: Path, grid: dict, scenarios=("trapezoid",)) -> str:
    path.write_text(yaml.safe_dump({"scenarios": {s: str(ROOT / "scenarios" / f"{s}.yaml") for s in scenarios},
                                    "set": dict(SHORT), "grid": grid}, sort_keys=False))
    return path.name


@pytest.fixture
def plan(tmp_path) -> Path:
    d = tmp_path / "plan"
    (d / "checks").mkdir(parents=True)
    hyd = "units.hydraulics.parameters."
    files = {"diameter": _sweep(d / "dia.yaml", {hyd + "pipe_diameter": [0.003, 0.006]}, ("trapezoid", "step")),
             "length": _sweep(d / "len.yaml", {hyd + "pipe_length": [0.5]}),
             "chamber": _sweep(d / "cham.yaml", {hyd + "gas_chamber_length": [0.085, 0.11]})}
    _sweep(d / "checks" / "tank.yaml", {hyd + "tank_pressure": [101325.0, 1100000.0]})
    (d / "notes.yaml").write_text(yaml.safe_dump({"preamble": "PLAN PREAMBLE"}))
    (d / "fit.yaml").write_text(yaml.safe_dump({"statements": ["d6_d12_trapezoid"]}))
    path = d / "plan.yaml"
    path.write_text(yaml.safe_dump({"description": "a small plan", "sweeps": files,
                                    "checks": {"tank pressure check": "checks/tank.yaml"}, "notes": "notes.yaml",
                                    "fit_set": "fit.yaml"},
                                   sort_keys=False))
    return path


def test_compare_run_equals_each_sweep_alone_and_keeps_the_sweep_rules(plan, tmp_path, dask_client, capsys):
    results, doc = tmp_path / "results", tmp_path / "doc" / "cmp.md"
    sched = ["--scheduler", dask_client.scheduler.address]
    argv = ["compare", "--run", str(plan), "--results", str(results), "--out", str(doc), "--no-progress", *sched]
    assert cli.main(argv) == 0, capsys.readouterr().err
    text = doc.read_text()
    assert "PLAN PREAMBLE" in text and "tank pressure check" in text  # the plan's notes and check
    assert "**Fit set**" in text and "**Held out**" in text  # the plan's fit set scored apart
    expected = {"dia": 4, "len": 1, "cham": 2, "checks/tank": 2}
    for name, n in expected.items():
        rows = read_results(results / name)
        assert len(rows) == n and all(r["status"] == "ok" for r in rows), (name, rows)
        assert (results / name / "provenance.txt").exists() and (results / name / "sweep.yaml").exists()
    # the diameter sweep alone through `cosim sweep`: the same cases, the same EF
    alone = tmp_path / "alone"
    assert cli.main(["sweep", str(plan.parent / "dia.yaml"), "--out", str(alone), "--no-progress", *sched]) == 0
    ef = {r["case"]: float(r["EF"]) for r in read_results(results / "dia")}
    assert {r["case"]: float(r["EF"]) for r in read_results(alone)} == ef
    capsys.readouterr()
    # again without --resume: refused before anything runs, nothing rewritten
    before = (results / "dia" / "sweep.csv").read_text()
    assert cli.main(argv) == 2
    assert "--resume" in capsys.readouterr().err
    assert (results / "dia" / "sweep.csv").read_text() == before
    # with --resume: every case already done, none run again
    assert cli.main(argv + ["--resume"]) == 0
    assert (results / "dia" / "sweep.csv").read_text() == before


@pytest.mark.parametrize("edit, where", [
    (lambda p: p.update(colour="red"), "colour"),
    (lambda p: p.update(sweeps={}), "sweeps"),
    (lambda p: p["checks"].update({"gone": "checks/none.yaml"}), "checks.gone"),
    (lambda p: p["sweeps"].update(width="dia.yaml"), "sweeps.width"),
    (lambda p: p.update(fit_set="nofile.yaml"), "fit_set"),
])
def test_a_bad_plan_is_exit_2_naming_the_field(plan, tmp_path, capsys, edit, where):
    data = yaml.safe_load(plan.read_text())
    edit(data)
    plan.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "results"
    assert cli.main(["compare", "--run", str(plan), "--results", str(out), "--out", str(tmp_path / "x.md")]) == 2
    err = capsys.readouterr().err
    assert where in err and str(plan) in err and "Traceback" not in err
    assert not (tmp_path / "x.md").exists() and not any(out.rglob("sweep.csv"))


def test_the_shipped_plan_names_existing_sweeps():
    """The shipped plan loads: every sweep file and the notes exist (what --run would run)."""
    from cosim.sweep.plan import load_plan, plan_folders

    plan, files = load_plan(ROOT / "scenarios" / "sweeps" / "paper-comparison.yaml")
    assert set(plan.sweeps) == {"diameter", "length", "chamber", "slack"} and len(plan.checks) == 4
    folders = plan_folders(files, Path("runs/sweeps"))
    assert folders["diameter"] == Path("runs/sweeps/pipe-diameter")
    assert folders["check:d = 1.5 mm at smaller macro steps"] == Path("runs/sweeps/checks/d15-macro-step")


def test_run_options_without_run_and_a_bad_worker_count_are_exit_2(plan, tmp_path, capsys):
    """--resume / --workers belong to --run; --workers 0 is refused before any sweep is expanded."""
    out = tmp_path / "results"
    assert cli.main(["compare", "--results", str(out), "--resume", "--out", str(tmp_path / "x.md")]) == 2
    assert "--run PLAN" in capsys.readouterr().err
    assert cli.main(["compare", "--run", str(plan), "--workers", "0", "--results", str(out),
                     "--out", str(tmp_path / "x.md")]) == 2
    assert "--workers 0: need at least 1" in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "x.md").exists()
