"""The chassis API of docs/architecture.md: names, causality, units, errors."""
from __future__ import annotations

import pytest
from pydantic import ValidationError

from chassis import ChassisParameters, Road, TrackedChassis

ARCH_OUTPUTS = (
    [f"cylinder[{i}].displacement" for i in range(1, 7)] + [f"cylinder[{i}].velocity" for i in range(1, 7)]
    + ["tension.displacement", "tension.velocity", "hull.x", "hull.vx", "hull.z", "hull.vz", "hull.az",
       "hull.pitch", "hull.pitch_rate", "hull.pitch_acc", "track.tension"]
    + [f"wheel[{i}].contact_force" for i in range(1, 7)])
ARCH_INPUTS = [f"cylinder[{i}].force" for i in range(1, 7)] + ["tension.force"]


def test_variables_match_the_architecture_contract(make_chassis):
    """Every input and output named in docs/architecture.md exists, with causality and unit."""
    ch = make_chassis()
    vs = {v.name: v for v in ch.variables()}
    assert sorted(n for n, v in vs.items() if v.causality == "input") == sorted(ARCH_INPUTS)
    assert sorted(n for n, v in vs.items() if v.causality == "output") == sorted(ARCH_OUTPUTS)
    assert vs["hull.az"].unit == "m/s2" and vs["cylinder[1].force"].unit == "N"
    for name in ARCH_OUTPUTS:
        ch.get_value(name)


def test_bad_names_and_values_are_explained(make_chassis):
    ch = make_chassis()
    with pytest.raises(KeyError, match="cylinder\\[7\\]"):
        ch.get_value("cylinder[7].displacement")
    with pytest.raises(KeyError, match="inputs are"):
        ch.set_value("hull.z", 1.0)
    with pytest.raises(ValueError, match="not a finite"):
        ch.set_value("cylinder[1].force", float("nan"))
    with pytest.raises(ValueError, match="multiple of physics_step_s"):
        ch.do_step(0.0, 0.0015)
    with pytest.raises(ValueError, match="'band' and 'chain'"):
        TrackedChassis(track="rubber")


@pytest.mark.parametrize("integrator", ["numba", "pybullet"])
def test_bulk_reader_and_writer_equal_get_and_set_value(make_chassis, integrator):
    """output_reader / input_writer (the unit's per-step fast paths) give what get_value /
    set_value give, in the order asked, inputs' held values included; a non-finite value
    is refused with the input's name and leaves the inputs as they were."""
    ch = make_chassis(road=Road(kind="trapezoid", obstacle_start_m=1.9), band_integrator=integrator)
    names = ARCH_OUTPUTS[::-1] + ["tension.force", "cylinder[3].force"]
    read = ch.output_reader(names)
    write = ch.input_writer(ARCH_INPUTS[::-1])
    forces = ch.static_cylinder_forces()[::-1]
    for s in range(300):
        write([2 * ch.params.default_tension_force_n] + [f + 50.0 * (s % 7) for f in forces])
        ch.do_step(s * 2e-3, 2e-3)
    got = read()
    assert got == pytest.approx([ch.get_value(n) for n in names], nan_ok=True)
    assert got[-1] == forces[-3] + 50.0 * (299 % 7) and got[-2] == 2 * ch.params.default_tension_force_n
    assert ch.get_value("hull.z") != 0.0 and ch.get_value("wheel[1].contact_force") > 0.0
    with pytest.raises(ValueError, match="cylinder\\[2\\].force"):
        write([1.0] * 5 + [float("inf"), 1.0])
    assert ch.get_value("cylinder[2].force") == forces[-2] + 50.0 * (299 % 7)
    if integrator == "numba":  # names in the order of the outputs array: read as one slice
        from chassis.band_dynamics import OUT

        run = list(OUT[2:12])
        assert ch.output_reader(run)() == pytest.approx([ch.get_value(n) for n in run], nan_ok=True)
    write_in_order = ch.input_writer(ARCH_INPUTS)  # inputs in slot order: written as one slice
    write_in_order([float(k) for k in range(len(ARCH_INPUTS))])
    assert [ch.get_value(n) for n in ARCH_INPUTS] == [float(k) for k in range(len(ARCH_INPUTS))]
    with pytest.raises(KeyError, match="hull.zz"):
        ch.output_reader(["hull.zz"])
    with pytest.raises(KeyError, match="inputs are"):
        ch.input_writer(["hull.z"])


def test_time_is_counted_in_steps(make_chassis):
    """t = n h from an integer step counter (no accumulated float time)."""
    ch = make_chassis()
    for s in range(7):
        ch.do_step(s * 0.003, 0.003)
    assert ch.time_s == 21 * ch.params.physics_step_s


def test_parameter_and_road_validation():
    with pytest.raises(ValidationError, match="wheel_x_m"):
        ChassisParameters(wheel_x_m=(1.4, 0.84, 0.28, 0.3, -0.84, -1.4))
    with pytest.raises(ValidationError, match="static_compression_m"):
        ChassisParameters(static_compression_m=0.5)
    with pytest.raises(ValidationError, match="extra"):
        ChassisParameters(wheel_spacing=0.5)
    with pytest.raises(ValidationError, match="strictly increasing"):
        Road(kind="points", points=((0.0, 0.0), (0.0, 0.1)))


def test_road_profiles_have_the_paper_dimensions():
    """Trapezoid 176 mm (rail height) and step 200 mm (rail board), paper Fig. 11; vertical
    faces tilted by face_tilt_rad: the step face runs over h tan(tilt)."""
    import math

    trap = Road(kind="trapezoid", obstacle_start_m=3.0)
    assert trap.height_at(3.3) == pytest.approx(0.176)
    assert trap.height_at(2.9) == 0.0 and trap.height_at(3.7) == 0.0
    step = Road(kind="step", obstacle_start_m=3.0, face_tilt_rad=0.05)
    run = 0.2 * math.tan(0.05)
    assert step.height_at(3.0 + run) == pytest.approx(0.2)
    assert step.height_at(3.0 + 0.5 * run) == pytest.approx(0.1)
    assert step.height_at(50.0) == pytest.approx(0.2)
    board = Road(kind="step", length_m=1.0, obstacle_start_m=3.0)
    assert board.height_at(3.5) == pytest.approx(0.2) and board.height_at(4.2) == 0.0
    crts = Road(kind="crts", obstacle_start_m=3.0)
    assert crts.height_at(3.075) == pytest.approx(0.176) and crts.height_at(3.075 + 1.435) == pytest.approx(0.176)
    pts = Road(kind="points", points=((0.0, 0.0), (0.5, 0.1), (1.0, 0.0)), obstacle_start_m=1.0)
    assert pts.height_at(1.5) == pytest.approx(0.1)
