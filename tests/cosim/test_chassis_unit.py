"""The chassis adapter against a fake with the documented chassis API (docs/architecture.md):
a single vertical mass (the hull) on the six cylinder forces, whose exact free-fall-with-
constant-force motion z(t) = (sum F / m - g) t^2 / 2 is the independent check."""
from __future__ import annotations

from dataclasses import dataclass

import pytest

from cosim.errors import UnitError
from cosim.master import Event, Master, System
from cosim.observers import MemoryRecorder
from cosim.units.chassis import ChassisUnit

G, MASS = 9.81, 1200.0


@dataclass(frozen=True)
class Var:
    name: str
    causality: str
    unit: str
    description: str = ""


class FakeChassis:
    """Hull as a point mass in z, exact for held forces; the API shape of chassis.TrackedChassis."""

    def __init__(self):
        self.forces = [0.0] * 6
        self.z = self.vz = 0.0
        self.closed = False

    def variables(self):
        return [Var(f"cylinder[{i}].force", "input", "N") for i in range(1, 7)] + [
            Var("hull.z", "output", "m"),
            Var("hull.vz", "output", "m/s"),
        ]

    def set_value(self, name, value):
        if not name.startswith("cylinder["):
            raise KeyError(name)
        self.forces[int(name[9]) - 1] = float(value)

    def get_value(self, name):
        return {"hull.z": self.z, "hull.vz": self.vz}[name]

    def do_step(self, t, h):
        if h <= 0:
            raise ValueError("h must be positive")
        a = sum(self.forces) / MASS - G
        self.z += self.vz * h + 0.5 * a * h * h
        self.vz += a * h

    def get_state(self):
        return (self.z, self.vz, list(self.forces))

    def set_state(self, token):
        self.z, self.vz, f = token
        self.forces = list(f)

    def close(self):
        self.closed = True


def test_chassis_unit_runs_under_the_master_with_events():
    """Six cylinder forces written by events at t = 0: hull accelerates at sum F/m - g."""
    fake = FakeChassis()
    unit = ChassisUnit(name="chassis", chassis=fake)
    assert unit.variables()["cylinder[3].force"].causality == "input"
    force = 2500.0
    events = [Event(0.0, "chassis", f"cylinder[{i}].force", force) for i in range(1, 7)]
    rec = MemoryRecorder(columns=["time", "chassis.hull.z"])
    r = Master(System(units=[unit]), macro_step=1e-3, events=events, observers=[rec]).run(0.5)
    assert r.ok, r.message
    a = 6 * force / MASS - G
    for t, z in rec.rows:
        assert z == pytest.approx(0.5 * a * t * t, abs=1e-12)
    assert fake.closed  # terminate closes the chassis


def test_chassis_unit_rollback_and_errors():
    unit = ChassisUnit(chassis=FakeChassis())
    unit.setup(0.0)
    unit.set({"cylinder[1].force": 7000.0})
    s = unit.save_state()
    unit.step(0.0, 0.01)
    first = unit.get(["hull.z", "hull.vz"])
    unit.restore_state(s)
    unit.step(0.0, 0.01)
    assert unit.get(["hull.z", "hull.vz"]) == first
    with pytest.raises(UnitError, match="do_step failed"):
        unit.step(0.01, -1.0)
    with pytest.raises(UnitError, match="set failed"):
        unit.set({"hull.z": 1.0})


def test_adapter_on_the_real_chassis_contract():
    """The adapter on the real chassis.TrackedChassis: every output documented in
    docs/architecture.md is there and readable, inputs left alone keep the chassis's
    static forces (the hull stays at its static position: |hull.z| < 0.1 mm over 0.2 s),
    and a rollback replays bit-identically."""
    pytest.importorskip("pybullet")
    unit = ChassisUnit(name="chassis")
    names = set(unit.variables())
    documented = {f"cylinder[{i}].{q}" for i in range(1, 7) for q in ("displacement", "velocity", "force")} | {
        "tension.displacement", "tension.velocity", "tension.force", "hull.x", "hull.vx", "hull.z", "hull.vz",
        "hull.az", "hull.pitch", "hull.pitch_rate", "hull.pitch_acc", "track.tension",
    } | {f"wheel[{i}].contact_force" for i in range(1, 7)}
    assert documented <= names
    rec = MemoryRecorder(columns=["time", "chassis.hull.z"])
    r = Master(System(units=[unit]), macro_step=1e-3, observers=[rec]).run(0.2)
    assert r.ok, r.message
    assert max(abs(z) for _, z in rec.rows) < 1e-4

    again = ChassisUnit(name="chassis")
    again.setup(0.0)
    get = again.make_getter(["hull.z", "hull.pitch", "cylinder[3].displacement"])
    again.step(0.0, 1e-3)
    token = again.save_state()
    first = []
    for k in range(5):
        again.set({"cylinder[3].force": 3000.0 + 100 * k})
        again.step((k + 1) * 1e-3, 1e-3)
        first.append(get())
    again.restore_state(token)
    replay = []
    for k in range(5):
        again.set({"cylinder[3].force": 3000.0 + 100 * k})
        again.step((k + 1) * 1e-3, 1e-3)
        replay.append(get())
    again.terminate()
    assert first == replay
