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
      # stop contacts on the crossing need a finer step than the chassis' 1 ms default;
      # also the master's base tick (below)
      physics_step_s: 2.5e-4
connections:
  - default                  # displacement/velocity -> FMU, forces -> chassis
master:
  # Against the converged run (gauss-seidel/constant at 31.25 us, EF 89.91), measured by
  # `bench/bench_settings.py` (README "Converged physics"): EF -0.2 %, the crest factors
  # within 0.4 %, the time at the end stops +1.9 % (one 5 ms sample is 0.2 % of it), the
  # same stops hit, in 52,800 communication steps (5,200 more tried and rejected).
  # Gauss-seidel at a fixed 0.5 ms is 2.1 % off in EF, at 0.25 ms (80,000 steps) 2.05 %
  # in the time at the stops. The step grows to 1 ms on quiet road and falls to the
  # 0.25 ms tick where a cylinder force changes by more than 5 N + 0.1 % within a step
  # (friction reversals, end stops).
  algorithm: {type: adaptive, coupling: gauss-seidel, max_step_s: 1.0e-3, abs_tolerance: 5.0}
  macro_step_s: 2.5e-4         # the base tick: every step is a whole number of it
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
  ride_sample_s: 5.0e-3        # EF on 5 ms interval means, whatever the communication step
