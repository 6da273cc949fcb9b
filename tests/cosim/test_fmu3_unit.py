"""The FMU unit on an FMI 3.0 co-simulation FMU (a C free mass compiled with gcc here).

Checked against Newton's law for a held force, x(t) = F (t - t_on)^2 / (2 m) (the FMU's
integrator is exact for a held force), plus Int32/Boolean exchange, state rollback and
the terminateSimulation flag as a clean stop."""
from __future__ import annotations

import pytest

from cosim.master import Event, Master, System
from cosim.observers import MemoryRecorder
from cosim.units.fmu import FMUUnit
from cosim_fmi3_mass import build_fmi3_mass, have_compiler

MASS, FORCE = 4.0, 2.0

pytestmark = pytest.mark.skipif(not have_compiler(), reason="needs gcc to build the FMI 3.0 test FMU")


@pytest.fixture(scope="session")
def fmi3_fmu(tmp_path_factory):
    return build_fmi3_mass(tmp_path_factory.mktemp("fmi3"))


def test_fmi3_mass_follows_newton_with_int_and_bool(fmi3_fmu):
    unit = FMUUnit(fmi3_fmu, name="m3", parameters={"mass": MASS})
    v = unit.variables()
    assert unit.fmi3 and unit.can_rollback
    assert (v["force"].unit, v["steps"].type, v["frozen"].type) == ("N", "Integer", "Boolean")
    rec = MemoryRecorder()
    h, t_on, t_freeze = 1e-3, 0.1, 0.4
    r = Master(System(units=[unit]), macro_step=h, observers=[rec],
               events=[Event(t_on, "m3", "force", FORCE), Event(t_freeze, "m3", "frozen", True)]).run(0.5)
    assert r.ok, r.message
    f = rec.frame()
    for n, (t, x, steps) in enumerate(zip(f["time"], f["m3.position"], f["m3.steps"])):
        tt = min(t, t_freeze)
        expect = FORCE * max(0.0, tt - t_on) ** 2 / (2 * MASS)
        assert x == pytest.approx(expect, abs=1e-12)
        assert steps == n
    assert f["m3.frozen"].iloc[-1] == True  # noqa: E712 - a numpy bool


def test_fmi3_rollback_equals_replay(fmi3_fmu):
    u = FMUUnit(fmi3_fmu, name="m3rb", parameters={"mass": MASS})
    u.setup(0.0)
    u.initialize()
    setf, get = u.make_setter(["force"]), u.make_getter(["position", "velocity", "steps"])
    setf([1.0])
    u.step(0.0, 0.01)
    token = u.save_state()

    def replay():
        out = []
        for k in range(10):
            setf([0.3 * k])
            u.step(0.01 * (k + 1), 0.01)
            out.append(get())
        return out

    first = replay()
    u.restore_state(token)
    assert replay() == first
    u.free_state(token)
    u.terminate()


def test_fmi3_terminate_request_is_a_clean_stop(fmi3_fmu):
    unit = FMUUnit(fmi3_fmu, name="m3stop", parameters={"mass": MASS, "stop_time": 0.2})
    r = Master(System(units=[unit]), macro_step=1e-3).run(1.0)
    assert r.status == "stopped" and r.error.unit == "m3stop"
    assert r.error.time == pytest.approx(0.2, abs=1e-12)  # the step from 0.2 s asked to stop
    assert r.steps == 200
