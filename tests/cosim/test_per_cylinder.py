"""Any number of units: six instances of a one-strut vendor FMU (plain C, its own units and
signs, fmus/examples/one_strut.c) in place of the paper's one FMU for the circuit.

References: the same strut physics written separately in SI and our signs
(vendor_fmus.SIOneStrutUnit) run through the same master, which the six mapped FMU
instances must reproduce (forces, pressures, hull motion); the chassis' own statics
(TrackedChassis.static_cylinder_forces: the forces that hold the hull at rest, computed
from its geometry and masses) against the struts' forces at rest; the closed-form gas
spring with the vendor parameter converted by hand (bar -> Pa) for the one-rule test of
vendor units; the shipped scenario file run end to end.
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

VENDOR = Path(__file__).resolve().parents[1] / "vendor"
sys.path.insert(0, str(VENDOR))
from vendor_fmus import ONE_STRUT_DEFAULTS_SI, ONE_STRUT_MAPPING, P_ATM, SIOneStrutUnit, build_one_strut  # noqa: E402

from cosim.cli import main  # noqa: E402
from cosim.errors import ScenarioError  # noqa: E402
from cosim.run import run_scenario  # noqa: E402
from cosim.scenario import load_scenario, scenario_from_dict  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
STATIC = 0.0195
PRECHARGE_BAR = 5.875


@pytest.fixture(scope="module")
def strut_fmu(tmp_path_factory) -> Path:
    return build_one_strut(tmp_path_factory.mktemp("one_strut"))


def per_cylinder(fmu: Path, *, end: float = 0.4, h: float = 2e-3, algorithm: str = "jacobi", mapping=None,
                 road=None, speed: float = 1.0, **extra) -> dict:
    data = {
        "name": "per-cylinder-test",
        "units": {
            "strut{i}": {"for": {"i": "1..6"}, "type": "fmu", "path": str(fmu),
                         "parameters": {"precharge_pressure": PRECHARGE_BAR},
                         "mapping": mapping if mapping is not None else dict(ONE_STRUT_MAPPING)},
            "chassis": {"type": "pybullet", "parameters": {"static_compression_m": STATIC}},
        },
        "hold": ["chassis.tension.force"],
        "master": {"algorithm": algorithm, "macro_step_s": h, "end_time_s": end},
        "road": road or {"type": "trapezoid"},
        "speed_kmh": speed,
    }
    data.update(extra)
    return data


def si_units(**si) -> dict:
    return {f"strut{i}": SIOneStrutUnit(f"strut{i}", i, x0_m=STATIC, precharge_pressure_pa=PRECHARGE_BAR * 1e5, **si)
            for i in range(1, 7)}


SERIES = (["time", "chassis.hull.z", "chassis.hull.pitch"]
          + [f"strut{i}.cylinder[{i}].{q}" for i in range(1, 7) for q in ("force", "p_gas", "oil_flow")]
          + [f"chassis.cylinder[{i}].displacement" for i in range(1, 7)])


def test_six_instances_reproduce_the_si_physics(strut_fmu):
    """Six mapped instances of the C FMU (mm, kN, bar, L/min, extension positive), the chassis settling on
    them for 0.4 s, equal six separately written SI units in the same run: forces, pressures, flows, hull."""
    sc = scenario_from_dict(per_cylinder(strut_fmu))
    assert sc.unit_names() == [f"strut{i}" for i in range(1, 7)] + ["chassis"]
    swapped = run_scenario(sc, None, plots=False, keep_series=SERIES)
    assert swapped.ok, swapped.message
    ref = run_scenario(sc, None, units=si_units(), plots=False, keep_series=SERIES)
    assert ref.ok, ref.message
    a, b = swapped.series, ref.series
    assert len(a["time"]) == len(b["time"]) == 201
    assert max(abs(z) for z in b["chassis.hull.z"]) > 1e-3 and max(abs(v) for v in b["strut1.cylinder[1].oil_flow"]) > 0
    for name in SERIES[1:]:
        scale = max(abs(v) for v in b[name]) or 1.0
        err = max(abs(x - y) for x, y in zip(a[name], b[name]))
        assert err <= 1e-9 * scale, (name, err, scale)


def test_one_extraction_six_instances(strut_fmu):
    """N instances of one FMU file: one extraction folder, one loaded library, six separate instances
    (each keeps its own input: different displacements give different forces)."""
    from cosim.run import build_units
    from cosim.units import fmu as fmu_mod

    sc = scenario_from_dict(per_cylinder(strut_fmu))
    units = build_units(sc)
    try:
        struts = [units[f"strut{i}"] for i in range(1, 7)]
        for k, u in enumerate(struts):
            u.setup(0.0)
            u.set({f"cylinder[{k + 1}].displacement": 0.005 * k, f"cylinder[{k + 1}].velocity": 0.0})
            u.initialize()
        forces = [u.get([f"cylinder[{k + 1}].force"])[0] for k, u in enumerate(struts)]
        assert len({round(f, 6) for f in forces}) == 6 and forces == sorted(forces)
        key = str(Path(strut_fmu).resolve())
        assert [k for k in fmu_mod._EXTRACTED if k == key] == [key]
        assert len({u.inner._c for u in struts}) == 6
    finally:
        for u in units.values():
            u.terminate()


def test_at_rest_the_struts_carry_what_the_chassis_statics_say(strut_fmu):
    """Standing on flat ground (1.5 s, gauss-seidel): the six strut forces sum to the sum of the chassis'
    own static cylinder forces (hull weight, what hangs on it, the track's pull), and each force is
    the closed-form gas spring of its displacement with the vendor's 5.875 bar read as 5.875e5 Pa."""
    from chassis import TrackedChassis

    cols = ["time"] + [f"strut{i}.cylinder[{i}].force" for i in range(1, 7)] + \
        [f"chassis.cylinder[{i}].displacement" for i in range(1, 7)]
    sc = scenario_from_dict(per_cylinder(strut_fmu, end=1.5, h=1e-3, algorithm="gauss-seidel", road={"type": "flat"},
                                         speed=0.0))
    s = run_scenario(sc, None, plots=False, keep_series=cols)
    assert s.ok, s.message
    ch = TrackedChassis(params=sc.units.chassis.chassis_parameters(sc), road=sc.road.to_chassis_road())
    try:
        static = ch.static_cylinder_forces()
    finally:
        ch.close()
    last = [float(np.mean(s.series[c][-200:])) for c in cols[1:7]]
    assert sum(last) == pytest.approx(sum(static), rel=0.01)
    p = ONE_STRUT_DEFAULTS_SI
    for i in range(1, 7):
        x = float(np.mean(s.series[f"chassis.cylinder[{i}].displacement"][-200:]))
        law = p["piston_area_m2"] * (PRECHARGE_BAR * 1e5 * (p["gas_length_m"] / (p["gas_length_m"] - x))
                                     ** p["polytropic_index"] - P_ATM)
        assert last[i - 1] == pytest.approx(law, rel=2e-3), i


def test_a_partial_swap_is_refused_naming_the_chassis_input(strut_fmu, tmp_path, capsys):
    """Five struts for six cylinders: cylinder[6].force of the chassis has no source: exit 2, located."""
    d = per_cylinder(strut_fmu)
    d["units"]["strut{i}"]["for"] = {"i": "1..5"}
    p = tmp_path / "five.yaml"
    p.write_text(yaml.safe_dump(d))
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert "unit 'chassis': input(s) cylinder[6].force have no source" in err and "Traceback" not in err
    assert "line" in err and "units.chassis" in err


def test_a_wrong_force_sign_diverges_and_names_the_mapping(strut_fmu):
    """sign: -1 on the force (a vendor that pushes the rod out counted as pulling): the suspension pulls the
    hull down as it sinks. On PyBullet's band integrator the wheels slam into their travel limits and the
    run diverges: the message names the mapping entry and its sign. The numba band integrator rides the
    limits out without exceeding the divergence bound: the run finishes, but its summary warns with the
    same entry (a wrong model must not pass as ok without a word)."""
    mapping = dict(ONE_STRUT_MAPPING)
    mapping["cylinder[{i}].force"] = {"variable": "rod_force", "sign": -1}
    entry = "units.strut{i}.mapping['cylinder[{i}].force'] (sign -1"
    for integrator in ("pybullet", "numba"):
        d = per_cylinder(strut_fmu, mapping=mapping, end=2.0, road={"type": "flat"}, speed=0.0)
        d["units"]["chassis"].setdefault("parameters", {})["band_integrator"] = integrator
        s = run_scenario(scenario_from_dict(d), None, plots=False)
        said = " ".join([s.message, *s.warnings])
        assert s.status in ("diverged", "ok"), (integrator, s.status, s.message)
        assert "likely" in said and "a sign in the mapping" in said, (integrator, said)
        assert entry in said, (integrator, said)


def test_vendor_parameters_are_in_the_vendors_units_and_ports_are_converted(strut_fmu):
    """The one rule: a parameter named by the vendor is in the vendor's unit (precharge_pressure in bar,
    damping in N.s/mm, as written); a start value named by one of our ports is SI and converted."""
    from cosim.run import build_units

    d = per_cylinder(strut_fmu)
    d["units"]["strut{i}"]["parameters"] = {"precharge_pressure": 6.5, "damping": 2.0,
                                            "cylinder[{i}].displacement": 0.012}
    sc = scenario_from_dict(d)
    units = build_units(sc)
    try:
        u = units["strut2"]
        assert u.inner.parameters["precharge_pressure"] == 6.5 and u.inner.parameters["damping"] == 2.0
        assert u.inner.parameters["rod_displacement"] == pytest.approx(-12.0)  # 0.012 m compression -> -12 mm
        u.setup(0.0)
        u.initialize()
        u.set({"cylinder[2].velocity": -0.1})  # extending at 0.1 m/s
        f = u.get(["cylinder[2].force"])[0]
        p = ONE_STRUT_DEFAULTS_SI
        law = p["piston_area_m2"] * (6.5e5 * (p["gas_length_m"] / (p["gas_length_m"] - 0.012)) ** 1.3 - P_ATM) \
            + 2.0e3 * -0.1
        assert f == pytest.approx(law, rel=1e-12)
    finally:
        for x in units.values():
            x.terminate()


def test_out_of_range_and_unknown_vendor_parameters_are_located(strut_fmu, tmp_path, capsys):
    """Below the description's min, NaN, a typo: exit 2 naming the field and the valid choice, nothing run."""
    d = per_cylinder(strut_fmu)
    d["units"]["strut{i}"]["parameters"] = {"precharge_pressure": 0.5, "dampng": 2.0}
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d))
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert "precharge_pressure' = 0.5 must be at least 1.01325 bar" in err
    assert "dampng" in err and "closest: damping" in err
    d["units"]["strut{i}"]["parameters"] = {"precharge_pressure": float("nan")}
    p.write_text(yaml.safe_dump(d))
    assert main(["check", str(p)]) == 2
    assert "finite" in capsys.readouterr().err


