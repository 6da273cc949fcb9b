"""Swapping the hydraulic unit for a vendor FMU this project did not generate with pythonfmu.

The vendor FMU is plain C (tests/vendor/vendor_strut.c, FMI 2.0 co-simulation, compiled
here with gcc against fmpy's headers): six gas-spring struts and a tensioner with
vendor names, units mm / mm/s / kN / bar (gauge) and extension-positive signs, no FMU
state, a fixed 1 ms step. The independent references are (a) the closed-form gas-spring
law evaluated here in SI and (b) the same physics written in our conventions as a
scripted unit (vendor_fmus.SIStrutUnit) run through the same master with the chassis.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vendor"))
from vendor_fmus import P_ATM, STRUT_DEFAULTS_SI, VENDOR_MAPPING, SIStrutUnit, build_vendor_strut  # noqa: E402

from cosim.errors import FMICallError, ScenarioError  # noqa: E402
from cosim.fmi.mapping import PortMapSpec  # noqa: E402
from cosim.scenario import scenario_from_dict  # noqa: E402

SERIES = (["time", "chassis.hull.z", "chassis.hull.pitch", "hydraulics.tension.force"]
          + [f"hydraulics.cylinder[{i}].force" for i in range(1, 7)]
          + [f"hydraulics.cylinder[{i}].p_gas" for i in range(1, 7)]
          + [f"chassis.cylinder[{i}].displacement" for i in range(1, 7)])


@pytest.fixture(scope="module")
def vendor_fmu(tmp_path_factory) -> Path:
    return build_vendor_strut(tmp_path_factory.mktemp("vendor"))


def scenario_dict(fmu: Path, **master) -> dict:
    return {
        "name": "vendor-swap",
        "units": {"hydraulics": {"type": "fmu", "path": str(fmu), "mapping": dict(VENDOR_MAPPING)}},
        "master": {"algorithm": "jacobi", "macro_step_s": 0.002, "end_time_s": 0.4, **master},
        "road": {"type": "trapezoid"},
        "outputs": {"variables": ["chassis.hull.z", "chassis.hull.pitch", "chassis.cylinder[1..6].displacement",
                                  "hydraulics.cylinder[1..6].force", "hydraulics.cylinder[1..6].p_gas",
                                  "hydraulics.tension.force"]},
    }


def si_force(x: float, v: float) -> float:
    """The gas spring + damper in SI, compression positive (the law vendor_strut.c states)."""
    p = STRUT_DEFAULTS_SI
    p_gas = p["precharge_pressure_pa"] * (p["gas_length_m"] / (p["gas_length_m"] - x)) ** p["polytropic_index"]
    return p["piston_area_m2"] * (p_gas - P_ATM) + p["damping_n_s_per_m"] * v


def test_mapped_unit_gives_si_forces_with_our_signs(vendor_fmu):
    """Scripted compressions (m, compression positive) in, forces (N) and absolute gas pressure out,
    against the closed-form law in SI: the mapping converts mm, mm/s, kN, bar gauge and both signs."""
    from cosim.units.mapped import MappedFMUUnit

    u = MappedFMUUnit(vendor_fmu, mapping={k: PortMapSpec(**v) for k, v in VENDOR_MAPPING.items()})
    try:
        assert u.variables()["cylinder[3].force"].unit == "N"
        assert "strut_3.force" not in u.variables()  # the mapped vendor names are hidden
        assert u.direct_feedthrough is True  # its ModelStructure: forces depend on stroke and rate
        u.setup(0.0)
        u.initialize()
        xs = [0.004, -0.002, 0.010, 0.0, 0.020, -0.015]
        vs = [0.05, -0.1, 0.0, 0.3, -0.2, 0.01]
        names = [f"cylinder[{i}].{q}" for q in ("displacement", "velocity") for i in range(1, 7)]
        u.make_setter(names + ["tension.displacement", "tension.velocity"])(xs + vs + [0.003, -0.02])
        u.step(0.0, 1e-3)
        got = u.get([f"cylinder[{i}].force" for i in range(1, 7)] + ["tension.force"] + ["cylinder[5].p_gas"])
        p = STRUT_DEFAULTS_SI
        for i in range(6):
            assert got[i] == pytest.approx(si_force(xs[i], vs[i]), rel=1e-12, abs=1e-9)
        t_exp = p["tensioner_preload_n"] + p["tensioner_stiffness_n_per_m"] * 0.003 + p["tensioner_damping_n_s_per_m"] * -0.02
        assert got[6] == pytest.approx(t_exp, rel=1e-12)
        p_gas5 = p["precharge_pressure_pa"] * (p["gas_length_m"] / (p["gas_length_m"] - 0.020)) ** p["polytropic_index"]
        assert got[7] == pytest.approx(p_gas5, rel=1e-12)
        # the vendor side really is extension positive in mm: read it unmapped
        assert u.inner.get(["strut_1.stroke", "strut_1.force"]) == pytest.approx([-4.0, -got[0] / 1000], rel=1e-12)
    finally:
        u.terminate()


def test_explicit_gain_offset_equals_unit_conversion(vendor_fmu):
    """gain/offset written by hand (kN extension-positive -> N: gain -1000) give what the declared units give."""
    from cosim.units.mapped import MappedFMUUnit

    mapping = {k: PortMapSpec(**v) for k, v in VENDOR_MAPPING.items()}
    mapping["cylinder[1..6].force"] = PortMapSpec(variable="strut_{i}.force", gain=-1000.0)
    mapping["cylinder[1..6].displacement"] = PortMapSpec(variable="strut_{i}.stroke", gain=-1e-3)
    mapping["cylinder[1..6].p_gas"] = PortMapSpec(variable="strut_{i}.pressure", gain=1e5, offset=P_ATM)
    u = MappedFMUUnit(vendor_fmu, mapping=mapping, parameters={"cylinder[2].displacement": 0.007})
    try:
        u.setup(0.0)
        u.initialize()
        f, pg = u.get(["cylinder[2].force", "cylinder[2].p_gas"])
        assert f == pytest.approx(si_force(0.007, 0.0), rel=1e-12)
        p = STRUT_DEFAULTS_SI
        assert pg == pytest.approx(p["precharge_pressure_pa"] * (p["gas_length_m"] / (p["gas_length_m"] - 0.007)) ** 1.3,
                                   rel=1e-12)
    finally:
        u.terminate()


def test_swapped_scenario_reproduces_si_physics_with_chassis(vendor_fmu):
    """The whole run (chassis settling on its suspension, 0.4 s) with the vendor FMU and its mapping equals the
    run with the same physics written in SI as a scripted unit: forces, pressures, hull motion."""
    from cosim.run import build_units, run_scenario

    sc = scenario_from_dict(scenario_dict(vendor_fmu))
    swapped = run_scenario(sc, None, plots=False, keep_series=SERIES)
    assert swapped.ok, swapped.message
    assert swapped.master["substeps"] == {"hydraulics": 2}  # the fixed-step FMU got only its 1 ms step

    units = build_units(sc)
    units["hydraulics"].terminate()
    static = sc.units.chassis.parameters.static_compression_m
    units["hydraulics"] = SIStrutUnit(x0_m=static)
    try:
        ref = run_scenario(sc, None, units=units, plots=False, keep_series=SERIES)
    finally:
        units["chassis"].terminate()
    assert ref.ok, ref.message
    a, b = swapped.series, ref.series
    assert len(a["time"]) == len(b["time"]) == 201
    # the chassis moved: the comparison is not of two resting systems
    assert max(abs(z) for z in b["chassis.hull.z"]) > 1e-3
    for name in SERIES[1:]:
        scale = max(abs(v) for v in b[name]) or 1.0
        err = max(abs(x - y) for x, y in zip(a[name], b[name]))
        assert err <= 1e-9 * scale, (name, err, scale)
    # and the first force is the closed form at the static compression
    assert a["hydraulics.cylinder[1].force"][0] == pytest.approx(si_force(static, 0.0), rel=1e-12)


def test_fixed_step_fmu_refuses_other_steps_and_other_macro_steps(vendor_fmu):
    """The C FMU errors on any step but 1 ms; a macro step that is no multiple of it, or a
    different step_s, is refused before the run with the field's line and the FMU named."""
    from cosim.run import run_scenario
    from cosim.units.fmu import FMUUnit

    u = FMUUnit(vendor_fmu, name="raw")
    try:
        u.setup(0.0)
        u.initialize()
        with pytest.raises(FMICallError, match="only 0.001 s"):
            u.step(0.0, 2e-3)
    finally:
        u.terminate()
    d = scenario_dict(vendor_fmu, macro_step_s=0.0015)
    d["units"]["chassis"] = {"parameters": {"physics_step_s": 5e-4}}  # the chassis accepts 1.5 ms
    with pytest.raises(ScenarioError) as e:
        run_scenario(scenario_from_dict(d), None)
    assert "master.macro_step_s" in str(e.value) and "vendor_strut.fmu" in str(e.value) and "0.001" in str(e.value)
    d = scenario_dict(vendor_fmu)
    d["units"]["hydraulics"]["step_s"] = 5e-4
    with pytest.raises(ScenarioError, match=r"units.hydraulics.step_s.*only its fixed step 0.001 s"):
        run_scenario(scenario_from_dict(d), None)


