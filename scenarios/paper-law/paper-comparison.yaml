# Written by cosim sensitivity (stage paper-law): cosim compare --run paper-comparison.yaml
description: the paper's sweeps on the paper configuration (paper-law)
sweeps:
  diameter: sweeps/pipe-diameter.yaml
  length: sweeps/pipe-length.yaml
  chamber: sweeps/gas-chamber-length.yaml
  slack: sweeps/gas-chamber-length-slack.yaml
fit_set: ../../docs/paper-fit-set.yaml
