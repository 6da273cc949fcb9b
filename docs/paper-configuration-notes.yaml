# Merged into docs/paper-configuration.md and docs/paper-configuration-law.md by `cosim compare --notes`.
preamble: |
  **What this is.** The paper's statements judged on a *fitted* configuration: the unstated
  choices of the paper (track, geometry, inertia, contacts, losses, air content, EF window
  and grid), each inside its argued range (docs/sensitivity.md, "The ranges"), chosen by
  `cosim sensitivity scenarios/sensitivity/unstated.yaml` (stage `paper`: the project's
  cavitation clamp; stage `paper-law`: the paper's oil taking tension) to meet the fit set
  of `docs/paper-fit-set.yaml`, written down before fitting. The statements marked "fit"
  were fitted to; the others are held out and are the test. The runs use the study's
  coupling (gauss-seidel 0.5 ms, the chassis at 0.5 ms on the band, 0.25 ms on the chain;
  EF within 0.1 % of the converged run). The fitted values, the search and why the
  paper's EF at d = 1.5 mm is out of reach of every admissible choice:
  docs/sensitivity.md, "Result of the two fits". The nominal scenarios' comparison, with
  the explanations of each disagreement: docs/paper-comparison.md.
