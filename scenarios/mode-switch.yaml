# Road -> lift -> hold (domain notes section 3): standing on flat ground, the pump
# lifts the wheels (valves A, C open), valve A closes at the wheel limit (hold wheels),
# then C closes and accumulator B holds the track tension (hold).
name: mode-switch
description: Valve schedule road -> lift -> hold wheels -> hold, standing on flat ground
units:
  hydraulics:
    path: builtin
    parameters:
      pipe_diameter: 0.006
      pipe_length: 0.5
      gas_chamber_length: 0.085
  chassis:
    type: pybullet
    track: band
    parameters:
      # the FMU's static stroke under this chassis at rest (measured 19.0-21.4 mm per
      # cylinder with these hydraulic parameters): starts the hull quietly
      static_compression_m: 0.0195
master:
  algorithm: gauss-seidel
  macro_step_s: 1.0e-3
  extrapolation: linear
  end_time_s: 12.0
road:
  type: flat
speed_kmh: 0.0               # standing
events:
  - {time_s: 0.0, mode: road}
  - {time_s: 2.0, mode: lift}
  - {time_s: 7.0, mode: hold_wheels}
  - {time_s: 9.0, mode: hold}
outputs:
  variables:
    - chassis.hull.*
    - chassis.cylinder[1..6].displacement
    - chassis.cylinder[1..6].velocity
    - chassis.tension.displacement
    - hydraulics.cylinder[1..6].force
    - hydraulics.cylinder[1..6].oil_flow
    - hydraulics.cylinder[1..6].p_gas
    - hydraulics.cylinder[1..6].p_oil
    - hydraulics.cylinder[1..6].end_stop
    - hydraulics.tension.force
    - hydraulics.tension.pressure
    - hydraulics.accumulator_a.pressure
    - hydraulics.accumulator_b.pressure
    - hydraulics.pump.pressure
    - hydraulics.line.pressure
    - hydraulics.oil.volume_total
