"""The FMI 3.0 export of our hydropneumatic model (pythonfmu3, fmus/build_fmi3.py) run through
the master's FMU unit (cosim.units.fmu.FMUUnit, FMI 3.0 path).

References: the plain-Python physics (fmus.physics.circuit, no FMI at all) and the FMI 2.0
FMU under identical scripted inputs; and, through run_scenario with the chassis, the FMI
2.0 FMU in the same scenario. Two FMU libraries are loaded in this module (one per FMI
version); instances are terminated (freed) in finally blocks."""
from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.units.fmu import FMUUnit
from fmus.params import CircuitParameters
from fmus.physics import layout as L
from fmus.physics.circuit import Circuit

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vendor"))
from vendor_fmus import isolated_build  # noqa: E402

CYL_X = [f"cylinder[{i}].displacement" for i in range(1, 7)]
CYL_V = [f"cylinder[{i}].velocity" for i in range(1, 7)]
OUT = ([f"cylinder[{i}].force" for i in range(1, 7)] + [f"cylinder[{i}].p_oil" for i in range(1, 7)]
       + ["tension.force", "line.pressure", "oil.volume_total"])
H = 1e-3


@pytest.fixture(scope="module")
def hydro_fmu3():
    return isolated_build("hydro3")


@pytest.fixture(scope="module")
def hydro_fmu():
    """The FMI 2.0 FMU (shared with the other interoperability tests; not tests/fmus/conftest's
    in-process build)."""
    return isolated_build("hydro")


def inputs(n: int) -> tuple[list[float], list[float]]:
    """Scripted compressions (m) and their exact velocities (m/s): a 2 Hz wave, phase per cylinder."""
    t = n * H
    xs = [0.004 + 0.01 * math.sin(2 * math.pi * 2.0 * t + 0.7 * i) for i in range(6)]
    vs = [0.01 * 2 * math.pi * 2.0 * math.cos(2 * math.pi * 2.0 * t + 0.7 * i) for i in range(6)]
    return xs, vs


def drive_unit(unit: FMUUnit, n_steps: int) -> np.ndarray:
    unit.setup(0.0)
    unit.initialize()
    setx = unit.make_setter(CYL_X + CYL_V + ["tension.displacement"])
    get = unit.make_getter(OUT)
    rows = []
    for n in range(n_steps):
        xs, vs = inputs(n)
        setx(xs + vs + [0.002])
        unit.step(n * H, H)
        rows.append(get())
    return np.array(rows)


def drive_plain(n_steps: int) -> np.ndarray:
    c = Circuit(CircuitParameters().to_array())
    c.initialize()
    idx = ([i * L.OUT_CYL_STRIDE + L.OC_FORCE for i in range(6)] + [i * L.OUT_CYL_STRIDE + L.OC_P_OIL for i in range(6)]
           + [L.OUT_TENSION_FORCE, L.OUT_LINE_PRESSURE, L.OUT_OIL_TOTAL])
    rows = []
    for n in range(n_steps):
        xs, vs = inputs(n)
        for i in range(6):
            c.set_input(L.IN_X + i, xs[i])
            c.set_input(L.IN_V + i, vs[i])
        c.set_input(L.IN_XT, 0.002)
        c.step(H)
        out = c.outputs()
        rows.append([float(out[k]) for k in idx])
    return np.array(rows)


def test_fmi3_description_is_valid_and_declares_time(hydro_fmu3):
    """fmpy validates it; FMI 3.0 co-simulation with the independent time, state rollback, variable step."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(hydro_fmu3)) == []
    md = read_model_description(str(hydro_fmu3))
    assert md.fmiVersion == "3.0" and md.coSimulation.canGetAndSetFMUstate
    indep = [v for v in md.modelVariables if v.causality == "independent"]
    assert [(v.name, v.unit) for v in indep] == [("time", "s")]
    root = ET.fromstring(zipfile.ZipFile(hydro_fmu3).read("modelDescription.xml"))
    defined = {u.get("name") for u in root.find("UnitDefinitions")}
    for v in md.modelVariables:
        if v.type == "Float64" and v.unit:
            assert v.unit in defined, v.name


def test_fmi3_declares_the_fmi2_variables(hydro_fmu3, hydro_fmu):
    """Same names, causalities and types (FMI 3.0 type names mapped) as the FMI 2.0 FMU, plus time."""
    from fmpy import read_model_description

    t3 = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}
    v3 = {v.name: (v.causality, t3[v.type]) for v in read_model_description(str(hydro_fmu3)).modelVariables}
    v2 = {v.name: (v.causality, v.type) for v in read_model_description(str(hydro_fmu)).modelVariables}
    assert v3.pop("time") == ("independent", "Real")
    assert v3 == v2


def test_fmi3_equals_plain_physics_and_fmi2(hydro_fmu3, hydro_fmu):
    """300 steps of scripted motion: the FMI 3.0 FMU gives bit-for-bit the plain physics' outputs,
    and the FMI 2.0 FMU the same (forces, oil pressures, tension, line pressure, oil volume)."""
    u3 = FMUUnit(hydro_fmu3, name="h3")
    u2 = FMUUnit(hydro_fmu, name="h2")
    assert u3.fmi3 and not u2.fmi3
    try:
        a3 = drive_unit(u3, 300)
        a2 = drive_unit(u2, 300)
    finally:
        u3.terminate()
        u2.terminate()
    ref = drive_plain(300)
    assert np.ptp(ref[:, 0]) > 100.0  # the forces really vary (N)
    assert np.array_equal(a3, ref)
    assert np.array_equal(a2, a3)


def test_fmi3_rollback_replays_bit_identically(hydro_fmu3):
    """fmi3GetFMUState / SetFMUState: stepping again from a restored state repeats the outputs exactly."""
    u = FMUUnit(hydro_fmu3, name="h3_rb")
    try:
        u.setup(0.0)
        u.initialize()
        setx = u.make_setter(CYL_X + CYL_V)
        get = u.make_getter(OUT)
        for n in range(50):
            xs, vs = inputs(n)
            setx(xs + vs)
            u.step(n * H, H)
        token = u.save_state()

        def run():
            rows = []
            for n in range(50, 80):
                xs, vs = inputs(n)
                setx(xs + vs)
                u.step(n * H, H)
                rows.append(get())
            return rows

        first = run()
        u.restore_state(token)
        assert run() == first
        u.free_state(token)
    finally:
        u.terminate()


def test_fmi3_in_a_scenario_gives_the_fmi2_run(hydro_fmu3, hydro_fmu):
    """run_scenario with the chassis, once with each FMU file: identical forces and hull motion."""
    from cosim.run import run_scenario
    from cosim.scenario import scenario_from_dict

    cols = ["time", "chassis.hull.z"] + [f"hydraulics.cylinder[{i}].force" for i in range(1, 7)] + ["hydraulics.tension.force"]
    runs = []
    for path in (hydro_fmu3, hydro_fmu):
        sc = scenario_from_dict({"units": {"hydraulics": {"path": str(path)}},
                                 "master": {"macro_step_s": 0.001, "end_time_s": 0.2}, "road": {"type": "trapezoid"},
                                 "events": [{"time_s": 0.0, "mode": "road"}]})
        r = run_scenario(sc, None, plots=False, keep_series=cols)
        assert r.ok, r.message
        runs.append(r.series)
    for c in cols:
        assert runs[0][c] == runs[1][c], c
    assert max(abs(v) for v in runs[1]["hydraulics.cylinder[1].force"]) > 1000.0
