# A small study that exercises the whole chain on the real co-simulation in minutes:
# 4 unstated choices, both barriers, the band ride and the statements the diameter sweep
# (1.5, 6, 12 mm) allows, Morris with r = 4, then a small fit. Run it short:
#   cosim sensitivity scenarios/sensitivity/smoke.yaml --set master.end_time_s=5 --out runs/sensitivity/smoke
# (5 s: the hull settles and the front wheels climb; the numbers are not the paper's study).
description: smoke test of cosim sensitivity on the co-simulation (4 parameters, Morris r = 4, a small fit)
scenarios:
  trapezoid: ../trapezoid.yaml
  step: ../step.yaml
parameters:
  pretension:
    range: chassis.track_pretension_n
    paths:
      units.chassis.parameters.track_pretension_n: {}
      units.hydraulics.parameters.tension_initial_pressure: {scale: 1018.5916357881302, offset: 101325.0}
  contact_stiffness: {range: chassis.band_contact_stiffness_n_per_m}
  stop_stiffness: {range: fmus.end_stop_stiffness}
  window_start: {range: evaluation.window_start_s}
outputs:
  ride: {variants: {band: {units.chassis.track: band}}}
  paper:
    diameter: {sweep: ../sweeps/pipe-diameter.yaml, values: [0.0015, 0.006, 0.012]}
stages:
  - {type: morris, name: screening, trajectories: 4, levels: 4, seed: 1, outputs: ["*"]}
  - {type: fit, name: fit, fit_set: smoke-fit-set.yaml, initial: 6, rounds: 2, batch: 2, seed: 1,
     parameters: [pretension, contact_stiffness, stop_stiffness, window_start], write: ../../runs/sensitivity/smoke-paper}
limits: {max_cases: 400}
