# The default scenario: the half-vehicle crosses the 176 mm trapezoidal barrier
# (paper Fig. 11b, section 5.2) at 1 km/h in road mode, nominal suspension of the ride
# study (pipe d = 6 mm, l = 0.5 m, gas chamber L = 85 mm).
# Edit with completion: `cosim schema > scenario.schema.json`.
name: trapezoid
description: Trapezoidal barrier, 176 mm, 1 km/h, road mode (paper 5.2)
units:
  hydraulics:
    type: fmu
    path: builtin            # the project's hydropneumatic FMU, built on demand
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
      # stop contacts on the crossing need a finer step than the chassis' 1 ms default
      physics_step_s: 2.5e-4
connections:
  - default                  # displacement/velocity -> FMU, forces -> chassis
master:
  # measured by `bench/bench_steps.py --fmu-step 0` on the trapezoid (6 s, reference
  # gauss-seidel/linear at 0.25 ms, error on 10 ms means of bounce and pitch acceleration):
  # gauss-seidel/constant at 0.5 ms is within 3.1 %; at 1 ms 5.9 %; jacobi/constant at
  # 0.5 ms 8.6 %. Linear extrapolation is more accurate on average but overshoots where an
  # end stop's force jumps, which inflates EF. For 2.5 ms steps see linear-implicit (README).
  algorithm: gauss-seidel
  macro_step_s: 5.0e-4
  extrapolation: constant
  energy_correction: false
  end_time_s: 20.0
road:
  type: trapezoid
  start_x_m: 2.5
  height_m: 0.176
speed_kmh: 1.0
events:
  - {time_s: 0.0, mode: road}
outputs:
  decimation: 1
  ride_window_s: [1.0, null]   # EF over the traverse, after the hull has settled (obstacle reached at ~2.2 s)
