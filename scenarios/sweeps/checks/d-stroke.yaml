# Do end-stop impacts drive our EF? The diameter sweep again with the cylinder's
# internal travel doubled (stroke 155 -> 310 mm, so the extension room 155 mm - L grows
# from 70 to 225 mm and the wheels dropping off the barrier no longer reach the bottom
# stop; the chassis' hard extension limit moves from 160 to 300 mm), l = 0.5 m, L = 85 mm, both barriers. Not the paper's machine: a diagnosis.
# Run: cosim sweep scenarios/sweeps/checks/d-stroke.yaml --out runs/sweeps/checks/d-stroke
description: d = 1.5, 3, 6, 12 mm with stroke 155 mm (paper) and 310 mm (no bottom-stop hits)
scenarios:
  trapezoid: ../../trapezoid.yaml
  step: ../../step.yaml
set:
  units.hydraulics.parameters.pipe_length: 0.5
  units.hydraulics.parameters.gas_chamber_length: 0.085
  units.chassis.parameters.wheel_travel_min_m: -0.3   # the chassis' safety limit out of the way too
grid:
  units.hydraulics.parameters.stroke: [0.155, 0.31]
  units.hydraulics.parameters.pipe_diameter: [0.0015, 0.003, 0.006, 0.012]
