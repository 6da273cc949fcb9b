# EF against the damping pipe diameter d (paper section 5.3.1, Figs. 12-13):
# l = 0.5 m, L = 85 mm, both barriers. Values in metres.
# Run: cosim sweep scenarios/sweeps/pipe-diameter.yaml --out runs/sweeps/pipe-diameter
description: Damping pipe diameter d = 1.5..12 mm (l = 0.5 m, L = 85 mm), trapezoid and step barriers
scenarios:
  trapezoid: ../trapezoid.yaml
  step: ../step.yaml
set:
  units.hydraulics.parameters.pipe_length: 0.5
  units.hydraulics.parameters.gas_chamber_length: 0.085
grid:
  units.hydraulics.parameters.pipe_diameter: [0.0015, 0.003, 0.0045, 0.006, 0.0075, 0.009, 0.012]
