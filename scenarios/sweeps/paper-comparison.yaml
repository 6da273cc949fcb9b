# Everything docs/paper-comparison.md is generated from, run as one job:
#   cosim compare --run scenarios/sweeps/paper-comparison.yaml
# (results into runs/sweeps/<sweep stem>, checks into runs/sweeps/checks/<stem>; --resume
# after an interruption). Paths relative to this file.
description: the paper's three sweeps (section 5.3), the slack-track run and the checks that show why we disagree
sweeps:
  diameter: pipe-diameter.yaml
  length: pipe-length.yaml
  chamber: gas-chamber-length.yaml
  slack: gas-chamber-length-chain.yaml
checks:
  "diameter with the stroke doubled (no end-stop hits)": checks/d-stroke.yaml
  "diameter with suction headroom before cavitation (tank at 1.1 / 3.1 MPa)": checks/d-suction.yaml
  "d = 1.5 mm at smaller macro steps": checks/d15-macro-step.yaml
  "band vs chain track at L = 85 / 110 mm": checks/track-chain.yaml
notes: ../../docs/paper-comparison-notes.yaml
# the statements the paper configuration (scenarios/paper/) was fitted to, scored apart
fit_set: ../../docs/paper-fit-set.yaml
