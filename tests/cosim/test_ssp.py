"""`cosim export-ssp`: the scenario's system as SSP, run by another master (ecospy, the ecos C++
engine, in its own process) against `cosim run` (run_scenario) on the same scenario.

References: the FMUs' own model descriptions (every SSD connector exists there with the
causality its connection needs) and our master's run, which the ecos run must reproduce:
the chassis trajectory row by row and the forces the chassis received. ecos reports an
input after its transfer at t_k (the value for the step k -> k+1); our recorder reports
the value used over the step that ended at t_k: so ecos row k is our row k + 1.
"""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
import yaml

VENDOR = Path(__file__).resolve().parents[1] / "vendor"
sys.path.insert(0, str(VENDOR))
from vendor_fmus import VENDOR_MAPPING, build_vendor_strut, isolated_build  # noqa: E402

from cosim.cli import main  # noqa: E402
from cosim.errors import BadInput, ScenarioError  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402
from cosim.fmi.ssp import SSC_NS, SSD_NS, export_ssp  # noqa: E402

N = 300
CHASSIS_OUT = ["hull.z", "hull.pitch", "hull.vz", "tension.displacement"] + [f"cylinder[{i}].displacement" for i in range(1, 7)]
CHASSIS_IN = [f"cylinder[{i}].force" for i in range(1, 7)] + ["tension.force"]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return {"hydro": isolated_build("hydro"), "vendor": build_vendor_strut(tmp_path_factory.mktemp("ssp_fmus"))}


def write_scenario(path: Path, fmu: Path, *, mapping=None, events=None, end=N * 1e-3) -> Path:
    data = {"name": path.stem, "units": {"hydraulics": {"path": str(fmu)}},
            # plain Jacobi, as ecos runs it: no feedthrough re-read of the hydraulics' outputs
            "master": {"algorithm": "jacobi", "macro_step_s": 1e-3, "end_time_s": end, "feedthrough": []},
            "road": {"type": "trapezoid"},
            "outputs": {"variables": ["chassis.hull.z"]}}
    if mapping:
        data["units"]["hydraulics"]["mapping"] = mapping
    # the valves' source at the start (every input needs one; a start value in the SSP)
    data["events"] = events if events is not None else [] if mapping else [{"time_s": 0.0, "mode": "road"}]
    path.write_text(yaml.safe_dump(data))
    return path


