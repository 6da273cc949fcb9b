# The smoke study's fit set (scenarios/sensitivity/smoke.yaml): the paper's two EF values
# at d = 1.5 mm, cheap enough (2 runs per point) to prove the fit end to end. The real
# fit set is docs/paper-fit-set.yaml.
statements: [d15_trapezoid, d15_step]
reasons:
  d15_trapezoid: the paper's EF at d = 1.5 mm on the trapezoid (21.25)
  d15_step: the paper's EF at d = 1.5 mm on the step (11.34)
