# The per-cylinder case: six instances of one vendor FMU of a single strut (one per
# wheel) in place of the paper's one FMU for the whole circuit, crossing the 176 mm
# trapezoid at 1 km/h. The strut FMU is the plain-C example of fmus/examples/one_strut.c
# (its own units: mm, mm/s, kN, bar absolute, L/min; extension-positive rod displacement;
# force positive resisting compression); build it once next to this file with
#   cosim fmu build --example one-strut --out scenarios/fmus
# `cosim fmu inspect scenarios/fmus/one_strut.fmu` suggests the mapping below.
# No strut has a tension cylinder: the chassis' tension input is held at its own start
# value (2 x track_pretension_n, the static tension of the track).
name: per-cylinder
description: Six one-strut vendor FMUs (one per cylinder), trapezoidal barrier, 176 mm, 1 km/h
units:
  strut{i}:
    for: {i: 1..6}                 # strut1 .. strut6, one FMU instance each (one extraction)
    type: fmu
    path: fmus/one_strut.fmu
    parameters:                    # the FMU's own names and units (bar, N.s/mm)
      precharge_pressure: 7.89     # bar absolute: 2845 N at 19.5 mm, the static load the chassis puts on each cylinder
      damping: 3.0
    mapping:                       # our port of cylinder i <- the strut's variable
      cylinder[{i}].displacement: {variable: rod_displacement, sign: -1}   # extension positive
      cylinder[{i}].velocity: {variable: rod_velocity, sign: -1}
      cylinder[{i}].force: {variable: rod_force}                           # positive resisting compression
      cylinder[{i}].p_gas: {variable: gas_pressure}
      cylinder[{i}].oil_flow: {variable: oil_flow, sign: -1}               # out of the cylinder
      cylinder[{i}].end_stop: {variable: stop_contact}
  chassis:
    type: pybullet
    track: band
    parameters:
      static_compression_m: 0.0195
      physics_step_s: 2.5e-4
connections:
  - default                        # cylinder i's displacement/velocity -> strut i, its force -> chassis
hold:
  - chassis.tension.force          # no tension cylinder among the units: the chassis' static tension
master:
  algorithm: gauss-seidel
  macro_step_s: 5.0e-4
  extrapolation: constant
  end_time_s: 20.0
road:
  type: trapezoid
  start_x_m: 2.5
  height_m: 0.176
speed_kmh: 1.0
outputs:
  ride_window_s: [1.0, null]
