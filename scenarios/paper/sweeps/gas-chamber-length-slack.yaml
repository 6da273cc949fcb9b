# Written by cosim sensitivity (stage paper); run with cosim sweep.
description: the paper's gas-chamber-length-slack sweep on the paper configuration
  (paper)
scenarios:
  trapezoid: ../trapezoid.yaml
  step: ../step.yaml
set:
  units.hydraulics.parameters.pipe_diameter: 0.006
  units.hydraulics.parameters.pipe_length: 0.5
  units.chassis.track: chain
  master.algorithm:
    type: gauss-seidel
  master.macro_step_s: 0.0005
  units.chassis.parameters.physics_step_s: 0.00025
  master.feedthrough: []
grid:
  units.hydraulics.parameters.gas_chamber_length:
  - 0.11
