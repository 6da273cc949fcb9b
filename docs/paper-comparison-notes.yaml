# Explanations merged into docs/paper-comparison.md by `cosim compare --notes`.
# Key = the statement's key (see cosim/paper_comparison.py); text = why we agree or not
# and which run shows it. The numbers are in the generated tables; the notes point at
# the table or check that carries them and describe what it shows (they were written
# against the results listed under Sources; re-read them when the model changes).
preamble: |
  **How to read this.** Our numbers come from this project's co-simulation: the
  hydropneumatic FMU coupled to the PyBullet chassis with the `band` track (the slack-track
  statement is judged on the chain track instead: the trapezoid at L = 85 and 110 mm,
  sweep `gas-chamber-length-chain`), run with the shipped scenarios' master settings: on
  the trapezoid an adaptive gauss-seidel coupling step of 0.25 to 1 ms with the chassis at
  0.25 ms, on the step a fixed 0.5 ms gauss-seidel step with the chassis at 0.5 ms
  (Sources, "settings", per barrier). EF is the paper's
  formula on a fixed 5 ms grid, whatever the coupling step (`outputs.ride_sample_s`): BA
  and AA are the hull's bounce and pitch velocity changes over each 5 ms interval, BD and
  PA its displacements at the interval ends; the EF window starts at 1 s and runs to the
  end of the 20 s traverse. EF is the sum of the four crest factors squared, and the two
  accelerations carry 91-98 % of ours (CF_BA, CF_AA in each sweep's sweep.csv). Our
  results are set against the paper's AMESim + MBD results by the criterion in the last
  column. Every sweep and check was run on the same code (one source hash under Sources).
  The figures' bounce-acceleration curves are the metric's own signal: the hull's bounce
  velocity change over each 5 ms interval of the grid (so their peaks are peak_bounce_acc).

  **Why we mostly disagree.**
  1. *Our EF is several times the paper's everywhere* (about 70 to 290 in the three
     sweeps against 11-21), also at d = 1.5 mm where no end stop is reached. Not a
     co-simulation artefact: fixed macro steps of 1, 0.5 and 0.25 ms move EF at 1.5 mm by
     about 4 % at most (check "d = 1.5 mm at smaller macro steps", run at a fixed gauss-seidel
     step with the chassis at 0.25 ms throughout; its 0.25 ms trapezoid row is within
     0.1 % of the adaptive sweep's value, its 0.5 ms step row within 1 % of the step
     sweep's, whose chassis runs at 0.5 ms). Part is the window: it includes flat road
     before and after the barrier, and over the traverse only EF drops by about a quarter
     on the trapezoid and by 37 to 44 % on the step (table "How much the metric's
     definition moves EF"). The output rate hardly matters any more: a 10 ms grid moves
     EF by at most 1.2 % from the 5 ms one (the earlier metric took one sample per
     coupling step, and the ~3 ms end-stop impacts then set the peaks). The rest is our
     contact dynamics: the band track and the penalty wheel-road contacts give sharper
     bounce and pitch accelerations than the paper's MBD model, so the crest factors
     max/rms are larger; on the chain track EF is 31 % lower at L = 85 mm and 60 % lower
     at 110 mm (check "band vs chain track"), still two to three times the paper's. The
     paper does not state its window or output rate.
  2. *At the nominal L = 85 mm our wheels reach the bottom stop* (negative breakdown)
     when they roll off the barrier, for every pipe of 3 mm and wider (breakdowns column
     of the sweeps: cylinders 2 to 5 on the trapezoid, 2 and 3 on the step); the paper
     reports none there. On the 5 ms grid these impacts move EF little: with the stroke
     doubled (check "diameter with the stroke doubled") the stops are never reached and
     EF changes by at most 5 % on the step, and by 3 % or less on the trapezoid except at
     12 mm (12 % lower). So the stops do not shape our curves in d; what does, in part,
     is point 3.
  3. *The paper's steep fall of EF from 1.5 to 6 mm does not appear, because our oil
     chambers cavitate.* Our EF is highest at 4.5 mm on the trapezoid and at 3 mm on the
     step, lowest at 9 mm on both, and EF at 1.5 mm lies only 10 % (trapezoid) and 27 %
     (step) above that minimum. The gas spring is inside each cylinder; the pipe only
     carries the annulus oil to and from the tank, which in road mode is at atmospheric
     pressure. On compression the annulus draws oil in through its pipe. A narrow pipe
     cannot pass it, the chamber falls to the cavitation pressure (domain-notes
     section 2: the paper's model lets it fall below zero absolute, ours clamps it), and
     the oil can then resist compression with no more than (p_tank - p_cav) A2, whatever
     d. Table "What the pipe does in the cylinders" shows it: the narrower the pipe, the
     longer the chambers sit at the cavitation pressure (more than half the run at
     1.5 mm), the oil force against compression is that cap (83 N) for every pipe up to
     9 mm (79 N at 9 mm on the trapezoid), and only against extension does it grow as d
     shrinks. So a narrow pipe here is a rebound damper with free compression (and free
     travel back while the cavity closes); the oil takes less energy out in all at
     1.5 mm than at 3 mm, and the gas spring meets the bumps as it does with a wide pipe.
     In the paper's model, which lets the pressure go below zero, the 1.5 mm pipe can
     resist both strokes. Check "diameter with suction headroom before cavitation" gives
     the chambers that headroom (tank at 1.1 and 3.1 MPa, gas pre-charge raised to keep
     the static force; the bottom stops are then reached less, on the step at 1.1 MPa, or
     not at all): the oil then resists compression up to the new cap (946 N, 2674 N), its
     energy in compression grows several-fold at 1.5 and 3 mm, and at 3.1 MPa EF at 1.5
     and 3 mm lies clearly above EF at 4.5 to 12 mm on the trapezoid; on the step, where
     1.5 to 4.5 mm already lie above 6 to 12 mm, headroom raises EF at 1.5 mm by a fifth
     and at 3 mm by 70 to 120 %: the paper's fall to ~6 mm. It is not the paper's shape
     in detail: the highest EF is at 3 mm (whose chambers now cavitate for 3 % of the run
     or less, while at 1.5 mm they still do for 5 to 23 %), and at 1.1 MPa the
     trapezoid's EF rises with d instead.

  **The paper configuration.** Which of the unstated choices move these results, and a
  configuration fitted to 7 statements chosen beforehand (`docs/paper-fit-set.yaml`,
  marked "fit" in the tables below; the other 15 are held out) with every choice inside
  its argued range: docs/sensitivity.md. Scores: these nominal scenarios 3 of 7 (fit set)
  and 5 of 15 (held out); the fitted `scenarios/paper/` 4 of 7 and 4 of 15
  ([paper-configuration.md](paper-configuration.md)); with the paper's oil law (no
  cavitation) `scenarios/paper-law/` 2 of 7 and 5 of 15
  ([paper-configuration-law.md](paper-configuration-law.md)). No admissible choice
  reaches the paper's EF at d = 1.5 mm (closest 29.9 against 21.25 on the trapezoid,
  57.9 against 11.34 on the step): the gap is not one unlucky guess; the ride is set by
  the track and the metric's window, and the paper's level needs a softer vehicle or a
  metric it does not state.

d_trend_trapezoid: |
  EF at 1.5 mm lies only 10 % above the minimum (at 9 mm), far from the paper's steep
  fall: the curve rises from 1.5 mm to its highest point at 4.5 mm (which has the sweep's
  largest bounce acceleration) and falls from there to 9 mm. The bottom-stop episodes (one
  at 3 mm, four or five from 4.5 mm on) are not the reason: with the stroke doubled (no
  stops) EF at 1.5 mm is still below that at 3 and 6 mm. EF at 1.5 mm is not higher
  because of the cavitating oil chamber (preamble point 3): the 1.5 mm pipe resists
  compression no more than a wide one. With suction headroom (check "diameter with
  suction headroom before cavitation", tank at 3.1 MPa) EF at 1.5 and 3 mm lies clearly
  above EF at 4.5 to 12 mm; at 1.1 MPa the trapezoid's EF rises with d instead, from 62 at
  1.5 mm to 88 at 12 mm. What lifts the atmospheric-tank curve at 4.5 mm no run here
  isolates.
d_trend_step: |
  Closer than the trapezoid, but not steep: EF falls from its highest value at 3 mm
  through 4.5 mm to its minimum at 9 mm (within the 4.5..9 mm the criterion asks), and
  from 6 mm on it stays within 8 % of that minimum; but EF at 1.5 mm is only 27 % above
  the minimum, not the 50 % asked, and below EF at 3 and 4.5 mm. The three narrowest
  pipes, which take the most energy out in extension (table "What the pipe does in the
  cylinders"), have the highest EF; at 1.5 mm the chambers cavitate for 61 % of the run
  and do not resist compression (preamble point 3). The stops are not the reason: with
  the stroke doubled (check "diameter with the stroke doubled") the curve keeps its shape
  within 5 %. With suction headroom (check "diameter with suction headroom before
  cavitation", tank at 1.1 and 3.1 MPa) EF at 1.5 to 4.5 mm lies well above EF at 6 and
  12 mm, the paper's fall, with its highest value at 3 mm rather than 1.5 mm.
d_rise_trapezoid: |
  EF does rise slightly beyond its minimum, from 9 to 12 mm by 10 %, but the criterion
  measures that rise against the fall from 1.5 mm to the minimum, and EF(1.5 mm) lies no
  further above the minimum than EF(12 mm) (see the trend note). It agreed before, on
  one sample per coupling step, when EF(1.5 mm) was 110 and the minimum at 3 mm; on the
  5 ms grid the 1.5 mm run's short acceleration peaks are averaged out. The pipe's
  damping does fall with d (oil force against extension, table "What the pipe does in
  the cylinders"), and from 4.5 to 9 mm EF falls with it, but the narrowest pipes, which
  damp extension most, have a lower EF than 4.5 mm.
d_rise_step: |
  Agrees: beyond the minimum at 9 mm EF rises by 5 % to 12 mm, while the peak bounce
  acceleration grows with d from 6 mm on as the pipe damps the rebound less (also with
  the stroke doubled). It did not agree before: on one sample per coupling step the
  bottom-stop impacts, growing with d, set the step's EF; on the 5 ms grid they move it
  by at most 5 % (preamble point 2).
d15_trapezoid: |
  3.7 times the paper's 21.25. Not the coupling step (check "d = 1.5 mm at smaller macro
  steps": fixed 1, 0.5 and 0.25 ms give 75.1 to 78.3 against the shipped adaptive step's
  78.31). Over the traverse only EF falls to 57.31, still 2.7 times the paper's, and a
  10 ms grid changes it by 0.2 % (table "How much the metric's definition moves EF"); the
  rest is our sharper contact accelerations.
d15_step: |
  Nearly 13 times the paper's 11.34, and within 1.3 % from 1 to 0.25 ms macro step
  (check "d = 1.5 mm at smaller macro steps"). Over the traverse only, the step's EF at
  1.5 mm falls by 44 % (table "How much the metric's definition moves EF"), still 7 times
  the paper's.
d6_d12_trapezoid: |
  Agrees: EF(12 mm) is 13 % below EF(6 mm). Narrowly: with the stroke doubled (no stops)
  the gap is 21 % (check "diameter with the stroke doubled"), just outside the criterion.
d6_d12_step: |
  Agrees: EF(6 mm) and EF(12 mm) lie 2 % apart, and with the stroke doubled (no stops)
  within 1 % (check "diameter with the stroke doubled"). Both reach the bottom stops
  (6 and 8 episodes at cylinders 2 and 3), but on the 5 ms grid those impacts no longer
  set the step's EF; they did on one sample per coupling step, when this statement
  failed.
flow_trapezoid: |
  Agrees: the 1.5 mm pipe throttles the oil flow to a small fraction of the 6 and
  12 mm flows (Fig. 13 analogue below). Where it cannot supply the compression stroke
  the chamber cavitates instead (table "What the pipe does in the cylinders"), so the
  low flow does not stiffen the suspension in compression (preamble point 3).
flow_step: |
  Agrees, as on the trapezoid.
length_trapezoid: |
  EF grows steadily with l, as the paper says, but by 34.6 (47 %) from 0.1 to 2 m
  instead of less than 1 (a change below 1 on the paper's EF of 11-21 is under 10 %). A
  longer pipe resists the flow as a narrower one does (in laminar flow its friction loss
  goes as l/d^4: 0.1 m at 6 mm resists like 9 mm at 0.5 m, 2 m like 4.2 mm), and the
  length sweep follows the diameter sweep's fall from 4.5 to 9 mm: EF 73.40 at 0.1 m
  against 71.18 at 9 mm, 107.96 at 2 m against 109.92 at 4.5 mm.
length_step: |
  EF grows by 30.8 (27 %) from 0.1 to 2 m, most of it from 1.5 to 2 m, and not steadily
  (lower at 1 m than at 0.5 m), where the paper's grows by less than 1. It agreed before
  only because the end points happened to match on one sample per coupling step, when
  the bottom-stop impacts set the step's EF; on the 5 ms grid they move it little
  (preamble point 2), and the longer pipes raise EF as the narrower pipes do on the step
  below 6 mm (diameter sweep).
L_optimum_trapezoid: |
  Our minimum sits lower, at 60 mm. The extension room is 155 mm - L: from L = 80 mm the
  wheels reach the bottom stop when they roll off the barrier, at 50 mm and below they
  reach the top stop (breakdowns in the chamber sweep); at 60 and 70 mm neither stop is
  reached. But the stops do not set the curve alone: 70 mm, without stops, has a higher
  EF than 85 and 90 mm, with them, and at 85 mm doubling the stroke changes EF by 3 %
  (check "diameter with the stroke doubled", 6 mm). The paper's optimum at 80-85 mm
  implies its wheels droop less after the barrier, which a chain track carrying them
  would do; our chain check (check "band vs chain track") still shows bottom stops at
  cylinders 2 to 5 at 85 and 110 mm, and on the chain EF is lower at 110 mm than at
  85 mm.
L_fall_trapezoid: |
  EF falls from 50 to 60 mm as the paper says, then rises at 70 mm, before any stop is
  reached, and again at 80 mm, where the bottom-stop episodes begin (see the optimum
  note). What raises it at 70 mm no run here isolates.
L_fall_step: |
  Agrees: EF falls at every step from 50 to 80 mm as the longer gas chamber softens the
  spring (the peak bounce acceleration falls from 19.5 to 6.5 m/s2). It failed before,
  on one sample per coupling step, when EF jumped at 80 mm with the lengthening
  bottom-stop episodes; on the 5 ms grid the 2 s at the stops at 80 mm no longer lift it.
L_sides_trapezoid: |
  Half of it: above 85 mm EF rises by 19 % to 110 mm, as the time at the bottom stops
  grows from 2.5 s to 12.6 s (breakdowns in the chamber sweep); below 50 mm it rises by
  only 4 %, short of the 10 % asked, although the top stops come in there (one brief
  episode at 50 mm; eight at cylinders 3 to 5 at 40 mm, the paper's Test 1).
L_optimum_step: |
  Agrees: the minimum lies at 80 mm, within the paper's 80-85 mm, with higher EF at both
  ends. From 80 to 110 mm the curve is a floor rather than an optimum (within 6 % of the
  minimum) although the time at the bottom stops grows from 2 s to 7.3 s (breakdowns in
  the chamber sweep); towards short chambers EF rises steeply as the smaller gas volume
  stiffens the spring (the peak bounce acceleration grows from 6.5 m/s2 at 80 mm to 23.7
  at 40 mm).
L_sides_step: |
  The reverse of before: below 50 mm EF rises sharply (by 25 % to 40 mm, where cylinders
  1, 4 and 6 reach the top stop), but above 85 mm it rises by only 3 %, short of the 10 %
  asked, although the time at the bottom stops doubles (3.4 s to 7.3 s): on the 5 ms
  grid these stops move EF little (preamble point 2).
breakdown_40: |
  Agrees: at L = 40 mm the trapezoid drives cylinders 3, 4 and 5 to the top stop in
  turn as the hull tips over the barrier (from 8.03 s), the 4th among them. The largest
  bounce acceleration (12.23 s) comes at the onset of the 5th cylinder's top stop (its
  episode starts at 12.235 s), within a few hundredths of a second of the paper's 12.21 s.
peak_acc_40: |
  The time agrees closely (see breakdown_40); the magnitude, a 5 ms mean, is about 2.4
  times the paper's 4 m/s2: our top-stop contact (stiff, damped: 2e7 N/m, 2e4 N s/m,
  stated choices in fmus/params.py) and the band track's contacts are harsher than the
  paper's, and the paper reads its value off a plotted curve.
breakdown_110: |
  Judged on the chain-track run (`gas-chamber-length-chain`), as only the chain track can
  go slack (the band track's tension is a force along the band). At L = 110 mm we get
  negative breakdowns, but at cylinders 2 to 5 as each wheel rolls off the barrier (15
  episodes, 8 s at the stops in all), not at the 5th and 6th "where the track goes
  slack"; the band track gives the same cylinders (check "band vs chain track"). With
  45 mm of extension room every wheel that drops off the barrier reaches its stop,
  slack or not; the 6th never does, on either track.
step_smoother: |
  In our model the step is rougher than the trapezoid in every case, mostly in pitch:
  the pitch acceleration's part of EF (CF_AA squared, in sweep.csv) is 2 to 3.8 times the
  trapezoid's in every case, while the bounce acceleration's part is similar (lower on
  the step in 11 of the 21 cases). The step's 200 mm, nearly vertical face pitches the
  hull abruptly as the wheels climb and drop off it, while the trapezoid's ramps let the
  wheels follow the profile. Over the traverse only the gap narrows but stays (table
  "How much the metric's definition moves EF"). The paper's step is the smoother; no run
  here shows why.
