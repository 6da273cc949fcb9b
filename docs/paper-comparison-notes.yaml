# Explanations merged into docs/paper-comparison.md by `cosim compare --notes`.
# Key = the statement's key (see cosim/paper_comparison.py); text = why we agree or not
# and which run shows it. Numbers belong in the generated tables, not here: the notes
# point at the table or check that carries them.
preamble: |
  **Reading this document.** Our numbers come from this project's co-simulation (the
  hydropneumatic FMU coupled to the PyBullet chassis with the `band` track, gauss-seidel,
  1 ms macro step, EF window from 1 s to the end of the 20 s run) and are compared with
  the paper's AMESim + MBD results by the criteria in the last column. Where we
  disagree, the notes below say why and which check (tables at the end) shows it.

  In short: (1) at the nominal L = 85 mm our wheels reach the cylinder's bottom stop
  (negative breakdown) each time one rolls off the barrier, for every pipe of 3 mm and
  wider; those impacts put few-millisecond spikes into the bounce and pitch
  accelerations, and their crest factors dominate EF. The paper reports no breakdown at
  85 mm. With the stroke doubled (check "diameter with the stroke doubled") the stops
  are never reached and EF becomes nearly independent of d: the rise of EF with d is
  the end stops, not the damping. (2) Even without stop impacts our EF is several times
  the paper's: our signals are impulsive (wheel/band contacts at the barrier's edges)
  and our window includes flat road before and after the barrier, both of which raise
  crest factors (table "How much the metric's definition moves EF"); the paper does not
  state its window or output rate. (3) The d = 1.5 mm result is not a co-simulation
  artefact: a 4x smaller macro step moves EF by about 10 % (check "d = 1.5 mm at
  smaller macro steps").
d_trend_trapezoid: |
  The fall from 1.5 mm is absent because from 3 mm on every wider pipe lets the wheels
  extend fast enough to hit the bottom stop as they roll off the barrier (breakdowns
  column of runs/sweeps/pipe-diameter/sweep.csv, none at 1.5 mm); the impacts dominate
  CF_BA and CF_AA. See the check "diameter with the stroke doubled": without the stops
  EF is nearly flat in d.
d_trend_step: |
  As on the trapezoid, and stronger: dropping off the 200 mm step sends each wheel to
  its bottom stop for every d >= 3 mm (check "diameter with the stroke doubled").
d_rise_trapezoid: |
  The rise above the minimum is the end-stop impacts growing with d (a wider pipe damps
  the extension less, so the piston reaches the stop faster), not the damping loss the
  paper describes; without stops (stroke doubled) EF does not rise with d.
d_rise_step: |
  Same mechanism as on the trapezoid (check "diameter with the stroke doubled").
d15_trapezoid: |
  Our EF at 1.5 mm (no breakdowns there) is several times the paper's 21.25. Not the
  macro step (check "d = 1.5 mm at smaller macro steps"). Part is the metric's window
  and output rate (table "How much the metric's definition moves EF": EF over the
  traverse only, and on 10 ms means); the rest is our contact dynamics (band track,
  penalty wheel-road contacts) producing sharper accelerations than the paper's MBD.
d15_step: |
  As for the trapezoid; the paper's step value is 11.34, ours is far above it, also with
  the smaller macro steps (check "d = 1.5 mm at smaller macro steps").
d6_d12_step: |
  Both cases hit the bottom stops (several episodes each); the EF difference between
  them is the difference in those impacts, which varies strongly from run to run of the
  model as it evolves. Without stops (stroke doubled) 6 and 12 mm agree closely.
flow_trapezoid: |
  Agrees: the 1.5 mm pipe throttles the oil flow to a fraction of the 6 and 12 mm
  flows (Fig. 13 analogue below).
flow_step: |
  Agrees, as on the trapezoid.
length_trapezoid: |
  At d = 6 mm and L = 85 mm every run hits the bottom stops; a longer pipe damps the
  extension more and softens those impacts, so EF falls with l by far more than 1. The
  paper's "change below 1" holds for a suspension that does not reach its stops; our
  stroke-doubled check shows EF without stop impacts is nearly independent of the pipe.
length_step: |
  As on the trapezoid: the change is dominated by the bottom-stop impacts.
L_optimum_trapezoid: |
  Our optimum lies lower (around 60 mm) because the extension room is 155 mm - L: from
  about L = 80 mm on the wheels reach the bottom stop when they roll off the barrier
  (breakdowns in runs/sweeps/gas-chamber-length/sweep.csv), below about 50 mm they reach
  the top stop. Between the two (50..70 mm) there are none and EF is lowest. The paper's
  optimum at 80-85 mm implies its wheels droop less after the barrier: its chain track
  carries them (see check "band vs chain track").
L_optimum_step: |
  As on the trapezoid: the minimum sits where neither stop is reached.
L_fall_trapezoid: |
  EF falls from 50 to 60 mm as the paper says, then rises again from 70 mm where the
  bottom-stop impacts begin (see the optimum note).
L_fall_step: |
  As on the trapezoid.
L_sides_trapezoid: |
  The rise below 50 mm agrees (top-stop breakdowns at L = 40 mm, as the paper's Test 1);
  above 85 mm our EF does not keep rising because the bottom-stop impacts already begin
  at 80 mm, so 85 mm is not our optimum to rise from.
breakdown_40: |
  Agrees: at L = 40 mm the trapezoid drives cylinders to the top stop, the 4th among
  them; ours also shows the 3rd and 5th, in the order the wheels climb the barrier. The
  5th cylinder's top stop falls close to the paper's 12.21 s (our timing depends on the
  barrier's position, 2.5 m ahead of the start).
peak_acc_40: |
  Our peak bounce acceleration is several times the paper's 4 m/s2: our top-stop
  contact (stiff, damped, 2e7 N/m) and the band track's contacts are harsher than the
  paper's, and the paper reads its value off a plotted curve (a coarser signal).
breakdown_110: |
  We get negative breakdowns at L = 110 mm, but at cylinders 2 to 5 as each wheel rolls
  off the barrier rather than at the 5th and 6th "where the track goes slack": the
  band track cannot go slack (its tension is a force along the band), so the paper's
  mechanism is not in the model the sweeps use. Check "band vs chain track" runs the
  same case with the chain track, which can.
step_smoother: |
  In our model the step is rougher than the trapezoid: dropping off its 200 mm near-
  vertical face sends every wheel to its bottom stop (breakdown counts in the diameter
  sweep), while the trapezoid's ramps let the wheels follow the profile. The paper's
  step is smoother, consistent with its wheels not reaching their stops.
