"""The built FMU: standard-conformant, self-describing, equal to the plain physics, and
with a state that really restores."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from fmus.params import CircuitParameters
from fmus.physics import layout as L
from fmus.physics.circuit import Circuit

CYL_X = [f"cylinder[{i}].displacement" for i in range(1, 7)]
CYL_V = [f"cylinder[{i}].velocity" for i in range(1, 7)]
CYL_F = [f"cylinder[{i}].force" for i in range(1, 7)]


def test_fmpy_validate_reports_no_problem(hydro_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(hydro_fmu)) == []


def test_every_real_declares_a_defined_unit(hydro_fmu):
    root = ET.fromstring(zipfile.ZipFile(hydro_fmu).read("modelDescription.xml"))
    defined = {u.get("name") for u in root.find("UnitDefinitions")}
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true"
    missing = []
    for sv in root.find("ModelVariables"):
        real = sv.find("Real")
        if real is not None and sv.get("causality") != "local":
            if real.get("unit") not in defined:
                missing.append(sv.get("name"))
    assert missing == []


def test_declared_dependencies_match_a_probe_of_the_outputs(instance, hydro_fmu):
    """The model structure declares each cylinder force as depending on exactly its own
    displacement and velocity, and tension.force on no input. Checked against a probe:
    changing one input of an initialised instance (no step) moves exactly the forces
    declared to depend on it."""
    from fmpy import read_model_description

    md = read_model_description(str(hydro_fmu))
    deps = {o.variable.name: sorted(v.name for v in o.dependencies) for o in md.outputs}
    forces = CYL_F + ["tension.force"]
    assert set(forces) <= set(deps)
    for i in range(1, 7):
        assert deps[f"cylinder[{i}].force"] == [f"cylinder[{i}].displacement", f"cylinder[{i}].velocity"]
    assert deps["tension.force"] == []
    inst = instance().init()
    base = inst.real(*forces)
    for name in CYL_X + CYL_V + ["tension.displacement", "tension.velocity"]:
        inst.set(**{name: 0.004 if name.endswith("displacement") else 0.05})
        moved = {f for f, a, b in zip(forces, base, inst.real(*forces)) if a != b}
        inst.set(**{name: 0.0})
        assert moved == {f for f in forces if name in deps[f]}, name


def _drive(step, n_steps, h):
    """Sine on all cylinders, different phase each, for a reproducible input history."""
    for n in range(n_steps):
        t = n * h
        xs = [0.03 * math.sin(2 * math.pi * 1.3 * t + i) for i in range(6)]
        vs = [0.03 * 2 * math.pi * 1.3 * math.cos(2 * math.pi * 1.3 * t + i) for i in range(6)]
        yield step(t, xs, vs)


def test_fmu_equals_plain_physics(instance):
    """Through FMI the circuit gives bit-for-bit the forces of the plain-Python physics."""
    inst = instance().init()
    c = Circuit(CircuitParameters().to_array())
    c.initialize()
    h = 1e-3

    def via_fmu(t, xs, vs):
        inst.set(**dict(zip(CYL_X, xs)), **dict(zip(CYL_V, vs)))
        inst.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return inst.real(*CYL_F)

    def direct(t, xs, vs):
        for i in range(6):
            c.set_input(L.IN_X + i, xs[i])
            c.set_input(L.IN_V + i, vs[i])
        c.step(h)
        return [float(c.outputs()[i * L.OUT_CYL_STRIDE + L.OC_FORCE]) for i in range(6)]

    a = np.array(list(_drive(via_fmu, 300, h)))
    b = np.array(list(_drive(direct, 300, h)))
    assert np.array_equal(a, b)


def test_bulk_reads_equal_the_plain_physics_outputs(instance):
    """Every output read in one getReal/getInteger call (the slave's bulk path) equals the
    plain physics' outputs array slot by slot; an input written with the bulk path reads
    back exactly; a call mixing outputs with a parameter (pythonfmu's generic path) gives
    the same values. Reference: fmus.physics.Circuit driven with the same inputs."""
    from fmus.physics.interface import INPUTS, OUTPUTS

    inst = instance().init()
    c = Circuit(CircuitParameters().to_array())
    c.initialize()
    h = 1e-3
    xs = [0.01 * (i + 1) for i in range(6)]
    vs = [0.05 - 0.02 * i for i in range(6)]
    for n in range(40):
        inst.set(**dict(zip(CYL_X, xs)), **dict(zip(CYL_V, vs)))
        inst.fmu.doStep(currentCommunicationPoint=n * h, communicationStepSize=h)
        c.inputs[L.IN_X:L.IN_X + 6] = xs
        c.inputs[L.IN_V:L.IN_V + 6] = vs
        c.step(h)
    ref = c.outputs()
    reals = [p for p in OUTPUTS if p.kind == "Real"][::-1]  # any order, not the slots'
    ints = [p for p in OUTPUTS if p.kind == "Integer"]
    got = inst.fmu.getReal([inst.vr[p.name] for p in reals])
    assert got == [float(ref[p.index]) for p in reals]
    assert inst.fmu.getInteger([inst.vr[p.name] for p in ints]) == [int(ref[p.index]) for p in ints]
    assert any(v != 0 for v in got)
    run = sorted((p for p in reals if p.index < 6), key=lambda p: p.index)  # a run of slots: read as a slice
    assert [p.index for p in run] == list(range(len(run))) and len(run) > 1
    assert inst.fmu.getReal([inst.vr[p.name] for p in run]) == [float(ref[p.index]) for p in run]
    mixed = inst.fmu.getReal([inst.vr[p.name] for p in reals] + [inst.vr["pipe_diameter"]])
    assert mixed[:-1] == got and mixed[-1] == CircuitParameters().pipe_diameter
    real_in = [p.name for p in INPUTS if p.kind == "Real"]
    assert inst.real(*real_in[::-1]) == [float(c.inputs[p.index]) for p in INPUTS if p.kind == "Real"][::-1]
    # written out of slot order (the slave's indexed path) and in slot order (its slice path)
    for order in (CYL_X[::-1], CYL_X):
        vals = [0.001 * (k + 1) + (0.5 if order[0] == CYL_X[0] else 0.0) for k in range(6)]
        inst.set(**dict(zip(order, vals)))
        assert inst.real(*order) == vals


def test_get_set_fmu_state_replays_bit_identically(instance):
    inst = instance().init()
    h = 1e-3
    names = CYL_F + ["line.pressure", "oil.volume_total"] + [f"cylinder[{i}].p_oil" for i in range(1, 7)]

    def step(t, xs, vs):
        inst.set(**dict(zip(CYL_X, xs)), **dict(zip(CYL_V, vs)))
        inst.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return inst.real(*names)

    list(_drive(step, 150, h))
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    first = [step(0.15 + n * h, [0.01] * 6, [0.2 - 0.001 * n] * 6) for n in range(150)]
    inst.fmu.setFMUstate(state)
    second = [step(0.15 + n * h, [0.01] * 6, [0.2 - 0.001 * n] * 6) for n in range(150)]
    assert first == second
    inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(blob))
    third = [step(0.15 + n * h, [0.01] * 6, [0.2 - 0.001 * n] * 6) for n in range(150)]
    assert third == first
    inst.fmu.freeFMUstate(state)


def test_parameters_reach_the_physics(instance):
    """Setting gas_chamber_length through FMI changes V0 and the static gas force exactly
    as the polytropic law predicts for that length."""
    length = 0.04
    inst = instance().init(gas_chamber_length=length)
    a1 = math.pi / 4 * 0.06**2
    (v0,) = inst.real("gas_precharge_volume")
    assert v0 == pytest.approx(a1 * length, rel=1e-12)
    x = 0.02
    inst.set(**{n: x for n in CYL_X})
    for n in range(20):
        inst.fmu.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
    p_gas, p_oil, force, friction, stop, flow = inst.real(
        "cylinder[1].p_gas", "cylinder[1].p_oil", "cylinder[1].force", "cylinder[1].friction_force",
        "cylinder[1].stop_force", "cylinder[1].oil_flow")
    assert p_gas == pytest.approx(801325.0 * (length / (length - x)) ** 1.3, rel=1e-12)
    # The annulus grew by A2 x at once (no velocity given): more than the pipe refills in
    # 20 ms, so the chamber still holds a cavity at the cavitation pressure.
    p = CircuitParameters()
    a2 = math.pi / 4 * (p.bore_diameter**2 - p.rod_diameter**2)
    assert a2 * x > abs(flow) * 0.02
    assert p_oil == p.cavitation_pressure
    # README's force law: gas on the full bore, oil on the annulus, both against ambient
    patm = p.ambient_pressure
    assert force == pytest.approx((p_gas - patm) * a1 - (p_oil - patm) * a2 + friction + stop, rel=1e-12)


def test_invalid_parameters_fail_initialisation(instance):
    """pythonfmu turns the slave's exception into fmi2Fatal; the instance is then left
    alone (freeing a fatal pythonfmu instance crashed a later garbage collection)."""
    from fmpy.fmi1 import FMICallException

    inst = instance()
    inst.fmu.enterInitializationMode()
    inst.set(rod_diameter=0.07)
    inst.fatal = True
    with pytest.raises(FMICallException, match="fatal"):
        inst.fmu.exitInitializationMode()


def test_gas_heat_transfer_switches_on_through_fmi(instance):
    """The diagnosed extension is a Boolean FMU parameter: on, with a very slow wall, a
    compression follows the adiabatic law p V^1.4 = const instead of the polytropic 1.3."""
    inst = instance()
    inst.fmu.enterInitializationMode()
    inst.fmu.setBoolean([inst.vr["gas_heat_transfer"]], [True])
    inst.set(gas_thermal_time_constant=1e6)
    inst.fmu.exitInitializationMode()
    length = 2.64e-4 / (math.pi / 4 * 0.06**2)
    for n in range(20):
        x = 0.001 * (n + 1)
        inst.set(**{c: x for c in CYL_X}, **{c: 1.0 for c in CYL_V})
        inst.fmu.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
    (p_gas,) = inst.real("cylinder[1].p_gas")
    ratio = length / (length - 0.02)
    assert p_gas == pytest.approx(801325.0 * ratio**1.4, rel=1e-6)
    assert abs(p_gas / (801325.0 * ratio**1.3) - 1) > 0.02
