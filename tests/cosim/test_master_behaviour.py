"""Master behaviour: rollback = replay, capability refusal, events, failure handling, time grid."""
from __future__ import annotations

import pytest

from cosim.connections import connect
from cosim.errors import BadInput, CapabilityError
from cosim.master import Event, Master, System
from cosim.observers import MemoryRecorder, Recorder, read_recording
from cosim.units.scripted import LinearUnit, two_mass_split
from cosim_analytic import PARAMS, build_system


def test_rollback_then_replay_is_bit_identical():
    """A unit restored to a saved state and stepped again with the same inputs gives exactly
    the same outputs as the first time (independent: the first pass itself)."""
    a, b = two_mass_split(PARAMS)
    for u in (a, b):
        u.setup(0.0)
        u.initialize()
    a.set({"force": 3.0})
    a.step(0.0, 1e-3)
    token = a.save_state()
    first = []
    for k in range(5):
        a.set({"force": 1.0 + k})
        a.step((1 + k) * 1e-3, 1e-3)
        first.append(a.get(["position", "velocity"]))
    a.restore_state(token)
    again = []
    for k in range(5):
        a.set({"force": 1.0 + k})
        a.step((1 + k) * 1e-3, 1e-3)
        again.append(a.get(["position", "velocity"]))
    assert first == again


def test_iterative_restores_leave_no_trace():
    """Iterative restores and re-steps every unit each macro step; the same run done twice
    gives the same bits, and with the fixed point converged it matches a run with a
    tighter tolerance to 1e-10 m (rollback restored the whole state every time)."""
    from cosim.algorithms import Iterative

    def once(tol):
        system, a, b = build_system()
        rec = MemoryRecorder()
        Master(system, algorithm=Iterative(rel_tol=tol, abs_tol=0.0, max_iterations=40), macro_step=2e-3, observers=[rec]).run(0.5)
        return rec.frame()

    f1, f2, f3 = once(1e-10), once(1e-10), once(1e-14)
    assert f1.equals(f2)
    assert (f1["mass1.position"] - f3["mass1.position"]).abs().max() < 1e-10


def test_iterative_refuses_unit_without_rollback():
    system, _, _ = build_system(mass2_can_rollback=False)
    with pytest.raises(CapabilityError) as e:
        Master(system, algorithm="iterative", macro_step=1e-3)
    assert e.value.unit == "mass2" and "cannot save and restore" in str(e.value)
    Master(system, algorithm="jacobi", macro_step=1e-3)  # jacobi does not need it


def test_time_grid_is_integer_counted():
    """t_n = t0 + n h exactly (no accumulated rounding): compare with the formula."""
    system, _, _ = build_system()
    rec = MemoryRecorder(columns=["time"])
    h, t0 = 1e-3, 0.1
    r = Master(system, macro_step=h, start_time=t0, observers=[rec]).run(t0 + 1.0)
    assert r.steps == 1000
    assert rec.column("time") == [t0 + n * h for n in range(1001)]


def test_recorder_keeps_partial_results_when_a_unit_fails(tmp_path):
    """mass2 fails at t = 0.3 s: the run reports 'stopped' with the time, and the recording
    on disk holds every step before the failure (300 steps + the t0 row)."""
    system, _, _ = build_system(mass2_fail_at_time_s=0.3)
    for fmt in ("parquet", "csv"):
        path = tmp_path / f"ts.{fmt}"
        r = Master(system, macro_step=1e-3, observers=[Recorder(path, flush_every=64)]).run(1.0)
        assert r.status == "stopped" and "mass2" in r.message
        assert r.error.time == pytest.approx(0.2995, abs=1e-3)
        df = read_recording(path)
        assert len(df) == r.steps + 1 and r.steps in (299, 300)
        assert df["time"].iloc[-1] == pytest.approx(r.end_time_s)


def test_recorder_parts_survive_without_finish(tmp_path):
    """A hard crash never calls finish: the parquet parts flushed so far are readable."""
    from cosim.master import RunInfo

    rec = Recorder(tmp_path / "ts.parquet", flush_every=100)
    rec.start(RunInfo(columns=["time", "x"], start_time_s=0.0, macro_step_s=1e-3, n_steps=250, variables={}, ports=[]))
    for n in range(250):
        rec.observe(n, n * 1e-3, [n * 1e-3, float(n)])
    df = read_recording(tmp_path / "ts.parquet")
    assert list(df["x"]) == [float(n) for n in range(200)]


