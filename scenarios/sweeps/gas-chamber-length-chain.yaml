# The slack-track statement (paper section 5.3.3: at L = 110 mm the track goes slack and
# wheels 5-6 reach the bottom stop): the chamber sweep's ends on the chain track, the one
# track here that can go slack (the band cannot). Trapezoid only, as the paper's statement.
# Run: cosim sweep scenarios/sweeps/gas-chamber-length-chain.yaml --out runs/sweeps/gas-chamber-length-chain
description: Gas chamber length L = 85 and 110 mm on the chain track (d = 6 mm, l = 0.5 m), trapezoid
scenarios:
  trapezoid: ../trapezoid.yaml
set:
  units.chassis.track: chain
  units.hydraulics.parameters.pipe_diameter: 0.006
  units.hydraulics.parameters.pipe_length: 0.5
grid:
  units.hydraulics.parameters.gas_chamber_length: [0.085, 0.11]