def test_shipped_per_cylinder_scenario_runs_end_to_end(strut_fmu, tmp_path, capsys):
    """scenarios/per-cylinder.yaml, its FMU built where the file says, 1.2 s on the flat before the
    barrier: exit 0, every strut's force carried the hull (sum against the chassis' statics)."""
    from chassis import TrackedChassis

    (tmp_path / "fmus").mkdir()
    shutil.copy(strut_fmu, tmp_path / "fmus" / "one_strut.fmu")
    shutil.copy(SCENARIOS / "per-cylinder.yaml", tmp_path / "per-cylinder.yaml")
    out = tmp_path / "out"
    code = main(["run", str(tmp_path / "per-cylinder.yaml"), "--set", "master.end_time_s=1.2", "--out", str(out),
                 "--no-progress", "--no-plots"])
    assert code == 0, capsys.readouterr().err
    import pandas as pd

    df = pd.read_parquet(out / "timeseries.parquet")
    forces = df[[f"strut{i}.cylinder[{i}].force" for i in range(1, 7)]].to_numpy()
    sc = load_scenario(tmp_path / "per-cylinder.yaml")
    ch = TrackedChassis(params=sc.units.chassis.chassis_parameters(sc), road=sc.road.to_chassis_road())
    try:
        static = sum(ch.static_cylinder_forces())
    finally:
        ch.close()
    assert float(forces[-400:].sum(axis=1).mean()) == pytest.approx(static, rel=0.02)


