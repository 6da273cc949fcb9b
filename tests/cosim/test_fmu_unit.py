"""The FMU unit on two tiny pythonfmu FMUs (a mass; a spring-damper to a wall), built once
per session. Together they are a damped oscillator m x'' = -k x - c x', whose exact
solution is the independent reference. FMU libraries are loaded once per process and
never unloaded (see cosim.units.fmu), so this module adds two library loads in all."""
from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest

from cosim.connections import connect
from cosim.errors import BadInput, FMICallError, FMUError
from cosim.master import Event, Master, System
from cosim.observers import Breakdowns, MemoryRecorder, Recorder, read_recording
from cosim.units.fmu import FMUUnit

M, K, C, X0 = 2.0, 50.0, 0.8, 0.1


@pytest.fixture(scope="session")
def sample_fmus(tmp_path_factory):
    from cosim.units.fmu_samples import build_sample_fmus

    return build_sample_fmus(tmp_path_factory.mktemp("fmus"))


def exact_position(t):
    """Underdamped oscillator from x0 at rest (independent closed form)."""
    wn = math.sqrt(K / M)
    zeta = C / (2 * math.sqrt(K * M))
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.asarray(t)
    return X0 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))


def make_system(paths, *, mass_params=None, spring_params=None):
    mass = FMUUnit(paths["mass"], name="mass", parameters={"mass": M, "x0": X0, **(mass_params or {})})
    spring = FMUUnit(paths["spring"], name="spring", parameters={"stiffness": K, "damping": C, "extension0": X0, **(spring_params or {})})
    conns = connect("spring.force", "mass.force") + connect("mass.velocity", "spring.velocity")
    return System(units=[mass, spring], connections=conns)


def run(paths, h, t_end=2.0, **kw):
    rec = MemoryRecorder()
    r = Master(make_system(paths), macro_step=h, observers=[rec], **kw).run(t_end)
    assert r.ok, r.message
    f = rec.frame()
    return float(np.sqrt(np.mean((f["mass.position"] - exact_position(f["time"])) ** 2))), f


def test_fmu_variables_from_model_description(sample_fmus):
    u = FMUUnit(sample_fmus["spring"], name="spring")
    v = u.variables()
    assert (v["force"].causality, v["force"].type) == ("output", "Real")
    assert (v["end_stop"].type, v["enabled"].type) == ("Integer", "Boolean")
    assert u.can_rollback


@pytest.mark.parametrize("extrapolation,band", [("constant", (0.85, 1.3)), ("linear", (1.8, 2.2))])
def test_fmu_system_converges_to_exact_oscillator(sample_fmus, extrapolation, band):
    """Order of the FMU co-simulation error against the closed-form damped oscillator."""
    e = [run(sample_fmus, h, extrapolation=extrapolation, feedthrough=["spring"])[0] for h in (2e-3, 1e-3)]
    p = math.log2(e[0] / e[1])
    assert band[0] <= p <= band[1], (e, p)


def test_fmu_rollback_equals_replay(sample_fmus):
    """Restore an fmi2FMUstate and re-step: outputs are bit-identical to the first pass."""
    u = FMUUnit(sample_fmus["mass"], name="m_rb", parameters={"mass": M, "x0": X0})
    u.setup(0.0)
    u.initialize()
    get = u.make_getter(["position", "velocity"])
    setf = u.make_setter(["force"])
    setf([1.5])
    u.step(0.0, 1e-3)
    token = u.save_state()

    def replay():
        out = []
        for k in range(20):
            setf([math.sin(k)])
            u.step((k + 1) * 1e-3, 1e-3)
            out.append(get())
        return out

    first = replay()
    u.restore_state(token)
    again = replay()
    u.free_state(token)
    u.terminate()
    assert first == again


def test_iterative_on_fmus_converges_to_the_exact_oscillator(sample_fmus):
    """Iterative with rollback of both FMUs, against the closed-form oscillator: converged
    every step, the coupling error is gone and the error falls at second order with the
    step (ratio ~4 per halving), where jacobi/constant's falls at first order."""
    e_it = [run(sample_fmus, h, t_end=1.0, algorithm="iterative", extrapolation="linear", feedthrough=["spring"])[0]
            for h in (4e-3, 2e-3)]
    p = math.log2(e_it[0] / e_it[1])
    assert 1.8 <= p <= 2.2, (e_it, p)
    assert e_it[1] < 1e-4 * X0  # 2 ms steps on a 0.8 s period


def test_discard_is_a_clean_stop_with_time_and_partial_results(sample_fmus, tmp_path):
    """do_step returning False (fmi2Discard) at t = 0.25 s: status 'stopped', UnitError
    with the time, the recording holds the 250 steps before it."""
    system = make_system(sample_fmus, mass_params={"stop_time": 0.25})
    path = tmp_path / "ts.parquet"
    r = Master(system, macro_step=1e-3, observers=[Recorder(path, flush_every=100)]).run(1.0)
    assert r.status == "stopped"
    assert "Discard" in r.message and r.error.unit == "mass"
    assert r.error.time == pytest.approx(0.25)
    assert len(read_recording(path)) == 251


def test_fmu_error_status_raises_fmi_call_error(sample_fmus):
    """An exception inside the FMU's do_step becomes a non-OK status -> FMICallError, run 'failed'."""
    system = make_system(sample_fmus, mass_params={"raise_time": 0.1})
    r = Master(system, macro_step=1e-3).run(1.0)
    assert r.status == "failed"
    assert isinstance(r.error, FMICallError) and "fmi2DoStep" in str(r.error)
    assert r.steps == 100