def test_events_apply_at_their_macro_step():
    """An event writes an unconnected input at the first communication point >= its time:
    a free mass given a force F at t = 0.0105 s (steps of 1 ms -> applied at 0.011 s) moves
    as x(t) = F (t - 0.011)^2 / (2 m) after it (independent: Newton's law)."""
    m_kg, force = 2.0, 4.0
    mass = LinearUnit(
        name="free", a=[[0, 1], [0, 0]], b=[[0], [1 / m_kg]], c=[[1, 0], [0, 1]], d=[[0], [0]], x0=[0, 0],
        inputs=[("force", "N")], outputs=[("position", "m"), ("velocity", "m/s")],
    )
    rec = MemoryRecorder()
    r = Master(System(units=[mass]), macro_step=1e-3, observers=[rec], events=[Event(0.0105, "free", "force", force)]).run(0.1)
    assert r.ok
    f = rec.frame()
    t_on = 0.011
    for t, x in zip(f["time"], f["free.position"]):
        expect = 0.0 if t <= t_on else force * (t - t_on) ** 2 / (2 * m_kg)
        assert x == pytest.approx(expect, abs=1e-12)
    assert f["free.force"].iloc[0] == 0.0 and f["free.force"].iloc[-1] == force


def test_event_validation():
    system, _, _ = build_system()
    with pytest.raises(BadInput, match="closest: force"):
        Master(system, macro_step=1e-3, events=[Event(0.1, "mass1", "forc", 1.0)])
    with pytest.raises(BadInput, match="driven by a connection"):
        Master(system, macro_step=1e-3, events=[Event(0.1, "mass1", "force", 1.0)])
    with pytest.raises(BadInput, match="events write inputs"):
        Master(system, macro_step=1e-3, events=[Event(0.1, "mass1", "position", 1.0)])


@pytest.mark.parametrize("h", [0.0, -1e-3, float("nan")])
def test_bad_macro_step(h):
    system, _, _ = build_system()
    with pytest.raises(BadInput, match="macro_step"):
        Master(system, macro_step=h)


def test_keyboard_interrupt_keeps_rows(tmp_path):
    """Ctrl-C mid-run: status 'interrupted', the recording holds every completed step."""
    system, _, _ = build_system()

    class CtrlC:
        def start(self, info):
            pass

        def observe(self, n, t, row):
            if n == 1234:
                raise KeyboardInterrupt

        def finish(self, result):
            pass

    path = tmp_path / "ts.parquet"
    r = Master(system, macro_step=1e-3, observers=[Recorder(path, flush_every=500), CtrlC()]).run(5.0)
    assert r.status == "interrupted"
    assert len(read_recording(path)) == 1235


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("extrapolation", ["constant", "linear", "quadratic"])
@pytest.mark.parametrize("correction", [None, "power", "signal"])
def test_generated_fast_step_equals_general_path(algorithm, extrapolation, correction):
    """The generated straight-line step must do the general path's arithmetic exactly:
    the same run with code generation disabled gives bit-identical rows."""
    from cosim.algorithms import GaussSeidel, Jacobi

    class NoCompile:
        def compile(self, core):
            return None

    cls = Jacobi if algorithm == "jacobi" else GaussSeidel
    slow_cls = type("Slow" + cls.__name__, (NoCompile, cls), {})

    from cosim.algorithms import EnergyCorrection

    def rows(alg):
        if correction is None:
            system, _, _ = build_system(coupling="force-displacement")
            kw = {"feedthrough": ["mass2"]}
        else:
            system, _, _ = build_system()
            kw = {"correction": EnergyCorrection(mode=correction)}
        rec = MemoryRecorder()
        r = Master(system, algorithm=alg, macro_step=2e-3, extrapolation=extrapolation, observers=[rec], **kw).run(0.5)
        assert r.ok
        return rec.rows

    assert rows(cls()) == rows(slow_cls())
