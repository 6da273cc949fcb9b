# Which of the choices the paper leaves open move its results (issue 13), and the paper
# configuration fitted to a fit set chosen beforehand (docs/paper-fit-set.yaml).
# Ranges and their reasons: chassis/params.py, fmus/params.py and
# cosim/sensitivity/runner.py (UNSTATED_RANGES / EVALUATION_RANGES, one line each);
# docs/sensitivity.md has the table. Both barriers; the ride on the band and the chain
# track; the paper's statements from its three sweeps on the band, and the slack-track
# statement (L = 110 mm) on the chain.
# Plan (no runs):  cosim sensitivity scenarios/sensitivity/unstated.yaml --dry-run
# Run:             cosim sensitivity scenarios/sensitivity/unstated.yaml --out runs/sensitivity/unstated
#   (--stage screening-ride | screening | variance | paper | paper-law to stop after a stage;
#    --resume after an interruption: the stages share their runs, a later one reuses what an earlier ran)
description: the unstated choices of Qin et al. 2021 (track, geometry, inertia, contacts, losses, cavitation, EF window and output rate)
scenarios:
  trapezoid: ../trapezoid.yaml
  step: ../step.yaml
parameters:
  pretension:                   # the band tension at rest, N: the chassis' initial tension and the FMU's tension node
    range: chassis.track_pretension_n
    paths:
      units.chassis.parameters.track_pretension_n: {}
      # p = p_atm + 2 T / A_tension (idler wrapped ~180 deg: F = 2 T; A = pi/4 0.05^2)
      units.hydraulics.parameters.tension_initial_pressure: {scale: 1018.5916357881302, offset: 101325.0}
  tensioner_spring:             # accumulator B's gas volume, m3: the spring of the paper's tension system
    range: fmus.accumulator_b_gas_volume
  wheel_spacing:                # m, six wheels symmetric about the centre of mass
    range: chassis.wheel_spacing_m
    paths:
      units.chassis.parameters.wheel_x_m: {scale: [2.5, 1.5, 0.5, -0.5, -1.5, -2.5]}
  idler_x: {range: chassis.idler_x_m}
  idler_z: {range: chassis.idler_z_m}
  sprocket_x: {range: chassis.sprocket_x_m}
  sprocket_z: {range: chassis.sprocket_z_m}
  pitch_inertia: {range: chassis.hull_pitch_inertia_kgm2}
  shoe_mass: {range: chassis.shoe_mass_kg}
  contact_stiffness: {range: chassis.band_contact_stiffness_n_per_m}
  contact_damping: {range: chassis.band_contact_damping_ns_per_m}
  stop_stiffness: {range: fmus.end_stop_stiffness}
  stop_damping: {range: fmus.end_stop_damping}
  loss_out: {range: fmus.pipe_loss_outflow}
  loss_in: {range: fmus.pipe_loss_inflow}
  bulk_modulus: {range: fmus.oil_bulk_modulus}      # air content
  cavitation:                   # the cavitation law: the project's clamp, or the paper's oil taking tension
    choices:
      clamp: {units.hydraulics.parameters.cavitation_pressure: 5000.0}
      none: {units.hydraulics.parameters.cavitation_pressure: -1.0e9}
  window_start: {range: evaluation.window_start_s}
  window_end: {range: evaluation.window_end_s}
  output_interval: {range: evaluation.output_interval_s}
# The study's coupling: gauss-seidel at a fixed 0.5 ms (the chassis' physics step 0.5 ms on
# the band, 0.25 ms on the chain), 2.6x (band) and 3.7x (chain) cheaper than the shipped
# adaptive step. Against the converged trapezoid (README "Converged physics"): EF -0.11 %,
# the crest factors within 1.2 %, the time at the end stops +3.7 % (the adaptive step: +1.85 %);
# on the chain EF 61.4 against 61.8 with the adaptive step and 62.3 at 0.25 ms.
outputs:
  ride:
    variants:
      band: &band {units.chassis.track: band, master.algorithm: {type: gauss-seidel}, master.macro_step_s: 5.0e-4,
                   units.chassis.parameters.physics_step_s: 5.0e-4, master.feedthrough: []}
      chain: &chain {units.chassis.track: chain, master.algorithm: {type: gauss-seidel}, master.macro_step_s: 5.0e-4,
                     units.chassis.parameters.physics_step_s: 2.5e-4, master.feedthrough: []}
  paper:
    diameter: {sweep: ../sweeps/pipe-diameter.yaml, set: *band}
    length: {sweep: ../sweeps/pipe-length.yaml, set: *band}
    chamber: {sweep: ../sweeps/gas-chamber-length.yaml, set: *band}
    slack: {sweep: ../sweeps/gas-chamber-length.yaml, set: *chain, values: [0.11]}
stages:
  # Morris screening of all 20 on the ride (both barriers, band and chain): 4 runs per point
  - {type: morris, name: screening-ride, trajectories: 4, levels: 4, seed: 1, outputs: ["*.band.*", "*.chain.*"]}
  # the same design on every output (adds the 22 statements: the paper's sweeps at each point)
  - {type: morris, name: screening, trajectories: 4, levels: 4, seed: 1, outputs: ["*"]}
  # the 22 statements' margins against the 10 choices that move the ride most (screening-ride's
  # ranking) and the cavitation law: r = 2, 22 points x 47 runs (a cheaper 'screening')
  - type: morris
    name: screening-statements
    trajectories: 2
    levels: 4
    seed: 3
    parameters: [pretension, wheel_spacing, idler_x, idler_z, sprocket_x, sprocket_z, pitch_inertia,
                 contact_stiffness, window_end, cavitation]
    outputs: ["*.margin"]
  # Sobol' indices of the 4 that move the band ride most, on the band ride outputs
  - type: sobol
    name: variance
    samples: 64
    after: screening-ride
    top: 4
    rank_by: ["*.band.EF", "*.band.CF_*", "*.band.peak_bounce_acc"]
    outputs: ["*.band.*"]
    seed: 1
  # the paper configuration with the project's cavitation law, and with the paper's
  - type: fit
    name: paper
    fit_set: ../../docs/paper-fit-set.yaml
    parameters: [pretension, tensioner_spring, wheel_spacing, idler_x, idler_z, sprocket_x, sprocket_z,
                 pitch_inertia, shoe_mass, contact_stiffness, contact_damping, stop_stiffness, stop_damping,
                 loss_out, loss_in, bulk_modulus, window_start, window_end]
    fixed: {cavitation: clamp}
    initial: 24
    rounds: 12
    batch: 2
    seed: 1
    write: ../paper
  - type: fit
    name: paper-law
    fit_set: ../../docs/paper-fit-set.yaml
    parameters: [pretension, tensioner_spring, wheel_spacing, idler_x, idler_z, sprocket_x, sprocket_z,
                 pitch_inertia, shoe_mass, contact_stiffness, contact_damping, stop_stiffness, stop_damping,
                 loss_out, loss_in, bulk_modulus, window_start, window_end]
    fixed: {cavitation: none}
    initial: 24
    rounds: 12
    batch: 2
    seed: 1
    write: ../paper-law
limits:
  max_cases: 20000