def test_no_rollback_refuses_iterative(vendor_fmu):
    """canGetAndSetFMUstate="false" -> 'iterative' is a located bad input, not a crash mid-run."""
    from cosim.run import run_scenario

    sc = scenario_from_dict(scenario_dict(vendor_fmu, algorithm="iterative"))
    with pytest.raises(ScenarioError, match=r"master.algorithm.*vendor_strut.fmu.*canGetAndSetFMUstate") as e:
        run_scenario(sc, None)
    assert e.value.exit_code == 2


@pytest.mark.parametrize("key,entry,words", [
    ("cylinder[1..6].force", {"variable": "strut_{i}.forse", "sign": -1},
     ["cylinder[1].force", "strut_1.forse", "has no variable", "strut_1.force"]),
    ("cylinder[1..6].force", {"variable": "strut_{i}.stroke", "sign": -1},
     ["cylinder[1].force", "strut_1.stroke", "wrong causality", "output", "input"]),
    ("cylinder[1..6].displacement", {"variable": "strut_{i}.stroke", "unit": "bar"},
     ["cylinder[1].displacement", "strut_1.stroke", "incompatible units", "bar", "kg.m-1.s-2", " m "]),
    ("cylinder[1..6].p_gas", {"variable": "strut_{i}.force"},
     ["cylinder[1].p_gas", "strut_1.force", "incompatible units", "kN", "Pa"]),
    ("cylinder[1..6].displacement", {"variable": "strut_{i}.stroke", "unit": "furlong"},
     ["cylinder[1].displacement", "furlong", "gain"]),
    ("cylinder[9].force", {"variable": "strut_1.force"}, ["cylinder[9].force", "not a port"]),
    ("cylinder[1..6].friction_force", {"variable": "strut_{i}.force", "sign": -1},
     ["cylinder[1].friction_force", "strut_1.force", "already plays cylinder[1].force"]),
    ("cylinder[1..6].force", {"variable": "strut_1.force"}, ["{i}"]),
])
def test_mapping_mismatches_name_both_sides(vendor_fmu, key, entry, words):
    """Each mismatch is a ScenarioError at units.hydraulics.mapping.<key> naming our port and theirs."""
    from cosim.run import build_units

    d = scenario_dict(vendor_fmu)
    d["units"]["hydraulics"]["mapping"][key] = entry
    with pytest.raises(ScenarioError) as e:
        build_units(scenario_from_dict(d))
    msg = str(e.value)
    assert f"units.hydraulics.mapping.{key}" in msg
    for w in words:
        assert w in msg, (w, msg)


