# Does the track model decide where the wheels hit their stops? The paper's Test 3
# (L = 110 mm: negative breakdown at the 5th and 6th wheels where the track goes slack)
# and the nominal L = 85 mm on the trapezoid with the band track (what the sweeps use)
# and the chain track (rigid shoes: can go slack), d = 6 mm, l = 0.5 m.
# Run: cosim sweep scenarios/sweeps/checks/track-chain.yaml --out runs/sweeps/checks/track-chain
description: band vs chain track at L = 85 and 110 mm, trapezoid
scenarios:
  trapezoid: ../../trapezoid.yaml
set:
  units.hydraulics.parameters.pipe_diameter: 0.006
  units.hydraulics.parameters.pipe_length: 0.5
grid:
  units.chassis.track: [band, chain]
  units.hydraulics.parameters.gas_chamber_length: [0.085, 0.11]
