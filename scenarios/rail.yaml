# Crossing a CRTS track: two 176 mm rails at 1435 mm gauge (paper Fig. 11a), 1 km/h.
name: rail
description: CRTS rail crossing, 1 km/h, road mode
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
      # stop contacts on the crossing need a finer step than the chassis' 1 ms default
      physics_step_s: 2.5e-4
master:
  # Against the converged run (gauss-seidel/constant at 62.5 us, EF 86.85), measured by
  # `bench/bench_settings.py` (README "Converged physics"): EF +0.5 %, the crest factors
  # within 0.7 %, the time at the end stops -1.6 %, the same stops hit (with a 0.5 ms
  # chassis step the stops are 4 % off).
  algorithm: gauss-seidel
  macro_step_s: 5.0e-4
  extrapolation: constant
  feedthrough: []              # the FMU already stepped on the chassis' new outputs: nothing to re-read
  end_time_s: 25.0
road:
  type: crts_rail
  start_x_m: 2.5
  height_m: 0.176
  rail_gauge_m: 1.435
events:
  - {time_s: 0.0, mode: road}
outputs:
  ride_window_s: [1.0, null]   # EF over the traverse, after the hull has settled (obstacle reached at ~2.2 s)
  ride_sample_s: 5.0e-3        # EF on 5 ms interval means, whatever the communication step
