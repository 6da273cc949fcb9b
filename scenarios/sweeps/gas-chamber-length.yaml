# EF against the pneumatic (gas) chamber length L = V0 / A1 (paper section 5.3.3,
# Figs. 15-16): d = 6 mm, l = 0.5 m, both barriers. Values in metres.
# Run: cosim sweep scenarios/sweeps/gas-chamber-length.yaml --out runs/sweeps/gas-chamber-length
description: Gas chamber length L = 40..110 mm (d = 6 mm, l = 0.5 m), trapezoid and step barriers
scenarios:
  trapezoid: ../trapezoid.yaml
  step: ../step.yaml
set:
  units.hydraulics.parameters.pipe_diameter: 0.006
  units.hydraulics.parameters.pipe_length: 0.5
grid:
  units.hydraulics.parameters.gas_chamber_length: [0.04, 0.05, 0.06, 0.07, 0.08, 0.085, 0.09, 0.1, 0.11]
