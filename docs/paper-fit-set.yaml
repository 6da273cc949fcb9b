# The paper configuration's fit set, chosen BEFORE fitting (issue 13): at most 8 of the
# paper's 22 statements (keys of cosim/paper_statements.py); every other statement is
# held out and scored apart (`cosim compare --fit-set docs/paper-fit-set.yaml`).
# Why these: they are the paper's only absolute results (three numbers and two
# per-cylinder events), the ones an unstated choice of vehicle, contact or track can
# be tuned to without looking at a trend; plus one cheap trend per barrier. The trends
# over d, l and L (the curves of Figs. 12-16) and the barrier comparison stay held out:
# they are what a configuration must predict, not what it is fitted to. Cost also
# decided: the fit set needs 8 runs per point (7 band, 1 chain), the curves 38.
statements:
  - d15_trapezoid
  - d15_step
  - peak_acc_40
  - breakdown_40
  - breakdown_110
  - d6_d12_trapezoid
  - d6_d12_step
reasons:
  d15_trapezoid: the paper's EF at d = 1.5 mm on the trapezoid (21.25), one of its two absolute EF values
  d15_step: the paper's EF at d = 1.5 mm on the step (11.34), the other one
  peak_acc_40: the paper's only acceleration (about 4 m/s2 at L = 40 mm, Test 1); it scales with contact and stop stiffness
  breakdown_40: Test 1's top stop at cylinder 4 (L = 40 mm), a per-cylinder event that pins end-stop and wheel geometry
  breakdown_110: Test 3's bottom stops at cylinders 5 and 6 (L = 110 mm) where the track goes slack, judged on the chain
  d6_d12_trapezoid: the one trend that costs only two runs per barrier (d = 6 and 12 mm differ little)
  d6_d12_step: the same on the step, where our nominal misses it because of bottom-stop impacts
