# Is EF at d = 1.5 mm a co-simulation artefact? The same case at smaller macro steps
# (l = 0.5 m, L = 85 mm), both barriers. If EF moves with the step, the 1 ms default
# is too large for the stiff 1.5 mm pipe and the paper comparison must say so.
# Run: cosim sweep scenarios/sweeps/checks/d15-macro-step.yaml --out runs/sweeps/checks/d15-macro-step
description: d = 1.5 mm at macro steps 1, 0.5, 0.25 ms (chassis physics step 0.25 ms throughout)
scenarios:
  trapezoid: ../../trapezoid.yaml
  step: ../../step.yaml
set:
  units.hydraulics.parameters.pipe_diameter: 0.0015
  units.hydraulics.parameters.pipe_length: 0.5
  units.hydraulics.parameters.gas_chamber_length: 0.085
  units.chassis.parameters.physics_step_s: 0.00025   # the chassis' own step fixed: only the coupling step varies
  master.algorithm: gauss-seidel                      # a fixed step (the trapezoid ships an adaptive one)
grid:
  master.macro_step_s: [0.001, 0.0005, 0.00025]
