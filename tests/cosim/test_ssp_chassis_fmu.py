"""The chassis FMU (fmus/chassis_fmu: pythonfmu around chassis.TrackedChassis) against the chassis
itself: through cosim's FMU unit it must move exactly as the ChassisUnit (the PyBullet
chassis called directly) under the same scripted forces, and restore its full state."""
from __future__ import annotations

import math

import pytest

from cosim.units.fmu import FMUUnit

H = 1e-3
OUT = ["hull.z", "hull.pitch", "hull.vz", "tension.displacement"] + [f"cylinder[{i}].displacement" for i in range(1, 7)]
IN = [f"cylinder[{i}].force" for i in range(1, 7)] + ["tension.force"]


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    from chassis import ChassisParameters, Road
    from fmus.chassis_fmu import build_chassis_fmu_isolated

    params = ChassisParameters(speed_m_per_s=1 / 3.6)
    road = Road(kind="trapezoid")
    return build_chassis_fmu_isolated(tmp_path_factory.mktemp("chfmu"), params=params, road=road), params, road


def forces(n: int, static: list[float]) -> list[float]:
    """Scripted forces (N): the static ones plus a 3 Hz ripple, out of phase front/rear."""
    t = n * H
    return [f * (1.0 + 0.2 * math.sin(2 * math.pi * 3.0 * t + 0.5 * i)) for i, f in enumerate(static)]


def drive(unit, n0: int, n1: int, static: list[float]) -> list[list[float]]:
    setf = unit.make_setter(IN)
    get = unit.make_getter(OUT)
    rows = []
    for n in range(n0, n1):
        setf(forces(n, static))
        unit.step(n * H, H)
        rows.append(get())
    return rows


def test_chassis_fmu_equals_the_chassis_and_replays(setup):
    from cosim.units.chassis import ChassisUnit

    path, params, road = setup
    fmu = FMUUnit(path, name="chassis_fmu")
    direct = ChassisUnit(name="chassis", params=params, road=road)
    try:
        assert fmu.can_rollback
        assert fmu.variables()["cylinder[3].displacement"].unit == "m"
        fmu.setup(0.0)
        fmu.initialize()
        direct.setup(0.0)
        static = direct.get(IN)  # the chassis starts on the forces that hold it at rest
        assert fmu.get(IN) == static
        a = drive(fmu, 0, 150, static)
        b = drive(direct, 0, 150, static)
        assert a == b
        assert max(abs(r[0]) for r in b) > 1e-4  # the ripple moves the hull (m)
        token = fmu.save_state()
        first = drive(fmu, 150, 180, static)
        fmu.restore_state(token)
        assert drive(fmu, 150, 180, static) == first == drive(direct, 150, 180, static)
    finally:
        fmu.terminate()
        direct.terminate()