def run_ecos(ssp: Path, names: list[str]) -> list[list[float]]:
    proc = subprocess.run([sys.executable, str(VENDOR / "ecospy_ssp_run.py"), str(ssp), "0.001", str(N), "start", *names],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    d = json.loads(proc.stdout.strip().splitlines()[-1])
    assert d["time"][-1] == pytest.approx(N * 1e-3, rel=1e-9)
    return d["rows"]


def run_ours(yaml_path: Path) -> dict[str, list[float]]:
    from cosim.run import run_scenario

    cols = ["time"] + [f"chassis.{n}" for n in CHASSIS_OUT + CHASSIS_IN]
    r = run_scenario(load_scenario(yaml_path), None, plots=False, keep_series=cols)
    assert r.ok, r.message
    return r.series


def compare(ecos: list[list[float]], ours: dict[str, list[float]], *, force_tol: float) -> None:
    names = CHASSIS_OUT + CHASSIS_IN
    moved = max(abs(v) for v in ours["chassis.hull.z"])
    assert moved > 1e-3  # the hull settles on its suspension: a real trajectory, not a rest state
    for j, n in enumerate(names):
        col = ours[f"chassis.{n}"]
        if n in CHASSIS_OUT:
            err = max(abs(ecos[k][j] - col[k]) for k in range(N + 1))
            assert err <= 1e-12 * max(1.0, max(abs(v) for v in col)), (n, err)
        else:
            err = max(abs(ecos[k][j] - col[k + 1]) for k in range(N))
            assert err <= force_tol, (n, err)


def test_exported_pair_under_ecos_reproduces_cosim_run(fmus, tmp_path, capsys):
    """Our hydropneumatic FMU + the chassis FMU, exported by the CLI and run by ecos for 0.3 s:
    the chassis trajectory and the cylinder/tension forces equal `cosim run`'s."""
    sc = write_scenario(tmp_path / "pair.yaml", fmus["hydro"])
    out = tmp_path / "pair.ssp"
    assert main(["export-ssp", str(sc), "--out", str(out)]) == 0
    assert "communication step of 0.001 s" in capsys.readouterr().out
    ecos = run_ecos(out, [f"chassis::{n}" for n in CHASSIS_OUT + CHASSIS_IN])
    compare(ecos, run_ours(sc), force_tol=0.0)


def test_vendor_mapping_becomes_linear_transformations(fmus, tmp_path):
    """A swapped scenario (the plain-C vendor strut, mm/kN, extension positive) exports at the vendor's
    names with composed factors (chassis m -> vendor mm, extension positive: -1000; vendor kN
    tension-positive -> chassis N: -1000); ecos applies them and reproduces `cosim run`."""
    sc = write_scenario(tmp_path / "vendor.yaml", fmus["vendor"], mapping=VENDOR_MAPPING)
    done = export_ssp(load_scenario(sc), tmp_path / "vendor.ssp")
    by_pair = {(s, t): (f, o) for s, t, f, o in done.connections}
    assert by_pair[("chassis.cylinder[2].displacement", "hydraulics.strut_2.stroke")] == (-1000.0, 0.0)
    assert by_pair[("hydraulics.strut_2.force", "chassis.cylinder[2].force")] == (-1000.0, 0.0)
    root = ET.fromstring(zipfile.ZipFile(done.path).read("SystemStructure.ssd"))
    lt = root.findall(f".//{{{SSD_NS}}}Connection/{{{SSC_NS}}}LinearTransformation")
    assert len(lt) == 21 and {float(e.get("factor")) for e in lt} == {-1000.0}
    ecos = run_ecos(done.path, [f"chassis::{n}" for n in CHASSIS_OUT + CHASSIS_IN])
    # kN * -1000 in ecos against N from the mapped unit: equal up to rounding of the product
    compare(ecos, run_ours(sc), force_tol=1e-9)


def test_ssd_connectors_exist_in_the_fmus_with_their_causality(fmus, tmp_path):
    """Every connection's ends are variables of the archived FMUs (their own model descriptions),
    start -> output, end -> input; start values as parameter sets; experiment span."""
    from fmpy import read_model_description

    sc = write_scenario(tmp_path / "s.yaml", fmus["hydro"], events=[{"time_s": 0.0, "mode": "road"}])
    done = export_ssp(load_scenario(sc), tmp_path / "s.ssp")
    z = zipfile.ZipFile(done.path)
    assert sorted(z.namelist()) == ["SystemStructure.ssd", "resources/chassis.fmu", "resources/hydraulics.fmu",
                                    "resources/hydraulics.ssv"]
    mds = {}
    for unit in ("hydraulics", "chassis"):
        z.extract(f"resources/{unit}.fmu", tmp_path)
        mds[unit] = {v.name: v.causality for v in read_model_description(str(tmp_path / "resources" / f"{unit}.fmu")).modelVariables}
    root = ET.fromstring(z.read("SystemStructure.ssd"))
    conns = root.findall(f".//{{{SSD_NS}}}Connection")
    assert len(conns) == 21
    for c in conns:
        assert mds[c.get("startElement")][c.get("startConnector")] == "output"
        assert mds[c.get("endElement")][c.get("endConnector")] == "input"
    exp = root.find(f"{{{SSD_NS}}}DefaultExperiment")
    assert float(exp.get("stopTime")) == pytest.approx(N * 1e-3)
    ssv = z.read("resources/hydraulics.ssv").decode()
    assert 'name="valve_b.command"' in ssv and 'name="cylinder[1].displacement"' in ssv


def test_what_ssp_cannot_carry_is_refused(fmus, tmp_path):
    """A valve event mid-run has no SSP form: a located error; a non-.ssp output name is bad input."""
    sc = write_scenario(tmp_path / "ev.yaml", fmus["hydro"], events=[{"time_s": 0.1, "mode": "lift"}])
    with pytest.raises(ScenarioError, match=r"events\[0\].time_s.*no schedule"):
        export_ssp(load_scenario(sc), tmp_path / "ev.ssp")
    with pytest.raises(BadInput, match=r"\.ssp"):
        export_ssp(load_scenario(write_scenario(tmp_path / "ok.yaml", fmus["hydro"])), tmp_path / "x.zip")
    assert main(["export-ssp", str(tmp_path / "missing.yaml")]) == 2


def test_six_strut_instances_export_and_reproduce_under_ecos(tmp_path):
    """Six instances of the one-strut C FMU + the chassis: seven components sharing one archived FMU,
    each strut's start values (its parameter in bar, its displacement flowed from the chassis' static
    compression, in mm extension positive) and the chassis' tension force from an event at t = 0 in
    their parameter sets; ecos runs it and reproduces `cosim run` (chassis trajectory and forces)."""
    from vendor_fmus import ONE_STRUT_MAPPING, build_one_strut

    fmu = build_one_strut(tmp_path)
    data = {"name": "six", "units": {
        "strut{i}": {"for": {"i": "1..6"}, "type": "fmu", "path": str(fmu), "parameters": {"precharge_pressure": 5.875},
                     "mapping": dict(ONE_STRUT_MAPPING)},
        "chassis": {"type": "pybullet", "parameters": {"static_compression_m": 0.0195}}},
        "master": {"algorithm": "jacobi", "macro_step_s": 1e-3, "end_time_s": N * 1e-3, "feedthrough": []},
        "road": {"type": "trapezoid"}, "outputs": {"variables": ["chassis.hull.z"]},
        "events": [{"time_s": 0.0, "set": {"chassis.tension.force": 9000.0}}]}
    sc = tmp_path / "six.yaml"
    sc.write_text(yaml.safe_dump(data, sort_keys=False))
    done = export_ssp(load_scenario(sc), tmp_path / "six.ssp")
    z = zipfile.ZipFile(done.path)
    names = sorted(z.namelist())
    assert names == sorted(["SystemStructure.ssd", "resources/strut.fmu", "resources/chassis.fmu", "resources/chassis.ssv"]
                           + [f"resources/strut{i}.ssv" for i in range(1, 7)])
    root = ET.fromstring(z.read("SystemStructure.ssd"))
    comps = root.findall(f".//{{{SSD_NS}}}Component")
    assert [c.get("name") for c in comps] == [f"strut{i}" for i in range(1, 7)] + ["chassis"]
    assert {c.get("source") for c in comps[:6]} == {"resources/strut.fmu"}
    ssv3 = z.read("resources/strut3.ssv").decode()
    assert 'name="precharge_pressure"' in ssv3 and 'value="5.875"' in ssv3
    assert 'name="rod_displacement"' in ssv3 and 'value="-19.5"' in ssv3
    assert 'name="tension.force"' in z.read("resources/chassis.ssv").decode()
    ecos = run_ecos(done.path, [f"chassis::{n}" for n in CHASSIS_OUT + CHASSIS_IN])
    compare(ecos, run_ours(sc), force_tol=1e-9)


def test_an_existing_archive_is_not_overwritten(fmus, tmp_path, capsys):
    """`--out existing.ssp` is exit 2 and leaves the file as it was; --force replaces it."""
    sc = write_scenario(tmp_path / "s.yaml", fmus["hydro"])
    out = tmp_path / "mine.ssp"
    out.write_bytes(b"my own archive")
    assert main(["export-ssp", str(sc), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "--force" in err and out.read_bytes() == b"my own archive"
    assert main(["export-ssp", str(sc), "--out", str(out), "--force"]) == 0
    assert zipfile.is_zipfile(out)


def test_a_scripted_unit_cannot_be_exported(fmus, tmp_path):
    data = yaml.safe_load(write_scenario(tmp_path / "s.yaml", fmus["hydro"]).read_text())
    data["units"]["chassis"] = {"type": "pybullet"}
    data["units"]["spring"] = {"type": "scripted", "inputs": {"x": "m"}, "outputs": {"f": "N"}, "d": [[1.0]]}
    data["connections"] = ["default", {"from": "chassis.hull.z", "to": "spring.x"}]
    p = tmp_path / "scripted.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError, match=r"units.spring.*scripted: it has no FMU to export"):
        export_ssp(load_scenario(p), tmp_path / "x.ssp")
