# Written by cosim sensitivity (stage paper-law); run with cosim sweep.
description: the paper's pipe-diameter sweep on the paper configuration (paper-law)
scenarios:
  trapezoid: ../trapezoid.yaml
  step: ../step.yaml
set:
  units.hydraulics.parameters.pipe_length: 0.5
  units.hydraulics.parameters.gas_chamber_length: 0.085
  units.chassis.track: band
  master.algorithm:
    type: gauss-seidel
  master.macro_step_s: 0.0005
  units.chassis.parameters.physics_step_s: 0.0005
  master.feedthrough: []
grid:
  units.hydraulics.parameters.pipe_diameter:
  - 0.0015
  - 0.003
  - 0.0045
  - 0.006
  - 0.0075
  - 0.009
  - 0.012