def test_a_scripted_tensioner_closes_the_tension_loop(strut_fmu):
    """A scripted spring-damper written in the scenario plays the tension cylinder: the default connections
    find its tension ports, the written connection adds the preload (and replaces the default's), and the
    chassis receives F = 6000 N + k x + c v of its own idler motion one exchange earlier (gauss-seidel)."""
    k, c = 5.0e5, 1.0e3
    d = per_cylinder(strut_fmu, end=0.3, h=1e-3, algorithm="gauss-seidel", road={"type": "flat"}, speed=0.0)
    del d["hold"]
    d["units"]["tensioner"] = {"type": "scripted", "inputs": {"tension.displacement": "m", "tension.velocity": "m/s"},
                               "outputs": {"tension.force": "N"}, "d": [[k, c]]}
    d["connections"] = ["default", {"from": "tensioner.tension.force", "to": "chassis.tension.force", "offset": 6000.0}]
    sc = scenario_from_dict(d)
    cols = ["time", "chassis.tension.force", "chassis.tension.displacement", "chassis.tension.velocity"]
    s = run_scenario(sc, None, plots=False, keep_series=cols)
    assert s.ok, s.message
    f, x, v = (np.array(s.series[cname]) for cname in cols[1:])
    assert np.ptp(x) > 1e-6  # the idler moved
    np.testing.assert_allclose(f[1:], 6000.0 + k * x[:-1] + c * v[:-1], rtol=1e-12, atol=1e-9)


