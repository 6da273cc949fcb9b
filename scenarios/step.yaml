# The 200 mm step barrier (rail board, paper Fig. 11c) at 1 km/h in road mode.
name: step
description: Step barrier, 200 mm, 1 km/h, road mode (paper 5.2)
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
      # 0.5 ms keeps this crossing within 2 % of the converged run (master, below)
      physics_step_s: 5.0e-4
master:
  # Against the converged run (gauss-seidel/constant at 62.5 us, EF 122.01), measured by
  # `bench/bench_settings.py` (README "Converged physics"): EF -0.4 %, the crest factors
  # within 0.4 %, the time at the end stops -1.0 %, the same stops hit.
  algorithm: gauss-seidel
  macro_step_s: 5.0e-4
  extrapolation: constant
  feedthrough: []              # the FMU already stepped on the chassis' new outputs: nothing to re-read
  end_time_s: 20.0
road:
  type: step
  start_x_m: 2.5
  height_m: 0.2
events:
  - {time_s: 0.0, mode: road}
outputs:
  ride_window_s: [1.0, null]   # EF over the traverse, after the hull has settled (obstacle reached at ~2.2 s)
  ride_sample_s: 5.0e-3        # EF on 5 ms interval means, whatever the communication step
