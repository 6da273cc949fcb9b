# EF against the damping pipe length l (paper section 5.3.2, Fig. 14):
# d = 6 mm, L = 85 mm, both barriers. Values in metres.
# Run: cosim sweep scenarios/sweeps/pipe-length.yaml --out runs/sweeps/pipe-length
description: Damping pipe length l = 0.1..2 m (d = 6 mm, L = 85 mm), trapezoid and step barriers
scenarios:
  trapezoid: ../trapezoid.yaml
  step: ../step.yaml
set:
  units.hydraulics.parameters.pipe_diameter: 0.006
  units.hydraulics.parameters.gas_chamber_length: 0.085
grid:
  units.hydraulics.parameters.pipe_length: [0.1, 0.5, 1.0, 1.5, 2.0]