def test_a_too_large_step_is_not_blamed_on_the_mapping(strut_fmu):
    """Right signs, gauss-seidel at 3 ms over the barrier (unstable for the stiff struts): diverges, and
    the message says the signs look right (a smaller step or linear-implicit) instead of blaming them."""
    sc = scenario_from_dict(per_cylinder(strut_fmu, end=0.5, h=3e-3, algorithm="gauss-seidel",
                                         road={"type": "trapezoid", "start_x_m": 0.3}, speed=3.0))
    s = run_scenario(sc, None, plots=False)
    assert s.status == "diverged", s.message
    assert "signs look right" in s.message and "linear-implicit" in s.message


def test_defaults_adapt_and_only_what_is_written_is_checked(strut_fmu, tmp_path, capsys):
    """No tension cylinder and no valves among the units: the default connections drive the six cylinders
    only, the default outputs record what the units have (no problem about names the file never wrote);
    a listed output that cannot be recorded (a parameter) is exit 2 before the run, not a failed run."""
    import cosim

    res = cosim.check(scenario_from_dict(per_cylinder(strut_fmu)))
    targets = sorted(t for _, t, *_ in res.connections)
    assert len(targets) == 18 and "chassis.tension.force" not in targets and res.held == ["chassis.tension.force"]
    assert "strut3.cylinder[3].p_gas" in res.recorded and "strut3.cylinder[3].end_stop" in res.recorded
    assert not any("p_oil" in c or "tension" in c and c.startswith("strut") for c in res.recorded)
    d = per_cylinder(strut_fmu, outputs={"variables": ["chassis.hull.z", "strut1.precharge_pressure"]})
    p = tmp_path / "out.yaml"
    p.write_text(yaml.safe_dump(d))
    assert main(["run", str(p), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "strut1.precharge_pressure is a parameter that nothing drives" in err and not (tmp_path / "o").exists()


def test_pattern_connections_at_the_vendors_names_equal_the_mapped_run(strut_fmu):
    """No mapping at all: connections by pattern between the chassis and the struts' own variables, the units
    converted by gain (m -> mm extension positive: -1000; kN -> N: 1000), `for: {i: 1..6}`: the same run as
    the mapped one (to rounding of x / -0.001 against -1000 x)."""
    d = per_cylinder(strut_fmu, mapping={})
    d["units"]["strut{i}"].pop("mapping")
    d["connections"] = [
        {"from": "chassis.cylinder[{i}].displacement", "to": "strut{i}.rod_displacement", "gain": -1000.0,
         "for": {"i": "1..6"}},
        {"from": "chassis.cylinder[{i}].velocity", "to": "strut{i}.rod_velocity", "gain": -1000.0, "for": {"i": "1..6"}},
        {"from": "strut{i}.rod_force", "to": "chassis.cylinder[{i}].force", "gain": 1000.0, "for": {"i": "1..6"}},
    ]
    cols = ["time", "chassis.hull.z"] + [f"chassis.cylinder[{i}].force" for i in range(1, 7)]
    direct = run_scenario(scenario_from_dict(d), None, plots=False, keep_series=cols)
    mapped = run_scenario(scenario_from_dict(per_cylinder(strut_fmu)), None, plots=False, keep_series=cols)
    assert direct.ok and mapped.ok, (direct.message, mapped.message)
    for c in cols[1:]:
        scale = max(abs(v) for v in mapped.series[c])
        assert max(abs(a - b) for a, b in zip(direct.series[c], mapped.series[c])) <= 1e-9 * scale, c


def test_the_example_fmu_is_built_by_the_cli_and_its_absence_says_how(tmp_path, capsys):
    """`cosim check` of the shipped per-cylinder scenario without its FMU: exit 2 and the
    command that builds it; `cosim fmu build --example one-strut` then gives an FMU that the
    FMU checks accept (description, linux64 binary), and the scenario checks clean."""
    import shutil

    from cosim.cli import main
    from cosim.fmi.description import fmu_problem

    sc = tmp_path / "per-cylinder.yaml"
    shutil.copy(SCENARIOS / "per-cylinder.yaml", sc)
    assert main(["check", str(sc)]) == 2
    err = capsys.readouterr().err
    assert "one_strut.fmu" in err and f"cosim fmu build --example one-strut --out {tmp_path / 'fmus'}" in err
    assert main(["fmu", "build", "--example", "one-strut", "--out", str(tmp_path / "fmus")]) == 0
    built = tmp_path / "fmus" / "one_strut.fmu"
    assert capsys.readouterr().out.strip() == str(built) and fmu_problem(built) is None
    assert main(["check", str(sc)]) == 0, capsys.readouterr().err