def test_boolean_event_and_integer_end_stop(sample_fmus):
    """Boolean input written by an event (spring disabled at 0.5 s: the mass then coasts at
    constant velocity) and the Integer end_stop seen by the breakdown observer at the
    times the exact solution crosses the limit."""
    limit = 0.06
    system = make_system(sample_fmus, spring_params={"stop_limit": limit})
    rec = MemoryRecorder()
    bd = Breakdowns(unit="spring", cylinders=[1], pattern="end_stop")
    h = 1e-4
    r = Master(system, macro_step=h, extrapolation="linear", feedthrough=["spring"], observers=[rec, bd],
               events=[Event(0.5, "spring", "enabled", False)]).run(0.8)
    assert r.ok, r.message
    f = rec.frame()
    after = f[f["time"] > 0.5 + 2 * h]
    assert (after["spring.force"] == 0.0).all()
    assert np.ptp(after["mass.velocity"]) < 1e-12
    # exact: x starts at 0.1 > limit, so the stop is on from t = 0 until x falls below 0.06
    t = np.linspace(0, 0.5, 50001)
    x = exact_position(t)
    t_leave = t[np.argmax(x <= limit)]
    first = bd.events[0]
    assert first["stop"] == "top" and first["start_s"] == 0.0
    assert first["end_s"] == pytest.approx(t_leave, abs=3 * h)
    t_neg = t[np.argmax(x < -limit)]
    neg = [e for e in bd.events if e["stop"] == "bottom"]
    assert neg and neg[0]["start_s"] == pytest.approx(t_neg, abs=3 * h)


def test_bad_fmu_inputs(sample_fmus, tmp_path):
    with pytest.raises(FMUError, match="not found"):
        FMUUnit(tmp_path / "missing.fmu")
    with pytest.raises(BadInput, match="closest: stiffness"):
        FMUUnit(sample_fmus["spring"], parameters={"stifness": 1.0})
    with pytest.raises(BadInput, match="only parameters and inputs"):
        FMUUnit(sample_fmus["spring"], parameters={"force": 1.0})
    me = tmp_path / "me_only.fmu"
    with zipfile.ZipFile(me, "w") as z:
        z.writestr(
            "modelDescription.xml",
            '<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" guid="{x}">'
            '<ModelExchange modelIdentifier="m"/><ModelVariables/><ModelStructure/></fmiModelDescription>',
        )
    with pytest.raises(FMUError, match="not a co-simulation FMU"):
        FMUUnit(me)


def test_stale_extraction_folders_of_dead_processes_are_removed():
    """A process that died without its atexit cleanup leaves cosim-fmu-<pid>-*; the next
    process's first extraction removes it (and leaves live processes' folders alone)."""
    import os
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from cosim.units.fmu import _remove_stale_extractions

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    stale = Path(tempfile.mkdtemp(prefix=f"cosim-fmu-{pid}-"))
    (stale / "x").write_text("left behind")
    live = Path(tempfile.mkdtemp(prefix=f"cosim-fmu-{os.getppid()}-"))
    try:
        _remove_stale_extractions()
        assert not stale.exists()
        assert live.exists()
    finally:
        live.rmdir()


def test_direct_feedthrough_from_model_structure(sample_fmus, tmp_path):
    """pythonfmu writes outputs without a dependencies list (FMI: may depend on all
    inputs) -> True; an FMU declaring only state dependencies -> False."""
    assert FMUUnit(sample_fmus["spring"]).direct_feedthrough is True
    fmu = tmp_path / "declared.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr(
            "modelDescription.xml",
            '<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="d" guid="{d}">'
            '<CoSimulation modelIdentifier="d"/><ModelVariables>'
            '<ScalarVariable name="u" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>'
            '<ScalarVariable name="x" valueReference="1" causality="local" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>'
            '<ScalarVariable name="y" valueReference="2" causality="output"><Real/></ScalarVariable>'
            '</ModelVariables><ModelStructure><Outputs><Unknown index="3" dependencies="2"/></Outputs>'
            '</ModelStructure></fmiModelDescription>',
        )
    assert FMUUnit(fmu).direct_feedthrough is False


def test_feedthrough_auto_picks_the_spring_and_restores_second_order(sample_fmus):
    """feedthrough='auto' selects the units declaring direct feedthrough; with linear
    extrapolation that gives the same second-order result as naming the spring."""
    e_auto = [run(sample_fmus, h, extrapolation="linear", feedthrough="auto")[0] for h in (2e-3, 1e-3)]
    e_named, _ = run(sample_fmus, 2e-3, extrapolation="linear", feedthrough=["spring", "mass"])
    assert 1.8 <= math.log2(e_auto[0] / e_auto[1]) <= 2.2
    assert e_auto[0] == pytest.approx(e_named, rel=1e-9)


def test_mixed_type_reads_in_any_order_equal_one_name_reads(sample_fmus):
    """A getter over Real, Integer and Boolean names interleaved (reordered after one call per
    type) and over the same names grouped by type (handed on as read) give what reading each
    name alone gives, in the order asked."""
    u = FMUUnit(sample_fmus["spring"], name="s_mixed", parameters={"stiffness": K, "stop_limit": 0.01})
    u.setup(0.0)
    u.set({"velocity": 0.3})
    u.initialize()
    try:
        for k in range(5):
            u.step(k * 1e-2, 1e-2)
        interleaved = ["end_stop", "force", "enabled", "extension"]
        grouped = ["force", "extension", "end_stop", "enabled"]
        alone = {n: u.make_getter([n])()[0] for n in interleaved}
        assert alone["end_stop"] in (-1, 1) and alone["force"] != 0.0 and alone["enabled"] is True
        assert u.make_getter(interleaved)() == [alone[n] for n in interleaved]
        assert u.make_getter(grouped)() == [alone[n] for n in grouped]
    finally:
        u.terminate()
