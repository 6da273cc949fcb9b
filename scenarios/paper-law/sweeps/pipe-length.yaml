# Written by cosim sensitivity (stage paper-law); run with cosim sweep.
description: the paper's pipe-length sweep on the paper configuration (paper-law)
scenarios:
  trapezoid: ../trapezoid.yaml
  step: ../step.yaml
set:
  units.hydraulics.parameters.pipe_diameter: 0.006
  units.hydraulics.parameters.gas_chamber_length: 0.085
  units.chassis.track: band
  master.algorithm:
    type: gauss-seidel
  master.macro_step_s: 0.0005
  units.chassis.parameters.physics_step_s: 0.0005
  master.feedthrough: []
grid:
  units.hydraulics.parameters.pipe_length:
  - 0.1
  - 0.5
  - 1.0
  - 1.5
  - 2.0