def test_gain_with_sign_is_rejected_by_the_schema(vendor_fmu):
    """An entry giving both gain and sign is ambiguous: the schema says so with the field's path."""
    d = scenario_dict(vendor_fmu)
    d["units"]["hydraulics"]["mapping"]["cylinder[1..6].force"] = {"variable": "strut_{i}.force", "gain": 1000, "sign": -1}
    with pytest.raises(ScenarioError, match="either gain"):
        scenario_from_dict(d)


def test_unmapped_scenario_against_vendor_fmu_names_the_fmu_variables(vendor_fmu):
    """Without a mapping the default connections find none of our ports on the vendor's FMU: the chassis'
    force inputs and the vendor's inputs are named as left without a source, with the mapping as the way out."""
    d = scenario_dict(vendor_fmu)
    del d["units"]["hydraulics"]["mapping"]
    from cosim.run import build_units

    with pytest.raises(ScenarioError) as e:
        build_units(scenario_from_dict(d))
    msg = str(e.value)
    assert "unit 'chassis': input(s) cylinder[1..6].force, tension.force have no source" in msg
    assert "unit 'hydraulics': input(s) strut_[1..6].stroke" in msg or "strut_1.stroke" in msg
    assert "mapping" in msg and "cosim fmu inspect" in msg


def test_si_reference_is_the_stated_law():
    """The scripted SI unit itself against the closed form (so the swap test compares with physics)."""
    u = SIStrutUnit()
    u.set({"cylinder[4].displacement": 0.012, "cylinder[4].velocity": -0.05})
    assert u.get(["cylinder[4].force"])[0] == pytest.approx(si_force(0.012, -0.05), rel=1e-14)
    assert math.isclose(si_force(0.0, 0.0), STRUT_DEFAULTS_SI["piston_area_m2"] * (8.01325e5 - P_ATM))


def test_cli_runs_a_swapped_scenario_file_with_a_relative_fmu_path(vendor_fmu, tmp_path):
    """`cosim run` on a YAML file naming the vendor FMU relative to itself: exit 0, status ok, and the
    recorded force at t0 is the closed form at the static compression (N, our sign)."""
    import json
    import shutil

    import pandas as pd
    import yaml

    from cosim.cli import main

    shutil.copy(vendor_fmu, tmp_path / "strut.fmu")
    d = scenario_dict(Path("strut.fmu"), end_time_s=0.05)
    d["units"]["hydraulics"]["path"] = "strut.fmu"
    (tmp_path / "swap.yaml").write_text(yaml.safe_dump(d))
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "swap.yaml"), "--out", str(out), "--no-plots", "--no-progress"]) == 0
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"
    ts = pd.read_parquet(out / "timeseries.parquet")
    from chassis import ChassisParameters

    static = ChassisParameters().static_compression_m  # where run_scenario starts the cylinders
    assert ts["hydraulics.cylinder[1].force"].iloc[0] == pytest.approx(si_force(static, 0.0), rel=1e-12)
